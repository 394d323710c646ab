// The collocation MPC on the roll-gimbal plant (issue 11): the converged solve of one update,
// its agreement with the Ceres reference and IPOPT, the warm start, an infeasible boundary
// condition, and a short closed loop.

#include "control/mpc_controller.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "control/ceres_reference.h"
#include "control/hermite_simpson.h"
#include "control/ipopt_solver.h"
#include "control/sqp_solver.h"
#include "plant/plant_io.h"
#include "plant/simulate.h"
#include "support/derivative_check.h"

namespace primer::control {
namespace {

using plant::StateLayout;

const plant::PlantModel& Aerobat() {
  static const plant::PlantModel* model = new plant::PlantModel(plant::LoadPlant("aerobat"));
  return *model;
}

plant::PlantOptions RollGimbal() {
  plant::PlantOptions o;
  o.stand.kind = plant::StandKind::kWindTunnel;
  o.stand.freestream_speed_mps = Aerobat().parameters().initial.forward_speed_mps;
  o.stand.free_rotations = {true, false, false};
  return o;
}

// The roll gimbal `steps` × 0.1 ms after a 6 rad/s roll kick, primers at nominal.
VectorX KickedState(const plant::PlantOptions& options, int steps) {
  const plant::PlantModel& model = Aerobat();
  VectorX x = model.InitialState();
  plant::ApplyStand(options.stand, x);
  x[StateLayout::kBodyRate] = 6.0;
  plant::PlantWorkspace ws(model);
  const VectorX u = model.NominalCommands();
  for (int i = 0; i < steps; ++i) plant::Step(model, options, u, 1e-4, false, x, &ws);
  return x;
}

MpcOptions Converging() {
  MpcOptions options;
  options.mode = MpcMode::kConverge;
  options.constraint_tolerance = 1e-10;
  return options;
}

// One update converges with the defects satisfied and the rate and stroke limits held; the
// three backends agree on the optimum of the identical problem, the seed's 5-node horizon
// (the sparse Ceres reference takes ~2.5 s there; dense over all of z it took ~50 s).
void ExpectAgreement(int nodes, bool ceres, bool ipopt) {
  const plant::PlantOptions plant_options = RollGimbal();
  MpcOptions options = Converging();
  options.horizon_nodes = nodes;
  MpcController mpc(Aerobat(), plant_options, options);
  const VectorX x = KickedState(plant_options, 200);
  const VectorX start = mpc.Prepare(0.0, x);
  HermiteSimpsonTranscription* t = mpc.transcription();
  SqpSolver sqp(t);
  SqpOptions sqp_options;
  sqp_options.constraint_tolerance = 1e-10;
  VectorX z_sqp = start;
  const SolveSummary s = sqp.Solve(sqp_options, z_sqp);
  ASSERT_EQ(s.termination, Termination::kConverged) << s.FullReport();
  EXPECT_LE(s.max_defect, 1e-8);
  EXPECT_LE(s.max_bound_violation, 1e-9);
  EXPECT_LT(s.cost, s.initial_cost);
  // The first control is not the rest command: the MPC moves the primers differentially.
  const int nu = Aerobat().nu(), ns = Aerobat().num_sites();
  const VectorX u0 = z_sqp.segment(t->control_offset(0), nu);
  EXPECT_GT((u0.head(ns) - u0.tail(ns)).lpNorm<Eigen::Infinity>(), 0.05);  // mm
  if (ceres) {
    VectorX z_ceres = start;
    const SolveSummary r = SolveWithCeres(CeresReferenceOptions{}, t, z_ceres);
    ASSERT_EQ(r.termination, Termination::kConverged) << r.FullReport();
    EXPECT_LE(r.max_defect, 1e-8);
    EXPECT_NEAR(s.cost, r.cost, 1e-6 * r.cost) << r.BriefReport() << "\n" << s.BriefReport();
    EXPECT_NEAR(u0[0], z_ceres[t->control_offset(0)], 1e-4);
  }
  if (!ipopt) return;
  if (!HaveIpopt()) GTEST_SKIP() << "built without IPOPT";
  VectorX z_ipopt = start;
  const SolveSummary i = SolveWithIpopt(IpoptOptions{}, t, z_ipopt);
  ASSERT_EQ(i.termination, Termination::kConverged) << i.FullReport();
  EXPECT_LE(i.max_defect, 1e-8);
  EXPECT_NEAR(s.cost, i.cost, 1e-6 * i.cost) << i.BriefReport() << "\n" << s.BriefReport();
  EXPECT_NEAR(u0[0], z_ipopt[t->control_offset(0)], 1e-4);
}

TEST(MpcController, ConvergedUpdateAgreesWithIpoptAndCeres) { ExpectAgreement(5, true, true); }

// Consecutive updates: the second starts from the first's solution shifted. Measured: the
// converging SQP does NOT take fewer steps warm (7 warm, 6 cold to 1e-10: the first step
// leaves a defect of ~3e-2 from the plant's nonlinearity either way, and the cold start, the
// commands at the primer lengths, is itself near the optimum under the primer-rate weight),
// but the warm start's first step lands nearer the optimum (its cost gap a third of the
// cold one's), which is what a real-time iteration sends to the actuators.
TEST(MpcController, WarmStartImprovesTheFirstStep) {
  const plant::PlantModel& model = Aerobat();
  const plant::PlantOptions plant_options = RollGimbal();
  MpcController warm(model, plant_options, Converging());
  VectorX x = KickedState(plant_options, 200);
  VectorX u(model.nu());
  warm.Update(0.0, x, u, nullptr);
  ASSERT_TRUE(warm.last_summary().IsUsable()) << warm.last_summary().FullReport();
  plant::PlantWorkspace ws(model);
  for (int i = 0; i < 50; ++i) plant::Step(model, plant_options, u, 1e-4, false, x, &ws);
  warm.Update(5e-3, x, u, nullptr);
  const SolveSummary warm_summary = warm.last_summary();
  MpcController cold(model, plant_options, Converging());
  cold.Update(5e-3, x, u, nullptr);
  const SolveSummary& cold_summary = cold.last_summary();
  ASSERT_TRUE(warm_summary.IsUsable()) << warm_summary.FullReport();
  ASSERT_TRUE(cold_summary.IsUsable()) << cold_summary.FullReport();
  EXPECT_NEAR(warm_summary.cost, cold_summary.cost, 1e-8 * cold_summary.cost);
  ASSERT_GE(warm_summary.log.size(), 2u);
  ASSERT_GE(cold_summary.log.size(), 2u);
  const double optimum = cold_summary.cost;
  EXPECT_LT(std::abs(warm_summary.log[1].cost - optimum),
            0.5 * std::abs(cold_summary.log[1].cost - optimum))
      << warm_summary.FullReport() << "\n" << cold_summary.FullReport();
}

// A final roll rate of 50 rad/s 20 ms after a measured 6 rad/s, with the primers' rate held
// to the actuator, is out of reach: the SQP says kInfeasible (from the QP's certificate).
TEST(MpcController, UnreachableFinalRollRateIsInfeasible) {
  const plant::PlantModel& model = Aerobat();
  const plant::PlantOptions plant_options = RollGimbal();
  MpcProblem problem(model, plant_options, MpcCost{});
  const VectorX x = problem.ToScaled(KickedState(plant_options, 200));
  OcpConstraints c;
  c.duration = 0.02;
  c.x_initial = x;
  c.u_lower = c.u_upper = VectorX::Zero(model.nu());
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < model.num_sites(); ++k) {
      c.u_lower[side * model.num_sites() + k] = model.site_min(k) * 1e3;
      c.u_upper[side * model.num_sites() + k] = model.site_max(k) * 1e3;
    }
  }
  c.x_final = VectorX::Constant(model.nx(), std::numeric_limits<double>::quiet_NaN());
  c.x_final[StateLayout::kBodyRate] = 50.0;
  CollocationOptions co;
  co.cost_quadrature = CostQuadrature::kNodes;
  HermiteSimpsonTranscription t(&problem, co, c);
  VectorX z = t.RolloutGuess(x.segment(StateLayout::kPrimers, model.nu()), 5);
  SqpSolver sqp(&t);
  const SolveSummary s = sqp.Solve(SqpOptions{}, z);
  EXPECT_EQ(s.termination, Termination::kInfeasible) << s.FullReport();
  EXPECT_TRUE(z.allFinite());
}

