#include "common/error.h"

#include <cstdio>
#include <cstdlib>

namespace primer {

std::string SourceLocation::ToString() const {
  std::string out = file.empty() ? std::string("<input>") : file;
  if (line > 0) {
    out += ":" + std::to_string(line);
    if (column > 0) out += ":" + std::to_string(column);
  }
  return out;
}

namespace internal {

void Abort(const char* condition, const char* file, int line) {
  // An internal invariant failed: this is a bug in primer, not bad input.
  std::fprintf(stderr, "primer internal error: %s failed at %s:%d\n", condition, file, line);
  std::abort();
}

}  // namespace internal
}  // namespace primer
