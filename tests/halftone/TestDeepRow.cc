// The halftoner's deep-voxel pass: the AVX-512 and AVX2 versions give the scalar twin's bytes
// on random rows of every kind of voxel (empty, near, deep, infinite or NaN distance, without
// payload), with a uniform threshold and with per-payload thresholds, at every tail length.
#include "../../pipeline/halftone/DeepRow.h"

#include <metamer/core/Hash.h>
#include <metamer/slab/SliceStream.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

using namespace metamer;
using namespace metamer::detail;

namespace {

struct RandomRow {
    std::vector<uint8_t> layer;
    std::vector<int32_t> object;
    std::vector<float> distance;
    std::vector<uint32_t> payload;
    std::vector<uint64_t> plane, payloadThreshold;

    RandomRow(std::mt19937_64& rng, int32_t n) {
        auto pick = [&](int k) { return int(rng() % uint64_t(k)); };
        payloadThreshold.resize(64);
        for (uint64_t& t : payloadThreshold) {
            const int kind = pick(4); // never, always, or a probability in between
            t = kind == 0 ? 0 : kind == 1 ? uint64_t(1) << 53 : rng() >> 11;
        }
        for (int32_t k = 0; k < n; ++k) {
            layer.push_back(pick(3) ? kNotNear : uint8_t(pick(5)));
            object.push_back(pick(5) ? 1 + pick(3) : 0);
            const int d = pick(8);
            distance.push_back(d == 0   ? std::numeric_limits<float>::infinity()
                               : d == 1 ? std::numeric_limits<float>::quiet_NaN()
                                        : float(rng() % 1000) * 0.01f);
            payload.push_back(pick(6) ? uint32_t(pick(64)) : kNoPayload);
            plane.push_back(rng());
        }
    }
};

DeepRow view(RandomRow& r, int32_t n, uint64_t threshold, uint32_t z, std::vector<uint8_t>& out) {
    DeepRow d;
    d.layer = r.layer.data();
    d.object = r.object.data();
    d.distance = r.distance.data();
    d.payload = r.payload.data();
    d.plane = r.plane.data();
    d.payloadThreshold = r.payloadThreshold.data();
    d.threshold = threshold;
    d.n = n;
    d.z = z;
    d.white = 5;
    d.clear = 6;
    out.assign(size_t(n) + 8, 0xee); // bytes past n must stay
    d.out = out.data();
    return d;
}

void expectVectorEqualsScalar(bool (*vector)(const DeepRow&), bool available) {
    if (!available) GTEST_SKIP() << "the CPU lacks these instructions";
    std::mt19937_64 rng(42);
    int clear = 0, white = 0;
    for (int trial = 0; trial < 400; ++trial) {
        const int32_t n = int32_t(rng() % 70);
        RandomRow row(rng, n);
        const uint32_t z = uint32_t(rng() % 5000);
        const uint64_t threshold = trial % 2 ? 0 : rng() >> 11 | 1; // uniform or per payload
        std::vector<uint8_t> expected, actual;
        deepRowScalar(view(row, n, threshold, z, expected));
        ASSERT_TRUE(vector(view(row, n, threshold, z, actual)));
        ASSERT_EQ(actual, expected) << "trial " << trial << ", n = " << n;
        for (int32_t k = 0; k < n; ++k) {
            clear += expected[size_t(k)] == 6;
            white += expected[size_t(k)] == 5;
        }
    }
    // Both outcomes of the hash test occur often.
    EXPECT_GT(clear, 1000);
    EXPECT_GT(white, 1000);
}

} // namespace

TEST(DeepRow, Avx512EqualsScalar) {
    expectVectorEqualsScalar(deepRowAvx512, cpuHasAvx512());
}

TEST(DeepRow, Avx2EqualsScalar) {
    expectVectorEqualsScalar(deepRowAvx2, cpuHasAvx2());
}

// The scalar twin against its definition, one voxel at a time.
TEST(DeepRow, ScalarFollowsItsDefinition) {
    std::mt19937_64 rng(7);
    RandomRow row(rng, 2000);
    std::vector<uint8_t> out;
    const uint32_t z = 123;
    deepRowScalar(view(row, 2000, 0, z, out));
    for (int32_t k = 0; k < 2000; ++k) {
        uint8_t expected = 0;
        if (row.object[size_t(k)] != 0) {
            expected = 5;
            const bool deep = row.layer[size_t(k)] == kNotNear &&
                              std::isfinite(row.distance[size_t(k)]) &&
                              row.payload[size_t(k)] != kNoPayload;
            if (deep && (mix64(row.plane[size_t(k)] ^ z) >> 11) <
                            row.payloadThreshold[row.payload[size_t(k)]])
                expected = 6;
        }
        ASSERT_EQ(out[size_t(k)], expected) << k;
    }
    EXPECT_EQ(out[2000], 0xee);
}