// Closed loop on the roll gimbal with real-time iterations: after the 6 rad/s kick the bank
// (which open loop keeps and grows past 10°) is back within 2° and stays there from 3 gait
// cycles on; no update fails.
TEST(MpcController, ClosedLoopRollGimbalSettles) {
  const plant::PlantModel& model = Aerobat();
  const plant::PlantOptions plant_options = RollGimbal();
  VectorX x = model.InitialState();
  plant::ApplyStand(plant_options.stand, x);
  x[StateLayout::kBodyRate] = 6.0;
  MpcLog log;
  const plant::Controller mpc = MakeMpcController(model, plant_options, MpcOptions{}, &log);
  plant::Trajectory trajectory;
  const double duration = 0.35;
  const plant::SimulationSummary s =
      plant::Simulate(model, plant_options, x, mpc, duration, &trajectory);
  ASSERT_TRUE(s.IsUsable()) << s.FullReport();
  EXPECT_EQ(log.Failures(), 0);
  EXPECT_EQ(static_cast<int>(log.solves.size()), 70);
  double late_roll = 0.0;
  for (const auto& sample : trajectory.samples) {
    if (sample.time_s >= 0.3) late_roll = std::max(late_roll, std::abs(sample.roll_deg));
  }
  EXPECT_LT(late_roll, 2.0);
  // Open loop the same kick leaves more than 10° of bank.
  plant::Trajectory open_loop;
  plant::Simulate(model, plant_options, x, model.NominalCommands(), duration, &open_loop);
  EXPECT_GT(std::abs(open_loop.samples.back().roll_deg), 10.0);
}

