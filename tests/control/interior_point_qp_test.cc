#include "control/interior_point_qp.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "common/error.h"

namespace primer::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// The QP solves to 1e-11 scaled residuals; solutions are compared an order looser.
constexpr double kQpAccuracy = 1e-9;

Eigen::SparseMatrix<double> Sparse(const MatrixX& m) { return m.sparseView(); }

// Projection of a onto {Σd = 1, 0 ≤ d ≤ 0.5}: d_i = clamp(a_i - τ, 0, 0.5) with τ from Σd = 1.
TEST(InteriorPointQp, ProjectsOntoACappedSimplex) {
  const int n = 4;
  VectorX a(n);
  a << 0.9, 0.2, -0.3, 0.45;
  SparseQp qp;
  qp.hessian = Sparse(MatrixX::Identity(n, n));
  qp.gradient = -a;
  qp.equality_matrix = Sparse(MatrixX::Ones(1, n));
  qp.equality_rhs = VectorX::Ones(1);
  qp.lower = VectorX::Zero(n);
  qp.upper = VectorX::Constant(n, 0.5);
  qp.inequality_matrix.resize(0, n);
  qp.inequality_upper.resize(0);
  InteriorPointQpSolver solver;
  QpResult result;
  solver.Solve(qp, QpOptions{}, &result);
  ASSERT_EQ(result.termination, Termination::kConverged);
  // With d_0 = 0.5 at its cap and d_2 = 0 at its floor: 0.2 - τ + 0.45 - τ = 0.5, τ = 0.075.
  VectorX expected(n);
  expected << 0.5, 0.125, 0.0, 0.375;
  EXPECT_LT((result.d - expected).lpNorm<Eigen::Infinity>(), kQpAccuracy);
  EXPECT_LT(result.iterations, 25);
  // Multipliers: stationarity d - a + y + z_u - z_l = 0.
  const VectorX stationarity =
      result.d - a + VectorX::Constant(n, result.y[0]) + result.z_upper - result.z_lower;
  EXPECT_LT(stationarity.lpNorm<Eigen::Infinity>(), kQpAccuracy);
}

// A general inequality row: minimize ½‖d‖² - d_0 - d_1 subject to d_0 + d_1 ≤ 1 gives (½, ½).
TEST(InteriorPointQp, GeneralInequality) {
  SparseQp qp;
  qp.hessian = Sparse(MatrixX::Identity(2, 2));
  qp.gradient = -VectorX::Ones(2);
  qp.equality_matrix.resize(0, 2);
  qp.equality_rhs.resize(0);
  qp.lower = VectorX::Constant(2, -kInf);
  qp.upper = VectorX::Constant(2, kInf);
  qp.inequality_matrix = Sparse(MatrixX::Ones(1, 2));
  qp.inequality_upper = VectorX::Ones(1);
  InteriorPointQpSolver solver;
  QpResult result;
  solver.Solve(qp, QpOptions{}, &result);
  ASSERT_EQ(result.termination, Termination::kConverged);
  EXPECT_NEAR(result.d[0], 0.5, kQpAccuracy);
  EXPECT_NEAR(result.d[1], 0.5, kQpAccuracy);
  EXPECT_NEAR(result.lambda[0], 0.5, kQpAccuracy);
}

// d_0 + d_1 = 3 with 0 ≤ d ≤ 1 has no solution: kInfeasible, not the iteration limit.
TEST(InteriorPointQp, DetectsInfeasibility) {
  SparseQp qp;
  qp.hessian = Sparse(MatrixX::Identity(2, 2));
  qp.gradient = VectorX::Zero(2);
  qp.equality_matrix = Sparse(MatrixX::Ones(1, 2));
  qp.equality_rhs = VectorX::Constant(1, 3.0);
  qp.lower = VectorX::Zero(2);
  qp.upper = VectorX::Ones(2);
  qp.inequality_matrix.resize(0, 2);
  qp.inequality_upper.resize(0);
  InteriorPointQpSolver solver;
  QpResult result;
  solver.Solve(qp, QpOptions{}, &result);
  EXPECT_EQ(result.termination, Termination::kInfeasible);
  // The same solver object then solves a feasible QP of the same pattern.
  qp.equality_rhs[0] = 1.5;
  solver.Solve(qp, QpOptions{}, &result);
  ASSERT_EQ(result.termination, Termination::kConverged);
  EXPECT_EQ(result.symbolic_factorizations, 0);  // pattern reused
  EXPECT_NEAR(result.d[0], 0.75, kQpAccuracy);
}

TEST(InteriorPointQp, RejectsBadOptions) {
  QpOptions options;
  options.tolerance = 0.0;
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "QpOptions: tolerance = 0, must be > 0");
}

}  // namespace
}  // namespace primer::control
