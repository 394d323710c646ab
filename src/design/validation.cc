#include "design/validation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <sstream>

#include "common/error.h"
#include "common/units.h"
#include "control/closed_loop_metrics.h"
#include "linkage/linkage.h"
#include "plant/trim.h"

namespace primer::design {
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return -1.0;
  std::sort(v.begin(), v.end());
  const double pos = q * (static_cast<double>(v.size()) - 1.0);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

// The bank angle from a quaternion (w, x, y, z): atan2(R(2,1), R(2,2)).
double Bank(const Vector4d& q) {
  const Matrix3d R = plant::RotationFromQuaternion(q);
  return std::atan2(R(2, 1), R(2, 2));
}

// f × the earliest sample time after which ok[i] holds to the end; -1 if the last is not ok.
double SettleCycles(const std::vector<bool>& ok, const std::vector<double>& t, double f) {
  if (ok.empty() || !ok.back()) return -1.0;
  int i = static_cast<int>(ok.size()) - 1;
  while (i > 0 && ok[i - 1]) --i;
  return t[i] * f;
}

}  // namespace

bool PdFactoryOptions::IsValid(std::string* why) const {
  std::string problem;
  if (CheckFields(*this, &problem)) return true;
  if (why != nullptr) *why = "PdFactoryOptions: " + problem;
  return false;
}

ControllerFactory MakePdFactory(const PdFactoryOptions& options) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  return [options](const ControllerContext& ctx) -> ControllerHandle {
    PRIMER_THROW_UNLESS(ctx.model != nullptr && ctx.evaluation != nullptr,
                        "PD factory: the context has no model or evaluation");
    const Evaluation& e = *ctx.evaluation;
    PRIMER_THROW_UNLESS(!e.sites.empty() && std::isfinite(e.sites[0].stroke_needed_mm) &&
                            e.sites[0].roll_per_mm != 0.0,
                        "PD factory: the candidate's first site has no roll authority");
    const SiteFigures& s = e.sites[0];
    const double omega0 = ctx.roll_rate_radps;
    PRIMER_THROW_UNLESS(omega0 > 0.0, "PD factory: the context's roll_rate_radps = ", omega0,
                        ", must be > 0");
    const double kp = std::copysign(
        options.gain_factor * MillimetresToMetres(s.stroke_needed_mm) / omega0, s.roll_per_mm);
    ControllerHandle h;
    h.name = "pd";
    // plant::MakeRollRatePd's law is δ = kp (target - p) - kd ṗ with kd >= 0: it is this law
    // when there is no bank term and the derivative term has the sign of kp.
    if (options.roll_angle_gain_per_s == 0.0 && (options.kd_m_per_radps2 == 0.0 || kp > 0.0)) {
      control::RollRatePdOptions pd;
      pd.site = s.name;
      pd.kp_m_per_radps = kp;
      pd.kd_m_per_radps2 = options.kd_m_per_radps2;
      h.controller = control::MakeRollRatePd(*ctx.model, pd);
      return h;
    }
    const plant::PlantModel& model = *ctx.model;
    int site = -1;
    for (int k = 0; k < model.num_sites(); ++k) {
      if (model.site_name(k) == s.name) site = k;
    }
    PRIMER_THROW_UNLESS(site >= 0, "PD factory: '", s.name, "' is not a primer site of the plant");
    const VectorX nominal = model.NominalCommands();
    const int ns = model.num_sites();
    const double a = options.roll_angle_gain_per_s;
    const double kd = options.kd_m_per_radps2 * (kp < 0 ? -1.0 : 1.0);
    struct State {
      bool first = true;
      double last_time = 0.0, last_rate = 0.0;
    };
    auto state = std::make_shared<State>();
    h.controller = [nominal, ns, site, kp, kd, a, state](double t, const Eigen::Ref<const VectorX>& x,
                                                       Eigen::Ref<VectorX> u) {
      const double p = x[plant::StateLayout::kBodyRate];
      const double bank = Bank(x.segment<4>(plant::StateLayout::kAttitude));
      double p_dot = 0.0;
      if (!state->first && t > state->last_time) p_dot = (p - state->last_rate) / (t - state->last_time);
      state->first = false;
      state->last_time = t;
      state->last_rate = p;
      const double delta = -kp * (p + a * bank) - kd * p_dot;
      u = nominal;
      u[site] += 0.5 * delta;
      u[ns + site] -= 0.5 * delta;
    };
    return h;
  };
}

