// The owner/solid planes kept as per-slice changes: replaying the changes reproduces every
// plane of a grid with tiles of every level and scattered leaf voxels, read voxel by voxel.
#include "../../pipeline/slab/PlaneEvents.h"

#include <openvdb/openvdb.h>

#include <gtest/gtest.h>

#include <random>

namespace {

template <typename TreeT, typename T>
void expectReplayMatches(const TreeT& tree, const metamer::detail::PlaneEvents<T>& events,
                         int32_t W, int32_t H, int32_t D) {
    std::vector<T> plane(size_t(W) * size_t(H), T(0));
    openvdb::tree::ValueAccessor<const TreeT> acc(tree);
    int bad = 0;
    for (int32_t z = 0; z < D; ++z) {
        for (uint32_t e = events.begin(z); e < events.end(z); ++e)
            plane[events.column(e)] = events.value(e);
        for (int32_t y = 0; y < H; ++y)
            for (int32_t x = 0; x < W; ++x) {
                const T expected = T(acc.getValue(openvdb::Coord(x, y, z)));
                if (plane[size_t(y) * size_t(W) + size_t(x)] != expected && bad++ < 10)
                    ADD_FAILURE() << "(" << x << ", " << y << ", " << z
                                  << "): " << int64_t(plane[size_t(y) * size_t(W) + size_t(x)])
                                  << " instead of " << int64_t(expected);
            }
    }
    EXPECT_EQ(bad, 0);
}

template <typename T>
void expectNonzeroColumns(const metamer::detail::PlaneEvents<T>& events, int32_t x0, int32_t x1,
                          int32_t y0, int32_t y1) {
    const int32_t* box = events.nonzeroColumns();
    EXPECT_EQ(box[0], x0);
    EXPECT_EQ(box[1], x1);
    EXPECT_EQ(box[2], y0);
    EXPECT_EQ(box[3], y1);
}

} // namespace

TEST(PlaneEvents, ReplayReproducesEveryPlaneOfTilesAndLeaves) {
    openvdb::initialize();
    const int32_t W = 150, H = 140, D = 300;
    std::mt19937 rng(11);
    openvdb::Int32Tree tree(0);
    // A 128³ tile, 8³ tiles, a box that is not node-aligned (leaves at its faces), voxels.
    tree.addTile(/*level=*/2, openvdb::Coord(0, 0, 128), 3, /*active=*/true);
    for (int i = 0; i < 40; ++i)
        tree.addTile(/*level=*/1,
                     openvdb::Coord(int(rng() % 18) * 8, int(rng() % 17) * 8, int(rng() % 37) * 8),
                     int32_t(rng() % 5), true);
    tree.fill(openvdb::CoordBBox(openvdb::Coord(13, 21, 5), openvdb::Coord(97, 60, 250)), 7);
    for (int i = 0; i < 3000; ++i)
        tree.setValueOn(openvdb::Coord(int(rng() % W), int(rng() % H), int(rng() % D)),
                        int32_t(rng() % 4));
    metamer::detail::PlaneEvents<int32_t> events;
    events.reset(W, H, D);
    // Slabs of uneven length, so slab starts fall inside leaves too.
    events.append(tree, 0, 12);
    events.append(tree, 13, 140);
    events.append(tree, 141, D - 1);
    events.finish();
    expectReplayMatches(tree, events, W, H, D);
    // Memory follows the changes, not the W × H × D voxels.
    EXPECT_LT(events.memoryBytes(), size_t(W) * size_t(H) * size_t(D) / 4);
}

TEST(PlaneEvents, BoolSolidsAndTheirColumns) {
    openvdb::initialize();
    const int32_t W = 40, H = 30, D = 50;
    openvdb::BoolTree tree(false);
    tree.fill(openvdb::CoordBBox(openvdb::Coord(3, 4, 2), openvdb::Coord(20, 25, 45)), true);
    tree.setValueOn(openvdb::Coord(30, 1, 49), true);
    metamer::detail::PlaneEvents<uint8_t> events;
    events.reset(W, H, D);
    events.append(tree, 0, D - 1);
    events.finish();
    expectReplayMatches(tree, events, W, H, D);
    expectNonzeroColumns(events, 3, 30, 1, 25);
}

