/// @file SurfaceVolume.h
/// @brief surface.vdb: the voxelizer's output and the distance stage's input (docs/design.md
/// §"Files between the stages").
///
/// Grids, all sharing one anisotropic linear transform (index (0,0,0) is the voxel at the print's
/// minimum corner; world units are mm; a voxel's centre is origin + (i + 0.5) * voxelSize):
///  - `object`  Int32, the owner's ID on every owned voxel (interior as tiles), background 0;
///  - `surface` Bool, true on surface voxels: owned voxels with a face neighbour that lies
///              geometrically outside the owner's solid (one voxel thick, 6-separating);
///  - `color`   Vec3s, sRGB 0..1 on surface voxels;
///  - `alpha`   Float, translucency 0..1 on surface voxels;
///  - `solid.<ID>` Bool, for each object whose solid is partly owned by higher-priority objects:
///              true on every voxel geometrically inside that object's solid (interior as tiles).
///              The distance stage needs it to keep tracks by geometric membership; for an
///              object without such a grid, solid = owned voxels.
///  - `tone_c`, `tone_m`, `tone_y`, `tone_k`, `tone_gamma` Float, optional (all five or none):
///              tonal values CMYKγ 0..1 on surface voxels, written by `metamer separate` or by
///              voxelize for objects with raw `cmykg` tones; later stages then skip the profile.
/// File metadata (all prefixed "metamer:"): format ("surface"), version, command_line,
/// voxel_size_mm, origin_mm, dims, objects (JSON array of ObjectInfo: id, name, priority,
/// source, owned_voxels, surface_voxels, solid_grid, boundary_shared).
#pragma once

#include <openvdb/openvdb.h>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace metamer {

/// One printed object.
struct ObjectInfo {
    int32_t id = 0; ///< 1, 2, ... (0 is empty)
    std::string name;
    int priority = 0;   ///< higher wins where solids overlap
    std::string source; ///< mesh file (and part)
    uint64_t ownedVoxels = 0;
    uint64_t surfaceVoxels = 0;
    bool hasSolidGrid = false; ///< whether a solid.<id> grid is stored
    /// Part of the solid's boundary layer (its voxels with a face neighbour outside the solid)
    /// is owned by higher-priority objects, so that stretch of the boundary has no surface
    /// voxels of this object. Distances by tracks restricted to the solid are then not provably
    /// exact (docs/design.md §"Exactness of the distance" needs the boundary to be this object's
    /// surface).
    bool boundaryShared = false;
};

/// The surface voxels' RGBA kept by 8³ leaf instead of as the color and alpha grids: about
/// 18 B per surface voxel, where the two grids' leaves hold 14 B for each of the 512 voxels
/// of every leaf the thin surface touches (~200 B per surface voxel). `metamer print`, which
/// writes no surface.vdb, voxelizes into it (VoxelizeSettings::compact); the slice stream
/// reads the payloads' RGBA from it. The values are the floats the grids would hold.
struct SurfaceRgba {
    struct Leaf {
        openvdb::Coord origin;          ///< multiple of 8 in x, y, z
        std::array<uint64_t, 8> mask{}; ///< surface voxels by leaf offset (x·64 + y·8 + z)
        uint64_t first = 0;             ///< index of the leaf's first value in `values`
        size_t count() const {
            size_t n = 0;
            for (uint64_t w : mask)
                n += size_t(__builtin_popcountll(w));
            return n;
        }
    };
    std::vector<Leaf> leaves;      ///< sorted by origin (z, then y, then x) once finish()ed
    std::vector<glm::vec4> values; ///< by leaf, then by ascending leaf offset

    /// Appends a leaf: rgba holds its surface voxels' values in ascending offset order.
    void add(const openvdb::Coord& origin, const std::array<uint64_t, 8>& mask,
             const glm::vec4* rgba, size_t count);
    /// Sorts the leaves for find(); call once after the last add().
    void finish();
    /// The RGBA of the surface voxel ijk, or nullptr if ijk is not one. hint: the leaf index
    /// of the previous lookup (start with 0; lookups in that leaf or the next skip the
    /// search); updated.
    const glm::vec4* find(const openvdb::Coord& ijk, size_t& hint) const;
    /// find() for a voxel that must be a surface voxel (the voxelizer fills the table for
    /// every one, and no file holds a table): throws Error (an internal error) if it is not.
    const glm::vec4& at(const openvdb::Coord& ijk, size_t& hint) const;
};

