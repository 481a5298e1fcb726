// The virtual printer: Kubelka–Munk oracles (closed forms), colorimetry against the CIE white
// point and lcms2, the physical behaviour the issue asks for, determinism, noise statistics,
// and proof that it is not a cellular Neugebauer model.
#include <metamer/color/Chart.h>
#include <metamer/color/VirtualPrinter.h>
#include <metamer/core/Error.h>
#include <metamer/halftone/LayeredHalftoner.h>

#include <gtest/gtest.h>
#include <lcms2.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <numeric>

using namespace metamer;

namespace {

const VirtualPrinter& printer() {
    static const VirtualPrinter p;
    return p;
}

double deltaE00(const std::array<double, 3>& a, const std::array<double, 3>& b) {
    const cmsCIELab la{a[0], a[1], a[2]}, lb{b[0], b[1], b[2]};
    return cmsCIE2000DeltaE(&la, &lb, 1, 1, 1);
}

double hueDegrees(const std::array<double, 3>& lab) {
    double h = std::atan2(lab[2], lab[1]) * 180.0 / M_PI;
    return h < 0 ? h + 360.0 : h;
}

} // namespace

// ---- Kubelka–Munk oracles ----

TEST(ColorKubelkaMunk, ThickLayerIsTheClosedFormInfiniteReflectance) {
    for (const auto& [K, S] : {std::pair{0.5, 3.0}, {0.01, 20.0}, {7.0, 1.0}, {0.2, 0.2}}) {
        const double rInf = 1.0 + K / S - std::sqrt((K / S) * (K / S) + 2.0 * K / S);
        EXPECT_NEAR(km::infiniteReflectance(K, S), rInf, 1e-12);
        // 1000 mm is "infinite" for all of these (βd ≥ 60); also past the overflow guard.
        EXPECT_NEAR(km::layer(K, S, 1000.0).reflectDown, rInf, 1e-12) << K << " " << S;
        EXPECT_NEAR(km::layer(K, S, 40.0).reflectDown, rInf, 1e-6) << K << " " << S;
    }
}

TEST(ColorKubelkaMunk, TwoIdenticalLayersEqualOneOfDoubleThickness) {
    for (const auto& [K, S, d] : {std::tuple{0.5, 3.0, 0.25},
                                  {0.01, 20.0, 0.5},
                                  {7.0, 1.0, 0.1},
                                  {0.0, 4.0, 1.0},
                                  {2.0, 0.0, 0.3}}) {
        const km::Slab one = km::layer(K, S, d);
        const km::Slab two = km::stack(one, one);
        const km::Slab dbl = km::layer(K, S, 2.0 * d);
        EXPECT_NEAR(two.reflectDown, dbl.reflectDown, 1e-12);
        EXPECT_NEAR(two.reflectUp, dbl.reflectUp, 1e-12);
        EXPECT_NEAR(two.transmitDown, dbl.transmitDown, 1e-12);
    }
}

TEST(ColorKubelkaMunk, LayerOverBackingMatchesKubelkasHyperbolicFormula) {
    for (const auto& [K, S, d, Rg] :
         {std::tuple{0.5, 3.0, 0.4, 0.03}, {0.05, 10.0, 0.2, 0.9}, {3.0, 1.5, 1.0, 0.5}}) {
        // Kubelka 1948: R = (1 − Rg(a − b coth(bSX))) / (a − Rg + b coth(bSX)).
        const double a = 1.0 + K / S, b = std::sqrt(a * a - 1.0);
        const double coth = 1.0 / std::tanh(b * S * d);
        const double expected = (1.0 - Rg * (a - b * coth)) / (a - Rg + b * coth);
        EXPECT_NEAR(km::stack(km::layer(K, S, d), km::backing(Rg)).reflectDown, expected, 1e-12);
    }
}

TEST(ColorKubelkaMunk, NonAbsorbingAndNonScatteringLimits) {
    const km::Slab w = km::layer(0.0, 5.0, 0.6); // R = Sd/(1+Sd), T = 1/(1+Sd)
    EXPECT_NEAR(w.reflectDown, 3.0 / 4.0, 1e-12);
    EXPECT_NEAR(w.transmitDown, 1.0 / 4.0, 1e-12);
    const km::Slab c = km::layer(2.0, 0.0, 0.5); // pure absorber: T = e^{−Kd}
    EXPECT_NEAR(c.reflectDown, 0.0, 1e-15);
    EXPECT_NEAR(c.transmitDown, std::exp(-1.0), 1e-12);
    // Energy is conserved through a non-absorbing stack, interfaces included.
    const km::Slab s = km::stack(km::interfaceAirToMedium(1.5),
                                 km::stack(km::layer(0, 2, 1), km::interfaceMediumToAir(1.5)));
    EXPECT_NEAR(s.reflectDown + s.transmitDown, 1.0, 1e-12);
}

