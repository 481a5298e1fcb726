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
#include "PlaneReader.h"

#include <metamer/core/Error.h>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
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
    openvdb::BoolGrid::ConstPtr solid; // solid.<id>, or null: the domain is the owned voxels
    openvdb::CoordBBox solidBox;       // the solid's active bounding box
    // Shared boundary only: the object's surface columns in (y, x) order.
    std::vector<uint32_t> rowStart; // H + 1, into siteX / siteGroup
    std::vector<int32_t> siteX;
    std::vector<uint32_t> siteGroup;
    std::vector<int32_t> siteRows; // rows that hold any site
    std::vector<char> rowHasSites; // H
};

constexpr int kRowBlock = 8; // rows pass 1 transposes together: 8 doubles = one cache line

/// Per-thread scratch: the envelopes of a row and of a column, and the blocks that pass 1 and
/// pass 2 fill in cache before writing them out whole (transposes through L1 instead of one
/// strided store per voxel).
struct Scratch {
    detail::LowerEnvelope row, column;
    std::vector<double> rowValue; // kRowBlock × W, row-major
    std::vector<uint32_t> rowFeature;
    std::vector<uint8_t> rowKind;
    std::vector<float> colDistance; // H × kColumnBlock, row-major
    std::vector<uint32_t> colPayload;
    std::vector<uint8_t> colQuery;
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
        colQuery.resize(colDistance.size());
        ready = true;
    }
};

} // namespace

struct SliceStream::Impl {
    openvdb::Int32Grid::ConstPtr objectGrid;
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
    std::vector<uint8_t> kindT;     // 0 outside the domain, 1 in the solid only, 2 owned
    int32_t paddedHeight = 0;       // H rounded up to kRowBlock: the transposed row stride
    std::unique_ptr<bool[]> inSolid;
    std::vector<int32_t> rowX0, rowX1; // pass 1: the domain's extent in each row
    std::vector<Rect> owned;           // per track: the voxels it owns in this slice
    detail::PlaneReader<openvdb::Int32Tree> ownerReader;
    detail::PlaneReader<openvdb::BoolTree> solidReader;
    tbb::enumerable_thread_specific<Scratch> scratch;
    tbb::enumerable_thread_specific<std::vector<Rect>> ownedLocal;

    Scratch& localScratch() {
        Scratch& s = scratch.local();
        s.reserve(width, height);
        return s;
    }

    void readOwners(int32_t zs, Slice& out);
    void solidTrack(size_t slot, int32_t zs, Slice& out);
    void sharedTrack(size_t slot, int32_t zs, Slice& out);
    template <typename Site, typename Query>
    void columnPass(const Rect& box, Site isSite, Query isQuery, Slice& out);
};

