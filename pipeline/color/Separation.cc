// Inversion p of h over the DeviceLink grid (docs/design.md §"Separation"), colour first, then α.
// For each Lab node:
//  1. gamut-map the colour into what the printer reaches at any γ (hue-preserving clip towards
//     mid grey, bisecting on reachability);
//  2. find the α range of the colour's fibre (the tones that give the colour: five tones, three
//     constraints): starts from the opaque separation and from lattice tones of every γ level,
//     slides towards α = 0 and 1, and a stepwise walk down in α from the least opaque ones — the
//     fibre falls apart into pieces (CMY at low γ; K with little CMY at high γ) and α is flat
//     where tones are more opaque than the opaque white, hence the unclipped α in the solver;
//  3. for each α node, clip α to the range, solve all five tones for colour and α, and move
//     along the remaining one-dimensional family of tones to the K of the black-generation rule.
// Planes of L are independent, so the result does not depend on threads.
#include <metamer/color/Profile.h>

#include <metamer/color/ColorMath.h>
#include <metamer/core/Error.h>

#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>
#include <glm/vec4.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

namespace metamer {

namespace {

const glm::dvec3 kMidGrey{50.0, 0.0, 0.0};
/// A colour counts as reachable when the model gets within this Euclidean CIELAB distance.
constexpr double kReachable = 0.15;

/// Weight of α in the residual: an α error of 0.01 weighs like one CIELAB unit.
constexpr double kAlphaWeight = 100.0;
/// An α counts as reached when the model gets within this of it.
constexpr double kAlphaReached = 0.0015;

/// Damped Gauss–Newton (Levenberg–Marquardt) on h(tone) − target over the free dimensions,
/// kept in the unit box (dimensions at a bound that the gradient pushes out are frozen). The
/// residual is CIELAB, plus kAlphaWeight · (α − wanted α) when an α is wanted.
class LabSolver {
public:
    explicit LabSolver(const DeviceModel& model) : mModel(model) {}

    /// α unclipped (DeviceModel::relativeAlphaUnclipped): the solver needs its gradient.
    void labAlpha(const Tone& t, glm::dvec3& lab, double& alpha) const {
        mModel.labAlphaUnclipped(t, lab, alpha);
    }

    /// α clipped to 0..1, as the table's α input.
    void labAlphaClipped(const Tone& t, glm::dvec3& lab, double& alpha) const {
        mModel.labAlpha(t, lab, alpha);
    }

    glm::dvec3 lab(const Tone& t) const {
        glm::dvec3 l;
        double a;
        mModel.labAlpha(t, l, a);
        return l;
    }

    /// Colour only: returns the remaining Euclidean Lab error; t is updated in place.
    double solve(Tone& t, const glm::dvec3& target, const std::vector<int>& freeDims) const {
        const glm::dvec4 r = run(t, glm::dvec4(target, 0.0), 0.0, freeDims);
        return glm::length(glm::dvec3(r));
    }

    /// Colour and α (α weighted by `weight`): returns the residual (Lab, α − wanted α).
    glm::dvec4 solve(Tone& t, const glm::dvec3& target, double alpha,
                     const std::vector<int>& freeDims, double weight = kAlphaWeight) const {
        glm::dvec4 r = run(t, glm::dvec4(target, weight * alpha), weight, freeDims);
        r.w /= weight;
        return r;
    }

private:
    glm::dvec4 residual(const Tone& t, const glm::dvec4& target, double weight) const {
        glm::dvec3 l;
        double a;
        mModel.labAlphaUnclipped(t, l, a);
        return glm::dvec4(l, weight * a) - target;
    }

