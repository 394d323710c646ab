#include "sensitivity/actuator.h"

#include <cmath>
#include <span>

#include "common/builtin_files.h"
#include "common/error.h"
#include "common/yaml_reader.h"

namespace primer::sensitivity {
namespace internal {
// Defined in the generated builtin_actuators.cc (the text of studies/actuators/*.yaml).
std::span<const BuiltinFile> BuiltinActuators();
}  // namespace internal

namespace {

std::string Str(double v) { return ::primer::internal::Concatenate(v); }

double Positive(MapReader& r, std::string_view key, std::string_view file) {
  const YAML::Node node = r.Required(key);
  const double v = ScalarNumber(node, file, r.Field(key));
  if (!(v > 0.0)) FailAt(node, file, r.Field(key), "must be > 0, got " + Str(v));
  return v;
}

}  // namespace

double ActuatorClass::HoldingPower(double f) const {
  if (self_locking) return 0.0;
  const double x = f / rated_force_n;
  return holding_power_w * x * x;
}

double ActuatorClass::MovingPower(double f) const {
  return std::abs(f) * max_speed_mps / efficiency + HoldingPower(f);
}

ActuatorClass ParseActuator(std::string_view text, std::string_view file_name) {
  const std::string file(file_name);
  const YAML::Node root = ParseYaml(text, file);
  MapReader r(root, file, "");
  ActuatorClass a;
  a.file = file;
  a.name = r.String("name");
  a.description = r.OptionalString("description").value_or("");
  a.stroke_m = 1e-3 * Positive(r, "stroke_mm", file);
  a.rated_force_n = Positive(r, "rated_force_n", file);
  {
    const YAML::Node node = r.Required("peak_force_n");
    a.peak_force_n = ScalarNumber(node, file, "peak_force_n");
    if (!(a.peak_force_n >= a.rated_force_n)) {
      FailAt(node, file, "peak_force_n",
             "must be >= rated_force_n (" + Str(a.rated_force_n) + "), got " + Str(a.peak_force_n));
    }
  }
  a.max_speed_mps = 1e-3 * Positive(r, "max_speed_mmps", file);
  a.stiffness_npm = 1e3 * Positive(r, "stiffness_npmm", file);
  {
    const YAML::Node node = r.Required("efficiency");
    a.efficiency = ScalarNumber(node, file, "efficiency");
    if (!(a.efficiency > 0.0 && a.efficiency <= 1.0)) {
      FailAt(node, file, "efficiency", "must be in (0, 1], got " + Str(a.efficiency));
    }
  }
  {
    const YAML::Node node = r.Required("holding_power_w");
    a.holding_power_w = ScalarNumber(node, file, "holding_power_w");
    if (!(a.holding_power_w >= 0.0)) {
      FailAt(node, file, "holding_power_w", "must be >= 0, got " + Str(a.holding_power_w));
    }
    (void)r.Required("self_locking");  // required, read by Bool below
    a.self_locking = r.Bool("self_locking", false);
    if (a.self_locking && a.holding_power_w != 0.0) {
      FailAt(node, file, "holding_power_w",
             "must be 0 for a self-locking actuator (self_locking: true), got " +
                 Str(a.holding_power_w));
    }
  }
  a.mass_kg = 1e-3 * Positive(r, "mass_g", file);
  r.Finish();
  return a;
}

ActuatorClass LoadActuator(std::string_view path_or_builtin) {
  if (const BuiltinFile* b = FindBuiltin(internal::BuiltinActuators(), path_or_builtin)) {
    return ParseActuator(b->text, b->source_path);
  }
  const std::string text = ReadTextFile(path_or_builtin, "actuator file");
  return ParseActuator(text, path_or_builtin);
}

std::vector<std::string> BuiltinActuatorNames() {
  return BuiltinNames(internal::BuiltinActuators());
}

}  // namespace primer::sensitivity
