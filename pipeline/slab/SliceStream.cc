// The slice stream: per slice, the owner plane from the object grid, then per object (track)
// a two-pass squared Euclidean distance transform over the sites the column lists give:
// along columns (y) first, then along rows (x), eight columns or rows at a time in the lanes
// of one vector (LaneEnvelope.h).
//
// Exactness, for objects whose boundary is all their own surface and for those with a shared
// boundary: docs/design.md §"Exactness of the distance".
#include <metamer/slab/SliceStream.h>

#include "ColumnLists.h"
#include "LaneEnvelope.h"
#include "PlaneEvents.h"
#include "PlaneReader.h"

#include <metamer/core/Error.h>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <memory>
#include <string>

namespace metamer {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Inclusive index rectangle of a slice; empty when x0 > x1.
struct Rect {
    int32_t x0 = INT32_MAX, x1 = INT32_MIN, y0 = INT32_MAX, y1 = INT32_MIN;
    bool empty() const { return x0 > x1; }
    void add(int32_t xa, int32_t xb, int32_t ya, int32_t yb) {
        x0 = std::min(x0, xa);
        x1 = std::max(x1, xb);
        y0 = std::min(y0, ya);
        y1 = std::max(y1, yb);
    }
    void add(const Rect& r) {
        if (!r.empty()) add(r.x0, r.x1, r.y0, r.y1);
    }
};

/// Positions a lane transform must cover for values below a cap: a site f < cap² gives a
/// value below the cap only fewer than this many positions away (spacing mm apart).
inline int32_t reach(double capMm, double spacing) {
    return int32_t(std::min(std::floor(capMm / spacing), 1e9)) + 1;
}

/// The stretches of positions lo..hi within `r` positions of one where below(i) (a value
/// below cap² in some lane), merged where they touch, into `out` in ascending order. Outside them
/// the full transform's values are at the cap or above, and the sites outside them are parabolas at
/// the cap or above everywhere: transforming each stretch alone gives the same value and feature,
/// bit for bit, wherever the full transform's value is below the cap (that site, and every site
/// tying with it, lies in the stretch; the envelope's segments there are the same ones).
template <typename Below>
void capSegments(Below below, int32_t lo, int32_t hi, int32_t r,
                 std::vector<std::pair<int32_t, int32_t>>& out) {
    out.clear();
    for (int32_t i = lo; i <= hi; ++i) {
        if (!below(i)) continue;
        const int32_t a = std::max(lo, i - r), b = std::min(hi, i + r);
        if (!out.empty() && a <= out.back().second + 1)
            out.back().second = b;
        else
            out.emplace_back(a, b);
    }
}

constexpr uint32_t kNoGroup = UINT32_MAX;

/// The group of object id in column x of a row (columnGroups: the row's first groups), or
/// kNoGroup where the column holds no surface voxel of the object.
inline uint32_t groupOf(const detail::ColumnLists::Group* groups, const uint32_t* columnGroups,
                        int32_t x, int32_t id) {
    for (uint32_t g = columnGroups[x], e = columnGroups[x + 1]; g < e; ++g)
        if (groups[g].object == id) return g;
    return kNoGroup;
}

/// Whether any of the eight values at v is below cap2.
inline bool anyBelow(const double* v, double cap2) {
    bool below = false;
    for (int k = 0; k < detail::kLanes; ++k)
        below |= v[k] < cap2;
    return below;
}

/// One object's track: what its domain is and, for a shared boundary, its sites by row.
struct Track {
    int32_t id = 0;
    bool shared = false;   // boundaryShared: the full-footprint domain
    bool hasSolid = false; // solid.<id> given, else the domain is the owned voxels
    detail::PlaneEvents<uint8_t> solidEvents; // solid.<id>'s planes as changes
    Rect solidColumns;                        // columns ever inside the solid
    // Columns the object ever owns or has in its solid: the rectangle of the worker's
    // per-track planes (solid membership, wake slices), so that a small part costs its own
    // rectangle, not the print's W·H.
    Rect footprint;
    int32_t blockX0 = 0, blocksPerRow = 0; // footprint's lane blocks: x0 / 8, count

    /// Index of (x, y) in a solid plane over the footprint.
    size_t planeIndex(int32_t x, int32_t y) const {
        return size_t(y - footprint.y0) * size_t(footprint.x1 - footprint.x0 + 1) +
               size_t(x - footprint.x0);
    }
    size_t planeSize() const {
        return footprint.empty() ? 0
                                 : size_t(footprint.x1 - footprint.x0 + 1) *
                                       size_t(footprint.y1 - footprint.y0 + 1);
    }
    /// The wake slices of row y, from the footprint's first lane block (blockX0) on.
    int32_t* wakeRow(std::vector<int32_t>& wake, int32_t y) const {
        return wake.data() + size_t(y - footprint.y0) * size_t(blocksPerRow);
    }
    // Shared boundary only: the object's surface columns in (y, x) order.
    std::vector<uint32_t> rowStart; // H + 1, into siteX / siteGroup
    std::vector<int32_t> siteX;
    std::vector<uint32_t> siteGroup;
    Rect siteColumns; // the extent of the sites
    // setDistanceCap: the payload of voxels at the cap or farther, kNoPayload for exact ones.
    uint32_t capPayload = kNoPayload;
};

/// One row of a track's solid plane: has(x) is whether (x, y) lies in the solid (false outside
/// the footprint, and for a track without a solid grid).
struct SolidRow {
    const uint8_t* row = nullptr; // x0's entry; valid on [x0, x1]
    int32_t x0 = 0, x1 = -1;
    bool has(int32_t x) const { return row && x >= x0 && x <= x1 && row[x - x0]; }
};

/// Per-thread scratch: the lane transform's buffers and eight rows transposed to
/// position-major lanes (index x·8 + row) for the second pass, over the padded width (the
/// transposes move whole 8 × 8 tiles).
struct Scratch {
    detail::LaneScratch lanes;
    std::vector<double> laneIn, laneOut; // Wp × 8
    std::vector<uint32_t> laneInFeature, laneOutFeature;
    std::vector<std::pair<int32_t, int32_t>> segments; // capSegments' stretches
    bool ready = false;

