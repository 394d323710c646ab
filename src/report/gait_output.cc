#include "report/gait_output.h"

#include <cmath>
#include <sstream>

#include "common/units.h"

namespace primer::report {

using linkage::Gait;
using linkage::GaitOptions;
using linkage::GaitSummary;
using linkage::Linkage;

std::string GaitCsv(const Linkage& linkage, const Gait& gait, int num_samples) {
  const int input = linkage.mechanism().input_link;
  const int na = linkage.num_angles();
  const std::vector<std::string>& names = linkage.angle_names();
  std::ostringstream out;
  out.precision(10);
  out << "crank_deg";
  for (int a = 0; a < na; ++a) {
    if (a != input) out << "," << names[a] << "_deg";
  }
  for (int a = 0; a < na; ++a) out << "," << names[a] << "_rate_deg_s";
  for (int a = 0; a < na; ++a) out << "," << names[a] << "_accel_deg_s2";
  out << "\n";
  for (int i = 0; i < num_samples; ++i) {
    out << RadiansToDegrees(gait.crank_angle[i]);
    for (int a = 0; a < na; ++a) {
      if (a != input) out << "," << RadiansToDegrees(gait.angle(i, a));
    }
    for (int a = 0; a < na; ++a) out << "," << RadiansToDegrees(gait.rate(i, a));
    for (int a = 0; a < na; ++a) out << "," << RadiansToDegrees(gait.acceleration(i, a));
    out << "\n";
  }
  return out.str();
}

nlohmann::json GaitSummaryJson(const Linkage& linkage, const Gait& gait,
                               const GaitSummary& summary, const GaitOptions& options,
                               const GaitRunInfo& info) {
  using nlohmann::json;
  json j;
  const linkage::Mechanism& m = linkage.mechanism();
  j["mechanism"] = m.name;
  j["source"] = info.mechanism_source;
  j["status"] = std::string(ToString(summary.termination));
  j["message"] = summary.message;
  j["samples"] = summary.num_samples_requested;
  j["samples_solved"] = summary.num_samples_solved;
  j["frequency_hz"] = info.frequency_hz;
  j["start_crank_deg"] = RadiansToDegrees(options.start_crank_angle);
  j["options"] = FieldsToJson(options);  // every option in effect, from its field list
  if (summary.failed_sample >= 0) {
    j["failed_sample"] = summary.failed_sample;
    j["failed_crank_deg"] = summary.failed_crank_deg;
    j["failed_group"] = summary.failed_group;
  }
  json joints = json::object();
  const int n = summary.num_samples_solved;
  if (n > 0) {
    for (int a = 0; a < linkage.num_angles(); ++a) {
      const auto column = gait.angle.col(a).head(n);
      joints[linkage.angle_names()[a]] = {
          {"min", RadiansToDegrees(column.minCoeff())},
          {"max", RadiansToDegrees(column.maxCoeff())},
          {"range", RadiansToDegrees(column.maxCoeff() - column.minCoeff())}};
    }
  }
  j["joints"] = joints;
  j["max_loop_residual_m"] = summary.max_loop_residual_m;
  j["min_transmission_angle_deg"] = summary.min_transmission_angle_deg;
  j["max_step_change_deg"] = RadiansToDegrees(summary.max_step_change_rad);
  json dyads = json::array();
  for (const linkage::DyadDiagnostics& d : summary.dyads) {
    dyads.push_back({{"dyad", d.dyad},
                     {"min_transmission_angle_deg", d.min_transmission_deg},
                     {"at_crank_deg", d.at_crank_deg},
                     {"near_singular", d.near_singular}});
  }
  j["dyads"] = dyads;
  json parameters = json::object();
  for (const linkage::Parameter& p : m.parameters) {
    json entry = {{"value", p.ToFileUnit(p.value)}, {"unit", std::string(p.file_unit())}};
    if (p.has_primer()) {
      entry["primer"] = {p.ToFileUnit(*p.primer_min), p.ToFileUnit(*p.primer_max)};
    }
    parameters[p.name] = entry;
  }
  j["parameters"] = parameters;
  j["overrides"] = info.overrides;
  j["definitions"] = {
      {"angles", "absolute link angles in the mechanism plane from +x, counter-clockwise "
                 "positive; relative angles are differences (elbow = distal - shoulder)"},
      {"transmission_angle", "acute angle between the two links of a dyad at their common "
                             "joint, in [0, 90] deg; 0 is a dead point"},
      {"max_loop_residual_m", "largest |p_a - p_b| over all joints and samples"}};
  return j;
}

}  // namespace primer::report
