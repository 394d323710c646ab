#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <ostream>
#include <sstream>

#include <boost/program_options.hpp>

#include "cli/commands.h"
#include "cli/options.h"
#include "common/error.h"
#include "common/output.h"
#include "common/units.h"
#include "aero/aero_model.h"
#include "linkage/mechanism_io.h"
#include "plant/plant_io.h"
#include "plant/plant_model.h"
#include "plant/trim.h"
#include "report/html_report.h"
#include "report/sensitivity_report.h"
#include "sensitivity/sensitivity.h"

namespace primer::cli {

namespace po = boost::program_options;

namespace {

// Bounds that keep a run's memory and time bounded (per site, a few vectors of this size).
constexpr int kMaxSensitivitySamples = 100000;

// The plant (with the --mechanism override, if any) from a plant source.
plant::PlantParameters LoadPlantWith(const std::string& plant_source,
                                     const std::string& mechanism_source) {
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
  return parameters;
}

// Ranks of the same sites under a plant variant (no series, no large signal), the body held
// at `held` (nullopt: the variant plant file's own condition).
report::RankVariant ScreenVariant(const std::string& name, const std::string& description,
                                  plant::PlantParameters parameters,
                                  const std::string& site_list,
                                  const std::vector<sensitivity::Side>& sides,
                                  sensitivity::SensitivityOptions options,
                                  const std::optional<sensitivity::HeldFlight>& held) {
  report::RankVariant v{name, description, {}};
  const plant::PlantModel plant(std::move(parameters));
  const sensitivity::SensitivityModel model(
      plant, held ? *held : sensitivity::HeldFlight::FromPlant(plant));
  options.keep_series = false;
  options.large_signal_points = 0;
  sensitivity::SensitivityResult result;
  const sensitivity::SensitivitySummary summary = sensitivity::ScreenSites(
      model, sensitivity::ParseSites(model.linkage(), site_list, sides), options, &result);
  if (!summary.IsUsable()) {
    v.description += " (screening failed: " + summary.BriefReport() + ")";
    return v;
  }
  for (const sensitivity::SiteSensitivity& s : result.sites) {
    v.ranks.push_back({report::SiteKey(s), {s.rank, s.work_j}});
  }
  return v;
}

}  // namespace

int RunSensitivity(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::string plant_source = "aerobat", mechanism_source, sites_arg = "all", side_arg = "left",
              out_dir, actuator_source = "micro_servo";
  sensitivity::SensitivityOptions options;
  double default_stroke_mm = MetresToMillimetres(options.default_stroke_m);
  bool no_robustness = false;
  std::string reference_arg = "held";
  po::options_description desc(
      "primer sensitivity: rank primer sites (mechanism parameters on one wing) by the work per\n"
      "correction W_k = s_k * F_hat_k among the sites feasible for an actuator class, at the\n"
      "plant's reference condition (wind tunnel, body held; quasi-steady aerodynamics; one\n"
      "crank cycle). Definitions: DIR/report.html.\n\n"
      "options");
  desc.add_options()("help,h", "show this help")(
      "plant", po::value(&plant_source)->default_value("aerobat"),
      "plant file (YAML), or a built-in name: aerobat, aerobat_cad")(
      "mechanism", po::value(&mechanism_source),
      "mechanism file (YAML) or built-in name (aerobat) replacing the plant's own")(
      "sites", po::value(&sites_arg)->default_value("all"),
      "all, or a comma-separated list of mechanism parameter names, e.g. L3b,L5a,L5b")(
      "side", po::value(&side_arg)->default_value("left"), "left, right or both")(
      "actuator", po::value(&actuator_source)->default_value("micro_servo"),
      "actuator class file (YAML) or built-in name: micro_servo, voice_coil")(
      "requirement", po::value(&options.requirement_nm)->default_value(options.requirement_nm),
      "required cycle-mean roll moment M_req in N*m (> 0), or 0: stop --roll-rate within one "
      "wingbeat, from the plant's roll inertia")(
      "roll-rate", po::value(&options.roll_rate_to_stop_radps)
                       ->default_value(options.roll_rate_to_stop_radps),
      "roll rate (rad/s, > 0) the default requirement stops within one wingbeat")(
      "out", po::value(&out_dir), "output directory (required): sensitivity.json, "
                                  "sensitivity.csv, report.html")(
      "samples", po::value(&options.num_samples)->default_value(options.num_samples),
      "samples per crank cycle, in [16, 100000]")(
      "default-stroke", po::value(&default_stroke_mm)->default_value(default_stroke_mm),
      "stroke in mm (> 0) a length parameter without a primer range may move either way")(
      "large-signal-points",
      po::value(&options.large_signal_points)->default_value(options.large_signal_points),
      "re-solved cycles over each site's range for the large-signal curves (0 off, else >= 2)")(
      "reference", po::value(&reference_arg)->default_value("held"),
      "held: the body held at the plant file's flight condition; trim: held at the trimmed "
      "orbit's cycle-mean speed, flight path and pitch (primer trim's orbit, found first)")(
      "no-robustness", po::bool_switch(&no_robustness),
      "skip the robustness screenings (the other built-in mass set, reference speed -+20 %, "
      "the plant's other circulation demand laws)");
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
  PRIMER_THROW_UNLESS(std::isfinite(default_stroke_mm) && default_stroke_mm > 0,
                      "--default-stroke = ", default_stroke_mm, ", must be > 0 (mm)");
  PRIMER_THROW_UNLESS(
      options.num_samples >= 16 && options.num_samples <= kMaxSensitivitySamples, "--samples = ",
      options.num_samples, ", must be in [16, ", kMaxSensitivitySamples, "]");
  PRIMER_THROW_UNLESS(std::isfinite(options.requirement_nm) && options.requirement_nm >= 0,
                      "--requirement = ", options.requirement_nm, ", must be >= 0 (N*m)");
  PRIMER_THROW_UNLESS(std::isfinite(options.roll_rate_to_stop_radps) &&
                          options.roll_rate_to_stop_radps > 0,
                      "--roll-rate = ", options.roll_rate_to_stop_radps, ", must be > 0 (rad/s)");
  PRIMER_THROW_UNLESS(options.large_signal_points == 0 ||
                          (options.large_signal_points >= 2 && options.large_signal_points <= 1000),
                      "--large-signal-points = ", options.large_signal_points,
                      ", must be 0 or in [2, 1000]");
  std::vector<sensitivity::Side> sides;
  if (side_arg == "both") {
    sides = {sensitivity::Side::kLeft, sensitivity::Side::kRight};
  } else {
    PRIMER_THROW_UNLESS(side_arg == "left" || side_arg == "right", "--side = '", side_arg,
                        "', must be left, right or both");
    sides = {sensitivity::SideFromString(side_arg)};
  }
  PRIMER_THROW_UNLESS(reference_arg == "held" || reference_arg == "trim", "--reference = '",
                      reference_arg, "', must be held or trim");
  options.default_stroke_m = MillimetresToMetres(default_stroke_mm);
  options.actuator = sensitivity::LoadActuator(actuator_source);

  const plant::PlantParameters parameters = LoadPlantWith(plant_source, mechanism_source);
  // Outputs are checked before the work: the run directory is staged now and appears whole
  // at the end, or not at all (common/output.h); inputs may not lie inside it.
  OutputPlan plan;
  plan.AddInput(plant_source);
  plan.AddInput(mechanism_source);
  plan.AddInput(actuator_source);
  plan.AddInput(parameters.file);
  plan.AddInput(parameters.mechanism.file);
  RunDirectory run_dir(out_dir, "sensitivity",
                       {"sensitivity.json", "sensitivity.csv", "report.html"}, &plan);
  const plant::PlantModel plant(parameters);
  sensitivity::HeldFlight held = sensitivity::HeldFlight::FromPlant(plant);
  if (reference_arg == "trim") {
    // A plant held in a wind tunnel has no free-flight trim (primer trim refuses it too).
    const plant::TrimSummary trim = plant::Trim(plant, plant::PlantOptions(), plant::TrimOptions());
    if (!trim.IsUsable()) {
      err << "error: --reference trim: no trimmed orbit (" << trim.BriefReport()
          << "); nothing written\n";
      return kExitFailedRun;
    }
    held = sensitivity::HeldFlight::FromTrim(trim);
  }
  const sensitivity::SensitivityModel model(plant, held);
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
  // Every number that reaches the ranking must be finite: a NaN is a failed run (exit 1),
  // never a score at rank 1. (Stroke needed and work are +inf, by definition, for a site with
  // no authority; such a site is never ranked.)
  for (const sensitivity::SiteSensitivity& site : result.sites) {
    std::vector<std::pair<const char*, double>> checked = {
        {"gait RMS", site.gait_rms_rad_per_unit},
        {"load RMS", site.load_rms},
        {"authority", site.authority_nm_per_unit},
        {"peak holding force", site.peak_force_n}};
    for (int c = 0; c < 6; ++c) {
      checked.push_back({"wrench per unit", site.wrench_per_unit[c]});
    }
    if (site.rank > 0 || site.rank_angle > 0) {
      checked.push_back({"work per correction", site.work_j});
      checked.push_back({"stroke needed", site.stroke_needed});
    }
    for (const auto& [quantity, value] : checked) {
      if (!std::isfinite(value)) {
        err << "error: sensitivity of site " << site.name << ": " << quantity << " = " << value
            << " is not finite (check the plant's reference speed, mass and gravity); nothing "
               "written\n";
        return kExitFailedRun;
      }
    }
  }
  report::SensitivityRunInfo info{plant_source, mechanism_source, sites_arg, side_arg, {}};
  if (!no_robustness) {
    // Under --reference trim the variants keep this run's trimmed condition (not re-trimmed);
    // under held, each variant plant's own file condition (the same for the built-ins).
    const std::optional<sensitivity::HeldFlight> same_held =
        reference_arg == "trim" ? std::optional<sensitivity::HeldFlight>(held) : std::nullopt;
    const std::string other = plant_source == "aerobat"       ? "aerobat_cad"
                              : plant_source == "aerobat_cad" ? "aerobat"
                                                              : "";
    if (!other.empty()) {
      info.variants.push_back(ScreenVariant(
          other + " mass set", "the built-in plant '" + other + "' (other masses and inertias)",
          LoadPlantWith(other, mechanism_source), site_list, sides, options, same_held));
    }
    for (double factor : {0.8, 1.2}) {
      sensitivity::HeldFlight h = held;
      h.speed_mps *= factor;
      std::ostringstream name, what;
      name << "speed x" << factor;
      what << "reference speed " << h.speed_mps << " m/s (" << h.label << ")";
      info.variants.push_back(ScreenVariant(name.str(), what.str(),
                                            LoadPlantWith(plant_source, mechanism_source),
                                            site_list, sides, options, h));
    }
    // The plant's other circulation demand laws, each screened with its steady-limit lift
    // (sensitivity.h "Lift law"); a plant with quasi-steady lift has none to offer.
    const aero::AeroOptions& aero_options = parameters.aero;
    if (aero_options.unsteady_lift) {
      for (aero::CirculationDemand law :
           {aero::CirculationDemand::kQuasiSteadyLift, aero::CirculationDemand::kNormalVelocity,
            aero::CirculationDemand::kLinearLiftSlope}) {
        if (law == aero_options.circulation_demand) continue;
        plant::PlantParameters p = LoadPlantWith(plant_source, mechanism_source);
        p.aero.circulation_demand = law;
        const std::string name = "demand " + std::string(aero::ToString(law));
        info.variants.push_back(ScreenVariant(
            name,
            "circulation demand law '" + std::string(aero::ToString(law)) +
                "': the strips' lift at its steady limit (isolated strips, no induced downwash)",
            std::move(p), site_list, sides, options, same_held));
      }
    } else {
      info.variants.push_back(report::RankVariant{
          "demand law", "not screened: this plant's lift is quasi-steady (unsteady_lift: false), "
                        "so its circulation demand law changes no force", {}});
    }
  }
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
  out << result.requirement.formula << "\n";
  out << "feasible sites for the " << options.actuator.name << " by work per correction:\n";
  const std::vector<int> order = report::SitesInOrder(result);
  int shown = 0;
  for (int k : order) {
    const sensitivity::SiteSensitivity& s = result.sites[k];
    if (s.rank < 1 || shown++ >= 5) continue;
    out << "  " << s.rank << ". " << report::SiteKey(s) << ": W = " << s.work_j
        << " J = " << s.stroke_needed << " " << s.unit << " x " << s.peak_force_n << " N\n";
  }
  if (shown == 0) out << "  (none)\n";
  for (const sensitivity::SiteSensitivity& s : result.sites) {
    if (std::find(sensitivity::PaperSiteNames().begin(), sensitivity::PaperSiteNames().end(),
                  s.name) != sensitivity::PaperSiteNames().end()) {
      out << "  paper site " << s.verdict << "\n";
    }
  }
  out << html.BriefReport() << "\n";
  out << "wrote " << (std::filesystem::path(out_dir) / "sensitivity.json").string()
      << ", sensitivity.csv, report.html\n";
  return kExitSuccess;
}

}  // namespace primer::cli
