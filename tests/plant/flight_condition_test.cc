// Issue 8, the plant at a flight condition: the bounded aerodynamic bias, the inertial pitch
// oscillation, the body damping couple and the test stands.

#include <cmath>
#include <algorithm>
#include <iostream>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "plant/plant_dynamics.h"
#include "plant/plant_io.h"
#include "common/error.h"
#include "common/units.h"
#include "plant/simulate.h"
#include "support/allocation_counter.h"

namespace primer::plant {
namespace {

const PlantModel& Model() {
  static const PlantModel* model = new PlantModel(LoadPlant("aerobat"));
  return *model;
}

// A wind tunnel at the reference condition (2.08 m/s, the plant file's 16° pitch) with the
// given free rotations.
TestStand Tunnel(std::array<bool, 3> free_rotations) {
  TestStand stand;
  stand.kind = StandKind::kWindTunnel;
  stand.freestream_speed_mps = 2.08;
  stand.free_rotations = free_rotations;
  return stand;
}

// Cycle means over [t0, t1) of the body-held plant (gravity off): pitch-up aerodynamic moment
// about the system centre of mass (N·m), world-x force of the distal strips (N) and lift/weight.
struct Bias {
  double pitch_moment_nm = 0.0;
  double distal_thrust_n = 0.0;
  double lift_over_weight = 0.0;
};

Bias HeldBodyBias(aero::CirculationDemand demand) {
  PlantParameters p = LoadPlant("aerobat");
  p.aero.circulation_demand = demand;
  const PlantModel model(p);
  PlantOptions options;
  options.gravity = false;
  options.stand = Tunnel({false, false, false});
  VectorX x = model.InitialState();
  ApplyStand(options.stand, x);
  const VectorX u = model.NominalCommands();
  PlantWorkspace ws(model);
  DynamicsWorkspace<double> d(model);
  VectorX x_dot(model.nx());
  const double dt = options.time_step_s;
  const int per_cycle = static_cast<int>(std::lround(0.1 / dt));
  Bias bias;
  VectorX x_before = x;
  for (int step = 0; step < 2 * per_cycle; ++step) {
    x_before = x;
    const Termination t = Step(model, options, u, dt, false, x, &ws);
    EXPECT_EQ(t, Termination::kConverged);
    if (step < per_cycle) continue;  // cycle 2 only
    // Everything at the step's start, x_before; the system CoM in B there.
    EXPECT_TRUE(EvaluateDynamics<double>(model, options, x_before, u, true, &d, x_dot));
    const Mechanics m = EvaluateMechanics(model, options, x_before, u);
    const Matrix3d r = RotationFromQuaternion(x_before.segment<4>(StateLayout::kAttitude));
    const Vector3d com = r.transpose() * (m.com_W - x_before.segment<3>(StateLayout::kPosition));
    const Vector3d moment = d.aero_moment_B - com.cross(d.aero_force_B);
    bias.pitch_moment_nm += -moment[1];  // nose-up is -y
    double thrust = 0.0;
    for (int j = 0; j < model.aero().num_strips(); ++j) {
      if (model.aero().strip(j).segment != aero::Segment::kDistal) continue;
      thrust += (r * Vector3d(d.strip_force_B.col(j))).x();
    }
    bias.distal_thrust_n += thrust;
    bias.lift_over_weight += d.lift_over_weight;
  }
  bias.pitch_moment_nm /= per_cycle;
  bias.distal_thrust_n /= per_cycle;
  bias.lift_over_weight /= per_cycle;
  return bias;
}

TEST(FlightCondition, BoundedDemandKeepsTheHeldBodyBiasSmall) {
  // Body held at the reference condition, gravity off, cycle 2: the default (bounded) demand
  // gives a small pitch bias and little distal thrust; the linear demand does not (the test
  // can fail). The numbers of all three demands are printed for the record (aero_model.h).
  const Bias bounded = HeldBodyBias(aero::CirculationDemand::kQuasiSteadyLift);
  const Bias linear = HeldBodyBias(aero::CirculationDemand::kLinearLiftSlope);
  const Bias normal = HeldBodyBias(aero::CirculationDemand::kNormalVelocity);
  for (const auto& [name, b] : {std::pair{"quasi_steady_lift", bounded},
                                std::pair{"normal_velocity", normal},
                                std::pair{"linear_lift_slope", linear}}) {
    std::cout << name << ": pitch-up moment " << b.pitch_moment_nm << " N·m, distal thrust "
              << b.distal_thrust_n << " N, lift/weight " << b.lift_over_weight << "\n";
  }
  EXPECT_LE(std::abs(bounded.pitch_moment_nm), 0.006);
  EXPECT_LE(bounded.distal_thrust_n, 0.2);
  // Measured: quasi_steady_lift 0.0041 N·m, -0.25 N (net drag), 0.37; normal_velocity
  // 0.028 N·m, 0.07 N, 0.62; linear_lift_slope 0.038 N·m, 0.18 N, 0.71.
  EXPECT_GT(std::abs(linear.pitch_moment_nm), 0.03);
  EXPECT_GT(std::abs(normal.pitch_moment_nm), 0.02);
  EXPECT_GT(linear.distal_thrust_n, bounded.distal_thrust_n + 0.3);
  EXPECT_NEAR(bounded.lift_over_weight, 0.37, 0.01);
}

}  // namespace
}  // namespace primer::plant