ControllerFactory MakeMpcFactory(const control::MpcOptions& options) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  return [options](const ControllerContext& ctx) -> ControllerHandle {
    PRIMER_THROW_UNLESS(ctx.model != nullptr && ctx.options != nullptr,
                        "MPC factory: the context has no model or plant options");
    control::MpcProblem::Reference reference;
    if (ctx.reference_run != nullptr) reference = control::TrackTrajectory(ctx.reference_run);
    // The log outlives the flight through the lambdas' shared ownership.
    auto log = std::make_shared<control::MpcLog>();
    plant::Controller inner =
        control::MakeMpcController(*ctx.model, *ctx.options, options, log.get(), reference);
    ControllerHandle h;
    h.name = "mpc";
    h.controller = [inner, log](double t, const Eigen::Ref<const VectorX>& x,
                                Eigen::Ref<VectorX> u) { inner(t, x, u); };
    h.failures = [log] { return log->Failures(); };
    return h;
  };
}

std::string_view ToString(ScenarioStand stand) {
  return stand == ScenarioStand::kRollGimbal ? "roll_gimbal" : "free";
}

ScenarioStand ScenarioStandFromString(std::string_view text) {
  if (text == "roll_gimbal") return ScenarioStand::kRollGimbal;
  if (text == "free") return ScenarioStand::kFree;
  PRIMER_THROW("unknown scenario stand '", text, "' (valid: roll_gimbal, free)");
}

bool ValidationOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!CheckFields(*this, &problem)) {
    if (why != nullptr) *why = "ValidationOptions: " + problem;
    return false;
  }
  // Cross-field rules.
  std::ostringstream m;
  if (scenarios.empty()) m << "ValidationOptions: field 'scenarios' is empty, must list at least one";
  for (size_t i = 0; i < scenarios.size() && m.tellp() == 0; ++i) {
    if (scenarios[i].trim && scenarios[i].stand != ScenarioStand::kFree) {
      m << "ValidationOptions: field 'scenarios[" << i << "].trim' (" << scenarios[i].name
        << ") is true, must be free flight (the trim is of free flight)";
    }
  }
  if (m.tellp() == 0 && series_points == 1) {
    m << "ValidationOptions: field 'series_points' = 1, must be 0 (none) or >= 2";
  }
  if (m.tellp() == 0 && controller_period_s < time_step_s) {
    m << "ValidationOptions: field 'controller_period_s' = " << controller_period_s
      << ", must be >= time_step_s = " << time_step_s;
  }
  if (why != nullptr) *why = m.str();
  return m.tellp() == 0;
}

std::vector<int> DecimatedIndices(int n, int max_points) {
  PRIMER_THROW_UNLESS(max_points >= 2, "DecimatedIndices: max_points = ", max_points,
                      ", must be >= 2");
  std::vector<int> idx;
  if (n <= 0) return idx;
  const int m = std::min(n, max_points);
  if (m == 1) return {0};
  idx.reserve(m);
  const long long span = n - 1, den = m - 1;
  for (long long k = 0; k < m; ++k) idx.push_back(static_cast<int>((k * span + den / 2) / den));
  return idx;
}