    void reserve(int32_t paddedWidth, int32_t height) {
        if (ready) return;
        lanes.reserve(size_t(std::max(paddedWidth, height)));
        const size_t n = size_t(paddedWidth) * size_t(detail::kLanes);
        laneIn.resize(n);
        laneOut.resize(n);
        laneInFeature.resize(n);
        laneOutFeature.resize(n);
        ready = true;
    }
};

/// Everything the computation of one slice changes: the owner and solid planes (brought
/// forward slice by slice), the column lists' pointers, the per-slice buffers. Two workers
/// compute two neighbouring slices at once; each result depends on its slice alone.
struct Worker {
    std::vector<int32_t> ownerPlane;              // owners in slice planeZ
    std::vector<std::vector<uint8_t>> solidPlane; // per track: its solid there (over its
                                                  // footprint, Track::planeIndex), or empty
    int32_t planeZ = -1;                          // the slice the planes hold
    detail::ColumnCursors cursors;
    // The current track's sites and its column pass's results, row-major with W padded to
    // whole lane blocks (index y·Wp + x); +∞ where there is none.
    std::vector<double> siteF, passF;               // mm²
    std::vector<uint32_t> siteFeature, passFeature; // payload indices
    std::vector<int32_t> rowX0, rowX1;              // the extent of each row's transform
    // Capped tracks: per row and block of eight columns, whether a site is below the cap
    // (index y·Wp/8 + x/8), so that the column pass finds its stretches without reading
    // siteF down the columns.
    std::vector<uint8_t> nearBlock;
    // Capped solid tracks: per track, row and block of eight columns (index y·Wp/8 + x/8),
    // a slice before which no surface voxel of the track's object in the block's columns can
    // be below the cap; until then buildSites skips the block's sites (they are at the cap or
    // above, and such sites change no value below it). Empty for other tracks.
    std::vector<std::vector<int32_t>> wake;
    std::vector<Rect> owned; // per track: the voxels it owns in the slice
    tbb::enumerable_thread_specific<std::vector<Rect>> ownedLocal;

    size_t memoryBytes() const {
        size_t bytes = ownerPlane.capacity() * 4 + nearBlock.capacity() +
                       (siteF.capacity() + passF.capacity()) * 8 +
                       (siteFeature.capacity() + passFeature.capacity()) * 4 +
                       cursors.groups.capacity() * sizeof(detail::ColumnLists::Group) +
                       cursors.groupCursor.capacity() * 4;
        for (const auto& p : solidPlane)
            bytes += p.capacity();
        for (const auto& v : wake)
            bytes += v.capacity() * 4;
        return bytes;
    }
};

} // namespace

/// Working memory handed from a finished stream to the next (SliceStream::releaseBuffers).
struct SliceStreamBuffers {
    int32_t width = 0, height = 0;
    std::vector<std::unique_ptr<Worker>> workers;
    Slice ahead;
};

namespace {

/// Where the constructor gets its grids: the volume in memory, or the file read grid by grid
/// (and the payload attributes a leaf layer at a time), so that no more than one grid is held.
struct GridSource {
    const SurfaceVolume* volume = nullptr; // in memory, or
    std::string path;                      // read from this file
    mutable double readSeconds = 0;        // spent reading the file

    template <typename GridT>
    typename GridT::ConstPtr grid(const std::string& name, const typename GridT::Ptr& held) const {
        if (volume) return held;
        const auto t0 = std::chrono::steady_clock::now();
        auto g = read<GridT>(name, /*delayLoad=*/false);
        readSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return g;
    }

    template <typename GridT>
    typename GridT::Ptr read(const std::string& name, bool delayLoad) const {
        auto g = openvdb::gridPtrCast<GridT>(readSurfaceGrid(path, name, delayLoad));
        if (!g) throw InputError("read " + path + ": grid '" + name + "' has the wrong type");
        return g;
    }

    /// fill(begin, end, tree) for every payload, payloads ordered by z. From a file the grid
    /// is read with delayed loading and visited one leaf layer (8 slices) at a time, whose
    /// leaves are then dropped: the values held are one layer's (plus the mapped file pages
    /// touched), not the grid's, which is ~100 B per surface voxel for a colour grid.
    template <typename GridT, typename Fill>
    void fillPayloads(const std::string& name, const typename GridT::Ptr& held,
                      const PayloadTable& payloads, Fill fill) const {
        if (payloads.voxel.empty()) return;
        if (volume) {
            fill(size_t(0), payloads.voxel.size(), held->tree());
            return;
        }
        const auto t0 = std::chrono::steady_clock::now();
        auto g = read<GridT>(name, /*delayLoad=*/true);
        using TreeT = typename GridT::TreeType;
        using LeafT = typename TreeT::LeafNodeType;
        TreeT& tree = g->tree();
        // Leaf origins by layer (origin z), ascending.
        std::vector<openvdb::Coord> origins;
        origins.reserve(tree.leafCount());
        for (auto leaf = tree.cbeginLeaf(); leaf; ++leaf)
            origins.push_back(leaf->origin());
        std::sort(origins.begin(), origins.end(),
                  [](const openvdb::Coord& a, const openvdb::Coord& b) { return a.z() < b.z(); });
        size_t next = 0;
        const int32_t zFirst = payloads.voxel.front().z() & ~int32_t(LeafT::DIM - 1);
        const int32_t zLast = payloads.voxel.back().z();
        for (int32_t z0 = zFirst; z0 <= zLast; z0 += int32_t(LeafT::DIM)) {
            const auto [b, e] = detail::payloadRange(payloads, z0, z0 + int32_t(LeafT::DIM) - 1);
            if (b < e) fill(b, e, static_cast<const TreeT&>(tree));
            // Drop the layer's leaves (and any below it, which no payload needs).
            for (; next < origins.size() && origins[next].z() < z0 + int32_t(LeafT::DIM); ++next)
                delete tree.root().template stealNode<LeafT>(origins[next], tree.background(),
                                                             false);
        }
        readSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
};

} // namespace

struct SliceStream::Impl {
    detail::PlaneEvents<int32_t> ownerEvents; // the object grid's planes as changes
    int32_t width = 0, height = 0, depth = 0;
    int32_t zBegin = 0, zEnd = 0, zNext = 0;
    glm::dvec3 voxel{1.0};
    PayloadTable payloads;
    detail::ColumnLists lists;
    std::vector<int32_t> slotOfId; // object ID → index into tracks, −1 unknown
    std::vector<Track> tracks;

    int32_t paddedWidth = 0;
    // workers[0] computes every slice asked for; workers[1], where two threads are there,
    // the one after it at the same time, into `ahead`, which the next call hands out.
    std::vector<std::unique_ptr<Worker>> workers;
    Slice ahead;
    int32_t aheadZ = -1;           // the slice `ahead` holds, or −1
    std::exception_ptr aheadError; // what computing it threw
    tbb::enumerable_thread_specific<Scratch> scratch;

    Scratch& localScratch() {
        Scratch& s = scratch.local();
        s.reserve(paddedWidth, height);
        return s;
    }

    SurfaceVolume info; // the volume's layout: metadata and objects, no grids held
    double readSeconds = 0;
    double capMm = kInf;  // setDistanceCap: exact only below capMm, for the capped tracks
    bool started = false; // next() was called

