// The eight-lane 1D distance transform: against a brute-force minimum over the sites for every
// position and lane (value, and a feature whose site gives that value), and each vector version
// the CPU has (AVX-512F, AVX2) against the scalar twin bit for bit.
#include "../../pipeline/slab/LaneEnvelope.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

using namespace metamer::detail;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// One random problem: n positions × 8 lanes, position-major with a padded stride, sites of
/// several densities (lanes without any site, or with a single one, too), values on a lattice
/// so that ties are common, non-sites +∞ or NaN.
struct Case {
    int32_t lo = 0, hi = 0;
    size_t stride = 0;
    double spacing = 0;
    std::vector<double> f;
    std::vector<uint32_t> feature; // featureBase + index (mod 2³²): identifies the site
    uint32_t featureBase = 0;
    std::vector<double> value;
    std::vector<uint32_t> out;

    /// density −1: random per lane; 0: no site anywhere; 5: one site per lane.
    explicit Case(std::mt19937& rng, int density = -1) {
        const int32_t n = 1 + int32_t(rng() % 300);
        lo = int32_t(rng() % 20);
        hi = lo + n - 1;
        stride = kLanes + size_t(rng() % 3) * kLanes; // position-major, maybe padded
        const double spacings[] = {0.042, 0.084, 0.027, 1.0};
        spacing = spacings[rng() % 4];
        const size_t size = size_t(hi + 1) * stride;
        // Features below 2³¹, across it, and just below kNoFeature (conversions in AVX2).
        const uint32_t bases[] = {0u, 0x7fffff00u, kNoFeature - uint32_t(size)};
        featureBase = bases[rng() % 3];
        f.assign(size, kInf);
        feature.assign(size, 0);
        for (int lane = 0; lane < kLanes; ++lane) {
            const unsigned laneDensity = density < 0 ? rng() % 6 : unsigned(density);
            const int32_t single = lo + int32_t(rng() % uint32_t(n)); // density 5: the site
            for (int32_t i = lo; i <= hi; ++i) {
                const size_t k = size_t(i) * stride + size_t(lane);
                feature[k] = featureBase + uint32_t(k);
                const bool site =
                    laneDensity == 5 ? i == single : laneDensity != 0 && rng() % 4 < laneDensity;
                if (!site) {
                    if (rng() % 8 == 0) f[k] = std::nan(""); // NaN is no site either
                    continue;
                }
                // Squared z distances at the J750 layer pitch, as the slice stream gives them.
                const double dz = double(rng() % 40) * 0.027;
                f[k] = dz * dz;
            }
        }
        value.assign(size, -1.0);
        out.assign(size, 7u);
    }

