#include "linkage/mechanism_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "common/builtin_files.h"
#include "common/units.h"
#include "common/yaml_reader.h"

namespace primer::linkage {

// Defined in the generated builtin_mechanisms.cc (the text of studies/mechanisms/*.yaml).
namespace internal {
std::span<const BuiltinFile> BuiltinMechanisms();
}  // namespace internal

namespace {

bool IsIdentifier(std::string_view name) {
  if (name.empty() || !(std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_')) {
    return false;
  }
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  });
}

class MechanismParser {
 public:
  explicit MechanismParser(std::string_view file) : file_(file) {}

  Mechanism Parse(std::string_view text) {
    const YAML::Node root = ParseYaml(text, file_);
    MapReader reader(root, file_, "");
    mechanism_.file = file_;
    mechanism_.name = reader.String("name");
    mechanism_.description = reader.OptionalString("description").value_or("");
    ParseParameters(reader.Required("parameters"));
    ParseGround(reader.Required("ground"));
    ParseLinks(reader.Required("links"));
    ParseJoints(reader.Required("joints"));
    const YAML::Node input = reader.Required("input");
    mechanism_.input_link = LinkByName(input, "input");
    if (std::optional<double> deg = reader.OptionalNumber("reference_crank_deg")) {
      mechanism_.reference_crank_angle = DegreesToRadians(*deg);
    }
    if (std::optional<YAML::Node> relative = reader.Optional("relative_angles")) {
      ParseRelativeAngles(*relative);
    }
    reader.Finish();
    return std::move(mechanism_);
  }

 private:
  void CheckName(const YAML::Node& key, std::string_view section) {
    const std::string name = ScalarText(key, file_, section);
    if (!IsIdentifier(name)) {
      FailAt(key, file_, std::string(section) + "." + name,
             "a name must start with a letter or '_' and hold only letters, digits and '_'");
    }
  }

  void ParseParameters(const YAML::Node& node) {
    MapReader section(node, file_, "parameters");
    for (const auto& entry : node) {
      CheckName(entry.first, "parameters");
      const std::string name = entry.first.Scalar();
      section.Optional(name);
      MapReader reader(entry.second, file_, "parameters." + name);
      Parameter p;
      p.name = name;
      p.where = Where(entry.first, file_);
      const double value = reader.Number("value");
      const YAML::Node unit_node = reader.Required("unit");
      const std::string unit = ScalarText(unit_node, file_, reader.Field("unit"));
      if (unit == "mm") {
        p.dimension = Dimension::kLength;
      } else if (unit == "deg") {
        p.dimension = Dimension::kAngle;
      } else {
        FailAt(unit_node, file_, reader.Field("unit"), "must be mm or deg, got '" + unit + "'");
      }
      p.value = p.FromFileUnit(value);
      p.description = reader.OptionalString("description").value_or("");
      if (std::optional<YAML::Node> range = reader.Optional("primer")) {
        const std::string field = reader.Field("primer");
        if (!range->IsSequence() || range->size() != 2) {
          FailAt(*range, file_, field, "expected [min, max] in " + std::string(p.file_unit()));
        }
        const double lo = ScalarNumber((*range)[0], file_, field + "[0]");
        const double hi = ScalarNumber((*range)[1], file_, field + "[1]");
        if (!(lo < hi)) {
          FailAt(*range, file_, field, "min must be < max, got [" + Format(lo) + ", " +
                                           Format(hi) + "]");
        }
        if (value < lo || value > hi) {
          FailAt(*range, file_, field,
                 "value " + Format(value) + " lies outside the primer range [" + Format(lo) +
                     ", " + Format(hi) + "]");
        }
        p.primer_min = p.FromFileUnit(lo);
        p.primer_max = p.FromFileUnit(hi);
      }
      reader.Finish();
      mechanism_.parameters.push_back(std::move(p));
    }
    if (mechanism_.parameters.empty()) FailAt(node, file_, "parameters", "no parameters given");
  }

  static std::string Format(double v) { return ::primer::internal::Concatenate(v); }

  Expression Coordinate(const YAML::Node& node, const std::string& field) {
    const std::string text = ScalarText(node, file_, field);
    Expression e;
    if (std::optional<double> number = ParseNumber(text)) {
      e = Expression::Constant(*number);
    } else {
      e = Expression::Parse(text, mechanism_.Lookup(), Where(node, file_));
    }
    if (e.dimension() != Dimension::kLength && e.dimension() != Dimension::kAny) {
      FailAt(node, file_, field,
             "a coordinate must be a length (an expression over mm parameters, or 0); '" + text +
                 "' is " + std::string(ToString(e.dimension())));
    }
    // Blame a non-finite expression on the line that wrote it, not on a dyad downstream.
    VectorX nominal(static_cast<Eigen::Index>(mechanism_.parameters.size()));
    for (std::size_t i = 0; i < mechanism_.parameters.size(); ++i) {
      nominal[static_cast<Eigen::Index>(i)] = mechanism_.parameters[i].value;
    }
    const double value = e.Evaluate(nominal);
    if (!std::isfinite(value)) {
      FailAt(node, file_, field,
             "expression '" + text + "' is not finite (" + Format(value) +
                 ") at the parameters' nominal values");
    }
    return e;
  }

