// Inversion p of h over the DeviceLink grid (ALGORITHMS §4 "Separation and LUT"): for each
// Lab node, gamut-map the colour into the opaque gamut (hue-preserving clip towards mid grey),
// separate it at a set of γ levels with the black-generation rule, and then, for each α node,
// pick the γ whose predicted relative α matches (colour first, then the α reachable for that
// colour), interpolating the tones between γ levels. Nodes are visited in snake order within
// each L plane with warm starts, so neighbouring nodes take the same branch of the inverse and
// the table is smooth; planes are independent, so the result does not depend on threads.
#include <metamer/color/Profile.h>

#include <metamer/color/ColorMath.h>
#include <metamer/core/Error.h>

#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <array>
#include <cmath>

namespace metamer {

namespace {

const glm::dvec3 kMidGrey{50.0, 0.0, 0.0};
/// A colour counts as reachable when the model gets within this Euclidean CIELAB distance.
constexpr double kReachable = 0.15;
/// A γ level counts for α selection when its separation is within this ΔE00 of the target.
constexpr double kColourFirst = 1.0;

/// Damped Gauss–Newton (Levenberg–Marquardt) on h_Lab(tone) − target over the free dimensions,
/// kept in the unit box (dimensions at a bound that the gradient pushes out are frozen).
class LabSolver {
public:
    explicit LabSolver(const DeviceModel& model) : mModel(model) {}

    glm::dvec3 lab(const Tone& t) const {
        glm::dvec3 l;
        double a;
        mModel.labAlpha(t, l, a);
        return l;
    }

    /// Returns the remaining Euclidean Lab error; t is updated in place.
    double solve(Tone& t, const glm::dvec3& target, const std::vector<int>& freeDims) const {
        glm::dvec3 r = lab(t) - target;
        double err = glm::length(r);
        double lambda = 1e-3;
        for (int iter = 0; iter < 40 && err > 1e-4; ++iter) {
            // Forward-difference Jacobian (backward at the upper bound).
            std::array<glm::dvec3, 4> J;
            const size_t n = freeDims.size();
            for (size_t i = 0; i < n; ++i) {
                Tone s = t;
                const size_t d = size_t(freeDims[i]);
                const double h = t[d] > 1.0 - 1e-4 ? -1e-4 : 1e-4;
                s[d] += h;
                J[i] = (lab(s) - target - r) / h;
            }
            std::array<bool, 4> active{};
            std::array<double, 4> g{};
            for (size_t i = 0; i < n; ++i) {
                g[i] = glm::dot(J[i], r);
                const double v = t[size_t(freeDims[i])];
                active[i] = !((v <= 0.0 && g[i] > 0) || (v >= 1.0 && g[i] < 0));
            }
            bool improved = false;
            for (int attempt = 0; attempt < 8 && !improved; ++attempt) {
                std::array<double, 4> step{};
                if (!solveNormal(J, g, active, n, lambda, step)) break;
                Tone s = t;
                for (size_t i = 0; i < n; ++i)
                    s[size_t(freeDims[i])] =
                        std::clamp(s[size_t(freeDims[i])] + step[i], 0.0, 1.0);
                const glm::dvec3 rs = lab(s) - target;
                const double es = glm::length(rs);
                if (es < err) {
                    improved = true;
                    const double gain = err - es;
                    t = s, r = rs, err = es;
                    lambda = std::max(1e-7, lambda / 4);
                    if (gain < 1e-6) iter = 1000; // converged to a bound
                } else {
                    lambda *= 8;
                }
            }
            if (!improved) break;
        }
        return err;
    }

private:
    /// (JᵀJ + λ diag) δ = −g over the active dimensions (Gaussian elimination, n ≤ 4).
    static bool solveNormal(const std::array<glm::dvec3, 4>& J, const std::array<double, 4>& g,
                            const std::array<bool, 4>& active, size_t n, double lambda,
                            std::array<double, 4>& step) {
        std::array<size_t, 4> idx{};
        size_t m = 0;
        for (size_t i = 0; i < n; ++i)
            if (active[i]) idx[m++] = i;
        if (m == 0) return false;
        double A[4][5] = {};
        for (size_t i = 0; i < m; ++i) {
            for (size_t j = 0; j < m; ++j) A[i][j] = glm::dot(J[idx[i]], J[idx[j]]);
            A[i][i] += lambda * (A[i][i] + 1e-3);
            A[i][m] = -g[idx[i]];
        }
        for (size_t c = 0; c < m; ++c) {
            size_t p = c;
            for (size_t r = c + 1; r < m; ++r)
                if (std::abs(A[r][c]) > std::abs(A[p][c])) p = r;
            if (std::abs(A[p][c]) < 1e-15) return false;
            for (size_t k = 0; k <= m; ++k) std::swap(A[c][k], A[p][k]);
            for (size_t r = 0; r < m; ++r) {
                if (r == c) continue;
                const double f = A[r][c] / A[c][c];
                for (size_t k = c; k <= m; ++k) A[r][k] -= f * A[c][k];
            }
        }
        step.fill(0.0);
        for (size_t i = 0; i < m; ++i) step[idx[i]] = A[i][m] / A[i][i];
        return true;
    }

