#pragma once

/// @file
/// Study files: the YAML a person writes to ask for a design study (`primer study FILE`).
/// Every struct here declares its fields once (common/fields.h); the loader, the JSON writer
/// (the study's fingerprint and the options in effect in summary.json), the range check and
/// the schema listing of `primer study --help` and the README all work from those lists.
///
/// Schema (keys; defaults in brackets; lengths mm, angles deg as in the mechanism files):
///
///     name: default                 # required: letters, digits, '_', '-' (reports/<name>/)
///     description: "..."            # [""] free text for the report
///     plant: aerobat                # [aerobat] plant file (relative to this file) or built-in
///     mechanism: ""                 # [""] a mechanism file replacing the plant's own ("": keep)
///     seed: 20240521                # [20240521] seed of the start points and NLopt, >= 0
///     design_space:
///       geometry:                   # [] continuous variables: mechanism parameters + bounds
///         - {name: L2a, lower: 34, upper: 36}
///       candidate_sites: [L3b, L5a, L5b]   # required: length parameters a primer may drive
///       sites_per_wing: 1           # [1] k primers per wing
///       mirrored: true              # [true] the same sites on both wings
///       site_half_range_mm: 0       # [0] range half-width of a site without one (0: stroke / 2)
///     requirement:
///       roll_rate_to_stop_radps: 6  # [6] M_req stops this roll rate within one wingbeat
///       requirement_nm: 0           # [0] or M_req directly (N*m, 0: from the roll rate)
///     screening:                    # the objective and constraints (design/design.h)
///       actuator: micro_servo, num_samples: 60, stroke_samples: 0, peak_sharpness: 100,
///       linearity_tolerance: 0.1, min_transmission_deg: 0, lift_tolerance: 0,
///       thrust_tolerance: 0, gait_tolerance_deg: 2, crank_torque_tolerance: 0.1,
///       gait_deviation_tolerance_deg: 0  # [0] RMS gait change allowed (0: no limit)
///     optimizer:
///       algorithm: LN_COBYLA, local_algorithm: LN_COBYLA, max_evaluations: 200, starts: 1,
///       relative_f_tolerance: 1e-6, relative_x_tolerance: 1e-6, constraint_tolerance: 1e-6,
///       gradient_step: 1e-4, failure_objective: 1000, penalty_weight: 1000,
///       local_max_evaluations: 50
///     validation:
///       top_k: 3                    # [3] finalists flown in closed loop (0: none)
///       controller: mpc             # [pd] the controller that flies them: mpc or pd
///       mpc: {horizon_nodes: 5, mode: real_time, ...}   # control::MpcOptions (primer study --help)
///       pd_gain_factor: 1           # [1] PD gain as a multiple of the one-wingbeat gain
///       pd_roll_angle_gain_per_s: 2.5, pd_kd_m_per_radps2: 0, require_attitude_settle: true
///       scenarios:                  # [roll gimbal kick, free-flight kick from trim]
///         - {name: roll_gimbal_kick, stand: roll_gimbal, trim: false, roll_kick_radps: 6,
///            pitch_kick_radps: 0, yaw_kick_radps: 0, cycles: 5}
///       attitude_band_deg: 2, rate_band_radps: 0.5, time_step_s: 1e-4,
///       controller_period_s: 5e-3
///     compare_with_paper: true      # [true] also screen and validate the paper's sites
///
/// Unknown keys, wrong types and values out of range are errors "file:line:col: field
/// 'a.b': ..." before any work starts; cross-field rules (sites_per_wing <= the number of
/// candidate sites, lower < upper, distinct names) likewise, naming the field.

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/fields.h"
#include "control/mpc_controller.h"

namespace primer::study {

/// The most optimizer tasks (site choices x starts) a study may ask for.
inline constexpr double kMaxStudyTasks = 100000;

/// One continuous design variable: a mechanism parameter and its bounds (file unit).
struct GeometryVariableSpec {
  std::string name;
  double lower = 0.0;
  double upper = 0.0;
  /// Field by field.
  bool operator==(const GeometryVariableSpec&) const = default;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Field("name", &name).Required().Doc("mechanism parameter name"));
    a->Visit(Field("lower", &lower).Required().Doc("lower bound (the parameter's file unit)"));
    a->Visit(Field("upper", &upper).Required().Doc("upper bound, > lower"));
  }
};

