#pragma once

/// @file
/// Validation of a finalist (issue 12, deliverable 3): the candidate's own plant (built by
/// DesignProblem::BuildPlantParameters) flies each scenario in closed loop with a controller
/// from a factory, and the metrics come from the plant, not the screening.
///
/// A scenario, as implemented:
/// - Stand: a roll gimbal in the wind tunnel (body translation held, only roll free, the
///   freestream at the plant's forward speed) or free flight.
/// - Initial state: the plant file's initial condition (`trim` off) or the trimmed periodic
///   orbit of the candidate's plant (plant/trim.h, free flight, Floquet off; `trim` on; one trim
///   per ValidateDesign call, shared by its scenarios), then the kick: the
///   body rates (p, q, r) += kick_radps (the seed's 6 rad/s roll kick by default), the stand's
///   held coordinates zeroed (ApplyStand).
/// - Flight: `cycles` flapping periods at the plant's step, the controller called every
///   controller period. An undisturbed run (same start without the kick, nominal commands) is
///   flown alongside as the reference of the pitch attitude.
/// Metrics:
/// - Roll-rate settle cycles: f × the earliest time after which |p| < rate_band_radps to the end
///   (the plant summary's definition with this band); -1 if never.
/// - Attitude settle cycles: f × the earliest time after which the bank |roll| is within
///   attitude_band_deg of 0 and |p| within rate_band_radps and, in free flight, |pitch -
///   pitch_ref(t)| within attitude_band_deg (pitch_ref: the undisturbed run at the same time) and
///   the yaw rate |r| within rate_band_radps, to the end; -1 if never. The heading itself is not
///   held (it is neutral: Floquet multiplier 1, and no primer controller acts on it).
/// - Peak attitude error (deg): the largest of those attitude deviations over the run.
/// - Primer work (J): Σ over sites, wings and samples of |F_k Δp_k| (F_k the primer force at the
///   sample, Δp_k the length change to the next sample, trapezoid mean of F).
/// - Peak primer force (N): max over samples, sites and wings of |F_k|, F_k = -τᵀ ∂θ/∂p_k at the
///   sample's crank angle and primer lengths (τ the plant's joint constraint torques, ∂θ/∂p from
///   the linkage): the force the primer holds by virtual work, from the plant's own loads.
/// - Controller call times (s): 50th, 90th, 99th percentile and max of the wall time of each
///   controller call; solver failures from the controller's own counter (0 if it has none) and
///   exceptions it threw.
/// - Flight series (ScenarioResult::series): the flown trajectory decimated to at most
///   ValidationOptions::series_points samples (DecimateFlight), for the report's plots.
/// Status: kConverged if every scenario flew its duration without tumbling, its roll rate
/// settled and (require_attitude_settle) its attitude settled; otherwise the first failure's
/// Termination (kNoProgress for "did not settle") and a reason naming the scenario.
/// A design never throws out of ValidateDesign for a numerical outcome (no assembly, a trim that
/// fails, a diverging plant, a failing controller): they are statuses with reasons.

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/termination.h"
#include "control/mpc_controller.h"
#include "control/roll_rate_pd.h"
#include "design/design.h"
#include "plant/plant_model.h"
#include "plant/simulate.h"