    void build(const SurfaceVolume& v, const SliceStreamOptions& options, const GridSource& source);
    SolidRow solidRow(const Worker& w, size_t slot, int32_t y) const {
        const Track& t = tracks[slot];
        SolidRow r;
        if (!t.hasSolid || t.footprint.empty() || y < t.footprint.y0 || y > t.footprint.y1)
            return r;
        r.row = w.solidPlane[slot].data() + t.planeIndex(t.footprint.x0, y);
        r.x0 = t.footprint.x0;
        r.x1 = t.footprint.x1;
        return r;
    }
    void compute(Worker& w, int32_t zs, Slice& out);
    void advancePlanes(Worker& w, int32_t zs);
    void readOwners(Worker& w, int32_t zs, Slice& out);
    void solidTrack(Worker& w, size_t slot, int32_t zs, Slice& out);
    void buildSites(Worker& w, size_t slot, const Rect& box, int32_t xa, int32_t xe, int32_t zs,
                    const Slice& out);
    void markNearBlocks(Worker& w, int32_t y, int32_t xa, int32_t xe) const;
    void buildCappedSites(Worker& w, size_t slot, const Rect& box, int32_t xa, int32_t xe,
                          int32_t zs, const Slice& out);
    void columnsFirstPass(Worker& w, const Rect& box, int32_t xa, int32_t xe, bool capped);
    void rowsSecondPass(Worker& w, const Rect& box, int32_t id, uint32_t capPayload, Slice& out);
    void sharedTrack(Worker& w, size_t slot, int32_t zs, Slice& out);
};

// Brings the owner and solid planes to slice zs (ascending between calls): applies the
// changes of every slice after the one they hold. An owner the object table lacks is an
// error of the slice where it first appears.
void SliceStream::Impl::advancePlanes(Worker& w, int32_t zs) {
    for (int32_t z = w.planeZ + 1; z <= zs; ++z) {
        int32_t* owners = w.ownerPlane.data();
        for (uint32_t e = ownerEvents.begin(z), end = ownerEvents.end(z); e < end; ++e) {
            const int32_t id = ownerEvents.value(e);
            const uint32_t c = ownerEvents.column(e);
            if (id < 0 || size_t(id) >= slotOfId.size() || (id != 0 && slotOfId[size_t(id)] < 0))
                throw InputError("voxel (" + std::to_string(c % uint32_t(width)) + ", " +
                                 std::to_string(c / uint32_t(width)) + ", " + std::to_string(z) +
                                 ") has object ID " + std::to_string(id) +
                                 ", which the file's object table lacks");
            owners[c] = id;
        }
        for (size_t slot = 0; slot < tracks.size(); ++slot) {
            const Track& t = tracks[slot];
            if (!t.hasSolid) continue;
            uint8_t* plane = w.solidPlane[slot].data();
            const uint32_t W = uint32_t(width);
            for (uint32_t e = t.solidEvents.begin(z), end = t.solidEvents.end(z); e < end; ++e) {
                const uint32_t c = t.solidEvents.column(e);
                plane[t.planeIndex(int32_t(c % W), int32_t(c / W))] = t.solidEvents.value(e);
            }
        }
    }
    w.planeZ = std::max(w.planeZ, zs);
}

// The owner plane, the values of empty voxels, and per track the rectangle of the voxels it
// owns in this slice.
void SliceStream::Impl::readOwners(Worker& w, int32_t zs, Slice& out) {
    advancePlanes(w, zs);
    const size_t W = size_t(width);
    for (auto& local : w.ownedLocal)
        local.assign(tracks.size(), Rect());
    const int32_t* owners = w.ownerPlane.data();
    tbb::parallel_for(
        tbb::blocked_range<int32_t>(0, height, 16), [&](const tbb::blocked_range<int32_t>& rows) {
            const size_t b = size_t(rows.begin()) * W, n = size_t(rows.size()) * W;
            std::memcpy(out.object.data() + b, owners + b, n * sizeof(int32_t));
            std::memset(out.distance.data() + b, 0, n * sizeof(float));
            std::memset(out.payload.data() + b, 0xff, n * sizeof(uint32_t)); // kNoPayload
            std::vector<Rect>& rects = w.ownedLocal.local();
            if (rects.size() != tracks.size()) rects.assign(tracks.size(), Rect());
            for (int32_t y = rows.begin(); y != rows.end(); ++y) {
                const int32_t* row = owners + size_t(y) * W;
                for (int32_t x = 0; x < width;) {
                    const int32_t id = row[x];
                    int32_t e = x + 1;
                    while (e < width && row[e] == id)
                        ++e;
                    if (id != 0) rects[size_t(slotOfId[size_t(id)])].add(x, e - 1, y, y);
                    x = e;
                }
            }
        });
    w.owned.assign(tracks.size(), Rect());
    for (const auto& local : w.ownedLocal)
        for (size_t t = 0; t < local.size(); ++t)
            w.owned[t].add(local[t]);
}

// Domain = the solid: solid.<id>, or the owned voxels where the object has no solid grid.
// Three steps, each parallel and each writing only what it owns, so that the result does not
// depend on the thread count:
//  1. sites: per domain voxel the squared z distance to the nearest surface voxel of the
//     object in its column and that voxel's payload (+∞ elsewhere), into siteF / siteFeature;
//  2. along columns (y), eight neighbouring columns at a time in the lanes of one vector
//     (LaneEnvelope.h), over the y extent of their domain; the plane passF / passFeature;
//  3. along rows (x), eight rows at a time, over the x extent of their domain; the square root
//     goes to the owned voxels.
// Columns first, then rows; step 3 takes every finite pass-1 value in its range as a site, also
// outside the domain: why both are exact is docs/design.md §"Exactness of the distance".
void SliceStream::Impl::solidTrack(Worker& w, size_t slot, int32_t zs, Slice& out) {
    const Track& track = tracks[slot];
    const int32_t id = track.id;
    Rect box = w.owned[slot];
    // The solid contains the owned voxels; the union guards against a file where it does not.
    if (track.hasSolid) box.add(track.solidColumns);
    // Whole lane blocks of columns: siteF is +∞ in the lanes outside the box.
    const int32_t xa = box.x0 / detail::kLanes * detail::kLanes;
    const int32_t xe =
        std::min(paddedWidth, (box.x1 + detail::kLanes) / detail::kLanes * detail::kLanes);
    if (track.capPayload != kNoPayload)
        buildCappedSites(w, slot, box, xa, xe, zs, out);
    else
        buildSites(w, slot, box, xa, xe, zs, out);
    columnsFirstPass(w, box, xa, xe, track.capPayload != kNoPayload);
    rowsSecondPass(w, box, id, track.capPayload, out);
}

// Step 1 of solidTrack, one row per iteration; also the domain's extent in each row.
void SliceStream::Impl::buildSites(Worker& w, size_t slot, const Rect& box, int32_t xa, int32_t xe,
                                   int32_t zs, const Slice& out) {
    const Track& track = tracks[slot];
    const int32_t id = track.id;
    const size_t W = size_t(width), Wp = size_t(paddedWidth);
    const double sz = voxel.z;
    tbb::parallel_for(tbb::blocked_range<int32_t>(box.y0, box.y1 + 1, 4),
                      [&](const tbb::blocked_range<int32_t>& rows) {
                          // Locals, so that the stores below cannot make the compiler reload them.
                          const detail::ColumnLists& l = lists;
                          detail::ColumnCursors& c = w.cursors;
                          detail::ColumnLists::Group* groups = c.groups.data();
                          const int32_t* ids = out.object.data();
                          for (int32_t y = rows.begin(); y != rows.end(); ++y) {
                              const size_t row = size_t(y) * W;
                              const int32_t* owner = ids + row;
                              const SolidRow solid = solidRow(w, slot, y);
                              const uint32_t* columnGroups = l.columnGroups.data() + row;
                              double* f = w.siteF.data() + size_t(y) * Wp;
                              uint32_t* feat = w.siteFeature.data() + size_t(y) * Wp;
                              std::fill(f + xa, f + xe, kInf);
                              int32_t first = INT32_MAX, last = INT32_MIN;
                              for (int32_t x = box.x0; x <= box.x1; ++x) {
                                  if (owner[x] != id && !solid.has(x)) continue;
                                  first = std::min(first, x);
                                  last = x;
                                  const uint32_t g = groupOf(groups, columnGroups, x, id);
                                  if (g == kNoGroup)
                                      continue; // no surface voxel of the object in this column
                                  const detail::ColumnLists::Group& nearest = c.advance(g, zs);
                                  const double dz = double(nearest.z - zs) * sz;
                                  f[x] = dz * dz;
                                  feat[x] = nearest.payload;
                              }
                              w.rowX0[size_t(y)] = first;
                              w.rowX1[size_t(y)] = last;
                          }
                      });
}

// buildSites for a capped track, by blocks of eight columns with their wake slices: a block
// whose wake lies ahead contributes only to the domain's extent; the others are examined
// whole, also their columns outside the domain (which may join it at any later slice), so
// that their cursors follow and the block's next wake covers every column.
void SliceStream::Impl::buildCappedSites(Worker& w, size_t slot, const Rect& box, int32_t xa,
                                         int32_t xe, int32_t zs, const Slice& out) {
    const Track& track = tracks[slot];
    const int32_t id = track.id;
    const size_t W = size_t(width), Wp = size_t(paddedWidth);
    const double sz = voxel.z;
    // A surface voxel |dz| slices away is below the cap only if |dz| < capSlices.
    const int32_t capSlices = reach(capMm, sz);
    tbb::parallel_for(
        tbb::blocked_range<int32_t>(box.y0, box.y1 + 1, 4),
        [&](const tbb::blocked_range<int32_t>& rows) {
            const detail::ColumnLists& l = lists;
            detail::ColumnCursors& c = w.cursors;
            detail::ColumnLists::Group* groups = c.groups.data();
            const int32_t* ids = out.object.data();
            for (int32_t y = rows.begin(); y != rows.end(); ++y) {
                const size_t row = size_t(y) * W;
                const int32_t* owner = ids + row;
                const SolidRow solid = solidRow(w, slot, y);
                const uint32_t* columnGroups = l.columnGroups.data() + row;
                double* f = w.siteF.data() + size_t(y) * Wp;
                uint32_t* feat = w.siteFeature.data() + size_t(y) * Wp;
                int32_t* wake = track.wakeRow(w.wake[slot], y);
                uint8_t* flags = w.nearBlock.data() + size_t(y) * (Wp / detail::kLanes);
                std::fill(f + xa, f + xe, kInf);
                // The domain (owned, or in the solid) lies inside the box by its construction;
                // its extent in the row from both ends.
                const auto inDomain = [&](int32_t x) { return owner[x] == id || solid.has(x); };
                int32_t first = box.x0, last = box.x1;
                while (first <= box.x1 && !inDomain(first))
                    ++first;
                while (last >= first && !inDomain(last))
                    --last;
                if (first > last) {
                    first = INT32_MAX;
                    last = INT32_MIN;
                }
                for (int32_t b = xa / detail::kLanes; b < xe / detail::kLanes; ++b) {
                    flags[b] = 0;
                    if (wake[b - track.blockX0] > zs) continue;
                    const int32_t x0 = b * detail::kLanes;
                    const int32_t x1 = std::min(x0 + detail::kLanes, width) - 1;
                    int32_t blockWake = INT32_MAX;
                    for (int32_t x = x0; x <= x1; ++x) {
                        const bool domain = inDomain(x);
                        const uint32_t g = groupOf(groups, columnGroups, x, id);
                        if (g == kNoGroup) continue; // no surface voxel of the object: never near
                        const detail::ColumnLists::Group& nearest = c.advance(g, zs);
                        if (domain) {
                            const double dz = double(nearest.z - zs) * sz;
                            f[x] = dz * dz;
                            feat[x] = nearest.payload;
                        }
                        // Entries at or below zs only move away; the first one above comes
                        // within the cap no earlier than capSlices before it.
                        const int32_t above = nearest.z > zs ? nearest.z : nearest.zNext;
                        blockWake = std::min(blockWake, std::abs(nearest.z - zs) < capSlices ||
                                                                above - zs < capSlices
                                                            ? zs + 1
                                                            : above - capSlices);
                    }
                    wake[b - track.blockX0] = blockWake;
                    flags[b] = anyBelow(f + x0, capMm * capMm);
                }
                w.rowX0[size_t(y)] = first;
                w.rowX1[size_t(y)] = last;
            }
        });
}

void SliceStream::Impl::markNearBlocks(Worker& w, int32_t y, int32_t xa, int32_t xe) const {
    const size_t Wp = size_t(paddedWidth);
    const double* f = w.siteF.data() + size_t(y) * Wp;
    uint8_t* flags = w.nearBlock.data() + size_t(y) * (Wp / detail::kLanes);
    const double cap2 = capMm * capMm;
    for (int32_t x = xa; x < xe; x += detail::kLanes)
        flags[x / detail::kLanes] = anyBelow(f + x, cap2);
}

// Step 2 of solidTrack: every box row of passF in [xa, xe) is written, +∞ outside the lanes'
// domain extent, so that step 3 reads no value of another slice or track. A capped track
// transforms only the stretches within reach of a site below the cap (capSegments), +∞
// between them.
void SliceStream::Impl::columnsFirstPass(Worker& w, const Rect& box, int32_t xa, int32_t xe,
                                         bool capped) {
    const size_t Wp = size_t(paddedWidth);
    const int32_t blocks = (xe - xa) / detail::kLanes;
    tbb::parallel_for(
        tbb::blocked_range<int32_t>(0, blocks, 2), [&](const tbb::blocked_range<int32_t>& range) {
            Scratch& s = localScratch();
            for (int32_t b = range.begin(); b != range.end(); ++b) {
                const int32_t x0 = xa + b * detail::kLanes, x1 = x0 + detail::kLanes - 1;
                int32_t ya = INT32_MAX, yb = INT32_MIN; // rows whose domain meets these columns
                for (int32_t y = box.y0; y <= box.y1; ++y)
                    if (w.rowX0[size_t(y)] <= x1 && w.rowX1[size_t(y)] >= x0) {
                        ya = std::min(ya, y);
                        yb = y;
                    }
                const auto none = [&](int32_t from, int32_t to) { // rows from..to: no value
                    for (int32_t y = from; y <= to; ++y) {
                        std::fill_n(w.passF.data() + size_t(y) * Wp + size_t(x0), detail::kLanes,
                                    kInf);
                        std::fill_n(w.passFeature.data() + size_t(y) * Wp + size_t(x0),
                                    detail::kLanes, kNoPayload);
                    }
                };
                if (ya > yb) {
                    none(box.y0, box.y1);
                    continue;
                }
                none(box.y0, ya - 1);
                none(yb + 1, box.y1);
                detail::LaneProblem p;
                p.f = w.siteF.data() + x0;
                p.feature = w.siteFeature.data() + x0;
                p.stride = Wp;
                p.outValue = w.passF.data() + x0;
                p.outFeature = w.passFeature.data() + x0;
                p.outStride = Wp;
                p.lo = ya;
                p.hi = yb;
                p.spacing = voxel.y;
                if (!capped) {
                    detail::laneTransform(p, s.lanes);
                    continue;
                }
                const uint8_t* flags = w.nearBlock.data() + size_t(x0 / detail::kLanes);
                const size_t blocksPerRow = Wp / detail::kLanes;
                capSegments([&](int32_t y) { return flags[size_t(y) * blocksPerRow] != 0; }, ya, yb,
                            reach(capMm, voxel.y), s.segments);
                int32_t gap = ya; // first row not yet written
                for (const std::pair<int32_t, int32_t>& seg : s.segments) {
                    none(gap, seg.first - 1);
                    p.lo = seg.first;
                    p.hi = seg.second;
                    detail::laneTransform(p, s.lanes);
                    gap = seg.second + 1;
                }
                none(gap, yb);
            }
        });
}

// Step 3 of solidTrack: eight rows per task, transposed into position-major lanes and back. A
// capped track transforms only the stretches within reach of a pass-1 value below the cap;
// every value at the cap or above (and every position between the stretches) becomes the cap
// with the track's cap payload.
void SliceStream::Impl::rowsSecondPass(Worker& w, const Rect& box, int32_t id, uint32_t capPayload,
                                       Slice& out) {
    const size_t W = size_t(width), Wp = size_t(paddedWidth);
    const int32_t blocks = (box.y1 - box.y0 + detail::kLanes) / detail::kLanes;
    const int32_t* ids = out.object.data();
    float* dist = out.distance.data();
    uint32_t* pay = out.payload.data();
    tbb::parallel_for(
        tbb::blocked_range<int32_t>(0, blocks), [&](const tbb::blocked_range<int32_t>& range) {
            Scratch& s = localScratch();
            double* inF = s.laneIn.data();
            uint32_t* inFeat = s.laneInFeature.data();
            double* outF = s.laneOut.data();
            uint32_t* outFeat = s.laneOutFeature.data();
            for (int32_t b = range.begin(); b != range.end(); ++b) {
                const int32_t y0 = box.y0 + b * detail::kLanes;
                const int32_t rows = std::min(detail::kLanes, box.y1 + 1 - y0);
                int32_t xr0 = INT32_MAX, xr1 = INT32_MIN;
                for (int32_t r = 0; r < rows; ++r) {
                    const size_t y = size_t(y0 + r);
                    if (w.rowX0[y] > w.rowX1[y]) continue;
                    xr0 = std::min(xr0, w.rowX0[y]);
                    xr1 = std::max(xr1, w.rowX1[y]);
                }
                if (xr0 > xr1) continue;
                detail::RowsToLanes in;
                in.values = w.passF.data() + size_t(y0) * Wp;
                in.features = w.passFeature.data() + size_t(y0) * Wp;
                in.stride = Wp;
                in.count = rows;
                in.x0 = xr0;
                in.x1 = xr1;
                in.laneValues = inF;
                in.laneFeatures = inFeat;
                detail::rowsToLanes(in);
                detail::LaneProblem p;
                p.f = inF;
                p.feature = inFeat;
                p.outValue = outF;
                p.outFeature = outFeat;
                p.lo = xr0;
                p.hi = xr1;
                p.spacing = voxel.x;
                if (capPayload == kNoPayload) {
                    detail::laneTransform(p, s.lanes);
                } else {
                    const double cap2 = capMm * capMm;
                    capSegments(
                        [&](int32_t x) { return anyBelow(inF + size_t(x) * detail::kLanes, cap2); },
                        xr0, xr1, reach(capMm, voxel.x), s.segments);
                    for (const std::pair<int32_t, int32_t>& seg : s.segments) {
                        p.lo = seg.first;
                        p.hi = seg.second;
                        detail::laneTransform(p, s.lanes);
                    }
                    // Between the stretches the lanes hold stale values, inside them values at
                    // the cap or above are not exact: both become the cap.
                    const auto capRange = [&](int32_t a, int32_t b, bool all) {
                        for (size_t j = size_t(a) * detail::kLanes;
                             j < size_t(b + 1) * detail::kLanes; ++j) {
                            if (!all && outF[j] < cap2) continue;
                            outF[j] = cap2;
                            outFeat[j] = capPayload;
                        }
                    };
                    int32_t gap = xr0; // first position not yet capped
                    for (const std::pair<int32_t, int32_t>& seg : s.segments) {
                        capRange(gap, seg.first - 1, true);
                        capRange(seg.first, seg.second, false);
                        gap = seg.second + 1;
                    }
                    capRange(gap, xr1, true);
                }
                // Back into the slice where the track owns the voxel.
                detail::LanesToRows back;
                back.laneValues = outF;
                back.laneFeatures = outFeat;
                back.owner = ids + size_t(y0) * W;
                back.distance = dist + size_t(y0) * W;
                back.payload = pay + size_t(y0) * W;
                back.stride = W;
                back.from = w.rowX0.data() + y0;
                back.to = w.rowX1.data() + y0;
                back.count = rows;
                back.id = id;
                detail::lanesToRows(back);
            }
        });
}

// Domain wide enough to be exact for any shape: the full 2D transform of the object's
// surface columns (every one is a site), columns first over the rows of its sites and of its
// owned voxels, then rows over every column of either, through the solid tracks' lane passes.
void SliceStream::Impl::sharedTrack(Worker& w, size_t slot, int32_t zs, Slice& out) {
    const Track& track = tracks[slot];
    const Rect query = w.owned[slot];
    Rect box = query;
    box.add(track.siteColumns);
    const int32_t xa = box.x0 / detail::kLanes * detail::kLanes;
    const int32_t xe =
        std::min(paddedWidth, (box.x1 + detail::kLanes) / detail::kLanes * detail::kLanes);
    const size_t Wp = size_t(paddedWidth);
    const double sz = voxel.z;
    tbb::parallel_for(tbb::blocked_range<int32_t>(box.y0, box.y1 + 1, 4),
                      [&](const tbb::blocked_range<int32_t>& rows) {
                          detail::ColumnCursors& c = w.cursors;
                          for (int32_t y = rows.begin(); y != rows.end(); ++y) {
                              double* f = w.siteF.data() + size_t(y) * Wp;
                              uint32_t* feat = w.siteFeature.data() + size_t(y) * Wp;
                              std::fill(f + xa, f + xe, kInf);
                              for (uint32_t j = track.rowStart[size_t(y)];
                                   j < track.rowStart[size_t(y) + 1]; ++j) {
                                  const detail::ColumnLists::Group& nearest =
                                      c.advance(track.siteGroup[j], zs);
                                  const double dz = double(nearest.z - zs) * sz;
                                  f[track.siteX[j]] = dz * dz;
                                  feat[track.siteX[j]] = nearest.payload;
                              }
                              // Every row of the box is transformed over the whole box width.
                              w.rowX0[size_t(y)] = box.x0;
                              w.rowX1[size_t(y)] = box.x1;
                              if (track.capPayload != kNoPayload) markNearBlocks(w, y, xa, xe);
                          }
                      });
    columnsFirstPass(w, box, xa, xe, track.capPayload != kNoPayload);
    Rect rows = box; // the second pass only where the object owns voxels
    rows.y0 = query.y0;
    rows.y1 = query.y1;
    rowsSecondPass(w, rows, track.id, track.capPayload, out);
}

void SliceStream::Impl::build(const SurfaceVolume& v, const SliceStreamOptions& options,
                              const GridSource& source) {
    if (!v.object || !v.surface || !v.color || !v.alpha)
        throw InputError("the surface volume lacks one of its object, surface, color "
                         "and alpha grids");
    if (v.ownerRuns &&
        (v.ownerRuns->width != v.dims.x ||
         v.ownerRuns->columnStart.size() != size_t(v.dims.x) * size_t(std::max(v.dims.y, 0)) + 1))
        throw Error("the owner runs do not match the volume's columns");
    const glm::ivec3 dims = v.dims;
    if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0)
        throw InputError("the surface volume's dimensions " + std::to_string(dims.x) + " × " +
                         std::to_string(dims.y) + " × " + std::to_string(dims.z) +
                         " are not positive");
    if (!(v.voxelSize.x > 0 && v.voxelSize.y > 0 && v.voxelSize.z > 0) ||
        !std::isfinite(v.voxelSize.x + v.voxelSize.y + v.voxelSize.z))
        throw InputError("the voxel size must be positive and finite");
    if (options.zBegin < 0 || options.zBegin >= std::min(options.zEnd, dims.z))
        throw InputError(
            "slice range " + std::to_string(options.zBegin) + ":" +
            (options.zEnd == INT32_MAX ? std::string() : std::to_string(options.zEnd)) +
            " selects no slice of the print's 0:" + std::to_string(dims.z));
    width = dims.x;
    height = dims.y;
    depth = dims.z;
    zBegin = zNext = options.zBegin;
    zEnd = std::min(options.zEnd, dims.z);
    voxel = v.voxelSize;
    // Keep the layout without the voxels: empty trees under the same names and transforms.
    info = v;
    info.surfaceRgba.reset(); // the payload table takes its values
    info.ownerRuns.reset();   // the owner planes take them
    info.object = info.object->copyWithNewTree();
    info.surface = info.surface->copyWithNewTree();
    info.color = info.color->copyWithNewTree();
    info.alpha = info.alpha->copyWithNewTree();
    for (auto& g : info.solids)
        if (g) g = g->copyWithNewTree();
    for (auto& g : info.tone)
        if (g) g = g->copyWithNewTree();

