#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/Memory.h>
#include <metamer/core/Progress.h>
#include <metamer/core/RunReport.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/voxelize/MeshRepair.h>
#include <metamer/voxelize/Voxelize.h>

#include "ColumnIntervals.h"
#include "SurfaceColor.h"
#include "TriangleBvh.h"

#include <openvdb/tools/Prune.h>

#include <fmt/format.h>
#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numeric>
#include <tuple>

#include <emmintrin.h> // SSE2, part of x86-64

namespace metamer {

using detail::ColumnIntervals;
using detail::PrintGrid;
using detail::ZRun;

namespace {

constexpr int kLeaf = 8; // OpenVDB leaf edge; blocks of 8 × 8 columns build whole leaves

// ---- run algebra on sorted, disjoint z-runs -------------------------------------------------
// Inputs are views (pointer pairs), outputs go to caller-owned buffers: the per-column work
// allocates nothing once the buffers have grown.

using Runs = std::vector<ZRun>;

struct RunSpan {
    const ZRun* b = nullptr;
    const ZRun* e = nullptr;
    RunSpan() = default;
    RunSpan(const ZRun* begin, const ZRun* end) : b(begin), e(end) {}
    RunSpan(const Runs& r) : b(r.data()), e(r.data() + r.size()) {} // NOLINT: a view of a buffer
    bool empty() const { return b == e; }
    const ZRun* begin() const { return b; }
    const ZRun* end() const { return e; }
};

void intersect(RunSpan a, RunSpan c, Runs& out) {
    out.clear();
    const ZRun *p = a.b, *q = c.b;
    while (p != a.e && q != c.e) {
        const int32_t lo = std::max(p->k0, q->k0), hi = std::min(p->k1, q->k1);
        if (lo < hi) out.push_back({lo, hi});
        if (p->k1 < q->k1)
            ++p;
        else
            ++q;
    }
}

void subtract(RunSpan a, RunSpan c, Runs& out) {
    out.clear();
    const ZRun* q = c.b;
    for (const ZRun& r : a) {
        int32_t start = r.k0;
        while (q != c.e && q->k1 <= start)
            ++q;
        for (const ZRun* t = q; t != c.e && t->k0 < r.k1; ++t) {
            if (t->k0 > start) out.push_back({start, t->k0});
            start = std::max(start, t->k1);
        }
        if (start < r.k1) out.push_back({start, r.k1});
    }
}

void unite(RunSpan a, RunSpan c, Runs& out) {
    out.clear();
    const ZRun *p = a.b, *q = c.b;
    while (p != a.e || q != c.e) {
        const ZRun& r = (q == c.e || (p != a.e && p->k0 <= q->k0)) ? *p++ : *q++;
        if (!out.empty() && r.k0 <= out.back().k1)
            out.back().k1 = std::max(out.back().k1, r.k1);
        else
            out.push_back(r);
    }
}

/// Voxels of s whose z-neighbours are both in s.
void erodeZ(RunSpan s, Runs& out) {
    out.clear();
    for (const ZRun& r : s)
        if (r.k1 - r.k0 > 2) out.push_back({r.k0 + 1, r.k1 - 1});
}

// ---- per-block output ------------------------------------------------------------------------

template <typename ValueT> struct ValueRun {
    int32_t k0, k1;
    ValueT value;
};

template <typename TreeT> struct TreePieces {
    using LeafT = typename TreeT::LeafNodeType;
    using ValueT = typename TreeT::ValueType;
    std::vector<LeafT*> leaves;
    std::vector<std::pair<openvdb::Coord, ValueT>> tiles; // leaf-sized tiles

    void insertInto(TreeT& tree) {
        for (auto& [xyz, value] : tiles)
            tree.addTile(/*level=*/1, xyz, value, /*active=*/true);
        for (LeafT* leaf : leaves)
            tree.addLeaf(leaf);
        leaves.clear();
        tiles.clear();
    }
    ~TreePieces() {
        for (LeafT* leaf : leaves)
            delete leaf;
    }
};

/// Emits the runs of the 64 columns of block (bi, bj) as leaf-sized tiles where a whole 8³
/// chunk has one value, and as leaves elsewhere.
template <typename TreeT>
void emitRuns(const std::vector<ValueRun<typename TreeT::ValueType>> (&columns)[kLeaf * kLeaf],
              int32_t bi, int32_t bj, bool allowTiles, TreePieces<TreeT>& out) {
    using ValueT = typename TreeT::ValueType;
    using LeafT = typename TreeT::LeafNodeType;
    int32_t zmin = INT32_MAX, zmax = INT32_MIN;
    bool full = true;
    for (const auto& col : columns) {
        if (col.empty()) full = false;
        for (const auto& r : col) {
            zmin = std::min(zmin, r.k0);
            zmax = std::max(zmax, r.k1);
        }
    }
    if (zmin >= zmax) return;
    size_t cursor[kLeaf * kLeaf] = {};
    for (int32_t cz = zmin / kLeaf; cz * kLeaf < zmax; ++cz) {
        const int32_t z0 = cz * kLeaf, z1 = z0 + kLeaf;
        bool uniform = allowTiles && full;
        bool any = false;
        ValueT tileValue{};
        for (int c = 0; c < kLeaf * kLeaf; ++c) {
            const auto& col = columns[c];
            size_t& p = cursor[c];
            while (p < col.size() && col[p].k1 <= z0)
                ++p;
            if (p < col.size() && col[p].k0 < z1) any = true;
            if (uniform) {
                if (p >= col.size() || col[p].k0 > z0 || col[p].k1 < z1)
                    uniform = false;
                else if (c == 0)
                    tileValue = col[p].value;
                else if (!(col[p].value == tileValue))
                    uniform = false;
            }
        }
        if (!any) continue;
        const openvdb::Coord origin(bi * kLeaf, bj * kLeaf, z0);
        if (uniform) {
            out.tiles.emplace_back(origin, tileValue);
            continue;
        }
        auto* leaf = new LeafT(origin, ValueT(0), /*active=*/false);
        for (int c = 0; c < kLeaf * kLeaf; ++c) {
            const auto& col = columns[c];
            for (size_t p = cursor[c]; p < col.size() && col[p].k0 < z1; ++p) {
                const int32_t a = std::max(col[p].k0, z0), b = std::min(col[p].k1, z1);
                for (int32_t k = a; k < b; ++k)
                    leaf->setValueOn(openvdb::Index((c << 3) | (k - z0)), col[p].value);
            }
        }
        out.leaves.push_back(leaf);
    }
}

// Column c of a block is (x, y) = (c >> 3, c & 7): the leaf offset is (x << 6) | (y << 3) | z,
// so (c << 3) | z addresses voxel z of column c directly — hence the index order above.

struct SurfaceVoxel {
    openvdb::Coord ijk;
    int32_t object;                 // index into objects
    uint32_t preset = UINT32_MAX;   // its RGBA, remembered by a frontier (index), if known
    uint32_t memoSlot = UINT32_MAX; // where the frontier remembers its RGBA for the next window
};

struct BlockResult {
    TreePieces<openvdb::Int32Tree> object;
    std::vector<TreePieces<openvdb::BoolTree>> solids; // per object with a solid grid
    TreePieces<openvdb::BoolTree> surface;
    TreePieces<openvdb::Vec3STree> color;
    TreePieces<openvdb::FloatTree> alpha;
    SurfaceRgba rgba; // instead of color and alpha, with VoxelizeSettings::compact
    // Instead of object, with VoxelizeSettings::compact: the block's columns' owner runs,
    // column c's at [ownerStart[c], ownerStart[c + 1]).
    std::array<uint32_t, kLeaf * kLeaf + 1> ownerStart{};
    std::vector<OwnerRuns::Run> ownerRuns;
    std::array<TreePieces<openvdb::FloatTree>, 5> tone; // only for objects with cmykg
};

struct ObjectContext {
    const VoxelizeObject* object = nullptr;
    ColumnIntervals inside;
    std::unique_ptr<detail::TriangleBvh> bvh;
    std::unique_ptr<detail::SurfaceColor> color;
    int solidSlot = -1; // index into BlockResult::solids, -1 without a solid grid
};

/// The tone leaves of one 8³ chunk (chunkOf[begin, end)): raw cmykg tones on the surface
/// voxels of objects that give them; none where no voxel of the chunk does. Inactive voxels
/// keep kNoTone, which tells `metamer separate` what is left to fill.
void emitToneLeaves(const std::vector<VoxelizeObject>& objects,
                    const std::vector<SurfaceVoxel>& surfaceVoxels,
                    const std::vector<std::pair<int32_t, size_t>>& chunkOf, size_t begin,
                    size_t end, const openvdb::Coord& origin,
                    std::array<TreePieces<openvdb::FloatTree>, 5>& out) {
    using LeafT = openvdb::FloatTree::LeafNodeType;
    std::array<LeafT*, 5> leaves{};
    for (size_t s = begin; s < end; ++s) {
        const SurfaceVoxel& v = surfaceVoxels[chunkOf[s].second];
        const auto& tone = objects[size_t(v.object)].cmykg;
        if (!tone) continue;
        if (!leaves[0])
            for (auto& l : leaves)
                l = new LeafT(origin, kNoTone, /*active=*/false);
        const openvdb::Index off = LeafT::coordToOffset(v.ijk);
        for (size_t c = 0; c < 5; ++c)
            leaves[c]->setValueOn(off, (*tone)[c]);
    }
    if (leaves[0])
        for (size_t c = 0; c < 5; ++c)
            out[c].leaves.push_back(leaves[c]);
}

/// A surface point's RGBA after the object's overrides (rgba replaces it, then alpha A).
glm::vec4 withOverrides(const VoxelizeObject& obj, glm::vec4 c) {
    if (obj.rgba) c = *obj.rgba;
    if (obj.alpha) c.a = *obj.alpha;
    return c;
}

/// RGBA as the surface stores it: each channel clamped to [0, 1].
glm::vec4 clampRgba(const glm::vec4& c) {
    return glm::clamp(c, glm::vec4(0.0f), glm::vec4(1.0f));
}

double boxVolume(const MeshPart& mesh) {
    glm::dvec3 lo(1e300), hi(-1e300);
    for (const auto& p : mesh.positions) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    }
    const glm::dvec3 e = hi - lo;
    return e.x * e.y * e.z;
}

} // namespace

