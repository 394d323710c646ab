// The aerodynamic kernels for one instruction set (aero_code.h): this file is compiled once
// per variant, with PRIMER_AERO_VARIANT naming it (Avx2, Avx512) and that variant's ISA flags
// (src/aero/CMakeLists.txt). Everything the entries call that has a body is inlined into them
// (`flatten`), so this object defines no inline function the linker could merge with the
// baseline's (cmake/CheckVariantObject.cmake checks the object).

#include "aero/aero_kernels_impl.h"

#ifndef PRIMER_AERO_VARIANT
#error "PRIMER_AERO_VARIANT must name the variant (src/aero/CMakeLists.txt)"
#endif
#define PRIMER_AERO_CONCAT_(a, b) a##b
#define PRIMER_AERO_CONCAT(a, b) PRIMER_AERO_CONCAT_(a, b)
#define PRIMER_AERO_ENTRY(name) PRIMER_AERO_CONCAT(name, PRIMER_AERO_VARIANT)

namespace primer::aero::internal {

// Declared in aero_code.cc, the only caller.
void PRIMER_AERO_ENTRY(StripFlowValues)(const QuasiSteadyFit& fit, double epsilon,
                                        const StripFlowArrays& f);
void PRIMER_AERO_ENTRY(StripFlowDerivatives)(const QuasiSteadyFit& fit, double epsilon,
                                             const StripFlowArrays& f);
void PRIMER_AERO_ENTRY(MatVec16)(const double* a, const double* x, double* y);

__attribute__((flatten)) void PRIMER_AERO_ENTRY(StripFlowValues)(const QuasiSteadyFit& fit,
                                                                 double epsilon,
                                                                 const StripFlowArrays& f) {
  StripFlowKernel<false>(fit, epsilon, f);
}

__attribute__((flatten)) void PRIMER_AERO_ENTRY(StripFlowDerivatives)(
    const QuasiSteadyFit& fit, double epsilon, const StripFlowArrays& f) {
  StripFlowKernel<true>(fit, epsilon, f);
}

__attribute__((flatten)) void PRIMER_AERO_ENTRY(MatVec16)(const double* a, const double* x,
                                                          double* y) {
  MatVec16Loop(a, x, y);
}

}  // namespace primer::aero::internal
