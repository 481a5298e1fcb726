// Shader "noise": fractal noise mixing two RGBAs (the paper's Fig. 14, a dragon whose colour
// "resembl[es] a mix of red and blue waxes"). The pattern lives in world millimetres
// (ShadeSample::positionMm), not in normalised print coordinates, so its features keep their
// size and shape whatever the print's aspect ratio.
//
//   {"type": "noise", "rgba_a": [0.8, 0.1, 0.1, 0.3], "rgba_b": [0.1, 0.2, 0.8, 0.3],
//    "scale": 5, "octaves": 4, "seed": 0, "bias": 0.5}
//
//   rgba_a, rgba_b  [r, g, b, a] in [0, 1], required: the two materials being mixed
//   scale           feature size in mm, > 0 (default 5): the lattice spacing of the coarsest octave
//   octaves         integer in [1, 12] (default 4): each further octave halves the feature size
//                   and the amplitude
//   seed            integer (default 0): another seed gives another, equally distributed pattern
//   bias            number in [0, 1] (default 0.5): the expected fraction of rgba_b; 0 gives
//                   rgba_a everywhere, 1 gives rgba_b everywhere
// The mesh's RGBA is replaced entirely: rgba = mix(rgba_a, rgba_b, t).
//
// How t is made. n(p) is fractal Brownian motion: the normalised sum over octaves o of
// 2^-o · g(2^o · p / scale + shift_o) where g is gradient noise on the integer lattice (a gradient
// from 12 cube-edge directions hashed per lattice point from (lattice point, seed, o), quintic
// fade, trilinear blend; g = 0 on the lattice, so each octave gets its own hashed sub-lattice
// shift, lest all octaves vanish together on the coarse lattice). n is not uniformly distributed
// (near-Gaussian, more so with more octaves), so it goes through its own distribution function:
// u = F(n), where F is tabulated at construction from 8192 samples of n at hashed positions
// (a fixed table seed, so F depends on 'octaves' alone). u is then close to uniform on [0, 1] and
// t = smoothstep(c − w, c + w, u) with c = 1 − bias and half-width w = min(0.1, c, 1 − c):
// because smoothstep is point-symmetric about c and the window lies inside [0, 1], the mean of t
// is bias, and about 2w of the surface shows a blend between the two materials.
// Everything is a pure function of (positionMm, parameters): deterministic for any threading.
#include <metamer/core/Hash.h>
#include <metamer/io/ShaderParams.h>
#include <metamer/io/SurfaceShader.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace metamer {
namespace {

/// Quintic fade 6t^5 − 15t^4 + 10t^3: C2 across lattice cells.
inline double fade(double t) {
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
}

inline double lerp(double a, double b, double t) {
    return a + (b - a) * t;
}

/// The 12 directions from a cube's centre to its edges' midpoints: no axis is favoured, and the
/// set is closed under negation, so the noise is symmetric about 0.
constexpr double kEdgeGradients[12][3] = {{1, 1, 0}, {-1, 1, 0}, {1, -1, 0}, {-1, -1, 0},
                                          {1, 0, 1}, {-1, 0, 1}, {1, 0, -1}, {-1, 0, -1},
                                          {0, 1, 1}, {0, -1, 1}, {0, 1, -1}, {0, -1, -1}};

/// dot(g, d) for the gradient g that the hash picks.
inline double gradientDot(uint64_t hash, double dx, double dy, double dz) {
    const double* g = kEdgeGradients[(hash >> 32) % 12];
    return g[0] * dx + g[1] * dy + g[2] * dz;
}

/// Gradient noise at p (lattice units); zero on lattice points, symmetric about 0.
double gradientNoise(double x, double y, double z, uint64_t seed) {
    const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
    // The hash wraps lattice indices to 32 bits: a period of 2^32 cells, far beyond any print.
    const auto ix = int32_t(int64_t(fx)), iy = int32_t(int64_t(fy)), iz = int32_t(int64_t(fz));
    const double dx = x - fx, dy = y - fy, dz = z - fz;
    double corner[8];
    for (int c = 0; c < 8; ++c) {
        const int ox = c & 1, oy = (c >> 1) & 1, oz = (c >> 2) & 1;
        const uint64_t h =
            hashVoxel(int32_t(uint32_t(ix) + uint32_t(ox)), int32_t(uint32_t(iy) + uint32_t(oy)),
                      int32_t(uint32_t(iz) + uint32_t(oz)), seed);
        corner[c] = gradientDot(h, dx - ox, dy - oy, dz - oz);
    }
    const double u = fade(dx), v = fade(dy), w = fade(dz);
    const double x00 = lerp(corner[0], corner[1], u), x10 = lerp(corner[2], corner[3], u);
    const double x01 = lerp(corner[4], corner[5], u), x11 = lerp(corner[6], corner[7], u);
    return lerp(lerp(x00, x10, v), lerp(x01, x11, v), w);
}

/// Fractal Brownian motion over octaves, normalised by the sum of amplitudes.
class FractalNoise {
public:
    FractalNoise(int octaves, uint64_t seed) {
        for (int o = 0; o < octaves; ++o) {
            Octave oct;
            oct.seed = mix64(mix64(seed) + uint64_t(o));
            for (int a = 0; a < 3; ++a)
                oct.shift[a] = uniformAtVoxel(o, a, 0, ~seed);
            oct.frequency = std::ldexp(1.0, o);
            oct.amplitude = std::ldexp(1.0, -o);
            mAmplitudeSum += oct.amplitude;
            mOctaves.push_back(oct);
        }
    }