    int32_t maxId = 0;
    for (const ObjectInfo& o : v.objects) {
        if (o.id <= 0 || o.id > (1 << 24))
            throw InputError("object ID " + std::to_string(o.id) + " (" + o.name +
                             ") is outside 1.." + std::to_string(1 << 24));
        maxId = std::max(maxId, o.id);
    }
    slotOfId.assign(size_t(maxId) + 1, -1);
    std::vector<openvdb::BoolGrid::Ptr> solidOf;
    for (const ObjectInfo& o : v.objects) {
        if (slotOfId[size_t(o.id)] >= 0)
            throw InputError("object ID " + std::to_string(o.id) +
                             " appears twice in the object table");
        slotOfId[size_t(o.id)] = int32_t(tracks.size());
        Track t;
        t.id = o.id;
        t.shared = o.boundaryShared;
        openvdb::BoolGrid::Ptr solid;
        if (o.hasSolidGrid) {
            const std::string name = "solid." + std::to_string(o.id);
            for (const auto& g : v.solids)
                if (g && g->getName() == name) solid = g;
            if (!solid)
                throw InputError("object " + std::to_string(o.id) + " (" + o.name +
                                 ") should have a " + name + " grid, but the volume lacks it");
            t.hasSolid = true;
        }
        solidOf.push_back(solid);
        tracks.push_back(std::move(t));
    }

