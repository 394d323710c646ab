#include "control/ceres_reference.h"

#include <chrono>
#include <cmath>
#include <vector>

#include <ceres/ceres.h>

#include "common/error.h"

namespace primer::control {
namespace {

double InfNorm(const VectorX& v) { return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0; }

// The augmented-Lagrangian residuals of one round as one Ceres cost function over all of z.
class AugmentedLagrangianCost : public ceres::CostFunction {
 public:
  AugmentedLagrangianCost(HermiteSimpsonTranscription* t,
                          const Eigen::SparseMatrix<double, Eigen::RowMajor>* inequalities,
                          const VectorX* upper, const VectorX* y, const VectorX* mu, double rho,
                          double* evaluation_time)
      : t_(*t), g_(*inequalities), upper_(*upper), y_(*y), mu_(*mu), rho_(rho),
        evaluation_time_(evaluation_time) {
    set_num_residuals(t_.num_residuals() + t_.num_constraints() + static_cast<int>(g_.rows()));
    mutable_parameter_block_sizes()->push_back(t_.num_variables());
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int n = t_.num_variables();
    const int nr = t_.num_residuals(), nc = t_.num_constraints(), ni = static_cast<int>(g_.rows());
    const Eigen::Map<const VectorX> z(parameters[0], n);
    const bool jac = jacobians != nullptr && jacobians[0] != nullptr;
    const auto start = std::chrono::steady_clock::now();
    t_.Evaluate(z, jac);
    *evaluation_time_ +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!std::isfinite(t_.Cost()) || !t_.constraint_values().allFinite()) return false;
    const double s = std::sqrt(rho_);
    Eigen::Map<VectorX> r(residuals, nr + nc + ni);
    r.head(nr) = t_.residuals();
    r.segment(nr, nc) = s * (t_.constraint_values() + y_ / rho_);
    VectorX shifted;
    if (ni) {
      shifted = g_ * z - upper_ + mu_ / rho_;
      r.tail(ni) = s * shifted.cwiseMax(0.0);
    }
    if (jac) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> j(
          jacobians[0], nr + nc + ni, n);
      j.setZero();
      for (const auto& b : t_.residual_jacobian().blocks) {
        j.block(b.row, b.col, b.value.rows(), b.value.cols()) = b.value;
      }
      for (const auto& b : t_.constraint_jacobian().blocks) {
        j.block(nr + b.row, b.col, b.value.rows(), b.value.cols()) = s * b.value;
      }
      for (int row = 0; row < ni; ++row) {
        if (shifted[row] <= 0.0) continue;
        for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(g_, row); it; ++it) {
          j(nr + nc + row, it.col()) = s * it.value();
        }
      }
    }
    return true;
  }

 private:
  HermiteSimpsonTranscription& t_;
  const Eigen::SparseMatrix<double, Eigen::RowMajor>& g_;
  const VectorX& upper_;
  const VectorX& y_;
  const VectorX& mu_;
  double rho_;
  double* evaluation_time_;
};

}  // namespace

