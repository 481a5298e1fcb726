/// @file PlaneReader.h
/// @brief Reading one z-plane of a sparse OpenVDB tree into a dense row-major array (detail),
/// node by node: tiles become row fills, leaves give their 8 × 8 values of that plane, and
/// empty space is never visited. This is the slab reader of the slice stream.
///
/// Values are read as tools::copyToDense reads them (a voxel's value, active or not).
#pragma once

#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace metamer {
namespace detail {

/// The nodes of a tree that cut plane z inside a clip rectangle, split into independent work
/// items (rows of leaves, tiles) that write disjoint parts of the plane.
template <typename TreeT> class PlaneReader {
public:
    using ValueT = typename TreeT::ValueType;
    using RootT = typename TreeT::RootNodeType;
    using Node2 = typename RootT::ChildNodeType; // 4096³
    using Node1 = typename Node2::ChildNodeType; // 128³
    using LeafT = typename Node1::ChildNodeType; // 8³
    static_assert(LeafT::DIM == 8 && Node1::DIM == 128 && Node2::DIM == 4096,
                  "PlaneReader expects the standard 5-4-3 tree");

    /// Inclusive clip rectangle [x0, x1] × [y0, y1] of the plane.
    struct Clip {
        int32_t x0, x1, y0, y1;
    };

    /// Collects the work items of plane z within clip.
    void collect(const TreeT& tree, int32_t z, const Clip& clip) {
        mZ = z;
        mClip = clip;
        mRows.clear();
        mTiles.clear();
        const RootT& root = tree.root();
        for (auto it = root.cbeginValueAll(); it; ++it) {
            if (*it == ValueT(0)) continue;
            addTile(openvdb::CoordBBox::createCube(it.getCoord(), Node2::DIM), *it);
        }
        for (auto it = root.cbeginChildOn(); it; ++it) {
            const Node2& n2 = *it;
            const openvdb::Coord o2 = n2.origin();
            if (!overlaps(o2, Node2::DIM)) continue;
            for (int32_t i = 0; i < 32; ++i)
                for (int32_t j = 0; j < 32; ++j) {
                    const openvdb::Coord c(o2.x() + i * 128, o2.y() + j * 128, z);
                    if (!overlaps(openvdb::Coord(c.x(), c.y(), o2.z()), 128, /*zDim=*/4096))
                        continue;
                    const openvdb::Index n = Node2::coordToOffset(c);
                    if (n2.isChildMaskOn(n)) {
                        const Node1* n1 = n2.getTable()[n].getChild();
                        for (int32_t r = 0; r < 16; ++r)
                            if (c.y() + r * 8 + 7 >= clip.y0 && c.y() + r * 8 <= clip.y1)
                                mRows.push_back({n1, r});
                    } else if (n2.getTable()[n].getValue() != ValueT(0)) {
                        addTile(
                            openvdb::CoordBBox::createCube(
                                openvdb::Coord(c.x(), c.y(), o2.z() + ((z - o2.z()) & ~127)), 128),
                            n2.getTable()[n].getValue());
                    }
                }
        }
    }

    /// The x–y rectangle of every node of tree that can hold a nonzero value (leaves whole,
    /// nonzero tiles of every level), intersected with within (x0 > x1 or y0 > y1: none).
    /// Every plane of the tree is 0 outside it.
    static Clip support(const TreeT& tree, const Clip& within) {
        int32_t b[4] = {INT32_MAX, INT32_MIN, INT32_MAX, INT32_MIN};
        auto add = [&](const openvdb::Coord& o, int32_t dim) {
            b[0] = std::min(b[0], o.x());
            b[1] = std::max(b[1], o.x() + dim - 1);
            b[2] = std::min(b[2], o.y());
            b[3] = std::max(b[3], o.y() + dim - 1);
        };
        const RootT& root = tree.root();
        for (auto it = root.cbeginValueAll(); it; ++it)
            if (*it != ValueT(0)) add(it.getCoord(), int32_t(Node2::DIM));
        for (auto n2 = root.cbeginChildOn(); n2; ++n2) {
            for (auto t = n2->cbeginValueAll(); t; ++t)
                if (*t != ValueT(0)) add(t.getCoord(), int32_t(Node1::DIM));
            for (auto n1 = n2->cbeginChildOn(); n1; ++n1) {
                for (auto t = n1->cbeginValueAll(); t; ++t)
                    if (*t != ValueT(0)) add(t.getCoord(), int32_t(LeafT::DIM));
                for (auto leaf = n1->cbeginChildOn(); leaf; ++leaf)
                    add(leaf->origin(), int32_t(LeafT::DIM));
            }
        }
        return {std::max(b[0], within.x0), std::min(b[1], within.x1), std::max(b[2], within.y0),
                std::min(b[3], within.y1)};
    }

    size_t itemCount() const { return mRows.size() + mTiles.size(); }

    /// Runs item k: calls fill(x0, x1, y, value) for each row segment of uniform value
    /// (clipped, value ≠ 0) and leaf(x0, y, values, count) for each row of up to 8 leaf values
    /// (clipped, any values).
    template <typename Fill, typename LeafRow>
    void run(size_t k, Fill&& fill, LeafRow&& leafRow) const {
        if (k >= mRows.size()) {
            const Tile& t = mTiles[k - mRows.size()];
            for (int32_t y = t.y0; y <= t.y1; ++y)
                fill(t.x0, t.x1, y, t.value);
            return;
        }
        const Node1& n1 = *mRows[k].node;
        const openvdb::Coord o1 = n1.origin();
        const int32_t y0 = o1.y() + mRows[k].row * 8;
        ValueT values[8];
        for (int32_t i = 0; i < 16; ++i) {
            const int32_t x0 = o1.x() + i * 8;
            if (x0 + 7 < mClip.x0 || x0 > mClip.x1) continue;
            const openvdb::Index n = Node1::coordToOffset(openvdb::Coord(x0, y0, mZ));
            const int32_t xa = std::max(x0, mClip.x0), xb = std::min(x0 + 7, mClip.x1);
            const int32_t ya = std::max(y0, mClip.y0), yb = std::min(y0 + 7, mClip.y1);
            if (n1.isChildMaskOn(n)) {
                const LeafT& leaf = *n1.getTable()[n].getChild();
                const openvdb::Index zl = openvdb::Index(mZ & 7);
                for (int32_t y = ya; y <= yb; ++y) {
                    for (int32_t x = xa; x <= xb; ++x)
                        values[x - xa] = leaf.getValue((openvdb::Index(x - x0) << 6) |
                                                       (openvdb::Index(y - y0) << 3) | zl);
                    leafRow(xa, y, values, xb - xa + 1);
                }
            } else {
                const ValueT v = n1.getTable()[n].getValue();
                if (v == ValueT(0)) continue;
                for (int32_t y = ya; y <= yb; ++y)
                    fill(xa, xb, y, v);
            }
        }
    }

private:
    struct Row {
        const Node1* node;
        int32_t row; // which of the node's 16 rows of leaves
    };
    struct Tile {
        int32_t x0, x1, y0, y1;
        ValueT value;
    };

    bool overlaps(const openvdb::Coord& o, int32_t dim, int32_t zDim = 0) const {
        if (zDim == 0) zDim = dim;
        return mZ >= o.z() && mZ < o.z() + zDim && o.x() + dim - 1 >= mClip.x0 &&
               o.x() <= mClip.x1 && o.y() + dim - 1 >= mClip.y0 && o.y() <= mClip.y1;
    }

    void addTile(const openvdb::CoordBBox& box, ValueT value) {
        if (mZ < box.min().z() || mZ > box.max().z()) return;
        Tile t{std::max(box.min().x(), mClip.x0), std::min(box.max().x(), mClip.x1),
               std::max(box.min().y(), mClip.y0), std::min(box.max().y(), mClip.y1), value};
        if (t.x0 > t.x1 || t.y0 > t.y1) return;
        // Large tiles in bands of 8 rows, so the fills spread over the threads.
        for (int32_t y = t.y0; y <= t.y1; y += 8) {
            Tile band = t;
            band.y0 = y;
            band.y1 = std::min(t.y1, y + 7);
            mTiles.push_back(band);
        }
    }

    int32_t mZ = 0;
    Clip mClip{0, -1, 0, -1};
    std::vector<Row> mRows;
    std::vector<Tile> mTiles;
};

} // namespace detail
} // namespace metamer
