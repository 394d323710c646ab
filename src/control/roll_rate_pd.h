#pragma once

/// @file
/// The roll-rate PD baseline (moved here from src/plant: the plant knows only a command source,
/// plant::Controller).

#include <string>

#include "plant/plant_model.h"
#include "plant/simulate.h"

namespace primer::control {

/// Roll-rate PD baseline on the left/right primer difference of one site:
///   δ = kp (p_target - p) - kd ṗ,  u_left = u_nom + δ/2,  u_right = u_nom - δ/2  (clamped by
/// the actuator to the stroke range), other sites at nominal; ṗ from successive calls.
struct RollRatePdOptions {
  std::string site = "L3b";  ///< primer site (a PlantModel::site_name)
  /// Proportional gain (m per rad/s). The sign is set so that positive δ opposes positive
  /// roll rate on the Aerobat (from the simulated roll moment per mm of L3b difference).
  double kp_m_per_radps = 1e-3;
  double kd_m_per_radps2 = 0.0;  ///< derivative gain (m per rad/s²), >= 0
  double target_roll_rate_radps = 0.0;
  /// True if usable; else false and `why` names the field, value and rule.
  bool IsValid(std::string* why) const;
};

/// A plant::Controller implementing RollRatePdOptions (holds its own derivative state).
/// @throws primer::Error for invalid options or an unknown site (listing the known ones).
plant::Controller MakeRollRatePd(const plant::PlantModel& model, const RollRatePdOptions& options);

}  // namespace primer::control
