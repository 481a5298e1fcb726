/// @file Voxelize.h
/// @brief Meshes with RGBA → a sparse surface volume (docs/design.md §"Voxelization").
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

#include <metamer/core/Error.h>

#include <metamer/io/Mesh.h>
#include <metamer/io/SurfaceShader.h>
#include <metamer/io/SurfaceVolume.h>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace metamer {

class TextureSampler;
class SliceFrontier;

/// A job refused because it needs more memory than it may use: `voxel` is a voxel size (mm)
/// at which it would fit, for the tool to offer as its remedy.
class MemoryLimitError : public InputError {
public:
    MemoryLimitError(const std::string& message, glm::dvec3 voxel)
        : InputError(message), voxel(voxel) {}
    glm::dvec3 voxel;
};

/// One object to voxelize: a mesh in mm (world coordinates) and how to colour it.
struct VoxelizeObject {
    std::string name;
    std::string source;                          ///< file (and part) it came from, for messages
    int priority = 0;                            ///< higher wins where solids overlap
    MeshPart mesh;                               ///< positions in mm
    std::optional<glm::vec4> rgba;               ///< replaces the mesh's colours
    std::optional<float> alpha;                  ///< replaces A (after rgba)
    std::shared_ptr<const SurfaceShader> shader; ///< applied last, may be null
    /// Raw tonal values C, M, Y, K, γ (0..1) for every surface voxel (scene key "cmykg").
    std::optional<std::array<float, 5>> cmykg;
};

/// Value of the tone grids where a surface voxel has no tonal values yet (background and
/// inactive): `metamer separate` fills exactly those voxels and keeps the active ones.
inline constexpr float kNoTone = -1.0f;

/// The J750's voxel: 600 × 300 dpi, 27 µm layers (docs/design.md §"Conventions").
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
    /// Per object (index = ID − 1): its share of estimatedSurfaceVoxels, and the slices its
    /// mesh spans (first, one past the last; from its vertices' z).
    std::vector<double> objectSurfaceVoxels;
    std::vector<std::pair<double, double>> objectSlices;
    /// Per object: the z-columns its mesh's bounding box covers (0 without vertices).
    std::vector<double> objectColumns;
    double meshBytes = 0; ///< the meshes and their triangles' records
};

/// Computes the grid and the memory estimate; throws InputError if the work cannot fit
/// (saying what voxel size would).
VoxelizePlan planVoxelization(const std::vector<VoxelizeObject>& objects,
                              const VoxelizeSettings& settings);

/// The part of a voxelization that does not depend on which slices are made: the repaired
/// meshes' inside/outside per z-column, the priority order, the nearest-triangle search
/// structures and colour sources, and the whole print's ownership geometry (which objects get
/// a solid grid or share their boundary, how many voxels each owns and has on its surface),
/// found from the column runs alone. Memory: the meshes and their column crossings, not the
/// surface voxels. It keeps a pointer to the objects, which must outlive it.
class VoxelizePrelude {
public:
    VoxelizePrelude();
    ~VoxelizePrelude();
    VoxelizePrelude(const VoxelizePrelude&) = delete;
    VoxelizePrelude& operator=(const VoxelizePrelude&) = delete;

    const VoxelizePlan& plan() const;
    /// The whole print's object table (IDs 1..n), as voxelize() gives it.
    const std::vector<ObjectInfo>& objects() const;
    /// Slices [first, second) that object `index` (its ID − 1) owns voxels in; first ≥ second
    /// if it owns none.
    std::pair<int32_t, int32_t> ownedSlices(size_t index) const;

    struct Impl;

private:
    std::unique_ptr<Impl> mImpl;
    friend std::unique_ptr<VoxelizePrelude>
    prepareVoxelization(std::vector<VoxelizeObject>&, const VoxelizeSettings&, TextureSampler&);
    friend SurfaceVolume voxelizeSlices(const VoxelizePrelude&, int32_t, int32_t,
                                        const std::vector<char>&, SliceFrontier*);
};

