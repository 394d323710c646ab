#include "control/closed_loop_flight.h"

#include <gtest/gtest.h>

#include <string>

#include "plant/plant_io.h"

namespace primer::control {
namespace {

plant::Trajectory Samples(const std::vector<Vector3d>& attitude_deg) {
  plant::Trajectory t;
  for (std::size_t i = 0; i < attitude_deg.size(); ++i) {
    plant::TrajectorySample s;
    s.time_s = 1e-3 * static_cast<double>(i);
    s.roll_deg = attitude_deg[i][0];
    s.pitch_deg = attitude_deg[i][1];
    s.yaw_deg = attitude_deg[i][2];
    t.samples.push_back(s);
  }
  return t;
}

// The largest deviation over samples and axes, the bank less the roll target, over the
// shorter of the two runs.
TEST(PeakAttitudeErrorDeg, IsTheLargestAxisDeviationFromTheReference) {
  const plant::Trajectory ref = Samples({{0, 10, 0}, {0, 12, 1}, {0, 14, 2}, {0, 0, 0}});
  const plant::Trajectory run = Samples({{1, 10, 0}, {-4, 15, 1}, {2, 14, -1}});
  EXPECT_DOUBLE_EQ(PeakAttitudeErrorDeg(run, ref, 0.0), 4.0);   // roll -4 at sample 1
  EXPECT_DOUBLE_EQ(PeakAttitudeErrorDeg(run, ref, -4.0), 6.0);  // roll 2 - (-4) at sample 2
  EXPECT_DOUBLE_EQ(PeakAttitudeErrorDeg(run, ref, 2.0), 6.0);   // roll -4 - 2
  EXPECT_DOUBLE_EQ(PeakAttitudeErrorDeg(Samples({{0, 0, 0}}), Samples({{0, 0, 9}}), 0.0), 9.0);
  EXPECT_EQ(PeakAttitudeErrorDeg(plant::Trajectory(), ref, 0.0), -1.0);
}

TEST(RobustnessScenarios, ListsBothSignsAndTheStandsHeldAxes) {
  const plant::PlantParameters aerobat = plant::LoadPlant("aerobat");
  plant::TestStand gimbal;
  gimbal.kind = plant::StandKind::kWindTunnel;
  gimbal.freestream_speed_mps = 2.08;
  gimbal.free_rotations = {true, false, false};
  const std::vector<RobustnessScenario> rows = RobustnessScenarios(aerobat, gimbal, {3, 9}, 5);
  ASSERT_EQ(rows.size(), 6u + 4u);
  const double roll[4] = {3, -3, 9, -9};
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(rows[i].kick_radps, Vector3d(roll[i], 0, 0));
    EXPECT_TRUE(rows[i].skipped.empty());
    EXPECT_EQ(rows[i].plant, nullptr);
  }
  EXPECT_EQ(rows[0].name, "roll kick +3 rad/s");
  EXPECT_EQ(rows[1].name, "roll kick -3 rad/s");
  EXPECT_EQ(rows[4].kick_radps, Vector3d(0, 5, 0));
  EXPECT_EQ(rows[5].kick_radps, Vector3d(0, 0, 5));
  EXPECT_NE(rows[4].skipped.find("holds pitch"), std::string::npos);
  EXPECT_NE(rows[5].skipped.find("holds yaw"), std::string::npos);
  // Each variant changes one thing from the base plant.
  const plant::PlantParameters cad = plant::LoadPlant("aerobat_cad");
  for (std::size_t i = 6; i < rows.size(); ++i) {
    ASSERT_NE(rows[i].plant, nullptr);
    EXPECT_EQ(rows[i].kick_radps, Vector3d(kVariantRollKickRadps, 0, 0));
    EXPECT_EQ(rows[i].kind, "plant");
  }
  const plant::PlantParameters& m = *rows[6].plant;
  EXPECT_EQ(m.body.mass_kg, cad.body.mass_kg);
  EXPECT_EQ(m.radius.inertia_kgm2, cad.radius.inertia_kgm2);
  EXPECT_EQ(m.shoulder_offset_x_m, cad.shoulder_offset_x_m);
  EXPECT_EQ(m.aero.circulation_demand, aerobat.aero.circulation_demand);
  EXPECT_NE(rows[7].plant->aero.circulation_demand, aerobat.aero.circulation_demand);
  EXPECT_NE(rows[8].plant->aero.circulation_demand, aerobat.aero.circulation_demand);
  EXPECT_NE(rows[7].plant->aero.circulation_demand, rows[8].plant->aero.circulation_demand);
  EXPECT_EQ(rows[7].plant->body.mass_kg, aerobat.body.mass_kg);
  EXPECT_EQ(rows[9].plant->body_damping_nms, Vector3d(0.01, 0.05, 0.01));

