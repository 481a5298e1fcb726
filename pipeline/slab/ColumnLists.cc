// The surface pass: one walk over the surface grid's leaves gives the payload table in
// (z, y, x) order and the per-column lists, without voxel-by-voxel lookups in empty space.
#include "ColumnLists.h"

#include <metamer/core/Error.h>

#include <openvdb/tree/ValueAccessor.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <bitset>
#include <memory>
#include <numeric>
#include <string>

namespace metamer {
namespace detail {
namespace {

using SurfaceLeaf = openvdb::BoolTree::LeafNodeType;

// OpenVDB's leaf offset is (x << 6) | (y << 3) | z, so the value mask's word x holds the column
// bits of that x: byte y of it is the column (x, y), bit z of the byte is voxel z.
inline uint64_t maskWord(const SurfaceLeaf& leaf, int x) {
    return leaf.getValueMask().getWord<uint64_t>(openvdb::Index(x));
}

inline int popcount(uint64_t w) {
    return int(std::bitset<64>(w).count());
}

std::string coordText(const openvdb::Coord& c) {
    return "(" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ", " +
           std::to_string(c.z()) + ")";
}

// Ranges [begin, end) of consecutive items with the same key.
template <typename KeyFn> std::vector<size_t> runStarts(size_t n, KeyFn key) {
    std::vector<size_t> starts;
    for (size_t i = 0; i < n; ++i)
        if (i == 0 || key(i) != key(i - 1)) starts.push_back(i);
    starts.push_back(n);
    return starts;
}

} // namespace

namespace {

using ObjectLeaf = openvdb::Int32Tree::LeafNodeType;

// The owners of the surface voxels from the object tree: read by offset in the object leaf at
// each surface leaf, looked up only where the object tree has a tile or nothing.
class TreeOwners {
public:
    explicit TreeOwners(const openvdb::Int32Tree& tree) : mTree(tree) {}
    void prepare(const std::vector<const SurfaceLeaf*>& leaves) {
        mLeaves.resize(leaves.size());
        tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size(), 256),
                          [&](const tbb::blocked_range<size_t>& range) {
                              openvdb::tree::ValueAccessor<const openvdb::Int32Tree> acc(mTree);
                              for (size_t i = range.begin(); i != range.end(); ++i)
                                  mLeaves[i] = acc.probeConstLeaf(leaves[i]->origin());
                          });
    }
    /// Voxel c of surface leaf i: its value in id, and whether it is active.
    bool at(size_t i, const openvdb::Coord& c, int32_t& id) const {
        if (const ObjectLeaf* leaf = mLeaves[i]) {
            const openvdb::Index offset = ObjectLeaf::coordToOffset(c);
            id = leaf->getValue(offset);
            return leaf->isValueOn(offset);
        }
        return mTree.probeValue(c, id);
    }

private:
    const openvdb::Int32Tree& mTree;
    std::vector<const ObjectLeaf*> mLeaves;
};

// The owners from column runs (a compact voxelization): active where a run holds the voxel.
class RunOwners {
public:
    explicit RunOwners(const OwnerRuns& runs) : mRuns(runs) {}
    void prepare(const std::vector<const SurfaceLeaf*>&) {}
    bool at(size_t, const openvdb::Coord& c, int32_t& id) const {
        id = mRuns.at(c.x(), c.y(), c.z());
        return id != 0;
    }

private:
    const OwnerRuns& mRuns;
};

template <typename Owners>
void buildWith(const glm::ivec3& dims, const openvdb::BoolTree& surface, Owners& owners,
               const std::vector<int32_t>& slotOfId, PayloadTable& payloads, ColumnLists& lists) {
    const int32_t W = dims.x, H = dims.y, D = dims.z;
    lists.width = W;
    lists.height = H;

    // Every surface voxel in a leaf: a hand-edited file may hold active tiles.
    const openvdb::BoolTree* surfaceTree = &surface;
    std::unique_ptr<openvdb::BoolTree> voxelized;
    if (surfaceTree->hasActiveTiles()) {
        voxelized = std::make_unique<openvdb::BoolTree>(*surfaceTree);
        voxelized->voxelizeActiveTiles();
        surfaceTree = voxelized.get();
    }

    std::vector<const SurfaceLeaf*> leaves;
    leaves.reserve(surfaceTree->leafCount());
    for (auto it = surfaceTree->cbeginLeaf(); it; ++it)
        if (!it->isEmpty()) leaves.push_back(it.getLeaf());
    for (const SurfaceLeaf* leaf : leaves) {
        const openvdb::Coord o = leaf->origin();
        if (o.x() >= 0 && o.y() >= 0 && o.z() >= 0 && o.x() + 8 <= W && o.y() + 8 <= H &&
            o.z() + 8 <= D)
            continue;
        for (auto v = leaf->cbeginValueOn(); v; ++v) {
            const openvdb::Coord c = v.getCoord();
            if (c.x() < 0 || c.y() < 0 || c.z() < 0 || c.x() >= W || c.y() >= H || c.z() >= D)
                throw InputError("surface voxel " + coordText(c) + " lies outside the print's " +
                                 std::to_string(W) + " × " + std::to_string(H) + " × " +
                                 std::to_string(D) + " bounding box");
        }
    }
    const size_t L = leaves.size();

    // --- Payload table, ascending (z, y, x): per leaf layer (equal origin z) and plane z.
    std::sort(leaves.begin(), leaves.end(), [](const SurfaceLeaf* a, const SurfaceLeaf* b) {
        const openvdb::Coord &p = a->origin(), &q = b->origin();
        if (p.z() != q.z()) return p.z() < q.z();
        if (p.y() != q.y()) return p.y() < q.y();
        return p.x() < q.x();
    });
    const std::vector<size_t> layers =
        runStarts(L, [&](size_t i) { return leaves[i]->origin().z(); });
    const size_t layerCount = layers.size() - 1;
    constexpr uint64_t kPlane = 0x0101010101010101ull; // bit z of every byte: plane z

    std::vector<uint64_t> planeBase(layerCount * 8 + 1, 0);
    tbb::parallel_for(size_t(0), layerCount, [&](size_t l) {
        for (size_t i = layers[l]; i < layers[l + 1]; ++i)
            for (int x = 0; x < 8; ++x) {
                const uint64_t w = maskWord(*leaves[i], x);
                if (!w) continue;
                for (int z = 0; z < 8; ++z)
                    planeBase[l * 8 + size_t(z) + 1] += popcount(w & (kPlane << z));
            }
    });
    std::partial_sum(planeBase.begin(), planeBase.end(), planeBase.begin());
    const uint64_t N = planeBase.back();
    if (N >= uint64_t(kNoPayload))
        throw InputError("the surface has " + std::to_string(N) +
                         " voxels, more than the 2^32 − 1 a payload index holds; use a larger "
                         "voxel or split the print");

    payloads.voxel.resize(N);
    payloads.object.resize(N);

    // Payload index of the first voxel of each (leaf, z, y) row, so the column pass below can
    // rank a voxel without searching.
    std::vector<uint32_t> rowBase(L * 64);
    owners.prepare(leaves);
    auto ownerOf = [&](size_t leaf, const openvdb::Coord& c) {
        int32_t id = 0;
        const bool on = owners.at(leaf, c, id);
        if (!on || id <= 0 || size_t(id) >= slotOfId.size() || slotOfId[size_t(id)] < 0)
            throw InputError("surface voxel " + coordText(c) +
                             (on && id != 0 ? " belongs to object " + std::to_string(id) +
                                                  ", which the object table lacks"
                                            : " is not owned by any object"));
        return id;
    };
    tbb::parallel_for(size_t(0), layerCount, [&](size_t l) {
        const std::vector<size_t> rows = runStarts(layers[l + 1] - layers[l], [&](size_t i) {
            return leaves[layers[l] + i]->origin().y();
        });
        for (int z = 0; z < 8; ++z) {
            uint64_t next = planeBase[l * 8 + size_t(z)];
            for (size_t r = 0; r + 1 < rows.size(); ++r)
                for (int y = 0; y < 8; ++y)
                    for (size_t i = layers[l] + rows[r]; i < layers[l] + rows[r + 1]; ++i) {
                        rowBase[i * 64 + size_t(z * 8 + y)] = uint32_t(next);
                        const int bit = (y << 3) | z;
                        for (int x = 0; x < 8; ++x) {
                            if (!((maskWord(*leaves[i], x) >> bit) & 1)) continue;
                            const openvdb::Coord c = leaves[i]->origin().offsetBy(x, y, z);
                            payloads.voxel[next] = c;
                            payloads.object[next] = ownerOf(i, c);
                            ++next;
                        }
                    }
        }
    });

    // --- Column lists: per leaf column (equal origin x, y), its leaves in ascending z.
    std::vector<uint32_t> byColumn(L);
    std::iota(byColumn.begin(), byColumn.end(), 0u);
    std::sort(byColumn.begin(), byColumn.end(), [&](uint32_t a, uint32_t b) {
        const openvdb::Coord &p = leaves[a]->origin(), &q = leaves[b]->origin();
        if (p.y() != q.y()) return p.y() < q.y();
        if (p.x() != q.x()) return p.x() < q.x();
        return p.z() < q.z();
    });
    const std::vector<size_t> leafColumns = runStarts(L, [&](size_t i) {
        const openvdb::Coord& o = leaves[byColumn[i]]->origin();
        return (uint64_t(uint32_t(o.y())) << 32) | uint32_t(o.x());
    });
    const size_t columnCount = size_t(W) * size_t(H);
    std::vector<uint32_t> entryStart(columnCount + 1, 0);
    std::vector<uint32_t> groupCount(columnCount + 1, 0);
    tbb::parallel_for(size_t(0), leafColumns.size() - 1, [&](size_t k) {
        for (size_t i = leafColumns[k]; i < leafColumns[k + 1]; ++i) {
            const SurfaceLeaf& leaf = *leaves[byColumn[i]];
            const openvdb::Coord o = leaf.origin();
            // Only the leaf's columns inside the print: a leaf at the box's +x or +y edge
            // reaches past it, and an index computed there would land in another task's
            // column (x past W) or past the array (y past H) — a racing write even when it
            // adds nothing.
            for (int x = 0; x < 8 && o.x() + x < W; ++x) {
                const uint64_t w = maskWord(leaf, x);
                for (int y = 0; y < 8 && w && o.y() + y < H; ++y)
                    entryStart[size_t(o.y() + y) * size_t(W) + size_t(o.x() + x) + 1] +=
                        uint32_t(popcount((w >> (8 * y)) & 0xff));
            }
        }
    });
    std::partial_sum(entryStart.begin(), entryStart.end(), entryStart.begin());

    lists.entryZ.resize(N);
    lists.entryPayload.resize(N);
    std::vector<int32_t> entryObject(N);
    tbb::parallel_for(size_t(0), leafColumns.size() - 1, [&](size_t k) {
        const openvdb::Coord o0 = leaves[byColumn[leafColumns[k]]]->origin();
        uint32_t cursor[64];
        for (int c = 0; c < 64; ++c) {
            const int x = c >> 3, y = c & 7;
            cursor[c] = (o0.x() + x < W && o0.y() + y < H)
                            ? entryStart[size_t(o0.y() + y) * size_t(W) + size_t(o0.x() + x)]
                            : 0;
        }
        for (size_t i = leafColumns[k]; i < leafColumns[k + 1]; ++i) {
            const uint32_t li = byColumn[i];
            const SurfaceLeaf& leaf = *leaves[li];
            const openvdb::Coord o = leaf.origin();
            uint64_t words[8];
            for (int x = 0; x < 8; ++x)
                words[x] = maskWord(leaf, x);
            for (int x = 0; x < 8; ++x) {
                for (int y = 0; y < 8; ++y) {
                    unsigned bits = unsigned(words[x] >> (8 * y)) & 0xffu;
                    while (bits) {
                        const int z = __builtin_ctz(bits);
                        bits &= bits - 1;
                        const int bit = (y << 3) | z;
                        uint32_t rank = rowBase[size_t(li) * 64 + size_t(z * 8 + y)];
                        for (int xx = 0; xx < x; ++xx)
                            rank += uint32_t((words[xx] >> bit) & 1);
                        const openvdb::Coord c = o.offsetBy(x, y, z);
                        const uint32_t e = cursor[x * 8 + y]++;
                        lists.entryZ[e] = c.z();
                        lists.entryPayload[e] = rank;
                        entryObject[e] = payloads.object[rank]; // its owner, found above
                    }
                }
            }
        }
        // Group each column by object (ascending ID, z order kept); most columns hold one.
        std::vector<std::pair<int32_t, uint32_t>> mixed;
        for (int c = 0; c < 64; ++c) {
            const int x = c >> 3, y = c & 7;
            if (o0.x() + x >= W || o0.y() + y >= H) continue;
            const size_t col = size_t(o0.y() + y) * size_t(W) + size_t(o0.x() + x);
            const uint32_t b = entryStart[col], e = entryStart[col + 1];
            if (b == e) continue;
            bool sorted = true;
            for (uint32_t j = b + 1; j < e && sorted; ++j)
                sorted = entryObject[j] >= entryObject[j - 1];
            if (!sorted) {
                mixed.clear();
                for (uint32_t j = b; j < e; ++j)
                    mixed.emplace_back(entryObject[j], j - b);
                std::stable_sort(mixed.begin(), mixed.end(),
                                 [](const auto& p, const auto& q) { return p.first < q.first; });
                std::vector<int32_t> zs(lists.entryZ.begin() + b, lists.entryZ.begin() + e);
                std::vector<uint32_t> ps(lists.entryPayload.begin() + b,
                                         lists.entryPayload.begin() + e);
                for (uint32_t j = 0; j < e - b; ++j) {
                    entryObject[b + j] = mixed[j].first;
                    lists.entryZ[b + j] = zs[mixed[j].second];
                    lists.entryPayload[b + j] = ps[mixed[j].second];
                }
            }
            uint32_t groups = 1;
            for (uint32_t j = b + 1; j < e; ++j)
                groups += entryObject[j] != entryObject[j - 1];
            groupCount[col + 1] = groups;
        }
    });
    std::partial_sum(groupCount.begin(), groupCount.end(), groupCount.begin());
    const uint32_t G = groupCount.back();
    lists.groups.resize(G);
    lists.groupBegin.resize(size_t(G) + 1);
    lists.groupBegin[G] = uint32_t(N);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, columnCount, 4096),
                      [&](const tbb::blocked_range<size_t>& range) {
                          for (size_t col = range.begin(); col != range.end(); ++col) {
                              uint32_t g = groupCount[col];
                              for (uint32_t j = entryStart[col]; j < entryStart[col + 1]; ++j) {
                                  if (j > entryStart[col] && entryObject[j] == entryObject[j - 1])
                                      continue;
                                  lists.groupBegin[g] = j;
                                  ++g;
                              }
                          }
                      });
    tbb::parallel_for(
        tbb::blocked_range<uint32_t>(0, G, 4096), [&](const tbb::blocked_range<uint32_t>& range) {
            for (uint32_t g = range.begin(); g != range.end(); ++g) {
                const uint32_t b = lists.groupBegin[g];
                lists.groups[g] = {entryObject[b], lists.entryZ[b],
                                   b + 1 < lists.groupBegin[g + 1] ? lists.entryZ[b + 1]
                                                                   : ColumnLists::kFar,
                                   lists.entryPayload[b]};
            }
        });
    lists.columnGroups = std::move(groupCount);
}

} // namespace