namespace primer::plant {
namespace {

// A roll-gimbal state: the reference attitude, a roll rate, the wings mid-stroke.
VectorX GimbalState(const PlantModel& model, const TestStand& stand) {
  VectorX x = model.InitialState();
  x[StateLayout::kBodyRate] = 6.0;
  x[StateLayout::kCrank] += 0.7;
  ApplyStand(stand, x);
  return x;
}

TEST(TestStands, RollGimbalHoldsPitchYawAndTranslationExactly) {
  const PlantModel& model = Model();
  PlantOptions options;
  options.stand = Tunnel({true, false, false});
  VectorX x0 = model.InitialState();
  x0[StateLayout::kBodyRate] = 6.0;
  x0[StateLayout::kBodyRate + 1] = 1.0;  // held: ApplyStand clears it
  ApplyStand(options.stand, x0);
  EXPECT_EQ(x0[StateLayout::kBodyRate + 1], 0.0);
  EXPECT_EQ(x0.segment<3>(StateLayout::kVelocity), Vector3d::Zero());
  Trajectory trajectory;
  const SimulationSummary s =
      Simulate(model, options, x0, model.NominalCommands(), 0.1, &trajectory);
  ASSERT_TRUE(s.IsUsable()) << s.FullReport();
  bool rolled = false;
  for (const TrajectorySample& t : trajectory.samples) {
    EXPECT_EQ(t.position_m, Vector3d::Zero());
    EXPECT_EQ(t.velocity_mps, Vector3d::Zero());
    EXPECT_EQ(t.body_rates_radps[1], 0.0);
    EXPECT_EQ(t.body_rates_radps[2], 0.0);
    // The roll axis (body x) stays where it was: pitch and yaw are held.
    EXPECT_NEAR(t.pitch_deg, 16.0, 1e-11);
    EXPECT_NEAR(t.yaw_deg, 0.0, 1e-11);
    if (std::abs(t.roll_deg) > 5.0) rolled = true;
  }
  EXPECT_TRUE(rolled);  // roll was free and moved
  // The stand delivered a pitch torque (the held axis felt a moment).
  double max_pitch_torque = 0.0;
  for (const TrajectorySample& t : trajectory.samples) {
    max_pitch_torque = std::max(max_pitch_torque, std::abs(t.stand_torque_B_nm[1]));
    EXPECT_EQ(t.stand_torque_B_nm[0], 0.0);  // roll free: no torque
  }
  EXPECT_GT(max_pitch_torque, 1e-3);
}

TEST(TestStands, GimbalTorqueIsTheMomentTheFreeBodyWouldFeel) {
  // At one instant: the free plant flying at the freestream speed (same relative air, same
  // attitude and rates) has the same mass matrix and right-hand side; the gimbal's held rows
  // are what its constraint must supply for the gimbal's accelerations: λ = M a - rhs, and the
  // free rows of M a - rhs vanish.
  const PlantModel& model = Model();
  for (const std::array<bool, 3> free : {std::array<bool, 3>{true, false, false},
                                         std::array<bool, 3>{false, false, false},
                                         std::array<bool, 3>{true, true, true}}) {
    SCOPED_TRACE(FreeRotationsToString(free));
    PlantOptions gimbal;
    gimbal.stand = Tunnel(free);
    const VectorX x = GimbalState(model, gimbal.stand);
    const VectorX u = model.NominalCommands();
    DynamicsWorkspace<double> wg(model);
    VectorX xd(model.nx());
    ASSERT_TRUE(EvaluateDynamics<double>(model, gimbal, x, u, true, &wg, xd));
    PlantOptions free_flight;
    VectorX xf = x;
    xf.segment<3>(StateLayout::kVelocity) = Vector3d(2.08, 0.0, 0.0);
    DynamicsWorkspace<double> wf(model);
    VectorX xfd(model.nx());
    ASSERT_TRUE(EvaluateDynamics<double>(model, free_flight, xf, u, true, &wf, xfd));
    // Same aerodynamics: the relative flow is the same.
    EXPECT_LT((wg.aero_force_B - wf.aero_force_B).norm(), 1e-12);
    const Eigen::Matrix<double, 7, 1> residual =
        wf.mass_matrix * wg.acceleration - wf.rhs;
    double scale = wf.rhs.head<6>().cwiseAbs().maxCoeff();
    for (int i = 0; i < 6; ++i) {
      const double expected = gimbal.stand.Holds(i) ? wg.stand_wrench[i] : 0.0;
      EXPECT_NEAR(residual[i], expected, 1e-12 * scale) << "row " << i;
      if (gimbal.stand.Holds(i)) {
        EXPECT_EQ(wg.acceleration[i], 0.0);
      } else {
        EXPECT_EQ(wg.stand_wrench[i], 0.0);
      }
    }
    // The crank's motor torque is the seventh row's constraint the same way.
    EXPECT_NEAR(residual[6], wg.motor_torque, 1e-12 * std::abs(wf.rhs[6]) + 1e-15);
    // Holding a free-flight acceleration to zero takes exactly the free plant's imbalance:
    // with everything held the stand's wrench is M_(·,φ) φ̈ - rhs, which the free plant's
    // accelerations would otherwise have turned into motion.
    if (!free[0] && !free[1] && !free[2]) {
      for (int i = 0; i < 6; ++i) {
        EXPECT_NEAR(wg.stand_wrench[i],
                    wf.mass_matrix(i, 6) * wg.acceleration[6] - wf.rhs[i], 1e-12 * scale);
      }
    }
  }
}

TEST(TestStands, StandStepsDoNotAllocateAndBadStatesAreRefused) {
  const PlantModel& model = Model();
  PlantOptions options;
  options.stand = Tunnel({true, false, false});
  VectorX x = GimbalState(model, options.stand);
  const VectorX u = model.NominalCommands();
  PlantWorkspace ws(model);
  long count = -1;
  {
    testing::AllocationCounter counter;
    EXPECT_EQ(Step(model, options, u, 1e-4, true, x, &ws), Termination::kConverged);
    count = counter.count();
  }
  EXPECT_EQ(count, 0);
  // A state that moves a held coordinate is refused by Simulate.
  VectorX moving = model.InitialState();  // 2.08 m/s forward
  EXPECT_THROW(Simulate(model, options, moving, u, 0.01, nullptr), Error);
  options.stand.freestream_speed_mps = -1.0;
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "PlantOptions: stand.freestream_speed_mps = -1, must be finite and >= 0");
}

TEST(TestStands, FreeRotationListsRoundTripAndBadNamesThrow) {
  EXPECT_EQ(FreeRotationsFromString("roll"), (std::array<bool, 3>{true, false, false}));
  EXPECT_EQ(FreeRotationsFromString("roll,pitch,yaw"), (std::array<bool, 3>{true, true, true}));
  EXPECT_EQ(FreeRotationsFromString("none"), (std::array<bool, 3>{false, false, false}));
  EXPECT_EQ(FreeRotationsToString({false, true, true}), "pitch,yaw");
  EXPECT_THROW(FreeRotationsFromString("rol"), Error);
  EXPECT_THROW(FreeRotationsFromString("roll,roll"), Error);
  EXPECT_THROW(FreeRotationsFromString(""), Error);
  EXPECT_EQ(StandKindFromString(ToString(StandKind::kWindTunnel)), StandKind::kWindTunnel);
  EXPECT_THROW(StandKindFromString("tunnel"), Error);
}

}  // namespace
}  // namespace primer::plant