/// What the optimizer may change.
struct DesignSpaceSpec {
  std::vector<GeometryVariableSpec> geometry;
  std::vector<std::string> candidate_sites;
  int sites_per_wing = 1;
  bool mirrored = true;
  double site_half_range_mm = 0.0;
  /// Field by field.
  bool operator==(const DesignSpaceSpec&) const = default;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Field("geometry", &geometry).Doc("continuous geometry variables with bounds"));
    a->Visit(Field("candidate_sites", &candidate_sites)
                 .Required()
                 .Doc("length parameters a primer may drive (one is chosen per wing, or k)"));
    a->Visit(Field("sites_per_wing", &sites_per_wing).AtLeast(1).Doc("k primers per wing"));
    a->Visit(Field("mirrored", &mirrored).Doc("the same sites on both wings"));
    a->Visit(Field("site_half_range_mm", &site_half_range_mm)
                 .NonNegative()
                 .Unit("mm")
                 .Doc("primer range half-width of a site without one (0: half the actuator "
                      "stroke, its travel centred on the nominal length)"));
  }
};

/// The correction the primers must produce.
struct RequirementSpec {
  double roll_rate_to_stop_radps = 6.0;
  double requirement_nm = 0.0;
  double max_correction_wingbeats = 0.0;
  /// Field by field.
  bool operator==(const RequirementSpec&) const = default;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Field("roll_rate_to_stop_radps", &roll_rate_to_stop_radps)
                 .Positive()
                 .Unit("rad/s")
                 .Doc("M_req stops this roll rate within one wingbeat"));
    a->Visit(Field("requirement_nm", &requirement_nm)
                 .NonNegative()
                 .Unit("N*m")
                 .Doc("M_req directly (0: from the roll rate and the roll inertia)"));
    a->Visit(Field("max_correction_wingbeats", &max_correction_wingbeats)
                 .NonNegative()
                 .Doc("wingbeats the actuator may take to move the stroke needed at its speed "
                      "limit (the correction_time constraint); 0: no limit"));
  }
};

/// Objective and constraint settings (design::DesignOptions but the requirement).
struct ScreeningSpec {
  std::string actuator = "micro_servo";
  int num_samples = 60;
  int stroke_samples = 0;
  double peak_sharpness = 100.0;
  double linearity_tolerance = 0.1;
  double min_transmission_deg = 0.0;
  double lift_tolerance = 0.0;
  double thrust_tolerance = 0.0;
  double gait_tolerance_deg = 2.0;
  double crank_torque_tolerance = 0.1;
  double gait_deviation_tolerance_deg = 0.0;
  /// Field by field.
  bool operator==(const ScreeningSpec&) const = default;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Field("actuator", &actuator)
                 .Doc("actuator class: micro_servo, voice_coil or a file (studies/actuators/)"));
    a->Visit(Field("num_samples", &num_samples).AtLeast(16).Doc("screening samples per cycle"));
    a->Visit(Field("stroke_samples", &stroke_samples)
                 .NonNegative()
                 .Doc("samples of the cycles re-solved at p0 +- s (0: num_samples)"));
    a->Visit(Field("peak_sharpness", &peak_sharpness).Positive().Doc("kappa of smooth peaks"));
    a->Visit(Field("linearity_tolerance", &linearity_tolerance)
                 .Positive()
                 .Doc("largest linearity error of a feasible site (fraction of M_req)"));
    a->Visit(Field("min_transmission_deg", &min_transmission_deg)
                 .InRange(0.0, 89.999)
                 .Unit("deg")
                 .Doc("least transmission angle allowed (0: the baseline's own)"));
    a->Visit(Field("lift_tolerance", &lift_tolerance)
                 .NonNegative()
                 .Doc("lift shortfall allowed, fraction of the weight"));
    a->Visit(Field("thrust_tolerance", &thrust_tolerance)
                 .NonNegative()
                 .Doc("thrust shortfall allowed, fraction of the weight"));
    a->Visit(Field("gait_tolerance_deg", &gait_tolerance_deg)
                 .Positive()
                 .Unit("deg")
                 .Doc("shoulder stroke and fold within this of the baseline gait"));
    a->Visit(Field("crank_torque_tolerance", &crank_torque_tolerance)
                 .NonNegative()
                 .Doc("peak crank torque allowed above the baseline's, relative"));
    a->Visit(Field("gait_deviation_tolerance_deg", &gait_deviation_tolerance_deg)
                 .NonNegative()
                 .Unit("deg")
                 .Doc("RMS change of the shoulder and distal angles from the baseline gait "
                      "allowed (0: no limit)"));
  }
};

