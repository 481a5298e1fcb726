// The printer model on real measurements (FOGRA39, held-out patches) and on synthetic data
// whose true model is known.
#include "ColorTestUtil.h"

#include <metamer/color/ColorMath.h>
#include <metamer/core/Error.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using namespace metamer;

TEST(ColorPrinterModel, Fogra39HeldOutAccuracy) {
    if (!test::fogra39Available()) GTEST_SKIP() << test::kFogra39 << " is not installed";
    PatchSet fit, check;
    test::splitFogra39(fit, check);
    ASSERT_EQ(fit.patches.size(), 184u);
    ASSERT_EQ(check.patches.size(), 1433u);
    const PrinterModel model = PrinterModel::fit(fit);
    // The grid it must find: {0, 40, 100} in each colorant (the ramps are not a grid).
    for (int d = 0; d < 4; ++d) {
        ASSERT_EQ(model.levels(d).size(), 3u) << "dimension " << d;
        EXPECT_NEAR(model.levels(d)[1], 0.4, 1e-9);
    }
    EXPECT_FALSE(model.hasGamma());
    std::vector<double> dE;
    for (const Patch& p : check.patches)
        dE.push_back(deltaE2000(xyzToLab(model.xyz(p.tone)), xyzToLab(p.xyz)));
    std::sort(dE.begin(), dE.end());
    double mean = 0;
    for (double d : dE) mean += d / double(dE.size());
    std::printf("FOGRA39 held-out: n %.3f, mean %.3f median %.3f p95 %.3f max %.3f dE00\n",
                model.yuleNielsen(), mean, dE[dE.size() / 2], dE[size_t(0.95 * double(dE.size()))],
                dE.back());
    // ArgyllCMS colprof -qh reaches a mean of 1.34 on this split (issue 4): beat it.
    EXPECT_LE(mean, 1.0);
    // Grid nodes are reproduced exactly (a cellular model interpolates its corners).
    for (const Patch& p : fit.patches) {
        bool node = true;
        for (int h = 0; h < 4; ++h) {
            const double t = p.tone[size_t(h)];
            node = node && (t == 0.0 || std::abs(t - 0.4) < 1e-9 || t == 1.0);
        }
        if (node) EXPECT_LT(deltaE2000(xyzToLab(model.xyz(p.tone)), xyzToLab(p.xyz)), 1e-6) << p.id;
    }
}
