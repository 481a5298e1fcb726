// Benchmark of a colour-and-translucency DeviceLink p (issue 4's LUT figures); not a test.
//
//   bench_link [PROFILE.icc] [--threads N] [--samples N] [--values N] [--smooth]
//
// Without a profile it measures the default profile shipped with Metamer. It prints:
//  - the round trip: random tones t (uniform in [0,1]^5) give in-gamut Labα points h(t) (the
//    profile's own model, opaque-relative Lab and relative α, the link's input space); each goes
//    through p (interpolated as metamer separate does) and back through h; ΔE00 median / p95 /
//    max and |Δα| median / max between h(t) and h(p(h(t)));
//  - banding: the largest change of C, M, Y, K, γ between neighbouring nodes along each input,
//    over all nodes and over the nodes a forward sample lies next to (the in-gamut region);
//  - LUT application speed: Separator::labAlphaToTone over N random Labα values (each in
//    another cell: the worst case), or with --smooth over an image-like smooth field (as
//    surface colours are), values/s.
#include <metamer/color/ColorMath.h>
#include <metamer/color/Profile.h>
#include <metamer/color/Separator.h>
#include <metamer/core/Memory.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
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

/// Distance in (L, a, b, 100 α): one α step of 0.01 weighs like one CIELAB unit.
double weightedDistance(const std::array<double, 4>& a, const std::array<double, 4>& b) {
    double s = 0;
    for (int d = 0; d < 4; ++d) {
        const double w = d == 3 ? 100.0 : 1.0;
        s += (a[size_t(d)] - b[size_t(d)]) * (a[size_t(d)] - b[size_t(d)]) * w * w;
    }
    return s;
}

std::array<double, 4> evaluate(const DeviceModel& model, const Tone& t) {
    glm::dvec3 lab;
    double alpha;
    model.labAlpha(t, lab, alpha);
    return {lab.x, lab.y, lab.z, 100.0 * alpha};
}

/// Damped Gauss–Newton on (L, a, b, 100 α) over all five tones in the unit box (minimum-norm
/// steps through the 4 × 4 system J Jᵀ); returns h(t) with α unscaled, t updated.
std::array<double, 4> gaussNewton(const DeviceModel& model, Tone& t,
                                  const std::array<double, 4>& want) {
    const std::array<double, 4> w{want[0], want[1], want[2], 100.0 * want[3]};
    auto residual = [&](const Tone& x, std::array<double, 4>& r) {
        const std::array<double, 4> v = evaluate(model, x);
        double e = 0;
        for (int d = 0; d < 4; ++d) r[size_t(d)] = v[size_t(d)] - w[size_t(d)], e += r[size_t(d)] * r[size_t(d)];
        return e;
    };
    std::array<double, 4> r;
    double e = residual(t, r);
    double lambda = 1e-2;
    for (int it = 0; it < 60 && e > 1e-8; ++it) {
        double J[4][5];
        for (int j = 0; j < 5; ++j) {
            Tone s = t;
            const double h = t[size_t(j)] > 0.5 ? -1e-5 : 1e-5;
            s[size_t(j)] += h;
            std::array<double, 4> rs;
            residual(s, rs);
            for (int d = 0; d < 4; ++d) J[d][j] = (rs[size_t(d)] - r[size_t(d)]) / h;
        }
        bool improved = false;
        for (int attempt = 0; attempt < 10 && !improved; ++attempt) {
            // (J Jᵀ + λ I) y = −r, step = Jᵀ y.
            double A[4][5];
            for (int a = 0; a < 4; ++a) {
                for (int b = 0; b < 4; ++b) {
                    A[a][b] = 0;
                    for (int j = 0; j < 5; ++j) A[a][b] += J[a][j] * J[b][j];
                }
                A[a][a] += lambda * (A[a][a] + 1e-6);
                A[a][4] = -r[size_t(a)];
            }
            for (int col = 0; col < 4; ++col) {
                int p = col;
                for (int row = col + 1; row < 4; ++row)
                    if (std::abs(A[row][col]) > std::abs(A[p][col])) p = row;
                for (int k = 0; k < 5; ++k) std::swap(A[col][k], A[p][k]);
                if (std::abs(A[col][col]) < 1e-300) break;
                for (int row = 0; row < 4; ++row) {
                    if (row == col) continue;
                    const double f = A[row][col] / A[col][col];
                    for (int k = col; k < 5; ++k) A[row][k] -= f * A[col][k];
                }
            }
            double y[4];
            for (int a = 0; a < 4; ++a) y[a] = std::abs(A[a][a]) > 1e-300 ? A[a][4] / A[a][a] : 0.0;
            Tone s = t;
            for (int j = 0; j < 5; ++j) {
                double step = 0;
                for (int a = 0; a < 4; ++a) step += J[a][j] * y[a];
                s[size_t(j)] = std::clamp(s[size_t(j)] + step, 0.0, 1.0);
            }
            std::array<double, 4> rs;
            const double es = residual(s, rs);
            if (es < e) {
                t = s, r = rs, e = es, improved = true;
                lambda = std::max(1e-9, lambda / 4);
            } else {
                lambda *= 8;
            }
        }
        if (!improved) break;
    }
    std::array<double, 4> v = evaluate(model, t);
    v[3] /= 100.0;
    return v;
}

} // namespace

