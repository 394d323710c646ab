#include "common/yaml_reader.h"

#include "common/output.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <unordered_map>
#include <sstream>

namespace primer {

SourceLocation Where(const YAML::Node& node, std::string_view file_name) {
  const YAML::Mark mark = node.Mark();
  SourceLocation where{std::string(file_name), 0, 0};
  if (mark.line >= 0) {
    where.line = mark.line + 1;
    where.column = mark.column + 1;
  }
  return where;
}

void FailAt(const YAML::Node& node, std::string_view file_name, std::string_view field,
            std::string_view message) {
  PRIMER_THROW(Where(node, file_name).ToString(), ": field '", field, "': ", message);
}

YAML::Node ParseYaml(std::string_view text, std::string_view file_name) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    SourceLocation where{std::string(file_name), 0, 0};
    if (e.mark.line >= 0) {
      where.line = e.mark.line + 1;
      where.column = e.mark.column + 1;
    }
    PRIMER_THROW(where.ToString(), ": YAML syntax error: ", e.msg);
  }
  PRIMER_THROW_UNLESS(root.IsDefined() && !root.IsNull(), std::string(file_name),
                      ": the file is empty");
  return root;
}

std::string ReadTextFile(std::string_view path, std::string_view what) {
  const std::string name(path);
  std::error_code ec;
  PRIMER_THROW_UNLESS(!std::filesystem::is_directory(name, ec), "cannot read ", what, " '",
                      path, "': it is a directory, not a file");
  std::ifstream in{name, std::ios::binary};
  PRIMER_THROW_UNLESS(in.good(), "cannot open ", what, " '", path, "': ", std::strerror(errno));
  // Read at most one byte more than the cap, so that /dev/zero or a huge file stops here.
  std::string text;
  char buffer[1 << 16];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0) {
    text.append(buffer, static_cast<std::size_t>(in.gcount()));
    PRIMER_THROW_UNLESS(text.size() <= kMaxInputFileBytes, "cannot read ", what, " '", path,
                        "': it is larger than ", kMaxInputFileBytes >> 20,
                        " MiB, the limit for an input file");
  }
  PRIMER_THROW_UNLESS(!in.bad(), "cannot read ", what, " '", path, "'");
  return text;
}

std::string QuoteForMessage(std::string_view text) {
  constexpr std::size_t kMax = 60;
  const std::size_t newline = text.find_first_of("\r\n");
  std::string_view first = text.substr(0, newline);
  const bool cut = newline != std::string_view::npos || first.size() > kMax;
  if (first.size() > kMax) first = first.substr(0, kMax);
  std::string quoted(1, '\'');
  quoted += first;
  if (cut) {
    quoted += "...' (";
    quoted += std::to_string(text.size());
    quoted += " characters)";
  } else {
    quoted += '\'';
  }
  return quoted;
}

std::string ScalarText(const YAML::Node& node, std::string_view file_name,
                       std::string_view field) {
  if (!node.IsScalar()) {
    FailAt(node, file_name, field,
           node.IsMap() ? "expected a value, got a map"
                        : (node.IsSequence() ? "expected a value, got a list"
                                             : "expected a value, got nothing"));
  }
  return node.Scalar();
}

std::optional<double> ParseNumber(std::string_view text) {
  const std::string copy(text);
  if (copy.empty() || std::isspace(static_cast<unsigned char>(copy.front()))) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(copy.c_str(), &end);
  if (end != copy.c_str() + copy.size() || errno == ERANGE || !std::isfinite(value)) {
    return std::nullopt;
  }
  // strtod accepts hex floats and "infinity"/"nan" spellings; a file should not.
  if (copy.find_first_of("xXnN") != std::string::npos) return std::nullopt;
  return value;
}

double ScalarNumber(const YAML::Node& node, std::string_view file_name, std::string_view field) {
  const std::string text = ScalarText(node, file_name, field);
  const std::optional<double> value = ParseNumber(text);
  if (!value) {
    FailAt(node, file_name, field, "expected a finite number, got " + QuoteForMessage(text));
  }
  return *value;
}

