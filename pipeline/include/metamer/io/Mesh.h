/// @file Mesh.h
/// @brief The triangle mesh every reader produces and the voxelizer consumes.
///
/// A reader turns one file into one or more MeshParts (glTF primitives, OBJ groups are merged
/// into one part per file unless the format has a natural part structure). Coordinates are in
/// the file's own units with every transform of the file (glTF node hierarchy) already applied;
/// the scene layer scales them to millimetres.
///
/// Colour model (RGB is sRGB 0..1, A is translucency 0..1, never premultiplied):
///   rgba(face, barycentric) = material.baseColor
///                           * texture(material.texture, uv)      (if the face has texcoords)
///                           * vertex colour (interpolated)       (if the mesh has them)
///                           * face colour                        (if the mesh has them)
/// A missing attribute contributes (1,1,1,1).
#pragma once

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace metamer {

/// How texture coordinates outside [0,1] are mapped (glTF sampler / OBJ default).
enum class TextureWrap { Repeat, ClampToEdge, MirroredRepeat };

/// One image a material samples its base colour from.
struct TextureRef {
    std::string path;                       ///< resolved absolute or cwd-relative path
    TextureWrap wrapS = TextureWrap::Repeat;
    TextureWrap wrapT = TextureWrap::Repeat;
    bool flipV = false;                     ///< true when v = 0 is the image's top row
};

/// A surface material: a constant colour times an optional texture.
struct Material {
    std::string name;
    glm::vec4 baseColor{1.0f};              ///< sRGB RGB 0..1, A translucency 0..1
    int texture = -1;                       ///< index into MeshPart::textures, -1 for none
};

/// A triangle mesh with optional colour attributes.
struct MeshPart {
    std::string name;                       ///< group / node / mesh name, may be empty
    std::string sourceFile;                 ///< the file it came from, for messages

    std::vector<glm::dvec3> positions;      ///< vertex positions, file units, transforms applied
    std::vector<glm::uvec3> triangles;      ///< indices into positions, counter-clockwise outward

    std::vector<glm::vec4> vertexColors;    ///< per position, or empty
    std::vector<glm::vec4> faceColors;      ///< per triangle, or empty
    std::vector<glm::vec2> cornerTexcoords; ///< 3 per triangle (u,v), or empty
    std::vector<int32_t> faceMaterial;      ///< per triangle index into materials (-1 none), or empty
    std::vector<Material> materials;
    std::vector<TextureRef> textures;
};

} // namespace metamer
