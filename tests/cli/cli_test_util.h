#pragma once

// Shared by the CLI tests: run `primer` in-process and give each test a scratch directory.

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/commands.h"

namespace primer::cli::test_util {

/// Exit code and what the command printed.
struct Result {
  int code = -1;
  std::string out, err;
};

/// `primer <args...>` through primer::cli::Run, as main() would run it.
inline Result Primer(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  Result r;
  r.code = Run(args, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

/// The whole text of a file ("" if it cannot be read).
inline std::string Read(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// A fresh private directory (mkdtemp) named after the running test: two test runs at once
/// never share one.
inline std::filesystem::path MakeScratchDirectory() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string pattern = (std::filesystem::temp_directory_path() /
                         ("primer_" + std::string(info->test_suite_name()) + "_" + info->name() +
                          "_XXXXXX"))
                            .string();
  if (::mkdtemp(pattern.data()) == nullptr) {
    ADD_FAILURE() << "mkdtemp " << pattern << ": " << std::strerror(errno);
    return {};
  }
  return pattern;
}

/// A fixture with a fresh, empty scratch directory per test, removed afterwards.
class CommandTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = MakeScratchDirectory(); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  /// Writes `text` to a file in the scratch directory and returns its path.
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(Path(name)) << text;
    return Path(name);
  }
  std::filesystem::path dir_;
};

}  // namespace primer::cli::test_util
