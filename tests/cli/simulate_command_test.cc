#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "common/fields.h"
#include "cli_test_util.h"
#include "control/jet_code.h"
#include "plant/plant_io.h"
#include "plant/plant_model.h"
#include "report/plot.h"
#include "report/simulation_report.h"
#include "report/study_report.h"

namespace primer::cli {
namespace {

namespace fs = std::filesystem;

// 1.2 flapping cycles at 10 Hz: a full cycle for the cycle plots, 1200 RK4 steps.
const std::string kShortRun = "0.12";

using test_util::Primer;
using test_util::Read;
using test_util::Result;

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream s(line);
  for (std::string cell; std::getline(s, cell, ',');) cells.push_back(cell);
  return cells;
}

// trajectory.csv as its header and one map column -> values.
struct Csv {
  std::vector<std::string> header;
  std::map<std::string, std::vector<double>> columns;
  std::size_t rows = 0;
};

Csv ReadCsv(const fs::path& path) {
  Csv csv;
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return csv;
  csv.header = SplitCsvLine(line);
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = SplitCsvLine(line);
    EXPECT_EQ(cells.size(), csv.header.size()) << "row " << csv.rows;
    for (std::size_t i = 0; i < cells.size() && i < csv.header.size(); ++i) {
      csv.columns[csv.header[i]].push_back(std::stod(cells[i]));
    }
    ++csv.rows;
  }
  return csv;
}

class SimulateCommand : public test_util::CommandTest {};

