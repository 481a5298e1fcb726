// The proof of a finished GrabCAD job (docs/proof.md, "Jobs"): a job written by the exporter
// reads back as the material volume it came from (every voxel), renders the same proof, and
// bad jobs (not a job, truncated, an unknown colour, an unknown material) fail naming the file
// with no PNG. Also the point sampling of a volume over the voxel budget, against brute force.
#include "../cli/CliTestUtil.h"

#include <metamer/color/VirtualPrinter.h>
#include <metamer/export/GcvfReader.h>
#include <metamer/export/GcvfWriter.h>
#include <metamer/export/MaterialStack.h>
#include <metamer/halftone/Printer.h>
#include <metamer/proof/Proof.h>

#include <OpenImageIO/imageio.h>

namespace metamer {
namespace test {
namespace {

constexpr int kW = 14, kH = 9, kD = 12;

/// The material of voxel (x, y, z) of the test volume: a few materials in a pattern without
/// symmetry (so a flip of an axis would show), empty corners.
uint8_t testMaterial(int x, int y, int z) {
    if (x + y < 2 || (x > 10 && y > 6)) return 0;
    const uint32_t h = uint32_t(x * 73856093) ^ uint32_t(y * 19349663) ^ uint32_t(z * 83492791);
    const uint8_t pick[8] = {5, 5, 5, 1, 2, 3, 6, 4}; // J750: 1 C 2 M 3 Y 4 K 5 W 6 clear
    return pick[(h >> 7) % 8];
}

std::vector<MaterialInfo> j750Materials() {
    std::vector<MaterialInfo> m;
    for (const auto& p : defaultPrinter().materials)
        m.push_back({p.name, p.rgba});
    return m;
}

/// A material.vdb at the printer's own pitch (600 × 300 dpi, 27 µm), so a job maps it 1:1.
void writeVolume(const fs::path& path) {
    MaterialVolumeInfo info;
    info.dims = {kW, kH, kD};
    info.voxelSize = {25.4 / 600.0, 25.4 / 300.0, 27000.0 / 1e6};
    info.originMm = {1.0, -2.0, 0.5};
    info.materials = j750Materials();
    MaterialSliceWriter w(path.string(), info, "test");
    std::vector<uint8_t> slice(size_t(kW * kH));
    for (int z = 0; z < kD; ++z) {
        for (int y = 0; y < kH; ++y)
            for (int x = 0; x < kW; ++x)
                slice[size_t(y * kW + x)] = testMaterial(x, y, z);
        w.writeSlice(z, slice.data());
    }
    w.finish();
}

void writeJob(const fs::path& volume, const fs::path& job, bool zip) {
    GcvfOptions o;
    o.zip = zip;
    exportGcvf(MaterialSliceReader(volume.string()), job.string(), o);
}

ProofSettings tinySettings() {
    ProofSettings s;
    s.width = 12;
    s.height = 10;
    s.samplesPerPixel = 6;
    s.view = ProofView::Iso;
    return s;
}

TEST(ProofJob, AJobReadsBackAsItsVolumeAndProofsTheSame) {
    CliSandbox box;
    writeVolume(box.path("m.vdb"));
    writeJob(box.path("m.vdb"), box.path("job.gcvf"), true);
    writeJob(box.path("m.vdb"), box.path("job"), false);
    for (const char* name : {"job.gcvf", "job"}) {
        SCOPED_TRACE(name);
        ASSERT_TRUE(isGcvfJobPath(box.path(name).string()));
        const GcvfReader job(box.path(name).string());
        EXPECT_EQ(job.info().dims, glm::ivec3(kW, kH, kD)); // the 18 padding layers dropped
        EXPECT_EQ(job.layerCount(), 30);
        EXPECT_EQ(job.info().voxelSize, glm::dvec3(25.4 / 600.0, 25.4 / 300.0, 0.027));
        EXPECT_EQ(job.info().originMm, glm::dvec3(1.0, -2.0, 0.5));
        ASSERT_EQ(job.info().materials.size(), 6u);
        EXPECT_EQ(job.info().materials[0].name, defaultPrinter().materials[0].name);
        std::vector<uint8_t> layer(size_t(kW * kH));
        int differences = 0;
        for (int z = 0; z < kD; ++z) {
            job.readLayer(z, layer.data());
            for (int y = 0; y < kH; ++y)
                for (int x = 0; x < kW; ++x)
                    differences += layer[size_t(y * kW + x)] != testMaterial(x, y, z);
        }
        EXPECT_EQ(differences, 0);
    }
    const ProofOptics optics = proofOptics(virtualPrinterPreset("j750-synthetic"));
    OpticalReadInfo vdbInfo, jobInfo;
    const OpticalVolume a =
        readOpticalVolume(box.path("m.vdb").string(), nullptr, optics, 1ull << 30, &vdbInfo);
    const OpticalVolume b =
        readOpticalVolume(box.path("job.gcvf").string(), nullptr, optics, 1ull << 30, &jobInfo);
    EXPECT_FALSE(vdbInfo.job);
    EXPECT_TRUE(jobInfo.job);
    EXPECT_EQ(jobInfo.stride, glm::ivec3(1));
    ASSERT_EQ(a.dims, b.dims);
    EXPECT_TRUE(a.voxels == b.voxels);
    EXPECT_NEAR(a.voxelSize.x, b.voxelSize.x, 1e-12);
    EXPECT_NEAR(a.voxelSize.y, b.voxelSize.y, 1e-12);
    EXPECT_NEAR(a.voxelSize.z, b.voxelSize.z, 1e-12);
    EXPECT_NEAR(glm::length(a.originMm - b.originMm), 0.0, 1e-12);
    // The proofs, same seed: equal within float rounding of the camera (the voxel sizes may
    // differ in the last bit, one stored as metadata, the other from the dpi).
    const ProofImage pa = renderProof(a, tinySettings()), pb = renderProof(b, tinySettings());
    ASSERT_EQ(pa.linearRgb.size(), pb.linearRgb.size());
    double worst = 0.0;
    for (size_t i = 0; i < pa.linearRgb.size(); ++i)
        worst = std::max(worst, double(std::fabs(pa.linearRgb[i] - pb.linearRgb[i])));
    EXPECT_LT(worst, 1e-4);
    EXPECT_GT(pa.meanStandardError, 0.0);
}

TEST(ProofJob, AJobWithoutItsManifestIsReadFromConfigFileXml) {
    // What another tool's job has: ConfigFile.xml and the layers. Its materials are the ones
    // listed (those with voxels), its layers all of them, padding included.
    CliSandbox box;
    writeVolume(box.path("m.vdb"));
    writeJob(box.path("m.vdb"), box.path("job"), false);
    fs::remove(box.path("job") / "manifest.json");
    ASSERT_TRUE(isGcvfJobPath(box.path("job").string()));
    const GcvfReader job(box.path("job").string());
    EXPECT_EQ(job.info().dims, glm::ivec3(kW, kH, 30));
    EXPECT_EQ(job.info().voxelSize, glm::dvec3(25.4 / 600.0, 25.4 / 300.0, 0.027));
    const auto all = j750Materials();
    ASSERT_EQ(job.info().materials.size(), all.size()); // the pattern uses all six
    for (size_t i = 0; i < all.size(); ++i) {
        EXPECT_EQ(job.info().materials[i].name, all[i].name);
        EXPECT_EQ(job.info().materials[i].rgba, all[i].rgba);
    }
    std::vector<uint8_t> layer(size_t(kW * kH));
    int differences = 0;
    for (int z = 0; z < 30; ++z) {
        job.readLayer(z, layer.data());
        for (int y = 0; y < kH; ++y)
            for (int x = 0; x < kW; ++x)
                differences += layer[size_t(y * kW + x)] != (z < kD ? testMaterial(x, y, z) : 0);
    }
    EXPECT_EQ(differences, 0);
}

TEST(ProofJob, OverTheBudgetTheVolumeIsPointSampled) {
    CliSandbox box;
    writeVolume(box.path("m.vdb"));
    writeJob(box.path("m.vdb"), box.path("job.gcvf"), true);
    const ProofOptics optics = proofOptics(virtualPrinterPreset("j750-synthetic"));
    const OpticalVolume full = readOpticalVolume(box.path("m.vdb").string(), nullptr, optics);
    OpticalReadInfo info;
    const uint64_t budget = 200; // of 14 · 9 · 12 = 1512
    const OpticalVolume coarse =
        readOpticalVolume(box.path("job.gcvf").string(), nullptr, optics, budget, &info);
    EXPECT_LE(coarse.voxels.size(), budget);
    EXPECT_GT(info.stride.x * info.stride.y * info.stride.z, 1);
    // The common pitch thins the finest axes first: z (27 µm) at least as much as y (85 µm).
    EXPECT_GE(info.stride.z, info.stride.y);
    for (int a = 0; a < 3; ++a) {
        EXPECT_EQ(coarse.dims[a], (full.dims[a] + info.stride[a] - 1) / info.stride[a]);
        EXPECT_NEAR(coarse.voxelSize[a], full.voxelSize[a] * info.stride[a], 1e-12);
    }
    int differences = 0;
    for (int z = 0; z < coarse.dims.z; ++z)
        for (int y = 0; y < coarse.dims.y; ++y)
            for (int x = 0; x < coarse.dims.x; ++x) {
                const glm::ivec3 f(
                    std::min(full.dims.x - 1, x * info.stride.x + info.stride.x / 2),
                    std::min(full.dims.y - 1, y * info.stride.y + info.stride.y / 2),
                    std::min(full.dims.z - 1, z * info.stride.z + info.stride.z / 2));
                differences += coarse.at({x, y, z}) != full.at(f);
            }
    EXPECT_EQ(differences, 0);
}

/// Rewrites pixel (0, 0) of a job folder's layer with a colour no material has.
void paintStrangePixel(const fs::path& layer) {
    auto in = OIIO::ImageInput::open(layer.string());
    ASSERT_TRUE(in);
    const OIIO::ImageSpec spec = in->spec();
    std::vector<uint8_t> rgba(size_t(spec.width) * size_t(spec.height) * 4);
    ASSERT_TRUE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::UINT8, rgba.data()));
    in->close();
    rgba[0] = 1, rgba[1] = 2, rgba[2] = 3, rgba[3] = 255;
    auto out = OIIO::ImageOutput::create(layer.string());
    ASSERT_TRUE(out && out->open(layer.string(), OIIO::ImageSpec(spec.width, spec.height, 4,
                                                                 OIIO::TypeDesc::UINT8)));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, rgba.data()) && out->close());
}

