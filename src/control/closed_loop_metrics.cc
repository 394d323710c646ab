#include "control/closed_loop_metrics.h"

#include <algorithm>
#include <cmath>
#include <vector>
#include <limits>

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

AngleTracking TrackAngle(const plant::Trajectory& run, const plant::Trajectory& reference,
                         EulerAngle angle, const std::function<double(double)>& target_deg,
                         double frequency_hz) {
  PRIMER_THROW_UNLESS(frequency_hz > 0.0, "TrackAngle: frequency_hz = ", frequency_hz,
                      ", must be > 0");
  AngleTracking r;
  const size_t n = std::min(run.samples.size(), reference.samples.size());
  if (n == 0) return r;
  auto value = [angle](const plant::TrajectorySample& s) {
    switch (angle) {
      case EulerAngle::kRoll:
        return s.roll_deg;
      case EulerAngle::kPitch:
        return s.pitch_deg;
      case EulerAngle::kYaw:
        return s.yaw_deg;
    }
    return std::numeric_limits<double>::quiet_NaN();
  };
  std::vector<double> e(n);
  double sum2 = 0.0, max_abs = 0.0, max_last = 0.0;
  const double t0 = run.samples[0].time_s, t_end = run.samples[n - 1].time_s;
  for (size_t i = 0; i < n; ++i) {
    const double t = run.samples[i].time_s;
    e[i] = value(run.samples[i]) - value(reference.samples[i]) - (target_deg ? target_deg(t) : 0.0);
    sum2 += e[i] * e[i];
    max_abs = std::max(max_abs, std::abs(e[i]));
    if (t >= t_end - 1.0) max_last = std::max(max_last, std::abs(e[i]));
  }
  // Whole cycles [t0 + k/f, t0 + (k + 1)/f) that end by t_end (a sample at the end of the
  // last one is not in it).
  constexpr double kTimeTolerance = 1e-9;  // s, against rounding of the sample times
  const int cycles = static_cast<int>(std::floor((t_end - t0) * frequency_hz + kTimeTolerance));
  size_t i = 0;
  for (int k = 0; k < cycles; ++k) {
    const double end = t0 + (k + 1) / frequency_hz;
    double sum = 0.0;
    int count = 0;
    for (; i < n && run.samples[i].time_s < end - kTimeTolerance; ++i) {
      sum += e[i];
      ++count;
    }
    if (count == 0) continue;
    r.cycle_end_s.push_back(end);
    r.cycle_mean_error_deg.push_back(sum / count);
  }
  r.max_abs_error_deg = max_abs;
  r.rms_error_deg = std::sqrt(sum2 / n);
  r.max_abs_error_last_s_deg = max_last;
  for (double m : r.cycle_mean_error_deg) {
    r.max_abs_cycle_mean_error_deg = std::max(r.max_abs_cycle_mean_error_deg, std::abs(m));
  }
  if (!r.cycle_mean_error_deg.empty()) r.final_cycle_mean_error_deg = r.cycle_mean_error_deg.back();
  return r;
}

PrimerLimitUsage MeasurePrimerLimits(const plant::PlantModel& model, const MpcLog& log,
                                     double lead_m) {
  PRIMER_THROW_UNLESS(lead_m > 0.0, "MeasurePrimerLimits: lead_m = ", lead_m, ", must be > 0");
  const int nu = model.nu(), ns = model.num_sites();
  PrimerLimitUsage u;
  u.at_stroke_fraction = VectorX::Zero(nu);
  u.at_rate_fraction = VectorX::Zero(nu);
  u.max_symmetric_mm = VectorX::Zero(ns);
  u.max_differential_mm = VectorX::Zero(ns);
  const VectorX nominal = model.NominalCommands();
  constexpr double kStrokeTolerance = 1e-9;  // m (1e-6 mm)
  constexpr double kRateTolerance = 1e-3;    // relative to lead
  int any_stroke = 0, any_rate = 0;
  for (const MpcSolveRecord& r : log.solves) {
    PRIMER_THROW_UNLESS(r.command_m.size() == nu && r.primer_m.size() == nu,
                        "MeasurePrimerLimits: a record has commands of size ", r.command_m.size(),
                        " and primer lengths of size ", r.primer_m.size(), ", expected ", nu);
    bool stroke = false, rate = false;
    for (int i = 0; i < nu; ++i) {
      const int k = i % ns;
      const double c = r.command_m[i];
      if (c <= model.site_min(k) + kStrokeTolerance || c >= model.site_max(k) - kStrokeTolerance) {
        u.at_stroke_fraction[i] += 1.0;
        stroke = true;
      }
      if (std::abs(c - r.primer_m[i]) >= (1.0 - kRateTolerance) * lead_m) {
        u.at_rate_fraction[i] += 1.0;
        rate = true;
      }
    }
    for (int k = 0; k < ns; ++k) {
      const double left = r.command_m[k] - nominal[k], right = r.command_m[ns + k] - nominal[ns + k];
      u.max_symmetric_mm[k] = std::max(u.max_symmetric_mm[k], 1e3 * std::abs(0.5 * (left + right)));
      u.max_differential_mm[k] =
          std::max(u.max_differential_mm[k], 1e3 * std::abs(0.5 * (left - right)));
    }
    any_stroke += stroke;
    any_rate += rate;
  }
  u.updates = static_cast<int>(log.solves.size());
  if (u.updates > 0) {
    u.at_stroke_fraction /= u.updates;
    u.at_rate_fraction /= u.updates;
    u.any_at_stroke_fraction = static_cast<double>(any_stroke) / u.updates;
    u.any_at_rate_fraction = static_cast<double>(any_rate) / u.updates;
  }
  return u;
}

}  // namespace primer::control