int main(int argc, char** argv) {
    std::string path;
    int threads = 2;
    size_t samples = 20000, values = 20000000;
    bool smooth = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--threads" && i + 1 < argc) threads = std::atoi(argv[++i]);
        else if (a == "--samples" && i + 1 < argc) samples = size_t(std::atoll(argv[++i]));
        else if (a == "--values" && i + 1 < argc) values = size_t(std::atoll(argv[++i]));
        else if (a == "--smooth") smooth = true;
        else if (a[0] != '-') path = a;
        else {
            std::fprintf(stderr, "usage: bench_link [PROFILE.icc] [--threads N] [--samples N] "
                                 "[--values N] [--smooth]\n");
            return 2;
        }
    }
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, size_t(threads));
    const DeviceLink link =
        path.empty() ? readDeviceLink(std::vector<uint8_t>(defaultProfileBytes().begin(),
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

    // Round trip over forward samples, and which nodes are next to one (in gamut).
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<double> dE, dA;
    std::vector<char> inGamut(size_t(n) * n * n * n, 0);
    auto nodeIndex = [&](const int c[4]) {
        return ((size_t(c[0]) * n + size_t(c[1])) * n + size_t(c[2])) * n + size_t(c[3]);
    };
    for (size_t i = 0; i < samples; ++i) {
        // Half uniform in the tone cube (mostly dark colours), half light (inks u³).
        Tone t;
        for (double& x : t) x = u(rng);
        if (i % 2)
            for (size_t c = 0; c < 4; ++c) t[c] = t[c] * t[c] * t[c];
        if (!model.translucent()) t[4] = 0.0;
        glm::dvec3 lab;
        double alpha;
        model.labAlpha(t, lab, alpha);
        const glm::vec4 in(float(lab.x), float(lab.y), float(lab.z), float(alpha));
        const ToneValues p = separator.labAlphaToTone(in);
        Tone back;
        for (size_t c = 0; c < 5; ++c) back[c] = p[c];
        glm::dvec3 lab2;
        double alpha2;
        model.labAlpha(back, lab2, alpha2);
        dE.push_back(deltaE2000(lab, lab2));
        dA.push_back(std::abs(alpha - alpha2));
        const double enc[4] = {lab.x / 100.0, (lab.y + 128.0) / 255.0, (lab.z + 128.0) / 255.0,
                               alpha};
        int lo[4];
        for (int d = 0; d < 4; ++d)
            lo[d] = std::clamp(int(std::floor(enc[d] * (n - 1))), 0, n - 2);
        for (int corner = 0; corner < 16; ++corner) {
            int c[4];
            for (int d = 0; d < 4; ++d) c[d] = lo[d] + ((corner >> d) & 1);
            inGamut[nodeIndex(c)] = 1;
        }
    }
    std::printf("round trip over %zu forward samples: dE00 median %.3f p95 %.3f max %.3f; "
                "|dalpha| median %.4f p95 %.4f max %.4f\n",
                samples, quantile(dE, 0.5), quantile(dE, 0.95), quantile(dE, 1.0),
                quantile(dA, 0.5), quantile(dA, 0.95), quantile(dA, 1.0));

    // In-gamut nodes, decided independently of the table: a node is in the gamut when a
    // brute-force search (dense forward lattice, then damped Gauss–Newton in all five tones
    // from the nearest lattice tones) reproduces it within ΔE00 0.1 and |Δα| 0.002. Those go
    // through p (the node value) and back through h.
    std::vector<char> exact(size_t(n) * n * n * n, 0);
    {
        const int q = 13; // lattice per tone dimension
        std::vector<std::pair<Tone, std::array<double, 4>>> lattice;
        std::vector<std::vector<uint32_t>> cells(exact.size());
        for (int i = 0; i < q * q * q * q * q; ++i) {
            Tone t;
            int r = i;
            for (double& x : t) x = double(r % q) / (q - 1), r /= q;
            if (!model.translucent() && t[4] > 0) continue;
            glm::dvec3 lab;
            double alpha;
            model.labAlpha(t, lab, alpha);
            const std::array<double, 4> v{lab.x, lab.y, lab.z, alpha};
            int c[4];
            const double enc[4] = {lab.x / 100.0, (lab.y + 128.0) / 255.0,
                                   (lab.z + 128.0) / 255.0, alpha};
            bool inside = true;
            for (int d = 0; d < 4; ++d) {
                c[d] = int(std::lround(enc[d] * (n - 1)));
                inside = inside && c[d] >= 0 && c[d] < n;
            }
            if (!inside) continue;
            cells[nodeIndex(c)].push_back(uint32_t(lattice.size()));
            lattice.push_back({t, v});
        }
        std::vector<double> nodeDE, nodeDA;
        size_t candidates = 0;
        int c[4];
        for (c[0] = 0; c[0] < n; ++c[0])
            for (c[1] = 0; c[1] < n; ++c[1])
                for (c[2] = 0; c[2] < n; ++c[2])
                    for (c[3] = 0; c[3] < n; ++c[3]) {
                        const size_t i = nodeIndex(c);
                        const std::array<double, 4> want{100.0 * c[0] / (n - 1),
                                                         255.0 * c[1] / (n - 1) - 128.0,
                                                         255.0 * c[2] / (n - 1) - 128.0,
                                                         double(c[3]) / (n - 1)};
                        // Lattice tones binned to this node or a neighbour, nearest first.
                        std::vector<std::pair<double, uint32_t>> near;
                        for (int k = 0; k < 81; ++k) {
                            int d[4];
                            bool ok = true;
                            for (int j = 0, r = k; j < 4; ++j, r /= 3) {
                                d[j] = c[j] + r % 3 - 1;
                                ok = ok && d[j] >= 0 && d[j] < n;
                            }
                            if (!ok) continue;
                            for (uint32_t s : cells[nodeIndex(d)])
                                near.push_back({weightedDistance(lattice[s].second, want), s});
                        }
                        if (near.empty()) continue;
                        ++candidates;
                        std::sort(near.begin(), near.end());
                        bool reached = false;
                        for (size_t k = 0; k < std::min<size_t>(4, near.size()) && !reached; ++k) {
                            Tone t = lattice[near[k].second].first;
                            const std::array<double, 4> got = gaussNewton(model, t, want);
                            reached = deltaE2000({got[0], got[1], got[2]},
                                                 {want[0], want[1], want[2]}) <= 0.1 &&
                                      std::abs(got[3] - want[3]) <= 0.002;
                        }
                        if (!reached) continue;
                        exact[i] = 1;
                        Tone t;
                        for (size_t o = 0; o < 5; ++o) t[o] = link.table[i * 5 + o] / 65535.0;
                        glm::dvec3 lab;
                        double alpha;
                        model.labAlpha(t, lab, alpha);
                        nodeDE.push_back(deltaE2000(lab, {want[0], want[1], want[2]}));
                        nodeDA.push_back(std::abs(alpha - want[3]));
                    }
        std::printf("in-gamut grid nodes (%zu of %zu near a lattice sample): dE00 of h(p(node)) "
                    "median %.3f p95 %.3f max %.3f; |dalpha| median %.4f p95 %.4f max %.4f\n",
                    nodeDE.size(), candidates, quantile(nodeDE, 0.5), quantile(nodeDE, 0.95),
                    quantile(nodeDE, 1.0), quantile(nodeDA, 0.5), quantile(nodeDA, 0.95),
                    quantile(nodeDA, 1.0));
    }

    // Banding: the largest neighbour-node change per output and input axis.
    const char* inputs[4] = {"L", "a", "b", "alpha"};
    const char* outputs[5] = {"C", "M", "Y", "K", "gamma"};
    for (int region = 0; region < 2; ++region) {
        std::printf("largest neighbour jump (%s):\n",
                    region ? "both nodes in the gamut" : "all nodes");
        for (int axis = 0; axis < 4; ++axis) {
            double worst[5] = {};
            std::vector<double> all;
            int c[4];
            for (c[0] = 0; c[0] < n; ++c[0])
                for (c[1] = 0; c[1] < n; ++c[1])
                    for (c[2] = 0; c[2] < n; ++c[2])
                        for (c[3] = 0; c[3] < n; ++c[3]) {
                            if (c[axis] + 1 >= n) continue;
                            int d[4] = {c[0], c[1], c[2], c[3]};
                            ++d[axis];
                            const size_t i0 = nodeIndex(c), i1 = nodeIndex(d);
                            if (region && !(exact[i0] && exact[i1])) continue;
                            double m = 0;
                            for (int o = 0; o < 5; ++o) {
                                const double j = std::abs(double(link.table[i0 * 5 + o]) -
                                                          double(link.table[i1 * 5 + o])) /
                                                 65535.0;
                                worst[o] = std::max(worst[o], j);
                                m = std::max(m, j);
                            }
                            all.push_back(m);
                        }
            std::printf("  along %-5s:", inputs[axis]);
            for (int o = 0; o < 5; ++o) std::printf(" %s %.3f", outputs[o], worst[o]);
            std::printf("  (p99 of the largest channel %.3f, %zu pairs)\n", quantile(all, 0.99),
                        all.size());
        }
    }

    // LUT application speed.
    std::vector<glm::vec4> in(values);
    std::uniform_real_distribution<float> uf(0.0f, 1.0f);
    std::mt19937 r32(5);
    for (auto& v : in) v = {100.0f * uf(r32), 255.0f * uf(r32) - 128.0f, 255.0f * uf(r32) - 128.0f, uf(r32)};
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
    for (const auto& o : out) checksum += o[0] + o[4];
    std::printf("LUT application (%s input): %zu values in %.3f s = %.1f M values/s on %d threads "
                "(checksum %.3f); peak RSS %.0f MB\n",
                smooth ? "smooth" : "random", values, dt, double(values) / dt / 1e6, threads, checksum,
                double(peakRssBytes()) / 1e6);
    return 0;
}
