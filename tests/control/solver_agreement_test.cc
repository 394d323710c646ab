// The three backends — the real-time SQP, IPOPT and the Ceres augmented-Lagrangian reference —
// on identical transcriptions: the same optimum to 1e-6 relative cost, defects within 1e-8.

#include <cmath>
#include <limits>
#include <memory>

#include <gtest/gtest.h>

#include "control/ceres_reference.h"
#include "control/ipopt_solver.h"
#include "control/sqp_solver.h"
#include "control/test_problems.h"

namespace primer::control {
namespace {

constexpr double kRelativeCostAgreement = 1e-6;  // the bar
constexpr double kDefectTolerance = 1e-8;

struct Case {
  const char* name;
  std::unique_ptr<OptimalControlProblem> problem;
  CollocationOptions options;
  OcpConstraints constraints;
};

Case BrysonDenham() {
  Case c{"bryson_denham", std::make_unique<testing::DoubleIntegrator>(), {}, {}};
  c.options.num_nodes = 13;
  c.constraints.x_initial = (VectorX(2) << 0.0, 1.0).finished();
  c.constraints.x_final = (VectorX(2) << 0.0, -1.0).finished();
  c.constraints.x_upper =
      (VectorX(2) << 1.0 / 9.0, std::numeric_limits<double>::infinity()).finished();
  return c;
}

// Nonlinear, with control bounds and rate limits that are active at the optimum.
Case PendulumMpc() {
  Case c{"pendulum_mpc", std::make_unique<testing::InvertedPendulum>(), {}, {}};
  c.options.num_nodes = 6;
  c.options.cost_quadrature = CostQuadrature::kNodes;
  c.constraints.duration = 1.0;
  c.constraints.x_initial = (VectorX(2) << 1.0, 0.0).finished();
  c.constraints.u_lower = VectorX::Constant(1, -3.0);
  c.constraints.u_upper = VectorX::Constant(1, 3.0);
  c.constraints.u_rate_max = VectorX::Constant(1, 8.0);
  return c;
}

void ExpectAgreement(Case c) {
  SCOPED_TRACE(c.name);
  HermiteSimpsonTranscription t(c.problem.get(), c.options, c.constraints);
  VectorX z_sqp = t.InitialGuess(), z_ipopt = z_sqp, z_ceres = z_sqp;
  SqpSolver sqp(&t);
  const SolveSummary s = sqp.Solve(SqpOptions{}, z_sqp);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.FullReport();
  EXPECT_LE(s.max_defect, kDefectTolerance);
  EXPECT_LE(s.max_bound_violation, 1e-9);
  const SolveSummary r = SolveWithCeres(CeresReferenceOptions{}, &t, z_ceres);
  ASSERT_EQ(r.termination, Termination::kConverged) << r.FullReport();
  EXPECT_LE(r.max_defect, kDefectTolerance);
  EXPECT_NEAR(s.cost, r.cost, kRelativeCostAgreement * std::abs(r.cost)) << r.FullReport();
  if (!HaveIpopt()) GTEST_SKIP() << "built without IPOPT";
  const SolveSummary i = SolveWithIpopt(IpoptOptions{}, &t, z_ipopt);
  ASSERT_EQ(i.termination, Termination::kConverged) << i.FullReport();
  EXPECT_LE(i.max_defect, kDefectTolerance);
  EXPECT_NEAR(s.cost, i.cost, kRelativeCostAgreement * std::abs(i.cost)) << i.FullReport();
  // The optimum itself, not only its cost: the first control, which an MPC applies.
  EXPECT_NEAR(z_sqp[t.control_offset(0)], z_ipopt[t.control_offset(0)], 1e-5);
  EXPECT_NEAR(z_sqp[t.control_offset(0)], z_ceres[t.control_offset(0)], 1e-5);
}

TEST(SolverAgreement, BrysonDenham) { ExpectAgreement(BrysonDenham()); }

// The Ceres reference's two linear algebras — per-node blocks with SuiteSparse (the default)
// and one block over all of z with dense QR — reach the same optimum.
TEST(SolverAgreement, CeresSparseAndDenseAgree) {
  Case c = PendulumMpc();
  HermiteSimpsonTranscription t(c.problem.get(), c.options, c.constraints);
  VectorX z_sparse = t.InitialGuess(), z_dense = z_sparse;
  CeresReferenceOptions dense;
  dense.sparse = false;
  const SolveSummary s = SolveWithCeres(CeresReferenceOptions{}, &t, z_sparse);
  const SolveSummary d = SolveWithCeres(dense, &t, z_dense);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.FullReport();
  ASSERT_EQ(d.termination, Termination::kConverged) << d.FullReport();
  EXPECT_NEAR(s.cost, d.cost, kRelativeCostAgreement * std::abs(d.cost));
  EXPECT_LT((z_sparse - z_dense).lpNorm<Eigen::Infinity>(), 1e-6);
}

TEST(SolverAgreement, PendulumMpcWithRateLimits) { ExpectAgreement(PendulumMpc()); }

TEST(SolverAgreement, IpoptReportsInfeasibility) {
  if (!HaveIpopt()) GTEST_SKIP() << "built without IPOPT";
  testing::DoubleIntegrator problem;
  OcpConstraints c;
  c.x_initial = VectorX::Zero(2);
  c.x_final = (VectorX(2) << 10.0, 0.0).finished();
  c.u_lower = VectorX::Constant(1, -1.0);
  c.u_upper = VectorX::Constant(1, 1.0);
  HermiteSimpsonTranscription t(&problem, CollocationOptions{}, c);
  VectorX z = t.InitialGuess();
  const SolveSummary s = SolveWithIpopt(IpoptOptions{}, &t, z);
  EXPECT_EQ(s.termination, Termination::kInfeasible) << s.FullReport();
}

}  // namespace
}  // namespace primer::control
