#pragma once

/// @file
/// The continuous optimal-control problem that src/control transcribes and solves:
///
///   minimize    ∫ ½‖r(t, x, u)‖² dt   (or Σ_nodes ½‖r(t_i, x_i, u_i)‖², the seed's Eq. 2)
///   subject to  ẋ = f(t, x, u),
///               x_lower ≤ x ≤ x_upper, u_lower ≤ u ≤ u_upper,   |u̇| ≤ u_rate_max,
///               P_x x + P_u u ≤ p at the nodes (linear path constraints),
///               x(t0) = x_initial, x(t0 + T) = x_final (component-wise; NaN = free),
///               T fixed, or free in [duration_lower, duration_upper].
///
/// The dynamics f and the stage residual r come from an OptimalControlProblem with their
/// Jacobians; the limits and boundary conditions from OcpConstraints. The transcription is in
/// hermite_simpson.h.

#include <limits>
#include <string>

#include <Eigen/Core>

#include "common/eigen_types.h"

namespace primer::control {

/// Dynamics and least-squares stage cost of an optimal-control problem, with their Jacobians.
/// Implementations must be deterministic and may keep scratch space (hence the non-const
/// evaluation functions); one instance is used by one solver at a time.
class OptimalControlProblem {
 public:
  virtual ~OptimalControlProblem() = default;

  /// State size nx (>= 1).
  virtual int nx() const = 0;
  /// Control size nu (>= 1).
  virtual int nu() const = 0;
  /// Stage residual size nr (>= 1).
  virtual int nr() const = 0;
  /// True if f and r do not depend on t (required for a free final time).
  virtual bool IsTimeInvariant() const { return false; }

  /// f = ẋ(t, x, u) (size nx). If f_x / f_u are non-null they are pre-sized nx x nx and
  /// nx x nu and receive ∂f/∂x and ∂f/∂u. x: size nx, u: size nu.
  virtual void Dynamics(double t, const Eigen::Ref<const VectorX>& x,
                        const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> f,
                        MatrixX* f_x, MatrixX* f_u) = 0;

  /// r(t, x, u) (size nr), the stage residual whose half squared norm is the stage cost. If
  /// r_x / r_u are non-null they are pre-sized nr x nx and nr x nu and receive its Jacobians.
  virtual void StageResidual(double t, const Eigen::Ref<const VectorX>& x,
                             const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> r,
                             MatrixX* r_x, MatrixX* r_u) = 0;
};

/// Limits and boundary conditions of an optimal-control problem. Vectors left empty mean
/// "none" (no bound, free boundary value); a component may be ±infinity (no bound) or, for the
/// boundary conditions, NaN (free).
struct OcpConstraints {
  /// Start time t0 (s).
  double initial_time = 0.0;
  /// Horizon T (s, > 0): fixed, or the initial guess when free_final_time.
  double duration = 1.0;
  /// If true, T is a decision variable in [duration_lower, duration_upper] (s, > 0). Requires
  /// OptimalControlProblem::IsTimeInvariant().
  bool free_final_time = false;
  double duration_lower = 1e-3;
  double duration_upper = 1e3;
  /// State bounds at the nodes (size nx or empty).
  VectorX x_lower, x_upper;
  /// Control bounds at the nodes (size nu or empty).
  VectorX u_lower, u_upper;
  /// Rate limit |u_{k+1} - u_k| / h ≤ u_rate_max (units of u per s, > 0; size nu or empty).
  /// Exact for the piecewise-linear controls of the transcription.
  VectorX u_rate_max;
  /// Linear path constraints at every node: path_state x_k + path_control u_k ≤ path_upper
  /// (path_state: rows x nx or empty, path_control: rows x nu or empty, path_upper: size rows;
  /// all empty for none). E.g. keeping a rate-limited actuator in its linear range,
  /// |u - p| ≤ τ r, which the linearized dynamics would otherwise mispredict.
  MatrixX path_state, path_control;
  VectorX path_upper;
  /// x(t0) component-wise (size nx or empty; NaN = free).
  VectorX x_initial;
  /// x(t0 + T) component-wise (size nx or empty; NaN = free).
  VectorX x_final;

  /// Checks sizes against nx, nu and the rules above; names the field, its value and the rule.
  bool IsValid(int nx, int nu, std::string* why) const;
};

}  // namespace primer::control
