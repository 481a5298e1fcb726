// The DeviceLink: written and read back exactly; evaluated by two independent CMMs (lcms2's
// cmsDoTransform and ArgyllCMS's xicclu) to the Separator's CMYKγ within 16-bit quantisation;
// the round trip Labα → p → model lands back on in-gamut colours.
#include "ColorTestUtil.h"
#include "InGamutOracle.h"

#include <metamer/color/Chart.h>
#include <metamer/color/ColorMath.h>
#include <metamer/color/Profile.h>
#include <metamer/color/Separator.h>
#include <metamer/color/VirtualPrinter.h>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <lcms2.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <unistd.h>

using namespace metamer;

namespace {

/// The virtual printer's chart, measured and fitted: a translucent CMYKγ model.
const PrinterModel& virtualPrinterModel() {
    static const PrinterModel model = [] {
        const CgatsTable target = chartTable(characterizationTones(), "chart");
        const CgatsTable measured =
            simulateMeasurements(target, VirtualPrinter(), SimulationOptions());
        return PrinterModel::fit(patchesFromCgats(measured));
    }();
    return model;
}

/// A small link (6⁴ nodes keeps the test quick; the code is the same for 17⁴ or 33⁴). With
/// 6 nodes (n − 1 = 5 divides 65535) every node is an exact 16-bit input, so at nodes and on
/// cell edges no 16-bit rounding of the input moves a lookup off the node: there every
/// interpolation scheme must give the stored value.
const DeviceLink& smallLink() {
    static const DeviceLink link = [] {
        ProfileOptions o;
        o.gridSize = 6;
        o.gammaSamples = 5;
        DeviceLink l = buildDeviceLink(virtualPrinterModel(), o);
        l.description = "test link";
        return l;
    }();
    return link;
}

/// Random Lab α inputs as 16-bit encodings (L/100, (a+128)/255, (b+128)/255, α).
std::vector<std::array<uint16_t, 4>> randomInputs(size_t n) {
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> u(0, 65535);
    std::vector<std::array<uint16_t, 4>> v(n);
    for (auto& x : v)
        for (auto& c : x)
            c = uint16_t(u(rng));
    // The corners and exact nodes too.
    v.push_back({0, 0, 0, 0});
    v.push_back({65535, 65535, 65535, 65535});
    return v;
}

glm::vec4 decode(const std::array<uint16_t, 4>& q) {
    return {float(q[0] / 65535.0 * 100.0), float(q[1] / 65535.0 * 255.0 - 128.0),
            float(q[2] / 65535.0 * 255.0 - 128.0), float(q[3] / 65535.0)};
}

} // namespace

TEST(ColorDeviceLink, WrittenLinkReadsBackExactly) {
    const DeviceLink& link = smallLink();
    ASSERT_EQ(link.table.size(), size_t(6 * 6 * 6 * 6 * 5));
    const std::vector<uint8_t> bytes = deviceLinkBytes(link);
    const DeviceLink back = readDeviceLink(bytes, "test");
    EXPECT_EQ(back.gridSize, link.gridSize);
    EXPECT_EQ(back.table, link.table) << "the CLUT nodes must come back as written";
    // The α nodes (issue 21): 0, 111, 191, 238, 254 and 255 / 255, via the α input curve.
    ASSERT_EQ(link.alphaCurve.size(), size_t(kAlphaCurveEntries));
    EXPECT_EQ(back.alphaCurve, link.alphaCurve);
    const std::vector<double> want{0.0, 111 / 255.0, 191 / 255.0, 238 / 255.0, 254 / 255.0, 1.0};
    EXPECT_EQ(topStepAlphaNodes(6), want);
    EXPECT_EQ(alphaNodes(back), want);
    EXPECT_EQ(back.description, "test link");
    ASSERT_TRUE(hasPrinterModel(back));
    EXPECT_EQ(back.printer.toJson(), link.printer.toJson());
    EXPECT_EQ(back.options.gammaSamples, 5);
    // Writing what was read gives the same bytes (nothing drifts through a round trip).
    EXPECT_EQ(deviceLinkBytes(back), bytes);
}