VoxelizePlan planVoxelization(const std::vector<VoxelizeObject>& objects,
                              const VoxelizeSettings& settings) {
    const glm::dvec3 v = settings.voxelSize;
    if (!(v.x > 0 && v.y > 0 && v.z > 0) || !std::isfinite(v.x + v.y + v.z))
        throw InputError("the voxel size must be positive and finite");
    if (objects.empty()) throw InputError("nothing to voxelize (no objects)");
    glm::dvec3 lo(1e300), hi(-1e300);
    double surfaceEstimate = 0, meshBytes = 0;
    std::vector<double> objectSurface;
    std::vector<std::pair<double, double>> objectZ;
    std::vector<double> objectColumns;
    for (const auto& o : objects) {
        const MeshPart& m = o.mesh;
        const double before = surfaceEstimate;
        glm::dvec3 olo(1e300), ohi(-1e300);
        for (const auto& p : m.positions) {
            olo = glm::min(olo, p);
            ohi = glm::max(ohi, p);
        }
        lo = glm::min(lo, olo);
        hi = glm::max(hi, ohi);
        objectZ.emplace_back(olo.z, ohi.z);
        objectColumns.push_back(m.positions.empty() ? 0.0
                                                    : (std::ceil((ohi.x - olo.x) / v.x) + 1) *
                                                          (std::ceil((ohi.y - olo.y) / v.y) + 1));
        for (const auto& t : m.triangles) {
            // Area projected on each axis over the voxel face it pierces: about the number of
            // surface voxels this triangle makes.
            const glm::dvec3 n = 0.5 * glm::cross(m.positions[t[1]] - m.positions[t[0]],
                                                  m.positions[t[2]] - m.positions[t[0]]);
            surfaceEstimate += std::abs(n.x) / (v.y * v.z) + std::abs(n.y) / (v.x * v.z) +
                               std::abs(n.z) / (v.x * v.y);
        }
        meshBytes += double(m.positions.size()) * 48 + double(m.triangles.size()) * 80;
        objectSurface.push_back(surfaceEstimate - before);
    }
    VoxelizePlan plan;
    plan.originMm = lo;
    plan.objectSurfaceVoxels = std::move(objectSurface);
    plan.objectColumns = std::move(objectColumns);
    for (const auto& [zlo, zhi] : objectZ)
        plan.objectSlices.emplace_back(std::max(0.0, std::floor((zlo - lo.z) / v.z)),
                                       std::ceil((zhi - lo.z) / v.z));
    plan.meshBytes = meshBytes;
    const glm::dvec3 extent = (hi - lo) / v;
    for (int a = 0; a < 3; ++a) {
        const double n = std::max(1.0, std::ceil(extent[a] - 1e-9));
        if (n > double(1 << 28))
            throw InputError("the print is " + std::to_string(hi[a] - lo[a]) + " mm along " +
                             "xyz"[a] +
                             ", more than 2^28 voxels; a larger "
                             "voxel, scale or size is needed");
        plan.dims[a] = int(n);
    }
    plan.boundingBoxVoxels = double(plan.dims.x) * plan.dims.y * plan.dims.z;
    plan.estimatedSurfaceVoxels = surfaceEstimate;
    // Per surface voxel: its share of dense leaves in five grids (~8 voxels per leaf column),
    // crossings and working copies; calibrated on the bunny and armadillo (docs/benchmarks-log.md).
    // Without the colour and alpha grids (compact) about a third of that: calibrated on
    // metamer print of the default scene at 60 and 123 mm (35–48 B measured).
    plan.estimatedBytes = surfaceEstimate * (settings.compact ? 50.0 : 160.0) + meshBytes + 64e6;
    const double limit = settings.memoryLimitBytes ? double(settings.memoryLimitBytes)
                                                   : 0.8 * double(availableMemoryBytes());
    if (plan.estimatedBytes > limit) {
        // The surface voxels fall with the square of the voxel's size; the rest does not.
        const double fixed = meshBytes + 64e6;
        std::string remedy = "; no voxel size fits: the meshes alone need " + bytesText(fixed);
        glm::dvec3 voxel(0.0);
        if (fixed < 0.9 * limit) {
            const double factor =
                std::sqrt((plan.estimatedBytes - fixed) / (0.9 * limit - fixed)) * 1.1;
            voxel = v * factor;
            remedy = fmt::format("; a voxel of about {:.4g},{:.4g},{:.4g} mm would fit", voxel.x,
                                 voxel.y, voxel.z);
        }
        throw MemoryLimitError("the print needs about " + bytesText(plan.estimatedBytes) + " (" +
                                   std::to_string(uint64_t(surfaceEstimate)) +
                                   " surface voxels), more than the " + bytesText(limit) +
                                   " available" + remedy,
                               voxel);
    }
    return plan;
}

/// What prepareVoxelization computes once and every voxelizeSlices call reads.
struct VoxelizePrelude::Impl {
    std::vector<VoxelizeObject>* objects = nullptr;
    VoxelizeSettings settings;
    VoxelizePlan plan;
    PrintGrid grid;
    std::vector<ObjectContext> ctx;
    // Blocks of 8 × 8 columns that hold any inside voxel, and per block the objects with
    // inside voxels there in priority order (blockObjects[blockStart[b] .. blockStart[b + 1])),
    // so that a column visits the objects that can own it, not every object of the print.
    std::vector<uint64_t> blocks;
    std::vector<uint32_t> blockStart, blockObjects;
    std::vector<std::pair<int32_t, int32_t>> blockZ; // slices [first, last) of a block's runs
    std::vector<ObjectInfo> info;                    // the whole print's object table
    std::vector<std::pair<int32_t, int32_t>> ownedZ; // per object: slices [first, last) owned
    int solidSlots = 0;
    bool anyTone = false;

