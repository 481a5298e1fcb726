// Layered halftoner: statistics against the tonal values (the figures), eq. 3 against
// an independent evaluation of core/Hash.h, dot spacing against the ideal hexagonal packing,
// byte identity across thread counts and z ranges.
#include "HalftoneTestUtil.h"

#include <metamer/core/Error.h>
#include <metamer/core/Hash.h>
#include <metamer/slab/SliceStream.h>

#include <glm/vec2.hpp>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cstdio>

namespace metamer {
namespace {

using test::DenseVolume;
using test::flatSlab;
using test::halftoneRange;

constexpr uint8_t C = 1, M = 2, Y = 3, K = 4, W = 5, T = 6;

/// Per material index 0..6, counts over voxels of v whose distance satisfies pred.
template <typename Pred>
std::array<double, 7> counts(const DenseVolume& v, const std::vector<uint8_t>& mat, Pred pred) {
    std::array<double, 7> c{};
    for (size_t i = 0; i < mat.size(); ++i)
        if (v.object[i] && pred(v.distance[i])) c[mat[i]] += 1;
    return c;
}

TEST(LayeredHalftoner, ToneFidelityOnFlatSlab) {
    const HalftoneOptions opt; // near depth 0.5 mm
    const std::array<std::array<float, 5>, 3> tones = {{{0.2f, 0.1f, 0.3f, 0.05f, 0.0f},
                                                        {0.5f, 0.4f, 0.3f, 0.2f, 0.0f},
                                                        {0.0f, 0.0f, 0.0f, 0.9f, 0.0f}}};
    for (const auto& tone : tones) {
        const DenseVolume v = flatSlab({120, 60, 64}, 2, 62, tone);
        const auto mat = halftoneRange(v, opt, defaultPrinter(), 0, v.dims.z);
        const auto nearCount = counts(v, mat, [&](float d) { return d < opt.nearDepthMm; });
        const auto deepCount = counts(v, mat, [&](float d) { return d >= opt.nearDepthMm; });
        double nearTotal = 0;
        for (double c : nearCount)
            nearTotal += c;
        ASSERT_GE(nearTotal, 1e4);
        const std::array<float, 5> p = materialProbabilities(tone);
        for (int k = 0; k < 5; ++k)
            EXPECT_NEAR(nearCount[size_t(k + 1)] / nearTotal, p[size_t(k)], 0.01)
                << "material " << k + 1 << " for tone " << tone[0] << "," << tone[1] << ","
                << tone[2] << "," << tone[3];
        EXPECT_EQ(nearCount[T], 0); // γ = 0: no clear
        for (uint8_t m : {C, M, Y, K})
            EXPECT_EQ(deepCount[m], 0) << "coloured voxel too deep";
        EXPECT_GT(deepCount[W], 0);
    }
}

TEST(LayeredHalftoner, TranslucencyControl) {
    HalftoneOptions opt;
    for (const float gamma : {0.25f, 0.5f, 0.75f, 1.0f}) {
        const DenseVolume v = flatSlab({100, 50, 64}, 0, 64, {0, 0, 0, 0, gamma});
        const auto mat = halftoneRange(v, opt, defaultPrinter(), 0, v.dims.z);
        const auto nearC = counts(v, mat, [&](float d) { return d < opt.nearDepthMm; });
        const auto deepC = counts(v, mat, [&](float d) { return d >= opt.nearDepthMm; });
        const double t = opt.threshold;
        EXPECT_NEAR(nearC[T] / (nearC[W] + nearC[T]), std::min(t, double(gamma)) / t, 0.01)
            << "near, γ = " << gamma;
        EXPECT_NEAR(deepC[T] / (deepC[W] + deepC[T]), std::max(0.0, gamma - t) / (1 - t), 0.01)
            << "deep, γ = " << gamma;
        ASSERT_GT(deepC[W] + deepC[T], 1e4);
    }
}

/// Every white/clear decision equals uniformAtVoxel(x, y, z, seed) < τ evaluated directly.
TEST(LayeredHalftoner, WhiteToClearUsesTheVoxelHash) {
    HalftoneOptions opt;
    opt.seed = 12345;
    const DenseVolume v = flatSlab({40, 20, 50}, 0, 50, {0, 0, 0, 0, 0.7f});
    const auto mat = halftoneRange(v, opt, defaultPrinter(), 0, v.dims.z);
    size_t checked = 0;
    for (int z = 0; z < v.dims.z; ++z)
        for (int y = 0; y < v.dims.y; ++y)
            for (int x = 0; x < v.dims.x; ++x) {
                const size_t i = v.at(x, y, z);
                ASSERT_TRUE(mat[i] == W || mat[i] == T);
                const bool nearSurface = v.distance[i] < opt.nearDepthMm;
                const double tau = whiteToClearProbability(0.7, nearSurface, 0.5);
                const bool clear = uniformAtVoxel(x, y, z, opt.seed) < tau;
                ASSERT_EQ(mat[i] == T, clear) << x << "," << y << "," << z;
                ++checked;
            }
    EXPECT_EQ(checked, v.object.size());
}

/// Mean nearest-neighbour distance (mm) of the points, each point's neighbour searched among
/// all; only points at least `margin` from the box edge count (no edge bias).
double meanNearestNeighbour(const std::vector<glm::dvec2>& pts, glm::dvec2 size, double margin) {
    double sum = 0;
    size_t n = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
        const glm::dvec2 p = pts[i];
        if (p.x < margin || p.y < margin || p.x > size.x - margin || p.y > size.y - margin)
            continue;
        double best = 1e300;
        for (size_t j = 0; j < pts.size(); ++j) {
            if (j == i) continue;
            const glm::dvec2 d = pts[j] - p;
            best = std::min(best, d.x * d.x + d.y * d.y);
        }
        sum += std::sqrt(best);
        ++n;
    }
    return sum / double(n);
}

/// A 10 % cyan tone: per slice of the top layer, the dots' mean nearest-neighbour distance
/// relative to the hexagonal packing of the same density (random placement gives ≈ 0.47).
double dotSpacingRatio(glm::dvec3 voxel) {
    DenseVolume v = flatSlab({160, 100, 40}, 0, 40, {0.1f, 0, 0, 0, 0});
    v.voxel = voxel;
    for (int z = 0; z < v.dims.z; ++z)
        for (int y = 0; y < v.dims.y; ++y)
            for (int x = 0; x < v.dims.x; ++x)
                v.distance[v.at(x, y, z)] = float(std::min(z, v.dims.z - 1 - z) * voxel.z);
    const HalftoneOptions opt;
    const auto mat = halftoneRange(v, opt, defaultPrinter(), 0, v.dims.z);
    const double h = std::max({voxel.x, voxel.y, voxel.z});
    double ratioSum = 0;
    int slices = 0;
    for (int z = 0; z < v.dims.z; ++z) {
        if (v.distance[v.at(0, 0, z)] >= h) continue; // top and bottom layer 0 only
        std::vector<glm::dvec2> dots;
        for (int y = 0; y < v.dims.y; ++y)
            for (int x = 0; x < v.dims.x; ++x)
                if (mat[v.at(x, y, z)] == C)
                    dots.push_back({(x + 0.5) * voxel.x, (y + 0.5) * voxel.y});
        const glm::dvec2 size(v.dims.x * voxel.x, v.dims.y * voxel.y);
        const double density = double(dots.size()) / (size.x * size.y);
        const double hexagonal = std::sqrt(2.0 / (std::sqrt(3.0) * density));
        const double ratio = meanNearestNeighbour(dots, size, 2 * hexagonal) / hexagonal;
        size_t stacked = 0; // dots with a dot of the same layer right below
        if (z > 0 && v.distance[v.at(0, 0, z - 1)] < h)
            for (int y = 0; y < v.dims.y; ++y)
                for (int x = 0; x < v.dims.x; ++x)
                    stacked += mat[v.at(x, y, z)] == C && mat[v.at(x, y, z - 1)] == C;
        std::printf("  slice %d: %zu dots, ratio %.3f, stacked on the slice below %.3f\n", z,
                    dots.size(), ratio, double(stacked) / double(dots.size()));
        ratioSum += ratio;
        ++slices;
    }
    return ratioSum / slices;
}

TEST(LayeredHalftoner, DotsAreEvenlySpread) {
    const double j750 = dotSpacingRatio({0.0423, 0.0847, 0.027});
    const double cubic = dotSpacingRatio({0.05, 0.05, 0.05});
    std::printf("halftone quality: mean nearest-neighbour distance / hexagonal = %.3f (J750 "
                "voxels), %.3f (cubic voxels)\n",
                j750, cubic);
    EXPECT_GE(j750, 0.8);
    EXPECT_GE(cubic, 0.8);
}

/// Two objects with curved surfaces and varying tones: many layers, walls and tops.
DenseVolume twoObjects() {
    DenseVolume v;
    v.dims = {64, 40, 90};
    const size_t n = size_t(v.dims.x) * v.dims.y * v.dims.z;
    v.object.assign(n, 0);
    v.distance.assign(n, 0.0f);
    for (auto& t : v.tone)
        t.assign(n, 0.0f);
    const glm::dvec3 c(32 * v.voxel.x, 20 * v.voxel.y, 45 * v.voxel.z);
    for (int z = 0; z < v.dims.z; ++z)
        for (int y = 0; y < v.dims.y; ++y)
            for (int x = 0; x < v.dims.x; ++x) {
                const glm::dvec3 p((x + 0.5) * v.voxel.x, (y + 0.5) * v.voxel.y,
                                   (z + 0.5) * v.voxel.z);
                const double r = std::sqrt((p.x - c.x) * (p.x - c.x) + (p.y - c.y) * (p.y - c.y) +
                                           (p.z - c.z) * (p.z - c.z));
                const size_t i = v.at(x, y, z);
                if (r < 1.1) {
                    v.object[i] = r < 0.6 ? 2 : 1;
                    v.distance[i] = float(r < 0.6 ? 0.6 - r : 1.1 - r);
                    v.tone[0][i] = float(x) / v.dims.x;
                    v.tone[1][i] = float(y) / v.dims.y * 0.5f;
                    v.tone[2][i] = float(z) / v.dims.z * 0.3f;
                    v.tone[3][i] = 0.1f;
                    v.tone[4][i] = float((x + y + z) % 5) / 4.0f;
                }
            }
    return v;
}

TEST(LayeredHalftoner, SameBytesForOneAndTwoThreads) {
    const DenseVolume v = twoObjects();
    HalftoneOptions opt;
    opt.seed = 7;
    std::vector<uint8_t> one, two;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = halftoneRange(v, opt, defaultPrinter(), 0, v.dims.z);
    }
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
        two = halftoneRange(v, opt, defaultPrinter(), 0, v.dims.z);
    }
    EXPECT_EQ(one, two);
    size_t coloured = 0;
    for (uint8_t m : one)
        coloured += m >= C && m <= K;
    EXPECT_GT(coloured, 1000u); // the test is not vacuous
}

