// Bounds-checked reading of glTF accessors for the "gltf" reader.
//
// tinygltf parses the JSON and loads the buffers, but it does not check that an accessor's
// elements lie inside its bufferView and buffer. Every byte range is checked here before it is
// read, so a broken file gives an InputError, never a read past the end of a buffer.
#pragma once

#include "TinyGltf.h"

#include <cstddef>
#include <string>
#include <vector>

namespace metamer {
namespace gltf {

/// How integer components become numbers.
enum class Normalize {
    AsDeclared, ///< as the accessor's "normalized" flag says
    Always,     ///< unsigned → 0..1, signed → -1..1 (colours, which glTF requires normalised)
};

/// An accessor decoded into doubles: count elements of `components` numbers each.
struct AccessorValues {
    size_t count = 0;
    int components = 0;
    std::vector<double> values; ///< count × components, element-major

    double at(size_t element, int component) const {
        return values[element * size_t(components) + size_t(component)];
    }
};

/// Reads accessor `index` (dense part and sparse substitutions), checking every byte range
/// against its bufferView and buffer. `where` starts messages ("read mesh: a.glb: "), `what`
/// names the use ("POSITION of mesh 'Box' primitive 0"). Throws InputError.
AccessorValues readAccessor(const tinygltf::Model& model, int index, const std::string& where,
                            const std::string& what, Normalize normalize);

/// The accessor, or InputError if `index` is out of range.
const tinygltf::Accessor& accessorAt(const tinygltf::Model& model, int index,
                                     const std::string& where, const std::string& what);

/// The bytes of bufferView `index`, checked against its buffer; throws InputError.
const unsigned char* bufferViewBytes(const tinygltf::Model& model, int index,
                                     const std::string& where, const std::string& what,
                                     size_t* length);

/// "SCALAR", "VEC3", ... for messages.
std::string accessorTypeName(int type);
/// "float", "unsigned byte", ... for messages.
std::string componentTypeName(int componentType);

} // namespace gltf
} // namespace metamer