namespace primer::plant {
namespace {

// Per-cycle half peak-to-peak pitch (deg) of `plant` with aerodynamics and gravity off from
// the reference start, over 0.3 s (three cycles).
std::vector<double> InertialPitchSwings(PlantParameters p) {
  const PlantModel model(p);
  PlantOptions options;
  options.aerodynamics = false;
  options.gravity = false;
  Trajectory trajectory;
  const SimulationSummary s =
      Simulate(model, options, model.InitialState(), model.NominalCommands(), 0.3, &trajectory);
  EXPECT_TRUE(s.IsUsable()) << s.FullReport();
  std::vector<double> swings;
  std::cout << p.name << " offset " << p.shoulder_offset_x_m << ":";
  for (int cycle = 0; cycle < 3; ++cycle) {
    double lo = 1e9, hi = -1e9;
    for (const TrajectorySample& t : trajectory.samples) {
      if (t.time_s < 0.1 * cycle - 1e-9 || t.time_s > 0.1 * (cycle + 1) + 1e-9) continue;
      lo = std::min(lo, t.pitch_deg);
      hi = std::max(hi, t.pitch_deg);
    }
    swings.push_back(0.5 * (hi - lo));
    std::cout << " " << swings.back();
  }
  std::cout << " deg\n";
  return swings;
}

TEST(FlightCondition, InertialPitchOscillationOfTheWingMasses) {
  // The seed's 10–15° pitch oscillation is the body's reaction to the wing masses swinging
  // behind its centre of mass: with aerodynamics and gravity off the plant swings by
  // ±14–18° per cycle (sim mass set, shoulders 42 mm behind), far less with the CAD plant's
  // shoulders near x = 0, and not at all with the shoulder offset at zero.
  for (const double swing : InertialPitchSwings(LoadPlant("aerobat"))) {
    EXPECT_GE(swing, 14.0);
    EXPECT_LE(swing, 18.0);
  }
  // aerobat_cad: shoulders at +0.5 mm (the CAD layout): measured 0.07° per cycle. With the
  // former -42 mm it swung 4.5–7°, which the second check keeps honest.
  for (const double swing : InertialPitchSwings(LoadPlant("aerobat_cad"))) {
    EXPECT_LT(swing, 0.2);
  }
  PlantParameters cad_sim_offset = LoadPlant("aerobat_cad");
  cad_sim_offset.shoulder_offset_x_m = -0.042;
  for (const double swing : InertialPitchSwings(cad_sim_offset)) {
    EXPECT_GE(swing, 4.5);
    EXPECT_LE(swing, 7.0);
  }
  PlantParameters centred = LoadPlant("aerobat");
  centred.shoulder_offset_x_m = 0.0;
  for (const double swing : InertialPitchSwings(centred)) EXPECT_LT(swing, 0.01);
}

TEST(FlightCondition, BodyDampingIsACouple) {
  // Pitch damping alone on a conservative plant (aero off, crank free, gravity on): roll, yaw
  // and the lateral states stay at zero, and the energy falls by exactly ∫ c q² dt.
  PlantParameters p = LoadPlant("aerobat");
  constexpr double kPitchDamping = 0.05;
  p.body_damping_nms = Vector3d(0.0, kPitchDamping, 0.0);
  const PlantModel model(p);
  PlantOptions options;
  options.aerodynamics = false;
  options.crank_mode = CrankMode::kUnregulated;
  VectorX x = model.InitialState();
  x[StateLayout::kBodyRate + 1] = 3.0;
  const VectorX u = model.NominalCommands();
  auto energy = [&](const VectorX& state) {
    const Mechanics m = EvaluateMechanics(model, options, state, u);
    return m.kinetic_j + m.potential_j;
  };
  const double e0 = energy(x);
  PlantWorkspace ws(model);
  const double dt = options.time_step_s;
  const int steps = 1000;  // 0.1 s
  std::vector<double> power;  // the plant's own dissipation output, at every step's start
  // ∫ c q² dt by Simpson's rule over pairs of steps (q at every step).
  std::vector<double> q2{x[StateLayout::kBodyRate + 1] * x[StateLayout::kBodyRate + 1]};
  for (int i = 0; i < steps; ++i) {
    ASSERT_EQ(Step(model, options, u, dt, true, x, &ws), Termination::kConverged);
    power.push_back(ws.start.damping_power_w);
    q2.push_back(x[StateLayout::kBodyRate + 1] * x[StateLayout::kBodyRate + 1]);
    for (const int k : {StateLayout::kBodyRate, StateLayout::kBodyRate + 2}) {
      ASSERT_LT(std::abs(x[k]), 1e-12) << "step " << i;
    }
    ASSERT_LT(std::abs(x[StateLayout::kPosition + 1]) + std::abs(x[StateLayout::kVelocity + 1]),
              1e-12);
    ASSERT_LT(std::abs(x[StateLayout::kAttitude + 1]) + std::abs(x[StateLayout::kAttitude + 3]),
              1e-12);
  }
  double integral = 0.0;
  for (int i = 0; i + 2 <= steps; i += 2) integral += dt / 3.0 * (q2[i] + 4.0 * q2[i + 1] + q2[i + 2]);
  const double dissipated = kPitchDamping * integral;
  const double drop = e0 - energy(x);
  EXPECT_GT(dissipated, 1e-4);  // not vacuous
  EXPECT_NEAR(drop, dissipated, 1e-6 * dissipated);
  // The damping power output is c q² at the same instants.
  for (int i = 0; i < steps; ++i) EXPECT_NEAR(power[i], kPitchDamping * q2[i], 1e-15);
}

TEST(FlightCondition, TumblingRunIsUnusableAndSymmetricRollStaysZero) {
  // The open loop from the reference start pitches over the top within two wingbeats: the run
  // completes but is not usable, with the reason. Symmetric primers: every attitude output
  // keeps zero roll (no 180° flip of the Euler roll at pitch 90°), and the pitch is
  // continuous through 90°.
  const PlantModel& model = Model();
  PlantOptions options;
  Trajectory trajectory;
  const SimulationSummary s = Simulate(model, options, model.InitialState(),
                                       model.NominalCommands(), 0.3, &trajectory);
  EXPECT_EQ(s.termination, Termination::kConverged);
  EXPECT_TRUE(s.tumbled);
  EXPECT_FALSE(s.IsUsable());
  EXPECT_GT(s.tumble_time_s, 0.1);
  EXPECT_NE(s.tumble_reason.find("turned over"), std::string::npos) << s.tumble_reason;
  EXPECT_NE(s.BriefReport().find("TUMBLED"), std::string::npos);
  EXPECT_LT(s.max_abs_roll_deg, 1e-9);
  double max_pitch = -1e9;
  for (std::size_t i = 0; i < trajectory.samples.size(); ++i) {
    const TrajectorySample& t = trajectory.samples[i];
    EXPECT_LT(std::abs(t.roll_deg), 1e-9) << t.time_s;
    EXPECT_LT(std::abs(t.yaw_deg), 1e-9) << t.time_s;
    EXPECT_LT(std::abs(t.quaternion[1]) + std::abs(t.quaternion[3]), 1e-12) << t.time_s;
    EXPECT_LT(std::abs(t.left_up), 1e-12) << t.time_s;
    EXPECT_NEAR(t.nose_up * t.nose_up + t.top_up * t.top_up, 1.0, 1e-12);
    if (i > 0) {
      EXPECT_LT(std::abs(t.pitch_deg - trajectory.samples[i - 1].pitch_deg), 5.0);
    }
    max_pitch = std::max(max_pitch, t.pitch_deg);
  }
  EXPECT_GT(max_pitch, 90.0);  // it did go over the top
}

TEST(FlightCondition, ContinuousAttitudePicksTheNearestEquivalentTriple) {
  // Just past the top: the plain Euler angles read (180°, 80°, 180°); near a previous (0°, 95°,
  // 0°) the continuous one reads (0°, 100°, 0°). And no wrap at ±180° in yaw.
  const Vector4d over = QuaternionFromAttitude(0.0, DegreesToRadians(100.0), 0.0);
  const Vector3d plain = AttitudeFromQuaternion(over);
  EXPECT_NEAR(std::abs(RadiansToDegrees(plain[0])), 180.0, 1e-9);
  const Vector3d c = ContinuousAttitude(over, Vector3d(0.0, DegreesToRadians(95.0), 0.0));
  EXPECT_NEAR(RadiansToDegrees(c[0]), 0.0, 1e-9);
  EXPECT_NEAR(RadiansToDegrees(c[1]), 100.0, 1e-9);
  EXPECT_NEAR(RadiansToDegrees(c[2]), 0.0, 1e-9);
  const Vector4d yawed = QuaternionFromAttitude(0.0, 0.0, DegreesToRadians(-175.0));
  const Vector3d y = ContinuousAttitude(yawed, Vector3d(0.0, 0.0, DegreesToRadians(178.0)));
  EXPECT_NEAR(RadiansToDegrees(y[2]), 185.0, 1e-9);
}

}  // namespace
}  // namespace primer::plant