TEST(LayeredHalftoner, SliceRangeEqualsFullRun) {
    const DenseVolume v = twoObjects();
    const HalftoneOptions opt;
    const auto full = halftoneRange(v, opt, defaultPrinter(), 0, v.dims.z);
    for (const auto& [a, b] :
         std::vector<std::pair<int, int>>{{0, 10}, {37, 70}, {64, 65}, {50, 90}}) {
        const auto part = halftoneRange(v, opt, defaultPrinter(), a, b);
        const std::vector<uint8_t> expected(full.begin() + long(a * v.sliceSize()),
                                            full.begin() + long(b * v.sliceSize()));
        EXPECT_EQ(part, expected) << "--slices " << a << ":" << b;
    }
}

/// Error stays within its object and layer: a two-colour volume where object 2 is pure cyan
/// and object 1 pure magenta keeps each pure, at every layer.
TEST(LayeredHalftoner, ErrorStaysInItsObject) {
    DenseVolume v = twoObjects();
    for (size_t i = 0; i < v.object.size(); ++i) {
        const bool inner = v.object[i] == 2;
        v.tone[0][i] = inner ? 0.6f : 0.0f;
        v.tone[1][i] = inner ? 0.0f : 0.6f;
        v.tone[2][i] = v.tone[3][i] = v.tone[4][i] = 0.0f;
    }
    const auto mat = halftoneRange(v, HalftoneOptions{}, defaultPrinter(), 0, v.dims.z);
    for (size_t i = 0; i < mat.size(); ++i) {
        if (v.object[i] == 2) {
            ASSERT_NE(mat[i], M);
        }
        if (v.object[i] == 1) {
            ASSERT_NE(mat[i], C);
        }
        if (v.object[i] == 0) {
            ASSERT_EQ(mat[i], 0);
        }
    }
}

