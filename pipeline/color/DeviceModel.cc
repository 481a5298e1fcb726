// h = q ∘ f: media-relative scaling, relative α and opaque-relative processing (paper §5.3,
// eqs. 4–6). The γ-gamuts' boundaries are segment-maxima descriptors about m = (50, 0, 0)
// (Morovič & Luo), sampled on a CMYK lattice per γ level and interpolated across γ. The
// expansion runs along rays from m in CIELAB, so CIELAB hue is preserved exactly.
#include <metamer/color/Profile.h>

#include <metamer/color/ColorMath.h>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace metamer {

namespace {

constexpr int kHueBins = 48;
constexpr int kElevationBins = 24;
constexpr int kBoundaryLattice = 33; // levels per free ink on each face of the tone cube
constexpr double kLightInk = 0.2;    // the light colours' second face lattice: inks up to this
constexpr int kBetweenSteps = 16;    // tones tried between two bins' farthest tones
constexpr int kSearchSteps = 24;     // tries per step size in a bin's search for its maximum
constexpr int kBoundaryLevels = 21;  // γ levels with a boundary
constexpr int kWhiteLevels = 101;    // γ levels of the white-point table
constexpr double kPi = 3.14159265358979323846;
const glm::dvec3 kMidGrey{50.0, 0.0, 0.0};

/// Continuous bin coordinates of a direction (hue in [0, kHueBins), elevation in [0, bins)).
void binCoordinates(const glm::dvec3& d, double& hue, double& elevation) {
    double h = std::atan2(d.z, d.y);
    if (h < 0) h += 2 * kPi;
    const double e = std::atan2(d.x, std::hypot(d.y, d.z)); // −π/2..π/2
    hue = h / (2 * kPi) * kHueBins;
    elevation = (e / kPi + 0.5) * kElevationBins;
}

double lerp(double a, double b, double u) {
    return a + u * (b - a);
}

} // namespace

namespace {

/// The four direction bins around continuous bin coordinates (hue wraps, elevation clamps)
/// and the position between their centres.
struct BinCorners {
    int ha, hb, e0;
    double fh, fe;
};

BinCorners binCorners(double hue, double elevation) {
    const double hu = hue - 0.5, eu = std::clamp(elevation - 0.5, 0.0, kElevationBins - 1.0);
    const int h0 = int(std::floor(hu)), e0 = std::min(int(eu), kElevationBins - 2);
    const int ha = (h0 % kHueBins + kHueBins) % kHueBins;
    return {ha, (ha + 1) % kHueBins, e0, hu - h0, eu - e0};
}

/// Elevation rows over which a boundary's radius fades from its per-hue bins to the pole's:
/// hue changes ever faster towards the L* axis, so per-hue radii must count ever less there,
/// or h would be steep without bound (a jump in the limit) on near-neutral colours.
constexpr double kPoleFade = 3.0;

} // namespace

double DeviceModel::Boundary::at(double hue, double elevation) const {
    // Bilinear between bin centres, faded to the pole radius near the poles (continuous in
    // the direction, across the L* axis too).
    const BinCorners c = binCorners(hue, elevation);
    auto r = [&](int h, int e) { return radius[size_t(h * kElevationBins + e)]; };
    const double bins = lerp(lerp(r(c.ha, c.e0), r(c.hb, c.e0), c.fh),
                             lerp(r(c.ha, c.e0 + 1), r(c.hb, c.e0 + 1), c.fh), c.fe);
    const double below = std::clamp((kPoleFade - elevation) / kPoleFade, 0.0, 1.0);
    const double above =
        std::clamp((elevation - (kElevationBins - kPoleFade)) / kPoleFade, 0.0, 1.0);
    return lerp(lerp(bins, pole[0], below), pole[1], above);
}

void DeviceModel::Boundary::setPoles() {
    for (int p = 0; p < 2; ++p) {
        const int e = p ? kElevationBins - 1 : 0;
        double sum = 0;
        for (int h = 0; h < kHueBins; ++h)
            sum += radius[size_t(h * kElevationBins + e)];
        pole[p] = sum / kHueBins;
    }
}

