#include "plant/plant_model.h"

#include <algorithm>
#include <cmath>

#include "common/units.h"

namespace primer::plant {

namespace {

std::string Str(double v) { return ::primer::internal::Concatenate(v); }

void CheckPositive(double v, const std::string& field) {
  PRIMER_THROW_UNLESS(std::isfinite(v) && v > 0.0, "PlantParameters: ", field, " = ", Str(v),
                      ", must be > 0");
}
void CheckNonNegative(double v, const std::string& field) {
  PRIMER_THROW_UNLESS(std::isfinite(v) && v >= 0.0, "PlantParameters: ", field, " = ", Str(v),
                      ", must be >= 0");
}
double Parameter(const linkage::Linkage& linkage, std::string_view name) {
  return linkage.nominal_parameters()[linkage.ParameterIndex(name)];
}

}  // namespace

void MassProperties::Validate(const std::string& part) const {
  CheckPositive(mass_kg, part + ".mass_kg");
  for (int k = 0; k < 3; ++k) {
    CheckPositive(inertia_kgm2[k], part + ".inertia_kgm2[" + std::to_string(k) + "]");
  }
  // Principal moments of any mass distribution: I_z = Σ m (x² + y²) <= I_x + I_y = Σ m (x² + y²
  // + 2 z²), and cyclically.
  const char* axis = "xyz";
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const int lo = std::min(b, c), hi = std::max(b, c);
    const Vector3d& i = inertia_kgm2;
    PRIMER_THROW_UNLESS(i[a] <= (i[lo] + i[hi]) * (1.0 + kInertiaTriangleSlack),
                        "PlantParameters: ", part, ".inertia_kgm2 = (", Str(i[0]), ", ", Str(i[1]),
                        ", ", Str(i[2]), "), violates the triangle inequality I", axis[a], " <= I",
                        axis[lo], " + I", axis[hi]);
  }
}

void PlantParameters::Validate() const {
  body.Validate("body");
  humerus.Validate("humerus");
  radius.Validate("radius");
  PRIMER_THROW_UNLESS(std::isfinite(shoulder_offset_x_m), "PlantParameters: shoulder_offset_x_m = ",
                      Str(shoulder_offset_x_m), ", must be finite");
  CheckNonNegative(gravity_mps2, "gravity_mps2");
  CheckNonNegative(shoulder_damping_nms, "shoulder_damping_nms");
  CheckNonNegative(elbow_damping_nms, "elbow_damping_nms");
  PRIMER_THROW_UNLESS(body_damping_nms.allFinite() && (body_damping_nms.array() >= 0.0).all(),
                      "PlantParameters: body_damping_nms = (", Str(body_damping_nms[0]), ", ",
                      Str(body_damping_nms[1]), ", ", Str(body_damping_nms[2]),
                      "), must be finite and >= 0");
  CheckPositive(flapping_frequency_hz, "flapping_frequency_hz");
  CheckPositive(crank_gain_per_s, "crank_gain_per_s");
  CheckPositive(primer_time_constant_s, "primer_time_constant_s");
  CheckPositive(primer_rate_limit_mps, "primer_rate_limit_mps");
  std::string why;
  PRIMER_THROW_UNLESS(aero.IsValid(&why), why);
  PRIMER_THROW_UNLESS(stand.IsValid(&why), "PlantParameters: stand.", why.substr(why.find(": ") + 2));
  PRIMER_THROW_UNLESS(planform.IsValid(&why), why);
  CheckNonNegative(initial.forward_speed_mps, "initial.forward_speed_mps");
  PRIMER_THROW_UNLESS(initial.position_m.allFinite() && initial.velocity_extra_mps.allFinite() &&
                          initial.body_rates_radps.allFinite() &&
                          std::isfinite(initial.roll_deg) && std::isfinite(initial.pitch_deg) &&
                          std::isfinite(initial.yaw_deg) && std::isfinite(initial.crank_deg) &&
                          std::isfinite(initial.crank_rate_radps),
                      "PlantParameters: initial conditions must be finite");
  for (const double v : initial.aero_state) {
    PRIMER_THROW_UNLESS(std::isfinite(v), "PlantParameters: initial.aero_state must be finite");
  }
}

std::string_view ToString(CrankMode mode) {
  return mode == CrankMode::kRegulated ? "regulated" : "unregulated";
}

CrankMode CrankModeFromString(std::string_view text) {
  if (text == "regulated") return CrankMode::kRegulated;
  if (text == "unregulated") return CrankMode::kUnregulated;
  PRIMER_THROW("crank mode '", text, "' is unknown (valid: regulated, unregulated)");
}

std::string_view ToString(StandKind kind) {
  return kind == StandKind::kFree ? "free" : "wind_tunnel";
}

StandKind StandKindFromString(std::string_view text) {
  if (text == "free") return StandKind::kFree;
  if (text == "wind_tunnel") return StandKind::kWindTunnel;
  PRIMER_THROW("stand '", text, "' is not one of: free, wind_tunnel");
}