// The reduced predictor (MpcOptions::predictor_states, mpc_problem.h "State vector") solves the
// same problem as the full one: from the kicked gimbal state (on the lifting line's invariant),
// the warm start, one real-time step and the converged solve give the same costs to 1e-9
// (relative), and the reduced iterate is the full one without the G̃ rows. Exact in
// arithmetic: G̃ - P (a1 g_1 + a2 g_2) has zero rate for every state and command, so both the
// Hermite-Simpson defects and their linearization carry it unchanged from x_0, where it is 0.
TEST(MpcController, ReducedPredictorSolvesTheSameProblem) {
  // Relative agreement of costs and absolute agreement (scaled units: rad, rad/s, mm, m²/s) of
  // the iterates; round-off of two differently ordered 53- and 69-state eliminations.
  constexpr double kCostTolerance = 1e-9;
  constexpr double kIterateTolerance = 1e-7;
  const plant::PlantModel& model = Aerobat();
  const plant::PlantOptions plant_options = RollGimbal();
  const VectorX x = KickedState(plant_options, 200);
  const int a0 = model.layout().aero, n = model.aero().num_strips();
  PlantPredictor check(model, plant_options, PredictorCost{});
  ASSERT_LT(check.AeroInvariantResidual(x), 1e-12);
  MpcOptions options = Converging();
  options.predictor_states = PredictorStates::kFull;
  MpcController full(model, plant_options, options);
  options.predictor_states = PredictorStates::kReduced;
  MpcController reduced(model, plant_options, options);
  ASSERT_EQ(full.transcription()->nx(), model.nx());
  ASSERT_EQ(reduced.transcription()->nx(), model.nx() - n);
  EXPECT_EQ(reduced.problem()->predictor_states(), PredictorStates::kReduced);
  // ToScaled / FromScaled round trip through the reduced state.
  EXPECT_LT((reduced.problem()->FromScaled(reduced.problem()->ToScaled(x)) - x)
                .lpNorm<Eigen::Infinity>(),
            1e-12);
  HermiteSimpsonTranscription* tf = full.transcription();
  HermiteSimpsonTranscription* tr = reduced.transcription();
  // z of the full problem without the G̃ rows of every node.
  auto project = [&](const VectorX& z_full) {
    VectorX z(tr->num_variables());
    for (int k = 0; k < tf->num_nodes(); ++k) {
      const auto xk = z_full.segment(tf->state_offset(k), tf->nx());
      z.segment(tr->state_offset(k), tr->nx()) << xk.head(a0), xk.tail(2 * n);
      z.segment(tr->control_offset(k), tr->nu()) =
          z_full.segment(tf->control_offset(k), tf->nu());
    }
    EXPECT_EQ(z.size() - tr->state_offset(tf->num_nodes() - 1) - tr->nx() - tr->nu(),
              z_full.size() - tf->state_offset(tf->num_nodes() - 1) - tf->nx() - tf->nu());
    z.tail(z.size() - tr->state_offset(tf->num_nodes() - 1) - tr->nx() - tr->nu()) =
        z_full.tail(z.size() - tr->state_offset(tf->num_nodes() - 1) - tr->nx() - tr->nu());
    return z;
  };
  const VectorX start_full = full.Prepare(0.0, x);
  const VectorX start_reduced = reduced.Prepare(0.0, x);
  EXPECT_LT((project(start_full) - start_reduced).lpNorm<Eigen::Infinity>(), kIterateTolerance);
  for (const bool converge : {false, true}) {
    SCOPED_TRACE(converge ? "converged" : "one real-time step");
    SqpOptions o;
    o.constraint_tolerance = 1e-10;
    if (!converge) {
      o.mode = SqpMode::kRealTimeIteration;
      o.max_iterations = 1;
      o.accept_inexact_qp = true;
    }
    VectorX z_full = start_full, z_reduced = start_reduced;
    SqpSolver sqp_full(tf), sqp_reduced(tr);
    const SolveSummary sf = sqp_full.Solve(o, z_full);
    const SolveSummary sr = sqp_reduced.Solve(o, z_reduced);
    if (converge) {
      ASSERT_EQ(sf.termination, Termination::kConverged) << sf.FullReport();
      ASSERT_EQ(sr.termination, Termination::kConverged) << sr.FullReport();
    }
    EXPECT_EQ(sf.iterations, sr.iterations);
    EXPECT_NEAR(sr.initial_cost, sf.initial_cost, kCostTolerance * sf.initial_cost);
    EXPECT_NEAR(sr.cost, sf.cost, kCostTolerance * sf.cost);
    EXPECT_LT((project(z_full) - z_reduced).lpNorm<Eigen::Infinity>(), kIterateTolerance);
    // The full solution keeps G̃ on the invariant at every node.
    for (int k = 0; k < tf->num_nodes(); ++k) {
      EXPECT_LT(check.AeroInvariantResidual(
                    full.problem()->FromScaled(z_full.segment(tf->state_offset(k), tf->nx()))),
                kIterateTolerance);
    }
  }
}