namespace primer::design {

/// A controller made for one validation flight.
struct ControllerHandle {
  std::string name;              ///< e.g. "pd", "mpc"
  plant::Controller controller;  ///< required
  /// Solver failures so far (e.g. the MPC's log), or empty if the controller has no solver.
  std::function<int()> failures;
};

/// What a factory knows about the flight it makes a controller for.
struct ControllerContext {
  const plant::PlantModel* model = nullptr;      ///< the candidate's plant
  const plant::PlantOptions* options = nullptr;  ///< the flight's plant options (stand, step)
  const Evaluation* evaluation = nullptr;        ///< the candidate's screening (site signs)
  double roll_rate_radps = 0.0;  ///< ω0 of the requirement (DesignOptions)
  /// The undisturbed flight from the same start (free flight only; null on the gimbal),
  /// flown one wingbeat past the scenario's end so that a predictive controller's horizon
  /// stays on it: the attitude and rates a free-flight controller should hold.
  std::shared_ptr<const plant::Trajectory> reference_run;
};

/// Makes a controller for a flight; may throw primer::Error (recorded as a failure).
using ControllerFactory = std::function<ControllerHandle(const ControllerContext& context)>;

/// Options of the PD baseline factory.
struct PdFactoryOptions {
  /// Gain as a multiple of the one-wingbeat gain: kp = gain_factor · s_1 / ω0 (m per rad/s),
  /// s_1 the first site's stroke needed and ω0 the requirement's roll rate, the sign that of
  /// the site's ∂M̄x/∂p; restores the roll rate with a time constant of about one wingbeat in
  /// the cycle-mean linear estimate. > 0.
  double gain_factor = 1.0;
  double kd_m_per_radps2 = 0.0;  ///< >= 0
  /// a (1/s, >= 0): the law becomes δ = -kp (p + a·roll) - kd ṗ (roll = atan2(R_WB(2,1),
  /// R_WB(2,2)), the bank), so the roll angle returns too; 0.25 f gives critical damping of the
  /// cycle-mean loop with the one-wingbeat rate gain. 0: exactly control::MakeRollRatePd (rate
  /// only, which stops the roll but leaves the bank it reached).
  double roll_angle_gain_per_s = 2.5;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("gain_factor", &gain_factor).Positive()
                 .Doc("multiple of the one-wingbeat roll-rate gain"));
    a->Visit(Field("kd_m_per_radps2", &kd_m_per_radps2).NonNegative().Unit("m/(rad/s^2)"));
    a->Visit(Field("roll_angle_gain_per_s", &roll_angle_gain_per_s).NonNegative().Unit("1/s")
                 .Doc("bank feedback; 0: control::MakeRollRatePd"));
  }
  /// True if usable; else false and "PdFactoryOptions: <field> = <value>, must be <rule>".
  bool IsValid(std::string* why) const;
};

/// The PD baseline on the candidate's first site, gain and sign from its screening
/// (PdFactoryOptions); control::MakeRollRatePd itself when roll_angle_gain_per_s = 0 (and the
/// site's sign lets its kd >= 0 act the same way: kd = 0 or kp > 0), else the same law here.
/// @throws primer::Error for invalid options.
ControllerFactory MakePdFactory(const PdFactoryOptions& options = {});

/// The collocation MPC of src/control (control::MakeMpcController) with `options`: on the
/// roll gimbal it holds the attitude at the start's (roll 0) with zero rates; in free flight it
/// tracks the context's undisturbed reference run. Its failures are the updates whose solve
/// failed (control::MpcLog::Failures). @throws primer::Error for invalid options.
ControllerFactory MakeMpcFactory(const control::MpcOptions& options = {});

/// A validation flight's time series, decimated (DecimateFlight): column vectors of equal
/// length, one entry per kept sample of the flown trajectory.
struct FlightSeries {
  std::vector<std::string> site_names;  ///< the plant's primer sites (the length columns)
  std::vector<double> time_s;
  /// Attitude errors (deg) against the reference: roll = bank - bank_ref (bank =
  /// atan2(R_WB(2,1), R_WB(2,2)), as the metrics), pitch and yaw from the samples'
  /// continuous Euler angles.
  std::vector<double> roll_error_deg, pitch_error_deg, yaw_error_deg;
  std::vector<double> roll_rate_radps;  ///< p, body frame
  /// Primer lengths (m) [site][sample], left and right wing.
  std::vector<std::vector<double>> left_length_m, right_length_m;
  bool empty() const { return time_s.empty(); }
  bool operator==(const FlightSeries&) const = default;
};

/// The series of `flight` at most `max_points` samples (>= 2; fewer if the flight has fewer):
/// sample indices round(k (n-1) / (m-1)), k = 0..m-1, m = min(n, max_points), so the first and
/// last samples are always kept. `reference` (the undisturbed run, same time step) gives the
/// attitude the errors are measured against at the same sample index (its last sample past its
/// end); null (the roll gimbal) means bank 0 and the flight's first pitch and yaw.
/// An empty flight gives an empty series. @throws primer::Error if max_points < 2.
FlightSeries DecimateFlight(const plant::Trajectory& flight, const plant::Trajectory* reference,
                            int max_points);

/// The sample indices DecimateFlight keeps of an n-sample flight (same rule).
std::vector<int> DecimatedIndices(int n, int max_points);