DeviceModel::DeviceModel(PrinterModel printer) : mPrinter(std::move(printer)) {
    double a;
    mPrinter.predict({0, 0, 0, 0, 0}, mWhite0, a);
    mAlpha0 = a;
    glm::dvec3 x1;
    mPrinter.predict({0, 0, 0, 0, 1}, x1, mAlpha1);
    if (!mPrinter.hasGamma()) mAlpha1 = mAlpha0;

    const int whiteLevels = mPrinter.hasGamma() ? kWhiteLevels : 1;
    std::vector<double> whiteAlpha;
    for (int i = 0; i < whiteLevels; ++i) {
        const double g = whiteLevels > 1 ? double(i) / (whiteLevels - 1) : 0.0;
        mWhiteLab.push_back(mediaRelativeLab({0, 0, 0, 0, g}));
        glm::dvec3 xyz;
        double alpha;
        mPrinter.predict({0, 0, 0, 0, g}, xyz, alpha);
        whiteAlpha.push_back(alpha);
    }

    // φ: the whites' α′ (decreasing in γ) onto their lightness fraction, so that a linear
    // ramp of relative α over the whites is a linear ramp of L* (paper §5.3).
    if (translucent() && std::abs(mAlpha0 - mAlpha1) > 1e-9) {
        const double l0 = mWhiteLab.front().x, l1 = mWhiteLab.back().x;
        const bool lightnessFalls = l0 - l1 > 1e-6;
        for (int i = whiteLevels - 1; i >= 0; --i) {
            const double from =
                std::clamp((whiteAlpha[size_t(i)] - mAlpha1) / (mAlpha0 - mAlpha1), 0.0, 1.0);
            const double to = lightnessFalls
                                  ? std::clamp((mWhiteLab[size_t(i)].x - l1) / (l0 - l1), 0.0, 1.0)
                                  : from;
            if (!mPhiFrom.empty() && from <= mPhiFrom.back() + 1e-9) continue;
            mPhiFrom.push_back(from);
            mPhiTo.push_back(std::max(to, mPhiTo.empty() ? 0.0 : mPhiTo.back()));
        }
        if (mPhiFrom.front() > 0)
            mPhiFrom.insert(mPhiFrom.begin(), 0.0), mPhiTo.insert(mPhiTo.begin(), 0.0);
        if (mPhiFrom.back() < 1) mPhiFrom.push_back(1.0), mPhiTo.push_back(1.0);
    }

    // Gamut boundaries of G′_γ (lightness-scaled, before expansion), one γ level per task.
    const int levels = mPrinter.hasGamma() ? kBoundaryLevels : 1;
    mBoundaries.resize(size_t(levels));
    tbb::parallel_for(0, levels, [&](int level) {
        mBoundaries[size_t(level)] =
            sampleBoundary(levels > 1 ? double(level) / (levels - 1) : 0.0, uint64_t(level));
    });
}

