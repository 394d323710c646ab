#pragma once

/// @file
/// The outputs of `primer sensitivity`: the site table as JSON and CSV, and the HTML report.
/// Everything drawn comes from the SensitivityResult (the report solves nothing).
///
/// sensitivity.json: {"sites": [...], "requirement": {...}, "actuator": {...},
/// "closure": {...}, "reference_condition": {...}, "units": {...}, "definitions": {...},
/// "nominal_wrench": {...}, "robustness": [...], "options": {...}, "run": {...}, "status",
/// "message"}. Sites are listed in SitesInOrder: the ranked (feasible length) sites by rank,
/// then the ranked angle sites, then every other site by work per correction. Each entry has
/// site, side, unit ("mm", or "deg" for an angle parameter: every "_mm" then reads "deg" and a
/// force "_n" reads N*m), class, moves, feasible, rank, rank_angle (null when unranked),
/// authority_nm_per_mm, stroke_needed_mm, stroke_available_mm, peak_force_n,
/// sampled_peak_force_n, work_j, stiffness_needed_npmm, hold_power_w, move_power_w,
/// correction_time_s, linearity, moment_plus_nm, moment_minus_nm, closes_at_stroke,
/// fits_stroke, fits_linear, fits_force, verdict, large_signal_stroke_mm, large_signal
/// ([{value_mm, closes, lift_n, thrust_n, roll_moment_nm, pitch_moment_nm, peak_force_n}]),
/// gait_rms_rad_per_mm, tip_path_rms_mm_per_mm, lift_per_mm ... yaw_moment_per_mm, load_rms_n,
/// value_mm, range_min_mm, range_max_mm, has_primer_range, changes_plant_geometry,
/// paper_site. Non-finite numbers are null. Definitions: sensitivity/sensitivity.h.
///
/// sensitivity.csv: one row per site in the same order, the scalar fields as columns.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "report/html_report.h"
#include "sensitivity/sensitivity.h"

namespace primer::report {

/// How the ranks move under one model variant (robustness table).
struct RankVariant {
  std::string name;         ///< e.g. "aerobat_cad mass set"
  std::string description;  ///< what changed, in words
  /// Rank (-1 unranked) and W_k (J) per site, keyed "NAME (side)".
  std::vector<std::pair<std::string, std::pair<int, double>>> ranks;
};

/// What `primer sensitivity` ran with, for the outputs.
struct SensitivityRunInfo {
  std::string plant_source = "aerobat";      ///< --plant as given
  std::string mechanism_source;              ///< --mechanism as given; "" = the plant's own
  std::string sites = "all";                 ///< --sites as given
  std::string side = "left";                 ///< --side as given
  std::vector<RankVariant> variants;         ///< robustness (may be empty)
};

/// Indices of result.sites in listing order (file comment).
std::vector<int> SitesInOrder(const sensitivity::SensitivityResult& result);

/// "NAME (side)".
std::string SiteKey(const sensitivity::SiteSensitivity& site);

/// The JSON document described in the file comment.
nlohmann::json SensitivityJson(const sensitivity::SensitivityModel& model,
                               const sensitivity::SensitivityResult& result,
                               const sensitivity::SensitivitySummary& summary,
                               const sensitivity::SensitivityOptions& options,
                               const SensitivityRunInfo& info);

/// The CSV table described in the file comment.
std::string SensitivityCsv(const sensitivity::SensitivityResult& result);

/// The linkage at the drawing's crank angle with one arrow per site along +p (class
/// "site-arrow", "site-arrow paper" for the paper's sites, data-site and data-side
/// attributes), coloured by W_k: one <svg> element. Empty if the result has no drawing.
std::string LinkageSvg(const sensitivity::SensitivityResult& result);

/// The HTML report: definitions as implemented, the reference condition ("wind tunnel, body
/// held"), the requirement and the actuator class, the linkage drawing with the sites, the
/// ranking by work per correction and each site's verdict in words, the sites reported apart
/// (infeasible, angle, plant geometry, dropped), bar charts of W_k and F̂_k naming every site,
/// large-signal curves, load and wingtip paths of the paper's sites and the top feasible ones,
/// a discrete site × crank-phase map, the robustness table and the closure margins.
HtmlReport SensitivityHtmlReport(const sensitivity::SensitivityModel& model,
                                 const sensitivity::SensitivityResult& result,
                                 const sensitivity::SensitivitySummary& summary,
                                 const sensitivity::SensitivityOptions& options,
                                 const SensitivityRunInfo& info);

}  // namespace primer::report
