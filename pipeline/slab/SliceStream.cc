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

#include <metamer/core/Error.h>

#include <openvdb/tools/Dense.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>

namespace metamer {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kColumnBlock = 16; // columns gathered together in pass 2 (cache lines of rows)

/// Inclusive index rectangle of a slice; empty when x0 > x1.
struct Rect {
    int32_t x0 = INT32_MAX, x1 = INT32_MIN, y0 = INT32_MAX, y1 = INT32_MIN;
    bool empty() const { return x0 > x1; }
    void add(int32_t xa, int32_t xb, int32_t y) {
        x0 = std::min(x0, xa);
        x1 = std::max(x1, xb);
        y0 = std::min(y0, y);
        y1 = std::max(y1, y);
    }
    void add(const Rect& r) {
        if (r.empty()) return;
        add(r.x0, r.x1, r.y0);
        y1 = std::max(y1, r.y1);
    }
};

/// One object's track: what its domain is and, for a shared boundary, its sites by row.
struct Track {
    int32_t id = 0;
    bool shared = false;                  // boundaryShared: the full-footprint domain
    openvdb::BoolGrid::ConstPtr solid;    // solid.<id>, or null: the domain is the owned voxels
    openvdb::CoordBBox solidBox;          // the solid's active bounding box
    // Shared boundary only: the object's surface columns in (y, x) order.
    std::vector<uint32_t> rowStart;       // H + 1, into siteX / siteGroup
    std::vector<int32_t> siteX;
    std::vector<uint32_t> siteGroup;
    std::vector<int32_t> siteRows;        // rows that hold any site
    std::vector<char> rowHasSites;        // H
};

/// Per-thread scratch, sized for the longest row or column.
struct Scratch {
    detail::LowerEnvelope envelope;
    std::vector<int32_t> pos, query;
    std::vector<double> f;
    std::vector<uint32_t> feature;
    // Pass 2: kColumnBlock columns gathered at once.
    std::vector<int32_t> blockPos, blockQuery;
    std::vector<double> blockF;
    std::vector<uint32_t> blockFeature;

