// The in-gamut oracle of the colour lookup table's round trip, shared by the tests and
// bench/color/bench_link: which grid nodes (L, a, b, α) lie in the table's gamut, decided by
// brute force and independent of the table builder. The gamut is the paper's (§5.3): colours
// of the opaque gamut G_0, which after q every γ level shares, each with the α that some tone
// gives it. A dense forward lattice of h is binned to the nodes; a node is in the gamut when
// damped Gauss–Newton from the nearest lattice tones reaches its colour with γ = 0 and its
// colour and α with all five tones free.
#pragma once

#include <metamer/color/ColorMath.h>
#include <metamer/color/Profile.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

namespace metamer::test {

/// Distance in (L, a, b, 100 α): one α step of 0.01 weighs like one CIELAB unit.
inline double weightedDistance(const std::array<double, 4>& a, const std::array<double, 4>& b) {
    double s = 0;
    for (int d = 0; d < 4; ++d) {
        const double w = d == 3 ? 100.0 : 1.0;
        s += (a[size_t(d)] - b[size_t(d)]) * (a[size_t(d)] - b[size_t(d)]) * w * w;
    }
    return s;
}

inline std::array<double, 4> evaluate(const DeviceModel& model, const Tone& t) {
    glm::dvec3 lab;
    double alpha;
    model.labAlpha(t, lab, alpha);
    return {lab.x, lab.y, lab.z, 100.0 * alpha};
}

/// Damped Gauss–Newton on (L, a, b, 100 α) over all five tones in the unit box (minimum-norm
/// steps through the 4 × 4 system J Jᵀ, Levenberg–Marquardt damped on its diagonal); returns
/// h(t) with α unscaled, t updated. With opaque, on (L, a, b) over C, M, Y, K at γ = 0 (t[4]
/// is set to 0).
inline std::array<double, 4> gaussNewton(const DeviceModel& model, Tone& t,
                                         const std::array<double, 4>& want, bool opaque = false) {
    const int dims = opaque ? 3 : 4, tones = opaque ? 4 : 5;
    if (opaque) t[4] = 0.0;
    const std::array<double, 4> w{want[0], want[1], want[2], 100.0 * want[3]};
    auto residual = [&](const Tone& x, std::array<double, 4>& r) {
        const std::array<double, 4> v = evaluate(model, x);
        double e = 0;
        for (int d = 0; d < 4; ++d)
            r[size_t(d)] = d < dims ? v[size_t(d)] - w[size_t(d)] : 0.0;
        for (int d = 0; d < dims; ++d)
            e += r[size_t(d)] * r[size_t(d)];
        return e;
    };
    std::array<double, 4> r;
    double e = residual(t, r);
    double lambda = 1e-2;
    for (int it = 0; it < 60 && e > 1e-8; ++it) {
        double J[4][5] = {};
        for (int j = 0; j < tones; ++j) {
            Tone s = t;
            const double h = t[size_t(j)] > 0.5 ? -1e-5 : 1e-5;
            s[size_t(j)] += h;
            std::array<double, 4> rs;
            residual(s, rs);
            for (int d = 0; d < dims; ++d)
                J[d][j] = (rs[size_t(d)] - r[size_t(d)]) / h;
        }
        bool improved = false;
        for (int attempt = 0; attempt < 10 && !improved; ++attempt) {
            // (J Jᵀ + λ diag(J Jᵀ)) y = −r, step = Jᵀ y.
            double A[4][5] = {};
            for (int a = 0; a < dims; ++a) {
                for (int b = 0; b < dims; ++b) {
                    A[a][b] = 0;
                    for (int j = 0; j < tones; ++j)
                        A[a][b] += J[a][j] * J[b][j];
                }
                A[a][a] += lambda * (A[a][a] + 1e-6);
                A[a][4] = -r[size_t(a)];
            }
            for (int col = 0; col < dims; ++col) {
                int p = col;
                for (int row = col + 1; row < dims; ++row)
                    if (std::abs(A[row][col]) > std::abs(A[p][col])) p = row;
                for (int k = 0; k < 5; ++k)
                    std::swap(A[col][k], A[p][k]);
                if (std::abs(A[col][col]) < 1e-300) break;
                for (int row = 0; row < dims; ++row) {
                    if (row == col) continue;
                    const double f = A[row][col] / A[col][col];
                    for (int k = col; k < 5; ++k)
                        A[row][k] -= f * A[col][k];
                }
            }
            double y[4] = {};
            for (int a = 0; a < dims; ++a)
                y[a] = std::abs(A[a][a]) > 1e-300 ? A[a][4] / A[a][a] : 0.0;
            Tone s = t;
            for (int j = 0; j < tones; ++j) {
                double step = 0;
                for (int a = 0; a < dims; ++a)
                    step += J[a][j] * y[a];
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

/// A grid node the model reaches: its index (inputs L, a, b, α; α fastest) and its value.
struct InGamutNode {
    size_t index = 0;
    std::array<double, 4> labAlpha{}; ///< L, a, b, relative α
};

/// The nodes of an n⁴ grid whose colour a tone with γ = 0 reproduces within ΔE00 0.1 and
/// whose colour and α some tone reproduces within ΔE00 0.1 and |Δα| 0.002: the forward lattice
/// has q tones per dimension; each node tries the 4 lattice tones nearest to it among those
/// binned to it or a neighbour. Also counts the nodes that had any lattice tone
/// nearby (candidates).
/// alphas: the α of each α node (alphaNodes(link)); empty: uniform, i / (n − 1).
inline std::vector<InGamutNode> inGamutNodes(const DeviceModel& model, int n, int q,
                                             size_t* candidates = nullptr,
                                             std::vector<double> alphas = {}) {
    if (alphas.empty())
        for (int i = 0; i < n; ++i)
            alphas.push_back(double(i) / (n - 1));
    // The α node nearest an α.
    auto alphaNode = [&](double alpha) {
        const auto it = std::lower_bound(alphas.begin(), alphas.end(), alpha);
        if (it == alphas.begin()) return 0;
        if (it == alphas.end()) return n - 1;
        const int k = int(it - alphas.begin());
        return alpha - alphas[size_t(k - 1)] < alphas[size_t(k)] - alpha ? k - 1 : k;
    };
    auto nodeIndex = [&](const int c[4]) {
        return ((size_t(c[0]) * n + size_t(c[1])) * n + size_t(c[2])) * n + size_t(c[3]);
    };
    std::vector<std::pair<Tone, std::array<double, 4>>> lattice;
    std::vector<std::vector<uint32_t>> cells(size_t(n) * n * n * n);
    int total = 1;
    for (int d = 0; d < 5; ++d)
        total *= q;
    for (int i = 0; i < total; ++i) {
        Tone t;
        int r = i;
        for (double& x : t)
            x = double(r % q) / (q - 1), r /= q;
        if (!model.translucent() && t[4] > 0) continue;
        glm::dvec3 lab;
        double alpha;
        model.labAlpha(t, lab, alpha);
        const double enc[4] = {lab.x / 100.0, (lab.y + 128.0) / 255.0, (lab.z + 128.0) / 255.0,
                               alpha};
        int c[4];
        bool inside = true;
        for (int d = 0; d < 4; ++d) {
            c[d] = d == 3 ? alphaNode(enc[3]) : int(std::lround(enc[d] * (n - 1)));
            inside = inside && c[d] >= 0 && c[d] < n;
        }
        if (!inside) continue;
        cells[nodeIndex(c)].push_back(uint32_t(lattice.size()));
        lattice.push_back({t, {lab.x, lab.y, lab.z, alpha}});
    }
    // Whether a colour is in G_0: Gauss–Newton at γ = 0 from the four γ = 0 lattice tones
    // nearest to it in CIELAB reaches it within ΔE00 0.1 (-1: not decided yet).
    std::vector<signed char> opaqueColour(size_t(n) * n * n, -1);
    std::vector<size_t> opaqueLattice;
    for (size_t s = 0; s < lattice.size(); ++s)
        if (lattice[s].first[4] == 0.0) opaqueLattice.push_back(s);
    auto inOpaqueGamut = [&](const std::array<double, 4>& want) -> signed char {
        std::vector<std::pair<double, size_t>> close;
        for (size_t s : opaqueLattice) {
            const auto& v = lattice[s].second;
            double d = 0;
            for (int k = 0; k < 3; ++k)
                d += (v[size_t(k)] - want[size_t(k)]) * (v[size_t(k)] - want[size_t(k)]);
            close.push_back({d, s});
        }
        const size_t m = std::min<size_t>(4, close.size());
        std::partial_sort(close.begin(), close.begin() + long(m), close.end());
        for (size_t k = 0; k < m; ++k) {
            Tone t = lattice[close[k].second].first;
            const std::array<double, 4> got = gaussNewton(model, t, want, true);
            if (deltaE2000({got[0], got[1], got[2]}, {want[0], want[1], want[2]}) <= 0.1) return 1;
        }
        return 0;
    };
    std::vector<InGamutNode> nodes;
    size_t near = 0;
    int c[4];
    for (c[0] = 0; c[0] < n; ++c[0])
        for (c[1] = 0; c[1] < n; ++c[1])
            for (c[2] = 0; c[2] < n; ++c[2])
                for (c[3] = 0; c[3] < n; ++c[3]) {
                    const std::array<double, 4> want{
                        100.0 * c[0] / (n - 1), 255.0 * c[1] / (n - 1) - 128.0,
                        255.0 * c[2] / (n - 1) - 128.0, alphas[size_t(c[3])]};
                    std::vector<std::pair<double, uint32_t>> close;
                    for (int k = 0; k < 81; ++k) {
                        int d[4];
                        bool ok = true;
                        for (int j = 0, r = k; j < 4; ++j, r /= 3) {
                            d[j] = c[j] + r % 3 - 1;
                            ok = ok && d[j] >= 0 && d[j] < n;
                        }
                        if (!ok) continue;
                        for (uint32_t s : cells[nodeIndex(d)])
                            close.push_back({weightedDistance(lattice[s].second, want), s});
                    }
                    if (close.empty()) continue;
                    ++near;
                    const size_t colour = nodeIndex(c) / size_t(n);
                    if (opaqueColour[colour] < 0) opaqueColour[colour] = inOpaqueGamut(want);
                    if (!opaqueColour[colour]) continue;
                    std::sort(close.begin(), close.end());
                    for (size_t k = 0; k < std::min<size_t>(4, close.size()); ++k) {
                        Tone t = lattice[close[k].second].first;
                        const std::array<double, 4> got = gaussNewton(model, t, want);
                        if (deltaE2000({got[0], got[1], got[2]}, {want[0], want[1], want[2]}) <=
                                0.1 &&
                            std::abs(got[3] - want[3]) <= 0.002) {
                            nodes.push_back({nodeIndex(c), want});
                            break;
                        }
                    }
                }
    if (candidates) *candidates = near;
    return nodes;
}

/// A node's round trip: its table value through the model, against the node.
struct NodeRoundTrip {
    Tone tone{};         ///< the table's value at the node
    double dE00 = 0.0;   ///< CIELAB ΔE00 between h(tone) and the node
    double dAlpha = 0.0; ///< |α(tone) − the node's α|
};

inline NodeRoundTrip roundTrip(const DeviceModel& model, const DeviceLink& link,
                               const InGamutNode& node) {
    NodeRoundTrip r;
    for (size_t o = 0; o < 5; ++o)
        r.tone[o] = link.table[node.index * 5 + o] / 65535.0;
    glm::dvec3 lab;
    double alpha;
    model.labAlpha(r.tone, lab, alpha);
    const auto& w = node.labAlpha;
    r.dE00 = deltaE2000(lab, {w[0], w[1], w[2]});
    r.dAlpha = std::abs(alpha - w[3]);
    return r;
}

} // namespace metamer::test
