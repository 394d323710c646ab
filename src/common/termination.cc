#include "common/termination.h"

#include <array>
#include <utility>

#include "common/error.h"

namespace primer {
namespace {

constexpr std::array<std::pair<Termination, std::string_view>, 6> kNames = {{
    {Termination::kNotRun, "not_run"},
    {Termination::kConverged, "converged"},
    {Termination::kIterationLimit, "iteration_limit"},
    {Termination::kNoProgress, "no_progress"},
    {Termination::kNumericalFailure, "numerical_failure"},
    {Termination::kInfeasible, "infeasible"},
}};

}  // namespace

std::string_view ToString(Termination termination) {
  for (const auto& [value, name] : kNames) {
    if (value == termination) return name;
  }
  PRIMER_DEMAND(false);
  return {};
}

const std::vector<Termination>& AllTerminations() {
  static const std::vector<Termination> all = [] {
    std::vector<Termination> v;
    for (const auto& entry : kNames) v.push_back(entry.first);
    return v;
  }();
  return all;
}

Termination TerminationFromString(std::string_view text) {
  std::string valid;
  for (const auto& [value, name] : kNames) {
    if (name == text) return value;
    valid += (valid.empty() ? "" : ", ") + std::string(name);
  }
  PRIMER_THROW("termination '", text, "' is not one of: ", valid);
}

}  // namespace primer
