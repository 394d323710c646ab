#pragma once

/// @file
/// Mechanism files (YAML). Lengths in millimetres and angles in degrees, as published; the
/// loaded Mechanism is SI. Every field is validated: an unknown key, a wrong type, a missing
/// field, an unknown name or a bad value throws primer::Error whose message starts with
/// "file:line:column:" and names the field.
///
/// Format (every key shown; `description`, `primer`, `initial_deg`, `relative_angles` and
/// `reference_crank_deg` are optional):
/// ```yaml
/// name: fourbar
/// description: a crank-rocker
/// parameters:                 # name: {value, unit: mm|deg, primer: [min, max], description}
///   a: {value: 20, unit: mm}
///   gx: {value: 50, unit: mm}
/// ground:                     # name: [x, y]  (expressions over length parameters, or 0)
///   O: [0, 0]
///   C: [gx, 0]
/// links:                      # name: {angle: output name, initial_deg, points: {name: [x, y]}}
///   crank: {angle: crank, points: {pivot: [0, 0], tip: [a, 0]}}
///   ...
/// joints:                     # revolute joints, each pinning two points: [body.point, body.point]
///   - [ground.O, crank.pivot]
/// input: crank                # the crank link; its frame angle is the input angle
/// reference_crank_deg: -90    # where initial_deg values hold (default -90)
/// relative_angles:            # name: [plus, minus] -> angle(plus) - angle(minus)
///   elbow: [distal, shoulder]
/// ```
/// Point coordinates are numbers (only 0 is allowed as a bare number for a length) or
/// expressions such as "-L3b*cos(alpha3) + L3c*sin(alpha3)" (expression.h).

#include <string>
#include <string_view>
#include <vector>

#include "linkage/mechanism.h"

namespace primer::linkage {

/// Parses mechanism YAML text. `file_name` is used in messages.
/// @throws primer::Error naming file, line, column and field.
Mechanism ParseMechanism(std::string_view yaml_text, std::string_view file_name);

/// Loads a mechanism file, or a built-in mechanism by name (BuiltinMechanismNames()).
/// @throws primer::Error if the file cannot be read or is invalid.
Mechanism LoadMechanism(std::string_view path_or_builtin);

/// Names accepted by LoadMechanism as built-ins (e.g. "aerobat").
std::vector<std::string> BuiltinMechanismNames();

/// The YAML text of a built-in mechanism. @throws primer::Error for an unknown name.
std::string_view BuiltinMechanismText(std::string_view name);

/// Applies "NAME=VALUE" to one parameter; VALUE is in the parameter's file unit (mm or deg).
/// @throws primer::Error for a malformed assignment, an unknown name (the message lists the
/// known ones) or a value that is not a finite number.
void ApplyOverride(std::string_view assignment, Mechanism* mechanism);

}  // namespace primer::linkage
