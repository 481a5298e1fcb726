/// @file VirtualPrinter.h
/// @brief A virtual CMYKWT PolyJet printer: a physically motivated forward model that "prints"
/// and "measures" a 4 mm patch for any CMYKγ tonal value, giving XYZ (D50, 0/45), CIELAB and
/// absolute translucency α. Measurements without a printer, so that profiling can be tested end
/// to end and a default profile shipped (docs/design.md §"Virtual printer",
/// docs/virtual-printer.md).
///
/// It is deliberately *not* a cellular Neugebauer model: every patch is simulated from material
/// fractions per depth layer, exactly as the project's halftoner places materials (docs/design.md
/// §"Material probabilities": coloured materials down to d_near, white→clear with τ(γ, d) of the
/// paper's eq. 3), by spectral Kubelka–Munk layers (31 bands, 400–700 nm) with volume-fraction
/// mixing of each material's absorption K and scattering S, stacked with the adding method between
/// two Fresnel interfaces (Saunderson) over a black backing. α comes from a vertical measure
/// (diffuse transmittance of the 4 mm slab) and a lateral one (diffusion-dipole edge loss, 2 mm
/// detection under 2 mm and 8 mm illumination), mapped by one monotone function anchored to the
/// paper's white extremes (0.786 at γ = 0, 0.201 at γ = 1). The material constants are synthetic
/// (plausible, not measured); docs/virtual-printer.md lists them.
#pragma once

#include <metamer/io/Cgats.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace metamer {

/// Number of spectral bands: 400, 410, …, 700 nm.
constexpr int kSpectralBands = 31;
using Spectrum = std::array<double, kSpectralBands>;

/// Wavelength of band i in nm.
inline double bandWavelength(int i) {
    return 400.0 + 10.0 * i;
}

/// The printer's materials, in the order of the fraction vectors below.
enum OpticalMaterialIndex {
    kOpticalCyan = 0,
    kOpticalMagenta,
    kOpticalYellow,
    kOpticalBlack,
    kOpticalWhite,
    kOpticalClear,
    kOpticalMaterials
};

/// One printing material: Kubelka–Munk absorption K and scattering S per band, in 1/mm.
struct OpticalMaterial {
    std::string name;
    Spectrum absorption{};
    Spectrum scattering{};
};

/// Fractions of the six materials (C, M, Y, K, W, T) in a region; they sum to 1.
using MaterialFractions = std::array<double, kOpticalMaterials>;

/// Everything that defines one virtual printer and its measuring set-up.
struct VirtualPrinterParams {
    std::string name; ///< preset name
    std::array<OpticalMaterial, kOpticalMaterials> materials;
    double nearDepthMm = 0.5;         ///< d_near: colour only this deep (matches --near-depth)
    double threshold = 0.5;           ///< t of eq. 3
    double thicknessMm = 4.0;         ///< patch thickness (the α measurement needs 4 mm)
    double refractiveIndex = 1.5;     ///< photopolymer, for the Saunderson correction
    double backingReflectance = 0.03; ///< black backing under the patch (ISO 13655 style)
    double lateralDepthMm = 1.0;      ///< depth scale of the lateral measure's effective medium
    double alphaWhiteOpaque = 0.786;  ///< anchor: α of the white at γ = 0
    double alphaWhiteClear = 0.201;   ///< anchor: α of the white at γ = 1
};

/// The names of the built-in printers ("j750-synthetic" first: the default).
std::vector<std::string> virtualPrinterNames();
/// A built-in printer by name; UsageError with a did-you-mean for an unknown one.
VirtualPrinterParams virtualPrinterPreset(const std::string& name);

/// What the virtual instrument reports for one patch.
struct PatchMeasurement {
    std::array<double, 3> xyz{}; ///< CIE XYZ, D50, 2°, perfect diffuser Y = 100
    std::array<double, 3> lab{}; ///< CIELAB from xyz, D50 white (96.422, 100, 82.521)
    double alpha = 0;            ///< absolute translucency α (higher = more opaque)
};

/// The intermediate quantities of one simulated patch (for tests and documentation).
struct PatchOptics {
    Spectrum reflectance{};   ///< 0/45 reflectance factor over the backing, 0..1
    double transmittance = 0; ///< luminous diffuse transmittance of the slab, 0..1
    double edgeLoss = 0;      ///< relative edge-loss difference (R8 − R2)/R8, 0..1
    double opacityScore = 0;  ///< −log10(transmittance) + (1 − edgeLoss)
};

/// Material fractions of a voxel region at depth below the surface, as the halftoner produces
/// them (docs/design.md §"Material probabilities"): p = (c, m, y, k, w = 1 − s) if s = c + m + y +
/// k ≤ 1, else (c, m, y, k)/s with w = 0, coloured only where depth < d_near; deeper everything is
/// white; then white becomes clear with probability τ(γ, depth) (eq. 3).
MaterialFractions patchMaterialFractions(const std::array<double, 5>& cmykg, bool nearSurface,
                                         double threshold);

