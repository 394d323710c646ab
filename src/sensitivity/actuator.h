#pragma once

/// @file
/// Actuator classes as data (studies/actuators/*.yaml): what a primer of one hardware class can
/// do, so that a site's holding force, stroke and power can be checked against it
/// (DESIGN.md "Feasible site"). File format (every key required unless marked; unknown keys are
/// errors naming the allowed ones; numbers in the units the key names):
///
///   name: micro_servo            # what --actuator takes
///   description: text            # optional
///   stroke_mm: 20                # > 0, usable travel
///   rated_force_n: 30            # > 0, force it holds and moves continuously
///   peak_force_n: 50             # >= rated_force_n, short-time force
///   max_speed_mmps: 15           # > 0, speed limit when moving
///   stiffness_npmm: 200          # > 0, axial stiffness when holding
///   efficiency: 0.2              # in (0, 1], electrical -> mechanical when moving
///   holding_power_w: 0           # >= 0, electrical power holding the rated force
///   self_locking: true           # true: holds with no power (holding_power_w must be 0)
///   mass_g: 15                   # > 0
///
/// Electrical power as implemented: holding a force F, P_hold = holding_power_w·(F/rated)²
/// (resistive coil heating; 0 for a self-locking screw); moving at the speed limit against F,
/// P_move = F·v_max/efficiency + P_hold.

#include <string>
#include <string_view>
#include <vector>

namespace primer::sensitivity {

/// One actuator class (SI inside).
struct ActuatorClass {
  std::string name;         ///< what --actuator takes, e.g. "micro_servo"
  std::string description;  ///< one line, for reports
  std::string file;  ///< where it came from, for messages
  double stroke_m = 0.0;         ///< usable travel (m)
  double rated_force_n = 0.0;    ///< continuous force (N): the feasibility limit on F̂
  double peak_force_n = 0.0;     ///< short-time force (N), >= rated
  double max_speed_mps = 0.0;    ///< speed limit when moving (m/s)
  double stiffness_npm = 0.0;    ///< axial stiffness when holding (N/m)
  double efficiency = 1.0;       ///< electrical -> mechanical when moving, (0, 1]
  double holding_power_w = 0.0;  ///< electrical power holding the rated force (W)
  bool self_locking = false;     ///< holds with no power (holding_power_w = 0)
  double mass_kg = 0.0;          ///< kg

  /// Electrical power (W) holding force |f| (file comment).
  double HoldingPower(double f) const;
  /// Electrical power (W) moving at max speed against |f| (file comment).
  double MovingPower(double f) const;
};

/// Parses an actuator file's text. @throws primer::Error "file:line:column: field 'x': ..." for
/// any missing, unknown, non-numeric or out-of-range field.
ActuatorClass ParseActuator(std::string_view text, std::string_view file_name);

/// Loads an actuator file, or a built-in class by name (BuiltinActuatorNames()).
/// @throws primer::Error as ParseActuator, or naming the file if it cannot be read.
ActuatorClass LoadActuator(std::string_view path_or_builtin);

/// "micro_servo", "voice_coil": the classes in studies/actuators/, compiled in.
std::vector<std::string> BuiltinActuatorNames();

}  // namespace primer::sensitivity
