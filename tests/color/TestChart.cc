// Characterisation targets: patch count, every grid and ramp point, CGATS round trips, the
// printable layout, and the `chart` / `simulate` tools end to end.
#include "../cli/CliTestUtil.h"

#include <metamer/color/Chart.h>
#include <metamer/color/VirtualPrinter.h>
#include <metamer/core/Error.h>
#include <metamer/io/Cgats.h>
#include <metamer/io/Scene.h>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include <set>

using namespace metamer;
using namespace metamer::test;

namespace {

std::set<std::array<long long, 5>> keys(const std::vector<Tone>& tones) {
    std::set<std::array<long long, 5>> s;
    for (const Tone& t : tones) {
        std::array<long long, 5> k;
        for (size_t i = 0; i < 5; ++i)
            k[i] = std::llround(t[i] * 1000.0);
        s.insert(k);
    }
    return s;
}

} // namespace

TEST(ColorChart, HoldsEveryGridAndRampPointOnce) {
    const std::vector<Tone> tones = characterizationTones();
    // 3125 grid + 484 ramp patches − 33 repeats of the paper white inside the ramps − 27 ramp
    // points already in the grid (h, γ ∈ {0, .5, 1}).
    EXPECT_EQ(tones.size(), 3549u);
    const auto k = keys(tones);
    EXPECT_EQ(k.size(), tones.size()) << "duplicates";
    // Brute force: every point of {0, 250, …, 1000}⁵ and every ramp point is present.
    for (int i = 0; i < 3125; ++i) {
        std::array<long long, 5> p;
        int r = i;
        for (int d = 0; d < 5; ++d) {
            p[size_t(d)] = (r % 5) * 250;
            r /= 5;
        }
        EXPECT_TRUE(k.count(p)) << "grid point " << i;
    }
    for (int h = 0; h < 4; ++h)
        for (int g = 0; g <= 10; ++g)
            for (int v = 0; v <= 10; ++v) {
                std::array<long long, 5> p{0, 0, 0, 0, g * 100};
                p[size_t(h)] = v * 100;
                EXPECT_TRUE(k.count(p)) << "ramp " << h << " " << v << " " << g;
            }
    // Nothing else: every tone is on the grid or on a ramp.
    for (const Tone& t : tones) {
        bool grid = true;
        int nonzero = 0;
        for (size_t i = 0; i < 5; ++i) {
            grid = grid && std::fabs(t[i] * 4 - std::round(t[i] * 4)) < 1e-9;
            nonzero += i < 4 && t[i] != 0;
        }
        EXPECT_TRUE(grid || nonzero <= 1);
    }
}

TEST(ColorChart, RoundTripsThroughCgats) {
    CliSandbox sandbox;
    for (const auto& tones : {characterizationTones(), randomTones(500, 3)}) {
        const std::string path = sandbox.path("t.ti1").string();
        writeCgats(path, chartTable(tones, "round trip"));
        const CgatsTable back = readCgats(path);
        EXPECT_EQ(back.sheetType, "CTI1");
        ASSERT_EQ(back.rows.size(), tones.size());
        const std::vector<Tone> read = tonesFromTable(back);
        for (size_t i = 0; i < tones.size(); ++i) {
            ASSERT_EQ(back.number(i, "SAMPLE_ID"), double(i + 1));
            for (size_t c = 0; c < 5; ++c)
                ASSERT_NEAR(read[i][c], tones[i][c], 1e-12) << i;
        }
    }
}

TEST(ColorChart, RandomTonesAreUniformReproducibleAndExactInText) {
    const auto a = randomTones(4000, 5), b = randomTones(4000, 5), c = randomTones(4000, 6);
    EXPECT_EQ(a, b);
    EXPECT_NE(a, c);
    for (size_t ch = 0; ch < 5; ++ch) {
        double sum = 0;
        for (const Tone& t : a)
            sum += t[ch];
        EXPECT_NEAR(sum / 4000.0, 0.5, 0.015); // σ of the mean ≈ 0.0046
    }
    EXPECT_EQ(formatPercent(12.5), "12.5");
    EXPECT_EQ(formatPercent(100.0), "100");
    EXPECT_EQ(formatPercent(0.0), "0");
    EXPECT_EQ(formatPercent(33.33), "33.33");
}

