#include "control/active_set_qp.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "common/rng.h"
#include "control/interior_point_qp.h"

namespace primer::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// The active set solves to round-off; the interior point to 1e-11 scaled residuals, so the
// two are compared an order looser (as the interior point's own tests).
constexpr double kQpAccuracy = 1e-9;

DenseQp Unconstrained(int n) {
  DenseQp qp;
  qp.hessian = MatrixX::Identity(n, n);
  qp.gradient = VectorX::Zero(n);
  qp.equality_matrix.resize(0, n);
  qp.equality_rhs.resize(0);
  qp.lower = VectorX::Constant(n, -kInf);
  qp.upper = VectorX::Constant(n, kInf);
  qp.inequality_matrix.resize(0, n);
  qp.inequality_upper.resize(0);
  return qp;
}

// Projection of a onto {Σd = 1, 0 ≤ d ≤ 0.5}: d_i = clamp(a_i - τ, 0, 0.5) with τ from Σd = 1.
TEST(ActiveSetQp, ProjectsOntoACappedSimplex) {
  const int n = 4;
  VectorX a(n);
  a << 0.9, 0.2, -0.3, 0.45;
  DenseQp qp = Unconstrained(n);
  qp.gradient = -a;
  qp.equality_matrix = MatrixX::Ones(1, n);
  qp.equality_rhs = VectorX::Ones(1);
  qp.lower = VectorX::Zero(n);
  qp.upper = VectorX::Constant(n, 0.5);
  ActiveSetQpSolver solver;
  QpResult result;
  solver.Solve(qp, ActiveSetQpOptions{}, &result);
  ASSERT_EQ(result.termination, Termination::kConverged);
  // With d_0 = 0.5 at its cap and d_2 = 0 at its floor: 0.2 - τ + 0.45 - τ = 0.5, τ = 0.075.
  VectorX expected(n);
  expected << 0.5, 0.125, 0.0, 0.375;
  EXPECT_LT((result.d - expected).lpNorm<Eigen::Infinity>(), 1e-14);
  // Stationarity d - a + y + z_u - z_l = 0 with the multipliers of QpResult's convention.
  const VectorX stationarity =
      result.d - a + VectorX::Constant(n, result.y[0]) + result.z_upper - result.z_lower;
  EXPECT_LT(stationarity.lpNorm<Eigen::Infinity>(), 1e-14);
  EXPECT_NEAR(result.y[0], 0.075, 1e-14);  // τ
  EXPECT_NEAR(result.z_upper[0], 0.9 - 0.075 - 0.5, 1e-14);
  EXPECT_NEAR(result.z_lower[2], 0.075 + 0.3, 1e-14);
}

// Random strictly convex QPs with bounds and general rows, feasible by construction (the rows
// and bounds hold at a random point), many of them active at the optimum: the solution meets
// the KKT conditions to round-off and equals the interior point's.
TEST(ActiveSetQp, MatchesTheInteriorPointAndTheKktConditions) {
  auto rng = MakeRng();
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    SCOPED_TRACE(trial);
    const int n = 6 + trial % 25, mg = 2 * n, me = trial % 3;
    MatrixX b(n, n);
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) b(i, j) = normal(rng);
    }
    DenseQp qp = Unconstrained(n);
    // Condition number up to ~1e5, as the MPC's condensed Hessians.
    qp.hessian = b * b.transpose() + 1e-3 * MatrixX::Identity(n, n);
    for (int i = 0; i < n; ++i) qp.gradient[i] = 10.0 * normal(rng);
    VectorX feasible(n);
    for (int i = 0; i < n; ++i) feasible[i] = normal(rng);
    qp.equality_matrix.resize(me, n);
    for (int r = 0; r < me; ++r) {
      for (int i = 0; i < n; ++i) qp.equality_matrix(r, i) = normal(rng);
    }
    qp.equality_rhs = qp.equality_matrix * feasible;
    qp.inequality_matrix.resize(mg, n);
    for (int r = 0; r < mg; ++r) {
      for (int i = 0; i < n; ++i) qp.inequality_matrix(r, i) = normal(rng);
    }
    qp.inequality_upper = qp.inequality_matrix * feasible;
    for (int r = 0; r < mg; ++r) qp.inequality_upper[r] += uniform(rng);
    for (int i = 0; i < n; ++i) {
      if (i % 3 != 2) qp.lower[i] = feasible[i] - uniform(rng);
      if (i % 3 != 1) qp.upper[i] = feasible[i] + uniform(rng);
    }
    ActiveSetQpSolver solver;
    QpResult active;
    solver.Solve(qp, ActiveSetQpOptions{}, &active);
    ASSERT_EQ(active.termination, Termination::kConverged);
    const VectorX& d = active.d;
    // Feasibility.
    const double scale = 1.0 + qp.inequality_upper.lpNorm<Eigen::Infinity>();
    EXPECT_LE((qp.inequality_matrix * d - qp.inequality_upper).maxCoeff(), 1e-12 * scale);
    if (me) {
      EXPECT_LE((qp.equality_matrix * d - qp.equality_rhs).lpNorm<Eigen::Infinity>(),
                1e-12 * scale);
    }
    EXPECT_LE((qp.lower - d).maxCoeff(), 1e-12 * scale);
    EXPECT_LE((d - qp.upper).maxCoeff(), 1e-12 * scale);
    // Stationarity, dual feasibility and complementarity.
    VectorX stationarity = qp.hessian * d + qp.gradient +
                           qp.inequality_matrix.transpose() * active.lambda + active.z_upper -
                           active.z_lower;
    if (me) stationarity += qp.equality_matrix.transpose() * active.y;
    const double g_scale = 1.0 + qp.gradient.lpNorm<Eigen::Infinity>();
    EXPECT_LE(stationarity.lpNorm<Eigen::Infinity>(), 1e-11 * g_scale);
    EXPECT_GE(active.lambda.minCoeff(), 0.0);
    EXPECT_GE(active.z_lower.minCoeff(), 0.0);
    EXPECT_GE(active.z_upper.minCoeff(), 0.0);
    const VectorX row_slack = qp.inequality_upper - qp.inequality_matrix * d;
    int active_rows = 0;
    for (int r = 0; r < mg; ++r) {
      EXPECT_LE(active.lambda[r] * row_slack[r], 1e-11 * g_scale * scale);
      if (active.lambda[r] > 0.0) ++active_rows;
    }
    for (int i = 0; i < n; ++i) {
      if (std::isfinite(qp.lower[i])) {
        EXPECT_LE(active.z_lower[i] * (d[i] - qp.lower[i]), 1e-11 * g_scale * scale);
      }
      if (std::isfinite(qp.upper[i])) {
        EXPECT_LE(active.z_upper[i] * (qp.upper[i] - d[i]), 1e-11 * g_scale * scale);
      }
    }
    EXPECT_GT(active_rows + (active.z_lower.array() > 0.0).count() +
                  (active.z_upper.array() > 0.0).count(),
              0);
    // The interior point's optimal value (its solution itself is off by ~sqrt(μ) along weakly
    // active rows, so the values are compared): the same to 1e-9, the active set's never above.
    InteriorPointQpSolver ip;
    QpResult reference;
    ip.Solve(qp.ToSparse(), QpOptions{}, &reference);
    ASSERT_EQ(reference.termination, Termination::kConverged);
    auto objective = [&qp](const VectorX& v) {
      return 0.5 * v.dot(qp.hessian * v) + qp.gradient.dot(v);
    };
    const double q = objective(d), q_ip = objective(reference.d);
    EXPECT_NEAR(q, q_ip, kQpAccuracy * (1.0 + std::abs(q_ip)));
    EXPECT_LE(q, q_ip + 1e-12 * (1.0 + std::abs(q_ip)));
  }
}

