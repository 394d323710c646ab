#pragma once

/// @file
/// How a closed-loop run recovers from a disturbance, measured against the undisturbed run
/// (the same start without the kick, primers at nominal): in free flight the attitude and the
/// rates oscillate within every gait cycle (pitch ±16°, pitch rate ±17 rad/s on the trimmed
/// orbit), so "back to the target" means back to that orbit, not to constant angles. On the
/// roll gimbal the undisturbed run has zero bank and the reference is the constant start.

#include <optional>

#include "plant/plant_model.h"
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

}  // namespace primer::control
