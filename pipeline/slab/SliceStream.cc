// The slice stream: per slice, the owner plane from the object grid, then per object (track)
// a two-pass squared Euclidean distance transform over the sites the column lists give.
//
// Exactness (DESIGN §5, ALGORITHMS.md §2). Let p be a voxel of object i in slice z_s and q a
// nearest surface voxel of i. Pass 1 of track i gives, at a voxel r of row y in the track's
// domain, the minimum over the row's sites (x', y) of (Δx(r.x − x'))² + f(x', y), where f is
// the squared z distance from z_s to the nearest surface voxel of i in column (x', y); pass 2
// gives at p the minimum over the column's domain voxels r of (Δy(p.y − r.y))² + pass1(r).
// Every value is thus the distance to some surface voxel of i (an upper bound), and it equals
// |pq| as soon as the two lattice points (q.x, q.y, z_s) (a site) and (p.x, q.y, z_s) (a
// pass-1 query and a pass-2 site) are in the domain.
//  - Object whose solid boundary layer is all its own surface (ObjectInfo::boundaryShared
//    false): domain = the solid S_i in the slice. Along the path p → (p.x, q.y, z_s) →
//    (q.x, q.y, z_s) → q the distance to p grows strictly, so a first step out of S_i would
//    leave from a boundary-layer voxel — a surface voxel of i closer than q. Hence the path,
//    and both points, lie in S_i: the transform is exact at O(1) per domain voxel.
//  - Object with a shared boundary (a higher-priority object owns part of its boundary
//    layer): the ball around p may leave S_i through the other object, so the domain is
//    widened until both points are always in it: sites are all columns of the object's
//    footprint that hold its surface voxels, pass 1 runs on every row with sites at every x
//    of the slice's query x-range (the x extent of the voxels i owns in this slice, which
//    contains p.x), and pass 2 takes all those rows as sites. This is the full 2D transform of
//    f restricted to the query columns, exact without any assumption on the shape.
#include <metamer/slab/SliceStream.h>

#include "ColumnLists.h"
#include "LowerEnvelope.h"
#include "PlaneEvents.h"
#include "PlaneReader.h"

#include <metamer/core/Error.h>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>

namespace metamer {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kColumnBlock = 16; // neighbouring columns one task transforms in pass 2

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

/// One object's track: what its domain is and, for a shared boundary, its sites by row.
struct Track {
    int32_t id = 0;
    bool shared = false;               // boundaryShared: the full-footprint domain
    bool hasSolid = false;                  // solid.<id> given, else the domain is the owned voxels
    detail::PlaneEvents<uint8_t> solidEvents; // solid.<id>'s planes as changes
    std::vector<uint8_t> solidPlane;        // the solid in the current slice (W·H)
    Rect solidColumns;                      // columns ever inside the solid
    // Shared boundary only: the object's surface columns in (y, x) order.
    std::vector<uint32_t> rowStart; // H + 1, into siteX / siteGroup
    std::vector<int32_t> siteX;
    std::vector<uint32_t> siteGroup;
    std::vector<int32_t> siteRows; // rows that hold any site
    std::vector<char> rowHasSites; // H
};

constexpr int kRowBlock = 8; // rows pass 1 transposes together: 8 doubles = one cache line

/// A voxel's relation to the current track. Not a character type, so that storing kinds does
/// not alias every other value in the hot loops.
enum class Kind : uint8_t { Outside = 0, Solid = 1, Owned = 2 };

/// Per-thread scratch: the envelopes of a row and of a column, and the blocks that pass 1 and
/// pass 2 fill in cache before writing them out whole (transposes through L1 instead of one
/// strided store per voxel).
struct Scratch {
    detail::EnvelopeStore row, column;
    std::vector<double> rowValue; // kRowBlock × W, row-major
    std::vector<uint32_t> rowFeature;
    std::vector<Kind> rowKind;
    std::vector<float> colDistance; // H × kColumnBlock, row-major
    std::vector<uint32_t> colPayload;
    bool ready = false;