void buildColumnLists(const glm::ivec3& dims, const openvdb::BoolTree& surface,
                      const openvdb::Int32Tree& object, const std::vector<int32_t>& slotOfId,
                      PayloadTable& payloads, ColumnLists& lists) {
    TreeOwners owners(object);
    buildWith(dims, surface, owners, slotOfId, payloads, lists);
}

void buildColumnLists(const glm::ivec3& dims, const openvdb::BoolTree& surface,
                      const OwnerRuns& object, const std::vector<int32_t>& slotOfId,
                      PayloadTable& payloads, ColumnLists& lists) {
    RunOwners owners(object);
    buildWith(dims, surface, owners, slotOfId, payloads, lists);
}

void ColumnCursors::moveCursor(uint32_t g, int32_t zs) {
    ColumnLists::Group& r = groups[g];
    uint32_t& cursor = groupCursor[g];
    const ColumnLists& l = *lists;
    while (std::abs(r.zNext - zs) <= std::abs(r.z - zs)) {
        ++cursor;
        r.z = r.zNext;
        r.zNext = cursor + 1 < l.groupBegin[g + 1] ? l.entryZ[cursor + 1] : ColumnLists::kFar;
    }
    r.payload = l.entryPayload[cursor];
}

namespace {

// Calls set(i, value) for the payload entries [begin, end), in parallel chunks; one accessor
// per chunk follows the (z, y, x) order, so consecutive lookups mostly hit the same leaf.
template <typename TreeT, typename Set>
void forEntries(const PayloadTable& payloads, size_t begin, size_t end, const TreeT& tree,
                Set set) {
    tbb::parallel_for(tbb::blocked_range<size_t>(begin, end, 4096),
                      [&](const tbb::blocked_range<size_t>& range) {
                          openvdb::tree::ValueAccessor<const TreeT> acc(tree);
                          for (size_t i = range.begin(); i != range.end(); ++i)
                              set(i, acc.getValue(payloads.voxel[i]));
                      });
}

} // namespace

