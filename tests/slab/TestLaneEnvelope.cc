// The eight-lane 1D distance transform: against a brute-force minimum over the sites for every
// position and lane (value, and a feature whose site gives that value), and the AVX-512 version
// against the scalar twin bit for bit.
#include "../../pipeline/slab/LaneEnvelope.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

using namespace metamer::detail;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// One random problem: n positions × 8 lanes, position-major with a padded stride, sites of
/// several densities (lanes without any site too), values on a lattice so that ties are common.
struct Case {
    int32_t lo = 0, hi = 0;
    size_t stride = 0;
    double spacing = 0;
    std::vector<double> f;
    std::vector<uint32_t> feature; // unique per (position, lane): identifies the site
    std::vector<double> value;
    std::vector<uint32_t> out;

    explicit Case(std::mt19937& rng) {
        const int32_t n = 1 + int32_t(rng() % 300);
        lo = int32_t(rng() % 20);
        hi = lo + n - 1;
        stride = kLanes + size_t(rng() % 3) * kLanes; // position-major, maybe padded
        const double spacings[] = {0.042, 0.084, 0.027, 1.0};
        spacing = spacings[rng() % 4];
        const size_t size = size_t(hi + 1) * stride;
        f.assign(size, kInf);
        feature.assign(size, 0);
        for (int lane = 0; lane < kLanes; ++lane) {
            const unsigned density = rng() % 5; // 0: no site in this lane
            for (int32_t i = lo; i <= hi; ++i) {
                const size_t k = size_t(i) * stride + size_t(lane);
                feature[k] = uint32_t(k);
                if (density == 0 || rng() % 4 >= density) continue;
                // Squared z distances at the J750 layer pitch, as the slice stream gives them.
                const double dz = double(rng() % 40) * 0.027;
                f[k] = dz * dz;
            }
        }
        value.assign(size, -1.0);
        out.assign(size, 7u);
    }

    LaneProblem problem() {
        LaneProblem p;
        p.f = f.data();
        p.feature = feature.data();
        p.stride = stride;
        p.outValue = value.data();
        p.outFeature = out.data();
        p.outStride = stride;
        p.lo = lo;
        p.hi = hi;
        p.spacing = spacing;
        return p;
    }
};

/// Every position and lane holds the brute-force minimum, and its feature names a site of the
/// lane at exactly that value.
void expectBruteForce(const Case& c) {
    int bad = 0;
    for (int lane = 0; lane < kLanes; ++lane)
        for (int32_t x = c.lo; x <= c.hi; ++x) {
            double best = kInf;
            for (int32_t j = c.lo; j <= c.hi; ++j) {
                const double fj = c.f[size_t(j) * c.stride + size_t(lane)];
                if (!(fj < kInf)) continue;
                const double d = double(x - j) * c.spacing;
                best = std::min(best, d * d + fj);
            }
            const size_t k = size_t(x) * c.stride + size_t(lane);
            if (best == kInf) {
                if ((c.value[k] != kInf || c.out[k] != kNoFeature) && bad++ < 10)
                    ADD_FAILURE() << "lane " << lane << " x " << x << ": no site, got "
                                  << c.value[k] << " / " << c.out[k];
                continue;
            }
            const double tol = 1e-12 * (1.0 + best);
            const uint32_t site = c.out[k];
            const bool known =
                site < c.f.size() && site % c.stride == size_t(lane) && c.f[site] < kInf;
            double siteValue = kInf;
            if (known) {
                const double d = double(x - int32_t(site / c.stride)) * c.spacing;
                siteValue = d * d + c.f[site];
            }
            if ((std::abs(c.value[k] - best) > tol || std::abs(siteValue - best) > tol) &&
                bad++ < 10)
                ADD_FAILURE() << "lane " << lane << " x " << x << " (positions " << c.lo << ".."
                              << c.hi << "): " << c.value[k] << " via site " << site << " ("
                              << siteValue << "), brute force " << best;
        }
    EXPECT_EQ(bad, 0);
}

} // namespace

TEST(LaneEnvelope, ScalarMatchesBruteForce) {
    std::mt19937 rng(3);
    for (int trial = 0; trial < 200; ++trial) {
        Case c(rng);
        LaneScratch scratch;
        laneTransformScalar(c.problem(), scratch);
        expectBruteForce(c);
    }
}

TEST(LaneEnvelope, VectorEqualsScalarBitForBit) {
    std::mt19937 rng(5);
    LaneScratch scratch; // reused, as the slice stream does, across sizes
    for (int trial = 0; trial < 300; ++trial) {
        Case a(rng);
        Case b = a;
        laneTransformScalar(a.problem(), scratch);
        if (!laneTransformVector(b.problem(), scratch)) GTEST_SKIP() << "no AVX-512F here";
        ASSERT_EQ(0, std::memcmp(a.value.data(), b.value.data(), a.value.size() * 8))
            << "trial " << trial;
        ASSERT_EQ(a.out, b.out) << "trial " << trial;
        expectBruteForce(b);
    }
}

TEST(LaneEnvelope, WritesOnlyItsPositions) {
    std::mt19937 rng(9);
    Case c(rng);
    while (c.lo == 0)
        c = Case(rng);
    LaneScratch scratch;
    laneTransform(c.problem(), scratch);
    for (int32_t i = 0; i < c.lo; ++i)
        for (int lane = 0; lane < kLanes; ++lane)
            EXPECT_EQ(c.value[size_t(i) * c.stride + size_t(lane)], -1.0);
    // A padded stride leaves the lanes after the eighth untouched.
    for (size_t k = 0; k < c.value.size(); ++k)
        if (k % c.stride >= size_t(kLanes)) {
            EXPECT_EQ(c.value[k], -1.0);
        }
}
