#pragma once

/// @file
/// What `primer trim` writes: trim.json (the orbit, its residual, the cycle-mean forces and
/// moments, the Floquet multipliers with their names) from a plant::TrimSummary.

#include <string>

#include <nlohmann/json.hpp>

#include "plant/plant_model.h"
#include "plant/trim.h"
#include "report/html_report.h"

namespace primer::report {

/// The trim as JSON: "termination", "usable", "message", "orbit" (state at the section,
/// cycle means: speed, flight_path_deg, descent_rate_mps, pitch), "orbit_residual",
/// "shooting" (iterations, evaluations, residuals, backend), "cycle_mean" (aero force in
/// world and body frame, moment about the body CoM, lift/weight, motor torque and power),
/// "floquet" (every multiplier: re, im, magnitude, cycles_to_double (null if neutral),
/// stability, longitudinal, name, description, dominant states with shares) and
/// "definitions" (what each quantity means, in words). `plant_source` is what --plant named.
nlohmann::json TrimJson(const plant::PlantModel& model, const plant::TrimSummary& trim,
                        const std::string& plant_source);

/// The trim as a self-contained HTML page (no plots): the orbit in words and as a table, the
/// cycle-mean forces, every Floquet multiplier with its name and dominant states, and the
/// definitions of trim.json.
HtmlReport TrimReport(const plant::PlantModel& model, const plant::TrimSummary& trim,
                      const std::string& plant_source);

}  // namespace primer::report
