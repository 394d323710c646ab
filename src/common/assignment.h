#pragma once

/// @file
/// The one parser for NAME=VALUE command-line settings (`--set`, `--left-primer`,
/// `--right-primer`, and the study overrides to come): one number grammar — ParseNumber of
/// common/yaml_reader.h, the same as in input files (decimal or exponent notation; no hex,
/// no inf/nan) — and a name given twice is an error, never "the last one wins".

#include <string>
#include <string_view>
#include <vector>

namespace primer {

/// One parsed NAME=VALUE.
struct Assignment {
  std::string name;  ///< the text before '=', non-empty
  double value = 0;  ///< the finite number after '='
  std::string text;  ///< the whole setting as the user wrote it, for messages
};

/// How one option's settings are spelled, for messages.
struct AssignmentForm {
  std::string_view option;   ///< e.g. "--left-primer"
  std::string_view form;     ///< e.g. "SITE=MM" or "NAME=VALUE"
  std::string_view example;  ///< e.g. "L3b=10.5"
  std::string_view number;   ///< what the value must be, e.g. "a finite number of millimetres"
};

/// Parses "NAME=VALUE" (the name is everything before the first '=').
/// @throws primer::Error "--left-primer 'L3b': expected SITE=MM, e.g. L3b=10.5" or
///         "--left-primer 'L3b=0x10': '0x10' is not a finite number of millimetres (...)".
Assignment ParseAssignment(std::string_view text, const AssignmentForm& form);

/// Parses every setting of one option, in order, rejecting a name given twice (naming both).
std::vector<Assignment> ParseAssignments(const std::vector<std::string>& texts,
                                         const AssignmentForm& form);

}  // namespace primer