std::array<bool, 3> FreeRotationsFromString(std::string_view text) {
  std::array<bool, 3> free = {false, false, false};
  if (text == "none") return free;
  const char* names[3] = {"roll", "pitch", "yaw"};
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    const std::string_view name =
        text.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    int k = -1;
    for (int i = 0; i < 3; ++i) {
      if (name == names[i]) k = i;
    }
    PRIMER_THROW_UNLESS(k >= 0, "free rotation '", name, "' in '", text,
                        "' is not one of: roll, pitch, yaw (or 'none' alone)");
    PRIMER_THROW_UNLESS(!free[k], "free rotation '", name, "' is listed twice in '", text, "'");
    free[k] = true;
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return free;
}

std::string FreeRotationsToString(const std::array<bool, 3>& free_rotations) {
  const char* names[3] = {"roll", "pitch", "yaw"};
  std::string out;
  for (int i = 0; i < 3; ++i) {
    if (!free_rotations[i]) continue;
    if (!out.empty()) out += ',';
    out += names[i];
  }
  return out.empty() ? "none" : out;
}

std::string TestStand::Describe() const {
  if (kind == StandKind::kFree) return "free";
  return "wind_tunnel at " + Str(freestream_speed_mps) +
         " m/s, free rotations: " + FreeRotationsToString(free_rotations);
}

bool TestStand::IsValid(std::string* why) const {
  if (!(std::isfinite(freestream_speed_mps) && freestream_speed_mps >= 0.0)) {
    if (why != nullptr) {
      *why = "TestStand: freestream_speed_mps = " + Str(freestream_speed_mps) +
             ", must be finite and >= 0";
    }
    return false;
  }
  return true;
}

void ApplyStand(const TestStand& stand, Eigen::Ref<VectorX> x) {
  for (int i = 0; i < 6; ++i) {
    if (stand.Holds(i)) x[i < 3 ? StateLayout::kVelocity + i : StateLayout::kBodyRate + i - 3] = 0.0;
  }
}

bool StateRespectsStand(const TestStand& stand, const Eigen::Ref<const VectorX>& x) {
  for (int i = 0; i < 6; ++i) {
    const int index = i < 3 ? StateLayout::kVelocity + i : StateLayout::kBodyRate + i - 3;
    if (stand.Holds(i) && x[index] != 0.0) return false;
  }
  return true;
}

bool PlantOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& field, double value, const std::string& rule) {
    if (why != nullptr) *why = "PlantOptions: " + field + " = " + Str(value) + ", must be " + rule;
    return false;
  };
  if (!(std::isfinite(time_step_s) && time_step_s > 0.0 && time_step_s <= 1e-2)) {
    return fail("time_step_s", time_step_s, "in (0, 0.01]");
  }
  if (decimation < 1) return fail("decimation", decimation, ">= 1");
  if (!(std::isfinite(controller_period_s) && controller_period_s >= time_step_s)) {
    return fail("controller_period_s", controller_period_s,
                ">= time_step_s (" + Str(time_step_s) + ")");
  }
  if (!(std::isfinite(max_speed_mps) && max_speed_mps > 0.0)) {
    return fail("max_speed_mps", max_speed_mps, "> 0");
  }
  if (!(std::isfinite(max_rate_radps) && max_rate_radps > 0.0)) {
    return fail("max_rate_radps", max_rate_radps, "> 0");
  }
  std::string inner;
  if (!stand.IsValid(&inner)) {
    if (why != nullptr) *why = "PlantOptions: stand." + inner.substr(inner.find(": ") + 2);
    return false;
  }
  return true;
}

