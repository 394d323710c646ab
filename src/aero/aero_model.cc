#include "aero/aero_model.h"

#include <cmath>
#include <utility>

#include "aero/strip_math.h"

namespace primer::aero {
namespace {

template <typename... Parts>
bool Fail(std::string* why, Parts&&... parts) {
  if (why != nullptr) *why = ::primer::internal::Concatenate(std::forward<Parts>(parts)...);
  return false;
}

UnsteadyLiftOptions UnsteadyOptionsOf(const AeroOptions& o) {
  UnsteadyLiftOptions u;
  u.lift_slope_per_rad = o.lift_slope_per_rad;
  u.air_density_kgpm3 = o.air_density_kgpm3;
  u.root_chord_m = o.root_chord_m;
  u.wagner = o.wagner;
  return u;
}

// Validates before the members are built, so that the first error reported names the
// AeroOptions field rather than a derived one.
const AeroOptions& Checked(const AeroOptions& options) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  return options;
}

}  // namespace

std::string_view ToString(CirculationDemand demand) {
  switch (demand) {
    case CirculationDemand::kLinearLiftSlope:
      return "linear_lift_slope";
    case CirculationDemand::kQuasiSteadyLift:
      return "quasi_steady_lift";
    case CirculationDemand::kNormalVelocity:
      return "normal_velocity";
  }
  PRIMER_DEMAND(false);
  return {};
}

CirculationDemand CirculationDemandFromString(std::string_view text) {
  for (const CirculationDemand d :
       {CirculationDemand::kLinearLiftSlope, CirculationDemand::kQuasiSteadyLift,
        CirculationDemand::kNormalVelocity}) {
    if (ToString(d) == text) return d;
  }
  PRIMER_THROW("circulation_demand '", text,
               "' is not one of: linear_lift_slope, quasi_steady_lift, normal_velocity");
}

bool AeroOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!CheckFields(*this, &problem)) return Fail(why, "AeroOptions: ", problem);
  std::string inner;
  if (!UnsteadyOptionsOf(*this).IsValid(&inner)) {
    // The cross-field rule on wagner.a1 + wagner.a2, under the same names.
    return Fail(why, "AeroOptions: ", inner.substr(inner.find(": ") + 2));
  }
  return true;
}

LiftingLineGeometry AerobatLiftingLine(const WingPlanform& planform) {
  const std::vector<Strip> strips = MakeStrips(planform);
  LiftingLineGeometry g;
  g.span_m = planform.full_span_m();
  for (const double side : {1.0, -1.0}) {
    for (const Strip& s : strips) {
      g.station_y_m.push_back(side * s.span_station_m);
      g.chord_m.push_back(s.chord_m);
      g.width_m.push_back(s.area_m2 / s.chord_m);
    }
  }
  return g;
}

AeroModel::AeroModel(const WingPlanform& planform, const AeroOptions& options)
    : planform_(planform),
      options_(Checked(options)),
      wing_strips_(MakeStrips(planform)),
      unsteady_(AerobatLiftingLine(planform), UnsteadyOptionsOf(options)) {
  const int n = num_strips();
  strip_chord_m_.resize(n);
  strip_area_m2_.resize(n);
  for (int j = 0; j < n; ++j) {
    strip_chord_m_[j] = strip(j).chord_m;
    strip_area_m2_[j] = strip(j).area_m2;
  }
}

StripFlowValues::StripFlowValues(int n)
    : vx(n), vz(n), speed(n), alpha(n), lift_sign(n), lift_coefficient(n), drag_coefficient(n),
      sin_alpha(n), alpha_dvx(n), alpha_dvz(n), lift_coefficient_dalpha(n),
      drag_coefficient_dalpha(n), cos_alpha(n) {}

namespace internal {

// The loop of EvaluateStripFlows. Its own function so that the restrict qualifiers are on
// parameters (where GCC honours them): with them the loop needs no run-time alias checks and is
// vectorized.
template <bool kDerivatives>
void StripFlowLoop(const QuasiSteadyFit& fit, int n, const double* __restrict vx_,
                   const double* __restrict vz_, const double* __restrict speed_,
                   double* __restrict alpha_, double* __restrict sign_, double* __restrict cl_,
                   double* __restrict cd_, double* __restrict sin_alpha_,
                   double* __restrict alpha_dvx_, double* __restrict alpha_dvz_,
                   double* __restrict cl_da_, double* __restrict cd_da_,
                   double* __restrict cos_alpha_) {
  for (int j = 0; j < n; ++j) {
    const double vx = vx_[j], vz = vz_[j], u = speed_[j];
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
void EvaluateStripFlows(const QuasiSteadyFit& fit, double epsilon, StripFlowValues* f) {
  // U = sqrt(vx² + vz² + ε²) as an Eigen array expression: its square root is the vector
  // instruction, where std::sqrt in the loop would keep a scalar errno path.
  f->speed.array() = (f->vx.array().square() + f->vz.array().square() + epsilon * epsilon).sqrt();
  StripFlowLoop<kDerivatives>(fit, static_cast<int>(f->vx.size()), f->vx.data(), f->vz.data(),
                              f->speed.data(), f->alpha.data(), f->lift_sign.data(),
                              f->lift_coefficient.data(), f->drag_coefficient.data(),
                              f->sin_alpha.data(), f->alpha_dvx.data(), f->alpha_dvz.data(),
                              f->lift_coefficient_dalpha.data(), f->drag_coefficient_dalpha.data(),
                              f->cos_alpha.data());
}

template void EvaluateStripFlows<false>(const QuasiSteadyFit&, double, StripFlowValues*);
template void EvaluateStripFlows<true>(const QuasiSteadyFit&, double, StripFlowValues*);

}  // namespace internal

}  // namespace primer::aero
