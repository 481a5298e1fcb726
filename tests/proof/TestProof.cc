// The soft proof (docs/proof.md): its colorimetry, the transport kernel against conservation
// and the virtual printer's Kubelka–Munk model, and rendered images against the white
// diffuser, the virtual printer's colour, the back-lit checker and thread-count determinism.
#include <metamer/color/ColorMath.h>
#include <metamer/color/VirtualPrinter.h>
#include <metamer/core/Error.h>
#include <metamer/proof/Proof.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>

using namespace metamer;

namespace {

/// A medium with the same σ_a, σ_s in every band.
ProofMedium greyMedium(const std::string& name, double sigmaA, double sigmaS) {
    ProofMedium m;
    m.name = name;
    m.sigmaA.fill(sigmaA);
    m.sigmaS.fill(sigmaS);
    return m;
}

/// A laterally infinite slab (a 1 × 1 column of voxels 10 m wide) of layers from the top,
/// each (medium index + 1, thickness in voxels of dz mm).
OpticalVolume slab(const std::vector<ProofMedium>& media,
                   const std::vector<std::pair<uint8_t, int>>& layersFromTop, double dz) {
    OpticalVolume v;
    v.media = media;
    int n = 0;
    for (const auto& l : layersFromTop)
        n += l.second;
    v.dims = {1, 1, n};
    v.voxelSize = {1e4, 1e4, dz};
    v.originMm = {-5e3, -5e3, 0.0};
    v.voxels.resize(size_t(n));
    int z = n;
    for (const auto& l : layersFromTop)
        for (int i = 0; i < l.second; ++i)
            v.voxels[size_t(--z)] = l.first;
    return v;
}

struct SlabTally {
    int reflected = 0, transmitted = 0, absorbed = 0, truncated = 0;
    int firstSurface = 0; ///< reflected at the very first (external) surface event
};

/// Light from above onto a slab's top face; transmitted light meets a Lambertian backing of
/// reflectance `backing` (0: none) just under the slab.
SlabTally shoot(const VolumeTracer& tracer, int band, int photons, const glm::dvec3& dir,
                double backing = 0.0, uint64_t seed = 7) {
    SlabTally t;
    const double top = tracer.volume().maxCorner().z, bottom = tracer.volume().minCorner().z;
    for (int i = 0; i < photons; ++i) {
        PathRng rng(seed, uint64_t(band), uint64_t(i));
        PathState s;
        s.position = glm::dvec3(0.0, 0.0, top + 1.0) - dir * (1.0 / std::fabs(dir.z));
        s.direction = dir;
        bool first = true;
        for (;;) {
            const PathResult r = tracer.trace(s, band, rng);
            if (r.end == PathEnd::Absorbed) {
                ++t.absorbed;
                break;
            }
            if (r.end == PathEnd::Truncated) {
                ++t.truncated;
                break;
            }
            const bool firstEvent = first && r.collisions == 0 && r.state.direction.z > 0 &&
                                    r.state.position.z >= top - 1e-9;
            first = false;
            if (r.end == PathEnd::Diffuse) {
                if (firstEvent && r.normal.z > 0) {
                    // The matte surface's own reflection, before any light went in.
                    ++t.firstSurface;
                    ++t.reflected;
                    break;
                }
                s = r.state;
                continue;
            }
            if (r.state.direction.z > 0) {
                if (firstEvent) ++t.firstSurface;
                ++t.reflected;
                break;
            }
            if (backing > 0.0 && rng.uniform() < backing) {
                // Back up from a Lambertian backing under the slab.
                const double u1 = rng.uniform(), u2 = rng.uniform(), r2 = std::sqrt(u1);
                s.position = glm::dvec3(r.state.position.x, r.state.position.y, bottom - 1e-9);
                s.direction = glm::dvec3(r2 * std::cos(2 * M_PI * u2), r2 * std::sin(2 * M_PI * u2),
                                         std::sqrt(1.0 - u1));
                s.voxel = glm::ivec3(-1);
                continue;
            }
            ++t.transmitted;
            break;
        }
    }
    return t;
}

double luminance(const ProofImage& img, int x0, int y0, int x1, int y1) {
    double sum = 0;
    int n = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const size_t i = 3 * (size_t(y) * size_t(img.width) + size_t(x));
            sum += proofcolor::linearSrgbToXyz(
                       {img.linearRgb[i], img.linearRgb[i + 1], img.linearRgb[i + 2]})
                       .y;
            ++n;
        }
    return sum / n;
}