FlightSeries DecimateFlight(const plant::Trajectory& flight, const plant::Trajectory* reference,
                            int max_points) {
  const std::vector<int> idx =
      DecimatedIndices(static_cast<int>(flight.samples.size()), max_points);
  FlightSeries s;
  s.site_names = flight.site_names;
  const int ns = static_cast<int>(flight.site_names.size());
  s.left_length_m.assign(ns, {});
  s.right_length_m.assign(ns, {});
  if (idx.empty()) return s;
  const plant::TrajectorySample& first = flight.samples.front();
  const bool with_ref = reference != nullptr && !reference->samples.empty();
  for (int i : idx) {
    const plant::TrajectorySample& x = flight.samples[i];
    double bank_ref = 0.0, pitch_ref = first.pitch_deg, yaw_ref = first.yaw_deg;
    if (with_ref) {
      const int j = std::min(i, static_cast<int>(reference->samples.size()) - 1);
      const plant::TrajectorySample& r = reference->samples[j];
      bank_ref = RadiansToDegrees(Bank(r.quaternion));
      pitch_ref = r.pitch_deg;
      yaw_ref = r.yaw_deg;
    }
    s.time_s.push_back(x.time_s);
    s.roll_error_deg.push_back(RadiansToDegrees(Bank(x.quaternion)) - bank_ref);
    s.pitch_error_deg.push_back(x.pitch_deg - pitch_ref);
    s.yaw_error_deg.push_back(x.yaw_deg - yaw_ref);
    s.roll_rate_radps.push_back(x.body_rates_radps[0]);
    for (int k = 0; k < ns; ++k) {
      s.left_length_m[k].push_back(x.primer_length_m(0, k));
      s.right_length_m[k].push_back(x.primer_length_m(1, k));
    }
  }
  return s;
}

std::string ValidationResult::BriefReport() const {
  std::ostringstream o;
  o << "validation (" << controller << "): " << primer::ToString(status);
  if (!reason.empty()) o << " — " << reason;
  for (const ScenarioResult& s : scenarios) {
    o << "\n  " << s.name << ": " << primer::ToString(s.status) << ", roll-rate settle "
      << s.roll_rate_settle_cycles << " cycles, attitude settle " << s.attitude_settle_cycles
      << " cycles, peak attitude error " << s.peak_attitude_error_deg << " deg, primer work "
      << s.primer_work_j << " J, peak primer force " << s.peak_primer_force_n << " N";
    if (!s.reason.empty()) o << " (" << s.reason << ")";
  }
  return o.str();
}

