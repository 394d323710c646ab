#include "report/file_output.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <system_error>

#include <unistd.h>

#include "common/error.h"

namespace primer::report {

void WriteFileAtomically(const std::string& path, std::string_view content) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  PRIMER_THROW_UNLESS(!target.filename().empty(), "cannot write '", path,
                      "': not a file name");
  std::error_code ec;
  if (target.has_parent_path()) {
    fs::create_directories(target.parent_path(), ec);
    PRIMER_THROW_UNLESS(!ec, "cannot create directory '", target.parent_path().string(),
                        "': ", ec.message());
  }
  const std::string temporary =
      path + ".tmp." + std::to_string(static_cast<long>(::getpid()));
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    PRIMER_THROW_UNLESS(out.good(), "cannot write '", path, "': ", std::strerror(errno));
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out.good()) {
      std::remove(temporary.c_str());
      PRIMER_THROW("cannot write '", path, "': write failed (disk full?)");
    }
  }
  fs::rename(temporary, target, ec);
  if (ec) {
    std::remove(temporary.c_str());
    PRIMER_THROW("cannot write '", path, "': ", ec.message());
  }
}

}  // namespace primer::report