TEST(ColorChart, LayoutIsOneFourMillimetreBoxPerPatch) {
    CliSandbox sandbox;
    const auto tones = characterizationTones();
    const ChartLayoutOptions options;
    const size_t plates = writeChartLayout(sandbox.path("layout").string(), tones, options);
    const size_t perPlate = patchesPerPlate(options);
    EXPECT_EQ(perPlate, 35u * 28u); // (490 + 2)/14 × (390 + 2)/14
    EXPECT_EQ(plates, (tones.size() + perPlate - 1) / perPlate);
    size_t objects = 0;
    for (size_t p = 1; p <= plates; ++p) {
        char name[32];
        std::snprintf(name, sizeof name, "layout/plate-%02zu.json", p);
        const auto scene = nlohmann::json::parse(sandbox.read(name));
        for (const auto& o : scene["objects"]) {
            const size_t id = objects++;
            ASSERT_EQ(o["cmykg"].size(), 5u);
            for (size_t c = 0; c < 5; ++c)
                ASSERT_DOUBLE_EQ(o["cmykg"][c].get<double>(), tones[id][c]);
            // The box: 8 vertices spanning 12 × 12 × 4 mm inside the tray.
            std::istringstream obj(sandbox.read("layout/" + o["mesh"].get<std::string>()));
            std::string tag;
            std::array<double, 3> lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
            int vertices = 0, faces = 0;
            while (obj >> tag) {
                if (tag == "v") {
                    std::array<double, 3> v;
                    obj >> v[0] >> v[1] >> v[2];
                    for (size_t i = 0; i < 3; ++i) {
                        lo[i] = std::min(lo[i], v[i]);
                        hi[i] = std::max(hi[i], v[i]);
                    }
                    ++vertices;
                } else if (tag == "f") {
                    ++faces;
                } else {
                    std::string rest;
                    std::getline(obj, rest);
                }
            }
            ASSERT_EQ(vertices, 8);
            ASSERT_EQ(faces, 12);
            ASSERT_NEAR(hi[0] - lo[0], 12.0, 1e-9);
            ASSERT_NEAR(hi[2] - lo[2], 4.0, 1e-9);
            ASSERT_LE(hi[0], 490.0);
            ASSERT_LE(hi[1], 390.0);
        }
    }
    EXPECT_EQ(objects, tones.size());
    // The project's own (strict) scene reader takes the plates, raw tones included.
    const Scene first = readScene(sandbox.path("layout/plate-01.json").string());
    ASSERT_EQ(first.objects.size(), perPlate);
    for (size_t i = 0; i < perPlate; i += 37) {
        ASSERT_TRUE(first.objects[i].cmykg.has_value());
        for (size_t c = 0; c < 5; ++c)
            EXPECT_FLOAT_EQ((*first.objects[i].cmykg)[c], float(tones[i][c]));
    }
    const auto layout = nlohmann::json::parse(sandbox.read("layout/layout.json"));
    EXPECT_EQ(layout["patches"].size(), tones.size());
}

// ---- the tools ----