    /// The objects of block b in priority order.
    std::pair<const uint32_t*, const uint32_t*> objectsOf(size_t b) const {
        return {blockObjects.data() + blockStart[b], blockObjects.data() + blockStart[b + 1]};
    }
    RunSpan columnRuns(size_t o, int32_t i, int32_t j) const {
        if (i < 0 || j < 0 || i >= grid.dims.x || j >= grid.dims.y) return RunSpan{};
        const auto [b, e] = ctx[o].inside.column(i, j);
        return RunSpan(b, e);
    }
};

namespace {

/// The ownership of one column (i, j) of block b, object by object in priority order: the run
/// algebra that the prelude's geometry pass and voxelizeSlices share. For each object o of the
/// block with runs s in the column, visit(o, s, covered, owned, interior) is called with
/// covered = the runs of the objects before it, owned = s minus covered, and interior() = the
/// voxels of s whose six neighbours all lie in o's solid (computed on the first call).
struct ColumnWalk {
    Runs covered, next, owned, interior;

    template <typename Visit>
    void operator()(const VoxelizePrelude::Impl& prepared, size_t b, int32_t i, int32_t j,
                    Visit&& visit) {
        const auto [first, last] = prepared.objectsOf(b);
        covered.clear();
        for (const uint32_t* it = first; it != last; ++it) {
            const size_t o = *it;
            const RunSpan s = prepared.columnRuns(o, i, j);
            if (s.empty()) continue;
            subtract(s, covered, owned);
            bool ready = false;
            auto interiorRuns = [&]() -> const Runs& {
                if (!ready) {
                    erodeZ(s, interior);
                    const int32_t di[4] = {-1, 1, 0, 0}, dj[4] = {0, 0, -1, 1};
                    for (int n4 = 0; n4 < 4 && !interior.empty(); ++n4) {
                        intersect(interior, prepared.columnRuns(o, i + di[n4], j + dj[n4]), next);
                        interior.swap(next);
                    }
                    ready = true;
                }
                return interior;
            };
            visit(o, s, static_cast<const Runs&>(covered), static_cast<const Runs&>(owned),
                  interiorRuns);
            unite(covered, s, next);
            covered.swap(next);
        }
    }
};

} // namespace

struct SliceFrontier::Memo {
    /// A remembered surface voxel: z in column `column` (c = x·8 + y) of its block, object
    /// index, final RGBA.
    struct Entry {
        int32_t z;
        uint32_t object;
        uint32_t column;
        glm::vec4 rgba;
        bool operator<(const Entry& o) const {
            return std::tie(column, object, z) < std::tie(o.column, o.object, o.z);
        }
    };
    /// A block's remembered voxels. A block that lies wholly below its window (and below the
    /// next one's start) remembers exactly each of its columns' highest surface voxel per
    /// covered object (side −1); one wholly above its window (and above the next one's start),
    /// each column's lowest (side +1): those are its whole frontier for every later window on
    /// the same side, which then takes them without walking the block's columns.
    struct Block {
        std::vector<Entry> entries; // sorted
        int side = 0;
    };
    std::vector<Block> byBlock; // by the prelude's block index
};

SliceFrontier::SliceFrontier(std::vector<char> objects)
    : mObjects(std::move(objects)), mMemo(std::make_unique<Memo>()) {}
SliceFrontier::~SliceFrontier() = default;

VoxelizePrelude::VoxelizePrelude() : mImpl(std::make_unique<Impl>()) {}
VoxelizePrelude::~VoxelizePrelude() = default;
const VoxelizePlan& VoxelizePrelude::plan() const {
    return mImpl->plan;
}
const std::vector<ObjectInfo>& VoxelizePrelude::objects() const {
    return mImpl->info;
}
std::pair<int32_t, int32_t> VoxelizePrelude::ownedSlices(size_t index) const {
    return mImpl->ownedZ.at(index);
}