glm::dvec3 meanRgb(const ProofImage& img, int x0, int y0, int x1, int y1) {
    glm::dvec3 sum(0.0);
    int n = 0;
    for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
            const size_t i = 3 * (size_t(y) * size_t(img.width) + size_t(x));
            sum += glm::dvec3(img.linearRgb[i], img.linearRgb[i + 1], img.linearRgb[i + 2]);
            ++n;
        }
    return sum / double(n);
}

/// A box of nx × ny × nz voxels of size h; material(x, y, z) gives each voxel's value.
template <class F>
OpticalVolume block(const std::vector<ProofMedium>& media, glm::ivec3 n, double h, F material) {
    OpticalVolume v;
    v.media = media;
    v.dims = n;
    v.voxelSize = glm::dvec3(h);
    v.voxels.resize(size_t(n.x) * size_t(n.y) * size_t(n.z));
    for (int z = 0; z < n.z; ++z)
        for (int y = 0; y < n.y; ++y)
            for (int x = 0; x < n.x; ++x)
                v.voxels[(size_t(z) * size_t(n.y) + size_t(y)) * size_t(n.x) + size_t(x)] =
                    material(x, y, z);
    return v;
}

/// The mean of f(cos θ) over the front light's disc (radius 20°, centre 35° from a face that
/// looks at the camera), weighted by cos θ as irradiance is: what direct lighting integrates.
template <class F> double overLight(F f) {
    double sum = 0, weight = 0;
    const double elev = 35 * M_PI / 180, rad = 20 * M_PI / 180;
    for (int i = 0; i < 300; ++i)
        for (int j = 0; j < 300; ++j) {
            const double ct = 1 - (i + 0.5) / 300 * (1 - std::cos(rad)),
                         st = std::sqrt(1 - ct * ct);
            const double phi = 2 * M_PI * (j + 0.5) / 300;
            const double c = ct * std::cos(elev) + st * std::cos(phi) * std::sin(elev);
            sum += c * f(c);
            weight += c;
        }
    return sum / weight;
}

/// The matte surface's radiance factor, seen at 0° under the front light, of a body that
/// returns the reflectance r (without the surface's own reflection, as the virtual printer
/// counts it): light leaves through the lobe (1 − F) cos θ / (π (1 − F̄)), and the surface's
/// own reflection F(0) goes out through F cos θ / (π F̄) (Transport.h).
double matteRadianceFactor(double r, double n = 1.5) {
    const double Fbar = km::diffuseReflectance(1.0, n), F0 = km::fresnelReflectance(1.0, n, 1.0);
    const double out = overLight([&](double c) { return 1.0 - km::fresnelReflectance(1.0, n, c); });
    const double sheen = overLight([&](double c) { return km::fresnelReflectance(1.0, n, c); });
    return r * out / (1.0 - Fbar) + F0 * sheen / Fbar;
}

const ProofOptics& j750() {
    static const ProofOptics o = proofOptics(virtualPrinterPreset("j750-synthetic"));
    return o;
}

} // namespace

