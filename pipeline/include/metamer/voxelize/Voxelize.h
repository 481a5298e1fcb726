/// @file Voxelize.h
/// @brief Meshes with RGBA → a sparse surface volume (DESIGN §5 "Voxelize").
///
/// For each object: inside/outside of every voxel centre by the nonzero winding rule along
/// z-columns (exact integer point-in-triangle tests with a top-left rule, so no column is
/// counted twice or missed at shared edges); ownership by priority; surface voxels = owned
/// voxels with a face neighbour outside the owner's solid; each surface voxel gets the RGBA of
/// the nearest point of its object's surface (texture × factor × vertex × face colour, then the
/// object's overrides, then its shader).
///
/// Memory is proportional to the surface: the z-crossings of the columns a surface covers, the
/// surface voxels, and the interior as tiles — never to the bounding-box volume.
#pragma once

#include <metamer/io/Mesh.h>
#include <metamer/io/SurfaceVolume.h>
#include <metamer/io/SurfaceShader.h>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace metamer {

class TextureSampler;

/// One object to voxelize: a mesh in mm (world coordinates) and how to colour it.
struct VoxelizeObject {
    std::string name;
    std::string source;                       ///< file (and part) it came from, for messages
    int priority = 0;                         ///< higher wins where solids overlap
    MeshPart mesh;                            ///< positions in mm
    std::optional<glm::vec4> rgba;            ///< replaces the mesh's colours
    std::optional<float> alpha;               ///< replaces A (after rgba)
    std::shared_ptr<const SurfaceShader> shader; ///< applied last, may be null
    /// Raw tonal values C, M, Y, K, γ (0..1) for every surface voxel (scene key "cmykg").
    std::optional<std::array<float, 5>> cmykg;
};

/// Value of the tone grids where a surface voxel has no tonal values yet (background and
/// inactive): `metamer separate` fills exactly those voxels and keeps the active ones.
inline constexpr float kNoTone = -1.0f;

/// The J750's voxel: 600 × 300 dpi, 27 µm layers (DESIGN §4).
inline constexpr double kJ750VoxelMm[3] = {0.0423, 0.0847, 0.027};

struct VoxelizeSettings {
    glm::dvec3 voxelSize{kJ750VoxelMm[0], kJ750VoxelMm[1], kJ750VoxelMm[2]}; ///< mm
    /// Refuse work whose memory estimate exceeds this many bytes (0 = the machine's available
    /// memory × 0.8).
    uint64_t memoryLimitBytes = 0;
    /// Keep the surface RGBA in SurfaceVolume::surfaceRgba (~18 B per surface voxel) and the
    /// owners in SurfaceVolume::ownerRuns, and leave the color, alpha and object grids empty
    /// (~200 B per surface voxel, and 2 KB per 8³ leaf the object boundaries cross): for
    /// metamer print, which streams the volume and writes no surface.vdb. The values are the
    /// same.
    bool compact = false;
};

/// The plan of a voxelization: what will be allocated, known before any voxel is touched.
struct VoxelizePlan {
    glm::dvec3 originMm{0.0};
    glm::ivec3 dims{0};
    double boundingBoxVoxels = 0;
    double estimatedSurfaceVoxels = 0;
    double estimatedBytes = 0;
};

/// Computes the grid and the memory estimate; throws InputError if the work cannot fit
/// (saying what voxel size would).
VoxelizePlan planVoxelization(const std::vector<VoxelizeObject>& objects,
                              const VoxelizeSettings& settings);

/// Voxelizes objects (IDs 1..n in the given order). If any object has cmykg, the volume gets
/// the five tone grids (background kNoTone): active with the object's tones on the surface
/// voxels of every object with cmykg, inactive (kNoTone) on the surface voxels of the others,
/// which `metamer separate` then fills. textures must have every texture of every
/// object's mesh openable (missing textures are dealt with when meshes are read).
SurfaceVolume voxelize(std::vector<VoxelizeObject>& objects, const VoxelizeSettings& settings,
                       TextureSampler& textures);

} // namespace metamer