TEST(ColorKubelkaMunk, FresnelInterfacesAndSaunderson) {
    const double n = 1.5;
    const double k2 = km::internalDiffuseReflectance(n);
    EXPECT_NEAR(k2, 0.596, 0.002); // the textbook value for n = 1.5
    // Reciprocity (Stokes): 1 − r_internal = (1 − r_external)/n².
    const double external = km::interfaceMediumToAir(n).reflectUp;
    EXPECT_NEAR(1.0 - k2, (1.0 - external) / (n * n), 1e-3);
    // Saunderson: R = k1 + (1 − k1)(1 − k2) R∞ / (1 − k2 R∞) for an opaque body.
    const double k1 = 0.04, rInf = km::infiniteReflectance(0.1, 5.0);
    const double saunderson = k1 + (1 - k1) * (1 - k2) * rInf / (1 - k2 * rInf);
    EXPECT_NEAR(km::stack(km::interfaceAirToMedium(n), km::layer(0.1, 5.0, 1000.0)).reflectDown,
                saunderson, 1e-12);
}

// ---- colorimetry ----

TEST(ColorVirtualPrinterColorimetry, TypedTablesGiveTheD50WhitePoint) {
    const auto raw = colorimetry::rawTableWhite();
    // 400–700 nm truncation moves the white by about 0.1; a mistyped value would move more.
    EXPECT_NEAR(raw[0], 96.42, 0.3);
    EXPECT_NEAR(raw[2], 82.52, 0.3);
    // The CMFs have equal areas (≈ 10.68 at 10 nm over 360–830; a little less here).
    for (const Spectrum* s : {&colorimetry::cmfX(), &colorimetry::cmfY(), &colorimetry::cmfZ()}) {
        const double sum = std::accumulate(s->begin(), s->end(), 0.0);
        EXPECT_NEAR(sum, 10.6, 0.15);
    }
    Spectrum one;
    one.fill(1.0);
    const auto xyz = colorimetry::reflectanceToXyz(one);
    EXPECT_NEAR(xyz[0], 96.422, 1e-9);
    EXPECT_NEAR(xyz[1], 100.0, 1e-9);
    EXPECT_NEAR(xyz[2], 82.521, 1e-9);
    const double lsum = std::accumulate(colorimetry::luminousWeights().begin(),
                                        colorimetry::luminousWeights().end(), 0.0);
    EXPECT_NEAR(lsum, 1.0, 1e-12);
}

TEST(ColorVirtualPrinterColorimetry, LabMatchesLcms) {
    const cmsCIEXYZ white{0.96422, 1.0, 0.82521};
    for (const auto& xyz : {std::array<double, 3>{84.3, 87.7, 71.3},
                            {20.0, 30.6, 54.0},
                            {3.2, 3.35, 2.9},
                            {0.3, 0.2, 0.5}}) {
        const cmsCIEXYZ x{xyz[0] / 100, xyz[1] / 100, xyz[2] / 100};
        cmsCIELab lab;
        cmsXYZ2Lab(&white, &lab, &x);
        const auto ours = xyzToLabD50(xyz);
        EXPECT_NEAR(ours[0], lab.L, 1e-6);
        EXPECT_NEAR(ours[1], lab.a, 1e-6);
        EXPECT_NEAR(ours[2], lab.b, 1e-6);
    }
}

// ---- the halftoner's material convention ----