TEST(ProofColor, WhiteIsOneAndTheConversionRoundTrips) {
    Spectrum one;
    one.fill(1.0);
    const glm::dvec3 w = proofcolor::reflectanceToLinearSrgb(one);
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(w[c], 1.0, 1e-12);
    // The typed D65 table against the published white point of D65 and the 2° observer
    // (CIE 15: x = 0.31272, y = 0.32903), which a typo in either table would move.
    const glm::dvec3 white = proofcolor::whiteD65();
    EXPECT_NEAR(white.x / (white.x + white.y + white.z), 0.31272, 0.0008);
    EXPECT_NEAR(white.y / (white.x + white.y + white.z), 0.32903, 0.0008);
    const glm::dvec3 xyz(0.3, 0.2, 0.5);
    const glm::dvec3 back = proofcolor::linearSrgbToXyz(proofcolor::xyzToLinearSrgb(xyz));
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(back[c], xyz[c], 1e-12);
    EXPECT_NEAR(proofcolor::encodeSrgb(0.5), 0.7354, 1e-4);
}

TEST(ProofTransport, ConversionFromTheVirtualPrintersConstants) {
    const VirtualPrinterParams vp = virtualPrinterPreset("j750-synthetic");
    const ProofOptics o = proofOptics(vp, ProofOpticsParams{0.5});
    for (size_t m = 0; m < size_t(kOpticalMaterials); ++m) {
        EXPECT_EQ(o.media[m].name, vp.materials[m].name);
        EXPECT_DOUBLE_EQ(o.media[m].sigmaA[10], 0.5 * vp.materials[m].absorption[10]);
        EXPECT_DOUBLE_EQ(o.media[m].sigmaS[10], 4.0 * vp.materials[m].scattering[10] / 3.0 / 0.5);
    }
    EXPECT_EQ(o.refractiveIndex, vp.refractiveIndex);
    EXPECT_THROW(proofOptics(vp, ProofOpticsParams{1.0}), UsageError);
}

TEST(ProofTransport, MeanFresnelReflectances) {
    // The colour stage's own integral of the internal one (Saunderson's k2 = 0.596), and the
    // relation 1 − F̄_int = (1 − F̄_ext) / n² between the two sides.
    EXPECT_NEAR(km::diffuseReflectance(1.5, 1.0), km::internalDiffuseReflectance(1.5), 1e-6);
    EXPECT_NEAR(1.0 - km::diffuseReflectance(1.5, 1.0),
                (1.0 - km::diffuseReflectance(1.0, 1.5)) / 2.25, 1e-4);
    EXPECT_NEAR(km::diffuseReflectance(1.0, 1.5), 0.0918, 5e-4);
}

TEST(ProofTransport, NonAbsorbingSlabConservesEnergy) {
    // No absorption: every photon leaves, up or down; a lost or doubled one would show.
    const OpticalVolume v = slab({greyMedium("scatterer", 0.0, 10.0)}, {{1, 20}}, 0.05);
    for (const SurfaceFinish finish : {SurfaceFinish::Matte, SurfaceFinish::Polished}) {
        const VolumeTracer tracer(v, finish);
        for (const glm::dvec3 dir : {glm::dvec3(0, 0, -1), glm::dvec3(0.6, 0.0, -0.8)}) {
            const SlabTally t = shoot(tracer, 0, 4000, dir);
            EXPECT_EQ(t.absorbed, 0);
            EXPECT_EQ(t.truncated, 0);
            EXPECT_EQ(t.reflected + t.transmitted, 4000);
            // 1 mm of σ_s = 10/mm: most light is scattered, some of it back.
            EXPECT_GT(t.reflected, 800);
            EXPECT_GT(t.transmitted, 800);
        }
    }
    // A clear, non-scattering slab at normal incidence: only the two surfaces reflect,
    // R = 2r/(1 + r), r = ((n−1)/(n+1))² (the incoherent sum of their interreflections).
    const OpticalVolume clear = slab({greyMedium("clear", 0.0, 0.0)}, {{1, 20}}, 0.05);
    const VolumeTracer polished(clear, SurfaceFinish::Polished);
    const SlabTally t = shoot(polished, 0, 20000, glm::dvec3(0, 0, -1));
    const double r = 0.04, expected = 2 * r / (1 + r);
    EXPECT_EQ(t.reflected + t.transmitted, 20000);
    EXPECT_NEAR(t.reflected / 20000.0, expected, 4 * std::sqrt(expected * (1 - expected) / 20000));
}

