#include "plant/plant_io.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>

#include "common/units.h"
#include "common/builtin_files.h"
#include "common/yaml_reader.h"
#include "linkage/mechanism_io.h"

namespace primer::plant {

// Defined in the generated builtin_plants.cc (the text of studies/plants/*.yaml).
namespace internal {
std::span<const BuiltinFile> BuiltinPlants();
}  // namespace internal

namespace {

std::string Str(double v) { return ::primer::internal::Concatenate(v); }

enum class Rule { kPositive, kNonNegative, kAny };

class PlantParser {
 public:
  PlantParser(std::string_view file, bool builtin) : file_(file), builtin_(builtin) {}

  PlantParameters Parse(std::string_view text) {
    const YAML::Node root = ParseYaml(text, file_);
    MapReader r(root, file_, "");
    PlantParameters p;
    p.file = file_;
    p.name = r.String("name");
    p.description = r.OptionalString("description").value_or("");
    const YAML::Node mech = r.Required("mechanism");
    p.mechanism = LoadMechanismAt(mech, ScalarText(mech, file_, "mechanism"));
    if (std::optional<YAML::Node> sites = r.Optional("primer_sites")) {
      if (!sites->IsSequence()) FailAt(*sites, file_, "primer_sites", "expected a list of names");
      for (std::size_t i = 0; i < sites->size(); ++i) {
        const std::string field = "primer_sites[" + std::to_string(i) + "]";
        const std::string name = ScalarText((*sites)[i], file_, field);
        const int index = p.mechanism.ParameterIndex(name);
        if (index < 0) FailAt((*sites)[i], file_, field, "no mechanism parameter '" + name + "'");
        if (!p.mechanism.parameters[index].has_primer()) {
          FailAt((*sites)[i], file_, field, "parameter '" + name + "' has no primer range");
        }
        p.primer_sites.push_back(name);
      }
    }
    p.body = Mass(r.Required("body"), "body");
    p.humerus = Mass(r.Required("humerus"), "humerus");
    p.radius = Mass(r.Required("radius"), "radius");
    p.shoulder_offset_x_m = MillimetresToMetres(Num(r, "shoulder_offset_x_mm", Rule::kAny, 1e3));
    p.gravity_mps2 = Num(r, "gravity_mps2", Rule::kPositive, 100.0);
    {
      MapReader d(r.Required("joint_damping"), file_, "joint_damping");
      p.shoulder_damping_nms = Num(d, "shoulder_nms_per_rad", Rule::kNonNegative);
      p.elbow_damping_nms = Num(d, "elbow_nms_per_rad", Rule::kNonNegative);
      d.Finish();
    }
    if (std::optional<YAML::Node> bd = r.Optional("body_damping")) {
      MapReader d(*bd, file_, "body_damping");
      p.body_damping_nms = Vector3d(Num(d, "roll_nms_per_rad", Rule::kNonNegative),
                                    Num(d, "pitch_nms_per_rad", Rule::kNonNegative),
                                    Num(d, "yaw_nms_per_rad", Rule::kNonNegative));
      d.Finish();
    }
    {
      MapReader c(r.Required("crank"), file_, "crank");
      p.flapping_frequency_hz = Num(c, "frequency_hz", Rule::kPositive);
      p.crank_gain_per_s = Num(c, "regulator_gain_per_s", Rule::kPositive);
      c.Finish();
    }
    {
      MapReader a(r.Required("primer_actuator"), file_, "primer_actuator");
      p.primer_time_constant_s = 1e-3 * Num(a, "time_constant_ms", Rule::kPositive);
      p.primer_rate_limit_mps = MillimetresToMetres(Num(a, "rate_limit_mmps", Rule::kPositive));
      a.Finish();
    }
    if (std::optional<YAML::Node> aero = r.Optional("aero")) {
      MapReader a(*aero, file_, "aero");
      if (a.Optional("air_density_kgpm3")) {
        p.aero.air_density_kgpm3 = Num(a, "air_density_kgpm3", Rule::kPositive);
      }
      if (std::optional<YAML::Node> n = a.Optional("quasi_steady_model")) {
        p.aero.quasi_steady_model =
            Enum(*n, a.Field("quasi_steady_model"), aero::QuasiSteadyModelFromString);
      }
      p.aero.unsteady_lift = a.Bool("unsteady_lift", p.aero.unsteady_lift);
      if (std::optional<YAML::Node> n = a.Optional("circulation_demand")) {
        p.aero.circulation_demand =
            Enum(*n, a.Field("circulation_demand"), aero::CirculationDemandFromString);
      }
      a.Finish();
    }
    if (std::optional<YAML::Node> st = r.Optional("stand")) {
      MapReader s(*st, file_, "stand");
      p.stand.kind = Enum(s.Required("type"), s.Field("type"), StandKindFromString);
      if (p.stand.kind == StandKind::kWindTunnel) {
        p.stand.freestream_speed_mps = Num(s, "freestream_mps", Rule::kNonNegative);
        const YAML::Node list = s.Required("free_rotations");
        const std::string field = s.Field("free_rotations");
        if (!list.IsSequence()) FailAt(list, file_, field, "expected a list, e.g. [roll] or []");
        std::string names;
        for (std::size_t k = 0; k < list.size(); ++k) {
          if (!names.empty()) names += ',';
          names += ScalarText(list[k], file_, field + "[" + std::to_string(k) + "]");
        }
        try {
          p.stand.free_rotations = FreeRotationsFromString(names.empty() ? "none" : names);
        } catch (const Error& e) {
          FailAt(list, file_, field, e.what());
        }
      }
      s.Finish();
    }
    {
      MapReader i(r.Required("initial"), file_, "initial");
      InitialConditions& ic = p.initial;
      ic.forward_speed_mps = Num(i, "forward_speed_mps", Rule::kNonNegative, 100.0);
      ic.pitch_deg = Num(i, "pitch_deg", Rule::kAny);
      ic.crank_deg = Num(i, "crank_deg", Rule::kAny);
      if (i.Optional("roll_deg")) ic.roll_deg = Num(i, "roll_deg", Rule::kAny);
      if (i.Optional("yaw_deg")) ic.yaw_deg = Num(i, "yaw_deg", Rule::kAny);
      if (std::optional<YAML::Node> n = i.Optional("body_rates_radps")) {
        ic.body_rates_radps = Vec3(*n, i.Field("body_rates_radps"));
      }
      if (std::optional<YAML::Node> n = i.Optional("position_m")) {
        ic.position_m = Vec3(*n, i.Field("position_m"));
      }
      if (i.Optional("vertical_speed_mps")) {
        ic.velocity_extra_mps[2] = Num(i, "vertical_speed_mps", Rule::kAny);
      }
      if (std::optional<YAML::Node> n = i.Optional("aero_state")) {
        const std::string field = i.Field("aero_state");
        if (!n->IsSequence()) FailAt(*n, file_, field, "expected a list of numbers");
        for (std::size_t k = 0; k < n->size(); ++k) {
          ic.aero_state.push_back(
              ScalarNumber((*n)[k], file_, field + "[" + std::to_string(k) + "]"));
        }
      }
      if (i.Optional("crank_rate_hz")) {
        ic.crank_rate_radps = 2.0 * kPi * Num(i, "crank_rate_hz", Rule::kNonNegative);
      }
      i.Finish();
    }
    r.Finish();
    try {
      p.Validate();
    } catch (const Error& e) {
      FailAt(root, file_, "", e.what());
    }
    return p;
  }

