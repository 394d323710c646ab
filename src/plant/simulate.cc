#include "plant/simulate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include <Eigen/Geometry>

#include "common/units.h"

namespace primer::plant {

PlantWorkspace::PlantWorkspace(const PlantModel& model)
    : dynamics(model),
      k1(VectorX::Zero(model.nx())),
      k2(VectorX::Zero(model.nx())),
      k3(VectorX::Zero(model.nx())),
      k4(VectorX::Zero(model.nx())),
      stage(VectorX::Zero(model.nx())) {}

void InstantOutputs::CopyFrom(const DynamicsWorkspace<double>& d) {
  for (int side = 0; side < 2; ++side) {
    for (int j = 0; j < 2; ++j) {
      joint_angle_rad(side, j) = d.joint_angle[side][j];
      joint_torque_nm(side, j) = d.joint_torque[side][j];
    }
  }
  motor_torque_nm = d.motor_torque;
  aero_force_B_n = d.aero_force_B;
  aero_moment_B_nm = d.aero_moment_B;
  lift_over_weight = d.lift_over_weight;
  damping_power_w = d.damping_power_w;
  stand_force_B_n = d.stand_wrench.head<3>();
  stand_torque_B_nm = d.stand_wrench.tail<3>();
  circulation_m2ps = d.aero.unsteady.circulation;
}

namespace {

bool StateOk(const PlantOptions& options, const Eigen::Ref<const VectorX>& x) {
  if (!x.allFinite()) return false;
  if (x.segment<3>(StateLayout::kVelocity).norm() > options.max_speed_mps) return false;
  if (x.segment<3>(StateLayout::kBodyRate).norm() > options.max_rate_radps) return false;
  if (std::abs(x[StateLayout::kCrankRate]) > options.max_rate_radps) return false;
  return true;
}

}  // namespace

Termination Step(const PlantModel& model, const PlantOptions& options,
                 const Eigen::Ref<const VectorX>& u, double dt, bool with_outputs,
                 Eigen::Ref<VectorX> x, PlantWorkspace* ws) {
  DynamicsWorkspace<double>* d = &ws->dynamics;
  if (!EvaluateDynamics<double>(model, options, x, u, with_outputs, d, ws->k1)) {
    return Termination::kInfeasible;
  }
  if (with_outputs) ws->start.CopyFrom(*d);
  ws->stage = x + (0.5 * dt) * ws->k1;
  if (!EvaluateDynamics<double>(model, options, ws->stage, u, false, d, ws->k2)) {
    return Termination::kInfeasible;
  }
  ws->stage = x + (0.5 * dt) * ws->k2;
  if (!EvaluateDynamics<double>(model, options, ws->stage, u, false, d, ws->k3)) {
    return Termination::kInfeasible;
  }
  ws->stage = x + dt * ws->k3;
  if (!EvaluateDynamics<double>(model, options, ws->stage, u, false, d, ws->k4)) {
    return Termination::kInfeasible;
  }
  x += (dt / 6.0) * (ws->k1 + 2.0 * ws->k2 + 2.0 * ws->k3 + ws->k4);
  const double norm = x.segment<4>(StateLayout::kAttitude).norm();
  if (std::isfinite(norm) && norm > 0.0) x.segment<4>(StateLayout::kAttitude) /= norm;
  return StateOk(options, x) ? Termination::kConverged : Termination::kNumericalFailure;
}

namespace {

// One sample, everything at time t: the state x and the outputs evaluated at x.
void Record(const PlantModel& model, double t, const Eigen::Ref<const VectorX>& x,
            const Eigen::Ref<const VectorX>& u, const InstantOutputs& d, const Vector3d& att,
            TrajectorySample* s) {
  s->time_s = t;
  s->position_m = x.segment<3>(StateLayout::kPosition);
  s->velocity_mps = x.segment<3>(StateLayout::kVelocity);
  s->roll_deg = RadiansToDegrees(att[0]);
  s->pitch_deg = RadiansToDegrees(att[1]);
  s->yaw_deg = RadiansToDegrees(att[2]);
  s->body_rates_radps = x.segment<3>(StateLayout::kBodyRate);
  s->quaternion = x.segment<4>(StateLayout::kAttitude);
  const Matrix3d r = RotationFromQuaternion(s->quaternion);
  s->nose_up = r(2, 0);
  s->left_up = r(2, 1);
  s->top_up = r(2, 2);
  s->crank_rad = x[StateLayout::kCrank];
  s->crank_rate_radps = x[StateLayout::kCrankRate];
  const int ns = model.num_sites();
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < ns; ++k) {
      s->primer_length_m(side, k) = x[model.layout().PrimerIndex(side, k)];
      s->primer_command_m(side, k) = u[side * ns + k];
    }
  }
  s->joint_angle_rad = d.joint_angle_rad;
  s->joint_torque_nm = d.joint_torque_nm;
  s->motor_torque_nm = d.motor_torque_nm;
  s->aero_force_B_n = d.aero_force_B_n;
  s->aero_moment_B_nm = d.aero_moment_B_nm;
  s->lift_over_weight = d.lift_over_weight;
  s->damping_power_w = d.damping_power_w;
  s->stand_force_B_n = d.stand_force_B_n;
  s->stand_torque_B_nm = d.stand_torque_B_nm;
  s->circulation_m2ps = d.circulation_m2ps;
}