namespace km {

/// A layer (or interface, or stack) in the two-flux adding method: reflectance and
/// transmittance for light arriving from above (down) and from below (up).
struct Slab {
    double reflectDown = 0, reflectUp = 0, transmitDown = 1, transmitUp = 1;
};

/// A homogeneous Kubelka–Munk layer of absorption K, scattering S (1/mm), thickness d (mm):
/// R = S·sinh(βd)/((K+S)·sinh(βd) + β·cosh(βd)), T = β/(…), β = sqrt(K(K+2S)); stable for
/// S → 0 and K → 0.
Slab layer(double absorption, double scattering, double thicknessMm);
/// Puts top over bottom (the adding / Kubelka layering formula with interreflections).
Slab stack(const Slab& top, const Slab& bottom);
/// An opaque backing of reflectance r.
Slab backing(double reflectance);
/// A flat dielectric interface of index n between air (above) and the medium (below):
/// external specular reflectance ((n−1)/(n+1))² for collimated light from above, and the
/// internal diffuse reflectance (Fresnel averaged over the hemisphere) from below.
Slab interfaceAirToMedium(double n);
Slab interfaceMediumToAir(double n);
/// Reflectance of an infinitely thick layer, 1 + K/S − sqrt((K/S)² + 2K/S).
double infiniteReflectance(double absorption, double scattering);
/// Unpolarised Fresnel reflectance for light going from index n1 into n2 at cos θ1 (its
/// absolute value; 1 beyond the critical angle).
double fresnelReflectance(double n1, double n2, double cosIncident);
/// Fresnel reflectance averaged over a Lambertian hemisphere, ∫ F(θ) 2 sin θ cos θ dθ, for
/// light going from index n1 into n2 (midpoint rule on μ = cos²θ, 4000 steps).
double diffuseReflectance(double n1, double n2);
/// Hemispherical (diffuse) reflectance of a dielectric interface for light inside a medium of
/// index n going out into air: diffuseReflectance(n, 1).
double internalDiffuseReflectance(double n);

} // namespace km

class VirtualPrinter {
public:
    explicit VirtualPrinter(VirtualPrinterParams params = virtualPrinterPreset("j750-synthetic"));

    /// Simulates and measures one patch: tonal values C, M, Y, K, γ in 0..1 (clamped).
    PatchMeasurement measure(const std::array<double, 5>& cmykg) const;
    /// The optics behind measure().
    PatchOptics optics(const std::array<double, 5>& cmykg) const;
    /// α from an opacity score (the monotone anchored map).
    double alphaFromOpacity(double opacityScore) const;

    const VirtualPrinterParams& params() const { return mParams; }

private:
    VirtualPrinterParams mParams;
    double mScoreClear = 0; ///< opacity score of the white at γ = 1
    double mRate = 0;       ///< κ of α = 1 − (1 − α1)·exp(−κ (s − s1))
    km::Slab mTop, mBottom; ///< the patch's Fresnel interfaces (air/medium, medium/air)
};

/// Measurement noise of an instrument: XYZ multiplied by (1 + σ_xyz·n), α plus σ_α·n, with n
/// standard normal from a counter-based hash of (sample, channel, seed), so a noisy run is as
/// reproducible as a clean one. Lab is recomputed from the noisy XYZ.
PatchMeasurement addMeasurementNoise(const PatchMeasurement& m, double sigmaXyzRelative,
                                     double sigmaAlpha, uint64_t sample, uint64_t seed);

/// How `metamer simulate` measures a target.
struct SimulationOptions {
    double noiseXyz = 0.0;   ///< relative σ of XYZ (0.002 = 0.2 %)
    double noiseAlpha = 0.0; ///< absolute σ of α
    uint64_t seed = 1;       ///< of the noise
    std::string commandLine; ///< recorded in the table's header
};

/// Measures every patch of a target table (CMYK_C … CMYK_K, optional GAMMA, 0..100) with the
/// printer: a CTI3 table with the target's SAMPLE_ID and tones (as written there) and XYZ_X
/// XYZ_Y XYZ_Z, LAB_L LAB_A LAB_B, ALPHA. Patches are measured in parallel; the result does not
/// depend on the thread count.
CgatsTable simulateMeasurements(const CgatsTable& target, const VirtualPrinter& printer,
                                const SimulationOptions& options);

/// CIE XYZ (Y = 100 scale) → CIELAB with the D50 white used by the virtual printer.
std::array<double, 3> xyzToLabD50(const std::array<double, 3>& xyz);

namespace colorimetry {

/// CIE 1931 2° colour-matching functions at 400, 410, …, 700 nm (CIE 15 tables).
const Spectrum& cmfX();
const Spectrum& cmfY();
const Spectrum& cmfZ();
/// CIE illuminant D50 relative spectral power at 400, 410, …, 700 nm (CIE 15 tables).
const Spectrum& illuminantD50();
/// XYZ (Y = 100 for a perfect diffuser) of a reflectance spectrum under D50: weights are
/// D50·CMF, normalised so that a perfect diffuser gives exactly the D50 white (96.422, 100,
/// 82.521), as ASTM E308 weight tables are.
std::array<double, 3> reflectanceToXyz(const Spectrum& reflectance);
/// D50·ȳ weights, summing to 1: the luminous average of a spectral quantity.
const Spectrum& luminousWeights();
/// Unnormalised D50 white from the raw tables (Σ S·x̄ etc. scaled so Y = 100) — a check of the
/// typed tables against the published white point.
std::array<double, 3> rawTableWhite();

} // namespace colorimetry

} // namespace metamer