TEST(ColorDeviceLink, Lcms2CmsDoTransformAgreesWithTheSeparator) {
    const DeviceLink& link = smallLink();
    const std::vector<uint8_t> bytes = deviceLinkBytes(link);
    cmsHPROFILE h = cmsOpenProfileFromMem(bytes.data(), cmsUInt32Number(bytes.size()));
    ASSERT_TRUE(h);
    const cmsUInt32Number in4 = CHANNELS_SH(4) | BYTES_SH(2);
    const cmsUInt32Number out5 = CHANNELS_SH(5) | BYTES_SH(2);
    // No optimisation: lcms2 evaluates the stored pipeline as it is.
    cmsHTRANSFORM t = cmsCreateTransform(h, in4, nullptr, out5, INTENT_PERCEPTUAL,
                                         cmsFLAGS_NOOPTIMIZE | cmsFLAGS_NOCACHE);
    ASSERT_TRUE(t);
    auto inputs = randomInputs(20000);
    // α at every 8-bit code and at every 16-bit value of the top α cell (254/255 … 1, where
    // one 16-bit step of α moves the CLUT position by 51/13107 of the cell), other inputs
    // random: the α input curve must be applied as lcms2 applies it.
    {
        std::mt19937 rng(11);
        std::uniform_int_distribution<int> u(0, 65535);
        for (int q = 0; q < 65536; q += (q >= 254 * 257 ? 1 : 257))
            inputs.push_back({uint16_t(u(rng)), uint16_t(u(rng)), uint16_t(u(rng)), uint16_t(q)});
    }
    std::vector<uint16_t> lcms(inputs.size() * 5);
    cmsDoTransform(t, inputs.data(), lcms.data(), cmsUInt32Number(inputs.size()));
    cmsDeleteTransform(t);
    cmsCloseProfile(h);

    const Separator separator(readDeviceLink(bytes, "test"));
    double worst = 0;
    for (size_t i = 0; i < inputs.size(); ++i) {
        const ToneValues ours = separator.labAlphaToTone(decode(inputs[i]));
        for (size_t c = 0; c < 5; ++c)
            worst = std::max(worst, std::abs(double(ours[c]) * 65535.0 - lcms[i * 5 + c]));
    }
    std::printf("lcms2 vs Separator: largest difference %.3f 16-bit steps\n", worst);
    // lcms2 rounds to 16 bits after its input curves and between its interpolation steps.
    EXPECT_LE(worst, 2.0);
}

// sRGB+α in bulk (runs of equal values are separated once) against one value at a time: runs
// of every length, values that differ only in α or in the last bit of a channel.
TEST(ColorDeviceLink, BulkRgbaEqualsOneAtATime) {
    const Separator separator(smallLink());
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<glm::vec4> rgba;
    while (rgba.size() < 30000) {
        glm::vec4 v(u(rng), u(rng), u(rng), u(rng));
        const unsigned kind = rng() % 4;
        if (kind == 0 && !rgba.empty()) v = rgba.back(), v.w = u(rng); // α differs
        if (kind == 1 && !rgba.empty()) v = rgba.back(), v.x = std::nextafter(v.x, 2.0f);
        const size_t run = 1 + rng() % 40;
        for (size_t k = 0; k < run; ++k)
            rgba.push_back(v);
    }
    std::vector<ToneValues> bulk(rgba.size());
    separator.rgbaToTone(rgba.data(), rgba.size(), bulk.data());
    for (size_t i = 0; i < rgba.size(); ++i) {
        const ToneValues one = separator.rgbaToTone(rgba[i]);
        ASSERT_EQ(0, std::memcmp(&one, &bulk[i], sizeof(ToneValues))) << "value " << i;
    }
}