TEST(ProofTransport, AgreesWithTheVirtualPrintersKubelkaMunk) {
    // The virtual printer's patch (4 mm: 0.5 mm shells of the colour, white core, black backing
    // of 0.03) as a slab, matte, lit at 0°: its reflectance without the first-surface
    // reflection is what VirtualPrinter::optics() predicts by Kubelka–Munk.
    const VirtualPrinter vp;
    const ProofOptics& o = j750();
    std::vector<ProofMedium> media(o.media.begin(), o.media.end());
    struct Case {
        const char* name;
        std::array<double, 5> tone;
        uint8_t shell;
    };
    for (const Case c : {Case{"white", {0, 0, 0, 0, 0}, uint8_t(kOpticalWhite + 1)},
                         Case{"cyan", {1, 0, 0, 0, 0}, uint8_t(kOpticalCyan + 1)},
                         Case{"magenta", {0, 1, 0, 0, 0}, uint8_t(kOpticalMagenta + 1)}}) {
        const OpticalVolume v =
            slab(media, {{c.shell, 10}, {uint8_t(kOpticalWhite + 1), 60}, {c.shell, 10}}, 0.05);
        const VolumeTracer tracer(v, SurfaceFinish::Matte);
        Spectrum mc{};
        const int photons = 1500;
        for (int b = 0; b < kSpectralBands; b += 1) {
            const SlabTally t = shoot(tracer, b, photons, glm::dvec3(0, 0, -1), 0.03);
            mc[size_t(b)] = double(t.reflected - t.firstSurface) / photons;
        }
        const Spectrum km = vp.optics(c.tone).reflectance;
        const auto labMc = xyzToLabD50([&] {
            const auto x = colorimetry::reflectanceToXyz(mc);
            return std::array<double, 3>{x[0], x[1], x[2]};
        }());
        const auto labKm = vp.measure(c.tone).lab;
        const double de = deltaE2000(glm::dvec3(labMc[0], labMc[1], labMc[2]),
                                     glm::dvec3(labKm[0], labKm[1], labKm[2]));
        // Measured: ΔE00 0.3 (white), 0.9 (cyan), 1.0 (magenta), mostly the noise of 1500
        // photons a band (±0.013 in R at 0.5); Kubelka–Munk is a little higher where a band is
        // absorbed strongly (cyan at 650 nm: 0.059 against 0.055). 2.0 is the agreement
        // target with `metamer simulate`; a wrong conversion (σ_a = K, say) or a boundary that
        // loses light misses it by far.
        EXPECT_LT(de, 2.0) << c.name << ": transport Lab " << labMc[0] << " " << labMc[1] << " "
                           << labMc[2] << ", Kubelka–Munk " << labKm[0] << " " << labKm[1] << " "
                           << labKm[2];
        for (int b = 0; b < kSpectralBands; ++b)
            EXPECT_NEAR(mc[size_t(b)], km[size_t(b)], 0.04) << c.name << " band " << b; // 3 SE
    }
}

namespace {

/// A small opaque-ish box, 4 × 4 mm facing the front camera (x, z) and `depth` voxels deep (y).
ProofSettings smallProof(ProofLight light, SurfaceFinish finish, int size, int spp) {
    ProofSettings s;
    s.width = s.height = size;
    s.samplesPerPixel = spp;
    s.light = light;
    s.finish = finish;
    s.view = ProofView::Front;
    return s;
}

} // namespace

