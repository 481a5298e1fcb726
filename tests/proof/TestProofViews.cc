// Turntables and progressive rendering (docs/proof.md): which face each turntable frame sees,
// the frames' names, the progressive stopping rule (every pixel that stops early reached the
// target, the others took the most samples) and the same bytes for any thread count.
#include "../cli/CliTestUtil.h"

#include <metamer/color/VirtualPrinter.h>
#include <metamer/core/Error.h>
#include <metamer/export/MaterialStack.h>
#include <metamer/halftone/Printer.h>
#include <metamer/proof/Proof.h>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

namespace metamer {
namespace test {
namespace {

/// An 8 × 8 × 6 block of 0.25 mm voxels: white for x < 4, black for x ≥ 4.
OpticalVolume halfAndHalf() {
    const ProofOptics optics = proofOptics(virtualPrinterPreset("j750-synthetic"));
    OpticalVolume v;
    v.dims = {8, 8, 6};
    v.voxelSize = glm::dvec3(0.25);
    v.media.assign(optics.media.begin(), optics.media.end());
    v.refractiveIndex = optics.refractiveIndex;
    v.voxels.resize(8 * 8 * 6);
    for (int z = 0; z < 6; ++z)
        for (int y = 0; y < 8; ++y)
            for (int x = 0; x < 8; ++x)
                v.voxels[size_t((z * 8 + y) * 8 + x)] =
                    uint8_t(1 + (x < 4 ? kOpticalWhite : kOpticalBlack));
    return v;
}

/// Mean luminance of a rectangle of pixels [x0, x1) × [y0, y1).
double meanY(const ProofImage& img, int x0, int x1, int y0, int y1) {
    double sum = 0.0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const size_t i = size_t(y * img.width + x);
            sum += proofcolor::linearSrgbToXyz(glm::dvec3(img.linearRgb[3 * i],
                                                          img.linearRgb[3 * i + 1],
                                                          img.linearRgb[3 * i + 2]))
                       .y;
        }
    return sum / double((x1 - x0) * (y1 - y0));
}

TEST(ProofTurntable, NamesItsFrames) {
    EXPECT_EQ(turntablePaths("out/p.png", 3),
              (std::vector<std::string>{"out/p-000.png", "out/p-001.png", "out/p-002.png"}));
    EXPECT_EQ(turntablePaths("a.b/p", 1), std::vector<std::string>{"a.b/p-000"});
    EXPECT_EQ(turntablePaths("p.png", 360).back(), "p-359.png");
    EXPECT_THROW(turntablePaths("p.png", 0), UsageError);
    EXPECT_THROW(turntablePaths("p.png", 361), UsageError);
}

TEST(ProofTurntable, EachFrameSeesTheFaceTurnedToIt) {
    ProofSettings s;
    s.width = s.height = 16;
    s.samplesPerPixel = 31;
    s.view = ProofView::Front; // frame 0 looks along +y, +x to the right
    const OpticalVolume v = halfAndHalf();
    std::vector<ProofImage> frames;
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        frames = renderTurntable(v, s, 4);
    }
    ASSERT_EQ(frames.size(), 4u);
    // The part covers the middle of every frame (the framing fits it at any azimuth: its
    // 2.83 mm diagonal, plus the margin, across 16 pixels).
    const int a = 6, b = 10;
    // 0°: white on the left (−x), black on the right (+x); 180°: mirrored. (The black side
    // is not black: light scattered in the white half crosses the boundary.)
    const double left0 = meanY(frames[0], a, 8, a, b), right0 = meanY(frames[0], 8, b, a, b);
    const double left2 = meanY(frames[2], a, 8, a, b), right2 = meanY(frames[2], 8, b, a, b);
    EXPECT_GT(left0, 0.4);
    EXPECT_LT(right0, 0.4 * left0);
    EXPECT_GT(right2, 0.4);
    EXPECT_LT(left2, 0.4 * right2);
    // 90° (counter-clockwise from above): looking along −x at the black face; 270°: the white.
    const double face1 = meanY(frames[1], a, b, a, b), face3 = meanY(frames[3], a, b, a, b);
    EXPECT_GT(face3, 0.4);
    EXPECT_LT(face1, 0.3 * face3);
    // The same bytes with two threads.
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    const std::vector<ProofImage> again = renderTurntable(v, s, 4);
    for (size_t i = 0; i < 4; ++i)
        EXPECT_TRUE(again[i].rgba8() == frames[i].rgba8()) << "frame " << i;
}

TEST(ProofProgressive, StopsEachPixelByItsOwnNoise) {
    const OpticalVolume v = halfAndHalf();
    ProofSettings s;
    s.width = s.height = 12;
    s.samplesPerPixel = 16;
    s.view = ProofView::Iso;
    const ProofImage fixed = renderProof(v, s);
    // A target every pixel meets at once: every pixel stops after the 4 passes it must take
    // (and the most is rounded down to whole passes: 70 → 64).
    ProofSettings loose = s;
    loose.targetNoise = 1e6;
    loose.maxSamplesPerPixel = 70;
    const ProofImage same = renderProof(v, loose);
    EXPECT_EQ(same.paths, 144u * 64u);
    EXPECT_EQ(same.maxSamplesTaken, 64);
    EXPECT_DOUBLE_EQ(same.convergedFraction, 1.0);
    loose.maxSamplesPerPixel = 32; // two passes: the most
    EXPECT_EQ(renderProof(v, loose).paths, 144u * 32u);

    ProofSettings tight = s;
    tight.targetNoise = 0.05;
    tight.maxSamplesPerPixel = 256;
    ProofImage refined;
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        refined = renderProof(v, tight);
    }
    EXPECT_GT(refined.meanSamplesPerPixel, 16.0);
    EXPECT_LE(refined.maxSamplesTaken, 256);
    EXPECT_LT(refined.meanStandardError, fixed.meanStandardError);
    // Brute force over the pixels: one that reached the target is counted as converged, and
    // a pixel above the target must have taken the most samples (which only the count shows:
    // so the pixels above the target are at most those the fraction leaves).
    int above = 0;
    for (int i = 0; i < 144; ++i) {
        const double y =
            proofcolor::linearSrgbToXyz(glm::dvec3(refined.linearRgb[3 * size_t(i)],
                                                   refined.linearRgb[3 * size_t(i) + 1],
                                                   refined.linearRgb[3 * size_t(i) + 2]))
                .y;
        // Y from the float image, so allow float rounding of the relative error.
        above += refined.standardError[size_t(i)] / std::max(y, 0.05) > 0.05 * (1 + 1e-4);
    }
    EXPECT_EQ(above, int(std::lround((1.0 - refined.convergedFraction) * 144)));
    if (above > 0) {
        EXPECT_EQ(refined.maxSamplesTaken, 256);
    } else {
        EXPECT_LE(refined.maxRelativeError, 0.05);
    }
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    const ProofImage again = renderProof(v, tight);
    EXPECT_TRUE(again.rgba8() == refined.rgba8());
    EXPECT_EQ(again.paths, refined.paths);
    ProofSettings bad = tight;
    bad.maxSamplesPerPixel = 31; // below two passes
    EXPECT_THROW(renderProof(v, bad), UsageError);
    bad = tight;
    bad.targetNoise = -1;
    EXPECT_THROW(renderProof(v, bad), UsageError);
}

