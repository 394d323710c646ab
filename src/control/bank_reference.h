#pragma once

/// @file
/// The MPC's bank command as a reference along time (issue 11, deliverable 8: the cost takes
/// R_ref(t) and ω_ref(t), J = Σ c1‖R_refᵀR - I‖²_F + c2‖ω - ω_ref‖²).
///
/// ## Shaping
/// A commanded bank φ_t (rad) from the time t_0 of the first update is not handed to the cost
/// as a step: with a 20 ms horizon the MPC would see a large attitude error it cannot remove
/// within its horizon and would drive the primers to their limits with nothing in the cost
/// that brakes the roll before it overshoots. The reference bank is the critically damped
/// second-order response to the step, time constant T:
///   s = (t - t_0)/T,  φ_ref = φ_t (1 - (1 + s) e^{-s}),  φ̇_ref = φ_t s e^{-s} / T,
///   φ̈_ref = φ_t (1 - s) e^{-s} / T²,
/// the solution of T² φ̈ + 2T φ̇ + φ = φ_t from rest (φ = φ̇ = 0 at t_0): continuous in angle
/// and rate, its rate peaking at φ_t/(e T) at t = t_0 + T, within 2 % of the target from
/// t_0 + 5.83 T on. T = 0 is the step (φ_ref = φ_t, φ̇_ref = 0 from t_0 on); before t_0 the
/// reference is at rest at 0.
///
/// ## The banked reference
/// Around a base reference R_0(t), ω_0(t) (the start attitude on a gimbal, the undisturbed
/// orbit in free flight) the bank is a rotation by φ_ref(t) about a fixed world axis a (the
/// base's mean body x axis, the nose direction): R_ref(t) = Rot(a, φ_ref(t)) R_0(t), and the
/// rates are the kinematically matching ω_ref(t) = ω_0(t) + φ̇_ref(t) R_0(t)ᵀ a (body axes).
/// The orbit's own motion within each gait cycle — the body's inertial pitch oscillation about
/// its y axis, ±17 rad/s of pitch rate — is kept in body axes, as the wings drive it. (Banking
/// about the body x axis instead, R_0(t) Rx(φ), would ask the body to oscillate about a body
/// axis tilted by φ from y: a yaw-rate swing of 17 sin φ rad/s that no primer can make.) For
/// a constant base with a = R_0 e_x the two coincide: R_ref = R_0 Rx(φ_ref), ω_ref = φ̇ e_x.
///
/// ## Turning
/// In free flight a bank with the heading held is a sideslip: the aerodynamic force, which
/// balances the weight on the trimmed orbit (cycle mean m g e_z), turns with the body, and
/// the lateral part of g (Rot(a, φ) e_z - e_z) accelerates the robot sideways (1.3 m/s² at
/// 10° from the Aerobat's trim) with nothing to stop it. A coordinated turn instead turns the
/// heading at the rate that bends the flight path with that force: with the orbit's mean
/// horizontal velocity v_h (speed V_h, lateral unit l = e_z × v_h/V_h),
///   Ω(φ) = g (Rot(a, φ) e_z) · l / V_h  (rad/s about the world vertical),
/// CoordinatedTurnRate. The reference then yaws as well, with the turn rate proportional to
/// the shaped bank, ψ̇_ref = Ω_t φ_ref/φ_t (exact at the target, Ω_t = Ω(φ_t)), so
///   ψ_ref = Ω_t T (s - 2 + (2 + s) e^{-s}) (closed form; Ω_t (t - t_0) for the step),
///   R_ref = Rz(ψ_ref) Rot(a, φ_ref) R_0,  ω_ref = ω_0 + φ̇_ref R_0ᵀ a + ψ̇_ref (Rot(a, φ_ref) R_0)ᵀ e_z.

#include "common/eigen_types.h"
#include "control/mpc_problem.h"

namespace primer::control {

/// The shaped bank at one time (file comment): angle (rad), rate (rad/s), acceleration
/// (rad/s²).
struct ShapedBank {
  double angle_rad = 0.0;
  double rate_radps = 0.0;
  double acceleration_radps2 = 0.0;
};

/// The critically damped second-order shaping of a step to `target_rad` applied at
/// `start_s`, time constant `time_constant_s` (>= 0; 0 the step), at `time_s` (file comment).
/// @throws primer::Error for a negative or non-finite time constant.
ShapedBank ShapeBankCommand(double target_rad, double time_constant_s, double start_s,
                            double time_s);

/// The heading of the turn (file comment, "Turning"): ψ_ref (rad) and ψ̇_ref (rad/s) at
/// `time_s` for the steady turn rate `turn_rate_radps` Ω_t at the target.
/// @throws primer::Error for a negative or non-finite time constant.
ShapedBank ShapeTurnHeading(double turn_rate_radps, double time_constant_s, double start_s,
                            double time_s);

/// The banked reference of the file comment around `base` (non-empty), banking about the
/// world axis `axis_W` (normalized here; must be non-zero), the command shaped from
/// `start_s` with `time_constant_s`, turning at `turn_rate_radps` at the target (0: the
/// heading held). The base is shared by the copies.
/// @throws primer::Error for an empty base, a zero axis or an invalid time constant.
MpcProblem::Reference BankedReference(MpcProblem::Reference base, const Vector3d& axis_W,
                                      double target_rad, double time_constant_s,
                                      double start_s, double turn_rate_radps = 0.0);

/// The coordinated turn rate Ω(φ) of the file comment (rad/s, positive nose-left) for a bank
/// `bank_rad` about `axis_W` with the mean velocity `velocity_W` (m/s) and gravity g (m/s²);
/// 0 without horizontal speed.
double CoordinatedTurnRate(const Vector3d& axis_W, const Vector3d& velocity_W, double gravity_mps2,
                           double bank_rad);

/// The base's mean body x axis (the bank axis) over one gait cycle from `start_s`:
/// the mean of R_0(t) e_x over `samples` (>= 1) evenly spaced times.
Vector3d MeanNoseAxis(const MpcProblem::Reference& base, double start_s, double period_s,
                      int samples = 32);

}  // namespace primer::control
