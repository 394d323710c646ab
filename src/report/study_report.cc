#include "report/study_report.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <utility>

#include "common/error.h"
#include "common/fields.h"
#include "control/mpc_controller.h"
#include "report/sensitivity_report.h"
#include "study/design_study.h"
#include "sensitivity/sensitivity.h"

namespace primer::report {

namespace {

// "1 finalist", "3 finalists".
std::string Count(long long n, const std::string& noun) {
  return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
}

using nlohmann::json;

double D(const json& j) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const std::string t = j.get<std::string>();
    if (t == "inf") return std::numeric_limits<double>::infinity();
    if (t == "-inf") return -std::numeric_limits<double>::infinity();
  }
  return std::numeric_limits<double>::quiet_NaN();
}

double At(const json& j, const char* key) {
  return j.is_object() && j.contains(key) ? D(j.at(key)) : std::numeric_limits<double>::quiet_NaN();
}

std::string Num(double v) { return FormatNumber(v, 4); }

std::string Sites(const json& design) {
  std::string s;
  if (design.is_object() && design.contains("site_names")) {
    for (const json& n : design["site_names"]) s += (s.empty() ? "" : ", ") + n.get<std::string>();
  }
  return s.empty() ? "-" : s;
}

std::string Geometry(const json& design, const json& names) {
  std::string s;
  if (!design.is_object() || !design.contains("geometry")) return "-";
  const json& g = design["geometry"];
  for (std::size_t i = 0; i < g.size(); ++i) {
    const std::string name = i < names.size() ? names[i].get<std::string>() : "x" + std::to_string(i);
    s += (s.empty() ? "" : ", ") + name + " = " + Num(D(g[i]));
  }
  return s.empty() ? "(no geometry variables)" : s;
}

// The linkage drawer of the sensitivity report on the drawing a study stored.
std::string DrawingSvg(const json& picture) {
  if (!picture.is_object() || !picture.contains("drawing")) return {};
  const json& d = picture["drawing"];
  sensitivity::SensitivityResult r;
  r.drawing.crank_rad = D(d["crank_rad"]);
  auto point = [](const json& p) { return Vector2d(D(p[0]), D(p[1])); };
  for (const json& link : d["links"]) {
    std::vector<Vector2d> poly;
    for (const json& p : link) poly.push_back(point(p));
    r.drawing.links.push_back(poly);
  }
  r.drawing.link_names = d["link_names"].get<std::vector<std::string>>();
  for (const json& p : d["ground"]) r.drawing.ground.push_back(point(p));
  for (const json& a : d["arrows"]) {
    sensitivity::SiteSensitivity s;
    s.name = a["site"].get<std::string>();
    s.work_j = D(a["work_j"]);
    s.rank = 1;
    s.feasible = true;
    r.sites.push_back(s);
    r.drawing.arrows.push_back(
        {static_cast<int>(r.sites.size()) - 1, point(a["base"]), point(a["direction"])});
  }
  return LinkageSvg(r);
}

// Two SVG drawings side by side in one <svg>.
std::string SideBySide(const std::string& left, const std::string& right) {
  auto width = [](const std::string& svg) {
    const std::size_t at = svg.find("width=\"");
    return at == std::string::npos ? 0.0 : std::stod(svg.substr(at + 7));
  };
  auto height = [](const std::string& svg) {
    const std::size_t at = svg.find("height=\"");
    return at == std::string::npos ? 0.0 : std::stod(svg.substr(at + 8));
  };
  const double w1 = width(left), w2 = width(right);
  const double h = std::max(height(left), height(right));
  std::string shifted = right;
  shifted.replace(0, 4, "<svg x=\"" + FormatNumber(w1 + 20, 6) + "\"");
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"linkage-pair\" width=\""
    << FormatNumber(w1 + w2 + 20, 6) << "\" height=\"" << FormatNumber(h, 6) << "\">" << left
    << shifted << "</svg>";
  return s.str();
}

void ValidationRows(const std::string& label, const json& validation, Table* t) {
  if (!validation.is_object()) return;
  const json& result = validation.value("result", json::object());
  if (!result.contains("scenarios") || result["scenarios"].empty()) {
    t->rows.push_back({label, "-", validation.value("status", "?"), "-", "-", "-", "-", "-",
                       validation.value("reason", "")});
    return;
  }
  for (const json& s : result["scenarios"]) {
    t->rows.push_back({label, s.value("name", "?"), s.value("status", "?"),
                       Num(At(s, "roll_rate_settle_cycles")), Num(At(s, "attitude_settle_cycles")),
                       Num(At(s, "peak_attitude_error_deg")), Num(At(s, "primer_work_j")),
                       Num(At(s, "peak_primer_force_n")), s.value("reason", "")});
  }
}

