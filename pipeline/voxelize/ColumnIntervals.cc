#include "ColumnIntervals.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>

namespace metamer {
namespace detail {

namespace {

using Wide = __int128;

/// Sub-voxel lattice: 2^kLatticeBits lattice steps per voxel in x and y.
constexpr int kLatticeBits = 20;
constexpr int64_t kHalfVoxel = int64_t(1) << (kLatticeBits - 1);

struct Crossing {
    uint64_t column;  // j * W + i
    int32_t boundary; // first voxel k whose centre lies strictly above the crossing, in [0, D]
    int32_t delta;    // winding change going up: +1 entering (n_z < 0), -1 leaving
    bool operator<(const Crossing& o) const {
        if (column != o.column) return column < o.column;
        if (boundary != o.boundary) return boundary < o.boundary;
        return delta < o.delta;
    }
};

struct LatticePoint {
    int64_t x, y;
};

inline Wide edgeFunction(const LatticePoint& u, const LatticePoint& v, int64_t px, int64_t py) {
    return Wide(v.x - u.x) * Wide(py - u.y) - Wide(v.y - u.y) * Wide(px - u.x);
}

/// Top-left rule: of an edge and its reverse, exactly one owns the points lying on it.
inline bool ownsEdgePoints(const LatticePoint& u, const LatticePoint& v) {
    const int64_t dx = v.x - u.x, dy = v.y - u.y;
    return dy < 0 || (dy == 0 && dx < 0);
}

/// Smallest i with centre (2i + 1) * half >= x.
inline int64_t firstColumnAtOrAbove(int64_t x) {
    const int64_t num = x - kHalfVoxel;
    const int64_t den = 2 * kHalfVoxel;
    return num >= 0 ? (num + den - 1) / den : -((-num) / den);
}
/// Largest i with centre <= x.
inline int64_t lastColumnAtOrBelow(int64_t x) {
    const int64_t num = x - kHalfVoxel;
    const int64_t den = 2 * kHalfVoxel;
    return num >= 0 ? num / den : -((-num + den - 1) / den);
}

void collectCrossings(const MeshPart& mesh, const PrintGrid& grid, size_t f,
                      const std::vector<LatticePoint>& lattice, std::vector<Crossing>& out) {
    const glm::uvec3 t = mesh.triangles[f];
    LatticePoint a = lattice[t[0]], b = lattice[t[1]], c = lattice[t[2]];
    double za = mesh.positions[t[0]].z, zb = mesh.positions[t[1]].z, zc = mesh.positions[t[2]].z;
    const Wide area = edgeFunction(a, b, c.x, c.y);
    if (area == 0) return; // vertical in projection: its neighbours carry the crossing
    int32_t delta = -1;    // counter-clockwise from +z: normal up, the ray leaves the solid
    if (area < 0) {
        std::swap(b, c);
        std::swap(zb, zc);
        delta = +1;
    }
    const Wide area2 = area < 0 ? -area : area;

    const int64_t i0 = std::max<int64_t>(0, firstColumnAtOrAbove(std::min({a.x, b.x, c.x})));
    const int64_t i1 =
        std::min<int64_t>(grid.dims.x - 1, lastColumnAtOrBelow(std::max({a.x, b.x, c.x})));
    const int64_t j0 = std::max<int64_t>(0, firstColumnAtOrAbove(std::min({a.y, b.y, c.y})));
    const int64_t j1 =
        std::min<int64_t>(grid.dims.y - 1, lastColumnAtOrBelow(std::max({a.y, b.y, c.y})));
    if (i0 > i1 || j0 > j1) return;

    const bool ownsBC = ownsEdgePoints(b, c), ownsCA = ownsEdgePoints(c, a),
               ownsAB = ownsEdgePoints(a, b);
    const double invArea = 1.0 / double(area2);
    const double kz = 1.0 / grid.voxel.z;
    for (int64_t j = j0; j <= j1; ++j) {
        const int64_t py = (2 * j + 1) * kHalfVoxel;
        for (int64_t i = i0; i <= i1; ++i) {
            const int64_t px = (2 * i + 1) * kHalfVoxel;
            const Wide ea = edgeFunction(b, c, px, py);
            if (!(ea > 0 || (ea == 0 && ownsBC))) continue;
            const Wide eb = edgeFunction(c, a, px, py);
            if (!(eb > 0 || (eb == 0 && ownsCA))) continue;
            const Wide ec = edgeFunction(a, b, px, py);
            if (!(ec > 0 || (ec == 0 && ownsAB))) continue;
            const double z = (double(ea) * za + double(eb) * zb + double(ec) * zc) * invArea;
            const double zi = (z - grid.origin.z) * kz - 0.5;
            const double boundary = std::floor(zi) + 1.0;
            const int32_t bk = int32_t(std::clamp(boundary, 0.0, double(grid.dims.z)));
            out.push_back({uint64_t(j) * uint64_t(grid.dims.x) + uint64_t(i), bk, delta});
        }
    }
}

} // namespace

std::pair<const ZRun*, const ZRun*> ColumnIntervals::column(int32_t i, int32_t j) const {
    const int32_t r = j - mRowBegin;
    if (r < 0 || r + 1 >= int32_t(mRowOffset.size())) return {nullptr, nullptr};
    const int32_t* begin = mI.data() + mRowOffset[size_t(r)];
    const int32_t* end = mI.data() + mRowOffset[size_t(r) + 1];
    const int32_t* first = std::lower_bound(begin, end, i);
    const int32_t* last = first;
    while (last != end && *last == i)
        ++last;
    return {mZ.data() + (first - mI.data()), mZ.data() + (last - mI.data())};
}

uint64_t ColumnIntervals::insideVoxels() const {
    uint64_t n = 0;
    for (const ZRun& r : mZ)
        n += uint64_t(r.k1 - r.k0);
    return n;
}

ColumnIntervals classifyColumns(const MeshPart& mesh, const PrintGrid& grid, bool evenOdd,
                                ClassificationStats* stats) {
    // Snap x, y to the lattice once per vertex, so every triangle sharing an edge sees exactly
    // the same integer endpoints: that is what makes the top-left rule exact.
    const double scale = double(int64_t(1) << kLatticeBits);
    std::vector<LatticePoint> lattice(mesh.positions.size());
    tbb::parallel_for(size_t(0), mesh.positions.size(), [&](size_t v) {
        const glm::dvec3& p = mesh.positions[v];
        lattice[v] = {int64_t(std::llround((p.x - grid.origin.x) / grid.voxel.x * scale)),
                      int64_t(std::llround((p.y - grid.origin.y) / grid.voxel.y * scale))};
    });

    tbb::enumerable_thread_specific<std::vector<Crossing>> local;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, mesh.triangles.size(), 256),
                      [&](const tbb::blocked_range<size_t>& range) {
                          auto& out = local.local();
                          for (size_t f = range.begin(); f != range.end(); ++f)
                              collectCrossings(mesh, grid, f, lattice, out);
                      });
    std::vector<Crossing> crossings;
    size_t total = 0;
    for (const auto& v : local)
        total += v.size();
    crossings.reserve(total);
    for (auto& v : local) {
        crossings.insert(crossings.end(), v.begin(), v.end());
        std::vector<Crossing>().swap(v);
    }
    tbb::parallel_sort(crossings.begin(), crossings.end());

