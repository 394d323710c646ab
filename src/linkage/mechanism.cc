#include "linkage/mechanism.h"

#include "common/units.h"

namespace primer::linkage {

std::string_view Parameter::file_unit() const {
  return dimension == Dimension::kAngle ? "deg" : "mm";
}

double Parameter::ToFileUnit(double si) const {
  return dimension == Dimension::kAngle ? RadiansToDegrees(si) : MetresToMillimetres(si);
}

double Parameter::FromFileUnit(double file_value) const {
  return dimension == Dimension::kAngle ? DegreesToRadians(file_value)
                                        : MillimetresToMetres(file_value);
}

int Mechanism::ParameterIndex(std::string_view name) const {
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    if (parameters[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int Mechanism::LinkIndex(std::string_view name) const {
  for (std::size_t i = 0; i < links.size(); ++i) {
    if (links[i].name == name || links[i].angle_name == name) return static_cast<int>(i);
  }
  return -1;
}

VectorX Mechanism::ParameterValues() const {
  VectorX p(parameters.size());
  for (std::size_t i = 0; i < parameters.size(); ++i) p[i] = parameters[i].value;
  return p;
}

ParameterLookup Mechanism::Lookup() const {
  return [this](std::string_view name) -> std::optional<ParameterInfo> {
    const int index = ParameterIndex(name);
    if (index < 0) return std::nullopt;
    return ParameterInfo{index, parameters[index].dimension};
  };
}

std::string Mechanism::BodyName(int body) const {
  if (body == 0) return "ground";
  if (body >= 1 && body <= static_cast<int>(links.size())) return links[body - 1].name;
  return "<body " + std::to_string(body) + ">";
}

std::string Mechanism::PointName(const PointReference& ref) const {
  const std::vector<PointDefinition>* points = nullptr;
  if (ref.body == 0) {
    points = &ground;
  } else if (ref.body >= 1 && ref.body <= static_cast<int>(links.size())) {
    points = &links[ref.body - 1].points;
  }
  std::string point = "<point " + std::to_string(ref.point) + ">";
  if (points && ref.point >= 0 && ref.point < static_cast<int>(points->size())) {
    point = (*points)[ref.point].name;
  }
  return BodyName(ref.body) + "." + point;
}

}  // namespace primer::linkage
