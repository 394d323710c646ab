#include "control/mpc_controller.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include "common/error.h"
#include "control/bank_reference.h"
#include "control/ceres_reference.h"
#include "control/hermite_simpson.h"
#include "control/ipopt_solver.h"
#include "control/sqp_solver.h"

namespace primer::control {

std::string_view ToString(MpcSolver solver) {
  switch (solver) {
    case MpcSolver::kSqp:
      return "sqp";
    case MpcSolver::kIpopt:
      return "ipopt";
    case MpcSolver::kCeres:
      return "ceres";
  }
  PRIMER_DEMAND(false);
  return {};
}

MpcSolver MpcSolverFromString(std::string_view text) {
  if (text == "sqp") return MpcSolver::kSqp;
  if (text == "ipopt") return MpcSolver::kIpopt;
  if (text == "ceres") return MpcSolver::kCeres;
  PRIMER_THROW("MpcSolver: '", std::string(text), "' is not one of sqp, ipopt, ceres");
}

std::string_view ToString(MpcMode mode) {
  switch (mode) {
    case MpcMode::kRealTime:
      return "real_time";
    case MpcMode::kConverge:
      return "converge";
  }
  PRIMER_DEMAND(false);
  return {};
}

MpcMode MpcModeFromString(std::string_view text) {
  if (text == "real_time") return MpcMode::kRealTime;
  if (text == "converge") return MpcMode::kConverge;
  PRIMER_THROW("MpcMode: '", std::string(text), "' is not one of real_time, converge");
}

bool MpcOptions::IsValid(std::string* why) const {
  std::string problem;
  if (CheckFields(*this, &problem)) return true;
  if (why) *why = "MpcOptions: " + problem;
  return false;
}

double MpcLog::SolveTimeQuantile(double q) const {
  if (solves.empty()) return -1.0;
  std::vector<double> times;
  times.reserve(solves.size());
  for (const auto& s : solves) times.push_back(s.summary.solve_time_s);
  std::sort(times.begin(), times.end());
  const double rank = std::ceil(std::clamp(q, 0.0, 1.0) * times.size());
  const size_t index = static_cast<size_t>(std::max(1.0, rank)) - 1;
  return times[std::min(index, times.size() - 1)];
}

double MpcLog::MaxDefect() const {
  double worst = -1.0;
  for (const auto& s : solves) {
    const double d = s.summary.max_defect;
    worst = std::isfinite(d) ? std::max(worst, d) : std::numeric_limits<double>::infinity();
  }
  return worst;
}

int MpcLog::Failures() const {
  return static_cast<int>(
      std::count_if(solves.begin(), solves.end(), [](const MpcSolveRecord& s) { return s.failed; }));
}

double MpcLog::MeanIterations() const {
  if (solves.empty()) return -1.0;
  double sum = 0.0;
  for (const auto& s : solves) sum += s.summary.iterations;
  return sum / solves.size();
}

int MpcLog::InexactQpSteps() const {
  int sum = 0;
  for (const auto& s : solves) sum += std::max(0, s.summary.inexact_qp_steps);
  return sum;
}

namespace {

OcpConstraints MakeConstraints(const plant::PlantModel& model, const MpcOptions& options,
                               const MpcProblem& problem) {
  const int nx = problem.nx(), nu = model.nu(), ns = model.num_sites(), nv = problem.nu();
  const MatrixX& map = problem.control_map();
  const VectorX& offset = problem.control_offset();
  OcpConstraints c;
  c.duration = (options.horizon_nodes - 1) * options.node_spacing_s;
  c.x_initial = problem.ToScaled(model.InitialState());
  // The stroke of every plant command u_i = offset_i + M_i v, M_i one entry ±1 per row.
  c.u_lower = VectorX::Constant(nv, -std::numeric_limits<double>::infinity());
  c.u_upper = VectorX::Constant(nv, std::numeric_limits<double>::infinity());
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < ns; ++k) {
      const int i = side * ns + k;
      const double lo = model.site_min(k) / MpcProblem::kControlScale - offset[i];
      const double hi = model.site_max(k) / MpcProblem::kControlScale - offset[i];
      for (int j = 0; j < nv; ++j) {
        const double m = map(i, j);
        if (m == 0.0) continue;
        c.u_lower[j] = std::max(c.u_lower[j], std::min(lo / m, hi / m));
        c.u_upper[j] = std::min(c.u_upper[j], std::max(lo / m, hi / m));
      }
    }
  }
  // |u_i - p_i| ≤ margin τ ṗ_max (mm), two rows per plant command.
  const auto& par = model.parameters();
  const double lead =
      options.actuator_margin * par.primer_time_constant_s * par.primer_rate_limit_mps /
      MpcProblem::kControlScale;
  c.path_state = MatrixX::Zero(2 * nu, nx);
  c.path_control = MatrixX::Zero(2 * nu, nv);
  c.path_upper = VectorX::Constant(2 * nu, lead);
  for (int i = 0; i < nu; ++i) {
    c.path_control.row(i) = map.row(i);
    c.path_state(i, plant::StateLayout::kPrimers + i) = -1.0;
    c.path_upper[i] -= offset[i];
    c.path_control.row(nu + i) = -map.row(i);
    c.path_state(nu + i, plant::StateLayout::kPrimers + i) = 1.0;
    c.path_upper[nu + i] += offset[i];
  }
  return c;
}

