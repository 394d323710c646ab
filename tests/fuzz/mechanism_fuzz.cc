// Fuzz target: mechanism files (linkage/mechanism_io.h ParseMechanism). When the text parses,
// the mechanism is also compiled (Linkage) and a short gait computed. Rejecting bad input with
// primer::Error is correct; a crash, sanitizer report, any other exception (e.g. one escaping
// from yaml-cpp), a hang or runaway memory is a bug.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "common/error.h"
#include "fuzz_gait.h"
#include "linkage/mechanism_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    primer::fuzz::RunShortGait(primer::linkage::ParseMechanism(text, "fuzz.yaml"));
  } catch (const primer::Error& error) {
    primer::fuzz::NoteRejected(error);  // rejected bad input: the usual, correct outcome
  }
  return 0;
}
