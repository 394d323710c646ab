#include "report/study_report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/fields.h"
#include "control/mpc_controller.h"

namespace primer::report {
namespace {

using nlohmann::json;

json Entry(int task, int index, const char* site, double w, double authority, double force,
           double deviation) {
  return {{"task", task},
          {"index", index},
          {"site_names", json::array({site})},
          {"objective", w},
          {"authority_nm_per_mm", authority},
          {"peak_force_n", force},
          {"gait_deviation_deg", deviation}};
}

// The default study's front began with four L7b evaluations from two optimizer tasks that agree
// to 5 digits: one design point, listed once with the others as its repeats.
TEST(FoldParetoRepeats, FoldsOneOptimumReachedFromSeveralStarts) {
  const json pareto = json::array({
      Entry(13, 35, "L7b", 0.06496091, 8.517811e-4, 8.806952, 3.083264),
      Entry(13, 37, "L7b", 0.06496094, 8.517810e-4, 8.806960, 3.083260),
      Entry(12, 37, "L7b", 0.06496129, 8.517800e-4, 8.807100, 3.083250),
      Entry(10, 38, "L6", 0.07084071, 6.681e-4, 7.5335, 3.8016),
      Entry(10, 29, "L6", 0.07107578, 6.702e-4, 7.5815, 3.6601),  // a different trade-off
  });
  const std::vector<ParetoRow> rows = FoldParetoRepeats(pareto);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].entry["index"], 35);
  ASSERT_EQ(rows[0].repeats.size(), 2u);
  EXPECT_EQ(rows[0].repeats[0]["index"], 37);
  EXPECT_EQ(rows[0].repeats[1]["task"], 12);
  EXPECT_EQ(rows[1].entry["index"], 38);
  EXPECT_TRUE(rows[1].repeats.empty());
  EXPECT_EQ(rows[2].entry["index"], 29);
}

// Agreement in three figures is not enough, nor are equal figures at other sites; a zero
// figure compares with an absolute floor.
TEST(FoldParetoRepeats, KeepsEntriesThatDifferInAnyFigureOrSite) {
  const json pareto = json::array({
      Entry(0, 0, "L6", 0.0774, 7.354e-4, 9.0627, 0.0),
      Entry(0, 1, "L6", 0.0774, 7.354e-4, 9.0627, 0.01),   // gait deviation differs
      Entry(1, 0, "L5d", 0.0774, 7.354e-4, 9.0627, 0.0),   // other site
      Entry(2, 0, "L6", 0.0774, 7.354e-4, 9.0627, 0.0),    // the first one again
      Entry(3, 0, "L6", 0.0775, 7.354e-4, 9.0627, 0.0),    // W 1.3e-3 relative away
  });
  const std::vector<ParetoRow> rows = FoldParetoRepeats(pareto);
  ASSERT_EQ(rows.size(), 4u);
  ASSERT_EQ(rows[0].repeats.size(), 1u);
  EXPECT_EQ(rows[0].repeats[0]["task"], 2);
  EXPECT_EQ(rows[1].entry["index"], 1);
  EXPECT_EQ(rows[2].entry["task"], 1);
  EXPECT_EQ(rows[3].entry["task"], 3);
  EXPECT_TRUE(FoldParetoRepeats(json::array()).empty());
}

study::EvaluationRecord Screening(int task, int index, bool feasible, double w) {
  study::EvaluationRecord r;
  r.kind = study::RecordKind::kScreening;
  r.task = task;
  r.index = index;
  r.status = "ok";
  r.result = {{"feasible", feasible}, {"objective", w}};
  return r;
}

