#pragma once

/// @file
/// Closed-loop flights for comparisons and robustness tables (issue 11, deliverables 6 and 9):
/// one disturbed start flown with a chosen controller (open loop, the roll-rate PD baseline or
/// the collocation MPC), measured against the undisturbed run (closed_loop_metrics.h).
///
/// A flight, as implemented (FlyClosedLoop):
/// - the undisturbed run: x0_reference (the same start without the kick) with the nominal
///   primer commands, over the duration (plus the MPC's horizon when the MPC flies, so that its
///   reference stays on the run); it is the reference of every metric, and in free flight the
///   MPC tracks its attitude and rates (TrackTrajectory); on a test stand the MPC holds the
///   constant reference of mpc_controller.h (roll_target_deg, the start's pitch and yaw);
/// - the disturbed run from x0 with the controller, over the duration;
/// - the metrics (ClosedLoopMetrics).
///
/// A robustness table (RobustnessScenarios, FlyRobustness): the run's start kicked by roll
/// rates of several sizes and both signs, a pitch-rate and a yaw-rate kick (Δω added to the
/// undisturbed start's body rates, then the stand's held rates zeroed; a kick about an axis the
/// stand holds is listed and not flown), and the plant variants flown with the seed's +6 rad/s
/// roll kick: the other mass sets of the built-in plants (aerobat: the group's simulation set;
/// aerobat_cad: the CAD set — body, humerus, radius and the shoulder offset), each other
/// circulation-demand law of the aerodynamics, and the body damping switched (the group's
/// (0.01, 0.05, 0.01) N·m·s/rad if the plant has none, else none). Each variant starts from its
/// own start: the plant file's initial condition, or its own trimmed orbit.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/eigen_types.h"
#include "control/closed_loop_metrics.h"
#include "control/mpc_controller.h"
#include "control/roll_rate_pd.h"
#include "plant/plant_model.h"
#include "plant/simulate.h"