TEST(ColorVirtualPrinter, FractionsAreTheHalftonersProbabilities) {
    // The halftoner's own rules are the oracle: its material probabilities in the shell, its
    // τ(γ, d) of eq. 3 for white → clear; deeper than d_near everything is white.
    for (const Tone& t : randomTones(500, 21)) {
        for (bool nearSurface : {true, false}) {
            const MaterialFractions f = patchMaterialFractions(t, nearSurface, 0.5);
            const std::array<float, 5> tone{float(t[0]), float(t[1]), float(t[2]), float(t[3]),
                                            float(t[4])};
            std::array<float, 5> p = materialProbabilities(tone);
            if (!nearSurface) p = {0, 0, 0, 0, 1};
            const double tau = whiteToClearProbability(t[4], nearSurface, 0.5);
            for (size_t i = 0; i < 4; ++i)
                EXPECT_NEAR(f[i], p[i], 1e-6);
            EXPECT_NEAR(f[kOpticalWhite], p[4] * (1.0 - tau), 1e-6);
            EXPECT_NEAR(f[kOpticalClear], p[4] * tau, 1e-6);
            EXPECT_NEAR(std::accumulate(f.begin(), f.end(), 0.0), 1.0, 1e-12);
        }
    }
    // And eq. 3 itself at a few points (t = 0.5).
    const MaterialFractions a = patchMaterialFractions({0.2, 0.1, 0.3, 0.0, 0.25}, true, 0.5);
    EXPECT_NEAR(a[kOpticalClear], 0.4 * 0.5, 1e-12);
    const MaterialFractions deep = patchMaterialFractions({1, 1, 0.5, 0.5, 0.75}, false, 0.5);
    EXPECT_NEAR(deep[kOpticalCyan], 0.0, 1e-12);
    EXPECT_NEAR(deep[kOpticalWhite], 0.5, 1e-12);
}

// ---- the behaviour the issue asks for ----

TEST(ColorVirtualPrinter, WhiteAlphaAnchorsAndLightnessFallingWithGamma) {
    for (const std::string& name : virtualPrinterNames()) {
        const VirtualPrinter p(virtualPrinterPreset(name));
        EXPECT_NEAR(p.measure({0, 0, 0, 0, 0}).alpha, 0.786, 0.005) << name;
        EXPECT_NEAR(p.measure({0, 0, 0, 0, 1}).alpha, 0.201, 0.005) << name;
        double lastL = 101, lastAlpha = 2;
        for (int i = 0; i <= 20; ++i) {
            const PatchMeasurement m = p.measure({0, 0, 0, 0, i / 20.0});
            EXPECT_LT(m.lab[0], lastL) << name << " gamma " << i / 20.0;
            EXPECT_LT(m.alpha, lastAlpha) << name << " gamma " << i / 20.0;
            lastL = m.lab[0];
            lastAlpha = m.alpha;
        }
    }
}

TEST(ColorVirtualPrinter, EveryInkLowersTranslucency) {
    // Higher α = more opaque (docs/design.md §"The translucency scale"): an absorbing ink must
    // raise α above the white's.
    for (int g = 0; g <= 4; ++g)
        for (size_t ink = 0; ink < 4; ++ink)
            for (int h = 1; h <= 4; ++h) {
                Tone t{0, 0, 0, 0, g / 4.0};
                const double white = printer().measure(t).alpha;
                t[ink] = h / 4.0;
                EXPECT_GT(printer().measure(t).alpha, white)
                    << "ink " << ink << " at " << h / 4.0 << ", gamma " << g / 4.0;
            }
}

TEST(ColorVirtualPrinter, PrimaryHuesLieInTheirQuadrants) {
    for (double g : {0.0, 0.5, 1.0}) {
        const auto c = printer().measure({1, 0, 0, 0, g}).lab;
        const auto m = printer().measure({0, 1, 0, 0, g}).lab;
        const auto y = printer().measure({0, 0, 1, 0, g}).lab;
        const auto k = printer().measure({0, 0, 0, 1, g}).lab;
        EXPECT_TRUE(c[1] < 0 && c[2] < 0) << "cyan " << c[1] << " " << c[2];
        EXPECT_TRUE(m[1] > 0 && m[2] < 0) << "magenta " << m[1] << " " << m[2];
        EXPECT_TRUE(y[2] > 0 && std::fabs(y[1]) < 0.3 * y[2]) << "yellow " << y[1] << " " << y[2];
        EXPECT_LT(std::hypot(k[1], k[2]), 5.0);
        EXPECT_LT(k[0], 30.0);
        // Secondaries between their primaries: red (M+Y), green (C+Y), blue (C+M).
        const double red = hueDegrees(printer().measure({0, 1, 1, 0, g}).lab);
        const double green = hueDegrees(printer().measure({1, 0, 1, 0, g}).lab);
        const double blue = hueDegrees(printer().measure({1, 1, 0, 0, g}).lab);
        EXPECT_TRUE(red > 0 && red < hueDegrees(y)) << red;
        EXPECT_TRUE(green > hueDegrees(y) && green < hueDegrees(c)) << green;
        EXPECT_TRUE(blue > hueDegrees(c) && blue < hueDegrees(m)) << blue;
    }
}