// The default study has 80 tasks, most of which never reach a feasible design: the lines are
// the tasks that do, best first, each a running minimum in index order even when a resume
// delivered the records out of order; infeasible W values never enter the minimum.
TEST(BestSoFarByTask, DrawsTheTasksThatReachedFeasibilityBestFirstInIndexOrder) {
  std::vector<study::EvaluationRecord> records = {
      Screening(0, 0, false, 0.01), Screening(0, 1, false, 0.02),  // never feasible
      Screening(1, 2, true, 0.30),  Screening(1, 0, false, 0.05),  // out of order
      Screening(1, 1, true, 0.40),  Screening(1, 3, false, 0.10),
      Screening(2, 0, true, 0.20),  Screening(2, 1, true, 0.25),
  };
  study::EvaluationRecord failed = Screening(2, 2, true, 0.01);
  failed.status = "infeasible";  // a failed evaluation's figures are not a result
  records.push_back(failed);
  study::EvaluationRecord validation = Screening(3, 0, true, 0.0);
  validation.kind = study::RecordKind::kValidation;
  records.push_back(validation);

  const ConvergenceLines c = BestSoFarByTask(records, {{1, "L4 start 0"}}, 24);
  EXPECT_EQ(c.tasks, 3);
  EXPECT_EQ(c.tasks_feasible, 2);
  ASSERT_EQ(c.lines.size(), 2u);
  EXPECT_EQ(c.lines[0].name, "task 2");  // best W 0.20 before task 1's 0.30
  EXPECT_EQ(c.lines[0].y, (std::vector<double>{0.20, 0.20, 0.20}));
  EXPECT_EQ(c.lines[1].name, "L4 start 0");
  EXPECT_EQ(c.lines[1].x, (std::vector<double>{0, 1, 2, 3}));
  ASSERT_EQ(c.lines[1].y.size(), 4u);
  EXPECT_TRUE(std::isnan(c.lines[1].y[0]));
  EXPECT_EQ(c.lines[1].y[1], 0.40);
  EXPECT_EQ(c.lines[1].y[2], 0.30);
  EXPECT_EQ(c.lines[1].y[3], 0.30);

  const ConvergenceLines one = BestSoFarByTask(records, {}, 1);
  ASSERT_EQ(one.lines.size(), 1u);
  EXPECT_EQ(one.lines[0].name, "task 2");
  EXPECT_EQ(one.tasks_feasible, 2);
}

// The terminal's summary names the best design's flights next to the paper's sites' flights of
// the same scenarios (matched by name, whatever their order).
TEST(StudyBriefReport, ListsTheBestDesignsFlightsAgainstThePapersSites) {
  const json flight_a = {{"name", "gimbal"}, {"attitude_settle_cycles", 1.25},
                         {"peak_attitude_error_deg", 5.5}};
  const json flight_b = {{"name", "free"}, {"attitude_settle_cycles", 1.46},
                         {"peak_attitude_error_deg", 11.8}};
  const json paper_a = {{"name", "gimbal"}, {"attitude_settle_cycles", 0.98},
                        {"peak_attitude_error_deg", 4.9}};
  const json paper_b = {{"name", "free"}, {"attitude_settle_cycles", 0.93},
                        {"peak_attitude_error_deg", 6.5}};
  const json design = {{"site_names", {"L4", "L5b"}}, {"geometry", {1.5}}};
  const json summary = {
      {"study", {{"name", "s"}}},
      {"counts", {{"evaluations", 10}, {"failed", 0}, {"feasible", 2}, {"finalists", 1}}},
      {"geometry_names", {"L2c"}},
      {"best",
       {{"design", design}, {"objective_j", 0.036}, {"nominal_objective_j", 0.09},
        {"paper_objective_j", 0.9}, {"paper_over_best", 25.0}}},
      {"best_finalist", 0},
      {"finalists", json::array({{{"validation",
                                   {{"design", design},
                                    {"result", {{"controller", "mpc"},
                                                {"scenarios", {flight_a, flight_b}}}}}}}})},
      {"paper", {{"validation", {{"result", {{"scenarios", {paper_b, paper_a}}}}}}}},
  };
  const std::string text = StudyBriefReport(summary);
  EXPECT_NE(text.find("1 finalist validated"), std::string::npos) << text;
  EXPECT_NE(text.find("flown with the mpc"), std::string::npos) << text;
  EXPECT_NE(text.find("gimbal: 1.25, 5.5 deg (paper's sites: 0.98, 4.9 deg)"), std::string::npos)
      << text;
  EXPECT_NE(text.find("free: 1.46, 11.8 deg (paper's sites: 0.93, 6.5 deg)"), std::string::npos)
      << text;
}

