// The optics under the virtual printer: Kubelka–Munk layers and their stacking, Fresnel
// interfaces, and the CIE colorimetry (typed from the CIE 15 tables) that turns a reflectance
// spectrum into XYZ D50.
#include <metamer/color/VirtualPrinter.h>

#include <algorithm>
#include <cmath>

namespace metamer {

namespace km {

Slab layer(double absorption, double scattering, double thicknessMm) {
    const double K = std::max(0.0, absorption), S = std::max(0.0, scattering);
    const double d = std::max(0.0, thicknessMm);
    const double beta = std::sqrt(K * (K + 2.0 * S));
    const double bd = beta * d;
    if (bd > 300.0) {
        // sinh ≈ cosh ≈ e^{βd}/2 (and e^{βd} would overflow): R → R∞ = S/(K + S + β).
        Slab s;
        s.reflectDown = s.reflectUp = S / (K + S + beta);
        s.transmitDown = s.transmitUp = 2.0 * beta * std::exp(-bd) / (K + S + beta);
        return s;
    }
    // sinh(βd)/β → d as β → 0 (a non-absorbing layer): the series keeps it exact there.
    const double shOverBeta = bd < 1e-6 ? d * (1.0 + bd * bd / 6.0) : std::sinh(bd) / beta;
    const double ch = std::cosh(bd);
    const double denom = (K + S) * shOverBeta + ch;
    Slab s;
    s.reflectDown = s.reflectUp = S * shOverBeta / denom;
    s.transmitDown = s.transmitUp = 1.0 / denom;
    return s;
}

Slab stack(const Slab& top, const Slab& bottom) {
    // Light bouncing between the two: a geometric series 1/(1 − R_up(top)·R_down(bottom)).
    const double interreflection = 1.0 / (1.0 - top.reflectUp * bottom.reflectDown);
    Slab s;
    s.reflectDown =
        top.reflectDown + top.transmitDown * top.transmitUp * bottom.reflectDown * interreflection;
    s.transmitDown = top.transmitDown * bottom.transmitDown * interreflection;
    s.reflectUp = bottom.reflectUp +
                  bottom.transmitUp * bottom.transmitDown * top.reflectUp * interreflection;
    s.transmitUp = bottom.transmitUp * top.transmitUp * interreflection;
    return s;
}

Slab backing(double reflectance) {
    Slab s;
    s.reflectDown = reflectance;
    s.reflectUp = 0.0;
    s.transmitDown = s.transmitUp = 0.0;
    return s;
}

double fresnelReflectance(double n1, double n2, double cosIncident) {
    const double cos1 = std::min(1.0, std::fabs(cosIncident));
    const double sin1 = std::sqrt(std::max(0.0, 1.0 - cos1 * cos1));
    const double sin2 = n1 / n2 * sin1;
    if (sin2 >= 1.0) return 1.0; // total internal reflection
    const double cos2 = std::sqrt(1.0 - sin2 * sin2);
    const double rs = (n1 * cos1 - n2 * cos2) / (n1 * cos1 + n2 * cos2);
    const double rp = (n1 * cos2 - n2 * cos1) / (n1 * cos2 + n2 * cos1);
    return 0.5 * (rs * rs + rp * rp);
}

double diffuseReflectance(double n1, double n2) {
    const int steps = 4000;
    double sum = 0.0;
    for (int i = 0; i < steps; ++i) {
        // Substituting μ = cos²θ makes the weight uniform: ∫₀¹ R(√μ) dμ (midpoint rule).
        const double mu = (i + 0.5) / steps;
        sum += fresnelReflectance(n1, n2, std::sqrt(mu));
    }
    return sum / steps;
}

double internalDiffuseReflectance(double n) {
    return diffuseReflectance(n, 1.0);
}

Slab interfaceAirToMedium(double n) {
    Slab s;
    const double k1 = (n - 1.0) * (n - 1.0) / ((n + 1.0) * (n + 1.0));
    const double k2 = internalDiffuseReflectance(n);
    s.reflectDown = k1; // collimated 0° illumination: the specular part
    s.transmitDown = 1.0 - k1;
    s.reflectUp = k2; // diffuse light inside, coming up
    s.transmitUp = 1.0 - k2;
    return s;
}

Slab interfaceMediumToAir(double n) {
    Slab s;
    const double k2 = internalDiffuseReflectance(n);
    const double external = diffuseReflectance(1.0, n);
    s.reflectDown = k2;
    s.transmitDown = 1.0 - k2;
    s.reflectUp = external; // diffuse light from the backing, coming up
    s.transmitUp = 1.0 - external;
    return s;
}

double infiniteReflectance(double absorption, double scattering) {
    if (scattering <= 0.0) return 0.0;
    const double q = absorption / scattering;
    return 1.0 + q - std::sqrt(q * q + 2.0 * q);
}

} // namespace km

namespace colorimetry {

// CIE 1931 2° standard observer, 400–700 nm in 10 nm steps (CIE 15:2004, table T.4).
const Spectrum& cmfX() {
    static const Spectrum v = {0.014310, 0.043510, 0.134380, 0.283900, 0.348280, 0.336200, 0.290800,
                               0.195360, 0.095640, 0.032010, 0.004900, 0.009300, 0.063270, 0.165500,
                               0.290400, 0.433450, 0.594500, 0.762100, 0.916300, 1.026300, 1.062200,
                               1.002600, 0.854450, 0.642400, 0.447900, 0.283500, 0.164900, 0.087400,
                               0.046770, 0.022700, 0.011359};
    return v;
}
const Spectrum& cmfY() {
    static const Spectrum v = {0.000396, 0.001210, 0.004000, 0.011600, 0.023000, 0.038000, 0.060000,
                               0.090980, 0.139020, 0.208020, 0.323000, 0.503000, 0.710000, 0.862000,
                               0.954000, 0.994950, 0.995000, 0.952000, 0.870000, 0.757000, 0.631000,
                               0.503000, 0.381000, 0.265000, 0.175000, 0.107000, 0.061000, 0.032000,
                               0.017000, 0.008210, 0.004102};
    return v;
}
const Spectrum& cmfZ() {
    static const Spectrum v = {0.067850, 0.207400, 0.645600, 1.385600, 1.747060, 1.772110, 1.669200,
                               1.287640, 0.812950, 0.465180, 0.272000, 0.158200, 0.078250, 0.042160,
                               0.020300, 0.008750, 0.003900, 0.002100, 0.001650, 0.001100, 0.000800,
                               0.000340, 0.000190, 0.000050, 0.000020, 0.000000, 0.000000, 0.000000,
                               0.000000, 0.000000, 0.000000};
    return v;
}
// CIE illuminant D50, relative spectral power, 400–700 nm in 10 nm steps (CIE 15:2004, T.1).
const Spectrum& illuminantD50() {
    static const Spectrum v = {49.308,  56.513, 60.034, 57.818,  74.825, 87.247,  90.612,  91.368,
                               95.109,  91.963, 95.724, 96.613,  97.129, 102.099, 100.755, 102.317,
                               100.000, 97.735, 98.918, 93.499,  97.688, 99.269,  99.042,  95.722,
                               98.857,  95.667, 98.190, 103.003, 99.133, 87.381,  91.604};
    return v;
}

namespace {

constexpr double kWhiteX = 96.422, kWhiteY = 100.0, kWhiteZ = 82.521;

struct Weights {
    Spectrum x{}, y{}, z{}, luminous{};
    std::array<double, 3> raw{};
};

const Weights& weights() {
    static const Weights w = [] {
        Weights r;
        double sx = 0, sy = 0, sz = 0;
        for (int i = 0; i < kSpectralBands; ++i) {
            sx += illuminantD50()[size_t(i)] * cmfX()[size_t(i)];
            sy += illuminantD50()[size_t(i)] * cmfY()[size_t(i)];
            sz += illuminantD50()[size_t(i)] * cmfZ()[size_t(i)];
        }
        r.raw = {100.0 * sx / sy, 100.0, 100.0 * sz / sy};
        // Truncating the tables at 400 and 700 nm moves the white slightly; normalising each
        // weight set to the published white (as ASTM E308 does) keeps a perfect diffuser at
        // exactly D50, so media-relative processing sees a neutral white.
        for (int i = 0; i < kSpectralBands; ++i) {
            const double s = illuminantD50()[size_t(i)];
            r.x[size_t(i)] = kWhiteX * s * cmfX()[size_t(i)] / sx;
            r.y[size_t(i)] = kWhiteY * s * cmfY()[size_t(i)] / sy;
            r.z[size_t(i)] = kWhiteZ * s * cmfZ()[size_t(i)] / sz;
            r.luminous[size_t(i)] = s * cmfY()[size_t(i)] / sy;
        }
        return r;
    }();
    return w;
}

} // namespace

std::array<double, 3> reflectanceToXyz(const Spectrum& reflectance) {
    const Weights& w = weights();
    std::array<double, 3> xyz{0, 0, 0};
    for (size_t i = 0; i < size_t(kSpectralBands); ++i) {
        xyz[0] += w.x[i] * reflectance[i];
        xyz[1] += w.y[i] * reflectance[i];
        xyz[2] += w.z[i] * reflectance[i];
    }
    return xyz;
}

const Spectrum& luminousWeights() {
    return weights().luminous;
}

std::array<double, 3> rawTableWhite() {
    return weights().raw;
}

} // namespace colorimetry

std::array<double, 3> xyzToLabD50(const std::array<double, 3>& xyz) {
    auto f = [](double t) {
        constexpr double e = 216.0 / 24389.0, k = 24389.0 / 27.0;
        return t > e ? std::cbrt(t) : (k * t + 16.0) / 116.0;
    };
    const double fx = f(xyz[0] / 96.422), fy = f(xyz[1] / 100.0), fz = f(xyz[2] / 82.521);
    return {116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)};
}

} // namespace metamer