// With a grid whose nodes are not exact 16-bit inputs (17 nodes: 65535 / 16 is not whole), the
// nodes sit a fraction ε ≈ 5·10⁻⁵ of a cell off, and simplex (Argyll) and tetrahedral + linear
// (lcms2) weigh those ε terms on different corners: up to ε × the difference of neighbouring
// jumps, a few 16-bit steps where the table is steep. Hence the 6⁴ link here.
TEST(ColorDeviceLink, ArgyllXiccluAgreesWithTheSeparator) {
    if (std::system("xicclu -? > /dev/null 2>&1; command -v xicclu > /dev/null") != 0)
        GTEST_SKIP() << "ArgyllCMS xicclu is not installed";
    const DeviceLink& link = smallLink();
    char dir[] = "/tmp/metamer-xicclu-XXXXXX";
    ASSERT_TRUE(::mkdtemp(dir));
    const std::string base = dir;
    writeDeviceLink(base + "/link.icc", link);
    // ArgyllCMS interpolates inside a 4-D cell by simplices, lcms2 (and so the Separator)
    // tetrahedrally in a, b, α and then linearly in L: the two agree exactly only where at most
    // one input lies between nodes. So the checked inputs are the nodes and points on the
    // cells' edges (where every scheme is linear between two nodes); random interior points
    // are only reported.
    // α nodes sit where the α input curve puts them, each at an 8-bit code (an entry of the
    // curve, read alike by both CMMs): points on α edges are the 8-bit codes between two α
    // nodes. The top α cell has no code inside (254 → 255): its nodes are checked, its
    // inside only by lcms2 above.
    std::vector<std::array<uint16_t, 4>> inputs;
    std::mt19937 rng(3);
    const int n1 = link.gridSize - 1;
    const std::vector<double> alphas = alphaNodes(link);
    std::uniform_int_distribution<int> node(0, n1), axis(0, 3);
    std::uniform_real_distribution<double> frac(0.0, 1.0);
    const size_t checked = 3000;
    for (size_t i = 0; i < checked; ++i) {
        std::array<uint16_t, 4> q;
        const int a = axis(rng);
        for (int d = 0; d < 4; ++d) {
            double t = node(rng);
            const bool edge = d == a && i % 2 == 1;
            if (d == 3) {
                const int k = edge ? std::min(int(t), n1 - 2) : int(t);
                long code = std::lround(alphas[size_t(k)] * 255.0);
                if (edge) {
                    const long next = std::lround(alphas[size_t(k + 1)] * 255.0);
                    code += std::uniform_int_distribution<long>(1, next - code - 1)(rng);
                }
                q[3] = uint16_t(code * 257);
                continue;
            }
            if (edge) t = std::min(t, n1 - 1.0) + frac(rng);
            q[size_t(d)] = uint16_t(std::lround(t * 65535.0 / n1));
        }
        inputs.push_back(q);
    }
    for (const auto& q : randomInputs(1000))
        inputs.push_back(q);
    {
        std::ofstream in(base + "/in.txt");
        char line[128];
        for (const auto& q : inputs) {
            std::snprintf(line, sizeof line, "%.9f %.9f %.9f %.9f\n", q[0] / 65535.0,
                          q[1] / 65535.0, q[2] / 65535.0, q[3] / 65535.0);
            in << line;
        }
    }
    const std::string cmd = "xicclu -ff -v0 " + base + "/link.icc < " + base + "/in.txt > " + base +
                            "/out.txt 2> " + base + "/err.txt";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::ifstream out(base + "/out.txt");
    const Separator separator(link);
    std::string line;
    size_t n = 0;
    double worst = 0, worstInterior = 0;
    while (std::getline(out, line) && n < inputs.size()) {
        std::istringstream s(line);
        double v[5];
        for (double& x : v)
            s >> x;
        ASSERT_TRUE(s) << "xicclu printed: " << line;
        const ToneValues ours = separator.labAlphaToTone(decode(inputs[n]));
        double& w = n < checked ? worst : worstInterior;
        for (size_t c = 0; c < 5; ++c)
            w = std::max(w, std::abs(v[c] - ours[c]) * 65535.0);
        ++n;
    }
    std::filesystem::remove_all(base);
    EXPECT_EQ(n, inputs.size());
    std::printf("xicclu vs Separator: largest difference %.3f 16-bit steps on nodes and edges, "
                "%.1f inside cells (simplex vs tetrahedral interpolation)\n",
                worst, worstInterior);
    // xicclu prints 6 decimals (0.066 of a 16-bit step).
    EXPECT_LE(worst, 1.5);
}

