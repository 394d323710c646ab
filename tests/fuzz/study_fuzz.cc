// Fuzz target: study files (study/study_file.h ParseStudy). When the text parses, the study is
// set up as `primer study` does before any work (plant loaded, design problem built, site and
// variable names checked, tasks listed). Rejecting bad input with primer::Error is correct; a
// crash, sanitizer report, any other exception, a hang or runaway memory is a bug.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "common/error.h"
#include "fuzz_gait.h"
#include "study/design_study.h"
#include "study/study_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const primer::study::StudyFile file = primer::study::ParseStudy(text, "fuzz.yaml");
    const primer::study::DesignStudy study(file);
    (void)study.Tasks();
  } catch (const primer::Error& error) {
    primer::fuzz::NoteRejected(error);  // rejected bad input: the usual, correct outcome
  }
  return 0;
}
