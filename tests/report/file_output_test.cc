#include "report/file_output.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include <stdlib.h>

#include <gtest/gtest.h>

#include "common/error.h"

namespace primer::report {
namespace {

std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(WriteFileAtomically, CreatesDirectoriesAndReplacesWholeFiles) {
  std::string pattern =
      (std::filesystem::temp_directory_path() / "primer_file_output_test_XXXXXX").string();
  ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
  const std::filesystem::path dir = pattern;
  const auto file = dir / "a" / "b.txt";
  WriteFileAtomically(file.string(), "first");
  EXPECT_EQ(Slurp(file), "first");
  WriteFileAtomically(file.string(), "second, longer");
  EXPECT_EQ(Slurp(file), "second, longer");
  // No temporary file is left behind.
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(file.parent_path())) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
  std::filesystem::remove_all(dir);
}

TEST(WriteFileAtomically, UnwritablePlaceIsAnErrorNamingIt) {
  try {
    WriteFileAtomically("/proc/primer_cannot_write_here/x.txt", "x");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/proc/primer_cannot_write_here"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace primer::report
