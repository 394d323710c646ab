#include "aero/aero_model.h"

#include <cmath>
#include <utility>

#include "aero/aero_code.h"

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

template <bool kDerivatives>
void EvaluateStripFlows(const QuasiSteadyFit& fit, double epsilon, StripFlowValues* f) {
  StripFlowArrays a;
  a.n = static_cast<int>(f->vx.size());
  a.vx = f->vx.data();
  a.vz = f->vz.data();
  a.speed = f->speed.data();
  a.alpha = f->alpha.data();
  a.lift_sign = f->lift_sign.data();
  a.lift_coefficient = f->lift_coefficient.data();
  a.drag_coefficient = f->drag_coefficient.data();
  a.sin_alpha = f->sin_alpha.data();
  a.alpha_dvx = f->alpha_dvx.data();
  a.alpha_dvz = f->alpha_dvz.data();
  a.lift_coefficient_dalpha = f->lift_coefficient_dalpha.data();
  a.drag_coefficient_dalpha = f->drag_coefficient_dalpha.data();
  a.cos_alpha = f->cos_alpha.data();
  // The kernel of the process's instruction set (aero_code.h): the same bits whichever.
  const AeroKernels& k = ActiveAeroKernels();
  (kDerivatives ? k.strip_flow_derivatives : k.strip_flow_values)(fit, epsilon, a);
}

template void EvaluateStripFlows<false>(const QuasiSteadyFit&, double, StripFlowValues*);
template void EvaluateStripFlows<true>(const QuasiSteadyFit&, double, StripFlowValues*);

}  // namespace internal

}  // namespace primer::aero