TEST(ProofRender, WhiteBackdropAndWhiteDiffuserRenderOne) {
    // A non-absorbing, strongly scattering block behind a matte surface returns all light.
    // Through the matte lobe it is not quite Lambertian: seen at 0°, lit at 35° ± 20°, it is
    // matteRadianceFactor(1) = 1.030 (the surface's sheen and the lobe's bias to the normal).
    // 8 mm on a side and σ_s = 60/mm: light that diffuses out of the sides instead of the
    // face (a finite block is no perfect diffuser) is about 0.3 %; at 20/mm and 4 mm it is 3 %.
    const OpticalVolume v = block({greyMedium("white diffuser", 0.0, 60.0)}, {20, 20, 20}, 0.4,
                                  [](int, int, int) { return uint8_t(1); });
    const ProofImage img =
        renderProof(v, smallProof(ProofLight::Front, SurfaceFinish::Matte, 12, 31 * 8));
    // The block spans pixels 12·(1 − 1/1.15)/2 ≈ 0.8 … 11.2; its face's middle:
    const double face = luminance(img, 2, 2, 10, 10);
    const glm::dvec3 faceRgb = meanRgb(img, 2, 2, 10, 10);
    const double want = matteRadianceFactor(1.0 - 0.04); // 0.04: the surface's own, counted apart
    EXPECT_NEAR(want, 1.030, 0.002);
    // Measured 1.017 against 1.029, the standard error of the 64-pixel mean being 0.009 and
    // the block's sides losing about 0.3 %. A Lambertian surface would give 1.000.
    EXPECT_NEAR(face, want, 0.025);
    EXPECT_EQ(img.truncated, 0u);
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(faceRgb[c], want, 0.035);
    // The backdrop beside a black, index-matched part (nothing reflects off it) is 1.0 too.
    OpticalVolume black = block({greyMedium("black", 50.0, 0.0)}, {20, 20, 20}, 0.2,
                                [](int, int, int) { return uint8_t(1); });
    black.refractiveIndex = 1.0;
    ProofSettings wide = smallProof(ProofLight::Front, SurfaceFinish::Matte, 12, 31);
    wide.width = 36;
    const ProofImage side = renderProof(black, wide);
    EXPECT_NEAR(luminance(side, 32, 0, 36, 4), 1.0, 0.01);
    EXPECT_LT(luminance(side, 16, 4, 20, 8), 1e-3);
    // An absorbing block is darker: the test can fail.
    const OpticalVolume grey = block({greyMedium("grey", 0.5, 20.0)}, {20, 20, 20}, 0.2,
                                     [](int, int, int) { return uint8_t(1); });
    EXPECT_LT(
        luminance(renderProof(grey, smallProof(ProofLight::Front, SurfaceFinish::Matte, 12, 31)), 3,
                  3, 9, 9),
        0.7);
}

TEST(ProofRender, OpaquePatchRendersTheVirtualPrintersColour) {
    // The virtual printer's cyan patch as voxels: 0.5 mm of cyan on every face of a white
    // core, 4 mm deep. Front-lit and matte, its face shows the patch's Kubelka–Munk
    // reflectance through the matte lobe, plus the surface's own reflection.
    const ProofOptics& o = j750();
    std::vector<ProofMedium> media(o.media.begin(), o.media.end());
    // 12 × 12 mm facing the camera, 4 mm deep: wide enough that little light diffuses out of
    // the sides (the virtual printer's patch has none).
    const glm::ivec3 n(192, 32, 192);
    const double h = 0.125;
    const OpticalVolume v = block(media, n, h, [&](int x, int y, int z) {
        const int d = std::min({x, y, z, n.x - 1 - x, n.y - 1 - y, n.z - 1 - z});
        return uint8_t((d < 4 ? kOpticalCyan : kOpticalWhite) + 1);
    });
    const ProofImage img =
        renderProof(v, smallProof(ProofLight::Front, SurfaceFinish::Matte, 12, 31 * 20));
    const glm::dvec3 rgb = meanRgb(img, 3, 3, 9, 9);

    Spectrum predicted = VirtualPrinter().optics({1, 0, 0, 0, 0}).reflectance;
    for (double& r : predicted)
        r = matteRadianceFactor(r);
    const glm::dvec3 want = proofcolor::reflectanceToLinearSrgb(predicted);
    const double de =
        deltaE2000(proofcolor::linearSrgbToLab(rgb), proofcolor::linearSrgbToLab(want));
    // Measured ΔE00 0.25. The slab test above puts Kubelka–Munk and the transport 0.9 apart
    // for this patch, and the 36-pixel mean has about 0.3 of noise.
    EXPECT_LT(de, 1.5) << "proof " << rgb.x << " " << rgb.y << " " << rgb.z << ", predicted "
                       << want.x << " " << want.y << " " << want.z;
}

