#pragma once

/// @file
/// The bodies of the aerodynamic kernels (aero_code.h), included by aero_code.cc (the
/// baseline) and aero_kernels_variant.cc (compiled once per instruction set). Plain loops over
/// doubles (the matrix-vector product with fixed-size Eigen): what GCC vectorizes for whichever
/// vector width the translation unit is compiled for. Both translation units are compiled with
/// -fno-math-errno, so that std::sqrt is the vector instruction (correctly rounded either way;
/// its argument is positive here).

#include <cmath>

#include <Eigen/Core>

#include "aero/aero_code.h"
#include "aero/quasi_steady.h"
#include "aero/strip_math.h"
#include "common/units.h"

namespace primer::aero::internal {

// The loop itself: its own function so that the restrict qualifiers are on parameters (where
// GCC honours them): the loop then needs no run-time alias checks and is vectorized.
template <bool kDerivatives>
inline void StripFlowLoop(const QuasiSteadyFit& fit, double epsilon, int n,
                          const double* __restrict vx_, const double* __restrict vz_,
                          double* __restrict speed_, double* __restrict alpha_,
                          double* __restrict sign_, double* __restrict cl_,
                          double* __restrict cd_, double* __restrict sin_alpha_,
                          double* __restrict alpha_dvx_, double* __restrict alpha_dvz_,
                          double* __restrict cl_da_, double* __restrict cd_da_,
                          double* __restrict cos_alpha_) {
  const double epsilon2 = epsilon * epsilon;
  for (int j = 0; j < n; ++j) {
    const double vx = vx_[j], vz = vz_[j];
    // U = sqrt(vx² + vz² + ε²), summed in that order.
    const double u = std::sqrt((vx * vx + vz * vz) + epsilon2);
    // Reversed flow (vx < 0, StripFlow): s = -1, and U - vx = U + |vx| (the same rounding).
    // s from the sign bit of vx + 0 (which turns -0 into +0, as vx < 0 does): a ?: here GCC
    // turns into branches that stop the vectorization.
    const double sign = 2.0 * std::copysign(0.5, vx + 0.0);
    const double d = u + std::abs(vx);
    const double tau = -vz * (1.0 / d);  // tan(α/2), |τ| <= 1 since U >= |vz|
    const double alpha = 2.0 * Atan(tau);
    const double alpha_deg = alpha * (1.0 / kRadiansPerDegree);
    double sin_l, cos_l, sin_d, cos_d;
    SinCos((fit.cl_rate * alpha_deg - fit.cl_phase_deg) * kRadiansPerDegree, &sin_l, &cos_l);
    SinCos((fit.cd_rate * alpha_deg - fit.cd_phase_deg) * kRadiansPerDegree, &sin_d, &cos_d);
    const double tau2 = tau * tau;
    speed_[j] = u;
    alpha_[j] = alpha;
    sign_[j] = sign;
    cl_[j] = (fit.cl0 + fit.cl1 * sin_l) * sign;
    cd_[j] = fit.cd0 - fit.cd1 * cos_d;
    sin_alpha_[j] = (2.0 * tau) / (1.0 + tau2);
    if constexpr (kDerivatives) {
      // α = 2 atan(-vz/d), d = U + s vx: ∂α/∂vx = 2 vz (vx/U + s) / (d² + vz²),
      // ∂α/∂vz = 2 (vz²/U - d) / (d² + vz²).
      const double inv_u = 1.0 / u;
      const double scale = 2.0 / (d * d + vz * vz);
      alpha_dvx_[j] = scale * vz * (vx * inv_u + sign);
      alpha_dvz_[j] = scale * (vz * vz * inv_u - d);
      cl_da_[j] = sign * (fit.cl1 * fit.cl_rate) * cos_l;
      cd_da_[j] = (fit.cd1 * fit.cd_rate) * sin_d;
      cos_alpha_[j] = (1.0 - tau2) / (1.0 + tau2);
    }
  }
}

template <bool kDerivatives>
inline void StripFlowKernel(const QuasiSteadyFit& fit, double epsilon, const StripFlowArrays& f) {
  StripFlowLoop<kDerivatives>(fit, epsilon, f.n, f.vx, f.vz, f.speed, f.alpha, f.lift_sign,
                              f.lift_coefficient, f.drag_coefficient, f.sin_alpha, f.alpha_dvx,
                              f.alpha_dvz, f.lift_coefficient_dalpha, f.drag_coefficient_dalpha,
                              f.cos_alpha);
}

// y = A x for a 16 x 16 column-major A: fixed-size Eigen, element-wise only (a scaled column
// added to the accumulator), so that the order of the sum stays ours (row i in the order
// k = 0, 1, ..., 15, a(i,0) x0 first, as MatVec in unsteady_lift.h for every T); Eigen keeps the
// 16 accumulators in vector registers of the target's width. (A plain loop over a double[16],
// or GCC's generic 8-wide vectors, leave them in memory on SSE2: 3x slower.)
inline void MatVec16Loop(const double* a, const double* x, double* y) {
  const Eigen::Map<const Eigen::Matrix<double, 16, 16>> matrix(a);
  Eigen::Matrix<double, 16, 1> acc = matrix.col(0) * x[0];
  for (int k = 1; k < 16; ++k) acc += matrix.col(k) * x[k];
  Eigen::Map<Eigen::Matrix<double, 16, 1>> result(y);
  result = acc;
}

}  // namespace primer::aero::internal
