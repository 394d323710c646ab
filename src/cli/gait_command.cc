#include <cmath>
#include <ostream>
#include <sstream>

#include <boost/program_options.hpp>

#include "cli/commands.h"
#include "common/error.h"
#include "common/units.h"
#include "linkage/gait.h"
#include "linkage/linkage.h"
#include "linkage/mechanism_io.h"
#include "report/file_output.h"
#include "report/gait_output.h"

namespace primer::cli {

namespace po = boost::program_options;

int RunGait(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::string mechanism_source = "aerobat";
  std::vector<std::string> overrides;
  int samples = 360;
  double frequency_hz = 10.0;
  std::string csv_path, summary_path;
  po::options_description options(
      "primer gait: one wing's gait over a crank cycle.\n"
      "Samples start at crank -90 deg and step forward over one revolution.\n\n"
      "options");
  options.add_options()("help,h", "show this help")(
      "mechanism", po::value(&mechanism_source)->default_value("aerobat"),
      "mechanism file (YAML), or a built-in name: aerobat")(
      "set", po::value(&overrides)->composing(),
      "NAME=VALUE: override one parameter, in the file's units (mm, deg); repeatable")(
      "samples", po::value(&samples)->default_value(360), "samples per cycle, >= 2")(
      "frequency", po::value(&frequency_hz)->default_value(10.0),
      "flapping (crank) frequency in Hz, for the rates; > 0")(
      "out", po::value(&csv_path), "write the gait table (CSV) to FILE")(
      "summary", po::value(&summary_path), "write the summary (JSON) to FILE");
  po::variables_map vm;
  po::store(po::command_line_parser(args)
                .options(options)
                .positional(po::positional_options_description())
                .run(),
            vm);
  if (vm.count("help")) {
    out << options << "\nCSV columns: crank_deg, <angle>_deg for every other link angle and "
                      "relative angle,\nthen <angle>_rate_deg_s and <angle>_accel_deg_s2 for "
                      "every angle.\nExit codes: 0 ok, 2 bad input or a mechanism that cannot "
                      "close, 1 failed run.\n";
    return kExitSuccess;
  }
  po::notify(vm);
  PRIMER_THROW_UNLESS(samples >= 2, "--samples = ", samples, ", must be >= 2");
  PRIMER_THROW_UNLESS(std::isfinite(frequency_hz) && frequency_hz > 0, "--frequency = ",
                      frequency_hz, ", must be > 0 (Hz)");

  linkage::Mechanism mechanism = linkage::LoadMechanism(mechanism_source);
  for (const std::string& assignment : overrides) linkage::ApplyOverride(assignment, &mechanism);
  const linkage::Linkage linkage(std::move(mechanism));
  linkage::LinkageWorkspace workspace(linkage);
  linkage::GaitOptions gait_options;
  gait_options.num_samples = samples;
  gait_options.crank_rate = 2.0 * kPi * frequency_hz;
  gait_options.parameter_derivatives = false;
  linkage::Gait gait;
  const linkage::GaitSummary summary = linkage::ComputeGait(
      linkage, linkage.nominal_parameters(), gait_options, &workspace, &gait);

  report::GaitRunInfo info{mechanism_source, overrides, frequency_hz};
  if (!summary_path.empty()) {
    const auto json = report::GaitSummaryJson(linkage, gait, summary, gait_options, info);
    report::WriteFileAtomically(summary_path, json.dump(2) + "\n");
  }
  if (!summary.IsUsable()) {
    // A linkage that cannot close at some crank angle is a bad design input: exit 2.
    err << "error: " << summary.BriefReport() << "\n";
    return summary.termination == Termination::kInfeasible ? kExitBadInput : kExitFailedRun;
  }
  if (!csv_path.empty()) {
    report::WriteFileAtomically(csv_path, report::GaitCsv(linkage, gait, samples));
  }
  out << summary.BriefReport() << "\n";
  for (const char* joint : {"shoulder", "distal", "elbow"}) {
    const auto& names = linkage.angle_names();
    for (int a = 0; a < linkage.num_angles(); ++a) {
      if (names[a] != joint) continue;
      out << "  " << joint << ": " << RadiansToDegrees(gait.angle.col(a).minCoeff()) << " .. "
          << RadiansToDegrees(gait.angle.col(a).maxCoeff()) << " deg\n";
    }
  }
  for (const linkage::DyadDiagnostics& d : summary.dyads) {
    if (d.near_singular) {
      out << "  warning: " << d.dyad << " comes within " << d.min_transmission_deg
          << " deg of a dead point at crank " << d.at_crank_deg << " deg\n";
    }
  }
  return kExitSuccess;
}

}  // namespace primer::cli