CollocationOptions MakeCollocation(const MpcOptions& options) {
  CollocationOptions c;
  c.num_nodes = options.horizon_nodes;
  c.cost_quadrature = CostQuadrature::kNodes;
  return c;
}

}  // namespace

struct MpcController::Impl {
  Impl(const plant::PlantModel& m, const plant::PlantOptions& plant_options,
       const MpcOptions& options)
      : model(m),
        problem(m, plant_options, options.cost, options.primer_modes, options.predictor_states),
        transcription(&problem, MakeCollocation(options), MakeConstraints(m, options, problem)),
        sqp(&transcription) {
    const auto& par = m.parameters();
    lead = options.actuator_margin * par.primer_time_constant_s * par.primer_rate_limit_mps /
           MpcProblem::kControlScale;
  }

  // Node k's controls clipped to the stroke and to |u - p_k| ≤ lead (the start point then
  // satisfies the path constraints: the QP's interior point starts feasible). With the
  // differential mode only, each v_j is held within every plant command's lead interval
  // (their midpoint if the primer lengths leave no common interval).
  void ClipControls(VectorX* z, int k) {
    HermiteSimpsonTranscription& t = transcription;
    const int nu = t.nu();
    auto u = z->segment(t.control_offset(k), nu);
    const auto p = z->segment(t.state_offset(k) + plant::StateLayout::kPrimers, model.nu());
    if (problem.primer_modes() == MpcPrimerModes::kAll) {
      u = u.array().max(p.array() - lead).min(p.array() + lead).matrix();
    } else {
      const MatrixX& map = problem.control_map();
      const VectorX& offset = problem.control_offset();
      for (int j = 0; j < nu; ++j) {
        double lo = -std::numeric_limits<double>::infinity();
        double hi = std::numeric_limits<double>::infinity();
        for (int i = 0; i < map.rows(); ++i) {
          const double m = map(i, j);
          if (m == 0.0) continue;
          const double a = (p[i] - lead - offset[i]) / m, b = (p[i] + lead - offset[i]) / m;
          lo = std::max(lo, std::min(a, b));
          hi = std::min(hi, std::max(a, b));
        }
        u[j] = lo <= hi ? std::clamp(u[j], lo, hi) : 0.5 * (lo + hi);
      }
    }
    u = u.cwiseMax(t.variable_lower().segment(t.control_offset(k), nu))
            .cwiseMin(t.variable_upper().segment(t.control_offset(k), nu));
  }

