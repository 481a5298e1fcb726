// GrabCAD Voxel Print jobs: ConfigFile.xml values, PNG form and sizes, pixel-exact content
// against the input (orientation included), voxel counts against a brute-force count,
// nearest-neighbour resampling against a brute-force oracle, 14 µm repetition, padding,
// determinism, atomicity and errors.
#include "ConfigXml.h"
#include "ExportTestUtil.h"

#include <metamer/core/Error.h>
#include <metamer/export/GcvfWriter.h>

#include <nlohmann/json.hpp>
#include <tbb/task_arena.h>

#include <regex>

namespace metamer {
namespace test {
namespace {

const glm::dvec3 kJ750Voxel{0.0423, 0.0847, 0.027};

/// Writes a material stack of d and exports it.
void exportVolume(const DenseMaterials& d, const TempDir& tmp, const std::string& out,
                  const GcvfOptions& o, int threads = 2) {
    const std::string stack = (tmp / "in").string();
    if (!efs::exists(stack)) {
        MaterialSliceWriter w(stack, d.info, "test");
        for (int32_t z = 0; z < d.info.dims.z; ++z)
            w.writeSlice(z, d.slice(z));
        w.finish();
    }
    tbb::task_arena arena(threads);
    arena.execute([&] { exportGcvf(MaterialSliceReader(stack), (tmp / out).string(), o); });
}

std::array<uint8_t, 4> colourOf(const DenseMaterials& d, uint8_t m,
                                const std::array<uint8_t, 4>& background) {
    return m ? d.info.materials[m - 1].rgba : background;
}

/// Brute-force nearest neighbour: the input voxel whose centre is closest to output voxel k's
/// centre (ties to the higher index, as a centre on a cell boundary belongs to the upper cell).
int32_t nearestSource(int32_t k, double target, double input, int32_t n) {
    const double p = (k + 0.5) * target;
    int32_t best = 0;
    double bestDistance = 1e300;
    for (int32_t i = 0; i < n; ++i) {
        const double dist = std::abs((i + 0.5) * input - p);
        if (dist <= bestDistance) {
            best = i;
            bestDistance = dist;
        }
    }
    return best;
}

TEST(GcvfWriter, ZippedJobHasConfigPngsAndCountsOfTheInput) {
    const DenseMaterials d = randomMaterials({45, 23, 34}, kJ750Voxel, 11, /*maxMaterial=*/6);
    TempDir tmp;
    GcvfOptions o;
    exportVolume(d, tmp, "job.gcvf", o);
    const std::vector<ZipEntry> entries = readZip(tmp / "job.gcvf");
    // The layers in order, as they were written, then the files that carry the totals.
    ASSERT_EQ(entries.size(), 34u + 2u);
    for (int32_t k = 0; k < 34; ++k)
        EXPECT_EQ(entries[size_t(k)].name, gcvfLayerFileName(k));
    EXPECT_EQ(entries[34].name, "ConfigFile.xml");
    EXPECT_EQ(entries.back().name, "manifest.json");
    const std::string& xml = entries[34].bytes;
    EXPECT_EQ(configGeometry(xml),
              (std::map<std::string, std::string>{{"XDpi", "600"},
                                                  {"YDpi", "300"},
                                                  {"SliceThicknessNanoMeter", "27000"},
                                                  {"SliceWidth", "45"},
                                                  {"SliceHeight", "23"},
                                                  {"NumberOfSlices", "34"}}));
    EXPECT_EQ(xmlValue(xml, "StartIndex"), "0");
    EXPECT_EQ(xmlValue(xml, "ImageFilePrefix"), "slice_");
    EXPECT_EQ(xmlValue(xml, "BackGroundMaterialRGBA"), "0 0 0 0");

    // Brute-force counts per material over the input volume (1:1 here).
    std::vector<uint64_t> counts(7, 0);
    for (uint8_t m : d.voxels)
        ++counts[m];
    const nlohmann::json manifest = nlohmann::json::parse(entries.back().bytes);
    EXPECT_EQ(manifest["format"], "metamer grabcad voxel print");
    EXPECT_EQ(manifest["background_voxels"].get<uint64_t>(), counts[0]);
    for (size_t m = 1; m <= 6; ++m) {
        EXPECT_EQ(manifest["materials"][m - 1]["voxel_count"].get<uint64_t>(), counts[m]);
        EXPECT_EQ(manifest["materials"][m - 1]["name"], d.info.materials[m - 1].name);
        // ConfigFile.xml lists the same count after the material's name.
        const std::string name = "<Name>" + d.info.materials[m - 1].name + "</Name>";
        const size_t at = xml.find(name);
        ASSERT_NE(at, std::string::npos) << name;
        EXPECT_EQ(xmlValue(xml.substr(at), "VoxelCount"), std::to_string(counts[m]));
    }

    // Every layer: stored PNG, 8-bit RGBA, 45 × 23, ≤ 6 colours besides the background, and
    // pixel (c, r) = colour of voxel (c, H − 1 − r, k).
    for (int32_t k = 0; k < 34; ++k) {
        const ZipEntry& e = entries[size_t(k)];
        ASSERT_EQ(e.name, "slice_" + std::to_string(k) + ".png");
        EXPECT_EQ(e.method, ZIP_CM_STORE);
        EXPECT_EQ(pngBitDepthAndColorType(e.bytes), std::make_pair(8, 6));
        const efs::path png = tmp / "layer.png";
        std::ofstream(png, std::ios::binary) << e.bytes;
        const RgbaImage img = readImage(png);
        ASSERT_EQ(img.width, 45);
        ASSERT_EQ(img.height, 23);
        ASSERT_EQ(img.channels, 4);
        ASSERT_EQ(img.format, OIIO::TypeDesc::UINT8);
        std::set<uint32_t> colours;
        for (int r = 0; r < 23; ++r)
            for (int c = 0; c < 45; ++c) {
                const auto px = img.at(c, r);
                ASSERT_EQ(px, colourOf(d, d.at(c, 22 - r, k), o.background))
                    << "layer " << k << " pixel " << c << "," << r;
                if (px != o.background)
                    colours.insert(px[0] | px[1] << 8 | px[2] << 16 | px[3] << 24);
            }
        EXPECT_LE(colours.size(), 6u);
    }
}

TEST(GcvfWriter, LShapeKeepsItsHandednessAndBuildPlateAtLayerZero) {
    // An L in the xy plane, only in z = 0 (the build plate side): the foot runs along +x at
    // minimum y, the stem along +y at minimum x; a tiny dot marks the far corner in z = 1.
    DenseMaterials d;
    d.info.dims = {20, 12, 3};
    d.info.voxelSize = kJ750Voxel;
    d.info.materials = j750Materials();
    d.voxels.assign(20 * 12 * 3, 0);
    for (int x = 0; x < 20; ++x)
        d.voxels[size_t(x)] = 4; // foot: y = 0
    for (int y = 0; y < 12; ++y)
        d.voxels[size_t(y) * 20] = 4;     // stem: x = 0
    d.voxels[20 * 12 + 11 * 20 + 19] = 1; // z = 1, max x, max y
    TempDir tmp;
    GcvfOptions o;
    o.zip = false;
    exportVolume(d, tmp, "job", o);
    const RgbaImage l0 = readImage(tmp / "job/slice_0.png");
    const auto black = d.info.materials[3].rgba;
    for (int c = 0; c < 20; ++c)
        EXPECT_EQ(l0.at(c, 11), black) << "bottom row = min y";
    for (int r = 0; r < 12; ++r)
        EXPECT_EQ(l0.at(0, r), black) << "left column = min x";
    EXPECT_EQ(l0.at(19, 0), o.background);
    const RgbaImage l1 = readImage(tmp / "job/slice_1.png");
    EXPECT_EQ(l1.at(19, 0), d.info.materials[0].rgba) << "top right = max x, max y";
    // Short job: padded to 30 layers with empty ones on top.
    for (int k = 3; k < 30; ++k) {
        const RgbaImage e = readImage(tmp / ("job/slice_" + std::to_string(k) + ".png"));
        for (int r = 0; r < 12; ++r)
            for (int c = 0; c < 20; ++c)
                ASSERT_EQ(e.at(c, r), o.background);
    }
    EXPECT_FALSE(efs::exists(tmp / "job/slice_30.png"));
    EXPECT_EQ(xmlValue(fileBytes(tmp / "job/ConfigFile.xml"), "NumberOfSlices"), "30");
}

TEST(GcvfWriter, ResamplesOtherVoxelSizesByNearestNeighbour) {
    // 0.1 × 0.05 × 0.04 mm voxels → 0.0423 × 0.0847 × 0.027 mm (up in x and z, down in y).
    const DenseMaterials d = randomMaterials({13, 31, 17}, {0.1, 0.05, 0.04}, 12, 4);
    TempDir tmp;
    GcvfOptions o;
    o.zip = false;
    o.background = {0, 0, 0, 255};
    exportVolume(d, tmp, "job", o);
    const double tx = 25.4 / 600, ty = 25.4 / 300, tz = 0.027;
    const int W = int(std::lround(13 * 0.1 / tx)), H = int(std::lround(31 * 0.05 / ty)),
              L = int(std::lround(17 * 0.04 / tz));
    const std::string xml = fileBytes(tmp / "job/ConfigFile.xml");
    ASSERT_EQ(xmlValue(xml, "SliceWidth"), std::to_string(W));
    ASSERT_EQ(xmlValue(xml, "SliceHeight"), std::to_string(H));
    ASSERT_EQ(xmlValue(xml, "NumberOfSlices"), std::to_string(std::max(L, 30)));
    std::vector<uint64_t> counts(7, 0);
    for (int k = 0; k < L; ++k) {
        const int32_t sz = nearestSource(k, tz, 0.04, 17);
        const RgbaImage img = readImage(tmp / ("job/slice_" + std::to_string(k) + ".png"));
        ASSERT_EQ(img.width, W);
        ASSERT_EQ(img.height, H);
        for (int r = 0; r < H; ++r)
            for (int c = 0; c < W; ++c) {
                const uint8_t m =
                    d.at(nearestSource(c, tx, 0.1, 13), nearestSource(H - 1 - r, ty, 0.05, 31), sz);
                ++counts[m];
                ASSERT_EQ(img.at(c, r), colourOf(d, m, o.background))
                    << "layer " << k << " pixel " << c << "," << r;
            }
    }
    const nlohmann::json manifest = nlohmann::json::parse(fileBytes(tmp / "job/manifest.json"));
    for (size_t m = 1; m <= 6; ++m)
        EXPECT_EQ(manifest["materials"][m - 1]["voxel_count"].get<uint64_t>(), counts[m]);
    EXPECT_EQ(manifest["input"]["resampled"], nlohmann::json({true, true, true}));
}

TEST(GcvfWriter, FourteenMicronLayersRepeatEachSliceByItsThickness) {
    const DenseMaterials d = randomMaterials({9, 7, 40}, kJ750Voxel, 13);
    TempDir tmp;
    GcvfOptions o;
    o.layerUm = 14;
    exportVolume(d, tmp, "job.gcvf", o);
    const std::vector<ZipEntry> e = readZip(tmp / "job.gcvf");
    const int L = int(std::lround(40 * 27.0 / 14.0)); // 77 layers
    ASSERT_EQ(e.size(), size_t(L) + 2);
    ASSERT_EQ(e[size_t(L)].name, "ConfigFile.xml");
    EXPECT_EQ(xmlValue(e[size_t(L)].bytes, "SliceThicknessNanoMeter"), "14000");
    EXPECT_EQ(xmlValue(e[size_t(L)].bytes, "NumberOfSlices"), std::to_string(L));
    std::vector<int> repeats(40, 0);
    for (int k = 0; k < L; ++k) {
        const int32_t z = nearestSource(k, 0.014, 0.027, 40);
        ++repeats[size_t(z)];
        const efs::path png = tmp / "layer.png";
        ASSERT_EQ(e[size_t(k)].name, gcvfLayerFileName(k));
        std::ofstream(png, std::ios::binary) << e[size_t(k)].bytes;
        const RgbaImage img = readImage(png);
        for (int r = 0; r < 7; ++r)
            for (int c = 0; c < 9; ++c)
                ASSERT_EQ(img.at(c, r), colourOf(d, d.at(c, 6 - r, z), o.background))
                    << "layer " << k << " = slice " << z;
    }
    for (int z = 0; z < 40; ++z)
        EXPECT_TRUE(repeats[size_t(z)] == 1 || repeats[size_t(z)] == 2);
    EXPECT_GT(std::count(repeats.begin(), repeats.end(), 2), 30);
}

TEST(GcvfWriter, SameBytesForOneAndTwoThreads) {
    const DenseMaterials d = randomMaterials({31, 17, 37}, kJ750Voxel, 14);
    TempDir tmp;
    GcvfOptions o;
    exportVolume(d, tmp, "a.gcvf", o, 1);
    exportVolume(d, tmp, "b.gcvf", o, 2);
    EXPECT_TRUE(fileBytes(tmp / "a.gcvf") == fileBytes(tmp / "b.gcvf"));
    o.zip = false;
    exportVolume(d, tmp, "a", o, 1);
    exportVolume(d, tmp, "b", o, 2);
    EXPECT_TRUE(folderBytes(tmp / "a") == folderBytes(tmp / "b"));
}

TEST(GcvfWriter, TooManyMaterialsInALayerLeavesNoOutput) {
    DenseMaterials d = randomMaterials({16, 16, 31}, kJ750Voxel, 15);
    d.info.materials.push_back({"Support", {128, 128, 128, 255}});
    for (size_t p = 0; p < 7; ++p)
        d.voxels[20 * 256 + p] = uint8_t(p + 1); // 7 in slice 20
    TempDir tmp;
    for (const bool zip : {true, false}) {
        GcvfOptions o;
        o.zip = zip;
        try {
            exportVolume(d, tmp, zip ? "job.gcvf" : "job", o);
            ADD_FAILURE() << "export succeeded";
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find("input slice 20 (layer 20) uses 7 materials"),
                      std::string::npos)
                << e.what();
        }
        EXPECT_EQ(tmp.list(), std::vector<std::string>{"in"});
    }
}

TEST(GcvfWriter, StreamedSlicesMustAllArrive) {
    const DenseMaterials d = randomMaterials({8, 8, 31}, kJ750Voxel, 16);
    TempDir tmp;
    {
        GcvfWriter w((tmp / "job.gcvf").string(), d.info, GcvfOptions());
        for (int32_t z = 0; z < 30; ++z)
            w.writeSlice(z, d.slice(z));
        EXPECT_THROW(w.writeSlice(3, d.slice(3)), Error);
        EXPECT_THROW(w.finish(), Error);
    }
    EXPECT_TRUE(tmp.list().empty());
}

// A .gcvf is written as a stream: each layer enters the archive once the layers before it
// are in, so the archive grows while slices come and no staging folder exists; slices handed
// in any order give the same bytes. 14 µm layers repeat input slices and the short job gets
// padding layers, so repeated and padding entries are covered too; the folder form gives the
// oracle for every entry's bytes.
TEST(GcvfWriter, ArchiveIsWrittenAsTheSlicesComeInLayerOrder) {
    const DenseMaterials d = randomMaterials({21, 13, 12}, kJ750Voxel, 23, /*maxMaterial=*/6);
    TempDir tmp;
    GcvfOptions o;
    o.layerUm = 14.0; // 23 layers from 12 slices, padded to 30
    GcvfOptions folder = o;
    folder.zip = false;
    exportVolume(d, tmp, "folder", folder);
    exportVolume(d, tmp, "job.gcvf", o);
    const std::vector<ZipEntry> entries = readZip(tmp / "job.gcvf");
    ASSERT_EQ(entries.size(), 30u + 2u);
    for (size_t k = 0; k < 30; ++k)
        EXPECT_EQ(entries[k].name, gcvfLayerFileName(int32_t(k)));
    EXPECT_EQ(entries[30].name, "ConfigFile.xml");
    EXPECT_EQ(entries[31].name, "manifest.json");
    for (const ZipEntry& e : entries) {
        EXPECT_EQ(e.bytes, fileBytes(tmp / "folder" / e.name)) << e.name;
        EXPECT_EQ(e.method, ZIP_CM_STORE) << e.name;
    }
    // Slices in reverse order, and one at a time with the archive checked in between: its
    // file grows only once the first slice is in (the layers before a missing one wait), and
    // then by every layer that can go.
    const std::string expected = fileBytes(tmp / "job.gcvf");
    auto partial = [&] {
        uint64_t bytes = 0;
        int files = 0;
        for (const auto& e : efs::directory_iterator(tmp.path()))
            if (e.path().filename().string().find("reversed.gcvf") != std::string::npos) {
                ++files;
                if (e.is_regular_file())
                    bytes += uint64_t(e.file_size());
                else
                    ADD_FAILURE() << "a folder beside the output: " << e.path();
            }
        EXPECT_EQ(files, 1) << "one temporary archive and nothing else";
        return bytes;
    };
    {
        GcvfWriter w((tmp / "reversed.gcvf").string(), d.info, o);
        uint64_t before = partial();
        for (int32_t z = d.info.dims.z - 1; z >= 1; --z)
            w.writeSlice(z, d.slice(z));
        EXPECT_EQ(partial(), before) << "a layer was written before the layers under it";
        w.writeSlice(0, d.slice(0));
        const uint64_t written = partial();
        uint64_t layerBytes = 0;
        for (size_t k = 0; k < 23; ++k)
            layerBytes += entries[k].bytes.size();
        EXPECT_GE(written, before + layerBytes) << "the model layers are not in the archive yet";
        w.finish();
    }
    EXPECT_TRUE(fileBytes(tmp / "reversed.gcvf") == expected);
    EXPECT_EQ(tmp.list(), (std::vector<std::string>{"folder", "in", "job.gcvf", "reversed.gcvf"}));
}

TEST(GcvfWriter, RejectsImpossibleOptions) {
    const DenseMaterials d = randomMaterials({8, 8, 8}, kJ750Voxel, 17);
    GcvfOptions o;
    o.background = d.info.materials[2].rgba;
    EXPECT_THROW(planGcvf(d.info, o), UsageError);
    o = GcvfOptions();
    o.layerUm = 0;
    EXPECT_THROW(planGcvf(d.info, o), UsageError);
    o = GcvfOptions();
    o.dpiX = 0;
    EXPECT_THROW(planGcvf(d.info, o), UsageError);
    // Within the 0.5 % tolerance the J750 default voxel maps 1:1.
    const GcvfPlan p = planGcvf(d.info, GcvfOptions());
    EXPECT_FALSE(p.resampled.x || p.resampled.y || p.resampled.z);
    EXPECT_EQ(p.width, 8);
    EXPECT_EQ(p.layers, 30);
}

} // namespace
} // namespace test
} // namespace metamer