std::string Str(double v) { return ::primer::internal::Concatenate(v); }

// Shifts a by whole turns to lie within π of reference.
double Nearest(double a, double reference) {
  return a - 2.0 * kPi * std::round((a - reference) / (2.0 * kPi));
}

}  // namespace

Vector3d ContinuousAttitude(const Vector4d& q, const Vector3d& previous) {
  const Vector3d a = AttitudeFromQuaternion(q);
  const Vector3d b(a[0] + kPi, kPi - a[1], a[2] + kPi);
  Vector3d best;
  double best_distance = std::numeric_limits<double>::infinity();
  for (const Vector3d& c : {a, b}) {
    const Vector3d shifted(Nearest(c[0], previous[0]), Nearest(c[1], previous[1]),
                           Nearest(c[2], previous[2]));
    const double distance = (shifted - previous).squaredNorm();
    if (distance < best_distance) {
      best_distance = distance;
      best = shifted;
    }
  }
  return best;
}

SimulationSummary Simulate(const PlantModel& model, const PlantOptions& options,
                           const Eigen::Ref<const VectorX>& x0, const Controller& controller,
                           double duration_s, Trajectory* trajectory) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(x0.size() == model.nx(), "Simulate: initial state has size ", x0.size(),
                      ", must be nx = ", model.nx());
  PRIMER_THROW_UNLESS(std::isfinite(duration_s) && duration_s > 0.0, "Simulate: duration_s = ",
                      Str(duration_s), ", must be > 0");
  PRIMER_THROW_UNLESS(static_cast<bool>(controller), "Simulate: no controller given");
  PRIMER_THROW_UNLESS(StateRespectsStand(options.stand, x0),
                      "Simulate: the initial state moves a coordinate the stand holds (",
                      options.stand.Describe(), "); start from ApplyStand(stand, x)");
  const auto start = std::chrono::steady_clock::now();
  SimulationSummary summary;
  const double dt = options.time_step_s;
  const int n_steps = static_cast<int>(std::ceil(duration_s / dt - 1e-9));
  const int control_every =
      std::max(1, static_cast<int>(std::lround(options.controller_period_s / dt)));
  summary.duration_requested_s = duration_s;
  summary.time_step_s = dt;
  summary.steps_requested = n_steps;
  if (trajectory != nullptr) {
    trajectory->site_names.clear();
    for (int k = 0; k < model.num_sites(); ++k) trajectory->site_names.push_back(model.site_name(k));
    trajectory->samples.clear();
    trajectory->samples.reserve(n_steps / options.decimation + 2);
  }
  PlantWorkspace ws(model);
  VectorX x = x0;
  VectorX u = model.NominalCommands();
  VectorX x_before = x;
  std::vector<double> time, roll_rate, roll, pitch;
  time.reserve(n_steps + 1);
  roll_rate.reserve(n_steps + 1);
  roll.reserve(n_steps + 1);
  pitch.reserve(n_steps + 1);
  // The continuous attitude, started from the plain Euler angles of x0.
  Vector3d attitude = AttitudeFromQuaternion(x.segment<4>(StateLayout::kAttitude));
  double lift_sum = 0.0;
  int steps = 0;
  Termination status = Termination::kConverged;
  auto note = [&](double t) {
    time.push_back(t);
    roll_rate.push_back(x[StateLayout::kBodyRate]);
    attitude = ContinuousAttitude(x.segment<4>(StateLayout::kAttitude), attitude);
    const Matrix3d r = RotationFromQuaternion(x.segment<4>(StateLayout::kAttitude));
    // The bank of the span axis (max_abs_roll_deg) and the tumble checks.
    roll.push_back(RadiansToDegrees(std::asin(std::clamp(r(2, 1), -1.0, 1.0))));
    pitch.push_back(RadiansToDegrees(attitude[1]));
    if (!summary.tumbled) {
      const double rate = x.segment<3>(StateLayout::kBodyRate).norm();
      if (r(2, 2) < 0.0) {
        summary.tumbled = true;
        summary.tumble_reason =
            "the body turned over (its top axis points below the horizontal: |pitch| or |roll| "
            "beyond 90 deg)";
      } else if (rate > kTumbleRateRadps) {
        summary.tumbled = true;
        summary.tumble_reason = "the body spins at |omega| = " + Str(rate) + " rad/s (beyond " +
                                Str(kTumbleRateRadps) + " rad/s)";
      }
      if (summary.tumbled) summary.tumble_time_s = t;
    }
  };
  if (!StateOk(options, x)) {
    status = Termination::kNumericalFailure;
    summary.message = "t = 0 s: initial state not finite or beyond the divergence guards";
  }
  for (; status == Termination::kConverged && steps < n_steps; ++steps) {
    const double t = steps * dt;
    if (steps % control_every == 0) {
      controller(t, x, u);
      PRIMER_THROW_UNLESS(u.allFinite(), "Simulate: the controller wrote a non-finite command at t = ",
                          Str(t), " s");
    }
    note(t);
    const bool record = steps % options.decimation == 0 && trajectory != nullptr;
    if (record) x_before = x;
    status = Step(model, options, u, dt, true, x, &ws);
    if (status == Termination::kInfeasible) {
      summary.message = "t = " + Str(t) + " s: " + ws.dynamics.failure;
      time.pop_back();
      roll_rate.pop_back();
      roll.pop_back();
      pitch.pop_back();
      break;
    }
    lift_sum += ws.start.lift_over_weight;
    if (record) {
      trajectory->samples.emplace_back();
      Record(model, t, x_before, u, ws.start, attitude, &trajectory->samples.back());
    }
    if (status != Termination::kConverged) {
      ++steps;
      summary.message = "t = " + Str((steps)*dt) + " s: state not finite or diverged";
      break;
    }
  }
  const double t_end = steps * dt;
  if (status == Termination::kConverged) {
    note(t_end);
    if (trajectory != nullptr) {
      VectorX scratch(model.nx());
      if (EvaluateDynamics<double>(model, options, x, u, true, &ws.dynamics, scratch)) {
        ws.start.CopyFrom(ws.dynamics);
        trajectory->samples.emplace_back();
        Record(model, t_end, x, u, ws.start, attitude, &trajectory->samples.back());
      }
    }
  }
  summary.termination = status;
  summary.steps = steps;
  summary.duration_s = t_end;
  summary.finite = x.allFinite();
  summary.final_state = x;
  summary.samples = trajectory != nullptr ? static_cast<int>(trajectory->samples.size()) : 0;
  summary.mean_lift_over_weight =
      steps > 0 ? lift_sum / steps : std::numeric_limits<double>::quiet_NaN();
  const double f = model.parameters().flapping_frequency_hz;
  if (!time.empty()) {
    int last_above = -1;
    double max_roll = 0.0;
    for (int i = 0; i < static_cast<int>(time.size()); ++i) {
      if (!(std::abs(roll_rate[i]) < 0.5)) last_above = i;
      if (std::isfinite(roll[i])) max_roll = std::max(max_roll, std::abs(roll[i]));
    }
    summary.max_abs_roll_deg = max_roll;
    if (last_above < 0) {
      summary.roll_rate_settle_cycles = 0.0;
    } else if (last_above + 1 < static_cast<int>(time.size())) {
      summary.roll_rate_settle_cycles = f * time[last_above + 1];
    }
    const double t_last = time.back();
    const double from = std::max(0.0, t_last - 1.0 / f);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (int i = 0; i < static_cast<int>(time.size()); ++i) {
      if (time[i] + 1e-12 < from) continue;
      lo = std::min(lo, pitch[i]);
      hi = std::max(hi, pitch[i]);
    }
    summary.pitch_oscillation_amplitude_deg = 0.5 * (hi - lo);
  }
  summary.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