// One flown design's series for the response plots.
struct Flown {
  std::string label;
  bool best = false;
  const json* result = nullptr;  // the record's result (scenarios with series)
  std::string where;             // the record, for messages
};

std::string Where(const study::EvaluationRecord& r) {
  return std::string("evaluations.jsonl, ") + study::ToString(r.kind) + " record (task " +
         std::to_string(r.task) + ", index " + std::to_string(r.index) + ")";
}

// Per scenario: the bank (roll error) and roll rate of the best design, the paper's sites and
// the other finalists, from the series stored in the validation records.
void ClosedLoopResponses(const json& summary, const std::vector<study::EvaluationRecord>& records,
                         HtmlReport* page) {
  std::vector<Flown> flown;
  const int best = summary.value("best_finalist", -2);
  const study::EvaluationRecord* paper = nullptr;
  std::vector<const study::EvaluationRecord*> finalists;
  for (const study::EvaluationRecord& r : records) {
    if (r.kind == study::RecordKind::kReference && r.index == 1) paper = &r;
    if (r.kind == study::RecordKind::kValidation) finalists.push_back(&r);
  }
  std::sort(finalists.begin(), finalists.end(),
            [](const auto* a, const auto* b) { return a->task < b->task; });
  for (const study::EvaluationRecord* r : finalists) {
    if (r->task == best) {
      flown.insert(flown.begin(), {"best (finalist " + std::to_string(r->task + 1) + "): " +
                                       Sites(r->design), true, &r->result, Where(*r)});
    }
  }
  if (paper != nullptr) {
    flown.push_back({"paper's sites: " + Sites(paper->design), false, &paper->result,
                     Where(*paper)});
  }
  for (const study::EvaluationRecord* r : finalists) {
    if (r->task != best) {
      flown.push_back({"finalist " + std::to_string(r->task + 1) + ": " + Sites(r->design),
                       false, &r->result, Where(*r)});
    }
  }
  // Scenario names in the study's order.
  std::vector<std::string> names;
  for (const Flown& f : flown) {
    if (!f.result->is_object()) continue;
    for (const json& s : f.result->value("scenarios", json::array())) {
      if (!s.is_object() || !s.contains("series")) continue;
      const std::string n = s.value("name", std::string("?"));
      if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
    }
  }
  if (names.empty()) return;
  page->AddSection("Closed-loop responses");
  page->AddParagraph("The bank (roll error against the undisturbed run in free flight, against "
                     "level on the roll gimbal) and the roll rate after the kick, per scenario: "
                     "the best design (thick), the paper's sites and the other finalists, each "
                     "on its own plant. The curves are the samples stored with each flight's "
                     "record (decimated, the first and last kept).");
  for (const std::string& name : names) {
    Plot bank, rate;
    bank.title = name + ": bank after the kick";
    bank.x_label = "time (s)";
    bank.y_label = "roll error (deg)";
    rate.title = name + ": roll rate after the kick";
    rate.x_label = "time (s)";
    rate.y_label = "roll rate p (rad/s)";
    for (const Flown& f : flown) {
      if (!f.result->is_object()) continue;
      for (const json& s : f.result->value("scenarios", json::array())) {
        if (!s.is_object() || s.value("name", std::string()) != name || !s.contains("series")) {
          continue;
        }
        const design::FlightSeries fs =
            study::FlightSeriesFromJson(s["series"], f.where + ", scenario '" + name + "' series");
        const double width = f.best ? 3.0 : 1.5;
        bank.series.push_back({f.label, fs.time_s, fs.roll_error_deg, SeriesStyle::kLines, width});
        rate.series.push_back({f.label, fs.time_s, fs.roll_rate_radps, SeriesStyle::kLines, width});
      }
    }
    page->AddPlot(bank, "Scenario '" + name + "': bank (roll error) against time.");
    page->AddPlot(rate, "Scenario '" + name + "': roll rate against time.");
  }
}

}  // namespace

