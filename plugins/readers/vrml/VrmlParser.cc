// The VRML97 classic-encoding grammar (ISO/IEC 14772-1 §5 and Annex A), written here: Debian's
// Coin3D 4.0 reads VRML97 but, probed on hostile files, crashed (SIGSEGV) on an Inline that
// inlines itself, on a USE inside its own DEF and on deeply nested groups, and it read a
// coordIndex past the end of the coordinates without complaint; it also pulls in OpenGL and X11
// development packages. OpenCASCADE reads VRML only through its visualisation toolkit.
#include "VrmlParser.h"

#include <metamer/core/Error.h>

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <set>
#include <string_view>

namespace metamer {
namespace vrml {

namespace {

enum class Kind { Word, Number, String, LBrace, RBrace, LBracket, RBracket, End };

struct Token {
    Kind kind;
    std::string_view text;
    size_t line;
};

constexpr int kMaxDepth = 256;

bool isSpace(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == ',' || c == '\f' || c == '\v';
}

/// Characters that end an identifier (VRML97 §5.4.2: " # ' , . [ \ ] { } and whitespace);
/// '.' is kept inside so that ROUTE's "node.field" is one word.
bool endsWord(char c) {
    return isSpace(c) || c == '"' || c == '#' || c == '\'' || c == '[' || c == '\\' || c == ']' ||
           c == '{' || c == '}' || static_cast<unsigned char>(c) < 0x20;
}

class Lexer {
public:
    Lexer(const std::string& text, const std::string& path) : mText(text), mPath(path) {
        mPos = headerEnd();
    }

    /// Where lexing stands: a byte offset and its line.
    struct State {
        size_t pos, line;
    };
    State state() const { return {mPos, mLine}; }
    void seek(State s) {
        mPos = s.pos;
        mLine = s.line;
    }
    /// Offset of a token's first byte in the text.
    size_t offset(const Token& t) const { return size_t(t.text.data() - mText.data()); }

    /// The next token; Kind::End (again and again) at the end of the text.
    Token lex() {
        const size_t n = mText.size();
        size_t& i = mPos;
        while (i < n) {
            const char c = mText[i];
            if (c == '\n') {
                ++mLine;
                ++i;
            } else if (isSpace(c)) {
                ++i;
            } else if (c == '#') {
                while (i < n && mText[i] != '\n')
                    ++i;
            } else if (c == '{' || c == '}' || c == '[' || c == ']') {
                const Kind k = c == '{'   ? Kind::LBrace
                               : c == '}' ? Kind::RBrace
                               : c == '[' ? Kind::LBracket
                                          : Kind::RBracket;
                return {k, std::string_view(mText).substr(i++, 1), mLine};
            } else if (c == '"') {
                const size_t start = i++;
                const size_t startLine = mLine;
                while (i < n && mText[i] != '"') {
                    if (mText[i] == '\\' && i + 1 < n) ++i;
                    if (mText[i] == '\n') ++mLine;
                    ++i;
                }
                if (i >= n) fail(startLine, "a string that is never closed (\")");
                ++i;
                return {Kind::String, std::string_view(mText).substr(start, i - start), startLine};
            } else if (static_cast<unsigned char>(c) < 0x20 || c == '\x7f') {
                fail(mLine, "a control byte (" + std::to_string(int(c)) +
                                "): this is not a text VRML file");
            } else {
                const size_t start = i;
                while (i < n && !endsWord(mText[i]))
                    ++i;
                if (i == start) fail(mLine, std::string("unexpected character '") + c + "'");
                const std::string_view word = std::string_view(mText).substr(start, i - start);
                const bool number = (c >= '0' && c <= '9') || c == '+' || c == '-' || c == '.';
                return {number ? Kind::Number : Kind::Word, word, mLine};
            }
        }
        return {Kind::End, std::string_view(mText).substr(n, 0), mLine};
    }

private:
    [[noreturn]] void fail(size_t line, const std::string& what) const {
        throw InputError("read mesh: " + mPath + ": line " + std::to_string(line) + ": " + what);
    }

