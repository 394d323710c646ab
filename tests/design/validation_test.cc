#include "design/validation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "plant/plant_io.h"
#include "sensitivity/sensitivity.h"

namespace primer::design {
namespace {

DesignSpace Space() {
  DesignSpace s;
  s.geometry = {{"L4", 30.0, 38.0}};
  s.candidate_sites = {"L3b", "L5a", "L5b"};
  return s;
}

const DesignProblem& Problem() {
  static const DesignProblem problem(plant::LoadPlant("aerobat"), Space(), DesignOptions{});
  return problem;
}

ValidationOptions Gimbal(double cycles, double kick) {
  ValidationOptions o;
  o.scenarios = {{"roll_gimbal", ScenarioStand::kRollGimbal, false, kick, 0.0, 0.0, cycles}};
  return o;
}

TEST(ValidateDesign, PlantPrimerForceMatchesTheScreening) {
  // Undisturbed on the roll gimbal the robot flaps symmetrically, so the PD commands nominal
  // lengths and the primer force the plant's joint torques demand (virtual work) is the
  // screening's nominal-cycle load: the same peak to the difference between the plant's
  // unsteady and the screening's quasi-steady aerodynamics (measured 1.9 % for L5a).
  constexpr double kAeroModelGap = 0.05;
  const sensitivity::SensitivityModel model(Problem().baseline_plant());
  sensitivity::SensitivityOptions so;
  so.at_stroke = false;
  so.num_samples = 360;
  for (int site : {1, 2}) {
    const Candidate c{{36.0}, {site}};
    const ValidationResult r = ValidateDesign(Problem(), c, Gimbal(2.0, 0.0), MakePdFactory());
    ASSERT_EQ(r.status, Termination::kConverged) << r.BriefReport();
    ASSERT_EQ(r.scenarios.size(), 1u);
    const ScenarioResult& s = r.scenarios[0];
    const std::string name = Problem().space().candidate_sites[site];
    const sensitivity::DesignFigures f = sensitivity::ScreenDesign(
        model, model.linkage().nominal_parameters(),
        {{model.linkage().ParameterIndex(name), sensitivity::Side::kLeft}}, so);
    EXPECT_NEAR(s.peak_primer_force_n, f.sites[0].sampled_peak_force_n,
                kAeroModelGap * f.sites[0].sampled_peak_force_n)
        << name;
    EXPECT_EQ(s.primer_work_j, 0.0) << "the primers never moved";
    EXPECT_EQ(s.roll_rate_settle_cycles, 0.0);
    EXPECT_EQ(s.attitude_settle_cycles, 0.0);
    EXPECT_LT(s.peak_attitude_error_deg, 1e-9);
    EXPECT_EQ(r.controller, "pd");
    // One call at t = 0 and one per 5 ms controller period over 0.2 s.
    EXPECT_EQ(s.controller_calls, 40);
    EXPECT_GT(s.solve_time_p50_s, 0.0);
    EXPECT_LE(s.solve_time_p50_s, s.solve_time_p99_s);
    EXPECT_LE(s.solve_time_p99_s, s.solve_time_max_s);
  }
}

TEST(ValidateDesign, SmallKickIsDampedOnTheGimbal) {
  // A 0.5 rad/s roll kick: the roll rate falls into its band within the first wingbeat and the
  // primers work against it.
  // Both forms of the PD: with the bank term, and control::MakeRollRatePd (rate only).
  for (double bank_gain : {2.5, 0.0}) {
    PdFactoryOptions pd;
    pd.roll_angle_gain_per_s = bank_gain;
    const ValidationResult r =
        ValidateDesign(Problem(), {{36.0}, {1}}, Gimbal(3.0, 0.5), MakePdFactory(pd));
    ASSERT_EQ(r.scenarios.size(), 1u);
    const ScenarioResult& s = r.scenarios[0];
    EXPECT_GE(s.roll_rate_settle_cycles, 0.0) << r.BriefReport();
    EXPECT_LT(s.roll_rate_settle_cycles, 1.0) << r.BriefReport();
    EXPECT_GT(s.primer_work_j, 0.0);
    EXPECT_GT(s.peak_attitude_error_deg, 0.0);
    EXPECT_EQ(r.total_primer_work_j, s.primer_work_j);
  }
}

TEST(ValidateDesign, FreeFlightComparesPitchWithTheUndisturbedRun) {
  // Free flight from the plant file's condition without a kick is the reference run itself:
  // no attitude error, whatever the (untrimmed) robot does.
  ValidationOptions o;
  o.scenarios = {{"free", ScenarioStand::kFree, false, 0.0, 0.0, 0.0, 1.0}};
  o.require_attitude_settle = false;
  const ValidationResult r = ValidateDesign(Problem(), {{36.0}, {1}}, o, MakePdFactory());
  ASSERT_EQ(r.scenarios.size(), 1u) << r.BriefReport();
  EXPECT_LT(r.scenarios[0].peak_attitude_error_deg, 1e-9) << r.BriefReport();  // round-off
  EXPECT_EQ(r.status, Termination::kConverged) << r.BriefReport();
}

TEST(ValidateDesign, FailuresAreStatusesWithReasons) {
  // A candidate that cannot close.
  const ValidationResult closed = ValidateDesign(Problem(), {{20.0}, {1}}, Gimbal(1.0, 6.0),
                                                 MakePdFactory());
  EXPECT_EQ(closed.status, Termination::kInfeasible);
  EXPECT_NE(closed.reason.find("cannot close"), std::string::npos) << closed.reason;
  // A factory that throws.
  const ControllerFactory throwing = [](const ControllerContext&) -> ControllerHandle {
    throw Error("no MPC here");
  };
  const ValidationResult no_controller = ValidateDesign(Problem(), {{36.0}, {1}}, Gimbal(1.0, 6.0), throwing);
  EXPECT_EQ(no_controller.status, Termination::kNumericalFailure);
  EXPECT_EQ(no_controller.reason, "roll_gimbal: no controller: no MPC here");
  // A controller that writes a non-finite command, and one whose solver failed.
  const ControllerFactory nan = [](const ControllerContext&) {
    ControllerHandle h;
    h.name = "nan";
    h.controller = [](double, const Eigen::Ref<const VectorX>&, Eigen::Ref<VectorX> u) {
      u.setConstant(std::numeric_limits<double>::quiet_NaN());
    };
    h.failures = [] { return 3; };
    return h;
  };
  const ValidationResult bad = ValidateDesign(Problem(), {{36.0}, {1}}, Gimbal(1.0, 6.0), nan);
  EXPECT_EQ(bad.status, Termination::kNumericalFailure);
  EXPECT_NE(bad.reason.find("roll_gimbal: the controller failed"), std::string::npos) << bad.reason;
  // An empty factory and bad options are bad input.
  EXPECT_THROW(ValidateDesign(Problem(), {{36.0}, {1}}, Gimbal(1.0, 6.0), ControllerFactory{}), Error);
  ValidationOptions o = Gimbal(0.0, 6.0);
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "ValidationOptions: field 'scenarios[0].cycles': must be > 0, got 0");
  o = Gimbal(1.0, 6.0);
  o.scenarios[0].trim = true;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("must be free flight"), std::string::npos);
  EXPECT_EQ(ScenarioStandFromString(ToString(ScenarioStand::kRollGimbal)), ScenarioStand::kRollGimbal);
  EXPECT_EQ(ScenarioStandFromString("free"), ScenarioStand::kFree);
  EXPECT_THROW(ScenarioStandFromString("gimbal"), Error);
}

}  // namespace
}  // namespace primer::design

