#include "control/sqp_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>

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
  return qp.IsValid(why);
}

SqpSolver::SqpSolver(HermiteSimpsonTranscription* transcription)
    : transcription_(transcription) {
  PRIMER_THROW_UNLESS(transcription != nullptr, "SqpSolver: transcription is null");
  rate_matrix_ = transcription->inequality_matrix().ToSparse();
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
  const bool line_search = options.mode == SqpMode::kConverge;
  const int n = t.num_variables();

  auto evaluate = [&](const VectorX& point, bool jacobians) {
    const auto eval_start = Clock::now();
    t.Evaluate(point, jacobians);
    summary.evaluation_time_s += Seconds(eval_start);
    return std::isfinite(t.Cost()) && t.constraint_values().allFinite();
  };
  auto l1 = [&]() { return t.constraint_values().lpNorm<1>(); };

  VectorX point = z;
  if (!evaluate(point, true)) {
    summary.termination = Termination::kNumericalFailure;
    summary.message = "the cost or the defects are not finite at the start point";
  }
  summary.initial_cost = t.Cost();
  double penalty = 0.0;
  double last_step = std::numeric_limits<double>::infinity();
  VectorX trial(n);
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
    // The QP at the current point.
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
    summary.inner_iterations += std::max(0, qp_result_.iterations);
    summary.linear_solver_time_s += qp_result_.factor_time_s;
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
    if (qp_result_.termination != Termination::kConverged) {
      summary.termination = Termination::kNumericalFailure;
      summary.message = std::string("QP subproblem: ") +
                        std::string(ToString(qp_result_.termination));
      summary.log.push_back(row);
      break;
    }
    const VectorX& d = qp_result_.d;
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
    if (line_search) {
      penalty = std::max(penalty, 1.1 * InfNorm(qp_result_.y) + 1e-6);
      const double merit = t.Cost() + penalty * l1();
      const double slope = qp_.gradient.dot(d) - penalty * l1();
      for (int k = 0; k <= options.max_line_search_steps; ++k) {
        trial = point + alpha * d;
        const bool finite = evaluate(trial, k == 0);
        if (finite && t.Cost() + penalty * l1() <= merit + options.armijo * alpha * std::min(slope, 0.0)) {
          accepted = true;
          if (k > 0) evaluate(trial, true);
          break;
        }
        alpha *= 0.5;
      }
    } else {
      trial = point + d;
      accepted = evaluate(trial, true);
      if (!accepted) {
        summary.termination = Termination::kNumericalFailure;
        summary.message = "the cost or the defects are not finite after a full step";
        evaluate(point, false);
        break;
      }
    }
    if (!accepted) {
      summary.termination = Termination::kNoProgress;
      summary.message = "the line search found no decrease of the l1 merit function";
      evaluate(point, true);
      summary.log.push_back(row);
      break;
    }
    last_step = alpha * InfNorm(d);
    row.step_norm = last_step;
    row.step_length = alpha;
    summary.log.push_back(row);
    point = trial;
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
