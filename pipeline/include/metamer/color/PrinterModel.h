/// @file PrinterModel.h
/// @brief The optical printer model f: CMYKγ → XYZα (paper §5.2, docs/design.md §"Printer model"):
/// a cellular Neugebauer model in XYZα on the grid of levels the measurements hold, with per-γ
/// Murray–Davies linearisation of each colorant and an optional Yule–Nielsen n.
///
/// Tonal values are 0..1. Without a GAMMA column the model is an ordinary CMYK model (γ is
/// ignored); without an ALPHA column α is not predicted (hasAlpha() is false).
/// All predictions are absolute (XYZ as measured, Y of the perfect white = 100; absolute α):
/// media-relative and opaque-relative processing are the profile's business (Profile.h).
#pragma once

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include <array>
#include <string>
#include <vector>

namespace metamer {

struct CgatsTable;

/// Tonal values C, M, Y, K, γ (0..1).
using Tone = std::array<double, 5>;

/// One measured patch.
struct Patch {
    Tone tone{};         ///< 0..1; tone[4] = γ (0 without a GAMMA column)
    glm::dvec3 xyz{0.0}; ///< absolute XYZ, D50, white Y ≈ 100
    double alpha = 0.0;  ///< absolute α (when the set has it)
    std::string id;      ///< SAMPLE_ID or row number, for messages
};

struct PatchSet {
    std::vector<Patch> patches;
    bool hasGamma = false;
    bool hasAlpha = false;
    std::string source;
};

/// The patches of a .ti3: CMYK_C..K and GAMMA in 0..100, XYZ_X..Z (or LAB_L..B, D50), ALPHA.
/// InputError naming the file and sample on missing columns or values out of range.
PatchSet patchesFromCgats(const CgatsTable& table);

class PrinterModel {
public:
    struct Options {
        /// Yule–Nielsen n; 0 = fit it on the measurements (hold-out of every other grid level).
        double yuleNielsen = 0.0;
    };

    PrinterModel() = default;
    /// Fits the model. InputError if the patches hold no complete grid of levels (naming the
    /// file and what is missing).
    static PrinterModel fit(const PatchSet& patches, const Options& options);
    static PrinterModel fit(const PatchSet& patches) { return fit(patches, Options()); }

    /// Absolute XYZ and α of a tone (clamped to 0..1). Thread-safe.
    void predict(const Tone& tone, glm::dvec3& xyz, double& alpha) const;
    glm::dvec3 xyz(const Tone& tone) const;

    bool hasGamma() const { return mDims == 5; }
    bool hasAlpha() const { return mHasAlpha; }
    double yuleNielsen() const { return mN; }
    /// The grid levels found in dimension d (0..3 C M Y K, 4 γ).
    const std::vector<double>& levels(int d) const { return mLevels[size_t(d)]; }
    /// Effective coverage of colorant h (0..3) at nominal tone t and γ (the linearisation).
    double effectiveCoverage(int h, double t, double gamma) const;

    /// Serialised model (stored in profiles so they can be checked and soft-proofed).
    nlohmann::json toJson() const;
    static PrinterModel fromJson(const nlohmann::json& json);

private:
    /// One row of a linearisation table: nominal tones and effective coverages at one γ.
    struct LinearisationRow {
        double gamma = 0.0;
        std::vector<double> tone, coverage;
    };

    static PrinterModel fitWithLevels(const PatchSet& patches,
                                      const std::array<std::vector<double>, 5>& levels, int dims,
                                      double n);
    void buildLinearisation(const PatchSet& patches);
    double rowCoverage(const LinearisationRow& row, double t) const;
    /// The linearisation rows of colorant h that effectiveCoverage blends at γ.
    struct GammaRows {
        size_t k = 0; ///< the (first) row
        double u = 0; ///< weight of row k + 1
        int mode = 2; ///< 0: no rows (nominal tone), 1: row k alone, 2: rows k and k + 1
    };
    GammaRows gammaRows(int h, double gamma) const;
    /// effectiveCoverage of colorant h at tone t with its rows found; level ≥ 0: t is grid
    /// level `level`, whose coverages are cached.
    double coverageBetweenRows(int h, const GammaRows& rows, double t, int level) const;
    /// Fills mLevelCoverage from mLinearisation and mLevels.
    void cacheLevelCoverage();
    size_t nodeIndex(const std::array<int, 5>& k) const;

    int mDims = 4;
    bool mHasAlpha = false;
    double mN = 1.0;
    std::array<std::vector<double>, 5> mLevels;
    std::array<size_t, 5> mStride{};
    /// Per grid node: X^{1/n}, Y^{1/n}, Z^{1/n}, α.
    std::vector<std::array<double, 4>> mNodes;
    /// Per colorant, rows sorted by γ (empty = no ramps: nominal tones are used).
    std::array<std::vector<LinearisationRow>, 4> mLinearisation;
    /// [h][row][level]: rowCoverage(mLinearisation[h][row], mLevels[h][level]), the cell ends
    /// of every prediction.
    std::array<std::vector<std::vector<double>>, 4> mLevelCoverage;
};

} // namespace metamer
