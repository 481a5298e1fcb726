/// @file ProofOptics.h
/// @brief The optical constants of the soft proof (`metamer proof`, docs/proof.md): radiative
/// transfer coefficients σ_a, σ_s per material and spectral band, derived from the very
/// Kubelka–Munk constants the virtual printer uses (color/VirtualPrinter.h), and the colorimetry
/// that turns spectral radiance factors into sRGB (D65) pixels.
///
/// Conversion (the one the virtual printer's dipole already uses, docs/proof.md says why):
/// σ_a = K / 2 and σ_s′ = 4 S / 3, with the Henyey–Greenstein phase function of anisotropy g
/// carrying σ_s = σ_s′ / (1 − g) (the similarity relation keeps σ_s′ fixed, so g changes the
/// near-surface look but not the diffuse reflectance).
#pragma once

#include <metamer/color/VirtualPrinter.h>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <array>
#include <string>
#include <vector>

namespace metamer {

/// One medium of the proof: absorption and scattering coefficients per band, 1/mm.
struct ProofMedium {
    std::string name;
    Spectrum sigmaA{};
    Spectrum sigmaS{};
};

/// What the proof needs of a printer beyond the virtual printer's K and S; the defaults are the
/// documented ones (docs/proof.md, "Constants").
struct ProofOpticsParams {
    /// Henyey–Greenstein anisotropy g of every material, in (−1, 1). 0 (isotropic) by default:
    /// the virtual printer's K, S say nothing about g, and with σ_s′ held fixed g only shapes
    /// the first millimetre's blur.
    double anisotropy = 0.0;
};

/// The six printer materials (C, M, Y, K, W, T in OpticalMaterialIndex order) as proof media,
/// and the printer's refractive index.
struct ProofOptics {
    std::string printer; ///< the virtual printer preset's name
    std::array<ProofMedium, kOpticalMaterials> media;
    double anisotropy = 0.0;
    double refractiveIndex = 1.5;
};

/// σ_a = K/2, σ_s = (4S/3)/(1 − g) for every material and band of the virtual printer.
/// @throw UsageError for |g| ≥ 1.
ProofOptics proofOptics(const VirtualPrinterParams& printer, const ProofOpticsParams& params = {});

namespace proofcolor {

/// CIE standard illuminant D65, relative spectral power at 400, 410, …, 700 nm (CIE 15 table).
const Spectrum& illuminantD65();
/// Per-band weights w_b of X, Y, Z such that Σ_b R_b w_b is the XYZ (Y = 1 for a perfect
/// diffuser) of a reflectance factor R under D65, CIE 1931 2° observer.
const std::array<glm::dvec3, kSpectralBands>& xyzWeightsD65();
/// The D65 white of those weights (Σ_b w_b; Y = 1).
glm::dvec3 whiteD65();
/// Linear sRGB from XYZ (IEC 61966-2-1 matrix), white-balanced so that whiteD65() maps to
/// exactly (1, 1, 1): the 10 nm tables' white differs from sRGB's nominal D65 in the fourth
/// decimal, and a perfect diffuser must render as 1.0.
glm::dvec3 xyzToLinearSrgb(const glm::dvec3& xyz);
/// Inverse of xyzToLinearSrgb.
glm::dvec3 linearSrgbToXyz(const glm::dvec3& rgb);
/// The sRGB transfer function (linear 0..1 → encoded 0..1), clamped to [0, 1].
double encodeSrgb(double linear);
/// The linear sRGB (D65, white = 1) of a reflectance-factor spectrum.
glm::dvec3 reflectanceToLinearSrgb(const Spectrum& reflectance);
/// CIELAB relative to whiteD65() of linear sRGB (for ΔE00 between proof pixels and predictions).
glm::dvec3 linearSrgbToLab(const glm::dvec3& rgb);

} // namespace proofcolor

} // namespace metamer
