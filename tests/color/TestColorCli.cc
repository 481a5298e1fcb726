// End-to-end tests of `metamer separate`: on a surface.vdb, a volume.vdb and a slice stack the
// tones equal the library's Separator (the same LUT applier `metamer print` uses) on each
// voxel's own colour and α, computed one voxel at a time here; raw tones from the scene key
// "cmykg" are kept and only the voxels without a tone (kNoTone) are filled; outputs do not
// depend on the thread count; bad input and options give exit 1 / 2 and no output.
#include "../cli/CliTestUtil.h"

#include <metamer/color/Profile.h>
#include <metamer/color/Separator.h>
#include <metamer/voxelize/Voxelize.h>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <gtest/gtest.h>

using namespace metamer;
using namespace metamer::test;

namespace {

constexpr const char* kVoxel = "0.1,0.1,0.1";
const std::array<float, 5> kRawTones{0.1f, 0.2f, 0.3f, 0.4f, 0.5f};
const char* kToneNames[5] = {"tone_c", "tone_m", "tone_y", "tone_k", "tone_gamma"};

struct Grids {
    openvdb::Vec3SGrid::Ptr color;
    openvdb::FloatGrid::Ptr alpha;
    openvdb::Int32Grid::Ptr object;
    std::array<openvdb::FloatGrid::Ptr, 5> tone;
};

Grids readGrids(const fs::path& path) {
    openvdb::initialize();
    openvdb::io::File file(path.string());
    file.open();
    Grids g;
    g.color = openvdb::gridPtrCast<openvdb::Vec3SGrid>(file.readGrid("color"));
    g.alpha = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("alpha"));
    g.object = openvdb::gridPtrCast<openvdb::Int32Grid>(file.readGrid("object"));
    for (size_t c = 0; c < 5; ++c)
        if (file.hasGrid(kToneNames[c]))
            g.tone[c] = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid(kToneNames[c]));
    file.close();
    return g;
}

class SeparateCli : public ::testing::Test {
protected:
    /// A box with a coloured, translucent skin around a ball; with raw tones, the ball gives
    /// cmykg (so its voxels must keep them) and the box's voxels are left to separate.
    void voxelize(bool rawTones) {
        sandbox.write("box.obj", objText(boxMesh({0, 0, 0}, {1.6, 1.2, 1.4})));
        sandbox.write("ball.obj", objText(icosphereMesh(3, 0.4, {0.8, 0.6, 0.7})));
        std::string ball = R"({"mesh": "ball.obj", "priority": 1, "rgba": [0.1, 0.8, 0.2, 1])";
        if (rawTones) ball += R"(, "cmykg": [0.1, 0.2, 0.3, 0.4, 0.5])";
        sandbox.write("scene.json", R"({"objects": [{"mesh": "box.obj", "rgba": [0.9, 0.3, 0.2, 1],
            "shader": {"type": "plane-cut", "axis": "x", "position": 0.5, "alpha": 0.2}}, )" +
                                        ball + "}]}");
        ok({"voxelize", "-q", "--voxel", kVoxel, "scene.json", "-o", "surface.vdb"});
    }
    CliResult ok(const std::vector<std::string>& args) {
        CliResult r = sandbox.run(args, 120.0);
        EXPECT_TRUE(r.exited && r.exitCode == 0) << r.describe();
        return r;
    }
    /// Every active colour voxel of `out` has the five tones: the raw ones on the ball when
    /// rawTones, else the Separator's on that voxel's colour and α. Returns the voxels checked.
    size_t expectTones(const Grids& out, bool rawTones, int ballId) {
        EXPECT_TRUE(out.tone[4]) << "no tone grids";
        if (!out.tone[4]) return 0;
        const Separator separator("");
        size_t n = 0, raw = 0, separated = 0;
        for (auto it = out.color->cbeginValueOn(); it; ++it) {
            const openvdb::Coord q = it.getCoord();
            const openvdb::Vec3s c = *it;
            const bool isRaw = rawTones && out.object->tree().getValue(q) == ballId;
            const ToneValues expected =
                isRaw ? ToneValues(kRawTones)
                      : separator.rgbaToTone(
                            glm::vec4(c.x(), c.y(), c.z(), out.alpha->tree().getValue(q)));
            for (size_t k = 0; k < 5; ++k) {
                EXPECT_TRUE(out.tone[k]->tree().isValueOn(q)) << q << " " << kToneNames[k];
                const float v = out.tone[k]->tree().getValue(q);
                if (v != expected[k]) {
                    ADD_FAILURE() << q << " " << kToneNames[k] << " " << v << " expected "
                                  << expected[k] << (isRaw ? " (raw)" : "");
                    return n;
                }
            }
            ++n;
            (isRaw ? raw : separated) += 1;
        }
        EXPECT_GT(separated, 100u);
        if (rawTones) {
            EXPECT_GT(raw, 100u);
        }
        return n;
    }
    CliSandbox sandbox;
};

} // namespace

