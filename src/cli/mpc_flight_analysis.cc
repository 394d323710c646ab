#include "cli/mpc_flight_analysis.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Geometry>

#include "common/error.h"
#include "control/bank_reference.h"
#include "sensitivity/sensitivity.h"

namespace primer::cli {

namespace {

// Samples per crank cycle of the authority's cycles.
constexpr int kAuthoritySamples = 120;

}  // namespace

double RollTargetTurnRate(const std::string& turn, const plant::PlantModel& model,
                          const plant::PlantOptions& options, const plant::Trajectory& reference,
                          const control::MpcOptions& mpc) {
  PRIMER_THROW_UNLESS(turn == "none" || turn == "coordinated", "--roll-target-turn = '", turn,
                      "', must be one of: none, coordinated");
  if (turn == "none" || mpc.roll_target_deg == 0.0) return 0.0;
  PRIMER_THROW_UNLESS(options.stand.kind == plant::StandKind::kFree,
                      "--roll-target-turn coordinated needs free flight (on a stand the body "
                      "does not fly a path)");
  const double period = 1.0 / model.parameters().flapping_frequency_hz;
  Vector3d nose = Vector3d::Zero(), velocity = Vector3d::Zero();
  int n = 0;
  for (const plant::TrajectorySample& s : reference.samples) {
    if (s.time_s >= reference.samples.front().time_s + period - 1e-9) break;
    nose += plant::RotationFromQuaternion(s.quaternion).col(0);
    velocity += s.velocity_mps;
    ++n;
  }
  PRIMER_THROW_UNLESS(n > 0, "--roll-target-turn coordinated: the undisturbed run is empty");
  const double g = options.gravity ? model.parameters().gravity_mps2 : 0.0;
  return control::CoordinatedTurnRate(nose, velocity / n, g, mpc.roll_target_deg * M_PI / 180.0);
}

plant::Trajectory RepeatFirstCycle(const plant::Trajectory& run, double frequency_hz,
                                   double duration_s) {
  const std::size_t n = run.samples.size();
  if (n < 2) return run;
  const double dt = run.samples[1].time_s - run.samples[0].time_s;
  const double per = 1.0 / (frequency_hz * dt);
  const long m = std::lround(per);
  if (!(dt > 0.0) || m < 1 || std::abs(per - m) > 1e-6 || static_cast<std::size_t>(m) >= n) {
    return run;
  }
  const plant::TrajectorySample& first = run.samples[0];
  const plant::TrajectorySample& next = run.samples[m];
  const Vector3d shift = next.position_m - first.position_m;
  const double turn = next.crank_rad - first.crank_rad;
  plant::Trajectory out;
  out.site_names = run.site_names;
  const double t0 = first.time_s;
  for (long i = 0;; ++i) {
    const double t = t0 + static_cast<double>(i) * dt;
    if (t > t0 + duration_s + 0.5 * dt) break;
    const long k = i / m;
    plant::TrajectorySample s = run.samples[i % m];
    s.time_s = t;
    s.position_m += static_cast<double>(k) * shift;
    s.crank_rad += static_cast<double>(k) * turn;
    out.samples.push_back(std::move(s));
  }
  return out;
}

double MpcLeadM(const plant::PlantModel& model, const control::MpcOptions& options) {
  const auto& par = model.parameters();
  return options.actuator_margin * par.primer_time_constant_s * par.primer_rate_limit_mps;
}

nlohmann::json PrimerAuthorityJson(const plant::PlantModel& model, const plant::TrimSummary* trim) {
  using sensitivity::Side;
  const sensitivity::HeldFlight held = trim != nullptr ? sensitivity::HeldFlight::FromTrim(*trim)
                                                       : sensitivity::HeldFlight::FromPlant(model);
  const sensitivity::SensitivityModel sm(model, held);
  nlohmann::json j;
  j["reference"] = sm.reference().label + (trim != nullptr ? " at the trim's cycle means"
                                                           : " at the plant file's condition");
  j["speed_mps"] = held.speed_mps;
  j["pitch_deg"] = held.pitch_rad * 180.0 / M_PI;
  j["samples_per_cycle"] = kAuthoritySamples;
  j["step_mm"] = kAuthorityStepMm;
  j["definition"] =
      "change of the cycle-mean aerodynamic moment of both wings (body held, quasi-steady "
      "strips; pitch positive nose-down, roll positive left wing up) per mm: pitch per mm of "
      "symmetric change (both wings' site moved together), roll per mm of left-minus-right "
      "difference; central differences";
  const VectorX p0 = model.linkage().nominal_parameters();
  const double h = 1e-3 * kAuthorityStepMm;
  // Both wings' cycle-mean wrench with the site's parameter at p0 + left / p0 + right.
  auto wrench = [&](int parameter, double left, double right) {
    VectorX pl = p0, pr = p0;
    pl[parameter] += left;
    pr[parameter] += right;
    const sensitivity::WingCycle a = sensitivity::EvaluateWingCycle(sm, Side::kLeft, pl,
                                                                    kAuthoritySamples);
    const sensitivity::WingCycle b = sensitivity::EvaluateWingCycle(sm, Side::kRight, pr,
                                                                    kAuthoritySamples);
    sensitivity::Wrench w = sensitivity::Wrench::Constant(std::nan(""));
    if (a.termination == Termination::kConverged && b.termination == Termination::kConverged) {
      w = a.wrench + b.wrench;
    }
    return w;
  };
  nlohmann::json sites = nlohmann::json::object();
  for (int k = 0; k < model.num_sites(); ++k) {
    const int parameter = model.site_parameter(k);
    const double pitch = (wrench(parameter, h, h)[sensitivity::kPitch] -
                          wrench(parameter, -h, -h)[sensitivity::kPitch]) /
                         (2.0 * kAuthorityStepMm);
    // Left - right = +2h against -2h: a difference change of 4h.
    const double roll = (wrench(parameter, h, -h)[sensitivity::kRoll] -
                         wrench(parameter, -h, h)[sensitivity::kRoll]) /
                        (4.0 * kAuthorityStepMm);
    const double nominal = 1e3 * model.site_nominal(k);
    const double lo = 1e3 * model.site_min(k) - nominal, hi = 1e3 * model.site_max(k) - nominal;
    nlohmann::json s;
    s["pitch_moment_nm_per_mm_symmetric"] = pitch;
    s["roll_moment_nm_per_mm_difference"] = roll;
    s["nominal_mm"] = nominal;
    s["symmetric_stroke_mm"] = {lo, hi};
    s["differential_stroke_mm"] = std::min(-lo, hi);
    s["pitch_moment_at_symmetric_stroke_nm"] = {pitch * lo, pitch * hi};
    sites[model.site_name(k)] = s;
  }
  j["sites"] = sites;
  return j;
}

nlohmann::json AngleTrackingJson(const control::AngleTracking& t) {
  nlohmann::json j;
  j["max_abs_error_deg"] = t.max_abs_error_deg;
  j["rms_error_deg"] = t.rms_error_deg;
  j["max_abs_error_last_second_deg"] = t.max_abs_error_last_s_deg;
  j["max_abs_cycle_mean_error_deg"] = t.max_abs_cycle_mean_error_deg;
  j["final_cycle_mean_error_deg"] = t.final_cycle_mean_error_deg;
  j["cycle_end_s"] = t.cycle_end_s;
  j["cycle_mean_error_deg"] = t.cycle_mean_error_deg;
  return j;
}

nlohmann::json PitchRunJson(const plant::PlantModel& model, const plant::Trajectory& run,
                            const plant::Trajectory& reference, const control::MpcLog& log,
                            const control::MpcOptions& options) {
  const double f = model.parameters().flapping_frequency_hz;
  nlohmann::json j;
  j["primer_modes"] = std::string(control::ToString(options.primer_modes));
  j["duration_s"] = run.samples.empty() ? 0.0 : run.samples.back().time_s;
  j["pitch"] = AngleTrackingJson(control::TrackAngle(run, reference, control::EulerAngle::kPitch,
                                                     {}, f));
  const double lead = MpcLeadM(model, options);
  const control::PrimerLimitUsage u = control::MeasurePrimerLimits(model, log, lead);
  nlohmann::json limits;
  limits["updates"] = u.updates;
  limits["rate_bound_mm"] = 1e3 * lead;
  limits["rate_bound_mmps"] = 1e3 * lead / model.parameters().primer_time_constant_s;
  limits["any_at_stroke_fraction"] = u.any_at_stroke_fraction;
  limits["any_at_rate_bound_fraction"] = u.any_at_rate_fraction;
  nlohmann::json per = nlohmann::json::object();
  const int ns = model.num_sites();
  for (int i = 0; i < model.nu(); ++i) {
    per[std::string(i < ns ? "left " : "right ") + model.site_name(i % ns)] = {
        {"at_stroke_fraction", u.at_stroke_fraction[i]},
        {"at_rate_bound_fraction", u.at_rate_fraction[i]}};
  }
  limits["commands"] = per;
  nlohmann::json modes = nlohmann::json::object();
  for (int k = 0; k < ns; ++k) {
    modes[model.site_name(k)] = {{"max_symmetric_mm", u.max_symmetric_mm[k]},
                                 {"max_differential_mm", u.max_differential_mm[k]}};
  }
  limits["modes"] = modes;
  limits["definition"] =
      "per MPC update: a command within 1e-6 mm of its stroke end; |command - primer length| "
      "within 0.1 % of the MPC's rate bound (actuator_margin * time constant * rate limit, "
      "i.e. the primer moving at rate_bound_mmps); mode amplitudes (u_L + u_R)/2 - nominal and "
      "(u_L - u_R)/2 of the commands sent";
  j["limits"] = limits;
  return j;
}

plant::Trajectory ReferenceAttitudeRun(const control::MpcProblem::Reference& reference,
                                       const plant::Trajectory& run) {
  plant::Trajectory out;
  out.site_names = run.site_names;
  Vector3d previous = Vector3d::Zero();
  for (const plant::TrajectorySample& r : run.samples) {
    Matrix3d attitude;
    Vector3d rate;
    reference(r.time_s, &attitude, &rate);
    const Eigen::Quaterniond q(attitude);
    plant::TrajectorySample s;
    s.time_s = r.time_s;
    s.quaternion = Vector4d(q.w(), q.x(), q.y(), q.z());
    const Vector3d euler = plant::ContinuousAttitude(s.quaternion, previous);
    previous = euler;
    s.roll_deg = euler[0] * 180.0 / M_PI;
    s.pitch_deg = euler[1] * 180.0 / M_PI;
    s.yaw_deg = euler[2] * 180.0 / M_PI;
    s.body_rates_radps = rate;
    out.samples.push_back(std::move(s));
  }
  return out;
}

nlohmann::json BankRunJson(const plant::PlantModel& model, const plant::Trajectory& run,
                           const plant::Trajectory& orbit, const plant::Trajectory& mpc_reference,
                           const control::MpcOptions& options) {
  using control::EulerAngle;
  using control::TrackAngle;
  const double f = model.parameters().flapping_frequency_hz;
  nlohmann::json j;
  j["roll_target_deg"] = options.roll_target_deg;
  j["time_constant_s"] = options.roll_target_time_constant_s;
  j["turn_rate_radps"] = options.roll_target_turn_rate_radps;
  j["turn_rate_degps"] = options.roll_target_turn_rate_radps * 180.0 / M_PI;
  // (1 + s) e^{-s} = 0.02 at s = 5.8339.
  j["reference_within_2_percent_s"] = 5.8339 * options.roll_target_time_constant_s;
  j["roll_against_reference"] = AngleTrackingJson(
      TrackAngle(run, mpc_reference, EulerAngle::kRoll, {}, f));
  j["pitch_against_reference"] = AngleTrackingJson(
      TrackAngle(run, mpc_reference, EulerAngle::kPitch, {}, f));
  j["yaw_against_reference"] = AngleTrackingJson(
      TrackAngle(run, mpc_reference, EulerAngle::kYaw, {}, f));
  const double target = options.roll_target_deg;
  j["bank_against_target"] = AngleTrackingJson(
      TrackAngle(run, orbit, EulerAngle::kRoll, [target](double) { return target; }, f));
  // The attitude error angle θ = |log(R_refᵀ R)| (deg).
  const std::size_t n = std::min(run.samples.size(), mpc_reference.samples.size());
  double max_angle = 0.0, sum2 = 0.0, max_last = 0.0;
  const double t_end = n > 0 ? run.samples[n - 1].time_s : 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const Matrix3d r = plant::RotationFromQuaternion(run.samples[i].quaternion);
    const Matrix3d ref = plant::RotationFromQuaternion(mpc_reference.samples[i].quaternion);
    const double angle = Eigen::AngleAxisd(ref.transpose() * r).angle() * 180.0 / M_PI;
    max_angle = std::max(max_angle, angle);
    sum2 += angle * angle;
    if (run.samples[i].time_s >= t_end - 1.0) max_last = std::max(max_last, angle);
  }
  // The sideslip v_B,y (m/s): per whole gait cycle its mean, and the largest |mean|.
  {
    const double period = 1.0 / f;
    std::vector<double> ends, means;
    double sum = 0.0, worst = 0.0;
    int count = 0, cycle = 0;
    for (const plant::TrajectorySample& sample : run.samples) {
      const double v_y = (plant::RotationFromQuaternion(sample.quaternion).transpose() *
                          sample.velocity_mps)[1];
      const int k = static_cast<int>(std::floor(sample.time_s / period + 1e-9));
      if (k != cycle) {
        if (count > 0) {
          ends.push_back((cycle + 1) * period);
          means.push_back(sum / count);
          worst = std::max(worst, std::abs(sum / count));
        }
        cycle = k;
        sum = 0.0;
        count = 0;
      }
      sum += v_y;
      ++count;
    }
    j["sideslip"] = {{"definition", "body-y velocity v_B,y (m/s), mean over each whole gait cycle"},
                     {"cycle_end_s", ends},
                     {"cycle_mean_mps", means},
                     {"max_abs_cycle_mean_mps", worst},
                     {"final_cycle_mean_mps", means.empty() ? 0.0 : means.back()}};
  }
  j["attitude_error_angle"] = {{"max_deg", max_angle},
                               {"rms_deg", n > 0 ? std::sqrt(sum2 / n) : 0.0},
                               {"max_last_second_deg", max_last}};
  j["definition"] =
      "roll/pitch/yaw_against_reference: the run's Euler angles minus those of the MPC's "
      "reference R_ref(t) (the undisturbed orbit banked about its mean nose axis by the shaped "
      "command, turning if asked), sample by sample and as means over each whole gait cycle; "
      "attitude_error_angle: the rotation angle of R_ref^T R (yaw and this angle include the "
      "heading the turn's sideslip feedback adds to the reference, which is not in R_ref "
      "here; roll and pitch do not depend on it); bank_against_target: roll minus "
      "the undisturbed run's roll, minus the target (the Euler roll of the banked orbit "
      "differs from the bank about the nose axis within each cycle, as the orbit pitches)";
  return j;
}

}  // namespace primer::cli
