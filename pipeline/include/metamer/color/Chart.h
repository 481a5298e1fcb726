/// @file Chart.h
/// @brief Characterisation targets for the CMYKγ printer (the paper's §5.2): the 5⁵ grid
/// {0, .25, .5, .75, 1}⁵ for the cellular Neugebauer model, the 4 × 11² linearisation ramps
/// (each colorant h ∈ {0, .1, …, 1} × γ ∈ {0, .1, …, 1}, other colorants 0), and random
/// check patches; as CGATS .ti1 tables and as a printable layout (scene files with one box per
/// patch, 4 mm thick as the α measurement needs).
///
/// Tonal values are 0..1 in memory and 0..100 in CGATS columns CMYK_C CMYK_M CMYK_Y CMYK_K
/// GAMMA. A patch that the grid and a ramp share appears once: the characterisation target has
/// 3125 + 484 − 60 = 3549 patches (the ramps repeat the paper-white (0,0,0,0,γ) four times and
/// share 27 points with the grid).
#pragma once

#include <metamer/io/Cgats.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace metamer {

/// C, M, Y, K, γ, each 0..1.
using Tone = std::array<double, 5>;

/// The characterisation target: the 5⁵ grid (c slowest, γ fastest), then the ramps not already
/// in it (colorant C, M, Y, K; γ outer, h inner), without duplicates.
std::vector<Tone> characterizationTones();
/// n uniformly random tones (counter-based hash of (index, seed), so any n is a prefix of a
/// larger n), each value rounded to 0.01 % so the CGATS text holds it exactly.
std::vector<Tone> randomTones(size_t n, uint64_t seed);

/// A .ti1 table (sheet type CTI1): SAMPLE_ID 1…N, CMYK_C CMYK_M CMYK_Y CMYK_K GAMMA (0..100).
CgatsTable chartTable(const std::vector<Tone>& tones, const std::string& descriptor);
/// The tones of a target table: columns CMYK_C … CMYK_K required, GAMMA optional (0 when
/// absent: an ordinary CMYK target). InputError naming the file and sample for a missing
/// column or a value outside 0..100.
std::vector<Tone> tonesFromTable(const CgatsTable& table);
/// A tonal percentage as CGATS text: shortest exact form, at most 4 decimals ("12.5", "100").
std::string formatPercent(double percent);

/// The printable layout of a target.
struct ChartLayoutOptions {
    double patchMm = 12.0;    ///< patch side (≥ 8 mm: the α measurement illuminates 8 mm)
    double gapMm = 2.0;       ///< between patches
    double thicknessMm = 4.0; ///< patch thickness (the α measurement needs 4 mm)
    double trayXMm = 490.0;   ///< J750 tray, x
    double trayYMm = 390.0;   ///< J750 tray, y
};

/// Patches per plate for these options (columns × rows that fit on the tray).
size_t patchesPerPlate(const ChartLayoutOptions& options);

/// Writes folder dir atomically: plate-NN.json scene files (one per tray) whose objects are
/// the patches, each {"mesh": "meshes/patch-NNNN.obj", "name": "patch-NNNN", "cmykg": [c, m,
/// y, k, γ]} (raw tones, 0..1, bypassing separation), plus the box meshes (mm) and
/// layout.json mapping SAMPLE_ID → plate and position. Returns the number of plates.
size_t writeChartLayout(const std::string& dir, const std::vector<Tone>& tones,
                        const ChartLayoutOptions& options);

} // namespace metamer
