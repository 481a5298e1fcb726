// End-to-end tests of `metamer distance`: outputs, z ranges, determinism and bad input.
#include "CliTestUtil.h"

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <gtest/gtest.h>

using namespace metamer::test;

namespace {

constexpr const char* kVoxel = "0.1,0.1,0.1";

class DistanceCli : public ::testing::Test {
protected:
    /// A sphere inside a box, voxelized to surface.vdb.
    void SetUp() override {
        sandbox.write("box.obj", objText(boxMesh({0, 0, 0}, {2.0, 1.6, 1.8})));
        sandbox.write("ball.obj", objText(icosphereMesh(3, 0.5, {1.0, 0.8, 0.9})));
        const CliResult r = sandbox.run(
            {"voxelize", "-q", "--voxel", kVoxel, "box.obj", "ball.obj", "-o", "surface.vdb"});
        ASSERT_TRUE(r.exited && r.exitCode == 0) << r.describe();
    }
    CliResult ok(const std::vector<std::string>& args) {
        CliResult r = sandbox.run(args);
        EXPECT_TRUE(r.exited && r.exitCode == 0) << r.describe();
        return r;
    }
    CliSandbox sandbox;
};

} // namespace

TEST_F(DistanceCli, VolumeHasDistanceOnEveryOwnedVoxel) {
    ok({"distance", "surface.vdb", "-o", "volume.vdb", "--report", "r.json"});
    openvdb::initialize();
    openvdb::io::File surfaceFile(sandbox.path("surface.vdb").string());
    surfaceFile.open();
    const auto object = openvdb::gridPtrCast<openvdb::Int32Grid>(surfaceFile.readGrid("object"));
    const auto surface = openvdb::gridPtrCast<openvdb::BoolGrid>(surfaceFile.readGrid("surface"));
    openvdb::io::File volumeFile(sandbox.path("volume.vdb").string());
    volumeFile.open();
    const auto distance = openvdb::gridPtrCast<openvdb::FloatGrid>(volumeFile.readGrid("distance"));
    const auto vobject = openvdb::gridPtrCast<openvdb::Int32Grid>(volumeFile.readGrid("object"));
    ASSERT_TRUE(object && surface && distance && vobject);
    EXPECT_EQ(distance->activeVoxelCount(), object->activeVoxelCount());
    // Surface voxels are at distance 0; the ball's centre is about its radius deep.
    for (auto it = surface->cbeginValueOn(); it; ++it)
        ASSERT_EQ(distance->tree().getValue(it.getCoord()), 0.0f);
    const openvdb::Coord centre = distance->transform().worldToIndexCellCentered({1.0, 0.8, 0.9});
    EXPECT_EQ(vobject->tree().getValue(centre), 2);
    EXPECT_NEAR(distance->tree().getValue(centre), 0.5, 0.15);
    const std::string report = sandbox.read("r.json");
    EXPECT_NE(report.find("\"distance\""), std::string::npos) << report;
}

TEST_F(DistanceCli, ASliceRangeEqualsTheSameSlicesOfAFullRun) {
    ok({"distance", "surface.vdb", "-o", "full/"});
    ok({"distance", "surface.vdb", "-o", "part/", "--slices", "5:9"});
    for (int z = 5; z < 9; ++z) {
        char name[64];
        std::snprintf(name, sizeof name, "slice_%06d.exr", z);
        ASSERT_TRUE(sandbox.exists(std::string("part/") + name)) << name;
        EXPECT_TRUE(sandbox.read(std::string("full/") + name) ==
                    sandbox.read(std::string("part/") + name))
            << name;
    }
    EXPECT_FALSE(sandbox.exists("part/slice_000004.exr"));
    EXPECT_FALSE(sandbox.exists("part/slice_000009.exr"));
    EXPECT_NE(sandbox.read("part/manifest.json").find("\"slice_count\": 4"), std::string::npos);
}

TEST_F(DistanceCli, SameBytesForOneAndTwoThreads) {
    // The same output name both times: the command line is part of the file's metadata.
    ok({"distance", "surface.vdb", "-o", "out.vdb", "--threads", "1"});
    const std::string one = sandbox.read("out.vdb");
    ok({"distance", "surface.vdb", "-o", "out.vdb", "--threads", "2"});
    ASSERT_GT(one.size(), 1000u);
    EXPECT_TRUE(one == sandbox.read("out.vdb"));
}

TEST_F(DistanceCli, RefusesWhatIsNotASurfaceVolume) {
    ok({"distance", "surface.vdb", "-o", "volume.vdb"});
    const auto before = sandbox.files();
    const CliResult r = sandbox.run({"distance", "volume.vdb", "-o", "again.vdb"});
    EXPECT_TRUE(r.exited && r.exitCode == 1) << r.describe();
    EXPECT_TRUE(contains(r.err, "volume.vdb") && contains(r.err, "surface")) << r.err;
    EXPECT_EQ(sandbox.files(), before);
    const CliResult bad = sandbox.run({"distance", "box.obj", "-o", "x.vdb"});
    EXPECT_TRUE(bad.exited && bad.exitCode == 1) << bad.describe();
    EXPECT_TRUE(contains(bad.err, "box.obj")) << bad.err;
    const CliResult range = sandbox.run({"distance", "surface.vdb", "-o", "y/", "--slices", "9:3"});
    EXPECT_TRUE(range.exited && range.exitCode == 2) << range.describe();
    EXPECT_EQ(sandbox.files(), before);
}