 private:
  linkage::Mechanism LoadMechanismAt(const YAML::Node& node, const std::string& name) {
    for (const std::string& builtin : linkage::BuiltinMechanismNames()) {
      if (name == builtin) return linkage::LoadMechanism(name);
    }
    if (builtin_) {
      FailAt(node, file_, "mechanism", "a built-in plant must name a built-in mechanism");
    }
    std::filesystem::path path(name);
    if (path.is_relative()) path = std::filesystem::path(file_).parent_path() / path;
    try {
      return linkage::LoadMechanism(path.string());
    } catch (const Error& e) {
      FailAt(node, file_, "mechanism", e.what());
    }
  }

  // `max_abs`: a physical bound (README "Plant files"), the same in every command.
  double Num(MapReader& r, std::string_view key, Rule rule,
             double max_abs = std::numeric_limits<double>::infinity()) {
    const YAML::Node node = r.Required(key);
    const double v = ScalarNumber(node, file_, r.Field(key));
    if (std::abs(v) > max_abs) {
      FailAt(node, file_, r.Field(key),
             "must be within +-" + Str(max_abs) + " (a physical bound), got " + Str(v));
    }
    if (rule == Rule::kPositive && !(v > 0.0)) {
      FailAt(node, file_, r.Field(key), "must be > 0, got " + Str(v));
    }
    if (rule == Rule::kNonNegative && !(v >= 0.0)) {
      FailAt(node, file_, r.Field(key), "must be >= 0, got " + Str(v));
    }
    return v;
  }

  Vector3d Vec3(const YAML::Node& node, const std::string& field, bool positive = false) {
    if (!node.IsSequence() || node.size() != 3) FailAt(node, file_, field, "expected [x, y, z]");
    Vector3d v;
    for (int k = 0; k < 3; ++k) {
      const std::string f = field + "[" + std::to_string(k) + "]";
      v[k] = ScalarNumber(node[k], file_, f);
      if (positive && !(v[k] > 0.0)) FailAt(node[k], file_, f, "must be > 0, got " + Str(v[k]));
    }
    return v;
  }

  MassProperties Mass(const YAML::Node& node, const std::string& name) {
    MapReader r(node, file_, name);
    MassProperties m;
    m.mass_kg = 1e-3 * Num(r, "mass_g", Rule::kPositive, 1e5);
    const YAML::Node inertia = r.Required("inertia_kgm2");
    m.inertia_kgm2 = Vec3(inertia, r.Field("inertia_kgm2"), true);
    r.Finish();
    // The triangle inequality here, so the message points at the inertia's line.
    try {
      m.Validate(name);
    } catch (const Error& e) {
      FailAt(inertia, file_, r.Field("inertia_kgm2"), e.what());
    }
    return m;
  }

  template <typename F>
  auto Enum(const YAML::Node& node, const std::string& field, F from_string)
      -> decltype(from_string(std::string_view())) {
    const std::string text = ScalarText(node, file_, field);
    try {
      return from_string(text);
    } catch (const Error& e) {
      FailAt(node, file_, field, e.what());
    }
  }

  std::string file_;
  bool builtin_;
};

}  // namespace

PlantParameters ParsePlant(std::string_view yaml_text, std::string_view file_name) {
  return PlantParser(file_name, false).Parse(yaml_text);
}

PlantParameters LoadPlant(std::string_view path_or_builtin) {
  if (const BuiltinFile* builtin = FindBuiltin(internal::BuiltinPlants(), path_or_builtin)) {
    return PlantParser(builtin->source_path, true).Parse(builtin->text);
  }
  const std::string text = ReadTextFile(path_or_builtin, "plant file");
  return ParsePlant(text, path_or_builtin);
}

std::vector<std::string> BuiltinPlantNames() { return BuiltinNames(internal::BuiltinPlants()); }

}  // namespace primer::plant