namespace {

ScenarioResult FlyScenario(const plant::PlantModel& model, const Scenario& sc,
                           const ValidationOptions& vo, const ControllerFactory& factory,
                           const Evaluation& evaluation, double roll_rate_radps,
                           std::string* controller_name,
                           std::unique_ptr<plant::TrimSummary>* trim_cache,
                           std::vector<FlownScenario>* flights) {
  const auto t0 = std::chrono::steady_clock::now();
  ScenarioResult res;
  res.name = sc.name;
  const plant::PlantParameters& par = model.parameters();
  const double f = par.flapping_frequency_hz;
  plant::PlantOptions po;
  po.time_step_s = vo.time_step_s;
  po.controller_period_s = vo.controller_period_s;
  if (sc.stand == ScenarioStand::kRollGimbal) {
    po.stand.kind = plant::StandKind::kWindTunnel;
    po.stand.freestream_speed_mps = par.initial.forward_speed_mps;
    po.stand.free_rotations = {true, false, false};
  } else {
    po.stand.kind = plant::StandKind::kFree;
  }
  auto fail = [&](Termination t, const std::string& why) {
    res.status = t;
    res.reason = why;
    res.wall_time_s = Seconds(t0);
    return res;
  };
  VectorX x0 = model.InitialState();
  if (sc.trim) {
    // One trim per candidate (free flight at the same step), shared by its scenarios.
    if (*trim_cache == nullptr) {
      plant::TrimOptions to;
      to.floquet = false;
      *trim_cache = std::make_unique<plant::TrimSummary>(plant::Trim(model, po, to));
    }
    const plant::TrimSummary& trim = **trim_cache;
    res.trim_orbit_residual = trim.orbit_residual;
    if (!trim.IsUsable()) {
      return fail(trim.termination == Termination::kConverged ? Termination::kNoProgress
                                                              : trim.termination,
                  "no trim: " + trim.message);
    }
    x0 = trim.initial_state;
  }
  VectorX x_ref = x0;
  plant::ApplyStand(po.stand, x_ref);
  x0[plant::StateLayout::kBodyRate + 0] += sc.roll_kick_radps;
  x0[plant::StateLayout::kBodyRate + 1] += sc.pitch_kick_radps;
  x0[plant::StateLayout::kBodyRate + 2] += sc.yaw_kick_radps;
  plant::ApplyStand(po.stand, x0);
  const double duration = sc.cycles / f;

  // The undisturbed reference (free flight only: its pitch is the target).
  auto ref_traj = std::make_shared<plant::Trajectory>();
  if (sc.stand == ScenarioStand::kFree) {
    // One wingbeat past the end for a predictive controller's horizon; if the undisturbed run
    // does not survive that far, the scenario's own duration (the reference then holds its last
    // sample over the horizon).
    plant::SimulationSummary rs = plant::Simulate(model, po, x_ref, model.NominalCommands(),
                                                  duration + 1.0 / f, ref_traj.get());
    if (!rs.IsUsable()) {
      *ref_traj = plant::Trajectory();
      rs = plant::Simulate(model, po, x_ref, model.NominalCommands(), duration, ref_traj.get());
    }
    if (!rs.IsUsable()) {
      return fail(rs.termination == Termination::kConverged ? Termination::kNumericalFailure
                                                            : rs.termination,
                  "the undisturbed reference flight failed: " + rs.BriefReport());
    }
  }

  ControllerHandle handle;
  ControllerContext ctx{&model, &po, &evaluation, roll_rate_radps,
                        sc.stand == ScenarioStand::kFree ? ref_traj : nullptr};
  try {
    handle = factory(ctx);
  } catch (const std::exception& ex) {
    return fail(Termination::kNumericalFailure, std::string("no controller: ") + ex.what());
  }
  if (!handle.controller) return fail(Termination::kNumericalFailure, "the factory made no controller");
  *controller_name = handle.name;
  res.solve_time_max_s = 0.0;
  std::vector<double> times;
  plant::Controller inner = handle.controller;
  plant::Controller timed = [&times, &inner](double t, const Eigen::Ref<const VectorX>& x,
                                            Eigen::Ref<VectorX> u) {
    const auto c0 = std::chrono::steady_clock::now();
    inner(t, x, u);
    times.push_back(Seconds(c0));
  };
  plant::Trajectory traj;
  plant::SimulationSummary sum;
  try {
    sum = plant::Simulate(model, po, x0, timed, duration, &traj);
  } catch (const std::exception& ex) {
    res.controller_calls = static_cast<int>(times.size());
    return fail(Termination::kNumericalFailure, std::string("the controller failed: ") + ex.what());
  }
  res.controller_calls = static_cast<int>(times.size());
  res.solve_time_p50_s = Percentile(times, 0.5);
  res.solve_time_p90_s = Percentile(times, 0.9);
  res.solve_time_p99_s = Percentile(times, 0.99);
  res.solve_time_max_s = times.empty() ? -1.0 : *std::max_element(times.begin(), times.end());
  res.solver_failures = handle.failures ? handle.failures() : 0;
  res.duration_s = sum.duration_s;
  res.tumbled = sum.tumbled;

  // Settling and attitude error over the recorded samples.
  const int n = static_cast<int>(traj.samples.size());
  const bool free = sc.stand == ScenarioStand::kFree;
  std::vector<bool> rate_ok(n), att_ok(n);
  std::vector<double> t(n);
  double peak_err = 0.0;
  const double band = vo.attitude_band_deg, rband = vo.rate_band_radps;
  for (int i = 0; i < n; ++i) {
    const plant::TrajectorySample& s = traj.samples[i];
    t[i] = s.time_s;
    const double bank = RadiansToDegrees(Bank(s.quaternion));
    const double p = s.body_rates_radps[0];
    double err = std::abs(bank);
    bool ok = std::abs(bank) <= band && std::abs(p) <= rband;
    if (free) {
      const int j = std::min(i, static_cast<int>(ref_traj->samples.size()) - 1);
      const double dpitch = std::abs(s.pitch_deg - ref_traj->samples[j].pitch_deg);
      err = std::max(err, dpitch);
      ok = ok && dpitch <= band && std::abs(s.body_rates_radps[2]) <= rband;
    }
    peak_err = std::max(peak_err, err);
    rate_ok[i] = std::abs(p) < rband;
    att_ok[i] = ok;
  }
  res.peak_attitude_error_deg = peak_err;
  res.roll_rate_settle_cycles = SettleCycles(rate_ok, t, f);
  res.attitude_settle_cycles = SettleCycles(att_ok, t, f);
  const control::PrimerLoads loads = control::ComputePrimerLoads(model, traj);
  res.primer_work_j = loads.work_j;
  res.peak_primer_force_n = loads.peak_force_n;
  if (vo.series_points > 0) {
    res.series = DecimateFlight(traj, free ? ref_traj.get() : nullptr, vo.series_points);
  }
  if (flights != nullptr) {
    flights->push_back({sc.name, traj, free ? *ref_traj : plant::Trajectory()});
  }
  res.wall_time_s = Seconds(t0);

  if (sum.termination != Termination::kConverged || !sum.finite) {
    return fail(sum.termination == Termination::kConverged ? Termination::kNumericalFailure
                                                           : sum.termination,
                "the flight stopped: " + sum.message);
  }
  if (sum.tumbled) return fail(Termination::kNumericalFailure, "tumbled: " + sum.tumble_reason);
  std::ostringstream cycles;  // "5", not std::to_string's "5.000000"
  cycles << sc.cycles;
  if (res.roll_rate_settle_cycles < 0.0) {
    return fail(Termination::kNoProgress,
                "the roll rate did not settle within " + cycles.str() + " cycles");
  }
  if (vo.require_attitude_settle && res.attitude_settle_cycles < 0.0) {
    return fail(Termination::kNoProgress,
                "the attitude did not settle within " + cycles.str() + " cycles");
  }
  res.status = Termination::kConverged;
  return res;
}

}  // namespace

