#pragma once

/// @file
/// The one project exception type and the checking macros.
///
/// - `PRIMER_THROW_UNLESS(cond, parts...)`: bad input to a public function. Throws
///   `primer::Error` whose message is the concatenation of `parts` (streamed with <<).
/// - `PRIMER_DEMAND(cond)`: an internal invariant, always checked; aborts with a message.
/// - `PRIMER_ASSERT(cond)`: an internal invariant, checked only without NDEBUG.

#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace primer {

/// Where in an input file something was found. `line` and `column` are 1-based; 0 means
/// unknown. An empty `file` means the value did not come from a file (e.g. the command line).
struct SourceLocation {
  std::string file;
  int line = 0;
  int column = 0;
  /// "file:line:column", or the parts that are known.
  std::string ToString() const;
};

/// The one exception type for bad input (files, options, arguments). Library code throws
/// only this for bad input; expected numerical outcomes are reported in a Summary instead.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

namespace internal {

template <typename... Parts>
std::string Concatenate(Parts&&... parts) {
  std::ostringstream out;
  out.precision(10);
  (out << ... << std::forward<Parts>(parts));
  return out.str();
}

[[noreturn]] void Abort(const char* condition, const char* file, int line);

}  // namespace internal
}  // namespace primer

/// Throws primer::Error with the concatenated message unless `condition` holds.
#define PRIMER_THROW_UNLESS(condition, ...)                                   \
  do {                                                                        \
    if (!(condition)) {                                                       \
      throw ::primer::Error(::primer::internal::Concatenate(__VA_ARGS__));    \
    }                                                                         \
  } while (false)

/// Throws primer::Error with the concatenated message.
#define PRIMER_THROW(...) throw ::primer::Error(::primer::internal::Concatenate(__VA_ARGS__))

/// Aborts (our own bug) unless `condition` holds; always checked.
#define PRIMER_DEMAND(condition)                                              \
  do {                                                                        \
    if (!(condition)) ::primer::internal::Abort(#condition, __FILE__, __LINE__); \
  } while (false)

#ifdef NDEBUG
#define PRIMER_ASSERT(condition) \
  do {                           \
  } while (false)
#else
#define PRIMER_ASSERT(condition) PRIMER_DEMAND(condition)
#endif
