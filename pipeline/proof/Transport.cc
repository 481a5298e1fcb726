// The proof's transport kernel: exact free-flight sampling through piecewise-constant voxel
// media, Henyey–Greenstein scattering, and Fresnel boundaries on the voxel faces between air
// and material (smooth, or rough with cosine-distributed directions).
#include <metamer/proof/Transport.h>

#include <metamer/color/VirtualPrinter.h>
#include <metamer/core/Error.h>
#include <metamer/core/Hash.h>

#include <glm/common.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace metamer {

void OpticalVolume::validate() const {
    if (dims.x <= 0 || dims.y <= 0 || dims.z <= 0) throw UsageError("the volume has no voxels");
    if (!(voxelSize.x > 0 && voxelSize.y > 0 && voxelSize.z > 0))
        throw UsageError("voxel sizes must be > 0 mm");
    const size_t n = size_t(dims.x) * size_t(dims.y) * size_t(dims.z);
    if (voxels.size() != n)
        throw UsageError("the volume holds " + std::to_string(voxels.size()) +
                         " voxels, its size says " + std::to_string(n));
    if (media.empty() || media.size() > 255) throw UsageError("1 to 255 media needed");
    for (const uint8_t m : voxels)
        if (m > media.size())
            throw UsageError("a voxel refers to medium " + std::to_string(m) + " of " +
                             std::to_string(media.size()));
    if (!(anisotropy > -1.0 && anisotropy < 1.0))
        throw UsageError("the anisotropy g must lie in (-1, 1)");
    if (!(refractiveIndex >= 1.0)) throw UsageError("the refractive index must be >= 1");
}

PathRng::PathRng(uint64_t seed, uint64_t stream, uint64_t index)
    : mState(mix64(mix64(mix64(seed) ^ stream) ^ index)) {}

double PathRng::uniform() {
    // SplitMix64: the state advances by the golden-ratio increment, the output is its mix.
    mState += 0x9e3779b97f4a7c15ull;
    uint64_t z = mState;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return double(z >> 11) * (1.0 / 9007199254740992.0);
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Distance from p (in or on voxel v) along d to the face where it leaves v, and that face's
/// axis. Faces come from v's index, not from p, so a point on a face belongs to the voxel the
/// walk says it is in.
inline double nextFace(const OpticalVolume& vol, const glm::ivec3& v, const glm::dvec3& p,
                       const glm::dvec3& d, int& axis) {
    double best = kInf;
    axis = 0;
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) continue;
        const double bound =
            vol.originMm[a] + double(v[a] + (d[a] > 0.0 ? 1 : 0)) * vol.voxelSize[a];
        const double t = std::max(0.0, (bound - p[a]) / d[a]);
        if (t < best) {
            best = t;
            axis = a;
        }
    }
    return best;
}

inline bool inBox(const OpticalVolume& vol, const glm::ivec3& v) {
    return v.x >= 0 && v.y >= 0 && v.z >= 0 && v.x < vol.dims.x && v.y < vol.dims.y &&
           v.z < vol.dims.z;
}

/// A direction with cosine-weighted distribution in the hemisphere of axis `axis`, sign s.
glm::dvec3 cosineHemisphere(int axis, double s, PathRng& rng) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    const double r = std::sqrt(u1), phi = 2.0 * M_PI * u2;
    glm::dvec3 d(0.0);
    d[axis] = s * std::sqrt(std::max(0.0, 1.0 - u1));
    d[(axis + 1) % 3] = r * std::cos(phi);
    d[(axis + 2) % 3] = r * std::sin(phi);
    return d;
}

