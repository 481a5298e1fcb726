/// @file ColorMath.h
/// @brief CIE colorimetry used by the colour stage: XYZ ↔ CIELAB (D50) and CIEDE2000.
///
/// XYZ is on the scale of measurement files (the perfect white has Y = 100). The reference white
/// is ICC's D50 (X 96.42, Y 100, Z 82.49) unless stated.
#pragma once

#include <glm/vec3.hpp>

namespace metamer {

/// ICC D50, Y = 100.
inline constexpr glm::dvec3 kD50White{96.42, 100.0, 82.49};

/// CIE 1976 L*a*b* of xyz relative to white (both with the same scale).
glm::dvec3 xyzToLab(const glm::dvec3& xyz, const glm::dvec3& white = kD50White);
/// Inverse of xyzToLab.
glm::dvec3 labToXyz(const glm::dvec3& lab, const glm::dvec3& white = kD50White);

/// CIEDE2000 colour difference (kL = kC = kH = 1), as specified by CIE 142-2001 and in the
/// implementation notes of Sharma, Wu & Dalal (2005).
double deltaE2000(const glm::dvec3& lab1, const glm::dvec3& lab2);

} // namespace metamer
