/// @file SliceStream.h
/// @brief The spine of the toolkit: the streaming slab reader and the multi-track distance
/// transform (paper §4.1, docs/design.md §"Multi-track distance").
///
/// From a surface volume, yields the print slice by slice in ascending z. For every owned voxel
/// of a slice: its owner, the exact Euclidean distance in mm (anisotropic voxels) to the nearest
/// surface voxel of its own object, and that surface voxel's index in the payload table (the
/// discrete Voronoi / feature transform). Later stages map payloads once per surface voxel and
/// look them up per voxel by index.
///
/// Memory: O(W·H) per slice plus O(N) for the per-column surface lists and the payload table
/// (N = surface voxels) — never O(W·H·D); about 30 B per column of W·H and 50 B per surface
/// voxel. Time: amortised O(1) per voxel for the nearest-z step, O(1) per voxel for the
/// separable transform; rows and columns run in parallel. The result is identical for any
/// thread count and for any z range (--slices A:B gives the same values as the same slices of
/// a full run).
///
/// Each object is its own track. An object whose solid boundary is all its own surface
/// (ObjectInfo::boundaryShared false) is transformed over its solid in the slice (solid.<ID>,
/// else its owned voxels) at O(1) per voxel. An object with a shared boundary is transformed
/// over its whole footprint's surface columns, which stays exact where the nearest surface
/// lies beyond the other object, at O(footprint) per slice it occupies. Where several surface
/// voxels are equally near, the payload is one of them, the same one on every run.
#pragma once

#include <metamer/io/SurfaceVolume.h>

#include <glm/vec4.hpp>

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace metamer {

/// Payload index of voxels that have none (empty voxels).
inline constexpr uint32_t kNoPayload = std::numeric_limits<uint32_t>::max();

/// One entry per surface voxel, in a fixed order (ascending z, then y, then x).
struct PayloadTable {
    std::vector<openvdb::Coord> voxel; ///< index coordinates of the surface voxel
    std::vector<int32_t> object;       ///< its object ID
    std::vector<glm::vec4> rgba;       ///< sRGB + translucency, 0..1
    /// Tonal values C, M, Y, K, γ (0..1) if the surface carries tone grids, else empty.
    std::vector<std::array<float, 5>> tone;
    size_t size() const { return voxel.size(); }
};

/// One z-slice of the print's bounding box, W × H voxels, x fastest: index = y * W + x.
struct Slice {
    int32_t z = 0;
    int32_t width = 0, height = 0;
    std::vector<int32_t> object;   ///< owner ID, 0 = empty
    std::vector<float> distance;   ///< mm to the nearest surface voxel of the owner; 0 if empty
    std::vector<uint32_t> payload; ///< index into the PayloadTable; kNoPayload if empty
};

/// A finished stream's per-slice working memory (its workers' planes), which a later stream of
/// the same W × H can take instead of allocating and touching new pages: SliceStream::
/// releaseBuffers, SliceStreamOptions::buffers. Opaque.
struct SliceStreamBuffers;

struct SliceStreamOptions {
    int32_t zBegin = 0;       ///< first slice
    int32_t zEnd = INT32_MAX; ///< one past the last slice (clamped to the depth)
    /// Fill the payload table's RGBA. metamer print turns a compact volume's SurfaceRgba into
    /// tones itself and keeps no RGBA column (16 B per surface voxel).
    bool payloadRgba = true;
    /// An earlier stream's working memory to reuse (from releaseBuffers; ignored unless it has
    /// this stream's width and height). The results do not depend on it.
    std::shared_ptr<SliceStreamBuffers> buffers;
};

/// Pulls slices in ascending z. Not thread-safe itself; it parallelises internally.
class SliceStream {
public:
    /// Builds the per-column surface lists and the payload table (the whole surface pass,
    /// which must precede the first slice because a nearest surface voxel may lie above it).
    /// The stream keeps no grid: the object and solid.<ID> grids become per-slice lists of
    /// changed columns (O(surface) memory), so the volume may be released after construction.
    /// @throw InputError if a grid is missing, a surface voxel lies outside the bounding box or
    /// belongs to no object of the table, an object lacks the solid grid its entry promises,
    /// or the z range selects no slice (zBegin < 0 or zBegin ≥ min(zEnd, depth)).
    SliceStream(const SurfaceVolume& volume, const SliceStreamOptions& options = {});

    /// The same stream read from a surface.vdb file in bounded memory: one grid at a time
    /// (surface and object for the surface pass, then each solid.<ID>, then the payloads'
    /// color, alpha and tone grids); none of them is held afterwards. The result
    /// equals that of the in-memory constructor on readSurfaceVolume(surfacePath).
    /// @throw InputError as readSurfaceVolume and the in-memory constructor.
    explicit SliceStream(const std::string& surfacePath, const SliceStreamOptions& options = {});
    ~SliceStream();
    SliceStream(const SliceStream&) = delete;
    SliceStream& operator=(const SliceStream&) = delete;

    const PayloadTable& payloads() const;
    /// The volume's layout: voxel size, origin, dims, objects, transform; its grids are empty
    /// trees that only carry names, types and transforms (hasTone() holds).
    const SurfaceVolume& volume() const;
    /// Seconds the file constructor spent reading grids (decompression included); 0 in memory.
    double readSeconds() const;
    /// Bytes the stream holds (payload table, column lists, owner/solid changes, planes).
    size_t memoryBytes() const;
    int32_t zBegin() const;
    int32_t zEnd() const;

    /// metamer print's shortcut, before the first next(): for each object ID with an entry
    /// P ≠ kNoPayload in capPayloadOfId (indexed by ID; P one of the object's own payloads),
    /// distances below capMm stay exact, bit for bit, with the payload they had, and every
    /// voxel at capMm or farther from the object's surface gets the distance √float(capMm²)
    /// and payload P instead. The transform then only covers the stretches of rows and columns
    /// within capMm of the object's surface, which the halftoner needs exactly (below
    /// d_near); a caller that gives P only where every payload of the object halftones deep
    /// voxels alike (one γ) gets the same material slices as without the cap.
    /// P may also lie past the stream's own entries (≥ payloads().size()): an entry of the
    /// caller's table that stands for the object, for an object with no surface voxel in the
    /// stream's table.
    /// @throw Error if called after next(), or if P is one of the stream's own entries but not
    /// a surface voxel of its object; UsageError if capMm is not positive.
    void setDistanceCap(double capMm, const std::vector<uint32_t>& capPayloadOfId);

    /// Fills out with the next slice; returns false after the last one. out's buffers are
    /// reused between calls. An owned voxel of an object without any surface voxel gets an
    /// infinite distance and kNoPayload.
    /// @throw InputError if the slice holds an object ID that the object table lacks.
    bool next(Slice& out);

    /// Ends the stream (next() returns false from now on) and hands its per-slice working
    /// memory to a later stream through SliceStreamOptions::buffers.
    std::shared_ptr<SliceStreamBuffers> releaseBuffers();

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace metamer
