#pragma once

/// @file
/// Plant files (YAML): the physical data of PlantParameters, in grams, millimetres, degrees
/// and the units the field names state. Read field by field with MapReader: an unknown key, a
/// wrong type, a missing field or an out-of-range value throws primer::Error
/// "file:line:column: field 'a.b': ...".
///
/// Format (every key; `description`, `primer_sites`, `aero` keys and `initial` keys other than
/// those shown as required are optional, with the defaults of PlantParameters):
/// ```yaml
/// name: aerobat
/// description: ...
/// mechanism: aerobat             # built-in mechanism name, or a path relative to this file
/// primer_sites: [L3b, L5a, L5b]  # optional; default every parameter with a primer range
/// body:    {mass_g: 60, inertia_kgm2: [1.875e-5, 1.738e-5, 1.738e-5]}
/// humerus: {mass_g: 2,  inertia_kgm2: [4.17e-7, 8.17e-7, 1.23e-6]}
/// radius:  {mass_g: 4,  inertia_kgm2: [5.63e-6, 1.63e-6, 7.27e-6]}
/// shoulder_offset_x_mm: -42
/// gravity_mps2: 9.81
/// joint_damping: {shoulder_nms_per_rad: 0, elbow_nms_per_rad: 0}
/// body_damping: {roll_nms_per_rad: 0, pitch_nms_per_rad: 0, yaw_nms_per_rad: 0}  # optional
/// crank: {frequency_hz: 10, regulator_gain_per_s: 400}
/// primer_actuator: {time_constant_ms: 10, rate_limit_mmps: 100}
/// aero: {air_density_kgpm3: 1.225, quasi_steady_model: dickinson1999, unsteady_lift: true,
///        circulation_demand: quasi_steady_lift}   # or linear_lift_slope, normal_velocity
/// stand: {type: free}           # optional; or a wind tunnel (a roll gimbal here):
///   # {type: wind_tunnel, freestream_mps: 2.08, free_rotations: [roll]}   ([] holds the body)
/// initial: {forward_speed_mps: 2.08, pitch_deg: 16, roll_deg: 0, yaw_deg: 0, crank_deg: -90,
///           body_rates_radps: [0, 0, 0], position_m: [0, 0, 0], crank_rate_hz: 10,
///           vertical_speed_mps: 0, aero_state: [...]}
/// `vertical_speed_mps` (world z, up positive) and `aero_state` (the 3N unsteady-lift states
/// [G̃; g_1; g_2] in m²/s; absent: zero) are optional; `primer trim` writes both.
/// ```

#include <string>
#include <string_view>
#include <vector>

#include "plant/plant_model.h"

namespace primer::plant {

/// Physical bounds, checked on load and so the same in every command: gravity_mps2 in (0, 100],
/// initial.forward_speed_mps in [0, 100], shoulder_offset_x_mm within +-1000, every mass_g in
/// (0, 1e5].
///
/// Parses plant YAML text; `file_name` is used in messages and to resolve a relative
/// mechanism path. @throws primer::Error naming file, line, column and field.
PlantParameters ParsePlant(std::string_view yaml_text, std::string_view file_name);

/// Loads a plant file, or a built-in plant by name (BuiltinPlantNames(): "aerobat",
/// "aerobat_cad", "aerobat_group"), from any working directory.
/// @throws primer::Error if the file cannot be read or is invalid.
PlantParameters LoadPlant(std::string_view path_or_builtin);

/// Names accepted by LoadPlant as built-ins.
std::vector<std::string> BuiltinPlantNames();

}  // namespace primer::plant
