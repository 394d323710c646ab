#include "sensitivity/sensitivity.h"

#include "plant/plant_dynamics.h"
#include "plant/trim.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>
#include <utility>

#include <ceres/jet.h>

#include "aero/aero_model.h"
#include "aero/quasi_steady.h"
#include "common/error.h"
#include "common/units.h"

namespace primer::sensitivity {
namespace {

// Forward-mode derivatives with respect to (θ5, θ6, θ̇5, θ̇6).
constexpr int kNumJointVariables = 4;
using Jet4 = ceres::Jet<double, kNumJointVariables>;

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Rx(θ) v given cos θ, sin θ (the plant's segment rotation about body x).
template <typename T>
Vector3<T> Rot(const T& c, const T& s, const Vector3d& v) {
  return Vector3<T>(T(v[0]), c * v[1] - s * v[2], s * v[1] + c * v[2]);
}
// x̂ × v: the derivative of Rx(θ) v with respect to θ.
template <typename T>
Vector3<T> Perp(const Vector3<T>& v) {
  return Vector3<T>(T(0.0), -v[2], v[1]);
}
// The plant's scalar-generic vector helpers (plant_dynamics.h).
using plant::internal::Cross;
using plant::internal::Dot;

// The strip force of the screening (file comment, "Lift law"): aero::QuasiSteadyStripForce
// with the lift coefficient of the plant's circulation demand law in steady flow where the
// plant's lift is unsteady. For the fit demand (the default) and for a quasi-steady plant this
// is QuasiSteadyStripForce operation for operation (the same roundoff).
template <typename T>
Vector3<T> ScreeningStripForce(const aero::AeroOptions& o, double area_m2, const Vector3<T>& v_S) {
  using std::sin;
  const aero::StripFlow<T> flow = aero::ClassifyStripFlow(v_S, o.regularization_speed_mps);
  T cl(0.0), cd(0.0);
  aero::QuasiSteadyCoefficients(o.quasi_steady_model, flow.fit_alpha, &cl, &cd);
  if (o.unsteady_lift) {
    switch (o.circulation_demand) {
      case aero::CirculationDemand::kQuasiSteadyLift:
        break;
      case aero::CirculationDemand::kNormalVelocity:
        cl = o.lift_slope_per_rad * sin(flow.fit_alpha);
        break;
      case aero::CirculationDemand::kLinearLiftSlope:
        cl = o.lift_slope_per_rad * flow.fit_alpha;
        break;
    }
  }
  cl *= flow.lift_sign;
  const T k = (0.5 * o.air_density_kgpm3 * area_m2) * flow.speed;
  return Vector3<T>(k * (-cl * v_S[2] - cd * v_S[0]), T(0.0), k * (cl * v_S[0] - cd * v_S[2]));
}

// One wing's quasi-steady aerodynamics at one instant, body held (ω = 0, air at rest):
// wrench (lift, thrust, side; roll, pitch, yaw) and the generalized forces on (θ5, θ6).
// sigma = +1 left, -1 right (body y mirrored). Same geometry and frames as
// plant/plant_dynamics.h.
template <typename T>
void WingAero(const plant::PlantModel& pm, const ReferenceCondition& ref, double sigma,
              const T th[2], const T thd[2], T wrench[6], T q[2]) {
  using std::cos;
  using std::sin;
  const aero::AeroModel& am = pm.aero();
  const aero::AeroOptions& o = am.options();
  const Vector3d& s0 = pm.shoulder_B();
  const T cs[2] = {cos(th[0]), cos(th[1])};
  const T sn[2] = {sin(th[0]), sin(th[1])};
  const Vector3<T> w1e = Rot(cs[0], sn[0], pm.elbow_H());
  Vector3<T> f_sum = Vector3<T>::Zero(), m_sum = Vector3<T>::Zero();
  q[0] = T(0.0);
  q[1] = T(0.0);
  for (const aero::Strip& st : am.wing_strips()) {
    const int seg = st.segment == aero::Segment::kProximal ? 0 : 1;
    // As the plant (plant_dynamics.h): humerus strips at the L3c offset of the segment.
    const Vector3d& root = pm.humerus_strip_root_H();
    const Vector3d l = seg == 0 ? Vector3d(st.p_SQ_S[0], st.p_SQ_S[1] + root[1], root[2])
                                : Vector3d(st.p_SQ_S[0], st.p_SQ_S[1], 0.0);
    const Vector3<T> w2 = Rot(cs[seg], sn[seg], l);
    Vector3<T> p = s0.cast<T>() + w2;
    Vector3<T> d5, d6;
    if (seg == 0) {
      d5 = Perp(w2);
      d6.setZero();
    } else {
      p += w1e;
      d5 = Perp(w1e);
      d6 = Perp(w2);
    }
    Vector3<T> v_rel = d5 * thd[0] + d6 * thd[1];
    p[1] *= sigma;
    d5[1] *= sigma;
    d6[1] *= sigma;
    v_rel[1] *= sigma;
    const Vector3<T> v_B = ref.v_B_mps.cast<T>() + v_rel;
    // R_BS = M Rx(θ): v_S = R_BSᵀ v_B.
    const T& c = cs[seg];
    const T& s = sn[seg];
    const Vector3<T> v_S(v_B[0], sigma * c * v_B[1] + s * v_B[2], -sigma * s * v_B[1] + c * v_B[2]);
    const Vector3<T> f_S = ScreeningStripForce<T>(o, st.area_m2, v_S);
    const Vector3<T> f_B(f_S[0], sigma * (c * f_S[1] - s * f_S[2]), s * f_S[1] + c * f_S[2]);
    // Reversed flow: the force acts at the other quarter chord (aero/quasi_steady.h StripFlow).
    if (aero::IsReversedFlow(v_S)) {
      p[0] -= 0.5 * st.chord_m;
    }
    f_sum += f_B;
    m_sum += Cross(p, f_B);
    q[0] += Dot(d5, f_B);
    q[1] += Dot(d6, f_B);
  }
  const Matrix3d& R = ref.R_WB;
  for (int k = 0; k < 3; ++k) {
    const T f_W = R(k, 0) * f_sum[0] + R(k, 1) * f_sum[1] + R(k, 2) * f_sum[2];
    // World x = thrust, y = side, z = lift.
    wrench[k == 0 ? kThrust : (k == 1 ? kSideForce : kLift)] = f_W;
    wrench[kRoll + k] = m_sum[k];
  }
}

// Generalized forces of gravity and of the segments' inertia on (θ5, θ6) (d'Alembert), body
// held: Q_j = Σ_i m_i (g_B - a_i)·∂r_i/∂θ_j - I_xx,i θ̈_i δ_ij.
void InertiaGravityLoad(const plant::PlantModel& pm, const ReferenceCondition& ref,
                        double sigma, const double th[2], const double thd[2],
                        const double thdd[2], double q[2]) {
  const plant::PlantParameters& par = pm.parameters();
  const double c5 = std::cos(th[0]), s5 = std::sin(th[0]);
  const double c6 = std::cos(th[1]), s6 = std::sin(th[1]);
  auto mirror = [sigma](Vector3d v) {
    v[1] *= sigma;
    return v;
  };
  const Vector3d& g = ref.g_B_mps2;
  // Humerus.
  {
    const Vector3d w1 = Rot(c5, s5, pm.humerus_com_H());
    Vector3d d5 = Perp(w1);
    Vector3d a = d5 * thdd[0] - w1 * (thd[0] * thd[0]);
    a[0] = 0.0;
    d5 = mirror(d5);
    a = mirror(a);
    q[0] += par.humerus.mass_kg * (g - a).dot(d5) - par.humerus.inertia_kgm2[0] * thdd[0];
  }
  // Radius.
  {
    const Vector3d w1 = Rot(c5, s5, pm.elbow_H());
    const Vector3d w2 = Rot(c6, s6, pm.radius_com_R());
    Vector3d d5 = Perp(w1), d6 = Perp(w2);
    Vector3d a = d5 * thdd[0] + d6 * thdd[1] - w1 * (thd[0] * thd[0]) - w2 * (thd[1] * thd[1]);
    a[0] = 0.0;
    d5 = mirror(d5);
    d6 = mirror(d6);
    a = mirror(a);
    const double m = par.radius.mass_kg;
    q[0] += m * (g - a).dot(d5);
    q[1] += m * (g - a).dot(d6) - par.radius.inertia_kgm2[0] * thdd[1];
  }
}

double SideSign(Side side) { return side == Side::kLeft ? 1.0 : -1.0; }
int SideIndex(Side side) { return side == Side::kLeft ? 0 : 1; }

std::string ValidNames(const linkage::Linkage& linkage) {
  std::string names;
  for (const linkage::Parameter& p : linkage.mechanism().parameters) {
    names += (names.empty() ? "" : ", ") + p.name;
  }
  return names;
}


constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaNv = std::numeric_limits<double>::quiet_NaN();

// Joint points of one body: point indices that some joint pins.
std::vector<int> JointPoints(const linkage::Mechanism& m, int body) {
  std::vector<int> out;
  for (const linkage::JointDefinition& j : m.joints) {
    for (const linkage::PointReference& r : {j.a, j.b}) {
      if (r.body == body && std::find(out.begin(), out.end(), r.point) == out.end()) {
        out.push_back(r.point);
      }
    }
  }
  return out;
}

const linkage::PointDefinition& PointOf(const linkage::Mechanism& m,
                                        const linkage::PointReference& r) {
  return r.body == 0 ? m.ground[r.point] : m.links[r.body - 1].points[r.point];
}

bool Reads(const linkage::PointDefinition& d, int parameter) {
  for (const linkage::Expression* e : {&d.x, &d.y}) {
    const std::vector<int>& dep = e->dependencies();
    if (std::binary_search(dep.begin(), dep.end(), parameter)) return true;
  }
  return false;
}

Vector2d Local(const linkage::PointDefinition& d, const Eigen::Ref<const VectorX>& p) {
  return Vector2d(d.x.Evaluate(p), d.y.Evaluate(p));
}

// Closure margins accumulated sample by sample (see ClosureMargins).
class ClosureAccumulator {
 public:
  ClosureAccumulator(const SensitivityModel& model, const Eigen::Ref<const VectorX>& p)
      : model_(model) {
    const auto& dyads = model.dyads();
    r1_.resize(dyads.size());
    r2_.resize(dyads.size());
    for (std::size_t d = 0; d < dyads.size(); ++d) {
      r1_[d] = (Local(*dyads[d].aj, p) - Local(*dyads[d].a1, p)).norm();
      r2_[d] = (Local(*dyads[d].bj, p) - Local(*dyads[d].b2, p)).norm();
    }
    out_.margin = kInf;
    out_.dyad_margin.assign(dyads.size(), kInf);
    out_.dyad_min_transmission_deg.assign(dyads.size(), kInf);
  }

  // After a Solve at crank angle phi that returned t.
  void Add(const linkage::LinkageWorkspace& ws, Termination t, double phi) {
    const auto& dyads = model_.dyads();
    const int failed = t == Termination::kConverged ? -1 : ws.failed_group();
    if (t != Termination::kConverged) {
      ++out_.samples_failed;
      bool failed_in_dyad = false;
      for (const DyadGeometry& d : dyads) failed_in_dyad |= d.group == failed;
      if (!failed_in_dyad) {
        // A Newton group (or a residual check) failed: no discriminant to give.
        out_.margin = -kInf;
        return;
      }
    }
    for (std::size_t d = 0; d < dyads.size(); ++d) {
      const DyadGeometry& g = dyads[d];
      if (failed >= 0 && g.group > failed) break;
      const Vector2d k1 = ws.PointPosition(g.k1_body, g.k1_point);
      const Vector2d k2 = ws.PointPosition(g.k2_body, g.k2_point);
      const double dd = (k2 - k1).squaredNorm();
      const double a = r1_[d] + r2_[d], b = r1_[d] - r2_[d];
      // A zero-length (or non-finite) link cannot close: -1, not a division by zero.
      const double den = 4.0 * r1_[d] * r1_[d] * r2_[d] * r2_[d];
      double c = den > 0.0 ? (a * a - dd) * (dd - b * b) / den : -1.0;
      if (!std::isfinite(c)) c = -1.0;
      if (c < out_.dyad_margin[d]) out_.dyad_margin[d] = c;
      if (c < out_.margin) {
        out_.margin = c;
        out_.worst_dyad = static_cast<int>(d);
        out_.worst_crank_rad = phi;
      }
      if (g.group != failed) {
        out_.dyad_min_transmission_deg[d] =
            std::min(out_.dyad_min_transmission_deg[d], ws.transmission_deg(g.dyad));
      }
    }
  }

  ClosureMargins Finish() {
    for (double& t : out_.dyad_min_transmission_deg) {
      if (!std::isfinite(t)) t = 0.0;
    }
    return std::move(out_);
  }

 private:
  const SensitivityModel& model_;
  std::vector<double> r1_, r2_;
  ClosureMargins out_;
};

// One wing's cycle at p: wrench, and the primer load of parameter pk (>= 0) per sample.
WingCycle WingCycleImpl(const SensitivityModel& model, Side side,
                        const Eigen::Ref<const VectorX>& p, int num_samples, int pk,
                        linkage::LinkageWorkspace* lw) {
  const linkage::Linkage& L = model.linkage();
  const ReferenceCondition& ref = model.reference();
  const double omega = 2.0 * kPi * ref.frequency_hz;
  const int i5 = model.plant().shoulder_angle(), i6 = model.plant().distal_angle();
  const double sigma = SideSign(side);
  WingCycle out;
  if (pk >= 0) out.load.resize(num_samples);
  for (int i = 0; i < num_samples; ++i) {
    const double phi = ref.start_crank_rad + 2.0 * kPi * i / num_samples;
    const Termination t = linkage::Solve(L, p, phi, omega, 0.0, pk >= 0, lw);
    if (t != Termination::kConverged) {
      out.termination = t;
      out.message = lw->failure();
      return out;
    }
    const double th[2] = {lw->angle(i5), lw->angle(i6)};
    const double thd[2] = {lw->rate(i5), lw->rate(i6)};
    double w[6], q[2];
    WingAero<double>(model.plant(), ref, sigma, th, thd, w, q);
    for (int k = 0; k < 6; ++k) out.wrench[k] += w[k];
    if (pk >= 0) {
      const double thdd[2] = {lw->acceleration(i5), lw->acceleration(i6)};
      InertiaGravityLoad(model.plant(), ref, sigma, th, thd, thdd, q);
      out.load[i] = -(lw->d_angle(i5)[pk] * q[0] + lw->d_angle(i6)[pk] * q[1]);
    }
  }
  out.wrench /= num_samples;
  out.termination = Termination::kConverged;
  return out;
}

std::string Fmt(double v, int digits = 3) {
  std::ostringstream s;
  s.precision(digits);
  s << v;
  return s.str();
}

}  // namespace

std::string_view WrenchComponentName(int component) {
  static constexpr std::string_view kNames[] = {"lift",        "thrust",       "side_force",
                                                "roll_moment", "pitch_moment", "yaw_moment"};
  PRIMER_THROW_UNLESS(component >= 0 && component < 6, "WrenchComponentName: component = ",
                      component, ", must be in [0, 6)");
  return kNames[component];
}

std::string_view ToString(Side side) { return side == Side::kLeft ? "left" : "right"; }

Side SideFromString(std::string_view text) {
  if (text == "left") return Side::kLeft;
  if (text == "right") return Side::kRight;
  PRIMER_THROW("side '", text, "' is not valid; valid: left, right");
}

const std::vector<std::string>& PaperSiteNames() {
  static const std::vector<std::string> kNames = {"L3b", "L5a", "L5b"};
  return kNames;
}

std::vector<PrimerSite> ParseSites(const linkage::Linkage& linkage, std::string_view list,
                                   const std::vector<Side>& sides) {
  PRIMER_THROW_UNLESS(!sides.empty(), "sites: no side given");
  const linkage::Mechanism& mech = linkage.mechanism();
  std::vector<int> parameters;
  if (list == "all") {
    parameters.resize(mech.parameters.size());
    std::iota(parameters.begin(), parameters.end(), 0);
  } else {
    std::vector<std::string> unknown, repeated;
    std::size_t start = 0;
    while (start <= list.size()) {
      std::size_t end = list.find(',', start);
      if (end == std::string_view::npos) end = list.size();
      const std::string name(list.substr(start, end - start));
      const int index = mech.ParameterIndex(name);
      if (index < 0) {
        unknown.push_back(name.empty() ? "(empty)" : name);
      } else if (std::find(parameters.begin(), parameters.end(), index) != parameters.end()) {
        repeated.push_back(name);
      } else {
        parameters.push_back(index);
      }
      start = end + 1;
    }
    std::string bad;
    for (const std::string& n : unknown) bad += (bad.empty() ? "'" : ", '") + n + "'";
    PRIMER_THROW_UNLESS(unknown.empty(), "sites: unknown site name", unknown.size() > 1 ? "s " : " ",
                        bad, " (not parameters of mechanism '", mech.name,
                        "'); valid sites: all, or a comma-separated list of: ",
                        ValidNames(linkage));
    std::string rep;
    for (const std::string& n : repeated) rep += (rep.empty() ? "'" : ", '") + n + "'";
    PRIMER_THROW_UNLESS(repeated.empty(), "sites: site ", rep, " listed more than once");
  }
  std::vector<PrimerSite> sites;
  for (Side side : sides) {
    for (int p : parameters) sites.push_back({p, side});
  }
  return sites;
}


double SmoothPeak(const Eigen::Ref<const VectorX>& x, double sharpness, VectorX* gradient) {
  PRIMER_THROW_UNLESS(x.size() > 0, "SmoothPeak: no values");
  PRIMER_THROW_UNLESS(sharpness > 0 && std::isfinite(sharpness), "SmoothPeak: sharpness = ",
                      sharpness, ", must be > 0");
  const double n = static_cast<double>(x.size());
  const double rms = std::sqrt(x.squaredNorm() / n);
  if (gradient != nullptr) gradient->setZero(x.size());
  if (!(rms > 0.0)) return 0.0;
  const double rho = sharpness / rms;
  const double m = x.cwiseAbs().maxCoeff();
  // S = Σ e^{ρ(x-m)} + e^{ρ(-x-m)}; F̂ = m + ln(S)/ρ.
  double sum = 0.0, weighted = 0.0;
  for (int i = 0; i < x.size(); ++i) {
    const double ep = std::exp(rho * (x[i] - m)), em = std::exp(rho * (-x[i] - m));
    sum += ep + em;
    weighted += x[i] * (ep - em);
  }
  const double peak = m + std::log(sum) / rho;
  if (gradient != nullptr) {
    // ∂F̂/∂x_i = (w⁺_i - w⁻_i) + ∂F̂/∂ρ · ∂ρ/∂x_i, ∂F̂/∂ρ = (ȳ - F̂)/ρ with ȳ the softmax mean
    // of (x, -x), ∂ρ/∂x_i = -ρ x_i / (N rms²).
    const double ybar = weighted / sum;
    const double c = -(ybar - peak) / (n * rms * rms);
    for (int i = 0; i < x.size(); ++i) {
      const double ep = std::exp(rho * (x[i] - m)), em = std::exp(rho * (-x[i] - m));
      (*gradient)[i] = (ep - em) / sum + c * x[i];
    }
  }
  return peak;
}

std::string_view ToString(SiteClass c) {
  switch (c) {
    case SiteClass::kRodLength: return "rod length";
    case SiteClass::kPinSlider: return "pin slider";
    case SiteClass::kGroundPivot: return "ground pivot";
    case SiteClass::kCrankRadius: return "crank radius";
    case SiteClass::kPlantGeometry: return "plant geometry";
    case SiteClass::kNotAJoint: return "not a joint";
  }
  return "?";
}

const ActuatorClass& SensitivityOptions::DefaultActuator() {
  static const ActuatorClass kServo = LoadActuator("micro_servo");
  return kServo;
}

SensitivityOptions SensitivityOptions::Optimizer() {
  SensitivityOptions o;
  o.num_samples = 60;
  o.stroke_samples = 36;
  o.large_signal_samples = 20;
  o.large_signal_points = 5;
  o.large_signal_at_correction = true;
  o.large_signal_force = false;
  o.verdicts = false;
  o.keep_series = false;
  return o;
}

bool SensitivityOptions::IsValid(std::string* why) const {
  std::ostringstream m;
  m << "SensitivityOptions: ";
  if (num_samples < 16) {
    m << "num_samples = " << num_samples << ", must be >= 16";
  } else if (!(std::isfinite(default_stroke_m) && default_stroke_m > 0)) {
    m << "default_stroke_m = " << default_stroke_m << ", must be > 0";
  } else if (!(std::isfinite(default_stroke_rad) && default_stroke_rad > 0)) {
    m << "default_stroke_rad = " << default_stroke_rad << ", must be > 0";
  } else if (!(std::isfinite(roll_rate_to_stop_radps) && roll_rate_to_stop_radps > 0)) {
    m << "roll_rate_to_stop_radps = " << roll_rate_to_stop_radps << ", must be > 0";
  } else if (!(std::isfinite(requirement_nm) && requirement_nm >= 0)) {
    m << "requirement_nm = " << requirement_nm << ", must be >= 0 (0: from the roll inertia)";
  } else if (!(std::isfinite(peak_sharpness) && peak_sharpness > 0)) {
    m << "peak_sharpness = " << peak_sharpness << ", must be > 0";
  } else if (!(std::isfinite(linearity_tolerance) && linearity_tolerance > 0)) {
    m << "linearity_tolerance = " << linearity_tolerance << ", must be > 0";
  } else if (!(stiffness_tolerance > 0 && stiffness_tolerance <= 1)) {
    m << "stiffness_tolerance = " << stiffness_tolerance << ", must be in (0, 1]";
  } else if (stroke_samples != 0 && stroke_samples < 16) {
    m << "stroke_samples = " << stroke_samples << ", must be 0 (num_samples) or >= 16";
  } else if (large_signal_samples != 0 && large_signal_samples < 16) {
    m << "large_signal_samples = " << large_signal_samples
      << ", must be 0 (stroke_samples) or >= 16";
  } else if (large_signal_points == 1 || large_signal_points < 0 || large_signal_points > 1000) {
    m << "large_signal_points = " << large_signal_points << ", must be 0 or in [2, 1000]";
  } else if (!(actuator.rated_force_n > 0 && actuator.max_speed_mps > 0 &&
               actuator.efficiency > 0 && actuator.stroke_m > 0)) {
    m << "actuator = '" << actuator.name << "', must have rated force, speed, efficiency and "
      << "stroke > 0 (load it with LoadActuator)";
  } else {
    return true;
  }
  if (why != nullptr) *why = m.str();
  return false;
}

HeldFlight HeldFlight::FromPlant(const plant::PlantModel& plant) {
  const plant::InitialConditions& ic = plant.parameters().initial;
  HeldFlight h;
  h.speed_mps = ic.forward_speed_mps;
  h.flight_path_rad = 0.0;
  h.pitch_rad = DegreesToRadians(ic.pitch_deg);
  return h;
}

HeldFlight HeldFlight::FromTrim(const plant::TrimSummary& trim) {
  PRIMER_THROW_UNLESS(trim.IsUsable(), "HeldFlight::FromTrim: the trim is not usable (",
                      trim.BriefReport(), ")");
  HeldFlight h;
  h.label = "trimmed orbit's cycle-mean flight condition, body held";
  h.speed_mps = trim.mean_speed_mps;
  h.flight_path_rad = DegreesToRadians(trim.flight_path_deg);
  h.pitch_rad = DegreesToRadians(trim.mean_pitch_deg);
  return h;
}

SensitivityModel::SensitivityModel(const plant::PlantModel& plant)
    : SensitivityModel(plant, HeldFlight::FromPlant(plant)) {}

SensitivityModel::SensitivityModel(const plant::PlantModel& plant, const HeldFlight& held)
    : plant_(plant) {
  const plant::PlantParameters& par = plant.parameters();
  const plant::InitialConditions& ic = par.initial;
  PRIMER_THROW_UNLESS(std::isfinite(held.speed_mps) && std::isfinite(held.pitch_rad) &&
                          std::isfinite(held.flight_path_rad) && std::isfinite(ic.crank_deg),
                      "SensitivityModel: the held flight condition (speed ", held.speed_mps,
                      " m/s, flight path ", held.flight_path_rad, " rad, pitch ", held.pitch_rad,
                      " rad) or the plant's initial crank angle is not finite");
  reference_.label = held.label;
  reference_.forward_speed_mps = held.speed_mps * std::cos(held.flight_path_rad);
  reference_.climb_speed_mps = held.speed_mps * std::sin(held.flight_path_rad);
  reference_.pitch_rad = held.pitch_rad;
  reference_.frequency_hz = par.flapping_frequency_hz;
  {
    const aero::AeroOptions& ao = plant.aero().options();
    const bool fit = !ao.unsteady_lift ||
                     ao.circulation_demand == aero::CirculationDemand::kQuasiSteadyLift;
    reference_.lift_law =
        !ao.unsteady_lift
            ? "quasi-steady lift CL(alpha) of the " +
                  std::string(aero::ToString(ao.quasi_steady_model)) + " fit (the plant's own)"
        : fit ? "the steady limit of the plant's circulation demand 'quasi_steady_lift': CL(alpha) "
                "of the " + std::string(aero::ToString(ao.quasi_steady_model)) + " fit"
              : "the steady limit of the plant's circulation demand '" +
                    std::string(aero::ToString(ao.circulation_demand)) + "': CL = a0 " +
                    (ao.circulation_demand == aero::CirculationDemand::kNormalVelocity
                         ? "sin(alpha)"
                         : "alpha") +
                    ", a0 = " + Fmt(ao.lift_slope_per_rad, 4) + "/rad";
  }
  reference_.start_crank_rad = DegreesToRadians(ic.crank_deg);
  reference_.R_WB =
      plant::RotationFromQuaternion(plant::QuaternionFromAttitude(0.0, reference_.pitch_rad, 0.0));
  reference_.v_B_mps = reference_.R_WB.transpose() *
                       Vector3d(reference_.forward_speed_mps, 0.0, reference_.climb_speed_mps);
  reference_.g_B_mps2 = reference_.R_WB.transpose() * Vector3d(0.0, 0.0, -par.gravity_mps2);
  const linkage::Mechanism& mech = plant.linkage().mechanism();
  const int distal = mech.LinkIndex("distal");
  PRIMER_THROW_UNLESS(distal >= 0, "SensitivityModel: mechanism '", mech.name,
                      "' has no link with the angle 'distal'");
  distal_link_ = mech.links[distal].name;
  bool has_elbow = false;
  for (const linkage::PointDefinition& p : mech.links[distal].points) has_elbow |= p.name == "elbow";
  PRIMER_THROW_UNLESS(has_elbow, "SensitivityModel: link '", distal_link_,
                      "' (distal) has no point named 'elbow' (needed for the wingtip path)");
  const int np = static_cast<int>(mech.parameters.size());
  plant_geometry_.assign(np, false);
  for (const char* name : {"P5x", "P5y", "L3a", "L3c", "alpha3", "L7a"}) {
    const int i = mech.ParameterIndex(name);
    if (i >= 0) plant_geometry_[i] = true;
  }
  // Site classes (file comment): plant geometry, ground pivot, crank radius, rod length, pin
  // slider, in that order of precedence; only joint points count.
  site_class_.assign(np, SiteClass::kNotAJoint);
  const int crank_body = mech.input_link + 1;
  for (int k = 0; k < np; ++k) {
    if (plant_geometry_[k]) {
      site_class_[k] = SiteClass::kPlantGeometry;
      continue;
    }
    bool ground = false, crank = false, rod = false, pin = false;
    const int num_bodies = static_cast<int>(mech.links.size()) + 1;
    for (int b = 0; b < num_bodies; ++b) {
      const std::vector<int> joints = JointPoints(mech, b);
      for (int pt : joints) {
        if (!Reads(PointOf(mech, {b, pt}), k)) continue;
        if (b == 0) {
          ground = true;
        } else if (b == crank_body) {
          crank = true;
        } else if (joints.size() <= 2) {
          rod = true;
        } else {
          pin = true;
        }
      }
    }
    site_class_[k] = ground  ? SiteClass::kGroundPivot
                     : crank ? SiteClass::kCrankRadius
                     : rod   ? SiteClass::kRodLength
                     : pin   ? SiteClass::kPinSlider
                             : SiteClass::kNotAJoint;
  }
  // Dyads: for each dyad group, its known joints K1 (on A), K2 (on B) and the points of A, B.
  const linkage::Linkage& L = plant.linkage();
  for (int d = 0; d < L.num_dyads(); ++d) {
    DyadGeometry g;
    g.name = L.dyad_name(d);
    g.dyad = d;
    for (std::size_t gi = 0; gi < L.groups().size(); ++gi) {
      if (L.groups()[gi].kind == linkage::SolveGroup::Kind::kDyad && L.groups()[gi].name == g.name) {
        g.group = static_cast<int>(gi);
      }
    }
    PRIMER_DEMAND(g.group >= 0);
    const linkage::SolveGroup& grp = L.groups()[g.group];
    PRIMER_DEMAND(grp.links.size() == 2 && grp.joints.size() == 3);
    const int A = grp.links[0] + 1, B = grp.links[1] + 1;
    for (int ji : grp.joints) {
      linkage::PointReference a = mech.joints[ji].a, b = mech.joints[ji].b;
      const bool has_a = a.body == A || b.body == A, has_b = a.body == B || b.body == B;
      if (has_a && has_b) {
        if (a.body != A) std::swap(a, b);
        g.aj = &PointOf(mech, a);
        g.bj = &PointOf(mech, b);
      } else if (has_a) {
        if (a.body != A) std::swap(a, b);
        g.a1 = &PointOf(mech, a);
        g.k1_body = mech.BodyName(b.body);
        g.k1_point = PointOf(mech, b).name;
      } else {
        if (a.body != B) std::swap(a, b);
        g.b2 = &PointOf(mech, a);
        g.k2_body = mech.BodyName(b.body);
        g.k2_point = PointOf(mech, b).name;
      }
    }
    PRIMER_DEMAND(g.aj && g.bj && g.a1 && g.b2);
    dyads_.push_back(std::move(g));
  }
}

double SensitivityModel::StrokeAvailable(int parameter, double p,
                                         const SensitivityOptions& options) const {
  const linkage::Parameter& par = linkage().mechanism().parameters.at(parameter);
  if (par.has_primer()) return std::max(0.0, std::max(*par.primer_max - p, p - *par.primer_min));
  // No primer range: the actuator's own stroke limits a length site (the re-solved cycles at
  // p0 ± s_k check that the linkage still closes); an angle site has no actuator stroke.
  return par.dimension == linkage::Dimension::kAngle ? kInf : options.actuator.stroke_m;
}

std::pair<double, double> SensitivityModel::Range(int parameter,
                                                  const SensitivityOptions& options) const {
  const linkage::Parameter& par = linkage().mechanism().parameters.at(parameter);
  if (par.has_primer()) return {*par.primer_min, *par.primer_max};
  const double s = par.dimension == linkage::Dimension::kAngle ? options.default_stroke_rad
                                                               : options.default_stroke_m;
  return {par.value - s, par.value + s};
}

bool SensitivityModel::ChangesPlantGeometry(int parameter) const {
  return plant_geometry_.at(parameter);
}

WingCycle EvaluateWingCycle(const SensitivityModel& model, Side side,
                            const Eigen::Ref<const VectorX>& p, int num_samples,
                            int load_parameter) {
  const linkage::Linkage& L = model.linkage();
  PRIMER_THROW_UNLESS(p.size() == L.num_parameters(), "EvaluateWingCycle: p has size ",
                      p.size(), ", must be ", L.num_parameters());
  PRIMER_THROW_UNLESS(num_samples >= 2, "EvaluateWingCycle: num_samples = ", num_samples,
                      ", must be >= 2");
  PRIMER_THROW_UNLESS(load_parameter < L.num_parameters(),
                      "EvaluateWingCycle: load_parameter = ", load_parameter, " out of range");
  linkage::LinkageWorkspace lw(L);
  if (load_parameter >= 0) lw.SetDerivativeParameters({load_parameter});
  return WingCycleImpl(model, side, p, num_samples, load_parameter, &lw);
}

ClosureMargins EvaluateClosure(const SensitivityModel& model, const Eigen::Ref<const VectorX>& p,
                               int num_samples) {
  const linkage::Linkage& L = model.linkage();
  PRIMER_THROW_UNLESS(p.size() == L.num_parameters() && num_samples >= 2,
                      "EvaluateClosure: p has size ", p.size(), " (must be ", L.num_parameters(),
                      "), num_samples = ", num_samples, " (must be >= 2)");
  linkage::LinkageWorkspace lw(L);
  ClosureAccumulator acc(model, p);
  const ReferenceCondition& ref = model.reference();
  for (int i = 0; i < num_samples; ++i) {
    const double phi = ref.start_crank_rad + 2.0 * kPi * i / num_samples;
    acc.Add(lw, linkage::Solve(L, p, phi, 1.0, 0.0, false, &lw), phi);
  }
  return acc.Finish();
}

bool WingtipPath(const SensitivityModel& model, const Eigen::Ref<const VectorX>& p,
                 int num_samples, Eigen::Matrix2Xd* path) {
  PRIMER_THROW_UNLESS(path != nullptr && num_samples >= 2 &&
                          p.size() == model.num_parameters(),
                      "WingtipPath: needs a path, num_samples >= 2 and p of size ",
                      model.num_parameters());
  const linkage::Linkage& L = model.linkage();
  const ReferenceCondition& ref = model.reference();
  const int i6 = model.plant().distal_angle();
  const double tip = model.plant().tip_length_m();
  linkage::LinkageWorkspace lw(L);
  Eigen::Matrix2Xd out(2, num_samples);
  for (int i = 0; i < num_samples; ++i) {
    const double phi = ref.start_crank_rad + 2.0 * kPi * i / num_samples;
    if (linkage::Solve(L, p, phi, 1.0, 0.0, false, &lw) != Termination::kConverged) return false;
    const double t6 = lw.angle(i6);
    out.col(i) = lw.PointPosition(model.distal_link(), "elbow") +
                 tip * Vector2d(std::cos(t6), std::sin(t6));
  }
  *path = std::move(out);
  return true;
}

std::string SensitivitySummary::BriefReport() const {
  std::ostringstream s;
  s << "sensitivity: " << ToString(termination) << ", " << num_sites << " sites, "
    << num_samples << " samples per cycle, " << num_feasible << " feasible, " << total_time_s
    << " s";
  if (!message.empty()) s << " (" << message << ")";
  return s.str();
}

std::string SensitivitySummary::FullReport() const {
  std::ostringstream s;
  s << BriefReport() << "\n  gait (linkage with derivatives): " << gait_time_s
    << " s\n  wrench, loads, chain rule: " << aero_time_s
    << " s\n  at the stroke and large signal (re-solved cycles): " << at_stroke_time_s << " s\n";
  return s.str();
}


namespace {

// The requirement from the nominal cycle (file comment).
Requirement MakeRequirement(const SensitivityModel& model, const SensitivityResult& r,
                            const SensitivityOptions& o) {
  const plant::PlantModel& pm = model.plant();
  const plant::PlantParameters& par = pm.parameters();
  Requirement q;
  q.roll_rate_radps = o.roll_rate_to_stop_radps;
  q.frequency_hz = model.reference().frequency_hz;
  // I_xx about the body CoM: body + per wing, per segment, I_xx,seg + m (y² + z²) (segments
  // rotate about body x, so their own x inertia is about a parallel axis); cycle mean.
  const Vector3d& s0 = pm.shoulder_B();
  double sum = 0.0;
  const int n = static_cast<int>(r.shoulder.size());
  for (int i = 0; i < n; ++i) {
    const double c5 = std::cos(r.shoulder[i]), s5 = std::sin(r.shoulder[i]);
    const double c6 = std::cos(r.distal[i]), s6 = std::sin(r.distal[i]);
    const Vector3d hum = s0 + Rot(c5, s5, pm.humerus_com_H());
    const Vector3d rad = s0 + Rot(c5, s5, pm.elbow_H()) + Rot(c6, s6, pm.radius_com_R());
    const double one_wing =
        par.humerus.inertia_kgm2[0] + par.humerus.mass_kg * (hum[1] * hum[1] + hum[2] * hum[2]) +
        par.radius.inertia_kgm2[0] + par.radius.mass_kg * (rad[1] * rad[1] + rad[2] * rad[2]);
    sum += 2.0 * one_wing;  // the mirror wing has the same y², z²
  }
  q.roll_inertia_kgm2 = par.body.inertia_kgm2[0] + (n > 0 ? sum / n : 0.0);
  std::ostringstream f;
  if (o.requirement_nm > 0) {
    q.from_inertia = false;
    q.roll_moment_nm = o.requirement_nm;
    f << "M_req = " << Fmt(q.roll_moment_nm) << " N*m, set by the study (for scale: stopping "
      << Fmt(q.roll_rate_radps) << " rad/s within one wingbeat would need I_xx * w0 * f = "
      << Fmt(q.roll_inertia_kgm2 * q.roll_rate_radps * q.frequency_hz) << " N*m)";
  } else {
    q.roll_moment_nm = q.roll_inertia_kgm2 * q.roll_rate_radps * q.frequency_hz;
    f << "M_req = I_xx * w0 * f = " << Fmt(q.roll_inertia_kgm2) << " kg*m^2 * "
      << Fmt(q.roll_rate_radps) << " rad/s * " << Fmt(q.frequency_hz) << " Hz = "
      << Fmt(q.roll_moment_nm)
      << " N*m: the cycle-mean roll moment that stops a roll rate w0 within one wingbeat "
         "(I_xx * w0 of angular momentum over 1/f), I_xx the robot's roll inertia about the body "
         "centre of mass (body plus both wings' humerus and radius segments, mean over the "
         "nominal cycle)";
  }
  q.formula = f.str();
  return q;
}

// The site's verdict in words.
std::string Verdict(const SiteSensitivity& s, const Requirement& q, const ActuatorClass& a,
                    double linearity_tolerance) {
  std::ostringstream t;
  t << s.name << " (" << ToString(s.site_class) << "): ";
  if (!s.moves) {
    t << "moves nothing (gait change exactly zero); dropped.";
    return t.str();
  }
  if (s.site_class == SiteClass::kPlantGeometry) {
    t << "plant geometry (the plant holds it fixed); reported apart, not ranked. ";
  } else if (s.site_class == SiteClass::kNotAJoint) {
    t << "not a joint; not ranked. ";
  }
  if (!(s.authority_nm_per_unit > 0)) {
    t << "no roll authority; it cannot give the required " << Fmt(q.roll_moment_nm) << " N*m.";
    return t.str();
  }
  t << Fmt(s.stroke_needed, 2) << " " << s.unit << " of left-right difference gives the required "
    << Fmt(q.roll_moment_nm, 2) << " N*m";
  if (std::isfinite(s.linearity)) {
    t << " (re-solved:";
    if (std::isfinite(s.moment_plus_nm)) {
      t << " " << Fmt(s.moment_plus_nm, 2) << " N*m at +" << Fmt(s.stroke_needed, 2) << " " << s.unit;
    }
    if (std::isfinite(s.moment_minus_nm)) {
      t << (std::isfinite(s.moment_plus_nm) ? "," : "") << " " << Fmt(s.moment_minus_nm, 2)
        << " N*m at -" << Fmt(s.stroke_needed, 2) << " " << s.unit;
    }
    t << "; linearity " << Fmt(s.linearity, 2) << ")";
  }
  t << "; peak holding force " << Fmt(s.peak_force_n, 2) << (s.is_angle ? " N*m" : " N")
    << "; work per correction " << Fmt(s.work_j, 2) << " J";
  std::vector<std::string> fails;
  if (!s.fits_stroke) {
    fails.push_back("needs " + Fmt(s.stroke_needed, 2) + " " + s.unit + " but its range allows " +
                    Fmt(s.stroke_available, 2) + " " + s.unit);
  }
  if (s.fits_stroke && !s.closes_at_stroke && std::isfinite(s.stroke_needed)) {
    fails.push_back("the linkage cannot close over the cycle at p0 +- s_k");
  }
  if (s.closes_at_stroke && !s.fits_linear) {
    fails.push_back("not linear over the correction (linearity " + Fmt(s.linearity, 2) + " > " +
                    Fmt(linearity_tolerance, 2) + ")");
  }
  if (!s.is_angle && s.peak_force_n > a.rated_force_n) {
    fails.push_back("peak force " + Fmt(s.peak_force_n, 2) + " N is over the " + a.name +
                    "'s rated " + Fmt(a.rated_force_n, 2) + " N");
  }
  if (!s.is_angle && s.stroke_needed / s.per_si > a.stroke_m) {
    fails.push_back("s_k is over the " + a.name + "'s " + Fmt(a.stroke_m * 1e3, 2) + " mm stroke");
  }
  if (fails.empty() && s.is_angle) {
    t << "; fits within its range (an angle site: the linear actuator classes' force, stroke and "
         "speed do not apply, so no power is given).";
  } else if (fails.empty()) {
    const double beats = s.correction_time_s * q.frequency_hz;
    t << "; fits the " << a.name << " (" << Fmt(s.correction_time_s * 1e3, 3)
      << " ms per correction at its speed limit, " << Fmt(beats, 2) << " wingbeats"
      << (beats > 1.0 ? ", slower than the one wingbeat the requirement assumes" : "") << "; "
      << Fmt(s.move_power_w, 2) << " W moving, " << Fmt(s.hold_power_w, 2) << " W holding).";
  } else {
    t << "; infeasible: ";
    for (std::size_t i = 0; i < fails.size(); ++i) t << (i ? "; " : "") << fails[i];
    t << ".";
  }
  if (std::isfinite(s.large_signal_stroke) &&
      !(std::abs(s.large_signal_stroke - s.stroke_needed) < 0.2 * s.stroke_needed)) {
    t << " Along its large-signal curve |dMx| first reaches M_req at " << Fmt(s.large_signal_stroke, 2)
      << " " << s.unit << " from nominal.";
  }
  return t.str();
}

bool Rankable(const SiteSensitivity& s) {
  return s.moves && s.site_class != SiteClass::kPlantGeometry &&
         s.site_class != SiteClass::kNotAJoint;
}

// The smallest |p - p0| where |ΔM̄x| reaches m along the large-signal curve, or NaN.
double LargeSignalStroke(const SiteSensitivity& s, double nominal_side_mx_both, double m) {
  double best = kNaNv;
  for (int dir : {1, -1}) {
    double prev_d = 0.0, prev_m = 0.0;
    std::vector<const LargeSignalPoint*> pts;
    for (const LargeSignalPoint& lp : s.large_signal) {
      if ((lp.value - s.value) * dir > 0) pts.push_back(&lp);
    }
    std::sort(pts.begin(), pts.end(), [&](auto* a, auto* b) {
      return std::abs(a->value - s.value) < std::abs(b->value - s.value);
    });
    for (const LargeSignalPoint* lp : pts) {
      if (!lp->closes) break;
      const double d = std::abs(lp->value - s.value);
      const double dm = std::abs(lp->wrench[kRoll] - nominal_side_mx_both);
      if (dm >= m) {
        const double at = prev_d + (d - prev_d) * (m - prev_m) / (dm - prev_m);
        if (!(at >= best)) best = at;
        break;
      }
      prev_d = d;
      prev_m = dm;
    }
  }
  return best;
}

}  // namespace

void RankSites(std::vector<SiteSensitivity>* sites) {
  PRIMER_THROW_UNLESS(sites != nullptr, "RankSites: sites is null");
  std::vector<SiteSensitivity>& v = *sites;
  for (bool angle : {false, true}) {
    std::vector<int> order;
    for (int i = 0; i < static_cast<int>(v.size()); ++i) {
      v[i].rank = angle ? v[i].rank : -1;
      if (angle) v[i].rank_angle = -1;
      if (Rankable(v[i]) && v[i].feasible && v[i].is_angle == angle) order.push_back(i);
    }
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      const SiteSensitivity& x = v[a];
      const SiteSensitivity& y = v[b];
      if (x.work_j != y.work_j) return x.work_j < y.work_j;
      if (x.name != y.name) return x.name < y.name;
      return SideIndex(x.site.side) < SideIndex(y.site.side);
    });
    for (std::size_t i = 0; i < order.size(); ++i) {
      (angle ? v[order[i]].rank_angle : v[order[i]].rank) = static_cast<int>(i) + 1;
    }
  }
}