/// The object grid's owners as runs along z per (x, y) column, instead of the grid's 2 KB
/// leaves along every boundary (`metamer print`, VoxelizeSettings::compact): column
/// c = y·W + x holds runs [columnStart[c], columnStart[c + 1]), ascending and disjoint.
struct OwnerRuns {
    struct Run {
        int32_t z0, z1; ///< slices [z0, z1)
        int32_t id;     ///< object ID, > 0
    };
    int32_t width = 0;
    std::vector<uint32_t> columnStart; ///< W·H + 1
    std::vector<Run> runs;

    /// The owner of voxel (x, y, z), 0 where no object owns it.
    int32_t at(int32_t x, int32_t y, int32_t z) const {
        const size_t c = size_t(y) * size_t(width) + size_t(x);
        const Run* lo = runs.data() + columnStart[c];
        const Run* hi = runs.data() + columnStart[c + 1];
        while (lo < hi) { // the first run ending after z
            const Run* mid = lo + (hi - lo) / 2;
            if (mid->z1 <= z)
                lo = mid + 1;
            else
                hi = mid;
        }
        return lo != runs.data() + columnStart[c + 1] && lo->z0 <= z ? lo->id : 0;
    }
};

struct SurfaceVolume {
    glm::dvec3 voxelSize{0.0}; ///< mm
    glm::dvec3 originMm{0.0};  ///< minimum corner of voxel (0,0,0), mm
    glm::ivec3 dims{0};        ///< W, H, D voxels of the print's bounding box
    std::vector<ObjectInfo> objects;

    openvdb::math::Transform::Ptr transform;
    openvdb::Int32Grid::Ptr object;
    openvdb::BoolGrid::Ptr surface;
    openvdb::Vec3SGrid::Ptr color;
    openvdb::FloatGrid::Ptr alpha;
    std::vector<openvdb::BoolGrid::Ptr> solids; ///< named "solid.<id>"
    /// Optional tonal values (C, M, Y, K, γ), named kToneGridNames; all null or all set.
    std::array<openvdb::FloatGrid::Ptr, 5> tone;
    bool hasTone() const { return tone[0] != nullptr; }
    /// Set instead of the color, alpha and object voxels (those grids are then empty) when
    /// voxelized with VoxelizeSettings::compact; never written to or read from a file.
    std::shared_ptr<SurfaceRgba> surfaceRgba;
    std::shared_ptr<OwnerRuns> ownerRuns;
};

/// Names of the five tone grids, in the order C, M, Y, K, γ.
inline constexpr std::array<const char*, 5> kToneGridNames = {"tone_c", "tone_m", "tone_y",
                                                              "tone_k", "tone_gamma"};

/// The transform of a print grid: scale voxelSize, voxel centres at origin + (i + 0.5) * size.
openvdb::math::Transform::Ptr printTransform(const glm::dvec3& voxelSize,
                                             const glm::dvec3& originMm);

/// Writes surface.vdb atomically; the file's UUID is derived from its content so equal inputs
/// give equal bytes. commandLine is recorded in the metadata.
void writeSurfaceVolume(const std::string& path, const SurfaceVolume& volume,
                        const std::string& commandLine);

/// Reads a surface.vdb; throws InputError if the file is not one (missing grids, mismatched
/// transforms, missing metadata).
SurfaceVolume readSurfaceVolume(const std::string& path);

/// Reads a surface.vdb's metadata and the descriptors of its grids, but no voxels: the grids
/// of the result hold their names, types, transforms and metadata over empty trees (so
/// hasTone() and every check of readSurfaceVolume hold). Pair it with readSurfaceGrid to read
/// the grids one at a time, or a z range of one, in bounded memory.
/// @throw InputError as readSurfaceVolume.
SurfaceVolume readSurfaceVolumeLayout(const std::string& path);

/// Reads one grid of a surface.vdb. With delayLoad, only its topology: leaf values are read
/// from the memory-mapped file when first touched (OpenVDB's delayed loading, no private copy
/// of the file), so a caller that visits the grid a z slab at a time and steals the leaves it
/// is done with holds one slab of values, not the grid.
/// @throw InputError if the file or the grid cannot be read.
openvdb::GridBase::Ptr readSurfaceGrid(const std::string& path, const std::string& name,
                                       bool delayLoad = false);

/// Makes the content-derived UUID of an OpenVDB file written by openvdb::io::File (in place).
void makeVdbUuidDeterministic(const std::string& path);

} // namespace metamer