TEST(ColorVirtualPrinter, DarkensMonotonicallyWithCoverage) {
    // Luminance falls with every ink while white scatters in the interior (γ < 1), and with
    // black always. At γ = 1 the reference is a clear slab over the black backing, and the
    // (scattering) CMY inks send some light back: there only the ink's own absorption band
    // must darken — which it must at every γ.
    const int bandOf[3] = {24, 14, 5}; // 640, 540, 450 nm
    for (int g = 0; g <= 10; g += 2)
        for (size_t ink = 0; ink < 4; ++ink) {
            double lastY = 1e9, lastBand = 1e9;
            for (int h = 0; h <= 20; ++h) {
                Tone t{0, 0, 0, 0, g / 10.0};
                t[ink] = h / 20.0;
                const double Y = printer().measure(t).xyz[1];
                if (g < 10 || ink == 3) {
                    EXPECT_LT(Y, lastY) << "ink " << ink << " h " << h / 20.0 << " g " << g / 10.0;
                }
                lastY = Y;
                if (ink < 3) {
                    const double r = printer().optics(t).reflectance[size_t(bandOf[ink])];
                    EXPECT_LT(r, lastBand) << "ink " << ink << " h " << h / 20.0;
                    lastBand = r;
                }
            }
        }
    // Adding black to any patch with room left (s ≤ 1) darkens it.
    for (const Tone& t : randomTones(200, 11)) {
        Tone base = t;
        const double s = base[0] + base[1] + base[2];
        if (s > 0.9) continue;
        base[3] = 0;
        Tone darker = base;
        darker[3] = 1.0 - s;
        EXPECT_LT(printer().measure(darker).xyz[1], printer().measure(base).xyz[1]);
    }
}

TEST(ColorVirtualPrinter, NearDepthAndPrinterChangeTheResult) {
    VirtualPrinterParams shallow = virtualPrinterPreset("j750-synthetic");
    shallow.nearDepthMm = 0.2;
    const VirtualPrinter p(shallow);
    // Less ink depth: a lighter cyan; white is unaffected at γ = 0.
    const auto deepC = printer().measure({1, 0, 0, 0, 0}).lab;
    const auto shallowC = p.measure({1, 0, 0, 0, 0}).lab;
    EXPECT_GT(shallowC[0], deepC[0] + 1.0);
    EXPECT_LT(deltaE00(p.measure({0, 0, 0, 0, 0}).lab, printer().measure({0, 0, 0, 0, 0}).lab),
              1e-9);
    const VirtualPrinter b(virtualPrinterPreset("j750-synthetic-b"));
    EXPECT_GT(deltaE00(b.measure({0.5, 0.3, 0.2, 0, 0.3}).lab,
                       printer().measure({0.5, 0.3, 0.2, 0, 0.3}).lab),
              1.0);
    EXPECT_THROW(virtualPrinterPreset("j750"), UsageError);
}

TEST(ColorVirtualPrinter, IsDeterministicAcrossInstancesAndThreads) {
    const VirtualPrinter other;
    for (const Tone& t : randomTones(50, 3)) {
        const PatchMeasurement a = printer().measure(t), b = other.measure(t);
        EXPECT_EQ(a.xyz, b.xyz);
        EXPECT_EQ(a.alpha, b.alpha);
    }
    const CgatsTable target = chartTable(randomTones(300, 5), "t");
    SimulationOptions noisy;
    noisy.noiseXyz = 0.002;
    noisy.noiseAlpha = 0.005;
    noisy.seed = 9;
    CgatsTable one, many;
    {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
        one = simulateMeasurements(target, printer(), noisy);
    }
    many = simulateMeasurements(target, printer(), noisy);
    EXPECT_EQ(one.rows, many.rows);
    EXPECT_EQ(one.fields, many.fields);
}

TEST(ColorVirtualPrinter, NoiseHasTheRequestedStatistics) {
    const PatchMeasurement m = printer().measure({0.3, 0.2, 0.1, 0.05, 0.4});
    const int n = 20000;
    const double sx = 0.002, sa = 0.005;
    std::array<double, 4> sum{}, sum2{};
    double cross = 0;
    for (int i = 0; i < n; ++i) {
        const PatchMeasurement e = addMeasurementNoise(m, sx, sa, uint64_t(i), 42);
        std::array<double, 4> d;
        for (size_t c = 0; c < 3; ++c)
            d[c] = (e.xyz[c] / m.xyz[c] - 1.0) / sx;
        d[3] = (e.alpha - m.alpha) / sa;
        for (size_t c = 0; c < 4; ++c) {
            sum[c] += d[c];
            sum2[c] += d[c] * d[c];
        }
        cross += d[0] * d[1];
    }
    for (size_t c = 0; c < 4; ++c) {
        const double mean = sum[c] / n, var = sum2[c] / n - mean * mean;
        EXPECT_LT(std::fabs(mean), 4.0 / std::sqrt(double(n))) << "channel " << c;
        EXPECT_NEAR(std::sqrt(var), 1.0, 0.03) << "channel " << c;
    }
    EXPECT_LT(std::fabs(cross / n), 0.03); // X and Y noise independent
    // Reproducible with a seed, different with another.
    EXPECT_EQ(addMeasurementNoise(m, sx, sa, 7, 1).xyz, addMeasurementNoise(m, sx, sa, 7, 1).xyz);
    EXPECT_NE(addMeasurementNoise(m, sx, sa, 7, 1).xyz, addMeasurementNoise(m, sx, sa, 7, 2).xyz);
}

