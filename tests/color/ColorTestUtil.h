// Shared helpers of the colour tests: the FOGRA39 split of issue 4 (fit on the patches whose
// CMYK all lie in {0, 40, 100} plus the single-colorant ramps, check on the others).
#pragma once

#include <metamer/color/PrinterModel.h>
#include <metamer/io/Cgats.h>

#include <filesystem>
#include <string>

namespace metamer::test {

inline const char* kFogra39 = "/usr/share/color/icc/FOGRA39L.ti3";

inline bool fogra39Available() {
    return std::filesystem::exists(kFogra39);
}

/// True for a FOGRA39 training patch: all of C, M, Y, K in {0, 40, 100}, or at most one
/// colorant non-zero (a ramp).
inline bool isFograTrainingPatch(const Patch& p) {
    bool grid = true;
    int nonZero = 0;
    for (int h = 0; h < 4; ++h) {
        const double t = p.tone[size_t(h)] * 100.0;
        grid = grid && (std::abs(t) < 1e-6 || std::abs(t - 40) < 1e-6 || std::abs(t - 100) < 1e-6);
        nonZero += std::abs(t) > 1e-6;
    }
    return grid || nonZero <= 1;
}

/// Splits FOGRA39 into training and check sets.
inline void splitFogra39(PatchSet& fit, PatchSet& check) {
    const PatchSet all = patchesFromCgats(readCgats(kFogra39));
    fit = check = all;
    fit.patches.clear();
    check.patches.clear();
    for (const Patch& p : all.patches)
        (isFograTrainingPatch(p) ? fit : check).patches.push_back(p);
}

} // namespace metamer::test