// The same row twice and a row implied by two others (a degenerate active set): still the
// optimum. minimize ½‖d - (2, 2)‖² subject to d_0 + d_1 ≤ 1 (twice), d_0 ≤ 1, d_1 ≤ 1 and
// 2 d_0 + 2 d_1 ≤ 2: d = (½, ½).
TEST(ActiveSetQp, DegenerateRows) {
  DenseQp qp = Unconstrained(2);
  qp.gradient = -2.0 * VectorX::Ones(2);
  qp.inequality_matrix.resize(3, 2);
  qp.inequality_matrix << 1, 1, 1, 1, 2, 2;
  qp.inequality_upper = (VectorX(3) << 1, 1, 2).finished();
  qp.upper = VectorX::Ones(2);
  ActiveSetQpSolver solver;
  QpResult result;
  solver.Solve(qp, ActiveSetQpOptions{}, &result);
  ASSERT_EQ(result.termination, Termination::kConverged);
  EXPECT_NEAR(result.d[0], 0.5, 1e-14);
  EXPECT_NEAR(result.d[1], 0.5, 1e-14);
  // Stationarity: d - 2 + Gᵀλ = 0, so the row multipliers weigh 1.5 in total.
  EXPECT_NEAR(result.lambda[0] + result.lambda[1] + 2.0 * result.lambda[2], 1.5, 1e-14);
}

// d_0 + d_1 = 3 with 0 ≤ d ≤ 1 has no solution; nor has d_0 ≥ 1 with d_0 ≤ 0 as rows.
TEST(ActiveSetQp, DetectsInfeasibility) {
  DenseQp qp = Unconstrained(2);
  qp.equality_matrix = MatrixX::Ones(1, 2);
  qp.equality_rhs = VectorX::Constant(1, 3.0);
  qp.lower = VectorX::Zero(2);
  qp.upper = VectorX::Ones(2);
  ActiveSetQpSolver solver;
  QpResult result;
  solver.Solve(qp, ActiveSetQpOptions{}, &result);
  EXPECT_EQ(result.termination, Termination::kInfeasible);
  // The same solver then solves a feasible QP.
  qp.equality_rhs[0] = 1.5;
  solver.Solve(qp, ActiveSetQpOptions{}, &result);
  ASSERT_EQ(result.termination, Termination::kConverged);
  EXPECT_NEAR(result.d[0], 0.75, 1e-14);
  DenseQp rows = Unconstrained(1);
  rows.inequality_matrix = (MatrixX(2, 1) << -1.0, 1.0).finished();
  rows.inequality_upper = (VectorX(2) << -1.0, 0.0).finished();
  solver.Solve(rows, ActiveSetQpOptions{}, &result);
  EXPECT_EQ(result.termination, Termination::kInfeasible);
}

TEST(ActiveSetQp, RejectsAnIndefiniteHessianAndBadOptions) {
  DenseQp qp = Unconstrained(2);
  qp.hessian(1, 1) = -1.0;
  ActiveSetQpSolver solver;
  QpResult result;
  solver.Solve(qp, ActiveSetQpOptions{}, &result);
  EXPECT_EQ(result.termination, Termination::kNumericalFailure);
  ActiveSetQpOptions options;
  options.feasibility_tolerance = 0.0;
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "ActiveSetQpOptions: feasibility_tolerance = 0, must be > 0");
}

}  // namespace
}  // namespace primer::control
