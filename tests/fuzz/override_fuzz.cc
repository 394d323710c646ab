// Fuzz target: `--set NAME=VALUE` assignments (linkage/mechanism_io.h ApplyOverride) on the
// built-in Aerobat mechanism. Each input line is one assignment (at most kMaxAssignments);
// after them the mechanism is compiled and a short gait computed. primer::Error is the correct
// rejection; a crash, sanitizer report, other exception or hang is a bug.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>
#include <utility>

#include "common/error.h"
#include "fuzz_gait.h"
#include "linkage/mechanism.h"
#include "linkage/mechanism_io.h"

namespace {

constexpr int kMaxAssignments = 8;

// The built-in Aerobat, parsed once. It must parse: if it does not, that is the bug to report.
const primer::linkage::Mechanism& Aerobat() {
  static const primer::linkage::Mechanism aerobat = [] {
    try {
      return primer::linkage::ParseMechanism(primer::linkage::BuiltinMechanismText("aerobat"),
                                             "aerobat");
    } catch (const primer::Error& error) {
      std::fprintf(stderr, "override fuzz: the built-in aerobat mechanism does not load: %s\n",
                   error.what());
      std::abort();
    }
  }();
  return aerobat;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  primer::linkage::Mechanism mechanism = Aerobat();
  try {
    for (int i = 0; i < kMaxAssignments && !text.empty(); ++i) {
      const std::size_t end = text.find('\n');
      primer::linkage::ApplyOverride(text.substr(0, end), &mechanism);
      text = end == std::string_view::npos ? std::string_view() : text.substr(end + 1);
    }
    primer::fuzz::RunShortGait(std::move(mechanism));
  } catch (const primer::Error& error) {
    primer::fuzz::NoteRejected(error);  // rejected bad input: the usual, correct outcome
  }
  return 0;
}