    void reserve(int32_t width, int32_t height) {
        if (ready) return;
        row.reserve(size_t(width));
        column.reserve(size_t(height));
        rowValue.resize(size_t(kRowBlock) * size_t(width));
        rowFeature.resize(rowValue.size());
        rowKind.resize(rowValue.size());
        colDistance.resize(size_t(kColumnBlock) * size_t(height));
        colPayload.resize(colDistance.size());
        ready = true;
    }
};

/// Where the constructor gets its grids: the volume in memory, or the file read grid by grid
/// (and the payload attributes in z slabs), so that no more than one grid is held at a time.
struct GridSource {
    const SurfaceVolume* volume = nullptr; // in memory, or
    std::string path;                      // read from this file
    mutable double readSeconds = 0;        // spent reading the file

    template <typename GridT> typename GridT::ConstPtr grid(const std::string& name,
                                                            const typename GridT::Ptr& held,
                                                            int32_t z0 = 1, int32_t z1 = 0) const {
        if (volume) return held;
        const auto t0 = std::chrono::steady_clock::now();
        // Whole grids, one at a time: the clipped z-slab read (readSurfaceGrid with a z range)
        // did not finish in testing and is not used until that is understood.
        (void)z0;
        (void)z1;
        auto g = openvdb::gridPtrCast<GridT>(readSurfaceGrid(path, name));
        readSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!g) throw InputError("read " + path + ": grid '" + name + "' has the wrong type");
        return g;
    }
};

} // namespace

struct SliceStream::Impl {
    detail::PlaneEvents<int32_t> ownerEvents; // the object grid's planes as changes
    std::vector<int32_t> ownerPlane;          // owners in slice planeZ
    int32_t planeZ = -1;                      // the slice ownerPlane and solidPlanes hold
    int32_t width = 0, height = 0, depth = 0;
    int32_t zBegin = 0, zEnd = 0, zNext = 0;
    glm::dvec3 voxel{1.0};
    PayloadTable payloads;
    detail::ColumnLists lists;
    std::vector<int32_t> slotOfId; // object ID → index into tracks, −1 unknown
    std::vector<Track> tracks;

    // Per-slice buffers, reused: W·H planes, per-row extents, node lists.
    // Pass 1's results for the current track, transposed (index x·Hp + y) for pass 2.
    std::vector<double> valueT;     // squared distance (mm²)
    std::vector<uint32_t> featureT; // its payload index
    std::vector<Kind> kindT;        // the voxel's relation to the track
    int32_t paddedHeight = 0;       // H rounded up to kRowBlock: the transposed row stride
    std::vector<int32_t> rowX0, rowX1; // pass 1: the domain's extent in each row
    std::vector<Rect> owned;           // per track: the voxels it owns in this slice
    tbb::enumerable_thread_specific<Scratch> scratch;
    tbb::enumerable_thread_specific<std::vector<Rect>> ownedLocal;

    Scratch& localScratch() {
        Scratch& s = scratch.local();
        s.reserve(width, height);
        return s;
    }

    SurfaceVolume info; // the volume's layout: metadata and objects, no grids held
    double readSeconds = 0;
    void build(const SurfaceVolume& v, const SliceStreamOptions& options,
               const GridSource& source);
    void advancePlanes(int32_t zs);
    void readOwners(int32_t zs, Slice& out);
    void solidTrack(size_t slot, int32_t zs, Slice& out);
    void sharedTrack(size_t slot, int32_t zs, Slice& out);
    template <typename Site, typename Query>
    void columnPass(const Rect& box, int32_t id, Site isSite, Query isQuery, Slice& out);
};