TEST_F(SimulateCommand, WritesTrajectorySummaryAndReportAsSpecified) {
  const Result r = Primer({"simulate", "--plant", "aerobat", "--controller", "none", "--duration",
                           kShortRun, "--out", Path("o")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("simulation: converged"), std::string::npos) << r.out;

  const plant::PlantModel model(plant::LoadPlant("aerobat"));
  std::vector<std::string> sites;
  for (int k = 0; k < model.num_sites(); ++k) sites.push_back(model.site_name(k));
  const Csv csv = ReadCsv(dir_ / "o" / "trajectory.csv");
  EXPECT_EQ(csv.header, report::TrajectoryCsvColumns(sites));
  // The columns issue 3 names, by name.
  for (const char* column : {"time_s",
                             "x_m",
                             "y_m",
                             "z_m",
                             "vx_mps",
                             "vy_mps",
                             "vz_mps",
                             "roll_deg",
                             "pitch_deg",
                             "yaw_deg",
                             "p_radps",
                             "q_radps",
                             "r_radps",
                             "crank_deg",
                             "primer_left_L3b_mm",
                             "primer_right_L3b_mm",
                             "aero_fx_n",
                             "aero_fz_n",
                             "aero_mx_nm",
                             "aero_mz_nm",
                             "lift_over_weight"}) {
    EXPECT_EQ(csv.columns.count(column), 1u) << column;
  }
  // 1 kHz by default: samples at 0, 1 ms, ..., 120 ms.
  ASSERT_EQ(csv.rows, 121u);
  const std::vector<double>& t = csv.columns.at("time_s");
  EXPECT_DOUBLE_EQ(t.front(), 0.0);
  EXPECT_NEAR(t.back(), 0.12, 1e-12);
  EXPECT_NEAR(t[1] - t[0], 1e-3, 1e-12);
  // Initial conditions of the plant file: pitch 16 deg, forward 2.08 m/s, crank -90 deg.
  EXPECT_NEAR(csv.columns.at("pitch_deg").front(), 16.0, 1e-9);
  EXPECT_NEAR(csv.columns.at("vx_mps").front(), 2.08, 1e-9);
  EXPECT_NEAR(csv.columns.at("crank_deg").front(), -90.0, 1e-9);
  // Symmetric primers, no initial roll or yaw rate: no roll or yaw rate develops.
  for (const char* rate : {"p_radps", "r_radps"}) {
    for (double v : csv.columns.at(rate)) EXPECT_NEAR(v, 0.0, 1e-9) << rate;
  }

  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  for (const char* key :
       {"duration_s", "steps", "finite", "mean_lift_over_weight", "roll_rate_settle_cycles",
        "max_abs_roll_deg", "pitch_oscillation_amplitude_deg", "wall_time_s"}) {
    EXPECT_TRUE(s.contains(key)) << key;
  }
  EXPECT_NEAR(s["duration_s"].get<double>(), 0.12, 1e-12);
  EXPECT_EQ(s["steps"].get<int>(), 1200);
  EXPECT_TRUE(s["finite"].get<bool>());
  EXPECT_TRUE(s["mean_lift_over_weight"].is_number());
  EXPECT_TRUE(s["roll_rate_settle_cycles"].is_number());  // |p| never left 0.5 rad/s: 0
  EXPECT_EQ(s["roll_rate_settle_cycles"].get<double>(), 0.0);
  EXPECT_GT(s["pitch_oscillation_amplitude_deg"].get<double>(), 0.0);
  EXPECT_GT(s["wall_time_s"].get<double>(), 0.0);
  EXPECT_EQ(s["status"], "converged");
  EXPECT_EQ(s["controller"], "none");
  EXPECT_EQ(s["samples"].get<int>(), 121);
  EXPECT_EQ(s["settings"]["plant_options"]["time_step_s"].get<double>(), 1e-4);

  const std::string html = Read(dir_ / "o" / "report.html");
  for (const char* text :
       {"primer simulate: aerobat", "Attitude", "Body rates", "Primer lengths", "Aerodynamic force",
        "Front view of the wings", "Spanwise circulation over one cycle",
        "Shed vorticity near the wingtips", "roll_rate_settle_cycles"}) {
    EXPECT_NE(html.find(text), std::string::npos) << text;
  }
  if (report::FindProgram("gnuplot")) {
    EXPECT_EQ(html.find("Plot not drawn"), std::string::npos);
    EXPECT_GE(std::count(html.begin(), html.end(), '\n'), 100);
    int svgs = 0;
    for (auto at = html.find("<svg"); at != std::string::npos; at = html.find("<svg", at + 1)) {
      ++svgs;
    }
    EXPECT_GE(svgs, 9);
    EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  }
}

TEST_F(SimulateCommand, InitialRatesAttitudeAndSpeedOverrideThePlantFile) {
  const Result r = Primer({"simulate", "--duration", "0.01", "--roll-rate", "2", "--pitch-rate",
                           "-0.5", "--yaw-rate", "0.25", "--forward-speed", "1.5", "--pitch", "10",
                           "--roll", "3", "--yaw", "-4", "--out", Path("o")});
  ASSERT_EQ(r.code, 0) << r.err;
  const Csv csv = ReadCsv(dir_ / "o" / "trajectory.csv");
  ASSERT_GT(csv.rows, 1u);
  EXPECT_DOUBLE_EQ(csv.columns.at("p_radps").front(), 2.0);
  EXPECT_DOUBLE_EQ(csv.columns.at("q_radps").front(), -0.5);
  EXPECT_DOUBLE_EQ(csv.columns.at("r_radps").front(), 0.25);
  EXPECT_NEAR(csv.columns.at("vx_mps").front(), 1.5, 1e-12);
  EXPECT_NEAR(csv.columns.at("pitch_deg").front(), 10.0, 1e-9);
  EXPECT_NEAR(csv.columns.at("roll_deg").front(), 3.0, 1e-9);
  EXPECT_NEAR(csv.columns.at("yaw_deg").front(), -4.0, 1e-9);
  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  EXPECT_GT(s["max_abs_roll_deg"].get<double>(), 3.0);  // rolling at 2 rad/s from 3 deg
  // |p| = 2 rad/s at the end of 10 ms: never settled.
  EXPECT_TRUE(s["roll_rate_settle_cycles"].is_null());
  EXPECT_EQ(s["settings"]["initial"]["forward_speed_mps"].get<double>(), 1.5);
}

TEST_F(SimulateCommand, FixedPrimerSettingsAreHeldPerSide) {
  const plant::PlantModel model(plant::LoadPlant("aerobat"));
  int k = 0;
  while (k < model.num_sites() && model.site_name(k) != "L3b") ++k;
  ASSERT_LT(k, model.num_sites());
  const double lo = 1e3 * model.site_min(k), hi = 1e3 * model.site_max(k);
  const double left = lo + 0.25 * (hi - lo), right = lo + 0.75 * (hi - lo);
  std::ostringstream l, rr;
  l.precision(17);
  rr.precision(17);
  l << "L3b=" << left;
  rr << "L3b=" << right;
  const Result r = Primer({"simulate", "--duration", "0.03", "--left-primer", l.str(),
                           "--right-primer", rr.str(), "--out", Path("o")});
  ASSERT_EQ(r.code, 0) << r.err;
  const Csv csv = ReadCsv(dir_ / "o" / "trajectory.csv");
  for (double v : csv.columns.at("command_left_L3b_mm")) EXPECT_NEAR(v, left, 1e-9);
  for (double v : csv.columns.at("command_right_L3b_mm")) EXPECT_NEAR(v, right, 1e-9);
  // The primers move toward their commands (10 ms lag, 100 mm/s limit).
  const double nominal = 1e3 * model.site_nominal(k);
  const auto& pl = csv.columns.at("primer_left_L3b_mm");
  EXPECT_NEAR(pl.front(), nominal, 1e-9);
  EXPECT_LT(std::abs(pl.back() - left), std::abs(nominal - left) + 1e-12);
  // Different sides: the robot starts to roll.
  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  EXPECT_EQ(s["primer_settings"][0], "left " + l.str());
  EXPECT_NEAR(s["settings"]["primer_commands_mm"]["right"]["L3b"].get<double>(), right, 1e-9);
}

TEST_F(SimulateCommand, PdControllerMovesThePrimersApart) {
  const Result r = Primer({"simulate", "--controller", "pd", "--roll-rate", "2", "--duration",
                           "0.03", "--pd-kp", "2", "--out", Path("o")});
  ASSERT_EQ(r.code, 0) << r.err;
  const Csv csv = ReadCsv(dir_ / "o" / "trajectory.csv");
  const double l = csv.columns.at("command_left_L3b_mm").front();
  const double rt = csv.columns.at("command_right_L3b_mm").front();
  EXPECT_GT(std::abs(l - rt), 0.1);  // δ = kp (0 - p): about 2 mm × 2 rad/s, clamped
  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  EXPECT_EQ(s["controller"], "pd");
  EXPECT_EQ(s["settings"]["controller"]["kp_mm_per_radps"].get<double>(), 2.0);
}

TEST_F(SimulateCommand, WithoutGnuplotTheReportStillAppearsAndSaysWhy) {
  const Result r = Primer(
      {"simulate", "--duration", kShortRun, "--gnuplot", Path("no/gnuplot"), "--out", Path("o")});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: report: 0 of"), std::string::npos) << r.err;
  const std::string html = Read(dir_ / "o" / "report.html");
  EXPECT_EQ(html.find("<svg"), std::string::npos);
  EXPECT_NE(html.find("Plot not drawn: Attitude"), std::string::npos);
  EXPECT_NE(html.find("does not exist or is not executable"), std::string::npos);
  EXPECT_NE(html.find("<details open><summary>Data: Attitude"), std::string::npos);
  EXPECT_NE(html.find("Summary (summary.json)"), std::string::npos);
}

TEST_F(SimulateCommand, DivergingRunExits1AndStillWritesItsOutputs) {
  // Beyond the plant's rate guard (1e4 rad/s): the run stops as a numerical failure.
  const Result r = Primer({"simulate", "--duration", "0.01", "--roll-rate", "2e4", "--gnuplot",
                           Path("none"), "--out", Path("o")});
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("error: simulation: numerical_failure"), std::string::npos) << r.err;
  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  EXPECT_EQ(s["status"], "numerical_failure");
  EXPECT_FALSE(s["usable"].get<bool>());
  EXPECT_LT(s["steps"].get<int>(), 100);
  EXPECT_NE(Read(dir_ / "o" / "report.html").find("The run is not usable"), std::string::npos);
}