// The owner plane, the values of empty voxels, and per track the rectangle of the voxels it
// owns in this slice.
void SliceStream::Impl::readOwners(int32_t zs, Slice& out) {
    const size_t W = size_t(width);
    tbb::parallel_for(
        tbb::blocked_range<int32_t>(0, height, 16), [&](const tbb::blocked_range<int32_t>& rows) {
            const size_t b = size_t(rows.begin()) * W, n = size_t(rows.size()) * W;
            std::memset(out.object.data() + b, 0, n * sizeof(int32_t));
            std::memset(out.distance.data() + b, 0, n * sizeof(float));
            std::memset(out.payload.data() + b, 0xff, n * sizeof(uint32_t)); // kNoPayload
        });
    ownerReader.collect(objectGrid->tree(), zs, {0, width - 1, 0, height - 1});
    for (auto& local : ownedLocal)
        local.assign(tracks.size(), Rect());
    std::atomic<int64_t> unknown{-1}; // a voxel (y·W + x) with an ID the table lacks
    int32_t* ids = out.object.data();
    tbb::parallel_for(size_t(0), ownerReader.itemCount(), [&](size_t k) {
        std::vector<Rect>& rects = ownedLocal.local();
        if (rects.size() != tracks.size()) rects.assign(tracks.size(), Rect());
        auto note = [&](int32_t id, int32_t x0, int32_t x1, int32_t y) {
            if (id < 0 || size_t(id) >= slotOfId.size() || slotOfId[size_t(id)] < 0) {
                int64_t none = -1;
                unknown.compare_exchange_strong(none, int64_t(y) * int64_t(W) + x0);
                return;
            }
            rects[size_t(slotOfId[size_t(id)])].add(x0, x1, y, y);
        };
        ownerReader.run(
            k,
            [&](int32_t x0, int32_t x1, int32_t y, int32_t id) {
                std::fill(ids + size_t(y) * W + size_t(x0), ids + size_t(y) * W + size_t(x1) + 1,
                          id);
                note(id, x0, x1, y);
            },
            [&](int32_t x0, int32_t y, const int32_t* v, int32_t n) {
                std::copy(v, v + n, ids + size_t(y) * W + size_t(x0));
                for (int32_t i = 0; i < n;) {
                    int32_t e = i + 1;
                    while (e < n && v[e] == v[i])
                        ++e;
                    if (v[i] != 0) note(v[i], x0 + i, x0 + e - 1, y);
                    i = e;
                }
            });
    });
    if (unknown >= 0) {
        const int64_t at = unknown;
        throw InputError("distance: voxel (" + std::to_string(at % width) + ", " +
                         std::to_string(at / width) + ", " + std::to_string(zs) +
                         ") has object ID " + std::to_string(out.object[size_t(at)]) +
                         ", which the file's object table lacks");
    }
    owned.assign(tracks.size(), Rect());
    for (const auto& local : ownedLocal)
        for (size_t t = 0; t < local.size(); ++t)
            owned[t].add(local[t]);
}