    void reserve(int32_t width, int32_t height) {
        const size_t n = size_t(std::max(width, height));
        if (pos.size() >= n) return;
        envelope.reserve(n);
        pos.resize(n);
        query.resize(n);
        f.resize(n);
        feature.resize(n);
        const size_t b = size_t(kColumnBlock) * size_t(height);
        blockPos.resize(b);
        blockQuery.resize(b);
        blockF.resize(b);
        blockFeature.resize(b);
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

    // Per-slice buffers, W·H, reused.
    std::vector<double> value;     // pass 1: squared distance (mm²) of the current track
    std::vector<uint32_t> feature; // pass 1: its payload index
    std::unique_ptr<bool[]> inSolid;
    std::vector<Rect> owned;       // per track: the voxels it owns in this slice
    tbb::enumerable_thread_specific<Scratch> scratch;
    tbb::enumerable_thread_specific<std::vector<Rect>> ownedLocal;

    Scratch& localScratch() {
        Scratch& s = scratch.local();
        s.reserve(width, height);
        return s;
    }

    void extractOwners(int32_t zs, Slice& out);
    void ownedOrSolidTrack(size_t slot, int32_t zs, Slice& out);
    void sharedTrack(size_t slot, int32_t zs, Slice& out);
    template <typename Site, typename Query>
    void columnPass(const Rect& box, Site isSite, Query isQuery, Slice& out);
};

// The owner plane, the default values of empty voxels, and per track the rectangle of the
// voxels it owns. Row blocks of 8 match the leaves, so each block reads its leaves once.
void SliceStream::Impl::extractOwners(int32_t zs, Slice& out) {
    const openvdb::CoordBBox plane(openvdb::Coord(0, 0, zs),
                                   openvdb::Coord(width - 1, height - 1, zs));
    openvdb::tools::Dense<int32_t, openvdb::tools::LayoutXYZ> dense(plane, out.object.data());
    for (auto& local : ownedLocal) local.assign(tracks.size(), Rect());
    std::atomic<int64_t> unknown{-1}; // first voxel (y·W + x) with an ID the table lacks
    const openvdb::Int32Tree& tree = objectGrid->tree();
    tbb::parallel_for(tbb::blocked_range<int32_t>(0, (height + 7) / 8),
                      [&](const tbb::blocked_range<int32_t>& blocks) {
        std::vector<Rect>& rects = ownedLocal.local();
        if (rects.size() != tracks.size()) rects.assign(tracks.size(), Rect());
        for (int32_t b = blocks.begin(); b != blocks.end(); ++b) {
            const int32_t y0 = b * 8, y1 = std::min(height, y0 + 8) - 1;
            tree.root().copyToDense(openvdb::CoordBBox(openvdb::Coord(0, y0, zs),
                                                openvdb::Coord(width - 1, y1, zs)),
                             dense);
            for (int32_t y = y0; y <= y1; ++y) {
                const size_t row = size_t(y) * size_t(width);
                const int32_t* ids = out.object.data() + row;
                float* dist = out.distance.data() + row;
                uint32_t* pay = out.payload.data() + row;
                for (int32_t x = 0; x < width;) {
                    const int32_t id = ids[x];
                    if (id == 0) {
                        dist[x] = 0.0f;
                        pay[x] = kNoPayload;
                        ++x;
                        continue;
                    }
                    int32_t e = x + 1;
                    while (e < width && ids[e] == id) ++e;
                    if (id < 0 || size_t(id) >= slotOfId.size() || slotOfId[size_t(id)] < 0) {
                        int64_t none = -1;
                        unknown.compare_exchange_strong(none, int64_t(row) + x);
                    } else {
                        rects[size_t(slotOfId[size_t(id)])].add(x, e - 1, y);
                    }
                    x = e;
                }
            }
        }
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
        for (size_t t = 0; t < local.size(); ++t) owned[t].add(local[t]);
}

// Pass 2 over the columns of box, kColumnBlock at a time: sites are the voxels where isSite
// (their pass-1 value was written for this track and slice) whose value is finite, and the
// transform is written where isQuery (voxels the track owns).
template <typename Site, typename Query>
void SliceStream::Impl::columnPass(const Rect& box, Site isSite, Query isQuery, Slice& out) {
    const int32_t blocks = (box.x1 - box.x0 + kColumnBlock) / kColumnBlock;
    tbb::parallel_for(tbb::blocked_range<int32_t>(0, blocks), [&](
                                                                  const tbb::blocked_range<int32_t>& range) {
        Scratch& s = localScratch();
        const size_t H = size_t(height);
        for (int32_t b = range.begin(); b != range.end(); ++b) {
            const int32_t xb = box.x0 + b * kColumnBlock;
            const int32_t nb = std::min(kColumnBlock, box.x1 + 1 - xb);
            int nSite[kColumnBlock] = {}, nQuery[kColumnBlock] = {};
            for (int32_t y = box.y0; y <= box.y1; ++y) {
                const size_t row = size_t(y) * size_t(width) + size_t(xb);
                for (int32_t k = 0; k < nb; ++k) {
                    const size_t c = row + size_t(k);
                    if (isSite(c, y) && value[c] < kInf) {
                        const size_t j = size_t(k) * H + size_t(nSite[k]++);
                        s.blockPos[j] = y;
                        s.blockF[j] = value[c];
                        s.blockFeature[j] = feature[c];
                    }
                    if (isQuery(c)) s.blockQuery[size_t(k) * H + size_t(nQuery[k]++)] = y;
                }
            }
            for (int32_t k = 0; k < nb; ++k) {
                const size_t base = size_t(k) * H;
                const size_t x = size_t(xb + k);
                if (nSite[k] == 0) {
                    for (int j = 0; j < nQuery[k]; ++j) {
                        const size_t c = size_t(s.blockQuery[base + size_t(j)]) * size_t(width) + x;
                        out.distance[c] = std::numeric_limits<float>::infinity();
                        out.payload[c] = kNoPayload;
                    }
                    continue;
                }
                s.envelope.build(&s.blockPos[base], &s.blockF[base], nSite[k], voxel.y);
                for (int j = 0; j < nQuery[k]; ++j) {
                    const int32_t y = s.blockQuery[base + size_t(j)];
                    int site = 0;
                    const double d = s.envelope.query(y, site);
                    const size_t c = size_t(y) * size_t(width) + x;
                    out.distance[c] = float(std::sqrt(d));
                    out.payload[c] = s.blockFeature[base + size_t(site)];
                }
            }
        }
    });
}

// Domain = the solid (solid.<id>, or the owned voxels where the object has no solid grid).
void SliceStream::Impl::ownedOrSolidTrack(size_t slot, int32_t zs, Slice& out) {
    const Track& track = tracks[slot];
    const int32_t id = track.id;
    const int32_t* ids = out.object.data();
    Rect box = owned[slot];
    const bool solid = track.solid && zs >= track.solidBox.min().z() &&
                       zs <= track.solidBox.max().z();
    if (solid) {
        // The solid contains the owned voxels; the union guards against a file where it does
        // not, and every mask value read below is written here for this slice.
        Rect s;
        s.add(std::max(0, track.solidBox.min().x()), std::min(width - 1, track.solidBox.max().x()),
              std::max(0, track.solidBox.min().y()));
        s.y1 = std::min(height - 1, track.solidBox.max().y());
        box.add(s);
        const openvdb::CoordBBox plane(openvdb::Coord(0, 0, zs),
                                       openvdb::Coord(width - 1, height - 1, zs));
        openvdb::tools::Dense<bool, openvdb::tools::LayoutXYZ> dense(plane, inSolid.get());
        const openvdb::BoolTree& tree = track.solid->tree();
        tbb::parallel_for(tbb::blocked_range<int32_t>(box.y0, box.y1 + 1, 8),
                          [&](const tbb::blocked_range<int32_t>& rows) {
            tree.root().copyToDense(openvdb::CoordBBox(openvdb::Coord(box.x0, rows.begin(), zs),
                                                openvdb::Coord(box.x1, rows.end() - 1, zs)),
                             dense);
        });
    }
    const bool* mask = inSolid.get();
    auto member = [=](size_t c) { return ids[c] == id || (solid && mask[c]); };

    // Pass 1 along rows; the sites' z step comes from the column lists.
    Rect domain;
    tbb::enumerable_thread_specific<Rect> domainLocal;
    tbb::parallel_for(tbb::blocked_range<int32_t>(box.y0, box.y1 + 1, 2),
                      [&](const tbb::blocked_range<int32_t>& rows) {
        Scratch& s = localScratch();
        Rect& dom = domainLocal.local();
        for (int32_t y = rows.begin(); y != rows.end(); ++y) {
            const size_t row = size_t(y) * size_t(width);
            int n = 0, m = 0;
            for (int32_t x = box.x0; x <= box.x1; ++x) {
                const size_t c = row + size_t(x);
                if (!member(c)) continue;
                s.query[size_t(m++)] = x;
                const uint32_t g = lists.findGroup(c, id);
                if (g == UINT32_MAX) continue;
                const uint32_t k = lists.advance(g, zs);
                const double dz = double(lists.entryZ[k] - zs) * voxel.z;
                s.pos[size_t(n)] = x;
                s.f[size_t(n)] = dz * dz;
                s.feature[size_t(n)] = lists.entryPayload[k];
                ++n;
            }
            if (m == 0) continue;
            dom.add(s.query[0], s.query[size_t(m - 1)], y);
            if (n == 0) {
                for (int j = 0; j < m; ++j) value[row + size_t(s.query[size_t(j)])] = kInf;
                continue;
            }
            s.envelope.build(s.pos.data(), s.f.data(), n, voxel.x);
            for (int j = 0; j < m; ++j) {
                const int32_t x = s.query[size_t(j)];
                int site = 0;
                value[row + size_t(x)] = s.envelope.query(x, site);
                feature[row + size_t(x)] = s.feature[size_t(site)];
            }
        }
    });
    for (const Rect& r : domainLocal) domain.add(r);
    if (domain.empty()) return;
    columnPass(domain, [=](size_t c, int32_t) { return member(c); },
               [=](size_t c) { return ids[c] == id; }, out);
}

// Domain wide enough to be exact for any shape: all of the object's surface columns as sites.
void SliceStream::Impl::sharedTrack(size_t slot, int32_t zs, Slice& out) {
    Track& track = tracks[slot];
    const int32_t id = track.id;
    const int32_t* ids = out.object.data();
    const Rect query = owned[slot];
    auto isQuery = [=](size_t c) { return ids[c] == id; };
    if (track.siteRows.empty()) { // no surface voxel at all: nothing is near
        columnPass(query, [](size_t, int32_t) { return false; }, isQuery, out);
        return;
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, track.siteRows.size(), 2),
                      [&](const tbb::blocked_range<size_t>& range) {
        Scratch& s = localScratch();
        for (size_t r = range.begin(); r != range.end(); ++r) {
            const int32_t y = track.siteRows[r];
            const size_t row = size_t(y) * size_t(width);
            int n = 0;
            for (uint32_t j = track.rowStart[size_t(y)]; j < track.rowStart[size_t(y) + 1]; ++j) {
                const uint32_t k = lists.advance(track.siteGroup[j], zs);
                const double dz = double(lists.entryZ[k] - zs) * voxel.z;
                s.pos[size_t(n)] = track.siteX[j];
                s.f[size_t(n)] = dz * dz;
                s.feature[size_t(n)] = lists.entryPayload[k];
                ++n;
            }
            s.envelope.build(s.pos.data(), s.f.data(), n, voxel.x);
            for (int32_t x = query.x0; x <= query.x1; ++x) {
                int site = 0;
                value[row + size_t(x)] = s.envelope.query(x, site);
                feature[row + size_t(x)] = s.feature[size_t(site)];
            }
        }
    });
    // Pass 2: every row with sites is a site of every query column.
    Rect box = query;
    box.y0 = std::min(box.y0, track.siteRows.front());
    box.y1 = std::max(box.y1, track.siteRows.back());
    const char* rowHasSites = track.rowHasSites.data();
    columnPass(box, [=](size_t, int32_t y) { return rowHasSites[y] != 0; }, isQuery, out);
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
        throw InputError("distance: slice range " + std::to_string(options.zBegin) + ":" +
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
    m.value.resize(plane);
    m.feature.resize(plane);
    bool anySolid = false;
    for (const Track& t : m.tracks) anySolid = anySolid || t.solid;
    if (anySolid) m.inSolid.reset(new bool[plane]);
}

SliceStream::~SliceStream() = default;

const PayloadTable& SliceStream::payloads() const { return mImpl->payloads; }
int32_t SliceStream::zBegin() const { return mImpl->zBegin; }
int32_t SliceStream::zEnd() const { return mImpl->zEnd; }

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
    m.extractOwners(zs, out);
    for (size_t slot = 0; slot < m.tracks.size(); ++slot) {
        if (m.owned[slot].empty()) continue;
        if (m.tracks[slot].shared) m.sharedTrack(slot, zs, out);
        else m.ownedOrSolidTrack(slot, zs, out);
    }
    return true;
}

} // namespace metamer
