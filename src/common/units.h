#pragma once

/// @file
/// Unit conversions. Inside primer everything is SI (m, rad, kg, s); files and command lines use
/// millimetres and degrees where the published sources do, and the names say so (`stroke_mm`).

#include <numbers>

namespace primer {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kMetresPerMillimetre = 1e-3;
inline constexpr double kRadiansPerDegree = kPi / 180.0;

constexpr double MillimetresToMetres(double mm) { return mm * kMetresPerMillimetre; }
constexpr double MetresToMillimetres(double m) { return m / kMetresPerMillimetre; }
constexpr double DegreesToRadians(double deg) { return deg * kRadiansPerDegree; }
constexpr double RadiansToDegrees(double rad) { return rad / kRadiansPerDegree; }

}  // namespace primer
