#include "control/sqp_solver.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "common/error.h"
#include "control/active_set_qp.h"
#include "control/interior_point_qp.h"
#include "control/mpc_controller.h"
#include "control/test_problems.h"
#include "plant/plant_io.h"
#include "plant/simulate.h"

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

SolveSummary SolveCondensed(CondensedQp qp, SqpMode mode, HermiteSimpsonTranscription* t,
                            VectorX* z) {
  SqpSolver solver(t);
  SqpOptions options;
  options.kkt_solver = KktSolver::kCondensed;
  options.condensed_qp = qp;
  options.mode = mode;
  if (mode == SqpMode::kRealTimeIteration) options.max_iterations = 1;
  return solver.Solve(options, *z);
}

// The condensed QP solved by the active set (the default) and by the interior point gives the
// same SQP step and the same converged solution on the pendulum MPC, whose QPs are not
// degenerate (the interior point's step is then exact to ~1e-11).
TEST(SqpSolver, ActiveSetAndInteriorPointCondensedQpsAgree) {
  constexpr double kSame = 1e-9;
  PendulumMpc mpc;
  HermiteSimpsonTranscription* t = &mpc.transcription;
  for (SqpMode mode : {SqpMode::kRealTimeIteration, SqpMode::kConverge}) {
    SCOPED_TRACE(ToString(mode));
    const VectorX start = t->InitialGuess();
    VectorX z_active = start, z_ip = start;
    const SolveSummary active = SolveCondensed(CondensedQp::kActiveSet, mode, t, &z_active);
    const SolveSummary ip = SolveCondensed(CondensedQp::kInteriorPoint, mode, t, &z_ip);
    EXPECT_EQ(active.qp_fallbacks, 0);
    EXPECT_EQ(active.iterations, ip.iterations);
    EXPECT_LT((z_active - z_ip).lpNorm<Eigen::Infinity>(),
              kSame * (1.0 + (z_ip - start).lpNorm<Eigen::Infinity>()));
    EXPECT_NEAR(active.cost, ip.cost, kSame * (1.0 + ip.cost));
    if (mode == SqpMode::kConverge) {
      ASSERT_EQ(active.termination, Termination::kConverged) << active.FullReport();
    }
  }
}

// On Bryson–Denham the state bound x ≤ l is active on [3l, 1 - 3l] and touches with a zero
// multiplier at its ends (nodes t = 1/3, 2/3): a degenerate QP, where the interior point's
// barrier leaves its solution ~sqrt(μ) from the optimum. The active set's converged nodes
// equal the analytic optimum (x = l(1 - (1 - t/3l)³), ẋ = (1 - t/3l)² on [0, 3l], x = l,
// ẋ = 0 between, mirrored after) to the SQP's tolerances; the interior point's are no closer.
TEST(SqpSolver, ActiveSetIsExactOnADegenerateQp) {
  DoubleIntegrator problem;
  const double l = 1.0 / 9.0;
  OcpConstraints c = Transfer(0.0, 1.0, -1.0);
  c.x_upper = (VectorX(2) << l, std::numeric_limits<double>::infinity()).finished();
  CollocationOptions collocation;
  collocation.num_nodes = 13;
  HermiteSimpsonTranscription t(&problem, collocation, c);
  auto analytic = [l](double time) {
    const double s = std::min(time, 1.0 - time);
    const double sign = time <= 0.5 ? 1.0 : -1.0;
    if (s >= 3.0 * l) return Eigen::Vector2d(l, 0.0);
    const double w = 1.0 - s / (3.0 * l);
    return Eigen::Vector2d(l * (1.0 - w * w * w), sign * w * w);
  };
  double error[2] = {0.0, 0.0};
  for (int i = 0; i < 2; ++i) {
    VectorX z = t.InitialGuess();
    const SolveSummary s = SolveCondensed(
        i == 0 ? CondensedQp::kActiveSet : CondensedQp::kInteriorPoint, SqpMode::kConverge, &t, &z);
    ASSERT_EQ(s.termination, Termination::kConverged) << s.FullReport();
    EXPECT_NEAR(s.cost, 4.0, kCostTolerance * 4.0);
    for (int k = 0; k < collocation.num_nodes; ++k) {
      const Eigen::Vector2d x = z.segment(t.state_offset(k), 2);
      error[i] = std::max(error[i], (x - analytic(t.NodeTime(z, k))).lpNorm<Eigen::Infinity>());
    }
  }
  EXPECT_LT(error[0], 1e-8);
  EXPECT_LE(error[0], error[1]);
}