MapReader::MapReader(const YAML::Node& node, std::string file_name, std::string path)
    : node_(node), file_name_(std::move(file_name)), path_(std::move(path)) {
  if (!node_.IsMap()) {
    FailAt(node_, file_name_, path_.empty() ? "<root>" : path_,
           node_.IsSequence() ? "expected a map of keys, got a list"
                              : "expected a map of keys, got " +
                                    QuoteForMessage(node_.IsScalar() ? node_.Scalar()
                                                                     : std::string()));
  }
  for (const auto& entry : node_) {
    if (!entry.first.IsScalar()) {
      FailAt(entry.first, file_name_, path_.empty() ? "<root>" : path_,
             "a key must be a plain name");
    }
    const std::string& key = entry.first.Scalar();
    if (!index_.emplace(key, entry.second).second) {
      FailAt(entry.first, file_name_, Field(key), "duplicate key");
    }
  }
}

std::string MapReader::Field(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

std::optional<YAML::Node> MapReader::Optional(std::string_view key) {
  const std::string name(key);
  asked_.insert(name);
  const auto found = index_.find(name);
  if (found == index_.end()) return std::nullopt;
  return found->second;
}

namespace {

// Edit distance (insertions, deletions, substitutions), for "did you mean" hints.
std::size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1] ? 1 : 0)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

YAML::Node MapReader::Required(std::string_view key) {
  std::optional<YAML::Node> node = Optional(key);
  if (node) return *node;
  // A misspelled key is the usual cause: name the closest key present, with its line.
  std::string hint;
  std::size_t best = std::max<std::size_t>(2, key.size() / 4) + 1;
  for (const auto& entry : node_) {
    const std::string& present = entry.first.Scalar();
    const std::size_t d = EditDistance(present, key);
    if (d < best) {
      best = d;
      hint = "; found '" + present + "' at " + Where(entry.first, file_name_).ToString() +
             " instead (misspelled?)";
    }
  }
  FailAt(node_, file_name_, Field(key), "missing (required)" + hint);
}

double MapReader::Number(std::string_view key) {
  return ScalarNumber(Required(key), file_name_, Field(key));
}

std::optional<double> MapReader::OptionalNumber(std::string_view key) {
  std::optional<YAML::Node> node = Optional(key);
  if (!node) return std::nullopt;
  return ScalarNumber(*node, file_name_, Field(key));
}

std::string MapReader::String(std::string_view key) {
  return ScalarText(Required(key), file_name_, Field(key));
}

std::optional<std::string> MapReader::OptionalString(std::string_view key) {
  std::optional<YAML::Node> node = Optional(key);
  if (!node) return std::nullopt;
  return ScalarText(*node, file_name_, Field(key));
}

bool MapReader::Bool(std::string_view key, bool default_value) {
  std::optional<YAML::Node> node = Optional(key);
  if (!node) return default_value;
  const std::string text = ScalarText(*node, file_name_, Field(key));
  if (text == "true") return true;
  if (text == "false") return false;
  FailAt(*node, file_name_, Field(key), "expected true or false, got '" + text + "'");
}

int MapReader::Integer(std::string_view key, int default_value) {
  std::optional<YAML::Node> node = Optional(key);
  if (!node) return default_value;
  const double value = ScalarNumber(*node, file_name_, Field(key));
  if (value != std::floor(value) || std::abs(value) > 2e9) {
    FailAt(*node, file_name_, Field(key), "expected an integer, got '" + node->Scalar() + "'");
  }
  return static_cast<int>(value);
}

void MapReader::Finish() const {
  for (const auto& entry : node_) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : std::string("?");
    if (asked_.count(key) != 0) continue;
    std::string allowed;
    for (const auto& k : asked_) allowed += (allowed.empty() ? "" : ", ") + k;
    FailAt(entry.first, file_name_, Field(key), "unknown key (allowed here: " + allowed + ")");
  }
}

}  // namespace primer
