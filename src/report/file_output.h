#pragma once

/// @file
/// Writing result files so that a reader never sees half a file: write to a temporary file
/// in the same directory, flush, then rename over the target (atomic on POSIX).

#include <string>
#include <string_view>

namespace primer::report {

/// Writes `content` to `path` atomically, creating missing parent directories.
/// @throws primer::Error naming the path and the system's reason if it cannot be written.
void WriteFileAtomically(const std::string& path, std::string_view content);

}  // namespace primer::report