TEST_F(SimulateCommand, TumblingOpenLoopIsReportedUnusable) {
  // The open loop from the reference start turns over at t ≈ 0.16 s: exit 1, usable false with
  // the reason, the report says it in words; the Euler roll column stays 0 (no 180° flip).
  const Result r = Primer({"simulate", "--duration", "0.25", "--gnuplot", Path("none"), "--out",
                           Path("o")});
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("TUMBLED"), std::string::npos) << r.err;
  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  EXPECT_EQ(s["status"], "converged");
  EXPECT_FALSE(s["usable"].get<bool>());
  EXPECT_TRUE(s["tumbled"].get<bool>());
  EXPECT_NE(s["unusable_reason"].get<std::string>().find("turned over"), std::string::npos);
  EXPECT_LT(s["max_abs_roll_deg"].get<double>(), 1e-9);
  EXPECT_NE(Read(dir_ / "o" / "report.html").find("the robot tumbled"), std::string::npos);
  const Csv csv = ReadCsv(dir_ / "o" / "trajectory.csv");
  double max_pitch = -1e9;
  for (std::size_t i = 0; i < csv.rows; ++i) {
    EXPECT_LT(std::abs(csv.columns.at("roll_deg")[i]), 1e-9);
    EXPECT_LT(std::abs(csv.columns.at("qx")[i]), 1e-12);
    EXPECT_LT(std::abs(csv.columns.at("left_up")[i]), 1e-12);
    max_pitch = std::max(max_pitch, csv.columns.at("pitch_deg")[i]);
  }
  EXPECT_GT(max_pitch, 90.0);
}

TEST_F(SimulateCommand, RollGimbalRunsAndHoldsTheBody) {
  const Result r = Primer({"simulate", "--stand", "wind_tunnel", "--free-rotations", "roll",
                           "--roll-rate", "6", "--duration", "0.05", "--gnuplot", Path("none"),
                           "--out", Path("o")});
  EXPECT_EQ(r.code, 0) << r.err;
  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  EXPECT_EQ(s["stand"], "wind_tunnel at 2.08 m/s, free rotations: roll");
  EXPECT_TRUE(s["usable"].get<bool>());
  const Csv csv = ReadCsv(dir_ / "o" / "trajectory.csv");
  ASSERT_GT(csv.rows, 10u);
  for (std::size_t i = 0; i < csv.rows; ++i) {
    EXPECT_EQ(csv.columns.at("x_m")[i], 0.0);
    EXPECT_EQ(csv.columns.at("vx_mps")[i], 0.0);
    EXPECT_EQ(csv.columns.at("q_radps")[i], 0.0);
    EXPECT_NEAR(csv.columns.at("pitch_deg")[i], 16.0, 1e-9);
    EXPECT_EQ(csv.columns.at("stand_mx_nm")[i], 0.0);  // roll is free
  }
  EXPECT_GT(std::abs(csv.columns.at("roll_deg").back()), 1.0);
  EXPECT_NE(csv.columns.at("stand_my_nm")[3], 0.0);  // the gimbal holds pitch
}