    // The payloads' RGBA: from the voxelizer's table, or from a file's colour and alpha grids
    // one grid and one leaf layer at a time.
    auto fillRgba = [&] {
        if (!options.payloadRgba) return;
        payloads.rgba.resize(payloads.size());
        if (v.surfaceRgba) {
            detail::fillPayloadRgba(payloads, *v.surfaceRgba);
            return;
        }
        source.fillPayloads<openvdb::Vec3SGrid>(
            "color", v.color, payloads, [&](size_t b, size_t e, const openvdb::Vec3STree& tree) {
                detail::fillPayloadColor(payloads, b, e, tree);
            });
        source.fillPayloads<openvdb::FloatGrid>(
            "alpha", v.alpha, payloads, [&](size_t b, size_t e, const openvdb::FloatTree& tree) {
                detail::fillPayloadAlpha(payloads, b, e, tree);
            });
    };

    // The surface pass, the owner planes as changes, the solids' planes as changes.
    auto ownerPlanes = [&](const openvdb::Int32Tree& object) {
        if (v.ownerRuns) {
            ownerEvents.assignRuns(width, height, depth, v.ownerRuns->columnStart,
                                   v.ownerRuns->runs);
            return;
        }
        ownerEvents.reset(width, height, depth);
        ownerEvents.append(object, 0, depth - 1);
        ownerEvents.finish();
    };
    auto solidPlanes = [&](size_t slot) {
        Track& t = tracks[slot];
        if (!t.hasSolid) return;
        const auto solid = source.grid<openvdb::BoolGrid>(solidOf[slot]->getName(), solidOf[slot]);
        t.solidEvents.reset(width, height, depth);
        // Only the slices the solid spans, and the one after it, where it ends: before and
        // after, the planes are empty and have no changes. (A band's solid spans the band, not
        // the print: reading every slice of the print would cost its depth per band.)
        openvdb::CoordBBox extent;
        if (solid->tree().evalActiveVoxelBoundingBox(extent)) {
            const int32_t z0 = std::max(extent.min().z(), 0);
            const int32_t z1 = std::min(extent.max().z() + 1, depth - 1);
            if (z0 <= z1) t.solidEvents.append(solid->tree(), z0, z1);
        }
        t.solidEvents.finish();
        const int32_t* box = t.solidEvents.nonzeroColumns();
        if (box[0] <= box[1]) t.solidColumns.add(box[0], box[1], box[2], box[3]);
    };
    if (source.volume) {
        // In memory the three read their own grids and write their own records, so they run
        // side by side: the events' small per-slice loops fill each other's waits. The
        // payloads' RGBA follows their table on its branch.
        tbb::parallel_invoke(
            [&] {
                if (v.ownerRuns)
                    detail::buildColumnLists(dims, v.surface->tree(), *v.ownerRuns, slotOfId,
                                             payloads, lists);
                else
                    detail::buildColumnLists(dims, v.surface->tree(), v.object->tree(), slotOfId,
                                             payloads, lists);
                fillRgba();
            },
            [&] { ownerPlanes(v.object->tree()); },
            [&] {
                tbb::parallel_for(tbb::blocked_range<size_t>(0, tracks.size(), 1),
                                  [&](const tbb::blocked_range<size_t>& r) {
                                      for (size_t slot = r.begin(); slot != r.end(); ++slot)
                                          solidPlanes(slot);
                                  });
            });
    } else {
        // From a file one grid at a time, so that one is held.
        {
            const auto surface = source.grid<openvdb::BoolGrid>("surface", v.surface);
            const auto object = source.grid<openvdb::Int32Grid>("object", v.object);
            detail::buildColumnLists(dims, surface->tree(), object->tree(), slotOfId, payloads,
                                     lists);
            ownerPlanes(object->tree());
        }
        for (size_t slot = 0; slot < tracks.size(); ++slot)
            solidPlanes(slot);
        fillRgba();
    }
    // The payloads' tones, where the volume has them: one grid (and, from a file, one leaf
    // layer) at a time.
    if (v.hasTone()) {
        payloads.tone.resize(payloads.size());
        for (size_t c = 0; c < 5; ++c)
            source.fillPayloads<openvdb::FloatGrid>(
                kToneGridNames[c], v.tone[c], payloads,
                [&](size_t b, size_t e, const openvdb::FloatTree& tree) {
                    detail::fillPayloadTone(payloads, c, b, e, tree);
                });
    }

