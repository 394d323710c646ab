#pragma once

/// @file
/// The outputs of `primer simulate`: the trajectory table (CSV), the summary (JSON) and the
/// HTML report with its plots.
///
/// trajectory.csv, one row per recorded sample (every PlantOptions::decimation RK4 steps and
/// the final state), columns in this order (units in the names; angles in degrees, primer
/// lengths in millimetres like the mechanism files, everything else SI):
///   time_s; x_m, y_m, z_m (body CoM, world W: x forward, y left, z up);
///   vx_mps, vy_mps, vz_mps (v_WB_W); roll_deg, pitch_deg, yaw_deg (InitialConditions
///   conventions); p_radps, q_radps, r_radps (body rates, body axes); crank_deg (unwrapped),
///   crank_rate_radps; primer_left_<site>_mm ... then primer_right_<site>_mm ... (lengths),
///   command_left_<site>_mm ... then command_right_<site>_mm ... (commands in effect);
///   shoulder_left_deg, distal_left_deg, shoulder_right_deg, distal_right_deg (θ5, θ6 in the
///   linkage sign); tau_shoulder_left_nm, tau_elbow_left_nm, tau_shoulder_right_nm,
///   tau_elbow_right_nm (constraint torques); motor_torque_nm; aero_fx_n, aero_fy_n,
///   aero_fz_n, aero_mx_nm, aero_my_nm, aero_mz_nm (aerodynamic force and moment about the
///   body CoM, body frame); lift_over_weight; qw, qx, qy, qz (attitude quaternion of R_WB);
///   nose_up, left_up, top_up (world-z components of the body x, y, z axes: the tilt, never
///   jumping); stand_fx_n, stand_fy_n, stand_fz_n, stand_mx_nm, stand_my_nm, stand_mz_nm (the
///   test stand's constraint force and torque on the body, body frame; 0 in free flight);
///   damping_power_w (power dissipated by the joint and body dampers, W).
/// Every row is one instant: states, forces and torques all at time_s. roll/pitch/yaw_deg are
/// continuous (plant::ContinuousAttitude), so pitch may pass 90° and no column jumps by 180°.
///
/// summary.json: duration_s, steps, finite, mean_lift_over_weight, roll_rate_settle_cycles
/// (null if never settled), max_abs_roll_deg, pitch_oscillation_amplitude_deg, tumbled,
/// tumble_time_s (null if not), tumble_reason, wall_time_s (plant/simulate.h
/// SimulationSummary for the definitions), then status, usable (false for a failed or a
/// tumbling run; unusable_reason then says why), message, stand,
/// duration_requested_s, steps_requested, time_step_s, samples, and the run's settings; then
/// the keys of SimulationRunInfo::results (primer simulate: attitude_settle_cycles (null if
/// never settled), attitude_band, peak_bank_error_deg, and with the MPC "mpc": solves,
/// solve_time_p50_s / p99 / max, max_defect, failures, mean_iterations, statuses, jet_code: the
/// machine code of the predictor's Jet passes, control/jet_code.h); then
/// "compare" (--compare: one object per controller, the run first: controller, run,
/// attitude_settle_cycles, roll_rate_settle_cycles (null: never settled),
/// peak_attitude_error_deg, peak_bank_error_deg, max_abs_roll_deg, primer_work_j,
/// peak_primer_force_n, solves, solve_time_p50_s / p99 / max and max_defect (null without a
/// solver), failures, usable, status, duration_s, wall_time_s) and "robustness"
/// (--robustness: one object per row: scenario, kind, kick_radps, flown, note and, when flown,
/// the same metrics); then the keys of SimulationRunInfo::analysis (the MPC's "pitch" and
/// "bank", cli/mpc_flight_analysis.h).

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "control/mpc_controller.h"
#include "plant/plant_model.h"
#include "plant/simulate.h"
#include "report/html_report.h"

