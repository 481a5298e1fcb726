/// @file ColumnIntervals.h
/// @brief Internal: inside/outside of voxel centres along z-columns, as runs per column.
#pragma once

#include <metamer/io/Mesh.h>

#include <glm/vec3.hpp>

#include <cstdint>
#include <utility>
#include <vector>

namespace metamer {
namespace detail {

/// The print grid: voxel (i, j, k) has its centre at origin + (i + 0.5, j + 0.5, k + 0.5) * voxel.
struct PrintGrid {
    glm::dvec3 origin{0.0};
    glm::dvec3 voxel{1.0};
    glm::ivec3 dims{0};
};

/// A run of voxels [k0, k1) in one column.
struct ZRun {
    int32_t k0, k1;
};

/// The voxel centres inside one object's solid, as z-runs per (i, j) column.
class ColumnIntervals {
public:
    struct Run {
        int32_t i, j;
        int32_t k0, k1;
    };

    /// Runs of column (i, j), ascending in z; empty if none. No copy: a view into the table.
    std::pair<const ZRun*, const ZRun*> column(int32_t i, int32_t j) const;
    uint64_t insideVoxels() const;
    bool empty() const { return mZ.empty(); }
    /// Calls f(i, j) for the column of every run, in (j, i) order.
    template <typename F> void forEachRunColumn(F&& f) const {
        for (size_t r = 0; r + 1 < mRowOffset.size(); ++r)
            for (uint32_t k = mRowOffset[r]; k < mRowOffset[r + 1]; ++k)
                f(mI[k], mRowBegin + int32_t(r));
    }

    std::vector<ZRun> mZ;             ///< sorted by (j, i, k0), disjoint, non-adjacent
    std::vector<int32_t> mI;          ///< column i of each run
    int32_t mRowBegin = 0;            ///< first row j with runs
    std::vector<uint32_t> mRowOffset; ///< runs of row j start at mRowOffset[j - mRowBegin]
};

/// Statistics of the classification, for messages.
struct ClassificationStats {
    uint64_t crossings = 0;
    uint64_t leakingColumns = 0; ///< columns whose winding does not return to 0
};

/// Classifies voxel centres against the mesh by the winding of z-rays: nonzero rule when
/// evenOdd is false (exact for closed, consistently oriented meshes, self-intersections and
/// nesting included), even-odd otherwise. Point-in-triangle tests are exact (vertices snapped
/// to a 2^-20-voxel lattice, integer edge functions, a top-left rule on shared edges).
ColumnIntervals classifyColumns(const MeshPart& mesh, const PrintGrid& grid, bool evenOdd,
                                ClassificationStats* stats);

} // namespace detail
} // namespace metamer
