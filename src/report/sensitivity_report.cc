#include "report/sensitivity_report.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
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
using sensitivity::SiteClass;
using sensitivity::SiteSensitivity;

// Top feasible sites shown with their own plots besides the paper's.
constexpr int kTopSites = 3;

std::string Num(double v) { return FormatNumber(v, 4); }

bool IsPaperSite(const std::string& name) {
  const auto& paper = PaperSiteNames();
  return std::find(paper.begin(), paper.end(), name) != paper.end();
}

// "st", "nd", "rd" or "th" after n.
const char* Ordinal(std::size_t n) {
  if (n % 100 >= 11 && n % 100 <= 13) return "th";
  return n % 10 == 1 ? "st" : n % 10 == 2 ? "nd" : n % 10 == 3 ? "rd" : "th";
}

bool Rankable(const SiteSensitivity& s) {
  return s.moves && s.site_class != SiteClass::kPlantGeometry &&
         s.site_class != SiteClass::kNotAJoint;
}

nlohmann::json Nullable(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

std::vector<double> ToStd(const VectorX& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

std::vector<double> PhaseDeg(const SensitivityResult& r) {
  std::vector<double> x(r.crank_angle.size());
  for (int i = 0; i < r.crank_angle.size(); ++i) x[i] = RadiansToDegrees(r.crank_angle[i]);
  return x;
}

// The definitions as implemented (sensitivity/sensitivity.h), in words, for JSON and HTML.
std::vector<std::pair<std::string, std::string>> Definitions(const SensitivityResult& r,
                                                             const SensitivityOptions& o) {
  std::ostringstream stroke;
  stroke << "Stroke needed s_k = M_req / A_k (mm): the left-right difference that gives M_req in "
            "the linear estimate. A correction is one wing's primer moving by s_k either way "
            "(the mirror wing's primer gives the opposite roll); the same work as two primers "
            "moving +-s_k/2. Stroke available: max(p_max - p0, p0 - p_min) of the primer range; for a "
            "length without a range, the "
         << o.actuator.name << "'s " << MetresToMillimetres(o.actuator.stroke_m)
         << " mm stroke (the re-solved cycles at p0 +- s_k check that the linkage closes).";
  std::ostringstream peak;
  peak << "Peak holding force F_hat_k (N): the Kreisselmeier-Steinhauser smooth maximum of "
          "|F_k| over the cycle samples at p0 and at the states a correction reaches, p0 + s_k "
          "and p0 - s_k where they lie within the primer range (both without a range; the wing "
          "re-solved): "
          "F_hat = (1/rho) ln sum_i (exp(rho F_i) + exp(-rho F_i)), rho = "
       << o.peak_sharpness
       << " / RMS(F). It bounds the sampled maximum from above (by at most RMS(F) ln(2N) / "
       << o.peak_sharpness << ") and converges to it as the sharpness grows; differentiable. "
          "A state outside the primer range is left out when the other is inside: that wing's "
          "primer then only moves the other way (the mirror wing's primer gives the opposite "
          "roll), so it never holds the load there. Where the linkage cannot close at a state "
          "reached, or the correction cycles are off, the cycle at p0 only.";
  std::ostringstream feasible;
  feasible << "Feasible site: s_k within its stroke available; the linkage closes over the cycle "
              "at the states reached; linearity lambda_k <= "
           << o.linearity_tolerance << "; F_hat_k <= the " << o.actuator.name
           << "'s rated force (" << o.actuator.rated_force_n << " N) and s_k within its "
           << MetresToMillimetres(o.actuator.stroke_m) << " mm stroke.";
  return {
      {"reference", "Reference condition: wind tunnel, body held (see below); quasi-steady "
                    "aerodynamics."},
      {"primer_site",
       "Primer site: one named parameter of the wing linkage (a length in mm or an angle in "
       "deg) that a primer changes, on one wing (the right wing is the mirror image)."},
      {"gait_sensitivity",
       "Gait sensitivity J_k(phi) = d(theta5, theta6)(phi)/dp_k, from the linkage's analytic "
       "derivatives; gait_rms_rad_per_mm = sqrt(mean over the cycle of |J_k|^2)."},
      {"wrench",
       "Cycle-mean aerodynamic wrench: mean over the cycle of the sum over both wings' strips of "
       "the quasi-steady strip forces; lift up, thrust forward, side force left (N); roll, pitch, "
       "yaw moment about the body centre of mass in body axes (N*m; positive roll raises the "
       "left wing)."},
      {"primer_load",
       "Primer load F_k(phi) = -J_k(phi)^T Q(phi) (N): the force the primer exerts along +p_k to "
       "hold the wing, by virtual work, Q the joint loads of the aerodynamic strip forces, "
       "gravity and the segments' inertia, body held, crank held by its motor."},
      {"requirement", "Requirement: " + r.requirement.formula + "."},
      {"authority",
       "Authority A_k = |d(cycle-mean roll moment)/dp_k| (N*m per mm of left-right difference): "
       "the derivative of the site's own wing's cycle-mean roll moment; the mirror wing moved "
       "the other way adds the same moment."},
      {"stroke_needed", stroke.str()},
      {"peak_force", peak.str()},
      {"work_per_correction",
       "Work per correction W_k = s_k * F_hat_k = M_req * F_hat_k / A_k (J): what sizes a primer "
       "that mostly holds a length and moves now and then. Independent of any stroke setting; "
       "lower is better. (The former mean|F| * stroke / 5 ms power, which assumed primer speeds "
       "far above any primer's rate limit, is gone.)"},
      {"stiffness_needed",
       "Stiffness needed k_k = dF_k / (eps * s_k) (N/mm): the primer stiffness that keeps the "
       "length change from the cyclic load swing dF_k (half the smooth peak-to-peak of F_k at "
       "p0) within eps = " +
           FormatNumber(o.stiffness_tolerance, 3) + " of the correction."},
      {"power",
       "Electrical power of the " + o.actuator.name +
           ": holding, P_hold = holding_power * (F_rms / F_rated)^2 (0 for a self-locking "
           "screw); moving at its own speed limit " +
           FormatNumber(MetresToMillimetres(o.actuator.max_speed_mps), 3) +
           " mm/s against F_hat, P_move = F_hat * v_max / efficiency + P_hold; correction time "
           "s_k / v_max."},
      {"linearity",
       "Linearity lambda_k = RMS over the states reached of (dMx(p0 +- s_k) -+ a s_k), divided "
       "by M_req, a the signed slope, the wing re-solved there: 0 for a linear site."},
      {"feasible", feasible.str()},
      {"site_classes",
       "Site classes, derived from the mechanism: plant geometry (P5x, P5y, L3a, L3c, alpha3, "
       "L7a: the plant holds them fixed), ground pivot (a ground point's coordinate), crank "
       "radius (the crank's points), rod length (a joint point of a two-joint link), pin slider "
       "(a joint point of a link with three or more joints), not a joint (e.g. Ltip)."},
      {"ranking",
       "Ranking: feasible length sites by W_k, lowest first. Sites that move nothing are "
       "dropped; plant-geometry sites and non-joints are reported apart, never ranked; angle "
       "sites are ranked in their own list (per degree; W_k in J), never against length sites."},
      {"large_signal",
       "Large signal: the cycle-mean wrench (both wings, the other at nominal) and F_hat at " +
           std::to_string(o.large_signal_points) +
           " values evenly over each site's range (its primer range, or p0 +- the default "
           "stroke), each a re-solved cycle."},
      {"closure_margin",
       "Closure margin c = ((r1+r2)^2 - d^2)(d^2 - (r1-r2)^2) / (4 r1^2 r2^2) of a dyad at a "
       "sample (d the distance of its known joints, r1, r2 its links): sin^2 of the "
       "transmission angle where it closes, negative where it cannot; the design's margin is "
       "the minimum over dyads and samples."},
  };
}

// Colour for W on a log scale over [lo, hi]: viridis-like, grey if not finite.
std::string Colour(double w, double lo, double hi) {
  if (!std::isfinite(w) || !(w > 0) || !(hi > 0)) return "#9a9a9a";
  static const int kStops[5][3] = {
      {68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  double t = hi > lo ? (std::log(w) - std::log(lo)) / (std::log(hi) - std::log(lo)) : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  // Low W (good) is yellow-green, high W dark.
  t = 1.0 - t;
  const double u = t * 4.0;
  const int i = std::min(3, static_cast<int>(u));
  const double f = u - i;
  char buf[8];
  int c[3];
  for (int k = 0; k < 3; ++k) {
    c[k] = static_cast<int>(std::lround(kStops[i][k] + f * (kStops[i + 1][k] - kStops[i][k])));
  }
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c[0], c[1], c[2]);
  return buf;
}

std::pair<double, double> WorkRange(const SensitivityResult& r) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (const SiteSensitivity& s : r.sites) {
    if (Rankable(s) && std::isfinite(s.work_j) && s.work_j > 0) {
      lo = std::min(lo, s.work_j);
      hi = std::max(hi, s.work_j);
    }
  }
  return {lo, hi};
}

std::string Attr(double v) { return FormatNumber(v, 5); }

// Horizontal log-scale bars, one per site, names on the left.
std::string BarChartSvg(const std::vector<std::pair<std::string, double>>& bars,
                        const std::vector<std::string>& colours, const std::string& unit) {
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (const auto& [n, v] : bars) {
    if (std::isfinite(v) && v > 0) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  if (!(hi > 0)) return {};
  const double l0 = std::floor(std::log10(lo)), l1 = std::ceil(std::log10(hi)) + (lo == hi ? 1 : 0);
  const int row = 18, left = 170, width = 520, top = 24;
  const int height = top + row * static_cast<int>(bars.size()) + 30;
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"bar-chart\" width=\"" << left + width + 90
    << "\" height=\"" << height << "\" font-family=\"sans-serif\" font-size=\"12\">";
  auto x_of = [&](double v) { return left + width * (std::log10(v) - l0) / (l1 - l0); };
  for (double e = l0; e <= l1 + 1e-9; e += 1.0) {
    const double x = left + width * (e - l0) / (l1 - l0);
    s << "<line x1=\"" << Attr(x) << "\" y1=\"" << top - 4 << "\" x2=\"" << Attr(x) << "\" y2=\""
      << height - 24 << "\" stroke=\"#ddd\"/><text x=\"" << Attr(x) << "\" y=\"" << height - 10
      << "\" text-anchor=\"middle\">1e" << static_cast<int>(e) << "</text>";
  }
  s << "<text x=\"" << left + width / 2 << "\" y=\"14\" text-anchor=\"middle\">"
    << HtmlEscape(unit) << " (log scale)</text>";
  for (std::size_t i = 0; i < bars.size(); ++i) {
    const double y = top + row * static_cast<double>(i);
    s << "<text class=\"bar-label\" x=\"" << left - 6 << "\" y=\"" << Attr(y + 13)
      << "\" text-anchor=\"end\">" << HtmlEscape(bars[i].first) << "</text>";
    const double v = bars[i].second;
    if (std::isfinite(v) && v > 0) {
      s << "<rect class=\"bar\" x=\"" << left << "\" y=\"" << Attr(y + 2) << "\" width=\""
        << Attr(std::max(1.0, x_of(v) - left)) << "\" height=\"" << row - 4 << "\" fill=\""
        << colours[i] << "\"/><text x=\"" << Attr(x_of(v) + 4) << "\" y=\"" << Attr(y + 13)
        << "\">" << HtmlEscape(Num(v)) << "</text>";
    } else {
      s << "<text x=\"" << left + 4 << "\" y=\"" << Attr(y + 13) << "\" fill=\"#777\">"
        << (std::isfinite(v) ? "0" : "infinite (no roll authority)") << "</text>";
    }
  }
  s << "</svg>";
  return s.str();
}

// A discrete map: one rect per (row, sample); rows are categories.
std::string DiscreteMapSvg(const std::vector<std::string>& rows, const std::vector<double>& x_deg,
                           const MatrixX& values, const std::string& label) {
  const int cell_h = 16, left = 150, width = 600, top = 10;
  const int nx = static_cast<int>(x_deg.size()), ny = static_cast<int>(rows.size());
  if (nx == 0 || ny == 0) return {};
  const double vmax = values.maxCoeff();
  const double cw = static_cast<double>(width) / nx;
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"site-phase-map\" width=\""
    << left + width + 30 << "\" height=\"" << top + cell_h * ny + 50
    << "\" font-family=\"sans-serif\" font-size=\"11\" shape-rendering=\"crispEdges\">";
  for (int r = 0; r < ny; ++r) {
    const double y = top + cell_h * r;
    s << "<text x=\"" << left - 6 << "\" y=\"" << Attr(y + 12) << "\" text-anchor=\"end\">"
      << HtmlEscape(rows[r]) << "</text>";
    for (int i = 0; i < nx; ++i) {
      const double v = values(r, i);
      // Linear grey-to-blue by |J| relative to the map's largest value.
      const double t = vmax > 0 ? std::clamp(v / vmax, 0.0, 1.0) : 0.0;
      char buf[8];
      std::snprintf(buf, sizeof buf, "#%02x%02x%02x", static_cast<int>(250 - 230 * t),
                    static_cast<int>(250 - 170 * t), static_cast<int>(250 - 60 * t));
      s << "<rect x=\"" << Attr(left + cw * i) << "\" y=\"" << Attr(y) << "\" width=\""
        << Attr(cw + 0.05) << "\" height=\"" << cell_h - 1 << "\" fill=\"" << buf
        << "\"><title>" << HtmlEscape(rows[r]) << ", crank " << Num(x_deg[i]) << " deg: "
        << Num(v) << "</title></rect>";
    }
  }
  const double yb = top + cell_h * ny;
  for (int i = 0; i < nx; i += std::max(1, nx / 8)) {
    s << "<text x=\"" << Attr(left + cw * (i + 0.5)) << "\" y=\"" << Attr(yb + 14)
      << "\" text-anchor=\"middle\">" << Num(std::round(x_deg[i])) << "</text>";
  }
  s << "<text x=\"" << left + width / 2 << "\" y=\"" << Attr(yb + 32)
    << "\" text-anchor=\"middle\">crank angle (deg); darker = larger " << HtmlEscape(label)
    << " (max " << HtmlEscape(Num(vmax)) << ")</text></svg>";
  return s.str();
}

std::string Side(const SiteSensitivity& s) { return std::string(sensitivity::ToString(s.site.side)); }

}  // namespace

std::string SiteKey(const SiteSensitivity& s) { return s.name + " (" + Side(s) + ")"; }

std::vector<int> SitesInOrder(const SensitivityResult& result) {
  std::vector<int> order(result.sites.size());
  std::iota(order.begin(), order.end(), 0);
  auto group = [&](const SiteSensitivity& s) {
    if (s.rank > 0) return 0;
    if (s.rank_angle > 0) return 1;
    return 2;
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const SiteSensitivity& x = result.sites[a];
    const SiteSensitivity& y = result.sites[b];
    if (group(x) != group(y)) return group(x) < group(y);
    if (group(x) == 0) return x.rank < y.rank;
    if (group(x) == 1) return x.rank_angle < y.rank_angle;
    const double wx = std::isfinite(x.work_j) ? x.work_j : 1e300;
    const double wy = std::isfinite(y.work_j) ? y.work_j : 1e300;
    return wx < wy;
  });
  return order;
}

nlohmann::json SensitivityJson(const SensitivityModel& model, const SensitivityResult& result,
                               const SensitivitySummary& summary,
                               const SensitivityOptions& options, const SensitivityRunInfo& info) {
  using nlohmann::json;
  json sites = json::array();
  for (int k : SitesInOrder(result)) {
    const SiteSensitivity& s = result.sites[k];
    json ls = json::array();
    for (const sensitivity::LargeSignalPoint& p : s.large_signal) {
      ls.push_back({{"value_mm", p.value},
                    {"closes", p.closes},
                    {"lift_n", p.closes ? json(p.wrench[kLift]) : json(nullptr)},
                    {"thrust_n", p.closes ? json(p.wrench[kThrust]) : json(nullptr)},
                    {"roll_moment_nm", p.closes ? json(p.wrench[kRoll]) : json(nullptr)},
                    {"pitch_moment_nm", p.closes ? json(p.wrench[kPitch]) : json(nullptr)},
                    {"peak_force_n", p.closes ? json(p.peak_force_n) : json(nullptr)}});
    }
    sites.push_back({
        {"site", s.name},
        {"side", Side(s)},
        {"unit", s.unit},
        {"class", std::string(sensitivity::ToString(s.site_class))},
        {"moves", s.moves},
        {"feasible", s.feasible},
        {"rank", s.rank > 0 ? json(s.rank) : json(nullptr)},
        {"rank_angle", s.rank_angle > 0 ? json(s.rank_angle) : json(nullptr)},
        {"authority_nm_per_mm", s.authority_nm_per_unit},
        {"stroke_needed_mm", Nullable(s.stroke_needed)},
        {"stroke_available_mm", s.stroke_available},
        {"peak_force_n", s.peak_force_n},
        {"sampled_peak_force_n", s.sampled_peak_force_n},
        {"work_j", Nullable(s.work_j)},
        {"stiffness_needed_npmm", Nullable(s.stiffness_needed_npmm)},
        {"hold_power_w", s.hold_power_w},
        {"move_power_w", s.move_power_w},
        {"correction_time_s", Nullable(s.correction_time_s)},
        {"linearity", Nullable(s.linearity)},
        {"moment_plus_nm", Nullable(s.moment_plus_nm)},
        {"moment_minus_nm", Nullable(s.moment_minus_nm)},
        {"closes_at_stroke", s.closes_at_stroke},
        {"fits_stroke", s.fits_stroke},
        {"fits_linear", s.fits_linear},
        {"fits_force", s.fits_force},
        {"verdict", s.verdict},
        {"large_signal_stroke_mm", Nullable(s.large_signal_stroke)},
        {"large_signal", std::move(ls)},
        {"gait_rms_rad_per_mm", s.gait_rms_rad_per_unit},
        {"tip_path_rms_mm_per_mm", s.tip_path_rms_mm_per_unit},
        {"lift_per_mm", s.wrench_per_unit[kLift]},
        {"thrust_per_mm", s.wrench_per_unit[kThrust]},
        {"side_force_per_mm", s.wrench_per_unit[kSideForce]},
        {"roll_moment_per_mm", s.wrench_per_unit[kRoll]},
        {"pitch_moment_per_mm", s.wrench_per_unit[kPitch]},
        {"yaw_moment_per_mm", s.wrench_per_unit[kYaw]},
        {"load_rms_n", s.load_rms},
        {"value_mm", s.value},
        {"range_min_mm", s.range_min},
        {"range_max_mm", s.range_max},
        {"has_primer_range", s.has_range},
        {"changes_plant_geometry", s.changes_plant_geometry},
        {"paper_site", IsPaperSite(s.name)},
    });
  }
  const sensitivity::ReferenceCondition& ref = model.reference();
  const aero::AeroOptions& ao = model.plant().aero().options();
  const sensitivity::ActuatorClass& a = options.actuator;
  json j;
  j["sites"] = std::move(sites);
  j["status"] = std::string(ToString(summary.termination));
  j["message"] = summary.message;
  j["requirement"] = {{"roll_moment_nm", result.requirement.roll_moment_nm},
                      {"roll_inertia_kgm2", result.requirement.roll_inertia_kgm2},
                      {"roll_rate_radps", result.requirement.roll_rate_radps},
                      {"frequency_hz", result.requirement.frequency_hz},
                      {"from_inertia", result.requirement.from_inertia},
                      {"formula", result.requirement.formula}};
  j["actuator"] = {{"name", a.name},
                   {"file", a.file},
                   {"stroke_mm", MetresToMillimetres(a.stroke_m)},
                   {"rated_force_n", a.rated_force_n},
                   {"peak_force_n", a.peak_force_n},
                   {"max_speed_mmps", MetresToMillimetres(a.max_speed_mps)},
                   {"stiffness_npmm", a.stiffness_npm * 1e-3},
                   {"efficiency", a.efficiency},
                   {"holding_power_w", a.holding_power_w},
                   {"self_locking", a.self_locking},
                   {"mass_g", a.mass_kg * 1e3}};
  {
    json dyads = json::array();
    for (std::size_t d = 0; d < model.dyads().size(); ++d) {
      dyads.push_back({{"dyad", model.dyads()[d].name},
                       {"margin", Nullable(result.closure.dyad_margin.at(d))},
                       {"min_transmission_deg", result.closure.dyad_min_transmission_deg.at(d)}});
    }
    j["closure"] = {{"margin", Nullable(result.closure.margin)},
                    {"samples_failed", result.closure.samples_failed},
                    {"dyads", std::move(dyads)}};
  }
  j["reference_condition"] = {
      {"label", ref.label},
      {"forward_speed_mps", ref.forward_speed_mps},
      {"climb_speed_mps", ref.climb_speed_mps},
      {"pitch_deg", RadiansToDegrees(ref.pitch_rad)},
      {"roll_deg", 0.0},
      {"yaw_deg", 0.0},
      {"body_rates_radps", {0.0, 0.0, 0.0}},
      {"frequency_hz", ref.frequency_hz},
      {"start_crank_deg", RadiansToDegrees(ref.start_crank_rad)},
      {"held",
       "wind tunnel, body held: the body held at this velocity and attitude over one cycle (no "
       "body motion); crank held by its motor at constant speed 2*pi*f; both wings at nominal "
       "except the site's"},
      {"aerodynamics",
       "quasi-steady blade elements on every strip (no unsteady Wagner/lifting-line states)"},
      {"lift_law", ref.lift_law},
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
      {"authority_nm_per_mm", "N*m of cycle-mean roll moment per mm of left-right difference"},
      {"stroke_needed_mm", "mm (deg for unit deg)"},
      {"peak_force_n", "N (N*m for unit deg)"},
      {"work_j", "J"},
      {"stiffness_needed_npmm", "N/mm (N*m/deg for unit deg)"},
      {"hold_power_w", "W"},
      {"move_power_w", "W"},
      {"correction_time_s", "s"},
      {"linearity", "1 (fraction of M_req)"},
      {"gait_rms_rad_per_mm", "rad per mm (per deg for unit deg)"},
      {"lift_per_mm", "N per mm"},
      {"roll_moment_per_mm", "N*m per mm"},
      {"load_rms_n", "N (N*m for unit deg)"},
  };
  json defs = json::object();
  for (const auto& [key, text] : Definitions(result, options)) defs[key] = text;
  j["definitions"] = std::move(defs);
  json variants = json::array();
  for (const RankVariant& v : info.variants) {
    json ranks = json::object();
    for (const auto& [key, rw] : v.ranks) {
      ranks[key] = {{"rank", rw.first > 0 ? json(rw.first) : json(nullptr)},
                    {"work_j", Nullable(rw.second)}};
    }
    variants.push_back({{"name", v.name}, {"description", v.description}, {"sites", ranks}});
  }
  j["robustness"] = std::move(variants);
  j["options"] = {
      {"num_samples", options.num_samples},
      {"default_stroke_mm", MetresToMillimetres(options.default_stroke_m)},
      {"default_stroke_deg", RadiansToDegrees(options.default_stroke_rad)},
      {"roll_rate_to_stop_radps", options.roll_rate_to_stop_radps},
      {"requirement_nm", options.requirement_nm},
      {"peak_sharpness", options.peak_sharpness},
      {"linearity_tolerance", options.linearity_tolerance},
      {"stiffness_tolerance", options.stiffness_tolerance},
      {"at_stroke", options.at_stroke},
      {"large_signal_points", options.large_signal_points},
      {"actuator", a.name},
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
  out << "site,side,unit,class,moves,feasible,rank,rank_angle,authority_nm_per_mm,"
         "stroke_needed_mm,stroke_available_mm,peak_force_n,sampled_peak_force_n,work_j,"
         "stiffness_needed_npmm,hold_power_w,move_power_w,correction_time_s,linearity,"
         "moment_plus_nm,moment_minus_nm,large_signal_stroke_mm,gait_rms_rad_per_mm,"
         "tip_path_rms_mm_per_mm,lift_per_mm,thrust_per_mm,side_force_per_mm,roll_moment_per_mm,"
         "pitch_moment_per_mm,yaw_moment_per_mm,load_rms_n,value_mm,range_min_mm,range_max_mm,"
         "has_primer_range,changes_plant_geometry,paper_site\n";
  auto num = [](double v) { return std::isfinite(v) ? FormatNumber(v, 10) : std::string(); };
  auto b = [](bool v) { return v ? "true" : "false"; };
  for (int k : SitesInOrder(result)) {
    const SiteSensitivity& s = result.sites[k];
    out << s.name << ',' << Side(s) << ',' << s.unit << ',' << sensitivity::ToString(s.site_class)
        << ',' << b(s.moves) << ',' << b(s.feasible) << ','
        << (s.rank > 0 ? std::to_string(s.rank) : "") << ','
        << (s.rank_angle > 0 ? std::to_string(s.rank_angle) : "");
    for (double v : {s.authority_nm_per_unit, s.stroke_needed, s.stroke_available, s.peak_force_n,
                     s.sampled_peak_force_n, s.work_j, s.stiffness_needed_npmm, s.hold_power_w,
                     s.move_power_w, s.correction_time_s, s.linearity, s.moment_plus_nm,
                     s.moment_minus_nm, s.large_signal_stroke, s.gait_rms_rad_per_unit,
                     s.tip_path_rms_mm_per_unit}) {
      out << ',' << num(v);
    }
    for (int c = 0; c < 6; ++c) out << ',' << num(s.wrench_per_unit[c]);
    out << ',' << num(s.load_rms) << ',' << num(s.value) << ',' << num(s.range_min) << ','
        << num(s.range_max) << ',' << b(s.has_range) << ',' << b(s.changes_plant_geometry) << ','
        << b(IsPaperSite(s.name)) << '\n';
  }
  return out.str();
}

std::string LinkageSvg(const SensitivityResult& r) {
  const sensitivity::LinkageDrawing& d = r.drawing;
  if (d.links.empty()) return {};
  // Bounds (mm).
  double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
  auto grow = [&](const Vector2d& p) {
    x0 = std::min(x0, 1e3 * p.x());
    x1 = std::max(x1, 1e3 * p.x());
    y0 = std::min(y0, 1e3 * p.y());
    y1 = std::max(y1, 1e3 * p.y());
  };
  for (const auto& l : d.links) for (const Vector2d& p : l) grow(p);
  for (const Vector2d& p : d.ground) grow(p);
  const double arrow_mm = 8.0;
  x0 -= arrow_mm + 6;
  x1 += arrow_mm + 6;
  y0 -= arrow_mm + 6;
  y1 += arrow_mm + 6;
  const double scale = 7.0;  // px per mm
  const double W = (x1 - x0) * scale, H = (y1 - y0) * scale;
  auto X = [&](double xm) { return Attr((1e3 * xm - x0) * scale); };
  auto Y = [&](double ym) { return Attr((y1 - 1e3 * ym) * scale); };
  const auto [lo, hi] = WorkRange(r);
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"linkage-drawing\" width=\"" << Attr(W)
    << "\" height=\"" << Attr(H + 56) << "\" font-family=\"sans-serif\" font-size=\"11\">"
    << "<defs><marker id=\"sa-head\" viewBox=\"0 0 10 10\" refX=\"9\" refY=\"5\" "
       "markerWidth=\"5\" markerHeight=\"5\" orient=\"auto-start-reverse\"><path d=\"M0,0 L10,5 "
       "L0,10 z\" fill=\"context-stroke\"/></marker></defs>";
  for (std::size_t i = 0; i < d.links.size(); ++i) {
    const auto& l = d.links[i];
    if (l.size() < 2) continue;
    s << "<polygon class=\"link\" data-link=\"" << HtmlEscape(d.link_names[i])
      << "\" fill=\"#e8e8e8\" fill-opacity=\"0.5\" stroke=\"#555\" stroke-width=\"3\" points=\"";
    for (const Vector2d& p : l) s << X(p.x()) << "," << Y(p.y()) << " ";
    s << "\"/>";
  }
  for (const Vector2d& p : d.ground) {
    s << "<path class=\"ground\" d=\"M" << X(p.x()) << "," << Y(p.y()) << " l-6,10 l12,0 z\" "
      << "fill=\"#333\"/>";
  }
  for (const auto& l : d.links) {
    for (const Vector2d& p : l) {
      s << "<circle cx=\"" << X(p.x()) << "\" cy=\"" << Y(p.y()) << "\" r=\"2.5\" fill=\"#fff\" "
        << "stroke=\"#333\"/>";
    }
  }
  // Arrows; several sites on one point are fanned slightly by label offsets.
  std::map<std::pair<long, long>, int> at_point;
  for (const sensitivity::LinkageDrawing::Arrow& a : d.arrows) {
    const SiteSensitivity& site = r.sites.at(a.site);
    const double len = a.direction.norm();
    if (!(len > 0)) continue;
    const Vector2d u = a.direction / len;
    const Vector2d tipm = a.base + 1e-3 * arrow_mm * u;
    const bool paper = IsPaperSite(site.name);
    const std::string colour = Colour(site.work_j, lo, hi);
    s << "<line class=\"site-arrow" << (paper ? " paper" : "") << "\" data-site=\""
      << HtmlEscape(site.name) << "\" data-side=\"" << Side(site) << "\" x1=\"" << X(a.base.x())
      << "\" y1=\"" << Y(a.base.y()) << "\" x2=\"" << X(tipm.x()) << "\" y2=\"" << Y(tipm.y())
      << "\" stroke=\"" << colour << "\" stroke-width=\"" << (paper ? 4 : 2) << "\""
      << (site.feasible ? "" : " stroke-dasharray=\"4,2\"") << " marker-end=\"url(#sa-head)\">"
      << "<title>" << HtmlEscape(site.verdict) << "</title></line>";
    const auto key = std::pair{std::lround(a.base.x() * 1e4), std::lround(a.base.y() * 1e4)};
    const int nth = at_point[key]++;
    const Vector2d lab = tipm + 1e-3 * Vector2d(1.5, -1.0 - 3.2 * nth);
    s << "<text x=\"" << X(lab.x()) << "\" y=\"" << Y(lab.y()) << "\""
      << (paper ? " font-weight=\"bold\" fill=\"#c00\"" : " fill=\"#222\"") << ">"
      << HtmlEscape(site.name) << "</text>";
  }
  // The legend on three short lines, so that it fits the drawing's width.
  s << "<text x=\"6\" y=\"" << Attr(H + 16) << "\">Arrows: +p of each site (a fixed length); "
       "colour by work per correction W_k (yellow-green low = better, dark high,</text>";
  s << "<text x=\"6\" y=\"" << Attr(H + 32) << "\">grey: no roll authority); dashed: "
       "infeasible; bold red label: the paper's sites. Crank at "
    << Num(RadiansToDegrees(d.crank_rad)) << " deg.</text>";
  s << "<text x=\"6\" y=\"" << Attr(H + 48) << "\">W_k from " << HtmlEscape(Num(lo)) << " J to "
    << HtmlEscape(Num(hi)) << " J among the rankable sites.</text></svg>";
  return s.str();
}

HtmlReport SensitivityHtmlReport(const SensitivityModel& model, const SensitivityResult& result,
                                 const SensitivitySummary& summary,
                                 const SensitivityOptions& options,
                                 const SensitivityRunInfo& info) {
  HtmlReport page("Primer sites: work per correction, feasibility and ranking");
  const sensitivity::ReferenceCondition& ref = model.reference();
  const sensitivity::ActuatorClass& act = options.actuator;
  page.AddMetadata("plant", info.plant_source);
  page.AddMetadata("mechanism", info.mechanism_source.empty()
                                    ? model.linkage().mechanism().name + " (the plant's)"
                                    : info.mechanism_source);
  page.AddMetadata("sites", info.sites);
  page.AddMetadata("side", info.side);
  page.AddMetadata("actuator class", act.name);
  page.AddMetadata("status", summary.BriefReport());
  const std::vector<int> order = SitesInOrder(result);
  const double m_req = result.requirement.roll_moment_nm;

  page.AddSection("What to build");
  {
    std::ostringstream t;
    t << "Requirement: " << result.requirement.formula << ". ";
    int ranked = 0;
    for (int k : order) ranked += result.sites[k].rank > 0 ? 1 : 0;
    if (ranked == 0) {
      t << "No length site is feasible for the " << act.name
        << ": none reaches M_req within its stroke, linearly, under the actuator's rated force.";
    } else {
      const SiteSensitivity& best = result.sites[order[0]];
      t << ranked << " length site" << (ranked > 1 ? "s are" : " is") << " feasible for the "
        << act.name << "; the best by work per correction is " << SiteKey(best) << ". "
        << best.verdict;
    }
    page.AddParagraph(t.str());
    // Where the paper's sites stand: their place by W_k among the joint length sites (feasible
    // or not) and what keeps each out of the ranking.
    std::vector<const SiteSensitivity*> by_work;
    for (const SiteSensitivity& s : result.sites) {
      if (Rankable(s) && !s.is_angle && std::isfinite(s.work_j)) by_work.push_back(&s);
    }
    std::stable_sort(by_work.begin(), by_work.end(),
                     [](const SiteSensitivity* a, const SiteSensitivity* b) {
                       return a->work_j < b->work_j;
                     });
    std::ostringstream q;
    for (std::size_t i = 0; i < by_work.size(); ++i) {
      const SiteSensitivity& s = *by_work[i];
      if (!IsPaperSite(s.name)) continue;
      q << (q.tellp() > 0 ? " " : "") << "Paper site " << SiteKey(s) << ": " << i + 1
        << Ordinal(i + 1) << " of " << by_work.size()
        << " joint length sites by W_k alone (" << Num(s.work_j) << " J = " << Num(s.stroke_needed)
        << " " << s.unit << " x " << Num(s.peak_force_n) << " N); ";
      if (s.rank > 0) {
        q << "ranked " << s.rank << ".";
      } else {
        std::vector<std::string> why;
        if (!s.fits_stroke) why.push_back("s_k exceeds its stroke");
        if (s.fits_stroke && !s.closes_at_stroke) why.push_back("the linkage cannot close at p0 +- s_k");
        if (s.closes_at_stroke && !s.fits_linear) {
          why.push_back("linearity " + Num(s.linearity) + " > " + Num(options.linearity_tolerance));
        }
        if (!s.fits_force) why.push_back("F_hat over the " + act.name + "'s rating or stroke");
        q << "not ranked: ";
        for (std::size_t w = 0; w < why.size(); ++w) q << (w ? ", " : "") << why[w];
        q << ".";
      }
      if (std::isfinite(s.large_signal_stroke)) {
        q << " Re-solved over its range, |dMx| first reaches M_req " << Num(s.large_signal_stroke)
          << " " << s.unit << " from nominal.";
      }
    }
    if (q.tellp() > 0) page.AddParagraph(q.str());
  }

  page.AddSection("The linkage and its sites");
  {
    const std::string svg = LinkageSvg(result);
    if (svg.empty()) {
      page.AddNote("The linkage drawing is not available (run with series kept).");
    } else {
      page.AddSvgFigure(svg, "The wing linkage at the reference crank angle, every screened site "
                             "drawn as an arrow along +p at the joint it moves.");
    }
  }

  page.AddSection("Ranking: feasible length sites by work per correction");
  {
    Table t;
    t.header = {"rank", "site", "side", "class", "A_k (N*m/mm)", "s_k (mm)", "F_hat_k (N)",
                "W_k (J)", "stiffness (N/mm)", "P_hold (W)", "P_move (W)", "t_corr (ms)",
                "linearity"};
    for (int k : order) {
      const SiteSensitivity& s = result.sites[k];
      if (s.rank < 1) continue;
      t.rows.push_back({std::to_string(s.rank), s.name + (IsPaperSite(s.name) ? " *" : ""),
                        Side(s), std::string(sensitivity::ToString(s.site_class)),
                        Num(s.authority_nm_per_unit), Num(s.stroke_needed), Num(s.peak_force_n),
                        Num(s.work_j), Num(s.stiffness_needed_npmm), Num(s.hold_power_w),
                        Num(s.move_power_w), Num(1e3 * s.correction_time_s), Num(s.linearity)});
    }
    if (t.rows.empty()) {
      page.AddNote("No feasible length site.");
    } else {
      t.caption = "Paper sites are marked *.";
      page.AddTable(std::move(t));
    }
  }
  page.AddSection("Every site's verdict");
  for (int k : order) page.AddParagraph(result.sites[k].verdict);

  page.AddSection("Sites reported apart");
  {
    Table inf, ang, apart;
    inf.caption = "Infeasible length sites (why, in the verdicts above)";
    ang.caption = "Angle sites, ranked among themselves (per degree; W_k in J)";
    apart.caption = "Plant geometry, non-joints and sites that move nothing (never ranked)";
    const std::vector<std::string> header = {"site", "side", "class", "A_k (per unit)",
                                             "s_k (unit)", "F_hat_k", "W_k (J)", "stroke ok",
                                             "closes", "linear", "force ok"};
    inf.header = ang.header = apart.header = header;
    ang.header.insert(ang.header.begin(), "rank");
    auto yn = [](bool v) { return std::string(v ? "yes" : "no"); };
    for (int k : order) {
      const SiteSensitivity& s = result.sites[k];
      std::vector<std::string> row = {s.name + (IsPaperSite(s.name) ? " *" : ""), Side(s),
                                      std::string(sensitivity::ToString(s.site_class)),
                                      Num(s.authority_nm_per_unit), Num(s.stroke_needed) + " " + s.unit,
                                      Num(s.peak_force_n), Num(s.work_j), yn(s.fits_stroke),
                                      yn(s.closes_at_stroke), yn(s.fits_linear), yn(s.fits_force)};
      if (!Rankable(s)) {
        apart.rows.push_back(row);
      } else if (s.is_angle) {
        row.insert(row.begin(), s.rank_angle > 0 ? std::to_string(s.rank_angle) : "-");
        ang.rows.push_back(row);
      } else if (s.rank < 1) {
        inf.rows.push_back(row);
      }
    }
    for (Table* t : {&inf, &ang, &apart}) {
      if (!t->rows.empty()) page.AddTable(std::move(*t));
    }
  }

  page.AddSection("Work per correction and peak force, every site");
  {
    std::vector<std::pair<std::string, double>> w, f;
    std::vector<std::string> cw, cf;
    const auto [lo, hi] = WorkRange(result);
    for (int k : order) {
      const SiteSensitivity& s = result.sites[k];
      const std::string label = SiteKey(s) + (IsPaperSite(s.name) ? " *" : "") +
                                (s.rank > 0 ? " #" + std::to_string(s.rank) : "");
      w.push_back({label, s.work_j});
      f.push_back({label, s.peak_force_n});
      cw.push_back(Colour(s.work_j, lo, hi));
      cf.push_back(s.peak_force_n <= act.rated_force_n ? "#3b8b5a" : "#b54a3a");
    }
    const std::string ws = BarChartSvg(w, cw, "work per correction W_k (J)");
    if (!ws.empty()) {
      page.AddSvgFigure(ws, "W_k of every site, in listing order (ranked first, '#n' their rank; "
                            "* the paper's sites).");
    }
    const std::string fs = BarChartSvg(f, cf, "peak holding force F_hat_k (N, N*m for deg)");
    if (!fs.empty()) {
      page.AddSvgFigure(fs, "F_hat_k of every site; green within the " + act.name + "'s rated " +
                                Num(act.rated_force_n) + " N, red over it.");
    }
  }

  // Sites with their own plots: the paper's and the top feasible ones.
  std::vector<int> shown;
  for (int k : order) {
    if (result.sites[k].rank > 0 && static_cast<int>(shown.size()) < kTopSites) shown.push_back(k);
  }
  for (int k = 0; k < static_cast<int>(result.sites.size()); ++k) {
    if (IsPaperSite(result.sites[k].name) &&
        std::find(shown.begin(), shown.end(), k) == shown.end()) {
      shown.push_back(k);
    }
  }
  page.AddSection("Large signal over each shown site's range");
  {
    Plot mx, lift, peak;
    mx.title = "Cycle-mean roll moment change over the range";
    mx.x_label = "p - p0 (mm)";
    mx.y_label = "dMx (N*m)";
    lift.title = "Cycle-mean lift and thrust change over the range";
    lift.x_label = "p - p0 (mm)";
    lift.y_label = "change (N)";
    peak.title = "Peak holding force over the range";
    peak.x_label = "p - p0 (mm)";
    peak.y_label = "F_hat (N)";
    double xmin = 0, xmax = 0;
    for (int k : shown) {
      const SiteSensitivity& s = result.sites[k];
      if (s.large_signal.empty()) continue;
      Series a{SiteKey(s), {}, {}, SeriesStyle::kLinesPoints}, lin{SiteKey(s) + " linear", {}, {}};
      Series l{SiteKey(s) + " lift", {}, {}, SeriesStyle::kLinesPoints},
          th{SiteKey(s) + " thrust", {}, {}, SeriesStyle::kLinesPoints},
          f{SiteKey(s), {}, {}, SeriesStyle::kLinesPoints};
      const double nan = std::numeric_limits<double>::quiet_NaN();
      for (const sensitivity::LargeSignalPoint& p : s.large_signal) {
        const double x = p.value - s.value;
        xmin = std::min(xmin, x);
        xmax = std::max(xmax, x);
        a.x.push_back(x);
        l.x.push_back(x);
        th.x.push_back(x);
        f.x.push_back(x);
        a.y.push_back(p.closes ? p.wrench[kRoll] - result.nominal_wrench[kRoll] : nan);
        l.y.push_back(p.closes ? p.wrench[kLift] - result.nominal_wrench[kLift] : nan);
        th.y.push_back(p.closes ? p.wrench[kThrust] - result.nominal_wrench[kThrust] : nan);
        f.y.push_back(p.closes ? p.peak_force_n : nan);
        lin.x.push_back(x);
        lin.y.push_back(s.wrench_per_unit[kRoll] * x);
      }
      mx.series.push_back(std::move(a));
      mx.series.push_back(std::move(lin));
      lift.series.push_back(std::move(l));
      lift.series.push_back(std::move(th));
      peak.series.push_back(std::move(f));
    }
    if (!mx.series.empty()) {
      mx.series.push_back({"+M_req", {xmin, xmax}, {m_req, m_req}});
      mx.series.push_back({"-M_req", {xmin, xmax}, {-m_req, -m_req}});
      peak.series.push_back({act.name + " rated force", {xmin, xmax},
                             {act.rated_force_n, act.rated_force_n}});
      page.AddPlot(std::move(mx), "Each site re-solved at " +
                                      std::to_string(options.large_signal_points) +
                                      " values over its range (the other wing at nominal), with "
                                      "its linear estimate A_k (p - p0) and +-M_req.");
      page.AddPlot(std::move(lift), "The lift and thrust a roll correction costs.");
      page.AddPlot(std::move(peak), "F_hat over the cycle at each value.");
    } else {
      page.AddNote("No large-signal curves (large_signal_points = 0).");
    }
  }

  const std::vector<double> phase = PhaseDeg(result);
  page.AddSection("Load and wingtip path of the shown sites");
  for (int k : shown) {
    const SiteSensitivity& s = result.sites[k];
    if (s.load.size() != static_cast<Eigen::Index>(phase.size())) continue;
    Plot load;
    load.title = "Primer load over the cycle, " + SiteKey(s);
    load.x_label = "crank angle (deg)";
    load.y_label = s.is_angle ? "F_k (N*m)" : "F_k (N)";
    load.series.push_back({"F_k at p0", phase, ToStd(s.load)});
    load.series.push_back({"F_hat_k", {phase.front(), phase.back()}, {s.peak_force_n, s.peak_force_n}});
    load.series.push_back({"-F_hat_k", {phase.front(), phase.back()}, {-s.peak_force_n, -s.peak_force_n}});
    page.AddPlot(std::move(load), s.verdict);
    Plot tips;
    tips.title = "Wingtip path, " + SiteKey(s);
    tips.x_label = "outboard (mm, linkage x)";
    tips.y_label = "up (mm, linkage y)";
    tips.equal_axes = true;
    std::string missing;
    const double values[3] = {s.range_min, s.value, s.range_max};
    const char* names[3] = {"range min", "nominal", "range max"};
    for (int j = 0; j < 3; ++j) {
      const Eigen::Matrix2Xd& path = s.tip_path[j];
      const std::string label =
          std::string(names[j]) + " (" + s.name + " = " + Num(values[j]) + " " + s.unit + ")";
      if (path.cols() == 0) {
        missing += " " + label + ";";
        continue;
      }
      Series series{label, {}, {}};
      for (int i = 0; i <= path.cols(); ++i) {
        series.x.push_back(MetresToMillimetres(path(0, i % path.cols())));
        series.y.push_back(MetresToMillimetres(path(1, i % path.cols())));
      }
      tips.series.push_back(std::move(series));
    }
    std::string caption = std::string(s.has_range ? "At the ends of the primer range" :
                                                    "At p0 +- the default stroke") + " and at nominal.";
    if (!missing.empty()) caption += " The linkage cannot close over the whole cycle at:" + missing;
    if (!tips.series.empty()) page.AddPlot(std::move(tips), caption);
  }

  page.AddSection("Sensitivity map: site x crank phase (discrete)");
  {
    std::vector<std::string> rows;
    std::vector<int> idx;
    for (int k : order) {
      const SiteSensitivity& s = result.sites[k];
      if (s.moves && s.d_shoulder.size() == static_cast<Eigen::Index>(phase.size())) {
        rows.push_back(SiteKey(s));
        idx.push_back(k);
      }
    }
    MatrixX v(rows.size(), phase.size());
    for (std::size_t r = 0; r < idx.size(); ++r) {
      const SiteSensitivity& s = result.sites[idx[r]];
      for (std::size_t i = 0; i < phase.size(); ++i) {
        v(r, i) = std::hypot(s.d_shoulder[i], s.d_distal[i]);
      }
    }
    const std::string svg = DiscreteMapSvg(rows, phase, v, "|J_k| (rad per mm)");
    if (!svg.empty()) {
      page.AddSvgFigure(svg, "|d(theta5, theta6)/dp| per crank sample, one row per site in "
                             "listing order, one cell per sample (no interpolation); sites "
                             "that move nothing are left out.");
    }
  }

  page.AddSection("Robustness: ranks under the plant's model variants");
  if (info.variants.empty()) {
    page.AddNote("No variants were screened in this run.");
  } else {
    std::vector<const RankVariant*> screened;
    std::string caption = "'-' unranked (infeasible). Variants:";
    for (const RankVariant& v : info.variants) {
      caption += " " + v.name + ": " + v.description + ";";
      if (!v.ranks.empty()) screened.push_back(&v);
    }
    Table t;
    t.caption = caption;
    t.header = {"site", "rank (this run)", "W_k (J, this run)"};
    for (const RankVariant* v : screened) {
      t.header.push_back("rank: " + v->name);
      t.header.push_back("W_k (J): " + v->name);
    }
    for (int k : order) {
      const SiteSensitivity& s = result.sites[k];
      if (!Rankable(s)) continue;
      std::vector<std::string> row = {SiteKey(s), s.rank > 0 ? std::to_string(s.rank) : "-",
                                      Num(s.work_j)};
      for (const RankVariant* v : screened) {
        std::string rank = "?", w = "?";
        for (const auto& [key, rw] : v->ranks) {
          if (key == SiteKey(s)) {
            rank = rw.first > 0 ? std::to_string(rw.first) : "-";
            w = Num(rw.second);
          }
        }
        row.push_back(rank);
        row.push_back(w);
      }
      t.rows.push_back(std::move(row));
    }
    page.AddTable(std::move(t));
  }

  page.AddSection("Reference condition");
  {
    std::ostringstream s;
    const bool trimmed = ref.label.find("trim") != std::string::npos;
    s << (trimmed ? "The trimmed orbit's cycle-mean flight condition, body held: the body is held "
                    "at the mean velocity and pitch of primer trim's periodic orbit (its periodic "
                    "body motion is not followed)"
                  : "Wind tunnel, body held: the body is held at the plant file's flight "
                    "condition")
      << " for one crank cycle: forward speed " << Num(ref.forward_speed_mps) << " m/s, climb "
      << Num(ref.climb_speed_mps) << " m/s, pitch " << Num(RadiansToDegrees(ref.pitch_rad))
      << " deg nose-up, no roll, yaw or body rotation, air at rest. The crank turns at "
      << Num(ref.frequency_hz) << " Hz, held at constant speed by its motor, from "
      << Num(RadiansToDegrees(ref.start_crank_rad)) << " deg; " << options.num_samples
      << " samples per cycle. Aerodynamics: quasi-steady blade elements on every strip ("
      << aero::ToString(model.plant().aero().options().quasi_steady_model)
      << " coefficients, air density " << Num(model.plant().aero().options().air_density_kgpm3)
      << " kg/m^3); lift: " << ref.lift_law
      << "; the plant's unsteady Wagner/lifting-line states are not used here."
      << (trimmed ? "" : " primer sensitivity --reference trim holds it at the trimmed orbit's "
                         "cycle-mean condition instead.");
    page.AddParagraph(s.str());
    const double weight = model.plant().total_mass_kg() * model.plant().parameters().gravity_mps2;
    std::ostringstream w;
    w << "Nominal cycle-mean wrench (both wings): lift " << Num(result.nominal_wrench[kLift])
      << " N (weight " << Num(weight) << " N), thrust " << Num(result.nominal_wrench[kThrust])
      << " N, pitch moment " << Num(result.nominal_wrench[kPitch]) << " N*m; roll "
      << Num(result.nominal_wrench[kRoll]) << " N*m (zero by symmetry).";
    page.AddParagraph(w.str());
  }
  page.AddSection("Actuator class");
  {
    Table t;
    t.header = {"field", "value"};
    t.rows = {{"name", act.name},
              {"file", act.file},
              {"description", act.description},
              {"stroke (mm)", Num(MetresToMillimetres(act.stroke_m))},
              {"rated force (N)", Num(act.rated_force_n)},
              {"peak force (N)", Num(act.peak_force_n)},
              {"max speed (mm/s)", Num(MetresToMillimetres(act.max_speed_mps))},
              {"stiffness (N/mm)", Num(act.stiffness_npm * 1e-3)},
              {"efficiency", Num(act.efficiency)},
              {"holding power at rated force (W)", Num(act.holding_power_w)},
              {"self-locking", act.self_locking ? "yes" : "no"},
              {"mass (g)", Num(act.mass_kg * 1e3)}};
    page.AddTable(std::move(t));
  }
  page.AddSection("Closure margins of the nominal design");
  {
    Table t;
    t.header = {"dyad", "closure margin (min sin^2 of transmission)", "min transmission (deg)"};
    for (std::size_t d = 0; d < model.dyads().size(); ++d) {
      t.rows.push_back({model.dyads()[d].name, Num(result.closure.dyad_margin.at(d)),
                        Num(result.closure.dyad_min_transmission_deg.at(d))});
    }
    if (!t.rows.empty()) page.AddTable(std::move(t));
  }
  page.AddSection("Definitions, as implemented");
  for (const auto& [key, text] : Definitions(result, options)) page.AddParagraph(text);
  page.AddSection("Options in effect");
  std::ostringstream o;
  o << "num_samples = " << options.num_samples
    << "\ndefault_stroke_mm = " << MetresToMillimetres(options.default_stroke_m)
    << "\ndefault_stroke_deg = " << RadiansToDegrees(options.default_stroke_rad)
    << "\nroll_rate_to_stop_radps = " << options.roll_rate_to_stop_radps
    << "\nrequirement_nm = " << options.requirement_nm << " (0: from the roll inertia)"
    << "\npeak_sharpness = " << options.peak_sharpness
    << "\nlinearity_tolerance = " << options.linearity_tolerance
    << "\nstiffness_tolerance = " << options.stiffness_tolerance
    << "\nat_stroke = " << (options.at_stroke ? "true" : "false")
    << "\nlarge_signal_points = " << options.large_signal_points
    << "\nactuator = " << act.name << "\n"
    << summary.FullReport();
  page.AddPreformatted(o.str());
  return page;
}

}  // namespace primer::report