/// Everything of voxelize() before the first surface voxel: repair, classification, priority,
/// ownership geometry, search structures. textures as for voxelize().
/// @throw InputError as planVoxelization.
std::unique_ptr<VoxelizePrelude> prepareVoxelization(std::vector<VoxelizeObject>& objects,
                                                     const VoxelizeSettings& settings,
                                                     TextureSampler& textures);

/// The surface voxels beyond a window that its slices need for exact nearest surface voxels
/// everywhere, not only near the surface (docs/banded-stream.md): for each object it names and
/// each column where that object has surface voxels outside the window, the nearest one below
/// the window and the nearest one at or above its end. The distance transform's first pass
/// along z sees, in every column, only the surface voxel nearest to the slice, and for a slice
/// of the window that is one of the window's or one of these two.
///
/// It also remembers, between windows that move up the print, the RGBA of such voxels (and of
/// the window's last surface voxel below nextZ0 in each column), so that a voxel beyond many
/// windows is coloured once, not once per window. The memory is O(columns the objects cover).
/// Results never depend on what it remembers: a voxel's RGBA depends on the voxel alone.
class SliceFrontier {
public:
    /// objects: by ID − 1, nonzero for the objects to cover (they must also be included).
    explicit SliceFrontier(std::vector<char> objects);
    ~SliceFrontier();
    SliceFrontier(const SliceFrontier&) = delete;
    SliceFrontier& operator=(const SliceFrontier&) = delete;

    /// Where the next window will start; what is remembered is chosen for it.
    int32_t nextZ0 = INT32_MAX;
    /// Surface voxels beyond the window in the last voxelizeSlices, and how many of them had
    /// their RGBA remembered (for the run report).
    uint64_t lastVoxels = 0, lastRemembered = 0;

    const std::vector<char>& objects() const { return mObjects; }
    struct Memo;
    Memo& memo() const { return *mMemo; }

private:
    std::vector<char> mObjects;
    std::unique_ptr<Memo> mMemo;
};

/// The surface volume of slices [z0, z1) only (clamped to the print), of the objects whose
/// entry in include (indexed by ID − 1) is nonzero, or of all when include is empty: the
/// surface voxels, their RGBA (and raw tones), the owner runs or object grid and the solid
/// grids of those objects in those slices, exactly as voxelize() has them there; nothing
/// elsewhere. The volume's dims, transform and object table are the whole print's. A caller
/// that needs every voxel of the slices [a, b) of some object and every surface voxel within
/// r slices of them asks for [a − r, b + r).
///
/// With a frontier, the volume also holds the frontier's voxels beyond [z0, z1) for the
/// objects it covers: surface voxels with their RGBA and one-voxel owner runs (no solid
/// voxels). A stream of slices [z0, z1) of this volume then gives those objects the exact
/// distance and nearest surface voxel that the whole volume gives, at every depth.
SurfaceVolume voxelizeSlices(const VoxelizePrelude& prelude, int32_t z0, int32_t z1,
                             const std::vector<char>& include = {},
                             SliceFrontier* frontier = nullptr);

/// The RGBA every surface voxel of obj gets whatever its mesh holds (a scene rgba, with its
/// alpha, and no shader), exactly as voxelize() stores it; nullopt where it depends on the
/// mesh or a shader.
std::optional<glm::vec4> uniformSurfaceRgba(const VoxelizeObject& obj);

/// Voxelizes objects (IDs 1..n in the given order). If any object has cmykg, the volume gets
/// the five tone grids (background kNoTone): active with the object's tones on the surface
/// voxels of every object with cmykg, inactive (kNoTone) on the surface voxels of the others,
/// which `metamer separate` then fills. textures must have every texture of every
/// object's mesh openable (missing textures are dealt with when meshes are read).
SurfaceVolume voxelize(std::vector<VoxelizeObject>& objects, const VoxelizeSettings& settings,
                       TextureSampler& textures);

} // namespace metamer
