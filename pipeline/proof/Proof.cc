// The soft proof: camera, lights and backdrop around the transport kernel, spectral
// accumulation into white-balanced sRGB, per-pixel noise, the material volume reader and the
// PNG output.
#include <metamer/proof/Proof.h>

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/export/GcvfReader.h>
#include <metamer/export/MaterialStack.h>

#include <OpenImageIO/imageio.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>

namespace metamer {

ProofView proofViewFromName(const std::string& name) {
    if (name == "front") return ProofView::Front;
    if (name == "side") return ProofView::Side;
    if (name == "top") return ProofView::Top;
    if (name == "iso") return ProofView::Iso;
    throw UsageError("unknown view '" + name + "': expected front, side, top or iso");
}

ProofLight proofLightFromName(const std::string& name) {
    if (name == "front") return ProofLight::Front;
    if (name == "back") return ProofLight::Back;
    throw UsageError("unknown light '" + name + "': expected front or back");
}

glm::dvec3 EnvironmentMap::at(const glm::dvec3& d) const {
    const double u = 0.5 - std::atan2(d.y, d.x) / (2.0 * M_PI);
    const double v = std::acos(std::clamp(d.z, -1.0, 1.0)) / M_PI;
    const int x = int(std::floor(u * width)) % width; // u = 1 wraps to column 0
    const int y = std::min(height - 1, std::max(0, int(std::floor(v * height))));
    const size_t i = 3 * (size_t(y) * size_t(width) + size_t(x < 0 ? x + width : x));
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

EnvironmentMap readEnvironmentMap(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    if (!in)
        throw InputError(path + ": cannot read the environment map (" + OIIO::geterror() + ")");
    const OIIO::ImageSpec spec = in->spec();
    if (spec.nchannels < 3 || spec.width < 1 || spec.height < 1 ||
        int64_t(spec.width) * spec.height > (int64_t(1) << 28)) {
        in->close();
        throw InputError(path +
                         ": an environment map needs 3 channels (RGB) and at most 2^28 "
                         "pixels; this one has " +
                         std::to_string(spec.nchannels) + " channels, " +
                         std::to_string(spec.width) + " x " + std::to_string(spec.height));
    }
    EnvironmentMap map;
    map.path = path;
    map.width = spec.width;
    map.height = spec.height;
    map.rgb.resize(size_t(spec.width) * size_t(spec.height) * 3);
    const bool ok = in->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, map.rgb.data());
    const std::string error = ok ? std::string() : in->geterror();
    in->close();
    if (!ok) throw InputError(path + ": cannot decode the environment map (" + error + ")");
    for (const float v : map.rgb)
        if (!std::isfinite(v) || v < 0.0f)
            throw InputError(path + ": the environment map holds a negative or non-finite value");
    return map;
}

void validateProofSettings(const ProofSettings& s) {
    if (s.light == ProofLight::Environment && !s.environment)
        throw UsageError("the environment light needs a map");
    if (s.width < 1 || s.height < 1 || s.width > 16384 || s.height > 16384 ||
        int64_t(s.width) * s.height > (int64_t(1) << 26))
        throw UsageError("the image must be 1..16384 pixels a side and at most 2^26 "
                         "pixels, not " +
                         std::to_string(s.width) + "x" + std::to_string(s.height));
    if (s.samplesPerPixel < 1 || s.samplesPerPixel > 65536)
        throw UsageError("samples per pixel must be 1..65536, not " +
                         std::to_string(s.samplesPerPixel));
    if (s.maxBounces < 1) throw UsageError("at least one diffuse bounce is needed");
    if (!std::isfinite(s.targetNoise) || s.targetNoise < 0)
        throw UsageError("the target noise must be a finite number >= 0");
    if (s.targetNoise > 0 &&
        (s.maxSamplesPerPixel < 2 * s.samplesPerPixel || s.maxSamplesPerPixel > 65536))
        throw UsageError("the most samples per pixel must be " +
                         std::to_string(2 * s.samplesPerPixel) + "..65536 (at least two " +
                         "passes of the samples per pixel), not " +
                         std::to_string(s.maxSamplesPerPixel));
    if (!std::isfinite(s.azimuthDeg)) throw UsageError("the azimuth must be finite");
}

std::vector<std::string> turntablePaths(const std::string& output, int frames) {
    if (frames < 1 || frames > 360)
        throw UsageError("a turntable has 1..360 frames, not " + std::to_string(frames));
    const size_t slash = output.find_last_of('/');
    const size_t dot = output.find_last_of('.');
    const bool hasExt = dot != std::string::npos && (slash == std::string::npos || dot > slash + 1);
    const std::string stem = hasExt ? output.substr(0, dot) : output;
    const std::string ext = hasExt ? output.substr(dot) : std::string();
    std::vector<std::string> paths;
    for (int i = 0; i < frames; ++i) {
        char number[16];
        std::snprintf(number, sizeof number, "-%03d", i);
        paths.push_back(stem + number + ext);
    }
    return paths;
}

namespace {

// The lights' geometry (docs/proof.md, "Scene").
constexpr double kLightRadiusDeg = 20.0;    // angular radius of the front disc light
constexpr double kLightElevationDeg = 35.0; // its centre, above the view direction
constexpr double kMargin = 1.15;            // image extent over the part's projected extent
constexpr double kCheckerDivisions = 8.0;   // checker squares across the largest extent

/// Everything about the scene that does not depend on the path.
struct Scene {
    glm::dvec3 forward, up, right, centre;
    double halfWidth = 1, halfHeight = 1, cameraDistance = 1;
    double backdropDistance = 1; // from the centre along forward
    glm::dvec3 toLight;
    double cosLight = 1, solidAngle = 0, lightRadiance = 0;
    double checkerSize = 1;
    bool front = true;
    const EnvironmentMap* environment = nullptr;
    /// Spectral upsampling of the map's linear sRGB: band b's radiance factor of colour c is
    /// min(c) + Σ_k (c_k − min(c)) basis[b][k] (see environmentBasis).
    std::array<glm::dvec3, kSpectralBands> basis{};
};

/// The spectra that turn a linear sRGB colour into a radiance factor per band, so that the
/// proof renders the colour back exactly. With A_b the linear sRGB of band b's weight
/// (Σ_b A_b = (1, 1, 1), the white balance), basis_b = G⁻¹ A_b with G = Σ_b A_b A_bᵀ gives
/// Σ_b A_b basis_b,k = e_k: the smallest spectra (least squares) that reproduce each primary.
/// The grey part of a colour, min(r, g, b), is kept as a flat spectrum, so greys and white
/// stay flat and only the chromatic rest uses these (which may dip below zero in some bands).
std::array<glm::dvec3, kSpectralBands> environmentBasis() {
    const auto& w = proofcolor::xyzWeightsD65();
    std::array<glm::dvec3, kSpectralBands> a{};
    double g[3][3] = {};
    for (int b = 0; b < kSpectralBands; ++b) {
        a[size_t(b)] = proofcolor::xyzToLinearSrgb(w[size_t(b)]);
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                g[i][j] += a[size_t(b)][i] * a[size_t(b)][j];
    }
    // The 3 × 3 inverse by cofactors (G is symmetric positive definite).
    const double det = g[0][0] * (g[1][1] * g[2][2] - g[1][2] * g[2][1]) -
                       g[0][1] * (g[1][0] * g[2][2] - g[1][2] * g[2][0]) +
                       g[0][2] * (g[1][0] * g[2][1] - g[1][1] * g[2][0]);
    double inv[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            const int r0 = (j + 1) % 3, r1 = (j + 2) % 3, c0 = (i + 1) % 3, c1 = (i + 2) % 3;
            inv[i][j] = (g[r0][c0] * g[r1][c1] - g[r0][c1] * g[r1][c0]) / det;
        }
    std::array<glm::dvec3, kSpectralBands> basis{};
    for (int b = 0; b < kSpectralBands; ++b)
        for (int k = 0; k < 3; ++k)
            for (int j = 0; j < 3; ++j)
                basis[size_t(b)][k] += inv[k][j] * a[size_t(b)][j];
    return basis;
}

double environmentRadiance(const Scene& sc, const glm::dvec3& d, int band) {
    const glm::dvec3 c = sc.environment->at(d);
    const double grey = std::min({c.x, c.y, c.z});
    const glm::dvec3& e = sc.basis[size_t(band)];
    return grey + (c.x - grey) * e.x + (c.y - grey) * e.y + (c.z - grey) * e.z;
}

Scene makeScene(const OpticalVolume& vol, const ProofSettings& s) {
    Scene sc;
    switch (s.view) {
    case ProofView::Front:
        sc.forward = {0, 1, 0}, sc.up = {0, 0, 1};
        break;
    case ProofView::Side:
        sc.forward = {-1, 0, 0}, sc.up = {0, 0, 1};
        break;
    case ProofView::Top:
        sc.forward = {0, 0, -1}, sc.up = {0, 1, 0};
        break;
    case ProofView::Iso: {
        sc.forward = glm::dvec3(1, 1, -1) / std::sqrt(3.0);
        const glm::dvec3 z(0, 0, 1);
        sc.up = z - glm::dot(z, sc.forward) * sc.forward;
        sc.up /= std::sqrt(glm::dot(sc.up, sc.up));
        break;
    }
    }
    if (s.azimuthDeg != 0.0) {
        const double a = s.azimuthDeg * M_PI / 180.0, ca = std::cos(a), sa = std::sin(a);
        auto turn = [&](const glm::dvec3& v) {
            return glm::dvec3(ca * v.x - sa * v.y, sa * v.x + ca * v.y, v.z);
        };
        sc.forward = turn(sc.forward);
        sc.up = turn(sc.up);
    }
    const glm::dvec3 f = sc.forward, u = sc.up;
    sc.right = glm::dvec3(f.y * u.z - f.z * u.y, f.z * u.x - f.x * u.z, f.x * u.y - f.y * u.x);
    const glm::dvec3 lo = vol.minCorner(), hi = vol.maxCorner();
    sc.centre = 0.5 * (lo + hi);
    double extentR = 0, extentU = 0, extentF = 0;
    // Turntable framing: the box's corners turned to 72 azimuths (every 5°; between them a
    // corner's projection grows by at most 0.1 %, within the margin) as well as the view's own.
    const int turns = s.turntableFraming ? 72 : 1;
    for (int t = 0; t < turns; ++t) {
        const double a = 2.0 * M_PI * t / turns, ca = std::cos(a), sa = std::sin(a);
        for (int c = 0; c < 8; ++c) {
            const glm::dvec3 corner((c & 1) ? hi.x : lo.x, (c & 2) ? hi.y : lo.y,
                                    (c & 4) ? hi.z : lo.z);
            const glm::dvec3 q = corner - sc.centre;
            const glm::dvec3 r(ca * q.x - sa * q.y, sa * q.x + ca * q.y, q.z);
            extentR = std::max(extentR, std::fabs(glm::dot(r, sc.right)));
            extentU = std::max(extentU, std::fabs(glm::dot(r, sc.up)));
            extentF = std::max(extentF, std::fabs(glm::dot(r, sc.forward)));
        }
    }
    double hw = kMargin * extentR, hh = kMargin * extentU;
    const double aspect = double(s.width) / double(s.height);
    if (hw / hh < aspect)
        hw = hh * aspect;
    else
        hh = hw / aspect;
    sc.halfWidth = hw;
    sc.halfHeight = hh;
    const double radius = glm::length(hi - lo);
    sc.cameraDistance = radius + 1.0;
    // The backdrop sits behind the part by a fifth of the part's size (plus 1 mm).
    sc.backdropDistance = extentF + 0.2 * radius + 1.0;
    const double elev = kLightElevationDeg * M_PI / 180.0, rad = kLightRadiusDeg * M_PI / 180.0;
    sc.toLight = -std::cos(elev) * f + std::sin(elev) * u;
    sc.cosLight = std::cos(rad);
    sc.solidAngle = 2.0 * M_PI * (1.0 - sc.cosLight);
    // A surface facing the camera (normal −forward) sees the whole cap above its horizon, so
    // its irradiance is L π sin²(radius) cos(elevation); a white diffuser returns E/π = 1.
    sc.lightRadiance = 1.0 / (std::sin(rad) * std::sin(rad) * std::cos(elev));
    sc.checkerSize = 2.0 * std::max(extentR, extentU) / kCheckerDivisions;
    sc.front = s.light == ProofLight::Front;
    if (s.light == ProofLight::Environment) {
        sc.environment = s.environment.get();
        sc.basis = environmentBasis();
    }
    return sc;
}

void completeFrame(const glm::dvec3& d, glm::dvec3& t, glm::dvec3& b) {
    const double sign = std::copysign(1.0, d.z);
    const double a = -1.0 / (sign + d.z);
    const double c = d.x * d.y * a;
    t = glm::dvec3(1.0 + sign * d.x * d.x * a, sign * c, -sign * d.x);
    b = glm::dvec3(c, sign + d.y * d.y * a, -d.y);
}

glm::dvec3 cosineAround(const glm::dvec3& n, PathRng& rng) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    const double r = std::sqrt(u1), phi = 2.0 * M_PI * u2;
    glm::dvec3 t, b;
    completeFrame(n, t, b);
    const glm::dvec3 d =
        r * std::cos(phi) * t + r * std::sin(phi) * b + std::sqrt(std::max(0.0, 1.0 - u1)) * n;
    return d / glm::length(d);
}

/// Direct light from the front disc at a diffuse point: one direction uniform in the disc's
/// solid angle, the shadow test through the volume, times the point's density of sending
/// light that way (the backdrop: Lambertian, cos θ / π; a matte event: its lobe).
double directLight(const Scene& sc, const VolumeTracer& tracer, const glm::dvec3& x,
                   const glm::ivec3& voxel, const glm::dvec3& n, const PathResult* matte,
                   PathRng& rng) {
    const double cosT = 1.0 - rng.uniform() * (1.0 - sc.cosLight);
    const double sinT = std::sqrt(std::max(0.0, 1.0 - cosT * cosT));
    const double phi = 2.0 * M_PI * rng.uniform();
    glm::dvec3 t, b;
    completeFrame(sc.toLight, t, b);
    const glm::dvec3 w = sinT * std::cos(phi) * t + sinT * std::sin(phi) * b + cosT * sc.toLight;
    const double density =
        matte ? tracer.matteDensity(*matte, w) : std::max(0.0, glm::dot(w, n)) / M_PI;
    if (density <= 0.0) return 0.0;
    PathState shadow;
    shadow.position = x;
    shadow.direction = w;
    shadow.voxel = voxel;
    if (tracer.occluded(shadow)) return 0.0;
    return sc.lightRadiance * density * sc.solidAngle;
}

struct SampleStats {
    uint64_t collisions = 0, truncated = 0;
};

/// The radiance factor of one path at one band.
double tracePath(const Scene& sc, const VolumeTracer& tracer, const ProofSettings& s,
                 const glm::dvec3& origin, int band, PathRng& rng, SampleStats& stats) {
    PathState state;
    state.position = origin;
    state.direction = sc.forward;
    double radiance = 0.0;
    bool afterDiffuse = false; // the path's last event was a diffuse one (its direct light is
                               // counted there, so hitting the light now would count it twice)
    int bounces = 0;
    for (;;) {
        const PathResult r = tracer.trace(state, band, rng);
        stats.collisions += r.collisions;
        if (r.end == PathEnd::Absorbed) break;
        if (r.end == PathEnd::Truncated) {
            ++stats.truncated;
            break;
        }
        if (r.end == PathEnd::Diffuse) {
            if (sc.front)
                radiance +=
                    directLight(sc, tracer, r.state.position, r.state.voxel, r.normal, &r, rng);
            if (++bounces > s.maxBounces) break;
            state = r.state;
            afterDiffuse = true;
            continue;
        }
        // Escaped from the volume's box: the backdrop (or light box), the light, or nothing.
        if (r.interacted) afterDiffuse = false;
        const glm::dvec3 o = r.state.position, d = r.state.direction;
        if (sc.environment) {
            radiance += environmentRadiance(sc, d, band);
            break;
        }
        const double towards = glm::dot(d, sc.forward);
        if (towards > 1e-12) {
            const double t = (sc.backdropDistance - glm::dot(o - sc.centre, sc.forward)) / towards;
            const glm::dvec3 hit = o + d * std::max(0.0, t);
            if (!sc.front) {
                const glm::dvec3 rel = hit - sc.centre;
                const long a = long(std::floor(glm::dot(rel, sc.right) / sc.checkerSize));
                const long b = long(std::floor(glm::dot(rel, sc.up) / sc.checkerSize));
                if (((a + b) & 1) == 0) radiance += 1.0;
                break;
            }
            const glm::dvec3 n = -sc.forward;
            radiance += directLight(sc, tracer, hit, glm::ivec3(-1), n, nullptr, rng);
            if (++bounces > s.maxBounces) break;
            state.position = hit;
            state.direction = cosineAround(n, rng);
            state.voxel = glm::ivec3(-1);
            afterDiffuse = true;
            continue;
        }
        if (sc.front && !afterDiffuse && glm::dot(d, sc.toLight) >= sc.cosLight)
            radiance += sc.lightRadiance;
        break;
    }
    return radiance;
}

} // namespace