/// Where a scenario flies.
enum class ScenarioStand { kRollGimbal, kFree };
/// "roll_gimbal" / "free".
std::string_view ToString(ScenarioStand stand);
/// @throws primer::Error naming the text and the valid values.
ScenarioStand ScenarioStandFromString(std::string_view text);

/// One disturbance flight (file comment).
struct Scenario {
  std::string name = "roll_kick";
  ScenarioStand stand = ScenarioStand::kRollGimbal;
  /// Start from the trimmed orbit (free flight only; a roll gimbal starts from the plant's
  /// initial condition).
  bool trim = false;
  /// Body-rate kick (p, q, r) added to the start (rad/s), finite.
  double roll_kick_radps = 6.0;
  double pitch_kick_radps = 0.0;
  double yaw_kick_radps = 0.0;
  /// Flapping periods flown, > 0.
  double cycles = 5.0;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("name", &name));
    a->Visit(Field("stand", &stand).Enum({{"roll_gimbal", ScenarioStand::kRollGimbal},
                                          {"free", ScenarioStand::kFree}}));
    a->Visit(Field("trim", &trim).Doc("start from the trimmed orbit (free flight)"));
    a->Visit(Field("roll_kick_radps", &roll_kick_radps).Unit("rad/s"));
    a->Visit(Field("pitch_kick_radps", &pitch_kick_radps).Unit("rad/s"));
    a->Visit(Field("yaw_kick_radps", &yaw_kick_radps).Unit("rad/s"));
    a->Visit(Field("cycles", &cycles).Positive().Doc("flapping periods flown"));
  }
};

/// Options of ValidateDesign.
struct ValidationOptions {
  /// The default: the 6 rad/s roll kick on the roll gimbal and in free flight from trim.
  std::vector<Scenario> scenarios = {
      {"roll_gimbal_kick", ScenarioStand::kRollGimbal, false, 6.0, 0.0, 0.0, 5.0},
      {"free_flight_kick", ScenarioStand::kFree, true, 6.0, 0.0, 0.0, 5.0}};
  double attitude_band_deg = 2.0;  ///< > 0
  double rate_band_radps = 0.5;    ///< > 0
  /// RK4 step (s) and controller period (s) of the flights (PlantOptions).
  double time_step_s = 1e-4;
  double controller_period_s = 5e-3;
  /// A scenario that does not settle in attitude fails validation (the roll rate must settle
  /// always).
  bool require_attitude_settle = true;
  /// Samples kept of each flight for the report (FlightSeries); 0: none kept, else >= 2.
  int series_points = 300;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("scenarios", &scenarios));
    a->Visit(Field("attitude_band_deg", &attitude_band_deg).Positive().Unit("deg"));
    a->Visit(Field("rate_band_radps", &rate_band_radps).Positive().Unit("rad/s"));
    a->Visit(Field("time_step_s", &time_step_s).Above(0.0).AtMost(1e-2).Unit("s"));
    a->Visit(Field("controller_period_s", &controller_period_s).Positive().Unit("s"));
    a->Visit(Field("require_attitude_settle", &require_attitude_settle));
    a->Visit(Field("series_points", &series_points).NonNegative()
                 .Doc("samples kept of each flight for the report; 0: none"));
  }
  /// True if usable; else false and "ValidationOptions: <field> = <value>, must be <rule>".
  bool IsValid(std::string* why) const;
};