/// A direction of the matte interface's lobe on the side (axis, s): density ∝ F(θ) cos θ
/// (reflect = true) or ∝ (1 − F(θ)) cos θ, F = km::fresnelReflectance(nFrom, nTo, cos θ) for
/// light arriving from that side. Rejection from the cosine lobe, so the path's weight stays 1:
/// F ≤ 1 always and 1 − F ≤ 1 − F(0), which bounds the acceptance ratios.
glm::dvec3 matteLobe(int axis, double s, bool reflect, double nFrom, double nTo, PathRng& rng) {
    const double r0 = (nFrom - nTo) / (nFrom + nTo), maxTransmit = 1.0 - r0 * r0;
    for (;;) {
        const glm::dvec3 d = cosineHemisphere(axis, s, rng);
        const double F = km::fresnelReflectance(nFrom, nTo, d[axis]);
        const double accept = reflect ? F : (1.0 - F) / maxTransmit;
        if (rng.uniform() < accept) return d;
    }
}

/// Two unit vectors completing d to an orthonormal frame (Duff et al. 2017).
void frame(const glm::dvec3& d, glm::dvec3& t, glm::dvec3& b) {
    const double sign = std::copysign(1.0, d.z);
    const double a = -1.0 / (sign + d.z);
    const double c = d.x * d.y * a;
    t = glm::dvec3(1.0 + sign * d.x * d.x * a, sign * c, -sign * d.x);
    b = glm::dvec3(c, sign + d.y * d.y * a, -d.y);
}

/// Henyey–Greenstein scattering of direction d with anisotropy g (inversion of its CDF).
glm::dvec3 scatterHG(const glm::dvec3& d, double g, PathRng& rng) {
    const double u = rng.uniform(), phi = 2.0 * M_PI * rng.uniform();
    double cosTheta;
    if (std::fabs(g) < 1e-4) {
        cosTheta = 1.0 - 2.0 * u;
    } else {
        const double sq = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
        cosTheta = std::clamp((1.0 + g * g - sq * sq) / (2.0 * g), -1.0, 1.0);
    }
    const double sinTheta = std::sqrt(std::max(0.0, 1.0 - cosTheta * cosTheta));
    glm::dvec3 t, b;
    frame(d, t, b);
    const glm::dvec3 out =
        sinTheta * std::cos(phi) * t + sinTheta * std::sin(phi) * b + cosTheta * d;
    return out / std::sqrt(glm::dot(out, out));
}

/// Snell refraction through the face of `axis` with relative index eta = n1/n2 (not beyond
/// the critical angle: the caller reflects there, since F = 1).
glm::dvec3 refract(const glm::dvec3& d, int axis, double eta) {
    const double c = std::fabs(d[axis]);
    const double sin2 = eta * eta * std::max(0.0, 1.0 - c * c);
    glm::dvec3 out = eta * d;
    out[axis] = std::copysign(std::sqrt(std::max(0.0, 1.0 - sin2)), d[axis]);
    return out / std::sqrt(glm::dot(out, out));
}

double exponentialDepth(PathRng& rng) {
    return -std::log(1.0 - rng.uniform());
}

} // namespace

VolumeTracer::VolumeTracer(const OpticalVolume& volume, SurfaceFinish finish,
                           uint32_t maxCollisions)
    : mVolume(volume), mFinish(finish), mMaxCollisions(maxCollisions) {
    mVolume.validate();
    // Per brick of kBrick³ voxels: the one value all its voxels have (0: air), or kMixed —
    // for crossing uniform air and uniform material in one step.
    mBricks = (mVolume.dims + kBrick - 1) / kBrick;
    mBrickValue.assign(size_t(mBricks.x) * size_t(mBricks.y) * size_t(mBricks.z), kUnset);
    tbb::parallel_for(0, mBricks.z, [&](int bz) {
        for (int z = bz * kBrick; z < std::min(mVolume.dims.z, (bz + 1) * kBrick); ++z)
            for (int y = 0; y < mVolume.dims.y; ++y) {
                const uint8_t* row =
                    mVolume.voxels.data() +
                    (size_t(z) * size_t(mVolume.dims.y) + size_t(y)) * size_t(mVolume.dims.x);
                uint16_t* bricks =
                    mBrickValue.data() +
                    (size_t(bz) * size_t(mBricks.y) + size_t(y / kBrick)) * size_t(mBricks.x);
                for (int x = 0; x < mVolume.dims.x; ++x) {
                    uint16_t& b = bricks[x / kBrick];
                    if (b == kUnset)
                        b = row[x];
                    else if (b != row[x])
                        b = kMixed;
                }
            }
    });
    mMeanExternal = km::diffuseReflectance(1.0, mVolume.refractiveIndex);
    mMeanInternal = km::diffuseReflectance(mVolume.refractiveIndex, 1.0);
    const size_t stride = mVolume.media.size() + 1;
    mSigmaT.assign(size_t(kSpectralBands) * stride, 0.0);
    mAlbedo.assign(size_t(kSpectralBands) * stride, 1.0);
    for (size_t b = 0; b < size_t(kSpectralBands); ++b)
        for (size_t m = 0; m < mVolume.media.size(); ++m) {
            const double sa = std::max(0.0, mVolume.media[m].sigmaA[b]);
            const double ss = std::max(0.0, mVolume.media[m].sigmaS[b]);
            mSigmaT[b * stride + m + 1] = sa + ss;
            mAlbedo[b * stride + m + 1] = sa + ss > 0.0 ? ss / (sa + ss) : 1.0;
        }
}