// The validation settings of summary.json as `primer simulate` flags: every MPC setting simulate
// has a flag for is spelled out (its own lead margin default, 0.1, is not the study's 0.9), the
// stand and kick mapped, and a setting it cannot pass named as a caveat.
TEST(ValidationCommands, SpellOutTheValidationsControllerAndNameWhatTheyCannotPass) {
  json validation = {
      {"controller", "mpc"},
      {"controller_period_s", 0.005},
      {"time_step_s", 1e-4},
      {"mpc", FieldsToJson(control::MpcOptions{})},
      {"scenarios",
       {{{"name", "gimbal"}, {"stand", "roll_gimbal"}, {"trim", false}, {"roll_kick_radps", 6.0},
         {"pitch_kick_radps", 0.0}, {"yaw_kick_radps", 0.0}, {"cycles", 5.0}},
        {{"name", "free"}, {"stand", "free"}, {"trim", true}, {"roll_kick_radps", 0.0},
         {"pitch_kick_radps", -2.5}, {"yaw_kick_radps", 0.0}, {"cycles", 3.0}}}},
  };
  validation["mpc"]["actuator_margin"] = 0.9;
  std::vector<ValidationCommand> c =
      ValidationCommands(validation, {{"gimbal", 0.5}, {"free", 0.3}}, "best_plant.yaml");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].scenario, "gimbal");
  EXPECT_EQ(c[0].command,
            "primer simulate --plant best_plant.yaml --stand wind_tunnel --free-rotations roll "
            "--roll-rate 6 --controller mpc --solver sqp --mpc-mode real_time --mpc-nodes 5 "
            "--mpc-iterations 1 --mpc-c1 1 --mpc-c2 0.001 --mpc-cv 0.001 "
            "--mpc-predictor-states reduced --mpc-primer-modes all --mpc-actuator-margin 0.9 "
            "--duration 0.5 --time-step 0.0001 --out ../fly_gimbal");
  EXPECT_TRUE(c[0].caveats.empty());
  EXPECT_NE(c[1].command.find("--initial trim --pitch-rate -2.5 --controller mpc"),
            std::string::npos)
      << c[1].command;
  EXPECT_NE(c[1].command.find("--duration 0.3 "), std::string::npos) << c[1].command;

  // A setting without a flag, and a flight with no recorded duration.
  validation["mpc"]["max_iterations"] = 7;
  c = ValidationCommands(validation, {{"gimbal", 0.5}}, "best_plant.yaml");
  ASSERT_EQ(c[0].caveats.size(), 1u);
  EXPECT_NE(c[0].caveats[0].find("mpc.max_iterations = 7"), std::string::npos);
  EXPECT_EQ(c[1].caveats.size(), 2u);
  EXPECT_EQ(c[1].command.find("--duration"), std::string::npos);

  // The PD's validation gains are not simulate's.
  validation["controller"] = "pd";
  c = ValidationCommands(validation, {{"gimbal", 0.5}}, "p.yaml");
  EXPECT_NE(c[0].command.find("--controller pd --duration"), std::string::npos) << c[0].command;
  ASSERT_EQ(c[0].caveats.size(), 1u);
  EXPECT_NE(c[0].caveats[0].find("not the validation's"), std::string::npos);
  EXPECT_THROW(ValidationCommands(json::object(), {}, "p.yaml"), Error);
}

}  // namespace
}  // namespace primer::report