// The round trip at in-gamut grid nodes (issue 4: median ΔE00 ≤ 0.5, max ≤ 2, |Δα| ≤ 0.02):
// the nodes in the table's gamut (colour in G_0, α reached for it), found by brute force
// independently of the builder, go through the table and back through the model.
TEST(ColorDeviceLink, InGamutNodesRoundTrip) {
    ProfileOptions o; // 9⁴ nodes: enough of them fall in the gamut
    o.gridSize = 9;
    o.gammaSamples = 5;
    const DeviceLink link = buildDeviceLink(virtualPrinterModel(), o);
    const DeviceModel model(link.printer);
    const auto nodes = test::inGamutNodes(model, link.gridSize, 11, nullptr, alphaNodes(link));
    ASSERT_GE(nodes.size(), 20u) << "the oracle must find a real part of the grid in gamut";
    std::vector<double> dE, dA;
    for (const auto& node : nodes) {
        const test::NodeRoundTrip r = test::roundTrip(model, link, node);
        dE.push_back(r.dE00);
        dA.push_back(r.dAlpha);
        SCOPED_TRACE("node L " + std::to_string(node.labAlpha[0]) + " a " +
                     std::to_string(node.labAlpha[1]) + " b " + std::to_string(node.labAlpha[2]) +
                     " alpha " + std::to_string(node.labAlpha[3]));
        EXPECT_LE(r.dE00, 2.0);
        EXPECT_LE(r.dAlpha, 0.02);
    }
    std::sort(dE.begin(), dE.end());
    std::sort(dA.begin(), dA.end());
    std::printf("%zu in-gamut nodes: dE00 median %.3f max %.3f, |dalpha| median %.4f max %.4f\n",
                nodes.size(), dE[dE.size() / 2], dE.back(), dA[dA.size() / 2], dA.back());
    EXPECT_LE(dE[dE.size() / 2], 0.5);
    EXPECT_LE(dA[dA.size() / 2], 0.02);
}

// h must be continuous in the tone: a jump in h splits the family of tones that give a colour
// into pieces, and neighbouring nodes of the table then sit on different pieces (the table
// jumps, and p's interpolation between them gives a third colour). Walks along random short
// segments of tone space in fine steps where eq. 6 stretches most (translucent, light tones)
// and refines every step whose change is large: where h is continuous the change spreads over
// the sub-steps; at a jump one sub-step keeps it all. With eq. 6's cap taken as the least of
// the four bins around a direction (a minimum over a set that changes at bin centres) or the
// boundary radius of a near-neutral direction taken from whatever hue bin its a, b point to,
// h jumped by up to 25 CIELAB units within one sub-step (4·10⁻⁶ in the tone) here.
TEST(ColorDeviceModel, ContinuousInTheTone) {
    const DeviceModel model(virtualPrinterModel());
    auto lab = [&](const Tone& t) {
        glm::dvec3 l;
        double alpha;
        model.labAlpha(t, l, alpha);
        return l;
    };
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const int steps = 400, sub = 64;
    const double step = 0.1 / steps;
    double worstStep = 0, worstShare = 0, worstSub = 0;
    for (int segment = 0; segment < 300; ++segment) {
        Tone t, d;
        for (size_t c = 0; c < 4; ++c)
            t[c] = 0.4 * u(rng) * u(rng);
        t[4] = 0.5 + 0.5 * u(rng);
        double norm = 0;
        for (double& x : d)
            x = u(rng) - 0.5, norm += x * x;
        for (double& x : d)
            x /= std::sqrt(norm);
        auto at = [&](double s) {
            Tone p;
            for (size_t c = 0; c < 5; ++c)
                p[c] = std::clamp(t[c] + s * d[c], 0.0, 1.0);
            return p;
        };
        glm::dvec3 prev = lab(at(0.0));
        for (int i = 1; i <= steps; ++i) {
            const glm::dvec3 next = lab(at(i * step));
            const double change = glm::length(next - prev);
            worstStep = std::max(worstStep, change);
            if (change > 0.2) { // steep here: continuous, or a jump?
                double largest = 0;
                glm::dvec3 q = prev;
                for (int j = 1; j <= sub; ++j) {
                    const glm::dvec3 r = lab(at((i - 1 + double(j) / sub) * step));
                    largest = std::max(largest, glm::length(r - q));
                    q = r;
                }
                worstShare = std::max(worstShare, largest / change);
                worstSub = std::max(worstSub, largest);
                EXPECT_LE(largest, 0.25 * change)
                    << "h jumps by " << largest << " within a tone step of " << step / sub
                    << " near tone " << at(i * step)[0] << " " << at(i * step)[1] << " "
                    << at(i * step)[2] << " " << at(i * step)[3] << " " << at(i * step)[4];
            }
            prev = next;
        }
    }
    std::printf("largest CIELAB change over a tone step of %.2g: %.3f; over one of its %d "
                "sub-steps: %.3f, at most %.2f of its step's\n",
                step, worstStep, sub, worstSub, worstShare);
}

