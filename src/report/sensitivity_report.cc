#include "report/sensitivity_report.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <utility>

#include "common/termination.h"
#include "common/units.h"

namespace primer::report {
namespace {

using sensitivity::kLift;
using sensitivity::kPitch;
using sensitivity::kRoll;
using sensitivity::kSideForce;
using sensitivity::kThrust;
using sensitivity::kYaw;
using sensitivity::PaperSiteNames;
using sensitivity::SensitivityModel;
using sensitivity::SensitivityOptions;
using sensitivity::SensitivityResult;
using sensitivity::SensitivitySummary;
using sensitivity::SiteSensitivity;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Sites shown with their own plots (gait change, load, wingtip paths).
constexpr int kTopSites = 3;
// Bars in the ranking chart.
constexpr int kChartSites = 16;

std::string Num(double v) { return FormatNumber(v, 4); }

bool IsPaperSite(const std::string& name) {
  const auto& paper = PaperSiteNames();
  return std::find(paper.begin(), paper.end(), name) != paper.end();
}

// The definitions as implemented (sensitivity/sensitivity.h), in words, for JSON and HTML.
std::vector<std::pair<std::string, std::string>> Definitions(const SensitivityOptions& o) {
  std::ostringstream power;
  power << "Actuation power P_k = mean over the cycle of |F_k(phi)| * v_ref, in W; v_ref = the "
           "site's full stroke (its primer range max - min, or "
        << MetresToMillimetres(o.default_stroke_m) << " mm / "
        << RadiansToDegrees(o.default_stroke_rad)
        << " deg for a parameter without a range) in one control period of "
        << o.control_period_s * 1e3 << " ms.";
  std::ostringstream linear;
  linear << "Linear range: the largest stroke s (mm, at most the full stroke) for which the "
            "change of the cycle-mean roll moment at both p_k + s and p_k - s, with the wing "
            "re-solved, stays within "
         << o.linear_range_tolerance * 100
         << " % of its linear prediction +-s * dMx/dp_k (doubling from stroke/64, then "
         << o.linear_range_bisections
         << " bisections; a linkage that cannot close is outside the range). Undefined for a "
            "site with no roll sensitivity.";
  return {
      {"primer_site",
       "Primer site: one named parameter of the wing linkage (a length in mm or an angle in "
       "deg) that a primer changes, on one wing (left or right; the right wing is the mirror "
       "image)."},
      {"gait",
       "Gait: the wing joint angles, shoulder theta5 and distal theta6 (absolute, in the "
       "linkage plane, positive raises the wing), over one crank cycle."},
      {"gait_sensitivity",
       "Gait sensitivity J_k(phi) = d(theta5, theta6)(phi)/dp_k, from the linkage's analytic "
       "derivatives. gait_rms_rad_per_mm = sqrt(mean over the cycle of |J_k|^2) with |J_k|^2 "
       "= (dtheta5/dp)^2 + (dtheta6/dp)^2, in rad per mm."},
      {"tip_path",
       "Wingtip path change: the tip is the elbow plus the tip length along the radius, tip "
       "length held; tip_path_rms_mm_per_mm = RMS over the cycle of |d tip/dp_k|, in mm per "
       "mm."},
      {"wrench",
       "Cycle-mean aerodynamic wrench: the mean over the cycle of the sum over both wings' "
       "strips of the quasi-steady strip forces. lift = world-vertical force (up), thrust = "
       "force along the flight direction, side force = force toward the left wing, in N; "
       "roll, pitch, yaw moment about the body centre of mass in body axes (x forward, y left, "
       "z up), in N*m: positive roll raises the left wing, positive pitch moment is "
       "nose-down, positive yaw is nose-left. The *_per_mm values are its derivative per mm "
       "of the site, by the exact chain rule through the joint angles and rates (checked "
       "against finite differences in the tests)."},
      {"joint_loads",
       "Joint loads Q(phi) = (Q5, Q6): the generalized forces on the wing's joint coordinates "
       "theta5, theta6 of the aerodynamic strip forces, gravity and the segments' inertia "
       "(d'Alembert), with the body held at the reference condition and the crank held by "
       "its motor at constant speed; joint damping not included. N*m."},
      {"primer_load",
       "Primer load F_k(phi) = -J_k(phi)^T Q(phi): the force the primer must exert along "
       "increasing p_k to hold the wing, by virtual work; load_rms_n = its RMS over the "
       "cycle, in N."},
      {"actuation_power", power.str()},
      {"score_roll",
       "score_roll_per_w = |d(cycle-mean roll moment)/dp_k| / P_k: control authority per "
       "actuation power, in N*m per mm per W (numerator roll_moment_per_mm, denominator "
       "power_w)."},
      {"score_gait",
       "score_gait_per_w = gait_rms_rad_per_mm / P_k, in rad per mm per W (the kinematic "
       "variant). A site that moves nothing has P_k = 0 and scores 0."},
      {"linear_range", linear.str()},
      {"angle_sites",
       "Angle parameters (e.g. alpha3) are per degree wherever a field says per mm, their "
       "load is a torque in N*m and their reference speed is in rad/s."},
      {"plant_geometry",
       "Sites marked changes_plant_geometry (P5x, P5y, L3a, L3c, alpha3, L7a) also move "
       "segment geometry that the plant holds fixed; here they act only through the gait."},
  };
}

nlohmann::json Nullable(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

const SiteSensitivity* FindSite(const SensitivityResult& r, const std::string& name,
                                sensitivity::Side side) {
  for (const SiteSensitivity& s : r.sites) {
    if (s.name == name && s.site.side == side) return &s;
  }
  return nullptr;
}

// Crank phase (deg) from the cycle start, for plots.
std::vector<double> PhaseDeg(const SensitivityResult& r) {
  std::vector<double> x(r.crank_angle.size());
  for (int i = 0; i < r.crank_angle.size(); ++i) {
    x[i] = RadiansToDegrees(r.crank_angle[i]);
  }
  return x;
}

std::vector<double> ToStd(const VectorX& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

std::string SiteLabel(const SiteSensitivity& s) {
  return s.name + " (" + std::string(sensitivity::ToString(s.site.side)) + ")";
}

}  // namespace

std::vector<int> SitesByRank(const SensitivityResult& result) {
  std::vector<int> order(result.sites.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return result.sites[a].rank_roll < result.sites[b].rank_roll;
  });
  return order;
}

nlohmann::json SensitivityJson(const SensitivityModel& model, const SensitivityResult& result,
                               const SensitivitySummary& summary,
                               const SensitivityOptions& options, const SensitivityRunInfo& info) {
  using nlohmann::json;
  json sites = json::array();
  for (int k : SitesByRank(result)) {
    const SiteSensitivity& s = result.sites[k];
    sites.push_back({
        {"site", s.name},
        {"side", std::string(sensitivity::ToString(s.site.side))},
        {"unit", s.unit},
        {"gait_rms_rad_per_mm", s.gait_rms_rad_per_unit},
        {"tip_path_rms_mm_per_mm", s.tip_path_rms_mm_per_unit},
        {"lift_per_mm", s.wrench_per_unit[kLift]},
        {"thrust_per_mm", s.wrench_per_unit[kThrust]},
        {"side_force_per_mm", s.wrench_per_unit[kSideForce]},
        {"roll_moment_per_mm", s.wrench_per_unit[kRoll]},
        {"pitch_moment_per_mm", s.wrench_per_unit[kPitch]},
        {"yaw_moment_per_mm", s.wrench_per_unit[kYaw]},
        {"load_rms_n", s.load_rms},
        {"power_w", s.power_w},
        {"score_roll_per_w", s.score_roll_per_w},
        {"score_gait_per_w", s.score_gait_per_w},
        {"linear_range_mm", s.linear_range < 0 ? json(nullptr) : Nullable(s.linear_range)},
        {"rank", s.rank_roll},
        {"rank_gait", s.rank_gait},
        {"stroke_mm", s.stroke},
        {"has_primer_range", s.has_range},
        {"v_ref_per_s", s.v_ref},
        {"changes_plant_geometry", s.changes_plant_geometry},
        {"paper_site", IsPaperSite(s.name)},
    });
  }
  const sensitivity::ReferenceCondition& ref = model.reference();
  const aero::AeroOptions& ao = model.plant().aero().options();
  json j;
  j["sites"] = std::move(sites);
  j["status"] = std::string(ToString(summary.termination));
  j["message"] = summary.message;
  j["reference_condition"] = {
      {"forward_speed_mps", ref.forward_speed_mps},
      {"pitch_deg", RadiansToDegrees(ref.pitch_rad)},
      {"roll_deg", 0.0},
      {"yaw_deg", 0.0},
      {"body_rates_radps", {0.0, 0.0, 0.0}},
      {"frequency_hz", ref.frequency_hz},
      {"start_crank_deg", RadiansToDegrees(ref.start_crank_rad)},
      {"held",
       "body held at this velocity and attitude over one cycle (no body motion); crank held "
       "by its motor at constant speed 2*pi*f; both wings at nominal except the site's"},
      {"aerodynamics",
       "quasi-steady blade elements on every strip (no unsteady Wagner/lifting-line states)"},
      {"quasi_steady_model", std::string(aero::ToString(ao.quasi_steady_model))},
      {"air_density_kgpm3", ao.air_density_kgpm3},
      {"samples_per_cycle", options.num_samples},
  };
  j["nominal_wrench"] = {
      {"lift_n", result.nominal_wrench[kLift]},
      {"thrust_n", result.nominal_wrench[kThrust]},
      {"side_force_n", result.nominal_wrench[kSideForce]},
      {"roll_moment_nm", result.nominal_wrench[kRoll]},
      {"pitch_moment_nm", result.nominal_wrench[kPitch]},
      {"yaw_moment_nm", result.nominal_wrench[kYaw]},
      {"weight_n", model.plant().total_mass_kg() * model.plant().parameters().gravity_mps2},
  };
  j["units"] = {
      {"gait_rms_rad_per_mm", "rad per mm of stroke (per deg for unit deg)"},
      {"tip_path_rms_mm_per_mm", "mm per mm"},
      {"lift_per_mm", "N per mm"},
      {"thrust_per_mm", "N per mm"},
      {"side_force_per_mm", "N per mm"},
      {"roll_moment_per_mm", "N*m per mm"},
      {"pitch_moment_per_mm", "N*m per mm"},
      {"yaw_moment_per_mm", "N*m per mm"},
      {"load_rms_n", "N (N*m for unit deg)"},
      {"power_w", "W"},
      {"score_roll_per_w", "N*m per mm per W"},
      {"score_gait_per_w", "rad per mm per W"},
      {"linear_range_mm", "mm"},
      {"stroke_mm", "mm"},
      {"v_ref_per_s", "m/s (rad/s for unit deg)"},
  };
  json defs = json::object();
  for (const auto& [key, text] : Definitions(options)) defs[key] = text;
  j["definitions"] = std::move(defs);
  j["options"] = {
      {"num_samples", options.num_samples},
      {"control_period_s", options.control_period_s},
      {"default_stroke_mm", MetresToMillimetres(options.default_stroke_m)},
      {"default_stroke_deg", RadiansToDegrees(options.default_stroke_rad)},
      {"linear_range", options.linear_range},
      {"linear_range_tolerance", options.linear_range_tolerance},
      {"linear_range_bisections", options.linear_range_bisections},
  };
  j["run"] = {{"plant", info.plant_source},
              {"mechanism", info.mechanism_source.empty() ? "(the plant's)" : info.mechanism_source},
              {"sites", info.sites},
              {"side", info.side},
              {"total_time_s", summary.total_time_s}};
  return j;
}

std::string SensitivityCsv(const SensitivityResult& result) {
  std::ostringstream out;
  out << "site,side,unit,gait_rms_rad_per_mm,tip_path_rms_mm_per_mm,lift_per_mm,thrust_per_mm,"
         "side_force_per_mm,roll_moment_per_mm,pitch_moment_per_mm,yaw_moment_per_mm,"
         "load_rms_n,power_w,score_roll_per_w,score_gait_per_w,linear_range_mm,rank,rank_gait,"
         "stroke_mm,has_primer_range,v_ref_per_s,changes_plant_geometry,paper_site\n";
  auto num = [](double v) { return FormatNumber(v, 10); };
  for (int k : SitesByRank(result)) {
    const SiteSensitivity& s = result.sites[k];
    out << s.name << ',' << sensitivity::ToString(s.site.side) << ',' << s.unit << ','
        << num(s.gait_rms_rad_per_unit) << ',' << num(s.tip_path_rms_mm_per_unit);
    for (int c = 0; c < 6; ++c) out << ',' << num(s.wrench_per_unit[c]);
    out << ',' << num(s.load_rms) << ',' << num(s.power_w) << ',' << num(s.score_roll_per_w)
        << ',' << num(s.score_gait_per_w) << ','
        << (std::isfinite(s.linear_range) && s.linear_range >= 0 ? num(s.linear_range) : "")
        << ',' << s.rank_roll << ',' << s.rank_gait << ',' << num(s.stroke) << ','
        << (s.has_range ? "true" : "false") << ',' << num(s.v_ref) << ','
        << (s.changes_plant_geometry ? "true" : "false") << ','
        << (IsPaperSite(s.name) ? "true" : "false") << '\n';
  }
  return out.str();
}

HtmlReport SensitivityHtmlReport(const SensitivityModel& model, const SensitivityResult& result,
                                 const SensitivitySummary& summary,
                                 const SensitivityOptions& options,
                                 const SensitivityRunInfo& info) {
  HtmlReport page("Primer sites: sensitivity, load, power and ranking");
  const sensitivity::ReferenceCondition& ref = model.reference();
  page.AddMetadata("plant", info.plant_source);
  page.AddMetadata("mechanism", info.mechanism_source.empty()
                                    ? model.linkage().mechanism().name + " (the plant's)"
                                    : info.mechanism_source);
  page.AddMetadata("sites", info.sites);
  page.AddMetadata("side", info.side);
  page.AddMetadata("status", summary.BriefReport());

  const std::vector<int> order = SitesByRank(result);
  const int n_sites = static_cast<int>(order.size());

  page.AddSection("What this report shows");
  page.AddParagraph(
      "Which lengths of the wing linkage, when shifted by a small primer, change the gait and "
      "the steering forces the most for the least actuation power. Every parameter of the "
      "mechanism is a candidate site; each is screened on its own, with the other wing and "
      "every other parameter at nominal. Definitions, exactly as computed:");
  for (const auto& [key, text] : Definitions(options)) page.AddParagraph(text);

  page.AddSection("Reference condition");
  {
    std::ostringstream s;
    s << "The body is held at the plant file's flight condition for one crank cycle: forward "
         "speed "
      << Num(ref.forward_speed_mps) << " m/s, pitch " << Num(RadiansToDegrees(ref.pitch_rad))
      << " deg nose-up, no roll, yaw or body rotation, air at rest. The crank turns at "
      << Num(ref.frequency_hz) << " Hz, held at constant speed by its motor, from "
      << Num(RadiansToDegrees(ref.start_crank_rad)) << " deg; the cycle is sampled at "
      << options.num_samples
      << " crank angles. Aerodynamics: quasi-steady blade elements on every strip ("
      << aero::ToString(model.plant().aero().options().quasi_steady_model)
      << " coefficients, air density " << Num(model.plant().aero().options().air_density_kgpm3)
      << " kg/m^3); the unsteady Wagner/lifting-line states of the plant are not used here.";
    page.AddParagraph(s.str());
    const double weight =
        model.plant().total_mass_kg() * model.plant().parameters().gravity_mps2;
    std::ostringstream w;
    w << "Nominal cycle-mean wrench (both wings): lift " << Num(result.nominal_wrench[kLift])
      << " N (weight " << Num(weight) << " N), thrust " << Num(result.nominal_wrench[kThrust])
      << " N, pitch moment " << Num(result.nominal_wrench[kPitch])
      << " N*m; side force, roll and yaw moment are zero by symmetry ("
      << Num(result.nominal_wrench[kRoll]) << " N*m roll).";
    page.AddParagraph(w.str());
  }

  page.AddSection("Ranking");
  page.AddParagraph(
      "Sites ordered by score_roll_per_w (rank), with the numerator (roll moment per mm) and "
      "the denominator (actuation power) shown separately, and the kinematic score and its "
      "rank. Paper sites are marked with *.");
  {
    Table t;
    t.header = {"rank", "site", "side", "roll moment (N*m/mm)", "power (W)",
                "score roll (N*m/mm/W)", "gait RMS (rad/mm)", "score gait (rad/mm/W)",
                "rank gait", "load RMS (N)", "tip path (mm/mm)", "lift (N/mm)",
                "thrust (N/mm)", "yaw (N*m/mm)", "linear range (mm)", "stroke (mm)"};
    for (int k : order) {
      const SiteSensitivity& s = result.sites[k];
      t.rows.push_back({std::to_string(s.rank_roll),
                        s.name + (IsPaperSite(s.name) ? " *" : "") +
                            (s.unit == "deg" ? " [per deg]" : ""),
                        std::string(sensitivity::ToString(s.site.side)),
                        Num(s.wrench_per_unit[kRoll]), Num(s.power_w), Num(s.score_roll_per_w),
                        Num(s.gait_rms_rad_per_unit), Num(s.score_gait_per_w),
                        std::to_string(s.rank_gait), Num(s.load_rms),
                        Num(s.tip_path_rms_mm_per_unit), Num(s.wrench_per_unit[kLift]),
                        Num(s.wrench_per_unit[kThrust]), Num(s.wrench_per_unit[kYaw]),
                        std::isfinite(s.linear_range) && s.linear_range >= 0
                            ? Num(s.linear_range)
                            : "-",
                        Num(s.stroke)});
    }
    page.AddTable(std::move(t));
    // Bars: one vertical segment per site at x = rank, both scores relative to their best.
    double best_roll = 0.0, best_gait = 0.0;
    for (const SiteSensitivity& s : result.sites) {
      best_roll = std::max(best_roll, s.score_roll_per_w);
      best_gait = std::max(best_gait, s.score_gait_per_w);
    }
    Plot chart;
    chart.title = "Scores of the top sites (relative to the best site)";
    chart.x_label = "rank by roll score (site names in the table above)";
    chart.y_label = "score / best score (-)";
    Series roll{"roll score (N*m/mm/W)", {}, {}, SeriesStyle::kLines, 6.0};
    Series gait{"gait score (rad/mm/W)", {}, {}, SeriesStyle::kLines, 6.0};
    for (int i = 0; i < std::min(kChartSites, n_sites); ++i) {
      const SiteSensitivity& s = result.sites[order[i]];
      const double x = s.rank_roll;
      for (auto [series, value, dx] :
           {std::tuple{&roll, best_roll > 0 ? s.score_roll_per_w / best_roll : 0.0, -0.15},
            std::tuple{&gait, best_gait > 0 ? s.score_gait_per_w / best_gait : 0.0, 0.15}}) {
        series->x.insert(series->x.end(), {x + dx, x + dx, kNaN});
        series->y.insert(series->y.end(), {0.0, value, kNaN});
      }
    }
    chart.series = {roll, gait};
    chart.x_range = std::pair{0.0, std::min(kChartSites, n_sites) + 1.0};
    chart.y_range = std::pair{0.0, 1.05};
    std::string names;
    for (int i = 0; i < std::min(kChartSites, n_sites); ++i) {
      names += (i ? ", " : "") + std::to_string(i + 1) + " " + SiteLabel(result.sites[order[i]]);
    }
    page.AddPlot(std::move(chart), "Bars by rank: " + names + ".");
  }

  // Top sites (that move the wing) by roll score.
  std::vector<int> top;
  for (int k : order) {
    if (static_cast<int>(top.size()) < kTopSites && result.sites[k].power_w > 0) top.push_back(k);
  }
  const std::vector<double> phase = PhaseDeg(result);
  if (!top.empty() && result.sites[top[0]].d_shoulder.size() == result.crank_angle.size()) {
    page.AddSection("The top sites over the cycle");
    Plot gait;
    gait.title = "Gait change per mm of stroke";
    gait.x_label = "crank angle (deg)";
    gait.y_label = "d theta / dp (deg per mm)";
    Plot load;
    load.title = "Primer load over the cycle";
    load.x_label = "crank angle (deg)";
    load.y_label = "F_k (N)";
    for (int k : top) {
      const SiteSensitivity& s = result.sites[k];
      gait.series.push_back({SiteLabel(s) + " shoulder theta5", phase,
                             ToStd(s.d_shoulder * RadiansToDegrees(1.0))});
      gait.series.push_back({SiteLabel(s) + " distal theta6", phase,
                             ToStd(s.d_distal * RadiansToDegrees(1.0))});
      load.series.push_back({SiteLabel(s), phase, ToStd(s.load)});
    }
    page.AddPlot(std::move(gait),
                 "How much each joint angle moves per mm of the site's stroke at each crank "
                 "angle (J_k, in degrees per mm).");
    page.AddPlot(std::move(load),
                 "The force the primer holds, F_k = -J_k^T Q (positive: pushing toward a "
                 "longer parameter).");
    for (int k : top) {
      const SiteSensitivity& s = result.sites[k];
      const linkage::Parameter& par = model.linkage().mechanism().parameters[s.site.parameter];
      const double nominal = par.value;
      double lo = nominal - 0.5 * s.stroke / s.per_si, hi = nominal + 0.5 * s.stroke / s.per_si;
      if (par.has_primer()) {
        lo = *par.primer_min;
        hi = *par.primer_max;
      }
      Plot tips;
      tips.title = "Wingtip path, " + SiteLabel(s);
      tips.x_label = "outboard (mm, linkage x)";
      tips.y_label = "up (mm, linkage y)";
      tips.equal_axes = true;
      std::vector<std::string> missing;
      for (auto [label, value] : {std::pair{"-stroke", lo}, std::pair{"nominal", nominal},
                                  std::pair{"+stroke", hi}}) {
        VectorX p = model.linkage().nominal_parameters();
        p[s.site.parameter] = value;
        Eigen::Matrix2Xd path;
        std::ostringstream name;
        name << label << " (" << s.name << " = " << Num(par.ToFileUnit(value)) << " " << s.unit
             << ")";
        if (!sensitivity::WingtipPath(model, p, options.num_samples, &path)) {
          missing.push_back(name.str());
          continue;
        }
        Series series{name.str(), {}, {}};
        for (int i = 0; i <= path.cols(); ++i) {  // closed loop
          series.x.push_back(MetresToMillimetres(path(0, i % path.cols())));
          series.y.push_back(MetresToMillimetres(path(1, i % path.cols())));
        }
        tips.series.push_back(std::move(series));
      }
      std::string caption = par.has_primer()
                                ? "At the ends of the primer range and at nominal."
                                : "At nominal and half the default stroke either side.";
      if (!missing.empty()) {
        caption += " The linkage cannot close over the whole cycle at:";
        for (const std::string& m : missing) caption += " " + m + ";";
      }
      page.AddPlot(std::move(tips), caption);
    }
  }

  // Site × crank-phase map of |J_k| for one side (the first screened).
  if (!order.empty() && result.sites[order[0]].d_shoulder.size() == result.crank_angle.size()) {
    const sensitivity::Side side = result.sites[order[0]].site.side;
    std::vector<int> rows;
    for (auto it = order.rbegin(); it != order.rend(); ++it) {  // best at the top
      const SiteSensitivity& s = result.sites[*it];
      if (s.site.side == side && s.gait_rms_rad_per_unit > 0) rows.push_back(*it);
    }
    if (!rows.empty() && phase.size() >= 2) {
      page.AddSection("Sensitivity map: site x crank phase");
      HeatMap map;
      map.x = phase;
      map.values.resize(static_cast<int>(rows.size()), static_cast<int>(phase.size()));
      for (std::size_t r = 0; r < rows.size(); ++r) {
        const SiteSensitivity& s = result.sites[rows[r]];
        map.y.push_back(static_cast<double>(r));
        map.y_tick_labels.push_back(s.name);
        for (std::size_t i = 0; i < phase.size(); ++i) {
          map.values(r, i) = std::hypot(s.d_shoulder[i], s.d_distal[i]);
        }
      }
      map.value_label = "|J_k| (rad per mm)";
      Plot plot;
      plot.title = "|d(theta5, theta6)/dp| over the cycle, " +
                   std::string(sensitivity::ToString(side)) + " wing";
      plot.x_label = "crank angle (deg)";
      plot.y_label = "site (best roll score at the top)";
      plot.heat_map = std::move(map);
      plot.height_px = std::max(420, 22 * static_cast<int>(rows.size()) + 120);
      page.AddPlot(std::move(plot),
                   "Where in the cycle each site moves the wing; sites that move nothing are "
                   "left out.");
    }
  }

  page.AddSection("Where the paper's sites stand, and why");
  page.AddParagraph(
      "The seed paper primes three lengths, which it calls L3a, L5a and L5b. In the group's "
      "code and in this mechanism the short humerus lever the paper calls L3a is L3b (L3a is "
      "the 50 mm humerus); L5a and L5b place rod 4's pin on the rocker (loop B).");
  const SiteSensitivity* best = order.empty() ? nullptr : &result.sites[order[0]];
  bool any = false;
  for (const std::string& name : PaperSiteNames()) {
    for (sensitivity::Side side : {sensitivity::Side::kLeft, sensitivity::Side::kRight}) {
      const SiteSensitivity* s = FindSite(result, name, side);
      if (s == nullptr) continue;
      any = true;
      const bool moves_shoulder = s->d_shoulder.size() > 0 && s->d_shoulder.cwiseAbs().maxCoeff() > 0;
      std::ostringstream t;
      t << SiteLabel(*s) << " ranks " << s->rank_roll << " of " << n_sites << " by roll score ("
        << s->rank_gait << " by gait score). ";
      if (s->d_shoulder.size() > 0) {
        t << (moves_shoulder
                  ? "It sits in loop A, which places the humerus, so it moves both the shoulder "
                    "theta5 and, through the elbow, the distal theta6. "
                  : "It sits after the humerus in the solve order (loops B and C), so it "
                    "leaves the shoulder theta5 exactly unchanged and moves only the distal "
                    "theta6 (the handwing fold). ");
      }
      t << "Roll authority " << Num(std::abs(s->wrench_per_unit[kRoll])) << " N*m per mm";
      if (best != nullptr && best != s && best->wrench_per_unit[kRoll] != 0) {
        t << " (" << Num(std::abs(s->wrench_per_unit[kRoll] / best->wrench_per_unit[kRoll]))
          << "x the top site " << best->name << ")";
      }
      if (s->d_roll.size() > 0) {
        const double rms = std::sqrt(s->d_roll.squaredNorm() / s->d_roll.size());
        const double mean = std::abs(s->wrench_per_unit[kRoll]);
        if (rms > 0) {
          t << "; within the cycle its roll moment changes by " << Num(rms)
            << " N*m per mm RMS, of which the cycle mean keeps " << Num(100.0 * mean / rms)
            << " %" << (mean < 0.1 * rms ? " (the up- and downstroke changes largely cancel)" : "");
        }
      }
      t << "; power " << Num(s->power_w) << " W";
      if (best != nullptr && best != s && best->power_w > 0) {
        t << " (" << Num(s->power_w / best->power_w) << "x " << best->name << "'s)";
      }
      t << ", from a load RMS of " << Num(s->load_rms) << " N and a reference speed of "
        << Num(s->v_ref) << " m/s (its " << Num(s->stroke) << " mm stroke in "
        << options.control_period_s * 1e3
        << " ms; power grows in proportion to the stroke). Gait RMS "
        << Num(s->gait_rms_rad_per_unit) << " rad per mm.";
      page.AddParagraph(t.str());
    }
  }
  if (!any) {
    page.AddNote("None of the paper's sites (L3b, L5a, L5b) was screened in this run.");
  }
  page.AddSection("Options in effect");
  std::ostringstream o;
  o << "num_samples = " << options.num_samples
    << "\ncontrol_period_s = " << options.control_period_s
    << "\ndefault_stroke_mm = " << MetresToMillimetres(options.default_stroke_m)
    << "\ndefault_stroke_deg = " << RadiansToDegrees(options.default_stroke_rad)
    << "\nlinear_range = " << (options.linear_range ? "true" : "false")
    << "\nlinear_range_tolerance = " << options.linear_range_tolerance
    << "\nlinear_range_bisections = " << options.linear_range_bisections << "\n"
    << summary.FullReport();
  page.AddPreformatted(o.str());
  return page;
}

}  // namespace primer::report
