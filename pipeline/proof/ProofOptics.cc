// The proof's optical constants (from the virtual printer's Kubelka–Munk K and S) and its
// colorimetry: spectral radiance factors → XYZ under D65 → white-balanced linear sRGB.
#include <metamer/proof/ProofOptics.h>

#include <metamer/color/ColorMath.h>
#include <metamer/core/Error.h>

#include <cmath>

namespace metamer {

ProofOptics proofOptics(const VirtualPrinterParams& printer, const ProofOpticsParams& params) {
    const double g = params.anisotropy;
    if (!(g > -1.0 && g < 1.0))
        throw UsageError("the phase function's anisotropy g must lie in (-1, 1), not " +
                         std::to_string(g));
    ProofOptics o;
    o.printer = printer.name;
    o.anisotropy = g;
    o.refractiveIndex = printer.refractiveIndex;
    for (size_t m = 0; m < size_t(kOpticalMaterials); ++m) {
        const OpticalMaterial& km = printer.materials[m];
        ProofMedium& medium = o.media[m];
        medium.name = km.name;
        for (size_t b = 0; b < size_t(kSpectralBands); ++b) {
            // Diffuse light crosses a layer of thickness d along a mean path 2d, so K = 2σ_a;
            // the diffusion limit of the transport equation gives S = ¾σ_s′. The virtual
            // printer's dipole uses the same pair (VirtualPrinter.cc), so one conversion holds
            // for the whole project.
            medium.sigmaA[b] = 0.5 * km.absorption[b];
            medium.sigmaS[b] = (4.0 * km.scattering[b] / 3.0) / (1.0 - g);
        }
    }
    return o;
}

namespace proofcolor {

const Spectrum& illuminantD65() {
    // CIE 15:2004 Table T.1, D65 relative spectral power, 400–700 nm in 10 nm steps.
    static const Spectrum d65 = {82.7549, 91.4860, 93.4318, 86.6823, 104.865, 117.008, 117.812,
                                 114.861, 115.923, 108.811, 109.354, 107.802, 104.790, 107.689,
                                 104.405, 104.046, 100.000, 96.3342, 95.7880, 88.6856, 90.0062,
                                 89.5991, 87.6987, 83.2886, 83.6992, 80.0268, 80.2146, 82.2778,
                                 78.2842, 69.7213, 71.6091};
    return d65;
}

const std::array<glm::dvec3, kSpectralBands>& xyzWeightsD65() {
    static const std::array<glm::dvec3, kSpectralBands> weights = [] {
        std::array<glm::dvec3, kSpectralBands> w{};
        const Spectrum& s = illuminantD65();
        double ySum = 0.0;
        for (size_t b = 0; b < size_t(kSpectralBands); ++b)
            ySum += s[b] * colorimetry::cmfY()[b];
        for (size_t b = 0; b < size_t(kSpectralBands); ++b)
            w[b] =
                glm::dvec3(colorimetry::cmfX()[b], colorimetry::cmfY()[b], colorimetry::cmfZ()[b]) *
                (s[b] / ySum);
        return w;
    }();
    return weights;
}

glm::dvec3 whiteD65() {
    glm::dvec3 w(0.0);
    for (const auto& v : xyzWeightsD65())
        w += v;
    return w;
}

namespace {

glm::dvec3 srgbMatrix(const glm::dvec3& xyz) {
    return {3.2406 * xyz.x - 1.5372 * xyz.y - 0.4986 * xyz.z,
            -0.9689 * xyz.x + 1.8758 * xyz.y + 0.0415 * xyz.z,
            0.0557 * xyz.x - 0.2040 * xyz.y + 1.0570 * xyz.z};
}

const glm::dvec3& whiteRgb() {
    static const glm::dvec3 w = srgbMatrix(whiteD65());
    return w;
}

} // namespace

glm::dvec3 xyzToLinearSrgb(const glm::dvec3& xyz) {
    return srgbMatrix(xyz) / whiteRgb();
}

glm::dvec3 linearSrgbToXyz(const glm::dvec3& rgb) {
    const glm::dvec3 r = rgb * whiteRgb();
    // Inverse of the IEC 61966-2-1 matrix (computed from it, to double precision by Cramer's
    // rule, rather than typed: the round trip must be exact).
    const double m[3][3] = {
        {3.2406, -1.5372, -0.4986}, {-0.9689, 1.8758, 0.0415}, {0.0557, -0.2040, 1.0570}};
    const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                       m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                       m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    auto inv = [&](int i, int j) {
        const int a = (j + 1) % 3, b = (j + 2) % 3, c = (i + 1) % 3, d = (i + 2) % 3;
        return (m[a][c] * m[b][d] - m[a][d] * m[b][c]) / det;
    };
    return {inv(0, 0) * r.x + inv(0, 1) * r.y + inv(0, 2) * r.z,
            inv(1, 0) * r.x + inv(1, 1) * r.y + inv(1, 2) * r.z,
            inv(2, 0) * r.x + inv(2, 1) * r.y + inv(2, 2) * r.z};
}

double encodeSrgb(double linear) {
    const double x = std::min(1.0, std::max(0.0, linear));
    return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
}

glm::dvec3 reflectanceToLinearSrgb(const Spectrum& reflectance) {
    glm::dvec3 xyz(0.0);
    for (size_t b = 0; b < size_t(kSpectralBands); ++b)
        xyz += reflectance[b] * xyzWeightsD65()[b];
    return xyzToLinearSrgb(xyz);
}

glm::dvec3 linearSrgbToLab(const glm::dvec3& rgb) {
    return xyzToLab(linearSrgbToXyz(rgb), whiteD65());
}

} // namespace proofcolor

} // namespace metamer