/// One scenario's metrics (file comment; sentinels -1).
struct ScenarioResult {
  std::string name;
  Termination status = Termination::kNotRun;
  std::string reason;
  double duration_s = -1.0;
  double roll_rate_settle_cycles = -1.0;
  double attitude_settle_cycles = -1.0;
  double peak_attitude_error_deg = -1.0;
  double primer_work_j = -1.0;
  double peak_primer_force_n = -1.0;
  double solve_time_p50_s = -1.0, solve_time_p90_s = -1.0, solve_time_p99_s = -1.0,
         solve_time_max_s = -1.0;
  int controller_calls = 0;
  int solver_failures = 0;
  bool tumbled = false;
  double trim_orbit_residual = -1.0;  ///< if started from trim
  double wall_time_s = -1.0;
  /// The flight, decimated (empty if it did not fly or series_points = 0). Not a Serialize
  /// field: the study writes it as columns (study/design_study.h).
  FlightSeries series;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("name", &name));
    a->Visit(Field("status", &status).Enum(AllTerminations(), [](Termination t) { return ToString(t); }));
    a->Visit(Field("reason", &reason));
    a->Visit(Field("duration_s", &duration_s).AllowInfinity().AllowNan().Unit("s"));
    a->Visit(Field("roll_rate_settle_cycles", &roll_rate_settle_cycles).AllowInfinity().AllowNan().Doc("-1: never"));
    a->Visit(Field("attitude_settle_cycles", &attitude_settle_cycles).AllowInfinity().AllowNan().Doc("-1: never"));
    a->Visit(Field("peak_attitude_error_deg", &peak_attitude_error_deg).AllowInfinity().AllowNan().Unit("deg"));
    a->Visit(Field("primer_work_j", &primer_work_j).AllowInfinity().AllowNan().Unit("J"));
    a->Visit(Field("peak_primer_force_n", &peak_primer_force_n).AllowInfinity().AllowNan().Unit("N"));
    a->Visit(Field("solve_time_p50_s", &solve_time_p50_s).AllowInfinity().AllowNan().Unit("s"));
    a->Visit(Field("solve_time_p90_s", &solve_time_p90_s).AllowInfinity().AllowNan().Unit("s"));
    a->Visit(Field("solve_time_p99_s", &solve_time_p99_s).AllowInfinity().AllowNan().Unit("s"));
    a->Visit(Field("solve_time_max_s", &solve_time_max_s).AllowInfinity().AllowNan().Unit("s"));
    a->Visit(Field("controller_calls", &controller_calls));
    a->Visit(Field("solver_failures", &solver_failures));
    a->Visit(Field("tumbled", &tumbled));
    a->Visit(Field("trim_orbit_residual", &trim_orbit_residual).AllowInfinity().AllowNan());
    a->Visit(Field("wall_time_s", &wall_time_s).AllowInfinity().AllowNan().Unit("s"));
  }
};

/// What ValidateDesign found.
struct ValidationResult {
  Termination status = Termination::kNotRun;  ///< file comment
  std::string reason;
  std::string controller;  ///< ControllerHandle::name
  std::vector<ScenarioResult> scenarios;
  /// Worst over the scenarios (the largest settle cycles, errors, work and force; -1 if a
  /// scenario did not settle).
  double worst_attitude_settle_cycles = -1.0;
  double worst_peak_attitude_error_deg = -1.0;
  double total_primer_work_j = -1.0;
  double peak_primer_force_n = -1.0;
  double wall_time_s = -1.0;
  bool IsUsable() const { return status == Termination::kConverged; }

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("status", &status).Enum(AllTerminations(), [](Termination t) { return ToString(t); }));
    a->Visit(Field("reason", &reason));
    a->Visit(Field("controller", &controller));
    a->Visit(Field("scenarios", &scenarios));
    a->Visit(Field("worst_attitude_settle_cycles", &worst_attitude_settle_cycles).AllowInfinity().AllowNan());
    a->Visit(Field("worst_peak_attitude_error_deg", &worst_peak_attitude_error_deg).AllowInfinity().AllowNan().Unit("deg"));
    a->Visit(Field("total_primer_work_j", &total_primer_work_j).AllowInfinity().AllowNan().Unit("J"));
    a->Visit(Field("peak_primer_force_n", &peak_primer_force_n).AllowInfinity().AllowNan().Unit("N"));
    a->Visit(Field("wall_time_s", &wall_time_s).AllowInfinity().AllowNan().Unit("s"));
  }
  std::string BriefReport() const;
};

/// Validates a candidate (file comment); evaluates its screening first (for the factory).
/// `flights` (if not null) receives each flown scenario's full trajectory and its reference
/// (empty on the gimbal), by scenario name (tests).
/// @throws primer::Error for invalid options, a malformed candidate (DesignProblem::Evaluate) or
///   an empty factory.
struct FlownScenario {
  std::string name;
  plant::Trajectory flight, reference;
};
ValidationResult ValidateDesign(const DesignProblem& problem, const Candidate& candidate,
                                const ValidationOptions& options,
                                const ControllerFactory& factory,
                                std::vector<FlownScenario>* flights = nullptr);

}  // namespace primer::design