    glm::dvec4 run(Tone& t, const glm::dvec4& target, double withAlpha,
                   const std::vector<int>& freeDims) const {
        glm::dvec4 r = residual(t, target, withAlpha);
        double err = glm::length(r);
        double lambda = 1e-3;
        for (int iter = 0; iter < 40 && err > 1e-4; ++iter) {
            // Forward-difference Jacobian (backward at the upper bound).
            std::array<glm::dvec4, 5> J;
            const size_t n = freeDims.size();
            for (size_t i = 0; i < n; ++i) {
                Tone s = t;
                const size_t d = size_t(freeDims[i]);
                const double h = t[d] > 1.0 - 1e-4 ? -1e-4 : 1e-4;
                s[d] += h;
                J[i] = (residual(s, target, withAlpha) - r) / h;
            }
            std::array<bool, 5> active{};
            std::array<double, 5> g{};
            for (size_t i = 0; i < n; ++i) {
                g[i] = glm::dot(J[i], r);
                const double v = t[size_t(freeDims[i])];
                active[i] = !((v <= 0.0 && g[i] > 0) || (v >= 1.0 && g[i] < 0));
            }
            bool improved = false;
            for (int attempt = 0; attempt < 8 && !improved; ++attempt) {
                std::array<double, 5> step{};
                if (!solveNormal(J, g, active, n, lambda, step)) break;
                Tone s = t;
                for (size_t i = 0; i < n; ++i)
                    s[size_t(freeDims[i])] = std::clamp(s[size_t(freeDims[i])] + step[i], 0.0, 1.0);
                const glm::dvec4 rs = residual(s, target, withAlpha);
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
        return r;
    }

    /// (JᵀJ + λ diag) δ = −g over the active dimensions (Gaussian elimination, n ≤ 5; with
    /// five tones and four residuals the damping makes the system regular).
    static bool solveNormal(const std::array<glm::dvec4, 5>& J, const std::array<double, 5>& g,
                            const std::array<bool, 5>& active, size_t n, double lambda,
                            std::array<double, 5>& step) {
        std::array<size_t, 5> idx{};
        size_t m = 0;
        for (size_t i = 0; i < n; ++i)
            if (active[i]) idx[m++] = i;
        if (m == 0) return false;
        double A[5][6] = {};
        for (size_t i = 0; i < m; ++i) {
            for (size_t j = 0; j < m; ++j)
                A[i][j] = glm::dot(J[idx[i]], J[idx[j]]);
            A[i][i] += lambda * (A[i][i] + 1e-3);
            A[i][m] = -g[idx[i]];
        }
        for (size_t c = 0; c < m; ++c) {
            size_t p = c;
            for (size_t r = c + 1; r < m; ++r)
                if (std::abs(A[r][c]) > std::abs(A[p][c])) p = r;
            if (std::abs(A[p][c]) < 1e-15) return false;
            for (size_t k = 0; k <= m; ++k)
                std::swap(A[c][k], A[p][k]);
            for (size_t r = 0; r < m; ++r) {
                if (r == c) continue;
                const double f = A[r][c] / A[c][c];
                for (size_t k = c; k <= m; ++k)
                    A[r][k] -= f * A[c][k];
            }
        }
        step.fill(0.0);
        for (size_t i = 0; i < m; ++i)
            step[idx[i]] = A[i][m] / A[i][i];
        return true;
    }

    const DeviceModel& mModel;
};

const std::vector<int> kCmyk{0, 1, 2, 3};
const std::vector<int> kCmy{0, 1, 2};
const std::vector<int> kCmyGamma{0, 1, 2, 4};
const std::vector<int> kAllTones{0, 1, 2, 3, 4};

/// Forward samples of h at one γ level on a CMYK lattice: the seeds of every solve. Starting
/// from the sample nearest the target in CIELAB, a local solve lands on the branch of the
/// inverse that the colour belongs to, whatever node was solved before, so neighbouring nodes
/// agree and the table is smooth where the inverse is.
class SeedLattice {
public:
    static constexpr int kN = 9; // samples per ink (K outermost: index ((k·N + c)·N + m)·N + y)

    SeedLattice(const LabSolver& solver, double gamma) : mLab(size_t(kN) * kN * kN * kN) {
        size_t i = 0;
        for (int k = 0; k < kN; ++k)
            for (int c = 0; c < kN; ++c)
                for (int m = 0; m < kN; ++m)
                    for (int y = 0; y < kN; ++y)
                        mLab[i++] = solver.lab(tone(size_t(k), c, m, y, gamma));
        mGamma = gamma;
    }

    /// The lattice tone nearest the target, over all K (kLevel < 0) or at one K level.
    Tone nearest(const glm::dvec3& target, int kLevel = -1) const {
        const size_t per = size_t(kN) * kN * kN;
        const size_t b = kLevel < 0 ? 0 : size_t(kLevel) * per;
        const size_t e = kLevel < 0 ? mLab.size() : b + per;
        size_t best = b;
        double bestD = 1e300;
        for (size_t i = b; i < e; ++i) {
            const glm::dvec3 d = mLab[i] - target;
            const double dd = glm::dot(d, d);
            if (dd < bestD) bestD = dd, best = i;
        }
        const int y = int(best % kN), m = int(best / kN % kN), c = int(best / (kN * kN) % kN);
        return tone(best / per, c, m, y, mGamma);
    }

private:
    static Tone tone(size_t k, int c, int m, int y, double gamma) {
        return {double(c) / (kN - 1), double(m) / (kN - 1), double(y) / (kN - 1),
                double(k) / (kN - 1), gamma};
    }
    std::vector<glm::dvec3> mLab;
    double mGamma = 0.0;
};

/// Forward samples h(t) of a tone lattice (kN per ink at every γ level of the seed lattices),
/// binned by CIELAB in cubes of kCell units: the tones nearest a colour, or a colour and an α,
/// over every γ and piece of the colour's family of tones, where a walk from one start would
/// stay on one piece.
class ForwardIndex {
public:
    static constexpr int kN = 9;
    static constexpr double kCell = 5.0;

    ForwardIndex(const LabSolver& solver, int gammaLevels) {
        std::vector<Sample> all;
        for (int g = 0; g < gammaLevels; ++g)
            for (int k = 0; k < kN; ++k)
                for (int c = 0; c < kN; ++c)
                    for (int m = 0; m < kN; ++m)
                        for (int y = 0; y < kN; ++y) {
                            Sample s;
                            s.tone = {double(c) / (kN - 1), double(m) / (kN - 1),
                                      double(y) / (kN - 1), double(k) / (kN - 1),
                                      gammaLevels > 1 ? double(g) / (gammaLevels - 1) : 0.0};
                            solver.labAlphaClipped(s.tone, s.lab, s.alpha);
                            all.push_back(s);
                        }
        // Counting sort by cell (CSR), so a cell's samples are contiguous.
        mStart.assign(kCells + 1, 0);
        for (const Sample& s : all)
            ++mStart[cellOf(s.lab) + 1];
        for (size_t i = 0; i < kCells; ++i)
            mStart[i + 1] += mStart[i];
        std::vector<uint32_t> fill(mStart.begin(), mStart.end() - 1);
        mSamples.resize(all.size());
        for (const Sample& s : all)
            mSamples[fill[cellOf(s.lab)]++] = s;
    }

    /// Up to k tones whose colour lies within `radius` of the target, nearest first by the
    /// distance in (L, a, b, kAlphaWeight · α) (ties by order).
    std::vector<Tone> nearest(const glm::dvec3& target, double alpha, size_t k,
                              double radius) const {
        std::vector<std::pair<double, uint32_t>> found;
        const int r = int(std::ceil(radius / kCell));
        const int ci[3] = {axis(target.x, 0.0), axis(target.y, -128.0), axis(target.z, -128.0)};
        for (int i = std::max(0, ci[0] - r); i <= std::min(kL - 1, ci[0] + r); ++i)
            for (int j = std::max(0, ci[1] - r); j <= std::min(kAB - 1, ci[1] + r); ++j)
                for (int l = std::max(0, ci[2] - r); l <= std::min(kAB - 1, ci[2] + r); ++l) {
                    const size_t cell = (size_t(i) * kAB + size_t(j)) * kAB + size_t(l);
                    for (uint32_t s = mStart[cell]; s < mStart[cell + 1]; ++s) {
                        const glm::dvec3 d = mSamples[s].lab - target;
                        const double dd = glm::dot(d, d);
                        if (dd > radius * radius) continue;
                        const double da = kAlphaWeight * (mSamples[s].alpha - alpha);
                        found.push_back({dd + da * da, s});
                    }
                }
        const size_t n = std::min(k, found.size());
        std::partial_sort(found.begin(), found.begin() + ptrdiff_t(n), found.end());
        std::vector<Tone> out;
        for (size_t i = 0; i < n; ++i)
            out.push_back(mSamples[found[i].second].tone);
        return out;
    }

private:
    struct Sample {
        glm::dvec3 lab;
        double alpha;
        Tone tone;
    };
    static constexpr int kL = 21, kAB = 52; // 0..105 and −128..132 in cells of 5
    static constexpr size_t kCells = size_t(kL) * kAB * kAB;
    static int axis(double v, double lo) {
        return std::clamp(int(std::floor((v - lo) / kCell)), 0, lo < 0 ? kAB - 1 : kL - 1);
    }
    static size_t cellOf(const glm::dvec3& lab) {
        return (size_t(axis(lab.x, 0.0)) * kAB + size_t(axis(lab.y, -128.0))) * kAB +
               size_t(axis(lab.z, -128.0));
    }
    std::vector<Sample> mSamples;
    std::vector<uint32_t> mStart;
};

/// Forward samples farther than this (CIELAB units) from a colour are no useful start.
constexpr double kSeedRadius = 10.0;

/// Solves for a colour at one γ level from the warm start and from the nearest lattice seed;
/// returns the best error, the tone in t.
double solveFrom(const LabSolver& solver, const SeedLattice& seeds, Tone& t,
                 const glm::dvec3& target) {
    Tone s = seeds.nearest(target);
    s[4] = t[4];
    double err = solver.solve(t, target, kCmyk);
    if (err <= kReachable) return err;
    const double e = solver.solve(s, target, kCmyk);
    if (e < err) err = e, t = s;
    return err;
}

/// CMY with K fixed: from the given start and from the nearest lattice seed at that K level.
double solveCmy(const LabSolver& solver, const SeedLattice& seeds, Tone& t,
                const glm::dvec3& target, double k) {
    t[3] = k;
    double err = solver.solve(t, target, kCmy);
    if (err <= kReachable) return err;
    Tone s = seeds.nearest(target, int(std::lround(k * (SeedLattice::kN - 1))));
    s[3] = k;
    s[4] = t[4];
    const double e = solver.solve(s, target, kCmy);
    if (e < err) err = e, t = s;
    return err;
}

/// The least (or, from above, the greatest) K with which CMY reach the colour: scan the
/// lattice's K levels, then bisect the step where reachability changes. False if no K does.
bool extremeBlack(const LabSolver& solver, const SeedLattice& seeds, const Tone& start,
                  const glm::dvec3& target, bool fromAbove, Tone& out) {
    const int n = SeedLattice::kN;
    Tone reached = start;
    int found = -1;
    for (int j = 0; j < n && found < 0; ++j) {
        const int level = fromAbove ? n - 1 - j : j;
        Tone t = reached;
        if (solveCmy(solver, seeds, t, target, double(level) / (n - 1)) <= kReachable)
            found = level, reached = t;
    }
    if (found < 0) return false;
    const int outside = fromAbove ? found + 1 : found - 1;
    if (outside >= 0 && outside < n) {
        double in = double(found) / (n - 1), out_ = double(outside) / (n - 1);
        for (int i = 0; i < 7; ++i) {
            const double mid = 0.5 * (in + out_);
            Tone t = reached;
            if (solveCmy(solver, seeds, t, target, mid) <= kReachable)
                in = mid, reached = t;
            else
                out_ = mid;
        }
    }
    out = reached;
    return true;
}

/// The separation of a colour at one γ by the black-generation rule; err is the remaining
/// CIELAB error (> kReachable: the colour is out of reach at this γ, least squares then).
Tone separate(const LabSolver& solver, const SeedLattice& seeds, const Tone& warm,
              const glm::dvec3& target, double blackGeneration, double& err) {
    Tone low;
    if (!extremeBlack(solver, seeds, warm, target, false, low)) {
        Tone t = warm;
        err = solveFrom(solver, seeds, t, target);
        return t;
    }
    err = glm::length(solver.lab(low) - target);
    if (blackGeneration <= 0.0) return low;
    Tone high;
    if (!extremeBlack(solver, seeds, low, target, true, high)) return low;
    // The rule's K, from the nearer end and then the other; the K that reach a colour need
    // not form one interval, so if neither solve reaches it, the least K (which does).
    const double k = low[3] + blackGeneration * (high[3] - low[3]);
    for (const Tone& from :
         blackGeneration < 0.5 ? std::array<Tone, 2>{low, high} : std::array<Tone, 2>{high, low}) {
        Tone t = from;
        if (solveCmy(solver, seeds, t, target, k) <= kReachable) {
            err = glm::length(solver.lab(t) - target);
            return t;
        }
    }
    return low;
}

/// Whether the model reaches a colour in the opaque gamut G_0, which after q every γ level
/// shares (paper §5.3), from the warm start at γ = 0 and the opaque lattice. t: the tone found.
bool reachable(const LabSolver& solver, const SeedLattice& opaqueSeeds, Tone& t,
               const glm::dvec3& target) {
    t[4] = 0.0;
    return solveFrom(solver, opaqueSeeds, t, target) <= kReachable;
}

/// Hue-preserving gamut mapping into G_0: the farthest point on the segment from mid grey to
/// the colour that is reached (bisection). Eq. 6 stretches every γ-gamut onto G_0, so a colour
/// of G_0 is reached at every γ (up to the boundary descriptors' accuracy) and has the opaque
/// separation at α = 1. Colours that only translucent tones reach — where the stretched
/// boundary, blended between bin maxima, lies outside G_0, or eq. 4 lifts a colour lighter
/// than its γ's white past L* 100 — are mapped too: as targets they put neighbouring α = 1
/// nodes on tones of γ = 0 and γ ≈ 0.5, and p gave colours up to 10 ΔE00 off between them
/// (docs/benchmarks-log.md).
glm::dvec3 gamutMap(const LabSolver& solver, const SeedLattice& opaqueSeeds,
                    const glm::dvec3& target, Tone& warm) {
    Tone t = warm;
    if (reachable(solver, opaqueSeeds, t, target)) {
        warm = t;
        return target;
    }
    double lo = 0.0, hi = 1.0;
    Tone best = opaqueSeeds.nearest(kMidGrey);
    for (int i = 0; i < 12; ++i) {
        const double mid = 0.5 * (lo + hi);
        Tone s = best;
        if (reachable(solver, opaqueSeeds, s, kMidGrey + mid * (target - kMidGrey)))
            lo = mid, best = s;
        else
            hi = mid;
    }
    warm = best;
    return kMidGrey + lo * (target - kMidGrey);
}

/// α weight while pushing α to an end of its range: light, so the colour stays nearly exact
/// and the solve slides along the colour's fibre.
constexpr double kSlideWeight = 3.0;

/// Whether a residual (Lab, α) reproduces the colour and the α.
bool reaches(const glm::dvec4& residual) {
    return glm::length(glm::dvec3(residual)) <= kReachable && std::abs(residual.w) <= kAlphaReached;
}

/// A near miss: where the tones for a colour and an α press an ink against its bound, a solve
/// can stop just past kReachable in colour with α exact, which is far nearer the node than the
/// exact colour an α step off. At most this far (CIELAB units; ΔE00 about 0.1).
constexpr double kNearMiss = 2.0 * kReachable;

/// Whether a residual (Lab, α) is a near miss: α reached, the colour within kNearMiss.
bool nearlyReaches(const glm::dvec4& residual) {
    return glm::length(glm::dvec3(residual)) <= kNearMiss && std::abs(residual.w) <= kAlphaReached;
}

/// The α beyond the colour's found range, from the range's end tone: the tone if the solve
/// is a near miss, else the end tone itself.
Tone rangeEnd(const LabSolver& solver, const Tone& end, const glm::dvec3& target, double alpha) {
    Tone t = end;
    return nearlyReaches(solver.solve(t, target, alpha, kAllTones)) ? t : end;
}

double alphaOf(const LabSolver& solver, const Tone& t) {
    glm::dvec3 lab;
    double alpha;
    solver.labAlpha(t, lab, alpha);
    return alpha;
}

/// The colour's reachable α range and the tones at its ends.
struct AlphaRange {
    std::vector<std::pair<double, Tone>> points; ///< tones found that give the colour, with α
    Tone lowTone{}, highTone{};
    double low = 1e300, high = -1e300;
    bool any = false;
};

/// Pushes α towards `goal` (0 or 1) along the colour's fibre from several starts (all five
/// tones free, α lightly weighted), then puts the colour back exactly with CMY at the K and γ
/// reached. Colour first: only tones that reproduce the colour count. `previous`: the tones
/// the previous node (a neighbour) reached, with their α; each is solved for this colour at
/// its α, so a piece of the family that the neighbour found is not lost here.
AlphaRange alphaRange(const LabSolver& solver, const std::vector<SeedLattice>& seeds,
                      const ForwardIndex& index, const glm::dvec3& target, const Tone& opaque,
                      const std::vector<std::pair<double, Tone>>& previous) {
    AlphaRange range;
    // The colour's fibre can fall apart into pieces (e.g. CMY at low γ, K and little CMY at
    // high γ), so the slides start from the nearest lattice tone of every γ level too.
    std::vector<Tone> starts{opaque};
    for (const SeedLattice& level : seeds)
        starts.push_back(level.nearest(target));
    // Black with little CMY at the clearest γ levels: the least opaque piece of many fibres.
    for (size_t g = seeds.size() > 3 ? seeds.size() - 3 : 0; g < seeds.size(); ++g)
        for (int k : {1, 2, 4})
            starts.push_back(seeds[g].nearest(target, k));
    // The forward samples nearest the colour at α = 0, 0.1, …, 1: every piece of the family
    // that the lattice comes near.
    std::vector<std::pair<double, Tone>> alphaSeeds;
    for (int a = 0; a <= 10; ++a)
        for (const Tone& f : index.nearest(target, 0.1 * a, 1, kSeedRadius)) {
            starts.push_back(f);
            if (a < 10) alphaSeeds.push_back({0.1 * a, f});
        }
    auto record = [&](const Tone& t) {
        const double alpha = alphaOf(solver, t);
        range.points.push_back({alpha, t});
        if (alpha < range.low) range.low = alpha, range.lowTone = t;
        if (alpha > range.high) range.high = alpha, range.highTone = t;
        range.any = true;
    };
    // CMY again for the colour at the K and γ a tone has, else CMYK at its γ: whether the colour
    // is reached there.
    // (K free as well: a lattice seed's K may be too dark for the colour at its γ.)
    auto project = [&](Tone& t) {
        const size_t level = size_t(std::lround(t[4] * double(seeds.size() - 1)));
        const Tone start = t;
        if (solveCmy(solver, seeds[level], t, target, t[3]) <= kReachable) return true;
        if (solveFrom(solver, seeds[level], t, target) <= kReachable) return true;
        t = start; // γ free too: the colour may lie just past this γ level's reach
        return solver.solve(t, target, kAllTones) <= kReachable;
    };
    // Each start, put on the colour, is a point of the colour's fibre (the same lattice tone
    // is often nearest for several α or γ levels: each once).
    std::sort(starts.begin(), starts.end());
    starts.erase(std::unique(starts.begin(), starts.end()), starts.end());
    std::vector<std::pair<double, Tone>> onColour;
    for (const Tone& start : starts) {
        Tone from = start;
        if (!project(from)) continue;
        record(from);
        onColour.push_back({range.points.back().first, from});
    }
    // From the three least opaque of them, follow the fibre towards α = 0 in steps (halved
    // when a step does not reach the colour and its α), so the α range is found even where
    // the fibre bends or narrows. A step that fails is tried once more from the tone with a
    // little more black and γ: at K = 0 the solver stays on the bound, while the piece of
    // the family that goes on towards α = 0 trades CMY for K and γ.
    std::sort(onColour.begin(), onColour.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    // Many starts land on the same tone: walk from three different ones.
    auto same = [](const Tone& x, const Tone& y) {
        for (size_t c = 0; c < 5; ++c)
            if (std::abs(x[c] - y[c]) > 1e-3) return false;
        return true;
    };
    std::vector<std::pair<double, Tone>> distinct;
    for (const auto& p : onColour)
        if (std::none_of(distinct.begin(), distinct.end(),
                         [&](const auto& q) { return same(p.second, q.second); }))
            distinct.push_back(p);
    onColour.swap(distinct);
    for (size_t i = 0; i < std::min<size_t>(onColour.size(), 3); ++i) {
        Tone t = onColour[i].second;
        double alpha = std::min(onColour[i].first, 1.0), step = 0.1;
        while (step >= 0.01 && alpha > 0.0) {
            const double want = std::max(0.0, alpha - step);
            Tone s = t;
            bool ok = reaches(solver.solve(s, target, want, kAllTones));
            if (!ok) {
                s = t;
                s[3] = std::min(1.0, s[3] + 0.03);
                s[4] = std::min(1.0, s[4] + 0.05);
                ok = reaches(solver.solve(s, target, want, kAllTones));
            }
            if (ok) {
                t = s, alpha = want;
                record(t);
            } else {
                step *= 0.5;
            }
        }
    }
    for (const auto& [alpha, tone] : previous) {
        Tone t = tone;
        if (reaches(solver.solve(t, target, alpha, kAllTones))) record(t);
    }
    // The forward samples nearest the colour at α = 0, 0.1, …, 0.9, solved for the colour and
    // that α: pieces the walk cannot reach from its starts (at 33⁴, colours whose walk stopped
    // at α 0.97 on a piece with M at its bound missed α 0.81–0.94 by up to 0.16).
    for (auto [alpha, f] : alphaSeeds)
        if (reaches(solver.solve(f, target, alpha, kAllTones))) record(f);
    return range;
}

/// Solves CMY and γ for colour and α with K fixed at k, from t; true if both are reached.
bool solveOnFibre(const LabSolver& solver, Tone& t, const glm::dvec3& target, double alpha,
                  double k) {
    t[3] = k;
    return reaches(solver.solve(t, target, alpha, kCmyGamma));
}

/// From a tone that gives colour and α, the least (fromAbove: greatest) K on that curve of
/// tones: K = 0 (1) if it reaches both, else bisection between it and the tone's K.
Tone fibreBlack(const LabSolver& solver, const Tone& found, const glm::dvec3& target, double alpha,
                bool fromAbove) {
    Tone t = found;
    if (solveOnFibre(solver, t, target, alpha, fromAbove ? 1.0 : 0.0)) return t;
    Tone reached = found;
    double in = found[3], out = fromAbove ? 1.0 : 0.0;
    for (int i = 0; i < 7; ++i) {
        const double mid = 0.5 * (in + out);
        Tone s = reached;
        if (solveOnFibre(solver, s, target, alpha, mid))
            in = mid, reached = s;
        else
            out = mid;
    }
    return reached;
}

/// The tone for a colour (in the gamut) and an α within its range: any tone that gives both
/// (all five tones free, started from the tones found for the colour, nearest α first), then
/// K by the black-generation rule along the curve of tones that give both. The found tone of
/// the nearest α when no solve reaches both.
Tone separateColourAlpha(const LabSolver& solver, const ForwardIndex& index,
                         const AlphaRange& range, const glm::dvec3& target, double alpha,
                         double blackGeneration, const std::vector<Tone>& neighbours) {
    Tone found{};
    bool ok = false;
    // The near miss with the nearest colour (nearlyReaches), if any.
    Tone nearest{};
    double nearestMiss = 1e300;
    // A solve for colour and α from start; true (and found set) if it reaches both.
    auto from = [&](Tone t) {
        const glm::dvec4 r = solver.solve(t, target, alpha, kAllTones);
        if (reaches(r)) found = t, ok = true;
        const double miss = glm::length(glm::dvec3(r));
        if (nearlyReaches(r) && miss < nearestMiss) nearestMiss = miss, nearest = t;
        return ok;
    };
    // First the neighbouring nodes' tones (this colour at the α node below, the previous
    // colour at this α): a solve from them stays on their piece of the family where it goes
    // on, so the table does not jump between pieces from node to node.
    for (const Tone& n : neighbours)
        if (from(n)) break;
    // Starts: the tones found for the colour, nearest α first (the colour's fibre can fall
    // apart, and a start on the wrong piece does not reach the α).
    std::vector<std::pair<double, Tone>> starts;
    for (const auto& p : range.points)
        starts.push_back({std::abs(p.first - alpha), p.second});
    std::stable_sort(starts.begin(), starts.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    for (size_t i = 0; i < std::min<size_t>(starts.size(), 5) && !ok; ++i)
        from(starts[i].second);
    // Then the forward samples nearest the colour and the α.
    if (!ok)
        for (const Tone& t : index.nearest(target, alpha, 4, kSeedRadius))
            if (from(t)) break;
    // Then a walk in α from the found tone nearest in α, in steps halved when one does not
    // reach (the piece of the family that holds the α may bend away from a straight solve).
    if (!ok && !starts.empty()) {
        Tone t = starts.front().second;
        double at = alphaOf(solver, t), step = 0.05;
        while (step >= 0.005 && !ok) {
            const double to =
                std::abs(alpha - at) <= step ? alpha : at + std::copysign(step, alpha - at);
            Tone s = t;
            if (reaches(solver.solve(s, target, to, kAllTones))) {
                t = s, at = to;
                if (to == alpha) found = t, ok = true;
            } else {
                step *= 0.5;
            }
        }
    }
    if (!ok) {
        // A near miss (α exact, the colour just past kReachable), else the found tone nearest
        // in α (its colour exact).
        if (nearestMiss <= kNearMiss) return nearest;
        return starts.empty() ? range.highTone : starts.front().second;
    }
    const Tone low = fibreBlack(solver, found, target, alpha, false);
    if (blackGeneration <= 0.0) return low;
    const Tone high = fibreBlack(solver, found, target, alpha, true);
    Tone t = blackGeneration < 0.5 ? low : high;
    if (solveOnFibre(solver, t, target, alpha, low[3] + blackGeneration * (high[3] - low[3])))
        return t;
    return blackGeneration < 0.5 ? low : high;
}

/// A node's part in the smoothing across nodes (smoothAcrossNodes).
struct NodeRole {
    enum Kind : uint8_t {
        Kept,   ///< not moved and no neighbour: a gamut-mapped colour, an α beyond the colour's
                ///< range (the end's tone), or a solve that missed
        Anchor, ///< α = 1 where the opaque separation misses the colour (the most opaque
                ///< tone found): not moved, a neighbour
        Free,   ///< colour (and α) in the gamut and reached: moved along its family of tones
    };
    /// What a Free node keeps: its colour only (a model without α), its colour at γ = 0 and
    /// at least the opaque white's α (α = 1: the opaque separation), or its colour and α.
    /// The first two are smoothed with their L, a, b neighbours only.
    enum Goal : uint8_t { Colour, Opaque, ColourAlpha };
    Kind kind = Kept;
    Goal goal = Colour;
    double alpha = 0.0; ///< the α of ColourAlpha
};

/// Whether tone t gives what the node keeps.
bool meetsRole(const LabSolver& solver, const Tone& t, const glm::dvec3& target,
               const NodeRole& role) {
    glm::dvec3 lab;
    double alpha;
    solver.labAlpha(t, lab, alpha);
    if (glm::length(lab - target) > kReachable) return false;
    switch (role.goal) {
    case NodeRole::Colour:
        return true;
    case NodeRole::Opaque:
        return t[4] == 0.0 && alpha >= 1.0 - kAlphaReached;
    case NodeRole::ColourAlpha:
        return std::abs(alpha - role.alpha) <= kAlphaReached;
    }
    return false;
}

/// Smoothness across grid nodes. A Free node's tone is one point of the family of tones that
/// give what it keeps (one free dimension), chosen by the black-generation rule; where the
/// family has several pieces, or the rule's K is reached by driving an ink to a bound,
/// neighbouring nodes land far apart and p's interpolation between them gives other colours.
/// Each sweep moves every Free node to the tone of its family nearest (a damped solve from
/// there) the mean of its own rule tone and its Free and Anchor grid neighbours (block-
/// coordinate descent on the squared differences between neighbours, anchored to the rule),
/// when that is nearer the mean than its current tone. Gamut-mapped nodes stay out: they
/// blend into the cells at the gamut's edge, where moving them made p less accurate
/// (docs/benchmarks-log.md). Sweeps read the previous sweep's tones only, so the result does not
/// depend on threads.
void smoothAcrossNodes(const LabSolver& solver, int n, bool translucent,
                       const std::vector<glm::dvec3>& targets, const std::vector<NodeRole>& roles,
                       std::vector<Tone>& tones) {
    constexpr int kSweeps = 6;
    const std::vector<Tone> rule = tones;
    const int alphaNodes = translucent ? n : 1; // without α all nodes of a colour are equal
    auto at = [n](int l, int a, int b, int al) {
        return ((size_t(l) * n + size_t(a)) * n + size_t(b)) * n + size_t(al);
    };
    std::vector<Tone> next = tones;
    for (int sweep = 0; sweep < kSweeps; ++sweep) {
        tbb::parallel_for(0, n, [&](int l) {
            for (int a = 0; a < n; ++a)
                for (int b = 0; b < n; ++b)
                    for (int al = 0; al < alphaNodes; ++al) {
                        const size_t i = at(l, a, b, al);
                        const NodeRole& role = roles[i];
                        if (role.kind != NodeRole::Free) continue;
                        Tone mean = rule[i];
                        double count = 1.0;
                        const bool opaque = role.goal != NodeRole::ColourAlpha;
                        const int c[4] = {l, a, b, al};
                        for (int axis = 0; axis < (opaque ? 3 : 4); ++axis)
                            for (int d : {-1, 1}) {
                                int q[4] = {c[0], c[1], c[2], c[3]};
                                q[axis] += d;
                                if (q[axis] < 0 || q[axis] >= n) continue;
                                const size_t j = at(q[0], q[1], q[2], q[3]);
                                if (roles[j].kind == NodeRole::Kept) continue;
                                for (size_t k = 0; k < 5; ++k)
                                    mean[k] += tones[j][k];
                                count += 1.0;
                            }
                        for (double& v : mean)
                            v /= count;
                        Tone t = mean;
                        const glm::dvec3& target = targets[i / size_t(n)];
                        if (opaque)
                            t[4] = 0.0, solver.solve(t, target, kCmyk);
                        else
                            solver.solve(t, target, role.alpha, kAllTones);
                        if (!meetsRole(solver, t, target, role)) continue;
                        double dNew = 0, dOld = 0;
                        for (size_t k = 0; k < 5; ++k) {
                            dNew += (t[k] - mean[k]) * (t[k] - mean[k]);
                            dOld += (tones[i][k] - mean[k]) * (tones[i][k] - mean[k]);
                        }
                        if (dNew < dOld) next[i] = t;
                    }
        });
        tones = next;
    }
    if (!translucent)
        for (size_t i = 0; i < tones.size(); i += size_t(n))
            std::fill(tones.begin() + long(i) + 1, tones.begin() + long(i) + n, tones[i]);
}

} // namespace

DeviceLink buildDeviceLink(const PrinterModel& printer, const ProfileOptions& options) {
    if (options.gridSize < 2 || options.gridSize > 33)
        throw InputError("grid size " + std::to_string(options.gridSize) + " is outside 2..33");
    const DeviceModel model(printer);
    const LabSolver solver(model);
    const int n = options.gridSize;
    const int gammaLevels = model.translucent() ? std::max(2, options.gammaSamples) : 1;
    DeviceLink link;
    link.gridSize = n;
    link.printer = printer;
    link.options = options;
    const size_t nodes = size_t(n) * n * n * n;
    std::vector<Tone> tones(nodes);
    std::vector<NodeRole> roles(nodes);
    std::vector<glm::dvec3> targets(size_t(n) * n * n);
    std::vector<SeedLattice> seeds;
    for (int g = 0; g < gammaLevels; ++g)
        seeds.emplace_back(solver, gammaLevels > 1 ? double(g) / (gammaLevels - 1) : 0.0);
    const ForwardIndex index(solver, gammaLevels);
    // The α of each α node: the top cell one 8-bit step wide (topStepAlphaNodes), placed by
    // the lut16's α input curve. A model without α has no use for α nodes: uniform, no curve.
    std::vector<double> alphaAt(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i)
        alphaAt[size_t(i)] = double(i) / (n - 1);
    if (model.translucent() && n > 2) {
        alphaAt = topStepAlphaNodes(n);
        link.alphaCurve = alphaCurveFor(alphaAt);
    }

    tbb::parallel_for(0, n, [&](int li) {
        Tone gamutWarm{0.2, 0.2, 0.2, 0.0, 0.0};
        std::vector<Tone> column(static_cast<size_t>(n));
        std::vector<NodeRole> role(static_cast<size_t>(n));
        // Whether column[α] was solved for colour and α (a neighbour start for the next node).
        std::vector<char> solved(static_cast<size_t>(n), 0);
        for (int ai = 0; ai < n; ++ai)
            for (int bs = 0; bs < n; ++bs) {
                const int bi = ai % 2 ? n - 1 - bs : bs; // snake order
                const glm::dvec3 node{100.0 * li / (n - 1), 255.0 * ai / (n - 1) - 128.0,
                                      255.0 * bi / (n - 1) - 128.0};
                const glm::dvec3 target = gamutMap(solver, seeds[0], node, gamutWarm);
                std::fill(role.begin(), role.end(), NodeRole{});
                if (!model.translucent()) {
                    double err;
                    const Tone t =
                        separate(solver, seeds[0], gamutWarm, target, options.blackGeneration, err);
                    std::fill(column.begin(), column.end(), t);
                    if (target == node && err <= kReachable)
                        std::fill(role.begin(), role.end(),
                                  NodeRole{NodeRole::Free, NodeRole::Colour, 0.0});
                } else {
                    double err;
                    Tone start = gamutWarm;
                    start[4] = 0.0;
                    const Tone opaque =
                        separate(solver, seeds[0], start, target, options.blackGeneration, err);
                    std::vector<std::pair<double, Tone>> previous;
                    for (int alphaIndex = 0; alphaIndex < n; ++alphaIndex)
                        if (solved[size_t(alphaIndex)])
                            previous.push_back(
                                {alphaAt[size_t(alphaIndex)], column[size_t(alphaIndex)]});
                    const AlphaRange range =
                        alphaRange(solver, seeds, index, target, opaque, previous);
                    const double opaqueAlpha = err <= kReachable ? alphaOf(solver, opaque) : -1.0;
                    // α nodes beyond the reachable range take its end's tone (or a near miss).
                    for (int alphaIndex = 0; alphaIndex < n; ++alphaIndex) {
                        const double want = alphaAt[size_t(alphaIndex)];
                        Tone& out = column[size_t(alphaIndex)];
                        NodeRole& r = role[size_t(alphaIndex)];
                        if (!range.any) out = opaque; // not reached: least squares at γ = 0
                        // α = 1 is the most opaque the printer makes: the opaque separation,
                        // when it reaches the colour and is at least as opaque as the white.
                        else if (want >= 1.0 && opaqueAlpha >= 1.0 - kAlphaReached)
                            out = opaque, r = {NodeRole::Free, NodeRole::Opaque, 1.0};
                        // Else the most opaque tone found for the colour.
                        else if (want >= 1.0 && range.high >= 1.0 - kAlphaReached)
                            out = range.highTone, r.kind = NodeRole::Anchor;
                        else if (want <= range.low)
                            out = rangeEnd(solver, range.lowTone, target, want);
                        else if (want >= range.high)
                            out = rangeEnd(solver, range.highTone, target, want);
                        else {
                            std::vector<Tone> neighbours;
                            if (alphaIndex > 0 && solved[size_t(alphaIndex - 1)])
                                neighbours.push_back(column[size_t(alphaIndex - 1)]);
                            if (solved[size_t(alphaIndex)]) neighbours.push_back(out);
                            out = separateColourAlpha(solver, index, range, target, want,
                                                      options.blackGeneration, neighbours);
                            solved[size_t(alphaIndex)] = 1;
                            const NodeRole free{NodeRole::Free, NodeRole::ColourAlpha, want};
                            if (meetsRole(solver, out, target, free)) r = free;
                            continue;
                        }
                        solved[size_t(alphaIndex)] = 0;
                    }
                    if (target != node) std::fill(role.begin(), role.end(), NodeRole{});
                }
                const size_t node3 = (size_t(li) * n + size_t(ai)) * n + size_t(bi);
                targets[node3] = target;
                for (int alphaIndex = 0; alphaIndex < n; ++alphaIndex) {
                    tones[node3 * n + size_t(alphaIndex)] = column[size_t(alphaIndex)];
                    roles[node3 * n + size_t(alphaIndex)] = role[size_t(alphaIndex)];
                }
            }
    });
    smoothAcrossNodes(solver, n, model.translucent(), targets, roles, tones);
    link.table.assign(nodes * 5, 0);
    for (size_t i = 0; i < nodes; ++i)
        for (size_t c = 0; c < 5; ++c)
            link.table[i * 5 + c] =
                uint16_t(std::lround(std::clamp(tones[i][c], 0.0, 1.0) * 65535.0));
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
    for (double d : dE)
        check.dE00Mean += d / double(dE.size());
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