// Eq. 6 stretches G′_γ onto G_0 by the ratio of their boundary radii, so a boundary radius
// that comes out short is a spurious stretch: h warps there, and p, which interpolates between
// nodes, gives other colours halfway between them. Oracle: the colours of many random tones
// (uniform, and light: inks u² and u³; half of them on a face of the tone cube) at several γ;
// at most a few in a thousand may lie past the boundary in their direction, and those by
// little. With the faces sampled on a uniform 17-level lattice, radii of light directions came
// out as little as a tenth of the gamut's: colours lay past it by 18–31 units (p99.9) and up
// to 53, and an L* 62 colour was stretched to L* 71 and back within a tone step of 0.02.
TEST(ColorDeviceModel, BoundaryHoldsTheGamut) {
    const DeviceModel model(virtualPrinterModel());
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    // On the descriptor's γ levels and between them (blended across γ).
    for (double gamma : {0.0, 0.05, 0.3, 0.45, 0.6, 0.9, 0.95, 1.0}) {
        std::vector<double> excess;
        for (int i = 0; i < 150000; ++i) {
            Tone t;
            for (size_t c = 0; c < 4; ++c) {
                const double x = u(rng);
                t[c] = i % 3 == 0 ? x : i % 3 == 1 ? x * x : x * x * x;
            }
            if (i % 2) t[size_t(i / 2 % 4)] = i / 8 % 2 ? 1.0 : 0.0;
            t[4] = gamma;
            const glm::dvec3 x = model.scaledLab(t);
            const double r = glm::length(x - glm::dvec3(50.0, 0.0, 0.0));
            if (r > 1.0) excess.push_back(r - model.gamutRadius(x, gamma));
        }
        std::sort(excess.begin(), excess.end());
        const double p999 = excess[size_t(0.999 * double(excess.size() - 1))];
        std::printf("gamma %.2f: colours past the boundary by p99.9 %.2f, at most %.2f CIELAB\n",
                    gamma, p999, excess.back());
        EXPECT_LE(p999, 2.0) << "at gamma " << gamma;
        // Bilinear between bin centres cuts the corner of a cusp (yellow at γ = 1, lighter than
        // that γ's white: 95 units from m in one bin, 73 in the next), so a few colours lie
        // past it by more; those go onto G_0's boundary (DeviceModel::labAlpha).
        EXPECT_LE(excess.back(), 8.0) << "at gamma " << gamma;
    }
}

// A = 1 asks for the most opaque print of the colour: every α = 1 node of the shipped default
// profile must be an opaque separation (γ = 0, at least as opaque as the opaque white). The
// gamut mapping used to clip into the colours that any γ reaches; where a γ-gamut stretched by
// eq. 6 poked past G_0, out-of-gamut colours were mapped onto it and 1827 of the 4913 α = 1
// nodes took translucent tones (γ up to 1; 146 of them less opaque than the white).
TEST(ColorDeviceLink, OpaqueInputGetsOpaqueSeparations) {
    const DeviceLink shipped = readDeviceLink(
        std::vector<uint8_t>(defaultProfileBytes().begin(), defaultProfileBytes().end()),
        "default profile");
    // The shipped table, and one the builder makes now (the shipped one is only rebuilt by hand).
    for (const DeviceLink* link : {&shipped, &smallLink()}) {
        const DeviceModel model(link->printer);
        const size_t n = size_t(link->gridSize);
        size_t translucent = 0, lessOpaque = 0;
        for (size_t colour = 0; colour < n * n * n; ++colour) {
            const size_t node = colour * n + n - 1;
            Tone t;
            for (size_t o = 0; o < 5; ++o)
                t[o] = link->table[node * 5 + o] / 65535.0;
            glm::dvec3 lab;
            double alpha;
            model.labAlpha(t, lab, alpha);
            translucent += t[4] > 0.0;
            lessOpaque += alpha < 1.0 - 0.0015; // the builder's tolerance in α (kAlphaReached)
        }
        EXPECT_EQ(translucent, 0u) << n << "^4 table: alpha = 1 nodes with gamma > 0";
        EXPECT_EQ(lessOpaque, 0u) << n << "^4 table: alpha = 1 nodes less opaque than the white";
    }
}

// The builder's passes (per L plane, then the smoothing sweeps) must give the same table on
// any number of threads.
TEST(ColorDeviceLink, SameTableOnOneThreadAsOnMany) {
    const DeviceLink& many = smallLink();
    DeviceLink one;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = buildDeviceLink(virtualPrinterModel(), many.options);
    }
    EXPECT_TRUE(one.table == many.table);
}