  // States from x_0 (in z) forward under z's controls, linear between nodes, each node's
  // controls clipped (ClipControls) once its state is known.
  void Rollout(VectorX* z, int substeps) {
    HermiteSimpsonTranscription& t = transcription;
    const int nx = t.nx(), N = t.num_nodes();
    VectorX x = z->segment(t.state_offset(0), nx);
    VectorX k1(nx), k2(nx), k3(nx), k4(nx);
    const double h = t.Duration(*z) / (N - 1) / substeps;
    ClipControls(z, 0);
    for (int k = 0; k + 1 < N; ++k) {
      const VectorX u0 = z->segment(t.control_offset(k), t.nu());
      const VectorX u1 = z->segment(t.control_offset(k + 1), t.nu());
      auto control = [&](double s) -> VectorX { return u0 + (s / substeps) * (u1 - u0); };
      for (int s = 0; s < substeps; ++s) {
        problem.Dynamics(0.0, x, control(s), k1, nullptr, nullptr);
        problem.Dynamics(0.0, x + 0.5 * h * k1, control(s + 0.5), k2, nullptr, nullptr);
        problem.Dynamics(0.0, x + 0.5 * h * k2, control(s + 0.5), k3, nullptr, nullptr);
        problem.Dynamics(0.0, x + h * k3, control(s + 1.0), k4, nullptr, nullptr);
        x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      }
      if (!x.allFinite()) x = z->segment(t.state_offset(k), nx);
      z->segment(t.state_offset(k + 1), nx) = x;
      ClipControls(z, k + 1);
    }
  }
  double lead = 0.0;  // |u - p| bound of the path constraints (mm)

  const plant::PlantModel& model;
  MpcProblem problem;
  HermiteSimpsonTranscription transcription;
  SqpSolver sqp;
  bool initialized = false;
  bool custom_reference = false;
  MpcProblem::Reference base_reference;  // R_0(t), ω_0(t) before the bank (bank_reference.h)
  MpcProblem::Reference reference;       // MakeMpcReference's, before the sideslip feedback
  bool sideslip_feedback = false;
  double heading_offset_rad = 0.0, heading_rate_radps = 0.0, heading_time_s = 0.0;
  bool restart = true;
  VectorX command_m;
};

MpcController::MpcController(const plant::PlantModel& model,
                             const plant::PlantOptions& plant_options, const MpcOptions& options)
    : options_(options) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(plant_options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(options.solver != MpcSolver::kIpopt || HaveIpopt(),
                      "MpcOptions: solver = ipopt, but this build has no IPOPT");
  impl_ = std::make_unique<Impl>(model, plant_options, options);
}

MpcController::~MpcController() = default;

void MpcController::SetReference(MpcProblem::Reference reference) {
  PRIMER_THROW_UNLESS(static_cast<bool>(reference), "MpcController::SetReference: empty reference");
  PRIMER_THROW_UNLESS(!impl_->initialized,
                      "MpcController::SetReference: called after the first update");
  impl_->base_reference = std::move(reference);
  impl_->custom_reference = true;
}

HermiteSimpsonTranscription* MpcController::transcription() { return &impl_->transcription; }

MpcProblem* MpcController::problem() { return &impl_->problem; }