  PointDefinition Point(const std::string& name, const YAML::Node& key, const YAML::Node& value,
                        const std::string& field) {
    if (!value.IsSequence() || value.size() != 2) FailAt(value, file_, field, "expected [x, y]");
    PointDefinition point;
    point.name = name;
    point.where = Where(key, file_);
    point.x = Coordinate(value[0], field + "[0]");
    point.y = Coordinate(value[1], field + "[1]");
    return point;
  }

  void ParseGround(const YAML::Node& node) {
    MapReader section(node, file_, "ground");
    for (const auto& entry : node) {
      CheckName(entry.first, "ground");
      const std::string name = entry.first.Scalar();
      section.Optional(name);
      mechanism_.ground.push_back(Point(name, entry.first, entry.second, "ground." + name));
    }
    if (mechanism_.ground.empty()) FailAt(node, file_, "ground", "no ground points given");
  }

  void ParseLinks(const YAML::Node& node) {
    MapReader section(node, file_, "links");
    for (const auto& entry : node) {
      CheckName(entry.first, "links");
      const std::string name = entry.first.Scalar();
      if (name == "ground") FailAt(entry.first, file_, "links.ground", "'ground' is reserved");
      section.Optional(name);
      const std::string path = "links." + name;
      MapReader reader(entry.second, file_, path);
      LinkDefinition link;
      link.name = name;
      link.where = Where(entry.first, file_);
      link.angle_name = name;
      if (std::optional<YAML::Node> angle = reader.Optional("angle")) {
        link.angle_name = ScalarText(*angle, file_, reader.Field("angle"));
        if (!IsIdentifier(link.angle_name)) {
          FailAt(*angle, file_, reader.Field("angle"), "must be a plain name");
        }
      }
      for (const LinkDefinition& other : mechanism_.links) {
        if (other.angle_name == link.angle_name || other.name == link.angle_name) {
          FailAt(entry.first, file_, path,
                 "angle name '" + link.angle_name + "' is already used by link '" + other.name +
                     "'");
        }
      }
      if (std::optional<double> deg = reader.OptionalNumber("initial_deg")) {
        link.initial_angle = DegreesToRadians(*deg);
      }
      const YAML::Node points = reader.Required("points");
      MapReader point_section(points, file_, path + ".points");
      for (const auto& p : points) {
        CheckName(p.first, path + ".points");
        const std::string point_name = p.first.Scalar();
        point_section.Optional(point_name);
        link.points.push_back(
            Point(point_name, p.first, p.second, path + ".points." + point_name));
      }
      if (link.points.size() < 2) {
        FailAt(points, file_, path + ".points", "a link needs at least two points");
      }
      reader.Finish();
      mechanism_.links.push_back(std::move(link));
    }
    if (mechanism_.links.empty()) FailAt(node, file_, "links", "no links given");
  }

  PointReference PointByName(const YAML::Node& node, const std::string& field) {
    const std::string text = ScalarText(node, file_, field);
    const std::size_t dot = text.find('.');
    if (dot == std::string::npos) {
      FailAt(node, file_, field, "expected body.point (e.g. ground.P1), got '" + text + "'");
    }
    const std::string body = text.substr(0, dot);
    const std::string point = text.substr(dot + 1);
    PointReference ref;
    const std::vector<PointDefinition>* points = nullptr;
    if (body == "ground") {
      ref.body = 0;
      points = &mechanism_.ground;
    } else {
      for (std::size_t i = 0; i < mechanism_.links.size(); ++i) {
        if (mechanism_.links[i].name == body) {
          ref.body = static_cast<int>(i) + 1;
          points = &mechanism_.links[i].points;
        }
      }
      if (points == nullptr) FailAt(node, file_, field, "unknown body '" + body + "'");
    }
    for (std::size_t i = 0; i < points->size(); ++i) {
      if ((*points)[i].name == point) ref.point = static_cast<int>(i);
    }
    if (ref.point < 0) {
      std::string known;
      for (const auto& p : *points) known += (known.empty() ? "" : ", ") + p.name;
      FailAt(node, file_, field,
             "'" + body + "' has no point '" + point + "' (it has: " + known + ")");
    }
    return ref;
  }