TEST(LayeredHalftoner, PayloadTonesEqualPlanarTones) {
    // The same slab through a payload table (one entry) and through planes.
    const std::array<float, 5> tone = {0.3f, 0.2f, 0.1f, 0.0f, 0.6f};
    const DenseVolume v = flatSlab({50, 30, 40}, 3, 37, tone);
    const HalftoneOptions opt;
    const auto planar = halftoneRange(v, opt, defaultPrinter(), 0, v.dims.z);
    std::vector<uint32_t> payload(v.object.size());
    for (size_t i = 0; i < payload.size(); ++i)
        payload[i] = v.object[i] ? 0u : kNoPayload;
    const std::array<float, 5> table[1] = {tone};
    LayeredHalftoner ht(opt, defaultPrinter(), v.dims, v.voxel);
    std::vector<uint8_t> out(v.object.size());
    auto slice = [&](int z) {
        HalftoneSlice s = v.slice(z);
        s.payload = payload.data() + size_t(z) * v.sliceSize();
        s.toneTable = table;
        s.toneTableSize = 1;
        return s;
    };
    for (int z = 0; z < v.dims.z; ++z) {
        const HalftoneSlice cur = slice(z), next = slice(std::min(z + 1, v.dims.z - 1));
        ht.process(cur, z + 1 < v.dims.z ? &next : nullptr, out.data() + size_t(z) * v.sliceSize());
    }
    EXPECT_EQ(out, planar);
}

