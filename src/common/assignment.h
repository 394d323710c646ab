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

/// Parses "NAME=VALUE". `option` (e.g. "--set") and `example` (e.g. "L3b=10.5") go into the
/// messages; `unit` names the value's unit in them (e.g. "mm").
/// @throws primer::Error "--set 'x': expected NAME=VALUE, e.g. L3b=10.5" or "... value '0x10'
///         is not a finite number (mm)".
Assignment ParseAssignment(std::string_view text, std::string_view option,
                           std::string_view example, std::string_view unit);

/// Parses every setting of one option, in order, rejecting a name given twice (naming both).
std::vector<Assignment> ParseAssignments(const std::vector<std::string>& texts,
                                         std::string_view option, std::string_view example,
                                         std::string_view unit);

}  // namespace primer
