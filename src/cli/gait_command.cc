#include <cmath>
#include <filesystem>
#include <ostream>
#include <sstream>

#include <boost/program_options.hpp>

#include "cli/commands.h"
#include "cli/options.h"
#include "common/assignment.h"
#include "common/error.h"
#include "common/output.h"
#include "common/units.h"
#include "linkage/gait.h"
#include "linkage/linkage.h"
#include "linkage/mechanism_io.h"
#include "report/gait_output.h"

namespace primer::cli {

namespace po = boost::program_options;

namespace {

// Bounds that keep a run's numbers finite and its memory small: at 1 kHz the angular
// accelerations are ~1e8 deg/s^2; 1e6 samples are ~0.5 GB of table.
constexpr double kMaxFrequencyHz = 1000.0;
constexpr int kMaxSamples = 1000000;

// The first non-finite entry of a gait's angles, rates or accelerations, as
// "<quantity> of <angle> at crank <deg> deg", or "" if every entry is finite.
std::string FirstNonFinite(const linkage::Linkage& linkage, const linkage::Gait& gait) {
  const struct {
    const char* what;
    const MatrixX* values;
  } tables[] = {{"angle", &gait.angle},
                {"angular rate", &gait.rate},
                {"angular acceleration", &gait.acceleration}};
  for (const auto& t : tables) {
    for (Eigen::Index j = 0; j < t.values->cols(); ++j) {
      for (Eigen::Index i = 0; i < t.values->rows(); ++i) {
        if (std::isfinite((*t.values)(i, j))) continue;
        std::ostringstream s;
        s << t.what << " of " << linkage.angle_names()[j] << " at crank "
          << RadiansToDegrees(gait.crank_angle[i]) << " deg";
        return s.str();
      }
    }
  }
  return "";
}

}  // namespace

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
      "samples", po::value(&samples)->default_value(360), "samples per cycle, in [2, 1000000]")(
      "frequency", po::value(&frequency_hz)->default_value(10.0),
      "flapping (crank) frequency in Hz, for the rates; in (0, 1000]")(
      "out", po::value(&csv_path), "write the gait table (CSV) to FILE")(
      "summary", po::value(&summary_path), "write the summary (JSON) to FILE");
  po::variables_map vm;
  po::store(ParseCommandLine(args, options), vm);
  if (vm.count("help")) {
    out << options << "\nCSV columns: crank_deg, <angle>_deg for every other link angle and "
                      "relative angle,\nthen <angle>_rate_deg_s and <angle>_accel_deg_s2 for "
                      "every angle.\nExit codes: 0 ok, 2 bad input or a mechanism that cannot "
                      "close, 1 failed run.\n";
    return kExitSuccess;
  }
  po::notify(vm);
  PRIMER_THROW_UNLESS(samples >= 2 && samples <= kMaxSamples, "--samples = ", samples,
                      ", must be in [2, ", kMaxSamples, "]");
  PRIMER_THROW_UNLESS(std::isfinite(frequency_hz) && frequency_hz > 0 &&
                          frequency_hz <= kMaxFrequencyHz,
                      "--frequency = ", frequency_hz, ", must be in (0, ", kMaxFrequencyHz,
                      "] (Hz)");
  for (const char* option : {"out", "summary"}) {
    PRIMER_THROW_UNLESS(!vm.count(option) || !vm[option].as<std::string>().empty(), "--",
                        option, " is empty: give a file name, or leave the option out");
  }
  // The one NAME=VALUE grammar; a name given twice is an error.
  ParseAssignments(overrides, {"--set", "NAME=VALUE", "L3b=10.5",
                               "a finite number in the file's unit (mm or deg)"});

  linkage::Mechanism mechanism = linkage::LoadMechanism(mechanism_source);
  for (const std::string& assignment : overrides) linkage::ApplyOverride(assignment, &mechanism);
  // Outputs are checked before the work: writable, regular files, not an input, not each other.
  OutputPlan plan;
  plan.AddInput(mechanism_source);
  plan.AddInput(mechanism.file);
  if (!summary_path.empty()) plan.AddOutputFile(summary_path, "--summary");
  if (!csv_path.empty()) plan.AddOutputFile(csv_path, "--out");
  const linkage::Linkage linkage(std::move(mechanism));
  linkage::LinkageWorkspace workspace(linkage);
  linkage::GaitOptions gait_options;
  gait_options.num_samples = samples;
  gait_options.crank_rate = 2.0 * kPi * frequency_hz;
  gait_options.parameter_derivatives = false;
  linkage::Gait gait;
  const linkage::GaitSummary summary = linkage::ComputeGait(
      linkage, linkage.nominal_parameters(), gait_options, &workspace, &gait);

  if (summary.IsUsable()) {
    const std::string bad = FirstNonFinite(linkage, gait);
    if (!bad.empty()) {
      err << "error: the gait is not finite: " << bad << " (--frequency " << frequency_hz
          << " Hz); nothing written\n";
      return kExitFailedRun;
    }
  }
  report::GaitRunInfo info{mechanism_source, overrides, frequency_hz};
  if (!summary_path.empty()) {
    const auto json = report::GaitSummaryJson(linkage, gait, summary, gait_options, info);
    WriteFileAtomically(summary_path, json.dump(2) + "\n");
  }
  if (!summary.IsUsable()) {
    // A linkage that cannot close at some crank angle is a bad design input: exit 2. A gait
    // table from an earlier run at --out would sit beside this run's summary as if it were
    // this run's: it is removed.
    err << "error: " << summary.BriefReport() << "\n";
    if (!csv_path.empty() && std::filesystem::is_regular_file(ResolveOutputPath(csv_path))) {
      std::filesystem::remove(ResolveOutputPath(csv_path));
      err << "  (removed the earlier gait table '" << csv_path
          << "': this run has none)\n";
    }
    return summary.termination == Termination::kInfeasible ? kExitBadInput : kExitFailedRun;
  }
  if (!csv_path.empty()) WriteFileAtomically(csv_path, report::GaitCsv(linkage, gait, samples));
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