#include <metamer/io/SurfaceVolume.h>

#include <OpenImageIO/imageio.h>

TEST_F(DistanceCli, TonesAreTransferredWithTheirPayload) {
    // Give surface.vdb tone grids derived from each surface voxel's RGBA; the transferred tones
    // must then equal the same functions of the transferred RGBA on every owned voxel (both
    // come from the same nearest surface voxel), in volume.vdb and in the slice stack.
    {
        metamer::SurfaceVolume v = metamer::readSurfaceVolume(sandbox.path("surface.vdb").string());
        for (size_t c = 0; c < 5; ++c) {
            v.tone[c] = openvdb::FloatGrid::create(0.0f);
            v.tone[c]->setTransform(v.transform);
        }
        for (auto it = v.surface->cbeginValueOn(); it; ++it) {
            const openvdb::Coord q = it.getCoord();
            const openvdb::Vec3s rgb = v.color->tree().getValue(q);
            const float a = v.alpha->tree().getValue(q);
            const float values[5] = {rgb.x(), rgb.y(), rgb.z(), 1.0f - rgb.x(), a};
            for (size_t c = 0; c < 5; ++c)
                v.tone[c]->tree().setValueOn(q, values[c]);
        }
        metamer::writeSurfaceVolume(sandbox.path("toned.vdb").string(), v, "test");
    }
    ok({"distance", "toned.vdb", "-o", "volume.vdb"});
    openvdb::initialize();
    openvdb::io::File file(sandbox.path("volume.vdb").string());
    file.open();
    const auto color = openvdb::gridPtrCast<openvdb::Vec3SGrid>(file.readGrid("color"));
    const auto alpha = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("alpha"));
    const auto object = openvdb::gridPtrCast<openvdb::Int32Grid>(file.readGrid("object"));
    std::array<openvdb::FloatGrid::Ptr, 5> tone;
    for (size_t c = 0; c < 5; ++c) {
        tone[c] =
            openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid(metamer::kToneGridNames[c]));
        ASSERT_TRUE(tone[c]) << metamer::kToneGridNames[c];
        EXPECT_EQ(tone[c]->activeVoxelCount(), object->activeVoxelCount());
    }
    uint64_t checked = 0;
    for (auto it = object->cbeginValueOn(); it; ++it) {
        const openvdb::Coord p = it.getCoord();
        const openvdb::Vec3s rgb = color->tree().getValue(p);
        const float expected[5] = {rgb.x(), rgb.y(), rgb.z(), 1.0f - rgb.x(),
                                   alpha->tree().getValue(p)};
        for (size_t c = 0; c < 5; ++c)
            ASSERT_EQ(tone[c]->tree().getValue(p), expected[c]) << p << " channel " << c;
        ++checked;
    }
    EXPECT_GT(checked, 1000u);

    // The slice stack: the same channels by name, equal functions of R, G, B, A per pixel.
    ok({"distance", "toned.vdb", "-o", "stack/"});
    auto in = OIIO::ImageInput::open(sandbox.path("stack/slice_000009.exr").string());
    ASSERT_TRUE(in);
    const OIIO::ImageSpec& spec = in->spec();
    ASSERT_EQ(spec.nchannels, 11);
    std::vector<float> pixels(size_t(spec.width) * size_t(spec.height) * 11);
    ASSERT_TRUE(in->read_image(0, 0, 0, 11, OIIO::TypeDesc::FLOAT, pixels.data()));
    auto channel = [&](const std::string& name) {
        for (int c = 0; c < spec.nchannels; ++c)
            if (spec.channelnames[size_t(c)] == name) return size_t(c);
        ADD_FAILURE() << "no channel " << name;
        return size_t(0);
    };
    const size_t R = channel("R"), G = channel("G"), B = channel("B"), A = channel("A");
    size_t t[5];
    for (size_t c = 0; c < 5; ++c)
        t[c] = channel(metamer::kToneGridNames[c]);
    int owned = 0;
    for (size_t p = 0; p < pixels.size() / 11; ++p) {
        const float* px = &pixels[p * 11];
        owned += px[channel("object")] != 0;
        EXPECT_EQ(px[t[0]], px[R]);
        EXPECT_EQ(px[t[1]], px[G]);
        EXPECT_EQ(px[t[2]], px[B]);
        if (px[channel("object")] != 0) {
            EXPECT_EQ(px[t[3]], 1.0f - px[R]);
        }
        EXPECT_EQ(px[t[4]], px[A]);
    }
    EXPECT_GT(owned, 100);
}
