#include "sensitivity/sensitivity.h"

#include "plant/plant_dynamics.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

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
    const Vector3<T> f_S = aero::QuasiSteadyStripForce<T>(
        o.quasi_steady_model, o.air_density_kgpm3, st.area_m2, v_S, o.regularization_speed_mps);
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

bool SensitivityOptions::IsValid(std::string* why) const {
  std::ostringstream m;
  m << "SensitivityOptions: ";
  if (num_samples < 16) {
    m << "num_samples = " << num_samples << ", must be >= 16";
  } else if (!(std::isfinite(control_period_s) && control_period_s > 0)) {
    m << "control_period_s = " << control_period_s << ", must be > 0";
  } else if (!(std::isfinite(default_stroke_m) && default_stroke_m > 0)) {
    m << "default_stroke_m = " << default_stroke_m << ", must be > 0";
  } else if (!(std::isfinite(default_stroke_rad) && default_stroke_rad > 0)) {
    m << "default_stroke_rad = " << default_stroke_rad << ", must be > 0";
  } else if (!(linear_range_tolerance > 0 && linear_range_tolerance < 1)) {
    m << "linear_range_tolerance = " << linear_range_tolerance << ", must be in (0, 1)";
  } else if (linear_range_bisections < 0 || linear_range_bisections > 30) {
    m << "linear_range_bisections = " << linear_range_bisections << ", must be in [0, 30]";
  } else {
    return true;
  }
  if (why != nullptr) *why = m.str();
  return false;
}

SensitivityModel::SensitivityModel(const plant::PlantModel& plant) : plant_(plant) {
  const plant::PlantParameters& par = plant.parameters();
  const plant::InitialConditions& ic = par.initial;
  PRIMER_THROW_UNLESS(std::isfinite(ic.forward_speed_mps) && std::isfinite(ic.pitch_deg) &&
                          std::isfinite(ic.crank_deg),
                      "SensitivityModel: the plant's initial condition is not finite");
  reference_.forward_speed_mps = ic.forward_speed_mps;
  reference_.pitch_rad = DegreesToRadians(ic.pitch_deg);
  reference_.frequency_hz = par.flapping_frequency_hz;
  reference_.start_crank_rad = DegreesToRadians(ic.crank_deg);
  reference_.R_WB =
      plant::RotationFromQuaternion(plant::QuaternionFromAttitude(0.0, reference_.pitch_rad, 0.0));
  reference_.v_B_mps = reference_.R_WB.transpose() * Vector3d(ic.forward_speed_mps, 0.0, 0.0);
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
  plant_geometry_.assign(mech.parameters.size(), false);
  for (const char* name : {"P5x", "P5y", "L3a", "L3c", "alpha3", "L7a"}) {
    const int i = mech.ParameterIndex(name);
    if (i >= 0) plant_geometry_[i] = true;
  }
}

double SensitivityModel::Stroke(int parameter, const SensitivityOptions& options) const {
  const linkage::Parameter& p = linkage().mechanism().parameters.at(parameter);
  if (p.has_primer()) return *p.primer_max - *p.primer_min;
  return p.dimension == linkage::Dimension::kAngle ? options.default_stroke_rad
                                                   : options.default_stroke_m;
}

bool SensitivityModel::ChangesPlantGeometry(int parameter) const {
  return plant_geometry_.at(parameter);
}

WingCycle EvaluateWingCycle(const SensitivityModel& model, Side side,
                            const Eigen::Ref<const VectorX>& p, int num_samples) {
  const linkage::Linkage& L = model.linkage();
  PRIMER_THROW_UNLESS(p.size() == L.num_parameters(), "EvaluateWingCycle: p has size ",
                      p.size(), ", must be ", L.num_parameters());
  PRIMER_THROW_UNLESS(num_samples >= 2, "EvaluateWingCycle: num_samples = ", num_samples,
                      ", must be >= 2");
  const ReferenceCondition& ref = model.reference();
  const double omega = 2.0 * kPi * ref.frequency_hz;
  const int i5 = model.plant().shoulder_angle(), i6 = model.plant().distal_angle();
  linkage::LinkageWorkspace lw(L);
  WingCycle out;
  for (int i = 0; i < num_samples; ++i) {
    const double phi = ref.start_crank_rad + 2.0 * kPi * i / num_samples;
    const Termination t = linkage::Solve(L, p, phi, omega, 0.0, false, &lw);
    if (t != Termination::kConverged) {
      out.termination = t;
      out.message = lw.failure();
      return out;
    }
    const double th[2] = {lw.angle(i5), lw.angle(i6)};
    const double thd[2] = {lw.rate(i5), lw.rate(i6)};
    double w[6], q[2];
    WingAero<double>(model.plant(), ref, SideSign(side), th, thd, w, q);
    for (int k = 0; k < 6; ++k) out.wrench[k] += w[k];
  }
  out.wrench /= num_samples;
  out.termination = Termination::kConverged;
  return out;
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
    << num_samples << " samples per cycle, " << total_time_s << " s";
  if (!message.empty()) s << " (" << message << ")";
  return s.str();
}

