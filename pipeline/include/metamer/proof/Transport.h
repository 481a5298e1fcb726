/// @file Transport.h
/// @brief The transport kernel of the soft proof: one light path, at one spectral band, through
/// a voxel material arrangement (docs/proof.md, "Transport").
///
/// The part is a grid of voxels, each empty (air) or filled with one medium. Inside, free
/// flights are sampled exactly voxel by voxel (the medium is piecewise constant, so the optical
/// depth is summed along a 3D DDA walk, no majorant needed); at each collision the path is
/// absorbed with probability 1 − albedo (analog: the path weight stays 1, so the kernel's
/// result is where the path leaves, not a weight), else it scatters by the Henyey–Greenstein
/// phase function. The print's surface is the set of voxel faces between air and material,
/// a dielectric of index n (all materials have one index, so faces between two materials are
/// no boundary):
///  - **polished**: smooth Fresnel reflection and Snell refraction on the face;
///  - **matte** (as printed): a rough interface that forgets directions, built to be reciprocal
///    (so tracing from the camera gives the image tracing from the light would) and to agree
///    with the virtual printer's Saunderson correction. From air at θ: reflected with the
///    Fresnel reflectance F(θ) into a lobe ∝ F(θ′) cos θ′, else transmitted into a cosine lobe
///    inside. From inside, at any angle: reflected with F̄_int (the hemispherical mean of the
///    internal Fresnel reflectance, Saunderson's k2 = 0.596 for n = 1.5) into a cosine lobe,
///    else out into a lobe ∝ (1 − F(θ′)) cos θ′. Reciprocity holds because
///    1 − F̄_int = (1 − F̄_ext)/n². (Drawing every new direction from a plain cosine lobe and
///    deciding by F of the arriving direction is not reciprocal: traced from the camera it
///    computes the adjoint surface, which disagreed with the light-traced slab by 5 %.)
///
/// The kernel returns when the path leaves the grid's box, is absorbed, or meets a diffuse
/// (matte) surface event, where the renderer samples the light directly before the path goes on.
/// Everything is deterministic given the PathRng.
#pragma once

#include <metamer/proof/ProofOptics.h>

#include <glm/vec3.hpp>

#include <cstdint>
#include <vector>

namespace metamer {

/// A voxel material arrangement with the media of its voxels.
struct OpticalVolume {
    glm::ivec3 dims{0};        ///< voxels along x, y, z
    glm::dvec3 voxelSize{1.0}; ///< mm
    glm::dvec3 originMm{0.0};  ///< minimum corner of voxel (0, 0, 0)
    /// voxels[(z·H + y)·W + x]: 0 = empty, i + 1 = media[i].
    std::vector<uint8_t> voxels;
    std::vector<ProofMedium> media; ///< at most 255
    double anisotropy = 0.0;        ///< Henyey–Greenstein g of every medium
    double refractiveIndex = 1.5;   ///< of every medium (air outside: 1)

