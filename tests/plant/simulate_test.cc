// RK4 simulation: convergence order, conservation laws, mirror symmetry, summary and errors.

#include "plant/simulate.h"

#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "aero/aero_code.h"
#include "common/error.h"
#include "plant/plant_io.h"

namespace primer::plant {
namespace {

const PlantModel& Model() {
  static const PlantModel* model = new PlantModel(LoadPlant("aerobat"));
  return *model;
}

// The mechanical part of the state (everything but the primers and aero states).
VectorX Mechanical(const VectorX& x) { return x.head(StateLayout::kPrimers); }

VectorX FinalState(const PlantOptions& options, const VectorX& x0, double duration) {
  const PlantModel& model = Model();
  const SimulationSummary s =
      Simulate(model, options, x0, model.NominalCommands(), duration, nullptr);
  EXPECT_TRUE(s.IsUsable()) << s.FullReport();
  return s.final_state;
}

TEST(Simulate, Rk4ErrorFallsSixteenfoldPerHalving) {
  // Full plant (unsteady aero, regulated crank, gravity, damping) over 20 ms (a fifth of a
  // flap); the reference uses a step 16× finer than the coarse one.
  const PlantModel& model = Model();
  PlantOptions options;
  VectorX x0 = model.InitialState();
  x0[StateLayout::kBodyRate] = 2.0;  // break the symmetry too
  constexpr double kDuration = 0.02;
  options.time_step_s = 2.5e-5;
  const VectorX reference = Mechanical(FinalState(options, x0, kDuration));
  options.time_step_s = 4e-4;
  const double e1 = (Mechanical(FinalState(options, x0, kDuration)) - reference).norm();
  options.time_step_s = 2e-4;
  const double e2 = (Mechanical(FinalState(options, x0, kDuration)) - reference).norm();
  const double ratio = e1 / e2;
  // 2^4 = 16 for a fourth-order method; the reference's own error is < 1/256 of e2's.
  EXPECT_GT(ratio, 12.0) << "e(4e-4) = " << e1 << ", e(2e-4) = " << e2;
  EXPECT_LT(ratio, 20.0) << "e(4e-4) = " << e1 << ", e(2e-4) = " << e2;
}

TEST(Simulate, FreeSystemConservesEnergyAndMomenta) {
  // Aero and damping off, crank unregulated (no motor), gravity on: a conservative system.
  // Total energy, horizontal linear momentum and angular momentum about the system CoM are
  // invariants; RK4 at dt = 1e-4 keeps them to ~1e-9 relative over 50 ms (5e2 steps).
  const PlantModel& model = Model();
  PlantOptions options;
  options.aerodynamics = false;
  options.joint_damping = false;
  options.crank_mode = CrankMode::kUnregulated;
  VectorX x0 = model.InitialState();
  x0.segment<3>(StateLayout::kBodyRate) << 1.0, -0.5, 0.3;
  const VectorX u = model.NominalCommands();
  const Mechanics m0 = EvaluateMechanics(model, options, x0, u);
  const VectorX x1 = FinalState(options, x0, 0.05);
  const Mechanics m1 = EvaluateMechanics(model, options, x1, u);
  constexpr double kRelative = 1e-7;  // integration accuracy, far above round-off
  const double e0 = m0.kinetic_j + m0.potential_j, e1 = m1.kinetic_j + m1.potential_j;
  EXPECT_NEAR(e1, e0, kRelative * std::abs(e0));
  EXPECT_NEAR(m1.linear_momentum_W[0], m0.linear_momentum_W[0],
              kRelative * m0.linear_momentum_W.norm());
  EXPECT_NEAR(m1.linear_momentum_W[1], m0.linear_momentum_W[1],
              kRelative * m0.linear_momentum_W.norm());
  EXPECT_LT((m1.angular_momentum_W - m0.angular_momentum_W).norm(),
            kRelative * m0.angular_momentum_W.norm());
  // Gravity did change the vertical momentum (the test would notice a missing gravity).
  EXPECT_GT(std::abs(m1.linear_momentum_W[2] - m0.linear_momentum_W[2]), 1e-3);
  // And the crank moved freely.
  EXPECT_NE(x1[StateLayout::kCrankRate], x0[StateLayout::kCrankRate]);
}

TEST(Simulate, DrivenWingsConserveMomentaWithoutAeroAndGravity) {
  // The crank motor and joint damping are internal: with aero and gravity off the angular
  // momentum about the CoM and the linear momentum stay constant while the wings flap.
  const PlantModel& model = Model();
  PlantOptions options;
  options.aerodynamics = false;
  options.gravity = false;
  VectorX x0 = model.InitialState();
  x0.segment<3>(StateLayout::kBodyRate) << 2.0, 1.0, -1.0;
  const VectorX u = model.NominalCommands();
  const Mechanics m0 = EvaluateMechanics(model, options, x0, u);
  const VectorX x1 = FinalState(options, x0, 0.1);
  const Mechanics m1 = EvaluateMechanics(model, options, x1, u);
  constexpr double kRelative = 1e-7;
  EXPECT_LT((m1.angular_momentum_W - m0.angular_momentum_W).norm(),
            kRelative * m0.angular_momentum_W.norm());
  EXPECT_LT((m1.linear_momentum_W - m0.linear_momentum_W).norm(),
            kRelative * m0.linear_momentum_W.norm());
  // Energy is not conserved (the motor works against damping): the test is not vacuous.
  EXPECT_GT(std::abs(m1.kinetic_j - m0.kinetic_j), 1e-6);
}

TEST(Simulate, EqualPrimersKeepRollAndYawAtZero) {
  const PlantModel& model = Model();
  PlantOptions options;
  Trajectory trajectory;
  const SimulationSummary s = Simulate(model, options, model.InitialState(),
                                       model.NominalCommands(), 0.1, &trajectory);
  ASSERT_TRUE(s.IsUsable()) << s.FullReport();
  // The open-loop plant pitches through ±90° (Euler roll/yaw jump to 180° there), so the
  // test reads the attitude quaternion: a pure pitch rotation has q_x = q_z = 0.
  constexpr double kRoundOff = 1e-12;
  for (const TrajectorySample& t : trajectory.samples) {
    ASSERT_LT(std::abs(t.body_rates_radps[0]) + std::abs(t.body_rates_radps[2]), kRoundOff)
        << t.time_s;
    ASSERT_LT(std::abs(t.position_m[1]) + std::abs(t.velocity_mps[1]), kRoundOff) << t.time_s;
    ASSERT_LT(std::abs(t.aero_moment_B_nm[0]) + std::abs(t.aero_moment_B_nm[2]), kRoundOff);
  }
  EXPECT_LT(std::abs(s.final_state[StateLayout::kAttitude + 1]) +
                std::abs(s.final_state[StateLayout::kAttitude + 3]),
            kRoundOff);
  // Asymmetric primers do roll it.
  VectorX u = model.NominalCommands();
  u[0] = model.site_max(0);
  const SimulationSummary rolled =
      Simulate(model, options, model.InitialState(), u, 0.1, &trajectory);
  EXPECT_GT(std::abs(rolled.final_state[StateLayout::kBodyRate]), 1e-3);
}

// The aerodynamic kernels' instruction sets (aero/aero_code.h) round identically: the same
// flight, primers moving and the unsteady lift on, ends in the same bits whichever runs.
TEST(Simulate, EveryAeroCodeFliesTheSameBits) {
  const PlantModel& model = Model();
  PlantOptions options;
  VectorX u = model.NominalCommands();
  u[0] = model.site_max(0);
  auto final_state = [&](aero::AeroCode code) {
    const aero::internal::AeroKernels* before =
        aero::internal::ExchangeActiveAeroKernels(&aero::internal::AeroKernelsFor(code));
    const SimulationSummary s = Simulate(model, options, model.InitialState(), u, 0.03, nullptr);
    aero::internal::ExchangeActiveAeroKernels(before);
    EXPECT_TRUE(s.IsUsable()) << s.FullReport();
    return s.final_state;
  };
  const VectorX expected = final_state(aero::AeroCode::kBaseline);
  int compared = 0;
  for (const aero::AeroCode code : {aero::AeroCode::kAvx2, aero::AeroCode::kAvx512}) {
    if (!aero::AeroCodeAvailable(code)) continue;
    const VectorX actual = final_state(code);
    ASSERT_EQ(actual.size(), expected.size());
    EXPECT_EQ(std::memcmp(actual.data(), expected.data(), sizeof(double) * expected.size()), 0)
        << aero::ToString(code) << ": largest difference "
        << (actual - expected).lpNorm<Eigen::Infinity>();
    ++compared;
  }
  if (compared == 0) GTEST_SKIP() << "this build or CPU has no aerodynamic variant";
}

TEST(Simulate, SummaryAndTrajectory) {
  const PlantModel& model = Model();
  PlantOptions options;
  options.decimation = 10;
  Trajectory trajectory;
  const SimulationSummary s = Simulate(model, options, model.InitialState(),
                                       model.NominalCommands(), 0.05, &trajectory);
  ASSERT_TRUE(s.IsUsable()) << s.FullReport();
  EXPECT_EQ(s.steps, 500);
  EXPECT_DOUBLE_EQ(s.duration_s, 0.05);
  EXPECT_EQ(s.samples, 51);  // every 10th step from 0, plus the final state
  EXPECT_EQ(static_cast<int>(trajectory.samples.size()), 51);
  EXPECT_DOUBLE_EQ(trajectory.samples.back().time_s, 0.05);
  EXPECT_TRUE(std::isfinite(s.mean_lift_over_weight));
  EXPECT_GT(s.mean_lift_over_weight, 0.0);
  ASSERT_TRUE(s.roll_rate_settle_cycles.has_value());  // never above 0.5 rad/s
  EXPECT_EQ(*s.roll_rate_settle_cycles, 0.0);
  EXPECT_GE(s.pitch_oscillation_amplitude_deg, 0.0);
  EXPECT_GT(s.wall_time_s, 0.0);
  EXPECT_EQ(trajectory.site_names.size(), 3u);
  EXPECT_DOUBLE_EQ(trajectory.samples[0].pitch_deg, 16.0);
  EXPECT_NEAR(trajectory.samples[0].crank_rad, -kPi / 2, 1e-15);
  EXPECT_FALSE(s.BriefReport().empty());
  // A disturbance that is never rejected: |p| stays above 0.5 rad/s → no settle time.
  VectorX x0 = model.InitialState();
  x0[StateLayout::kBodyRate] = 6.0;
  PlantOptions free_options;
  free_options.aerodynamics = false;
  const SimulationSummary spun =
      Simulate(model, free_options, x0, model.NominalCommands(), 0.02, nullptr);
  EXPECT_FALSE(spun.roll_rate_settle_cycles.has_value());
  EXPECT_GT(spun.max_abs_roll_deg, 1.0);
}

TEST(Simulate, BadInputThrows) {
  const PlantModel& model = Model();
  PlantOptions options;
  options.time_step_s = 0.0;
  try {
    Simulate(model, options, model.InitialState(), model.NominalCommands(), 0.01, nullptr);
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("time_step_s = 0"), std::string::npos) << e.what();
  }
  PlantOptions ok;
  EXPECT_THROW(Simulate(model, ok, VectorX::Zero(3), model.NominalCommands(), 0.01, nullptr),
               Error);
  EXPECT_THROW(Simulate(model, ok, model.InitialState(), model.NominalCommands(), -1.0, nullptr),
               Error);
  EXPECT_THROW(Simulate(model, ok, model.InitialState(), VectorX::Zero(2), 0.01, nullptr), Error);
}

}  // namespace
}  // namespace primer::plant
