// Printer descriptions in GrabCAD jobs: the default's names and colours are those of Stratasys'
// "Guide to Voxel Printing"; printers/*.json are valid (j750.json is the built-in default);
// ConfigFile.xml and manifest.json take names and colours from the description; the J5's
// description gives 300 × 300 dpi layers of 18.75 µm through the library's print().
#include "ConfigXml.h"
#include "ExportTestUtil.h"

#include <metamer/core/Error.h>
#include <metamer/export/GcvfWriter.h>
#include <metamer/halftone/Printer.h>
#include <metamer/io/Scene.h>
#include <metamer/io/TextureSampler.h>
#include <metamer/print/Print.h>
#include <metamer/voxelize/SceneObjects.h>

#include <nlohmann/json.hpp>

#include <regex>

namespace metamer {
namespace test {
namespace {

const std::string kPrinters = std::string(METAMER_SOURCE_DIR) + "/printers/";

TEST(PrinterJobs, DefaultNamesAndColoursAreTheVoxelPrintingGuides) {
    // Stratasys, "Guide to Voxel Printing": material names and reference RGB.
    const std::vector<std::pair<std::string, std::array<uint8_t, 3>>> guide = {
        {"VeroCY-V", {0, 137, 166}},      {"VeroMGT-V", {198, 0, 88}},
        {"VeroYL-V", {240, 197, 0}},      {"VeroBlack", {26, 26, 29}},
        {"VeroPureWht", {240, 240, 240}}, {"VeroClear", {227, 233, 253}}};
    const Printer p = defaultPrinter();
    ASSERT_EQ(p.materials.size(), guide.size());
    for (size_t i = 0; i < guide.size(); ++i) {
        EXPECT_EQ(p.materials[i].name, guide[i].first);
        const auto& c = p.materials[i].rgba;
        EXPECT_EQ((std::array<uint8_t, 3>{c[0], c[1], c[2]}), guide[i].second) << guide[i].first;
        EXPECT_EQ(c[3], 255) << guide[i].first << " is opaque in the layer images";
    }
}

TEST(PrinterJobs, RepositoryDescriptionsAreTheDefaultAndTheJ5) {
    // printers/j750.json is the built-in default, so the two cannot drift apart.
    EXPECT_EQ(readPrinter(kPrinters + "j750.json").toJson(), defaultPrinter().toJson());
    const Printer j5 = readPrinter(kPrinters + "j5.json");
    EXPECT_EQ(j5.name, "Stratasys J5");
    EXPECT_NEAR(j5.voxelSize.x, 25.4 / 300, 1e-6);
    EXPECT_NEAR(j5.voxelSize.y, 25.4 / 300, 1e-6);
    EXPECT_DOUBLE_EQ(j5.voxelSize.z, 0.01875);
    ASSERT_EQ(j5.layerModes.size(), 1u);
    EXPECT_DOUBLE_EQ(j5.layerModes[0].thicknessMm, 0.01875);
    for (size_t i = 0; i < j5.materials.size(); ++i)
        EXPECT_EQ(j5.materials[i].name, defaultPrinter().materials[i].name);
}

TEST(PrinterJobs, JobGeometryComesFromTheDescription) {
    const GcvfOptions j750 = gcvfOptionsFor(defaultPrinter());
    const GcvfOptions defaults;
    EXPECT_EQ(j750.dpiX, defaults.dpiX);
    EXPECT_EQ(j750.dpiY, defaults.dpiY);
    EXPECT_EQ(j750.layerUm, defaults.layerUm); // exactly: 0.027 mm is 27000 nm
    EXPECT_EQ(gcvfOptionsFor(defaultPrinter(), 14).layerUm, 14.0);
    const GcvfOptions j5 = gcvfOptionsFor(readPrinter(kPrinters + "j5.json"));
    EXPECT_EQ(j5.dpiX, 300);
    EXPECT_EQ(j5.dpiY, 300);
    EXPECT_EQ(j5.layerUm, 18.75);
    try {
        gcvfOptionsFor(defaultPrinter(), 18.75);
        FAIL() << "the J750 has no 18.75 µm mode";
    } catch (const UsageError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("Stratasys J750"), std::string::npos) << what;
        EXPECT_NE(what.find("27 µm (high-mix), 14 µm (high-quality)"), std::string::npos) << what;
        EXPECT_EQ(what.find("--"), std::string::npos) << "a library error names no flag: " << what;
    }
    EXPECT_EQ(defaultPrinter().layerMode(0.014)->name, "high-quality");
    EXPECT_EQ(defaultPrinter().layerMode(0.015), nullptr);
}

/// A box of 2.54 × 1.27 × 0.75 mm (30 × 15 × 40 voxels of the J5) of raw tones C, M, Y 0.4,
/// 0.3, 0.2 and γ 0.5 (so cyan, magenta, yellow, white and clear voxels), printed
/// by the library's print() into a job folder with printer p and its job geometry.
void printBox(const TempDir& tmp, const Printer& p) {
    std::ofstream(tmp / "box.obj") << "v 0 0 0\nv 2.54 0 0\nv 2.54 1.27 0\nv 0 1.27 0\n"
                                      "v 0 0 0.75\nv 2.54 0 0.75\nv 2.54 1.27 0.75\nv 0 1.27 0.75\n"
                                      "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\n"
                                      "f 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
    std::ofstream(tmp / "scene.json")
        << "{\"objects\": [{\"mesh\": \"box.obj\", \"cmykg\": [0.4, 0.3, 0.2, 0, 0.5]}]}";
    SceneOverrides overrides;
    overrides.voxel = p.voxelSize;
    LoadedScene loaded = loadScene(readScene((tmp / "scene.json").string()), overrides);
    PrintSettings settings;
    settings.printer = p;
    settings.voxelize.voxelSize = loaded.voxel;
    settings.gcvf = gcvfOptionsFor(p);
    settings.gcvf.zip = false;
    TextureSampler textures;
    print(loaded.objects, settings, textures, (tmp / "job").string(), "test");
}

TEST(PrinterJobs, TheJ5DescriptionGives300DpiLayersOf18_75Microns) {
    TempDir tmp;
    printBox(tmp, readPrinter(kPrinters + "j5.json"));
    const std::string xml = fileBytes(tmp / "job/ConfigFile.xml");
    EXPECT_EQ(configGeometry(xml), j5BoxGeometry());
    const RgbaImage first = readImage(tmp / "job/slice_0.png");
    EXPECT_EQ(first.width, 30);
    EXPECT_EQ(first.height, 15);
    EXPECT_TRUE(efs::exists(tmp / "job/slice_39.png"));
    EXPECT_FALSE(efs::exists(tmp / "job/slice_40.png"));
    const nlohmann::json manifest = nlohmann::json::parse(fileBytes(tmp / "job/manifest.json"));
    EXPECT_EQ(manifest["dpi"], nlohmann::json({300, 300}));
    EXPECT_EQ(manifest["input"]["resampled"], nlohmann::json({false, false, false}));
}

TEST(PrinterJobs, ConfigFileAndManifestTakeNamesAndColoursFromTheDescription) {
    Printer p = readPrinter(kPrinters + "j5.json");
    const std::vector<std::pair<std::string, std::array<uint8_t, 4>>> own = {
        {"Cyan & <Co>", {1, 2, 3, 255}}, {"M", {4, 5, 6, 255}},    {"Y", {7, 8, 9, 255}},
        {"K", {10, 11, 12, 255}},        {"W", {13, 14, 15, 255}}, {"T", {16, 17, 18, 200}}};
    for (size_t i = 0; i < own.size(); ++i) {
        p.materials[i].name = own[i].first;
        p.materials[i].rgba = own[i].second;
    }
    TempDir tmp;
    printBox(tmp, p);
    const std::string xml = fileBytes(tmp / "job/ConfigFile.xml");
    const nlohmann::json manifest = nlohmann::json::parse(fileBytes(tmp / "job/manifest.json"));
    ASSERT_EQ(manifest["materials"].size(), own.size());
    std::vector<std::string> names, colours;
    std::map<std::array<uint8_t, 4>, uint64_t> pixels;
    for (int k = 0; k < 40; ++k) {
        const RgbaImage img = readImage(tmp / ("job/slice_" + std::to_string(k) + ".png"));
        for (int r = 0; r < img.height; ++r)
            for (int c = 0; c < img.width; ++c)
                ++pixels[img.at(c, r)];
    }
    for (size_t i = 0; i < own.size(); ++i) {
        const auto& m = manifest["materials"][i];
        EXPECT_EQ(m["name"], own[i].first);
        const auto& c = own[i].second;
        EXPECT_EQ(m["rgba"], nlohmann::json({c[0], c[1], c[2], c[3]}));
        const uint64_t count = m["voxel_count"].get<uint64_t>();
        EXPECT_EQ(pixels[c], count) << own[i].first << ": its colour in the layers";
        if (!count) continue;
        std::string escaped = std::regex_replace(own[i].first, std::regex("&"), "&amp;");
        escaped = std::regex_replace(escaped, std::regex("<"), "&lt;");
        escaped = std::regex_replace(escaped, std::regex(">"), "&gt;");
        names.push_back(escaped);
        colours.push_back(std::to_string(c[0]) + " " + std::to_string(c[1]) + " " +
                          std::to_string(c[2]) + " " + std::to_string(c[3]));
    }
    EXPECT_GE(names.size(), 4u) << "the box's tones need C, M, Y, W and T";
    EXPECT_EQ(names.front(), "Cyan &amp; &lt;Co&gt;");
    EXPECT_EQ(xmlValues(xml, "Name"), names);
    EXPECT_EQ(xmlValues(xml, "RGBA"), colours); // (BackGroundMaterialRGBA is not <RGBA>)
}

} // namespace
} // namespace test
} // namespace metamer