TEST(ProofJob, CliProofsJobsAsTheirVolumeAndRefusesBadJobs) {
    CliSandbox box;
    writeVolume(box.path("m.vdb"));
    writeJob(box.path("m.vdb"), box.path("job.gcvf"), true);
    writeJob(box.path("m.vdb"), box.path("job"), false);
    writeJob(box.path("m.vdb"), box.path("strange"), false);
    paintStrangePixel(box.path("strange") / "slice_3.png");
    writeJob(box.path("m.vdb"), box.path("renamed"), false);
    {
        std::string m = box.read("renamed/manifest.json");
        const std::string from = "\"" + defaultPrinter().materials[1].name + "\"";
        ASSERT_NE(m.find(from), std::string::npos);
        m.replace(m.find(from), from.size(), "\"VeroMystery\"");
        box.write("renamed/manifest.json", m);
    }
    const std::string zip = box.read("job.gcvf");
    box.write("truncated.gcvf", zip.substr(0, zip.size() / 2));
    box.write("text.gcvf", "not a zip at all");
    fs::create_directories(box.path("empty"));
    box.write("empty/ConfigFile.xml", "<GCVF></GCVF>\n");

    const std::vector<std::string> common = {"--resolution", "12x10", "--spp", "6",
                                             "--view",       "iso"};
    auto cmd = [&](std::vector<std::string> head) {
        head.insert(head.end(), common.begin(), common.end());
        return head;
    };
    const auto good = box.runAll({cmd({"proof", "job.gcvf", "-o", "a.png", "--report", "r.json"}),
                                  cmd({"proof", "job", "-o", "b.png"}),
                                  cmd({"proof", "job/", "-o", "c.png", "--threads", "1"}),
                                  cmd({"proof", "m.vdb", "-o", "v.png"})});
    for (const auto& r : good)
        ASSERT_EQ(r.exitCode, 0) << r.describe();
    EXPECT_TRUE(box.read("a.png") == box.read("b.png")) << "the .gcvf and its folder differ";
    EXPECT_TRUE(box.read("a.png") == box.read("c.png")) << "--threads 1 differs";
    EXPECT_TRUE(box.read("a.png") == box.read("v.png")) << "the job and its material.vdb differ";
    const auto report = nlohmann::json::parse(box.read("r.json"));
    EXPECT_EQ(report["counts"]["paths"].get<uint64_t>(), 12u * 10u * 6u);
    // The library call a print makes on its finished job: the tool's bytes.
    ProofSettings settings = tinySettings();
    const ProofFileResult lib =
        proofToPng(box.path("job.gcvf").string(), box.path("lib.png").string(), nullptr,
                   proofOptics(virtualPrinterPreset("j750-synthetic")), settings);
    EXPECT_TRUE(box.read("lib.png") == box.read("a.png"));
    EXPECT_TRUE(lib.read.job);
    EXPECT_EQ(lib.image.paths, 12u * 10u * 6u);

    expectRefusals(
        box,
        {
            {cmd({"proof", "truncated.gcvf", "-o", "bad.png"}), 1, {"truncated.gcvf", "truncated"}},
            {cmd({"proof", "text.gcvf", "-o", "bad.png"}),
             1,
             {"text.gcvf", "not a readable .gcvf"}},
            {cmd({"proof", "missing.gcvf", "-o", "bad.png"}), 1, {"missing.gcvf"}},
            {cmd({"proof", "empty", "-o", "bad.png"}), 1, {"empty", "ConfigFile.xml"}},
            {cmd({"proof", "strange", "-o", "bad.png"}),
             1,
             {"strange", "slice_3.png", "(1, 2, 3, 255)"}},
            {cmd({"proof", "renamed", "-o", "bad.png"}), 1, {"renamed", "VeroMystery"}},
        });
}

} // namespace
} // namespace test
} // namespace metamer