TEST(ProofRender, BackLitClearShowsTheCheckerAndWhiteHidesIt) {
    const ProofOptics& o = j750();
    std::vector<ProofMedium> media(o.media.begin(), o.media.end());
    // A 4 × 4 mm plate, 1 mm thick along the view, polished (a matte clear print is frosted).
    auto plate = [&](int material) {
        return block(media, {32, 8, 32}, 0.125,
                     [=](int, int, int) { return uint8_t(material + 1); });
    };
    // Michelson contrast (L − D)/(L + D) of the mean luminance of the pixels over the plate
    // whose straight line of sight ends on a light square (L) or a dark one (D); pixels within
    // 0.6 of a pixel of a square's edge are left out. The image is 64 pixels over 2 × 1.15 ×
    // 2 mm; squares are 2 · 2 mm / 8 = 0.5 mm.
    auto contrast = [](const ProofImage& img) {
        const double half = 1.15 * 2.0, pixel = 2 * half / 64, square = 0.5;
        double light = 0, dark = 0;
        int nl = 0, nd = 0;
        for (int y = 12; y < 52; ++y)
            for (int x = 12; x < 52; ++x) {
                const double px = (x + 0.5) * pixel - half, py = half - (y + 0.5) * pixel;
                const double fx = px / square - std::floor(px / square);
                const double fy = py / square - std::floor(py / square);
                const double edge = 0.6 * pixel / square;
                if (fx < edge || fx > 1 - edge || fy < edge || fy > 1 - edge) continue;
                const long a = long(std::floor(px / square)), b = long(std::floor(py / square));
                const double l = luminance(img, x, y, x + 1, y + 1);
                if (((a + b) & 1) == 0) {
                    light += l;
                    ++nl;
                } else {
                    dark += l;
                    ++nd;
                }
            }
        light /= nl;
        dark /= nd;
        return (light - dark) / (light + dark);
    };
    const ProofSettings s = smallProof(ProofLight::Back, SurfaceFinish::Polished, 64, 31);
    const ProofImage clear = renderProof(plate(kOpticalClear), s);
    const ProofImage white = renderProof(plate(kOpticalWhite), s);
    const double cClear = contrast(clear), cWhite = contrast(white);
    // Measured 0.92 (clear: the checker through 1 mm of resin) and 0.02 (white: diffused away).
    EXPECT_GT(cClear, 0.8);
    EXPECT_LT(std::fabs(cWhite), 0.2);
    // Seen directly, beside the plate, the checker is the reference: light squares 1, dark 0.
    EXPECT_NEAR(luminance(clear, 0, 0, 64, 4), 0.5, 0.15);
}

TEST(ProofRender, SameBytesForOneAndTwoThreads) {
    const ProofOptics& o = j750();
    std::vector<ProofMedium> media(o.media.begin(), o.media.end());
    const OpticalVolume v = block(media, {12, 12, 12}, 0.25, [](int x, int y, int z) {
        return uint8_t(((x + y + z) % 3 == 0 ? kOpticalMagenta : kOpticalWhite) + 1);
    });
    ProofSettings s = smallProof(ProofLight::Front, SurfaceFinish::Matte, 24, 8);
    s.view = ProofView::Iso;
    ProofImage one, two;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = renderProof(v, s);
    }
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
        two = renderProof(v, s);
    }
    EXPECT_EQ(one.rgba8(), two.rgba8());
    EXPECT_EQ(one.linearRgb, two.linearRgb);
    EXPECT_EQ(one.standardError, two.standardError);
    s.seed = 2;
    EXPECT_NE(renderProof(v, s).linearRgb, one.linearRgb);
}

