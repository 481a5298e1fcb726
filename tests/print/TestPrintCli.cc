// metamer print: the one-process chain against the chained tools (byte-identical layers),
// shards, thread counts, the plan, refusals and interruption.
#include "../cli/CliTestUtil.h"

#include <gtest/gtest.h>

#include <csignal>
#include <map>
#include <thread>

namespace {

using namespace metamer::test;

/// A translucent sphere (separated by the default profile) around a box with raw tones.
void writeNestedScene(const CliSandbox& box, double size = 3.0) {
    box.write("skin.obj", objText(icosphereMesh(3, 1.0)));
    box.write("core.obj", objText(boxMesh({-0.35, -0.3, -0.4}, {0.3, 0.35, 0.4})));
    box.write("scene.json", "{\"size\": " + formatNumber(size) +
                                ", \"objects\": ["
                                "{\"mesh\": \"skin.obj\", \"rgba\": [0.9, 0.75, 0.6, 0.3]},"
                                "{\"mesh\": \"core.obj\", \"cmykg\": [0.1, 0.7, 0.6, 0.0, 0.2]}]}");
}

/// Files of a job folder (name → bytes), without the manifest, which records the command line.
std::map<std::string, std::string> jobFiles(const CliSandbox& box, const std::string& dir) {
    std::map<std::string, std::string> files;
    for (const auto& e : fs::directory_iterator(box.path(dir)))
        if (e.path().filename() != "manifest.json")
            files[e.path().filename().string()] = readFileText(e.path());
    return files;
}

/// Runs the chain voxelize → separate → halftone → export and `print` on box's scene.json and
/// compares every layer.
void expectPrintEqualsTheChain(const CliSandbox& box);

TEST(PrintCli, LayersEqualTheChainedTools) {
    CliSandbox box;
    writeNestedScene(box);
    expectPrintEqualsTheChain(box);
}

// A skin whose α (so γ) varies along z: print's distance cap must leave its deep voxels
// the exact transform (their white → clear thresholds differ), and still cap the core's.
TEST(PrintCli, LayersEqualTheChainedToolsWhereAlphaVaries) {
    CliSandbox box;
    writeNestedScene(box);
    box.write("scene.json", "{\"size\": 3, \"objects\": ["
                            "{\"mesh\": \"skin.obj\", \"rgba\": [0.9, 0.75, 0.6, 0.3], \"shader\": "
                            "{\"type\": \"gradient\", \"axis\": \"z\", \"from\": 0.2, \"to\": 0.8, "
                            "\"alpha_from\": 1, \"alpha_to\": 0}},"
                            "{\"mesh\": \"core.obj\", \"cmykg\": [0.1, 0.7, 0.6, 0.0, 0.2]}]}");
    expectPrintEqualsTheChain(box);
}

void expectPrintEqualsTheChain(const CliSandbox& box) {
    const std::vector<std::vector<std::string>> chain = {
        {"voxelize", "scene.json", "-o", "surface.vdb"},
        {"separate", "surface.vdb", "-o", "toned.vdb"},
        {"halftone", "toned.vdb", "--seed", "7", "-o", "materials/"},
        {"export", "materials/", "--format", "png", "-o", "chain/"},
    };
    for (const auto& c : chain) {
        const CliResult r = box.run(c, 300);
        ASSERT_TRUE(r.exited && r.exitCode == 0) << c[0] << ": " << r.describe();
    }
    const CliResult p = box.run({"print", "scene.json", "--seed", "7", "-o", "print/"}, 300);
    ASSERT_TRUE(p.exited && p.exitCode == 0) << p.describe();
    const auto a = jobFiles(box, "chain"), b = jobFiles(box, "print");
    ASSERT_GE(a.size(), 31u); // ≥ 30 layers and ConfigFile.xml
    ASSERT_EQ(a.size(), b.size());
    for (const auto& [name, bytes] : a) {
        ASSERT_TRUE(b.count(name)) << name << " missing from the print job";
        EXPECT_TRUE(bytes == b.at(name)) << name << " differs between print and the chain";
    }
    // The job is not trivially empty: the summary names coloured and clear material.
    EXPECT_TRUE(contains(p.err, "layers")) << p.err;
}

// Objects of one known tone are streamed in bands of 256 slices, each voxelized with the
// slices within the cap's reach: at 9 mm the nested scene has 333 slices, two bands, and the
// chain (one stream over the whole surface) is the oracle.
TEST(PrintCli, LayersEqualTheChainedToolsAcrossBands) {
    CliSandbox box;
    writeNestedScene(box, 9.0);
    expectPrintEqualsTheChain(box);
}

/// A tube (square, outer half-width a, inner b, slices z0..z1) with outward triangles.
TextMesh tubeMesh(double a, double b, double z0, double z1) {
    TextMesh m;
    const double xs[4] = {-1, 1, 1, -1}, ys[4] = {-1, -1, 1, 1}; // counter-clockwise from +z
    for (const double r : {a, b})
        for (const double z : {z0, z1})
            for (int k = 0; k < 4; ++k)
                m.positions.push_back({r * xs[k], r * ys[k], z});
    // Vertex of ring (outer 0 / inner 1), end (z0 0 / z1 1), corner k.
    auto v = [](unsigned ring, unsigned end, unsigned k) { return ring * 8 + end * 4 + k % 4; };
    auto quad = [&](unsigned p, unsigned q, unsigned r, unsigned s) {
        m.triangles.push_back({p, q, r});
        m.triangles.push_back({p, r, s});
    };
    for (unsigned k = 0; k < 4; ++k) {
        quad(v(0, 0, k), v(0, 0, k + 1), v(0, 1, k + 1), v(0, 1, k)); // outer wall, outward
        quad(v(1, 0, k), v(1, 1, k), v(1, 1, k + 1), v(1, 0, k + 1)); // inner wall, inward
        quad(v(0, 1, k), v(0, 1, k + 1), v(1, 1, k + 1), v(1, 1, k)); // top ring, up
        quad(v(0, 0, k), v(1, 0, k), v(1, 0, k + 1), v(0, 0, k + 1)); // bottom ring, down
    }
    return m;
}

// A tall core whose sides a tube of higher priority owns: its only surface voxels are its top
// and bottom, so the middle band's voxelization holds none of them, and its deep voxels must
// still take its tone (a stand-in payload of the band), as the chain gives them.
TEST(PrintCli, ABandWithoutAnObjectsSurfaceStillCapsItsDeepVoxels) {
    CliSandbox box;
    box.write("core.obj", objText(boxMesh({-1, -1, -10}, {1, 1, 10})));
    box.write("tube.obj", objText(tubeMesh(1.2, 0.8, -9, 9)));
    box.write("scene.json",
              "{\"size\": 20, \"objects\": ["
              "{\"mesh\": \"core.obj\", \"priority\": 0, \"cmykg\": [0.1, 0.2, 0.3, 0.0, 0.9]},"
              "{\"mesh\": \"tube.obj\", \"priority\": 1, \"rgba\": [0.2, 0.5, 0.8, 0.6]}]}");
    // (γ 0.9: a deep voxel is clear with probability 0.8, so white in place of the stand-in
    // payload's threshold would change every middle layer.)
    expectPrintEqualsTheChain(box);
}

// A core whose whole boundary layer higher-priority objects own (a tube round its sides, slabs
// over its ends) owns voxels but has no surface voxel: its voxels are white at an infinite
// distance in the chain, and must not vanish from the bands (nor when its tone is unknown).
TEST(PrintCli, AnObjectWithoutSurfaceVoxelsKeepsItsVoxels) {
    CliSandbox box;
    box.write("core.obj", objText(boxMesh({-1, -1, -3}, {1, 1, 3})));
    box.write("tube.obj", objText(tubeMesh(1.3, 0.8, -4, 4)));
    box.write("top.obj", objText(boxMesh({-1.3, -1.3, 2.8}, {1.3, 1.3, 3.3})));
    box.write("bottom.obj", objText(boxMesh({-1.3, -1.3, -3.3}, {1.3, 1.3, -2.8})));
    for (const std::string core :
         {"\"cmykg\": [0.1, 0.2, 0.3, 0.0, 0.9]",
          "\"shader\": {\"type\": \"gradient\", \"axis\": \"z\", "
          "\"from\": 0.2, \"to\": 0.8, \"alpha_from\": 1, \"alpha_to\": 0}"}) {
        box.write(
            "scene.json",
            "{\"size\": 8, \"objects\": ["
            "{\"mesh\": \"core.obj\", \"priority\": 0, " +
                core +
                "},"
                "{\"mesh\": \"tube.obj\", \"priority\": 1, \"rgba\": [0.2, 0.5, 0.8, 0.6]},"
                "{\"mesh\": \"top.obj\", \"priority\": 1, \"rgba\": [0.8, 0.5, 0.2, 1]},"
                "{\"mesh\": \"bottom.obj\", \"priority\": 1, \"rgba\": [0.8, 0.5, 0.2, 1]}]}");
        fs::remove_all(box.path("chain"));
        fs::remove_all(box.path("print"));
        fs::remove_all(box.path("materials"));
        expectPrintEqualsTheChain(box);
        // The case is the one meant: the core owns voxels and has no surface voxel.
        fs::remove(box.path("s.vdb"));
        const CliResult v = box.run({"voxelize", "scene.json", "-o", "s.vdb", "-q"}, 300);
        ASSERT_TRUE(v.exited && v.exitCode == 0) << v.describe();
        const CliResult info = box.run({"info", "s.vdb"});
        ASSERT_TRUE(info.exited && info.exitCode == 0) << info.describe();
        const size_t line = info.out.find("\n    1  ");
        ASSERT_NE(line, std::string::npos) << info.out;
        const std::string core = info.out.substr(line, info.out.find('\n', line + 1) - line);
        EXPECT_TRUE(contains(core, " 0 surface")) << core;
        EXPECT_FALSE(contains(core, " 0 voxels")) << core;
    }
}

// An object whose tones vary (its shader's α varies) inside one of a known tone, owning only
// middle slices: its bands carry its frontier from where it starts to where it ends.
TEST(PrintCli, LayersEqualTheChainedToolsWhereAVaryingObjectStartsAndEnds) {
    CliSandbox box;
    box.write("core.obj", objText(boxMesh({-1, -1, -5}, {1, 1, 5})));
    box.write("ball.obj", objText(icosphereMesh(3, 0.6, {0.1, 0, 1.2})));
    box.write("scene.json",
              "{\"size\": 10, \"objects\": ["
              "{\"mesh\": \"core.obj\", \"cmykg\": [0.1, 0.2, 0.3, 0.0, 0.7]},"
              "{\"mesh\": \"ball.obj\", \"priority\": 1, \"rgba\": [0.9, 0.3, 0.2, 1], "
              "\"shader\": {\"type\": \"gradient\", \"axis\": \"z\", \"from\": 0.5, "
              "\"to\": 0.7, \"alpha_from\": 1, \"alpha_to\": 0.1}}]}");
    expectPrintEqualsTheChain(box);
    const CliResult v = box.run({"print", "scene.json", "--seed", "7", "-v", "-o", "v/"}, 300);
    ASSERT_TRUE(v.exited && v.exitCode == 0) << v.describe();
    EXPECT_TRUE(contains(v.err, "1 of them with their nearest surface voxels beyond the band"))
        << v.err;
}

// A wide, flat slab whose α runs from 1 at its bottom to 0 at its top (so its deep voxels'
// white → clear thresholds differ): deep in its middle, the nearest surface voxel is its top or
// bottom, up to 150 slices away, beyond the band's reach. The bands' frontiers must give those
// voxels the same nearest surface voxel as the chain's one stream over the whole surface, in
// a whole run and in a shard.
TEST(PrintCli, LayersEqualTheChainedToolsWhereTheNearestSurfaceIsBeyondTheBand) {
    CliSandbox box;
    box.write("slab.obj", objText(boxMesh({-6, -6, -4}, {6, 6, 4})));
    box.write("scene.json", "{\"size\": 12, \"objects\": ["
                            "{\"mesh\": \"slab.obj\", \"rgba\": [0.3, 0.6, 0.8, 1], "
                            "\"shader\": {\"type\": \"gradient\", \"axis\": \"z\", \"from\": 0, "
                            "\"to\": 1, \"alpha_from\": 1, \"alpha_to\": 0}}]}");
    expectPrintEqualsTheChain(box);
    const CliResult shard =
        box.run({"print", "scene.json", "--seed", "7", "--slices", "140:160", "-o", "shard/"}, 300);
    ASSERT_TRUE(shard.exited && shard.exitCode == 0) << shard.describe();
    const auto whole = jobFiles(box, "print"), part = jobFiles(box, "shard");
    for (int layer = 140; layer < 160; ++layer) {
        const std::string name = "slice_" + std::to_string(layer) + ".png";
        ASSERT_TRUE(part.count(name) && whole.count(name)) << name;
        EXPECT_TRUE(part.at(name) == whole.at(name)) << name << " differs in the shard";
    }
}

TEST(PrintCli, ShardsAndThreadCountsGiveTheSameLayers) {
    CliSandbox box;
    writeNestedScene(box);
    const auto results = box.runAll(
        {
            {"print", "scene.json", "-o", "full/"},
            {"print", "scene.json", "--threads", "1", "-o", "one/"},
            {"print", "scene.json", "--slices", "40:70", "-o", "shard/"},
        },
        300);
    for (const auto& r : results)
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    const auto full = jobFiles(box, "full"), one = jobFiles(box, "one");
    EXPECT_TRUE(full == one) << "--threads 1 changed the job";
    // A shard holds the job's own layers under their names in the job (docs/shards.md).
    for (int layer = 40; layer < 70; ++layer) {
        const std::string name = "slice_" + std::to_string(layer) + ".png";
        ASSERT_TRUE(fs::exists(box.path("shard/" + name))) << name;
        EXPECT_TRUE(box.read("shard/" + name) == full.at(name))
            << "shard layer " << layer << " differs from the full run's";
    }
    EXPECT_FALSE(fs::exists(box.path("shard/slice_39.png")));
    EXPECT_FALSE(fs::exists(box.path("shard/slice_70.png")));
}

TEST(PrintCli, DryRunPrintsThePlanAndWritesNothing) {
    CliSandbox box;
    writeNestedScene(box);
    const auto before = box.files();
    const CliResult r = box.run({"print", "scene.json", "--dry-run", "-o", "job.gcvf"});
    ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    EXPECT_TRUE(contains(r.out, "plan:")) << r.out;
    EXPECT_TRUE(contains(r.out, "estimated")) << r.out;
    EXPECT_TRUE(box.files() == before) << joinNames(newFiles(before, box.files()));

    const CliResult big = box.run({"print", "scene.json", "--dry-run", "--size", "2000", "--voxel",
                                   "0.002,0.002,0.002", "-o", "job.gcvf"});
    ASSERT_TRUE(big.exited) << big.describe();
    EXPECT_EQ(big.exitCode, 1) << big.describe();
    EXPECT_TRUE(contains(big.err, "available") && contains(big.err, "--voxel")) << big.err;
}

TEST(PrintCli, InterruptLeavesNoJob) {
    CliSandbox box;
    writeNestedScene(box, 60.0); // long enough to be interrupted on a quiet machine
    auto p = box.start({"print", "scene.json", "-o", "job.gcvf"});
    std::this_thread::sleep_for(std::chrono::milliseconds(3000));
    p->signal(SIGINT);
    const CliResult r = p->wait(60);
    EXPECT_FALSE(r.timedOut);
    if (r.exited && r.exitCode == 0) GTEST_SKIP() << "finished before the interrupt";
    EXPECT_FALSE(box.exists("job.gcvf")) << r.describe();
    for (const auto& f : box.files())
        EXPECT_FALSE(contains(f, ".gcvf") && !contains(f, ".tmp") && !contains(f, ".part"))
            << "left " << f;
}

TEST(PrintCli, FiveTexturesPrintAndRepeat) {
    // assimp's spider: five JPEG textures behind Windows paths. Each texture's OpenImageIO
    // TextureSystem is destroyed with a wrong sized delete, which corrupted jemalloc's heap:
    // at this size every run crashed (in libzip's random name for the job) until sized
    // deletes went through free(). Three runs: each must finish, with the same bytes.
    const fs::path spider = fs::path(METAMER_TEST_DATA) / "meshes/textured/spider/spider.obj";
    if (!fs::exists(spider)) GTEST_SKIP() << "no " << spider;
    CliSandbox box;
    std::string first;
    for (int run = 0; run < 3; ++run) {
        SCOPED_TRACE(run);
        const CliResult r =
            box.run({"print", spider.string(), "--size", "20", "-o", "job.gcvf", "-q"});
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
        const std::string bytes = readFileText(box.path("job.gcvf"));
        ASSERT_GT(bytes.size(), 100000u);
        if (run == 0)
            first = bytes;
        else
            EXPECT_TRUE(bytes == first);
    }
}

TEST(PrintCli, NothingToPrintIsAnErrorWithoutJob) {
    CliSandbox box;
    // A flat square (glTF's alpha-blend test assets are such planes): no volume to print.
    box.write("plane.obj", "v 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\nf 1 2 3\nf 1 3 4\n");
    const CliResult r = box.run({"print", "plane.obj", "--size", "5", "-o", "job.gcvf"});
    ASSERT_TRUE(r.exited) << r.describe();
    EXPECT_EQ(r.exitCode, 1) << r.describe();
    EXPECT_TRUE(contains(r.err, "nothing to print") && contains(r.err, "plane.obj")) << r.err;
    EXPECT_FALSE(box.exists("job.gcvf"));
}

TEST(PrintCli, BadOptionsAreUsageErrors) {
    CliSandbox box;
    writeNestedScene(box);
    const auto results = box.runAll({
        {"print", "scene.json", "-o", "job.zip"},
        {"print", "scene.json", "--threshold", "1.5", "-o", "job.gcvf"},
        {"print", "scene.json", "--layer", "20", "-o", "job.gcvf"},
        {"print", "scene.json", "--slices", "9:3", "-o", "job.gcvf"},
    });
    for (const auto& r : results) {
        ASSERT_TRUE(r.exited) << r.describe();
        EXPECT_EQ(r.exitCode, 2) << r.describe();
    }
    EXPECT_FALSE(box.exists("job.gcvf"));
}

} // namespace