uint16_t VolumeTracer::brickValue(const glm::ivec3& v) const {
    const glm::ivec3 b = v / kBrick;
    return mBrickValue[(size_t(b.z) * size_t(mBricks.y) + size_t(b.y)) * size_t(mBricks.x) +
                       size_t(b.x)];
}

double VolumeTracer::brickExit(const glm::ivec3& v, const glm::dvec3& p, const glm::dvec3& d,
                               glm::ivec3& lo, glm::ivec3& hi, int& axis) const {
    const OpticalVolume& vol = mVolume;
    lo = (v / kBrick) * kBrick;
    hi = glm::min(lo + kBrick, vol.dims) - 1;
    double best = kInf;
    axis = 0;
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) continue;
        const double bound =
            vol.originMm[a] + double(d[a] > 0.0 ? hi[a] + 1 : lo[a]) * vol.voxelSize[a];
        const double t = std::max(0.0, (bound - p[a]) / d[a]);
        if (t < best) {
            best = t;
            axis = a;
        }
    }
    return best;
}

glm::ivec3 VolumeTracer::voxelIn(const glm::dvec3& p, const glm::ivec3& lo,
                                 const glm::ivec3& hi) const {
    const OpticalVolume& vol = mVolume;
    glm::ivec3 v;
    for (int a = 0; a < 3; ++a)
        v[a] =
            std::clamp(int(std::floor((p[a] - vol.originMm[a]) / vol.voxelSize[a])), lo[a], hi[a]);
    return v;
}

int VolumeTracer::airStep(const glm::ivec3& v, glm::dvec3& p, const glm::dvec3& d,
                          glm::ivec3& nv) const {
    const OpticalVolume& vol = mVolume;
    int axis;
    if (inBox(vol, v) && brickValue(v) == 0) {
        // A brick of air: leave it in one step (nothing but air is skipped); nv is the voxel
        // beyond the face it leaves through.
        glm::ivec3 lo, hi;
        p += d * brickExit(v, p, d, lo, hi, axis);
        nv = voxelIn(p, lo, hi);
        nv[axis] = d[axis] > 0.0 ? hi[axis] + 1 : lo[axis] - 1;
        return axis;
    }
    p += d * nextFace(vol, v, p, d, axis);
    nv = v;
    nv[axis] += d[axis] > 0.0 ? 1 : -1;
    return axis;
}