/// Writes a float RGB image (an environment map) with OIIO; the format from the extension.
void writeMap(const fs::path& path, int w, int h, const std::vector<float>& rgb) {
    auto out = OIIO::ImageOutput::create(path.string());
    ASSERT_TRUE(out);
    ASSERT_TRUE(out->open(path.string(), OIIO::ImageSpec(w, h, 3, OIIO::TypeDesc::FLOAT)));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, rgb.data()));
    ASSERT_TRUE(out->close());
}

TEST(ProofEnvironment, BackgroundShowsTheMapInTheViewsDirection) {
    // 5 × 3 pixels, each its own colour: +y is column 1 (u = 0.25), −x column 0 (u = 0 or 1),
    // the horizon row 1, the nadir row 2. (At the nadir every column is the same direction:
    // the last row is one colour, as the pole of any real map is.)
    CliSandbox box;
    std::vector<float> rgb;
    for (int i = 0; i < 15; ++i)
        for (int c = 0; c < 3; ++c)
            rgb.push_back(0.05f * float(i < 10 ? i : 12) + 0.3f * float(c) + 0.01f);
    writeMap(box.path("sky.exr"), 5, 3, rgb);
    ProofSettings s;
    s.width = 8; // twice as wide as high: the corner pixels lie well outside the part
    s.height = 4;
    s.samplesPerPixel = 31; // one sample per band: a flat background is exact
    s.light = ProofLight::Environment;
    s.environment =
        std::make_shared<EnvironmentMap>(readEnvironmentMap(box.path("sky.exr").string()));
    const OpticalVolume v = halfAndHalf();
    const std::pair<ProofView, int> cases[] = {
        {ProofView::Front, 1 * 5 + 1}, {ProofView::Side, 1 * 5 + 0}, {ProofView::Top, 2 * 5 + 2}};
    for (const auto& [view, pixel] : cases) {
        s.view = view;
        const ProofImage img = renderProof(v, s);
        // The top left pixel lies outside the part.
        for (int c = 0; c < 3; ++c)
            EXPECT_NEAR(img.linearRgb[size_t(c)], rgb[size_t(3 * pixel + c)], 1e-5)
                << "view " << int(view) << " channel " << c;
    }
}