  // The group plant is the aerobat mass set with damping: no mass-set row for aerobat, and the
  // damping row switches it off. In free flight nothing is held.
  const std::vector<RobustnessScenario> group =
      RobustnessScenarios(plant::LoadPlant("aerobat_group"), plant::TestStand(), {6}, 6);
  ASSERT_EQ(group.size(), 4u + 4u);
  for (const RobustnessScenario& r : group) EXPECT_TRUE(r.skipped.empty()) << r.name;
  EXPECT_EQ(group[4].name, "mass set: CAD (aerobat_cad)");
  EXPECT_EQ(group[7].name, "body damping: off");
  EXPECT_EQ(group[7].plant->body_damping_nms, Vector3d::Zero());
  EXPECT_THROW(RobustnessScenarios(aerobat, gimbal, {0}, 6), Error);
}

// Fixed primers do no work; the PD moves them and does; both are flown from one start.
TEST(FlyClosedLoop, OpenLoopDoesNoPrimerWorkAndThePdDoes) {
  const plant::PlantModel model(plant::LoadPlant("aerobat"));
  plant::PlantOptions options;
  options.stand.kind = plant::StandKind::kWindTunnel;
  options.stand.freestream_speed_mps = 2.08;
  options.stand.free_rotations = {true, false, false};
  VectorX x_ref = model.InitialState();
  plant::ApplyStand(options.stand, x_ref);
  VectorX x0 = x_ref;
  x0[plant::StateLayout::kBodyRate] = 6.0;
  FlightSetup setup;
  setup.controller = FlightController::kOpenLoop;
  const ClosedLoopFlight open = FlyClosedLoop(model, options, x0, x_ref, 0.03, setup);
  setup.controller = FlightController::kRollRatePd;
  const ClosedLoopFlight pd = FlyClosedLoop(model, options, x0, x_ref, 0.03, setup, open.reference);
  EXPECT_TRUE(open.metrics.usable);
  EXPECT_EQ(open.metrics.primer.work_j, 0.0);
  EXPECT_GT(open.metrics.primer.peak_force_n, 0.0);
  EXPECT_GT(pd.metrics.primer.work_j, 0.0);
  EXPECT_EQ(pd.reference, open.reference);
  EXPECT_EQ(open.metrics.solves, 0);
  // On the gimbal the undisturbed run keeps zero bank: the bank error is the bank itself.
  double peak = 0.0;
  for (const plant::TrajectorySample& s : open.trajectory.samples) {
    peak = std::max(peak, std::abs(s.roll_deg));
  }
  EXPECT_DOUBLE_EQ(open.metrics.peak_bank_error_deg, peak);
  EXPECT_EQ(FlightControllerFromString("none"), FlightController::kOpenLoop);
  EXPECT_EQ(ToString(FlightControllerFromString("pd")), "pd");
  EXPECT_THROW(FlightControllerFromString("lqr"), Error);
}

// A plant-variant row from a trimmed start: the variant is trimmed anew (its own orbit) and
// flown; a kick row of the run's plant starts from the given start. (One trim: ~3 s.)
TEST(FlyRobustness, VariantRowsFlyFromTheirOwnTrim) {
  const plant::PlantModel model(plant::LoadPlant("aerobat"));
  const plant::PlantOptions options;  // free flight
  std::vector<RobustnessScenario> rows =
      RobustnessScenarios(model.parameters(), options.stand, {6}, 0);
  ASSERT_EQ(rows.back().name.rfind("body damping: on", 0), 0u);
  // The +6 kick row and the damping row only.
  rows = {rows[0], rows.back()};
  // The plant file's start (2.08 m/s), far from the trimmed orbit (about 4.8 m/s).
  const VectorX start = model.InitialState();
  FlightSetup setup;
  setup.controller = FlightController::kOpenLoop;
  const std::vector<RobustnessRow> out =
      FlyRobustness(model, options, start, RobustnessStart::kTrim, 0.02, setup, rows);
  ASSERT_EQ(out.size(), 2u);
  for (const RobustnessRow& r : out) {
    EXPECT_TRUE(r.flown) << r.name << ": " << r.note;
    EXPECT_TRUE(r.metrics.usable) << r.name << ": " << r.metrics.status;
    EXPECT_GT(r.metrics.peak_bank_error_deg, 0.0) << r.name;
  }
  EXPECT_EQ(out[1].kick_radps, Vector3d(kVariantRollKickRadps, 0, 0));
  // The run's plant starts where it is told; the variant from its own orbit.
  EXPECT_EQ(out[0].start_state, start);
  const double v0 = out[1].start_state.segment<3>(plant::StateLayout::kVelocity).norm();
  EXPECT_GT(v0, 3.5) << "the variant did not start from its trimmed orbit";
  EXPECT_THROW(FlyRobustness(
                   model,
                   [] {
                     plant::PlantOptions o;
                     o.stand.kind = plant::StandKind::kWindTunnel;
                     return o;
                   }(),
                   start, RobustnessStart::kTrim, 0.02, setup, rows),
               Error);
}

}  // namespace
}  // namespace primer::control
