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
    std::map<std::string, std::string> attributes;
    std::string name;
    std::vector<std::map<std::string, std::string>> scopes; ///< xmlns declarations per element

    void fail(const std::string& what) {
        if (error.empty() && !thrown) {
            error = what;
            errorLine = size_t(XML_GetCurrentLineNumber(parser));
        }
        XML_StopParser(parser, XML_FALSE);
    }
    bool stopped() const { return !error.empty() || thrown; }
};

/// "prefix:local" → "uri|local" with the declarations in scope; an unbound prefix gives the
/// namespace "unbound:prefix" (so its markup reads as some unknown extension's, and is skipped).
std::string resolve(const ParseState& s, const std::string& qname, bool attribute) {
    const size_t colon = qname.find(':');
    const std::string prefix = colon == std::string::npos ? "" : qname.substr(0, colon);
    const std::string local = colon == std::string::npos ? qname : qname.substr(colon + 1);
    if (prefix.empty() && attribute) return local; // unprefixed attributes have no namespace
    if (prefix == "xml") return "http://www.w3.org/XML/1998/namespace|" + local;
    for (auto it = s.scopes.rbegin(); it != s.scopes.rend(); ++it) {
        const auto found = it->find(prefix);
        if (found != it->end()) return found->second.empty() ? local : found->second + "|" + local;
    }
    return prefix.empty() ? local : "unbound:" + prefix + "|" + local;
}

void XMLCALL onStart(void* data, const XML_Char* name, const XML_Char** attrs) {
    auto* s = static_cast<ParseState*>(data);
    if (s->stopped()) return;
    std::map<std::string, std::string> declared;
    for (size_t i = 0; attrs[i] && attrs[i + 1]; i += 2) {
        const std::string key = attrs[i];
        if (key == "xmlns")
            declared[""] = attrs[i + 1];
        else if (key.compare(0, 6, "xmlns:") == 0)
            declared[key.substr(6)] = attrs[i + 1];
    }
    s->scopes.push_back(declared);
    if (s->handler->namespaceDecl)
        for (const auto& [prefix, uri] : declared)
            s->handler->namespaceDecl(prefix, uri);
    s->name = resolve(*s, name, false);
    s->attributes.clear();
    for (size_t i = 0; attrs[i] && attrs[i + 1]; i += 2) {
        const std::string key = attrs[i];
        if (key == "xmlns" || key.compare(0, 6, "xmlns:") == 0) continue;
        s->attributes[resolve(*s, key, true)] = attrs[i + 1];
    }
    if (!s->handler->start) return;
    try {
        s->handler->start(XmlElement{s->name, s->attributes});
    } catch (...) {
        // An exception may not unwind through expat's C frames: keep it and stop.
        s->errorLine = size_t(XML_GetCurrentLineNumber(s->parser));
        s->thrown = std::current_exception();
        XML_StopParser(s->parser, XML_FALSE);
    }
}

void XMLCALL onEnd(void* data, const XML_Char* name) {
    auto* s = static_cast<ParseState*>(data);
    if (s->stopped()) return;
    const std::string resolved = resolve(*s, name, false);
    if (!s->scopes.empty()) s->scopes.pop_back();
    if (!s->handler->end) return;
    try {
        s->handler->end(resolved);
    } catch (...) {
        s->errorLine = size_t(XML_GetCurrentLineNumber(s->parser));
        s->thrown = std::current_exception();
        XML_StopParser(s->parser, XML_FALSE);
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
