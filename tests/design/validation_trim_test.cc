// Validation in free flight from the candidate's trimmed orbit (labelled slow: one trim).

#include <string>

#include <gtest/gtest.h>

#include "design/validation.h"
#include "plant/plant_io.h"

namespace primer::design {
namespace {

TEST(ValidateDesign, FreeFlightFromTrimStaysOnTheOrbit) {
  // Undisturbed, from the trim the robot repeats the orbit: the trim is found (orbit residual
  // at the 1e-8 the trim promises), the flight is the reference run itself, and the PD
  // commands nominal lengths. Two scenarios from trim share one trim.
  DesignSpace space;
  space.geometry = {{"L4", 30.0, 38.0}};
  space.candidate_sites = {"L3b", "L5a", "L5b"};
  const DesignProblem problem(plant::LoadPlant("aerobat"), space, DesignOptions{});
  ValidationOptions o;
  o.scenarios = {{"trim_a", ScenarioStand::kFree, true, 0.0, 0.0, 0.0, 1.0},
                 {"trim_b", ScenarioStand::kFree, true, 0.0, 0.0, 0.0, 0.5}};
  const ValidationResult r = ValidateDesign(problem, {{36.0}, {1}}, o, MakePdFactory());
  ASSERT_EQ(r.status, Termination::kConverged) << r.BriefReport();
  ASSERT_EQ(r.scenarios.size(), 2u);
  for (const ScenarioResult& s : r.scenarios) {
    EXPECT_GE(s.trim_orbit_residual, 0.0);
    EXPECT_LE(s.trim_orbit_residual, 1e-8);
    EXPECT_LT(s.peak_attitude_error_deg, 1e-9);
    EXPECT_EQ(s.primer_work_j, 0.0);
    EXPECT_GT(s.peak_primer_force_n, 0.0);
  }
  EXPECT_EQ(r.scenarios[0].trim_orbit_residual, r.scenarios[1].trim_orbit_residual);
}

TEST(ValidateDesign, MpcFactoryRecoversThePaperSitesWhereThePdDoesNot) {
  // The seed's case through the design path: the paper's three sites sharing the correction,
  // the 6 rad/s roll kick on the roll gimbal. The MPC (from the factory) brings the bank back
  // within the 2 deg / 0.5 rad/s band in under 3 wingbeats with every update solved; the
  // rate-only PD on the same flight stops the roll rate but leaves the bank (no restoring
  // moment), so its attitude never settles.
  DesignSpace space;
  space.candidate_sites = {"L3b", "L5a", "L5b"};
  space.sites_per_wing = 3;
  const DesignProblem problem(plant::LoadPlant("aerobat"), space, DesignOptions{});
  ValidationOptions o;
  o.scenarios = {{"roll_gimbal", ScenarioStand::kRollGimbal, false, 6.0, 0.0, 0.0, 3.0}};
  const Candidate paper{problem.BaselineGeometry(), {0, 1, 2}};
  // The design path flies the screened class, the micro servo (15 mm/s): the MPC may lead the
  // primers by 0.9 of its linear range (13.5 mm/s; the default 0.1 is meant for the plant file's
  // 100 mm/s actuator, 10 mm/s).
  control::MpcOptions mpc_options;
  mpc_options.actuator_margin = 0.9;
  const ValidationResult mpc = ValidateDesign(problem, paper, o, MakeMpcFactory(mpc_options));
  ASSERT_EQ(mpc.status, Termination::kConverged) << mpc.BriefReport();
  EXPECT_EQ(mpc.controller, "mpc");
  const ScenarioResult& s = mpc.scenarios[0];
  EXPECT_GE(s.attitude_settle_cycles, 0.0);
  EXPECT_LE(s.attitude_settle_cycles, 3.0);
  EXPECT_EQ(s.solver_failures, 0);
  EXPECT_LT(s.peak_attitude_error_deg, 10.0);
  EXPECT_GT(s.primer_work_j, 0.0);
  PdFactoryOptions rate_only;
  rate_only.roll_angle_gain_per_s = 0.0;
  const ValidationResult pd = ValidateDesign(problem, paper, o, MakePdFactory(rate_only));
  ASSERT_EQ(pd.scenarios.size(), 1u);
  EXPECT_LT(pd.scenarios[0].attitude_settle_cycles, 0.0) << pd.BriefReport();
}

}  // namespace
}  // namespace primer::design
