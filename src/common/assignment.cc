#include "common/assignment.h"

#include <optional>

#include "common/error.h"
#include "common/yaml_reader.h"

namespace primer {

Assignment ParseAssignment(std::string_view text, std::string_view option,
                           std::string_view example, std::string_view unit) {
  const std::size_t eq = text.find('=');
  PRIMER_THROW_UNLESS(eq != std::string_view::npos && eq > 0, option, " ",
                      QuoteForMessage(text), ": expected NAME=VALUE, e.g. ", example);
  Assignment a;
  a.name = std::string(text.substr(0, eq));
  a.text = std::string(text);
  const std::string_view value_text = text.substr(eq + 1);
  const std::optional<double> value = ParseNumber(value_text);
  PRIMER_THROW_UNLESS(value.has_value(), option, " ", QuoteForMessage(text), ": value ",
                      QuoteForMessage(value_text), " is not a finite number (", unit,
                      "; decimal, e.g. ", example, ")");
  a.value = *value;
  return a;
}

std::vector<Assignment> ParseAssignments(const std::vector<std::string>& texts,
                                         std::string_view option, std::string_view example,
                                         std::string_view unit) {
  std::vector<Assignment> all;
  for (const std::string& text : texts) {
    Assignment a = ParseAssignment(text, option, example, unit);
    for (const Assignment& earlier : all) {
      PRIMER_THROW_UNLESS(earlier.name != a.name, option, " sets '", a.name, "' twice ('",
                          earlier.text, "' and '", a.text, "'); give each name once");
    }
    all.push_back(std::move(a));
  }
  return all;
}

}  // namespace primer
