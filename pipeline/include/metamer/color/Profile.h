/// @file Profile.h
/// @brief From a printer model to the colour-and-translucency lookup table p: CIELABα → CMYKγ
/// (paper §5.3–5.4, docs/design.md §"Separation"), stored as an ICC v2 DeviceLink.
///
/// The characterisation h = q ∘ f maps tones to opaque-relative CIELAB (D50) and relative α:
///  - media-relative scaling: XYZ ⊙ XYZ_D50 / XYZ_white(γ = 0);
///  - relative α: α′ = clip((α − α₁)/(α₀ − α₁)), then re-mapped by φ so that the whites
///    (0, 0, 0, 0, γ) have relative α linear in their media-relative L*;
///  - opaque-relative q: lightness scaling (eq. 4), white-point shift (eq. 5) and the
///    star-shaped expansion of each γ-gamut towards the opaque gamut about L* = 50 (eq. 6).
/// The DeviceLink (lut16Type, v2, so ArgyllCMS 2.3 reads it too) has 4 inputs L/100,
/// (a+128)/255, (b+128)/255, relative α and 5 outputs C, M, Y, K, γ (0..1), one grid size for
/// every input. The forward model f travels in the private tag 'mtmF' (ICC dataType, JSON), so a
/// profile can be checked against measurements and later soft-proofed.
#pragma once

#include <metamer/color/PrinterModel.h>

#include <glm/vec3.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace metamer {

struct ProfileOptions {
    /// Nodes per input of the DeviceLink (lut16: the same for all four inputs), 2..33.
    int gridSize = 17;
    /// Black generation: K = Kmin + blackGeneration · (Kmax − Kmin), where [Kmin, Kmax] is the
    /// range of K with which C, M, Y and γ can still reach the colour and its α. 0 (the paper's
    /// choice): black only where it is needed; 1: maximum black (full GCR).
    double blackGeneration = 0.0;
    /// γ levels of the lattice of forward samples (9⁴ CMYK each) that seeds the solves, ≥ 2.
    int gammaSamples = 11;
    /// Yule–Nielsen n of the printer model; 0 = fitted.
    double yuleNielsen = 0.0;
};

/// h = q ∘ f, the characterisation used to build and to verify the lookup table.
class DeviceModel {
public:
    explicit DeviceModel(PrinterModel printer);

    /// Opaque-relative CIELAB (D50) and relative α (0..1) of a tone. Thread-safe.
    void labAlpha(const Tone& tone, glm::dvec3& lab, double& alpha) const;
    /// Media-relative CIELAB of a tone (before q).
    glm::dvec3 mediaRelativeLab(const Tone& tone) const;
    /// Relative α of an absolute α (α′ then φ), 0..1; 0 without α data.
    double relativeAlpha(double absoluteAlpha) const;
    /// The same without the clip to 0..1: continued linearly past the ends of φ, so that a
    /// solver sees a gradient where most tones are more opaque than the opaque white.
    double relativeAlphaUnclipped(double absoluteAlpha) const;
    /// labAlpha with relativeAlphaUnclipped.
    void labAlphaUnclipped(const Tone& tone, glm::dvec3& lab, double& alpha) const;
    /// A tone's colour in G′_γ (media-relative, lightness-scaled by eqs. 4–5 at its γ): where
    /// eq. 6's boundaries are measured.
    glm::dvec3 scaledLab(const Tone& tone) const;
    /// The boundary radius of G′_γ about m = (50, 0, 0) in the direction of x − m (x in
    /// G′_γ coordinates), as eq. 6 uses it.
    double gamutRadius(const glm::dvec3& x, double gamma) const;

    const PrinterModel& printer() const { return mPrinter; }
    bool translucent() const { return mPrinter.hasGamma() && mPrinter.hasAlpha(); }
    /// The white's absolute α at γ = 0 and γ = 1 (α₀, α₁).
    double alpha0() const { return mAlpha0; }
    double alpha1() const { return mAlpha1; }

private:
    /// Segment-maxima gamut boundary: radius about (50, 0, 0) per direction bin.
    struct Boundary {
        std::vector<double> radius; ///< kHueBins × kElevationBins
        /// Radius straight below and above m (the poles, where hue is undefined).
        double pole[2] = {0.0, 0.0};
        /// Radius at a direction's continuous bin coordinates (binCoordinates): bilinear
        /// between bin centres, faded to the pole's radius over the last rows before a pole,
        /// so continuous in the direction, across the L* axis too.
        double at(double hue, double elevation) const;
        /// Sets the poles to the mean radius of the first and last elevation row.
        void setPoles();
    };
    Boundary sampleBoundary(double gamma, uint64_t seed) const;
    glm::dvec3 lightnessScaled(const glm::dvec3& labMr, double gamma) const;
    void labAlpha(const Tone& tone, glm::dvec3& lab, double& alpha, bool clip) const;
    double boundaryRadius(double hue, double elevation, double gamma) const;