PlantModel::PlantModel(PlantParameters parameters)
    : parameters_((parameters.Validate(), std::move(parameters))),
      linkage_(parameters_.mechanism),
      aero_(parameters_.planform, parameters_.aero) {
  const linkage::Mechanism& mech = linkage_.mechanism();
  std::vector<std::string> sites = parameters_.primer_sites;
  if (sites.empty()) {
    for (const linkage::Parameter& p : mech.parameters) {
      if (p.has_primer()) sites.push_back(p.name);
    }
  }
  PRIMER_THROW_UNLESS(static_cast<int>(sites.size()) <= kMaxPrimerSites, "PlantModel: ",
                      sites.size(), " primer sites, at most ", kMaxPrimerSites, " supported");
  const char* fixed[] = {"P5x", "P5y", "L3a", "L3c", "alpha3", "L7a"};
  for (const std::string& name : sites) {
    const int index = linkage_.ParameterIndex(name);  // throws listing the known names
    const linkage::Parameter& p = mech.parameters[index];
    PRIMER_THROW_UNLESS(p.has_primer(), "PlantModel: primer site '", name,
                        "' has no primer range in mechanism '", mech.name, "'");
    for (const char* f : fixed) {
      PRIMER_THROW_UNLESS(name != f, "PlantModel: primer site '", name,
                          "' changes segment geometry the plant holds fixed");
    }
    PRIMER_THROW_UNLESS(std::find(site_names_.begin(), site_names_.end(), name) ==
                            site_names_.end(),
                        "PlantModel: primer site '", name, "' listed twice");
    site_parameter_.push_back(index);
    site_names_.push_back(name);
    site_min_.push_back(*p.primer_min);
    site_max_.push_back(*p.primer_max);
  }
  layout_.num_sites = static_cast<int>(sites.size());
  layout_.aero = StateLayout::kPrimers + 2 * layout_.num_sites;
  layout_.nx = layout_.aero + aero_.num_states();
  layout_.nu = 2 * layout_.num_sites;
  shoulder_angle_ = linkage_.AngleIndex("shoulder");
  distal_angle_ = linkage_.AngleIndex("distal");
  total_mass_ = parameters_.body.mass_kg +
                2.0 * (parameters_.humerus.mass_kg + parameters_.radius.mass_kg);
  // §3 geometry; linkage x = body y, linkage y = body z.
  const double l3a = Parameter(linkage_, "L3a"), l3c = Parameter(linkage_, "L3c");
  const double alpha3 = Parameter(linkage_, "alpha3"), l7a = Parameter(linkage_, "L7a");
  shoulder_B_ = Vector3d(parameters_.shoulder_offset_x_m, Parameter(linkage_, "P5x"),
                         Parameter(linkage_, "P5y"));
  elbow_H_ = Vector3d(0.0, l3a + l3c * std::sin(alpha3), l3c * std::cos(alpha3));
  humerus_com_H_ = Vector3d(0.0, 0.5 * l3a + l3c * std::sin(alpha3), l3c * std::cos(alpha3));
  radius_com_R_ = Vector3d(0.0, 0.5 * l7a, 0.0);
  humerus_strip_root_H_ = Vector3d(0.0, l3c * std::sin(alpha3), l3c * std::cos(alpha3));
  if (mech.ParameterIndex("Ltip") >= 0) tip_length_ = Parameter(linkage_, "Ltip");
  const std::size_t n_aero = parameters_.initial.aero_state.size();
  PRIMER_THROW_UNLESS(n_aero == 0 || static_cast<int>(n_aero) == aero_.num_states(),
                      "PlantModel: initial.aero_state has ", n_aero, " values, must have ",
                      aero_.num_states(), " (3 per lifting-line station) or none");
}

VectorX PlantModel::InitialState(const InitialConditions& initial) const {
  VectorX x = VectorX::Zero(nx());
  x.segment<3>(StateLayout::kPosition) = initial.position_m;
  x.segment<4>(StateLayout::kAttitude) =
      QuaternionFromAttitude(DegreesToRadians(initial.roll_deg),
                             DegreesToRadians(initial.pitch_deg), DegreesToRadians(initial.yaw_deg));
  x.segment<3>(StateLayout::kVelocity) =
      Vector3d(initial.forward_speed_mps, 0.0, 0.0) + initial.velocity_extra_mps;
  x.segment<3>(StateLayout::kBodyRate) = initial.body_rates_radps;
  x[StateLayout::kCrank] = DegreesToRadians(initial.crank_deg);
  x[StateLayout::kCrankRate] = initial.crank_rate_radps >= 0.0
                                   ? initial.crank_rate_radps
                                   : 2.0 * kPi * parameters_.flapping_frequency_hz;
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < num_sites(); ++k) x[layout_.PrimerIndex(side, k)] = site_nominal(k);
  }
  if (!initial.aero_state.empty()) {
    PRIMER_THROW_UNLESS(static_cast<int>(initial.aero_state.size()) == aero_.num_states(),
                        "PlantModel: initial.aero_state has ", initial.aero_state.size(),
                        " values, must have ", aero_.num_states(), " (3 per lifting-line station)");
    for (int i = 0; i < aero_.num_states(); ++i) x[layout_.aero + i] = initial.aero_state[i];
  }
  return x;
}

VectorX PlantModel::NominalCommands() const {
  VectorX u(nu());
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < num_sites(); ++k) u[side * num_sites() + k] = site_nominal(k);
  }
  return u;
}

Vector4d QuaternionFromAttitude(double roll, double pitch, double yaw) {
  // q = qz(yaw) ⊗ qy(-pitch) ⊗ qx(roll).
  const double cr = std::cos(0.5 * roll), sr = std::sin(0.5 * roll);
  const double cp = std::cos(-0.5 * pitch), sp = std::sin(-0.5 * pitch);
  const double cy = std::cos(0.5 * yaw), sy = std::sin(0.5 * yaw);
  return Vector4d(cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr,
                  cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr);
}

Vector3d AttitudeFromQuaternion(const Vector4d& q) {
  const Matrix3d r = RotationFromQuaternion(q);
  // R = Rz(ψ) Ry(θ) Rx(φ) with θ = -pitch.
  const double theta = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  const double roll = std::atan2(r(2, 1), r(2, 2));
  const double yaw = std::atan2(r(1, 0), r(0, 0));
  return Vector3d(roll, -theta, yaw);
}

}  // namespace primer::plant
