/// @file SurfaceColor.h
/// @brief Internal: the RGBA of a mesh at a point of one of its triangles (Mesh.h colour model).
#pragma once

#include <metamer/io/Mesh.h>
#include <metamer/io/TextureSampler.h>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <vector>

namespace metamer {
namespace detail {

class SurfaceColor {
public:
    /// Opens every texture of mesh in sampler (throws InputError naming mesh and texture).
    SurfaceColor(const MeshPart& mesh, TextureSampler& sampler);
    /// RGBA at barycentric weights w of triangle f: the Mesh.h product, clamped to 0..1, with
    /// the face material's alpha mode applied to A.
    glm::vec4 at(uint32_t f, const glm::dvec3& w) const;

private:
    const MeshPart& mMesh;
    const TextureSampler& mSampler;
    std::vector<int> mHandles; ///< sampler handle per mesh texture
};

} // namespace detail
} // namespace metamer