std::vector<uint8_t> ProofImage::rgba8() const {
    std::vector<uint8_t> out(size_t(width) * size_t(height) * 4);
    for (size_t i = 0; i < size_t(width) * size_t(height); ++i) {
        for (size_t c = 0; c < 3; ++c)
            out[4 * i + c] =
                uint8_t(std::lround(255.0 * proofcolor::encodeSrgb(double(linearRgb[3 * i + c]))));
        out[4 * i + 3] = 255;
    }
    return out;
}

ProofImage renderProof(const OpticalVolume& volume, const ProofSettings& settings) {
    validateProofSettings(settings);
    const VolumeTracer tracer(volume, settings.finish, settings.maxCollisions);
    const Scene sc = makeScene(volume, settings);
    const int W = settings.width, H = settings.height, N = settings.samplesPerPixel;
    const auto& weights = proofcolor::xyzWeightsD65();

    ProofImage img;
    img.width = W;
    img.height = H;
    img.linearRgb.assign(size_t(W) * size_t(H) * 3, 0.0f);
    img.standardError.assign(size_t(W) * size_t(H), 0.0f);
    std::vector<SampleStats> rowStats(static_cast<size_t>(H));
    std::vector<double> rowRelative(size_t(H), 0.0), rowMaxRelative(size_t(H), 0.0);
    std::vector<uint64_t> rowSamples(size_t(H), 0), rowConverged(size_t(H), 0);
    std::vector<int> rowMostSamples(size_t(H), 0);
    const bool progressive = settings.targetNoise > 0.0;
    // Progressive: whole passes of N samples, at least kMinPasses before a pixel may stop.
    const int most = progressive ? settings.maxSamplesPerPixel / N * N : N;
    constexpr int kMinPasses = 4;

    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y < rows.end(); ++y) {
            SampleStats& stats = rowStats[size_t(y)];
            for (int x = 0; x < W; ++x) {
                const uint64_t pixel = uint64_t(y) * uint64_t(W) + uint64_t(x);
                glm::dvec3 xyz(0.0);
                double sumY = 0.0, sumY2 = 0.0;
                double sumPass = 0.0, sumPass2 = 0.0; // of the passes' mean Y
                int taken = 0, passes = 0;
                double se = 0.0, relative = 0.0, mean = 0.0;
                // Passes of N samples; one pass unless progressive.
                for (;;) {
                    const int pass = N;
                    const double passStartY = sumY;
                    for (int j = 0; j < pass; ++j) {
                        const int s = taken + j;
                        PathRng rng(settings.seed, pixel, uint64_t(s));
                        // Bands are stratified over a pass: its j-th sample draws uniformly
                        // from the j-th of `pass` equal parts of the 31 bands (each band is
                        // still drawn with probability 1/31), so a few samples already span
                        // the spectrum.
                        const int band = std::min(
                            kSpectralBands - 1,
                            int((j + rng.uniform()) * double(kSpectralBands) / double(pass)));
                        const double px = (x + rng.uniform()) / W * 2.0 - 1.0;
                        const double py = 1.0 - (y + rng.uniform()) / H * 2.0;
                        const glm::dvec3 origin = sc.centre - sc.forward * sc.cameraDistance +
                                                  sc.right * (px * sc.halfWidth) +
                                                  sc.up * (py * sc.halfHeight);
                        const double L = tracePath(sc, tracer, settings, origin, band, rng, stats);
                        const glm::dvec3 c = double(kSpectralBands) * L * weights[size_t(band)];
                        xyz += c;
                        sumY += c.y;
                        sumY2 += c.y * c.y;
                    }
                    taken += pass;
                    ++passes;
                    const double passMean = (sumY - passStartY) / pass;
                    sumPass += passMean;
                    sumPass2 += passMean * passMean;
                    mean = sumY / taken;
                    if (!progressive) {
                        // The samples taken as independent: with the bands stratified over
                        // the pass this overstates the error (docs/proof.md).
                        const double var =
                            taken > 1 ? std::max(0.0, (sumY2 - taken * mean * mean) / (taken - 1))
                                      : 0.0;
                        se = std::sqrt(var / taken);
                        relative = se / std::max(mean, 0.05);
                        break;
                    }
                    // Progressive: the spread of the passes' means (each pass one stratified
                    // estimate, independent of the others) gives an honest standard error.
                    if (passes > 1) {
                        const double var =
                            std::max(0.0, (sumPass2 - passes * mean * mean) / (passes - 1));
                        se = std::sqrt(var / passes);
                    }
                    relative = se / std::max(mean, 0.05);
                    if (taken >= most) break;
                    if (passes >= kMinPasses && relative <= settings.targetNoise) break;
                }
                xyz /= double(taken);
                const glm::dvec3 rgb = proofcolor::xyzToLinearSrgb(xyz);
                for (int c = 0; c < 3; ++c)
                    img.linearRgb[3 * pixel + size_t(c)] = float(rgb[c]);
                img.standardError[pixel] = float(se);
                rowRelative[size_t(y)] += relative;
                rowMaxRelative[size_t(y)] = std::max(rowMaxRelative[size_t(y)], relative);
                rowSamples[size_t(y)] += uint64_t(taken);
                rowMostSamples[size_t(y)] = std::max(rowMostSamples[size_t(y)], taken);
                if (!progressive || relative <= settings.targetNoise) ++rowConverged[size_t(y)];
            }
        }
    });
    double sumSe = 0.0, sumRel = 0.0;
    for (const float se : img.standardError) {
        sumSe += se;
        img.maxStandardError = std::max(img.maxStandardError, double(se));
    }
    uint64_t converged = 0;
    for (int y = 0; y < H; ++y) {
        sumRel += rowRelative[size_t(y)];
        img.maxRelativeError = std::max(img.maxRelativeError, rowMaxRelative[size_t(y)]);
        img.paths += rowSamples[size_t(y)];
        img.maxSamplesTaken = std::max(img.maxSamplesTaken, rowMostSamples[size_t(y)]);
        converged += rowConverged[size_t(y)];
    }
    for (const auto& st : rowStats) {
        img.collisions += st.collisions;
        img.truncated += st.truncated;
    }
    const double pixels = double(W) * double(H);
    img.meanStandardError = sumSe / pixels;
    img.meanRelativeError = sumRel / pixels;
    img.meanSamplesPerPixel = double(img.paths) / pixels;
    img.convergedFraction = double(converged) / pixels;
    return img;
}