    PrinterModel mPrinter;
    glm::dvec3 mWhite0{0.0}; ///< absolute XYZ of the white at γ = 0
    double mAlpha0 = 1.0, mAlpha1 = 0.0;
    std::vector<double> mPhiFrom, mPhiTo; ///< φ: α′ → relative α (increasing)
    std::vector<glm::dvec3> mWhiteLab;    ///< media-relative Lab of white(γ_i)
    std::vector<Boundary> mBoundaries;    ///< G′_γ at γ_i = i / (n − 1)
};

/// A built lookup table and what it was built from.
struct DeviceLink {
    int gridSize = 0;
    /// gridSize⁴ nodes × 5 outputs, 16-bit (0..65535 = 0..1); inputs (L, a, b, α), the last
    /// varying fastest (ICC order).
    std::vector<uint16_t> table;
    /// The lut16's input curve of α: kAlphaCurveEntries 16-bit entries at α = j / 255, each the
    /// CLUT position (0..65535 = α node 0..gridSize − 1) of that α; between entries lcms2 and
    /// ArgyllCMS interpolate linearly. Empty: identity (uniform α nodes; links written before
    /// 2026-12-22). See alphaNodes and topStepAlphaNodes.
    std::vector<uint16_t> alphaCurve;
    PrinterModel printer;
    ProfileOptions options;
    std::string description;
};

/// Entries of the α input curve: one per 8-bit α code, so every 8-bit α is an entry and the
/// curve's breaks lie on entries (the L, a, b curves then hold the same number of identity
/// entries j · 257, which lcms2's 16-bit interpolation reproduces exactly).
constexpr int kAlphaCurveEntries = 256;

/// Where buildDeviceLink puts the α nodes of an n-node table: node i ≤ n − 2 at the 8-bit code
/// round(254 · (1 − (1 − i/(n − 2))²)), denser towards the top, where the tones for a colour
/// change fastest with α (γ falls from about 0.8 to 0.65 over the last tenth of α); node n − 1
/// at 255 (α = 1). So every α ≤ 254/255 interpolates between translucent tones continuous in
/// α, and only the last 8-bit step (a cell that 16-bit inputs alone fall inside) switches to
/// the opaque separation (issue 21). At 17 nodes: codes 0, 33, 63, 91, 117, 141, 163, 182,
/// 199, 213, 226, 236, 244, 249, 253, 254, 255. Uniform for n = 2.
std::vector<double> topStepAlphaNodes(int n);
/// The α input curve that puts CLUT α node i at α nodes[i] (nodes increasing, nodes[0] = 0,
/// the last 1, each at an 8-bit code): linear between nodes, kAlphaCurveEntries entries.
std::vector<uint16_t> alphaCurveFor(const std::vector<double>& nodes);
/// The α of each CLUT α node of a link (gridSize values): i / (n − 1) without an α curve,
/// else where its curve reaches node i (linear between entries).
std::vector<double> alphaNodes(const DeviceLink& link);

/// Builds p over the DeviceLink grid (parallel, deterministic for any thread count).
DeviceLink buildDeviceLink(const PrinterModel& printer, const ProfileOptions& options);

/// Writes an ICC v2 DeviceLink with lcms2, atomically, with a fixed header date so equal
/// inputs give equal bytes.
void writeDeviceLink(const std::string& path, const DeviceLink& link);
/// The ICC bytes writeDeviceLink would write.
std::vector<uint8_t> deviceLinkBytes(const DeviceLink& link);
/// Reads a DeviceLink written by writeDeviceLink (or any 4 → 5 channel link; then without the
/// printer model). InputError naming the file if it is not one.
DeviceLink readDeviceLink(const std::string& path);
DeviceLink readDeviceLink(const std::vector<uint8_t>& bytes, const std::string& name);
/// Whether the link carries the forward printer model.
bool hasPrinterModel(const DeviceLink& link);

/// Prediction error of a printer model against measurements (like ArgyllCMS profcheck):
/// absolute CIELAB D50 ΔE00 and absolute |Δα|.
struct ModelCheck {
    size_t patches = 0;
    double dE00Mean = 0, dE00Median = 0, dE00P95 = 0, dE00Max = 0;
    double dAlphaMean = 0, dAlphaMax = 0;
    bool hasAlpha = false;
};
ModelCheck checkPrinterModel(const PrinterModel& model, const PatchSet& measured);

} // namespace metamer
