#include <unistd.h>

#include <algorithm>
#include <boost/program_options.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>

#include "cli/commands.h"
#include "cli/mpc_flight_analysis.h"
#include "cli/options.h"
#include "common/assignment.h"
#include "common/error.h"
#include "common/output.h"
#include "common/units.h"
#include "control/closed_loop_flight.h"
#include "control/closed_loop_metrics.h"
#include "control/jet_code.h"
#include "control/mpc_controller.h"
#include "control/roll_rate_pd.h"
#include "plant/plant_io.h"
#include "plant/plant_model.h"
#include "plant/simulate.h"
#include "plant/trim.h"
#include "report/html_report.h"
#include "report/simulation_report.h"
#include "report/trim_report.h"

namespace primer::cli {
namespace {

namespace po = boost::program_options;

// Progress is shown only on a terminal, and only once a run has taken this long (a short run
// would just flicker).
constexpr double kProgressAfterS = 1.0;
constexpr double kProgressEveryS = 0.25;
// Limits that keep a run's memory bounded (the summary keeps a few doubles per step, the
// trajectory one sample per recorded step): 120 s of flight is 1.2 million default steps.
constexpr double kMaxDurationS = 120.0;
constexpr double kMaxSteps = 2e7;
// Recorded trajectory rows (each a few hundred bytes in memory and as CSV text): 1e6 rows are
// about 1 GB; 120 s at the defaults is 120,000.
constexpr double kMaxRecordedRows = 1e6;

void RequireFinite(double value, const char* option, const char* unit) {
  PRIMER_THROW_UNLESS(std::isfinite(value), "--", option, " = ", value,
                      ", must be a finite number (", unit, ")");
}

// Initial conditions within physical bounds (the plant file's, README "Plant files"): speeds
// to 100 m/s, angles to one turn, rates to 1e5 rad/s (ten times the plant's divergence guard).
constexpr double kMaxSpeedMps = 100.0, kMaxAngleDeg = 360.0, kMaxRateRadps = 1e5;

void RequireWithin(double value, const char* option, const char* unit, double max_abs) {
  RequireFinite(value, option, unit);
  PRIMER_THROW_UNLESS(std::abs(value) <= max_abs, "--", option, " = ", value, ", must be in [-",
                      max_abs, ", ", max_abs, "] (", unit, ")");
}

// How --left-primer/--right-primer settings are spelled (common/assignment.h).
AssignmentForm PrimerForm(std::string_view option) {
  return {option, "SITE=MM", "L3b=10.5", "a finite number of millimetres"};
}

// "SITE=MM" of --left-primer/--right-primer: sets u for that side, in metres.
void ApplyPrimerSetting(const plant::PlantModel& model, const std::string& option, int side,
                        const std::string& assignment, VectorX* u) {
  const std::string flag = "--" + option;
  const Assignment a = ParseAssignment(assignment, PrimerForm(flag));
  const std::string& site = a.name;
  int k = -1;
  std::string known;
  for (int i = 0; i < model.num_sites(); ++i) {
    if (model.site_name(i) == site) k = i;
    known += (known.empty() ? "" : ", ") + model.site_name(i);
  }
  PRIMER_THROW_UNLESS(
      k >= 0, "--", option, " '", assignment, "': '", site,
      "' is not a primer site of this plant (known: ", known.empty() ? "none" : known, ")");
  const double mm = a.value;
  const double lo = 1e3 * model.site_min(k), hi = 1e3 * model.site_max(k);
  PRIMER_THROW_UNLESS(mm >= lo - 1e-9 && mm <= hi + 1e-9, "--", option, " '", assignment,
                      "': ", site, " = ", mm, " mm is outside its stroke range [", lo, ", ", hi,
                      "] mm");
  (*u)[side * model.num_sites() + k] = 1e-3 * mm;
}

// True if `err` is the process's stderr and that is a terminal.
bool ErrIsTerminal(const std::ostream& err) {
  return err.rdbuf() == std::cerr.rdbuf() && ::isatty(STDERR_FILENO) == 1;
}

// --compare: the controllers that fly the run's start too (comma-separated; open_loop, pd,
// mpc; "none" is open_loop), in the order given, none twice and not the run's own.
std::vector<control::FlightController> ParseCompareList(const std::string& text,
                                                        const std::string& run_controller) {
  std::vector<control::FlightController> list;
  const control::FlightController own = control::FlightControllerFromString(run_controller);
  std::stringstream in(text);
  for (std::string name; std::getline(in, name, ',');) {
    control::FlightController c;
    try {
      c = control::FlightControllerFromString(name);
    } catch (const Error&) {
      PRIMER_THROW("--compare '", text, "': '", name,
                   "' is not a controller (known: open_loop, pd, mpc)");
    }
    PRIMER_THROW_UNLESS(c != own, "--compare '", text, "': '", name,
                        "' is the run's own controller (--controller ", run_controller, ")");
    for (control::FlightController d : list) {
      PRIMER_THROW_UNLESS(d != c, "--compare '", text, "': '", name, "' is listed twice");
    }
    list.push_back(c);
  }
  PRIMER_THROW_UNLESS(!list.empty(), "--compare is empty: give e.g. open_loop,pd");
  return list;
}

// A comma-separated list of positive finite numbers (--robustness-roll-kicks).
std::vector<double> ParsePositiveList(const std::string& text, const char* option,
                                      const char* unit) {
  std::vector<double> values;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    PRIMER_THROW_UNLESS(
        !item.empty() && end != nullptr && *end == '\0' && std::isfinite(v) && v > 0.0, "--",
        option, " '", text, "': '", item, "' must be a number > 0 (", unit, ")");
    values.push_back(v);
  }
  PRIMER_THROW_UNLESS(!values.empty(), "--", option, " is empty: give e.g. 3,6,9");
  return values;
}

nlohmann::json OptionalJson(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

// A quantity that only a solver-driven controller has: null otherwise.
nlohmann::json IfSolved(const control::ClosedLoopMetrics& m, double v) {
  return m.solves > 0 ? nlohmann::json(v) : nlohmann::json(nullptr);
}

// The keys of one compared run or robustness row in summary.json (README, simulate).
nlohmann::json MetricsJson(const control::ClosedLoopMetrics& m) {
  return {{"attitude_settle_cycles", OptionalJson(m.attitude_settle_cycles)},
          {"roll_rate_settle_cycles", OptionalJson(m.roll_rate_settle_cycles)},
          {"peak_attitude_error_deg", m.peak_attitude_error_deg},
          {"peak_bank_error_deg", m.peak_bank_error_deg},
          {"max_abs_roll_deg", m.max_abs_roll_deg},
          {"primer_work_j", m.primer.work_j},
          {"peak_primer_force_n", m.primer.peak_force_n},
          {"solves", m.solves},
          {"solve_time_p50_s", IfSolved(m, m.solve_time_p50_s)},
          {"solve_time_p99_s", IfSolved(m, m.solve_time_p99_s)},
          {"solve_time_max_s", IfSolved(m, m.solve_time_max_s)},
          {"failures", m.failures},
          {"max_defect", IfSolved(m, m.max_defect)},
          {"usable", m.usable},
          {"status", m.status},
          {"duration_s", m.duration_s},
          {"wall_time_s", m.wall_time_s}};
}

// --compare, checked: the list, or empty without the option.
std::vector<control::FlightController> CompareOptions(const po::variables_map& vm,
                                                      const std::string& text,
                                                      const std::string& run_controller) {
  if (!vm.count("compare")) return {};
  return ParseCompareList(text, run_controller);
}

// --robustness-*, checked (they apply only with --robustness): the roll kick sizes.
std::vector<double> RobustnessOptions(const po::variables_map& vm, double duration_s,
                                      const std::string& roll_kicks, double pitch_yaw_kick) {
  for (const char* name :
       {"robustness-duration", "robustness-roll-kicks", "robustness-pitch-yaw-kick"}) {
    PRIMER_THROW_UNLESS(vm.count("robustness") || vm[name].defaulted(), "--", name,
                        " applies only with --robustness");
  }
  PRIMER_THROW_UNLESS(std::isfinite(duration_s) && duration_s > 0 && duration_s <= 10.0,
                      "--robustness-duration = ", duration_s, ", must be in (0, 10] (s)");
  PRIMER_THROW_UNLESS(std::isfinite(pitch_yaw_kick) && std::abs(pitch_yaw_kick) <= 50.0,
                      "--robustness-pitch-yaw-kick = ", pitch_yaw_kick,
                      ", must be in [-50, 50] (rad/s)");
  const std::vector<double> kicks = ParsePositiveList(roll_kicks, "robustness-roll-kicks", "rad/s");
  for (double k : kicks) {
    PRIMER_THROW_UNLESS(k <= 50.0, "--robustness-roll-kicks '", roll_kicks, "': ", k,
                        " must be at most 50 (rad/s; the tumble guard)");
  }
  return kicks;
}

// The trajectory file of a compared run.
std::string ComparedCsvName(control::FlightController c) {
  return "trajectory_" + std::string(control::ToString(c)) + ".csv";
}

// --compare and --robustness, after the run: flies the compared controllers from the run's
// start x0 (against the run's undisturbed run) and the robustness rows with the run's
// controller, and puts their rows in info (comparison, robustness, settings) and the
// compared trajectories in *flights (which the report points into: it must not reallocate).
// progress: where to show progress (a terminal), or null.
void FlyExtraFlights(const plant::PlantModel& model, const plant::PlantOptions& plant_options,
                     const VectorX& x0, const VectorX& x0_reference, bool from_trim,
                     double duration_s, const VectorX& open_loop_u,
                     const control::RollRatePdOptions& pd, const control::MpcOptions& mpc,
                     const control::AttitudeBand& band,
                     const std::vector<control::FlightController>& compared, bool robustness,
                     double robustness_duration_s, const std::vector<double>& roll_kicks,
                     double pitch_yaw_kick, const std::string& controller_name,
                     const plant::SimulationSummary& summary, const plant::Trajectory& trajectory,
                     const plant::Trajectory& reference_run, const control::MpcLog& mpc_log,
                     std::ostream* progress, std::vector<control::ClosedLoopFlight>* flights,
                     report::SimulationRunInfo* info) {
  using control::FlightController;
  const FlightController own = control::FlightControllerFromString(controller_name);
  control::FlightSetup base;
  base.pd = pd;
  base.mpc = mpc;
  base.band = band;
  base.open_loop_commands_m = open_loop_u;
  auto show = [&](const std::string& what) {
    if (progress == nullptr) return;
    *progress << "\r\033[K" << what << std::flush;
  };
  if (!compared.empty()) {
    const auto shared_reference = std::make_shared<const plant::Trajectory>(reference_run);
    const control::ClosedLoopMetrics own_metrics =
        control::MeasureClosedLoop(model, summary, trajectory, reference_run,
                                   own == FlightController::kMpc ? mpc.roll_target_deg : 0.0, band,
                                   own == FlightController::kMpc ? &mpc_log : nullptr);
    nlohmann::json rows = nlohmann::json::array();
    nlohmann::json row = MetricsJson(own_metrics);
    row["controller"] = std::string(control::ToString(own));
    row["run"] = "this run";
    rows.push_back(row);
    info->compared.push_back({std::string(control::ToString(own)), &trajectory});
    nlohmann::json names = nlohmann::json::array();
    for (FlightController c : compared) {
      show("compare: flying " + std::string(control::ToString(c)));
      control::FlightSetup setup = base;
      setup.controller = c;
      // Open loop in a comparison is the nominal primers, whatever the run fixed.
      setup.open_loop_commands_m = VectorX();
      // The MPC's reference must reach its horizon past the end: the run's undisturbed run
      // does only when the run is the MPC's.
      flights->push_back(control::FlyClosedLoop(
          model, plant_options, x0, x0_reference, duration_s, setup,
          c == FlightController::kMpc && own != FlightController::kMpc ? nullptr
                                                                       : shared_reference));
      nlohmann::json r = MetricsJson(flights->back().metrics);
      r["controller"] = std::string(control::ToString(c));
      r["run"] = ComparedCsvName(c);
      rows.push_back(r);
      names.push_back(std::string(control::ToString(c)));
      // The options a compared controller flew with (the run's own are under "controller").
      if (c == FlightController::kRollRatePd) {
        info->settings["compare_options"]["pd"] = {
            {"site", pd.site},
            {"kp_mm_per_radps", 1e3 * pd.kp_m_per_radps},
            {"kd_mm_per_radps2", 1e3 * pd.kd_m_per_radps2},
            {"target_roll_rate_radps", pd.target_roll_rate_radps}};
      } else if (c == FlightController::kMpc) {
        info->settings["compare_options"]["mpc"] = FieldsToJson(mpc);
      }
      info->compared.push_back({std::string(control::ToString(c)), &flights->back().trajectory});
    }
    info->comparison = rows;
    info->settings["compare"] = names;
  }
  if (robustness) {
    control::FlightSetup setup = base;
    setup.controller = own;
    const std::vector<control::RobustnessScenario> scenarios = control::RobustnessScenarios(
        model.parameters(), plant_options.stand, roll_kicks, pitch_yaw_kick);
    const int n = static_cast<int>(scenarios.size());
    const std::vector<control::RobustnessRow> rows = control::FlyRobustness(
        model, plant_options, x0_reference,
        from_trim ? control::RobustnessStart::kTrim : control::RobustnessStart::kFile,
        robustness_duration_s, setup, scenarios, [&](int i, const std::string& name) {
          show("robustness: row " + std::to_string(i + 1) + " of " + std::to_string(n) + " (" +
               name + ")");
        });
    nlohmann::json table = nlohmann::json::array();
    for (const control::RobustnessRow& r : rows) {
      nlohmann::json j = r.flown ? MetricsJson(r.metrics) : nlohmann::json::object();
      j["scenario"] = r.name;
      j["kind"] = r.kind;
      j["kick_radps"] = {r.kick_radps[0], r.kick_radps[1], r.kick_radps[2]};
      j["flown"] = r.flown;
      j["note"] = r.note;
      table.push_back(j);
    }
    info->robustness = table;
    info->settings["robustness"] = {
        {"controller", std::string(control::ToString(own))},
        {"duration_s", robustness_duration_s},
        {"roll_kicks_radps", roll_kicks},
        {"pitch_yaw_kick_radps", pitch_yaw_kick},
        {"variant_roll_kick_radps", control::kVariantRollKickRadps},
        {"start", from_trim ? "each plant's own trimmed orbit"
                            : "the plant file's initial condition, body rates zeroed"},
        {"kick",
         "added to the undisturbed start's body rates, then the stand's held rates "
         "zeroed"}};
  }
  show("");
}

}  // namespace

int RunSimulate(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::string plant_source = "aerobat";
  double duration_s = 1.0;
  std::string controller_name = "none";
  std::string out_dir;
  std::vector<std::string> left_settings, right_settings;
  plant::PlantOptions plant_options;
  control::RollRatePdOptions pd;
  double pd_kp_mm = 1e3 * pd.kp_m_per_radps;
  double pd_kd_mm = 1e3 * pd.kd_m_per_radps2;
  std::string gnuplot = "gnuplot";
  control::MpcOptions mpc;
  std::string mpc_solver = "sqp", mpc_mode = "real_time";
  // --compare and --robustness (issue 11, deliverables 6 and 9).
  std::string compare_list;
  double robustness_duration_s = 0.5;
  std::string robustness_roll_kicks = "3,6,9";
  double robustness_pitch_yaw_kick = 6.0;
  std::string mpc_primer_modes = "all";
  std::string mpc_predictor_states(control::ToString(control::MpcOptions{}.predictor_states));
  bool compare_primer_modes = false;
  std::string roll_target_turn = "auto";
  po::options_description options(
      "primer simulate: fly the full plant (body + armwings + aerodynamics, RK4).\n"
      "Initial conditions come from the plant file; the options below override them.\n\n"
      "options");
  // clang-format off
  options.add_options()
      ("help,h", "show this help")
      ("plant", po::value(&plant_source)->default_value("aerobat"),
       "plant file (YAML), or a built-in name: aerobat, aerobat_cad, aerobat_group")
      ("duration", po::value(&duration_s)->default_value(1.0), "simulated time in s, in (0, 120]")
      ("roll-rate", po::value<double>(), "initial roll rate p, rad/s about body x, in [-1e5, 1e5]")
      ("pitch-rate", po::value<double>(),
       "initial pitch rate q, rad/s about body y, in [-1e5, 1e5]")
      ("yaw-rate", po::value<double>(), "initial yaw rate r, rad/s about body z, in [-1e5, 1e5]")
      ("forward-speed", po::value<double>(),
       "initial forward speed along world x, m/s, in [0, 100]")
      ("roll", po::value<double>(), "initial roll in deg (positive: left wing up), in [-360, 360]")
      ("pitch", po::value<double>(), "initial pitch in deg (nose-up positive), in [-360, 360]")
      ("yaw", po::value<double>(), "initial yaw in deg (nose-left positive), in [-360, 360]")
      ("initial", po::value<std::string>()->default_value("file"),
       "file: start from the plant file's initial condition (with the overrides above); "
       "trim: first find the trimmed periodic orbit (as primer trim does) and start on it, "
       "free flight; --roll-rate/--pitch-rate/--yaw-rate then set those body rates on it")
      ("stand", po::value<std::string>(),
       "free (free flight) or wind_tunnel (body translation held, a freestream at the forward "
       "speed); default: the plant file's stand, else free")
      ("free-rotations", po::value<std::string>(),
       "with --stand wind_tunnel: the free body rotations, roll | pitch | yaw, comma-separated "
       "(roll: a roll gimbal; roll,pitch,yaw: a spherical gimbal), or none (body held)")
      ("controller", po::value(&controller_name)->default_value("none"),
       "none (primers fixed), pd (roll-rate PD on the left/right primer difference), "
       "mpc (the collocation MPC of control/mpc_controller.h)")
      ("left-primer", po::value(&left_settings)->composing(),
       "SITE=MM: fixed length of one primer site on the left wing, mm (controller none); "
       "repeatable; others at nominal")
      ("right-primer", po::value(&right_settings)->composing(),
       "SITE=MM: the same for the right wing")
      ("solver", po::value(&mpc_solver)->default_value(mpc_solver),
       "controller mpc: sqp (the real-time sparse SQP), ipopt, or ceres (the reference)")
      ("mpc-mode", po::value(&mpc_mode)->default_value(mpc_mode),
       "controller mpc: real_time (mpc-iterations SQP steps per 5 ms update) or converge "
       "(to the defect tolerance every update)")
      ("mpc-nodes", po::value(&mpc.horizon_nodes)->default_value(mpc.horizon_nodes),
       "controller mpc: horizon nodes, spaced by the controller period (>= 2)")
      ("mpc-iterations", po::value(&mpc.real_time_iterations)
           ->default_value(mpc.real_time_iterations),
       "controller mpc, real_time: SQP steps per update (>= 1)")
      ("mpc-c1", po::value(&mpc.cost.attitude_weight)->default_value(mpc.cost.attitude_weight),
       "controller mpc: c1, weight of the attitude error |R_ref^T R - I|_F^2 (seed Eq. 2)")
      ("mpc-c2", po::value(&mpc.cost.rate_weight)->default_value(mpc.cost.rate_weight),
       "controller mpc: c2, weight of the body-rate error |w - w_ref|^2 in s^2 (seed Eq. 2)")
      ("mpc-cv", po::value(&mpc.cost.primer_rate_weight)->default_value(mpc.cost.primer_rate_weight),
       "controller mpc: c_v, weight of the commands' lead over the primer lengths |u - p|^2 "
       "per mm^2 (the primer rates), against chatter")
      ("roll-target", po::value(&mpc.roll_target_deg)->default_value(0.0),
       "controller mpc: commanded bank in deg, in [-60, 60] (the reference attitude's roll)")
      ("roll-target-time-constant", po::value(&mpc.roll_target_time_constant_s)
           ->default_value(mpc.roll_target_time_constant_s),
       "controller mpc: time constant T in s (>= 0) of the bank command's shaping: the "
       "reference bank rises as the critically damped response "
       "target*(1 - (1 + t/T) exp(-t/T)) with the matching roll rate in the rate reference "
       "(its peak target/(e T) at t = T); 0: a step")
      ("roll-target-turn", po::value(&roll_target_turn)->default_value(roll_target_turn),
       "controller mpc with --roll-target: coordinated (free flight only: the reference "
       "heading turns at the rate that bends the undisturbed orbit's flight path with the "
       "banked aerodynamic force, g (R(a, bank) e_z).l / V_h, in proportion to the shaped "
       "bank, plus the sideslip feedback), none (the heading held: in free flight a bank is "
       "then a sideslip, which grows until the robot tumbles), or auto (coordinated in free "
       "flight, none on a stand)")
      ("mpc-primer-modes", po::value(&mpc_primer_modes)->default_value(mpc_primer_modes),
       "controller mpc: the primer modes the MPC moves: all (every primer of both wings: the "
       "symmetric mode, which has pitch authority, and the left-right differential mode) or "
       "differential (left minus right only; the symmetric mode held at the nominal lengths)")
      ("mpc-predictor-states",
       po::value(&mpc_predictor_states)->default_value(mpc_predictor_states),
       "controller mpc: the predictor's state vector: full (all of the plant's states) or "
       "reduced (without the aerodynamic mode amplitudes, which the lifting line's linear "
       "invariant determines: exact on the invariant, which every run from rest, a steady or "
       "a trimmed state keeps; fewer states, a faster solve)")
      ("mpc-actuator-margin", po::value(&mpc.actuator_margin)->default_value(mpc.actuator_margin),
       "controller mpc: fraction in (0, 1] of the primer actuator's linear range (time constant "
       "times rate limit) the commands may lead the primer lengths by, i.e. the primer rate "
       "bound of the MPC as a fraction of the actuator's rate limit")
      ("compare-primer-modes", po::bool_switch(&compare_primer_modes),
       "controller mpc: also fly the same start with the other --mpc-primer-modes setting and "
       "compare the pitch of both in the report and in summary.json (\"pitch\")")
      ("pd-site", po::value(&pd.site)->default_value(pd.site),
       "primer site the PD moves (controller pd)")
      ("pd-kp", po::value(&pd_kp_mm)->default_value(pd_kp_mm),
       "PD proportional gain: mm of left-right primer difference per rad/s of roll-rate error")
      ("pd-kd", po::value(&pd_kd_mm)->default_value(pd_kd_mm),
       "PD derivative gain: mm per rad/s^2, >= 0")
      ("pd-target-roll-rate", po::value(&pd.target_roll_rate_radps)->default_value(0.0),
       "PD roll-rate target, rad/s")
      ("compare", po::value(&compare_list),
       "LIST: also fly the same start (the same kick) with these controllers, comma-separated "
       "from open_loop, pd, mpc (not the run's own; pd with the --pd-* gains, mpc with the "
       "--mpc-* options); the report overlays bank and roll rate and tabulates settle cycles, "
       "peak attitude error and primer work; summary.json gets a compare array and the run "
       "directory trajectory_<controller>.csv")
      ("robustness", "also fly the robustness table with the run's controller: roll-rate kicks "
       "of --robustness-roll-kicks, both signs, a pitch-rate and a yaw-rate kick, and the plant "
       "variants (the other mass set, the other circulation-demand laws, body damping switched) "
       "with a +6 rad/s roll kick, each for --robustness-duration; rows a stand holds are "
       "listed, not flown; summary.json gets a robustness array")
      ("robustness-duration", po::value(&robustness_duration_s)->default_value(0.5),
       "--robustness: simulated time of each row in s, in (0, 10] (one 0.5 s MPC row costs "
       "about 1 s of wall time on an idle core)")
      ("robustness-roll-kicks", po::value(&robustness_roll_kicks)->default_value("3,6,9"),
       "--robustness: roll-rate kick sizes in rad/s, comma-separated, each > 0; both signs are "
       "flown")
      ("robustness-pitch-yaw-kick", po::value(&robustness_pitch_yaw_kick)->default_value(6.0),
       "--robustness: the pitch-rate and the yaw-rate kick in rad/s, in [-50, 50]; 0 leaves "
       "those rows out")
      ("time-step", po::value(&plant_options.time_step_s)->default_value(1e-4),
       "RK4 step in s, in (0, 0.005] (at most the 5 ms control period)")
      ("decimation", po::value(&plant_options.decimation)->default_value(10),
       "record every N-th step in trajectory.csv, >= 1 (10: 1 kHz at the default step)")
      ("out", po::value(&out_dir),
       "write DIR/trajectory.csv, DIR/summary.json and DIR/report.html")
      ("gnuplot", po::value(&gnuplot)->default_value("gnuplot"),
       "gnuplot program for the report's plots (a name on PATH or a path); without it the "
       "report says why and keeps the tables");
  // clang-format on
  po::variables_map vm = ParseOptionsOnly(args, options, "simulate");
  if (vm.count("help")) {
    out << options
        << "\nOutputs (with --out DIR):\n"
           "  trajectory.csv  time_s, position, velocity, roll/pitch/yaw_deg, p/q/r_radps, "
           "crank,\n"
           "                  primer lengths and commands per side (mm), joint angles and "
           "torques,\n"
           "                  aerodynamic force and moment (body frame), lift_over_weight,\n"
           "                  quaternion qw..qz, body-axis tilt nose_up/left_up/top_up,\n"
           "                  stand constraint force and torque; every row one instant\n"
           "  summary.json    duration_s, steps, finite, mean_lift_over_weight,\n"
           "                  roll_rate_settle_cycles, max_abs_roll_deg,\n"
           "                  pitch_oscillation_amplitude_deg, tumbled, tumble_reason,\n"
           "                  usable (false for a failed or tumbling run), wall_time_s, ...\n"
           "  report.html     self-contained report with plots\n"
           "  trajectory_<controller>.csv  with --compare: each compared flight, as "
           "trajectory.csv;\n"
           "                  summary.json then has compare (one row per controller) and, "
           "with\n"
           "                  --robustness, robustness (one row per scenario)\n"
           "Exit codes: 0 ok, 2 bad input, 1 a run that failed or is unusable (diverged, "
           "linkage\ncannot close, controller not available).\n";
    return kExitSuccess;
  }
  po::notify(vm);

  PRIMER_THROW_UNLESS(!vm.count("out") || !out_dir.empty(),
                      "--out is empty: give a directory, or leave the option out");
  // Options first (exit 2), then what cannot run (exit 1).
  PRIMER_THROW_UNLESS(std::isfinite(duration_s) && duration_s > 0 && duration_s <= kMaxDurationS,
                      "--duration = ", duration_s, ", must be in (0, ", kMaxDurationS, "] (s)");
  PRIMER_THROW_UNLESS(
      controller_name == "none" || controller_name == "pd" || controller_name == "mpc",
      "--controller = '", controller_name, "', must be one of: none, pd, mpc");
  std::string why;
  const double max_step_s = plant_options.controller_period_s;
  PRIMER_THROW_UNLESS(std::isfinite(plant_options.time_step_s) && plant_options.time_step_s > 0 &&
                          plant_options.time_step_s <= max_step_s,
                      "--time-step = ", plant_options.time_step_s, ", must be in (0, ", max_step_s,
                      "] (s; at most the control period)");
  PRIMER_THROW_UNLESS(plant_options.decimation >= 1, "--decimation = ", plant_options.decimation,
                      ", must be >= 1");
  PRIMER_THROW_UNLESS(plant_options.IsValid(&why), why, " (--time-step, --decimation)");
  PRIMER_THROW_UNLESS(duration_s / plant_options.time_step_s <= kMaxSteps, "--duration ",
                      duration_s, " s at --time-step ", plant_options.time_step_s, " s is ",
                      duration_s / plant_options.time_step_s, " steps, more than ", kMaxSteps);
  const double rows = duration_s / plant_options.time_step_s / plant_options.decimation;
  PRIMER_THROW_UNLESS(rows <= kMaxRecordedRows, "--duration ", duration_s, " s at --time-step ",
                      plant_options.time_step_s, " s and --decimation ", plant_options.decimation,
                      " records ", rows, " trajectory rows, more than ", kMaxRecordedRows,
                      " (about 1 GB); raise --decimation or shorten --duration");
  PRIMER_THROW_UNLESS(
      controller_name == "none" || (left_settings.empty() && right_settings.empty()),
      "--left-primer/--right-primer fix the primers and apply only to --controller none (got "
      "--controller ",
      controller_name, ")");
  const std::vector<control::FlightController> compared =
      CompareOptions(vm, compare_list, controller_name);
  auto compares = [&compared](control::FlightController c) {
    return std::find(compared.begin(), compared.end(), c) != compared.end();
  };
  const bool pd_flown = controller_name == "pd" || compares(control::FlightController::kRollRatePd);
  const bool mpc_flown = controller_name == "mpc" || compares(control::FlightController::kMpc);
  const std::vector<double> robustness_kicks = RobustnessOptions(
      vm, robustness_duration_s, robustness_roll_kicks, robustness_pitch_yaw_kick);
  for (const char* name : {"pd-site", "pd-kp", "pd-kd", "pd-target-roll-rate"}) {
    PRIMER_THROW_UNLESS(pd_flown || vm[name].defaulted(), "--", name,
                        " applies only to --controller pd or --compare pd (got "
                        "--controller ",
                        controller_name, ")");
  }
  RequireFinite(pd_kp_mm, "pd-kp", "mm per rad/s");
  PRIMER_THROW_UNLESS(std::isfinite(pd_kd_mm) && pd_kd_mm >= 0, "--pd-kd = ", pd_kd_mm,
                      ", must be >= 0 (mm per rad/s^2)");
  RequireFinite(pd.target_roll_rate_radps, "pd-target-roll-rate", "rad/s");
  pd.kp_m_per_radps = 1e-3 * pd_kp_mm;
  pd.kd_m_per_radps2 = 1e-3 * pd_kd_mm;
  for (const char* name : {"solver", "mpc-mode", "mpc-nodes", "mpc-iterations", "mpc-c1",
                           "mpc-c2", "mpc-cv", "roll-target", "roll-target-time-constant",
                           "roll-target-turn", "mpc-actuator-margin", "mpc-predictor-states"}) {
    PRIMER_THROW_UNLESS(mpc_flown || vm[name].defaulted(), "--", name,
                        " applies only to --controller mpc or --compare mpc (got "
                        "--controller ",
                        controller_name, ")");
  }
  // The primer-mode options change the run's own MPC (and fly it again the other way).
  for (const char* name : {"mpc-primer-modes", "compare-primer-modes"}) {
    PRIMER_THROW_UNLESS(controller_name == "mpc" || vm[name].defaulted(), "--", name,
                        " applies only to --controller mpc (got --controller ", controller_name,
                        ")");
  }
  mpc.solver = control::MpcSolverFromString(mpc_solver);
  mpc.mode = control::MpcModeFromString(mpc_mode);
  mpc.primer_modes = control::MpcPrimerModesFromString(mpc_primer_modes);
  mpc.predictor_states = control::PredictorStatesFromString(mpc_predictor_states);
  PRIMER_THROW_UNLESS(
      roll_target_turn == "auto" || roll_target_turn == "none" || roll_target_turn == "coordinated",
      "--roll-target-turn = '", roll_target_turn, "', must be one of: auto, none, coordinated");
  mpc.node_spacing_s = plant_options.controller_period_s;
  if (mpc_flown) {
    PRIMER_THROW_UNLESS(mpc.IsValid(&why), why);
  }

  const std::string initial_source = vm["initial"].as<std::string>();
  PRIMER_THROW_UNLESS(initial_source == "file" || initial_source == "trim", "--initial = '",
                      initial_source, "', must be one of: file, trim");
  const bool from_trim = initial_source == "trim";
  if (from_trim) {
    for (const char* name : {"forward-speed", "roll", "pitch", "yaw", "stand", "free-rotations"}) {
      PRIMER_THROW_UNLESS(!vm.count(name), "--", name,
                          " conflicts with --initial trim (the trim sets the speed and attitude "
                          "of a free-flight orbit; only the body rates can be overridden)");
    }
  }

  plant::PlantParameters parameters = plant::LoadPlant(plant_source);
  plant::InitialConditions& initial = parameters.initial;
  const char* rate_options[3] = {"roll-rate", "pitch-rate", "yaw-rate"};
  for (int k = 0; k < 3; ++k) {
    if (vm.count(rate_options[k])) {
      initial.body_rates_radps[k] = vm[rate_options[k]].as<double>();
      RequireWithin(initial.body_rates_radps[k], rate_options[k], "rad/s", kMaxRateRadps);
    }
  }
  if (vm.count("forward-speed")) {
    initial.forward_speed_mps = vm["forward-speed"].as<double>();
    RequireWithin(initial.forward_speed_mps, "forward-speed", "m/s", kMaxSpeedMps);
    PRIMER_THROW_UNLESS(initial.forward_speed_mps >= 0, "--forward-speed = ",
                        initial.forward_speed_mps, ", must be in [0, ", kMaxSpeedMps, "] (m/s)");
  }
  const struct {
    const char* name;
    double* value;
  } attitude[3] = {
      {"roll", &initial.roll_deg}, {"pitch", &initial.pitch_deg}, {"yaw", &initial.yaw_deg}};
  for (const auto& a : attitude) {
    if (vm.count(a.name)) {
      *a.value = vm[a.name].as<double>();
      RequireWithin(*a.value, a.name, "deg", kMaxAngleDeg);
    }
  }
  // The test stand: the plant file's, overridden by --stand / --free-rotations. In a wind
  // tunnel the freestream is the forward speed (--forward-speed, else the file's stand
  // freestream_mps if it is a wind tunnel, else the initial forward speed).
  plant::TestStand stand = parameters.stand;
  if (vm.count("stand")) {
    stand.kind = plant::StandKindFromString(vm["stand"].as<std::string>());
    if (stand.kind == plant::StandKind::kWindTunnel &&
        parameters.stand.kind != plant::StandKind::kWindTunnel) {
      stand.freestream_speed_mps = initial.forward_speed_mps;
      stand.free_rotations = {false, false, false};
    }
  }
  if (vm.count("free-rotations")) {
    PRIMER_THROW_UNLESS(stand.kind == plant::StandKind::kWindTunnel,
                        "--free-rotations applies only to --stand wind_tunnel");
    stand.free_rotations = plant::FreeRotationsFromString(vm["free-rotations"].as<std::string>());
  }
  if (stand.kind == plant::StandKind::kWindTunnel && vm.count("forward-speed")) {
    stand.freestream_speed_mps = initial.forward_speed_mps;
  }
  PRIMER_THROW_UNLESS(stand.IsValid(&why), why);
  plant_options.stand = stand;
  if (roll_target_turn == "auto") {
    roll_target_turn = stand.kind == plant::StandKind::kFree ? "coordinated" : "none";
  }
  PRIMER_THROW_UNLESS(roll_target_turn == "none" || stand.kind == plant::StandKind::kFree,
                      "--roll-target-turn coordinated needs free flight (on a stand the body "
                      "does not fly a path)");
  // Outputs are checked before the work: the run directory is staged now and appears whole
  // at the end (common/output.h); inputs may not lie inside it.
  OutputPlan plan;
  plan.AddInput(plant_source);
  plan.AddInput(parameters.file);
  plan.AddInput(parameters.mechanism.file);
  std::optional<RunDirectory> run_dir;
  if (!out_dir.empty()) {
    std::vector<std::string> files{"summary.json", "trajectory.csv", "report.html"};
    for (control::FlightController c : compared) files.push_back(ComparedCsvName(c));
    run_dir.emplace(out_dir, "simulate", files, &plan);
  }
  ParseAssignments(left_settings, PrimerForm("--left-primer"));
  ParseAssignments(right_settings, PrimerForm("--right-primer"));
  const plant::PlantModel model(std::move(parameters));
  const plant::PlantParameters& par = model.parameters();

  VectorX u = model.NominalCommands();
  std::vector<std::string> settings_given;
  for (const std::string& s : left_settings) {
    ApplyPrimerSetting(model, "left-primer", 0, s, &u);
    settings_given.push_back("left " + s);
  }
  for (const std::string& s : right_settings) {
    ApplyPrimerSetting(model, "right-primer", 1, s, &u);
    settings_given.push_back("right " + s);
  }
  plant::Controller controller;
  if (pd_flown) {
    std::string known;
    bool found = false;
    for (int i = 0; i < model.num_sites(); ++i) {
      found = found || model.site_name(i) == pd.site;
      known += (known.empty() ? "" : ", ") + model.site_name(i);
    }
    PRIMER_THROW_UNLESS(found, "--pd-site = '", pd.site,
                        "' is not a primer site of this plant (known: ", known, ")");
  }
  if (controller_name == "pd") {
    controller = control::MakeRollRatePd(model, pd);
  } else if (controller_name == "mpc") {
    // Built below, once the start state (and its undisturbed reference run) is known.
  } else {
    controller = [u](double, const Eigen::Ref<const VectorX>&, Eigen::Ref<VectorX> command) {
      command = u;
    };
  }

  plant::Trajectory trajectory;
  VectorX x0 = model.InitialState();
  plant::TrimSummary trim;
  // The undisturbed start: the same without the --roll-rate/--pitch-rate/--yaw-rate kick.
  VectorX x0_reference;
  {
    plant::InitialConditions undisturbed = par.initial;
    undisturbed.body_rates_radps = Vector3d::Zero();
    x0_reference = model.InitialState(undisturbed);
  }
  if (from_trim) {
    PRIMER_THROW_UNLESS(plant_options.stand.kind == plant::StandKind::kFree,
                        "--initial trim needs free flight, but the plant file's stand is '",
                        plant::ToString(plant_options.stand.kind), "'");
    trim = plant::Trim(model, plant_options, plant::TrimOptions());
    if (!trim.IsUsable()) {
      err << "error: --initial trim: no periodic orbit found: " << trim.FullReport();
      return kExitFailedRun;
    }
    x0 = trim.initial_state;
    x0_reference = x0;
    for (int k = 0; k < 3; ++k) {
      if (vm.count(rate_options[k])) {
        x0[plant::StateLayout::kBodyRate + k] = vm[rate_options[k]].as<double>();
      }
    }
    out << trim.BriefReport() << "\n";
    for (const plant::FloquetMode& m : trim.modes) {
      if (m.stability == "unstable" && m.multiplier.imag() >= 0.0) {
        out << "  unstable: " << m.Describe() << "\n";
      }
    }
  }
  plant::ApplyStand(plant_options.stand, x0);  // held velocity and rates start at 0
  plant::ApplyStand(plant_options.stand, x0_reference);
  // The undisturbed run (nominal primers): the reference of the attitude settle band and of
  // the MPC's cost in free flight.
  plant::Trajectory reference_run;
  const double horizon_s = (mpc.horizon_nodes - 1) * mpc.node_spacing_s;
  plant::Simulate(model, plant_options, x0_reference, model.NominalCommands(),
                  duration_s + (controller_name == "mpc" ? horizon_s : 0.0), &reference_run);
  if (from_trim) {
    // On the trim the undisturbed run is the periodic orbit (cli/mpc_flight_analysis.h).
    reference_run = RepeatFirstCycle(reference_run, par.flapping_frequency_hz,
                                     duration_s + (controller_name == "mpc" ? horizon_s : 0.0));
  }
  control::MpcLog mpc_log;
  if (controller_name == "mpc") {
    control::MpcProblem::Reference reference;
    if (plant_options.stand.kind == plant::StandKind::kFree) {
      // Track the undisturbed orbit's attitude and rates (linear between samples).
      reference = control::TrackTrajectory(std::make_shared<const plant::Trajectory>(reference_run));
    }
    mpc.roll_target_turn_rate_radps = RollTargetTurnRate(roll_target_turn, model, plant_options,
                                                         reference_run, mpc);
    controller = control::MakeMpcController(model, plant_options, mpc, &mpc_log, reference);
  }
  // Progress on a terminal: the controller is called every control period with the time.
  const bool terminal = ErrIsTerminal(err);
  bool progress_shown = false;
  const auto started = std::chrono::steady_clock::now();
  double last_progress = 0.0;
  plant::Controller with_progress = controller;
  if (terminal) {
    with_progress = [&, inner = controller](double t, const Eigen::Ref<const VectorX>& x,
                                            Eigen::Ref<VectorX> command) {
      inner(t, x, command);
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      if (wall >= kProgressAfterS && wall - last_progress >= kProgressEveryS) {
        last_progress = wall;
        progress_shown = true;
        char line[128];
        std::snprintf(line, sizeof(line), "\rsimulating: %.3f of %.3f s (%3.0f%%), %.1f s wall", t,
                      duration_s, 100.0 * t / duration_s, wall);
        err << line << std::flush;
      }
    };
  }

  const plant::SimulationSummary summary =
      plant::Simulate(model, plant_options, x0, with_progress, duration_s, &trajectory);
  if (progress_shown) err << "\r\033[K" << std::flush;

  report::SimulationRunInfo info;
  info.plant_source = plant_source;
  info.controller = controller_name;
  info.primer_settings = settings_given;
  info.stand = plant_options.stand.Describe();
  nlohmann::json& s = info.settings;
  s["plant"] = {{"source", plant_source}, {"name", par.name}, {"file", par.file}};
  s["duration_s"] = duration_s;
  s["plant_options"] = {{"time_step_s", plant_options.time_step_s},
                        {"decimation", plant_options.decimation},
                        {"controller_period_s", plant_options.controller_period_s},
                        {"aerodynamics", plant_options.aerodynamics},
                        {"gravity", plant_options.gravity},
                        {"joint_damping", plant_options.joint_damping},
                        {"body_damping", plant_options.body_damping},
                        {"stand",
                         {{"type", std::string(plant::ToString(plant_options.stand.kind))},
                          {"freestream_mps", plant_options.stand.freestream_speed_mps},
                          {"free_rotations",
                           plant::FreeRotationsToString(plant_options.stand.free_rotations)}}},
                        {"crank_mode", std::string(plant::ToString(plant_options.crank_mode))}};
  s["damping"] = {{"shoulder_nms_per_rad", par.shoulder_damping_nms},
                  {"elbow_nms_per_rad", par.elbow_damping_nms},
                  {"body_nms_per_rad",
                   {par.body_damping_nms[0], par.body_damping_nms[1], par.body_damping_nms[2]}}};
  s["aero"] = {{"circulation_demand", std::string(aero::ToString(par.aero.circulation_demand))},
               {"quasi_steady_model", std::string(aero::ToString(par.aero.quasi_steady_model))},
               {"unsteady_lift", par.aero.unsteady_lift}};
  s["initial"] = {
      {"position_m",
       {par.initial.position_m[0], par.initial.position_m[1], par.initial.position_m[2]}},
      {"forward_speed_mps", par.initial.forward_speed_mps},
      {"roll_deg", par.initial.roll_deg},
      {"pitch_deg", par.initial.pitch_deg},
      {"yaw_deg", par.initial.yaw_deg},
      {"body_rates_radps",
       {par.initial.body_rates_radps[0], par.initial.body_rates_radps[1],
        par.initial.body_rates_radps[2]}},
      {"crank_deg", par.initial.crank_deg}};
  s["initial"]["from"] = initial_source;
  if (from_trim) {
    s["trim"] = report::TrimJson(model, trim, plant_source);
    std::istringstream lines(trim.FullReport());
    for (std::string line; std::getline(lines, line);) info.trim_lines.push_back(line);
  }
  s["controller"] = {{"name", controller_name}};
  if (controller_name == "pd") {
    s["controller"]["site"] = pd.site;
    s["controller"]["kp_mm_per_radps"] = pd_kp_mm;
    s["controller"]["kd_mm_per_radps2"] = pd_kd_mm;
    s["controller"]["target_roll_rate_radps"] = pd.target_roll_rate_radps;
  }
  if (controller_name == "mpc") {
    s["controller"]["options"] = FieldsToJson(mpc);
    s["controller"]["reference"] = plant_options.stand.kind == plant::StandKind::kFree
                                       ? "the undisturbed run's attitude and rates"
                                       : "constant: the start's pitch and yaw, roll_target_deg";
  }
  // Recovery, against the undisturbed run (closed_loop_metrics.h).
  const control::AttitudeBand band;
  const std::optional<double> attitude_settle = control::AttitudeSettleCycles(
      trajectory, reference_run, controller_name == "mpc" ? mpc.roll_target_deg : 0.0, band,
      par.flapping_frequency_hz);
  nlohmann::json& results = info.results;
  results["attitude_settle_cycles"] =
      attitude_settle ? nlohmann::json(*attitude_settle) : nlohmann::json(nullptr);
  results["attitude_band"] = {
      {"angle_deg", band.angle_deg},
      {"rate_radps", band.rate_radps},
      {"definition",
       "roll (less the roll target), pitch and yaw within angle_deg and each body rate within "
       "rate_radps of the undisturbed run (same start without the rate kick, nominal primers) "
       "at the same time, from then to the end; in gait cycles"}};
  results["peak_bank_error_deg"] = control::PeakBankErrorDeg(trajectory, reference_run);
  if (controller_name == "mpc") {
    nlohmann::json m;
    m["solves"] = mpc_log.solves.size();
    m["solve_time_p50_s"] = mpc_log.SolveTimeQuantile(0.5);
    m["solve_time_p99_s"] = mpc_log.SolveTimeQuantile(0.99);
    m["solve_time_max_s"] = mpc_log.SolveTimeQuantile(1.0);
    m["max_defect"] = mpc_log.MaxDefect();
    m["failures"] = mpc_log.Failures();
    m["mean_iterations"] = mpc_log.MeanIterations();
    m["inexact_qp_steps"] = mpc_log.InexactQpSteps();
    // The solve times depend on which machine code ran the predictor's Jet passes (the
    // results do not: control/jet_code.h).
    m["jet_code"] = std::string(control::ToString(control::DefaultJetCode()));
    std::map<std::string, int> statuses;
    for (const auto& r : mpc_log.solves) ++statuses[std::string(ToString(r.summary.termination))];
    m["statuses"] = statuses;
    results["mpc"] = m;
    info.mpc_log = &mpc_log;
  }
  // Pitch with and without the symmetric primer mode, and the bank tracking (issue 11,
  // deliverables 7 and 8; cli/mpc_flight_analysis.h).
  plant::Trajectory companion_run, mpc_reference_run;
  control::MpcLog companion_log;
  if (controller_name == "mpc") {
    const bool pitch_free = plant_options.stand.kind == plant::StandKind::kFree ||
                            plant_options.stand.free_rotations[1];
    info.reference_run = &reference_run;
    info.primer_modes = std::string(control::ToString(mpc.primer_modes));
    if (compare_primer_modes) {
      control::MpcOptions other = mpc;
      other.primer_modes = mpc.primer_modes == control::MpcPrimerModes::kAll
                               ? control::MpcPrimerModes::kDifferential
                               : control::MpcPrimerModes::kAll;
      control::MpcProblem::Reference reference;
      if (plant_options.stand.kind == plant::StandKind::kFree) {
        reference =
            control::TrackTrajectory(std::make_shared<const plant::Trajectory>(reference_run));
      }
      const plant::SimulationSummary companion = plant::Simulate(
          model, plant_options, x0,
          control::MakeMpcController(model, plant_options, other, &companion_log, reference),
          duration_s, &companion_run);
      out << "compared with --mpc-primer-modes " << control::ToString(other.primer_modes)
          << ": " << companion.BriefReport() << "\n";
      info.primer_mode_companion = &companion_run;
      info.companion_primer_modes = std::string(control::ToString(other.primer_modes));
      info.analysis["pitch"]["companion"] =
          PitchRunJson(model, companion_run, reference_run, companion_log, other);
      info.analysis["pitch"]["companion"]["usable"] = companion.IsUsable();
      info.analysis["pitch"]["companion"]["tumble_reason"] = companion.tumble_reason;
      info.analysis["pitch"]["companion"]["tumble_time_s"] =
          companion.tumbled ? nlohmann::json(companion.tumble_time_s) : nlohmann::json(nullptr);
    }
    if (pitch_free || compare_primer_modes) {
      info.analysis["pitch"]["run"] = PitchRunJson(model, trajectory, reference_run, mpc_log, mpc);
      info.analysis["pitch"]["authority"] =
          PrimerAuthorityJson(model, from_trim ? &trim : nullptr);
    }
    if (mpc.roll_target_deg != 0.0) {
      control::MpcProblem::Reference base;
      if (plant_options.stand.kind == plant::StandKind::kFree) {
        base = control::TrackTrajectory(std::make_shared<const plant::Trajectory>(reference_run));
      }
      mpc_reference_run = ReferenceAttitudeRun(
          control::MakeMpcReference(model, mpc, base, x0, 0.0), trajectory);
      info.analysis["bank"] =
          BankRunJson(model, trajectory, reference_run, mpc_reference_run, mpc);
      info.mpc_reference_run = &mpc_reference_run;
    }
  }
  nlohmann::json primers = nlohmann::json::object();
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < model.num_sites(); ++k) {
      primers[side == 0 ? "left" : "right"][model.site_name(k)] =
          1e3 * u[side * model.num_sites() + k];
    }
  }
  s["primer_commands_mm"] =
      controller_name == "none" ? primers
                                : nlohmann::json("set by the " + controller_name + " controller");

  info.reference_run = &reference_run;  // the report's recovery figures
  // --compare and --robustness: more flights of the same start (closed_loop_flight.h).
  std::vector<control::ClosedLoopFlight> compared_flights;
  compared_flights.reserve(compared.size());
  if (!compared.empty() || vm.count("robustness")) {
    FlyExtraFlights(model, plant_options, x0, x0_reference, from_trim, duration_s, u, pd, mpc, band,
                    compared, vm.count("robustness") > 0, robustness_duration_s, robustness_kicks,
                    robustness_pitch_yaw_kick, controller_name, summary, trajectory, reference_run,
                    mpc_log, terminal ? &err : nullptr, &compared_flights, &info);
  }

  // Every number that reaches the summary must be finite (a NaN is a failed run, exit 1).
  for (const auto& [name, value] :
       {std::pair<const char*, double>{"mean_lift_over_weight", summary.mean_lift_over_weight},
        {"max_abs_roll_deg", summary.max_abs_roll_deg},
        {"pitch_oscillation_amplitude_deg", summary.pitch_oscillation_amplitude_deg},
        {"roll_rate_settle_cycles", summary.roll_rate_settle_cycles.value_or(0.0)}}) {
    if (summary.IsUsable() && !std::isfinite(value)) {
      err << "error: simulation result " << name << " = " << value
          << " is not finite (check the plant's gravity, mass and speeds); nothing written\n";
      return kExitFailedRun;
    }
  }
  if (run_dir) {
    run_dir->Write("summary.json", report::SimulationSummaryJson(summary, info).dump(2) + "\n");
    run_dir->Write("trajectory.csv", report::TrajectoryCsv(trajectory));
    for (const control::ClosedLoopFlight& f : compared_flights) {
      run_dir->Write(ComparedCsvName(f.controller), report::TrajectoryCsv(f.trajectory));
    }
    report::HtmlReportOptions report_options;
    report_options.plot.gnuplot = gnuplot;
    report_options.plot.work_directory = run_dir->path();
    const report::HtmlReport page = report::SimulationReport(model, trajectory, summary, info);
    report::HtmlReportSummary written;
    run_dir->Write("report.html", page.Render(report_options, &written));
    run_dir->Commit();
    if (!written.AllPlotsDrawn()) {
      err << "warning: " << written.BriefReport() << "; the report says why\n";
    }
  }
  if (!summary.IsUsable()) {
    err << "error: " << summary.BriefReport() << "\n";
    return kExitFailedRun;
  }
  out << summary.BriefReport() << "\n";
  return kExitSuccess;
}

}  // namespace primer::cli