std::vector<ProofImage> renderTurntable(const OpticalVolume& volume, const ProofSettings& settings,
                                        int frames) {
    turntablePaths("x.png", frames); // validates the count
    std::vector<ProofImage> images;
    for (int i = 0; i < frames; ++i) {
        ProofSettings s = settings;
        s.azimuthDeg = settings.azimuthDeg + 360.0 * double(i) / double(frames);
        s.turntableFraming = true;
        images.push_back(renderProof(volume, s));
    }
    return images;
}

glm::dvec3 proofOfWhite(const ProofMedium& white, double refractiveIndex, double anisotropy,
                        const ProofSettings& settings) {
    // 40 × 40 mm facing the front camera, 4 mm deep (the virtual printer's patch depth), in
    // voxels of 0.5 mm (the medium is uniform, so the voxel size only sets the faces). So wide
    // that hardly any light diffuses out of the sides: a 12 mm block loses 2 % that way.
    OpticalVolume v;
    v.dims = {80, 8, 80};
    v.voxelSize = glm::dvec3(0.5);
    v.voxels.assign(size_t(80) * 8 * 80, 1);
    v.media = {white};
    v.refractiveIndex = refractiveIndex;
    v.anisotropy = anisotropy;
    ProofSettings s = settings;
    s.width = s.height = 4;
    s.samplesPerPixel = 31 * 128;
    s.targetNoise = 0.0; // a fixed count: the white's noise is known (above)
    s.azimuthDeg = 0.0;
    s.turntableFraming = false;
    s.view = ProofView::Front;
    s.light = ProofLight::Front;
    const ProofImage img = renderProof(v, s);
    // The middle 2 × 2 pixels: within 11.5 mm of the centre, 8.5 mm from the edges.
    glm::dvec3 sum(0.0);
    for (const size_t i : {5, 6, 9, 10})
        sum += glm::dvec3(img.linearRgb[3 * i], img.linearRgb[3 * i + 1], img.linearRgb[3 * i + 2]);
    return sum / 4.0;
}

