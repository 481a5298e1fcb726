/// @file ColumnLists.h
/// @brief The surface pass of the slice stream (detail): the payload table and, per (x, y)
/// column and object, the ascending z of its surface voxels with their payload indices
/// (compressed sparse rows, O(N) memory for N surface voxels).
#pragma once

#include <metamer/io/SurfaceVolume.h>
#include <metamer/slab/SliceStream.h>

#include <cstdint>
#include <cstdlib>
#include <utility>
#include <vector>

namespace metamer {
namespace detail {

/// Column c = y·W + x holds groups [columnGroups[c], columnGroups[c + 1]), one per object with
/// surface voxels in that column, in ascending object ID; group g holds entries
/// [groupBegin[g], groupBegin[g + 1]) in ascending z.
struct ColumnLists {
    /// A column's surface voxels of one object: the one nearest the last slice asked for
    /// (its z and payload) and the next entry's z, so that the per-slice step reads one 16-byte
    /// record, in column order; where the pointer is (ColumnCursors::groupCursor) matters only
    /// to advance it. As built, every group's record is at its first entry.
    struct Group {
        int32_t object;   ///< object ID
        int32_t z;        ///< entryZ[cursor]
        int32_t zNext;    ///< entryZ[cursor + 1], or kFar past the last entry
        uint32_t payload; ///< entryPayload[cursor]
    };
    static constexpr int32_t kFar = INT32_MAX / 2;

    int32_t width = 0, height = 0;
    std::vector<uint32_t> columnGroups; ///< W·H + 1
    std::vector<Group> groups;
    std::vector<uint32_t> groupBegin;   ///< groups + 1
    std::vector<int32_t> entryZ;        ///< per surface voxel, grouped as above
    std::vector<uint32_t> entryPayload; ///< its index in the payload table

    /// The group of object id in column c, or UINT32_MAX.
    uint32_t findGroup(size_t c, int32_t id) const {
        for (uint32_t g = columnGroups[c], e = columnGroups[c + 1]; g < e; ++g)
            if (groups[g].object == id) return g;
        return UINT32_MAX;
    }
};

/// One reader's pointers into the lists: its own copy of the group records, so that readers
/// at different slices share nothing that changes.
struct ColumnCursors {
    const ColumnLists* lists = nullptr;
    std::vector<ColumnLists::Group> groups;
    std::vector<uint32_t> groupCursor; ///< per group: its entry nearest the last slice asked for

    /// At every group's first entry, as the lists were built.
    explicit ColumnCursors(const ColumnLists& l)
        : lists(&l), groups(l.groups), groupCursor(l.groupBegin.begin(), l.groupBegin.end() - 1) {}
    ColumnCursors() = default;

    /// Moves group g's pointer to the entry nearest slice zs (ties: the higher z) and returns
    /// it. zs must not decrease between calls for the same group. The pointer only moves up and
    /// the nearest entry for zs is the last minimiser of the unimodal |Z[k] − zs|, so the result
    /// depends on zs alone (not on which slices were asked for before) and the total work over
    /// all slices is at most the number of entries.
    const ColumnLists::Group& advance(uint32_t g, int32_t zs) {
        ColumnLists::Group& r = groups[g];
        if (std::abs(r.zNext - zs) <= std::abs(r.z - zs)) moveCursor(g, zs);
        return r;
    }

    /// The rare part of advance, out of line so that the per-voxel loops stay small.
    void moveCursor(uint32_t g, int32_t zs);
};

/// Builds the payload table's voxels and objects (ascending z, y, x; its RGBA and tones are
/// left for the fillPayload functions) and the column lists from the surface and object
/// trees of a W × H × D print, iterating the surface tree's leaves. Throws InputError for a
/// surface voxel outside the bounding box or not owned by a known object. slotOfId maps
/// object IDs to their index in the object table (−1: unknown).
void buildColumnLists(const glm::ivec3& dims, const openvdb::BoolTree& surface,
                      const openvdb::Int32Tree& object, const std::vector<int32_t>& slotOfId,
                      PayloadTable& payloads, ColumnLists& lists);
/// The same with the owners as column runs (a volume voxelized with VoxelizeSettings::compact).
void buildColumnLists(const glm::ivec3& dims, const openvdb::BoolTree& surface,
                      const OwnerRuns& object, const std::vector<int32_t>& slotOfId,
                      PayloadTable& payloads, ColumnLists& lists);

/// The payload entries [first, second) whose voxels lie in slices z0..z1.
std::pair<size_t, size_t> payloadRange(const PayloadTable& payloads, int32_t z0, int32_t z1);

/// Payload entries [begin, end) take their RGB, A or tone channel from a grid's tree, which
/// must hold those voxels (a whole grid or a clip that covers them); rgba / tone must be sized.
/// Every payload's RGBA from a SurfaceRgba (a volume voxelized with compact); throws
/// InputError if a payload voxel has no entry.
void fillPayloadRgba(PayloadTable& payloads, const SurfaceRgba& rgba);
void fillPayloadColor(PayloadTable& payloads, size_t begin, size_t end,
                      const openvdb::Vec3STree& color);
void fillPayloadAlpha(PayloadTable& payloads, size_t begin, size_t end,
                      const openvdb::FloatTree& alpha);
void fillPayloadTone(PayloadTable& payloads, size_t channel, size_t begin, size_t end,
                     const openvdb::FloatTree& tone);

} // namespace detail
} // namespace metamer