// Differential mode only (issue 11, deliverable 7): the controls are the left-minus-right
// amplitudes v, u = nominal ± v. Its Jacobians are the full problem's times the map M, and in
// closed loop on the roll gimbal after the seed's kick every command sent keeps the symmetric
// mode (u_L + u_R)/2 at its nominal value to rounding, the primer lengths likewise, while the
// differential mode moves and settles the bank as the seed's planar primers do.
TEST(MpcController, DifferentialModeJacobiansAreTheMappedFullOnes) {
  const plant::PlantModel& model = Aerobat();
  const plant::PlantOptions plant_options = RollGimbal();
  MpcProblem full(model, plant_options, MpcCost{});
  MpcProblem diff(model, plant_options, MpcCost{}, MpcPrimerModes::kDifferential);
  const int nx = model.nx(), nu = model.nu(), ns = model.num_sites();
  ASSERT_EQ(diff.nu(), ns);
  const VectorX x = full.ToScaled(KickedState(plant_options, 200));
  const VectorX v = (VectorX(ns) << 0.3, -0.2, 0.1).finished();
  const VectorX u = diff.PlantCommands(v);
  // The symmetric mode at nominal, the differential one = v (mm).
  const VectorX nominal = model.NominalCommands() / MpcProblem::kControlScale;
  for (int k = 0; k < ns; ++k) {
    EXPECT_NEAR(0.5 * (u[k] + u[ns + k]), 0.5 * (nominal[k] + nominal[ns + k]), 1e-12);
    EXPECT_NEAR(0.5 * (u[k] - u[ns + k]), v[k], 1e-12);
  }
  EXPECT_NEAR((diff.ControlsOf(u) - v).norm(), 0.0, 1e-12);
  VectorX f_full(nx), f_diff(nx);
  MatrixX fx_full(nx, nx), fu_full(nx, nu), fx_diff(nx, nx), fu_diff(nx, ns);
  full.Dynamics(0.0, x, u, f_full, &fx_full, &fu_full);
  diff.Dynamics(0.0, x, v, f_diff, &fx_diff, &fu_diff);
  EXPECT_EQ(f_full, f_diff);
  EXPECT_EQ(fx_full, fx_diff);
  EXPECT_TRUE(testing::MatricesMatch(fu_diff, fu_full * diff.control_map()));
  const int nr = full.nr();
  ASSERT_EQ(diff.nr(), nr);
  VectorX r_full(nr), r_diff(nr);
  MatrixX rx_full(nr, nx), ru_full(nr, nu), rx_diff(nr, nx), ru_diff(nr, ns);
  full.StageResidual(0.01, x, u, r_full, &rx_full, &ru_full);
  diff.StageResidual(0.01, x, v, r_diff, &rx_diff, &ru_diff);
  EXPECT_EQ(r_full, r_diff);
  EXPECT_EQ(rx_full, rx_diff);
  // ∂r/∂v against central differences (the residual is linear in v).
  EXPECT_TRUE(testing::JacobianMatches(
      [&](const VectorX& w) {
        VectorX r(nr);
        diff.StageResidual(0.01, x, w, r, nullptr, nullptr);
        return r;
      },
      v, ru_diff));
}