void makeRelative(ProofImage& image, const glm::dvec3& white) {
    if (!(white.x > 0 && white.y > 0 && white.z > 0))
        throw Error("the white to make the proof relative to has a channel <= 0");
    for (size_t i = 0; i < image.linearRgb.size(); ++i)
        image.linearRgb[i] = float(double(image.linearRgb[i]) / white[i % 3]);
    const double y = proofcolor::linearSrgbToXyz(white).y;
    for (float& se : image.standardError)
        se = float(double(se) / y);
    image.meanStandardError /= y;
    image.maxStandardError /= y;
}

namespace {

int opticalIndex(MaterialRole role) {
    switch (role) {
    case MaterialRole::Cyan:
        return kOpticalCyan;
    case MaterialRole::Magenta:
        return kOpticalMagenta;
    case MaterialRole::Yellow:
        return kOpticalYellow;
    case MaterialRole::Black:
        return kOpticalBlack;
    case MaterialRole::White:
        return kOpticalWhite;
    case MaterialRole::Clear:
        return kOpticalClear;
    case MaterialRole::None:
        break;
    }
    return -1;
}

} // namespace

namespace {

/// The smallest sampling strides (per axis, ≥ 1) that bring the volume within maxVoxels:
/// strides grow with a common target pitch p, stride = max(1, floor(p / voxel)), so the coarse
/// voxels approach cubes and the finest axis is thinned first.
glm::ivec3 samplingStrides(const glm::ivec3& dims, const glm::dvec3& voxel, uint64_t maxVoxels) {
    auto count = [&](const glm::ivec3& s) {
        uint64_t n = 1;
        for (int a = 0; a < 3; ++a)
            n *= uint64_t((dims[a] + s[a] - 1) / s[a]);
        return n;
    };
    glm::ivec3 s(1);
    double p = std::max({voxel.x, voxel.y, voxel.z});
    while (count(s) > maxVoxels) {
        p *= 1.05;
        for (int a = 0; a < 3; ++a)
            s[a] = std::min(dims[a], std::max(1, int(std::floor(p / voxel[a]))));
    }
    return s;
}

} // namespace