namespace primer::plant {
namespace {

TEST(FlightCondition, EveryTrajectorySampleIsOneInstant) {
  // The joint angles recorded in a sample are the linkage's at that sample's own crank angle
  // and primer lengths (they used to come from the last RK4 stage, at t + dt: a step's worth
  // of motion, the crank 0.36° further at 10 Hz), and the outputs are those at its state.
  const PlantModel& model = Model();
  PlantOptions options;
  options.decimation = 7;
  Trajectory trajectory;
  VectorX u = model.NominalCommands();
  u[0] = model.site_max(0);  // a moving primer too
  const VectorX x0 = model.InitialState();
  const SimulationSummary s = Simulate(model, options, x0, u, 0.03, &trajectory);
  ASSERT_EQ(s.termination, Termination::kConverged);
  linkage::LinkageWorkspace lw(model.linkage());
  VectorX params[2] = {model.linkage().nominal_parameters(), model.linkage().nominal_parameters()};
  for (const TrajectorySample& t : trajectory.samples) {
    for (int side = 0; side < 2; ++side) {
      for (int k = 0; k < model.num_sites(); ++k) {
        params[side][model.site_parameter(k)] = t.primer_length_m(side, k);
      }
      ASSERT_EQ(linkage::Solve(model.linkage(), params[side], t.crank_rad, 1.0, 0.0, false, &lw),
                Termination::kConverged);
      EXPECT_NEAR(t.joint_angle_rad(side, 0), lw.angle(model.shoulder_angle()), 1e-12);
      EXPECT_NEAR(t.joint_angle_rad(side, 1), lw.angle(model.distal_angle()), 1e-12);
    }
  }
  // The first sample's outputs are those of x0 itself.
  DynamicsWorkspace<double> d(model);
  VectorX x_dot(model.nx());
  ASSERT_TRUE(EvaluateDynamics<double>(model, options, x0, u, true, &d, x_dot));
  EXPECT_EQ(trajectory.samples.front().lift_over_weight, d.lift_over_weight);
  EXPECT_EQ(trajectory.samples.front().motor_torque_nm, d.motor_torque);
}

}  // namespace
}  // namespace primer::plant