std::unique_ptr<VoxelizePrelude> prepareVoxelization(std::vector<VoxelizeObject>& objects,
                                                     const VoxelizeSettings& settings,
                                                     TextureSampler& textures) {
    auto prelude = std::make_unique<VoxelizePrelude>();
    VoxelizePrelude::Impl& prepared = *prelude->mImpl;
    prepared.objects = &objects;
    prepared.settings = settings;
    prepared.plan = planVoxelization(objects, settings);
    const VoxelizePlan& plan = prepared.plan;
    prepared.grid = PrintGrid{plan.originMm, settings.voxelSize, plan.dims};
    const PrintGrid& grid = prepared.grid;
    const size_t n = objects.size();
    prepared.ctx.resize(n);
    std::vector<ObjectContext>& ctx = prepared.ctx;

    {
        StageTimer timer("repair");
        for (size_t o = 0; o < n; ++o) {
            VoxelizeObject& obj = objects[o];
            ctx[o].object = &obj;
            const MeshRepairReport r = repairForVoxelization(obj.mesh);
            if (r.trianglesFlipped || r.componentsInverted || r.holesClosed)
                logWarning(obj.source + ": repaired: " + std::to_string(r.trianglesFlipped) +
                           " faces flipped, " + std::to_string(r.componentsInverted) +
                           " shells turned outward, " + std::to_string(r.holesClosed) +
                           " holes closed (" + std::to_string(r.boundaryEdges) + " open edges)");
            if (!r.closedAndOriented)
                logWarning(obj.source +
                           ": not a closed, consistently oriented surface even "
                           "after repair; classifying inside/outside by the even-odd rule");
            ctx[o].solidSlot = r.closedAndOriented ? -1 : -2; // -2: remember even-odd
        }
    }
    {
        StageTimer timer("classify");
        Progress progress("classify", n);
        for (size_t o = 0; o < n; ++o) {
            detail::ClassificationStats stats;
            const bool evenOdd = ctx[o].solidSlot == -2;
            ctx[o].solidSlot = -1;
            ctx[o].inside = detail::classifyColumns(objects[o].mesh, grid, evenOdd, &stats);
            if (stats.leakingColumns)
                logWarning(objects[o].source + ": " + std::to_string(stats.leakingColumns) +
                           " voxel columns cross the surface an odd number of times; the "
                           "mesh is not closed there and those columns may be wrong");
            if (ctx[o].inside.empty())
                logWarning(objects[o].source + ": encloses no voxel centre at this voxel size "
                                               "(open or thinner than a voxel); it is left out");
            progress.advance();
        }
    }

    // Priority order: higher priority first; ties go to the smaller bounding box (the paper's
    // default), then to the earlier object.
    std::vector<size_t> order(n);
    std::iota(order.begin(), order.end(), size_t(0));
    std::vector<double> volume(n);
    for (size_t o = 0; o < n; ++o)
        volume[o] = boxVolume(objects[o].mesh);
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        if (objects[a].priority != objects[b].priority)
            return objects[a].priority > objects[b].priority;
        return volume[a] < volume[b];
    });

    std::vector<uint64_t>& blocks = prepared.blocks;
    std::vector<uint32_t>& blockStart = prepared.blockStart;
    std::vector<uint32_t>& blockObjects = prepared.blockObjects;
    {
        std::vector<uint32_t> rank(n);
        for (size_t r = 0; r < n; ++r)
            rank[order[r]] = uint32_t(r);
        std::vector<std::pair<uint64_t, uint32_t>> pairs; // (block, rank)
        std::vector<uint64_t> own;
        for (size_t o = 0; o < n; ++o) {
            own.clear();
            ctx[o].inside.forEachRunColumn([&](int32_t i, int32_t j) {
                const uint64_t key = (uint64_t(uint32_t(j / kLeaf)) << 32) | uint32_t(i / kLeaf);
                if (own.empty() || own.back() != key) own.push_back(key);
            });
            std::sort(own.begin(), own.end());
            own.erase(std::unique(own.begin(), own.end()), own.end());
            for (const uint64_t key : own)
                pairs.emplace_back(key, rank[o]);
        }
        std::sort(pairs.begin(), pairs.end());
        blockObjects.reserve(pairs.size());
        for (size_t k = 0; k < pairs.size(); ++k) {
            if (k == 0 || pairs[k].first != pairs[k - 1].first) {
                blocks.push_back(pairs[k].first);
                blockStart.push_back(uint32_t(blockObjects.size()));
            }
            blockObjects.push_back(uint32_t(order[pairs[k].second]));
        }
        blockStart.push_back(uint32_t(blockObjects.size()));
    }

    // The ownership geometry of the whole print, from the column runs alone (no voxel is
    // made): which objects lose voxels to higher-priority ones (those get a solid grid),
    // whose boundary layer others own, how many voxels each owns and has on its surface, and
    // the slices each block and object spans. voxelizeSlices then needs none of it from the
    // slices it is not asked for.
    {
        StageTimer timer("overlap");
        struct Counts {
            std::vector<char> lost, shared;
            std::vector<uint64_t> owned, surface;
            std::vector<std::pair<int32_t, int32_t>> ownedZ;
        };
        tbb::enumerable_thread_specific<Counts> local([n] {
            Counts c;
            c.lost.assign(n, 0);
            c.shared.assign(n, 0);
            c.owned.assign(n, 0);
            c.surface.assign(n, 0);
            c.ownedZ.assign(n, {INT32_MAX, INT32_MIN});
            return c;
        });
        prepared.blockZ.assign(blocks.size(), {INT32_MAX, INT32_MIN});
        tbb::parallel_for(size_t(0), blocks.size(), [&](size_t b) {
            Counts& counts = local.local();
            ColumnWalk walk;
            Runs common, rest, boundary;
            const int32_t bi = int32_t(blocks[b] & 0xffffffffu), bj = int32_t(blocks[b] >> 32);
            std::pair<int32_t, int32_t>& span = prepared.blockZ[b];
            for (int c = 0; c < kLeaf * kLeaf; ++c) {
                const int32_t i = bi * kLeaf + (c >> 3), j = bj * kLeaf + (c & 7);
                walk(prepared, b, i, j,
                     [&](size_t o, RunSpan s, const Runs& covered, const Runs& owned,
                         auto&& interior) {
                         span.first = std::min(span.first, s.begin()->k0);
                         span.second = std::max(span.second, (s.end() - 1)->k1);
                         if (!counts.lost[o]) {
                             intersect(s, covered, common);
                             if (!common.empty()) counts.lost[o] = 1;
                         }
                         if (!counts.shared[o]) {
                             // The solid's boundary layer minus what o owns: owned by others.
                             subtract(s, interior(), rest);
                             subtract(rest, owned, boundary);
                             if (!boundary.empty()) counts.shared[o] = 1;
                         }
                         if (owned.empty()) return;
                         for (const ZRun& r : owned)
                             counts.owned[o] += uint64_t(r.k1 - r.k0);
                         counts.ownedZ[o].first =
                             std::min(counts.ownedZ[o].first, owned.front().k0);
                         counts.ownedZ[o].second =
                             std::max(counts.ownedZ[o].second, owned.back().k1);
                         subtract(owned, interior(), rest);
                         for (const ZRun& r : rest)
                             counts.surface[o] += uint64_t(r.k1 - r.k0);
                     });
            }
        });
        prepared.info.resize(n);
        prepared.ownedZ.assign(n, {INT32_MAX, INT32_MIN});
        for (size_t o = 0; o < n; ++o) {
            ObjectInfo& info = prepared.info[o];
            info.id = int32_t(o + 1);
            info.name = objects[o].name;
            info.priority = objects[o].priority;
            info.source = objects[o].source;
        }
        std::vector<char> overlapped(n, 0);
        for (const Counts& c : local)
            for (size_t o = 0; o < n; ++o) {
                overlapped[o] |= c.lost[o];
                prepared.info[o].boundaryShared = prepared.info[o].boundaryShared || c.shared[o];
                prepared.info[o].ownedVoxels += c.owned[o];
                prepared.info[o].surfaceVoxels += c.surface[o];
                prepared.ownedZ[o].first = std::min(prepared.ownedZ[o].first, c.ownedZ[o].first);
                prepared.ownedZ[o].second = std::max(prepared.ownedZ[o].second, c.ownedZ[o].second);
            }
        int slots = 0;
        for (size_t o = 0; o < n; ++o)
            if (overlapped[o]) {
                ctx[o].solidSlot = slots++;
                prepared.info[o].hasSolidGrid = true;
            }
        prepared.solidSlots = slots;
    }

    {
        StageTimer timer("prepare");
        for (size_t o = 0; o < n; ++o) {
            ctx[o].bvh = std::make_unique<detail::TriangleBvh>(objects[o].mesh);
            ctx[o].color = std::make_unique<detail::SurfaceColor>(objects[o].mesh, textures);
        }
    }

    prepared.anyTone = std::any_of(objects.begin(), objects.end(),
                                   [](const VoxelizeObject& o) { return bool(o.cmykg); });
    return prelude;
}

namespace {

/// What every block of one voxelizeSlices call shares: the window [z0, z1), the objects it
/// covers, the frontier's objects, and the print's geometry.
struct SliceWindow {
    const VoxelizePrelude::Impl& prepared;
    const std::vector<char>& include; ///< empty: every object
    const std::vector<char>& beyond;  ///< the frontier's objects; empty without a frontier
    SliceFrontier* frontier;
    int32_t z0, z1;
    int32_t nextZ0;                ///< the next window's start (the frontier remembers for it)
    glm::dvec3 printLo, printSize; ///< mm
    double reach;                  ///< a surface voxel's nearest surface point is closer

