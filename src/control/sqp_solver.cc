#include "control/sqp_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <Eigen/LU>

#include "common/error.h"

namespace primer::control {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

double InfNorm(const VectorX& v) { return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0; }

}  // namespace

std::string_view ToString(SqpMode mode) {
  switch (mode) {
    case SqpMode::kConverge:
      return "converge";
    case SqpMode::kRealTimeIteration:
      return "real_time_iteration";
  }
  PRIMER_DEMAND(false);
  return {};
}

SqpMode SqpModeFromString(std::string_view text) {
  if (text == "converge") return SqpMode::kConverge;
  if (text == "real_time_iteration") return SqpMode::kRealTimeIteration;
  PRIMER_THROW("SqpMode: '", std::string(text), "' is not one of converge, real_time_iteration");
}

std::string_view ToString(KktSolver solver) {
  switch (solver) {
    case KktSolver::kAuto:
      return "auto";
    case KktSolver::kSparseLdl:
      return "sparse_ldl";
    case KktSolver::kCondensed:
      return "condensed";
  }
  PRIMER_DEMAND(false);
  return {};
}

KktSolver KktSolverFromString(std::string_view text) {
  if (text == "auto") return KktSolver::kAuto;
  if (text == "sparse_ldl") return KktSolver::kSparseLdl;
  if (text == "condensed") return KktSolver::kCondensed;
  PRIMER_THROW("KktSolver: '", std::string(text), "' is not one of auto, sparse_ldl, condensed");
}

std::string_view ToString(CondensedQp solver) {
  switch (solver) {
    case CondensedQp::kActiveSet:
      return "active_set";
    case CondensedQp::kInteriorPoint:
      return "interior_point";
  }
  PRIMER_DEMAND(false);
  return {};
}

CondensedQp CondensedQpFromString(std::string_view text) {
  if (text == "active_set") return CondensedQp::kActiveSet;
  if (text == "interior_point") return CondensedQp::kInteriorPoint;
  PRIMER_THROW("CondensedQp: '", std::string(text), "' is not one of active_set, interior_point");
}