TEST(ProofEnvironment, AWhiteFurnaceRendersOne) {
    // A non-absorbing part in a uniform environment of radiance 1 is in equilibrium with it:
    // every pixel is 1 (up to the paths cut at the bounce limit, set high here).
    CliSandbox box;
    writeMap(box.path("white.hdr"), 4, 2, std::vector<float>(24, 1.0f));
    OpticalVolume v = halfAndHalf();
    ProofMedium clearWhite;
    clearWhite.name = "non-absorbing";
    clearWhite.sigmaA.fill(0.0);
    clearWhite.sigmaS.fill(3.0);
    v.media = {clearWhite};
    for (uint8_t& m : v.voxels)
        m = 1;
    ProofSettings s;
    s.width = s.height = 6;
    s.samplesPerPixel = 62;
    s.maxBounces = 200;
    s.view = ProofView::Iso;
    s.light = ProofLight::Environment;
    s.environment =
        std::make_shared<EnvironmentMap>(readEnvironmentMap(box.path("white.hdr").string()));
    const ProofImage img = renderProof(v, s);
    double sum = 0.0;
    for (const float c : img.linearRgb)
        sum += c;
    const double mean = sum / double(img.linearRgb.size());
    EXPECT_NEAR(mean, 1.0, 0.01);
    EXPECT_EQ(img.truncated, 0u);
    EXPECT_THROW(readEnvironmentMap(box.path("missing.hdr").string()), InputError);
    box.write("text.exr", "not an image");
    EXPECT_THROW(readEnvironmentMap(box.path("text.exr").string()), InputError);
}

/// A 6 × 6 × 4 block of white in a material.vdb, 0.25 mm voxels.
void writeBlock(const fs::path& path) {
    MaterialVolumeInfo info;
    info.dims = {6, 6, 4};
    info.voxelSize = glm::dvec3(0.25);
    for (const auto& p : defaultPrinter().materials)
        info.materials.push_back({p.name, p.rgba});
    MaterialSliceWriter w(path.string(), info, "test");
    const std::vector<uint8_t> slice(36, 5); // J750: 5 = white
    for (int z = 0; z < 4; ++z)
        w.writeSlice(z, slice.data());
    w.finish();
}