  void ParseJoints(const YAML::Node& node) {
    if (!node.IsSequence() || node.size() == 0) {
      FailAt(node, file_, "joints", "expected a list of [body.point, body.point]");
    }
    for (std::size_t i = 0; i < node.size(); ++i) {
      const std::string field = "joints[" + std::to_string(i) + "]";
      const YAML::Node joint = node[i];
      if (!joint.IsSequence() || joint.size() != 2) {
        FailAt(joint, file_, field, "expected [body.point, body.point]");
      }
      JointDefinition j;
      j.a = PointByName(joint[0], field + "[0]");
      j.b = PointByName(joint[1], field + "[1]");
      j.where = Where(joint, file_);
      if (j.a.body == j.b.body) {
        FailAt(joint, file_, field, "a joint must connect two different bodies");
      }
      for (const JointDefinition& other : mechanism_.joints) {
        const bool same = (other.a.body == j.a.body && other.a.point == j.a.point &&
                           other.b.body == j.b.body && other.b.point == j.b.point) ||
                          (other.a.body == j.b.body && other.a.point == j.b.point &&
                           other.b.body == j.a.body && other.b.point == j.a.point);
        if (same) FailAt(joint, file_, field, "the same joint is listed twice");
      }
      mechanism_.joints.push_back(j);
    }
  }

  int LinkByName(const YAML::Node& node, const std::string& field) {
    const std::string name = ScalarText(node, file_, field);
    const int index = mechanism_.LinkIndex(name);
    if (index < 0) FailAt(node, file_, field, "unknown link '" + name + "'");
    return index;
  }

  void ParseRelativeAngles(const YAML::Node& node) {
    MapReader section(node, file_, "relative_angles");
    for (const auto& entry : node) {
      CheckName(entry.first, "relative_angles");
      const std::string name = entry.first.Scalar();
      section.Optional(name);
      const std::string field = "relative_angles." + name;
      if (mechanism_.LinkIndex(name) >= 0) {
        FailAt(entry.first, file_, field, "'" + name + "' is already a link or link angle name");
      }
      if (!entry.second.IsSequence() || entry.second.size() != 2) {
        FailAt(entry.second, file_, field, "expected [plus, minus] (two link angle names)");
      }
      RelativeAngle r;
      r.name = name;
      r.plus_link = LinkByName(entry.second[0], field + "[0]");
      r.minus_link = LinkByName(entry.second[1], field + "[1]");
      r.where = Where(entry.first, file_);
      mechanism_.relative_angles.push_back(r);
    }
  }

  std::string file_;
  Mechanism mechanism_;
};

}  // namespace

Mechanism ParseMechanism(std::string_view yaml_text, std::string_view file_name) {
  try {
    return MechanismParser(file_name).Parse(yaml_text);
  } catch (const YAML::Exception& e) {
    // yaml-cpp can throw on access to malformed nodes; report it as bad input.
    PRIMER_THROW(file_name, ": invalid mechanism file: ", e.what());
  }
}

std::vector<std::string> BuiltinMechanismNames() {
  return BuiltinNames(internal::BuiltinMechanisms());
}

std::string_view BuiltinMechanismText(std::string_view name) {
  const BuiltinFile* builtin = FindBuiltin(internal::BuiltinMechanisms(), name);
  PRIMER_THROW_UNLESS(builtin != nullptr, "unknown built-in mechanism '", name, "'");
  return builtin->text;
}

Mechanism LoadMechanism(std::string_view path_or_builtin) {
  if (const BuiltinFile* builtin = FindBuiltin(internal::BuiltinMechanisms(), path_or_builtin)) {
    return ParseMechanism(builtin->text, builtin->source_path);
  }
  const std::string text = ReadTextFile(path_or_builtin, "mechanism file");
  return ParseMechanism(text, path_or_builtin);
}

void ApplyOverride(std::string_view assignment, Mechanism* mechanism) {
  PRIMER_DEMAND(mechanism != nullptr);
  const std::size_t eq = assignment.find('=');
  PRIMER_THROW_UNLESS(eq != std::string_view::npos && eq > 0,
                      "--set '", assignment, "': expected NAME=VALUE");
  std::string_view name = assignment.substr(0, eq);
  const std::string_view value_text = assignment.substr(eq + 1);
  const int index = mechanism->ParameterIndex(name);
  if (index < 0) {
    std::string known;
    for (const Parameter& p : mechanism->parameters) known += (known.empty() ? "" : ", ") + p.name;
    PRIMER_THROW("--set '", assignment, "': mechanism '", mechanism->name,
                 "' has no parameter '", name, "' (it has: ", known, ")");
  }
  Parameter& p = mechanism->parameters[index];
  const std::optional<double> value = ParseNumber(value_text);
  PRIMER_THROW_UNLESS(value.has_value(), "--set '", assignment, "': value '", value_text,
                      "' is not a finite number (", p.file_unit(), ")");
  if (p.has_primer()) {
    const double lo = p.ToFileUnit(*p.primer_min), hi = p.ToFileUnit(*p.primer_max);
    // Compare in file units with a little slack for the round trip through SI.
    const double slack = 1e-9 * std::max(1.0, std::abs(hi - lo));
    PRIMER_THROW_UNLESS(*value >= lo - slack && *value <= hi + slack, "--set '", assignment,
                        "': ", name, " = ", *value, " ", p.file_unit(),
                        " lies outside its primer range [", lo, ", ", hi, "] ", p.file_unit());
  }
  p.value = p.FromFileUnit(*value);
}

}  // namespace primer::linkage