    /// Checks "#VRML V2.0 utf8" (after an optional UTF-8 byte-order mark); returns where the
    /// second line starts.
    size_t headerEnd() const {
        size_t i = 0;
        if (mText.compare(0, 3, "\xEF\xBB\xBF") == 0) i = 3;
        const size_t eol = mText.find('\n', i);
        std::string_view first = std::string_view(mText).substr(
            i, eol == std::string::npos ? std::string::npos : eol - i);
        if (!first.empty() && first.back() == '\r') first.remove_suffix(1);
        const std::string shown(first.substr(0, 40));
        auto bad = [&](const std::string& why) {
            fail(1, "not a VRML97 file: the first line is '" + shown + "'; " + why);
        };
        if (first.compare(0, 5, "#VRML") != 0) {
            if (first.compare(0, 4, "#X3D") == 0)
                bad("X3D is not read (export VRML97 / VRML 2.0 instead)");
            bad("a VRML97 file starts with '#VRML V2.0 utf8'");
        }
        std::string_view rest = first.substr(5);
        if (rest.empty() || (rest[0] != ' ' && rest[0] != '\t'))
            bad("it must start with '#VRML V2.0 utf8'");
        while (!rest.empty() && (rest[0] == ' ' || rest[0] == '\t'))
            rest.remove_prefix(1);
        if (rest.compare(0, 4, "V1.0") == 0)
            bad("VRML 1.0 is not read (export VRML97 / VRML 2.0 instead)");
        if (rest.compare(0, 4, "V2.0") != 0) bad("it must start with '#VRML V2.0 utf8'");
        rest.remove_prefix(4);
        if (rest.empty() || (rest[0] != ' ' && rest[0] != '\t'))
            bad("it must start with '#VRML V2.0 utf8'");
        while (!rest.empty() && (rest[0] == ' ' || rest[0] == '\t'))
            rest.remove_prefix(1);
        if (rest.compare(0, 4, "utf8") != 0) bad("the encoding must be utf8");
        return eol == std::string::npos ? mText.size() : eol + 1;
    }

    const std::string& mText;
    const std::string& mPath;
    size_t mPos = 0, mLine = 2;
};

struct ProtoField {
    Value defaultValue;
};

struct Proto {
    std::string name;
    std::map<std::string, ProtoField> interface;
    Lexer::State bodyBegin{0, 0}; ///< where the body starts, inside its braces
    size_t bodyEnd = 0;           ///< offset of its closing brace
    bool external = false;
};

/// IS bindings of one PROTO instance.
struct Bindings {
    std::map<std::string, Value> values;
};

class Parser {
public:
    Parser(Lexer& lexer, const std::string& path) : mLex(lexer), mPath(path) {}

    std::vector<NodePtr> parseFile() {
        std::vector<NodePtr> out;
        Scope scope;
        parseStatements(scope, SIZE_MAX, nullptr, &out, 0);
        return out;
    }

private:
    struct Scope {
        std::map<std::string, NodePtr> defs;
        std::map<std::string, std::shared_ptr<Proto>> protos;
    };

    [[noreturn]] void fail(size_t line, const std::string& what) const {
        throw InputError("read mesh: " + mPath + ": line " + std::to_string(line) + ": " + what);
    }
    [[noreturn]] void failAt(const Token& t, const std::string& what) const {
        fail(t.line, what + (t.kind == Kind::End ? " at the end of the file"
                                                 : ", found '" + std::string(t.text) + "'"));
    }

    /// The token `ahead` places on (0 or 1), lexed on demand.
    const Token& peek(size_t ahead = 0) {
        while (mCount <= ahead)
            mAhead[mCount++] = mLex.lex();
        return mAhead[ahead];
    }
    Token next() {
        peek();
        const Token t = mAhead[0];
        mAhead[0] = mAhead[1];
        --mCount;
        return t;
    }
    void expect(Kind k, const char* what) {
        if (peek().kind != k) failAt(peek(), std::string("expected ") + what);
        next();
    }
    std::string word(const char* what) {
        if (peek().kind != Kind::Word) failAt(peek(), std::string("expected ") + what);
        return std::string(next().text);
    }

    double number(const Token& t) const {
        std::string_view s = t.text;
        double v = 0.0;
        bool ok = false;
        if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
            uint64_t u = 0;
            const auto [end, ec] = std::from_chars(s.data() + 2, s.data() + s.size(), u, 16);
            ok = ec == std::errc() && end == s.data() + s.size();
            v = double(u);
        } else {
            if (!s.empty() && s[0] == '+') s.remove_prefix(1);
            const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
            ok = ec == std::errc() && end == s.data() + s.size();
            if (ec == std::errc::result_out_of_range)
                fail(t.line, "the number '" + std::string(t.text) + "' is out of range");
        }
        if (!ok) fail(t.line, "'" + std::string(t.text) + "' is not a number");
        if (!std::isfinite(v))
            fail(t.line, "the number '" + std::string(t.text) + "' is not finite");
        return v;
    }

