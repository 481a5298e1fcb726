/// @file SurfaceShader.h
/// @brief Procedural surface shaders (the paper's GLSL examples, §6.2) as plugins: procedural
/// textures, beside the image textures of TextureSampler.h, so that the scene layer (io) can
/// check them when a scene is read.
///
/// A shader rewrites the RGBA of surface voxels after the mesh colours are sampled. It is called
/// once per batch of surface voxels (never per voxel through a virtual call), may be called from
/// several threads at once on different batches, and must be a pure function of its inputs so
/// the output is deterministic.
#pragma once

#include <metamer/core/Registry.h>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>

namespace metamer {

/// One surface voxel as a shader sees it.
struct ShadeSample {
    glm::dvec3 positionMm; ///< voxel centre in mm (world)
    glm::dvec3 printCoord; ///< voxel centre in normalised print coordinates: 0..1 over the
                           ///< print's bounding box on each axis
    glm::vec4 rgba;        ///< in: the mesh's RGBA at the nearest surface point; out: shaded
};

class SurfaceShader {
public:
    virtual ~SurfaceShader() = default;
    /// Shades n samples in place.
    virtual void shade(ShadeSample* samples, size_t n) const = 0;
};

/// Factories take the shader's parameters (the scene's shader object without "type") and a
/// location string for messages ("scene.json: objects[0].shader"); they throw InputError for
/// unknown or ill-typed parameters.
using SurfaceShaderRegistry = Registry<SurfaceShader, const nlohmann::json&, const std::string&>;

} // namespace metamer
