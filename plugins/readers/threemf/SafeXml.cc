// expat (Debian libexpat1-dev) does the XML; this file only refuses what 3MF never needs and an
// attacker would: DOCTYPEs (hence entity declarations, external entities and entity expansion)
// and non-Unicode encodings.
#include "SafeXml.h"

#include <metamer/core/Error.h>

#include <expat.h>

#include <algorithm>
#include <cctype>
#include <exception>
#include <limits>
#include <string_view>
#include <utility>
#include <vector>

namespace metamer {
namespace threemf {

namespace {

struct ParseState {
    XML_Parser parser = nullptr;
    const XmlHandler* handler = nullptr;
    std::string error; ///< first problem found by us
    size_t errorLine = 0;
    std::exception_ptr thrown;
    /// xmlns bindings in scope (prefix, uri), innermost last; marks[d] is how many there were
    /// when the element at depth d started.
    std::vector<std::pair<std::string, std::string>> bindings;
    std::vector<size_t> marks;
    std::vector<XmlAttribute> attributes; ///< reused for every element
    std::vector<std::string> unbound;     ///< "unbound:PREFIX" names of the current element

    void fail(const std::string& what) {
        if (error.empty() && !thrown) {
            error = what;
            errorLine = size_t(XML_GetCurrentLineNumber(parser));
        }
        XML_StopParser(parser, XML_FALSE);
    }
    bool stopped() const { return !error.empty() || thrown; }

    /// "prefix:local" → (namespace, local) with the bindings in scope.
    void resolve(std::string_view qname, bool attribute, std::string_view* ns,
                 std::string_view* local) {
        const size_t colon = qname.find(':');
        const std::string_view prefix =
            colon == std::string_view::npos ? std::string_view() : qname.substr(0, colon);
        *local = colon == std::string_view::npos ? qname : qname.substr(colon + 1);
        *ns = {};
        if (prefix.empty() && attribute) return; // unprefixed attributes have no namespace
        if (prefix == "xml") {
            *ns = "http://www.w3.org/XML/1998/namespace";
            return;
        }
        for (auto it = bindings.rbegin(); it != bindings.rend(); ++it)
            if (it->first == prefix) {
                *ns = it->second;
                return;
            }
        if (prefix.empty()) return;
        unbound.push_back("unbound:" + std::string(prefix));
        *ns = unbound.back();
    }

    void caught() {
        // An exception may not unwind through expat's C frames: keep it and stop.
        errorLine = size_t(XML_GetCurrentLineNumber(parser));
        thrown = std::current_exception();
        XML_StopParser(parser, XML_FALSE);
    }
};

void XMLCALL onStart(void* data, const XML_Char* name, const XML_Char** attrs) {
    auto* s = static_cast<ParseState*>(data);
    if (s->stopped()) return;
    s->marks.push_back(s->bindings.size());
    for (size_t i = 0; attrs[i] && attrs[i + 1]; i += 2) {
        const std::string_view key = attrs[i];
        if (key == "xmlns")
            s->bindings.emplace_back(std::string(), attrs[i + 1]);
        else if (key.substr(0, 6) == "xmlns:")
            s->bindings.emplace_back(std::string(key.substr(6)), attrs[i + 1]);
    }
    if (s->handler->namespaceDecl)
        for (size_t k = s->marks.back(); k < s->bindings.size(); ++k)
            s->handler->namespaceDecl(s->bindings[k].first, s->bindings[k].second);
    s->unbound.clear();
    s->unbound.reserve(16); // views into it must not move
    std::string_view ns, local;
    s->resolve(name, false, &ns, &local);
    s->attributes.clear();
    for (size_t i = 0; attrs[i] && attrs[i + 1]; i += 2) {
        const std::string_view key = attrs[i];
        if (key == "xmlns" || key.substr(0, 6) == "xmlns:") continue;
        if (s->unbound.size() >= 15) continue; // more unbound prefixes than anyone needs
        XmlAttribute a;
        s->resolve(key, true, &a.ns, &a.local);
        a.value = attrs[i + 1];
        s->attributes.push_back(a);
    }
    if (!s->handler->start) return;
    try {
        s->handler->start(XmlElement{ns, local, s->attributes});
    } catch (...) {
        s->caught();
    }
}

void XMLCALL onEnd(void* data, const XML_Char*) {
    auto* s = static_cast<ParseState*>(data);
    if (s->stopped()) return;
    if (!s->marks.empty()) {
        s->bindings.resize(s->marks.back());
        s->marks.pop_back();
    }
    if (!s->handler->end) return;
    try {
        s->handler->end();
    } catch (...) {
        s->caught();
    }
}

void XMLCALL onDoctype(void* data, const XML_Char*, const XML_Char*, const XML_Char*, int) {
    static_cast<ParseState*>(data)->fail(
        "the XML has a document type declaration (DOCTYPE); 3MF forbids them and Metamer "
        "refuses them, so that no entity can be declared, expanded or fetched");
}

void XMLCALL onEntity(void* data, const XML_Char*, int, const XML_Char*, int, const XML_Char*,
                      const XML_Char*, const XML_Char*, const XML_Char*) {
    static_cast<ParseState*>(data)->fail("the XML declares an entity; Metamer refuses entities");
}

void XMLCALL onXmlDecl(void* data, const XML_Char*, const XML_Char* encoding, int) {
    if (!encoding) return;
    std::string e = encoding;
    std::transform(e.begin(), e.end(), e.begin(),
                   [](unsigned char c) { return char(std::toupper(c)); });
    if (e != "UTF-8" && e != "UTF-16")
        static_cast<ParseState*>(data)->fail("the XML is encoded as '" + std::string(encoding) +
                                             "'; 3MF requires UTF-8 or UTF-16");
}

} // namespace

void parseXml(const std::string& text, const std::string& where, const XmlHandler& handler) {
    if (text.size() > size_t(std::numeric_limits<int>::max()))
        throw InputError(where + ": the XML is larger than 2 GiB");
    // Namespaces are resolved here rather than by expat's namespace mode, which refuses a whole
    // file for one undeclared prefix (multiprop-metallic.3mf of the 3MF Consortium's samples
    // has one on an element of display properties that Metamer skips anyway).
    XML_Parser parser = XML_ParserCreate(nullptr);
    if (!parser) throw InputError(where + ": out of memory creating the XML parser");
    ParseState state;
    state.parser = parser;
    state.handler = &handler;
    XML_SetUserData(parser, &state);
    XML_SetElementHandler(parser, onStart, onEnd);
    XML_SetStartDoctypeDeclHandler(parser, onDoctype);
    XML_SetEntityDeclHandler(parser, onEntity);
    XML_SetXmlDeclHandler(parser, onXmlDecl);
    XML_SetParamEntityParsing(parser, XML_PARAM_ENTITY_PARSING_NEVER);
    const XML_Status status = XML_Parse(parser, text.data(), int(text.size()), XML_TRUE);
    std::string message;
    size_t line = 0;
    if (state.thrown) {
        line = state.errorLine;
        try {
            std::rethrow_exception(state.thrown);
        } catch (const std::exception& e) {
            message = e.what();
        }
    } else if (!state.error.empty()) {
        message = state.error;
        line = state.errorLine;
    } else if (status != XML_STATUS_OK) {
        message = std::string("not well-formed XML: ") + XML_ErrorString(XML_GetErrorCode(parser));
        line = size_t(XML_GetCurrentLineNumber(parser));
    }
    XML_ParserFree(parser);
    if (!message.empty())
        throw InputError(where + ": line " + std::to_string(line) + ": " + message);
}

} // namespace threemf
} // namespace metamer
