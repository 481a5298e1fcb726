/// @file Mesh.h
/// @brief The triangle mesh every reader produces and the voxelizer consumes.
///
/// A reader turns one file into one or more MeshParts (glTF primitives, OBJ groups are merged
/// into one part per file unless the format has a natural part structure). Coordinates are in
/// the file's own units with every transform of the file (glTF node hierarchy) already applied;
/// the scene layer scales them to millimetres.
///
/// Colour model (RGB is sRGB 0..1, A is translucency 0..1, never premultiplied):
///   product(face, barycentric) = material.baseColor
///                              * texture(material.texture, uv)   (if the face has texcoords)
///                              * vertex colour (interpolated)    (if the mesh has them)
///                              * face colour                     (if the mesh has them)
///   rgba = product with its A replaced by the material's alphaMode (Material::AlphaMode),
///          per point, so per texel for textured faces; RGB is never changed by it.
/// A missing attribute contributes (1,1,1,1); a face without a material keeps the product.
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
    std::string path; ///< resolved absolute or cwd-relative path
    TextureWrap wrapS = TextureWrap::Repeat;
    TextureWrap wrapT = TextureWrap::Repeat;
    bool flipV = false; ///< true when v = 0 is the image's top row
};

/// A surface material: a constant colour times an optional texture, and what the colour
/// model's product does to A.
struct Material {
    /// What A becomes after the product material × texture × vertex × face colour. Applied per
    /// point (per texel), because a reader cannot fold it into one factor: glTF compares the
    /// whole product with the cutoff, and OPAQUE must ignore a texture's alpha channel too.
    enum class AlphaMode {
        /// A is the product as given (glTF BLEND, OBJ, PLY).
        Keep,
        /// A = 1 after the product (glTF OPAQUE: glTF ignores alpha altogether).
        Opaque,
        /// A = 1 where the product's A >= alphaCutoff; below it the product's A is kept (glTF
        /// MASK). glTF draws nothing below the cutoff, but a printed object cannot leave its
        /// surface out, so a cut-out keeps its translucency as a cue rather than turning opaque.
        Mask,
    };

    std::string name;
    glm::vec4 baseColor{1.0f};             ///< sRGB RGB 0..1, A translucency 0..1
    int texture = -1;                      ///< index into MeshPart::textures, -1 for none
    AlphaMode alphaMode = AlphaMode::Keep; ///< applied to A after the whole product
    float alphaCutoff = 0.5f;              ///< Mask only: A 0..1 at and above which A = 1
};

/// A triangle mesh with optional colour attributes.
struct MeshPart {
    std::string name;       ///< group / node / mesh name, may be empty
    std::string sourceFile; ///< the file it came from, for messages

    std::vector<glm::dvec3> positions; ///< vertex positions, file units, transforms applied
    std::vector<glm::uvec3> triangles; ///< indices into positions, counter-clockwise outward

    std::vector<glm::vec4> vertexColors;    ///< per position, or empty
    std::vector<glm::vec4> faceColors;      ///< per triangle, or empty
    std::vector<glm::vec2> cornerTexcoords; ///< 3 per triangle (u,v), or empty
    std::vector<int32_t> faceMaterial; ///< per triangle index into materials (-1 none), or empty
    std::vector<Material> materials;
    std::vector<TextureRef> textures;
};

} // namespace metamer