TEST(ColorVirtualPrinter, IsNotACellularNeugebauerModel) {
    // Multilinear interpolation of the 5⁵ grid measurements in XYZ (the cellular Neugebauer
    // model without linearisation) must NOT reproduce off-grid patches: if it did, fitting a
    // Neugebauer profile to this printer would be a tautology.
    std::vector<std::array<double, 3>> grid(3125);
    for (size_t i = 0; i < 3125; ++i) {
        size_t r = i;
        Tone t;
        for (int d = 4; d >= 0; --d) {
            t[size_t(d)] = double(r % 5) / 4.0;
            r /= 5;
        }
        grid[i] = printer().measure(t).xyz;
    }
    auto interpolate = [&](const Tone& t) {
        std::array<size_t, 5> cell;
        std::array<double, 5> u;
        for (size_t d = 0; d < 5; ++d) {
            cell[d] = std::min<size_t>(3, size_t(t[d] * 4.0));
            u[d] = t[d] * 4.0 - double(cell[d]);
        }
        std::array<double, 3> xyz{0, 0, 0};
        for (int corner = 0; corner < 32; ++corner) {
            double w = 1;
            size_t index = 0;
            for (size_t d = 0; d < 5; ++d) {
                const bool up = (corner >> d) & 1;
                w *= up ? u[d] : 1.0 - u[d];
                index = index * 5 + cell[d] + (up ? 1 : 0);
            }
            for (size_t c = 0; c < 3; ++c)
                xyz[c] += w * grid[index][c];
        }
        return xyz;
    };
    double sum = 0, minimum = 1e9;
    const auto tones = randomTones(300, 17);
    for (const Tone& t : tones) {
        const double e = deltaE00(xyzToLabD50(interpolate(t)), printer().measure(t).lab);
        sum += e;
        minimum = std::min(minimum, e);
    }
    EXPECT_GT(sum / double(tones.size()), 0.5);
    EXPECT_GT(minimum, 1e-6);
    // …while it is exact on the grid it interpolates (the check above is not vacuous).
    EXPECT_LT(deltaE00(xyzToLabD50(interpolate({0.25, 0.5, 0.75, 0.0, 0.5})),
                       printer().measure({0.25, 0.5, 0.75, 0.0, 0.5}).lab),
              1e-9);
}

TEST(ColorVirtualPrinter, SimulatesATableAndRejectsBadTones) {
    CgatsTable cmyk;
    cmyk.sheetType = "CTI1";
    cmyk.source = "cmyk.ti1";
    cmyk.fields = {"SAMPLE_ID", "CMYK_C", "CMYK_M", "CMYK_Y", "CMYK_K"};
    cmyk.rows = {{"1", "0", "0", "0", "0"}, {"2", "100", "0", "0", "0"}};
    const CgatsTable out = simulateMeasurements(cmyk, printer(), {});
    ASSERT_EQ(out.rows.size(), 2u);
    EXPECT_EQ(out.sheetType, "CTI3");
    const int gamma = out.column("GAMMA"), L = out.column("LAB_L"), alpha = out.column("ALPHA");
    ASSERT_TRUE(gamma >= 0 && L >= 0 && alpha >= 0);
    EXPECT_EQ(out.rows[0][size_t(gamma)], "0"); // a CMYK target is γ = 0
    EXPECT_NEAR(out.number(1, "LAB_L"), printer().measure({1, 0, 0, 0, 0}).lab[0], 1e-4);
    EXPECT_NEAR(out.number(0, "ALPHA"), 0.786, 0.005);
    cmyk.rows[1][2] = "120";
    try {
        simulateMeasurements(cmyk, printer(), {});
        FAIL() << "a tone of 120 % was accepted";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("cmyk.ti1: sample 2: CMYK_M = 120"), std::string::npos)
            << e.what();
    }
}
