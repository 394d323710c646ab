#pragma once

/// @file
/// What `primer simulate --controller mpc` adds about pitch and bank (issue 11, deliverables 7
/// and 8), as JSON for summary.json ("pitch", "bank") and the report.
///
/// - Pitch: the run's pitch against the undisturbed run (control::TrackAngle), how the MPC
///   used its primers (control::MeasurePrimerLimits: time at the stroke ends and at the MPC's
///   rate bound, the symmetric and differential amplitudes), and the symmetric mode's pitch
///   authority at the reference condition.
/// - Pitch authority of site k: ∂M̄_y/∂p_k, the change of the cycle-mean pitch moment of both
///   wings (sensitivity::EvaluateWingCycle, body held at the reference condition — the trim's
///   cycle means when the run starts from the trim, else the plant file's condition —
///   quasi-steady strips, N·m; positive M_y is nose-down) per mm of symmetric change (both
///   wings' p_k moved together), by central differences of ±kAuthorityStepMm; and the roll
///   moment ∂M̄_x per mm of left-minus-right difference, the same way.
/// - Bank: the run's attitude against the MPC's reference R_ref(t) (the shaped, possibly
///   turning bank about the orbit, control::MakeMpcReference), and its roll relative to the
///   undisturbed run against the step target.

#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "control/closed_loop_metrics.h"
#include "control/mpc_controller.h"
#include "plant/plant_model.h"
#include "plant/simulate.h"
#include "plant/trim.h"

namespace primer::cli {

/// Parameter step of the authority's central differences (mm).
inline constexpr double kAuthorityStepMm = 0.1;

/// The authorities of the file comment, per site: {"reference": words, "samples": N,
/// "sites": {name: {"pitch_moment_nm_per_mm_symmetric", "roll_moment_nm_per_mm_difference",
/// "symmetric_stroke_mm": [lo, hi] about nominal, "differential_stroke_mm": the largest |v|
/// with the symmetric mode at nominal}}}. `trim` may be null (the plant file's condition).
nlohmann::json PrimerAuthorityJson(const plant::PlantModel& model, const plant::TrimSummary* trim);

/// AngleTracking as JSON (the per-cycle means as arrays).
nlohmann::json AngleTrackingJson(const control::AngleTracking& tracking);

/// The pitch figures of one MPC run: {"primer_modes", "pitch": AngleTrackingJson,
/// "limits": MeasurePrimerLimits as JSON, per plant command "left L3b" ...}.
nlohmann::json PitchRunJson(const plant::PlantModel& model, const plant::Trajectory& run,
                            const plant::Trajectory& reference, const control::MpcLog& log,
                            const control::MpcOptions& options);

/// The MPC's reference attitude and rates (control::MakeMpcReference) sampled at the times of
/// `run`, as a trajectory (time, quaternion, continuous roll/pitch/yaw, body rates; the other
/// fields zero), so the run can be compared with it sample by sample.
plant::Trajectory ReferenceAttitudeRun(const control::MpcProblem::Reference& reference,
                                       const plant::Trajectory& run);

/// The bank tracking of one MPC run: roll, pitch and yaw against the MPC's reference
/// (`mpc_reference`, ReferenceAttitudeRun) and the attitude error angle |log(R_refᵀ R)|; and the
/// bank as a user sees it, roll minus the undisturbed run's (`orbit`), against the target.
nlohmann::json BankRunJson(const plant::PlantModel& model, const plant::Trajectory& run,
                           const plant::Trajectory& orbit, const plant::Trajectory& mpc_reference,
                           const control::MpcOptions& options);

/// The reference's turn rate at the full bank for --roll-target-turn `turn` ("none": 0;
/// "coordinated": control::CoordinatedTurnRate about the undisturbed run's mean nose axis
/// with its mean velocity over the first gait cycle; free flight only).
/// @throws primer::Error for another value, or "coordinated" on a test stand.
double RollTargetTurnRate(const std::string& turn, const plant::PlantModel& model,
                          const plant::PlantOptions& options, const plant::Trajectory& reference,
                          const control::MpcOptions& mpc);

/// The trimmed orbit as a reference run: the first gait cycle of `run` (which must start on
/// the trim; its cycle is samples_per_cycle = 1/(f Δt) recorded samples, Δt the recording
/// interval, which must divide the period) repeated to `duration_s`, each repeat shifted by
/// the cycle's displacement and crank turn. The open-loop run from the trim leaves the orbit
/// along its unstable modes (|μ| = 4.2 per cycle in pitch for the Aerobat: about 1° off after
/// 2 s); the periodic orbit does not. Returns `run` unchanged if the period is not a whole
/// number of samples or the run is shorter than one cycle.
plant::Trajectory RepeatFirstCycle(const plant::Trajectory& run, double frequency_hz,
                                   double duration_s);

/// The MPC's rate bound |u - p| ≤ lead (m): actuator_margin τ ṗ_max.
double MpcLeadM(const plant::PlantModel& model, const control::MpcOptions& options);

}  // namespace primer::cli
