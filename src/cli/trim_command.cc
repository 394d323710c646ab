#include <cmath>
#include <optional>
#include <ostream>

#include <boost/program_options.hpp>

#include "cli/commands.h"
#include "cli/options.h"
#include "common/error.h"
#include "common/fields.h"
#include "common/output.h"
#include "plant/plant_io.h"
#include "plant/plant_model.h"
#include "plant/trim.h"
#include "report/html_report.h"
#include "report/trim_report.h"

namespace primer::cli {

namespace po = boost::program_options;

int RunTrim(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::string plant_source = "aerobat";
  std::string out_dir;
  plant::TrimOptions trim_options;
  plant::PlantOptions plant_options;
  po::options_description options(
      "primer trim: the periodic orbit of the flapping robot and its Floquet multipliers.\n"
      "Finds the state at the plant file's crank phase (forward and vertical velocity, pitch,\n"
      "pitch rate, Wagner lag states; crank at its regulated rate, primers at nominal) that\n"
      "repeats one flapping period later, position aside, by shooting (Ceres, exact Jet\n"
      "derivatives of the RK4 period map). The flight-path angle is free: the orbit may\n"
      "climb or descend. The speed is free unless --speed fixes it.\n\n"
      "options");
  // clang-format off
  options.add_options()
      ("help,h", "show this help")
      ("plant", po::value(&plant_source)->default_value("aerobat"),
       "plant file (YAML), or a built-in name: aerobat, aerobat_cad")
      ("speed", po::value<double>(),
       "fix the flight speed |v| (m/s, > 0); the flight-path angle stays free. Without it "
       "the speed is free")
      ("guess-speed", po::value<double>(),
       "initial guess: speed, m/s (with any --guess-* option only that guess is tried; "
       "without, a built-in list of glides)")
      ("guess-flight-path", po::value<double>(),
       "initial guess: flight-path angle, deg (climb positive)")
      ("guess-pitch", po::value<double>(), "initial guess: pitch at the section, deg")
      ("max-iterations", po::value(&trim_options.shooting.max_iterations)
           ->default_value(trim_options.shooting.max_iterations),
       "Levenberg-Marquardt iterations per solve (each coarse guess and the final one), >= 1")
      ("time-step", po::value(&plant_options.time_step_s)->default_value(1e-4),
       "RK4 step in s; the period 1/f must be a whole number of steps")
      ("out", po::value(&out_dir),
       "write DIR/trim.json, DIR/report.html and DIR/trim.yaml (the plant file with the "
       "trimmed initial condition, for primer simulate --plant DIR/trim.yaml)");
  // clang-format on
  po::variables_map vm = ParseOptionsOnly(args, options, "trim");
  if (vm.count("help")) {
    out << options
        << "\nOutputs (with --out DIR):\n"
           "  trim.json  orbit (state at the section, mean speed, flight-path angle, descent\n"
           "             rate, pitch), orbit_residual, cycle-mean aero force and moment,\n"
           "             Floquet multipliers with the states that dominate each mode\n"
           "  report.html  the same in words and tables\n"
           "  trim.yaml  the plant file with the trimmed initial condition\n"
           "Exit codes: 0 a periodic orbit found (residual <= 1e-8), 2 bad input, 1 no orbit\n"
           "(the message gives the least residual reached).\n";
    return kExitSuccess;
  }
  po::notify(vm);
  if (vm.count("speed")) {
    trim_options.speed_mps = vm["speed"].as<double>();
    PRIMER_THROW_UNLESS(std::isfinite(trim_options.speed_mps) && trim_options.speed_mps > 0,
                        "--speed = ", trim_options.speed_mps, ", must be > 0 (m/s)");
  }
  if (vm.count("guess-speed") || vm.count("guess-flight-path") || vm.count("guess-pitch")) {
    plant::TrimOptions::Guess guess = trim_options.guesses.front();
    if (vm.count("guess-speed")) guess.speed_mps = vm["guess-speed"].as<double>();
    if (vm.count("guess-flight-path")) {
      guess.flight_path_deg = vm["guess-flight-path"].as<double>();
    }
    if (vm.count("guess-pitch")) guess.pitch_deg = vm["guess-pitch"].as<double>();
    trim_options.guesses = {guess};
  }
  std::string why;
  PRIMER_THROW_UNLESS(trim_options.IsValid(&why), why,
                      " (--guess-speed, --guess-flight-path, --guess-pitch, --max-iterations)");
  PRIMER_THROW_UNLESS(plant_options.IsValid(&why), why, " (--time-step)");

  const plant::PlantParameters parameters = plant::LoadPlant(plant_source);
  // Outputs are checked before the work: the run directory is staged now and appears whole
  // at the end, or not at all (common/output.h); inputs may not lie inside it.
  OutputPlan plan;
  plan.AddInput(plant_source);
  plan.AddInput(parameters.file);
  plan.AddInput(parameters.mechanism.file);
  std::optional<RunDirectory> run_dir;
  if (!out_dir.empty()) {
    run_dir.emplace(out_dir, "trim",
                    std::vector<std::string>{"trim.json", "report.html", "trim.yaml"}, &plan);
  }
  // The plant file's stand: a trim is a free-flight orbit, so a wind-tunnel plant is refused
  // (exit 2) rather than trimmed as if it flew free.
  plant_options.stand = parameters.stand;
  const plant::PlantModel model(parameters);
  const plant::TrimSummary trim = plant::Trim(model, plant_options, trim_options);

  if (run_dir) {
    nlohmann::json trim_json = report::TrimJson(model, trim, plant_source);
    trim_json["options"] = FieldsToJson(trim_options);  // every option in effect, from its field list
    run_dir->Write("trim.json", trim_json.dump(2) + "\n");
    report::HtmlReportOptions report_options;
    report_options.plot.work_directory = run_dir->path();
    run_dir->Write("report.html",
                   report::TrimReport(model, trim, plant_source).Render(report_options, nullptr));
    // No orbit: no trim.yaml (the whole directory is this run's, so none from an earlier run
    // can stand beside this trim.json).
    if (trim.IsUsable()) {
      run_dir->Write("trim.yaml", plant::TrimmedPlantFile(plant_source, model, trim));
    }
    run_dir->Commit();
  }
  if (!trim.IsUsable()) {
    err << "error: no periodic orbit found: " << trim.FullReport();
    return kExitFailedRun;
  }
  out << trim.FullReport();
  return kExitSuccess;
}

}  // namespace primer::cli