ValidationResult ValidateDesign(const DesignProblem& problem, const Candidate& candidate,
                                const ValidationOptions& options, const ControllerFactory& factory,
                                std::vector<FlownScenario>* flights) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(static_cast<bool>(factory), "ValidateDesign: the controller factory is empty");
  ValidationResult out;
  auto finish = [&](Termination t, const std::string& reason) {
    out.status = t;
    out.reason = reason;
    out.wall_time_s = Seconds(t0);
    return out;
  };
  const Evaluation evaluation = problem.Evaluate(candidate);  // throws only for a malformed one
  if (evaluation.status != Termination::kConverged) {
    return finish(evaluation.status, "the screening failed: " + evaluation.reason);
  }
  const BuiltPlant built = problem.BuildPlant(candidate);
  if (built.status != Termination::kConverged) return finish(built.status, built.reason);
  const plant::PlantModel* model = built.model.get();
  out.worst_attitude_settle_cycles = 0.0;
  out.worst_peak_attitude_error_deg = 0.0;
  out.total_primer_work_j = 0.0;
  out.peak_primer_force_n = 0.0;
  Termination first = Termination::kConverged;
  std::string first_reason;
  std::unique_ptr<plant::TrimSummary> trim;
  for (const Scenario& sc : options.scenarios) {
    ScenarioResult r = FlyScenario(*model, sc, options, factory, evaluation,
                                   problem.options().roll_rate_to_stop_radps, &out.controller,
                                   &trim, flights);
    if (r.status != Termination::kConverged && first == Termination::kConverged) {
      first = r.status;
      first_reason = sc.name + ": " + r.reason;
    }
    if (r.attitude_settle_cycles < 0.0 || out.worst_attitude_settle_cycles < 0.0) {
      out.worst_attitude_settle_cycles = -1.0;
    } else {
      out.worst_attitude_settle_cycles =
          std::max(out.worst_attitude_settle_cycles, r.attitude_settle_cycles);
    }
    out.worst_peak_attitude_error_deg =
        std::max(out.worst_peak_attitude_error_deg, r.peak_attitude_error_deg);
    out.total_primer_work_j += std::max(0.0, r.primer_work_j);
    out.peak_primer_force_n = std::max(out.peak_primer_force_n, r.peak_primer_force_n);
    out.scenarios.push_back(std::move(r));
  }
  return finish(first, first_reason);
}

}  // namespace primer::design