// Issue 21: α = 1 stays the opaque separation (γ = 0), and only the last 8-bit α code switches
// to it. α node n − 2 sits at the code 254, so the codes up to 254 interpolate between
// translucent tones solved for their α, and the cell from 254 to 255 holds no 8-bit code.
// Checked on a table the builder makes now (6⁴) and on the shipped 17⁴ table; on the latter
// also what a texture's α channel gives at the top: with uniform α nodes (the shipped table
// until 2026-12-22, top cell 0.9375 → 1) the codes 240 … 254 blended a γ ≈ 0.8 tone with the
// γ = 0 one.
TEST(ColorDeviceLink, OnlyTheLastAlphaCodeSwitchesToTheOpaqueSeparation) {
    const DeviceLink shipped = readDeviceLink(
        std::vector<uint8_t>(defaultProfileBytes().begin(), defaultProfileBytes().end()),
        "default profile");
    for (const DeviceLink* link : {&smallLink(), &shipped}) {
        const DeviceModel model(link->printer);
        const Separator separator(*link);
        const int n = link->gridSize;
        SCOPED_TRACE(std::to_string(n) + "^4 table");
        const std::vector<double> alphas = alphaNodes(*link);
        EXPECT_EQ(alphas, topStepAlphaNodes(n));
        EXPECT_EQ(alphas[size_t(n - 2)], 254 / 255.0);
        // The last α node at or below the code 239.
        int first = 0;
        while (first + 1 < n && alphas[size_t(first + 1)] <= 239 / 255.0 + 1e-12)
            ++first;
        size_t opaqueColours = 0, colours = 0;
        double worstStep = 0, worstStepAlpha = 0, worstAgainstOpaque = 0;
        for (size_t colour = 0; colour < size_t(n) * n * n; ++colour) {
            const int c0 = int(colour / size_t(n * n)), c1 = int(colour / size_t(n) % size_t(n)),
                      c2 = int(colour % size_t(n));
            const glm::vec3 node{float(100.0 * c0 / (n - 1)), float(255.0 * c1 / (n - 1) - 128.0),
                                 float(255.0 * c2 / (n - 1) - 128.0)};
            auto stored = [&](int al) {
                Tone t;
                for (size_t k = 0; k < 5; ++k)
                    t[k] = link->table[(colour * size_t(n) + size_t(al)) * 5 + k] / 65535.0;
                return t;
            };
            auto tone = [&](int code) {
                const ToneValues p = separator.labAlphaToTone(glm::vec4(node, float(code / 255.0)));
                return Tone{p[0], p[1], p[2], p[3], p[4]};
            };
            // Code 255 is the α = 1 node (the opaque separation wherever it reaches the
            // colour); code 254 is node n − 2 alone, no blend of the opaque one.
            // (At 6 nodes every node is an exact 16-bit input; at 17 an L, a, b node is not, and
            // a lookup there blends in ~5·10⁻⁵ of each neighbouring node, whose tones can differ
            // by up to 1: hence 10⁻³. A blend with the opaque node across the top cell would
            // move γ by a large part of the cell's jump.)
            const double tolerance = n == 6 ? 1e-6 : 1e-3;
            const Tone top = tone(255), below = tone(254);
            for (size_t k = 0; k < 5; ++k) {
                ASSERT_NEAR(top[k], stored(n - 1)[k], tolerance) << "colour " << colour;
                ASSERT_NEAR(below[k], stored(n - 2)[k], tolerance) << "colour " << colour;
            }
            glm::dvec3 opaqueLab;
            double opaqueAlpha;
            model.labAlpha(top, opaqueLab, opaqueAlpha);
            if (top[4] != 0.0 || deltaE2000(glm::dvec3(node), opaqueLab) > 0.5) continue;
            ++opaqueColours;
            // Colours whose α nodes from the old top cell's start (code 239) up reproduce the
            // colour and their α: a texture can ask for every α there, and p must follow it.
            bool reproduced = true;
            for (int al = first; al <= n - 2; ++al) {
                glm::dvec3 lab;
                double alpha;
                model.labAlpha(stored(al), lab, alpha);
                reproduced = reproduced && deltaE2000(glm::dvec3(node), lab) <= 0.5 &&
                             std::abs(alpha - alphas[size_t(al)]) <= 0.005;
            }
            if (!reproduced) continue;
            ++colours;
            glm::dvec3 previous{0.0};
            double previousAlpha = 0;
            const int from = int(std::lround(alphas[size_t(first)] * 255.0));
            for (int code = from; code <= 255; ++code) {
                glm::dvec3 lab;
                double alpha;
                model.labAlpha(tone(code), lab, alpha);
                if (code > from) {
                    worstStep = std::max(worstStep, deltaE2000(previous, lab));
                    worstStepAlpha = std::max(worstStepAlpha, std::abs(alpha - previousAlpha));
                }
                worstAgainstOpaque = std::max(worstAgainstOpaque, deltaE2000(opaqueLab, lab));
                previous = lab, previousAlpha = alpha;
            }
        }
        std::printf("%d^4: %zu colours opaque at code 255, %zu reproduced at alpha nodes %d.."
                    "%d: codes %ld..255 step dE00 max %.3f, |dalpha| max %.4f; against code "
                    "255's colour max %.3f\n",
                    n, opaqueColours, colours, first, n - 2,
                    std::lround(alphas[size_t(first)] * 255.0), worstStep, worstStepAlpha,
                    worstAgainstOpaque);
        EXPECT_GT(opaqueColours, 0u);
        if (n < 17) continue; // the coarse table's cells are too wide to judge between nodes
        // The uniform table gave 9.76 ΔE00 in one step (at code 241, γ 0.81 → 0.75), |Δα| 0.050,
        // and 12.5 against code 255's colour on these colours; this one 3.10, 0.012 and 4.66.
        // Issue 21's target (1.0 per step) is not reached: inside the top cells the tones for a
        // colour curve away from the straight line between nodes (γ 0.76 → 0.64 over codes 245
        // … 254), see docs/color.md.
        ASSERT_GE(colours, 50u) << "too few colours reproduced at the top of alpha to judge";
        EXPECT_LE(worstStep, 3.5);
        EXPECT_LE(worstStepAlpha, 0.02);
        EXPECT_LE(worstAgainstOpaque, 5.0);
    }
}