namespace primer::control {

/// Which controller flies.
enum class FlightController { kOpenLoop, kRollRatePd, kMpc };
/// "open_loop" / "pd" / "mpc".
std::string_view ToString(FlightController controller);
/// Inverse of ToString; "none" is accepted for kOpenLoop (the --controller spelling).
/// @throws primer::Error naming the text and the valid values.
FlightController FlightControllerFromString(std::string_view text);

/// How a flight is controlled.
struct FlightSetup {
  FlightController controller = FlightController::kMpc;
  /// kOpenLoop: the fixed commands (m, size nu); empty: PlantModel::NominalCommands.
  VectorX open_loop_commands_m;
  RollRatePdOptions pd;  ///< kRollRatePd
  MpcOptions mpc;        ///< kMpc (its roll_target_deg is the target of every metric)
  AttitudeBand band;     ///< the settle band of the metrics
};

/// What a closed-loop run did, against the undisturbed run (closed_loop_metrics.h).
struct ClosedLoopMetrics {
  /// AttitudeSettleCycles (nullopt: never settled).
  std::optional<double> attitude_settle_cycles;
  /// plant::SimulationSummary::roll_rate_settle_cycles (|p| < 0.5 rad/s to the end).
  std::optional<double> roll_rate_settle_cycles;
  double peak_attitude_error_deg = -1.0;  ///< PeakAttitudeErrorDeg
  double peak_bank_error_deg = -1.0;      ///< PeakBankErrorDeg
  double max_abs_roll_deg = -1.0;         ///< plant::SimulationSummary::max_abs_roll_deg
  PrimerLoads primer;                     ///< ComputePrimerLoads (work, peak force)
  /// The MPC's solves (0 and -1 for the other controllers): count, time quantiles (s),
  /// failures (MpcLog::Failures), largest defect.
  int solves = 0;
  double solve_time_p50_s = -1.0, solve_time_p99_s = -1.0, solve_time_max_s = -1.0;
  int failures = 0;
  double max_defect = -1.0;
  bool usable = false;      ///< plant::SimulationSummary::IsUsable
  std::string status;       ///< "converged", or why the flight is not usable
  double duration_s = -1;   ///< simulated time reached (s)
  double wall_time_s = -1;  ///< wall time of the disturbed run (s)
};

/// The metrics of `run` (summary and trajectory of one flight) against `reference`;
/// `mpc_log` may be null. roll_target_deg offsets the bank as in AttitudeSettleCycles.
ClosedLoopMetrics MeasureClosedLoop(const plant::PlantModel& model,
                                    const plant::SimulationSummary& summary,
                                    const plant::Trajectory& run,
                                    const plant::Trajectory& reference, double roll_target_deg,
                                    const AttitudeBand& band, const MpcLog* mpc_log);

/// One flight and what it did.
struct ClosedLoopFlight {
  FlightController controller = FlightController::kOpenLoop;
  plant::SimulationSummary summary;
  plant::Trajectory trajectory;
  std::shared_ptr<const plant::Trajectory> reference;  ///< the undisturbed run
  MpcLog mpc_log;                                      ///< kMpc only
  ClosedLoopMetrics metrics;
};

/// Flies `setup` from x0 (size nx; the disturbed start, held coordinates zero) for duration_s
/// (> 0) and measures it against `reference` (the undisturbed run, as the file comment; flown
/// here from x0_reference when null). Numerical outcomes (a diverging or tumbling flight) are
/// in the summary and metrics, never thrown.
/// @throws primer::Error for invalid options or states (plant::Simulate, MakeRollRatePd,
///   MakeMpcController).
ClosedLoopFlight FlyClosedLoop(const plant::PlantModel& model, const plant::PlantOptions& options,
                               const Eigen::Ref<const VectorX>& x0,
                               const Eigen::Ref<const VectorX>& x0_reference, double duration_s,
                               const FlightSetup& setup,
                               std::shared_ptr<const plant::Trajectory> reference = nullptr);

/// One row of a robustness table (file comment).
struct RobustnessScenario {
  std::string name;  ///< e.g. "roll kick +6 rad/s", "mass set: CAD (aerobat_cad)"
  std::string kind;  ///< "kick" or "plant"
  Vector3d kick_radps = Vector3d::Zero();  ///< Δ(p, q, r) added to the undisturbed start
  /// The variant's plant; null: the run's plant.
  std::shared_ptr<const plant::PlantParameters> plant;
  /// Why the row is not flown (a kick about an axis the stand holds); empty: flown.
  std::string skipped;
};

/// The default rows (file comment): roll kicks of ±roll_kicks_radps (each > 0), pitch and
/// yaw kicks of pitch_yaw_kick_radps, then the plant variants of `base` with the +6 rad/s roll
/// kick. Rows whose kick the stand holds get `skipped`; a variant equal to `base` is left out.
/// @throws primer::Error if a built-in plant cannot be loaded (a broken build).
std::vector<RobustnessScenario> RobustnessScenarios(const plant::PlantParameters& base,
                                                    const plant::TestStand& stand,
                                                    const std::vector<double>& roll_kicks_radps,
                                                    double pitch_yaw_kick_radps);

/// The seed's roll kick (rad/s) that the plant-variant rows fly.
inline constexpr double kVariantRollKickRadps = 6.0;

/// A robustness row's result.
struct RobustnessRow {
  std::string name, kind;
  Vector3d kick_radps = Vector3d::Zero();
  bool flown = false;
  std::string note;  ///< why not flown, or what failed before the flight (no trim)
  /// The undisturbed start the row flew from, before its kick (size nx; empty if not flown).
  VectorX start_state;
  ClosedLoopMetrics metrics;
};

/// Where the rows start: the plant file's initial condition (kFile) or each plant's own
/// trimmed orbit (kTrim, free flight only; a variant that cannot be trimmed is a row with a
/// note, not flown).
enum class RobustnessStart { kFile, kTrim };

/// Flies every scenario with `setup` for duration_s. Rows of the run's plant (`model`) start
/// from x0_reference (the run's undisturbed start); a variant builds its own model and start.
/// `progress` (may be null) is called before each row with its index and name.
/// @throws primer::Error for invalid options.
std::vector<RobustnessRow> FlyRobustness(
    const plant::PlantModel& model, const plant::PlantOptions& options,
    const Eigen::Ref<const VectorX>& x0_reference, RobustnessStart start, double duration_s,
    const FlightSetup& setup, const std::vector<RobustnessScenario>& scenarios,
    const std::function<void(int, const std::string&)>& progress = nullptr);

}  // namespace primer::control
