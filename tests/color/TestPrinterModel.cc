// The printer model on real measurements (FOGRA39, held-out patches) and on synthetic data
// whose true model is known.
#include "ColorTestUtil.h"

#include <metamer/color/Chart.h>
#include <metamer/color/ColorMath.h>
#include <metamer/color/VirtualPrinter.h>
#include <metamer/core/Error.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <memory>
#include <optional>
#include <thread>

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
    for (double d : dE)
        mean += d / double(dE.size());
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
        if (node) {
            EXPECT_LT(deltaE2000(xyzToLab(model.xyz(p.tone)), xyzToLab(p.xyz)), 1e-6) << p.id;
        }
    }
}

namespace {

/// Measurements of a target on the virtual printer (noise-free).
PatchSet measuredOnTheVirtualPrinter(const std::vector<Tone>& tones, const std::string& name) {
    PatchSet set = patchesFromCgats(
        simulateMeasurements(chartTable(tones, name), VirtualPrinter(), SimulationOptions()));
    set.source = name;
    return set;
}

/// Runs f on a thread of its own and waits for it at most `limit`; its result, or nothing if it
/// ran past the limit. A fit that spins (issue 22: grid detection walked the N⁵ candidate
/// nodes of scattered data) fails the test at the limit instead of hanging it. f must own
/// what it uses (capture by value): a stuck thread is left to the process's exit.
template <typename F> auto within(std::chrono::seconds limit, F f) -> std::optional<decltype(f())> {
    auto task = std::make_shared<std::packaged_task<decltype(f())()>>(std::move(f));
    auto done = task->get_future();
    std::thread([task] { (*task)(); }).detach();
    if (done.wait_for(limit) != std::future_status::ready) return std::nullopt;
    return done.get();
}

} // namespace

// `metamer chart --random` patches are no grid: the fit must refuse them at once, saying what
// it needs, not search the ~300⁵ candidate nodes (it spun for over 300 s before).
TEST(ColorPrinterModel, ScatteredPatchesAreRefusedWithinSeconds) {
    const PatchSet scattered = measuredOnTheVirtualPrinter(randomTones(300, 1), "random.ti3");
    const auto start = std::chrono::steady_clock::now();
    const auto result = within(std::chrono::seconds(20), [scattered]() -> std::string {
        try {
            PrinterModel::fit(scattered);
            return "fitted";
        } catch (const InputError& e) {
            return e.what();
        }
    });
    ASSERT_TRUE(result) << "PrinterModel::fit on 300 scattered patches ran past 20 s";
    const std::string message = *result;
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_LT(seconds, 5.0);
    EXPECT_NE(message.find("random.ti3"), std::string::npos) << message;
    EXPECT_NE(message.find("no complete grid"), std::string::npos) << message;
    // What it needs, in the library's terms (no tool or option named).
    EXPECT_NE(message.find("grid chart"), std::string::npos) << message;
    EXPECT_EQ(message.find("metamer "), std::string::npos) << message;
}

// Scattered patches added to the grid chart change nothing in the grid found (the same levels
// as the chart alone), and detection stays quick with 300 extra candidate values per dimension.
TEST(ColorPrinterModel, ScatteredPatchesBesideTheChartLeaveItsGrid) {
    std::vector<Tone> tones = characterizationTones();
    const std::vector<Tone> extra = randomTones(300, 2);
    tones.insert(tones.end(), extra.begin(), extra.end());
    const PatchSet both = measuredOnTheVirtualPrinter(tones, "chart+random.ti3");
    PrinterModel::Options o;
    o.yuleNielsen = 1.5; // the grid is the subject here, not the fit of n
    const auto start = std::chrono::steady_clock::now();
    const auto fitted =
        within(std::chrono::seconds(30), [both, o] { return PrinterModel::fit(both, o); });
    ASSERT_TRUE(fitted)
        << "PrinterModel::fit on the chart plus 300 scattered patches ran past 30 s";
    const PrinterModel& model = *fitted;
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_LT(seconds, 10.0);
    ASSERT_TRUE(model.hasGamma());
    for (int d = 0; d < 5; ++d) {
        ASSERT_EQ(model.levels(d).size(), 5u) << "dimension " << d;
        for (size_t k = 0; k < 5; ++k)
            EXPECT_NEAR(model.levels(d)[k], 0.25 * double(k), 1e-12);
    }
}

// A column with one value cannot span a cell: refused with the colorant named.
TEST(ColorPrinterModel, OneLevelOfAColorantIsRefused) {
    std::vector<Tone> tones;
    for (double c : {0.0, 1.0})
        for (double m : {0.0, 1.0})
            for (double y : {0.0, 1.0})
                for (double k : {0.0, 1.0})
                    tones.push_back({c, m, y, k, 0.0});
    const PatchSet set = measuredOnTheVirtualPrinter(tones, "opaque-only.ti3");
    try {
        PrinterModel::fit(set);
        FAIL() << "fitted a CMYKγ model with a single GAMMA level";
    } catch (const InputError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("opaque-only.ti3"), std::string::npos) << m;
        EXPECT_NE(m.find("GAMMA"), std::string::npos) << m;
    }
}
