/// @file SafeXml.h
/// @brief Streaming XML (expat) with namespaces, and with document type declarations refused:
/// no external entities (XXE) and no entity expansion (billion laughs) can happen, because a
/// document may not declare entities at all. 3MF and OPC forbid DTDs, so nothing valid is lost.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace metamer {
namespace threemf {

/// One attribute: its namespace URI ("" for an unprefixed attribute), local name and value.
struct XmlAttribute {
    std::string_view ns, local, value;
};

/// One element as the handler sees it; the views are valid during the call only. A prefix that
/// no xmlns declares gives the namespace "unbound:PREFIX".
struct XmlElement {
    std::string_view ns, local;
    const std::vector<XmlAttribute>& attributes;

    /// The value of the attribute with this local name and namespace, or nullptr.
    const std::string_view* attribute(std::string_view name, std::string_view space = {}) const {
        for (const XmlAttribute& a : attributes)
            if (a.local == name && a.ns == space) return &a.value;
        return nullptr;
    }
};

/// What the parser calls. start/end may throw InputError: the parse stops there and the error
/// is passed on with the line number.
struct XmlHandler {
    std::function<void(const XmlElement&)> start;
    std::function<void()> end;
    /// Called for each namespace declaration (prefix empty for the default namespace), before
    /// the start of the element that declares it.
    std::function<void(std::string_view prefix, std::string_view uri)> namespaceDecl;
};

/// Parses text (a whole document). Throws InputError "WHERE: line N: what" for malformed XML, a
/// DOCTYPE, an encoding other than UTF-8 or UTF-16, or what a handler throws.
void parseXml(const std::string& text, const std::string& where, const XmlHandler& handler);

} // namespace threemf
} // namespace metamer
