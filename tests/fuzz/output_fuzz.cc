// Fuzz target: the output layer (common/output.h) on real paths. Each input is a little
// program over a private scratch directory holding up to four names (a, b, c, d/e): make a
// regular file, a directory, a FIFO or a symlink; write a file atomically; run a run directory
// to commit or abandon it; plan an input against an output. After every step the layer's
// promises must hold, else the target aborts:
// - a write that succeeds leaves exactly its content in a regular file at the resolved path;
//   one that fails (primer::Error) leaves the entry it refused as it was (a FIFO stays a FIFO);
// - a run directory is, afterwards, either the previous one or whole with its marker;
// - an output on the same file (device, inode) as an input is refused;
// - no temporary or staging entry of this process is left behind.
// Only primer::Error may escape the layer; anything else (crash, sanitizer report, other
// exception) is a bug.

#include <sys/stat.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "common/error.h"
#include "common/output.h"

namespace {

namespace fs = std::filesystem;

const fs::path& Scratch() {
  static const fs::path dir = [] {
    std::string pattern = (fs::temp_directory_path() / "primer_output_fuzz_XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) std::abort();
    static const std::string removed_at_exit = pattern;
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(removed_at_exit, ec);
    });
    return fs::path(pattern);
  }();
  return dir;
}

void Check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "output fuzz: broken promise: %s\n", what);
    std::abort();
  }
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The type of an entry, not following a symlink (-1 if absent).
int TypeOf(const fs::path& p) {
  struct stat st {};
  if (::lstat(p.c_str(), &st) != 0) return -1;
  return static_cast<int>(st.st_mode & S_IFMT);
}

void NoLeftovers(const fs::path& dir) {
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    Check(name.find(".primer-tmp-") == std::string::npos, "a temporary file was left behind");
    Check(name.find(".primer-staging-") == std::string::npos, "a staging directory was left");
    Check(name.find(".primer-old-") == std::string::npos, "a swapped-out directory was left");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fs::path& dir = Scratch();
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) fs::remove_all(e.path(), ec);
  static const char* const kNames[] = {"a", "b", "c", "d/e"};
  const auto name = [&](std::uint8_t byte) { return dir / kNames[byte % 4]; };
  std::size_t i = 0;
  int steps = 0;
  while (i + 3 <= size && steps++ < 16) {
    const std::uint8_t op = data[i] % 7;
    const fs::path target = name(data[i + 1]);
    const fs::path other = name(data[i + 2]);
    const std::size_t length = std::min<std::size_t>(data[i] / 7, size - i - 3);
    const std::string content(reinterpret_cast<const char*>(data + i + 3), length);
    i += 3 + length;
    fs::create_directories(dir / "d", ec);
    switch (op) {
      case 0:  // a regular file (replacing nothing)
        if (TypeOf(target) == -1) std::ofstream(target, std::ios::binary) << content;
        break;
      case 1:
        fs::create_directories(target, ec);
        break;
      case 2:
        ::mkfifo(target.c_str(), 0600);
        break;
      case 3:
        fs::create_symlink(other, target, ec);
        break;
      case 4: {  // an atomic write
        const int before = TypeOf(target);
        try {
          primer::WriteFileAtomically(target.string(), content);
          const std::string real = primer::ResolveOutputPath(target.string());
          Check(TypeOf(real) == S_IFREG, "a written output is not a regular file");
          Check(Slurp(real) == content, "a written output does not hold its content");
        } catch (const primer::Error&) {
          Check(TypeOf(target) == before, "a refused output was changed");
        }
        break;
      }
      case 5: {  // a run directory, committed or abandoned
        const int before = TypeOf(target);
        const bool commit = content.size() % 2 == 0;
        try {
          primer::RunDirectory run(target.string(), "fuzz", {"x", "y"});
          run.Write("x", content);
          if (commit) run.Commit();
        } catch (const primer::Error&) {
          Check(TypeOf(target) == before, "a refused run directory was changed");
          break;
        }
        if (commit) {
          const std::string real = primer::ResolveOutputPath(target.string());
          Check(Slurp(fs::path(real) / "x") == content, "a committed run lost its file");
          Check(fs::exists(fs::path(real) / primer::RunDirectory::kMarkerName),
                "a committed run has no marker");
        } else {
          Check(TypeOf(target) == before, "an abandoned run changed its target");
        }
        break;
      }
      default: {  // an input against an output
        primer::OutputPlan plan;
        plan.AddInput(other.string());
        const std::optional<primer::FileIdentity> in = primer::IdentityOf(other.string());
        const std::optional<primer::FileIdentity> out = primer::IdentityOf(target.string());
        bool refused = false;
        try {
          plan.AddOutputFile(target.string(), "--out");
        } catch (const primer::Error&) {
          refused = true;
        }
        if (in && out && *in == *out) Check(refused, "an output on an input was accepted");
        break;
      }
    }
    NoLeftovers(dir);
  }
  return 0;
}