    const DeviceModel& mModel;
};

const std::vector<int> kCmyk{0, 1, 2, 3};
const std::vector<int> kCmy{0, 1, 2};

/// Starting points tried when a warm start does not reach the colour.
const Tone kStarts[] = {{0.1, 0.1, 0.1, 0.0, 0}, {0.5, 0.5, 0.5, 0.2, 0}, {0.8, 0.1, 0.1, 0.1, 0},
                        {0.1, 0.8, 0.1, 0.1, 0}, {0.1, 0.1, 0.8, 0.1, 0}, {0.8, 0.8, 0.8, 0.8, 0},
                        {0.6, 0.6, 0.1, 0.1, 0}, {0.1, 0.6, 0.6, 0.1, 0}, {0.6, 0.1, 0.6, 0.1, 0}};

/// Best CMYK (γ fixed) for a colour: warm start first, then the fixed starts.
double solveCmyk(const LabSolver& solver, Tone& t, const glm::dvec3& target) {
    double err = solver.solve(t, target, kCmyk);
    if (err <= kReachable) return err;
    for (const Tone& s0 : kStarts) {
        Tone s = s0;
        s[4] = t[4];
        const double e = solver.solve(s, target, kCmyk);
        if (e < err) err = e, t = s;
        if (err <= kReachable) break;
    }
    return err;
}

/// Whether CMY reach the colour with K fixed at k; the solution is left in t.
bool cmyReaches(const LabSolver& solver, Tone& t, const glm::dvec3& target, double k) {
    t[3] = k;
    return solver.solve(t, target, kCmy) <= kReachable;
}

/// The separation of a reachable colour at one γ by the black-generation rule.
Tone separate(const LabSolver& solver, const Tone& feasible, const glm::dvec3& target,
              double blackGeneration) {
    // [Kmin, Kmax] by bisection from the feasible point (the feasible K form an interval).
    Tone lowSolution = feasible;
    double kmin = feasible[3];
    {
        Tone t = feasible;
        if (cmyReaches(solver, t, target, 0.0)) {
            kmin = 0.0, lowSolution = t;
        } else {
            double lo = 0.0, hi = feasible[3];
            for (int i = 0; i < 7; ++i) {
                const double mid = 0.5 * (lo + hi);
                Tone s = lowSolution;
                if (cmyReaches(solver, s, target, mid)) hi = mid, lowSolution = s;
                else lo = mid;
            }
            kmin = hi;
        }
    }
    if (blackGeneration <= 0.0) return lowSolution;
    Tone highSolution = feasible;
    double kmax = feasible[3];
    {
        Tone t = feasible;
        if (cmyReaches(solver, t, target, 1.0)) {
            kmax = 1.0, highSolution = t;
        } else {
            double lo = feasible[3], hi = 1.0;
            for (int i = 0; i < 7; ++i) {
                const double mid = 0.5 * (lo + hi);
                Tone s = highSolution;
                if (cmyReaches(solver, s, target, mid)) lo = mid, highSolution = s;
                else hi = mid;
            }
            kmax = lo;
        }
    }
    const double k = kmin + blackGeneration * (kmax - kmin);
    Tone t = blackGeneration < 0.5 ? lowSolution : highSolution;
    cmyReaches(solver, t, target, k);
    return t;
}

/// Hue-preserving gamut mapping into the opaque gamut: the farthest point on the segment from
/// mid grey to the colour that the model reaches at γ = 0.
glm::dvec3 gamutMap(const LabSolver& solver, const glm::dvec3& target, Tone& warm) {
    Tone t = warm;
    t[4] = 0.0;
    if (solveCmyk(solver, t, target) <= kReachable) {
        warm = t;
        return target;
    }
    double lo = 0.0, hi = 1.0;
    Tone best = t;
    for (int i = 0; i < 12; ++i) {
        const double mid = 0.5 * (lo + hi);
        Tone s = best;
        if (solveCmyk(solver, s, kMidGrey + mid * (target - kMidGrey)) <= kReachable)
            lo = mid, best = s;
        else
            hi = mid;
    }
    warm = best;
    return kMidGrey + lo * (target - kMidGrey);
}

struct GammaSeparation {
    Tone tone{};
    double alpha = 0.0;
    double dE00 = 0.0;
};

} // namespace

DeviceLink buildDeviceLink(const PrinterModel& printer, const ProfileOptions& options) {
    if (options.gridSize < 2 || options.gridSize > 33)
        throw InputError("profile: grid size " + std::to_string(options.gridSize) +
                         " is outside 2..33");
    const DeviceModel model(printer);
    const LabSolver solver(model);
    const int n = options.gridSize;
    const int gammaLevels = model.translucent() ? std::max(2, options.gammaSamples) : 1;
    DeviceLink link;
    link.gridSize = n;
    link.printer = printer;
    link.options = options;
    link.table.assign(size_t(n) * n * n * n * 5, 0);

    tbb::parallel_for(0, n, [&](int li) {
        std::vector<Tone> warm(size_t(gammaLevels), Tone{0.2, 0.2, 0.2, 0.0, 0.0});
        Tone gamutWarm{0.2, 0.2, 0.2, 0.0, 0.0};
        std::vector<GammaSeparation> sep(static_cast<size_t>(gammaLevels));
        for (int ai = 0; ai < n; ++ai)
            for (int bs = 0; bs < n; ++bs) {
                const int bi = ai % 2 ? n - 1 - bs : bs; // snake order
                const glm::dvec3 node{100.0 * li / (n - 1), 255.0 * ai / (n - 1) - 128.0,
                                      255.0 * bi / (n - 1) - 128.0};
                const glm::dvec3 target = gamutMap(solver, node, gamutWarm);
                for (int g = 0; g < gammaLevels; ++g) {
                    Tone t = warm[size_t(g)];
                    t[4] = gammaLevels > 1 ? double(g) / (gammaLevels - 1) : 0.0;
                    const double err = solveCmyk(solver, t, target);
                    if (err <= kReachable) t = separate(solver, t, target, options.blackGeneration);
                    warm[size_t(g)] = t;
                    glm::dvec3 lab;
                    double alpha;
                    model.labAlpha(t, lab, alpha);
                    sep[size_t(g)] = {t, alpha, deltaE2000(lab, target)};
                }
                // Colour first: only γ levels that reproduce the colour compete on α.
                double bestError = sep[0].dE00;
                for (const auto& s : sep) bestError = std::min(bestError, s.dE00);
                const double limit = std::max(kColourFirst, bestError + 1e-9);
                for (int alphaIndex = 0; alphaIndex < n; ++alphaIndex) {
                    const double want = double(alphaIndex) / (n - 1);
                    Tone chosen = sep[0].tone;
                    bool found = false;
                    for (int g = 0; g + 1 < gammaLevels && !found; ++g) {
                        const auto& s0 = sep[size_t(g)];
                        const auto& s1 = sep[size_t(g + 1)];
                        if (s0.dE00 > limit || s1.dE00 > limit) continue;
                        const double lo = std::min(s0.alpha, s1.alpha),
                                     hi = std::max(s0.alpha, s1.alpha);
                        if (want < lo || want > hi) continue;
                        const double u =
                            hi - lo > 1e-12 ? (want - s0.alpha) / (s1.alpha - s0.alpha) : 0.0;
                        for (size_t c = 0; c < 5; ++c)
                            chosen[c] = s0.tone[c] + u * (s1.tone[c] - s0.tone[c]);
                        found = true;
                    }
                    if (!found) { // α out of reach for this colour: the nearest reachable α
                        double bestGap = 1e9;
                        for (const auto& s : sep) {
                            if (s.dE00 > limit) continue;
                            const double gap = std::abs(s.alpha - want);
                            if (gap < bestGap) bestGap = gap, chosen = s.tone;
                        }
                    }
                    const size_t node4 =
                        ((size_t(li) * n + size_t(ai)) * n + size_t(bi)) * n + size_t(alphaIndex);
                    for (size_t c = 0; c < 5; ++c)
                        link.table[node4 * 5 + c] = uint16_t(
                            std::lround(std::clamp(chosen[c], 0.0, 1.0) * 65535.0));
                }
            }
    });
    return link;
}

ModelCheck checkPrinterModel(const PrinterModel& model, const PatchSet& measured) {
    ModelCheck check;
    check.patches = measured.patches.size();
    check.hasAlpha = model.hasAlpha() && measured.hasAlpha;
    std::vector<double> dE;
    for (const Patch& p : measured.patches) {
        glm::dvec3 xyz;
        double alpha;
        model.predict(p.tone, xyz, alpha);
        dE.push_back(deltaE2000(xyzToLab(xyz), xyzToLab(p.xyz)));
        if (check.hasAlpha) {
            const double d = std::abs(alpha - p.alpha);
            check.dAlphaMean += d / double(measured.patches.size());
            check.dAlphaMax = std::max(check.dAlphaMax, d);
        }
    }
    if (dE.empty()) return check;
    std::sort(dE.begin(), dE.end());
    for (double d : dE) check.dE00Mean += d / double(dE.size());
    auto quantile = [&](double q) {
        const double pos = q * double(dE.size() - 1);
        const size_t k = size_t(pos);
        return k + 1 < dE.size() ? dE[k] + (pos - double(k)) * (dE[k + 1] - dE[k]) : dE[k];
    };
    check.dE00Median = quantile(0.5);
    check.dE00P95 = quantile(0.95);
    check.dE00Max = dE.back();
    return check;
}

} // namespace metamer