// A misspelled PRIMER_JET_CODE (control/jet_code.h) is bad input, refused before any output.
TEST_F(SimulateCommand, BadJetCodeVariableIsRefusedBeforeAnyOutput) {
  const char* old = std::getenv("PRIMER_JET_CODE");
  const std::string saved = old ? old : "";
  ::setenv("PRIMER_JET_CODE", "avx3", 1);
  const Result r = Primer({"simulate", "--stand", "wind_tunnel", "--free-rotations", "roll",
                           "--controller", "mpc", "--roll-rate", "6", "--duration", "0.01",
                           "--out", Path("o")});
  if (old) {
    ::setenv("PRIMER_JET_CODE", saved.c_str(), 1);
  } else {
    ::unsetenv("PRIMER_JET_CODE");
  }
  EXPECT_EQ(r.code, kExitBadInput);
  EXPECT_NE(r.err.find("PRIMER_JET_CODE = 'avx3'"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "o"));
}

// So is a misspelled PRIMER_AERO_CODE (aero/aero_code.h), for any command.
TEST_F(SimulateCommand, BadAeroCodeVariableIsRefusedBeforeAnyOutput) {
  const char* old = std::getenv("PRIMER_AERO_CODE");
  const std::string saved = old ? old : "";
  ::setenv("PRIMER_AERO_CODE", "avx1024", 1);
  const Result r = Primer({"simulate", "--duration", "0.01", "--out", Path("o")});
  if (old) {
    ::setenv("PRIMER_AERO_CODE", saved.c_str(), 1);
  } else {
    ::unsetenv("PRIMER_AERO_CODE");
  }
  EXPECT_EQ(r.code, kExitBadInput);
  EXPECT_NE(r.err.find("PRIMER_AERO_CODE = 'avx1024'"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "o"));
}

// Ten 5 ms MPC updates on the roll gimbal after the seed's kick: every update recorded and
// none failed, the closed-loop keys in summary.json, the solve plots in the report.
TEST_F(SimulateCommand, MpcOnTheRollGimbalWritesItsSolveStatistics) {
  const Result r = Primer({"simulate", "--stand", "wind_tunnel", "--free-rotations", "roll",
                           "--controller", "mpc", "--roll-rate", "6", "--duration", "0.05",
                           "--out", Path("o")});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  EXPECT_EQ(s["controller"], "mpc");
  EXPECT_EQ(s["settings"]["controller"]["options"]["solver"], "sqp");
  EXPECT_EQ(s["settings"]["controller"]["options"]["mode"], "real_time");
  EXPECT_EQ(s["settings"]["controller"]["options"]["horizon_nodes"], 5);
  EXPECT_EQ(s["settings"]["controller"]["options"]["cost"]["primer_rate_weight"], 1e-3);
  EXPECT_EQ(s["mpc"]["solves"], 10);
  EXPECT_EQ(s["mpc"]["failures"], 0);
  EXPECT_EQ(s["mpc"]["jet_code"], std::string(control::ToString(control::DefaultJetCode())));
  EXPECT_GT(s["mpc"]["solve_time_p50_s"].get<double>(), 0.0);
  EXPECT_GE(s["mpc"]["solve_time_p99_s"].get<double>(), s["mpc"]["solve_time_p50_s"].get<double>());
  EXPECT_GE(s["mpc"]["solve_time_max_s"].get<double>(), s["mpc"]["solve_time_p99_s"].get<double>());
  EXPECT_TRUE(s.contains("attitude_settle_cycles"));  // null: 50 ms is too short to settle
  EXPECT_GT(s["peak_bank_error_deg"].get<double>(), 0.5);
  EXPECT_EQ(s["attitude_band"]["angle_deg"], 2.0);
  const std::string report = Read(dir_ / "o" / "report.html");
  EXPECT_NE(report.find("MPC solve time per update"), std::string::npos);
}

// The commands a study report prints to fly its best design's validation again
// (report::ValidationCommands) are ones primer simulate accepts, and it flies them with the
// study's settings, not its own defaults (a lead margin of 0.9, not 0.1).
TEST_F(SimulateCommand, StudyReportsValidationCommandRunsWithTheStudysSettings) {
  nlohmann::json validation = {
      {"controller", "mpc"},
      {"controller_period_s", 0.005},
      {"time_step_s", 1e-4},
      {"mpc", FieldsToJson(control::MpcOptions{})},
      {"scenarios",
       {{{"name", "gimbal"}, {"stand", "roll_gimbal"}, {"trim", false}, {"roll_kick_radps", 6.0},
         {"pitch_kick_radps", 0.0}, {"yaw_kick_radps", 0.0}, {"cycles", 5.0}}}},
  };
  validation["mpc"]["actuator_margin"] = 0.9;
  validation["mpc"]["cost"]["rate_weight"] = 3e-3;
  const std::vector<report::ValidationCommand> commands =
      report::ValidationCommands(validation, {{"gimbal", 0.05}}, "aerobat");
  ASSERT_EQ(commands.size(), 1u);
  EXPECT_TRUE(commands[0].caveats.empty());
  std::vector<std::string> args;
  std::istringstream words(commands[0].command);
  for (std::string w; words >> w;) args.push_back(w);
  ASSERT_GE(args.size(), 3u);
  ASSERT_EQ(args[0], "primer");
  args.erase(args.begin());
  ASSERT_EQ(args[args.size() - 2], "--out");
  args.back() = Path("o");
  const Result r = Primer(args);
  ASSERT_EQ(r.code, 0) << r.err << "\n" << commands[0].command;
  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  EXPECT_EQ(s["stand"].get<std::string>().rfind("wind_tunnel", 0), 0u) << s["stand"];
  EXPECT_NE(s["stand"].get<std::string>().find("free rotations: roll"), std::string::npos);
  EXPECT_EQ(s["settings"]["controller"]["options"]["actuator_margin"], 0.9);
  EXPECT_EQ(s["settings"]["controller"]["options"]["cost"]["rate_weight"], 3e-3);
  EXPECT_EQ(s["mpc"]["solves"], 10);
}