bool CeresReferenceOptions::IsValid(std::string* why) const {
  using ::primer::internal::Concatenate;
  auto fail = [why](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (max_rounds < 1) return fail(Concatenate("CeresReferenceOptions: max_rounds = ", max_rounds, ", must be >= 1"));
  if (!(initial_penalty > 0.0)) {
    return fail(Concatenate("CeresReferenceOptions: initial_penalty = ", initial_penalty, ", must be > 0"));
  }
  if (!(constraint_tolerance > 0.0)) {
    return fail(Concatenate("CeresReferenceOptions: constraint_tolerance = ", constraint_tolerance,
                            ", must be > 0"));
  }
  if (max_ceres_iterations < 1) {
    return fail(Concatenate("CeresReferenceOptions: max_ceres_iterations = ", max_ceres_iterations,
                            ", must be >= 1"));
  }
  if (!(max_time_s > 0.0)) {
    return fail(Concatenate("CeresReferenceOptions: max_time_s = ", max_time_s, ", must be > 0"));
  }
  return true;
}

SolveSummary SolveWithCeres(const CeresReferenceOptions& options,
                            HermiteSimpsonTranscription* transcription, Eigen::Ref<VectorX> z) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(transcription != nullptr, "SolveWithCeres: transcription is null");
  HermiteSimpsonTranscription& t = *transcription;
  PRIMER_THROW_UNLESS(z.size() == t.num_variables(), "SolveWithCeres: z has size ", z.size(),
                      ", expected ", t.num_variables());
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&]() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  SolveSummary summary;
  summary.backend = "ceres";
  summary.constraint_tolerance = options.constraint_tolerance;
  summary.iterations = 0;
  summary.inner_iterations = 0;
  summary.evaluation_time_s = 0.0;
  t.Evaluate(z, false);
  summary.initial_cost = t.Cost();
  // All inequalities in one set Ĝ z ≤ ĝ: the rate limits, then the finite bounds of z (Ceres'
  // own bounds stall its projected Levenberg–Marquardt steps once a bound is active).
  const int n = t.num_variables();
  std::vector<Eigen::Triplet<double>> triplets;
  std::vector<double> upper_values;
  for (const auto& b : t.inequality_matrix().blocks) triplets.emplace_back(b.row, b.col, b.value(0, 0));
  for (int i = 0; i < t.num_inequalities(); ++i) upper_values.push_back(t.inequality_upper()[i]);
  for (int i = 0; i < n; ++i) {
    if (std::isfinite(t.variable_upper()[i])) {
      triplets.emplace_back(static_cast<int>(upper_values.size()), i, 1.0);
      upper_values.push_back(t.variable_upper()[i]);
    }
    if (std::isfinite(t.variable_lower()[i])) {
      triplets.emplace_back(static_cast<int>(upper_values.size()), i, -1.0);
      upper_values.push_back(-t.variable_lower()[i]);
    }
  }
  const int ni = static_cast<int>(upper_values.size());
  Eigen::SparseMatrix<double, Eigen::RowMajor> rate(ni, n);
  rate.setFromTriplets(triplets.begin(), triplets.end());
  const VectorX upper = Eigen::Map<const VectorX>(upper_values.data(), ni);
  VectorX y = VectorX::Zero(t.num_constraints());
  VectorX mu = VectorX::Zero(ni);
  VectorX point = z;
  double rho = options.initial_penalty;
  double last_violation = std::numeric_limits<double>::infinity();
  auto rate_violation = [&](const VectorX& p) {
    return ni ? (rate * p - upper).cwiseMax(0.0).maxCoeff() : 0.0;
  };
  for (int round = 0; round < options.max_rounds; ++round) {
    if (elapsed() >= options.max_time_s) {
      summary.termination = Termination::kIterationLimit;
      summary.time_limit_reached = true;
      summary.message = "time limit";
      break;
    }
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    problem.AddResidualBlock(
        new AugmentedLagrangianCost(&t, &rate, &upper, &y, &mu, rho, &summary.evaluation_time_s),
        nullptr, point.data());
    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = ceres::DENSE_QR;
    solver_options.max_num_iterations = options.max_ceres_iterations;
    solver_options.function_tolerance = 1e-16;
    solver_options.gradient_tolerance = 1e-16;
    solver_options.parameter_tolerance = 1e-14;
    solver_options.max_solver_time_in_seconds = std::max(1e-3, options.max_time_s - elapsed());
    solver_options.logging_type = ceres::SILENT;
    ceres::Solver::Summary ceres_summary;
    ceres::Solve(solver_options, &problem, &ceres_summary);
    summary.inner_iterations += static_cast<int>(ceres_summary.iterations.size());
    summary.backend_status = static_cast<int>(ceres_summary.termination_type);
    ++summary.iterations;
    if (ceres_summary.termination_type == ceres::FAILURE ||
        ceres_summary.termination_type == ceres::USER_FAILURE) {
      summary.termination = Termination::kNumericalFailure;
      summary.message = "Ceres: " + ceres_summary.message;
      break;
    }
    t.Evaluate(point, false);
    const VectorX c = t.constraint_values();
    const double violation = std::max(InfNorm(c), rate_violation(point));
    y += rho * c;
    if (ni) mu = (mu + rho * (rate * point - upper)).cwiseMax(0.0);
    SolveIteration row;
    row.iteration = round;
    row.cost = t.Cost();
    row.max_defect = violation;
    row.qp_iterations = static_cast<int>(ceres_summary.iterations.size());
    summary.log.push_back(row);
    // A round whose Ceres solve converged is stationary for the updated multipliers
    // (∇J + J_cᵀ(y + ρc) = 0), so feasibility within tolerance is then the KKT point; after a
    // round that stopped short (NO_CONVERGENCE) another round is needed.
    const bool stationary = ceres_summary.termination_type == ceres::CONVERGENCE ||
                            ceres_summary.termination_type == ceres::USER_SUCCESS;
    if (stationary && violation <= options.constraint_tolerance) {
      summary.termination = Termination::kConverged;
      summary.message = "constraints within tolerance";
      break;
    }
    if (violation > 0.25 * last_violation) rho *= 10.0;
    last_violation = violation;
  }
  if (summary.termination == Termination::kNotRun) {
    summary.termination = Termination::kIterationLimit;
    summary.message = "augmented-Lagrangian round limit";
  }
  z = point;
  t.Evaluate(z, false);
  summary.cost = t.Cost();
  summary.max_defect = t.MaxConstraintViolation();
  summary.max_bound_violation = t.MaxBoundViolation(z);
  summary.solve_time_s = elapsed();
  return summary;
}

}  // namespace primer::control