namespace primer::design {
namespace {

TEST(ValidationFields, OptionsAndResultsRoundTrip) {
  ValidationOptions o;
  o.scenarios.push_back({"pitch", ScenarioStand::kFree, false, 0.0, 2.0, 0.0, 3.0});
  o.require_attitude_settle = false;
  const nlohmann::json j = FieldsToJson(o);
  ValidationOptions back;
  FieldsFromJson(j, "validation", &back);
  EXPECT_EQ(FieldsToJson(back), j);
  ASSERT_EQ(back.scenarios.size(), 3u);
  EXPECT_EQ(back.scenarios[1].stand, ScenarioStand::kFree);
  EXPECT_TRUE(back.scenarios[1].trim);
  PdFactoryOptions pd;
  pd.roll_angle_gain_per_s = 0.0;
  PdFactoryOptions pd_back;
  FieldsFromJson(FieldsToJson(pd), "pd", &pd_back);
  EXPECT_EQ(pd_back.roll_angle_gain_per_s, 0.0);
  ValidationResult r;
  r.status = Termination::kNoProgress;
  r.reason = "did not settle";
  r.scenarios.resize(1);
  r.scenarios[0].solve_time_p99_s = std::numeric_limits<double>::quiet_NaN();
  ValidationResult r_back;
  FieldsFromJson(nlohmann::json::parse(FieldsToJson(r).dump()), "validation result", &r_back);
  EXPECT_EQ(r_back.status, Termination::kNoProgress);
  EXPECT_TRUE(std::isnan(r_back.scenarios[0].solve_time_p99_s));
}

}  // namespace

TEST(DecimatedIndices, KeepsFirstAndLastAndAtMostTheLimit) {
  EXPECT_TRUE(DecimatedIndices(0, 300).empty());
  EXPECT_EQ(DecimatedIndices(1, 300), std::vector<int>({0}));
  EXPECT_EQ(DecimatedIndices(4, 300), std::vector<int>({0, 1, 2, 3}));
  EXPECT_EQ(DecimatedIndices(5, 2), std::vector<int>({0, 4}));
  EXPECT_EQ(DecimatedIndices(5, 3), std::vector<int>({0, 2, 4}));
  for (int n : {299, 300, 301, 5001, 10001}) {
    const std::vector<int> idx = DecimatedIndices(n, 300);
    ASSERT_EQ(idx.size(), static_cast<size_t>(std::min(n, 300))) << n;
    EXPECT_EQ(idx.front(), 0);
    EXPECT_EQ(idx.back(), n - 1);
    // Evenly spread: every gap within one sample of (n-1)/(m-1).
    const double gap = (n - 1.0) / (static_cast<double>(idx.size()) - 1.0);
    for (size_t k = 1; k < idx.size(); ++k) {
      EXPECT_GT(idx[k], idx[k - 1]);
      EXPECT_LE(std::abs((idx[k] - idx[k - 1]) - gap), 1.0) << n << " " << k;
    }
  }
  EXPECT_THROW(DecimatedIndices(10, 1), Error);
}

// The stored series is the flown trajectory at the kept indices: the same times, roll rates
// and primer lengths, the bank from the attitude (on the gimbal the flight's own roll angle),
// and nothing off the samples.
TEST(ValidateDesign, SeriesIsTheFlownTrajectoryDecimated) {
  ValidationOptions o = Gimbal(1.0, 6.0);
  o.require_attitude_settle = false;
  o.series_points = 40;
  std::vector<FlownScenario> flights;
  const ValidationResult r = ValidateDesign(Problem(), {{36.0}, {1}}, o, MakePdFactory(), &flights);
  ASSERT_EQ(r.scenarios.size(), 1u) << r.BriefReport();
  ASSERT_EQ(flights.size(), 1u);
  const plant::Trajectory& traj = flights[0].flight;
  const FlightSeries& s = r.scenarios[0].series;
  const int n = static_cast<int>(traj.samples.size());
  ASSERT_GT(n, 40);
  ASSERT_EQ(s.time_s.size(), 40u);
  EXPECT_EQ(s.site_names, traj.site_names);
  ASSERT_EQ(s.left_length_m.size(), traj.site_names.size());
  double peak_bank = 0.0;
  for (int k = 0; k < 40; ++k) {
    const int i = static_cast<int>(std::lround(k * (n - 1.0) / 39.0));
    const plant::TrajectorySample& x = traj.samples[i];
    EXPECT_EQ(s.time_s[k], x.time_s) << k;
    EXPECT_EQ(s.roll_rate_radps[k], x.body_rates_radps[0]) << k;
    EXPECT_NEAR(s.roll_error_deg[k], x.roll_deg, 1e-9) << k;  // gimbal: bank = roll
    EXPECT_EQ(s.pitch_error_deg[k], x.pitch_deg - traj.samples[0].pitch_deg) << k;
    for (size_t j = 0; j < traj.site_names.size(); ++j) {
      EXPECT_EQ(s.left_length_m[j][k], x.primer_length_m(0, j)) << k;
      EXPECT_EQ(s.right_length_m[j][k], x.primer_length_m(1, j)) << k;
    }
    peak_bank = std::max(peak_bank, std::abs(s.roll_error_deg[k]));
  }
  EXPECT_EQ(s.roll_rate_radps.front(), 6.0);  // the kick, from a start at rest in roll
  EXPECT_EQ(s.time_s.back(), traj.samples.back().time_s);
  EXPECT_LE(peak_bank, r.scenarios[0].peak_attitude_error_deg + 1e-12);
  // The primer moves (the controller acts), so the length columns are not constant.
  EXPECT_NE(s.left_length_m[0].front(), s.left_length_m[0].back());
  EXPECT_EQ(DecimateFlight(traj, nullptr, 40), s);

  o.series_points = 0;
  const ValidationResult none = ValidateDesign(Problem(), {{36.0}, {1}}, o, MakePdFactory());
  EXPECT_TRUE(none.scenarios[0].series.empty());
  o.series_points = 1;
  EXPECT_THROW(ValidateDesign(Problem(), {{36.0}, {1}}, o, MakePdFactory()), Error);
}

TEST(ValidateDesign, FreeFlightSeriesErrorsAreAgainstTheUndisturbedRun) {
  // No kick: the flight is its own reference, so every error is zero while the attitude moves.
  ValidationOptions o;
  o.scenarios = {{"free", ScenarioStand::kFree, false, 0.0, 0.0, 0.0, 1.0}};
  o.require_attitude_settle = false;
  std::vector<FlownScenario> flights;
  const ValidationResult r = ValidateDesign(Problem(), {{36.0}, {1}}, o, MakePdFactory(), &flights);
  ASSERT_EQ(flights.size(), 1u) << r.BriefReport();
  const FlightSeries& s = r.scenarios[0].series;
  ASSERT_FALSE(s.empty());
  for (size_t k = 0; k < s.time_s.size(); ++k) {
    EXPECT_LT(std::abs(s.roll_error_deg[k]), 1e-9) << k;
    EXPECT_LT(std::abs(s.pitch_error_deg[k]), 1e-9) << k;
    EXPECT_LT(std::abs(s.yaw_error_deg[k]), 1e-9) << k;
  }
  const plant::Trajectory& f = flights[0].flight;
  EXPECT_GT(std::abs(f.samples.back().pitch_deg - f.samples.front().pitch_deg), 1e-3)
      << "the untrimmed robot should pitch, or this test shows nothing";
}

}  // namespace primer::design