// Trial points are evaluated without Jacobians and the Jacobians follow when the next step is
// taken: two real-time calls of one step each (each evaluates its start point afresh) take the
// same steps as one call of two.
TEST(SqpSolver, LazyJacobiansGiveTheSameSteps) {
  PendulumMpc mpc;
  SqpOptions options;
  options.mode = SqpMode::kRealTimeIteration;
  options.max_iterations = 2;
  VectorX once = mpc.transcription.InitialGuess();
  const SolveSummary two = mpc.solver.Solve(options, once);
  ASSERT_EQ(two.iterations, 2) << two.FullReport();
  options.max_iterations = 1;
  VectorX twice = mpc.transcription.InitialGuess();
  mpc.solver.Solve(options, twice);
  const SolveSummary second = mpc.solver.Solve(options, twice);
  ASSERT_EQ(second.iterations, 1);
  EXPECT_LT((once - twice).lpNorm<Eigen::Infinity>(), 1e-13 * (1.0 + once.lpNorm<Eigen::Infinity>()));
  EXPECT_NEAR(two.cost, second.cost, 1e-13 * (1.0 + two.cost));
}

// The plant's own MPC problem (the roll gimbal 20 ms after a 6 rad/s kick, the controller's
// transcription and start point). Its condensed QP is degenerate (the interior point stalls
// with μ ~ 3e-7 there, SqpOptions::accept_inexact_qp), so the two QP solvers are compared on
// the QP's objective and the active set's KKT conditions: it reaches the interior point's
// optimal value (to 1e-9, and never above it), its step satisfies the KKT conditions to
// round-off, and the converged SQP solutions have the same cost.
TEST(SqpSolver, ActiveSetStepOnThePlantMpc) {
  const plant::PlantModel model(plant::LoadPlant("aerobat"));
  plant::PlantOptions plant_options;
  plant_options.stand.kind = plant::StandKind::kWindTunnel;
  plant_options.stand.freestream_speed_mps = model.parameters().initial.forward_speed_mps;
  plant_options.stand.free_rotations = {true, false, false};
  VectorX x = model.InitialState();
  plant::ApplyStand(plant_options.stand, x);
  x[plant::StateLayout::kBodyRate] = 6.0;
  plant::PlantWorkspace ws(model);
  const VectorX u = model.NominalCommands();
  for (int i = 0; i < 200; ++i) plant::Step(model, plant_options, u, 1e-4, false, x, &ws);
  MpcController mpc(model, plant_options, MpcOptions{});
  const VectorX start = mpc.Prepare(0.0, x);
  HermiteSimpsonTranscription* t = mpc.transcription();
  // The QP of the first step, solved by both.
  SqpSolver solver(t);
  SqpOptions options;
  options.mode = SqpMode::kRealTimeIteration;
  options.max_iterations = 1;
  options.accept_inexact_qp = true;
  VectorX z = start;
  const SolveSummary step = solver.Solve(options, z);
  ASSERT_EQ(step.iterations, 1) << step.FullReport();
  EXPECT_EQ(step.qp_fallbacks, 0);
  const DenseQp& qp = solver.condensed_qp();
  ActiveSetQpSolver active_set;
  QpResult active;
  active_set.Solve(qp, ActiveSetQpOptions{}, &active);
  ASSERT_EQ(active.termination, Termination::kConverged);
  InteriorPointQpSolver interior_point;
  QpResult ip;
  interior_point.Solve(qp.ToSparse(), QpOptions{}, &ip);
  ASSERT_GE(ip.d.size(), 1);
  auto objective = [&qp](const VectorX& d) { return 0.5 * d.dot(qp.hessian * d) + qp.gradient.dot(d); };
  const double q_active = objective(active.d), q_ip = objective(ip.d);
  EXPECT_NEAR(q_active, q_ip, 1e-9 * std::abs(q_ip));
  EXPECT_LE(q_active, q_ip + 1e-12 * std::abs(q_ip));
  const VectorX stationarity = qp.hessian * active.d + qp.gradient +
                               qp.inequality_matrix.transpose() * active.lambda +
                               active.z_upper - active.z_lower;
  EXPECT_LT(stationarity.lpNorm<Eigen::Infinity>(),
            1e-10 * (1.0 + qp.gradient.lpNorm<Eigen::Infinity>()));
  EXPECT_LT(active.primal_residual, 1e-12 * (1.0 + qp.inequality_upper.lpNorm<Eigen::Infinity>()));
  EXPECT_GE(active.lambda.minCoeff(), 0.0);
  const VectorX slack = qp.inequality_upper - qp.inequality_matrix * active.d;
  EXPECT_LT(slack.cwiseProduct(active.lambda).lpNorm<Eigen::Infinity>(), 1e-12);
  // The converged SQP, both ways.
  double cost[2];
  for (int i = 0; i < 2; ++i) {
    SqpSolver sqp(t);
    SqpOptions converge;
    converge.constraint_tolerance = 1e-10;
    converge.accept_inexact_qp = true;
    converge.condensed_qp = i == 0 ? CondensedQp::kActiveSet : CondensedQp::kInteriorPoint;
    VectorX zc = start;
    const SolveSummary s = sqp.Solve(converge, zc);
    ASSERT_TRUE(s.IsUsable()) << s.FullReport();
    if (i == 0) {
      EXPECT_EQ(s.qp_fallbacks, 0);
    }
    cost[i] = s.cost;
  }
  EXPECT_NEAR(cost[0], cost[1], 1e-9 * cost[1]);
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
