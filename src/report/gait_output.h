#pragma once

/// @file
/// The outputs of `primer gait`: the gait table (CSV) and its summary (JSON).
///
/// CSV columns: `crank_deg`; then `<angle>_deg` for every other output angle of the mechanism
/// (every link angle in file order, then the relative angles such as `elbow_deg`); then
/// `<angle>_rate_deg_s` for every output angle including the crank; then
/// `<angle>_accel_deg_s2` likewise. One row per sample, in sample order.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "linkage/gait.h"
#include "linkage/linkage.h"

namespace primer::report {

/// The gait table as CSV text (header + one row per solved sample).
std::string GaitCsv(const linkage::Linkage& linkage, const linkage::Gait& gait,
                    int num_samples);

/// What `primer gait` ran with, for the summary.
struct GaitRunInfo {
  std::string mechanism_source;          ///< file path or built-in name
  std::vector<std::string> overrides;    ///< the --set assignments, as given
  double frequency_hz = 10.0;
};

/// The summary: per output angle `min`/`max` (deg) under "joints", `max_loop_residual_m`,
/// `min_transmission_angle_deg`, per-dyad diagnostics, status and message, the options and
/// the parameter values in effect (file units).
nlohmann::json GaitSummaryJson(const linkage::Linkage& linkage, const linkage::Gait& gait,
                               const linkage::GaitSummary& summary,
                               const linkage::GaitOptions& options, const GaitRunInfo& info);

}  // namespace primer::report