const VectorX& MpcController::Prepare(double time_s, const Eigen::Ref<const VectorX>& x) {
  Impl& m = *impl_;
  HermiteSimpsonTranscription& t = m.transcription;
  const int nx = t.nx(), nu = t.nu(), N = t.num_nodes();
  PRIMER_THROW_UNLESS(x.size() == m.model.nx() && x.allFinite(),
                      "MpcController: the state has size ", x.size(), " (expected ",
                      m.model.nx(), ") or is not finite");
  const VectorX x_scaled = m.problem.ToScaled(x);
  if (!m.initialized) {
    m.reference = MakeMpcReference(m.model, options_,
                                   m.custom_reference ? m.base_reference : MpcProblem::Reference{},
                                   x, time_s);
    m.problem.SetReference(m.reference);
    m.sideslip_feedback = m.custom_reference && options_.roll_target_deg != 0.0 &&
                          options_.roll_target_turn_rate_radps != 0.0 &&
                          options_.turn_sideslip_time_constant_s > 0.0;
    m.heading_time_s = time_s;
  }
  if (m.sideslip_feedback) {
    // The heading correction (MpcOptions::turn_sideslip_time_constant_s): integrate the last
    // rate to now, then the new rate from the measured sideslip, held over the horizon.
    m.heading_offset_rad += m.heading_rate_radps * (time_s - m.heading_time_s);
    m.heading_time_s = time_s;
    const Matrix3d r = plant::RotationFromQuaternion(
        x.segment<4>(plant::StateLayout::kAttitude).normalized());
    const Vector3d v_W = x.segment<3>(plant::StateLayout::kVelocity);
    const Vector3d v_B = r.transpose() * v_W;
    constexpr double kMinSpeed = 0.1;  // m/s: below it no sideslip is measured
    const double horizontal = std::hypot(v_W[0], v_W[1]);
    const double beta = horizontal > kMinSpeed ? v_B[1] / horizontal : 0.0;
    m.heading_rate_radps = beta / options_.turn_sideslip_time_constant_s;
    m.problem.SetReference([reference = m.reference, t_k = time_s, offset = m.heading_offset_rad,
                            rate = m.heading_rate_radps](double t, Matrix3d* a, Vector3d* w) {
      reference(t, a, w);
      *w += rate * a->row(2).transpose();
      *a = Eigen::AngleAxisd(offset + rate * (t - t_k), Vector3d::UnitZ()).toRotationMatrix() * *a;
    });
  }
  if (!m.initialized) {
    m.command_m = x.segment(plant::StateLayout::kPrimers, m.model.nu());
    m.initialized = true;
  }
  if (m.restart || z_.size() != t.num_variables() || !z_.allFinite()) {
    z_ = t.InitialGuess();
    const VectorX u_rest = m.problem.ControlsOf(x_scaled.segment(plant::StateLayout::kPrimers,
                                                                 m.model.nu()))
                               .cwiseMax(t.variable_lower().segment(t.control_offset(0), nu))
                               .cwiseMin(t.variable_upper().segment(t.control_offset(0), nu));
    for (int k = 0; k < N; ++k) z_.segment(t.control_offset(k), nu) = u_rest;
  } else {
    t.ShiftByOneNode(z_);
  }
  t.SetInitialState(x_scaled);
  t.SetInitialTime(time_s);
  z_.segment(t.state_offset(0), nx) = x_scaled;
  m.Rollout(&z_, options_.rollout_substeps);
  return z_;
}

void MpcController::Update(double time_s, const Eigen::Ref<const VectorX>& x,
                           Eigen::Ref<VectorX> u, MpcLog* log) {
  Impl& m = *impl_;
  HermiteSimpsonTranscription& t = m.transcription;
  const int nu = t.nu();
  PRIMER_THROW_UNLESS(u.size() == m.model.nu(), "MpcController::Update: u has size ", u.size(),
                      ", expected ", m.model.nu());
  Prepare(time_s, x);

  SolveSummary summary;
  const bool converge = options_.mode == MpcMode::kConverge;
  switch (options_.solver) {
    case MpcSolver::kSqp: {
      SqpOptions o;
      o.mode = converge ? SqpMode::kConverge : SqpMode::kRealTimeIteration;
      o.max_iterations = converge ? options_.max_iterations : options_.real_time_iterations;
      o.max_time_s = options_.max_solve_time_s;
      o.constraint_tolerance = options_.constraint_tolerance;
      o.accept_inexact_qp = true;
      summary = m.sqp.Solve(o, z_);
      break;
    }
    case MpcSolver::kIpopt: {
      IpoptOptions o;
      o.constraint_tolerance = options_.constraint_tolerance;
      o.max_iterations = converge ? options_.max_iterations : options_.real_time_iterations;
      o.max_time_s = options_.max_solve_time_s;
      summary = SolveWithIpopt(o, &t, z_);
      break;
    }
    case MpcSolver::kCeres: {
      CeresReferenceOptions o;
      o.constraint_tolerance = options_.constraint_tolerance;
      o.max_rounds = converge ? options_.max_iterations : options_.real_time_iterations;
      o.max_time_s = options_.max_solve_time_s;
      summary = SolveWithCeres(o, &t, z_);
      break;
    }
  }
  const VectorX first = z_.segment(t.control_offset(0), nu);
  bool failed;
  if (converge) {
    failed = !summary.IsUsable();
  } else {
    // A real-time update must have stepped (or started converged).
    failed = summary.termination != Termination::kConverged &&
             !(summary.termination == Termination::kIterationLimit && summary.iterations > 0);
  }
  failed = failed || !first.allFinite() || !z_.allFinite();
  m.restart = failed;
  if (!failed) {
    const VectorX lower = t.variable_lower().segment(t.control_offset(0), nu);
    const VectorX upper = t.variable_upper().segment(t.control_offset(0), nu);
    m.command_m =
        MpcProblem::kControlScale * m.problem.PlantCommands(first.cwiseMax(lower).cwiseMin(upper));
  }
  u = m.command_m;
  last_summary_ = summary;
  if (log) {
    MpcSolveRecord record;
    record.time_s = time_s;
    record.summary = std::move(summary);
    record.summary.log.clear();
    record.failed = failed;
    record.command_m = m.command_m;
    record.primer_m = x.segment(plant::StateLayout::kPrimers, m.model.nu());
    log->solves.push_back(std::move(record));
  }
}