TEST(MpcController, DifferentialModeKeepsTheSymmetricModeAtNominal) {
  const plant::PlantModel& model = Aerobat();
  const plant::PlantOptions plant_options = RollGimbal();
  VectorX x = model.InitialState();
  plant::ApplyStand(plant_options.stand, x);
  x[StateLayout::kBodyRate] = 6.0;
  MpcOptions options;
  options.primer_modes = MpcPrimerModes::kDifferential;
  MpcLog log;
  const plant::Controller mpc = MakeMpcController(model, plant_options, options, &log);
  plant::Trajectory trajectory;
  const plant::SimulationSummary s =
      plant::Simulate(model, plant_options, x, mpc, 0.35, &trajectory);
  ASSERT_TRUE(s.IsUsable()) << s.FullReport();
  EXPECT_EQ(log.Failures(), 0);
  const int ns = model.num_sites();
  const VectorX nominal = model.NominalCommands();
  // Rounding of nominal ± v in mm, then the 1e-3 to metres: a few ulps of 1e-2 m.
  constexpr double kRounding = 1e-15;  // m
  double moved = 0.0;
  for (const MpcSolveRecord& r : log.solves) {
    for (int k = 0; k < ns; ++k) {
      EXPECT_NEAR(r.command_m[k] + r.command_m[ns + k], nominal[k] + nominal[ns + k], kRounding)
          << r.time_s;
      moved = std::max(moved, std::abs(r.command_m[k] - r.command_m[ns + k]));
    }
  }
  EXPECT_GT(moved, 1e-4);  // the differential mode moved by more than 0.1 mm
  for (const auto& sample : trajectory.samples) {
    for (int k = 0; k < ns; ++k) {
      EXPECT_NEAR(sample.primer_length_m(0, k) + sample.primer_length_m(1, k),
                  nominal[k] + nominal[ns + k], 1e-12)
          << sample.time_s;
    }
  }
  double late_roll = 0.0;
  for (const auto& sample : trajectory.samples) {
    if (sample.time_s >= 0.3) late_roll = std::max(late_roll, std::abs(sample.roll_deg));
  }
  EXPECT_LT(late_roll, 2.0);
}