TEST(ColorChartCli, ChartAndSimulateEndToEnd) {
    CliSandbox sandbox;
    auto ok = [&](const std::vector<std::string>& args) {
        const CliResult r = sandbox.run(args, 120);
        EXPECT_TRUE(r.exited && r.exitCode == 0) << r.describe();
        return r;
    };
    ok({"chart", "-q", "-o", "chart.ti1"});
    const CgatsTable chart = readCgats(sandbox.path("chart.ti1").string());
    EXPECT_EQ(chart.rows.size(), 3549u);
    ok({"simulate", "-q", "chart.ti1", "-o", "measured.ti3"});
    const CgatsTable m = readCgats(sandbox.path("measured.ti3").string());
    ASSERT_EQ(m.rows.size(), 3549u);
    for (const char* f : {"SAMPLE_ID", "CMYK_C", "CMYK_M", "CMYK_Y", "CMYK_K", "GAMMA", "XYZ_X",
                          "XYZ_Y", "XYZ_Z", "LAB_L", "LAB_A", "LAB_B", "ALPHA"})
        EXPECT_TRUE(m.has(f)) << f;
    // The file's values are the library's (to the written precision).
    const VirtualPrinter printer;
    const std::vector<Tone> tones = tonesFromTable(m);
    for (size_t i = 0; i < m.rows.size(); i += 97) {
        const PatchMeasurement e = printer.measure(tones[i]);
        EXPECT_NEAR(m.number(i, "XYZ_Y"), e.xyz[1], 1e-4);
        EXPECT_NEAR(m.number(i, "ALPHA"), e.alpha, 1e-5);
    }
    // Deterministic, also with noise and threads; the seed matters.
    ok({"simulate", "-q", "--threads", "1", "chart.ti1", "-o", "n.ti3", "--noise", "0.002",
        "--seed", "4"});
    const std::string oneThread = sandbox.read("n.ti3");
    ok({"simulate", "-q", "--threads", "2", "chart.ti1", "-o", "n.ti3", "--noise", "0.002",
        "--seed", "4"});
    EXPECT_EQ(oneThread, sandbox.read("n.ti3")); // same bytes (the command line is recorded)
    ok({"simulate", "-q", "chart.ti1", "-o", "n.ti3", "--noise", "0.002", "--seed", "5"});
    EXPECT_NE(readCgats(sandbox.path("n.ti3").string()).rows, m.rows);
    const CgatsTable seed5 = readCgats(sandbox.path("n.ti3").string());
    ok({"simulate", "-q", "chart.ti1", "-o", "n.ti3", "--noise", "0.002", "--seed", "4"});
    EXPECT_NE(readCgats(sandbox.path("n.ti3").string()).rows, seed5.rows);
    // Random check targets: reproducible, seed-dependent.
    ok({"chart", "-q", "--random", "100", "--seed", "7", "-o", "r1.ti1"});
    ok({"chart", "-q", "--random", "100", "--seed", "7", "-o", "r2.ti1"});
    ok({"chart", "-q", "--random", "100", "--seed", "8", "-o", "r3.ti1"});
    EXPECT_EQ(sandbox.read("r1.ti1"), sandbox.read("r2.ti1"));
    EXPECT_NE(sandbox.read("r1.ti1"), sandbox.read("r3.ti1"));
    EXPECT_EQ(readCgats(sandbox.path("r1.ti1").string()).rows.size(), 100u);
}

TEST(ColorChartCli, BadInputsFailCleanly) {
    CliSandbox sandbox;
    sandbox.write("bad.ti1", "CTI1\nNUMBER_OF_FIELDS 3\nBEGIN_DATA_FORMAT\nSAMPLE_ID CMYK_C "
                             "CMYK_M\nEND_DATA_FORMAT\nNUMBER_OF_SETS 1\nBEGIN_DATA\n1 0 0\n"
                             "END_DATA\n");
    const auto before = sandbox.files();
    const CliResult r = sandbox.run({"simulate", "bad.ti1", "-o", "out.ti3"});
    EXPECT_TRUE(r.exited && r.exitCode == 1) << r.describe();
    EXPECT_TRUE(contains(r.err, "bad.ti1") && contains(r.err, "CMYK_Y")) << r.err;
    EXPECT_EQ(joinNames(newFiles(before, sandbox.files())), "(none)");
    const CliResult u = sandbox.run({"simulate", "bad.ti1", "-o", "out.ti3", "--printer", "x"});
    EXPECT_TRUE(u.exited && u.exitCode == 2) << u.describe();
    const CliResult s = sandbox.run({"chart", "-o", "c.ti1", "--seed", "3"});
    EXPECT_TRUE(s.exited && s.exitCode == 2) << s.describe();
    const CliResult p =
        sandbox.run({"chart", "-o", "c.ti1", "--layout", "l/", "--patch-size", "5"});
    EXPECT_TRUE(p.exited && p.exitCode == 2) << p.describe();
}

// Inputs the CGATS fuzzer (tests/fuzz, scripts/fuzz.sh) found: each crashed or read past the
// end before it was fixed; each must now be refused with an input error.
TEST(ColorChart, CgatsFuzzRegressionsAreRefused) {
    const std::filesystem::path dir =
        std::filesystem::path(METAMER_SOURCE_DIR) / "tests/fuzz/regressions/cgats";
    int n = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        SCOPED_TRACE(e.path().string());
        EXPECT_THROW(readCgats(e.path().string()), InputError);
        ++n;
    }
    EXPECT_GE(n, 1);
}
