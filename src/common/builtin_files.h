#pragma once

/// @file
/// Text files compiled into the binary (the built-in mechanisms and plants of studies/), so
/// that `--mechanism aerobat` and `--plant aerobat` work from any working directory. The
/// tables are generated at configure time by primer_embed_builtins() (cmake/PrimerHelpers.cmake).

#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace primer {

/// One built-in file.
struct BuiltinFile {
  const char* name;         ///< what users type, e.g. "aerobat"
  const char* source_path;  ///< for messages: "aerobat (built-in studies/plants/aerobat.yaml)"
  const char* text;         ///< the file's contents
};

/// The entry called `name`, or nullptr.
inline const BuiltinFile* FindBuiltin(std::span<const BuiltinFile> files,
                                      std::string_view name) {
  for (const BuiltinFile& f : files) {
    if (name == f.name) return &f;
  }
  return nullptr;
}

/// The names of all entries, in table order.
inline std::vector<std::string> BuiltinNames(std::span<const BuiltinFile> files) {
  std::vector<std::string> names;
  for (const BuiltinFile& f : files) names.emplace_back(f.name);
  return names;
}

}  // namespace primer