std::pair<size_t, size_t> payloadRange(const PayloadTable& payloads, int32_t z0, int32_t z1) {
    const auto lo = std::lower_bound(payloads.voxel.begin(), payloads.voxel.end(), z0,
                                     [](const openvdb::Coord& c, int32_t z) { return c.z() < z; });
    const auto hi = std::upper_bound(lo, payloads.voxel.end(), z1,
                                     [](int32_t z, const openvdb::Coord& c) { return z < c.z(); });
    return {size_t(lo - payloads.voxel.begin()), size_t(hi - payloads.voxel.begin())};
}

void fillPayloadRgba(PayloadTable& payloads, const SurfaceRgba& rgba) {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, payloads.size(), 4096),
                      [&](const tbb::blocked_range<size_t>& range) {
                          size_t hint = 0;
                          for (size_t i = range.begin(); i != range.end(); ++i)
                              payloads.rgba[i] = rgba.at(payloads.voxel[i], hint);
                      });
}

void fillPayloadColor(PayloadTable& payloads, size_t begin, size_t end,
                      const openvdb::Vec3STree& color) {
    forEntries(payloads, begin, end, color, [&](size_t i, const openvdb::Vec3s& c) {
        payloads.rgba[i].r = c.x();
        payloads.rgba[i].g = c.y();
        payloads.rgba[i].b = c.z();
    });
}

void fillPayloadAlpha(PayloadTable& payloads, size_t begin, size_t end,
                      const openvdb::FloatTree& alpha) {
    forEntries(payloads, begin, end, alpha, [&](size_t i, float a) { payloads.rgba[i].a = a; });
}

void fillPayloadTone(PayloadTable& payloads, size_t channel, size_t begin, size_t end,
                     const openvdb::FloatTree& tone) {
    forEntries(payloads, begin, end, tone,
               [&](size_t i, float t) { payloads.tone[i][channel] = t; });
}

} // namespace detail
} // namespace metamer
