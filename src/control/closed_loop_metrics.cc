#include "control/closed_loop_metrics.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"

namespace primer::control {

std::optional<double> AttitudeSettleCycles(const plant::Trajectory& run,
                                           const plant::Trajectory& reference,
                                           double roll_target_deg, const AttitudeBand& band,
                                           double frequency_hz) {
  PRIMER_THROW_UNLESS(band.angle_deg > 0.0 && band.rate_radps > 0.0,
                      "AttitudeBand: angle_deg = ", band.angle_deg, ", rate_radps = ",
                      band.rate_radps, ", both must be > 0");
  PRIMER_THROW_UNLESS(frequency_hz > 0.0, "AttitudeSettleCycles: frequency_hz = ", frequency_hz,
                      ", must be > 0");
  const size_t n = std::min(run.samples.size(), reference.samples.size());
  if (n == 0) return std::nullopt;
  auto inside = [&](size_t i) {
    const plant::TrajectorySample& a = run.samples[i];
    const plant::TrajectorySample& b = reference.samples[i];
    if (!(std::abs(a.roll_deg - b.roll_deg - roll_target_deg) <= band.angle_deg)) return false;
    if (!(std::abs(a.pitch_deg - b.pitch_deg) <= band.angle_deg)) return false;
    if (!(std::abs(a.yaw_deg - b.yaw_deg) <= band.angle_deg)) return false;
    return ((a.body_rates_radps - b.body_rates_radps).cwiseAbs().array() <= band.rate_radps)
        .all();
  };
  if (!inside(n - 1)) return std::nullopt;
  size_t first = n - 1;
  while (first > 0 && inside(first - 1)) --first;
  return first == 0 ? 0.0 : frequency_hz * run.samples[first].time_s;
}

double PeakBankErrorDeg(const plant::Trajectory& run, const plant::Trajectory& reference) {
  const size_t n = std::min(run.samples.size(), reference.samples.size());
  if (n == 0) return -1.0;
  double peak = 0.0;
  for (size_t i = 0; i < n; ++i) {
    peak = std::max(peak, std::abs(run.samples[i].roll_deg - reference.samples[i].roll_deg));
  }
  return peak;
}

}  // namespace primer::control
