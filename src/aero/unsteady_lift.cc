#include "aero/unsteady_lift.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/LU>

#include "common/error.h"

namespace primer::aero {
namespace {

template <typename... Parts>
bool Fail(std::string* why, Parts&&... parts) {
  if (why != nullptr) *why = ::primer::internal::Concatenate(std::forward<Parts>(parts)...);
  return false;
}

// Below this reciprocal condition estimate the collocation is treated as singular: the
// stations cannot resolve N modes (e.g. two stations at the same θ).
constexpr double kMinReciprocalCondition = 1e-12;

}  // namespace

double WagnerCoefficients::Phi(double s) const {
  return 1.0 - a1 * std::exp(-eps1 * s) - a2 * std::exp(-eps2 * s);
}

bool LiftingLineGeometry::IsValid(std::string* why) const {
  if (!(std::isfinite(span_m) && span_m > 0.0)) {
    return Fail(why, "LiftingLineGeometry: span_m = ", span_m, ", must be finite and > 0");
  }
  const std::size_t n = station_y_m.size();
  if (n < 1) return Fail(why, "LiftingLineGeometry: station_y_m is empty, must have >= 1 entry");
  if (chord_m.size() != n) {
    return Fail(why, "LiftingLineGeometry: chord_m has ", chord_m.size(), " entries, must have ",
                n, " (one per station)");
  }
  if (width_m.size() != n) {
    return Fail(why, "LiftingLineGeometry: width_m has ", width_m.size(), " entries, must have ",
                n, " (one per station)");
  }
  for (std::size_t j = 0; j < n; ++j) {
    if (!(std::isfinite(station_y_m[j]) && std::abs(station_y_m[j]) < 0.5 * span_m)) {
      return Fail(why, "LiftingLineGeometry: station_y_m[", j, "] = ", station_y_m[j],
                  ", must satisfy |y| < span_m/2 = ", 0.5 * span_m);
    }
    if (!(std::isfinite(chord_m[j]) && chord_m[j] > 0.0)) {
      return Fail(why, "LiftingLineGeometry: chord_m[", j, "] = ", chord_m[j], ", must be > 0");
    }
    if (!(std::isfinite(width_m[j]) && width_m[j] > 0.0)) {
      return Fail(why, "LiftingLineGeometry: width_m[", j, "] = ", width_m[j], ", must be > 0");
    }
    for (std::size_t k = 0; k < j; ++k) {
      if (station_y_m[k] == station_y_m[j]) {
        return Fail(why, "LiftingLineGeometry: station_y_m[", j, "] = ", station_y_m[j],
                    ", must differ from station_y_m[", k, "]");
      }
    }
  }
  return true;
}

bool UnsteadyLiftOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!CheckFields(*this, &problem)) return Fail(why, "UnsteadyLiftOptions: ", problem);
  // Φ(0) in [0, 1): the step response starts between nothing and the full steady value.
  if (!(wagner.psi0() >= 0.0 && wagner.psi0() < 1.0)) {
    return Fail(why, "UnsteadyLiftOptions: wagner.a1 + wagner.a2 = ", wagner.a1 + wagner.a2,
                ", must be in (0, 1] (Phi(0) = 1 - a1 - a2 in [0, 1))");
  }
  return true;
}

UnsteadyLiftModel::UnsteadyLiftModel(const LiftingLineGeometry& geometry,
                                     const UnsteadyLiftOptions& options)
    : geometry_(geometry), options_(options) {
  // A bad PRIMER_AERO_CODE is refused here, before any evaluation (aero_code.h).
  internal::ActiveAeroKernels();
  std::string why;
  PRIMER_THROW_UNLESS(geometry.IsValid(&why), why);
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  const int n = static_cast<int>(geometry.station_y_m.size());
  num_stations_ = n;
  const double half_span = 0.5 * geometry.span_m;
  const double a0 = options.lift_slope_per_rad;
  theta_.resize(n);
  semichord_.resize(n);
  sine_.resize(n, n);
  induction_.resize(n, n);
  for (int j = 0; j < n; ++j) {
    theta_[j] = std::acos(geometry.station_y_m[j] / half_span);
    semichord_[j] = 0.5 * geometry.chord_m[j];
    const double sin_theta = std::sin(theta_[j]);
    for (int m = 1; m <= n; ++m) {
      const double s = std::sin(m * theta_[j]);
      sine_(j, m - 1) = s;
      // Eq. (3): K_jn = a0 c_j n sin(nθ_j) / (4 b sin θ_j).
      induction_(j, m - 1) = a0 * geometry.chord_m[j] * m * s / (4.0 * geometry.span_m * sin_theta);
    }
  }
  const MatrixX collocation = sine_ + options.wagner.psi0() * induction_;
  const Eigen::PartialPivLU<MatrixX> lu(collocation);
  const double rcond = lu.rcond();
  PRIMER_THROW_UNLESS(rcond > kMinReciprocalCondition,
                      "UnsteadyLiftModel: the lifting-line collocation matrix of the ", n,
                      " stations is singular (reciprocal condition ", rcond,
                      ", must be > ", kMinReciprocalCondition,
                      "); station_y_m must resolve ", n, " modes");
  collocation_inverse_ = lu.inverse();
  induction_times_inverse_ = induction_ * collocation_inverse_;
}

