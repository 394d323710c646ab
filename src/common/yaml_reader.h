#pragma once

/// @file
/// Field-by-field reading of YAML input files (mechanisms, plants, studies). Every problem
/// throws primer::Error with a message "file:line:column: field 'a.b.c': <problem>"; maps are
/// read against a fixed field list and an unknown key is an error that lists the allowed ones.
/// A map's keys are indexed once, so reading a map of n keys takes O(n log n), not O(n^2).

#include <initializer_list>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "common/error.h"

namespace primer {

/// Parses YAML text. @throws primer::Error "file:line:column: YAML syntax error: ..." for
/// malformed text, and for an empty document.
YAML::Node ParseYaml(std::string_view text, std::string_view file_name);

/// Reads a whole text file of at most kMaxInputFileBytes (16 MiB, common/output.h).
/// @throws primer::Error naming the file if it cannot be read, is a directory or is larger.
std::string ReadTextFile(std::string_view path, std::string_view what);

/// `text` quoted for an error message: its first line, at most 60 characters, with "..." and
/// the full length when cut (a whole file given by mistake is not echoed back).
std::string QuoteForMessage(std::string_view text);

/// Where a node sits in its file (1-based line and column).
SourceLocation Where(const YAML::Node& node, std::string_view file_name);

/// Throws primer::Error "where: field 'field': message".
[[noreturn]] void FailAt(const YAML::Node& node, std::string_view file_name,
                         std::string_view field, std::string_view message);

/// The scalar text of a node, or a throw naming the field if it is not a scalar.
std::string ScalarText(const YAML::Node& node, std::string_view file_name,
                       std::string_view field);

/// A finite number from a scalar node (strict: the whole text must be a number).
double ScalarNumber(const YAML::Node& node, std::string_view file_name, std::string_view field);

/// A YAML scalar that parses as a finite number, or nullopt (strict, like ScalarNumber).
std::optional<double> ParseNumber(std::string_view text);

/// Reads one YAML map against a field list. Each getter marks its key as known; Finish()
/// throws on any key that no getter asked for. Field paths in messages are `path.key`.
class MapReader {
 public:
  /// @throws primer::Error if `node` is not a map. `path` names the map ("" for the root).
  MapReader(const YAML::Node& node, std::string file_name, std::string path);

  /// The node under `key`; throws if it is missing.
  YAML::Node Required(std::string_view key);
  /// The node under `key`, or an undefined node if it is missing.
  std::optional<YAML::Node> Optional(std::string_view key);

  double Number(std::string_view key);
  std::optional<double> OptionalNumber(std::string_view key);
  std::string String(std::string_view key);
  std::optional<std::string> OptionalString(std::string_view key);
  bool Bool(std::string_view key, bool default_value);
  int Integer(std::string_view key, int default_value);

  /// Throws if the map holds a key no getter asked for, naming it and listing the allowed ones.
  void Finish() const;

  /// "path.key" (or "key" at the root).
  std::string Field(std::string_view key) const;
  const std::string& file_name() const { return file_name_; }
  const YAML::Node& node() const { return node_; }

 private:
  YAML::Node node_;
  std::string file_name_;
  std::string path_;
  std::unordered_map<std::string, YAML::Node> index_;  // key -> value: linear-time lookups
  std::set<std::string> asked_;                        // keys a getter asked for (sorted)
};

}  // namespace primer