// Brings the owner and solid planes to slice zs (ascending between calls): applies the
// changes of every slice after the one they hold. An owner the object table lacks is an
// error of the slice where it first appears.
void SliceStream::Impl::advancePlanes(int32_t zs) {
    for (int32_t z = planeZ + 1; z <= zs; ++z) {
        int32_t* owners = ownerPlane.data();
        for (uint32_t e = ownerEvents.begin(z), end = ownerEvents.end(z); e < end; ++e) {
            const int32_t id = ownerEvents.value(e);
            const uint32_t c = ownerEvents.column(e);
            if (id < 0 || size_t(id) >= slotOfId.size() || (id != 0 && slotOfId[size_t(id)] < 0))
                throw InputError("distance: voxel (" + std::to_string(c % uint32_t(width)) +
                                 ", " + std::to_string(c / uint32_t(width)) + ", " +
                                 std::to_string(z) + ") has object ID " + std::to_string(id) +
                                 ", which the file's object table lacks");
            owners[c] = id;
        }
        for (Track& t : tracks) {
            if (!t.hasSolid) continue;
            uint8_t* plane = t.solidPlane.data();
            for (uint32_t e = t.solidEvents.begin(z), end = t.solidEvents.end(z); e < end; ++e)
                plane[t.solidEvents.column(e)] = t.solidEvents.value(e);
        }
    }
    planeZ = std::max(planeZ, zs);
}