    std::vector<ColumnIntervals::Run> runs;
    uint64_t leaking = 0;
    const uint64_t W = uint64_t(grid.dims.x);
    for (size_t s = 0; s < crossings.size();) {
        size_t e = s;
        while (e < crossings.size() && crossings[e].column == crossings[s].column)
            ++e;
        const int32_t i = int32_t(crossings[s].column % W);
        const int32_t j = int32_t(crossings[s].column / W);
        int winding = 0;
        for (size_t c = s; c < e; ++c) {
            const bool insideBefore = evenOdd ? (winding & 1) != 0 : winding != 0;
            const int32_t k0 = c == s ? 0 : crossings[c - 1].boundary;
            const int32_t k1 = crossings[c].boundary;
            if (insideBefore && k1 > k0) {
                if (!runs.empty() && runs.back().i == i && runs.back().j == j &&
                    runs.back().k1 == k0)
                    runs.back().k1 = k1;
                else
                    runs.push_back({i, j, k0, k1});
            }
            winding += crossings[c].delta;
        }
        if (evenOdd ? (winding & 1) != 0 : winding != 0) ++leaking;
        s = e;
    }

    std::vector<Crossing>().swap(crossings);

    ColumnIntervals result;
    if (!runs.empty()) {
        result.mRowBegin = runs.front().j;
        const int32_t rowEnd = runs.back().j + 1;
        result.mRowOffset.assign(size_t(rowEnd - result.mRowBegin + 1), 0);
        size_t r = 0;
        for (int32_t j = result.mRowBegin; j <= rowEnd; ++j) {
            while (r < runs.size() && runs[r].j < j)
                ++r;
            result.mRowOffset[size_t(j - result.mRowBegin)] = uint32_t(r);
        }
        result.mZ.reserve(runs.size());
        result.mI.reserve(runs.size());
        for (const auto& run : runs) {
            result.mZ.push_back({run.k0, run.k1});
            result.mI.push_back(run.i);
        }
    }
    if (stats) {
        stats->crossings = total;
        stats->leakingColumns = leaking;
    }
    return result;
}

} // namespace detail
} // namespace metamer