    bool included(size_t o) const { return include.empty() || include[o] != 0; }
    bool isBeyond(size_t o) const { return !beyond.empty() && beyond[o] != 0; }
    /// A run clipped to the window.
    ZRun clipped(const ZRun& r) const { return ZRun{std::max(r.k0, z0), std::min(r.k1, z1)}; }
};

/// Work buffers a thread reuses from block to block.
struct BlockScratch {
    std::vector<uint32_t> candidates;
    std::vector<double> candidateBoxes, gaps;
    ColumnWalk walk;
    Runs rest;
    std::vector<ShadeSample> samples;
    std::array<glm::vec4, 512> leafRgba; // with compact: one leaf's, by offset
};

/// What one block holds in the window, before it becomes grid pieces.
struct BlockVoxels {
    int32_t bi = 0, bj = 0; ///< the block's position in blocks of 8 × 8 columns
    std::vector<ValueRun<int32_t>> ownerCols[kLeaf * kLeaf];
    std::vector<std::vector<ValueRun<bool>>> solidCols; ///< per solid slot and column
    std::vector<SurfaceVoxel> surfaceVoxels;
    // The frontier's remembered voxels of this block (sorted), what it will remember after
    // this window, and the remembered RGBA used now.
    SliceFrontier::Memo::Block* memoBlock = nullptr;
    const std::vector<SliceFrontier::Memo::Entry>* memo = nullptr;
    std::vector<SliceFrontier::Memo::Entry> remember;
    std::vector<glm::vec4> presetRgba;
    int side = 0; ///< −1 / +1: the block lies wholly below / above the window, for the frontier
};

/// Phase 1 of a block: its columns' owner and solid runs in the window and its surface voxels
/// there, plus each frontier object's nearest surface voxels beyond the window (or, for a block
/// wholly on the side it was on before, its whole remembered frontier).
void collectBlock(const SliceWindow& window, size_t b, BlockScratch& scratch, BlockVoxels& out) {
    const VoxelizePrelude::Impl& prepared = window.prepared;
    const PrintGrid& grid = prepared.grid;
    const std::vector<ObjectContext>& ctx = prepared.ctx;
    const int32_t z0 = window.z0, z1 = window.z1, nextZ0 = window.nextZ0;
    auto included = [&](size_t o) { return window.included(o); };
    auto isBeyond = [&](size_t o) { return window.isBeyond(o); };
    auto clipped = [&](const ZRun& r) { return window.clipped(r); };
    ColumnWalk& walk = scratch.walk;
    Runs& rest = scratch.rest;
    const int32_t bi = out.bi = int32_t(prepared.blocks[b] & 0xffffffffu);
    const int32_t bj = out.bj = int32_t(prepared.blocks[b] >> 32);
    auto& ownerCols = out.ownerCols;
    auto& solidCols = out.solidCols;
    solidCols.resize(size_t(prepared.solidSlots) * kLeaf * kLeaf);
    std::vector<SurfaceVoxel>& surfaceVoxels = out.surfaceVoxels;
    using MemoEntry = SliceFrontier::Memo::Entry;
    SliceFrontier::Memo::Block* memoBlock = out.memoBlock =
        window.frontier ? &window.frontier->memo().byBlock[b] : nullptr;
    const std::vector<MemoEntry>* memo = out.memo = memoBlock ? &memoBlock->entries : nullptr;
    std::vector<MemoEntry>& remember = out.remember;
    std::vector<glm::vec4>& presetRgba = out.presetRgba;
    int& side = out.side;
    if (memoBlock) {
        const auto [first, last] = prepared.blockZ[b];
        side = last <= z0 && nextZ0 >= last ? -1 : first >= z1 && nextZ0 <= first ? 1 : 0;
    }
    const bool reuse = side != 0 && memoBlock->side == side;
    if (reuse) {
        // The block's whole frontier, as remembered (see SliceFrontier::Memo::Block).
        for (const MemoEntry& e : *memo) {
            const int32_t i = bi * kLeaf + int32_t(e.column >> 3);
            const int32_t j = bj * kLeaf + int32_t(e.column & 7);
            SurfaceVoxel v{openvdb::Coord(i, j, e.z), int32_t(e.object)};
            v.preset = uint32_t(presetRgba.size());
            presetRgba.push_back(e.rgba);
            surfaceVoxels.push_back(v);
            ownerCols[e.column].push_back({e.z, e.z + 1, int32_t(e.object + 1)});
        }
        remember = *memo;
    }
    for (int c = 0; c < kLeaf * kLeaf && !reuse; ++c) {
        const int32_t i = bi * kLeaf + (c >> 3), j = bj * kLeaf + (c & 7);
        if (i >= grid.dims.x || j >= grid.dims.y) continue;
        walk(prepared, b, i, j,
             [&](size_t o, RunSpan s, const Runs&, const Runs& owned, auto&& interior) {
                 if (!included(o)) return;
                 if (ctx[o].solidSlot >= 0)
                     for (const ZRun& r : s) {
                         const ZRun w = clipped(r);
                         if (w.k0 < w.k1)
                             solidCols[size_t(ctx[o].solidSlot) * 64 + size_t(c)].push_back(
                                 {w.k0, w.k1, true});
                     }
                 if (owned.empty()) return;
                 for (const ZRun& r : owned) {
                     const ZRun w = clipped(r);
                     if (w.k0 < w.k1) ownerCols[c].push_back({w.k0, w.k1, int32_t(o + 1)});
                 }
                 subtract(owned, interior(), rest);
                 // Beyond the window (a frontier's object): the column's nearest surface
                 // voxel below z0 (zb) and at or above z1 (za), and its last below the
                 // next window's start (zn), remembered with za when coloured now.
                 int32_t zb = INT32_MIN, za = INT32_MAX, zn = INT32_MIN;
                 const bool far = isBeyond(o);
                 if (far)
                     for (const ZRun& r : rest) {
                         if (r.k0 < z0) zb = std::min(r.k1, z0) - 1;
                         if (r.k0 < nextZ0) zn = std::min(r.k1, nextZ0) - 1;
                         if (r.k1 > z1 && za == INT32_MAX) za = std::max(r.k0, z1);
                     }
                 auto rememberSlot = [&](int32_t z) {
                     remember.push_back({z, uint32_t(o), uint32_t(c), glm::vec4(0.0f)});
                     return uint32_t(remember.size() - 1);
                 };
                 auto addBeyond = [&](int32_t z) {
                     SurfaceVoxel v{openvdb::Coord(i, j, z), int32_t(o)};
                     const MemoEntry key{z, uint32_t(o), uint32_t(c), glm::vec4(0.0f)};
                     const auto hit = std::lower_bound(memo->begin(), memo->end(), key);
                     if (hit != memo->end() && !(key < *hit)) {
                         v.preset = uint32_t(presetRgba.size());
                         presetRgba.push_back(hit->rgba);
                     }
                     if (z == za || z == zn) v.memoSlot = rememberSlot(z);
                     surfaceVoxels.push_back(v);
                     ownerCols[c].push_back({z, z + 1, int32_t(o + 1)});
                 };
                 if (zb != INT32_MIN) addBeyond(zb);
                 for (const ZRun& r : rest) {
                     const ZRun w = clipped(r);
                     for (int32_t z = w.k0; z < w.k1; ++z) {
                         surfaceVoxels.push_back({openvdb::Coord(i, j, z), int32_t(o)});
                         if (far && z == zn) surfaceVoxels.back().memoSlot = rememberSlot(z);
                     }
                 }
                 if (za != INT32_MAX) addBeyond(za);
             });
    }
}

/// Phase 2: the block's owner runs (grid pieces, or runs per column with compact) and its solid
/// grids' pieces.
void emitOwnersAndSolids(const SliceWindow& window, BlockVoxels& voxels, BlockResult& res) {
    const VoxelizeSettings& settings = window.prepared.settings;
    const int solidSlots = window.prepared.solidSlots;
    const int32_t bi = voxels.bi, bj = voxels.bj;
    auto& ownerCols = voxels.ownerCols;
    auto& solidCols = voxels.solidCols;
    res.solids.resize(size_t(solidSlots));
    for (int c = 0; c < kLeaf * kLeaf; ++c)
        std::sort(ownerCols[c].begin(), ownerCols[c].end(),
                  [](const auto& x, const auto& y) { return x.k0 < y.k0; });
    if (settings.compact) {
        for (int c = 0; c < kLeaf * kLeaf; ++c) {
            for (const auto& r : ownerCols[c])
                res.ownerRuns.push_back({r.k0, r.k1, r.value});
            res.ownerStart[size_t(c) + 1] = uint32_t(res.ownerRuns.size());
        }
    } else {
        emitRuns(ownerCols, bi, bj, /*allowTiles=*/true, res.object);
    }
    for (int s = 0; s < solidSlots; ++s) {
        std::vector<ValueRun<bool>> cols[kLeaf * kLeaf];
        for (int c = 0; c < kLeaf * kLeaf; ++c)
            cols[c] = std::move(solidCols[size_t(s) * 64 + size_t(c)]);
        emitRuns(cols, bi, bj, /*allowTiles=*/true, res.solids[size_t(s)]);
    }
}

/// The RGBA of the surface voxels [s, e) of one object in one 8³ chunk, e returned: each
/// voxel's nearest point of its object's mesh (its colour, texture or vertex colours, then the
/// overrides), as ShadeSamples in scratch.samples[0, e − s) for the object's shader. The
/// candidate triangles of a chunk are few, and any closer than the reach bound can win.
size_t nearestSurfaceRgba(const SliceWindow& window, const std::vector<SurfaceVoxel>& surfaceVoxels,
                          size_t s, BlockScratch& scratch) {
    const std::vector<ObjectContext>& ctx = window.prepared.ctx;
    const std::vector<VoxelizeObject>& objects = *window.prepared.objects;
    const glm::dvec3 vs = window.prepared.settings.voxelSize;
    const glm::dvec3 printLo = window.printLo, printSize = window.printSize;
    const double reach = window.reach;
    auto known = [](const SurfaceVoxel& v) { return v.preset != UINT32_MAX; };
    std::vector<uint32_t>& candidates = scratch.candidates;
    std::vector<double>& candidateBoxes = scratch.candidateBoxes;
    std::vector<double>& gaps = scratch.gaps;
    std::vector<ShadeSample>& samples = scratch.samples;
    size_t e = s;
    const int32_t o = surfaceVoxels[s].object;
    const int32_t chunk = surfaceVoxels[s].ijk.z() / kLeaf;
    detail::Box box;
    while (e < surfaceVoxels.size() && surfaceVoxels[e].object == o && !known(surfaceVoxels[e]) &&
           surfaceVoxels[e].ijk.z() / kLeaf == chunk) {
        const openvdb::Coord& q = surfaceVoxels[e].ijk;
        box.extend(printLo + (glm::dvec3(q.x(), q.y(), q.z()) + 0.5) * vs);
        ++e;
    }
    box.lo -= glm::dvec3(reach);
    box.hi += glm::dvec3(reach);
    candidates.clear();
    ctx[size_t(o)].bvh->query(box, candidates);
    const MeshPart& mesh = objects[size_t(o)].mesh;
    // The candidates' boxes by coordinate (lo x, y, z, hi x, y, z; rows of an
    // even length Kp), so that a voxel's gaps to all of them are one
    // branch-free loop, two at a time.
    const size_t K = candidates.size(), Kp = (K + 1) & ~size_t(1);
    candidateBoxes.assign(6 * Kp, 1e300); // a padding box lies far off
    gaps.resize(Kp);
    for (size_t k = 0; k < K; ++k) {
        detail::Box tb;
        for (int corner = 0; corner < 3; ++corner)
            tb.extend(mesh.positions[mesh.triangles[candidates[k]][corner]]);
        for (int a = 0; a < 3; ++a) {
            candidateBoxes[size_t(a) * Kp + k] = tb.lo[a];
            candidateBoxes[size_t(3 + a) * Kp + k] = tb.hi[a];
        }
    }
    samples.resize(e - s);
    // Squared distance from p to candidate k's triangle, and its weights.
    auto toTriangle = [&](const glm::dvec3& p, size_t k, glm::dvec3& w) {
        const glm::uvec3 t = mesh.triangles[candidates[k]];
        const glm::dvec3& a = mesh.positions[t[0]];
        const glm::dvec3& bb = mesh.positions[t[1]];
        const glm::dvec3& cc = mesh.positions[t[2]];
        w = detail::closestPointBarycentric(p, a, bb, cc);
        const glm::dvec3 d = p - (w.x * a + w.y * bb + w.z * cc);
        return glm::dot(d, d);
    };
    // The previous voxel's nearest triangle (neighbouring voxels mostly share
    // it), as a candidate index: its distance to this voxel bounds the search
    // from the start. It is the distance of a candidate the loop reaches, so
    // every candidate that can attain the least distance is still examined, in
    // the same order, and the first of them wins as before.
    size_t previous = K;
    for (size_t v = s; v < e; ++v) {
        const openvdb::Coord& q = surfaceVoxels[v].ijk;
        const glm::dvec3 p = printLo + (glm::dvec3(q.x(), q.y(), q.z()) + 0.5) * vs;
        // Start from the bound: the surface crosses the segment to the outside
        // neighbour, so the nearest point is closer than one voxel step.
        double best = reach * reach;
        glm::dvec3 bestW(1, 0, 0);
        bool found = false;
        double bound = best, previousD2 = 0.0;
        glm::dvec3 previousW(1, 0, 0);
        if (previous < K) {
            previousD2 = toTriangle(p, previous, previousW);
            bound = std::min(bound, previousD2);
        }
        // Squared gaps from p to the candidates' boxes (the distance to a
        // triangle is at least its box's), in SSE2 without branches.
        const double* box = candidateBoxes.data();
        const __m128d zero = _mm_setzero_pd();
        auto axisGap = [&](size_t a, size_t k, __m128d pa) {
            const __m128d g = _mm_max_pd(_mm_sub_pd(_mm_loadu_pd(box + a * Kp + k), pa),
                                         _mm_sub_pd(pa, _mm_loadu_pd(box + (3 + a) * Kp + k)));
            const __m128d m = _mm_max_pd(g, zero);
            return _mm_mul_pd(m, m);
        };
        const __m128d px = _mm_set1_pd(p.x), py = _mm_set1_pd(p.y), pz = _mm_set1_pd(p.z);
        for (size_t k = 0; k < Kp; k += 2)
            _mm_storeu_pd(
                gaps.data() + k,
                _mm_add_pd(_mm_add_pd(axisGap(0, k, px), axisGap(1, k, py)), axisGap(2, k, pz)));
        size_t bestK = K;
        for (size_t k = 0; k < K; ++k) {
            glm::dvec3 w;
            double d2;
            if (k == previous) {
                d2 = previousD2, w = previousW;
            } else {
                if (gaps[k] > std::min(best, bound)) continue;
                d2 = toTriangle(p, k, w);
            }
            if (d2 < best || (d2 == best && !found)) {
                best = d2;
                bestW = w;
                bestK = k;
                found = true;
            }
        }
        previous = bestK;
        glm::vec4 c = found ? ctx[size_t(o)].color->at(candidates[bestK], bestW) : glm::vec4(1.0f);
        samples[v - s] = {p, (p - printLo) / printSize, withOverrides(objects[size_t(o)], c)};
    }
    return e;
}

/// Phase 3: the RGBA of every surface voxel of the block, in surfaceVoxels' order after it is
/// sorted by object, then remembered RGBA last, then chunk. Voxels whose RGBA a frontier
/// remembers take it.
std::vector<glm::vec4> colourBlock(const SliceWindow& window, BlockVoxels& voxels,
                                   BlockScratch& scratch) {
    const std::vector<VoxelizeObject>& objects = *window.prepared.objects;
    std::vector<SurfaceVoxel>& surfaceVoxels = voxels.surfaceVoxels;
    const std::vector<glm::vec4>& presetRgba = voxels.presetRgba;
    // Per object and 8³ chunk; voxels whose RGBA a frontier remembers form groups of their
    // own.
    auto known = [](const SurfaceVoxel& v) { return v.preset != UINT32_MAX; };
    std::stable_sort(surfaceVoxels.begin(), surfaceVoxels.end(),
                     [&](const SurfaceVoxel& x, const SurfaceVoxel& y) {
                         if (x.object != y.object) return x.object < y.object;
                         if (known(x) != known(y)) return known(y);
                         return x.ijk.z() / kLeaf < y.ijk.z() / kLeaf;
                     });
    std::vector<glm::vec4> rgba(surfaceVoxels.size());
    for (size_t s = 0; s < surfaceVoxels.size();) {
        size_t e = s;
        const int32_t o = surfaceVoxels[s].object;
        if (known(surfaceVoxels[s])) {
            for (; e < surfaceVoxels.size() && surfaceVoxels[e].object == o &&
                   known(surfaceVoxels[e]);
                 ++e)
                rgba[e] = presetRgba[surfaceVoxels[e].preset];
            s = e;
            continue;
        }
        e = nearestSurfaceRgba(window, surfaceVoxels, s, scratch);
        std::vector<ShadeSample>& samples = scratch.samples;
        if (objects[size_t(o)].shader)
            objects[size_t(o)].shader->shade(samples.data(), samples.size());
        for (size_t v = s; v < e; ++v)
            rgba[v] = clampRgba(samples[v - s].rgba);
        s = e;
    }
    return rgba;
}

/// Phase 4, with a frontier: what it remembers of the block for the next window. Returns the
/// block's surface voxels beyond the window and how many of them took a remembered RGBA.
std::pair<uint64_t, uint64_t> rememberFrontier(const SliceWindow& window, BlockVoxels& voxels,
                                               const std::vector<glm::vec4>& rgba) {
    const int32_t z0 = window.z0, z1 = window.z1;
    const std::vector<SurfaceVoxel>& surfaceVoxels = voxels.surfaceVoxels;
    auto& remember = voxels.remember;
    const auto& presetRgba = voxels.presetRgba;
    SliceFrontier::Memo::Block* memoBlock = voxels.memoBlock;
    const int side = voxels.side;
    const auto* memo = voxels.memo;
    std::pair<uint64_t, uint64_t> counts{0, 0};
    if (memo) {
        uint64_t beyondCount = 0;
        for (size_t v = 0; v < surfaceVoxels.size(); ++v) {
            const SurfaceVoxel& sv = surfaceVoxels[v];
            if (sv.memoSlot != UINT32_MAX) remember[sv.memoSlot].rgba = rgba[v];
            const int32_t z = sv.ijk.z();
            if (z < z0 || z >= z1) ++beyondCount;
        }
        counts = {beyondCount, uint64_t(presetRgba.size())};
        std::sort(remember.begin(), remember.end());
        memoBlock->entries = std::move(remember);
        memoBlock->side = side;
    }
    return counts;
}

/// Phase 5: the surface, colour and alpha leaves (or the compact SurfaceRgba), one per 8³ chunk
/// that holds surface voxels, and the raw tones' leaves.
void emitSurfaceLeaves(const SliceWindow& window, const BlockVoxels& voxels,
                       const std::vector<glm::vec4>& rgba, BlockScratch& scratch,
                       BlockResult& res) {
    const VoxelizeSettings& settings = window.prepared.settings;
    const std::vector<VoxelizeObject>& objects = *window.prepared.objects;
    const bool anyTone = window.prepared.anyTone;
    const std::vector<SurfaceVoxel>& surfaceVoxels = voxels.surfaceVoxels;
    const int32_t bi = voxels.bi, bj = voxels.bj;
    std::array<glm::vec4, 512>& leafRgba = scratch.leafRgba;
    std::vector<std::pair<int32_t, size_t>> chunkOf; // (chunk z, voxel index)
    chunkOf.reserve(surfaceVoxels.size());
    for (size_t v = 0; v < surfaceVoxels.size(); ++v)
        chunkOf.emplace_back(surfaceVoxels[v].ijk.z() / kLeaf, v);
    std::sort(chunkOf.begin(), chunkOf.end());
    if (settings.compact) res.rgba.values.reserve(surfaceVoxels.size());
    for (size_t s = 0; s < chunkOf.size();) {
        const size_t chunkBegin = s;
        const int32_t cz = chunkOf[s].first;
        const openvdb::Coord origin(bi * kLeaf, bj * kLeaf, cz * kLeaf);
        auto* sl = new openvdb::BoolTree::LeafNodeType(origin, false, false);
        if (settings.compact) {
            // The leaf's RGBA in offset order, as the grids would hold them.
            std::array<glm::vec4, 512>& byOffset = leafRgba;
            for (; s < chunkOf.size() && chunkOf[s].first == cz; ++s) {
                const size_t v = chunkOf[s].second;
                const openvdb::Index off = sl->coordToOffset(surfaceVoxels[v].ijk);
                sl->setValueOn(off, true);
                byOffset[off] = rgba[v];
            }
            std::array<uint64_t, 8> mask{};
            std::array<glm::vec4, 512> packed;
            size_t count = 0;
            for (auto it = sl->getValueMask().beginOn(); it; ++it) {
                const openvdb::Index off = it.pos();
                mask[off >> 6] |= uint64_t(1) << (off & 63);
                packed[count++] = byOffset[off];
            }
            res.rgba.add(origin, mask, packed.data(), count);
        } else {
            auto* cl = new openvdb::Vec3STree::LeafNodeType(origin, openvdb::Vec3s(0.0f), false);
            auto* al = new openvdb::FloatTree::LeafNodeType(origin, 0.0f, false);
            for (; s < chunkOf.size() && chunkOf[s].first == cz; ++s) {
                const size_t v = chunkOf[s].second;
                const openvdb::Coord& q = surfaceVoxels[v].ijk;
                const openvdb::Index off = sl->coordToOffset(q);
                sl->setValueOn(off, true);
                cl->setValueOn(off, openvdb::Vec3s(rgba[v].r, rgba[v].g, rgba[v].b));
                al->setValueOn(off, rgba[v].a);
            }
            res.color.leaves.push_back(cl);
            res.alpha.leaves.push_back(al);
        }
        res.surface.leaves.push_back(sl);
        if (anyTone)
            emitToneLeaves(objects, surfaceVoxels, chunkOf, chunkBegin, s, origin, res.tone);
    }
}

/// Phase 6: the blocks' pieces, in block order, into the window's grids (in parallel, one task
/// per grid).
SurfaceVolume assembleVolume(const SliceWindow& window, std::vector<BlockResult>& results,
                             const std::vector<size_t>& active) {
    const VoxelizePrelude::Impl& prepared = window.prepared;
    const VoxelizeSettings& settings = prepared.settings;
    const VoxelizePlan& plan = prepared.plan;
    const std::vector<ObjectContext>& ctx = prepared.ctx;
    const std::vector<uint64_t>& blocks = prepared.blocks;
    const bool anyTone = prepared.anyTone;
    const size_t n = prepared.objects->size();
    SurfaceVolume out;
    out.voxelSize = settings.voxelSize;
    out.originMm = plan.originMm;
    out.dims = plan.dims;
    out.transform = printTransform(out.voxelSize, out.originMm);
    out.object = openvdb::Int32Grid::create(0);
    out.surface = openvdb::BoolGrid::create(false);
    out.color = openvdb::Vec3SGrid::create(openvdb::Vec3s(0.0f));
    out.alpha = openvdb::FloatGrid::create(0.0f);
    if (settings.compact) {
        out.surfaceRgba = std::make_shared<SurfaceRgba>();
        size_t leaves = 0, values = 0;
        for (const BlockResult& r : results) {
            leaves += r.rgba.leaves.size();
            values += r.rgba.values.size();
        }
        out.surfaceRgba->leaves.reserve(leaves);
        out.surfaceRgba->values.reserve(values);
        out.ownerRuns = std::make_shared<OwnerRuns>();
    }
    if (anyTone)
        for (auto& g : out.tone)
            g = openvdb::FloatGrid::create(kNoTone);
    {
        StageTimer timer("assemble");
        for (size_t o = 0; o < n; ++o) {
            if (ctx[o].solidSlot < 0) continue;
            auto g = openvdb::BoolGrid::create(false);
            g->setName("solid." + std::to_string(o + 1));
            out.solids.push_back(g);
        }
        out.objects = prepared.info;
        // Each grid takes its pieces from every block in block order, the grids side by side.
        std::vector<std::function<void()>> grids;
        auto pieces = [&](auto member, auto& tree, bool prune) {
            grids.push_back([&, member, prune] {
                for (BlockResult& r : results)
                    member(r).insertInto(tree);
                if (prune) openvdb::tools::prune(tree);
            });
        };
        pieces(
            [](BlockResult & r) -> auto& { return r.object; }, out.object->tree(), true);
        pieces(
            [](BlockResult & r) -> auto& { return r.surface; }, out.surface->tree(), false);
        pieces(
            [](BlockResult & r) -> auto& { return r.color; }, out.color->tree(), false);
        pieces(
            [](BlockResult & r) -> auto& { return r.alpha; }, out.alpha->tree(), false);
        if (anyTone)
            for (size_t c = 0; c < 5; ++c)
                pieces(
                    [c](BlockResult & r) -> auto& { return r.tone[c]; }, out.tone[c]->tree(),
                    false);
        for (size_t g = 0; g < out.solids.size(); ++g)
            pieces(
                [g](BlockResult & r) -> auto& { return r.solids[g]; }, out.solids[g]->tree(), true);
        if (out.ownerRuns)
            grids.push_back([&] {
                // Blocks cover disjoint columns: count each column's runs, then place them.
                OwnerRuns& owners = *out.ownerRuns;
                const size_t W = size_t(plan.dims.x), H = size_t(plan.dims.y);
                owners.width = plan.dims.x;
                owners.columnStart.assign(W * H + 1, 0);
                auto columnOf = [&](size_t r, int c) { // column c of results[r]'s block
                    const uint64_t key = blocks[active[r]];
                    const size_t x = size_t(key & 0xffffffffu) * kLeaf + size_t(c >> 3);
                    const size_t y = size_t(key >> 32) * kLeaf + size_t(c & 7);
                    return x < W && y < H ? y * W + x : SIZE_MAX;
                };
                for (size_t b = 0; b < results.size(); ++b)
                    for (int c = 0; c < kLeaf * kLeaf; ++c) {
                        const size_t col = columnOf(b, c);
                        if (col != SIZE_MAX)
                            owners.columnStart[col + 1] = results[b].ownerStart[size_t(c) + 1] -
                                                          results[b].ownerStart[size_t(c)];
                    }
                for (size_t c = 0; c < W * H; ++c)
                    owners.columnStart[c + 1] += owners.columnStart[c];
                owners.runs.resize(owners.columnStart.back());
                for (size_t b = 0; b < results.size(); ++b) {
                    BlockResult& r = results[b];
                    for (int c = 0; c < kLeaf * kLeaf; ++c) {
                        const size_t col = columnOf(b, c);
                        if (col == SIZE_MAX) continue;
                        std::copy(r.ownerRuns.begin() + r.ownerStart[size_t(c)],
                                  r.ownerRuns.begin() + r.ownerStart[size_t(c) + 1],
                                  owners.runs.begin() + owners.columnStart[col]);
                    }
                    r.ownerRuns = {}; // free the block's copy as it goes
                }
            });
        if (out.surfaceRgba)
            grids.push_back([&] {
                for (BlockResult& r : results) {
                    for (const SurfaceRgba::Leaf& leaf : r.rgba.leaves)
                        out.surfaceRgba->add(leaf.origin, leaf.mask,
                                             r.rgba.values.data() + leaf.first, leaf.count());
                    r.rgba = SurfaceRgba(); // free the block's copy as it goes
                }
                out.surfaceRgba->finish();
            });
        tbb::parallel_for(size_t(0), grids.size(), [&](size_t g) { grids[g](); });

        results.clear();
    }
    out.object->setName("object");
    out.surface->setName("surface");
    out.color->setName("color");
    out.alpha->setName("alpha");
    for (openvdb::GridBase::Ptr g : std::initializer_list<openvdb::GridBase::Ptr>{
             out.object, out.surface, out.color, out.alpha})
        g->setTransform(out.transform);
    for (auto& g : out.solids)
        g->setTransform(out.transform);
    for (size_t c = 0; c < 5; ++c)
        if (out.tone[c]) {
            out.tone[c]->setName(kToneGridNames[c]);
            out.tone[c]->setTransform(out.transform);
        }
    out.object->setGridClass(openvdb::GRID_UNKNOWN);
    return out;
}

} // namespace

