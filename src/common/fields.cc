#include "common/fields.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>

namespace primer {
namespace internal {

std::string NumberText(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  std::array<char, 32> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

std::string JoinPath(std::string_view path, std::string_view key) {
  if (path.empty()) return std::string(key);
  std::string joined(path);
  joined += '.';
  joined += key;
  return joined;
}

}  // namespace internal

std::string FormatFieldList(const std::vector<FieldInfo>& fields) {
  std::size_t path_width = 0, type_width = 0;
  for (const FieldInfo& f : fields) {
    path_width = std::max(path_width, f.path.size());
    type_width = std::max(type_width, std::min<std::size_t>(f.type.size(), 28));
  }
  std::string text;
  for (const FieldInfo& f : fields) {
    std::string line = "  " + f.path + std::string(path_width - f.path.size() + 2, ' ');
    line += f.type;
    if (f.type.size() < type_width) line += std::string(type_width - f.type.size(), ' ');
    if (!f.rule.empty() && f.rule.rfind("one of", 0) != 0) line += "  " + f.rule;
    if (!f.unit.empty()) line += "  (" + f.unit + ")";
    if (f.required) {
      line += "  required";
    } else if (f.type != "map" && f.type.rfind("list of map", 0) != 0) {
      line += "  default " + (f.default_text.empty() ? std::string("\"\"") : f.default_text);
    }
    if (!f.doc.empty()) line += "  " + f.doc;
    text += line + "\n";
  }
  return text;
}

}  // namespace primer