namespace primer::report {

/// A flight of the same start by another controller (`primer simulate --compare`), or the
/// run itself, for the report's overlays.
struct ComparedRun {
  std::string controller;  ///< "open_loop", "pd" or "mpc"
  /// The flight's samples; must outlive the report's building (SimulationReport).
  const plant::Trajectory* trajectory = nullptr;
};

/// What `primer simulate` ran with, for the summary and the report.
struct SimulationRunInfo {
  std::string plant_source;         ///< --plant as given: a file path or a built-in name
  std::string controller = "none";  ///< "none", "pd" or "mpc"
  /// Fixed primer settings as given ("left L3b=10.5"); empty = all at nominal.
  std::vector<std::string> primer_settings;
  /// The settings in effect (options, initial conditions, controller gains), written as is
  /// under "settings" in summary.json and shown in the report.
  nlohmann::json settings = nlohmann::json::object();
  /// The test stand in effect, in words (plant::TestStand::Describe).
  std::string stand = "free";
  /// When the run starts from a trimmed orbit: lines describing it and its Floquet
  /// multipliers, shown in the report (empty: not from a trim).
  std::vector<std::string> trim_lines;
  /// Closed-loop results computed by the caller (attitude_settle_cycles, the MPC's solve
  /// statistics, ...), written at the top level of summary.json and listed in the report.
  nlohmann::json results = nlohmann::json::object();
  /// The MPC's per-update records (null unless --controller mpc), for the report's plots.
  const control::MpcLog* mpc_log = nullptr;
  /// The undisturbed run (the same start without the kick, nominal primers), the reference of
  /// the closed-loop metrics; null: none. Drives the report's recovery figures (the seed's
  /// Fig. 4 and Fig. 5) when the run's start differs from it, and of the pitch and bank plots.
  const plant::Trajectory* reference_run = nullptr;
  /// --compare: the run itself first, then each compared controller (same start).
  std::vector<ComparedRun> compared;
  /// --compare: one object per entry of `compared` (closed_loop_flight.h metrics, with
  /// "controller" and "run"), written as "compare" in summary.json; null: no comparison.
  nlohmann::json comparison;
  /// --robustness: one object per row (with "scenario", "kind", "kick_radps", "flown",
  /// "note" and, when flown, the metrics), written as "robustness"; null: no table.
  nlohmann::json robustness;

  /// Pitch and bank of an MPC run (issue 11, deliverables 7 and 8; cli/mpc_flight_analysis.h):
  /// written at the top level of summary.json ("pitch", "bank") and shown in the report's
  /// "Pitch and the primer modes" and "Bank tracking" sections.
  nlohmann::json analysis = nlohmann::json::object();
  /// The MPC's primer modes ("all" or "differential"), and the same flight with the other
  /// setting (--compare-primer-modes; null if not flown) with its modes.
  std::string primer_modes;
  const plant::Trajectory* primer_mode_companion = nullptr;
  std::string companion_primer_modes;
  /// The MPC's reference attitude sampled at the run's times (cli/mpc_flight_analysis.h
  /// ReferenceAttitudeRun; null without a roll target).
  const plant::Trajectory* mpc_reference_run = nullptr;
};

/// The column names of trajectory.csv for a trajectory's primer sites (file comment).
std::vector<std::string> TrajectoryCsvColumns(const std::vector<std::string>& site_names);

/// The trajectory table as CSV text: the header of TrajectoryCsvColumns, then one row per
/// sample. Non-finite values are written as "nan" / "inf".
std::string TrajectoryCsv(const plant::Trajectory& trajectory);

/// The summary as JSON (file comment for the keys).
nlohmann::json SimulationSummaryJson(const plant::SimulationSummary& summary,
                                     const SimulationRunInfo& info);

/// The self-contained report: run metadata, the summary with its definitions, and plots of
/// attitude and body rates against time, primer lengths, aerodynamic force and moment and
/// lift/weight, joint angles, a front view of both wings over the last full cycle, the
/// spanwise circulation over that cycle and the shed vorticity near the tips. A plot whose
/// data the trajectory does not hold is replaced by a note saying so.
/// `model` must be the model the trajectory was simulated with (geometry of the front view,
/// lifting-line stations). Render or Write it with HtmlReportOptions.
HtmlReport SimulationReport(const plant::PlantModel& model, const plant::Trajectory& trajectory,
                            const plant::SimulationSummary& summary, const SimulationRunInfo& info);

}  // namespace primer::report