// A commanded bank on the roll gimbal (issue 11, deliverable 8): from level at rest, the MPC
// with the shaped reference brings the roll to the 10° target and holds it: within 1.5° over
// the last 0.1 s of 0.5 s (the shaped reference is within 2 % of the target from 0.175 s).
TEST(MpcController, RollTargetOnTheGimbalIsReached) {
  const plant::PlantModel& model = Aerobat();
  const plant::PlantOptions plant_options = RollGimbal();
  VectorX x = model.InitialState();
  plant::ApplyStand(plant_options.stand, x);
  MpcOptions options;
  options.roll_target_deg = 10.0;
  options.roll_target_time_constant_s = 0.03;
  MpcLog log;
  const plant::Controller mpc = MakeMpcController(model, plant_options, options, &log);
  plant::Trajectory trajectory;
  const plant::SimulationSummary s =
      plant::Simulate(model, plant_options, x, mpc, 0.5, &trajectory);
  ASSERT_TRUE(s.IsUsable()) << s.FullReport();
  EXPECT_EQ(log.Failures(), 0);
  double worst = 0.0, peak = 0.0;
  for (const auto& sample : trajectory.samples) {
    peak = std::max(peak, sample.roll_deg);
    if (sample.time_s >= 0.4) worst = std::max(worst, std::abs(sample.roll_deg - 10.0));
  }
  EXPECT_LT(worst, 1.5);
  EXPECT_LT(peak, 15.0);  // no large overshoot
}

}  // namespace
}  // namespace primer::control

namespace primer::control {
namespace {

// The options' field list: the rules name the field, and the JSON round trip keeps every value.
TEST(MpcOptions, FieldsCheckAndRoundTrip) {
  MpcOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why)) << why;
  options.horizon_nodes = 1;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("horizon_nodes"), std::string::npos) << why;
  options = MpcOptions{};
  options.cost.primer_rate_weight = -1.0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("cost.primer_rate_weight"), std::string::npos) << why;
  options = MpcOptions{};
  options.solver = MpcSolver::kCeres;
  options.mode = MpcMode::kConverge;
  options.roll_target_deg = -12.5;
  options.roll_target_time_constant_s = 0.04;
  options.roll_target_turn_rate_radps = -0.5;
  options.primer_modes = MpcPrimerModes::kDifferential;
  options.predictor_states = PredictorStates::kFull;
  MpcOptions back;
  FieldsFromJson(FieldsToJson(options), "test", &back);
  EXPECT_EQ(back.solver, MpcSolver::kCeres);
  EXPECT_EQ(back.mode, MpcMode::kConverge);
  EXPECT_EQ(back.roll_target_deg, -12.5);
  EXPECT_EQ(back.primer_modes, MpcPrimerModes::kDifferential);
  EXPECT_EQ(back.predictor_states, PredictorStates::kFull);
  EXPECT_EQ(back.roll_target_time_constant_s, 0.04);
  EXPECT_EQ(FieldsToJson(back), FieldsToJson(options));
}

}  // namespace
}  // namespace primer::control