// A commanded bank on the roll gimbal, as a user runs it (issue 11, deliverable 8): the shaped
// reference brings the roll to the 10° target (the last gait cycle's mean within 1°), the
// bank keys in summary.json, and the report's bank section.
TEST_F(SimulateCommand, MpcRollTargetOnTheGimbalIsTrackedAndReported) {
  const Result r = Primer({"simulate", "--stand", "wind_tunnel", "--free-rotations", "roll",
                           "--controller", "mpc", "--roll-target", "10",
                           "--roll-target-time-constant", "0.03", "--duration", "0.4", "--out",
                           Path("o")});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  EXPECT_EQ(s["settings"]["controller"]["options"]["roll_target_time_constant_s"], 0.03);
  const auto& bank = s["bank"]["bank_against_target"];
  EXPECT_EQ(bank["cycle_mean_error_deg"].size(), 4u);
  EXPECT_LT(std::abs(bank["final_cycle_mean_error_deg"].get<double>()), 1.0) << bank.dump();
  EXPECT_GT(std::abs(bank["cycle_mean_error_deg"][0].get<double>()), 2.0);  // it started level
  EXPECT_EQ(s["mpc"]["failures"], 0);
  const std::string report = Read(dir_ / "o" / "report.html");
  EXPECT_NE(report.find("Bank tracking"), std::string::npos);
}

TEST_F(SimulateCommand, BadOptionsExit2NamingThem) {
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {{"--rol-rate", "1"}, "rol-rate"},
      {{"--duration", "0"}, "--duration = 0, must be in (0, 120] (s)"},
      {{"--duration", "500"}, "--duration = 500"},
      {{"--duration", "soon"}, "duration"},
      {{"--roll-rate", "nan"}, "roll-rate"},
      {{"--controller", "fuzzy"}, "--controller = 'fuzzy', must be one of: none, pd, mpc"},
      {{"--solver", "ipopt"}, "--solver applies only to --controller mpc"},
      {{"--controller", "mpc", "--solver", "fmincon"},
       "MpcSolver: 'fmincon' is not one of sqp, ipopt, ceres"},
      {{"--controller", "mpc", "--roll-target", "90"},
       "MpcOptions: field 'roll_target_deg'"},
      {{"--controller", "mpc", "--mpc-primer-modes", "symmetric"},
       "MpcPrimerModes: 'symmetric' is not one of all, differential"},
      {{"--mpc-primer-modes", "differential"},
       "--mpc-primer-modes applies only to --controller mpc"},
      {{"--compare-primer-modes"}, "--compare-primer-modes applies only to --controller mpc"},
      {{"--controller", "mpc", "--roll-target-time-constant", "-1"},
       "MpcOptions: field 'roll_target_time_constant_s'"},
      {{"--controller", "mpc", "--roll-target-turn", "sharp"},
       "--roll-target-turn = 'sharp', must be one of: auto, none, coordinated"},
      {{"--controller", "mpc", "--stand", "wind_tunnel", "--free-rotations", "roll",
        "--roll-target", "10", "--roll-target-turn", "coordinated"},
       "--roll-target-turn coordinated needs free flight"},
      {{"--left-primer", "L9=3"}, "'L9' is not a primer site of this plant (known: L3b"},
      {{"--left-primer", "L3b=1000"}, "L3b = 1000 mm is outside its stroke range"},
      {{"--right-primer", "L3b"}, "--right-primer 'L3b': expected SITE=MM"},
      {{"--right-primer", "L3b=ten"}, "'ten' is not a finite number of millimetres"},
      {{"--controller", "pd", "--left-primer", "L3b=10"}, "apply only to --controller none"},
      {{"--pd-kp", "3"}, "--pd-kp applies only to --controller pd"},
      {{"--controller", "pd", "--pd-site", "L7a"}, "site = 'L7a' is not a primer site"},
      {{"--controller", "pd", "--pd-kd", "-1"}, "--pd-kd = -1, must be >= 0"},
      {{"--time-step", "0"}, "--time-step = 0, must be in (0, 0.005]"},
      {{"--time-step", "0.0051"}, "--time-step = 0.0051, must be in (0, 0.005]"},
      {{"--decimation", "0"}, "--decimation = 0, must be >= 1"},
      {{"--duration", "120", "--decimation", "1"}, "more than 1000000"},
      {{"--left-primer", "L3b=0x10"}, "'0x10' is not a finite number of millimetres"},
      {{"--left-primer", "L3b=10", "--left-primer", "L3b=11"}, "sets 'L3b' twice"},
      {{"--dur", "0.1"}, "unrecognised option '--dur'"},
      {{"--plant", "/nonexistent/plant.yaml"}, "/nonexistent/plant.yaml"},
      {{"extra"}, "unexpected argument 'extra'"},
      {{"--stand", "gimbal"}, "stand 'gimbal' is not one of: free, wind_tunnel"},
      {{"--free-rotations", "roll"}, "--free-rotations applies only to --stand wind_tunnel"},
      {{"--stand", "wind_tunnel", "--free-rotations", "spin"}, "free rotation 'spin'"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"simulate"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    args.insert(args.end(), {"--out", Path("o")});
    const Result r = Primer(args);
    EXPECT_EQ(r.code, 2) << c.expect << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("(see 'primer simulate --help')"), std::string::npos) << r.err;
  }
  EXPECT_FALSE(fs::exists(dir_ / "o"));  // nothing written for bad input
}