OpticalVolume readOpticalVolume(const std::string& path, const Printer* given,
                                const ProofOptics& optics, uint64_t maxVoxels,
                                OpticalReadInfo* readInfo) {
    // Two sources of material slices: a finished job (.gcvf or job folder: its layers, read
    // back through their colours) or a material volume (material.vdb or slice stack).
    std::unique_ptr<GcvfReader> job;
    std::unique_ptr<MaterialSliceReader> stack;
    if (isGcvfJobPath(path))
        job = std::make_unique<GcvfReader>(path);
    else
        stack = std::make_unique<MaterialSliceReader>(path);
    const MaterialVolumeInfo& info = job ? job->info() : stack->info();
    const int32_t zBegin = job ? 0 : stack->zBegin(), zEnd = job ? info.dims.z : stack->zEnd();
    auto readSlice = [&](int32_t z, uint8_t* out) {
        if (job)
            job->readLayer(z, out);
        else
            stack->readSlice(z, out);
    };
    Printer printer;
    if (given)
        printer = *given;
    else if (info.metadata.is_object() && info.metadata.contains("printer"))
        printer = printerFromJson(info.metadata["printer"], path + " (its recorded printer)");
    else
        printer = defaultPrinter();
    // Material index → medium index + 1, by name through the printer description's roles.
    std::array<uint8_t, 256> lut{};
    for (size_t i = 0; i < info.materials.size(); ++i) {
        const std::string& name = info.materials[i].name;
        const auto it = std::find_if(printer.materials.begin(), printer.materials.end(),
                                     [&](const PrinterMaterial& m) { return m.name == name; });
        if (it == printer.materials.end())
            throw InputError(path + ": material '" + name +
                             "' is not in the printer description '" + printer.name +
                             "'; the input needs the printer it was made for");
        const int k = opticalIndex(it->role);
        if (k < 0)
            throw InputError(path + ": material '" + name +
                             "' has no optical role (cyan, magenta, yellow, black, white or "
                             "clear) in the printer description '" +
                             printer.name + "'");
        lut[i + 1] = uint8_t(k + 1);
    }
    if (maxVoxels < 1) throw UsageError("the voxel budget must be at least 1");
    // Over the budget, the arrangement is point-sampled: coarse voxel k of an axis takes the
    // material of fine voxel k · stride + stride / 2, and only the slices sampled are read.
    const glm::ivec3 stride = samplingStrides(info.dims, info.voxelSize, maxVoxels);
    const glm::ivec3 dims = (info.dims + stride - glm::ivec3(1)) / stride;
    if (readInfo) {
        readInfo->fineDims = info.dims;
        readInfo->fineVoxelSize = info.voxelSize;
        readInfo->stride = stride;
        readInfo->job = bool(job);
    }
    OpticalVolume vol;
    vol.dims = dims;
    vol.voxelSize = info.voxelSize * glm::dvec3(stride);
    vol.originMm = info.originMm;
    vol.voxels.assign(size_t(dims.x) * size_t(dims.y) * size_t(dims.z), 0);
    vol.media.assign(optics.media.begin(), optics.media.end());
    vol.anisotropy = optics.anisotropy;
    vol.refractiveIndex = optics.refractiveIndex;
    const size_t finePlane = size_t(info.dims.x) * size_t(info.dims.y);
    const size_t plane = size_t(dims.x) * size_t(dims.y);
    auto fine = [&](int a, int32_t k) {
        return std::min(info.dims[a] - 1, k * stride[a] + stride[a] / 2);
    };
    tbb::parallel_for(
        tbb::blocked_range<int32_t>(0, dims.z), [&](const tbb::blocked_range<int32_t>& zs) {
            std::vector<uint8_t> buffer(stride == glm::ivec3(1) ? 0 : finePlane);
            for (int32_t z = zs.begin(); z < zs.end(); ++z) {
                const int32_t fz = fine(2, z);
                if (fz < zBegin || fz >= zEnd) continue; // a partial slice stack: empty there
                uint8_t* slice = vol.voxels.data() + size_t(z) * plane;
                if (buffer.empty()) {
                    readSlice(fz, slice);
                } else {
                    readSlice(fz, buffer.data());
                    for (int32_t y = 0; y < dims.y; ++y) {
                        const uint8_t* row =
                            buffer.data() + size_t(fine(1, y)) * size_t(info.dims.x);
                        for (int32_t x = 0; x < dims.x; ++x)
                            slice[size_t(y) * size_t(dims.x) + size_t(x)] = row[fine(0, x)];
                    }
                }
                for (size_t i = 0; i < plane; ++i)
                    slice[i] = lut[slice[i]];
            }
        });
    return vol;
}