bool VolumeTracer::enter(const PathState& start, glm::dvec3& p, glm::ivec3& v) const {
    p = start.position;
    if (start.voxel.x != -1 || start.voxel.y != -1 || start.voxel.z != -1) {
        v = start.voxel;
        return true;
    }
    const OpticalVolume& vol = mVolume;
    const glm::dvec3 lo = vol.minCorner(), hi = vol.maxCorner(), d = start.direction;
    const glm::dvec3 rel = (p - lo) / vol.voxelSize;
    const glm::ivec3 cell(int(std::floor(rel.x)), int(std::floor(rel.y)), int(std::floor(rel.z)));
    if (inBox(vol, cell)) {
        v = cell; // starts in the box (callers start in air)
        return true;
    }
    // Outside: the slab test gives the entry point and the axis of the face it crosses.
    double tIn = -kInf, tOut = kInf;
    int entryAxis = 0;
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) {
            if (p[a] < lo[a] || p[a] > hi[a]) return false;
            continue;
        }
        double t0 = (lo[a] - p[a]) / d[a], t1 = (hi[a] - p[a]) / d[a];
        if (t0 > t1) std::swap(t0, t1);
        if (t0 > tIn) {
            tIn = t0;
            entryAxis = a;
        }
        tOut = std::min(tOut, t1);
    }
    if (!(tIn <= tOut) || tOut < 0.0) return false;
    p = p + d * std::max(0.0, tIn);
    const glm::dvec3 r = (p - lo) / vol.voxelSize;
    for (int a = 0; a < 3; ++a)
        v[a] = std::clamp(int(std::floor(r[a])), 0, vol.dims[a] - 1);
    // Start in the (virtual, empty) voxel just outside the face it enters through.
    v[entryAxis] = d[entryAxis] > 0.0 ? -1 : vol.dims[entryAxis];
    return true;
}

