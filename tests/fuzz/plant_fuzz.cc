// Fuzz target: plant files (plant/plant_io.h ParsePlant). When the text parses, the PlantModel
// is built and a few RK4 steps taken from its initial state with nominal commands. Rejecting
// bad input with primer::Error is correct; a crash, sanitizer report, any other exception, a
// hang or runaway memory is a bug. (A `mechanism:` path is resolved like any plant file's, so
// the fuzzer may also read the committed mechanism files.)

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <utility>

#include "common/eigen_types.h"
#include "common/error.h"
#include "common/termination.h"
#include "fuzz_gait.h"
#include "plant/plant_io.h"
#include "plant/plant_model.h"
#include "plant/simulate.h"

namespace {

// RK4 steps of 0.1 ms: enough to run every term of the dynamics and aero once or twice.
constexpr int kSteps = 3;
constexpr double kStepS = 1e-4;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const primer::plant::PlantModel model(primer::plant::ParsePlant(text, "fuzz.yaml"));
    primer::plant::PlantWorkspace workspace(model);
    primer::VectorX x = model.InitialState();
    const primer::VectorX u = model.NominalCommands();
    const primer::plant::PlantOptions options;
    for (int i = 0; i < kSteps; ++i) {
      if (primer::plant::Step(model, options, u, kStepS, i == 0, x, &workspace) !=
          primer::Termination::kConverged) {
        break;
      }
    }
  } catch (const primer::Error& error) {
    primer::fuzz::NoteRejected(error);  // rejected bad input: the usual, correct outcome
  }
  return 0;
}