    // Each track's footprint: the columns it ever owns (from the owner changes) and its
    // solid's columns.
    {
        const uint32_t W = uint32_t(width);
        for (uint32_t e = ownerEvents.begin(0), end = ownerEvents.end(depth - 1); e < end; ++e) {
            const int32_t id = ownerEvents.value(e);
            if (id <= 0 || size_t(id) >= slotOfId.size() || slotOfId[size_t(id)] < 0)
                continue; // reported by the slice that holds it
            const uint32_t c = ownerEvents.column(e);
            const int32_t x = int32_t(c % W), y = int32_t(c / W);
            tracks[size_t(slotOfId[size_t(id)])].footprint.add(x, x, y, y);
        }
        for (Track& t : tracks) {
            t.footprint.add(t.solidColumns);
            if (t.footprint.empty()) continue;
            t.blockX0 = t.footprint.x0 / detail::kLanes;
            t.blocksPerRow = t.footprint.x1 / detail::kLanes - t.blockX0 + 1;
        }
    }

    // Sites of shared-boundary tracks by row: the groups in column order are in (y, x) order.
    // One pass over the columns for all of them (a pass per track would cost W·H per object).
    for (Track& t : tracks)
        if (t.shared) t.rowStart.assign(size_t(height) + 1, 0);
    for (size_t c = 0; c + 1 < lists.columnGroups.size(); ++c)
        for (uint32_t g = lists.columnGroups[c]; g < lists.columnGroups[c + 1]; ++g) {
            Track& t = tracks[size_t(slotOfId[size_t(lists.groups[g].object)])];
            if (!t.shared) continue;
            const int32_t x = int32_t(c % size_t(width)), y = int32_t(c / size_t(width));
            t.siteX.push_back(x);
            t.siteColumns.add(x, x, y, y);
            t.siteGroup.push_back(g);
            t.rowStart[size_t(y) + 1]++;
        }
    for (Track& t : tracks)
        if (t.shared)
            for (int32_t y = 0; y < height; ++y)
                t.rowStart[size_t(y) + 1] += t.rowStart[size_t(y)];

