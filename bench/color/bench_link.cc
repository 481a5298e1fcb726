// Benchmark of a colour-and-translucency DeviceLink p (issue 4's LUT figures); not a test.
//
//   bench_link [PROFILE.icc] [--threads N] [--samples N] [--values N] [--smooth]
//              [--opaque-icc FILE]
//
// Without a profile it measures the default profile shipped with Metamer. It prints:
//  - the round trip at in-gamut grid nodes (the figure): nodes whose colour the
//    profile's own model reaches at γ = 0 (G_0, the table's gamut) and whose colour and α it
//    reaches, decided by brute force (tests/color/InGamutOracle.h), go through p (the node's
//    value) and back through h; ΔE00 and |Δα| median / p95 / max against the node.
//    BENCH_LINK_LIST=1 lists the nodes that miss ΔE00 2 or |Δα| 0.02;
//  - the same between nodes: random tones t (half uniform in [0,1]^5, half light) give
//    in-gamut points h(t), which go through p as metamer separate interpolates it; also
//    split by whether the sample's cell has all 16 corners in the gamut (interior) or blends
//    in gamut-mapped corners (edge);
//  - banding: the largest change of C, M, Y, K, γ between neighbouring nodes along each input,
//    over all nodes and over pairs of in-gamut nodes;
//  - banding as a print shows it: the colour and α that p gives halfway between two
//    neighbouring in-gamut nodes, through h, against the halfway input;
//  - LUT application speed: Separator::labAlphaToTone over N random Labα values (each in
//    another cell: the worst case), or with --smooth over an image-like smooth field (as
//    surface colours are), values/s.
//  - slices at α = 1 (opaque separations, γ = 0), 0.75 and 0.5 on their own: round trip,
//    jumps and halfway colours along L, a, b over in-gamut pairs, and over pairs of nodes whose
//    colours are sRGB colours (in the gamut or not: what textures hold) p's colour halfway
//    against the mean of its colours at the two nodes. With --opaque-icc FILE, an ordinary CMYK
//    output profile of the same printer's γ = 0 patches (bench/color/banding_vs_argyll.sh
//    builds one with ArgyllCMS), the same for that profile's B2A table read with lcms2 at this
//    table's L, a, b nodes (relative colorimetric), judged through h and through its own A2B:
//    another inversion of the same printer on the same node pairs.
#include "../../tests/color/InGamutOracle.h"

#include <metamer/color/ColorMath.h>
#include <metamer/color/Profile.h>
#include <metamer/color/Separator.h>
#include <metamer/color/VirtualPrinter.h>
#include <metamer/core/Memory.h>

#include <lcms2.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

using namespace metamer;

namespace {

double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

double quantile(std::vector<double> v, double q) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[size_t(q * double(v.size() - 1))];
}

} // namespace