PathResult VolumeTracer::trace(const PathState& start, int band, PathRng& rng) const {
    const OpticalVolume& vol = mVolume;
    const size_t stride = vol.media.size() + 1;
    const double* sigmaT = mSigmaT.data() + size_t(band) * stride;
    const double* albedo = mAlbedo.data() + size_t(band) * stride;
    const double n = vol.refractiveIndex, g = vol.anisotropy;
    const bool matte = mFinish == SurfaceFinish::Matte;

    PathResult result;
    glm::dvec3 p, d = start.direction;
    glm::ivec3 v;
    auto finish = [&](PathEnd end, const glm::ivec3& voxel) {
        result.end = end;
        result.state.position = p;
        result.state.direction = d;
        result.state.voxel = voxel;
        return result;
    };
    if (!enter(start, p, v)) {
        p = start.position;
        return finish(PathEnd::Escaped, glm::ivec3(-1));
    }

    int outsideSteps = 0;
    uint32_t surfaceEvents = 0;
    for (;;) {
        // ---- in air: walk to the next filled voxel or out of the box ----
        bool entered = false;
        while (!entered) {
            glm::ivec3 nv;
            const int axis = airStep(v, p, d, nv);
            if (!inBox(vol, nv)) {
                // A straight ray that leaves a box never comes back; a start outside it may
                // graze along a face for a step or two before it enters.
                if (inBox(vol, v) || ++outsideSteps > 4)
                    return finish(PathEnd::Escaped, glm::ivec3(-1));
                v = nv;
                continue;
            }
            if (vol.at(nv) == 0) {
                v = nv;
                continue;
            }
            // Air → medium through the face of `axis`.
            result.interacted = true;
            const double s = d[axis] > 0.0 ? 1.0 : -1.0;
            const double F = km::fresnelReflectance(1.0, n, d[axis]);
            if (rng.uniform() < F) {
                if (matte) {
                    // Reflected into air: lobe ∝ F(air → medium) cos θ.
                    d = matteLobe(axis, -s, true, 1.0, n, rng);
                    result.normal = glm::dvec3(0.0);
                    result.normal[axis] = -s;
                    result.surfaceReflection = true;
                    return finish(PathEnd::Diffuse, v);
                }
                d[axis] = -d[axis];
                continue;
            }
            // Into the medium: diffuse (cosine) on the matte surface.
            d = matte ? cosineHemisphere(axis, s, rng) : refract(d, axis, 1.0 / n);
            v = nv;
            entered = true;
        }
        // ---- in a medium: free flights, collisions, until it leaves through the surface ----
        double tau = exponentialDepth(rng);
        for (;;) {
            const uint8_t m = vol.at(v);
            const double st = sigmaT[m];
            int axis;
            glm::ivec3 nv = v;
            if (brickValue(v) == m) {
                // A brick of this one material: the flight either ends inside it or crosses it
                // in one step (no face inside it changes σ).
                glm::ivec3 lo, hi;
                const double t = brickExit(v, p, d, lo, hi, axis);
                if (st * t > tau) {
                    p += d * (tau / st);
                    v = voxelIn(p, lo, hi);
                    if (++result.collisions > mMaxCollisions) return finish(PathEnd::Truncated, v);
                    if (rng.uniform() >= albedo[m]) return finish(PathEnd::Absorbed, v);
                    d = scatterHG(d, g, rng);
                    tau = exponentialDepth(rng);
                    continue;
                }
                tau -= st * t;
                p += d * t;
                nv = voxelIn(p, lo, hi);
                // The voxel just inside the brick's face, then the one beyond it.
                v = nv;
                v[axis] = d[axis] > 0.0 ? hi[axis] : lo[axis];
                nv = v;
                nv[axis] += d[axis] > 0.0 ? 1 : -1;
            } else {
                const double t = nextFace(vol, v, p, d, axis);
                if (st * t > tau) {
                    p += d * (tau / st);
                    if (++result.collisions > mMaxCollisions) return finish(PathEnd::Truncated, v);
                    if (rng.uniform() >= albedo[m]) return finish(PathEnd::Absorbed, v);
                    d = scatterHG(d, g, rng);
                    tau = exponentialDepth(rng);
                    continue;
                }
                tau -= st * t;
                p += d * t;
                nv[axis] += d[axis] > 0.0 ? 1 : -1;
            }
            if (vol.at(nv) != 0) {
                v = nv; // into the next voxel: same index, no boundary
                continue;
            }
            // Medium → air: the remaining optical depth stays valid after a reflection (the
            // exponential has no memory). Surface events count against the limit too: in a
            // medium that hardly interacts, total internal reflection could go on and on.
            if (++surfaceEvents > mMaxCollisions) return finish(PathEnd::Truncated, v);
            const double s = d[axis] > 0.0 ? 1.0 : -1.0;
            // Matte: the diffuse internal reflectance F̄ (Saunderson's k2) whatever the arrival
            // angle, back into a cosine lobe; polished: Fresnel at the arrival angle.
            const double F = matte ? mMeanInternal : km::fresnelReflectance(n, 1.0, d[axis]);
            if (rng.uniform() < F) {
                if (matte)
                    d = cosineHemisphere(axis, -s, rng);
                else
                    d[axis] = -d[axis];
                continue;
            }
            if (matte) {
                d = matteLobe(axis, s, false, 1.0, n, rng); // ∝ (1 − F(air → medium)) cos θ
                result.normal = glm::dvec3(0.0);
                result.normal[axis] = s;
                return finish(PathEnd::Diffuse, nv);
            }
            d = refract(d, axis, n);
            if (!inBox(vol, nv)) return finish(PathEnd::Escaped, glm::ivec3(-1));
            v = nv;
            break; // back in air, inside the box
        }
    }
}

double VolumeTracer::matteDensity(const PathResult& event, const glm::dvec3& w) const {
    const double c = glm::dot(w, event.normal);
    if (c <= 0.0) return 0.0;
    const double F = km::fresnelReflectance(1.0, mVolume.refractiveIndex, c);
    if (event.surfaceReflection) return mMeanExternal > 0.0 ? F * c / (M_PI * mMeanExternal) : 0.0;
    return (1.0 - F) * c / (M_PI * (1.0 - mMeanExternal));
}

bool VolumeTracer::occluded(const PathState& start) const {
    const OpticalVolume& vol = mVolume;
    glm::dvec3 p, d = start.direction;
    glm::ivec3 v;
    if (!enter(start, p, v)) return false;
    int outsideSteps = 0;
    for (;;) {
        glm::ivec3 nv;
        airStep(v, p, d, nv);
        if (!inBox(vol, nv)) {
            if (inBox(vol, v) || ++outsideSteps > 4) return false;
        } else if (vol.at(nv) != 0) {
            return true;
        }
        v = nv;
    }
}

} // namespace metamer