    if (payloads.size() >= uint64_t(kNoPayload))
        throw InputError(std::to_string(payloads.size()) +
                         " surface voxels exceed the payload index range");

    // The workers: a second one only where there is a second thread and a second slice.
    paddedWidth = (width + detail::kLanes - 1) / detail::kLanes * detail::kLanes;
    const size_t threads =
        std::min(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism),
                 size_t(tbb::this_task_arena::max_concurrency()));
    const size_t count = threads > 1 && zEnd - zBegin > 1 ? 2 : 1;
    SliceStreamBuffers* reuse = options.buffers.get();
    if (reuse && (reuse->width != width || reuse->height != height)) reuse = nullptr;
    for (size_t k = 0; k < count; ++k) {
        // An earlier stream's worker keeps its planes' memory (no new pages to fault in);
        // every field is set again below.
        std::unique_ptr<Worker> w;
        if (reuse && !reuse->workers.empty()) {
            w = std::move(reuse->workers.back());
            reuse->workers.pop_back();
        } else {
            w = std::make_unique<Worker>();
        }
        const size_t plane = size_t(width) * size_t(height);
        w->planeZ = -1;
        w->ownerPlane.assign(plane, 0);
        w->solidPlane.assign(tracks.size(), {});
        w->wake.clear();
        for (size_t slot = 0; slot < tracks.size(); ++slot)
            if (tracks[slot].hasSolid) w->solidPlane[slot].assign(tracks[slot].planeSize(), 0);
        w->cursors = detail::ColumnCursors(lists);
        if (!tracks.empty()) {
            const size_t padded = size_t(paddedWidth) * size_t(height);
            w->siteF.assign(padded, kInf);
            w->passF.assign(padded, kInf);
            w->siteFeature.assign(padded, kNoPayload);
            w->passFeature.assign(padded, kNoPayload);
        }
        w->rowX0.assign(size_t(height), 0);
        w->rowX1.assign(size_t(height), 0);
        w->nearBlock.assign(size_t(paddedWidth / detail::kLanes) * size_t(height), 0);
        workers.push_back(std::move(w));
    }
    if (reuse) std::swap(ahead, reuse->ahead); // its buffers, resized by the first use
    // The workers hold the group records: the lists keep only what does not change.
    lists.groups = std::vector<detail::ColumnLists::Group>();
}