SimulationSummary Simulate(const PlantModel& model, const PlantOptions& options,
                           const Eigen::Ref<const VectorX>& x0, const Eigen::Ref<const VectorX>& u,
                           double duration_s, Trajectory* trajectory) {
  PRIMER_THROW_UNLESS(u.size() == model.nu(), "Simulate: primer commands have size ", u.size(),
                      ", must be nu = ", model.nu());
  PRIMER_THROW_UNLESS(u.allFinite(), "Simulate: primer commands must be finite");
  const VectorX fixed = u;
  const Controller hold = [fixed](double, const Eigen::Ref<const VectorX>&,
                                  Eigen::Ref<VectorX> out) { out = fixed; };
  return Simulate(model, options, x0, hold, duration_s, trajectory);
}

std::string SimulationSummary::BriefReport() const {
  std::ostringstream out;
  out << "simulation: " << ToString(termination) << ", " << steps << " steps, "
      << duration_s << " s, mean lift/weight " << mean_lift_over_weight << ", wall "
      << wall_time_s << " s";
  if (!message.empty()) out << " (" << message << ")";
  if (tumbled) {
    out << "; TUMBLED at t = " << tumble_time_s << " s: " << tumble_reason
        << " (the flight diverges with this controller from this start; not usable)";
  }
  return out.str();
}

