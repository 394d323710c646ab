#include "control/roll_rate_pd.h"

#include <cmath>
#include <memory>

#include "common/error.h"

namespace primer::control {
namespace {

std::string Str(double v) { return ::primer::internal::Concatenate(v); }

}  // namespace

bool RollRatePdOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& field, double v, const std::string& rule) {
    if (why != nullptr) *why = "RollRatePdOptions: " + field + " = " + Str(v) + ", must be " + rule;
    return false;
  };
  if (!std::isfinite(kp_m_per_radps)) return fail("kp_m_per_radps", kp_m_per_radps, "finite");
  if (!(std::isfinite(kd_m_per_radps2) && kd_m_per_radps2 >= 0.0)) {
    return fail("kd_m_per_radps2", kd_m_per_radps2, ">= 0");
  }
  if (!std::isfinite(target_roll_rate_radps)) {
    return fail("target_roll_rate_radps", target_roll_rate_radps, "finite");
  }
  if (site.empty()) {
    if (why != nullptr) *why = "RollRatePdOptions: site is empty, must name a primer site";
    return false;
  }
  return true;
}

plant::Controller MakeRollRatePd(const plant::PlantModel& model, const RollRatePdOptions& options) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  int site = -1;
  std::string known;
  for (int k = 0; k < model.num_sites(); ++k) {
    if (model.site_name(k) == options.site) site = k;
    known += (known.empty() ? "" : ", ") + model.site_name(k);
  }
  PRIMER_THROW_UNLESS(site >= 0, "RollRatePdOptions: site = '", options.site,
                      "' is not a primer site (known: ", known, ")");
  const VectorX nominal = model.NominalCommands();
  const int ns = model.num_sites();
  struct State {
    bool first = true;
    double last_time = 0.0, last_rate = 0.0;
  };
  auto state = std::make_shared<State>();
  return [nominal, ns, site, options, state](double t, const Eigen::Ref<const VectorX>& x,
                                             Eigen::Ref<VectorX> u) {
    const double p = x[plant::StateLayout::kBodyRate];
    double p_dot = 0.0;
    if (!state->first && t > state->last_time) {
      p_dot = (p - state->last_rate) / (t - state->last_time);
    }
    state->first = false;
    state->last_time = t;
    state->last_rate = p;
    const double delta = options.kp_m_per_radps * (options.target_roll_rate_radps - p) -
                         options.kd_m_per_radps2 * p_dot;
    u = nominal;
    u[site] += 0.5 * delta;
    u[ns + site] -= 0.5 * delta;
  };
}

}  // namespace primer::control
