/// @file SafeXml.h
/// @brief Streaming XML (expat) with namespaces, and with document type declarations refused:
/// no external entities (XXE) and no entity expansion (billion laughs) can happen, because a
/// document may not declare entities at all. 3MF and OPC forbid DTDs, so nothing valid is lost.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace metamer {
namespace threemf {

/// One element as the handler sees it. Names are "namespace-uri|local" when namespaced, else
/// "local" (unprefixed attributes have no namespace); a prefix that no xmlns declares gives the
/// namespace "unbound:PREFIX".
struct XmlElement {
    const std::string& name;
    const std::map<std::string, std::string>& attributes;
    /// The attribute's value, or nullptr.
    const std::string* attribute(const std::string& key) const {
        const auto it = attributes.find(key);
        return it == attributes.end() ? nullptr : &it->second;
    }
};

/// What the parser calls. start/end may throw InputError: the parse stops there and the error
/// is passed on with the line number.
struct XmlHandler {
    std::function<void(const XmlElement&)> start;
    std::function<void(const std::string& name)> end;
    /// Called for each namespace declaration (prefix empty for the default namespace).
    std::function<void(const std::string& prefix, const std::string& uri)> namespaceDecl;
};

/// Parses text (a whole document). Throws InputError "WHERE: line N: what" for malformed XML, a
/// DOCTYPE, an encoding other than UTF-8 or UTF-16, or what a handler throws.
void parseXml(const std::string& text, const std::string& where, const XmlHandler& handler);

/// The local part of a "uri|local" name.
inline std::string localName(const std::string& name) {
    const size_t bar = name.rfind('|');
    return bar == std::string::npos ? name : name.substr(bar + 1);
}
/// The namespace part of a "uri|local" name, or "".
inline std::string namespaceOf(const std::string& name) {
    const size_t bar = name.rfind('|');
    return bar == std::string::npos ? std::string() : name.substr(0, bar);
}

} // namespace threemf
} // namespace metamer