/// The NLopt driver's settings (design::OptimizerOptions).
struct OptimizerSpec {
  std::string algorithm = "LN_COBYLA";
  std::string local_algorithm = "LN_COBYLA";
  int max_evaluations = 200;
  int starts = 1;
  double relative_f_tolerance = 1e-6;
  double relative_x_tolerance = 1e-6;
  double constraint_tolerance = 1e-6;
  double gradient_step = 1e-4;
  double failure_objective = 1e3;
  double penalty_weight = 1e3;
  int local_max_evaluations = 50;
  /// Field by field.
  bool operator==(const OptimizerSpec&) const = default;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Field("algorithm", &algorithm)
                 .OneOf({"GN_ISRES", "GN_DIRECT_L", "GN_CRS2_LM", "G_MLSL_LDS", "LD_SLSQP",
                         "LD_CCSAQ", "LD_MMA", "LN_COBYLA", "LN_BOBYQA"})
                 .Doc("NLopt algorithm"));
    a->Visit(Field("local_algorithm", &local_algorithm)
                 .OneOf({"LD_SLSQP", "LD_CCSAQ", "LD_MMA", "LN_COBYLA", "LN_BOBYQA"})
                 .Doc("local optimizer of G_MLSL_LDS"));
    a->Visit(Field("max_evaluations", &max_evaluations)
                 .AtLeast(1)
                 .Doc("evaluations per start (gradient probes included)"));
    a->Visit(Field("starts", &starts).AtLeast(1).Doc("starts per site choice (multi-start)"));
    a->Visit(Field("relative_f_tolerance", &relative_f_tolerance).Positive());
    a->Visit(Field("relative_x_tolerance", &relative_x_tolerance).Positive());
    a->Visit(Field("constraint_tolerance", &constraint_tolerance).NonNegative());
    a->Visit(Field("gradient_step", &gradient_step)
                 .InRange(1e-12, 0.1)
                 .Doc("central-difference step, relative to each variable's range"));
    a->Visit(Field("failure_objective", &failure_objective)
                 .Positive()
                 .Doc("objective NLopt sees for a failed candidate (units of the baseline's W)"));
    a->Visit(Field("penalty_weight", &penalty_weight)
                 .NonNegative()
                 .Doc("quadratic constraint penalty for algorithms without constraints"));
    a->Visit(Field("local_max_evaluations", &local_max_evaluations).AtLeast(1));
  }
};

/// One disturbance flight of the validation (design::Scenario).
struct ScenarioSpec {
  std::string name = "roll_kick";
  std::string stand = "roll_gimbal";
  bool trim = false;
  double roll_kick_radps = 6.0;
  double pitch_kick_radps = 0.0;
  double yaw_kick_radps = 0.0;
  double cycles = 5.0;
  /// Field by field.
  bool operator==(const ScenarioSpec&) const = default;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Field("name", &name).Required());
    a->Visit(Field("stand", &stand).OneOf({"roll_gimbal", "free"}));
    a->Visit(Field("trim", &trim).Doc("start from the trimmed orbit (free flight only)"));
    a->Visit(Field("roll_kick_radps", &roll_kick_radps).Unit("rad/s"));
    a->Visit(Field("pitch_kick_radps", &pitch_kick_radps).Unit("rad/s"));
    a->Visit(Field("yaw_kick_radps", &yaw_kick_radps).Unit("rad/s"));
    a->Visit(Field("cycles", &cycles).Positive().Doc("flapping periods flown"));
  }
};