SensitivitySummary ScreenSites(const SensitivityModel& model, const std::vector<PrimerSite>& sites,
                               const SensitivityOptions& options, SensitivityResult* result) {
  return ScreenSitesAt(model, model.linkage().nominal_parameters(), sites, options, result);
}

SensitivitySummary ScreenSitesAt(const SensitivityModel& model, const Eigen::Ref<const VectorX>& p_in,
                                 const std::vector<PrimerSite>& sites,
                                 const SensitivityOptions& options, SensitivityResult* result) {
  const auto t_start = std::chrono::steady_clock::now();
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(result != nullptr, "ScreenSites: result is null");
  const linkage::Linkage& L = model.linkage();
  const linkage::Mechanism& mech = L.mechanism();
  const int np = L.num_parameters();
  PRIMER_THROW_UNLESS(p_in.size() == np, "ScreenSites: p has size ", p_in.size(), ", must be ", np);
  for (const PrimerSite& s : sites) {
    PRIMER_THROW_UNLESS(s.parameter >= 0 && s.parameter < np, "ScreenSites: site parameter ",
                        s.parameter, " out of range [0, ", np, ")");
  }
  const VectorX p0 = p_in;
  const plant::PlantModel& pm = model.plant();
  const ReferenceCondition& ref = model.reference();
  const ActuatorClass& act = options.actuator;
  const int n = options.num_samples;
  const int ns = static_cast<int>(sites.size());
  const double omega = 2.0 * kPi * ref.frequency_hz;
  const int i5 = pm.shoulder_angle(), i6 = pm.distal_angle();
  const double tip = pm.tip_length_m();

  SensitivitySummary summary;
  summary.num_samples = n;
  summary.num_sites = ns;
  SensitivityResult& r = *result;
  r.crank_angle.resize(n);
  r.shoulder.resize(n);
  r.distal.resize(n);
  for (MatrixX& q : r.joint_load) q.setZero(n, 2);
  r.nominal_wrench.setZero();
  r.drawing = LinkageDrawing{};
  r.sites.assign(ns, SiteSensitivity{});
  for (int k = 0; k < ns; ++k) {
    SiteSensitivity& s = r.sites[k];
    const linkage::Parameter& par = mech.parameters[sites[k].parameter];
    s.site = sites[k];
    s.name = par.name;
    s.unit = std::string(par.file_unit());
    s.per_si = par.ToFileUnit(1.0);
    s.has_range = par.has_primer();
    s.value = par.ToFileUnit(p0[sites[k].parameter]);
    const auto [lo, hi] = model.Range(sites[k].parameter, options);
    s.range_min = par.ToFileUnit(lo);
    s.range_max = par.ToFileUnit(hi);
    s.stroke_available =
        par.ToFileUnit(model.StrokeAvailable(sites[k].parameter, p0[sites[k].parameter], options));
    s.changes_plant_geometry = model.ChangesPlantGeometry(sites[k].parameter);
    s.site_class = model.site_class(sites[k].parameter);
    s.is_angle = par.dimension == linkage::Dimension::kAngle;
    if (options.keep_series) {
      s.d_shoulder.setZero(n);
      s.d_distal.setZero(n);
      s.d_roll.setZero(n);
    }
    s.load.setZero(n);  // always: F̂ and the stiffness need it
  }
  std::vector<double> sum_j2(ns, 0.0), sum_tip2(ns, 0.0), sum_f2(ns, 0.0);
  std::vector<Wrench> sum_dw(ns, Wrench::Zero());
  Wrench side_wrench[2] = {Wrench::Zero(), Wrench::Zero()};
  // Per sample, each screened side's own wrench (the baseline of re-solved cycles at fewer
  // samples that divide num_samples is read from it, not re-solved).
  Eigen::Matrix<double, 6, Eigen::Dynamic> sample_wrench[2];
  bool side_used[2] = {false, false};
  for (const PrimerSite& s : sites) side_used[SideIndex(s.side)] = true;

  linkage::LinkageWorkspace lw(L);
  {
    std::vector<int> active;
    for (const PrimerSite& s : sites) {
      if (std::find(active.begin(), active.end(), s.parameter) == active.end()) {
        active.push_back(s.parameter);
      }
    }
    std::sort(active.begin(), active.end());
    if (!active.empty()) lw.SetDerivativeParameters(active);
  }
  Matrix2X d_elbow(2, np);
  ClosureAccumulator closure(model, p0);
  double gait_time = 0.0;
  const auto t_loop = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) {
    const double phi = ref.start_crank_rad + 2.0 * kPi * i / n;
    const auto t_solve = std::chrono::steady_clock::now();
    const Termination t = linkage::Solve(L, p0, phi, omega, 0.0, true, &lw);
    closure.Add(lw, t, phi);
    if (t != Termination::kConverged) {
      summary.termination = t;
      summary.message = "nominal linkage: " + lw.failure();
      // The rest of the cycle for the closure margins only.
      for (int j = i + 1; j < n; ++j) {
        const double phj = ref.start_crank_rad + 2.0 * kPi * j / n;
        closure.Add(lw, linkage::Solve(L, p0, phj, omega, 0.0, false, &lw), phj);
      }
      r.closure = closure.Finish();
      summary.total_time_s = Seconds(t_start);
      return summary;
    }
    lw.PointPositionDerivative(model.distal_link(), "elbow", &d_elbow);
    gait_time += Seconds(t_solve);
    r.crank_angle[i] = phi;
    const double th[2] = {lw.angle(i5), lw.angle(i6)};
    const double thd[2] = {lw.rate(i5), lw.rate(i6)};
    const double thdd[2] = {lw.acceleration(i5), lw.acceleration(i6)};
    r.shoulder[i] = th[0];
    r.distal[i] = th[1];
    const auto d5 = lw.d_angle(i5);
    const auto d6 = lw.d_angle(i6);
    const auto dr5 = lw.d_rate(i5);
    const auto dr6 = lw.d_rate(i6);
    // ∂tip/∂p = ∂elbow/∂p + L_tip perp(e(θ6)) ∂θ6/∂p (tip length held).
    const Vector2d perp6(-tip * std::sin(th[1]), tip * std::cos(th[1]));
    for (int side = 0; side < 2; ++side) {
      // A side with no site contributes only its share of the nominal wrench: the mirror of
      // the other side's (added after the loop).
      if (!side_used[side] && side_used[1 - side]) continue;
      const double sigma = side == 0 ? 1.0 : -1.0;
      Jet4 th_j[2], thd_j[2], w_j[6], q_j[2];
      th_j[0] = Jet4(th[0], 0);
      th_j[1] = Jet4(th[1], 1);
      thd_j[0] = Jet4(thd[0], 2);
      thd_j[1] = Jet4(thd[1], 3);
      WingAero<Jet4>(pm, ref, sigma, th_j, thd_j, w_j, q_j);
      Eigen::Matrix<double, 6, kNumJointVariables> G;
      for (int c = 0; c < 6; ++c) {
        side_wrench[side][c] += w_j[c].a;
        G.row(c) = w_j[c].v.transpose();
      }
      if (!side_used[side]) continue;
      if (sample_wrench[side].cols() != n) sample_wrench[side].resize(6, n);
      for (int c = 0; c < 6; ++c) sample_wrench[side](c, i) = w_j[c].a;
      double q[2] = {q_j[0].a, q_j[1].a};
      InertiaGravityLoad(pm, ref, sigma, th, thd, thdd, q);
      r.joint_load[side](i, 0) = q[0];
      r.joint_load[side](i, 1) = q[1];
      for (int k = 0; k < ns; ++k) {
        if (SideIndex(sites[k].side) != side) continue;
        const int pk = sites[k].parameter;
        const Eigen::Matrix<double, kNumJointVariables, 1> dq(d5[pk], d6[pk], dr5[pk], dr6[pk]);
        const Wrench dw = G * dq;
        sum_dw[k] += dw;
        // F_k = -J_kᵀ Q (virtual work).
        const double f = -(d5[pk] * q[0] + d6[pk] * q[1]);
        sum_f2[k] += f * f;
        sum_j2[k] += d5[pk] * d5[pk] + d6[pk] * d6[pk];
        const Vector2d dtip = d_elbow.col(pk) + perp6 * d6[pk];
        sum_tip2[k] += dtip.squaredNorm();
        SiteSensitivity& s = r.sites[k];
        s.load[i] = f;
        if (options.keep_series) {
          s.d_shoulder[i] = d5[pk] / s.per_si;
          s.d_distal[i] = d6[pk] / s.per_si;
          s.d_roll[i] = dw[kRoll] / s.per_si;
        }
      }
    }
  }
  r.closure = closure.Finish();
  for (int side = 0; side < 2; ++side) {
    if (!side_used[side] && side_used[1 - side]) {
      // Mirror (body y -> -y): lift, thrust, pitch the same; side force, roll, yaw negated.
      side_wrench[side] = side_wrench[1 - side];
      for (int c : {kSideForce, kRoll, kYaw}) side_wrench[side][c] = -side_wrench[side][c];
    }
  }
  for (Wrench& w : side_wrench) w /= n;
  r.nominal_wrench = side_wrench[0] + side_wrench[1];
  r.requirement = MakeRequirement(model, r, options);
  const double m_req = r.requirement.roll_moment_nm;
  for (int k = 0; k < ns; ++k) {
    SiteSensitivity& s = r.sites[k];
    s.gait_rms_rad_per_unit = std::sqrt(sum_j2[k] / n) / s.per_si;
    s.moves = s.gait_rms_rad_per_unit > 0.0;
    s.tip_path_rms_mm_per_unit = MetresToMillimetres(std::sqrt(sum_tip2[k] / n)) / s.per_si;
    s.wrench_per_unit = sum_dw[k] / n / s.per_si;
    s.load_rms = std::sqrt(sum_f2[k] / n);
    s.authority_nm_per_unit = std::abs(s.wrench_per_unit[kRoll]);
    s.stroke_needed = s.authority_nm_per_unit > 0 ? m_req / s.authority_nm_per_unit : kInf;
  }
  summary.gait_time_s = gait_time;
  summary.aero_time_s = Seconds(t_loop) - gait_time;

  // At the stroke: the wing re-solved at p0 ± s_k with its load; then F̂, W, stiffness, power,
  // feasibility. The large-signal curve.
  const auto t_stroke = std::chrono::steady_clock::now();
  VectorX p = p0;
  // Samples of the re-solved cycles; differences are taken against the nominal wing at the same
  // samples.
  const int ns_stroke = options.stroke_samples > 0 ? options.stroke_samples : n;
  const int ns_large = options.large_signal_samples > 0 ? options.large_signal_samples : ns_stroke;
  // The nominal wing at `samples` samples (the baseline of the re-solved cycles at as many):
  // the nominal pass itself, its every (n / samples)-th sample where samples divides n, else one
  // more cycle.
  // The nominal pass's workspace serves the baselines and the cycles at p0 ± s_k too (one
  // parameter's derivatives at a time), and one more the large-signal curves: a site's figures
  // at p0 ± s_k then follow the same solves whatever the curves' ranges (a workspace's last
  // solve can move the next one's result in its last bits).
  linkage::LinkageWorkspace& sw = lw;
  std::optional<linkage::LinkageWorkspace> curve_workspace;
  if (options.large_signal_points >= 2) curve_workspace.emplace(L);
  auto baseline = [&](int samples, Wrench out[2]) -> bool {
    for (int side = 0; side < 2; ++side) {
      out[side] = side_wrench[side];
      if (!side_used[side] || samples == n) continue;
      if (n % samples == 0) {
        const int stride = n / samples;
        out[side].setZero();
        for (int i = 0; i < n; i += stride) out[side] += sample_wrench[side].col(i);
        out[side] /= samples;
        continue;
      }
      const WingCycle c =
          WingCycleImpl(model, side == 0 ? Side::kLeft : Side::kRight, p0, samples, -1, &sw);
      // The nominal cycle closed at num_samples; at these other samples it must too (a
      // baseline taken at other samples would bias every stroke moment and linearity).
      if (c.termination != Termination::kConverged) {
        summary.termination = c.termination;
        summary.message = "the nominal cycle at " + std::to_string(samples) +
                          " samples (stroke_samples or large_signal_samples) did not close (" +
                          c.message + ")";
        return false;
      }
      out[side] = c.wrench;
    }
    return true;
  };
  Wrench stroke_nominal[2], large_nominal[2];
  if (!baseline(ns_stroke, stroke_nominal)) return summary;
  if (ns_large == ns_stroke) {
    large_nominal[0] = stroke_nominal[0];
    large_nominal[1] = stroke_nominal[1];
  } else if (options.large_signal_points >= 2 && !baseline(ns_large, large_nominal)) {
    return summary;
  }
  for (int k = 0; k < ns; ++k) {
    SiteSensitivity& s = r.sites[k];
    const int pk = s.site.parameter;
    const int side = SideIndex(s.site.side);
    const double s_si = s.stroke_needed / s.per_si;
    sw.SetDerivativeParameters({pk});
    std::vector<double> all(s.load.data(), s.load.data() + n);
    s.closes_at_stroke = false;
    // The cycles at p0 + s_k (0) and p0 - s_k (1), if re-solved.
    bool reach[2] = {false, false};
    WingCycle c[2];
    if (options.at_stroke && s.moves && std::isfinite(s_si)) {
      // The states a correction reaches: p0 ± s_k within the primer range (both without a
      // range); both, for information, if s_k exceeds the range either way.
      const linkage::Parameter& par = mech.parameters[pk];
      for (int j = 0; j < 2; ++j) {
        const double v = p0[pk] + (j == 0 ? s_si : -s_si);
        reach[j] = !par.has_primer() || (v >= *par.primer_min && v <= *par.primer_max);
      }
      if (!reach[0] && !reach[1]) reach[0] = reach[1] = true;
      bool ok = true;
      for (int j = 0; j < 2; ++j) {
        if (!reach[j]) continue;
        p[pk] = p0[pk] + (j == 0 ? s_si : -s_si);
        c[j] = WingCycleImpl(model, s.site.side, p, ns_stroke, pk, &sw);
        ok &= c[j].termination == Termination::kConverged;
      }
      p[pk] = p0[pk];
      s.closes_at_stroke = ok;
      if (ok) {
        const double a = s.wrench_per_unit[kRoll] * s.per_si;  // signed, per SI
        double e2 = 0.0;
        int used = 0;
        for (int j = 0; j < 2; ++j) {
          if (!reach[j]) continue;
          all.insert(all.end(), c[j].load.data(), c[j].load.data() + c[j].load.size());
          const double change = c[j].wrench[kRoll] - stroke_nominal[side][kRoll];
          (j == 0 ? s.moment_plus_nm : s.moment_minus_nm) = change;
          const double e = change - (j == 0 ? 1.0 : -1.0) * a * s_si;
          e2 += e * e;
          ++used;
        }
        s.linearity = std::sqrt(e2 / used) / m_req;
      }
    }
    const Eigen::Map<const VectorX> loads(all.data(), static_cast<Eigen::Index>(all.size()));
    s.peak_force_n = SmoothPeak(loads, options.peak_sharpness);
    s.sampled_peak_force_n = loads.cwiseAbs().maxCoeff();
    s.work_j = s.authority_nm_per_unit > 0 ? s_si * s.peak_force_n : kInf;
    {
      // Half peak-to-peak of the nominal load by the smooth peaks of +F and -F: KS over the
      // one-signed values equals SmoothPeak of the symmetric set minus ln 2/ρ... computed
      // directly as the log-sum-exp of each sign.
      const double rms = s.load_rms;
      double swing = 0.0;
      if (rms > 0) {
        const double rho = options.peak_sharpness / rms;
        const double m = s.load.cwiseAbs().maxCoeff();
        double sp = 0.0, sm = 0.0;
        for (int i = 0; i < n; ++i) {
          sp += std::exp(rho * (s.load[i] - m));
          sm += std::exp(rho * (-s.load[i] - m));
        }
        swing = 0.5 * ((m + std::log(sp) / rho) + (m + std::log(sm) / rho));
      }
      s.stiffness_needed_npmm =
          std::isfinite(s_si) && s_si > 0 ? swing / (options.stiffness_tolerance * s_si) / s.per_si
                                          : kNaNv;
    }
    // The actuator classes are linear (N, m, m/s): an angle site's load (N·m) and stroke (rad)
    // are not judged against them, and its powers and correction time are undefined.
    s.hold_power_w = s.is_angle ? kNaNv : act.HoldingPower(s.load_rms);
    s.move_power_w = s.is_angle ? kNaNv : act.MovingPower(s.peak_force_n);
    s.correction_time_s = s.is_angle ? kNaNv : s_si / act.max_speed_mps;
    s.fits_stroke = s_si <= model.StrokeAvailable(pk, p0[pk], options);
    s.fits_linear = s.closes_at_stroke && s.linearity <= options.linearity_tolerance;
    s.fits_force = s.is_angle || (s.peak_force_n <= act.rated_force_n && s_si <= act.stroke_m);
    s.feasible = s.moves && s.fits_stroke && s.closes_at_stroke && s.fits_linear && s.fits_force;
    // Large signal.
    if (options.large_signal_points >= 2 && s.moves) {
      const auto [lo, hi] = model.Range(pk, options);
      // The other wing at nominal; this wing's nominal at the same samples as the curve, so
      // that the curve passes through the nominal wrench at p0.
      const Wrench offset = side_wrench[side] + side_wrench[1 - side] - large_nominal[side];
      // The curve's F̂ needs the primer load (the linkage's derivatives); without it, a
      // derivative-free solve.
      const int load_k = options.large_signal_force ? pk : -1;
      if (load_k >= 0) curve_workspace->SetDerivativeParameters({pk});
      // The parameter values of the curve (SI), and for each the cycle it reuses: -1 none
      // (re-solved), 0/1 the cycle at p0 ± s_k, 2 the nominal pass.
      std::vector<std::pair<double, int>> values;
      if (options.large_signal_at_correction) {
        values = {{lo, -1}, {hi, -1}};
        if (p0[pk] > lo && p0[pk] < hi) values.push_back({p0[pk], 2});
        for (int j = 0; j < 2; ++j) {
          const double v = p0[pk] + (j == 0 ? s_si : -s_si);
          if (reach[j] && v > lo && v < hi) values.push_back({v, j});
        }
        std::sort(values.begin(), values.end());
      } else {
        for (int j = 0; j < options.large_signal_points; ++j) {
          values.push_back({lo + (hi - lo) * j / (options.large_signal_points - 1), -1});
        }
      }
      s.large_signal.resize(values.size());
      for (std::size_t j = 0; j < values.size(); ++j) {
        LargeSignalPoint& lp = s.large_signal[j];
        const int reused = values[j].second;
        p[pk] = values[j].first;
        lp.value = p[pk] * s.per_si;
        if (reused == 2) {
          lp.closes = true;
          lp.wrench = r.nominal_wrench;
          lp.peak_force_n = SmoothPeak(s.load, options.peak_sharpness);
          continue;
        }
        if (reused >= 0) {
          lp.closes = c[reused].termination == Termination::kConverged;
          if (lp.closes) {
            lp.wrench = c[reused].wrench + side_wrench[side] + side_wrench[1 - side] -
                        stroke_nominal[side];
            lp.peak_force_n = SmoothPeak(c[reused].load, options.peak_sharpness);
          }
          continue;
        }
        const WingCycle cycle =
            WingCycleImpl(model, s.site.side, p, ns_large, load_k, &*curve_workspace);
        lp.closes = cycle.termination == Termination::kConverged;
        if (lp.closes) {
          lp.wrench = cycle.wrench + offset;
          lp.peak_force_n = load_k >= 0 ? SmoothPeak(cycle.load, options.peak_sharpness)
                                        : SiteSensitivity::kNaN;
        }
      }
      p[pk] = p0[pk];
      s.large_signal_stroke =
          LargeSignalStroke(s, r.nominal_wrench[kRoll], m_req) ;
    }
  }
  RankSites(&r.sites);
  summary.num_feasible = 0;
  for (SiteSensitivity& s : r.sites) {
    if (options.verdicts) s.verdict = Verdict(s, r.requirement, act, options.linearity_tolerance);
    summary.num_feasible += s.feasible && (s.rank > 0 || s.rank_angle > 0) ? 1 : 0;
  }
  // Series for the report: tip paths at the range ends and nominal, the linkage drawing.
  if (options.keep_series) {
    for (SiteSensitivity& s : r.sites) {
      const linkage::Parameter& par = mech.parameters[s.site.parameter];
      const double values[3] = {par.FromFileUnit(s.range_min), p0[s.site.parameter],
                                par.FromFileUnit(s.range_max)};
      for (int j = 0; j < 3; ++j) {
        p[s.site.parameter] = values[j];
        if (!WingtipPath(model, p, n, &s.tip_path[j])) s.tip_path[j].resize(2, 0);
      }
      p[s.site.parameter] = p0[s.site.parameter];
    }
    LinkageDrawing& dr = r.drawing;
    dr.crank_rad = ref.start_crank_rad;
    if (linkage::Solve(L, p0, dr.crank_rad, 1.0, 0.0, false, &lw) == Termination::kConverged) {
      for (std::size_t g = 0; g < mech.ground.size(); ++g) {
        dr.ground.push_back(lw.PointPosition("ground", mech.ground[g].name));
      }
      for (std::size_t li = 0; li < mech.links.size(); ++li) {
        std::vector<Vector2d> poly;
        for (int pt : JointPoints(mech, static_cast<int>(li) + 1)) {
          poly.push_back(lw.PointPosition(mech.links[li].name, mech.links[li].points[pt].name));
        }
        dr.links.push_back(std::move(poly));
        dr.link_names.push_back(mech.links[li].name);
      }
      for (int k = 0; k < ns; ++k) {
        const int pk = r.sites[k].site.parameter;
        const int num_bodies = static_cast<int>(mech.links.size()) + 1;
        bool done = false;
        for (int b = 0; b < num_bodies && !done; ++b) {
          for (int pt : JointPoints(mech, b)) {
            const linkage::PointDefinition& d = PointOf(mech, {b, pt});
            if (!Reads(d, pk)) continue;
            const double h = 1e-7;
            VectorX pp = p0, pm2 = p0;
            pp[pk] += h;
            pm2[pk] -= h;
            Vector2d dl = (Local(d, pp) - Local(d, pm2)) / (2 * h) / r.sites[k].per_si;
            const std::string body = mech.BodyName(b);
            if (b > 0) {
              const double th = lw.angle(b - 1);
              dl = Eigen::Rotation2Dd(th).toRotationMatrix() * dl;
            }
            dr.arrows.push_back({k, lw.PointPosition(body, d.name), dl});
            done = true;
            break;
          }
        }
      }
    }
  }
  summary.at_stroke_time_s = Seconds(t_stroke);
  summary.termination = Termination::kConverged;
  summary.total_time_s = Seconds(t_start);
  return summary;
}

DesignFigures ScreenDesign(const SensitivityModel& model, const Eigen::Ref<const VectorX>& p,
                           const std::vector<PrimerSite>& sites, const SensitivityOptions& options) {
  DesignFigures f;
  SensitivityResult r;
  f.summary = ScreenSitesAt(model, p, sites, options, &r);
  f.closure = std::move(r.closure);
  if (f.summary.IsUsable()) {
    f.requirement = std::move(r.requirement);
    f.sites = std::move(r.sites);
  }
  return f;
}

}  // namespace primer::sensitivity