    /// p in lattice units of the coarsest octave.
    double operator()(double x, double y, double z) const {
        double sum = 0.0;
        for (const Octave& o : mOctaves)
            sum += o.amplitude * gradientNoise(x * o.frequency + o.shift[0],
                                               y * o.frequency + o.shift[1],
                                               z * o.frequency + o.shift[2], o.seed);
        return sum / mAmplitudeSum;
    }

private:
    struct Octave {
        uint64_t seed;
        std::array<double, 3> shift;
        double frequency, amplitude;
    };
    std::vector<Octave> mOctaves;
    double mAmplitudeSum = 0.0;
};

class NoiseShader final : public SurfaceShader {
public:
    NoiseShader(const nlohmann::json& params, const std::string& where) {
        ShaderParams p(params, where, {"rgba_a", "rgba_b", "scale", "octaves", "seed", "bias"});
        if (!p.has("rgba_a") || !p.has("rgba_b"))
            throw InputError(where + ": shader 'noise' needs 'rgba_a' and 'rgba_b' (the two "
                                     "RGBAs it mixes)");
        mRgbaA = p.rgba("rgba_a");
        mRgbaB = p.rgba("rgba_b");
        const double scale = p.number("scale", /*fallback=*/5.0);
        if (!(scale > 0.0))
            throw InputError(where + ".scale: expected a positive number (mm), got " +
                             std::to_string(scale));
        mInvScale = 1.0 / scale;
        const int64_t octaves = integer(params, where, "octaves", /*fallback=*/4);
        if (octaves < 1 || octaves > 12)
            throw InputError(where + ".octaves: expected an integer in [1, 12], got " +
                             std::to_string(octaves));
        const uint64_t seed = uint64_t(integer(params, where, "seed", /*fallback=*/0));
        mBias = p.unitNumber("bias", /*fallback=*/0.5f);
        mCenter = 1.0 - double(mBias);
        mHalfWidth = std::min({0.1, mCenter, 1.0 - mCenter});

        mNoise = FractalNoise(int(octaves), seed);
        tabulateDistribution(int(octaves));
    }

    void shade(ShadeSample* samples, size_t n) const override {
        for (size_t i = 0; i < n; ++i) {
            ShadeSample& s = samples[i];
            const float t = mixFraction(s.positionMm);
            s.rgba = mRgbaA + (mRgbaB - mRgbaA) * t;
        }
    }

private:
    /// A JSON integer, or a number without fractional part, within ±2^53.
    static int64_t integer(const nlohmann::json& params, const std::string& where,
                           const std::string& key, int64_t fallback) {
        if (!params.contains(key)) return fallback;
        const auto& v = params.at(key);
        if (v.is_number_unsigned()) return int64_t(v.get<uint64_t>());
        if (v.is_number_integer()) return v.get<int64_t>();
        if (v.is_number_float()) {
            const double d = v.get<double>();
            if (std::isfinite(d) && std::floor(d) == d && std::fabs(d) <= 9007199254740992.0)
                return int64_t(d);
        }
        throw InputError(where + "." + key + ": expected an integer");
    }

    /// Tabulates the quantiles of n so that u = F(n) is close to uniform; see the file comment.
    void tabulateDistribution(int octaves) {
        constexpr int kSamples = 8192;
        constexpr uint64_t kTableSeed = 0x6d65746e6f697365ull; // fixed: F depends on octaves only
        const FractalNoise noise(octaves, kTableSeed);
        std::vector<double> values(kSamples);
        for (int i = 0; i < kSamples; ++i) {
            // Spread over 1024^3 coarse cells, so that the samples are practically independent.
            const double x = 1024.0 * uniformAtVoxel(i, 0, 1, kTableSeed);
            const double y = 1024.0 * uniformAtVoxel(i, 1, 1, kTableSeed);
            const double z = 1024.0 * uniformAtVoxel(i, 2, 1, kTableSeed);
            values[i] = noise(x, y, z);
        }
        std::sort(values.begin(), values.end());
        for (int k = 0; k <= kQuantiles; ++k)
            mQuantiles[k] = values[size_t(std::lround(double(k) * (kSamples - 1) / kQuantiles))];
    }

    /// F(n): piecewise linear between the tabulated quantiles, clamped to [0, 1].
    double distribution(double n) const {
        if (n <= mQuantiles.front()) return 0.0;
        if (n >= mQuantiles.back()) return 1.0;
        const auto it = std::upper_bound(mQuantiles.begin(), mQuantiles.end(), n);
        const size_t k = size_t(it - mQuantiles.begin()); // mQuantiles[k-1] <= n < mQuantiles[k]
        const double lo = mQuantiles[k - 1], hi = mQuantiles[k];
        const double within = hi > lo ? (n - lo) / (hi - lo) : 0.0;
        return (double(k - 1) + within) / kQuantiles;
    }

    float mixFraction(const glm::dvec3& positionMm) const {
        if (mBias <= 0.0f) return 0.0f;
        if (mBias >= 1.0f) return 1.0f;
        const glm::dvec3 p = positionMm * mInvScale;
        const double u = distribution(mNoise(p.x, p.y, p.z));
        const double x = std::clamp((u - (mCenter - mHalfWidth)) / (2.0 * mHalfWidth), 0.0, 1.0);
        return float(x * x * (3.0 - 2.0 * x));
    }

    static constexpr int kQuantiles = 256;
    glm::vec4 mRgbaA{0.0f}, mRgbaB{1.0f};
    double mInvScale = 0.2;
    float mBias = 0.5f;
    double mCenter = 0.5, mHalfWidth = 0.1;
    FractalNoise mNoise{1, 0};
    std::array<double, kQuantiles + 1> mQuantiles{};
};

const Registrar<SurfaceShaderRegistry> sRegister("noise", [](const nlohmann::json& params,
                                                             const std::string& where) {
    return std::make_unique<NoiseShader>(params, where);
});

} // namespace
} // namespace metamer