    static std::string unquote(std::string_view quoted) {
        std::string out;
        for (size_t i = 1; i + 1 < quoted.size(); ++i) {
            if (quoted[i] == '\\' && i + 2 < quoted.size()) ++i;
            out += quoted[i];
        }
        return out;
    }

    /// Statements until the byte offset `end` (exclusive): nodes, PROTO, EXTERNPROTO, ROUTE.
    void parseStatements(Scope& scope, size_t end, const Bindings* bindings,
                         std::vector<NodePtr>* out, int depth) {
        while (peek().kind != Kind::End && mLex.offset(peek()) < end) {
            const Token& t = peek();
            if (t.kind != Kind::Word) failAt(t, "expected a node, PROTO or ROUTE");
            if (t.text == "PROTO" || t.text == "EXTERNPROTO") {
                const bool external = t.text == "EXTERNPROTO";
                next();
                parseProto(scope, external, depth);
            } else if (t.text == "ROUTE") {
                next();
                skipRoute();
            } else {
                NodePtr n = parseNode(scope, bindings, depth);
                if (n && out) out->push_back(n);
            }
        }
    }

    /// After the word ROUTE: "node.eventOut TO node.eventIn" (animation; nothing to print).
    void skipRoute() {
        word("the ROUTE's source");
        const size_t line = peek().line;
        if (word("TO") != "TO") fail(line, "expected TO in the ROUTE");
        word("the ROUTE's destination");
    }

    /// After the word PROTO or EXTERNPROTO.
    void parseProto(Scope& scope, bool external, int depth) {
        const size_t line = peek().line;
        auto proto = std::make_shared<Proto>();
        proto->name = word("the PROTO's name");
        proto->external = external;
        expect(Kind::LBracket, "[ to open the PROTO's interface");
        while (peek().kind != Kind::RBracket) {
            const std::string kind = word("field, exposedField, eventIn or eventOut");
            if (kind != "field" && kind != "exposedField" && kind != "eventIn" &&
                kind != "eventOut")
                fail(peek().line, "'" + kind +
                                      "' in a PROTO interface; expected field, "
                                      "exposedField, eventIn or eventOut");
            word("a field type");
            const std::string name = word("a field name");
            ProtoField f;
            if (!external && (kind == "field" || kind == "exposedField"))
                f.defaultValue = parseValue(scope, nullptr, depth + 1);
            proto->interface[name] = std::move(f);
        }
        expect(Kind::RBracket, "]");
        if (external) {
            // EXTERNPROTO: its url (a string or a list of them); instances are ignored.
            Scope none;
            parseValue(none, nullptr, depth + 1);
        } else {
            expect(Kind::LBrace, "{ to open the PROTO's body");
            proto->bodyBegin = {mLex.offset(peek()), peek().line};
            int level = 1;
            while (level > 0) {
                const Token t = next();
                if (t.kind == Kind::End) fail(line, "the PROTO " + proto->name + " never closes");
                if (t.kind == Kind::LBrace) ++level;
                if (t.kind == Kind::RBrace) --level;
                if (level == 0) proto->bodyEnd = mLex.offset(t);
            }
        }
        scope.protos[proto->name] = proto;
    }

