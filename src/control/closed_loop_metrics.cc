#include "control/closed_loop_metrics.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/error.h"
#include "linkage/linkage.h"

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

double PeakAttitudeErrorDeg(const plant::Trajectory& run, const plant::Trajectory& reference,
                            double roll_target_deg) {
  const size_t n = std::min(run.samples.size(), reference.samples.size());
  if (n == 0) return -1.0;
  double peak = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const plant::TrajectorySample& a = run.samples[i];
    const plant::TrajectorySample& b = reference.samples[i];
    peak = std::max({peak, std::abs(a.roll_deg - b.roll_deg - roll_target_deg),
                     std::abs(a.pitch_deg - b.pitch_deg), std::abs(a.yaw_deg - b.yaw_deg)});
  }
  return peak;
}

PrimerLoads ComputePrimerLoads(const plant::PlantModel& model, const plant::Trajectory& run) {
  const linkage::Linkage& L = model.linkage();
  linkage::LinkageWorkspace ws(L);
  std::vector<int> params;
  for (int k = 0; k < model.num_sites(); ++k) params.push_back(model.site_parameter(k));
  std::vector<int> sorted = params;
  std::sort(sorted.begin(), sorted.end());
  ws.SetDerivativeParameters(sorted);
  const int i5 = model.shoulder_angle(), i6 = model.distal_angle();
  const int ns = model.num_sites();
  const int n = static_cast<int>(run.samples.size());
  std::vector<Eigen::Matrix<double, 2, plant::kMaxPrimerSites>> force(n);
  PrimerLoads out;
  out.work_j = 0.0;
  out.peak_force_n = 0.0;
  VectorX p = L.nominal_parameters();
  for (int i = 0; i < n; ++i) {
    const plant::TrajectorySample& s = run.samples[i];
    force[i].setZero();
    for (int w = 0; w < 2; ++w) {
      for (int k = 0; k < ns; ++k) p[params[k]] = s.primer_length_m(w, k);
      if (linkage::Solve(L, p, s.crank_rad, s.crank_rate_radps, 0.0, true, &ws) !=
          Termination::kConverged) {
        continue;
      }
      const double g5 = s.joint_torque_nm(w, 0) - s.joint_torque_nm(w, 1);
      const double g6 = s.joint_torque_nm(w, 1);
      for (int k = 0; k < ns; ++k) {
        const double f = g5 * ws.d_angle(i5)[params[k]] + g6 * ws.d_angle(i6)[params[k]];
        force[i](w, k) = f;
        out.peak_force_n = std::max(out.peak_force_n, std::abs(f));
      }
    }
    if (i > 0) {
      const plant::TrajectorySample& a = run.samples[i - 1];
      for (int w = 0; w < 2; ++w) {
        for (int k = 0; k < ns; ++k) {
          const double dp = s.primer_length_m(w, k) - a.primer_length_m(w, k);
          out.work_j += std::abs(0.5 * (force[i](w, k) + force[i - 1](w, k)) * dp);
        }
      }
    }
  }
  return out;
}

}  // namespace primer::control
