// The virtual printer: material fractions per depth layer as the halftoner places them,
// spectral Kubelka–Munk through the stack, Saunderson-corrected 0/45 reflectance, and α from a
// vertical and a lateral measure of light transport.
#include <metamer/color/VirtualPrinter.h>

#include <metamer/core/Error.h>
#include <metamer/core/Hash.h>

#include <algorithm>
#include <cmath>

namespace metamer {

namespace {

double gauss(double x, double mu, double sigma) {
    const double u = (x - mu) / sigma;
    return std::exp(-0.5 * u * u);
}
double logistic(double x) {
    return 1.0 / (1.0 + std::exp(-x));
}

/// Spectrum from a function of wavelength (nm).
template <class F> Spectrum spectrum(F f) {
    Spectrum s{};
    for (int i = 0; i < kSpectralBands; ++i)
        s[size_t(i)] = f(bandWavelength(i));
    return s;
}

/// How one preset differs from the reference printer (all factors 1 for "j750-synthetic").
struct PresetVariation {
    double inkStrength = 1.0;   ///< scales the colorants' absorption
    double whiteScatter = 18.0; ///< white's scattering at 550 nm, 1/mm
    double clearScatter = 0.12; ///< clear's haze at 550 nm, 1/mm
    double cyanPeakNm = 640.0;
    double magentaPeakNm = 540.0;
    double yellowEdgeNm = 495.0;
};

/// Synthetic but plausible constants (not measured): each colorant absorbs its complementary
/// band, black absorbs everything, white scatters strongly and absorbs a little blue (a warm
/// white), clear absorbs almost nothing and scatters only a little (print haze). Pigmented
/// inks scatter weakly, with a mild 1/√λ dependence.
VirtualPrinterParams makePreset(const std::string& name, const PresetVariation& v) {
    VirtualPrinterParams p;
    p.name = name;
    auto inkScatter = [](double s550) {
        return spectrum([s550](double l) { return s550 * std::sqrt(550.0 / l); });
    };
    const double g = v.inkStrength;
    p.materials[kOpticalCyan] = {"cyan", spectrum([&](double l) {
                                     return 0.12 + g * (10.0 * gauss(l, v.cyanPeakNm, 40.0) +
                                                        0.4 * gauss(l, 400.0, 20.0));
                                 }),
                                 inkScatter(4.0)};
    p.materials[kOpticalMagenta] = {"magenta", spectrum([&](double l) {
                                        return 0.12 + g * (10.0 * gauss(l, v.magentaPeakNm, 35.0) +
                                                           0.5 * gauss(l, 420.0, 30.0));
                                    }),
                                    inkScatter(4.0)};
    p.materials[kOpticalYellow] = {
        "yellow",
        spectrum([&](double l) { return 0.12 + g * 10.0 * logistic((v.yellowEdgeNm - l) / 10.0); }),
        inkScatter(4.0)};
    p.materials[kOpticalBlack] = {
        "black", spectrum([&](double l) { return g * (5.0 + 0.5 * (700.0 - l) / 300.0); }),
        inkScatter(1.0)};
    p.materials[kOpticalWhite] = {
        "white", spectrum([](double l) { return 0.012 + 0.05 * std::exp(-(l - 400.0) / 25.0); }),
        spectrum([&](double l) { return v.whiteScatter * std::sqrt(550.0 / l); })};
    p.materials[kOpticalClear] = {
        "clear", spectrum([](double l) { return 0.008 + 0.03 * std::exp(-(l - 400.0) / 30.0); }),
        spectrum([&](double l) { return v.clearScatter * 550.0 / l; })};
    return p;
}

double clamp01(double x) {
    return std::min(1.0, std::max(0.0, x));
}

/// τ(γ, d) of the paper's eq. 3. The colour stage may not depend on the halftone stage
/// (docs/design.md §"Layout and dependencies"), so this restates the halftoner's rule; a test
/// checks that the two agree.
double clearProbability(double gamma, bool nearSurface, double threshold) {
    const double g = clamp01(gamma), t = threshold;
    return nearSurface ? std::min(t, g) / t : std::max(0.0, g - t) / (1.0 - t);
}

/// Volume-fraction mixing (Duncan): K = Σ f_m K_m, S = Σ f_m S_m, in band i.
std::pair<double, double> mix(const VirtualPrinterParams& p, const MaterialFractions& f,
                              size_t band) {
    double K = 0, S = 0;
    for (size_t m = 0; m < size_t(kOpticalMaterials); ++m) {
        K += f[m] * p.materials[m].absorption[band];
        S += f[m] * p.materials[m].scattering[band];
    }
    return {K, S};
}

/// The patch's regions from the top surface down: coloured shell, interior, coloured shell
/// (the bottom face is a surface too, so the halftoner colours it as well).
struct Regions {
    MaterialFractions nearSurface{}, interior{};
    double nearMm = 0, interiorMm = 0;
};

Regions regions(const VirtualPrinterParams& p, const std::array<double, 5>& cmykg) {
    Regions r;
    r.nearSurface = patchMaterialFractions(cmykg, /*nearSurface=*/true, p.threshold);
    r.interior = patchMaterialFractions(cmykg, /*nearSurface=*/false, p.threshold);
    r.nearMm = std::min(p.nearDepthMm, 0.5 * p.thicknessMm);
    r.interiorMm = std::max(0.0, p.thicknessMm - 2.0 * r.nearMm);
    return r;
}

// ---- lateral transport: the diffusion dipole (Jensen et al. 2001) ----

/// Area of the intersection of two discs of radii a and b whose centres are rho apart.
double lensArea(double rho, double a, double b) {
    if (rho >= a + b) return 0.0;
    if (rho <= std::fabs(a - b)) return M_PI * std::min(a, b) * std::min(a, b);
    const double ca = std::clamp((rho * rho + a * a - b * b) / (2.0 * rho * a), -1.0, 1.0);
    const double cb = std::clamp((rho * rho + b * b - a * a) / (2.0 * rho * b), -1.0, 1.0);
    const double k = (-rho + a + b) * (rho + a - b) * (rho - a + b) * (rho + a + b);
    return a * a * std::acos(ca) + b * b * std::acos(cb) - 0.5 * std::sqrt(std::max(0.0, k));
}

/// The dipole's diffuse reflectance profile R_d(ρ) (1/mm²) of a semi-infinite medium.
struct Dipole {
    double albedo, sigmaTr, zr, zv;
    Dipole(double sigmaA, double sigmaSPrime, double eta) {
        const double sigmaT = std::max(1e-3, sigmaA + sigmaSPrime);
        albedo = sigmaSPrime / sigmaT;
        sigmaTr = std::sqrt(3.0 * sigmaA * sigmaT);
        const double fdr = -1.440 / (eta * eta) + 0.710 / eta + 0.668 + 0.0636 * eta;
        const double A = (1.0 + fdr) / (1.0 - fdr);
        zr = 1.0 / sigmaT;
        zv = zr * (1.0 + 4.0 * A / 3.0);
    }
    double operator()(double rho) const {
        const double dr = std::sqrt(rho * rho + zr * zr), dv = std::sqrt(rho * rho + zv * zv);
        return albedo / (4.0 * M_PI) *
               (zr * (sigmaTr * dr + 1.0) * std::exp(-sigmaTr * dr) / (dr * dr * dr) +
                zv * (sigmaTr * dv + 1.0) * std::exp(-sigmaTr * dv) / (dv * dv * dv));
    }
};

/// Reflectance within a detection disc of radius rd under a uniform illumination disc of
/// radius ri, both centred: (π rd²)⁻¹ ∫ R_d(ρ) A(ρ) 2πρ dρ, on a log-spaced ρ grid. The grid
/// and the overlap areas depend only on the apertures (2 mm detection; 2 and 8 mm
/// illumination), so they are tabulated once.
struct ApertureQuadrature {
    static constexpr int kSteps = 160;
    std::array<double, kSteps> rho{}, small{}, large{};
    ApertureQuadrature() {
        const double rd = 1.0, ri1 = 1.0, ri2 = 4.0;
        const double lo = std::log(1e-4), hi = std::log(rd + ri2);
        const double du = (hi - lo) / kSteps, norm = 1.0 / (M_PI * rd * rd);
        for (int i = 0; i < kSteps; ++i) {
            const double r = std::exp(lo + (i + 0.5) * du);
            const double w = 2.0 * M_PI * r * r * du * norm; // dρ = ρ du
            rho[size_t(i)] = r;
            small[size_t(i)] = w * lensArea(r, rd, ri1);
            large[size_t(i)] = w * lensArea(r, rd, ri2);
        }
    }
};

std::pair<double, double> apertureReflectances(const Dipole& dipole) {
    static const ApertureQuadrature q;
    double r1 = 0, r2 = 0;
    for (int i = 0; i < ApertureQuadrature::kSteps; ++i) {
        const double rd = dipole(q.rho[size_t(i)]);
        r1 += rd * q.small[size_t(i)];
        r2 += rd * q.large[size_t(i)];
    }
    return {r1, r2};
}

} // namespace

std::vector<std::string> virtualPrinterNames() {
    return {"j750-synthetic", "j750-synthetic-b"};
}

VirtualPrinterParams virtualPrinterPreset(const std::string& name) {
    if (name == "j750-synthetic") return makePreset(name, PresetVariation{});
    if (name == "j750-synthetic-b") {
        // A second machine: stronger inks, a less scattering white, hazier clear, shifted
        // dyes — a profile built on one and checked against the other shows the mismatch.
        PresetVariation v;
        v.inkStrength = 1.15;
        v.whiteScatter = 14.0;
        v.clearScatter = 0.18;
        v.cyanPeakNm = 650.0;
        v.magentaPeakNm = 530.0;
        v.yellowEdgeNm = 500.0;
        return makePreset(name, v);
    }
    std::string known;
    for (const auto& n : virtualPrinterNames())
        known += (known.empty() ? "" : ", ") + n;
    throw UsageError("virtual printer '" + name + "' is not known; known printers: " + known);
}

MaterialFractions patchMaterialFractions(const std::array<double, 5>& cmykg, bool nearSurface,
                                         double threshold) {
    MaterialFractions f{};
    double white = 1.0;
    if (nearSurface) {
        double s = 0;
        for (int i = 0; i < 4; ++i)
            s += clamp01(cmykg[size_t(i)]);
        const double scale = s > 1.0 ? 1.0 / s : 1.0;
        for (int i = 0; i < 4; ++i)
            f[size_t(i)] = clamp01(cmykg[size_t(i)]) * scale;
        white = s > 1.0 ? 0.0 : 1.0 - s;
    }
    const double tau = clearProbability(cmykg[4], nearSurface, threshold);
    f[kOpticalWhite] = white * (1.0 - tau);
    f[kOpticalClear] = white * tau;
    return f;
}

VirtualPrinter::VirtualPrinter(VirtualPrinterParams params) : mParams(std::move(params)) {
    if (!(mParams.nearDepthMm > 0) || !(mParams.thicknessMm > 0) || !(mParams.threshold > 0) ||
        !(mParams.threshold < 1))
        throw UsageError("virtual printer: near depth and thickness must be > 0 mm and the "
                         "threshold t inside (0, 1)");
    mTop = km::interfaceAirToMedium(mParams.refractiveIndex);
    mBottom = km::interfaceMediumToAir(mParams.refractiveIndex);
    // Anchor the α map at the printer's own whites, so the anchors hold for any parameters.
    mScoreClear = optics({0, 0, 0, 0, 1}).opacityScore;
    const double scoreOpaque = optics({0, 0, 0, 0, 0}).opacityScore;
    if (!(scoreOpaque > mScoreClear))
        throw Error("virtual printer " + mParams.name +
                    ": the opaque white does not measure more opaque than the clear one");
    mRate = std::log((1.0 - mParams.alphaWhiteClear) / (1.0 - mParams.alphaWhiteOpaque)) /
            (scoreOpaque - mScoreClear);
}

PatchOptics VirtualPrinter::optics(const std::array<double, 5>& cmykg) const {
    const VirtualPrinterParams& p = mParams;
    const Regions r = regions(p, cmykg);
    const km::Slab& top = mTop;
    const km::Slab& bottom = mBottom;
    const km::Slab ground = km::backing(p.backingReflectance);
    const double specular = top.reflectDown;

    // The lateral measure's effective medium: the regions' coefficients averaged with weight
    // exp(−z/ℓ) over depth z, since light re-emerging near its entry samples the top most.
    const double l = p.lateralDepthMm;
    const double z1 = r.nearMm, z2 = r.nearMm + r.interiorMm, z3 = p.thicknessMm;
    const double w0 = 1.0 - std::exp(-z1 / l), w1 = std::exp(-z1 / l) - std::exp(-z2 / l),
                 w2 = std::exp(-z2 / l) - std::exp(-z3 / l), wsum = w0 + w1 + w2;

    PatchOptics o;
    double transmitted = 0, r2 = 0, r8 = 0;
    const double lum = 1.0 / kSpectralBands; // flat: α's measures are spectral
    for (size_t b = 0; b < size_t(kSpectralBands); ++b) {
        const auto [Kn, Sn] = mix(p, r.nearSurface, b);
        const auto [Ki, Si] = mix(p, r.interior, b);
        const km::Slab nearLayer = km::layer(Kn, Sn, r.nearMm);
        const km::Slab body =
            km::stack(km::stack(nearLayer, km::layer(Ki, Si, r.interiorMm)), nearLayer);
        const km::Slab sample = km::stack(top, km::stack(body, bottom));
        // 0/45 sees no specular reflection: subtract the front surface's mirror part.
        o.reflectance[b] = km::stack(sample, ground).reflectDown - specular;
        transmitted += lum * sample.transmitDown;

        // KM → transport coefficients: K ≈ 2σa, S ≈ ¾σs' (diffuse-light conventions).
        const double Ke = (w0 * Kn + w1 * Ki + w2 * Kn) / wsum;
        const double Se = (w0 * Sn + w1 * Si + w2 * Sn) / wsum;
        const Dipole dipole(0.5 * Ke, 4.0 * Se / 3.0, p.refractiveIndex);
        const auto [small, large] = apertureReflectances(dipole);
        r2 += lum * small;
        r8 += lum * large;
    }
    o.transmittance = transmitted;
    o.edgeLoss = r8 > 0 ? std::clamp((r8 - r2) / r8, 0.0, 1.0) : 1.0;
    o.opacityScore = -std::log10(std::max(transmitted, 1e-30)) + (1.0 - o.edgeLoss);
    return o;
}

double VirtualPrinter::alphaFromOpacity(double opacityScore) const {
    // α = 1 − (1 − α1)·exp(−κ(s − s1)): monotone, α1 at the clear white, α0 at the opaque
    // white, approaching 1 (fully opaque) for strongly absorbing patches.
    const double a =
        1.0 - (1.0 - mParams.alphaWhiteClear) * std::exp(-mRate * (opacityScore - mScoreClear));
    return clamp01(a);
}

PatchMeasurement VirtualPrinter::measure(const std::array<double, 5>& cmykg) const {
    const PatchOptics o = optics(cmykg);
    PatchMeasurement m;
    m.xyz = colorimetry::reflectanceToXyz(o.reflectance);
    m.lab = xyzToLabD50(m.xyz);
    m.alpha = alphaFromOpacity(o.opacityScore);
    return m;
}

namespace {

/// A standard normal variate from a counter (Box–Muller on two hashed uniforms).
double hashedNormal(uint64_t sample, uint64_t channel, uint64_t seed) {
    const uint64_t h = mix64(mix64(mix64(seed) ^ sample) ^ channel);
    const double u1 = (double((h >> 11)) + 0.5) * (1.0 / 9007199254740992.0);
    const double u2 = double(mix64(h) >> 11) * (1.0 / 9007199254740992.0);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

} // namespace

PatchMeasurement addMeasurementNoise(const PatchMeasurement& m, double sigmaXyzRelative,
                                     double sigmaAlpha, uint64_t sample, uint64_t seed) {
    PatchMeasurement n = m;
    for (size_t c = 0; c < 3; ++c)
        n.xyz[c] =
            std::max(0.0, m.xyz[c] * (1.0 + sigmaXyzRelative * hashedNormal(sample, c, seed)));
    n.lab = xyzToLabD50(n.xyz);
    n.alpha = clamp01(m.alpha + sigmaAlpha * hashedNormal(sample, 3, seed));
    return n;
}

} // namespace metamer
