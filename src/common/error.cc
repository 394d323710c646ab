#include "common/error.h"

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string_view>

namespace primer {

std::string SourceLocation::ToString() const {
  std::ostringstream out;
  out << (file.empty() ? std::string_view("<input>") : std::string_view(file));
  if (line > 0) {
    out << ':' << line;
    if (column > 0) out << ':' << column;
  }
  return out.str();
}

namespace internal {

void Abort(const char* condition, const char* file, int line) {
  // An internal invariant failed: this is a bug in primer, not bad input.
  std::fprintf(stderr, "primer internal error: %s failed at %s:%d\n", condition, file, line);
  std::abort();
}

}  // namespace internal
}  // namespace primer
