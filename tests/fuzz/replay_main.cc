// Replays fuzz inputs without libFuzzer: a plain main() that feeds every file named on the
// command line (folders: every non-hidden file in them, sorted) to LLVMFuzzerTestOneInput.
// Built with any compiler into every build, so committed crash inputs (regressions/<name>/) and
// the seed corpus run as an ordinary ctest test, under the sanitizers in the ASan build.
//
// Exit 0 when every input ran and there was at least one; exit 2 when none was found; a crash, sanitizer report, uncaught exception or hang is the
// failure (ctest reports it with the name of the input printed last).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

namespace fs = std::filesystem;

bool Hidden(const fs::path& path) {
  const std::string name = path.filename().string();
  return name.empty() || name[0] == '.';
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<fs::path> inputs;
  for (int i = 1; i < argc; ++i) {
    const fs::path arg(argv[i]);
    std::error_code error;
    if (fs::is_directory(arg, error)) {
      std::vector<fs::path> files;
      for (const fs::directory_entry& entry : fs::recursive_directory_iterator(arg)) {
        if (entry.is_regular_file() && !Hidden(entry.path())) files.push_back(entry.path());
      }
      std::sort(files.begin(), files.end());
      inputs.insert(inputs.end(), files.begin(), files.end());
    } else if (fs::is_regular_file(arg, error)) {
      inputs.push_back(arg);
    } else {
      std::fprintf(stderr, "fuzz replay: %s is neither a file nor a folder\n", argv[i]);
      return 2;
    }
  }
  // A replay that ran nothing proves nothing (a moved corpus, a wrong path): fail.
  if (inputs.empty()) {
    std::fprintf(stderr, "fuzz replay: no inputs found in the %d argument(s) given\n", argc - 1);
    return 2;
  }
  for (const fs::path& path : inputs) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      std::fprintf(stderr, "fuzz replay: cannot read %s\n", path.c_str());
      return 2;
    }
    // Exactly the bytes of the file, in a buffer of exactly that size, so that ASan sees a
    // read one past the end as libFuzzer would.
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
    std::printf("replay %s (%zu bytes)\n", path.c_str(), bytes.size());
    std::fflush(stdout);
    std::vector<std::uint8_t> data(bytes.begin(), bytes.end());
    LLVMFuzzerTestOneInput(data.data(), data.size());
  }
  std::printf("fuzz replay: %zu inputs ran cleanly\n", inputs.size());
  return 0;
}