std::string SensitivitySummary::FullReport() const {
  std::ostringstream s;
  s << BriefReport() << "\n  gait (linkage with derivatives): " << gait_time_s
    << " s\n  wrench, loads, chain rule: " << aero_time_s
    << " s\n  linear range (re-solved gaits): " << linear_range_time_s << " s\n";
  return s.str();
}

SensitivitySummary ScreenSites(const SensitivityModel& model, const std::vector<PrimerSite>& sites,
                               const SensitivityOptions& options, SensitivityResult* result) {
  const auto t_start = std::chrono::steady_clock::now();
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(result != nullptr, "ScreenSites: result is null");
  const linkage::Linkage& L = model.linkage();
  const linkage::Mechanism& mech = L.mechanism();
  const int np = L.num_parameters();
  for (const PrimerSite& s : sites) {
    PRIMER_THROW_UNLESS(s.parameter >= 0 && s.parameter < np, "ScreenSites: site parameter ",
                        s.parameter, " out of range [0, ", np, ")");
  }
  const plant::PlantModel& pm = model.plant();
  const ReferenceCondition& ref = model.reference();
  const int n = options.num_samples;
  const int ns = static_cast<int>(sites.size());
  const double omega = 2.0 * kPi * ref.frequency_hz;
  const int i5 = pm.shoulder_angle(), i6 = pm.distal_angle();
  const double tip = pm.tip_length_m();
  const VectorX& p0 = L.nominal_parameters();

  SensitivitySummary summary;
  summary.num_samples = n;
  summary.num_sites = ns;
  SensitivityResult& r = *result;
  r.crank_angle.resize(n);
  r.shoulder.resize(n);
  r.distal.resize(n);
  for (MatrixX& q : r.joint_load) q.setZero(n, 2);
  r.nominal_wrench.setZero();
  r.sites.assign(ns, SiteSensitivity{});
  for (int k = 0; k < ns; ++k) {
    SiteSensitivity& s = r.sites[k];
    const linkage::Parameter& par = mech.parameters[sites[k].parameter];
    s.site = sites[k];
    s.name = par.name;
    s.unit = std::string(par.file_unit());
    s.per_si = par.ToFileUnit(1.0);
    s.has_range = par.has_primer();
    s.stroke = par.ToFileUnit(model.Stroke(sites[k].parameter, options));
    s.changes_plant_geometry = model.ChangesPlantGeometry(sites[k].parameter);
    if (options.keep_series) {
      s.d_shoulder.setZero(n);
      s.d_distal.setZero(n);
      s.load.setZero(n);
      s.d_roll.setZero(n);
    }
  }
  // Accumulators (SI): Σ|J|², Σ|∂tip|², Σ ∂w, Σ F², Σ |F|.
  std::vector<double> sum_j2(ns, 0.0), sum_tip2(ns, 0.0), sum_f2(ns, 0.0), sum_abs_f(ns, 0.0);
  std::vector<Wrench> sum_dw(ns, Wrench::Zero());
  Wrench side_wrench[2] = {Wrench::Zero(), Wrench::Zero()};
  bool side_used[2] = {false, false};
  for (const PrimerSite& s : sites) side_used[SideIndex(s.side)] = true;

  linkage::LinkageWorkspace lw(L);
  Matrix2X d_elbow(2, np);
  double gait_time = 0.0;
  const auto t_loop = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) {
    const double phi = ref.start_crank_rad + 2.0 * kPi * i / n;
    const auto t_solve = std::chrono::steady_clock::now();
    const Termination t = linkage::Solve(L, p0, phi, omega, 0.0, true, &lw);
    if (t != Termination::kConverged) {
      summary.termination = t;
      summary.message = "nominal linkage: " + lw.failure();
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
        sum_abs_f[k] += std::abs(f);
        sum_j2[k] += d5[pk] * d5[pk] + d6[pk] * d6[pk];
        const Vector2d dtip = d_elbow.col(pk) + perp6 * d6[pk];
        sum_tip2[k] += dtip.squaredNorm();
        if (options.keep_series) {
          SiteSensitivity& s = r.sites[k];
          s.d_shoulder[i] = d5[pk] / s.per_si;
          s.d_distal[i] = d6[pk] / s.per_si;
          s.load[i] = f;
          s.d_roll[i] = dw[kRoll] / s.per_si;
        }
      }
    }
  }
  for (Wrench& w : side_wrench) w /= n;
  r.nominal_wrench = side_wrench[0] + side_wrench[1];
  for (int k = 0; k < ns; ++k) {
    SiteSensitivity& s = r.sites[k];
    s.gait_rms_rad_per_unit = std::sqrt(sum_j2[k] / n) / s.per_si;
    s.tip_path_rms_mm_per_unit = MetresToMillimetres(std::sqrt(sum_tip2[k] / n)) / s.per_si;
    s.wrench_per_unit = sum_dw[k] / n / s.per_si;
    s.load_rms = std::sqrt(sum_f2[k] / n);
    s.v_ref = model.Stroke(s.site.parameter, options) / options.control_period_s;
    s.power_w = sum_abs_f[k] / n * s.v_ref;
    const bool moves = s.power_w > 0.0;
    s.score_roll_per_w = moves ? std::abs(s.wrench_per_unit[kRoll]) / s.power_w : 0.0;
    s.score_gait_per_w = moves ? s.gait_rms_rad_per_unit / s.power_w : 0.0;
  }
  summary.gait_time_s = gait_time;
  summary.aero_time_s = Seconds(t_loop) - gait_time;

  // Linear range: doubling then bisection on s (SI) against the re-solved wing.
  const auto t_linear = std::chrono::steady_clock::now();
  if (options.linear_range) {
    Wrench nominal_side[2];
    bool have_nominal[2] = {false, false};
    VectorX p = p0;
    for (int k = 0; k < ns; ++k) {
      SiteSensitivity& s = r.sites[k];
      const double slope = s.wrench_per_unit[kRoll] * s.per_si;  // N·m per SI unit
      if (slope == 0.0) {
        s.linear_range = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      const int side = SideIndex(s.site.side);
      if (!have_nominal[side]) {
        nominal_side[side] = EvaluateWingCycle(model, s.site.side, p0, n).wrench;
        have_nominal[side] = true;
      }
      const int pk = s.site.parameter;
      auto within = [&](double stroke) {
        for (double sign : {1.0, -1.0}) {
          p[pk] = p0[pk] + sign * stroke;
          const WingCycle wc = EvaluateWingCycle(model, s.site.side, p, n);
          p[pk] = p0[pk];
          if (wc.termination != Termination::kConverged) return false;
          const double change = wc.wrench[kRoll] - nominal_side[side][kRoll];
          const double predicted = sign * stroke * slope;
          if (!(std::abs(change - predicted) <= options.linear_range_tolerance *
                                                    std::abs(predicted))) {
            return false;
          }
        }
        return true;
      };
      const double s_max = model.Stroke(pk, options);
      double lo = 0.0, hi = s_max / 64.0;
      if (within(hi)) {
        lo = hi;
        hi = s_max;
        while (lo < s_max) {
          const double next = std::min(2.0 * lo, s_max);
          if (!within(next)) {
            hi = next;
            break;
          }
          lo = next;
        }
      }
      if (lo < s_max) {
        for (int b = 0; b < options.linear_range_bisections; ++b) {
          const double mid = 0.5 * (lo + hi);
          (within(mid) ? lo : hi) = mid;
        }
      }
      s.linear_range = lo * s.per_si;
    }
  }
  summary.linear_range_time_s = Seconds(t_linear);

  // Ranks: best score first; ties by name, then left before right.
  auto assign_ranks = [&](auto score, auto rank) {
    std::vector<int> order(ns);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      const SiteSensitivity& x = r.sites[a];
      const SiteSensitivity& y = r.sites[b];
      if (score(x) != score(y)) return score(x) > score(y);
      if (x.name != y.name) return x.name < y.name;
      return SideIndex(x.site.side) < SideIndex(y.site.side);
    });
    for (int i = 0; i < ns; ++i) rank(r.sites[order[i]]) = i + 1;
  };
  assign_ranks([](const SiteSensitivity& s) { return s.score_roll_per_w; },
               [](SiteSensitivity& s) -> int& { return s.rank_roll; });
  assign_ranks([](const SiteSensitivity& s) { return s.score_gait_per_w; },
               [](SiteSensitivity& s) -> int& { return s.rank_gait; });

  summary.termination = Termination::kConverged;
  summary.total_time_s = Seconds(t_start);
  return summary;
}

}  // namespace primer::sensitivity