/// One γ level's segment-maxima descriptor of G′_γ; seed varies the bins' searches per level.
DeviceModel::Boundary DeviceModel::sampleBoundary(double g, uint64_t seed) const {
    Boundary b;
    b.radius.assign(size_t(kHueBins * kElevationBins), 0.0);
    // The gamut's surface is the image of the tone cube's faces: sample the eight faces
    // (one ink at 0 or 1, the other three on a lattice), densely enough that every
    // direction bin gets samples near its true maximum; a thinly sampled bin's radius
    // comes out small and eq. 6 stretches by a spurious factor there. The printer is
    // steepest near no ink (a few per cent of one ink take the white from L* 95 to 85),
    // so the lattice's levels are cubic in the ink, and the faces with an ink at 0 are
    // sampled again on inks up to kLightInk; a uniform 17-level lattice left light
    // directions' radii as little as a tenth of the gamut's.
    const int n = kBoundaryLattice;
    std::vector<double> cubic(static_cast<size_t>(n)), light(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
        cubic[size_t(i)] = std::pow(double(i) / (n - 1), 3.0);
        light[size_t(i)] = kLightInk * std::pow(double(i) / (n - 1), 2.0);
    }
    std::vector<Tone> best(b.radius.size());
    // The bin of a tone's colour and the colour's distance from m.
    auto place = [&](const Tone& t, int& bin) { // t[4] is g throughout
        const glm::dvec3 d = scaledLab(t) - kMidGrey;
        double hue, elevation;
        binCoordinates(d, hue, elevation);
        bin = std::min(int(hue), kHueBins - 1) * kElevationBins +
              std::min(int(elevation), kElevationBins - 1);
        return glm::length(d);
    };
    auto face = [&](const std::vector<double>& levels, int ends) {
        const size_t m = levels.size();
        for (int fixed = 0; fixed < 4; ++fixed)
            for (int end = 0; end < ends; ++end)
                for (size_t i = 0; i < m; ++i)
                    for (size_t j = 0; j < m; ++j)
                        for (size_t l = 0; l < m; ++l) {
                            const double free[3] = {levels[i], levels[j], levels[l]};
                            Tone t{0, 0, 0, 0, g};
                            for (int c = 0, f = 0; c < 4; ++c)
                                t[size_t(c)] = c == fixed ? double(end) : free[f++];
                            int bin;
                            const double r = place(t, bin);
                            if (r > b.radius[size_t(bin)])
                                b.radius[size_t(bin)] = r, best[size_t(bin)] = t;
                        }
    };
    face(cubic, 2);
    face(light, 1);
    // A bin narrower than the lattice's steps there (near the poles, or where the printer
    // is steep) can be jumped over: its colours lie between those of the bins on either
    // side, so tones between their farthest tones are tried too.
    const std::vector<Tone> lattice = best;
    const std::vector<double> latticeRadius = b.radius;
    for (int h = 0; h < kHueBins; ++h)
        for (int e = 0; e < kElevationBins; ++e) {
            const size_t bin = size_t(h * kElevationBins + e);
            const int pairs[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
            for (const auto& p : pairs) {
                const int e0 = e - p[1], e1 = e + p[1];
                if (std::min(e0, e1) < 0 || std::max(e0, e1) >= kElevationBins) continue;
                const size_t a = size_t(((h - p[0] + kHueBins) % kHueBins) * kElevationBins + e0);
                const size_t c = size_t(((h + p[0]) % kHueBins) * kElevationBins + e1);
                if (latticeRadius[a] <= 0 || latticeRadius[c] <= 0) continue;
                for (int k = 1; k < kBetweenSteps; ++k) {
                    const double w = double(k) / kBetweenSteps;
                    Tone t;
                    for (size_t q = 0; q < 5; ++q)
                        t[q] = lattice[a][q] + w * (lattice[c][q] - lattice[a][q]);
                    int to;
                    const double r = place(t, to);
                    if (size_t(to) == bin && r > b.radius[bin]) b.radius[bin] = r, best[bin] = t;
                }
            }
        }
    // Then each bin's maximum is searched for from its farthest sample: random steps in
    // the four inks, shrinking, kept when the colour stays in the bin and lies farther
    // from m.
    auto mix = [](uint64_t z) { // splitmix64's finaliser
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    };
    for (size_t bin = 0; bin < b.radius.size(); ++bin) {
        if (b.radius[bin] <= 0) continue;
        // One stream per (level, bin), the same on any thread; seeded through the finaliser,
        // as consecutive splitmix states would give neighbouring bins shifted copies.
        uint64_t state = mix((seed << 32) | bin);
        auto uniform = [&] { // in [−1, 1)
            return double(mix(state += 0x9E3779B97F4A7C15ull) >> 11) * 0x1.0p-53 * 2.0 - 1.0;
        };
        for (double step = 0.04; step > 0.001; step *= 0.5)
            for (int k = 0; k < kSearchSteps; ++k) {
                Tone t = best[bin];
                for (size_t c = 0; c < 4; ++c)
                    t[c] = std::clamp(t[c] + step * uniform() * std::max(t[c], 0.1), 0.0, 1.0);
                int to;
                const double r = place(t, to);
                if (size_t(to) == bin && r > b.radius[bin]) b.radius[bin] = r, best[bin] = t;
            }
    }
    // Bins no sample fell into take the mean of their filled neighbours.
    for (int pass = 0; pass < kHueBins + kElevationBins; ++pass) {
        bool empty = false;
        std::vector<double> next = b.radius;
        for (int h = 0; h < kHueBins; ++h)
            for (int e = 0; e < kElevationBins; ++e) {
                if (b.radius[size_t(h * kElevationBins + e)] > 0) continue;
                double sum = 0;
                int count = 0;
                const int nb[4][2] = {{(h + 1) % kHueBins, e},
                                      {(h + kHueBins - 1) % kHueBins, e},
                                      {h, std::max(0, e - 1)},
                                      {h, std::min(kElevationBins - 1, e + 1)}};
                for (const auto& q : nb) {
                    const double r = b.radius[size_t(q[0] * kElevationBins + q[1])];
                    if (r > 0) sum += r, ++count;
                }
                if (count)
                    next[size_t(h * kElevationBins + e)] = sum / count;
                else
                    empty = true;
            }
        b.radius.swap(next);
        if (!empty) break;
    }
    b.setPoles();
    return b;
}

glm::dvec3 DeviceModel::mediaRelativeLab(const Tone& tone) const {
    glm::dvec3 xyz;
    double alpha;
    mPrinter.predict(tone, xyz, alpha);
    return xyzToLab(xyz * kD50White / mWhite0);
}

double DeviceModel::relativeAlpha(double absoluteAlpha) const {
    if (!translucent() || std::abs(mAlpha0 - mAlpha1) <= 1e-9) return 0.0;
    const double a = std::clamp((absoluteAlpha - mAlpha1) / (mAlpha0 - mAlpha1), 0.0, 1.0);
    if (mPhiFrom.empty()) return a;
    const size_t k =
        std::min(size_t(std::upper_bound(mPhiFrom.begin(), mPhiFrom.end(), a) - mPhiFrom.begin()),
                 mPhiFrom.size() - 1);
    const size_t k0 = k == 0 ? 0 : k - 1;
    if (k0 == k) return mPhiTo[k];
    const double u = (a - mPhiFrom[k0]) / (mPhiFrom[k] - mPhiFrom[k0]);
    return lerp(mPhiTo[k0], mPhiTo[k], std::clamp(u, 0.0, 1.0));
}

double DeviceModel::relativeAlphaUnclipped(double absoluteAlpha) const {
    if (!translucent() || std::abs(mAlpha0 - mAlpha1) <= 1e-9) return 0.0;
    const double a = (absoluteAlpha - mAlpha1) / (mAlpha0 - mAlpha1);
    if (a >= 0.0 && a <= 1.0) return relativeAlpha(absoluteAlpha);
    if (mPhiFrom.size() < 2) return a;
    // The slope of φ's first or last segment carries on past its end.
    const size_t k = a > 1.0 ? mPhiFrom.size() - 2 : 0;
    const double slope = (mPhiTo[k + 1] - mPhiTo[k]) / (mPhiFrom[k + 1] - mPhiFrom[k]);
    return a > 1.0 ? 1.0 + (a - 1.0) * slope : a * slope;
}

glm::dvec3 DeviceModel::lightnessScaled(const glm::dvec3& lab, double gamma) const {
    if (mWhiteLab.size() < 2) return lab;
    const double p = std::clamp(gamma, 0.0, 1.0) * double(mWhiteLab.size() - 1);
    const size_t k = std::min(size_t(p), mWhiteLab.size() - 2);
    const glm::dvec3 w = mWhiteLab[k] + (p - double(k)) * (mWhiteLab[k + 1] - mWhiteLab[k]);
    const double y = labToXyz(w).y / 100.0;
    const double base = std::pow(y, -3.0); // eq. 4's a = (1 / Y_mrw)^3
    const double x = lab.x / w.x;
    // Eq. 4; as a → 1 (the opaque white) it tends to 100 x.
    const double scaled =
        std::abs(base - 1.0) < 1e-9 ? 100.0 * x : 100.0 / (base - 1.0) * (std::pow(base, x) - 1.0);
    const double L = std::max(lab.x, scaled);
    glm::dvec3 out(L, lab.y, lab.z);
    if (lab.x < 100.0) { // eq. 5: shift the white point to (100, 0, 0)
        const double f = (L - lab.x) / (100.0 - lab.x);
        out.y -= f * w.y;
        out.z -= f * w.z;
    }
    return out;
}

double DeviceModel::boundaryRadius(double hue, double elevation, double gamma) const {
    if (mBoundaries.size() == 1) return mBoundaries[0].at(hue, elevation);
    const double p = std::clamp(gamma, 0.0, 1.0) * double(mBoundaries.size() - 1);
    const size_t k = std::min(size_t(p), mBoundaries.size() - 2);
    return lerp(mBoundaries[k].at(hue, elevation), mBoundaries[k + 1].at(hue, elevation),
                p - double(k));
}

glm::dvec3 DeviceModel::scaledLab(const Tone& tone) const {
    return lightnessScaled(mediaRelativeLab(tone), tone[4]);
}

double DeviceModel::gamutRadius(const glm::dvec3& x, double gamma) const {
    double hue, elevation;
    binCoordinates(x - kMidGrey, hue, elevation);
    return boundaryRadius(hue, elevation, gamma);
}

void DeviceModel::labAlpha(const Tone& tone, glm::dvec3& lab, double& alpha) const {
    labAlpha(tone, lab, alpha, true);
}

void DeviceModel::labAlphaUnclipped(const Tone& tone, glm::dvec3& lab, double& alpha) const {
    labAlpha(tone, lab, alpha, false);
}

void DeviceModel::labAlpha(const Tone& tone, glm::dvec3& lab, double& alpha, bool clip) const {
    glm::dvec3 xyz;
    double absoluteAlpha;
    mPrinter.predict(tone, xyz, absoluteAlpha);
    lab = xyzToLab(xyz * kD50White / mWhite0);
    alpha = clip ? relativeAlpha(absoluteAlpha) : relativeAlphaUnclipped(absoluteAlpha);
    if (!mPrinter.hasGamma()) return;
    const double gamma = std::clamp(tone[4], 0.0, 1.0);
    lab = lightnessScaled(lab, gamma);
    // Eq. 6: stretch G′_γ onto G_0 along the ray from mid grey, where G′_γ is smaller.
    const glm::dvec3 d = lab - kMidGrey;
    if (glm::length(d) < 1e-9) return;
    double hue, elevation;
    binCoordinates(d, hue, elevation); // once for both radii: the atan2s are costly
    const double r0 = boundaryRadius(hue, elevation, 0.0);
    const double rg = boundaryRadius(hue, elevation, gamma);
    // A colour past the sampled boundary of G′_γ (a thin fin the samples missed) goes onto
    // G_0's boundary, not past it: the stretch is r0 / max(rg, |d|). Every term is continuous
    // in the tone, so h is: a jump in h would split the family of tones for a colour and make
    // the table jump between the pieces. (Until 2026-12-22 the stretch was also capped at the
    // least r0 of the 3 × 3 bins around the direction, so that no translucent tone reached a
    // colour outside G_0; since the gamut mapping clips into G_0 that is moot, and the cap
    // kept colours between it and r0 — G_0's edge — from every γ > 0, clipping their α
    // ranges: 976 in-gamut nodes of the default table without it, 862 with it.)
    const double len = glm::length(d);
    if (rg > 1e-9 && rg < r0)
        lab = kMidGrey + d * (std::max(len * r0 / std::max(rg, len), len) / len);
}

} // namespace metamer