std::vector<ParetoRow> FoldParetoRepeats(const json& pareto) {
  static constexpr const char* kFigures[] = {"objective", "authority_nm_per_mm",
                                             "peak_force_n", "gait_deviation_deg"};
  auto same = [](const json& a, const json& b) {
    if (a.value("site_names", json::array()) != b.value("site_names", json::array())) {
      return false;
    }
    for (const char* key : kFigures) {
      const double x = At(a, key), y = At(b, key);
      if (!(std::abs(x - y) <=
            kParetoRepeatTolerance * std::max(std::abs(x), std::abs(y)) + 1e-12)) {
        return false;
      }
    }
    return true;
  };
  std::vector<ParetoRow> rows;
  if (!pareto.is_array()) return rows;
  for (const json& e : pareto) {
    bool repeat = false;
    for (ParetoRow& row : rows) {
      if (same(row.entry, e)) {
        row.repeats.push_back(e);
        repeat = true;
        break;
      }
    }
    if (!repeat) rows.push_back({e, {}});
  }
  return rows;
}

namespace {

// A double as the shortest text that reads back to it.
std::string ShortestText(double v) {
  char buffer[40];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof buffer, "%.*g", precision, v);
    if (std::strtod(buffer, nullptr) == v) break;
  }
  return buffer;
}

}  // namespace

std::vector<ValidationCommand> ValidationCommands(const json& validation,
                                                  const std::map<std::string, double>& duration_s,
                                                  const std::string& plant_file) {
  auto need = [](const json& j, const char* key) -> const json& {
    PRIMER_THROW_UNLESS(j.is_object() && j.contains(key), "study report: study.validation lacks '",
                        key, "'");
    return j[key];
  };
  const std::string controller = need(validation, "controller").get<std::string>();
  std::vector<std::string> common_caveats;
  std::string flags = " --controller " + controller;
  if (controller == "mpc") {
    const json& mpc = need(validation, "mpc");
    const json& cost = need(mpc, "cost");
    flags += " --solver " + need(mpc, "solver").get<std::string>() + " --mpc-mode " +
             need(mpc, "mode").get<std::string>() + " --mpc-nodes " +
             std::to_string(need(mpc, "horizon_nodes").get<int>()) + " --mpc-iterations " +
             std::to_string(need(mpc, "real_time_iterations").get<int>()) + " --mpc-c1 " +
             ShortestText(need(cost, "attitude_weight").get<double>()) + " --mpc-c2 " +
             ShortestText(need(cost, "rate_weight").get<double>()) + " --mpc-cv " +
             ShortestText(need(cost, "primer_rate_weight").get<double>()) +
             " --mpc-predictor-states " + need(mpc, "predictor_states").get<std::string>() +
             " --mpc-primer-modes " + need(mpc, "primer_modes").get<std::string>() +
             " --mpc-actuator-margin " + ShortestText(need(mpc, "actuator_margin").get<double>());
    const double roll_target = need(mpc, "roll_target_deg").get<double>();
    if (roll_target != 0.0) {
      flags += " --roll-target " + ShortestText(roll_target) + " --roll-target-time-constant " +
               ShortestText(need(mpc, "roll_target_time_constant_s").get<double>());
    }
    // The options simulate has no flag for: the command flies simulate's defaults there.
    json defaults = FieldsToJson(control::MpcOptions{});
    std::vector<std::string> unflagged;
    auto check = [&](const json& given, const json& fallback, const std::string& prefix,
                     const std::vector<std::string>& flagged) {
      for (auto it = given.begin(); it != given.end(); ++it) {
        if (std::find(flagged.begin(), flagged.end(), it.key()) != flagged.end()) continue;
        if (it->is_object()) continue;
        if (!fallback.contains(it.key()) || fallback[it.key()] != *it) {
          unflagged.push_back(prefix + it.key() + " = " + it->dump());
        }
      }
    };
    check(mpc, defaults, "mpc.",
          {"solver", "mode", "horizon_nodes", "real_time_iterations", "predictor_states",
           "primer_modes", "actuator_margin", "roll_target_deg", "roll_target_time_constant_s",
           "roll_target_turn_rate_radps", "cost"});
    check(cost, defaults["cost"], "mpc.cost.",
          {"attitude_weight", "rate_weight", "primer_rate_weight"});
    for (const std::string& u : unflagged) {
      common_caveats.push_back("the validation set " + u +
                               ", which primer simulate has no flag for (it flies its default)");
    }
    if (roll_target != 0.0) {
      common_caveats.push_back("a roll target's turn: primer simulate chooses it with "
                               "--roll-target-turn (auto: coordinated in free flight)");
    }
  } else if (controller == "pd") {
    common_caveats.push_back(
        "the validation's PD (pd_gain_factor, pd_roll_angle_gain_per_s, pd_kd_m_per_radps2) is "
        "sized from the design's authority; primer simulate --controller pd flies its own "
        "--pd-kp / --pd-kd, so this flight is not the validation's");
  }
  const double time_step = need(validation, "time_step_s").get<double>();
  if (need(validation, "controller_period_s").get<double>() != 5e-3) {
    common_caveats.push_back("the validation's controller_period_s (primer simulate updates "
                             "the controller every 5 ms)");
  }
  std::vector<ValidationCommand> out;
  for (const json& sc : need(validation, "scenarios")) {
    ValidationCommand c;
    c.scenario = need(sc, "name").get<std::string>();
    std::string cmd = "primer simulate --plant " + plant_file;
    if (need(sc, "stand").get<std::string>() == "roll_gimbal") {
      cmd += " --stand wind_tunnel --free-rotations roll";
    } else if (need(sc, "trim").get<bool>()) {
      cmd += " --initial trim";
    } else {
      cmd += " --stand free";
    }
    const char* kicks[3][2] = {{"roll_kick_radps", "--roll-rate"},
                               {"pitch_kick_radps", "--pitch-rate"},
                               {"yaw_kick_radps", "--yaw-rate"}};
    for (const auto& [key, flag] : kicks) {
      const double kick = need(sc, key).get<double>();
      if (kick != 0.0) cmd += std::string(" ") + flag + " " + ShortestText(kick);
    }
    cmd += flags;
    const auto d = duration_s.find(c.scenario);
    if (d != duration_s.end()) cmd += " --duration " + ShortestText(d->second);
    // Beside the study directory, not in it: primer study refuses a directory holding files it
    // did not write.
    cmd += " --time-step " + ShortestText(time_step) + " --out ../fly_" + c.scenario;
    c.command = cmd;
    c.caveats = common_caveats;
    if (d == duration_s.end()) {
      c.caveats.push_back("no flight of this scenario is recorded: its duration (cycles / "
                          "flapping frequency) is left to primer simulate's 1 s");
    }
    out.push_back(std::move(c));
  }
  return out;
}