    NodePtr parseNode(Scope& scope, const Bindings* bindings, int depth) {
        if (depth > kMaxDepth) fail(peek().line, "nodes nest deeper than 256 levels");
        const Token& t = peek();
        if (t.kind != Kind::Word) failAt(t, "expected a node");
        if (t.text == "NULL") {
            next();
            return nullptr;
        }
        if (t.text == "USE") {
            next();
            const size_t line = peek().line;
            const std::string name = word("the name after USE");
            const auto it = scope.defs.find(name);
            if (it == scope.defs.end())
                fail(line, "USE " + name + ": no node was DEFined with that name before");
            if (it->second->underConstruction)
                fail(line, "USE " + name + " inside the definition of " + name +
                               " would make the scene contain itself (a cyclic USE)");
            return it->second;
        }
        std::string def;
        if (t.text == "DEF") {
            next();
            def = word("the name after DEF");
        }
        const size_t line = peek().line;
        const std::string type = word("a node type");
        auto node = std::make_shared<Node>();
        node->def = def;
        node->file = mPath;
        node->line = line;
        node->underConstruction = true;
        // The name is bound before the body, so that a USE inside it is seen as the cycle it is.
        if (!def.empty()) scope.defs[def] = node;

        const auto proto = scope.protos.find(type);
        if (proto != scope.protos.end()) {
            instantiate(*proto->second, node, scope, bindings, depth);
        } else {
            if (!isVrml97NodeType(type))
                fail(line, "unknown node type '" + type +
                               "' (not VRML97 and no PROTO of that "
                               "name is declared before it)");
            node->type = type;
            parseFields(*node, scope, bindings, depth);
        }
        node->underConstruction = false;
        if (!def.empty()) scope.defs[def] = node;
        return node;
    }

    void parseFields(Node& node, Scope& scope, const Bindings* bindings, int depth) {
        expect(Kind::LBrace, ("{ after " + node.type).c_str());
        while (peek().kind != Kind::RBrace) {
            const Token& t = peek();
            if (t.kind != Kind::Word) failAt(t, "expected a field name in " + node.type);
            std::string name(next().text);
            if (name == "ROUTE") {
                skipRoute();
                continue;
            }
            if (name == "PROTO" || name == "EXTERNPROTO") {
                parseProto(scope, name == "EXTERNPROTO", depth);
                continue;
            }
            if (name == "field" || name == "exposedField" || name == "eventIn" ||
                name == "eventOut") {
                // A Script's interface declaration.
                word("a field type");
                const std::string declared = word("a field name");
                if (name == "field" || name == "exposedField") {
                    if (peek().kind == Kind::Word && peek().text == "IS") {
                        next();
                        word("the PROTO field after IS");
                    } else {
                        node.fields[declared] = parseValue(scope, bindings, depth + 1);
                    }
                } else if (peek().kind == Kind::Word && peek().text == "IS") {
                    next();
                    word("the PROTO field after IS");
                }
                continue;
            }
            if (peek().kind == Kind::Word && peek().text == "IS") {
                next();
                const size_t line = peek().line;
                const std::string from = word("the PROTO field after IS");
                if (!bindings) fail(line, "IS " + from + " outside a PROTO body");
                const auto it = bindings->values.find(from);
                if (it == bindings->values.end())
                    fail(line, "IS " + from + ": the PROTO has no field of that name");
                node.fields[name] = it->second;
                continue;
            }
            node.fields[name] = parseValue(scope, bindings, depth + 1);
        }
        expect(Kind::RBrace, "}");
    }

    /// A field value of any type (see Value).
    Value parseValue(Scope& scope, const Bindings* bindings, int depth) {
        Value v;
        v.line = peek().line;
        const Token& t = peek();
        auto scalar = [&](const Token& s) {
            if (s.kind == Kind::Number) {
                v.numbers.push_back(number(s));
            } else if (s.kind == Kind::String) {
                v.strings.push_back(unquote(s.text));
            } else if (s.text == "TRUE" || s.text == "FALSE") {
                v.bools.push_back(s.text == "TRUE");
            } else {
                failAt(s, "expected a number, string, TRUE or FALSE");
            }
        };
        auto isNodeStart = [&]() {
            const Token& a = peek();
            if (a.kind != Kind::Word) return false;
            if (a.text == "DEF" || a.text == "USE" || a.text == "NULL") return true;
            return peek(1).kind == Kind::LBrace;
        };
        if (t.kind == Kind::LBracket) {
            next();
            while (peek().kind != Kind::RBracket) {
                if (peek().kind == Kind::End) failAt(peek(), "expected ] to close the list");
                if (peek().kind == Kind::Word && peek().text == "ROUTE") {
                    next();
                    skipRoute();
                } else if (isNodeStart()) {
                    if (NodePtr n = parseNode(scope, bindings, depth + 1)) v.nodes.push_back(n);
                } else {
                    scalar(next());
                }
            }
            next();
        } else if (isNodeStart()) {
            if (NodePtr n = parseNode(scope, bindings, depth + 1)) v.nodes.push_back(n);
        } else if (t.kind == Kind::Number) {
            while (peek().kind == Kind::Number)
                v.numbers.push_back(number(next()));
        } else {
            scalar(next());
        }
        return v;
    }