    uint8_t at(const glm::ivec3& v) const {
        if (v.x < 0 || v.y < 0 || v.z < 0 || v.x >= dims.x || v.y >= dims.y || v.z >= dims.z)
            return 0;
        return voxels[(size_t(v.z) * size_t(dims.y) + size_t(v.y)) * size_t(dims.x) + size_t(v.x)];
    }
    glm::dvec3 minCorner() const { return originMm; }
    glm::dvec3 maxCorner() const { return originMm + glm::dvec3(dims) * voxelSize; }
    /// Throws UsageError if dims, sizes, the voxel count or a voxel's medium index is wrong.
    void validate() const;
};

enum class SurfaceFinish { Matte, Polished };

/// A counter-based random stream (SplitMix64 over a key of seed, stream and index): a path's
/// numbers depend only on (seed, pixel, sample), never on which thread traces it.
class PathRng {
public:
    PathRng(uint64_t seed, uint64_t stream, uint64_t index);
    /// Uniform in [0, 1) (53 bits).
    double uniform();

private:
    uint64_t mState;
};

/// How a kernel call ended.
enum class PathEnd {
    Escaped,   ///< left the grid's box (position on the box or where it started, direction)
    Diffuse,   ///< a matte surface event: at position, leaving along direction (already sampled)
    Absorbed,  ///< absorbed in a medium
    Truncated, ///< more collisions, or inner surface events, than the limit (treated as absorbed)
};

struct PathState {
    glm::dvec3 position{0.0};
    glm::dvec3 direction{0.0, 0.0, 1.0};
    /// The voxel the path is in when it starts inside the box (an empty one: the kernel starts
    /// in air); (−1, −1, −1) = find it from the position (a start outside the box is allowed).
    glm::ivec3 voxel{-1};
};

struct PathResult {
    PathEnd end = PathEnd::Escaped;
    PathState state;         ///< where and how it goes on (Escaped, Diffuse)
    glm::dvec3 normal{0.0};  ///< Diffuse: the surface's outward normal there
    bool interacted = false; ///< the path met the part at all (any boundary event)
    /// Diffuse: true for the matte surface's own reflection (the path never went in), false
    /// for light leaving the medium through it.
    bool surfaceReflection = false;
    uint32_t collisions = 0; ///< scattering events inside media
};

/// Traces one path that starts in air (or outside the box) until it leaves the box, is
/// absorbed, or meets a matte surface event. Band b selects σ_a, σ_s of every medium.
class VolumeTracer {
public:
    VolumeTracer(const OpticalVolume& volume, SurfaceFinish finish,
                 uint32_t maxCollisions = 1u << 20);

    PathResult trace(const PathState& start, int band, PathRng& rng) const;
    /// True if the straight ray from a point in air (voxel as in PathState) meets any filled
    /// voxel before leaving the box: the shadow test of direct lighting.
    bool occluded(const PathState& start) const;
    /// The density, per steradian, with which the matte event `event` (a Diffuse result) sends
    /// light along `direction` into air: F(θ) cos θ / (π F̄) for the surface's reflection,
    /// (1 − F(θ)) cos θ / (π (1 − F̄)) for light leaving the medium; F the air → medium
    /// Fresnel reflectance. 0 below the surface. What direct lighting multiplies by.
    double matteDensity(const PathResult& event, const glm::dvec3& direction) const;
    /// F̄ of the air → medium side: the Fresnel reflectance averaged over a cosine-weighted
    /// hemisphere (0.092 for n = 1.5).
    double meanExternalReflectance() const { return mMeanExternal; }

    const OpticalVolume& volume() const { return mVolume; }
    SurfaceFinish finish() const { return mFinish; }

private:
    /// The voxel a start state is in, and its position on the box when it starts outside;
    /// false if the ray misses the box.
    bool enter(const PathState& start, glm::dvec3& p, glm::ivec3& v) const;
    /// One step through air from voxel v: to the next voxel face, or out of v's brick at once
    /// when the brick holds no material. Moves p, sets the voxel beyond; returns the face's axis.
    int airStep(const glm::ivec3& v, glm::dvec3& p, const glm::dvec3& d, glm::ivec3& nv) const;
    /// The value of voxel v's brick (all its voxels' value, or kMixed); v in the box.
    uint16_t brickValue(const glm::ivec3& v) const;
    /// Distance from p along d out of v's brick [lo, hi] (voxels), and the face's axis.
    double brickExit(const glm::ivec3& v, const glm::dvec3& p, const glm::dvec3& d, glm::ivec3& lo,
                     glm::ivec3& hi, int& axis) const;
    /// The voxel of [lo, hi] that holds p (clamped: p may lie on the range's faces).
    glm::ivec3 voxelIn(const glm::dvec3& p, const glm::ivec3& lo, const glm::ivec3& hi) const;

    static constexpr int kBrick = 8;
    static constexpr uint16_t kMixed = 256, kUnset = 0xffff;

    const OpticalVolume& mVolume;
    SurfaceFinish mFinish;
    uint32_t mMaxCollisions;
    /// σ_t and albedo per band and medium: [band · (media + 1) + index], index 0 unused.
    std::vector<double> mSigmaT, mAlbedo;
    double mMeanExternal = 0, mMeanInternal = 0;
    glm::ivec3 mBricks{0};
    std::vector<uint16_t> mBrickValue; ///< per brick: its voxels' one value, or kMixed
};

} // namespace metamer