// The payload path has its own deep pass (a threshold per payload, masks instead of branches);
// the planar path, one voxel at a time, is its oracle. Two objects with an empty gap inside the
// rows' span, six payloads whose γ lie below, at and above t (and 1), and deep voxels of
// infinite distance (white, no hash) cover each case of that pass.
TEST(LayeredHalftoner, PayloadDeepPassEqualsPlanarOnMixedTones) {
    const glm::ivec3 dims{61, 37, 60};
    DenseVolume v = flatSlab(dims, 2, 58, {0, 0, 0, 0, 0}); // deep from 0.5 mm: z 21..38
    const std::array<float, 5> table[6] = {
        {0.3f, 0.2f, 0.1f, 0.0f, 0.2f}, {0.1f, 0.4f, 0.0f, 0.2f, 0.5f},
        {0.0f, 0.0f, 0.5f, 0.1f, 0.6f}, {0.2f, 0.2f, 0.2f, 0.2f, 0.75f},
        {0.6f, 0.5f, 0.0f, 0.0f, 0.9f}, {0.0f, 0.1f, 0.1f, 0.0f, 1.0f}};
    std::vector<uint32_t> payload(v.object.size(), kNoPayload);
    size_t infinite = 0, deep = 0;
    for (int z = 0; z < dims.z; ++z)
        for (int y = 0; y < dims.y; ++y)
            for (int x = 0; x < dims.x; ++x) {
                const size_t i = v.at(x, y, z);
                if (!v.object[i]) continue;
                if (x >= 28 && x < 33) { // the gap: empty inside the row span
                    v.object[i] = 0;
                    continue;
                }
                v.object[i] = x < 28 ? 1 : 2;
                const uint32_t p = uint32_t((x * 7 + y * 3 + z * 5) % 6);
                payload[i] = p;
                for (int c = 0; c < 5; ++c)
                    v.tone[size_t(c)][i] = table[p][size_t(c)];
                if (v.distance[i] > 0.5f && (x + y + z) % 17 == 0) {
                    v.distance[i] = std::numeric_limits<float>::infinity();
                    ++infinite;
                }
                deep += v.distance[i] > 0.5f;
            }
    ASSERT_GT(infinite, 50u);
    ASSERT_GT(deep, 5000u);
    const HalftoneOptions opt;
    const auto planar = halftoneRange(v, opt, defaultPrinter(), 0, dims.z);
    LayeredHalftoner ht(opt, defaultPrinter(), dims, v.voxel);
    std::vector<uint8_t> out(v.object.size());
    auto slice = [&](int z) {
        HalftoneSlice s = v.slice(z);
        s.payload = payload.data() + size_t(z) * v.sliceSize();
        s.toneTable = table;
        s.toneTableSize = 6;
        return s;
    };
    for (int z = 0; z < dims.z; ++z) {
        const HalftoneSlice cur = slice(z), next = slice(std::min(z + 1, dims.z - 1));
        ht.process(cur, z + 1 < dims.z ? &next : nullptr, out.data() + size_t(z) * v.sliceSize());
    }
    EXPECT_EQ(out, planar);
    // Both kinds of deep voxel occur: clear (γ > t) and white.
    EXPECT_GT(std::count(out.begin(), out.end(), T), 1000);
    EXPECT_GT(std::count(out.begin(), out.end(), W), 1000);
}

