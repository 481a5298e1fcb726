/// @file VrmlParser.h
/// @brief VRML97 (ISO/IEC 14772-1) classic encoding → a tree of generic nodes: DEF/USE resolved
/// (a USE shares the node), PROTOs instantiated (IS bound), comments, ROUTEs and Script
/// interfaces skipped. Field values are kept untyped (numbers, strings, booleans, nodes); the
/// reader checks names and counts where it interprets a node.
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace metamer {
namespace vrml {

struct Node;
using NodePtr = std::shared_ptr<Node>;

/// One field's value as written: a run of numbers, a string or a list of strings, booleans,
/// nodes (NULL gives an empty list).
struct Value {
    std::vector<double> numbers;
    std::vector<std::string> strings;
    std::vector<bool> bools;
    std::vector<NodePtr> nodes;
    size_t line = 0;
};

struct Node {
    std::string type; ///< the built-in node type (a PROTO instance has its body's first node's)
    std::string def;  ///< DEF name, or empty
    std::map<std::string, Value> fields;
    std::string file; ///< for messages
    size_t line = 0;
    bool underConstruction = false; ///< true while its fields are parsed (USE → cycle)

    const Value* field(const std::string& name) const {
        const auto it = fields.find(name);
        return it == fields.end() ? nullptr : &it->second;
    }
};

/// Parses a whole VRML97 file (already decompressed). Throws InputError "read mesh: FILE: line
/// N: what" for a missing or wrong header ("#VRML V2.0 utf8"), a token that does not fit, an
/// unknown node type, a USE of an undefined name or of a node inside its own definition (a
/// cycle), nesting deeper than 256 levels, or non-finite numbers. Returns the top-level nodes.
std::vector<NodePtr> parseVrml(const std::string& text, const std::string& path);

/// True for the 54 node types of VRML97.
bool isVrml97NodeType(const std::string& type);

} // namespace vrml
} // namespace metamer
