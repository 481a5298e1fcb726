// CIELAB and CIEDE2000. The ΔE00 formula follows Sharma, Wu & Dalal (2005), including their
// notes on the hue-angle mean and difference when one colour is achromatic.
#include <metamer/color/ColorMath.h>

#include <algorithm>
#include <cmath>

namespace metamer {

namespace {

constexpr double kEpsilon = 216.0 / 24389.0; // (6/29)^3
constexpr double kKappa = 24389.0 / 27.0;    // (29/3)^3

double labF(double t) {
    return t > kEpsilon ? std::cbrt(t) : (kKappa * t + 16.0) / 116.0;
}
double labFInverse(double f) {
    const double f3 = f * f * f;
    return f3 > kEpsilon ? f3 : (116.0 * f - 16.0) / kKappa;
}

constexpr double kPi = 3.14159265358979323846;
double degrees(double radians) {
    return radians * 180.0 / kPi;
}
double radians(double degrees) {
    return degrees * kPi / 180.0;
}

} // namespace

glm::dvec3 xyzToLab(const glm::dvec3& xyz, const glm::dvec3& white) {
    const double fx = labF(xyz.x / white.x), fy = labF(xyz.y / white.y), fz = labF(xyz.z / white.z);
    return {116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)};
}

glm::dvec3 labToXyz(const glm::dvec3& lab, const glm::dvec3& white) {
    const double fy = (lab.x + 16.0) / 116.0;
    const double fx = fy + lab.y / 500.0, fz = fy - lab.z / 200.0;
    return {white.x * labFInverse(fx), white.y * labFInverse(fy), white.z * labFInverse(fz)};
}

double deltaE2000(const glm::dvec3& lab1, const glm::dvec3& lab2) {
    const double L1 = lab1.x, a1 = lab1.y, b1 = lab1.z;
    const double L2 = lab2.x, a2 = lab2.y, b2 = lab2.z;
    // Chroma-dependent stretch of a* (G), which makes near-neutral differences more uniform.
    const double C1 = std::hypot(a1, b1), C2 = std::hypot(a2, b2);
    const double Cbar = 0.5 * (C1 + C2);
    const double Cbar7 = std::pow(Cbar, 7.0);
    const double G = 0.5 * (1.0 - std::sqrt(Cbar7 / (Cbar7 + std::pow(25.0, 7.0))));
    const double a1p = (1.0 + G) * a1, a2p = (1.0 + G) * a2;
    const double C1p = std::hypot(a1p, b1), C2p = std::hypot(a2p, b2);
    auto hue = [](double b, double ap) {
        if (b == 0.0 && ap == 0.0) return 0.0;
        double h = degrees(std::atan2(b, ap));
        return h < 0.0 ? h + 360.0 : h;
    };
    const double h1p = hue(b1, a1p), h2p = hue(b2, a2p);

    const double dLp = L2 - L1;
    const double dCp = C2p - C1p;
    double dhp = 0.0;
    if (C1p * C2p != 0.0) {
        dhp = h2p - h1p;
        if (dhp > 180.0)
            dhp -= 360.0;
        else if (dhp < -180.0)
            dhp += 360.0;
    }
    const double dHp = 2.0 * std::sqrt(C1p * C2p) * std::sin(radians(dhp / 2.0));

    const double Lbarp = 0.5 * (L1 + L2);
    const double Cbarp = 0.5 * (C1p + C2p);
    double hbarp = h1p + h2p;
    if (C1p * C2p != 0.0) {
        if (std::abs(h1p - h2p) <= 180.0)
            hbarp = 0.5 * (h1p + h2p);
        else if (h1p + h2p < 360.0)
            hbarp = 0.5 * (h1p + h2p + 360.0);
        else
            hbarp = 0.5 * (h1p + h2p - 360.0);
    }
    const double T =
        1.0 - 0.17 * std::cos(radians(hbarp - 30.0)) + 0.24 * std::cos(radians(2.0 * hbarp)) +
        0.32 * std::cos(radians(3.0 * hbarp + 6.0)) - 0.20 * std::cos(radians(4.0 * hbarp - 63.0));
    const double dTheta = 30.0 * std::exp(-std::pow((hbarp - 275.0) / 25.0, 2.0));
    const double Cbarp7 = std::pow(Cbarp, 7.0);
    const double RC = 2.0 * std::sqrt(Cbarp7 / (Cbarp7 + std::pow(25.0, 7.0)));
    const double Lm = (Lbarp - 50.0) * (Lbarp - 50.0);
    const double SL = 1.0 + 0.015 * Lm / std::sqrt(20.0 + Lm);
    const double SC = 1.0 + 0.045 * Cbarp;
    const double SH = 1.0 + 0.015 * Cbarp * T;
    const double RT = -std::sin(radians(2.0 * dTheta)) * RC;
    const double tL = dLp / SL, tC = dCp / SC, tH = dHp / SH;
    return std::sqrt(std::max(0.0, tL * tL + tC * tC + tH * tH + RT * tC * tH));
}

} // namespace metamer