ProofFileResult proofToPng(const std::string& input, const std::string& output,
                           const Printer* printer, const ProofOptics& optics,
                           const ProofSettings& settings, bool relative, uint64_t maxVoxels) {
    validateProofSettings(settings);
    if (relative && settings.light != ProofLight::Front)
        throw UsageError("a relative proof needs the front light: it divides by the proof of "
                         "the print's white under the same light");
    ProofFileResult result;
    const OpticalVolume volume = readOpticalVolume(input, printer, optics, maxVoxels, &result.read);
    const auto start = std::chrono::steady_clock::now();
    result.image = renderProof(volume, settings);
    result.renderSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (relative) {
        result.white = proofOfWhite(optics.media[kOpticalWhite], optics.refractiveIndex,
                                    optics.anisotropy, settings);
        makeRelative(result.image, result.white);
    }
    writeProofPng(result.image, output);
    return result;
}

void writeProofPng(const ProofImage& image, const std::string& path) {
    const std::vector<uint8_t> rgba = image.rgba8();
    std::vector<uint8_t> rgb(size_t(image.width) * size_t(image.height) * 3);
    for (size_t i = 0; i < rgb.size() / 3; ++i)
        for (size_t c = 0; c < 3; ++c)
            rgb[3 * i + c] = rgba[4 * i + c];
    AtomicOutput out(path);
    // The temporary's name has no .png extension, so the format is named explicitly.
    auto writer = OIIO::ImageOutput::create("png");
    OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
    if (!writer || !writer->open(out.tempPath(), spec))
        throw Error("cannot write " + path + ": " +
                    (writer ? writer->geterror() : OIIO::geterror()));
    if (!writer->write_image(OIIO::TypeDesc::UINT8, rgb.data()) || !writer->close())
        throw Error("cannot write " + path + ": " + writer->geterror());
    out.commit();
}

} // namespace metamer