    /// The index of the site a feature names (≥ f.size() for kNoFeature).
    size_t siteOf(uint32_t outFeature) const { return size_t(outFeature - featureBase); }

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
            const size_t site = c.siteOf(c.out[k]);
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

/// `vector` (returns false where the CPU lacks it) gives the scalar twin's bits, values and
/// features, on random problems and on lanes all empty or with one site each.
void expectScalarBits(bool (*vector)(const LaneProblem&, LaneScratch&), const char* name) {
    std::mt19937 rng(5);
    LaneScratch scratch; // reused, as the slice stream does, across sizes
    for (int trial = 0; trial < 400; ++trial) {
        const int density = trial % 10 == 0 ? 0 : trial % 10 == 1 ? 5 : -1;
        Case a(rng, density);
        Case b = a;
        laneTransformScalar(a.problem(), scratch);
        if (!vector(b.problem(), scratch)) GTEST_SKIP() << "no " << name << " here";
        ASSERT_EQ(0, std::memcmp(a.value.data(), b.value.data(), a.value.size() * 8))
            << name << " trial " << trial;
        ASSERT_EQ(a.out, b.out) << name << " trial " << trial;
        expectBruteForce(b);
    }
}

TEST(LaneEnvelope, VectorEqualsScalarBitForBit) {
    expectScalarBits(laneTransformVector, "AVX-512F or AVX2");
}

TEST(LaneEnvelope, Avx512EqualsScalarBitForBit) {
    expectScalarBits(laneTransformAvx512, "AVX-512F");
}

TEST(LaneEnvelope, Avx2EqualsScalarBitForBit) {
    expectScalarBits(laneTransformAvx2, "AVX2");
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

// The row pass's transposes (tiles in AVX-512 where the CPU has it, else the scalar loops)
// against their definitions: random widths, row counts, ranges and owners.
TEST(LaneEnvelope, RowsToLanesGivesEachRowsValues) {
    std::mt19937 rng(21);
    for (int trial = 0; trial < 300; ++trial) {
        const int32_t width = 1 + int32_t(rng() % 90);
        const size_t padded = size_t(width + kLanes - 1) / kLanes * kLanes;
        const int count = 1 + int(rng() % kLanes);
        const int32_t x0 = int32_t(rng() % uint32_t(width));
        const int32_t x1 = x0 + int32_t(rng() % uint32_t(width - x0));
        std::vector<double> rows(padded * size_t(count));
        std::vector<uint32_t> rowFeatures(rows.size());
        for (size_t k = 0; k < rows.size(); ++k) {
            rows[k] = rng() % 5 == 0 ? kInf : double(rng() % 1000) * 0.001;
            rowFeatures[k] = uint32_t(rng());
        }
        std::vector<double> lanes(padded * kLanes, -1.0);
        std::vector<uint32_t> laneFeatures(lanes.size(), 7);
        RowsToLanes job;
        job.values = rows.data();
        job.features = rowFeatures.data();
        job.stride = padded;
        job.count = count;
        job.x0 = x0;
        job.x1 = x1;
        job.laneValues = lanes.data();
        job.laneFeatures = laneFeatures.data();
        rowsToLanes(job);
        for (int32_t x = x0; x <= x1; ++x)
            for (int r = 0; r < kLanes; ++r) {
                const size_t k = size_t(x) * kLanes + size_t(r);
                const double v = r < count ? rows[size_t(r) * padded + size_t(x)] : kInf;
                const uint32_t f =
                    r < count ? rowFeatures[size_t(r) * padded + size_t(x)] : kNoFeature;
                ASSERT_EQ(lanes[k], v) << "trial " << trial << " x " << x << " row " << r;
                ASSERT_EQ(laneFeatures[k], f) << "trial " << trial << " x " << x << " row " << r;
            }
    }
}

TEST(LaneEnvelope, LanesToRowsWritesOnlyOwnedVoxelsInRange) {
    std::mt19937 rng(22);
    for (int trial = 0; trial < 300; ++trial) {
        const int32_t width = 1 + int32_t(rng() % 90); // rows unpadded: the last ends the array
        const size_t padded = size_t(width + kLanes - 1) / kLanes * kLanes;
        const int count = 1 + int(rng() % kLanes);
        const int32_t id = 1 + int32_t(rng() % 3);
        std::vector<double> lanes(padded * kLanes);
        std::vector<uint32_t> laneFeatures(lanes.size());
        for (size_t k = 0; k < lanes.size(); ++k) {
            lanes[k] = double(rng() % 100000) * 1e-4 + 1e-7 * double(rng() % 1000);
            laneFeatures[k] = uint32_t(rng());
        }
        const size_t n = size_t(width) * size_t(count);
        std::vector<int32_t> owner(n);
        std::vector<float> distance(n), expectDistance;
        std::vector<uint32_t> payload(n), expectPayload;
        for (size_t k = 0; k < n; ++k) {
            owner[k] = int32_t(rng() % 4);
            distance[k] = float(rng() % 100);
            payload[k] = uint32_t(rng());
        }
        std::vector<int32_t> from(static_cast<size_t>(count)), to(static_cast<size_t>(count));
        for (int r = 0; r < count; ++r) {
            from[size_t(r)] = int32_t(rng() % uint32_t(width));
            to[size_t(r)] = rng() % 6 == 0 ? from[size_t(r)] - 1 // an empty row
                                           : from[size_t(r)] +
                                                 int32_t(rng() % uint32_t(width - from[size_t(r)]));
        }
        expectDistance = distance;
        expectPayload = payload;
        for (int r = 0; r < count; ++r)
            for (int32_t x = from[size_t(r)]; x <= to[size_t(r)]; ++x) {
                const size_t at = size_t(r) * size_t(width) + size_t(x);
                if (owner[at] != id) continue;
                const size_t k = size_t(x) * kLanes + size_t(r);
                expectDistance[at] = std::sqrt(float(lanes[k]));
                expectPayload[at] = laneFeatures[k];
            }
        LanesToRows job;
        job.laneValues = lanes.data();
        job.laneFeatures = laneFeatures.data();
        job.owner = owner.data();
        job.distance = distance.data();
        job.payload = payload.data();
        job.stride = size_t(width);
        job.from = from.data();
        job.to = to.data();
        job.count = count;
        job.id = id;
        lanesToRows(job);
        ASSERT_EQ(0, std::memcmp(distance.data(), expectDistance.data(), n * sizeof(float)))
            << "trial " << trial;
        ASSERT_EQ(payload, expectPayload) << "trial " << trial;
    }
}