// Pass 2 over the columns of box, kColumnBlock neighbours per task. Pass 1 left its results
// transposed (index x·Hp + y), so a column reads contiguous memory; the task gathers its
// results in a small row-major block and writes them out row by row. Sites are the voxels
// where isSite(t, x, y) with a finite pass-1 value; the transform is written where
// isQuery(t, x, y) (voxels the track owns).
template <typename Site, typename Query>
void SliceStream::Impl::columnPass(const Rect& box, Site isSite, Query isQuery, Slice& out) {
    const int32_t blocks = (box.x1 - box.x0 + kColumnBlock) / kColumnBlock;
    const size_t W = size_t(width), Hp = size_t(paddedHeight);
    const double* val = valueT.data();
    const uint32_t* feat = featureT.data();
    float* dist = out.distance.data();
    uint32_t* pay = out.payload.data();
    tbb::parallel_for(
        tbb::blocked_range<int32_t>(0, blocks), [&](const tbb::blocked_range<int32_t>& range) {
            Scratch& s = localScratch();
            detail::LowerEnvelope& env = s.column;
            float* bd = s.colDistance.data();
            uint32_t* bp = s.colPayload.data();
            uint8_t* bq = s.colQuery.data();
            for (int32_t b = range.begin(); b != range.end(); ++b) {
                const int32_t xb = box.x0 + b * kColumnBlock;
                const int32_t nb = std::min(kColumnBlock, box.x1 + 1 - xb);
                std::memset(bq + size_t(box.y0) * kColumnBlock, 0,
                            size_t(box.y1 - box.y0 + 1) * kColumnBlock);
                for (int32_t k = 0; k < nb; ++k) {
                    const int32_t x = xb + k;
                    const size_t column = size_t(x) * Hp;
                    env.begin(voxel.y);
                    for (int32_t y = box.y0; y <= box.y1; ++y) {
                        const size_t t = column + size_t(y);
                        if (isSite(t, x, y) && val[t] < kInf) env.push(y, val[t], feat[t]);
                    }
                    const bool none = env.empty(); // no surface voxel at all: nothing is near
                    if (!none) env.finish();
                    // Queries are a subset and segments short: a cursor steps per query.
                    for (int32_t y = box.y0; y <= box.y1; ++y) {
                        if (!isQuery(column + size_t(y), x, y)) continue;
                        const size_t j = size_t(y) * kColumnBlock + size_t(k);
                        bq[j] = 1;
                        if (none) {
                            bd[j] = std::numeric_limits<float>::infinity();
                            bp[j] = kNoPayload;
                        } else {
                            bd[j] = std::sqrt(float(env.query(y, bp[j])));
                        }
                    }
                }
                for (int32_t y = box.y0; y <= box.y1; ++y) {
                    const size_t j = size_t(y) * kColumnBlock, c = size_t(y) * W + size_t(xb);
                    for (int32_t k = 0; k < nb; ++k) {
                        if (!bq[j + size_t(k)]) continue;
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
    const bool solid =
        track.solid && zs >= track.solidBox.min().z() && zs <= track.solidBox.max().z();
    if (solid) {
        // The solid contains the owned voxels; the union guards against a file where it does
        // not, and every mask value read below is written here for this slice.
        Rect s;
        s.add(std::max(0, track.solidBox.min().x()), std::min(width - 1, track.solidBox.max().x()),
              std::max(0, track.solidBox.min().y()),
              std::min(height - 1, track.solidBox.max().y()));
        box.add(s);
        bool* mask = inSolid.get();
        solidReader.collect(track.solid->tree(), zs, {box.x0, box.x1, box.y0, box.y1});
        tbb::parallel_for(tbb::blocked_range<int32_t>(box.y0, box.y1 + 1, 16),
                          [&](const tbb::blocked_range<int32_t>& rows) {
                              for (int32_t y = rows.begin(); y != rows.end(); ++y)
                                  std::memset(mask + size_t(y) * W + size_t(box.x0), 0,
                                              size_t(box.x1 - box.x0 + 1));
                          });
        tbb::parallel_for(size_t(0), solidReader.itemCount(), [&](size_t k) {
            solidReader.run(
                k,
                [&](int32_t x0, int32_t x1, int32_t y, bool) {
                    std::memset(mask + size_t(y) * W + size_t(x0), 1, size_t(x1 - x0 + 1));
                },
                [&](int32_t x0, int32_t y, const bool* v, int32_t n) {
                    std::copy(v, v + n, mask + size_t(y) * W + size_t(x0));
                });
        });
    }
    const bool* mask = inSolid.get();

    // Pass 1 along rows, kRowBlock rows per step; the sites' z step comes from the column
    // lists. Each voxel's kind (0 outside the domain, 1 in the solid only, 2 owned) and the
    // transform over the row's domain extent (values between domain voxels are never read) go
    // to a row-major block in cache, then transposed to kindT / valueT / featureT.
    const uint32_t* columnGroups = lists.columnGroups.data();
    const detail::ColumnLists::Group* groups = lists.groups.data();
    const uint32_t* entryPayload = lists.entryPayload.data();
    const size_t Hp = size_t(paddedHeight);
    const int32_t firstBlock = box.y0 / kRowBlock, lastBlock = box.y1 / kRowBlock;
    tbb::parallel_for(firstBlock, lastBlock + 1, [&](int32_t block) {
        Scratch& s = localScratch();
        detail::LowerEnvelope& env = s.row;
        const int32_t y0 = block * kRowBlock;
        for (int32_t r = 0; r < kRowBlock; ++r) {
            const int32_t y = y0 + r;
            uint8_t* kind = s.rowKind.data() + size_t(r) * W;
            if (y < box.y0 || y > box.y1) {
                std::memset(kind + box.x0, 0, size_t(box.x1 - box.x0 + 1));
                continue;
            }
            const size_t row = size_t(y) * W;
            int32_t first = INT32_MAX, last = INT32_MIN;
            env.begin(voxel.x);
            for (int32_t x = box.x0; x <= box.x1; ++x) {
                const size_t c = row + size_t(x);
                const bool own = ids[c] == id;
                const bool in = own || (solid && mask[c]);
                kind[x] = uint8_t(own ? 2 : in ? 1 : 0);
                if (!in) continue;
                if (first > x) first = x;
                last = x;
                uint32_t g = columnGroups[c];
                const uint32_t ge = columnGroups[c + 1];
                while (g < ge && groups[g].object != id)
                    ++g;
                if (g == ge) continue;
                const detail::ColumnLists::Group& nearest = lists.advance(g, zs);
                const double dz = double(nearest.z - zs) * voxel.z;
                env.push(x, dz * dz, entryPayload[nearest.cursor]);
            }
            rowX0[size_t(y)] = first;
            rowX1[size_t(y)] = last;
            if (first > last) continue;
            double* val = s.rowValue.data() + size_t(r) * W;
            uint32_t* feat = s.rowFeature.data() + size_t(r) * W;
            if (env.empty()) {
                std::fill(val + first, val + last + 1, kInf);
                continue;
            }
            // Segments are long here (rows see the few surface sites near their ends).
            env.fill(first, last, [=](int32_t x, double d, uint32_t f) {
                val[x] = d;
                feat[x] = f;
            });
        }
        const double* rv = s.rowValue.data();
        const uint32_t* rf = s.rowFeature.data();
        const uint8_t* rk = s.rowKind.data();
        for (int32_t x = box.x0; x <= box.x1; ++x) {
            const size_t t = size_t(x) * Hp + size_t(y0);
            for (int32_t r = 0; r < kRowBlock; ++r) {
                const size_t i = size_t(r) * W + size_t(x);
                kindT[t + size_t(r)] = rk[i];
                valueT[t + size_t(r)] = rv[i];
                featureT[t + size_t(r)] = rf[i];
            }
        }
    });
    Rect domain;
    for (int32_t y = box.y0; y <= box.y1; ++y)
        if (rowX0[size_t(y)] <= rowX1[size_t(y)])
            domain.add(rowX0[size_t(y)], rowX1[size_t(y)], y, y);
    if (domain.empty()) return;
    const uint8_t* kind = kindT.data();
    columnPass(
        domain, [=](size_t t, int32_t, int32_t) { return kind[t] != 0; },
        [=](size_t t, int32_t, int32_t) { return kind[t] == 2; }, out);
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
            query, [](size_t, int32_t, int32_t) { return false; }, isQuery, out);
        return;
    }
    double* val = valueT.data();
    uint32_t* feat = featureT.data();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, track.siteRows.size(), 8),
                      [&](const tbb::blocked_range<size_t>& range) {
                          detail::LowerEnvelope& env = localScratch().row;
                          for (size_t r = range.begin(); r != range.end(); ++r) {
                              const int32_t y = track.siteRows[r];
                              env.begin(voxel.x);
                              for (uint32_t j = track.rowStart[size_t(y)];
                                   j < track.rowStart[size_t(y) + 1]; ++j) {
                                  const detail::ColumnLists::Group& nearest =
                                      lists.advance(track.siteGroup[j], zs);
                                  const double dz = double(nearest.z - zs) * voxel.z;
                                  env.push(track.siteX[j], dz * dz,
                                           lists.entryPayload[nearest.cursor]);
                              }
                              env.fill(query.x0, query.x1, [=](int32_t x, double d, uint32_t f) {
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
        box, [=](size_t, int32_t, int32_t y) { return rowHasSites[y] != 0; }, isQuery, out);
}

SliceStream::SliceStream(const SurfaceVolume& volume, const SliceStreamOptions& options)
    : mImpl(std::make_unique<Impl>()) {
    Impl& m = *mImpl;
    if (!volume.object || !volume.surface || !volume.color || !volume.alpha)
        throw InputError("distance: the surface volume lacks one of its object, surface, color "
                         "and alpha grids");
    const glm::ivec3 dims = volume.dims;
    if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0)
        throw InputError("distance: the surface volume's dimensions " + std::to_string(dims.x) +
                         " × " + std::to_string(dims.y) + " × " + std::to_string(dims.z) +
                         " are not positive");
    const glm::dvec3 v = volume.voxelSize;
    if (!(v.x > 0 && v.y > 0 && v.z > 0) || !std::isfinite(v.x + v.y + v.z))
        throw InputError("distance: the voxel size must be positive and finite");
    if (options.zBegin < 0 || options.zBegin >= std::min(options.zEnd, dims.z))
        throw InputError(
            "distance: slice range " + std::to_string(options.zBegin) + ":" +
            (options.zEnd == INT32_MAX ? std::string() : std::to_string(options.zEnd)) +
            " selects no slice of the print's 0:" + std::to_string(dims.z));
    m.width = dims.x;
    m.height = dims.y;
    m.depth = dims.z;
    m.zBegin = m.zNext = options.zBegin;
    m.zEnd = std::min(options.zEnd, dims.z);
    m.voxel = v;
    m.objectGrid = volume.object;

    int32_t maxId = 0;
    for (const ObjectInfo& o : volume.objects) {
        if (o.id <= 0 || o.id > (1 << 24))
            throw InputError("distance: object ID " + std::to_string(o.id) + " (" + o.name +
                             ") is outside 1.." + std::to_string(1 << 24));
        maxId = std::max(maxId, o.id);
    }
    m.slotOfId.assign(size_t(maxId) + 1, -1);
    for (const ObjectInfo& o : volume.objects) {
        if (m.slotOfId[size_t(o.id)] >= 0)
            throw InputError("distance: object ID " + std::to_string(o.id) +
                             " appears twice in the object table");
        m.slotOfId[size_t(o.id)] = int32_t(m.tracks.size());
        Track t;
        t.id = o.id;
        t.shared = o.boundaryShared;
        if (o.hasSolidGrid) {
            const std::string name = "solid." + std::to_string(o.id);
            for (const auto& g : volume.solids)
                if (g && g->getName() == name) t.solid = g;
            if (!t.solid)
                throw InputError("distance: object " + std::to_string(o.id) + " (" + o.name +
                                 ") should have a " + name + " grid, but the volume lacks it");
            t.solidBox = t.solid->evalActiveVoxelBoundingBox();
        }
        m.tracks.push_back(std::move(t));
    }

    detail::buildColumnLists(volume, m.slotOfId, m.payloads, m.lists);

    // Sites of shared-boundary tracks by row: the groups in column order are in (y, x) order.
    for (Track& t : m.tracks) {
        if (!t.shared) continue;
        t.rowStart.assign(size_t(m.height) + 1, 0);
        for (size_t c = 0; c + 1 < m.lists.columnGroups.size(); ++c) {
            const uint32_t g = m.lists.findGroup(c, t.id);
            if (g == UINT32_MAX) continue;
            t.siteX.push_back(int32_t(c % size_t(m.width)));
            t.siteGroup.push_back(g);
            t.rowStart[c / size_t(m.width) + 1]++;
        }
        t.rowHasSites.assign(size_t(m.height), 0);
        for (int32_t y = 0; y < m.height; ++y) {
            if (t.rowStart[size_t(y) + 1]) t.siteRows.push_back(y);
            t.rowHasSites[size_t(y)] = t.rowStart[size_t(y) + 1] != 0;
            t.rowStart[size_t(y) + 1] += t.rowStart[size_t(y)];
        }
    }

    const size_t plane = size_t(m.width) * size_t(m.height);
    m.paddedHeight = (m.height + kRowBlock - 1) / kRowBlock * kRowBlock;
    const size_t transposed = size_t(m.width) * size_t(m.paddedHeight);
    m.valueT.resize(transposed);
    m.featureT.resize(transposed);
    m.kindT.resize(transposed);
    m.rowX0.resize(size_t(m.height));
    m.rowX1.resize(size_t(m.height));
    bool anySolid = false;
    for (const Track& t : m.tracks)
        anySolid = anySolid || t.solid;
    if (anySolid) m.inSolid.reset(new bool[plane]);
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