TEST(PlaneEvents, SlabsOfClippedTreesWhereAnEarlierPartEnds) {
    // Each slab read from its own clip of the grid (as from a file): a part that ends in the
    // first slab lies outside the second clip's nodes, and its columns must still fall to 0;
    // a small part far from the others changes only its own columns; inactive nonzero values
    // count as the reader reads them.
    openvdb::initialize();
    const int32_t W = 300, H = 260, D = 120;
    openvdb::Int32Tree tree(0);
    tree.fill(openvdb::CoordBBox(openvdb::Coord(5, 7, 0), openvdb::Coord(60, 50, 47)), 4);
    tree.fill(openvdb::CoordBBox(openvdb::Coord(200, 180, 30), openvdb::Coord(213, 190, 110)), 9);
    tree.fill(openvdb::CoordBBox(openvdb::Coord(140, 20, 64), openvdb::Coord(271, 151, 95)), 2);
    tree.setValueOff(openvdb::Coord(290, 250, 70), 5);
    tree.setValueOn(openvdb::Coord(1, 255, 119), 3);
    auto clip = [&](int32_t z0, int32_t z1) {
        openvdb::Int32Tree t(tree);
        t.clip(openvdb::CoordBBox(openvdb::Coord(0, 0, z0), openvdb::Coord(W - 1, H - 1, z1)));
        return t;
    };
    metamer::detail::PlaneEvents<int32_t> events;
    events.reset(W, H, D);
    for (const auto& [z0, z1] : {std::pair{0, 47}, std::pair{48, 77}, std::pair{78, D - 1}})
        events.append(clip(z0, z1), z0, z1);
    events.finish();
    expectReplayMatches(tree, events, W, H, D);
    expectNonzeroColumns(events, 1, 290, 7, 255);
}

// Owners given as column runs (a compact voxelization) make the same record, event for event,
// as the tree holding those values: random runs with gaps, runs that touch with another ID,
// runs past the last slice and columns without any.
TEST(PlaneEvents, RunsMakeTheRecordOfTheTreeHoldingThem) {
    openvdb::initialize();
    const int32_t W = 37, H = 29, D = 90;
    struct Run {
        int32_t z0, z1, id;
    };
    std::mt19937 rng(5);
    std::vector<uint32_t> columnStart{0};
    std::vector<Run> runs;
    openvdb::Int32Tree tree(0);
    for (int32_t y = 0; y < H; ++y)
        for (int32_t x = 0; x < W; ++x) {
            int32_t z = int32_t(rng() % 20);
            while (rng() % 5 != 0 && z < D + 5) {
                const int32_t z1 = z + 1 + int32_t(rng() % 15);
                const int32_t id = 1 + int32_t(rng() % 4);
                runs.push_back({z, z1, id});
                for (int32_t k = z; k < std::min(z1, D); ++k)
                    tree.setValueOn(openvdb::Coord(x, y, k), id);
                z = rng() % 2 ? z1 : z1 + int32_t(rng() % 6); // touching or with a gap
            }
            columnStart.push_back(uint32_t(runs.size()));
        }
    metamer::detail::PlaneEvents<int32_t> fromRuns, fromTree;
    fromRuns.assignRuns(W, H, D, columnStart, runs);
    fromTree.reset(W, H, D);
    fromTree.append(tree, 0, D - 1);
    fromTree.finish();
    expectReplayMatches(tree, fromRuns, W, H, D);
    for (int32_t z = 0; z <= D; ++z)
        ASSERT_EQ(fromRuns.begin(z), fromTree.begin(z)) << z;
    for (uint32_t e = 0; e < fromTree.end(D - 1); ++e) {
        ASSERT_EQ(fromRuns.column(e), fromTree.column(e)) << e;
        ASSERT_EQ(fromRuns.value(e), fromTree.value(e)) << e;
    }
    for (int k = 0; k < 4; ++k)
        EXPECT_EQ(fromRuns.nonzeroColumns()[k], fromTree.nonzeroColumns()[k]);
}
