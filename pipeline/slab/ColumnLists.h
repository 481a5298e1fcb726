/// @file ColumnLists.h
/// @brief The surface pass of the slice stream (detail): the payload table and, per (x, y)
/// column and object, the ascending z of its surface voxels with their payload indices
/// (compressed sparse rows, O(N) memory for N surface voxels).
#pragma once

#include <metamer/io/SurfaceVolume.h>
#include <metamer/slab/SliceStream.h>

#include <cstdint>
#include <cstdlib>
#include <vector>

namespace metamer {
namespace detail {

/// Column c = y·W + x holds groups [columnGroups[c], columnGroups[c + 1]), one per object with
/// surface voxels in that column, in ascending object ID; group g holds entries
/// [groupBegin[g], groupBegin[g + 1]) in ascending z.
struct ColumnLists {
    /// A column's surface voxels of one object, with a pointer to the one nearest the last
    /// slice asked for; its z and the next entry's z are kept beside it so that the per-slice
    /// step reads one 16-byte record.
    struct Group {
        int32_t object;  ///< object ID
        uint32_t cursor; ///< entry nearest the last slice asked for
        int32_t z;       ///< entryZ[cursor]
        int32_t zNext;   ///< entryZ[cursor + 1], or kFar past the last entry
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

    /// Moves group g's pointer to the entry nearest slice zs (ties: the higher z) and returns
    /// it. zs must not decrease between calls for the same group. The pointer only moves up and
    /// the nearest entry for zs is the last minimiser of the unimodal |Z[k] − zs|, so the result
    /// depends on zs alone (not on which slices were asked for before) and the total work over
    /// all slices is at most the number of entries.
    const Group& advance(uint32_t g, int32_t zs) {
        Group& r = groups[g];
        while (std::abs(r.zNext - zs) <= std::abs(r.z - zs)) {
            ++r.cursor;
            r.z = r.zNext;
            r.zNext = r.cursor + 1 < groupBegin[g + 1] ? entryZ[r.cursor + 1] : kFar;
        }
        return r;
    }
};

/// Builds the payload table (ascending z, y, x) and the column lists from the volume's
/// surface, object, color and alpha grids, iterating the surface grid's leaves. Throws
/// InputError for a surface voxel outside the bounding box or not owned by a known object.
/// slotOfId maps object IDs to their index in volume.objects (−1: unknown).
void buildColumnLists(const SurfaceVolume& volume, const std::vector<int32_t>& slotOfId,
                      PayloadTable& payloads, ColumnLists& lists);

} // namespace detail
} // namespace metamer
