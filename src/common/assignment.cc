#include "common/assignment.h"

#include <optional>

#include "common/error.h"
#include "common/yaml_reader.h"

namespace primer {

Assignment ParseAssignment(std::string_view text, const AssignmentForm& form) {
  const std::size_t eq = text.find('=');
  PRIMER_THROW_UNLESS(eq != std::string_view::npos && eq > 0, form.option, " ",
                      QuoteForMessage(text), ": expected ", form.form, ", e.g. ", form.example);
  Assignment a;
  a.name = std::string(text.substr(0, eq));
  a.text = std::string(text);
  const std::string_view value_text = text.substr(eq + 1);
  const std::optional<double> value = ParseNumber(value_text);
  PRIMER_THROW_UNLESS(value.has_value(), form.option, " ", QuoteForMessage(text), ": ",
                      QuoteForMessage(value_text), " is not ", form.number,
                      " (decimal or exponent notation, e.g. ", form.example, ")");
  a.value = *value;
  return a;
}

std::vector<Assignment> ParseAssignments(const std::vector<std::string>& texts,
                                         const AssignmentForm& form) {
  std::vector<Assignment> all;
  for (const std::string& text : texts) {
    Assignment a = ParseAssignment(text, form);
    for (const Assignment& earlier : all) {
      PRIMER_THROW_UNLESS(earlier.name != a.name, form.option, " sets '", a.name, "' twice ('",
                          earlier.text, "' and '", a.text, "'); give each name once");
    }
    all.push_back(std::move(a));
  }
  return all;
}

}  // namespace primer