TEST_F(SimulateCommand, HelpRangesAreTrue) {
  const std::string help = Primer({"simulate", "--help"}).out;
  EXPECT_NE(help.find("in (0, 120]"), std::string::npos) << help;
  EXPECT_NE(help.find("in (0, 0.005]"), std::string::npos) << help;
  // Each bound passes validation (the run then stops at the unknown site, after it)...
  for (const std::vector<std::string>& ok :
       {std::vector<std::string>{"--duration", "120"}, {"--time-step", "0.005"},
        {"--decimation", "1"}, {"--forward-speed", "0"}, {"--forward-speed", "100"},
        {"--roll", "360"}, {"--pitch", "-360"}, {"--yaw", "360"}, {"--roll-rate", "1e5"},
        {"--pitch-rate", "-1e5"}, {"--yaw-rate", "1e5"}}) {
    std::vector<std::string> args = {"simulate", "--left-primer", "L9=1"};
    args.insert(args.end(), ok.begin(), ok.end());
    const Result r = Primer(args);
    EXPECT_NE(r.err.find("'L9' is not a primer site"), std::string::npos) << ok[1] << r.err;
  }
  // ...and just past it is rejected, naming the option.
  for (const std::vector<std::string>& bad :
       {std::vector<std::string>{"--duration", "120.001"}, {"--time-step", "0.0050001"},
        {"--decimation", "0"}, {"--forward-speed", "100.001"}, {"--forward-speed", "1e300"},
        {"--forward-speed", "-0.001"},
        {"--roll", "360.001"}, {"--pitch", "-361"}, {"--yaw", "1e300"}, {"--roll-rate", "1.0001e5"},
        {"--pitch-rate", "-1e300"}, {"--yaw-rate", "2e5"}}) {
    std::vector<std::string> args = {"simulate"};
    args.insert(args.end(), bad.begin(), bad.end());
    const Result r = Primer(args);
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(bad[0] + " = "), std::string::npos) << bad[1] << ": " << r.err;
  }
}