TEST(ProofTransport, EndlessTotalInternalReflectionIsTruncated) {
    // A polished cube of index 3 (critical angle 19.5°) that hardly scatters: once scattered,
    // light is trapped by total internal reflection for hundreds of faces until it scatters
    // again. Surface events count against the limit, so such paths end.
    OpticalVolume v = block({greyMedium("almost nothing", 0.0, 0.01)}, {4, 4, 4}, 1.0,
                            [](int, int, int) { return uint8_t(1); });
    v.refractiveIndex = 3.0;
    const VolumeTracer tracer(v, SurfaceFinish::Polished, 200);
    int truncated = 0, escaped = 0;
    for (int i = 0; i < 400; ++i) {
        PathRng rng(1, 0, uint64_t(i));
        PathState s;
        s.position = glm::dvec3(-1.0, 1.7, 2.3);
        s.direction = glm::dvec3(1.0, 0.0, 0.0);
        const PathResult r = tracer.trace(s, 0, rng);
        truncated += r.end == PathEnd::Truncated;
        escaped += r.end == PathEnd::Escaped;
    }
    EXPECT_GT(truncated, 0);
    EXPECT_EQ(truncated + escaped, 400);
}

TEST(ProofRender, RelativeToThePrintsWhite) {
    // Relative to the proof of the print's white, the cyan patch's face is the virtual
    // printer's cyan relative to its white (both seen through the matte surface), per channel.
    const ProofOptics& o = j750();
    std::vector<ProofMedium> media(o.media.begin(), o.media.end());
    const glm::ivec3 n(96, 32, 96);
    const OpticalVolume v = block(media, n, 0.125, [&](int x, int y, int z) {
        const int d = std::min({x, y, z, n.x - 1 - x, n.y - 1 - y, n.z - 1 - z});
        return uint8_t((d < 4 ? kOpticalCyan : kOpticalWhite) + 1);
    });
    const ProofSettings s = smallProof(ProofLight::Front, SurfaceFinish::Matte, 12, 31 * 20);
    ProofImage img = renderProof(v, s);
    const glm::dvec3 white =
        proofOfWhite(o.media[kOpticalWhite], o.refractiveIndex, o.anisotropy, s);
    const double absoluteSe = img.meanStandardError;
    makeRelative(img, white);
    EXPECT_GT(img.meanStandardError, absoluteSe); // white's Y < 1
    const glm::dvec3 rgb = meanRgb(img, 3, 3, 9, 9);

    const VirtualPrinter vp;
    auto seen = [&](const std::array<double, 5>& tone) {
        Spectrum r = vp.optics(tone).reflectance;
        for (double& x : r)
            x = matteRadianceFactor(x);
        return proofcolor::reflectanceToLinearSrgb(r);
    };
    const glm::dvec3 predictedWhite = seen({0, 0, 0, 0, 0});
    const glm::dvec3 want = seen({1, 0, 0, 0, 0}) / predictedWhite;
    // Measured 0.947, 0.946, 0.941 against 0.938, 0.944, 0.925: the backdrop behind the block
    // returns what the 4 mm let through, where the virtual printer's black backing keeps it.
    for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(white[c], predictedWhite[c], 0.03) << c;
    const double de =
        deltaE2000(proofcolor::linearSrgbToLab(rgb), proofcolor::linearSrgbToLab(want));
    // Measured 1.16: the absolute patch's 0.25 and the whites' 1–2 % difference above.
    EXPECT_LT(de, 1.5) << "proof " << rgb.x << " " << rgb.y << " " << rgb.z << ", predicted "
                       << want.x << " " << want.y << " " << want.z;
    EXPECT_THROW(makeRelative(img, glm::dvec3(1.0, 0.0, 1.0)), Error);
}
