#pragma once

/// @file
/// How a closed-loop run recovers from a disturbance, measured against the undisturbed run
/// (the same start without the kick, primers at nominal): in free flight the attitude and the
/// rates oscillate within every gait cycle (pitch ±16°, pitch rate ±17 rad/s on the trimmed
/// orbit), so "back to the target" means back to that orbit, not to constant angles. On the
/// roll gimbal the undisturbed run has zero bank and the reference is the constant start.

#include <functional>
#include <optional>
#include <vector>

#include "plant/plant_model.h"
#include "control/mpc_controller.h"
#include "plant/simulate.h"

namespace primer::control {

/// The settle band.
struct AttitudeBand {
  /// |roll - roll_ref - roll_target|, |pitch - pitch_ref| and |yaw - yaw_ref| (deg, > 0).
  double angle_deg = 2.0;
  /// |ω_i - ω_ref,i| for each body rate (rad/s, > 0).
  double rate_radps = 0.5;
};

/// f × the earliest time after which every sample of `run` is within `band` of `reference`
/// (sample by sample: both recorded with the same time step and decimation; the shorter
/// length is used) with the bank offset by roll_target_deg; 0 if always; nullopt if the last
/// sample is outside (never settled) or there are no samples. frequency_hz: the gait
/// frequency f (> 0).
std::optional<double> AttitudeSettleCycles(const plant::Trajectory& run,
                                           const plant::Trajectory& reference,
                                           double roll_target_deg, const AttitudeBand& band,
                                           double frequency_hz);

/// Largest |roll - roll_ref| over the run (deg), sample by sample as above; -1 if empty.
double PeakBankErrorDeg(const plant::Trajectory& run, const plant::Trajectory& reference);

/// Largest attitude deviation over the run (deg): the maximum over samples and axes of
/// |roll - roll_ref - roll_target_deg|, |pitch - pitch_ref| and |yaw - yaw_ref| (the angles of
/// AttitudeSettleCycles' band), sample by sample as there; -1 if empty.
double PeakAttitudeErrorDeg(const plant::Trajectory& run, const plant::Trajectory& reference,
                            double roll_target_deg);

/// What the primers did along a run (design/validation.h uses the same definitions).
struct PrimerLoads {
  /// Σ over sites, wings and successive samples of |F̄_k Δp_k| (J): F̄_k the trapezoid mean of
  /// the primer force at the two samples, Δp_k the length change between them.
  double work_j = -1.0;
  /// max over samples, sites and wings of |F_k| (N), F_k = G·∂θ/∂p_k, G = (τ_s - τ_e, τ_e) the
  /// generalized forces on (θ5, θ6) from the plant's joint constraint torques, ∂θ/∂p from the
  /// linkage at the sample's crank angle and primer lengths: the force the primer holds by
  /// virtual work. A sample whose linkage does not close counts as zero force.
  double peak_force_n = -1.0;
};

/// PrimerLoads of `run` (samples of a flight of `model`); both 0 for an empty run.
PrimerLoads ComputePrimerLoads(const plant::PlantModel& model, const plant::Trajectory& run);
/// One Euler angle of a run against a target along time (issue 11, deliverables 7 and 8).
/// The error e(t) = angle(t) - angle_ref(t) - target(t) sample by sample (run and reference
/// recorded alike, the shorter length used), angle_ref of the undisturbed run, in degrees.
/// Within each gait cycle the free body's attitude oscillates with the wings (pitch ±16°), so
/// besides the samples the error is also taken as its mean over each whole gait cycle from
/// the start (t in [k/f, (k+1)/f)): what the cycle-averaged attitude does.
struct AngleTracking {
  double max_abs_error_deg = -1.0;   ///< max |e| over the samples
  double rms_error_deg = -1.0;       ///< RMS of e over the samples
  /// Max |e| over the samples of the last second (or of the run if it is shorter).
  double max_abs_error_last_s_deg = -1.0;
  /// Per whole gait cycle: its end time (s) and the mean of e over it (deg).
  std::vector<double> cycle_end_s, cycle_mean_error_deg;
  double max_abs_cycle_mean_error_deg = -1.0;  ///< over the whole cycles (-1 if none)
  double final_cycle_mean_error_deg = 0.0;     ///< the last whole cycle's mean (0 if none)
};

/// Which Euler angle AngleTracking compares.
enum class EulerAngle { kRoll, kPitch, kYaw };

/// The tracking of `angle` (file comment above). `target_deg` (may be empty: 0) is the
/// commanded offset along time (deg); frequency_hz the gait frequency f (> 0).
/// @throws primer::Error for frequency_hz <= 0.
AngleTracking TrackAngle(const plant::Trajectory& run, const plant::Trajectory& reference,
                         EulerAngle angle, const std::function<double(double)>& target_deg,
                         double frequency_hz);

/// How an MPC run used its primers, update by update (issue 11, deliverable 7): the command
/// sent against the stroke ends and against the MPC's rate bound |u - p| ≤ lead (the
/// actuator_margin fraction of τ ṗ_max, MpcOptions), p the primer length measured at the
/// update, and the symmetric and differential mode amplitudes of the commands.
struct PrimerLimitUsage {
  int updates = 0;
  /// Per plant command (left sites, then right): the fraction of updates (0..1) whose command
  /// lies within 1e-6 mm of a stroke end, and whose |u - p| is within 0.1 % of lead.
  VectorX at_stroke_fraction, at_rate_fraction;
  /// The fraction of updates with any command at a stroke end / at the rate bound.
  double any_at_stroke_fraction = 0.0, any_at_rate_fraction = 0.0;
  /// Per site, the largest |(u_L + u_R)/2 - u_nominal| and |(u_L - u_R)/2| over the updates
  /// (mm): the symmetric and the differential mode of the commands.
  VectorX max_symmetric_mm, max_differential_mm;
};

/// PrimerLimitUsage of `log` on `model` with the MPC's rate bound lead_m (m, > 0).
/// @throws primer::Error for lead_m <= 0 or a record of the wrong size.
PrimerLimitUsage MeasurePrimerLimits(const plant::PlantModel& model, const MpcLog& log,
                                     double lead_m);

}  // namespace primer::control
