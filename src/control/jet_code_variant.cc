// The predictor's two Jet passes for one instruction set (jet_code.h): this file is compiled
// once per variant, with PRIMER_JET_VARIANT naming it (Avx2, Avx512) and that variant's ISA flags
// (src/control/CMakeLists.txt). Everything the entries call that has a body is inlined into them
// (`flatten`), so this object defines no inline function the linker could merge with the
// baseline's (cmake/CheckVariantObject.cmake checks the object).

#include "control/jet_code.h"

#ifndef PRIMER_JET_VARIANT
#error "PRIMER_JET_VARIANT must name the variant (src/control/CMakeLists.txt)"
#endif
#define PRIMER_JET_CONCAT_(a, b) a##b
#define PRIMER_JET_CONCAT(a, b) PRIMER_JET_CONCAT_(a, b)
#define PRIMER_JET_ENTRY PRIMER_JET_CONCAT(EvaluateJetDynamics, PRIMER_JET_VARIANT)

namespace primer::control::internal {

// Declared in jet_code.cc, the only caller. PRIMER_JET_ENTRY(Layout) is this build's
// SharedLayoutFingerprint (jet_code.h, "Layout").
std::size_t PRIMER_JET_CONCAT(PRIMER_JET_ENTRY, Layout)();
bool PRIMER_JET_ENTRY(const plant::PlantModel& model, const plant::PlantOptions& options,
                      const plant::VectorXT<JetFast>& x, const plant::VectorXT<JetFast>& u,
                      plant::DynamicsWorkspace<JetFast>* ws, plant::VectorXT<JetFast>* x_dot);
bool PRIMER_JET_ENTRY(const plant::PlantModel& model, const plant::PlantOptions& options,
                      const plant::VectorXT<JetControl>& x, const plant::VectorXT<JetControl>& u,
                      plant::DynamicsWorkspace<JetControl>* ws,
                      plant::VectorXT<JetControl>* x_dot);

__attribute__((flatten)) std::size_t PRIMER_JET_CONCAT(PRIMER_JET_ENTRY, Layout)() {
  return SharedLayoutFingerprint();
}

__attribute__((flatten)) bool PRIMER_JET_ENTRY(const plant::PlantModel& model,
                                               const plant::PlantOptions& options,
                                               const plant::VectorXT<JetFast>& x,
                                               const plant::VectorXT<JetFast>& u,
                                               plant::DynamicsWorkspace<JetFast>* ws,
                                               plant::VectorXT<JetFast>* x_dot) {
  return plant::EvaluateDynamics<JetFast>(model, options, x, u, false, ws, *x_dot);
}

__attribute__((flatten)) bool PRIMER_JET_ENTRY(const plant::PlantModel& model,
                                               const plant::PlantOptions& options,
                                               const plant::VectorXT<JetControl>& x,
                                               const plant::VectorXT<JetControl>& u,
                                               plant::DynamicsWorkspace<JetControl>* ws,
                                               plant::VectorXT<JetControl>* x_dot) {
  return plant::EvaluateDynamics<JetControl>(model, options, x, u, false, ws, *x_dot);
}

}  // namespace primer::control::internal
