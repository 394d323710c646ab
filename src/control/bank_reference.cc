#include "control/bank_reference.h"

#include <cmath>
#include <utility>

#include <Eigen/Geometry>

#include "common/error.h"

namespace primer::control {

ShapedBank ShapeBankCommand(double target_rad, double time_constant_s, double start_s,
                            double time_s) {
  PRIMER_THROW_UNLESS(std::isfinite(time_constant_s) && time_constant_s >= 0.0,
                      "ShapeBankCommand: time_constant_s = ", time_constant_s, ", must be >= 0");
  ShapedBank b;
  if (time_s < start_s) return b;
  if (time_constant_s == 0.0) {
    b.angle_rad = target_rad;
    return b;
  }
  const double s = (time_s - start_s) / time_constant_s;
  const double e = std::exp(-s);
  b.angle_rad = target_rad * (1.0 - (1.0 + s) * e);
  b.rate_radps = target_rad * s * e / time_constant_s;
  b.acceleration_radps2 = target_rad * (1.0 - s) * e / (time_constant_s * time_constant_s);
  return b;
}

ShapedBank ShapeTurnHeading(double turn_rate_radps, double time_constant_s, double start_s,
                            double time_s) {
  PRIMER_THROW_UNLESS(std::isfinite(time_constant_s) && time_constant_s >= 0.0,
                      "ShapeTurnHeading: time_constant_s = ", time_constant_s, ", must be >= 0");
  ShapedBank h;
  if (time_s < start_s) return h;
  if (time_constant_s == 0.0) {
    h.angle_rad = turn_rate_radps * (time_s - start_s);
    h.rate_radps = turn_rate_radps;
    return h;
  }
  // ψ̇ = Ω φ_ref/φ_t, and ∫_0^S (1 - (1 + s) e^{-s}) ds = S - 2 + (2 + S) e^{-S}.
  const double s = (time_s - start_s) / time_constant_s;
  const double e = std::exp(-s);
  h.angle_rad = turn_rate_radps * time_constant_s * (s - 2.0 + (2.0 + s) * e);
  h.rate_radps = turn_rate_radps * (1.0 - (1.0 + s) * e);
  h.acceleration_radps2 = turn_rate_radps * s * e / time_constant_s;
  return h;
}

MpcProblem::Reference BankedReference(MpcProblem::Reference base, const Vector3d& axis_W,
                                      double target_rad, double time_constant_s,
                                      double start_s, double turn_rate_radps) {
  PRIMER_THROW_UNLESS(static_cast<bool>(base), "BankedReference: empty base reference");
  PRIMER_THROW_UNLESS(axis_W.allFinite() && axis_W.norm() > 0.0,
                      "BankedReference: the bank axis is zero or not finite");
  PRIMER_THROW_UNLESS(std::isfinite(time_constant_s) && time_constant_s >= 0.0,
                      "BankedReference: time_constant_s = ", time_constant_s, ", must be >= 0");
  PRIMER_THROW_UNLESS(std::isfinite(turn_rate_radps), "BankedReference: turn_rate_radps = ",
                      turn_rate_radps, ", must be finite");
  const Vector3d a = axis_W.normalized();
  return [base = std::move(base), a, target_rad, time_constant_s, start_s, turn_rate_radps](
             double t, Matrix3d* attitude, Vector3d* rate) {
    base(t, attitude, rate);
    const ShapedBank b = ShapeBankCommand(target_rad, time_constant_s, start_s, t);
    // ω_ref = ω_0 + φ̇ R_0ᵀ a, with R_0 before the bank is applied.
    *rate += b.rate_radps * (attitude->transpose() * a);
    *attitude = Eigen::AngleAxisd(b.angle_rad, a).toRotationMatrix() * *attitude;
    if (turn_rate_radps != 0.0) {
      const ShapedBank h = ShapeTurnHeading(turn_rate_radps, time_constant_s, start_s, t);
      *rate += h.rate_radps * attitude->row(2).transpose();  // (B R_0)ᵀ e_z
      *attitude = Eigen::AngleAxisd(h.angle_rad, Vector3d::UnitZ()).toRotationMatrix() * *attitude;
    }
  };
}

double CoordinatedTurnRate(const Vector3d& axis_W, const Vector3d& velocity_W, double gravity_mps2,
                           double bank_rad) {
  const Vector3d horizontal(velocity_W[0], velocity_W[1], 0.0);
  const double speed = horizontal.norm();
  if (!(speed > 0.0) || !(axis_W.norm() > 0.0)) return 0.0;
  const Vector3d lateral = Vector3d::UnitZ().cross(horizontal / speed);
  const Vector3d force = Eigen::AngleAxisd(bank_rad, axis_W.normalized()) * Vector3d::UnitZ();
  return gravity_mps2 * force.dot(lateral) / speed;
}

Vector3d MeanNoseAxis(const MpcProblem::Reference& base, double start_s, double period_s,
                      int samples) {
  PRIMER_THROW_UNLESS(samples >= 1 && period_s > 0.0, "MeanNoseAxis: samples = ", samples,
                      ", period_s = ", period_s, ", must be >= 1 and > 0");
  Vector3d sum = Vector3d::Zero();
  for (int i = 0; i < samples; ++i) {
    Matrix3d a;
    Vector3d w;
    base(start_s + period_s * i / samples, &a, &w);
    sum += a.col(0);
  }
  return sum;
}

}  // namespace primer::control