ConvergenceLines BestSoFarByTask(const std::vector<study::EvaluationRecord>& records,
                                 const std::map<int, std::string>& labels,
                                 std::size_t max_lines) {
  // Per task its screening evaluations as (index, feasible W or NaN).
  std::map<int, std::vector<std::pair<int, double>>> by_task;
  for (const study::EvaluationRecord& r : records) {
    if (r.kind != study::RecordKind::kScreening) continue;
    const bool feasible = r.status == "ok" && r.result.value("feasible", false);
    by_task[r.task].emplace_back(
        r.index, feasible ? At(r.result, "objective") : std::numeric_limits<double>::quiet_NaN());
  }
  ConvergenceLines out;
  std::vector<std::pair<double, Series>> lines;
  for (auto& [task, points] : by_task) {
    std::sort(points.begin(), points.end());
    const auto label = labels.find(task);
    Series s{label != labels.end() ? label->second : "task " + std::to_string(task), {}, {},
             SeriesStyle::kLines};
    double best = std::numeric_limits<double>::quiet_NaN();
    for (const auto& [index, w] : points) {
      if (!std::isnan(w) && (std::isnan(best) || w < best)) best = w;
      s.x.push_back(index);
      s.y.push_back(best);
    }
    ++out.tasks;
    if (!std::isnan(best)) lines.emplace_back(best, std::move(s));
  }
  out.tasks_feasible = static_cast<int>(lines.size());
  std::stable_sort(lines.begin(), lines.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (std::size_t i = 0; i < lines.size() && i < max_lines; ++i) {
    out.lines.push_back(std::move(lines[i].second));
  }
  return out;
}

HtmlReport StudyHtmlReport(const json& summary,
                           const std::vector<study::EvaluationRecord>& records) {
  PRIMER_THROW_UNLESS(summary.is_object() && summary.contains("study") &&
                          summary.contains("counts"),
                      "study report: summary.json lacks 'study' or 'counts'");
  const json& study = summary["study"];
  HtmlReport page("Design study '" + study.value("name", std::string("?")) +
                  "': primer placement and linkage geometry");
  page.AddMetadata("study file", summary.value("study_file", ""));
  page.AddMetadata("plant", study.value("plant", ""));
  page.AddMetadata("description", study.value("description", ""));
  const json& counts = summary["counts"];
  page.AddMetadata("evaluations",
                   std::to_string(counts.value("evaluations", 0)) + " screening (" +
                       std::to_string(counts.value("feasible", 0)) + " feasible, " +
                       std::to_string(counts.value("failed", 0)) + " failed), " +
                       Count(counts.value("finalists", 0), "finalist") + " validated, " +
                       std::to_string(counts.value("tasks", 0)) + " optimizer tasks");
  page.AddMetadata("parallelism", std::to_string(summary.value("jobs", 1)) + " jobs x " +
                                      std::to_string(summary.value("ranks", 1)) + " ranks, " +
                                      Num(At(summary, "wall_time_s")) + " s (this run)");
  page.AddMetadata("records in evaluations.jsonl", std::to_string(records.size()));
  const json& names = summary.value("geometry_names", json::array());
  const json& best = summary.value("best", json());
  const json& paper = summary.value("paper", json::object());

  page.AddSection("Result");
  page.AddParagraph(
      "Objective: the work per correction W = M_req * F_hat / A (J) of the chosen primer sites "
      "sharing the correction equally (DESIGN.md, design/design.h), at the study's requirement "
      "M_req = " + Num(At(summary, "requirement_nm")) + " N*m. Lower is better. The best "
      "design is the best-ranked finalist (by W) that passed closed-loop validation.");
  if (best.is_null()) {
    page.AddNote("No design passed validation: there is no best design (see the finalists and "
                 "the rejection reasons below).");
  } else {
    std::ostringstream s;
    s << "Best design: primer sites " << Sites(best["design"]) << "; geometry "
      << Geometry(best["design"], names) << ". W = " << Num(At(best, "objective_j")) << " J; "
      << "the nominal geometry at the same sites: " << Num(At(best, "nominal_objective_j"))
      << " J; the paper's sites (" << Sites(paper.value("screening", json::object()).value(
                                          "design", json::object()))
      << ") at the nominal geometry: " << Num(At(best, "paper_objective_j")) << " J";
    if (best.contains("paper_over_best")) {
      s << ", so the best design needs " << Num(At(best, "paper_over_best"))
        << " times less work per correction than the paper's sites";
    }
    s << ".";
    page.AddParagraph(s.str());
  }

  // Linkage drawings and gait.
  const json& pictures = summary.value("pictures", json::object());
  {
    const std::string nominal = DrawingSvg(pictures.value("paper", json()));
    const std::string best_svg = DrawingSvg(pictures.value("best", json()));
    if (!nominal.empty() && !best_svg.empty()) {
      page.AddSvgFigure(SideBySide(nominal, best_svg),
                        "Left: the nominal Aerobat linkage with the paper's primer sites. Right: "
                        "the best design with its primer sites. Both at the reference crank "
                        "angle, in the linkage plane (mm).");
    } else if (!nominal.empty()) {
      page.AddSvgFigure(nominal, "The nominal Aerobat linkage with the paper's primer sites.");
    }
    Plot gait;
    gait.title = "Gait: nominal and best design";
    gait.x_label = "crank angle (deg)";
    gait.y_label = "joint angle (deg)";
    for (const char* which : {"nominal", "best"}) {
      const json& p = pictures.value(which, json());
      if (!p.is_object() || !p.contains("gait")) continue;
      std::vector<double> x, s5, s6;
      for (const json& v : p["gait"]["crank_deg"]) x.push_back(D(v));
      for (const json& v : p["gait"]["shoulder_deg"]) s5.push_back(D(v));
      for (const json& v : p["gait"]["distal_deg"]) s6.push_back(D(v));
      if (x.empty() || s5.size() != x.size() || s6.size() != x.size()) continue;
      gait.series.push_back({std::string("shoulder, ") + which, x, s5});
      gait.series.push_back({std::string("distal, ") + which, x, s6});
    }
    if (!gait.series.empty()) page.AddPlot(gait, "Shoulder (theta5) and distal (theta6) angles "
                                                 "over one crank cycle.");
  }

  // Figures of merit.
  page.AddSection("Figures of merit (screening)");
  {
    Table t;
    t.header = {"design", "sites", "W (J)", "authority (N*m/mm)", "peak force (N)",
                "gait deviation (deg)", "min transmission (deg)", "lift (N)", "thrust (N)"};
    auto row = [&](const std::string& label, const std::string& sites, const json& r) {
      if (!r.is_object()) return;
      const json& f = r.value("figures", json::object());
      t.rows.push_back({label, sites, Num(At(r, "objective")), Num(At(f, "authority_nm_per_mm")),
                        Num(At(f, "peak_force_n")), Num(At(f, "gait_deviation_deg")),
                        Num(At(r, "min_transmission_deg")), Num(At(r, "lift_n")),
                        Num(At(r, "thrust_n"))});
    };
    if (paper.contains("screening")) {
      row("paper's sites, nominal geometry", Sites(paper["screening"]["design"]),
          paper["screening"]["result"]);
    }
    if (!best.is_null()) {
      row("nominal geometry, best's sites", Sites(best["design"]), best["nominal_at_same_sites"]);
      if (best.contains("screening")) row("best design", Sites(best["design"]), best["screening"]["result"]);
    }
    if (!t.rows.empty()) page.AddTable(t);
  }

  // Closed loop.
  page.AddSection("Closed-loop validation");
  page.AddParagraph("Each finalist's own plant flies the study's scenarios with the controller "
                    "(validation.controller), from the plant's initial condition or its trimmed "
                    "orbit, after the body-rate kick; its primers (and the paper's sites', "
                    "flown alike) move at the screened actuator class's speed limit "
                    "(screening.actuator). Settle cycles: wingbeats until the roll "
                    "rate (and the attitude) stay within the bands; -1 never. Primer work and "
                    "peak primer force come from the plant's joint loads, not the screening. "
                    "Each flight's time series, decimated, is stored in its record in "
                    "evaluations.jsonl (result.scenarios[].series) and plotted below.");
  if (study.contains("validation") &&
      study["validation"].value("controller", std::string()) == "pd") {
    page.AddNote("These flights used the PD baseline, which stops the roll rate but neither "
                 "restores the bank nor holds pitch: passing them does not show that a design "
                 "holds its attitude. Fly the finalists with validation.controller: mpc (the "
                 "collocation MPC, on the roll gimbal and in free flight from the trim) before "
                 "building one; a long-stroke site may need more wingbeats than the actuator's "
                 "speed allows (requirement.max_correction_wingbeats).");
  }
  {
    Table t;
    t.header = {"design", "scenario", "status", "roll-rate settle (cycles)",
                "attitude settle (cycles)", "peak attitude error (deg)", "primer work (J)",
                "peak primer force (N)", "reason"};
    if (paper.contains("validation")) ValidationRows("paper's sites", paper["validation"], &t);
    const json& finalists = summary.value("finalists", json::array());
    for (const json& f : finalists) {
      const int rank = f.value("rank", -1);
      const bool is_best = rank == summary.value("best_finalist", -2);
      ValidationRows("finalist " + std::to_string(rank + 1) + (is_best ? " (best)" : "") + ": " +
                         Sites(f["validation"]["design"]),
                     f["validation"], &t);
    }
    if (t.rows.empty()) {
      page.AddNote("No design was validated (validation.top_k = 0 or no feasible design).");
    } else {
      page.AddTable(t);
    }
  }

  // How to fly the best design's validation again.
  if (study.contains("validation") && summary.value("best_finalist", -1) >= 0) {
    std::map<std::string, double> durations;
    const json& finalists = summary.value("finalists", json::array());
    const int best = summary.value("best_finalist", -1);
    if (best < static_cast<int>(finalists.size())) {
      for (const json& s : finalists[best]["validation"]["result"].value("scenarios",
                                                                          json::array())) {
        if (s.contains("duration_s") && s["duration_s"].is_number()) {
          durations[s.value("name", "")] = s["duration_s"].get<double>();
        }
      }
    }
    std::string text;
    std::vector<std::string> caveats;
    for (const ValidationCommand& c : ValidationCommands(study["validation"], durations,
                                                         "best_plant.yaml")) {
      text += c.command + "\n";
      for (const std::string& v : c.caveats) {
        if (std::find(caveats.begin(), caveats.end(), v) == caveats.end()) caveats.push_back(v);
      }
    }
    page.AddParagraph("To fly the best design's validation again, from this directory (each "
                      "flight's trajectory, summary and report go to ../fly_<scenario>/, "
                      "beside it):");
    page.AddPreformatted(text);
    for (const std::string& v : caveats) page.AddNote("Not the same flight: " + v + ".");
  }

  ClosedLoopResponses(summary, records, &page);

  // Pareto front.
  page.AddSection("Pareto front (feasible screening evaluations)");
  {
    const json& pareto = summary.value("pareto", json::array());
    Plot p;
    p.title = "Pareto front: work per correction against authority";
    p.x_label = "authority (N*m/mm)";
    p.y_label = "work per correction W (J)";
    Series front{"non-dominated", {}, {}, SeriesStyle::kPoints};
    Series all{"feasible evaluations", {}, {}, SeriesStyle::kPoints};
    for (const study::EvaluationRecord& r : records) {
      if (r.kind != study::RecordKind::kScreening || r.status != "ok") continue;
      if (!r.result.value("feasible", false)) continue;
      all.x.push_back(At(r.result.value("figures", json::object()), "authority_nm_per_mm"));
      all.y.push_back(At(r.result, "objective"));
    }
    Table t;
    t.header = {"task", "index", "sites", "W (J)", "authority (N*m/mm)", "peak force (N)",
                "gait deviation (deg)", "also reached by (task:index)"};
    const std::vector<ParetoRow> rows = FoldParetoRepeats(pareto);
    int folded = 0;
    for (const ParetoRow& row : rows) {
      const json& e = row.entry;
      front.x.push_back(At(e, "authority_nm_per_mm"));
      front.y.push_back(At(e, "objective"));
      std::string sites;
      for (const json& n : e.value("site_names", json::array())) {
        if (!sites.empty()) sites += ", ";
        sites += n.get<std::string>();
      }
      std::string also;
      for (const json& r : row.repeats) {
        if (!also.empty()) also += ", ";
        also += std::to_string(r.value("task", -1)) + ":" + std::to_string(r.value("index", -1));
      }
      folded += static_cast<int>(row.repeats.size());
      t.rows.push_back({std::to_string(e.value("task", -1)), std::to_string(e.value("index", -1)),
                        sites, Num(At(e, "objective")), Num(At(e, "authority_nm_per_mm")),
                        Num(At(e, "peak_force_n")), Num(At(e, "gait_deviation_deg")),
                        also.empty() ? "-" : also});
    }
    if (!all.x.empty()) {
      p.series = {all, front};
      page.AddPlot(p, "Minimize W, maximize authority, minimize peak force and gait deviation; "
                      "the non-dominated set over all four is listed below.");
      if (folded > 0) {
        page.AddNote(::primer::internal::Concatenate(
            pareto.size(), " non-dominated evaluations, ", rows.size(),
            " distinct design points: ", folded,
            " evaluations at the same sites agree with a row above to ", kParetoRepeatTolerance,
            " (relative) in all four figures (optimizer starts that converged to the same "
            "optimum) and are listed in its last column."));
      }
      page.AddTable(t);
    } else {
      page.AddNote("No feasible evaluation: no Pareto front.");
    }
  }

  // Convergence.
  page.AddSection("Convergence history");
  {
    Plot p;
    p.title = "Best feasible W so far, per optimizer task";
    p.x_label = "evaluation index";
    p.y_label = "best feasible W (J)";
    std::map<int, std::string> labels;
    for (const json& task : summary.value("tasks", json::array())) {
      std::string sites;
      for (const json& n : task["description"].value("site_names", json::array())) {
        if (!sites.empty()) sites += '+';
        sites += n.get<std::string>();
      }
      labels[task.value("id", -1)] =
          sites + " start " + std::to_string(task["description"].value("start", 0));
    }
    constexpr std::size_t kMaxLines = 24;
    ConvergenceLines c = BestSoFarByTask(records, labels, kMaxLines);
    p.series = std::move(c.lines);
    if (!p.series.empty()) {
      std::string caption =
          "Each line is one optimizer task (site choice x start) that reached a feasible "
          "design; it starts at its first feasible evaluation.";
      if (c.tasks_feasible > static_cast<int>(kMaxLines)) {
        caption += " The " + std::to_string(kMaxLines) + " with the lowest W of " +
                   std::to_string(c.tasks_feasible) + " are drawn.";
      }
      if (c.tasks_feasible < c.tasks) {
        caption += " " + std::to_string(c.tasks - c.tasks_feasible) + " of " +
                   std::to_string(c.tasks) +
                   " tasks found no feasible design (not drawn; the table below lists every task).";
      }
      page.AddPlot(p, caption);
    } else if (c.tasks > 0) {
      page.AddNote("No optimizer task reached a feasible design: no convergence line to draw.");
    }
    Table t;
    t.header = {"task", "sites", "start", "termination", "NLopt", "evaluations"};
    for (const json& task : summary.value("tasks", json::array())) {
      const json& run = task.value("run", json::object());
      t.rows.push_back({std::to_string(task.value("id", -1)), labels[task.value("id", -1)],
                        std::to_string(task["description"].value("start", 0)),
                        run.value("termination", "-"), run.value("backend_status", "-"),
                        std::to_string(task.value("history", json::array()).size())});
    }
    if (!t.rows.empty()) page.AddTable(t);
  }

  // Finalists and rejections.
  page.AddSection("Finalists and rejections");
  {
    Table t;
    t.header = {"rank", "sites", "geometry", "W (J)", "validation", "reason"};
    for (const json& f : summary.value("finalists", json::array())) {
      const json& v = f["validation"];
      const json& sc = f.value("screening", json::object());
      t.rows.push_back({std::to_string(f.value("rank", -1) + 1), Sites(v["design"]),
                        Geometry(v["design"], names),
                        Num(At(sc.value("result", json::object()), "objective")),
                        v["result"].value("passed", false) ? "passed" : "failed: " + v.value("status", "?"),
                        v.value("reason", "")});
    }
    if (!t.rows.empty()) page.AddTable(t);
    Table r;
    r.header = {"reason", "evaluations"};
    for (const json& e : summary.value("rejections", json::array())) {
      r.rows.push_back({e.value("reason", ""), std::to_string(e.value("count", 0))});
    }
    if (r.rows.empty()) {
      page.AddParagraph("No evaluation was rejected.");
    } else {
      r.caption = "Screening evaluations that failed (status: reason) or were infeasible (the "
                  "constraints they violated).";
      page.AddTable(r);
    }
  }

  page.AddSection("The study in effect");
  page.AddPreformatted(study.dump(2));
  return page;
}

std::string RenderStudyReport(const json& summary,
                              const std::vector<study::EvaluationRecord>& records,
                              const std::string& directory) {
  HtmlReportOptions options;
  options.plot.work_directory = directory;
  return StudyHtmlReport(summary, records).Render(options, nullptr);
}

std::string StudyBriefReport(const json& summary) {
  std::ostringstream s;
  const json& counts = summary.value("counts", json::object());
  s << "study '" << summary["study"].value("name", "?") << "': " << counts.value("evaluations", 0)
    << " evaluations (" << counts.value("failed", 0) << " failed, " << counts.value("feasible", 0)
    << " feasible), " << Count(counts.value("finalists", 0), "finalist") << " validated\n";
  const json& best = summary.value("best", json());
  if (best.is_null()) {
    s << "no design passed validation\n";
    return s.str();
  }
  s << "best design: sites " << Sites(best["design"]) << ", "
    << Geometry(best["design"], summary.value("geometry_names", json::array())) << "\n"
    << "  work per correction " << Num(At(best, "objective_j")) << " J (nominal geometry "
    << Num(At(best, "nominal_objective_j")) << " J, paper's sites "
    << Num(At(best, "paper_objective_j")) << " J";
  if (best.contains("paper_over_best")) s << ": " << Num(At(best, "paper_over_best")) << "x less";
  s << ")\n";
  // Its flights, each against the paper's sites' flight of the same scenario.
  const json& finalists = summary.value("finalists", json::array());
  const int rank = summary.value("best_finalist", -1);
  if (rank < 0 || rank >= static_cast<int>(finalists.size())) return s.str();
  const json& validation = finalists[rank]["validation"]["result"];
  const json& paper = summary.value("paper", json::object());
  const json no_flights = json::array();
  const json& paper_flights =
      paper.contains("validation") && paper["validation"].is_object()
          ? paper["validation"].value("result", json::object()).value("scenarios", no_flights)
          : no_flights;
  s << "  flown with the " << validation.value("controller", "?")
    << " (attitude settle in wingbeats, peak attitude error):\n";
  for (const json& f : validation.value("scenarios", json::array())) {
    const std::string name = f.value("name", "?");
    s << "    " << name << ": " << Num(At(f, "attitude_settle_cycles")) << ", "
      << Num(At(f, "peak_attitude_error_deg")) << " deg";
    for (const json& q : paper_flights) {
      if (q.value("name", "") != name) continue;
      s << " (paper's sites: " << Num(At(q, "attitude_settle_cycles")) << ", "
        << Num(At(q, "peak_attitude_error_deg")) << " deg)";
    }
    s << "\n";
  }
  return s.str();
}

}  // namespace primer::report
