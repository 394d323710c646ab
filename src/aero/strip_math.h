#pragma once

/// @file
/// Branch-free arctangent, sine and cosine of doubles for the strip loop of EvaluateAero
/// (aero_model.h): straight-line code (compares become selects), so that GCC vectorizes a loop
/// over the strips that calls them, where a call to libm's atan, sin or cos stays one scalar
/// call per strip. Both the double and the ceres::Jet evaluation take their values from here,
/// so they still round identically.
///
/// The algorithms and coefficients are fdlibm's (Sun Microsystems 1993, "permission to use,
/// copy, modify, and distribute this software is freely granted"; as in musl src/math/atan.c,
/// __sin.c, __cos.c, __rem_pio2.c), with their branches replaced by selects:
/// - Atan: fdlibm's five argument ranges (|t| < 7/16, 11/16, 19/16, 39/16, beyond) and its
///   degree-22 odd polynomial; error below 1 ulp (fdlibm's bound), for every finite t.
/// - SinCos: x = n π/2 + (y0 + y1) with n = round(2x/π) (Cody-Waite, π/2 split into a 33-bit
///   head and a tail), then fdlibm's kernels __kernel_sin / __kernel_cos on |y| <= π/4 and the
///   quadrant n mod 4. Error below 1 ulp plus the reduction's, which is below 1e-16 absolute
///   for |x| <= kSinCosMaxArgument (far larger than the strip loop's |x| <= 4.1).
/// tests/aero/strip_math_test.cc compares both with std::atan, std::sin and std::cos.

#include <cmath>

