/// @file LayeredHalftoner.h
/// @brief Layered halftoning and translucency control (paper §4.2, docs/design.md
/// §"Layered halftoning"): tonal values C, M, Y, K, γ per voxel → one material per voxel.
///
/// Voxels closer to their object's surface than the near depth d_near are halftoned by vector
/// error diffusion over the material simplex (C, M, Y, K, white) within layers of equal
/// distance ℓ = ⌊d / h⌋, h = the largest voxel step; error goes only to not-yet-visited
/// neighbours of the same layer and object, in the slice and in the next slice, with weights by
/// physical offset. Deeper voxels are white. Then every white voxel becomes clear iff
/// u(x, y, z, seed) < τ(γ, d) (paper eq. 3), u from core/Hash.h. docs/halftone.md explains the
/// traversal, the filter and the restart rule.
///
/// Determinism: the error state restarts (is zero) at every slice z that is a multiple of
/// HalftoneOptions::restartSlices, and no error crosses into such a slice. So slice z depends
/// only on the slices [bandStart(z), z + 1]: a run over any z range gives the same bytes as the
/// same slices of a full run, provided it starts feeding at bandStart of its first slice. Layers
/// are independent error domains and run in parallel, each in a fixed order, so the output is
/// the same for any thread count.
///
/// Memory: 2 × 16 B per voxel of a slice (error of this and the next slice), 2 B per voxel of a
/// slice (layer maps), nothing per slice kept beyond that. Time: empty and deep voxels cost a
/// few ns (deep voxels with 0 < τ < 1 need one hash); near-surface voxels about 13 neighbour
/// tests each.
#pragma once

#include <metamer/core/Error.h>
#include <metamer/halftone/Printer.h>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

namespace metamer {

struct Slice;

/// Tonal values are missing where the halftoner needs them (an input that was not separated,
/// or an object without raw tones): an InputError that a tool completes with its remedy.
class MissingTonesError : public InputError {
public:
    using InputError::InputError;
};

struct HalftoneOptions {
    /// d_near, mm: C, M, Y, K only up to this depth below the surface; deeper is white.
    double nearDepthMm = 0.5;
    /// t of paper eq. 3, in (0, 1): γ ≤ t is reached near the surface, the rest deeper.
    double threshold = 0.5;
    /// Seed of the white → clear hash.
    uint64_t seed = 0;
    /// The error state restarts at every multiple of this many slices (see the file comment).
    int32_t restartSlices = 32;
    /// β: strength of the next-slice term β (p − chosen), spread over the next slice's
    /// same-layer neighbours; it keeps dots of consecutive slices of a layer from stacking.
    /// 0.1 halves the stacking of independent slices and keeps the in-slice spacing ≥ 0.8 of
    /// the hexagonal packing on J750 voxels (docs/halftone.md).
    double crossSliceShare = 0.1;
};

/// One slice as the halftoner reads it: W × H arrays, index y * W + x, borrowed (not copied).
/// Tonal values come either through a payload index per voxel into a table (the slice stream's
/// PayloadTable::tone; kNoPayload = none) or as five planar arrays C, M, Y, K, γ.
struct HalftoneSlice {
    int32_t z = 0;
    const int32_t* object = nullptr;   ///< owner ID, 0 = empty
    const float* distance = nullptr;   ///< mm to the owner's surface (∞: no surface, white)
    const uint32_t* payload = nullptr; ///< with toneTable
    const std::array<float, 5>* toneTable = nullptr;
    size_t toneTableSize = 0;
    /// Tells tables apart that share an address and a size: the halftoner keeps what it
    /// derives from a table (checks, deep thresholds) until the pointer, the size or this
    /// changes, so a caller that rewrites a table in place, or frees one and allocates
    /// another, gives each contents its own version.
    uint64_t toneTableVersion = 0;
    std::array<const float*, 5> tonePlanes{}; ///< used when payload is null

    /// A view of a slice-stream slice whose payloads index `tones` (e.g. PayloadTable::tone),
    /// with that table's version (see toneTableVersion).
    static HalftoneSlice fromStream(const Slice& slice,
                                    const std::vector<std::array<float, 5>>& tones,
                                    uint64_t tableVersion = 0);
};

/// τ(γ, d) of paper eq. 3: the probability that a white voxel becomes clear.
double whiteToClearProbability(double gamma, bool nearSurface, double threshold);

/// Material probabilities (c, m, y, k, w) of a tone (docs/design.md §"Material probabilities"): (c,
/// m, y, k, 1 − s) for s = c + m + y + k ≤ 1, else (c, m, y, k) / s and no white.
std::array<float, 5> materialProbabilities(const std::array<float, 5>& tone);

class LayeredHalftoner {
public:
    /// @throw UsageError for options out of range (near depth ≤ 0 or more than 254 layers,
    /// threshold outside (0, 1), restartSlices < 1, β outside [0, 1)) or a printer without the
    /// six roles.
    LayeredHalftoner(const HalftoneOptions& options, const Printer& printer, glm::ivec3 dims,
                     glm::dvec3 voxelSize);
    ~LayeredHalftoner();
    LayeredHalftoner(const LayeredHalftoner&) = delete;
    LayeredHalftoner& operator=(const LayeredHalftoner&) = delete;

    /// The first slice to feed so that slice z comes out exactly as in a full run.
    int32_t bandStart(int32_t z) const;
    /// h, mm, and the number of layers ⌈d_near / h⌉.
    double layerThicknessMm() const;
    int layerCount() const;

    /// Halftones `current` into material[y * W + x] (0 empty, else the printer's index). next
    /// must be slice current.z + 1 whenever that slice exists and does not start a band (its
    /// layers decide where this slice's error may go); it is ignored otherwise. current.z must
    /// be a band start or follow the previous call's slice.
    /// @throw Error for slices out of order or a missing next slice; InputError for a tonal
    /// value outside [0, 1] (e.g. −1: a surface voxel `metamer separate` has not filled).
    void process(const HalftoneSlice& current, const HalftoneSlice* next, uint8_t* material);

    /// The settings to record with the output: halftoner, near_depth_mm, threshold, seed,
    /// restart_slices, cross_slice_share, layer_thickness_mm, layers, printer.
    nlohmann::json metadata() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

} // namespace metamer