std::string SimulationSummary::FullReport() const {
  std::ostringstream out;
  out << BriefReport() << "\n"
      << "  duration requested / reached (s): " << duration_requested_s << " / " << duration_s
      << "\n  time step (s): " << time_step_s << "\n  steps requested / taken: "
      << steps_requested << " / " << steps << "\n  samples: " << samples
      << "\n  finite: " << (finite ? "yes" : "no")
      << "\n  mean lift/weight: " << mean_lift_over_weight << "\n  roll-rate settle (cycles): ";
  if (roll_rate_settle_cycles) {
    out << *roll_rate_settle_cycles;
  } else {
    out << "never";
  }
  out << "\n  max |roll| (deg): " << max_abs_roll_deg
      << "\n  tumbled: " << (tumbled ? "yes, at t = " + Str(tumble_time_s) + " s: " + tumble_reason : "no")
      << "\n  pitch oscillation amplitude (deg): " << pitch_oscillation_amplitude_deg
      << "\n  wall time (s): " << wall_time_s << "\n";
  return out.str();
}

bool SimulationSummary::IsUsable() const {
  return termination == Termination::kConverged && finite && !tumbled;
}

Mechanics EvaluateMechanics(const PlantModel& model, const PlantOptions& options,
                            const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>& u) {
  PRIMER_THROW_UNLESS(x.size() == model.nx() && u.size() == model.nu(),
                      "EvaluateMechanics: wrong state or input size");
  const PlantParameters& par = model.parameters();
  // Primer rates and joint rates, as the dynamics define them.
  DynamicsWorkspace<double> ws(model);
  VectorX x_dot(model.nx());
  PRIMER_THROW_UNLESS(EvaluateDynamics<double>(model, options, x, u, false, &ws, x_dot),
                      "EvaluateMechanics: ", ws.failure);
  const Matrix3d R = RotationFromQuaternion(x.segment<4>(StateLayout::kAttitude));
  const Vector3d p_W = x.segment<3>(StateLayout::kPosition);
  const Vector3d v_W = x.segment<3>(StateLayout::kVelocity);
  const Vector3d omega = x.segment<3>(StateLayout::kBodyRate);
  struct Part {
    double m;
    Vector3d c_W, v_W, h_W;  // CoM, its velocity, spin angular momentum (W)
  };
  std::vector<Part> parts;
  parts.push_back({par.body.mass_kg, p_W, v_W,
                   R * (par.body.inertia_kgm2.asDiagonal() * omega)});
  const Vector3d ex = Vector3d::UnitX();
  for (int side = 0; side < 2; ++side) {
    const double sigma = side == 0 ? 1.0 : -1.0;
    const Matrix3d mirror = Vector3d(1.0, sigma, 1.0).asDiagonal();
    const double t5 = ws.joint_angle[side][0], t6 = ws.joint_angle[side][1];
    const double t5d = ws.joint_rate[side][0], t6d = ws.joint_rate[side][1];
    const Matrix3d r5 = Eigen::AngleAxisd(t5, ex).toRotationMatrix();
    const Matrix3d r6 = Eigen::AngleAxisd(t6, ex).toRotationMatrix();
    const Vector3d w1 = r5 * model.elbow_H();
    const Vector3d coms[2] = {model.shoulder_B() + r5 * model.humerus_com_H(),
                              model.shoulder_B() + w1 + r6 * model.radius_com_R()};
    const Vector3d vrel[2] = {ex.cross(r5 * model.humerus_com_H()) * t5d,
                              ex.cross(w1) * t5d + ex.cross(r6 * model.radius_com_R()) * t6d};
    const Matrix3d rot[2] = {r5, r6};
    const double rates[2] = {t5d, t6d};
    for (int seg = 0; seg < 2; ++seg) {
      const MassProperties& mp = seg == 0 ? par.humerus : par.radius;
      const Vector3d r_B = mirror * coms[seg];
      const Vector3d v_rel_B = mirror * vrel[seg];
      const Matrix3d R_BS = mirror * rot[seg];
      const Matrix3d I_B = R_BS * mp.inertia_kgm2.asDiagonal() * R_BS.transpose();
      const Vector3d omega_i = omega + sigma * rates[seg] * ex;
      parts.push_back({mp.mass_kg, p_W + R * r_B, v_W + R * (omega.cross(r_B) + v_rel_B),
                       R * (I_B * omega_i)});
    }
  }
  // Kinetic energy: ½ m v² + ½ ωᵢ·Hᵢ (H in W, ω in W).
  Mechanics out;
  double m_total = 0.0;
  for (const Part& p : parts) {
    m_total += p.m;
    out.com_W += p.m * p.c_W;
    out.linear_momentum_W += p.m * p.v_W;
  }
  out.com_W /= m_total;
  const double g = options.gravity ? par.gravity_mps2 : 0.0;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const Part& p = parts[i];
    out.potential_j += p.m * g * p.c_W[2];
    out.angular_momentum_W += p.m * (p.c_W - out.com_W).cross(p.v_W) + p.h_W;
  }
  // Kinetic energy: translation of each CoM plus spin ½ ω_i · H_i.
  out.kinetic_j = 0.5 * par.body.mass_kg * v_W.squaredNorm() +
                  0.5 * omega.dot(par.body.inertia_kgm2.asDiagonal() * omega);
  for (int side = 0, i = 1; side < 2; ++side) {
    const double sigma = side == 0 ? 1.0 : -1.0;
    for (int seg = 0; seg < 2; ++seg, ++i) {
      const Vector3d omega_i_W = R * (omega + sigma * ws.joint_rate[side][seg] * ex);
      out.kinetic_j += 0.5 * parts[i].m * parts[i].v_W.squaredNorm() +
                       0.5 * omega_i_W.dot(parts[i].h_W);
    }
  }
  return out;
}

}  // namespace primer::plant