// The owner plane, the values of empty voxels, and per track the rectangle of the voxels it
// owns in this slice.
void SliceStream::Impl::readOwners(int32_t zs, Slice& out) {
    advancePlanes(zs);
    const size_t W = size_t(width);
    for (auto& local : ownedLocal)
        local.assign(tracks.size(), Rect());
    const int32_t* owners = ownerPlane.data();
    tbb::parallel_for(
        tbb::blocked_range<int32_t>(0, height, 16), [&](const tbb::blocked_range<int32_t>& rows) {
            const size_t b = size_t(rows.begin()) * W, n = size_t(rows.size()) * W;
            std::memcpy(out.object.data() + b, owners + b, n * sizeof(int32_t));
            std::memset(out.distance.data() + b, 0, n * sizeof(float));
            std::memset(out.payload.data() + b, 0xff, n * sizeof(uint32_t)); // kNoPayload
            std::vector<Rect>& rects = ownedLocal.local();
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
    owned.assign(tracks.size(), Rect());
    for (const auto& local : ownedLocal)
        for (size_t t = 0; t < local.size(); ++t)
            owned[t].add(local[t]);
}

// Pass 2 over the columns of box, kColumnBlock neighbours per task. Pass 1 left its results
// transposed (index x·Hp + y), so a column reads contiguous memory; the task gathers its
// results in a small row-major block and writes them out row by row. Sites are the voxels
// where isSite(t, x, y) with a finite pass-1 value; the transform is computed over the y range
// of the voxels where isQuery(t, x, y) and written where the track's object owns the voxel.
template <typename Site, typename Query>
void SliceStream::Impl::columnPass(const Rect& box, int32_t id, Site isSite, Query isQuery,
                                   Slice& out) {
    const int32_t blocks = (box.x1 - box.x0 + kColumnBlock) / kColumnBlock;
    const size_t W = size_t(width), Hp = size_t(paddedHeight);
    const double* val = valueT.data();
    const uint32_t* feat = featureT.data();
    const int32_t* ids = out.object.data();
    float* dist = out.distance.data();
    uint32_t* pay = out.payload.data();
    const double sy = voxel.y;
    tbb::parallel_for(
        tbb::blocked_range<int32_t>(0, blocks), [&](const tbb::blocked_range<int32_t>& range) {
            Scratch& s = localScratch();
            const detail::Envelope env = s.column.arrays();
            float* bd = s.colDistance.data();
            uint32_t* bp = s.colPayload.data();
            for (int32_t b = range.begin(); b != range.end(); ++b) {
                const int32_t xb = box.x0 + b * kColumnBlock;
                const int32_t nb = std::min(kColumnBlock, box.x1 + 1 - xb);
                int32_t ya = INT32_MAX, yb = INT32_MIN; // the block's query rows
                for (int32_t k = 0; k < nb; ++k) {
                    const int32_t x = xb + k;
                    const size_t column = size_t(x) * Hp;
                    int top = -1;
                    int32_t q0 = INT32_MAX, q1 = INT32_MIN;
                    for (int32_t y = box.y0; y <= box.y1; ++y) {
                        const size_t t = column + size_t(y);
                        if (isQuery(t, x, y)) {
                            q0 = std::min(q0, y);
                            q1 = y;
                        }
                        if (isSite(t, x, y) && val[t] < kInf)
                            top = env.push(top, double(y) * sy, val[t], feat[t]);
                    }
                    if (q0 > q1) continue;
                    ya = std::min(ya, q0);
                    yb = std::max(yb, q1);
                    float* cd = bd + k;
                    uint32_t* cp = bp + k;
                    if (top < 0) { // no surface voxel at all: nothing is near
                        for (int32_t y = q0; y <= q1; ++y) {
                            cd[size_t(y) * kColumnBlock] = std::numeric_limits<float>::infinity();
                            cp[size_t(y) * kColumnBlock] = kNoPayload;
                        }
                        continue;
                    }
                    env.fill(top, sy, q0, q1, [=](int32_t y, double d, uint32_t f) {
                        cd[size_t(y) * kColumnBlock] = std::sqrt(float(d));
                        cp[size_t(y) * kColumnBlock] = f;
                    });
                }
                // Every voxel the object owns in these rows lies in its column's query range,
                // so the block holds its value.
                for (int32_t y = ya; y <= yb; ++y) {
                    const size_t j = size_t(y) * kColumnBlock, c = size_t(y) * W + size_t(xb);
                    for (int32_t k = 0; k < nb; ++k) {
                        if (ids[c + size_t(k)] != id) continue;
                        dist[c + size_t(k)] = bd[j + size_t(k)];
                        pay[c + size_t(k)] = bp[j + size_t(k)];
                    }
                }
            }
        });
}

// Domain = the solid: solid.<id>, or the owned voxels where the object has no solid grid.
void SliceStream::Impl::solidTrack(size_t slot, int32_t zs, Slice& out) {
    const Track& track = tracks[slot];
    const int32_t id = track.id;
    const int32_t* ids = out.object.data();
    const size_t W = size_t(width);
    Rect box = owned[slot];
    // The solid contains the owned voxels; the union guards against a file where it does not.
    const bool solid = track.hasSolid;
    if (solid) box.add(track.solidColumns);
    const uint8_t* mask = solid ? track.solidPlane.data() : nullptr;

    // Pass 1 along rows, kRowBlock rows per step; the sites' z step comes from the column
    // lists. Each voxel's kind (0 outside the domain, 1 in the solid only, 2 owned) and the
    // transform over the row's domain extent (values between domain voxels are never read) go
    // to a row-major block in cache, then transposed to kindT / valueT / featureT.
    const uint32_t* columnGroups = lists.columnGroups.data();
    const detail::ColumnLists::Group* groups = lists.groups.data();
    const uint32_t* entryPayload = lists.entryPayload.data();
    const size_t Hp = size_t(paddedHeight);
    const int32_t firstBlock = box.y0 / kRowBlock, lastBlock = box.y1 / kRowBlock;
    const double sx = voxel.x, sz = voxel.z;
    tbb::parallel_for(firstBlock, lastBlock + 1, [&](int32_t block) {
        Scratch& s = localScratch();
        const detail::Envelope env = s.row.arrays();
        const int32_t y0 = block * kRowBlock;
        for (int32_t r = 0; r < kRowBlock; ++r) {
            const int32_t y = y0 + r;
            Kind* kind = s.rowKind.data() + size_t(r) * W;
            if (y < box.y0 || y > box.y1) {
                std::fill(kind + box.x0, kind + box.x1 + 1, Kind::Outside);
                continue;
            }
            const size_t row = size_t(y) * W;
            // Kinds first, in a loop of their own (it vectorises, and the envelope loop below
            // then stores no bytes).
            int32_t first = INT32_MAX, last = INT32_MIN;
            if (solid) {
                for (int32_t x = box.x0; x <= box.x1; ++x) {
                    const size_t c = row + size_t(x);
                    kind[x] = ids[c] == id ? Kind::Owned : mask[c] ? Kind::Solid : Kind::Outside;
                }
            } else {
                for (int32_t x = box.x0; x <= box.x1; ++x)
                    kind[x] = ids[row + size_t(x)] == id ? Kind::Owned : Kind::Outside;
            }
            int top = -1;
            for (int32_t x = box.x0; x <= box.x1; ++x) {
                if (kind[x] == Kind::Outside) continue;
                first = std::min(first, x);
                last = x;
                const size_t c = row + size_t(x);
                uint32_t g = columnGroups[c];
                const uint32_t ge = columnGroups[c + 1];
                while (g < ge && groups[g].object != id)
                    ++g;
                if (g == ge) continue;
                const detail::ColumnLists::Group& nearest = lists.advance(g, zs);
                const double dz = double(nearest.z - zs) * sz;
                top = env.push(top, double(x) * sx, dz * dz, entryPayload[nearest.cursor]);
            }
            rowX0[size_t(y)] = first;
            rowX1[size_t(y)] = last;
            if (first > last) continue;
            double* val = s.rowValue.data() + size_t(r) * W;
            uint32_t* feat = s.rowFeature.data() + size_t(r) * W;
            if (top < 0) {
                std::fill(val + first, val + last + 1, kInf);
                continue;
            }
            env.fill(top, sx, first, last, [=](int32_t x, double d, uint32_t f) {
                val[x] = d;
                feat[x] = f;
            });
        }
        const double* rv = s.rowValue.data();
        const uint32_t* rf = s.rowFeature.data();
        const Kind* rk = s.rowKind.data();
        Kind* kt = kindT.data();
        double* vt = valueT.data();
        uint32_t* ft = featureT.data();
        for (int32_t x = box.x0; x <= box.x1; ++x) {
            const size_t t = size_t(x) * Hp + size_t(y0);
            for (int32_t r = 0; r < kRowBlock; ++r) {
                const size_t i = size_t(r) * W + size_t(x);
                kt[t + size_t(r)] = rk[i];
                vt[t + size_t(r)] = rv[i];
                ft[t + size_t(r)] = rf[i];
            }
        }
    });
    Rect domain;
    for (int32_t y = box.y0; y <= box.y1; ++y)
        if (rowX0[size_t(y)] <= rowX1[size_t(y)])
            domain.add(rowX0[size_t(y)], rowX1[size_t(y)], y, y);
    if (domain.empty()) return;
    const Kind* kind = kindT.data();
    columnPass(
        domain, id, [=](size_t t, int32_t, int32_t) { return kind[t] != Kind::Outside; },
        [=](size_t t, int32_t, int32_t) { return kind[t] == Kind::Owned; }, out);
}

// Domain wide enough to be exact for any shape: all of the object's surface columns as sites.
void SliceStream::Impl::sharedTrack(size_t slot, int32_t zs, Slice& out) {
    Track& track = tracks[slot];
    const int32_t id = track.id;
    const int32_t* ids = out.object.data();
    const size_t W = size_t(width), Hp = size_t(paddedHeight);
    const Rect query = owned[slot];
    auto isQuery = [=](size_t, int32_t x, int32_t y) {
        return ids[size_t(y) * W + size_t(x)] == id;
    };
    if (track.siteRows.empty()) { // no surface voxel at all: nothing is near
        columnPass(
            query, id, [](size_t, int32_t, int32_t) { return false; }, isQuery, out);
        return;
    }
    double* val = valueT.data();
    uint32_t* feat = featureT.data();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, track.siteRows.size(), 8),
                      [&](const tbb::blocked_range<size_t>& range) {
                          const detail::Envelope env = localScratch().row.arrays();
                          for (size_t r = range.begin(); r != range.end(); ++r) {
                              const int32_t y = track.siteRows[r];
                              int top = -1;
                              for (uint32_t j = track.rowStart[size_t(y)];
                                   j < track.rowStart[size_t(y) + 1]; ++j) {
                                  const detail::ColumnLists::Group& nearest =
                                      lists.advance(track.siteGroup[j], zs);
                                  const double dz = double(nearest.z - zs) * voxel.z;
                                  top = env.push(top, double(track.siteX[j]) * voxel.x, dz * dz,
                                                 lists.entryPayload[nearest.cursor]);
                              }
                              env.fill(top, voxel.x, query.x0, query.x1,
                                       [=](int32_t x, double d, uint32_t f) {
                                           const size_t t = size_t(x) * Hp + size_t(y);
                                           val[t] = d;
                                           feat[t] = f;
                                       });
                          }
                      });
    // Pass 2: every row with sites is a site of every query column.
    Rect box = query;
    box.y0 = std::min(box.y0, track.siteRows.front());
    box.y1 = std::max(box.y1, track.siteRows.back());
    const char* rowHasSites = track.rowHasSites.data();
    columnPass(
        box, id, [=](size_t, int32_t, int32_t y) { return rowHasSites[y] != 0; }, isQuery, out);
}