namespace primer::aero::internal {

/// Largest |x| (rad) for which SinCos keeps its stated accuracy (the two-term reduction).
inline constexpr double kSinCosMaxArgument = 1e5;

/// Round to the nearest integer (ties to even) for |x| < 2^51, without a libm call: adding and
/// subtracting 1.5 · 2^52 leaves no fraction bits. Compilers keep both operations unless told
/// to reassociate (-ffast-math), which this project never is.
inline double RoundToInteger(double x) {
  constexpr double kToInteger = 6755399441055744.0;  // 1.5 · 2^52
  return (x + kToInteger) - kToInteger;
}

/// atan(t) (rad) in [-π/2, π/2] for finite t (±∞ and NaN give NaN); fdlibm's s_atan.c
/// without branches.
inline double Atan(double t) {
  constexpr double kAtanHi[4] = {4.63647609000806093515e-01, 7.85398163397448278999e-01,
                                 9.82793723247329054082e-01, 1.57079632679489655800e+00};
  constexpr double kAtanLo[4] = {2.26987774529616870924e-17, 3.06161699786838301793e-17,
                                 1.39033110312309984516e-17, 6.12323399573676603587e-17};
  constexpr double kAt[11] = {3.33333333333329318027e-01,  -1.99999999998764832476e-01,
                              1.42857142725034663711e-01,  -1.11111104054623557880e-01,
                              9.09088713343650656196e-02,  -7.69187620504482999495e-02,
                              6.66107313738753120669e-02,  -5.83357013379057348645e-02,
                              4.97687799461593236017e-02,  -3.65315727442169155270e-02,
                              1.62858201153657823623e-02};
  // fdlibm's reductions: atan(a) = atan(c) + atan(u) with u = num / den and c = 0, 0.5, 1,
  // 1.5, ∞ by range. For c = 0.5 fdlibm writes (2a - 1)/(2 + a), the same quotient.
  // num = p a + q and den = r a + s with (p, q, r, s) per range, written as sums of the range
  // indicators b1..b4 (0 or 1, from the sign of a - bound, so no compare): straight-line
  // arithmetic that GCC vectorizes (compares and ?: it turns into branches, which under
  // -ftrapping-math it cannot if-convert). The products are exact (p, r in {0, 1, 2}) except
  // 1.5 a, so num and den round as fdlibm's a, 2a - 1, a - 1, a - 1.5, -1 and 1, 2 + a,
  // a + 1, 1 + 1.5a, a do. hi and lo are sums with one non-zero term, so exact. (0 · a is why
  // t must be finite: a clamp would be a branch again.)
  const double a = std::abs(t);
  const auto at_least = [a](double bound) { return 0.5 + std::copysign(0.5, a - bound); };
  const double b1 = at_least(0.4375), b2 = at_least(0.6875);
  const double b3 = at_least(1.1875), b4 = at_least(2.4375);
  const double p = 1.0 + b1 - b2 - b4;        // 1, 2, 1, 1, 0
  const double q = -b1 - 0.5 * b3 + 0.5 * b4;  // 0, -1, -1, -1.5, -1
  const double r = b1 + 0.5 * b3 - 0.5 * b4;   // 0, 1, 1, 1.5, 1
  const double num = p * a + q;
  const double den = r * a + p;  // the constant term equals p: 1, 2, 1, 1, 0
  const double e1 = b1 - b2, e2 = b2 - b3, e3 = b3 - b4;  // exactly one of e1..e3, b4 is 1
  const double hi = e1 * kAtanHi[0] + e2 * kAtanHi[1] + e3 * kAtanHi[2] + b4 * kAtanHi[3];
  const double lo = e1 * kAtanLo[0] + e2 * kAtanLo[1] + e3 * kAtanLo[2] + b4 * kAtanLo[3];
  const double u = num / den;
  const double z = u * u;
  const double w = z * z;
  const double s1 =
      z * (kAt[0] + w * (kAt[2] + w * (kAt[4] + w * (kAt[6] + w * (kAt[8] + w * kAt[10])))));
  const double s2 = w * (kAt[1] + w * (kAt[3] + w * (kAt[5] + w * (kAt[7] + w * kAt[9]))));
  // fdlibm: atanhi - ((u (s1 + s2) - atanlo) - u); with hi = lo = 0 this is u - u (s1 + s2).
  const double result = hi - ((u * (s1 + s2) - lo) - u);
  return std::copysign(result, t);  // odd, and atan(-0) = -0
}

/// sin(x) and cos(x) for |x| <= kSinCosMaxArgument (rad); fdlibm without branches.
inline void SinCos(double x, double* sin_x, double* cos_x) {
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPiOver2Head = 1.57079632673412561417e+00;  // first 33 bits of π/2
  constexpr double kPiOver2Tail = 6.07710050650619224932e-11;  // π/2 - kPiOver2Head
  constexpr double kS1 = -1.66666666666666324348e-01, kS2 = 8.33333333332248946124e-03,
                   kS3 = -1.98412698298579493134e-04, kS4 = 2.75573137070700676789e-06,
                   kS5 = -2.50507602534068634195e-08, kS6 = 1.58969099521155010221e-10;
  constexpr double kC1 = 4.16666666666666019037e-02, kC2 = -1.38888888888741095749e-03,
                   kC3 = 2.48015872894767294178e-05, kC4 = -2.75573143513906633035e-07,
                   kC5 = 2.08757232129817482790e-09, kC6 = -1.13596475577881948265e-11;
  // x = n π/2 + (y0 + y1), |y0 + y1| <= π/4 (a hair more where x*2/π rounds across a half).
  const double n = RoundToInteger(x * kTwoOverPi);
  const double r = x - n * kPiOver2Head;  // exact: n has few bits, the head 33
  const double tail = n * kPiOver2Tail;
  const double y0 = r - tail;
  const double y1 = (r - y0) - tail;
  // __kernel_sin(y0, y1, 1) and __kernel_cos(y0, y1).
  const double z = y0 * y0;
  const double w = z * z;
  const double rs = kS2 + z * (kS3 + z * kS4) + z * w * (kS5 + z * kS6);
  const double v = z * y0;
  const double s = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * kS1);
  const double rc = z * (kC1 + z * (kC2 + z * kC3)) + w * w * (kC4 + z * (kC5 + z * kC6));
  const double hz = 0.5 * z;
  const double one_minus_hz = 1.0 - hz;
  const double c = one_minus_hz + (((1.0 - one_minus_hz) - hz) + (z * rc - y0 * y1));
  // Quadrant q = n mod 4: sin is S, C, -S, -C and cos is C, -S, -C, S. Chosen by arithmetic
  // on the 0/1 indicators odd = q mod 2 and high = floor(q/2) (floor(v) = round(v - 3/8) or
  // round(v - 1/4) for the quarter or half integers v here), all exact: a ?: would let GCC
  // compute s or c inside a branch only, and a loop with branches it does not vectorize.
  const double q = n - 4.0 * RoundToInteger(0.25 * n - 0.375);
  const double high = RoundToInteger(0.5 * q - 0.25);
  const double odd = q - 2.0 * high;
  const double even = 1.0 - odd;
  const double sin_abs = odd * c + even * s;  // one term is ±0: exact
  const double cos_abs = odd * s + even * c;
  const double cos_negative = odd + high - 2.0 * odd * high;  // q = 1 or 2
  *sin_x = (1.0 - 2.0 * high) * sin_abs;
  *cos_x = (1.0 - 2.0 * cos_negative) * cos_abs;
}

}  // namespace primer::aero::internal