TEST_F(SimulateCommand, BadPlantFileExits2WithFileLineAndKey) {
  const std::string original =
      Read(std::string(PRIMER_SOURCE_DIR) + "/studies/plants/aerobat.yaml");
  const std::string from = "shoulder_offset_x_mm: -42";
  const auto at = original.find(from);
  ASSERT_NE(at, std::string::npos);
  int line = 1;
  for (std::size_t i = 0; i < at; ++i) line += original[i] == '\n';
  const std::string file = Path("p.yaml");
  // A wrong type, and an unknown key: each named with the file and the line.
  for (const std::string& edit :
       {std::string("shoulder_offset_x_mm: far"), std::string(from + "\nshoulder_colour: red")}) {
    std::string text = original;
    text.replace(at, from.size(), edit);
    std::ofstream(file) << text;
    const Result r = Primer({"simulate", "--plant", file, "--duration", "0.01"});
    EXPECT_EQ(r.code, 2) << r.err;
    const std::string key =
        edit.find("colour") != std::string::npos ? "shoulder_colour" : "shoulder_offset_x_mm";
    const int key_line = key == "shoulder_colour" ? line + 1 : line;
    EXPECT_NE(r.err.find(file + ":" + std::to_string(key_line) + ":"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(key), std::string::npos) << r.err;
  }
}

// --compare flies the run's start with the other controllers: one row per controller, the
// same initial disturbance in every trajectory, and each compared flight the same as that
// controller flown on its own (an independent run of the command).
TEST_F(SimulateCommand, CompareFliesTheSameKickWithEachController) {
  const std::vector<std::string> scenario = {
      "simulate", "--stand",    "wind_tunnel", "--free-rotations", "roll", "--roll-rate",
      "6",        "--duration", "0.1"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = scenario;
    args.insert(args.end(), extra.begin(), extra.end());
    return Primer(args);
  };
  const Result r = with({"--controller", "mpc", "--compare", "open_loop,pd", "--out", Path("o")});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  ASSERT_TRUE(s["compare"].is_array());
  ASSERT_EQ(s["compare"].size(), 3u);
  EXPECT_EQ(s["compare"][0]["controller"], "mpc");
  EXPECT_EQ(s["compare"][1]["controller"], "open_loop");
  EXPECT_EQ(s["compare"][2]["controller"], "pd");
  EXPECT_EQ(s["settings"]["compare"], nlohmann::json({"open_loop", "pd"}));
  EXPECT_EQ(s["settings"]["compare_options"]["pd"]["site"], "L3b");
  EXPECT_EQ(s["settings"]["compare_options"]["pd"]["kp_mm_per_radps"], 1.0);
  // The run's own row is the run: its peak bank error is the one summary.json reports.
  EXPECT_EQ(s["compare"][0]["peak_bank_error_deg"], s["peak_bank_error_deg"]);
  EXPECT_EQ(s["compare"][0]["solves"], s["mpc"]["solves"]);
  for (const auto& row : s["compare"]) {
    for (const char* key : {"attitude_settle_cycles", "roll_rate_settle_cycles",
                            "peak_attitude_error_deg", "primer_work_j", "peak_primer_force_n",
                            "solve_time_p50_s", "solve_time_p99_s", "failures", "usable"}) {
      EXPECT_TRUE(row.contains(key)) << row["controller"] << " " << key;
    }
    EXPECT_TRUE(row["usable"].get<bool>()) << row.dump();
  }
  // Open loop never moves a primer: no work. The MPC and the PD move them.
  EXPECT_EQ(s["compare"][1]["primer_work_j"].get<double>(), 0.0);
  EXPECT_GT(s["compare"][0]["primer_work_j"].get<double>(), 0.0);
  EXPECT_GT(s["compare"][2]["primer_work_j"].get<double>(), 0.0);
  EXPECT_TRUE(s["compare"][1]["solve_time_p50_s"].is_null());
  EXPECT_GT(s["compare"][0]["solve_time_p50_s"].get<double>(), 0.0);

  // The same kick at t = 0 in all three trajectories, and different flights after it.
  const Csv mpc = ReadCsv(dir_ / "o" / "trajectory.csv");
  const Csv open = ReadCsv(dir_ / "o" / "trajectory_open_loop.csv");
  const Csv pd = ReadCsv(dir_ / "o" / "trajectory_pd.csv");
  ASSERT_GT(mpc.rows, 10u);
  ASSERT_EQ(open.rows, mpc.rows);
  ASSERT_EQ(pd.rows, mpc.rows);
  for (const Csv* c : {&open, &pd}) {
    for (const char* column : {"p_radps", "roll_deg", "pitch_deg", "crank_deg"}) {
      EXPECT_EQ(c->columns.at(column)[0], mpc.columns.at(column)[0]) << column;
    }
  }
  EXPECT_EQ(mpc.columns.at("p_radps")[0], 6.0);
  EXPECT_GT(std::abs(pd.columns.at("roll_deg").back() - mpc.columns.at("roll_deg").back()), 0.1);
  EXPECT_GT(std::abs(open.columns.at("roll_deg").back() - mpc.columns.at("roll_deg").back()), 0.1);

  // Each compared flight is what that controller does on its own.
  ASSERT_EQ(with({"--controller", "none", "--out", Path("n")}).code, 0);
  ASSERT_EQ(with({"--controller", "pd", "--out", Path("p")}).code, 0);
  const auto sn = nlohmann::json::parse(Read(dir_ / "n" / "summary.json"));
  const auto sp = nlohmann::json::parse(Read(dir_ / "p" / "summary.json"));
  EXPECT_EQ(s["compare"][1]["peak_bank_error_deg"], sn["peak_bank_error_deg"]);
  EXPECT_EQ(s["compare"][2]["peak_bank_error_deg"], sp["peak_bank_error_deg"]);
  EXPECT_EQ(s["compare"][2]["roll_rate_settle_cycles"], sp["roll_rate_settle_cycles"]);
  EXPECT_EQ(s["compare"][2]["attitude_settle_cycles"], sp["attitude_settle_cycles"]);

  const std::string report = Read(dir_ / "o" / "report.html");
  for (const char* text :
       {"Comparison on the same disturbance", "Bank against the undisturbed",
        "the seed&#39;s Fig. 4", "the seed&#39;s Fig. 5", "Cycle 1 after the kick"}) {
    EXPECT_NE(report.find(text), std::string::npos) << text;
  }
}

// --robustness: the rows are the requested scenarios (both signs of each roll kick, the pitch
// and yaw kicks listed but not flown on the roll gimbal, the plant variants with the +6 rad/s
// kick), a mirrored kick gives the mirrored flight, the +6 row is the run flown on its own, and
// body damping lowers the bank.
TEST_F(SimulateCommand, RobustnessTableHasTheRequestedRows) {
  const std::vector<std::string> base = {
      "simulate", "--stand",     "wind_tunnel", "--free-rotations", "roll", "--controller",
      "pd",       "--roll-rate", "6",           "--duration",       "0.05"};
  std::vector<std::string> args = base;
  for (const char* a : {"--robustness", "--robustness-duration", "0.05", "--robustness-roll-kicks",
                        "2,6", "--robustness-pitch-yaw-kick", "4", "--out"}) {
    args.push_back(a);
  }
  args.push_back(Path("o"));
  const Result r = Primer(args);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto s = nlohmann::json::parse(Read(dir_ / "o" / "summary.json"));
  const auto& rows = s["robustness"];
  ASSERT_TRUE(rows.is_array());
  const std::vector<std::vector<double>> kicks = {{2, 0, 0},  {-2, 0, 0}, {6, 0, 0},
                                                  {-6, 0, 0}, {0, 4, 0},  {0, 0, 4}};
  // The built-in aerobat: the CAD mass set, two other demand laws, body damping on.
  ASSERT_EQ(rows.size(), kicks.size() + 4) << rows.dump(1);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const std::vector<double> want = i < kicks.size() ? kicks[i] : std::vector<double>{6, 0, 0};
    EXPECT_EQ(rows[i]["kick_radps"].get<std::vector<double>>(), want) << i;
    EXPECT_EQ(rows[i]["kind"], i < kicks.size() ? "kick" : "plant") << i;
    const bool held = i == 4 || i == 5;
    EXPECT_EQ(rows[i]["flown"].get<bool>(), !held) << rows[i].dump();
    if (held) {
      EXPECT_NE(rows[i]["note"].get<std::string>().find(i == 4 ? "holds pitch" : "holds yaw"),
                std::string::npos);
    } else {
      EXPECT_TRUE(rows[i]["usable"].get<bool>()) << rows[i].dump();
      EXPECT_GT(rows[i]["peak_bank_error_deg"].get<double>(), 0.0) << rows[i].dump();
    }
  }
  EXPECT_EQ(rows[6]["scenario"], "mass set: CAD (aerobat_cad)");
  EXPECT_EQ(rows[7]["scenario"], "demand law: linear_lift_slope");
  EXPECT_EQ(rows[8]["scenario"], "demand law: normal_velocity");
  EXPECT_EQ(rows[9]["scenario"].get<std::string>().rfind("body damping: on", 0), 0u);
  // The plant is left-right symmetric and the PD odd in p: -6 is the mirror image of +6.
  for (const char* key : {"peak_bank_error_deg", "peak_attitude_error_deg", "primer_work_j"}) {
    const double a = rows[2][key].get<double>(), b = rows[3][key].get<double>();
    EXPECT_NEAR(a, b, 1e-6 * std::max(1.0, std::abs(a))) << key;
  }
  EXPECT_LT(rows[0]["peak_bank_error_deg"].get<double>(),
            rows[2]["peak_bank_error_deg"].get<double>());
  // The +6 row is the run's own scenario: the same as the run (flown from the same start).
  EXPECT_EQ(rows[2]["peak_bank_error_deg"], s["peak_bank_error_deg"]);
  // Body damping takes roll energy out: less bank than the same kick without it.
  EXPECT_LT(rows[9]["peak_bank_error_deg"].get<double>(),
            rows[2]["peak_bank_error_deg"].get<double>());
  EXPECT_EQ(s["settings"]["robustness"]["duration_s"], 0.05);
  EXPECT_NE(Read(dir_ / "o" / "report.html").find("Robustness of the closed loop"),
            std::string::npos);
}