int main(int argc, char** argv) {
    std::string path;
    int threads = 2;
    size_t samples = 20000, values = 20000000;
    bool smooth = false;
    std::string opaqueIcc;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--threads" && i + 1 < argc)
            threads = std::atoi(argv[++i]);
        else if (a == "--samples" && i + 1 < argc)
            samples = size_t(std::atoll(argv[++i]));
        else if (a == "--values" && i + 1 < argc)
            values = size_t(std::atoll(argv[++i]));
        else if (a == "--smooth")
            smooth = true;
        else if (a == "--opaque-icc" && i + 1 < argc)
            opaqueIcc = argv[++i];
        else if (a[0] != '-')
            path = a;
        else {
            std::fprintf(stderr, "usage: bench_link [PROFILE.icc] [--threads N] [--samples N] "
                                 "[--values N] [--smooth] [--opaque-icc FILE]\n");
            return 2;
        }
    }
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    const DeviceLink link = path.empty()
                                ? readDeviceLink(std::vector<uint8_t>(defaultProfileBytes().begin(),
                                                                      defaultProfileBytes().end()),
                                                 "default profile")
                                : readDeviceLink(path);
    if (!hasPrinterModel(link)) {
        std::fprintf(stderr, "bench_link: %s carries no printer model\n", path.c_str());
        return 1;
    }
    const Separator separator(link);
    const DeviceModel model(link.printer);
    const int n = link.gridSize;
    std::printf("profile %s: %d^4 nodes\n", path.empty() ? "default" : path.c_str(), n);

    auto nodeIndex = [&](const int c[4]) {
        return ((size_t(c[0]) * n + size_t(c[1])) * n + size_t(c[2])) * n + size_t(c[3]);
    };
    // f(c, d) for every pair of grid nodes c, d = c + 1 along `axis`.
    auto forEachNeighbourPair = [&](int axis, const auto& f) {
        int c[4];
        for (c[0] = 0; c[0] < n; ++c[0])
            for (c[1] = 0; c[1] < n; ++c[1])
                for (c[2] = 0; c[2] < n; ++c[2])
                    for (c[3] = 0; c[3] < n; ++c[3]) {
                        if (c[axis] + 1 >= n) continue;
                        int d[4] = {c[0], c[1], c[2], c[3]};
                        ++d[axis];
                        f(c, d);
                    }
    };
    // In-gamut nodes, decided independently of the table (tests/color/InGamutOracle.h): their
    // value through h against the node.
    std::vector<char> exact(size_t(n) * n * n * n, 0);
    {
        size_t candidates = 0;
        const auto nodes = test::inGamutNodes(model, n, 13, &candidates, alphaNodes(link));
        std::vector<double> nodeDE, nodeDA;
        for (const auto& node : nodes) {
            exact[node.index] = 1;
            const test::NodeRoundTrip r = test::roundTrip(model, link, node);
            const Tone& t = r.tone;
            const auto& w = node.labAlpha;
            nodeDE.push_back(r.dE00);
            nodeDA.push_back(r.dAlpha);
            if (std::getenv("BENCH_LINK_LIST") && (nodeDE.back() > 2 || nodeDA.back() > 0.02))
                std::printf("  node L %.2f a %.2f b %.2f alpha %.4f -> C %.3f M %.3f Y %.3f "
                            "K %.3f gamma %.3f: dE00 %.2f |dalpha| %.3f\n",
                            w[0], w[1], w[2], w[3], t[0], t[1], t[2], t[3], t[4], nodeDE.back(),
                            nodeDA.back());
        }
        std::printf("in-gamut grid nodes (%zu of %zu near a lattice sample): dE00 of h(p(node)) "
                    "median %.3f p95 %.3f max %.3f; |dalpha| median %.4f p95 %.4f max %.4f\n",
                    nodeDE.size(), candidates, quantile(nodeDE, 0.5), quantile(nodeDE, 0.95),
                    quantile(nodeDE, 1.0), quantile(nodeDA, 0.5), quantile(nodeDA, 0.95),
                    quantile(nodeDA, 1.0));
    }

    // Between nodes: forward samples through p and back through h.
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<double> dE, dA, dEInterior, dEEdge;
    for (size_t i = 0; i < samples; ++i) {
        // Half uniform in the tone cube (mostly dark colours), half light (inks u³).
        Tone t;
        for (double& x : t)
            x = u(rng);
        if (i % 2)
            for (size_t c = 0; c < 4; ++c)
                t[c] = t[c] * t[c] * t[c];
        if (!model.translucent()) t[4] = 0.0;
        glm::dvec3 lab;
        double alpha;
        model.labAlpha(t, lab, alpha);
        const glm::vec4 in(float(lab.x), float(lab.y), float(lab.z), float(alpha));
        const ToneValues p = separator.labAlphaToTone(in);
        Tone back;
        for (size_t c = 0; c < 5; ++c)
            back[c] = p[c];
        glm::dvec3 lab2;
        double alpha2;
        model.labAlpha(back, lab2, alpha2);
        // Inside the gamut's interior cells (all 16 corners in the gamut) p interpolates
        // solved tones only; elsewhere it blends in gamut-mapped corners.
        bool interior = true;
        const double q[4] = {lab.x / 100.0, (lab.y + 128.0) / 255.0, (lab.z + 128.0) / 255.0,
                             alpha};
        int base[4];
        for (int k = 0; k < 4; ++k)
            base[k] = std::clamp(int(std::clamp(q[k], 0.0, 1.0) * (n - 1)), 0, n - 2);
        for (int corner = 0; corner < 16 && interior; ++corner) {
            int c[4];
            for (int k = 0; k < 4; ++k)
                c[k] = base[k] + ((corner >> k) & 1);
            interior = exact[nodeIndex(c)] != 0;
        }
        dE.push_back(deltaE2000(lab, lab2));
        dA.push_back(std::abs(alpha - alpha2));
        (interior ? dEInterior : dEEdge).push_back(dE.back());
    }
    std::printf("between nodes, %zu forward samples h(t) through p and h: dE00 median %.3f p95 "
                "%.3f max %.3f; "
                "|dalpha| median %.4f p95 %.4f max %.4f\n",
                samples, quantile(dE, 0.5), quantile(dE, 0.95), quantile(dE, 1.0),
                quantile(dA, 0.5), quantile(dA, 0.95), quantile(dA, 1.0));
    std::printf("  of which in interior cells (all 16 corners in the gamut): %zu, dE00 median %.3f "
                "p95 %.3f max %.3f; in cells at the gamut's edge: %zu, median %.3f p95 %.3f\n",
                dEInterior.size(), quantile(dEInterior, 0.5), quantile(dEInterior, 0.95),
                quantile(dEInterior, 1.0), dEEdge.size(), quantile(dEEdge, 0.5),
                quantile(dEEdge, 0.95));

    // Banding: the largest neighbour-node change per output and input axis.
    const char* inputs[4] = {"L", "a", "b", "alpha"};
    const char* outputs[5] = {"C", "M", "Y", "K", "gamma"};
    for (int region = 0; region < 2; ++region) {
        std::printf("largest neighbour jump (%s):\n",
                    region ? "both nodes in the gamut" : "all nodes");
        for (int axis = 0; axis < 4; ++axis) {
            double worst[5] = {};
            std::vector<double> all;
            forEachNeighbourPair(axis, [&](const int* c, const int* d) {
                const size_t i0 = nodeIndex(c), i1 = nodeIndex(d);
                if (region && !(exact[i0] && exact[i1])) return;
                double m = 0;
                for (int o = 0; o < 5; ++o) {
                    const double j =
                        std::abs(double(link.table[i0 * 5 + o]) - double(link.table[i1 * 5 + o])) /
                        65535.0;
                    worst[o] = std::max(worst[o], j);
                    m = std::max(m, j);
                }
                all.push_back(m);
                if (region && m > 0.3 && std::getenv("BENCH_LINK_LIST")) {
                    std::printf("    jump %.3f along %s between node", m, inputs[axis]);
                    for (const int* q : {c, d}) {
                        std::printf(" (%d %d %d %d:", q[0], q[1], q[2], q[3]);
                        for (size_t o = 0; o < 5; ++o)
                            std::printf(" %.3f", link.table[nodeIndex(q) * 5 + o] / 65535.0);
                        std::printf(")");
                    }
                    std::printf("\n");
                }
            });
            std::printf("  along %-5s:", inputs[axis]);
            for (int o = 0; o < 5; ++o)
                std::printf(" %s %.3f", outputs[o], worst[o]);
            std::printf("  (p99 of the largest channel %.3f, %zu pairs)\n", quantile(all, 0.99),
                        all.size());
        }
    }

    // Banding as a print shows it: halfway between two neighbouring in-gamut nodes the table
    // interpolates their tones; where the nodes sit on different pieces of the family of tones,
    // that tone gives another colour or α than the halfway input.
    std::printf("halfway between neighbouring in-gamut nodes, through p and h:\n");
    const std::vector<double> alphas = alphaNodes(link); // the α of each α node
    for (int axis = 0; axis < 4; ++axis) {
        std::vector<double> mE, mA, topE; // topE: pairs across the top α cell
        forEachNeighbourPair(axis, [&](const int* c, const int* d) {
            if (!(exact[nodeIndex(c)] && exact[nodeIndex(d)])) return;
            double q[4];
            for (int k = 0; k < 3; ++k)
                q[k] = 0.5 * (c[k] + d[k]) / (n - 1);
            q[3] = 0.5 * (alphas[size_t(c[3])] + alphas[size_t(d[3])]);
            const glm::dvec3 want{100.0 * q[0], 255.0 * q[1] - 128.0, 255.0 * q[2] - 128.0};
            const ToneValues p = separator.labAlphaToTone(
                glm::vec4(float(want.x), float(want.y), float(want.z), float(q[3])));
            Tone t;
            for (size_t k = 0; k < 5; ++k)
                t[k] = p[k];
            glm::dvec3 lab;
            double alpha;
            model.labAlpha(t, lab, alpha);
            mE.push_back(deltaE2000(want, lab));
            mA.push_back(std::abs(alpha - q[3]));
            if (axis == 3 && d[3] == n - 1) topE.push_back(mE.back());
            if (std::getenv("BENCH_LINK_LIST") && (mE.back() > 3 || mA.back() > 0.05)) {
                std::printf("    halfway along %s at (%.2f %.2f %.2f %.4f): dE00 %.2f "
                            "|dalpha| %.3f; tones",
                            inputs[axis], want.x, want.y, want.z, q[3], mE.back(), mA.back());
                for (const int* e : {c, d}) {
                    std::printf(" (");
                    for (size_t o = 0; o < 5; ++o)
                        std::printf("%s%.3f", o ? " " : "",
                                    link.table[nodeIndex(e) * 5 + o] / 65535.0);
                    std::printf(")");
                }
                std::printf("\n");
            }
        });
        std::printf("  along %-5s: dE00 median %.3f p95 %.3f max %.3f; |dalpha| median %.4f "
                    "p95 %.4f max %.4f (%zu pairs)\n",
                    inputs[axis], quantile(mE, 0.5), quantile(mE, 0.95), quantile(mE, 1.0),
                    quantile(mA, 0.5), quantile(mA, 0.95), quantile(mA, 1.0), mE.size());
        if (axis == 3)
            std::printf("    of which across the top alpha cell (%.4f .. 1, halfway at %.4f): "
                        "dE00 median %.3f max %.3f (%zu pairs)\n",
                        alphas[size_t(n - 2)], 0.5 * (alphas[size_t(n - 2)] + 1.0),
                        quantile(topE, 0.5), quantile(topE, 1.0), topE.size());
    }

    // α in 8-bit steps (issue 21), as a texture's α channel gives it: for colours across the
    // gamut (L* 30, 50, 70; a*, b* 0 and ±20), each code 0 … 255 through p and h. The largest
    // ΔE00 and |Δα| between neighbouring codes, those of the codes at the table's top: against
    // the colour at code 255 over codes 239 … 254 (255 · 15/16 = 239.06: the top cell of a
    // uniform 17-node α grid) and the step 254 → 255.
    if (model.translucent()) {
        double stepE = 0, stepA = 0, stepEBelow = 0, topAgainstOpaque = 0, lastStep = 0;
        int stepAt = 0, stepAAt = 0;
        for (double L : {30.0, 50.0, 70.0})
            for (const auto& ab : std::vector<std::pair<double, double>>{
                     {0, 0}, {20, 0}, {-20, 0}, {0, 20}, {0, -20}}) {
                glm::dvec3 prevLab{0.0}, opaqueLab{0.0};
                double prevAlpha = 0;
                {
                    const ToneValues p = separator.labAlphaToTone(
                        glm::vec4(float(L), float(ab.first), float(ab.second), 1.0f));
                    double alpha;
                    model.labAlpha({p[0], p[1], p[2], p[3], p[4]}, opaqueLab, alpha);
                }
                for (int code = 0; code <= 255; ++code) {
                    const ToneValues p = separator.labAlphaToTone(glm::vec4(
                        float(L), float(ab.first), float(ab.second), float(code / 255.0)));
                    Tone t;
                    for (size_t k = 0; k < 5; ++k)
                        t[k] = p[k];
                    glm::dvec3 lab;
                    double alpha;
                    model.labAlpha(t, lab, alpha);
                    if (code > 0) {
                        const double e = deltaE2000(prevLab, lab), a = std::abs(alpha - prevAlpha);
                        if (e > stepE) stepE = e, stepAt = code;
                        if (a > stepA) stepA = a, stepAAt = code;
                        if (code < 255)
                            stepEBelow = std::max(stepEBelow, e);
                        else
                            lastStep = std::max(lastStep, e);
                    }
                    // Against the colour p gives at α = 1 (the gamut-mapped colour where the
                    // input lies outside the opaque gamut; every α shares it).
                    const double off = deltaE2000(opaqueLab, lab);
                    if (code >= 239 && code <= 254)
                        topAgainstOpaque = std::max(topAgainstOpaque, off);
                    if (std::getenv("BENCH_LINK_LIST") && code >= 239 && off > 2)
                        std::printf("    alpha code %d at L %.0f a %.0f b %.0f: dE00 %.2f against "
                                    "alpha 1, gamma %.3f\n",
                                    code, L, ab.first, ab.second, off, t[4]);
                    prevLab = lab, prevAlpha = alpha;
                }
            }
        std::printf("alpha in 8-bit steps (15 colours, L* 30/50/70, a*, b* 0/+-20, through p and "
                    "h): largest step dE00 %.3f (at code %d), |dalpha| %.4f (at code %d); "
                    "steps below 255: dE00 %.3f; step 254 -> 255: dE00 %.3f; codes 239..254 "
                    "against code 255's colour: dE00 max %.3f\n",
                    stepE, stepAt, stepA, stepAAt, stepEBelow, lastStep, topAgainstOpaque);
    }

    // Slices of the table at one α (α = 1: the opaque separations; also 0.75 and 0.5), and
    // another profile's table for the same L, a, b nodes.
    if (model.translucent()) {
        const size_t n3 = size_t(n) * n * n;
        auto labOf = [&](const int* c) {
            return glm::dvec3{100.0 * c[0] / (n - 1), 255.0 * c[1] / (n - 1) - 128.0,
                              255.0 * c[2] / (n - 1) - 128.0};
        };
        // n³ tones at this table's L, a, b nodes for one α node, with the forward model that
        // judges them.
        struct Slice {
            std::string name;
            int alphaIndex;
            std::vector<Tone> tones;
            std::function<glm::dvec3(const Tone&)> forward;
        };
        auto ours = [&](const Tone& t) {
            glm::dvec3 lab;
            double alpha;
            model.labAlpha(t, lab, alpha);
            return lab;
        };
        std::vector<Slice> slices;
        // The α nodes nearest 1, 0.75 and 0.5 (the α grid need not be uniform).
        auto nearestAlphaNode = [&](double alpha) {
            int best = 0;
            for (int i = 1; i < n; ++i)
                if (std::abs(alphas[size_t(i)] - alpha) < std::abs(alphas[size_t(best)] - alpha))
                    best = i;
            return best;
        };
        for (int al : {n - 1, nearestAlphaNode(0.75), nearestAlphaNode(0.5)}) {
            char name[64];
            std::snprintf(name, sizeof name, "alpha = %.4g slice, this table, through h",
                          alphas[size_t(al)]);
            Slice sl{name, al, std::vector<Tone>(n3), ours};
            for (size_t i = 0; i < n3; ++i)
                for (size_t k = 0; k < 5; ++k)
                    sl.tones[i][k] = link.table[(i * n + size_t(al)) * 5 + k] / 65535.0;
            slices.push_back(sl);
        }
        cmsHPROFILE lab = cmsCreateLab4Profile(nullptr), srgb = cmsCreate_sRGBProfile();
        cmsHTRANSFORM toRgb = cmsCreateTransform(lab, TYPE_Lab_DBL, srgb, TYPE_RGB_DBL,
                                                 INTENT_RELATIVE_COLORIMETRIC, cmsFLAGS_NOOPTIMIZE);
        // Whether an sRGB colour has this CIELAB (D50) value: the colours textures carry.
        auto inSrgb = [&](const glm::dvec3& w) {
            const double in[3] = {w.x, w.y, w.z};
            double rgb[3];
            cmsDoTransform(toRgb, in, rgb, 1);
            for (double v : rgb)
                if (v < -1e-3 || v > 1.0 + 1e-3) return false;
            return true;
        };
        cmsHPROFILE other = nullptr;
        cmsHTRANSFORM toCmyk = nullptr, toLab = nullptr;
        if (!opaqueIcc.empty()) {
            other = cmsOpenProfileFromFile(opaqueIcc.c_str(), "r");
            if (other) {
                toCmyk = cmsCreateTransform(lab, TYPE_Lab_DBL, other, TYPE_CMYK_DBL,
                                            INTENT_RELATIVE_COLORIMETRIC, cmsFLAGS_NOOPTIMIZE);
                toLab = cmsCreateTransform(other, TYPE_CMYK_DBL, lab, TYPE_Lab_DBL,
                                           INTENT_RELATIVE_COLORIMETRIC, cmsFLAGS_NOOPTIMIZE);
            }
            if (!toCmyk || !toLab) {
                std::fprintf(stderr, "bench_link: %s: not a CMYK output profile lcms2 opens\n",
                             opaqueIcc.c_str());
                return 1;
            }
            Slice o{opaqueIcc + " (B2A), through h", n - 1, std::vector<Tone>(n3), ours};
            int c[3];
            for (c[0] = 0; c[0] < n; ++c[0])
                for (c[1] = 0; c[1] < n; ++c[1])
                    for (c[2] = 0; c[2] < n; ++c[2]) {
                        const glm::dvec3 w = labOf(c);
                        const double in[3] = {w.x, w.y, w.z};
                        double out[4];
                        cmsDoTransform(toCmyk, in, out, 1);
                        Tone& t = o.tones[(size_t(c[0]) * n + size_t(c[1])) * n + size_t(c[2])];
                        for (size_t k = 0; k < 4; ++k)
                            t[k] = out[k] / 100.0;
                        t[4] = 0.0;
                    }
            slices.push_back(o);
            o.name = opaqueIcc + " (B2A), through its own A2B";
            o.forward = [&](const Tone& t) {
                const double in[4] = {100.0 * t[0], 100.0 * t[1], 100.0 * t[2], 100.0 * t[3]};
                double out[3];
                cmsDoTransform(toLab, in, out, 1);
                return glm::dvec3{out[0], out[1], out[2]};
            };
            slices.push_back(o);
        }
        for (const Slice& slice : slices) {
            auto at = [&](const int* c) {
                return slice.tones[(size_t(c[0]) * n + size_t(c[1])) * n + size_t(c[2])];
            };
            const int al = slice.alphaIndex;
            std::vector<double> trip;
            forEachNeighbourPair(3, [&](const int* c, const int* d) { // every node once
                const int* e = al == n - 1 ? d : c;
                if (e[3] == al && exact[nodeIndex(e)])
                    trip.push_back(deltaE2000(labOf(e), slice.forward(at(e))));
            });
            std::printf("%s: in-gamut nodes %zu, round trip dE00 median %.3f max %.3f\n",
                        slice.name.c_str(), trip.size(), quantile(trip, 0.5), quantile(trip, 1.0));
            for (int axis = 0; axis < 3; ++axis) {
                std::vector<double> jump, half, srgb;
                double worst[5] = {};
                forEachNeighbourPair(axis, [&](const int* c, const int* d) {
                    if (c[3] != al) return;
                    const Tone &t0 = at(c), &t1 = at(d);
                    Tone mid;
                    for (size_t k = 0; k < 5; ++k)
                        mid[k] = 0.5 * (t0[k] + t1[k]);
                    const glm::dvec3 m = slice.forward(mid);
                    // Any colour a texture can hold, in the gamut or not: p's colour halfway
                    // against the mean of its colours at the two nodes.
                    if (inSrgb(labOf(c)) && inSrgb(labOf(d)))
                        srgb.push_back(
                            deltaE2000(0.5 * (slice.forward(t0) + slice.forward(t1)), m));
                    if (!exact[nodeIndex(c)] || !exact[nodeIndex(d)]) return;
                    double largest = 0;
                    for (size_t k = 0; k < 5; ++k) {
                        worst[k] = std::max(worst[k], std::abs(t0[k] - t1[k]));
                        largest = std::max(largest, std::abs(t0[k] - t1[k]));
                    }
                    jump.push_back(largest);
                    half.push_back(deltaE2000(0.5 * (labOf(c) + labOf(d)), m));
                });
                const size_t over3 = size_t(
                    std::count_if(srgb.begin(), srgb.end(), [](double x) { return x > 3.0; }));
                std::printf("  along %s: in-gamut pairs: largest jump C %.3f M %.3f Y %.3f K %.3f "
                            "gamma %.3f (p99 %.3f); halfway dE00 median %.3f p95 %.3f max %.3f "
                            "(%zu pairs)\n",
                            inputs[axis], worst[0], worst[1], worst[2], worst[3], worst[4],
                            quantile(jump, 0.99), quantile(half, 0.5), quantile(half, 0.95),
                            quantile(half, 1.0), half.size());
                std::printf("           sRGB pairs (any gamut): halfway against the ends' mean "
                            "dE00 median %.3f p95 %.3f max %.3f, over 3: %zu of %zu\n",
                            quantile(srgb, 0.5), quantile(srgb, 0.95), quantile(srgb, 1.0), over3,
                            srgb.size());
            }
        }
        if (toCmyk) cmsDeleteTransform(toCmyk);
        if (toLab) cmsDeleteTransform(toLab);
        if (other) cmsCloseProfile(other);
        cmsDeleteTransform(toRgb);
        cmsCloseProfile(srgb);
        cmsCloseProfile(lab);
    }

    // Grey-ramp neutrality (issue 21's black generation): the opaque greys L* 10 … 95 through
    // the table, media-relative, as the profile's model predicts them and as the virtual
    // printer prints them (meaningful for profiles made from it, as the default is).
    {
        const glm::dvec3 white = link.printer.xyz({0, 0, 0, 0, 0});
        const GreyRampNeutrality m = greyRampNeutrality(separator, [&](const Tone& t) {
            const glm::dvec3 lab = xyzToLab(link.printer.xyz(t) * kD50White / white);
            return std::array<double, 3>{lab.x, lab.y, lab.z};
        });
        const VirtualPrinter printer;
        const auto w = printer.measure({0, 0, 0, 0, 0}).xyz;
        const glm::dvec3 vpWhite{w[0], w[1], w[2]};
        const GreyRampNeutrality v = greyRampNeutrality(separator, [&](const Tone& t) {
            const auto x = printer.measure(t).xyz;
            const glm::dvec3 lab = xyzToLab(glm::dvec3{x[0], x[1], x[2]} * kD50White / vpWhite);
            return std::array<double, 3>{lab.x, lab.y, lab.z};
        });
        std::printf("grey ramp L* 10..95, alpha 1 (mean K %.3f): through the model mean |a*| %.3f "
                    "|b*| %.3f (max %.3f %.3f); on the virtual printer mean |a*| %.3f |b*| %.3f "
                    "(max %.3f %.3f)\n",
                    m.meanK, m.meanAbsA, m.meanAbsB, m.maxAbsA, m.maxAbsB, v.meanAbsA, v.meanAbsB,
                    v.maxAbsA, v.maxAbsB);
    }

    // LUT application speed.
    std::vector<glm::vec4> in(values);
    std::uniform_real_distribution<float> uf(0.0f, 1.0f);
    std::mt19937 r32(5);
    for (auto& v : in)
        v = {100.0f * uf(r32), 255.0f * uf(r32) - 128.0f, 255.0f * uf(r32) - 128.0f, uf(r32)};
    if (smooth) // an image-like field: neighbouring values share cells, as surface colours do
        for (size_t i = 0; i < values; ++i) {
            const float x = float(i % 4096) / 4096.0f, y = float(i / 4096 % 4096) / 4096.0f;
            in[i] = {100.0f * x, 200.0f * y - 100.0f, 80.0f * std::sin(6.0f * (x + y)),
                     0.5f + 0.5f * std::cos(5.0f * x * y)};
        }
    std::vector<ToneValues> out(values);
    const double t0 = now();
    separator.labAlphaToTone(in.data(), in.size(), out.data());
    const double dt = now() - t0;
    double checksum = 0;
    for (const auto& o : out)
        checksum += o[0] + o[4];
    uint64_t bits = 1469598103934665603ull; // FNV-1a over the output floats' bytes
    for (const auto& o : out) {
        unsigned char b[sizeof o];
        std::memcpy(b, o.data(), sizeof o);
        for (unsigned char c : b)
            bits = (bits ^ c) * 1099511628211ull;
    }
    std::printf("LUT application (%s input): %zu values in %.3f s = %.1f M values/s on %d threads "
                "(checksum %.3f, bytes %016llx); peak RSS %.0f MB\n",
                smooth ? "smooth" : "random", values, dt, double(values) / dt / 1e6, threads,
                checksum, (unsigned long long)bits, double(peakRssBytes()) / 1e6);
    return 0;
}