MpcProblem::Reference MakeMpcReference(const plant::PlantModel& model, const MpcOptions& options,
                                       MpcProblem::Reference base,
                                       const Eigen::Ref<const VectorX>& x0, double start_s) {
  PRIMER_THROW_UNLESS(x0.size() == model.nx() && x0.allFinite(),
                      "MakeMpcReference: the state has size ", x0.size(), " (expected ",
                      model.nx(), ") or is not finite");
  constexpr double kDegToRad = M_PI / 180.0;
  const double target = options.roll_target_deg * kDegToRad;
  Vector3d axis_W;
  if (!base) {
    // The constant base: level, the first measured pitch and yaw, at rest.
    const Vector3d attitude =
        plant::AttitudeFromQuaternion(x0.segment<4>(plant::StateLayout::kAttitude).normalized());
    const Matrix3d start =
        plant::RotationFromQuaternion(plant::QuaternionFromAttitude(0.0, attitude[1], attitude[2]));
    base = [start](double, Matrix3d* a, Vector3d* w) {
      *a = start;
      w->setZero();
    };
    axis_W = start.col(0);
  } else {
    axis_W = MeanNoseAxis(base, start_s, 1.0 / model.parameters().flapping_frequency_hz);
  }
  if (target == 0.0) return base;
  return BankedReference(std::move(base), axis_W, target, options.roll_target_time_constant_s,
                         start_s, options.roll_target_turn_rate_radps);
}

MpcProblem::Reference TrackTrajectory(std::shared_ptr<const plant::Trajectory> trajectory) {
  PRIMER_THROW_UNLESS(trajectory != nullptr && !trajectory->samples.empty(),
                      "TrackTrajectory: the trajectory has no samples");
  return [trajectory](double t, Matrix3d* attitude, Vector3d* rate) {
    const auto& samples = trajectory->samples;
    // The first sample after t (samples are in time order), then the interval before it.
    const auto after = std::upper_bound(
        samples.begin(), samples.end(), t,
        [](double time, const plant::TrajectorySample& s) { return time < s.time_s; });
    const std::size_t j = std::min<std::size_t>(after - samples.begin(), samples.size() - 1);
    const std::size_t i = j > 0 ? j - 1 : 0;
    const double span = samples[j].time_s - samples[i].time_s;
    const double w = span > 0.0 ? std::clamp((t - samples[i].time_s) / span, 0.0, 1.0) : 0.0;
    const Vector4d q =
        ((1.0 - w) * samples[i].quaternion + w * samples[j].quaternion).normalized();
    *attitude = plant::RotationFromQuaternion(q);
    *rate = (1.0 - w) * samples[i].body_rates_radps + w * samples[j].body_rates_radps;
  };
}

plant::Controller MakeMpcController(const plant::PlantModel& model,
                                    const plant::PlantOptions& plant_options,
                                    const MpcOptions& options, MpcLog* log,
                                    MpcProblem::Reference reference) {
  auto controller = std::make_shared<MpcController>(model, plant_options, options);
  if (reference) controller->SetReference(std::move(reference));
  return [controller, log](double time_s, const Eigen::Ref<const VectorX>& x,
                           Eigen::Ref<VectorX> u) { controller->Update(time_s, x, u, log); };
}

}  // namespace primer::control
