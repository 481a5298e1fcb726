// Material volumes: slice stack and material.vdb round trips (every voxel), the PNG form, the
// VDB grids read back with OpenVDB itself, determinism across thread counts, atomicity, and
// the errors on broken input.
#include "ExportTestUtil.h"

#include <metamer/core/Error.h>

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>

namespace metamer {
namespace test {
namespace {

const glm::dvec3 kJ750Voxel{0.0423, 0.0847, 0.027};

/// Writes d to path with `threads` threads, slices in reverse order within each thread's share.
void writeVolume(const DenseMaterials& d, const std::string& path, int threads,
                 bool preview = false) {
    tbb::task_arena arena(threads);
    MaterialSliceWriter w(path, d.info, "metamer test", preview);
    arena.execute([&] {
        tbb::parallel_for(0, d.info.dims.z, [&](int i) {
            const int32_t z = d.info.dims.z - 1 - i;
            w.writeSlice(z, d.slice(z));
        });
    });
    w.finish();
}

void expectSameVolume(const DenseMaterials& d, const MaterialSliceReader& r) {
    ASSERT_EQ(r.info().dims, d.info.dims);
    EXPECT_EQ(r.info().voxelSize, d.info.voxelSize);
    EXPECT_EQ(r.info().originMm, d.info.originMm);
    ASSERT_EQ(r.info().materials.size(), d.info.materials.size());
    for (size_t i = 0; i < d.info.materials.size(); ++i) {
        EXPECT_EQ(r.info().materials[i].name, d.info.materials[i].name);
        EXPECT_EQ(r.info().materials[i].rgba, d.info.materials[i].rgba);
    }
    EXPECT_EQ(r.info().metadata, d.info.metadata);
    EXPECT_EQ(r.commandLine(), "metamer test");
    ASSERT_EQ(r.zBegin(), 0);
    ASSERT_EQ(r.zEnd(), d.info.dims.z);
    const size_t n = size_t(d.info.dims.x) * size_t(d.info.dims.y);
    std::vector<uint8_t> got(n);
    size_t mismatches = 0;
    for (int32_t z = 0; z < d.info.dims.z; ++z) {
        r.readSlice(z, got.data());
        for (size_t p = 0; p < n; ++p)
            mismatches += got[p] != d.slice(z)[p];
    }
    EXPECT_EQ(mismatches, 0u);
}

TEST(MaterialStack, SliceStackRoundTripsEveryVoxel) {
    const DenseMaterials d = randomMaterials({37, 29, 21}, kJ750Voxel, 1);
    TempDir tmp;
    writeVolume(d, (tmp / "stack").string(), 2);
    expectSameVolume(d, MaterialSliceReader((tmp / "stack").string()));
}

TEST(MaterialStack, SliceImagesAreRgba8WithDisplayColours) {
    const DenseMaterials d = randomMaterials({19, 11, 3}, kJ750Voxel, 2);
    TempDir tmp;
    writeVolume(d, (tmp / "stack").string(), 1);
    for (int32_t z = 0; z < 3; ++z) {
        const efs::path file = tmp / ("stack/" + materialSliceFileName(z));
        EXPECT_EQ(pngBitDepthAndColorType(fileBytes(file)), std::make_pair(8, 6));
        const RgbaImage img = readImage(file);
        ASSERT_EQ(img.channels, 4);
        EXPECT_EQ(img.format, OIIO::TypeDesc::UINT8);
        for (int y = 0; y < 11; ++y)
            for (int x = 0; x < 19; ++x) {
                const uint8_t m = d.at(x, y, z);
                const std::array<uint8_t, 4> want =
                    m ? d.info.materials[m - 1].rgba : std::array<uint8_t, 4>{0, 0, 0, 0};
                ASSERT_EQ(img.at(x, y), want) << "voxel " << x << "," << y << "," << z;
            }
    }
    EXPECT_EQ(materialSliceFileName(7), "slice_000007.png");
}

TEST(MaterialStack, VdbRoundTripsEveryVoxelAndKeepsUniformRegionsAsTiles) {
    const DenseMaterials d = randomMaterials({37, 29, 21}, kJ750Voxel, 3);
    TempDir tmp;
    const std::string path = (tmp / "material.vdb").string();
    writeVolume(d, path, 2, /*preview=*/true);
    expectSameVolume(d, MaterialSliceReader(path));

    // Read the grids with OpenVDB alone: values, tiles, preview grids, metadata.
    openvdb::initialize();
    openvdb::io::File file(path);
    file.open();
    auto material = openvdb::gridPtrCast<openvdb::Int32Grid>(file.readGrid("material"));
    auto density = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("density"));
    auto color = openvdb::gridPtrCast<openvdb::Vec3SGrid>(file.readGrid("color"));
    ASSERT_TRUE(material && density && color);
    EXPECT_TRUE(file.hasGrid("Cd"));
    const auto meta = file.getMetadata();
    EXPECT_EQ((*meta)["metamer:format"]->str(), "materials");
    file.close();
    EXPECT_GT(material->tree().activeTileCount(), 0u); // the white core
    const auto acc = material->getConstAccessor();
    const auto dacc = density->getConstAccessor();
    const auto cacc = color->getConstAccessor();
    for (int32_t z = 0; z < 21; ++z)
        for (int32_t y = 0; y < 29; ++y)
            for (int32_t x = 0; x < 37; ++x) {
                const openvdb::Coord c(x, y, z);
                const uint8_t m = d.at(x, y, z);
                ASSERT_EQ(acc.getValue(c), int32_t(m));
                ASSERT_EQ(acc.isValueOn(c), m != 0);
                const float wantDensity = m ? d.info.materials[m - 1].rgba[3] / 255.0f : 0.0f;
                ASSERT_EQ(dacc.getValue(c), wantDensity);
                if (m) {
                    // sRGB → linear, by the textbook formula.
                    const double s = d.info.materials[m - 1].rgba[0] / 255.0;
                    const double lin =
                        s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
                    ASSERT_NEAR(cacc.getValue(c).x(), lin, 1e-6);
                }
            }
    // World position of voxel (0,0,0)'s centre: origin + half a voxel.
    const openvdb::Vec3d w = material->indexToWorld(openvdb::Coord(0, 0, 0));
    EXPECT_NEAR(w.x(), 1.5 + 0.5 * kJ750Voxel.x, 1e-12);
    EXPECT_NEAR(w.z(), 0.125 + 0.5 * kJ750Voxel.z, 1e-12);
}

TEST(MaterialStack, VdbToStackToReaderRoundTrip) {
    const DenseMaterials d = randomMaterials({17, 40, 12}, kJ750Voxel, 4);
    TempDir tmp;
    writeVolume(d, (tmp / "m.vdb").string(), 2);
    MaterialSliceReader vdb((tmp / "m.vdb").string());
    MaterialSliceWriter w((tmp / "stack/").string(), vdb.info(), vdb.commandLine());
    std::vector<uint8_t> buf(17 * 40);
    for (int32_t z = 0; z < 12; ++z) {
        vdb.readSlice(z, buf.data());
        w.writeSlice(z, buf.data());
    }
    w.finish();
    expectSameVolume(d, MaterialSliceReader((tmp / "stack").string()));
}

TEST(MaterialStack, SameBytesForOneAndTwoThreads) {
    const DenseMaterials d = randomMaterials({33, 18, 19}, kJ750Voxel, 5);
    TempDir a, b;
    writeVolume(d, (a / "s").string(), 1);
    writeVolume(d, (b / "s").string(), 2);
    EXPECT_TRUE(folderBytes(a / "s") == folderBytes(b / "s"));
    writeVolume(d, (a / "m.vdb").string(), 1, true);
    writeVolume(d, (b / "m.vdb").string(), 2, true);
    EXPECT_TRUE(fileBytes(a / "m.vdb") == fileBytes(b / "m.vdb"));
}

TEST(MaterialStack, PartialSliceRangeRoundTrips) {
    const DenseMaterials d = randomMaterials({20, 20, 30}, kJ750Voxel, 6);
    TempDir tmp;
    for (const std::string name : {"part.vdb", "part"}) {
        MaterialSliceWriter w((tmp / name).string(), d.info, "x", false, 5, 19);
        for (int32_t z = 5; z < 19; ++z)
            w.writeSlice(z, d.slice(z));
        w.finish();
        MaterialSliceReader r((tmp / name).string());
        EXPECT_EQ(r.zBegin(), 5);
        EXPECT_EQ(r.zEnd(), 19);
        std::vector<uint8_t> buf(400);
        for (int32_t z = 5; z < 19; ++z) {
            r.readSlice(z, buf.data());
            EXPECT_TRUE(std::equal(buf.begin(), buf.end(), d.slice(z))) << name << " z " << z;
        }
        EXPECT_THROW(r.readSlice(4, buf.data()), Error);
    }
}

TEST(MaterialStack, NothingAppearsWithoutFinishOrWithMissingSlices) {
    const DenseMaterials d = randomMaterials({10, 10, 10}, kJ750Voxel, 7);
    TempDir tmp;
    for (const std::string name : {"s", "m.vdb"}) {
        {
            MaterialSliceWriter w((tmp / name).string(), d.info, "x");
            for (int32_t z = 0; z < 9; ++z)
                w.writeSlice(z, d.slice(z));
            try {
                w.finish();
                ADD_FAILURE() << "finish with a missing slice succeeded";
            } catch (const Error& e) {
                EXPECT_NE(std::string(e.what()).find("slice 9 was never written"),
                          std::string::npos)
                    << e.what();
            }
        }
        EXPECT_TRUE(tmp.list().empty()) << name << ": left " << tmp.list().front();
    }
}

TEST(MaterialStack, WriterRejectsBadSlicesAndTables) {
    DenseMaterials d = randomMaterials({8, 8, 4}, kJ750Voxel, 8);
    TempDir tmp;
    {
        MaterialSliceWriter w((tmp / "s").string(), d.info, "x");
        std::vector<uint8_t> bad(64, 7); // the table has 6 materials
        EXPECT_THROW(w.writeSlice(0, bad.data()), Error);
        w.writeSlice(1, d.slice(1));
        EXPECT_THROW(w.writeSlice(1, d.slice(1)), Error); // twice
        EXPECT_THROW(w.writeSlice(4, d.slice(1)), Error); // outside
    }
    d.info.materials[5].rgba = d.info.materials[4].rgba;
    EXPECT_THROW(MaterialSliceWriter((tmp / "t").string(), d.info, "x"), UsageError);
    d.info.materials[5].rgba = {0, 0, 0, 0};
    EXPECT_THROW(MaterialSliceWriter((tmp / "t").string(), d.info, "x"), UsageError);
    EXPECT_TRUE(tmp.list().empty());
}

/// Writes a stack, then lets `damage` break it; reading slice 1 must fail naming `expected`.
void expectReadError(const std::function<void(const efs::path&)>& damage,
                     const std::string& expected, bool atOpen = false) {
    const DenseMaterials d = randomMaterials({12, 9, 3}, kJ750Voxel, 9);
    TempDir tmp;
    writeVolume(d, (tmp / "s").string(), 1);
    damage(tmp / "s");
    try {
        MaterialSliceReader r((tmp / "s").string());
        ASSERT_FALSE(atOpen) << "opening succeeded";
        std::vector<uint8_t> buf(12 * 9);
        r.readSlice(1, buf.data());
        ADD_FAILURE() << "reading succeeded";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find(expected), std::string::npos)
            << "expected '" << expected << "' in: " << e.what();
    }
}

void writeRawPng(const efs::path& path, int w, int h, int channels, uint8_t value) {
    std::vector<uint8_t> px(size_t(w) * size_t(h) * size_t(channels), value);
    auto out = OIIO::ImageOutput::create(path.string());
    OIIO::ImageSpec spec(w, h, channels, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:UnassociatedAlpha", 1); // keep the bytes as given
    ASSERT_TRUE(out && out->open(path.string(), spec));
    out->write_image(OIIO::TypeDesc::UINT8, px.data());
    out->close();
}

TEST(MaterialStack, ReaderNamesTheProblemOfBrokenStacks) {
    expectReadError([](const efs::path& s) { efs::remove(s / "slice_000001.png"); },
                    "slice_000001.png is missing");
    expectReadError([](const efs::path& s) { writeRawPng(s / "slice_000001.png", 12, 8, 4, 0); },
                    "is 12 x 8 pixels, expected 12 x 9");
    expectReadError([](const efs::path& s) { writeRawPng(s / "slice_000001.png", 12, 9, 3, 0); },
                    "not an 8-bit RGBA PNG");
    expectReadError([](const efs::path& s) { writeRawPng(s / "slice_000001.png", 12, 9, 4, 77); },
                    "has colour (77, 77, 77, 77), which is no material");
    expectReadError(
        [](const efs::path& s) { std::ofstream(s / "slice_000001.png") << "not a png"; },
        "is not a PNG file");
    expectReadError([](const efs::path& s) { std::ofstream(s / "manifest.json") << "{\"format\""; },
                    "not valid JSON", true);
    expectReadError(
        [](const efs::path& s) {
            std::ofstream(s / "manifest.json") << "{\"format\": \"metamer slice stack\"}";
        },
        "format is not \"metamer material slices\"", true);
    expectReadError([](const efs::path& s) { efs::remove(s / "manifest.json"); },
                    "no manifest.json", true);
}

TEST(MaterialStack, ReaderRejectsVdbFilesThatAreNotMaterials) {
    TempDir tmp;
    openvdb::initialize();
    auto g = openvdb::FloatGrid::create(0.0f);
    g->setName("density");
    openvdb::io::File((tmp / "f.vdb").string()).write({g});
    try {
        MaterialSliceReader r((tmp / "f.vdb").string());
        ADD_FAILURE();
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("not a material.vdb"), std::string::npos);
    }
    EXPECT_THROW(MaterialSliceReader((tmp / "none.vdb").string()), InputError);
}

} // namespace
} // namespace test
} // namespace metamer
