#include <algorithm>
#include <cmath>
#include <filesystem>
#include <ostream>
#include <sstream>

#include <boost/program_options.hpp>

#include "cli/commands.h"
#include "cli/options.h"
#include "common/error.h"
#include "common/output.h"
#include "common/units.h"
#include "linkage/mechanism_io.h"
#include "plant/plant_io.h"
#include "plant/plant_model.h"
#include "report/html_report.h"
#include "report/sensitivity_report.h"
#include "sensitivity/sensitivity.h"

namespace primer::cli {

namespace po = boost::program_options;

namespace {

// Bounds that keep a run's memory and time bounded (per site, a few vectors of this size).
constexpr int kMaxSensitivitySamples = 100000;

}  // namespace

int RunSensitivity(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::string plant_source = "aerobat", mechanism_source, sites_arg = "all", side_arg = "left",
              out_dir;
  sensitivity::SensitivityOptions options;
  double control_period_ms = 1e3 * options.control_period_s;
  double default_stroke_mm = MetresToMillimetres(options.default_stroke_m);
  bool no_linear_range = false;
  po::options_description desc(
      "primer sensitivity: rank primer sites (mechanism parameters on one wing) by control\n"
      "authority per actuation power, at the plant's reference flight condition (body held,\n"
      "quasi-steady aerodynamics, one crank cycle). Definitions: DIR/report.html.\n\n"
      "options");
  desc.add_options()("help,h", "show this help")(
      "plant", po::value(&plant_source)->default_value("aerobat"),
      "plant file (YAML), or a built-in name: aerobat, aerobat_cad")(
      "mechanism", po::value(&mechanism_source),
      "mechanism file (YAML) or built-in name (aerobat) replacing the plant's own")(
      "sites", po::value(&sites_arg)->default_value("all"),
      "all, or a comma-separated list of mechanism parameter names, e.g. L3b,L5a,L5b")(
      "side", po::value(&side_arg)->default_value("left"), "left, right or both")(
      "out", po::value(&out_dir), "output directory (required): sensitivity.json, "
                                  "sensitivity.csv, report.html")(
      "samples", po::value(&options.num_samples)->default_value(options.num_samples),
      "samples per crank cycle, in [16, 100000]")(
      "control-period", po::value(&control_period_ms)->default_value(control_period_ms),
      "control period in ms (> 0): v_ref = full stroke / control period")(
      "default-stroke", po::value(&default_stroke_mm)->default_value(default_stroke_mm),
      "stroke in mm (> 0) of a length parameter without a primer range")(
      "no-linear-range", po::bool_switch(&no_linear_range),
      "skip the linear-range search (faster)");
  po::variables_map vm;
  po::store(ParseCommandLine(args, desc), vm);
  if (vm.count("help")) {
    out << desc
        << "\nExit codes: 0 ok, 2 bad input (unknown site names are listed with the valid "
           "ones), 1 failed run.\n";
    return kExitSuccess;
  }
  po::notify(vm);
  PRIMER_THROW_UNLESS(!out_dir.empty(), "--out DIR is required");
  PRIMER_THROW_UNLESS(std::isfinite(control_period_ms) && control_period_ms > 0,
                      "--control-period = ", control_period_ms, ", must be > 0 (ms)");
  PRIMER_THROW_UNLESS(std::isfinite(default_stroke_mm) && default_stroke_mm > 0,
                      "--default-stroke = ", default_stroke_mm, ", must be > 0 (mm)");
  PRIMER_THROW_UNLESS(
      options.num_samples >= 16 && options.num_samples <= kMaxSensitivitySamples, "--samples = ",
      options.num_samples, ", must be in [16, ", kMaxSensitivitySamples, "]");
  std::vector<sensitivity::Side> sides;
  if (side_arg == "both") {
    sides = {sensitivity::Side::kLeft, sensitivity::Side::kRight};
  } else {
    PRIMER_THROW_UNLESS(side_arg == "left" || side_arg == "right", "--side = '", side_arg,
                        "', must be left, right or both");
    sides = {sensitivity::SideFromString(side_arg)};
  }
  options.control_period_s = 1e-3 * control_period_ms;
  options.default_stroke_m = MillimetresToMetres(default_stroke_mm);
  options.linear_range = !no_linear_range;

  plant::PlantParameters parameters = plant::LoadPlant(plant_source);
  if (!mechanism_source.empty()) {
    parameters.mechanism = linkage::LoadMechanism(mechanism_source);
    // The plant's own primer sites only where the new mechanism has them (with a range); the
    // screening itself does not use them.
    std::vector<std::string> kept;
    for (const std::string& name : parameters.primer_sites) {
      const int i = parameters.mechanism.ParameterIndex(name);
      if (i >= 0 && parameters.mechanism.parameters[i].has_primer()) kept.push_back(name);
    }
    if (kept.empty()) {
      for (const linkage::Parameter& p : parameters.mechanism.parameters) {
        if (p.has_primer() && kept.size() < static_cast<std::size_t>(plant::kMaxPrimerSites)) {
          kept.push_back(p.name);
        }
      }
    }
    parameters.primer_sites = kept;
  }
  // Outputs are checked before the work: the run directory is staged now and appears whole
  // at the end, or not at all (common/output.h); inputs may not lie inside it.
  OutputPlan plan;
  plan.AddInput(plant_source);
  plan.AddInput(mechanism_source);
  plan.AddInput(parameters.file);
  plan.AddInput(parameters.mechanism.file);
  RunDirectory run_dir(out_dir, "sensitivity",
                       {"sensitivity.json", "sensitivity.csv", "report.html"}, &plan);
  const plant::PlantModel plant(std::move(parameters));
  const sensitivity::SensitivityModel model(plant);
  std::string site_list = sites_arg;
  site_list.erase(std::remove(site_list.begin(), site_list.end(), ' '), site_list.end());
  const std::vector<sensitivity::PrimerSite> sites =
      sensitivity::ParseSites(model.linkage(), site_list, sides);

  sensitivity::SensitivityResult result;
  const sensitivity::SensitivitySummary summary =
      sensitivity::ScreenSites(model, sites, options, &result);
  if (!summary.IsUsable()) {
    err << "error: " << summary.BriefReport() << "\n";
    // A linkage that cannot close over the cycle is a bad design input (as in `primer gait`).
    return summary.termination == Termination::kInfeasible ? kExitBadInput : kExitFailedRun;
  }
  const report::SensitivityRunInfo info{plant_source, mechanism_source, sites_arg, side_arg};
  // Every number that reaches the ranking must be finite: a NaN is a failed run (exit 1),
  // never a score of 0 at rank 1.
  for (const sensitivity::SiteSensitivity& site : result.sites) {
    for (const auto& [quantity, value] :
         {std::pair<const char*, double>{"score_roll_per_w", site.score_roll_per_w},
          {"score_gait_per_w", site.score_gait_per_w},
          {"power_w", site.power_w},
          {"roll wrench per unit", site.wrench_per_unit[sensitivity::kRoll]}}) {
      if (!std::isfinite(value)) {
        err << "error: sensitivity of site " << site.name << ": " << quantity << " = " << value
            << " is not finite (check the plant's reference speed, mass and gravity); nothing "
               "written\n";
        return kExitFailedRun;
      }
    }
  }
  const std::filesystem::path dir(out_dir);
  run_dir.Write("sensitivity.json",
                report::SensitivityJson(model, result, summary, options, info).dump(2) + "\n");
  run_dir.Write("sensitivity.csv", report::SensitivityCsv(result));
  const report::HtmlReport page =
      report::SensitivityHtmlReport(model, result, summary, options, info);
  report::HtmlReportOptions report_options;
  report_options.plot.work_directory = run_dir.path();
  report::HtmlReportSummary html;
  run_dir.Write("report.html", page.Render(report_options, &html));
  run_dir.Commit();

  out << summary.BriefReport() << "\n";
  out << "top sites by roll score (N*m per mm per W):\n";
  const std::vector<int> order = report::SitesByRank(result);
  for (std::size_t i = 0; i < std::min<std::size_t>(5, order.size()); ++i) {
    const sensitivity::SiteSensitivity& s = result.sites[order[i]];
    out << "  " << s.rank_roll << ". " << s.name << " (" << sensitivity::ToString(s.site.side)
        << "): " << s.score_roll_per_w << " = " << std::abs(s.wrench_per_unit[sensitivity::kRoll])
        << " N*m/mm / " << s.power_w << " W\n";
  }
  out << html.BriefReport() << "\n";
  out << "wrote " << (dir / "sensitivity.json").string() << ", sensitivity.csv, report.html\n";
  return kExitSuccess;
}

}  // namespace primer::cli