TEST_F(SeparateCli, SurfaceKeepsRawTonesAndFillsOnlyTheVoxelsWithoutATone) {
    voxelize(/*rawTones=*/true);
    const Grids before = readGrids(sandbox.path("surface.vdb"));
    ASSERT_TRUE(before.tone[0]);
    // The oracle of the rule: voxelize left the box's surface voxels at kNoTone.
    size_t noTone = 0;
    for (auto it = before.color->cbeginValueOn(); it; ++it)
        noTone += before.tone[0]->tree().getValue(it.getCoord()) == kNoTone;
    ASSERT_GT(noTone, 100u);
    const CliResult r = ok({"separate", "surface.vdb", "-o", "sep.vdb", "--report", "r.json"});
    const Grids out = readGrids(sandbox.path("sep.vdb"));
    const size_t n = expectTones(out, /*rawTones=*/true, /*ballId=*/2);
    EXPECT_EQ(n, size_t(out.color->activeVoxelCount()));
    const auto report = nlohmann::json::parse(sandbox.read("r.json"));
    EXPECT_EQ(report.dump().find("\"separated_voxels\":" + std::to_string(noTone)) !=
                  std::string::npos,
              true)
        << report.dump();
}

TEST_F(SeparateCli, SurfaceWithoutRawTonesIsSeparatedEverywhereAndThreadIndependent) {
    voxelize(/*rawTones=*/false);
    ASSERT_FALSE(readGrids(sandbox.path("surface.vdb")).tone[0]);
    // The output records its command line, so both runs write the same name, one after the other.
    ok({"separate", "--threads", "1", "surface.vdb", "-o", "a.vdb"});
    const std::string one = sandbox.read("a.vdb");
    ok({"separate", "--threads", "2", "surface.vdb", "-o", "a.vdb"});
    EXPECT_TRUE(one == sandbox.read("a.vdb")) << "--threads 1 and 2 wrote different bytes";
    const Grids out = readGrids(sandbox.path("a.vdb"));
    EXPECT_EQ(expectTones(out, false, 2), size_t(out.color->activeVoxelCount()));
    // Running it again on its own output keeps every tone (nothing is left at kNoTone).
    ok({"separate", "a.vdb", "-o", "c.vdb"});
    const Grids again = readGrids(sandbox.path("c.vdb"));
    EXPECT_EQ(expectTones(again, false, 2), size_t(out.color->activeVoxelCount()));
}

TEST_F(SeparateCli, VolumeKeepsRawTonesAndSeparatesEveryOtherVoxel) {
    voxelize(/*rawTones=*/true);
    ok({"distance", "surface.vdb", "-o", "volume.vdb"});
    ok({"separate", "volume.vdb", "-o", "sep.vdb"});
    const Grids out = readGrids(sandbox.path("sep.vdb"));
    // The volume's colour covers every owned voxel, far more than the surface.
    const size_t n = expectTones(out, /*rawTones=*/true, /*ballId=*/2);
    EXPECT_EQ(n, size_t(out.color->activeVoxelCount()));
    EXPECT_GT(n, size_t(readGrids(sandbox.path("surface.vdb")).color->activeVoxelCount()));
}

TEST_F(SeparateCli, SliceStackTonesEqualTheSeparatorOnEachPixel) {
    voxelize(/*rawTones=*/true);
    ok({"distance", "surface.vdb", "-o", "stack/"});
    ok({"separate", "stack/", "-o", "sep/"});
    const auto manifest = nlohmann::json::parse(sandbox.read("sep/manifest.json"));
    std::set<std::string> names;
    for (const auto& c : manifest.at("channels"))
        names.insert(c.at("name").get<std::string>());
    for (const char* t : kToneNames)
        EXPECT_EQ(names.count(t), 1u) << t;
    const Separator separator("");
    size_t raw = 0, separated = 0;
    for (const auto& e : fs::directory_iterator(sandbox.path("sep"))) {
        if (e.path().extension() != ".exr") continue;
        auto in = OIIO::ImageInput::open(e.path().string());
        ASSERT_TRUE(in) << e.path();
        const OIIO::ImageSpec spec = in->spec();
        auto channel = [&](const std::string& name, OIIO::TypeDesc type) {
            const int c = spec.channelindex(name);
            EXPECT_GE(c, 0) << name;
            std::vector<float> v(size_t(spec.width) * size_t(spec.height));
            EXPECT_TRUE(in->read_image(0, 0, c, c + 1, type, v.data()));
            return v;
        };
        const auto object = channel("object", OIIO::TypeDesc::UINT32);
        const auto R = channel("R", OIIO::TypeDesc::FLOAT), G = channel("G", OIIO::TypeDesc::FLOAT),
                   B = channel("B", OIIO::TypeDesc::FLOAT), A = channel("A", OIIO::TypeDesc::FLOAT);
        std::array<std::vector<float>, 5> tone;
        for (size_t k = 0; k < 5; ++k)
            tone[k] = channel(kToneNames[k], OIIO::TypeDesc::FLOAT);
        for (size_t p = 0; p < object.size(); ++p) {
            uint32_t id;
            std::memcpy(&id, &object[p], sizeof id);
            if (id == 0) continue;
            const ToneValues expected =
                id == 2 ? ToneValues(kRawTones) : separator.rgbaToTone({R[p], G[p], B[p], A[p]});
            for (size_t k = 0; k < 5; ++k)
                ASSERT_EQ(tone[k][p], expected[k]) << e.path() << " pixel " << p << " " << id;
            (id == 2 ? raw : separated) += 1;
        }
    }
    EXPECT_GT(raw, 100u);
    EXPECT_GT(separated, 100u);
}

