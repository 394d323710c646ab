#include "control/sqp_solver.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "common/error.h"
#include "control/test_problems.h"

namespace primer::control {
namespace {

using testing::DoubleIntegrator;
using testing::InvertedPendulum;
using testing::TimedDoubleIntegrator;

// Analytic optima are matched to 1e-6 in cost (the bar); the defects to 1e-8.
constexpr double kCostTolerance = 1e-6;
constexpr double kDefectTolerance = 1e-8;

OcpConstraints Transfer(double x_final, double v0, double v1) {
  OcpConstraints c;
  c.x_initial = (VectorX(2) << 0.0, v0).finished();
  c.x_final = (VectorX(2) << x_final, v1).finished();
  return c;
}

// Minimum-energy transfer of ẍ = u from rest at 0 to rest at 1 in 1 s: u = 6 - 12t,
// J = ∫ ½u² dt = 6. Hermite–Simpson with Simpson's cost is exact for it at any N.
TEST(SqpSolver, MinimumEnergyTransfer) {
  DoubleIntegrator problem;
  CollocationOptions options;
  options.num_nodes = 6;
  HermiteSimpsonTranscription t(&problem, options, Transfer(1.0, 0.0, 0.0));
  SqpSolver solver(&t);
  VectorX z = t.InitialGuess();
  const SolveSummary summary = solver.Solve(SqpOptions{}, z);
  ASSERT_EQ(summary.termination, Termination::kConverged) << summary.FullReport();
  EXPECT_TRUE(summary.IsUsable());
  EXPECT_NEAR(summary.cost, 6.0, kCostTolerance * 6.0);
  EXPECT_LE(summary.max_defect, kDefectTolerance);
  for (int k = 0; k < options.num_nodes; ++k) {
    EXPECT_NEAR(z[t.control_offset(k)], 6.0 - 12.0 * k / 5.0, 1e-6);
  }
}

// Bryson–Denham: ẍ = u, x(0) = 0, ẋ(0) = 1, x(1) = 0, ẋ(1) = -1, x ≤ l = 1/9; the optimum
// J = ∫ ½u² dt = 4/(9l) = 4 has u linear on [0, 3l] and [1-3l, 1] and 0 between (Bryson & Ho,
// "Applied Optimal Control", §3.11). With nodes at t = 1/3 and 2/3 the discretization is exact.
TEST(SqpSolver, BrysonDenham) {
  DoubleIntegrator problem;
  OcpConstraints c = Transfer(0.0, 1.0, -1.0);
  c.x_upper = (VectorX(2) << 1.0 / 9.0, std::numeric_limits<double>::infinity()).finished();
  CollocationOptions options;
  options.num_nodes = 13;
  HermiteSimpsonTranscription t(&problem, options, c);
  SqpSolver solver(&t);
  VectorX z = t.InitialGuess();
  const SolveSummary summary = solver.Solve(SqpOptions{}, z);
  ASSERT_EQ(summary.termination, Termination::kConverged) << summary.FullReport();
  EXPECT_NEAR(summary.cost, 4.0, kCostTolerance * 4.0);
  EXPECT_LE(summary.max_defect, kDefectTolerance);
  EXPECT_LE(summary.max_bound_violation, 1e-9);
}

// Free horizon: J = ∫ (½u² + ½) dt from rest to rest over 1 m: J(T) = 6/T³ + T/2, minimal at
// T = 36^(1/4) = √6.
TEST(SqpSolver, FreeFinalTime) {
  TimedDoubleIntegrator problem;
  OcpConstraints c = Transfer(1.0, 0.0, 0.0);
  c.free_final_time = true;
  c.duration = 1.5;
  c.duration_lower = 0.5;
  c.duration_upper = 5.0;
  CollocationOptions options;
  options.num_nodes = 8;
  HermiteSimpsonTranscription t(&problem, options, c);
  SqpSolver solver(&t);
  VectorX z = t.InitialGuess();
  const SolveSummary summary = solver.Solve(SqpOptions{}, z);
  ASSERT_EQ(summary.termination, Termination::kConverged) << summary.FullReport();
  const double T = std::sqrt(6.0);
  EXPECT_NEAR(t.Duration(z), T, 1e-6);
  EXPECT_NEAR(summary.cost, 6.0 / (T * T * T) + T / 2.0, kCostTolerance);
  EXPECT_LE(summary.max_defect, kDefectTolerance);
}

// Reaching x = 10 in 1 s from rest with |u| ≤ 1 is impossible (at most ½ m): kInfeasible.
TEST(SqpSolver, InfeasibleBoundaryConditionIsReported) {
  DoubleIntegrator problem;
  OcpConstraints c = Transfer(10.0, 0.0, 0.0);
  c.u_lower = VectorX::Constant(1, -1.0);
  c.u_upper = VectorX::Constant(1, 1.0);
  HermiteSimpsonTranscription t(&problem, CollocationOptions{}, c);
  SqpSolver solver(&t);
  VectorX z = t.InitialGuess();
  const SolveSummary summary = solver.Solve(SqpOptions{}, z);
  EXPECT_EQ(summary.termination, Termination::kInfeasible) << summary.FullReport();
  EXPECT_FALSE(summary.IsUsable());
}

// An MPC-like problem: stabilize an inverted pendulum from θ = 1 rad with |u| ≤ 3 and a rate
// limit, cost summed at the nodes.
struct PendulumMpc {
  InvertedPendulum problem;
  HermiteSimpsonTranscription transcription;
  SqpSolver solver;
  static OcpConstraints Constraints() {
    OcpConstraints c;
    c.duration = 1.0;
    c.x_initial = (VectorX(2) << 1.0, 0.0).finished();
    c.u_lower = VectorX::Constant(1, -3.0);
    c.u_upper = VectorX::Constant(1, 3.0);
    c.u_rate_max = VectorX::Constant(1, 40.0);
    return c;
  }
  static CollocationOptions Options() {
    CollocationOptions o;
    o.num_nodes = 6;
    o.cost_quadrature = CostQuadrature::kNodes;
    return o;
  }
  PendulumMpc() : transcription(&problem, Options(), Constraints()), solver(&transcription) {}
};

// Consecutive MPC problems (the start state advanced by one node along the previous solution):
// starting from the previous solution shifted by one node takes fewer SQP iterations than
// starting cold, and both reach the same optimum.
TEST(SqpSolver, WarmStartReducesIterations) {
  PendulumMpc mpc;
  HermiteSimpsonTranscription& t = mpc.transcription;
  VectorX z = t.InitialGuess();
  SolveSummary first = mpc.solver.Solve(SqpOptions{}, z);
  ASSERT_EQ(first.termination, Termination::kConverged) << first.FullReport();
  int warm_total = 0, cold_total = 0;
  for (int update = 0; update < 4; ++update) {
    const VectorX x_next = z.segment(t.state_offset(1), 2);
    VectorX warm = z;
    t.ShiftByOneNode(warm);
    t.SetInitialState(x_next);
    t.SetInitialTime(t.NodeTime(z, 1));
    VectorX cold = t.InitialGuess();
    const SolveSummary warm_summary = mpc.solver.Solve(SqpOptions{}, warm);
    const SolveSummary cold_summary = mpc.solver.Solve(SqpOptions{}, cold);
    ASSERT_EQ(warm_summary.termination, Termination::kConverged) << warm_summary.FullReport();
    ASSERT_EQ(cold_summary.termination, Termination::kConverged) << cold_summary.FullReport();
    EXPECT_NEAR(warm_summary.cost, cold_summary.cost, 1e-9 * (1.0 + cold_summary.cost));
    warm_total += warm_summary.iterations;
    cold_total += cold_summary.iterations;
    z = warm;
  }
  EXPECT_LT(warm_total, cold_total);
}

// Real-time iteration: one full step per call; repeated calls on the same problem converge to
// the kConverge optimum, and one call already has the defects of a Newton step.
TEST(SqpSolver, RealTimeIterationsApproachTheOptimum) {
  PendulumMpc mpc;
  VectorX converged = mpc.transcription.InitialGuess();
  const SolveSummary reference = mpc.solver.Solve(SqpOptions{}, converged);
  ASSERT_EQ(reference.termination, Termination::kConverged);
  SqpOptions rti;
  rti.mode = SqpMode::kRealTimeIteration;
  rti.max_iterations = 1;
  VectorX z = mpc.transcription.InitialGuess();
  SolveSummary summary;
  double first_gap = -1.0;
  for (int call = 0; call < 15 && summary.termination != Termination::kConverged; ++call) {
    summary = mpc.solver.Solve(rti, z);
    EXPECT_LE(summary.iterations, 1);  // 0 once the start point is already converged
    if (call == 0) first_gap = std::abs(summary.cost - reference.cost);
  }
  EXPECT_GT(first_gap, 0.0);
  ASSERT_EQ(summary.termination, Termination::kConverged) << summary.FullReport();
  EXPECT_NEAR(summary.cost, reference.cost, 1e-9 * (1.0 + reference.cost));
}

// The condensed QP is the sparse one reparametrized: both KKT solvers reach the same optimum
// with the same number of SQP steps, and both report infeasibility. (kAuto, used above, picks
// kCondensed for every fixed-start, fixed-horizon problem.)
TEST(SqpSolver, CondensedAndSparseKktAgree) {
  for (KktSolver solver : {KktSolver::kSparseLdl, KktSolver::kCondensed}) {
    SCOPED_TRACE(ToString(solver));
    SqpOptions options;
    options.kkt_solver = solver;
    PendulumMpc mpc;
    VectorX z = mpc.transcription.InitialGuess();
    const SolveSummary pendulum = mpc.solver.Solve(options, z);
    ASSERT_EQ(pendulum.termination, Termination::kConverged) << pendulum.FullReport();
    EXPECT_NEAR(pendulum.cost, 17.6328047921652, 1e-8);  // both solvers, to 1e-15
    DoubleIntegrator problem;
    OcpConstraints c = Transfer(0.0, 1.0, -1.0);
    c.x_upper = (VectorX(2) << 1.0 / 9.0, std::numeric_limits<double>::infinity()).finished();
    CollocationOptions collocation;
    collocation.num_nodes = 13;
    HermiteSimpsonTranscription t(&problem, collocation, c);
    SqpSolver sqp(&t);
    VectorX zb = t.InitialGuess();
    const SolveSummary bryson = sqp.Solve(options, zb);
    ASSERT_EQ(bryson.termination, Termination::kConverged) << bryson.FullReport();
    EXPECT_NEAR(bryson.cost, 4.0, kCostTolerance * 4.0);
    OcpConstraints far = Transfer(10.0, 0.0, 0.0);
    far.u_lower = VectorX::Constant(1, -1.0);
    far.u_upper = VectorX::Constant(1, 1.0);
    HermiteSimpsonTranscription tf(&problem, CollocationOptions{}, far);
    SqpSolver sqp_far(&tf);
    VectorX zf = tf.InitialGuess();
    EXPECT_EQ(sqp_far.Solve(options, zf).termination, Termination::kInfeasible);
  }
}

// A path constraint u ≤ 4 is the same problem as the bound u_upper = 4: same optimum (active on
// the first part of the transfer, whose unconstrained optimum starts at u = 6).
TEST(SqpSolver, PathConstraintEqualsTheSameBound) {
  DoubleIntegrator problem;
  CollocationOptions options;
  options.num_nodes = 9;
  OcpConstraints bound = Transfer(1.0, 0.0, 0.0);
  bound.u_upper = VectorX::Constant(1, 4.0);
  OcpConstraints path = Transfer(1.0, 0.0, 0.0);
  path.path_control = MatrixX::Ones(1, 1);
  path.path_upper = VectorX::Constant(1, 4.0);
  double costs[2];
  int i = 0;
  for (const OcpConstraints& c : {bound, path}) {
    HermiteSimpsonTranscription t(&problem, options, c);
    SqpSolver solver(&t);
    VectorX z = t.InitialGuess();
    const SolveSummary s = solver.Solve(SqpOptions{}, z);
    ASSERT_EQ(s.termination, Termination::kConverged) << s.FullReport();
    EXPECT_LE(s.max_bound_violation, 1e-9);
    EXPECT_NEAR(z[t.control_offset(0)], 4.0, 1e-8);
    costs[i++] = s.cost;
  }
  EXPECT_GT(costs[0], 6.0);  // the constraint is active
  EXPECT_NEAR(costs[0], costs[1], 1e-9 * costs[0]);
  OcpConstraints bad = path;
  bad.path_state = MatrixX::Ones(2, 2);
  EXPECT_THROW(HermiteSimpsonTranscription(&problem, options, bad), Error);
}

TEST(SqpSolver, CondensingNeedsAFixedStart) {
  TimedDoubleIntegrator problem;
  OcpConstraints c = Transfer(1.0, 0.0, 0.0);
  c.free_final_time = true;
  HermiteSimpsonTranscription t(&problem, CollocationOptions{}, c);
  SqpSolver solver(&t);
  EXPECT_FALSE(solver.CanCondense());
  SqpOptions options;
  options.kkt_solver = KktSolver::kCondensed;
  VectorX z = t.InitialGuess();
  EXPECT_THROW(solver.Solve(options, z), Error);
}

TEST(SqpSolver, RejectsBadOptions) {
  SqpOptions options;
  options.max_iterations = 0;
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "SqpOptions: max_iterations = 0, must be >= 1");
  EXPECT_EQ(SqpModeFromString("real_time_iteration"), SqpMode::kRealTimeIteration);
  EXPECT_THROW(SqpModeFromString("fast"), Error);
}

}  // namespace
}  // namespace primer::control