SurfaceVolume voxelizeSlices(const VoxelizePrelude& prelude, int32_t z0, int32_t z1,
                             const std::vector<char>& include, SliceFrontier* frontier) {
    const VoxelizePrelude::Impl& prepared = *prelude.mImpl;
    const std::vector<VoxelizeObject>& objects = *prepared.objects;
    const VoxelizeSettings& settings = prepared.settings;
    const VoxelizePlan& plan = prepared.plan;
    const std::vector<uint64_t>& blocks = prepared.blocks;
    const size_t n = objects.size();
    if (!include.empty() && include.size() != n)
        throw Error("the object selection has " + std::to_string(include.size()) + " entries for " +
                    std::to_string(n) + " objects");
    z0 = std::max(z0, 0);
    z1 = std::min(z1, plan.dims.z);
    // The objects whose nearest surface voxels beyond the window are added, and what the
    // frontier remembers of earlier windows.
    static const std::vector<char> kNone;
    const std::vector<char>& beyond = frontier ? frontier->objects() : kNone;
    if (frontier) {
        if (beyond.size() != n)
            throw Error("the frontier has " + std::to_string(beyond.size()) + " entries for " +
                        std::to_string(n) + " objects");
        for (size_t o = 0; o < n; ++o)
            if (beyond[o] && !(include.empty() || include[o]))
                throw Error("the frontier covers object " + std::to_string(o + 1) +
                            ", which the window leaves out");
        frontier->memo().byBlock.resize(blocks.size());
    }
    const glm::dvec3 vs = settings.voxelSize;
    const SliceWindow window{prepared,
                             include,
                             beyond,
                             frontier,
                             z0,
                             z1,
                             frontier ? frontier->nextZ0 : INT32_MAX,
                             plan.originMm,
                             glm::dvec3(plan.dims) * vs,
                             std::max({vs.x, vs.y, vs.z}) * (1.0 + 1e-6)};
    std::atomic<uint64_t> beyondVoxels{0}, beyondRemembered{0};

    // The blocks whose runs reach the slices asked for, ascending; results[r] is active[r]'s.
    // With a frontier, also every block that holds an object it covers: the nearest surface
    // voxel of a slice's voxel may lie in any column of its object.
    std::vector<size_t> active;
    for (size_t b = 0; b < blocks.size(); ++b) {
        bool wanted = prepared.blockZ[b].second > z0 && prepared.blockZ[b].first < z1;
        for (auto [it, end] = prepared.objectsOf(b); !wanted && !beyond.empty() && it != end; ++it)
            wanted = window.isBeyond(*it);
        if (wanted) active.push_back(b);
    }
    std::vector<BlockResult> results(active.size());
    {
        StageTimer timer("surface");
        Progress progress("voxelize", active.size());
        tbb::parallel_for(tbb::blocked_range<size_t>(0, active.size(), 4),
                          [&](const tbb::blocked_range<size_t>& range) {
                              BlockScratch scratch;
                              for (size_t r = range.begin(); r != range.end(); ++r) {
                                  BlockVoxels voxels;
                                  collectBlock(window, active[r], scratch, voxels);
                                  emitOwnersAndSolids(window, voxels, results[r]);
                                  const std::vector<glm::vec4> rgba =
                                      colourBlock(window, voxels, scratch);
                                  if (voxels.memo) {
                                      const auto [far, remembered] =
                                          rememberFrontier(window, voxels, rgba);
                                      beyondVoxels += far;
                                      beyondRemembered += remembered;
                                  }
                                  emitSurfaceLeaves(window, voxels, rgba, scratch, results[r]);
                                  progress.advance();
                              }
                          });
    }

    if (frontier) {
        frontier->lastVoxels = beyondVoxels.load();
        frontier->lastRemembered = beyondRemembered.load();
    }
    return assembleVolume(window, results, active);
}

std::optional<glm::vec4> uniformSurfaceRgba(const VoxelizeObject& obj) {
    if (!obj.rgba || obj.shader) return std::nullopt;
    return clampRgba(withOverrides(obj, glm::vec4(1.0f)));
}

SurfaceVolume voxelize(std::vector<VoxelizeObject>& objects, const VoxelizeSettings& settings,
                       TextureSampler& textures) {
    const std::unique_ptr<VoxelizePrelude> prelude =
        prepareVoxelization(objects, settings, textures);
    return voxelizeSlices(*prelude, 0, prelude->plan().dims.z);
}

} // namespace metamer