TEST_F(SeparateCli, OneColourPrintsTheSeparatorsTones) {
    const Separator separator("");
    const CliResult lab = ok({"separate", "--lab", "50,20,-30,0.5"});
    const ToneValues t = separator.labAlphaToTone({50.0f, 20.0f, -30.0f, 0.5f});
    char expected[160];
    std::snprintf(expected, sizeof expected, "C %.6f M %.6f Y %.6f K %.6f gamma %.6f\n", t[0], t[1],
                  t[2], t[3], t[4]);
    EXPECT_EQ(lab.out, expected);
    const CliResult rgba = ok({"separate", "--rgba", "1,1,1,1"});
    // Opaque paper white: (almost) no ink and γ = 0 (most opaque).
    float c, m, y, k, g;
    ASSERT_EQ(std::sscanf(rgba.out.c_str(), "C %f M %f Y %f K %f gamma %f", &c, &m, &y, &k, &g), 5)
        << rgba.out;
    EXPECT_LT(c + m + y + k, 0.05f) << rgba.out;
    EXPECT_LT(g, 0.05f) << rgba.out;
}

TEST_F(SeparateCli, BadInputAndOptionsFailWithoutOutput) {
    sandbox.write("junk.icc", "not a profile");
    sandbox.write("junk.vdb", "not a vdb");
    const auto runs = sandbox.runAll({
        {"separate", "--profile", "junk.icc", "--lab", "50,0,0,1"},
        {"separate", "--lab", "50,0,0"},
        {"separate", "--lab", "50,0,0,1", "--rgba", "1,1,1,1"},
        {"separate", "--lab", "50,0,0,1.5"},
        {"separate", "junk.vdb", "-o", "out.vdb"},
        {"separate", "missing.vdb", "-o", "out.vdb"},
    });
    const int expectedCode[] = {1, 2, 2, 2, 1, 1};
    for (size_t i = 0; i < runs.size(); ++i) {
        EXPECT_TRUE(runs[i].exited) << i;
        EXPECT_EQ(runs[i].exitCode, expectedCode[i]) << i << " " << runs[i].describe();
    }
    EXPECT_TRUE(contains(runs[0].err, "junk.icc")) << runs[0].err;
    EXPECT_TRUE(contains(runs[4].err, "junk.vdb")) << runs[4].err;
    EXPECT_FALSE(sandbox.exists("out.vdb"));
}

// Issue 22: `metamer profile` on the tool's own hold-out patches (`chart --random`, no grid)
// spun in PrinterModel::fit for over 300 s. It must refuse them within seconds, naming the file
// and what it needs, and write nothing. Bad --black values are usage errors.
TEST(ProfileCli, ScatteredPatchesAreRefusedWithinSeconds) {
    CliSandbox sandbox;
    ASSERT_EQ(sandbox.run({"chart", "-q", "--random", "300", "-o", "random.ti1"}).exitCode, 0);
    ASSERT_EQ(sandbox.run({"simulate", "-q", "random.ti1", "-o", "random.ti3"}).exitCode, 0);
    const CliResult r = sandbox.run({"profile", "-q", "random.ti3", "-o", "random.icc"}, 30.0);
    EXPECT_FALSE(r.timedOut) << r.describe();
    EXPECT_TRUE(r.exited && r.exitCode == 1) << r.describe();
    EXPECT_LT(r.seconds, 10.0);
    EXPECT_TRUE(contains(r.err, "random.ti3")) << r.err;
    EXPECT_TRUE(contains(r.err, "no complete grid")) << r.err;
    EXPECT_FALSE(sandbox.exists("random.icc"));
    for (const char* bad : {"least", "1.5", "-0.1"}) {
        const CliResult b = sandbox.run({"profile", "--black", bad, "random.ti3", "-o", "x.icc"});
        EXPECT_TRUE(b.exited && b.exitCode == 2) << bad << " " << b.describe();
        EXPECT_TRUE(contains(b.err, "--black")) << b.err;
    }
    EXPECT_FALSE(sandbox.exists("x.icc"));
}