// Black generation (`metamer profile --black min|medium|max`): more black on the opaque grey
// ramp at each step, the ramp still reproduced through the model (media-relative a*, b* near
// 0), and the α = 1 nodes still the opaque separations (γ = 0).
TEST(ColorDeviceLink, BlackGenerationRaisesTheGreyRampsBlack) {
    const PrinterModel& printer = virtualPrinterModel();
    const glm::dvec3 white = printer.xyz({0, 0, 0, 0, 0});
    auto mediaRelative = [&](const Tone& t) {
        const glm::dvec3 lab = xyzToLab(printer.xyz(t) * kD50White / white);
        return std::array<double, 3>{lab.x, lab.y, lab.z};
    };
    // 5⁴ nodes: an odd grid has nodes at a* = b* = −0.5, so the ramp interpolates along L
    // between grey nodes only (on the 6⁴ table it would blend nodes 25 units off grey).
    std::vector<GreyRampNeutrality> ramps;
    for (double g : {0.0, 0.5, 1.0}) {
        ProfileOptions o;
        o.gridSize = 5;
        o.gammaSamples = 5;
        o.blackGeneration = g;
        const DeviceLink link = buildDeviceLink(printer, o);
        ramps.push_back(greyRampNeutrality(Separator(link), mediaRelative));
        const size_t n = size_t(link.gridSize);
        size_t translucent = 0;
        for (size_t colour = 0; colour < n * n * n; ++colour)
            translucent += link.table[((colour + 1) * n - 1) * 5 + 4] != 0;
        EXPECT_EQ(translucent, 0u) << "black generation " << g;
        std::printf("black generation %.1f: grey ramp mean K %.3f, mean |a*| %.3f |b*| %.3f "
                    "(max %.3f %.3f)\n",
                    g, ramps.back().meanK, ramps.back().meanAbsA, ramps.back().meanAbsB,
                    ramps.back().maxAbsA, ramps.back().maxAbsB);
    }
    EXPECT_EQ(ramps[0].steps, 86);
    EXPECT_LT(ramps[0].meanK + 0.02, ramps[1].meanK);
    EXPECT_LT(ramps[1].meanK + 0.02, ramps[2].meanK);
    for (const auto& r : ramps) {
        EXPECT_LE(r.meanAbsA, 1.0);
        EXPECT_LE(r.meanAbsB, 1.0);
    }
}