bool SqpOptions::IsValid(std::string* why) const {
  using ::primer::internal::Concatenate;
  auto fail = [why](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (max_iterations < 1) {
    return fail(Concatenate("SqpOptions: max_iterations = ", max_iterations, ", must be >= 1"));
  }
  if (!(max_time_s > 0.0)) {
    return fail(Concatenate("SqpOptions: max_time_s = ", max_time_s, ", must be > 0"));
  }
  if (!(constraint_tolerance > 0.0)) {
    return fail(Concatenate("SqpOptions: constraint_tolerance = ", constraint_tolerance,
                            ", must be > 0"));
  }
  if (!(step_tolerance > 0.0)) {
    return fail(Concatenate("SqpOptions: step_tolerance = ", step_tolerance, ", must be > 0"));
  }
  if (!(hessian_regularization >= 0.0)) {
    return fail(Concatenate("SqpOptions: hessian_regularization = ", hessian_regularization,
                            ", must be >= 0"));
  }
  if (!(armijo > 0.0 && armijo < 0.5)) {
    return fail(Concatenate("SqpOptions: armijo = ", armijo, ", must be in (0, 0.5)"));
  }
  if (max_line_search_steps < 0) {
    return fail(Concatenate("SqpOptions: max_line_search_steps = ", max_line_search_steps,
                            ", must be >= 0"));
  }
  return qp.IsValid(why) && active_set.IsValid(why);
}

SqpSolver::SqpSolver(HermiteSimpsonTranscription* transcription)
    : transcription_(transcription) {
  PRIMER_THROW_UNLESS(transcription != nullptr, "SqpSolver: transcription is null");
  rate_matrix_ = transcription->inequality_matrix().ToSparse();
}

bool SqpSolver::CanCondense() const {
  const HermiteSimpsonTranscription& t = *transcription_;
  return static_cast<int>(t.initial_components().size()) == t.nx() && t.duration_index() < 0;
}

void SqpSolver::BuildCondensedQp(const VectorX& point, double regularization) {
  const HermiteSimpsonTranscription& t = *transcription_;
  const int N = t.num_nodes(), nx = t.nx(), nu = t.nu(), nz = nx + nu;
  const int n = t.num_variables(), m = N * nu;
  MatrixX& T = condensed_map_;
  VectorX& offset = condensed_offset_;
  T.setZero(n, m);
  offset.setZero(n);
  for (int k = 0; k < N; ++k) T.block(t.control_offset(k), k * nu, nu, nu).setIdentity();
  // Δx_0 = -(x_0 - x_initial): the first nx constraint rows.
  offset.segment(t.state_offset(0), nx) = -t.constraint_values().head(nx);
  Eigen::PartialPivLU<MatrixX> lu(nx);
  MatrixX rhs(nx, m);
  VectorX rhs_t(nx);
  MatrixX offset_term(nx, 1);
  for (int k = 0; k + 1 < N; ++k) {
    // x_k depends on u_0..u_k only (T is block lower triangular, x_0 fixed): its rows are
    // nonzero in columns [0, k nu + nu) for k >= 1 only, x_{k+1}'s in [0, (k+2) nu). The
    // defect's ∂d_k/∂x_k enters only times those columns and t's x_k: applied from the node
    // and midpoint Jacobians (DefectStateJacobianTimes), never formed.
    const int cols = (k + 2) * nu;
    const MatrixX& block = t.defect_jacobian(k);
    rhs.leftCols(cols).setZero();
    if (k > 0) {
      t.DefectStateJacobianTimes(k, T.block(t.state_offset(k), 0, nx, (k + 1) * nu),
                                 rhs.leftCols((k + 1) * nu));
    }
    rhs.middleCols(k * nu, nu) += block.middleCols(nx, nu);
    rhs.middleCols((k + 1) * nu, nu) += block.middleCols(nz + nx, nu);
    rhs_t = t.constraint_values().segment(t.defect_row(k), nx);
    if (offset.segment(t.state_offset(k), nx).any()) {  // Δx_0 = 0 when x_0 is the start
      t.DefectStateJacobianTimes(k, offset.segment(t.state_offset(k), nx), offset_term);
      rhs_t += offset_term.col(0);
    }
    lu.compute(block.middleCols(nz, nx));
    T.block(t.state_offset(k + 1), 0, nx, cols).noalias() = -lu.solve(rhs.leftCols(cols));
    offset.segment(t.state_offset(k + 1), nx).noalias() = -lu.solve(rhs_t);
  }
  // Cost: ½‖R + J_R (T v + t)‖² + ½ρ‖T v + t‖², J_R T and R + J_R t from J_R's dense blocks.
  const BlockSparseMatrix& j_r = t.residual_jacobian();
  MatrixX& jt = condensed_jt_;
  VectorX& r0 = condensed_r0_;
  jt.setZero(j_r.rows, m);
  r0 = t.residuals();
  for (const BlockSparseMatrix::Block& b : j_r.blocks) {
    const int rows = static_cast<int>(b.value.rows()), cols = static_cast<int>(b.value.cols());
    jt.middleRows(b.row, rows).noalias() += b.value * T.middleRows(b.col, cols);
    r0.segment(b.row, rows).noalias() += b.value * offset.segment(b.col, cols);
  }
  DenseQp& qp = dense_qp_;
  qp.hessian.noalias() = jt.transpose() * jt;
  qp.gradient.noalias() = jt.transpose() * r0;
  if (regularization > 0.0) {
    // TᵀT = Σ_k I (the rows of u_k) + T_x,kᵀ T_x,k over x_k's nonzero columns.
    qp.hessian.diagonal().array() += regularization;
    for (int k = 1; k < N; ++k) {
      const int cols = (k + 1) * nu;
      qp.hessian.topLeftCorner(cols, cols).noalias() +=
          regularization * T.block(t.state_offset(k), 0, nx, cols).transpose() *
          T.block(t.state_offset(k), 0, nx, cols);
    }
    qp.gradient.noalias() += regularization * T.transpose() * offset;
  }
  // Final conditions.
  const auto& final = t.final_components();
  qp.equality_matrix.resize(final.size(), m);
  qp.equality_rhs.resize(final.size());
  for (size_t r = 0; r < final.size(); ++r) {
    const int row = t.state_offset(N - 1) + final[r];
    qp.equality_matrix.row(r) = T.row(row);
    qp.equality_rhs[r] =
        -t.constraint_values()[t.defect_row(N - 1) + static_cast<int>(r)] - offset[row];
  }
  // Control bounds stay bounds on v; state bounds and rate limits become rows.
  qp.lower.resize(m);
  qp.upper.resize(m);
  for (int k = 0; k < N; ++k) {
    const int c = t.control_offset(k);
    qp.lower.segment(k * nu, nu) = t.variable_lower().segment(c, nu) - point.segment(c, nu);
    qp.upper.segment(k * nu, nu) = t.variable_upper().segment(c, nu) - point.segment(c, nu);
  }
  std::vector<int> rows;
  std::vector<double> signs, limits;
  for (int k = 0; k < N; ++k) {
    for (int i = 0; i < nx; ++i) {
      const int j = t.state_offset(k) + i;
      if (std::isfinite(t.variable_upper()[j])) {
        rows.push_back(j);
        signs.push_back(1.0);
        limits.push_back(t.variable_upper()[j] - point[j] - offset[j]);
      }
      if (std::isfinite(t.variable_lower()[j])) {
        rows.push_back(j);
        signs.push_back(-1.0);
        limits.push_back(-(t.variable_lower()[j] - point[j] - offset[j]));
      }
    }
  }
  const int ns = static_cast<int>(rows.size());
  const int nr = static_cast<int>(rate_matrix_.rows());
  MatrixX& gm = qp.inequality_matrix;
  VectorX& gu = qp.inequality_upper;
  gm.resize(ns + nr, m);
  gu.resize(ns + nr);
  for (int r = 0; r < ns; ++r) {
    gm.row(r) = signs[r] * T.row(rows[r]);
    gu[r] = limits[r];
  }
  if (nr) {
    gm.bottomRows(nr).noalias() = rate_matrix_ * T;
    gu.tail(nr) = t.inequality_upper() - rate_matrix_ * (point + offset);
  }
}

SolveSummary SqpSolver::Solve(const SqpOptions& options, Eigen::Ref<VectorX> z) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  HermiteSimpsonTranscription& t = *transcription_;
  PRIMER_THROW_UNLESS(z.size() == t.num_variables(), "SqpSolver::Solve: z has size ", z.size(),
                      ", expected ", t.num_variables());
  const auto start = Clock::now();
  SolveSummary summary;
  summary.backend = "sqp";
  summary.constraint_tolerance = options.constraint_tolerance;
  summary.iterations = 0;
  summary.inner_iterations = 0;
  summary.evaluation_time_s = 0.0;
  summary.linear_solver_time_s = 0.0;
  summary.inexact_qp_steps = 0;
  summary.qp_fallbacks = 0;
  const bool line_search = options.mode == SqpMode::kConverge;
  const int n = t.num_variables();

  const bool condensed = options.kkt_solver == KktSolver::kCondensed ||
                         (options.kkt_solver == KktSolver::kAuto && CanCondense());
  auto evaluate = [&](const VectorX& point, bool jacobians) {
    const auto eval_start = Clock::now();
    // The condensed step applies ∂d_k/∂x_k without forming it (BuildCondensedQp).
    t.Evaluate(point, jacobians, /*left_state_blocks=*/!condensed);
    summary.evaluation_time_s += Seconds(eval_start);
    return std::isfinite(t.Cost()) && t.constraint_values().allFinite();
  };
  auto l1 = [&]() { return t.constraint_values().lpNorm<1>(); };
  // J_R v from its dense blocks.
  auto residual_jacobian_times = [&](const VectorX& v) {
    VectorX out = VectorX::Zero(t.num_residuals());
    for (const BlockSparseMatrix::Block& b : t.residual_jacobian().blocks) {
      out.segment(b.row, b.value.rows()).noalias() += b.value * v.segment(b.col, b.value.cols());
    }
    return out;
  };

  VectorX point = z;
  // Whether the transcription holds the Jacobians at `point` (trial points are evaluated
  // without them; see the file comment, "Evaluations").
  bool have_jacobians = true;
  if (!evaluate(point, true)) {
    summary.termination = Termination::kNumericalFailure;
    summary.message = "the cost or the defects are not finite at the start point";
  }
  summary.initial_cost = t.Cost();
  double penalty = 0.0;
  double last_step = std::numeric_limits<double>::infinity();
  VectorX trial(n), step(n);
  PRIMER_THROW_UNLESS(!condensed || CanCondense(),
                      "SqpSolver::Solve: kkt_solver = condensed needs every initial state fixed "
                      "and a fixed horizon");
  qp_.lower.resize(n);
  qp_.upper.resize(n);
  while (summary.termination == Termination::kNotRun) {
    const double violation = t.MaxConstraintViolation();
    if (summary.iterations > 0 && violation <= options.constraint_tolerance &&
        last_step <= options.step_tolerance * (1.0 + InfNorm(point))) {
      summary.termination = Termination::kConverged;
      summary.message = "defects and step below tolerance";
      break;
    }
    if (summary.iterations >= options.max_iterations) {
      summary.termination = Termination::kIterationLimit;
      summary.message = "iteration limit";
      break;
    }
    if (Seconds(start) >= options.max_time_s) {
      summary.termination = Termination::kIterationLimit;
      summary.time_limit_reached = true;
      summary.message = "time limit";
      break;
    }
    if (!have_jacobians) {
      // The same values as the trial evaluation, now with the Jacobians.
      if (!evaluate(point, true)) {
        summary.termination = Termination::kNumericalFailure;
        summary.message = "the Jacobians are not finite at the accepted point";
        break;
      }
      have_jacobians = true;
    }
    // The QP at the current point, over all of z or condensed onto the control steps.
    const auto qp_start = Clock::now();
    if (condensed) {
      BuildCondensedQp(point, options.hessian_regularization);
      bool solved = false;
      if (options.condensed_qp == CondensedQp::kActiveSet) {
        active_set_solver_.Solve(dense_qp_, options.active_set, &qp_result_);
        solved = qp_result_.termination == Termination::kConverged;
        if (!solved) ++summary.qp_fallbacks;
      }
      if (!solved) condensed_qp_solver_.Solve(dense_qp_.ToSparse(), options.qp, &qp_result_);
      if (qp_result_.d.size() == dense_qp_.gradient.size()) {
        step.noalias() = condensed_map_ * qp_result_.d;
        step += condensed_offset_;
      }
    } else {
      const Eigen::SparseMatrix<double> j_r = t.residual_jacobian().ToSparse();
      qp_.hessian = Eigen::SparseMatrix<double>(j_r.transpose()) * j_r;
      if (options.hessian_regularization > 0.0) {
        Eigen::SparseMatrix<double> identity(n, n);
        identity.setIdentity();
        qp_.hessian += options.hessian_regularization * identity;
      }
      qp_.gradient.noalias() = j_r.transpose() * t.residuals();
      qp_.equality_matrix = t.constraint_jacobian().ToSparse();
      qp_.equality_rhs = -t.constraint_values();
      qp_.lower = t.variable_lower() - point;
      qp_.upper = t.variable_upper() - point;
      qp_.inequality_matrix = rate_matrix_;
      qp_.inequality_upper = t.inequality_upper();
      if (rate_matrix_.rows()) qp_.inequality_upper.noalias() -= rate_matrix_ * point;
      qp_solver_.Solve(qp_, options.qp, &qp_result_);
      step = qp_result_.d;
    }
    summary.linear_solver_time_s += Seconds(qp_start);
    summary.inner_iterations += std::max(0, qp_result_.iterations);
    SolveIteration row;
    row.iteration = summary.iterations;
    row.cost = t.Cost();
    row.max_defect = violation;
    row.qp_iterations = qp_result_.iterations;
    if (qp_result_.termination == Termination::kInfeasible) {
      summary.termination = Termination::kInfeasible;
      summary.message = "the linearized constraints and bounds are infeasible (Farkas certificate)";
      summary.log.push_back(row);
      break;
    }
    const bool inexact_qp =
        options.accept_inexact_qp && qp_result_.termination == Termination::kIterationLimit &&
        qp_result_.primal_residual >= 0.0 && qp_result_.primal_residual <= 1e-9 &&
        qp_result_.dual_residual >= 0.0 && qp_result_.dual_residual <= 1e-9 &&
        step.size() == n && step.allFinite();
    if (inexact_qp) ++summary.inexact_qp_steps;
    if (qp_result_.termination != Termination::kConverged && !inexact_qp) {
      // A QP that ran out of iterations or stalled says so; NaN or a failed factorization is
      // the numerical failure.
      const Termination qp = qp_result_.termination;
      summary.termination = qp == Termination::kIterationLimit || qp == Termination::kNoProgress
                                ? qp
                                : Termination::kNumericalFailure;
      summary.message = std::string("QP subproblem: ") +
                        std::string(ToString(qp_result_.termination));
      summary.log.push_back(row);
      break;
    }
    const VectorX& d = step;
    if (violation <= options.constraint_tolerance &&
        InfNorm(d) <= options.step_tolerance * (1.0 + InfNorm(point))) {
      // The point already satisfies the tolerances and the step would not move it.
      summary.termination = Termination::kConverged;
      summary.message = "defects and step below tolerance";
      summary.log.push_back(row);
      break;
    }
    double alpha = 1.0;
    bool accepted = false;
    double line_search_merit = 0.0, line_search_slope = 0.0;
    if (line_search) {
      // Penalty rule of Nocedal & Wright (18.36) with ρ = ½: the step is a descent direction
      // of the merit function without needing the defects' multipliers.
      const VectorX j_r_d = residual_jacobian_times(d);
      const double gradient_step = t.residuals().dot(j_r_d);
      const double curvature = j_r_d.squaredNorm() + options.hessian_regularization * d.squaredNorm();
      const double c1 = l1();
      if (c1 > 0.0) penalty = std::max(penalty, (gradient_step + 0.5 * curvature) / (0.5 * c1) + 1e-8);
      const double merit = t.Cost() + penalty * c1;
      const double slope = gradient_step - penalty * c1;
      line_search_merit = merit;
      line_search_slope = slope;
      for (int k = 0; k <= options.max_line_search_steps; ++k) {
        trial = point + alpha * d;
        const bool finite = evaluate(trial, false);
        if (finite && t.Cost() + penalty * l1() <= merit + options.armijo * alpha * std::min(slope, 0.0)) {
          accepted = true;
          break;
        }
        alpha *= 0.5;
      }
    } else {
      trial = point + d;
      accepted = evaluate(trial, false);
      if (!accepted) {
        summary.termination = Termination::kNumericalFailure;
        summary.message = "the cost or the defects are not finite after a full step";
        evaluate(point, false);
        break;
      }
    }
    if (!accepted && violation <= options.constraint_tolerance &&
        std::abs(line_search_slope) <= 1e-12 * (1.0 + std::abs(line_search_merit))) {
      // The step's predicted decrease is below what the merit function resolves in double
      // precision (Gauss–Newton converges linearly; its last steps are round-off for the merit).
      summary.termination = Termination::kConverged;
      summary.message = "feasible, and the step's predicted decrease is below round-off";
      evaluate(point, false);
      summary.log.push_back(row);
      break;
    }
    if (!accepted) {
      summary.termination = Termination::kNoProgress;
      summary.message = "the line search found no decrease of the l1 merit function";
      evaluate(point, false);
      summary.log.push_back(row);
      break;
    }
    last_step = alpha * InfNorm(d);
    row.step_norm = last_step;
    row.step_length = alpha;
    summary.log.push_back(row);
    point = trial;
    have_jacobians = false;
    ++summary.iterations;
  }
  z = point;
  summary.cost = t.Cost();
  summary.max_defect = t.MaxConstraintViolation();
  summary.max_bound_violation = t.MaxBoundViolation(point);
  summary.solve_time_s = Seconds(start);
  return summary;
}

}  // namespace primer::control