StateSpace StateSpaceMatrices(const UnsteadyLiftModel& model,
                              const Eigen::Ref<const VectorX>& speed) {
  const int n = model.num_stations();
  PRIMER_THROW_UNLESS(speed.size() == n, "StateSpaceMatrices: speed has ", speed.size(),
                      " entries, must have ", n);
  for (int j = 0; j < n; ++j) {
    PRIMER_THROW_UNLESS(std::isfinite(speed[j]) && speed[j] >= 0.0, "StateSpaceMatrices: speed[",
                        j, "] = ", speed[j], ", must be finite and >= 0");
  }
  const WagnerCoefficients& w = model.options().wagner;
  const double rho = model.options().air_density_kgpm3;
  const MatrixX& p = model.collocation_inverse();
  const MatrixX& k = model.induction();
  const VectorX rate = speed.cwiseQuotient(model.semichord());  // U_j / b_j
  const MatrixX lambda1 = (w.eps1 * rate).asDiagonal();
  const MatrixX lambda2 = (w.eps2 * rate).asDiagonal();
  const MatrixX lag_sum = w.a1 * lambda1 + w.a2 * lambda2;
  const MatrixX r = MatrixX::Identity(n, n) - w.psi0() * model.induction_times_inverse();
  StateSpace ss;
  ss.a = MatrixX::Zero(3 * n, 3 * n);
  ss.a.block(0, 0, n, n) = -p * lag_sum * k;
  ss.a.block(0, n, n, n) = -w.a1 * p * lambda1;
  ss.a.block(0, 2 * n, n, n) = -w.a2 * p * lambda2;
  ss.a.block(n, 0, n, n) = -lambda1 * k;
  ss.a.block(n, n, n, n) = -lambda1;
  ss.a.block(2 * n, 0, n, n) = -lambda2 * k;
  ss.a.block(2 * n, 2 * n, n, n) = -lambda2;
  ss.b.resize(3 * n, n);
  ss.b.block(0, 0, n, n) = p * lag_sum * r;
  ss.b.block(n, 0, n, n) = lambda1 * r;
  ss.b.block(2 * n, 0, n, n) = lambda2 * r;
  VectorX output_scale(n);
  for (int j = 0; j < n; ++j) output_scale[j] = rho * speed[j] * model.geometry().width_m[j];
  ss.c = MatrixX::Zero(n, 3 * n);
  ss.c.block(0, 0, n, n) = output_scale.asDiagonal() * model.sine();
  ss.d = w.psi0() * output_scale.asDiagonal() * model.sine() * p;
  return ss;
}

VectorX SteadyModes(const UnsteadyLiftModel& model, const Eigen::Ref<const VectorX>& demand) {
  const int n = model.num_stations();
  PRIMER_THROW_UNLESS(demand.size() == n, "SteadyModes: demand has ", demand.size(),
                      " entries, must have ", n);
  const MatrixX steady = model.sine() + model.induction();
  return steady.partialPivLu().solve(demand);
}

VectorX SteadyState(const UnsteadyLiftModel& model, const Eigen::Ref<const VectorX>& demand) {
  const int n = model.num_stations();
  const VectorX modes = SteadyModes(model, demand);
  const VectorX effective = demand - model.induction() * modes;
  VectorX state(3 * n);
  state.head(n) = modes - model.options().wagner.psi0() * model.collocation_inverse() * demand;
  state.segment(n, n) = effective;
  state.segment(2 * n, n) = effective;
  return state;
}

void EvaluateCirculation(const UnsteadyLiftModel& model, const Eigen::Ref<const VectorX>& modes,
                         double y_m, double* circulation, double* circulation_dy) {
  const int n = model.num_stations();
  const double half_span = 0.5 * model.geometry().span_m;
  PRIMER_THROW_UNLESS(modes.size() == n, "EvaluateCirculation: modes has ", modes.size(),
                      " entries, must have ", n);
  PRIMER_THROW_UNLESS(std::isfinite(y_m) && std::abs(y_m) < half_span, "EvaluateCirculation: y_m = ",
                      y_m, ", must satisfy |y| < span/2 = ", half_span);
  const double theta = std::acos(y_m / half_span);
  double gamma = 0.0, dgamma_dtheta = 0.0;
  for (int m = 1; m <= n; ++m) {
    gamma += modes[m - 1] * std::sin(m * theta);
    dgamma_dtheta += modes[m - 1] * m * std::cos(m * theta);
  }
  *circulation = gamma;
  // dθ/dy = -1 / ((b/2) sin θ).
  *circulation_dy = -dgamma_dtheta / (half_span * std::sin(theta));
}

VectorX DimensionlessModeAmplitudes(const UnsteadyLiftModel& model,
                                    const Eigen::Ref<const VectorX>& modes,
                                    double reference_speed_mps) {
  PRIMER_THROW_UNLESS(modes.size() == model.num_stations(), "DimensionlessModeAmplitudes: modes has ",
                      modes.size(), " entries, must have ", model.num_stations());
  PRIMER_THROW_UNLESS(std::isfinite(reference_speed_mps) && reference_speed_mps > 0.0,
                      "DimensionlessModeAmplitudes: reference_speed_mps = ", reference_speed_mps,
                      ", must be finite and > 0");
  const UnsteadyLiftOptions& o = model.options();
  return modes / (0.5 * o.lift_slope_per_rad * o.root_chord_m * reference_speed_mps);
}

}  // namespace primer::aero