/// Closed-loop validation of the finalists (design::ValidationOptions).
struct ValidationSpec {
  int top_k = 3;
  std::string controller = "pd";
  /// The MPC's options when controller is "mpc" (control::MpcOptions, its own field list).
  control::MpcOptions mpc;
  double pd_gain_factor = 1.0;
  double pd_roll_angle_gain_per_s = 2.5;
  double pd_kd_m_per_radps2 = 0.0;
  bool require_attitude_settle = true;
  std::vector<ScenarioSpec> scenarios = {
      {"roll_gimbal_kick", "roll_gimbal", false, 6.0, 0.0, 0.0, 5.0},
      {"free_flight_kick", "free", true, 6.0, 0.0, 0.0, 5.0}};
  double attitude_band_deg = 2.0;
  double rate_band_radps = 0.5;
  double time_step_s = 1e-4;
  double controller_period_s = 5e-3;
  /// Field by field.
  bool operator==(const ValidationSpec&) const = default;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Field("top_k", &top_k).NonNegative().Doc("finalists flown in closed loop"));
    a->Visit(Field("controller", &controller).OneOf({"pd", "mpc"})
                 .Doc("controller of the flights: the collocation MPC or the PD baseline"));
    a->Visit(Field("mpc", &mpc).Doc("the MPC's options (controller: mpc)"));
    a->Visit(Field("pd_gain_factor", &pd_gain_factor)
                 .Positive()
                 .Doc("PD gain as a multiple of the one-wingbeat gain"));
    a->Visit(Field("pd_roll_angle_gain_per_s", &pd_roll_angle_gain_per_s)
                 .NonNegative()
                 .Unit("1/s")
                 .Doc("PD: weight of the bank angle beside the roll rate (0: rate only)"));
    a->Visit(Field("pd_kd_m_per_radps2", &pd_kd_m_per_radps2).NonNegative().Unit("m/(rad/s^2)"));
    a->Visit(Field("require_attitude_settle", &require_attitude_settle)
                 .Doc("a flight that does not settle in attitude fails validation"));
    a->Visit(Field("scenarios", &scenarios).Doc("disturbance flights"));
    a->Visit(Field("attitude_band_deg", &attitude_band_deg).Positive().Unit("deg"));
    a->Visit(Field("rate_band_radps", &rate_band_radps).Positive().Unit("rad/s"));
    a->Visit(Field("time_step_s", &time_step_s).InRange(1e-6, 1e-2).Unit("s"));
    a->Visit(Field("controller_period_s", &controller_period_s).InRange(1e-5, 0.1).Unit("s"));
  }
};

/// A whole study file.
struct StudySpec {
  std::string name;
  std::string description;
  std::string plant = "aerobat";
  std::string mechanism;
  int seed = 20240521;
  DesignSpaceSpec design_space;
  RequirementSpec requirement;
  ScreeningSpec screening;
  OptimizerSpec optimizer;
  ValidationSpec validation;
  bool compare_with_paper = true;
  /// Field by field.
  bool operator==(const StudySpec&) const = default;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Field("name", &name).Required().Doc(
        "study name: letters, digits, '_' and '-'; the default output is reports/<name>/"));
    a->Visit(Field("description", &description).Doc("free text for the report"));
    a->Visit(Field("plant", &plant).Doc(
        "plant file (relative to the study file) or built-in name (aerobat, aerobat_cad)"));
    a->Visit(Field("mechanism", &mechanism)
                 .Doc("mechanism file replacing the plant's own (\"\": the plant's)"));
    a->Visit(Field("seed", &seed).NonNegative().Doc("seed of the start points and of NLopt"));
    a->Visit(Field("design_space", &design_space));
    a->Visit(Field("requirement", &requirement));
    a->Visit(Field("screening", &screening));
    a->Visit(Field("optimizer", &optimizer));
    a->Visit(Field("validation", &validation));
    a->Visit(Field("compare_with_paper", &compare_with_paper)
                 .Doc("also validate the paper's primer sites at the baseline geometry"));
  }

  /// The field rules (CheckFields) and the cross-field rules; false with the field, its
  /// value and the rule in `*why`.
  bool IsValid(std::string* why) const;
};

/// A study file read and checked, with where it came from.
struct StudyFile {
  StudySpec spec;
  std::string file;            ///< the path given
  std::string plant_path;      ///< spec.plant resolved against the file's directory (or built-in)
  std::string mechanism_path;  ///< spec.mechanism resolved likewise ("" if none)
};

/// Parses a study file's text. `file_name` is used in messages and to resolve relative paths.
/// @throws primer::Error "file:line:col: field 'a.b': problem" for a syntax error, an unknown
///   key, a wrong type or a value out of range; "file: field 'a.b' = v, must be ..." for a
///   cross-field rule.
StudyFile ParseStudy(std::string_view yaml_text, std::string_view file_name);

/// Reads and parses a study file (ReadTextFile, then ParseStudy).
StudyFile LoadStudy(std::string_view path);

/// The schema as text (for `primer study --help` and the README): one line per field.
std::string StudySchemaText();

/// The study's canonical settings (FieldsToJson of the spec): the results store's
/// fingerprint and the options in effect in summary.json.
nlohmann::json StudyToJson(const StudySpec& spec);

}  // namespace primer::study