void SliceStream::Impl::build(const SurfaceVolume& v, const SliceStreamOptions& options,
                              const GridSource& source) {
    if (!v.object || !v.surface || !v.color || !v.alpha)
        throw InputError("distance: the surface volume lacks one of its object, surface, color "
                         "and alpha grids");
    const glm::ivec3 dims = v.dims;
    if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0)
        throw InputError("distance: the surface volume's dimensions " + std::to_string(dims.x) +
                         " × " + std::to_string(dims.y) + " × " + std::to_string(dims.z) +
                         " are not positive");
    if (!(v.voxelSize.x > 0 && v.voxelSize.y > 0 && v.voxelSize.z > 0) ||
        !std::isfinite(v.voxelSize.x + v.voxelSize.y + v.voxelSize.z))
        throw InputError("distance: the voxel size must be positive and finite");
    if (options.zBegin < 0 || options.zBegin >= std::min(options.zEnd, dims.z))
        throw InputError(
            "distance: slice range " + std::to_string(options.zBegin) + ":" +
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
            throw InputError("distance: object ID " + std::to_string(o.id) + " (" + o.name +
                             ") is outside 1.." + std::to_string(1 << 24));
        maxId = std::max(maxId, o.id);
    }
    slotOfId.assign(size_t(maxId) + 1, -1);
    std::vector<openvdb::BoolGrid::Ptr> solidOf;
    for (const ObjectInfo& o : v.objects) {
        if (slotOfId[size_t(o.id)] >= 0)
            throw InputError("distance: object ID " + std::to_string(o.id) +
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
                throw InputError("distance: object " + std::to_string(o.id) + " (" + o.name +
                                 ") should have a " + name + " grid, but the volume lacks it");
            t.hasSolid = true;
        }
        solidOf.push_back(solid);
        tracks.push_back(std::move(t));
    }

    // The surface pass, then the owner planes as changes; both grids go once done.
    {
        const auto surface = source.grid<openvdb::BoolGrid>("surface", v.surface);
        const auto object = source.grid<openvdb::Int32Grid>("object", v.object);
        detail::buildColumnLists(dims, surface->tree(), object->tree(), slotOfId, payloads,
                                 lists);
        ownerEvents.reset(width, height, depth);
        ownerEvents.append(object->tree(), 0, depth - 1);
        ownerEvents.finish();
    }
    for (size_t slot = 0; slot < tracks.size(); ++slot) {
        Track& t = tracks[slot];
        if (!t.hasSolid) continue;
        const auto solid = source.grid<openvdb::BoolGrid>(solidOf[slot]->getName(), solidOf[slot]);
        t.solidEvents.reset(width, height, depth);
        t.solidEvents.append(solid->tree(), 0, depth - 1);
        t.solidEvents.finish();
        const int32_t* box = t.solidEvents.nonzeroColumns();
        if (box[0] <= box[1]) t.solidColumns.add(box[0], box[1], box[2], box[3]);
        t.solidPlane.assign(size_t(width) * size_t(height), 0);
    }

    // The payloads' RGBA and tones, from one grid (and, from a file, one z slab) at a time.
    const size_t N = payloads.size();
    payloads.rgba.resize(N);
    if (v.hasTone()) payloads.tone.resize(N);
    const int32_t slab = depth; // one slab: see GridSource::grid
    for (int32_t z0 = 0; z0 < depth; z0 += slab) {
        const int32_t z1 = std::min(depth - 1, z0 + slab - 1);
        const auto [b, e] = detail::payloadRange(payloads, z0, z1);
        if (b == e) continue;
        detail::fillPayloadColor(payloads, b, e,
                                 source.grid<openvdb::Vec3SGrid>("color", v.color, z0, z1)->tree());
        detail::fillPayloadAlpha(payloads, b, e,
                                 source.grid<openvdb::FloatGrid>("alpha", v.alpha, z0, z1)->tree());
        if (v.hasTone())
            for (size_t c = 0; c < 5; ++c)
                detail::fillPayloadTone(
                    payloads, c, b, e,
                    source.grid<openvdb::FloatGrid>(kToneGridNames[c], v.tone[c], z0, z1)->tree());
    }

    // Sites of shared-boundary tracks by row: the groups in column order are in (y, x) order.
    for (Track& t : tracks) {
        if (!t.shared) continue;
        t.rowStart.assign(size_t(height) + 1, 0);
        for (size_t c = 0; c + 1 < lists.columnGroups.size(); ++c) {
            const uint32_t g = lists.findGroup(c, t.id);
            if (g == UINT32_MAX) continue;
            t.siteX.push_back(int32_t(c % size_t(width)));
            t.siteGroup.push_back(g);
            t.rowStart[c / size_t(width) + 1]++;
        }
        t.rowHasSites.assign(size_t(height), 0);
        for (int32_t y = 0; y < height; ++y) {
            if (t.rowStart[size_t(y) + 1]) t.siteRows.push_back(y);
            t.rowHasSites[size_t(y)] = t.rowStart[size_t(y) + 1] != 0;
            t.rowStart[size_t(y) + 1] += t.rowStart[size_t(y)];
        }
    }

    ownerPlane.assign(size_t(width) * size_t(height), 0);
    paddedHeight = (height + kRowBlock - 1) / kRowBlock * kRowBlock;
    const size_t transposed = size_t(width) * size_t(paddedHeight);
    valueT.resize(transposed);
    featureT.resize(transposed);
    kindT.resize(transposed);
    rowX0.resize(size_t(height));
    rowX1.resize(size_t(height));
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
    size_t bytes = m.ownerEvents.memoryBytes() + m.ownerPlane.capacity() * 4 +
                   m.valueT.capacity() * 8 + m.featureT.capacity() * 4 + m.kindT.capacity();
    for (const Track& t : m.tracks)
        bytes += t.solidEvents.memoryBytes() + t.solidPlane.capacity() + t.siteX.capacity() * 8;
    const PayloadTable& p = m.payloads;
    bytes += p.voxel.capacity() * sizeof(openvdb::Coord) + p.object.capacity() * 4 +
             p.rgba.capacity() * 16 + p.tone.capacity() * 20;
    const detail::ColumnLists& l = m.lists;
    bytes += l.columnGroups.capacity() * 4 + l.groups.capacity() * sizeof(l.groups[0]) +
             l.groupBegin.capacity() * 4 + l.entryZ.capacity() * 4 + l.entryPayload.capacity() * 4;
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

bool SliceStream::next(Slice& out) {
    Impl& m = *mImpl;
    if (m.zNext >= m.zEnd) return false;
    const int32_t zs = m.zNext++;
    const size_t plane = size_t(m.width) * size_t(m.height);
    out.z = zs;
    out.width = m.width;
    out.height = m.height;
    out.object.resize(plane);
    out.distance.resize(plane);
    out.payload.resize(plane);
    m.readOwners(zs, out);
    for (size_t slot = 0; slot < m.tracks.size(); ++slot) {
        if (m.owned[slot].empty()) continue;
        if (m.tracks[slot].shared)
            m.sharedTrack(slot, zs, out);
        else
            m.solidTrack(slot, zs, out);
    }
    return true;
}

} // namespace metamer