TEST(ProofCli, TurntableAndNoise) {
    CliSandbox box;
    writeBlock(box.path("m.vdb"));
    const std::vector<std::string> small = {"--resolution", "8x8", "--spp", "4"};
    auto cmd = [&](std::vector<std::string> head) {
        head.insert(head.end(), small.begin(), small.end());
        return head;
    };
    const auto r = box.runAll(
        {cmd({"proof", "m.vdb", "-o", "t.png", "--turntable", "3", "--report", "t.json"}),
         cmd({"proof", "m.vdb", "-o", "u.png", "--turntable", "3", "--threads", "1"}),
         cmd({"proof", "m.vdb", "-o", "n.png", "--noise", "0.05", "--max-spp", "64", "--report",
              "n.json"}),
         cmd({"proof", "m.vdb", "-o", "o.png", "--noise", "0.05", "--max-spp", "64", "--threads",
              "1"})});
    for (const auto& x : r)
        ASSERT_EQ(x.exitCode, 0) << x.describe();
    EXPECT_FALSE(fs::exists(box.path("t.png")));
    for (const char* f : {"-000.png", "-001.png", "-002.png"})
        EXPECT_TRUE(box.read(std::string("t") + f) == box.read(std::string("u") + f)) << f;
    EXPECT_FALSE(box.read("t-000.png") == box.read("t-001.png"));
    const auto t = nlohmann::json::parse(box.read("t.json"));
    EXPECT_EQ(t["counts"]["frames"].get<int>(), 3);
    EXPECT_EQ(t["counts"]["paths"].get<uint64_t>(), 3u * 8u * 8u * 4u);
    EXPECT_TRUE(box.read("n.png") == box.read("o.png"));
    const auto n = nlohmann::json::parse(box.read("n.json"));
    EXPECT_DOUBLE_EQ(n["values"]["noise_target"].get<double>(), 0.05);
    EXPECT_GT(n["values"]["samples_per_pixel_mean"].get<double>(), 4.0);
    EXPECT_LE(n["counts"]["samples_per_pixel_max"].get<int>(), 64);
    EXPECT_GE(n["values"]["noise_converged_fraction"].get<double>(), 0.0);
    EXPECT_LE(n["values"]["noise_converged_fraction"].get<double>(), 1.0);
    EXPECT_TRUE(contains(r[2].err, "refined to relative noise")) << r[2].err;

    writeMap(box.path("sky.hdr"), 4, 2, std::vector<float>(24, 0.5f));
    const auto env = box.run(cmd({"proof", "m.vdb", "-o", "e.png", "--light", "env:sky.hdr"}));
    EXPECT_EQ(env.exitCode, 0) << env.describe();
    box.write("text.hdr", "not an image");
    const auto before = box.files();
    const auto badMaps =
        box.runAll({cmd({"proof", "m.vdb", "-o", "b.png", "--light", "env:nothere.hdr"}),
                    cmd({"proof", "m.vdb", "-o", "b.png", "--light", "env:text.hdr"})});
    for (const auto& [result, file] :
         {std::pair{badMaps[0], "nothere.hdr"}, std::pair{badMaps[1], "text.hdr"}}) {
        EXPECT_EQ(result.exitCode, 1) << result.describe();
        EXPECT_TRUE(contains(result.err, file)) << result.err;
    }
    const auto bad =
        box.runAll({cmd({"proof", "m.vdb", "-o", "b.png", "--turntable", "0"}),
                    cmd({"proof", "m.vdb", "-o", "b.png", "--noise", "0"}),
                    cmd({"proof", "m.vdb", "-o", "b.png", "--max-spp", "9"}),
                    cmd({"proof", "m.vdb", "-o", "b.png", "--noise", "0.1", "--max-spp", "7"})});
    const std::vector<std::string> words = {"turntable", "--noise", "--max-spp", "samples"};
    for (size_t i = 0; i < bad.size(); ++i) {
        EXPECT_EQ(bad[i].exitCode, 2) << bad[i].describe();
        EXPECT_TRUE(contains(bad[i].err, words[i])) << bad[i].err;
    }
    EXPECT_EQ(joinNames(newFiles(before, box.files())), "(none)");
}

} // namespace
} // namespace test
} // namespace metamer