TEST_F(SimulateCommand, CompareAndRobustnessOptionsAreChecked) {
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {{"--controller", "mpc", "--compare", "mpc"}, "'mpc' is the run's own controller"},
      {{"--compare", "open_loop"}, "'open_loop' is the run's own controller"},
      {{"--controller", "pd", "--compare", "mpc,lqr"}, "'lqr' is not a controller"},
      {{"--controller", "pd", "--compare", "mpc,mpc"}, "'mpc' is listed twice"},
      {{"--robustness-duration", "0.2"}, "--robustness-duration applies only with --robustness"},
      {{"--robustness", "--robustness-duration", "0"}, "--robustness-duration = 0"},
      {{"--robustness", "--robustness-roll-kicks", "3,x"}, "'x' must be a number > 0"},
      {{"--robustness", "--robustness-roll-kicks", "-3"}, "'-3' must be a number > 0"},
      {{"--robustness", "--robustness-pitch-yaw-kick", "80"}, "must be in [-50, 50]"},
      {{"--controller", "none", "--pd-kp", "2"}, "--pd-kp applies only to --controller pd"},
      {{"--controller", "none", "--compare", "pd", "--pd-site", "L9"}, "--pd-site = 'L9'"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"simulate", "--duration", "0.01"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const Result r = Primer(args);
    EXPECT_EQ(r.code, 2) << c.expect << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.expect << "\n" << r.err;
  }
}

TEST_F(SimulateCommand, HelpExits0AndListsTheOptions) {
  const Result r = Primer({"simulate", "--help"});
  EXPECT_EQ(r.code, 0);
  for (const char* option :
       {"--plant", "--duration", "--roll-rate", "--pitch-rate", "--yaw-rate", "--forward-speed",
        "--controller", "--left-primer", "--out", "--compare", "--robustness",
        "--robustness-duration", "trajectory.csv", "summary.json", "report.html"}) {
    EXPECT_NE(r.out.find(option), std::string::npos) << option;
  }
  EXPECT_NE(Primer({"--help"}).out.find("simulate"), std::string::npos);
}

}  // namespace
}  // namespace primer::cli
