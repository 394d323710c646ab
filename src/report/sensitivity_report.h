#pragma once

/// @file
/// The outputs of `primer sensitivity`: the site table as JSON and CSV, and the HTML report.
///
/// sensitivity.json: {"sites": [...], "reference_condition": {...}, "units": {...},
/// "definitions": {...}, "nominal_wrench": {...}, "options": {...}, "run": {...},
/// "status": ..., "message": ...}. Sites are ordered by `rank` (score_roll_per_w, best
/// first); each entry has: site, side, unit ("mm", or "deg" for an angle parameter: then
/// every "_per_mm" reads "per degree"), gait_rms_rad_per_mm, tip_path_rms_mm_per_mm,
/// lift_per_mm, thrust_per_mm, side_force_per_mm (N per mm), roll_moment_per_mm,
/// pitch_moment_per_mm, yaw_moment_per_mm (N·m per mm), load_rms_n, power_w,
/// score_roll_per_w, score_gait_per_w, linear_range_mm (null if undefined or not computed),
/// rank, rank_gait, stroke_mm, has_primer_range, v_ref_per_s (the reference primer speed,
/// m/s or rad/s), changes_plant_geometry, paper_site. Definitions: sensitivity/sensitivity.h.
///
/// sensitivity.csv: one row per site in the same order, the same fields as columns (site,
/// side, unit, then the numbers; an undefined linear range is an empty cell).

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "report/html_report.h"
#include "sensitivity/sensitivity.h"

namespace primer::report {

/// What `primer sensitivity` ran with, for the outputs.
struct SensitivityRunInfo {
  std::string plant_source = "aerobat";      ///< --plant as given
  std::string mechanism_source;              ///< --mechanism as given; "" = the plant's own
  std::string sites = "all";                 ///< --sites as given
  std::string side = "left";                 ///< --side as given
};

/// Indices of result.sites ordered by rank_roll (best first).
std::vector<int> SitesByRank(const sensitivity::SensitivityResult& result);

/// The JSON document described in the file comment.
nlohmann::json SensitivityJson(const sensitivity::SensitivityModel& model,
                               const sensitivity::SensitivityResult& result,
                               const sensitivity::SensitivitySummary& summary,
                               const sensitivity::SensitivityOptions& options,
                               const SensitivityRunInfo& info);

/// The CSV table described in the file comment.
std::string SensitivityCsv(const sensitivity::SensitivityResult& result);

/// The HTML report: definitions and units in words, the reference condition, the ranking
/// (table with numerators and denominators, and a chart), for the top sites the gait change
/// and the primer load over the cycle and the wingtip paths at -stroke / nominal / +stroke, a
/// site × crank-phase sensitivity map, and where the paper's sites (L3b, L5a, L5b) stand and
/// why. Needs result.sites with series (SensitivityOptions::keep_series).
HtmlReport SensitivityHtmlReport(const sensitivity::SensitivityModel& model,
                                 const sensitivity::SensitivityResult& result,
                                 const sensitivity::SensitivitySummary& summary,
                                 const sensitivity::SensitivityOptions& options,
                                 const SensitivityRunInfo& info);

}  // namespace primer::report