    void instantiate(const Proto& proto, const NodePtr& node, Scope& scope, const Bindings* outer,
                     int depth) {
        Bindings b;
        for (const auto& [name, f] : proto.interface)
            b.values[name] = f.defaultValue;
        // The instance's field values, in the caller's scope.
        expect(Kind::LBrace, ("{ after " + proto.name).c_str());
        while (peek().kind != Kind::RBrace) {
            const size_t line = peek().line;
            const std::string name = word(("a field of " + proto.name).c_str());
            if (!proto.interface.count(name))
                fail(line, proto.name + " has no field '" + name + "'");
            if (peek().kind == Kind::Word && peek().text == "IS") {
                next();
                const std::string from = word("the PROTO field after IS");
                if (!outer || !outer->values.count(from))
                    fail(line, "IS " + from + ": no such field of the enclosing PROTO");
                b.values[name] = outer->values.at(from);
            } else {
                b.values[name] = parseValue(scope, outer, depth + 1);
            }
        }
        expect(Kind::RBrace, "}");
        if (proto.external) {
            node->type = "WorldInfo"; // an EXTERNPROTO's node is not read: nothing to print
            return;
        }
        // The body, with its own DEF names; its first node is the instance.
        const Lexer::State resume = mLex.state();
        const Token ahead[2] = {mAhead[0], mAhead[1]};
        const size_t count = mCount;
        mLex.seek(proto.bodyBegin);
        mCount = 0;
        Scope inner;
        inner.protos = scope.protos;
        std::vector<NodePtr> body;
        if (++mInstances > 100000) fail(node->line, "more than 100000 PROTO instances");
        parseStatements(inner, proto.bodyEnd, &b, &body, depth + 1);
        mLex.seek(resume);
        mAhead[0] = ahead[0];
        mAhead[1] = ahead[1];
        mCount = count;
        if (body.empty()) fail(node->line, "the PROTO " + proto.name + " has no node in its body");
        const Node& first = *body.front();
        node->type = first.type;
        node->fields = first.fields;
    }

    Lexer& mLex;
    const std::string& mPath;
    Token mAhead[2] = {{Kind::End, {}, 0}, {Kind::End, {}, 0}};
    size_t mCount = 0;
    size_t mInstances = 0;
};

} // namespace

bool isVrml97NodeType(const std::string& type) {
    static const std::set<std::string> kTypes = {"Anchor",
                                                 "Appearance",
                                                 "AudioClip",
                                                 "Background",
                                                 "Billboard",
                                                 "Box",
                                                 "Collision",
                                                 "Color",
                                                 "ColorInterpolator",
                                                 "Cone",
                                                 "Coordinate",
                                                 "CoordinateInterpolator",
                                                 "Cylinder",
                                                 "CylinderSensor",
                                                 "DirectionalLight",
                                                 "ElevationGrid",
                                                 "Extrusion",
                                                 "Fog",
                                                 "FontStyle",
                                                 "Group",
                                                 "ImageTexture",
                                                 "IndexedFaceSet",
                                                 "IndexedLineSet",
                                                 "Inline",
                                                 "LOD",
                                                 "Material",
                                                 "MovieTexture",
                                                 "NavigationInfo",
                                                 "Normal",
                                                 "NormalInterpolator",
                                                 "OrientationInterpolator",
                                                 "PixelTexture",
                                                 "PlaneSensor",
                                                 "PointLight",
                                                 "PointSet",
                                                 "PositionInterpolator",
                                                 "ProximitySensor",
                                                 "ScalarInterpolator",
                                                 "Script",
                                                 "Shape",
                                                 "Sound",
                                                 "Sphere",
                                                 "SphereSensor",
                                                 "SpotLight",
                                                 "Switch",
                                                 "Text",
                                                 "TextureCoordinate",
                                                 "TextureTransform",
                                                 "TimeSensor",
                                                 "TouchSensor",
                                                 "Transform",
                                                 "Viewpoint",
                                                 "VisibilitySensor",
                                                 "WorldInfo"};
    return kTypes.count(type) != 0;
}

std::vector<NodePtr> parseVrml(const std::string& text, const std::string& path) {
    Lexer lexer(text, path);
    Parser parser(lexer, path);
    return parser.parseFile();
}

} // namespace vrml
} // namespace metamer