SliceStream::SliceStream(const SurfaceVolume& volume, const SliceStreamOptions& options)
    : mImpl(std::make_unique<Impl>()) {
    GridSource source;
    source.volume = &volume;
    mImpl->build(volume, options, source);
}

SliceStream::SliceStream(const std::string& surfacePath, const SliceStreamOptions& options)
    : mImpl(std::make_unique<Impl>()) {
    const SurfaceVolume layout = readSurfaceVolumeLayout(surfacePath);
    GridSource source;
    source.path = surfacePath;
    mImpl->build(layout, options, source);
    mImpl->readSeconds = source.readSeconds;
}

double SliceStream::readSeconds() const {
    return mImpl->readSeconds;
}

const SurfaceVolume& SliceStream::volume() const {
    return mImpl->info;
}

size_t SliceStream::memoryBytes() const {
    const Impl& m = *mImpl;
    size_t bytes = m.ownerEvents.memoryBytes() +
                   (m.ahead.object.capacity() + m.ahead.payload.capacity()) * 4 +
                   m.ahead.distance.capacity() * 4;
    for (const auto& w : m.workers)
        bytes += w->memoryBytes();
    for (const Track& t : m.tracks)
        bytes += t.solidEvents.memoryBytes() + t.siteX.capacity() * 8 + t.rowStart.capacity() * 4;
    const PayloadTable& p = m.payloads;
    bytes += p.voxel.capacity() * sizeof(openvdb::Coord) + p.object.capacity() * 4 +
             p.rgba.capacity() * 16 + p.tone.capacity() * 20;
    const detail::ColumnLists& l = m.lists;
    bytes += l.columnGroups.capacity() * 4 + l.groupBegin.capacity() * 4 + l.entryZ.capacity() * 4 +
             l.entryPayload.capacity() * 4;
    return bytes;
}

SliceStream::~SliceStream() = default;

const PayloadTable& SliceStream::payloads() const {
    return mImpl->payloads;
}
int32_t SliceStream::zBegin() const {
    return mImpl->zBegin;
}
int32_t SliceStream::zEnd() const {
    return mImpl->zEnd;
}

// One slice into out, with worker w (whose slices must ascend).
void SliceStream::Impl::compute(Worker& w, int32_t zs, Slice& out) {
    const size_t plane = size_t(width) * size_t(height);
    out.z = zs;
    out.width = width;
    out.height = height;
    out.object.resize(plane);
    out.distance.resize(plane);
    out.payload.resize(plane);
    readOwners(w, zs, out);
    for (size_t slot = 0; slot < tracks.size(); ++slot) {
        if (w.owned[slot].empty()) continue;
        if (tracks[slot].shared)
            sharedTrack(w, slot, zs, out);
        else
            solidTrack(w, slot, zs, out);
    }
}

// Slices come in pairs where there are two workers: zs into out and zs + 1 into `ahead` at
// the same time (each with its own inner parallel loops, so that one slice's tasks fill the
// other's waits), and the next call swaps `ahead` out. workers[0] thus computes zs, zs + 2, …
// and workers[1] zs + 1, zs + 3, … — each ascending, each result a function of its slice.
// What computing `ahead` throws is kept until that slice is asked for.
void SliceStream::setDistanceCap(double capMm, const std::vector<uint32_t>& capPayloadOfId) {
    Impl& m = *mImpl;
    if (m.started) throw Error("the cap is set after the first slice");
    if (!(capMm > 0)) throw UsageError("the cap must be positive");
    m.capMm = capMm;
    for (Track& t : m.tracks) {
        t.capPayload =
            size_t(t.id) < capPayloadOfId.size() ? capPayloadOfId[size_t(t.id)] : kNoPayload;
        if (t.capPayload == kNoPayload) continue;
        if (t.capPayload < m.payloads.size() && m.payloads.object[t.capPayload] != t.id)
            throw Error("cap payload " + std::to_string(t.capPayload) +
                        " is not a surface voxel of object " + std::to_string(t.id));
    }
    for (const auto& w : m.workers) {
        w->wake.assign(m.tracks.size(), {});
        for (size_t slot = 0; slot < m.tracks.size(); ++slot) {
            const Track& t = m.tracks[slot];
            if (t.capPayload != kNoPayload && !t.shared && !t.footprint.empty())
                w->wake[slot].assign(size_t(t.blocksPerRow) *
                                         size_t(t.footprint.y1 - t.footprint.y0 + 1),
                                     INT32_MIN);
        }
    }
}

std::shared_ptr<SliceStreamBuffers> SliceStream::releaseBuffers() {
    Impl& m = *mImpl;
    auto buffers = std::make_shared<SliceStreamBuffers>();
    buffers->width = m.width;
    buffers->height = m.height;
    buffers->workers = std::move(m.workers);
    std::swap(buffers->ahead, m.ahead);
    m.workers.clear();
    m.zNext = m.zEnd; // spent: next() returns false
    m.aheadZ = -1;
    return buffers;
}

bool SliceStream::next(Slice& out) {
    Impl& m = *mImpl;
    m.started = true;
    if (m.zNext >= m.zEnd) return false;
    const int32_t zs = m.zNext++;
    if (m.aheadZ == zs) {
        m.aheadZ = -1;
        if (m.aheadError) {
            const std::exception_ptr e = m.aheadError;
            m.aheadError = nullptr;
            std::rethrow_exception(e);
        }
        std::swap(out.object, m.ahead.object);
        std::swap(out.distance, m.ahead.distance);
        std::swap(out.payload, m.ahead.payload);
        out.z = m.ahead.z;
        out.width = m.ahead.width;
        out.height = m.ahead.height;
        return true;
    }
    if (m.workers.size() < 2 || zs + 1 >= m.zEnd) {
        m.compute(*m.workers[0], zs, out);
        return true;
    }
    std::exception_ptr aheadError;
    tbb::parallel_invoke([&] { m.compute(*m.workers[0], zs, out); },
                         [&] {
                             try {
                                 m.compute(*m.workers[1], zs + 1, m.ahead);
                             } catch (...) {
                                 aheadError = std::current_exception();
                             }
                         });
    m.aheadZ = zs + 1;
    m.aheadError = aheadError;
    return true;
}

} // namespace metamer
