#include <metamer/core/Hash.h>

#include <gtest/gtest.h>

#include <cmath>

using namespace metamer;

TEST(Hash, DependsOnEveryCoordinateAndSeed) {
    const uint64_t h = hashVoxel(1, 2, 3, /*seed=*/7);
    EXPECT_NE(h, hashVoxel(2, 2, 3, 7));
    EXPECT_NE(h, hashVoxel(1, 3, 3, 7));
    EXPECT_NE(h, hashVoxel(1, 2, 4, 7));
    EXPECT_NE(h, hashVoxel(1, 2, 3, 8));
    EXPECT_EQ(h, hashVoxel(1, 2, 3, 7));
}

TEST(Hash, UniformIsInUnitIntervalWithTheRightMoments) {
    // 10^5 samples: the mean of U[0,1) is 0.5 with sd 0.29/sqrt(n) ≈ 0.0009.
    double sum = 0, sumSq = 0;
    const int n = 100000;
    for (int i = 0; i < n; ++i) {
        const double u = uniformAtVoxel(i % 97, i / 97, i % 13, 42);
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
        sum += u;
        sumSq += u * u;
    }
    EXPECT_NEAR(sum / n, 0.5, 0.005);
    EXPECT_NEAR(sumSq / n - (sum / n) * (sum / n), 1.0 / 12.0, 0.002);
}