TEST(LayeredHalftoner, RejectsBadUse) {
    const DenseVolume v = flatSlab({8, 8, 40}, 0, 40, {0.1f, 0, 0, 0, 0});
    std::vector<uint8_t> out(v.sliceSize());
    LayeredHalftoner ht(HalftoneOptions{}, defaultPrinter(), v.dims, v.voxel);
    const HalftoneSlice s5 = v.slice(5), s1 = v.slice(1);
    EXPECT_THROW(ht.process(s5, nullptr, out.data()), Error); // not a band start
    const HalftoneSlice s0 = v.slice(0);
    EXPECT_THROW(ht.process(s0, nullptr, out.data()), Error); // next slice missing
    ht.process(s0, &s1, out.data());
    // A surface voxel without tones (−1, as voxelize leaves non-cmykg objects).
    DenseVolume bad = v;
    bad.tone[2][bad.at(3, 3, 1)] = -1.0f;
    LayeredHalftoner ht2(HalftoneOptions{}, defaultPrinter(), bad.dims, bad.voxel);
    const HalftoneSlice b0 = bad.slice(0), b1 = bad.slice(1), b2 = bad.slice(2);
    ht2.process(b0, &b1, out.data());
    EXPECT_THROW(ht2.process(b1, &b2, out.data()), InputError);
    // An object ID the layer map's keys (object · 256 + layer, 32 bits) cannot hold.
    DenseVolume huge = v;
    for (int32_t& id : huge.object)
        if (id != 0) id = 1 << 24;
    LayeredHalftoner ht3(HalftoneOptions{}, defaultPrinter(), huge.dims, huge.voxel);
    const HalftoneSlice h0 = huge.slice(0), h1 = huge.slice(1);
    EXPECT_THROW(ht3.process(h0, &h1, out.data()), InputError);
    for (int32_t& id : huge.object)
        if (id != 0) id = (1 << 24) - 1;
    LayeredHalftoner ht4(HalftoneOptions{}, defaultPrinter(), huge.dims, huge.voxel);
    EXPECT_NO_THROW(ht4.process(h0, &h1, out.data()));

    HalftoneOptions o;
    o.threshold = 1.0;
    EXPECT_THROW(LayeredHalftoner(o, defaultPrinter(), v.dims, v.voxel), UsageError);
    o = HalftoneOptions{};
    o.nearDepthMm = 0;
    EXPECT_THROW(LayeredHalftoner(o, defaultPrinter(), v.dims, v.voxel), UsageError);
}

TEST(LayeredHalftoner, LayersFollowTheLargestVoxelStep) {
    LayeredHalftoner ht(HalftoneOptions{}, defaultPrinter(), {4, 4, 4}, {0.0423, 0.0847, 0.027});
    EXPECT_DOUBLE_EQ(ht.layerThicknessMm(), 0.0847);
    EXPECT_EQ(ht.layerCount(), 6); // ⌈0.5 / 0.0847⌉
    EXPECT_EQ(ht.bandStart(70), 64);
    EXPECT_EQ(ht.metadata().at("near_depth_mm").get<double>(), 0.5);
}

} // namespace
} // namespace metamer
