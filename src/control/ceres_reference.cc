#include "control/ceres_reference.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <utility>
#include <vector>

#include <ceres/ceres.h>

#include "common/error.h"

namespace primer::control {
namespace {

double InfNorm(const VectorX& v) { return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0; }

using RowMajorMatrixX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The augmented-Lagrangian residual of one round, r = [R; √ρ (c + y/ρ); √ρ max(0, Ĝ z - ĝ +
// μ/ρ)], and its Jacobian, evaluated once per point for every residual block: Ceres calls
// PrepareForEvaluation with the point already in the user's memory (z), then each block copies
// its rows.
class SharedEvaluation : public ceres::EvaluationCallback {
 public:
  SharedEvaluation(HermiteSimpsonTranscription* t,
                   const Eigen::SparseMatrix<double, Eigen::RowMajor>* inequalities,
                   const VectorX* upper, const double* z, double* evaluation_time)
      : t_(*t), g_(*inequalities), upper_(*upper), z_(z), evaluation_time_(evaluation_time),
        residuals_(num_rows()), jacobian_(num_rows(), t->num_variables()) {}

  int num_rows() const {
    return t_.num_residuals() + t_.num_constraints() + static_cast<int>(g_.rows());
  }
  // The round's multipliers and penalty (the next evaluation is a new point).
  void SetRound(const VectorX* y, const VectorX* mu, double rho) {
    y_ = y;
    mu_ = mu;
    rho_ = rho;
    valid_ = false;
  }
  void PrepareForEvaluation(bool jacobians, bool new_evaluation_point) override {
    if (valid_ && !new_evaluation_point && (!jacobians || with_jacobians_)) return;
    const int n = t_.num_variables();
    const int nr = t_.num_residuals(), nc = t_.num_constraints();
    const int ni = static_cast<int>(g_.rows());
    const Eigen::Map<const VectorX> z(z_, n);
    const auto start = std::chrono::steady_clock::now();
    t_.Evaluate(z, jacobians);
    *evaluation_time_ +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    valid_ = true;
    with_jacobians_ = jacobians;
    finite_ = std::isfinite(t_.Cost()) && t_.constraint_values().allFinite();
    if (!finite_) return;
    const double s = std::sqrt(rho_);
    residuals_.head(nr) = t_.residuals();
    residuals_.segment(nr, nc) = s * (t_.constraint_values() + *y_ / rho_);
    VectorX shifted;
    if (ni) {
      shifted = g_ * z - upper_ + *mu_ / rho_;
      residuals_.tail(ni) = s * shifted.cwiseMax(0.0);
    }
    if (!jacobians) return;
    jacobian_.setZero();
    for (const auto& b : t_.residual_jacobian().blocks) {
      jacobian_.block(b.row, b.col, b.value.rows(), b.value.cols()) = b.value;
    }
    for (const auto& b : t_.constraint_jacobian().blocks) {
      jacobian_.block(nr + b.row, b.col, b.value.rows(), b.value.cols()) = s * b.value;
    }
    for (int row = 0; row < ni; ++row) {
      if (shifted[row] <= 0.0) continue;
      for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(g_, row); it; ++it) {
        jacobian_(nr + nc + row, it.col()) = s * it.value();
      }
    }
  }
  bool finite() const { return finite_; }
  const VectorX& residuals() const { return residuals_; }
  const RowMajorMatrixX& jacobian() const { return jacobian_; }

 private:
  HermiteSimpsonTranscription& t_;
  const Eigen::SparseMatrix<double, Eigen::RowMajor>& g_;
  const VectorX& upper_;
  const double* z_;
  double* evaluation_time_;
  const VectorX* y_ = nullptr;
  const VectorX* mu_ = nullptr;
  double rho_ = 1.0;
  bool valid_ = false, with_jacobians_ = false, finite_ = false;
  VectorX residuals_;
  RowMajorMatrixX jacobian_;
};

// The parameter blocks of z: one per node ([x_k; u_k], contiguous) and T when free; or, dense,
// one block over all of z.
struct ParameterBlocks {
  std::vector<int> offset, size;
  int BlockOf(int column) const {
    int b = 0;
    while (b + 1 < static_cast<int>(offset.size()) && offset[b + 1] <= column) ++b;
    return b;
  }
};

// Rows [first, first + count) of the shared residual, over the parameter blocks their Jacobian
// can touch.
class RowBlockCost : public ceres::CostFunction {
 public:
  RowBlockCost(const SharedEvaluation* shared, const ParameterBlocks* blocks, int first,
               int count, std::vector<int> parameters)
      : shared_(*shared), blocks_(*blocks), first_(first), parameters_(std::move(parameters)) {
    set_num_residuals(count);
    for (int p : parameters_) mutable_parameter_block_sizes()->push_back(blocks_.size[p]);
  }

  bool Evaluate(double const* const*, double* residuals, double** jacobians) const override {
    if (!shared_.finite()) return false;
    const int count = num_residuals();
    Eigen::Map<VectorX>(residuals, count) = shared_.residuals().segment(first_, count);
    if (jacobians == nullptr) return true;
    for (std::size_t i = 0; i < parameters_.size(); ++i) {
      if (jacobians[i] == nullptr) continue;
      const int p = parameters_[i];
      Eigen::Map<RowMajorMatrixX>(jacobians[i], count, blocks_.size[p]) =
          shared_.jacobian().block(first_, blocks_.offset[p], count, blocks_.size[p]);
    }
    return true;
  }

 private:
  const SharedEvaluation& shared_;
  const ParameterBlocks& blocks_;
  int first_;
  std::vector<int> parameters_;
};

// The residual rows grouped by the parameter blocks their Jacobian structure touches (the
// transcription's block layout and Ĝ, fixed at set-up): consecutive rows with the same set
// form one Ceres residual block.
struct RowGroup {
  int first = 0, count = 0;
  std::vector<int> parameters;
};
std::vector<RowGroup> GroupRows(const HermiteSimpsonTranscription& t,
                                const Eigen::SparseMatrix<double, Eigen::RowMajor>& g,
                                const ParameterBlocks& blocks) {
  const int nr = t.num_residuals(), nc = t.num_constraints();
  const int rows = nr + nc + static_cast<int>(g.rows());
  std::vector<std::vector<int>> support(rows);
  auto add = [&](int row, int col, int num_rows, int num_cols) {
    const int b0 = blocks.BlockOf(col), b1 = blocks.BlockOf(col + num_cols - 1);
    for (int r = row; r < row + num_rows; ++r) {
      for (int b = b0; b <= b1; ++b) support[r].push_back(b);
    }
  };
  for (const auto& b : t.residual_jacobian().blocks) {
    add(b.row, b.col, static_cast<int>(b.value.rows()), static_cast<int>(b.value.cols()));
  }
  for (const auto& b : t.constraint_jacobian().blocks) {
    add(nr + b.row, b.col, static_cast<int>(b.value.rows()), static_cast<int>(b.value.cols()));
  }
  for (int row = 0; row < g.rows(); ++row) {
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(g, row); it; ++it) {
      add(nr + nc + row, static_cast<int>(it.col()), 1, 1);
    }
  }
  std::vector<RowGroup> groups;
  for (int r = 0; r < rows; ++r) {
    std::vector<int>& s = support[r];
    std::sort(s.begin(), s.end());
    s.erase(std::unique(s.begin(), s.end()), s.end());
    if (s.empty()) s.push_back(0);  // a row no variable enters: any block carries its 0s
    if (!groups.empty() && groups.back().parameters == s) {
      ++groups.back().count;
    } else {
      groups.push_back(RowGroup{r, 1, s});
    }
  }
  return groups;
}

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
  // Parameter blocks and residual blocks (fixed for every round).
  ParameterBlocks blocks;
  if (options.sparse) {
    for (int k = 0; k < t.num_nodes(); ++k) {
      blocks.offset.push_back(t.state_offset(k));
      blocks.size.push_back(t.nx() + t.nu());
    }
    if (t.duration_index() >= 0) {
      PRIMER_DEMAND(t.duration_index() == t.num_nodes() * (t.nx() + t.nu()));
      blocks.offset.push_back(t.duration_index());
      blocks.size.push_back(1);
    }
  } else {
    blocks.offset.push_back(0);
    blocks.size.push_back(n);
  }
  PRIMER_DEMAND(blocks.offset.back() + blocks.size.back() == n);
  const std::vector<RowGroup> groups = GroupRows(t, rate, blocks);
  SharedEvaluation shared(&t, &rate, &upper, point.data(), &summary.evaluation_time_s);
  for (int round = 0; round < options.max_rounds; ++round) {
    if (elapsed() >= options.max_time_s) {
      summary.termination = Termination::kIterationLimit;
      summary.time_limit_reached = true;
      summary.message = "time limit";
      break;
    }
    ceres::Problem::Options problem_options;
    problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    problem_options.evaluation_callback = &shared;
    ceres::Problem problem(problem_options);
    shared.SetRound(&y, &mu, rho);
    for (const RowGroup& group : groups) {
      std::vector<double*> parameters;
      for (int p : group.parameters) parameters.push_back(point.data() + blocks.offset[p]);
      problem.AddResidualBlock(
          new RowBlockCost(&shared, &blocks, group.first, group.count, group.parameters),
          nullptr, parameters);
    }
    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type =
        options.sparse ? ceres::SPARSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
    solver_options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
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
