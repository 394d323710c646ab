#pragma once

/// @file
/// Which machine code runs the aerodynamics' two vector kernels on doubles: the strip loop of
/// EvaluateAero (speed, fit angle and quasi-steady coefficients of every strip, with the
/// branch-free transcendentals of strip_math.h) and the 16 x 16 matrix-vector products of the
/// lifting line (unsteady_lift.h). Together they are a third of one second of flight of the
/// plant.
///
/// The portable build (x86-64 baseline: SSE2) runs both two doubles per instruction. The build
/// compiles the same source a second and third time for AVX2 (four) and AVX-512 (eight)
/// (aero_kernels_variant.cc, CMake option PRIMER_AERO_VARIANTS, on by default for GCC on
/// x86-64), and the kernels are picked once per process from what the CPU has. This is the
/// scheme of the predictor's Jet passes (control/jet_code.h) applied to the plant's own
/// right-hand side.
///
/// Results are the same bit for bit whatever code runs: every operation of both kernels is
/// lane-wise (add, multiply, divide, square root, copysign, absolute value: each correctly
/// rounded per lane), the sums keep their order, and no variant contains a fused multiply-add
/// (-ffp-contract=off; cmake/CheckVariantObject.cmake fails the build on any). The test
/// AeroCode.EveryVariantMatchesTheBaselineBitForBit holds the build to it, and
/// Simulate.EveryAeroCodeFliesTheSameBits compares a simulated flight bit for bit across
/// codes. Why the variants' objects are safe to link next to the baseline is jet_code.h's
/// "Why this is safe to link" (each entry `flatten`ed, no mergeable symbol, checked at build
/// time). No type crosses the boundary but
/// doubles, pointers and QuasiSteadyFit (eight doubles).
///
/// ## Choosing
/// The environment variable PRIMER_AERO_CODE = baseline | avx2 | avx512 | best sets the code
/// for the whole process (default best; benchmarks/track pins `baseline`, so that its
/// instruction counts do not depend on the CI machine's CPU); any other value, or a code this
/// build or CPU lacks, is an error naming the variable, raised when the first AeroModel or
/// UnsteadyLiftModel is built (and by the command line before any work).

#include <string_view>

#include "aero/quasi_steady.h"

namespace primer::aero {

/// The instruction set of the aerodynamic kernels.
enum class AeroCode {
  kBaseline,  ///< the build's own flags (x86-64: SSE2)
  kAvx2,      ///< AVX2, no FMA
  kAvx512,    ///< AVX-512F, no FMA
};

/// "baseline" / "avx2" / "avx512".
std::string_view ToString(AeroCode code);
/// @throws primer::Error naming the text and the valid values.
AeroCode AeroCodeFromString(std::string_view text);

/// True if this build contains `code` and this CPU (and its operating system) can run it.
/// kBaseline always.
bool AeroCodeAvailable(AeroCode code);

/// The fastest available code: kAvx512, then kAvx2, then kBaseline.
AeroCode BestAeroCode();

/// The code of this process: PRIMER_AERO_CODE if set (file comment), else BestAeroCode(). Read
/// once; later calls return the same.
/// @throws primer::Error if PRIMER_AERO_CODE is not one of baseline, avx2, avx512, best, or
///   names a code that is not available here (again on every call).
AeroCode ActiveAeroCode();

namespace internal {

/// The strip loop's inputs and outputs, n strips each (StripFlowValues' members, aero_model.h).
/// The derivative outputs are written only by the kernel with derivatives. No two arrays
/// overlap.
struct StripFlowArrays {
  int n = 0;
  const double* vx = nullptr;
  const double* vz = nullptr;
  double* speed = nullptr;
  double* alpha = nullptr;
  double* lift_sign = nullptr;
  double* lift_coefficient = nullptr;
  double* drag_coefficient = nullptr;
  double* sin_alpha = nullptr;
  double* alpha_dvx = nullptr;
  double* alpha_dvz = nullptr;
  double* lift_coefficient_dalpha = nullptr;
  double* drag_coefficient_dalpha = nullptr;
  double* cos_alpha = nullptr;
};

/// One code's kernels.
struct AeroKernels {
  AeroCode code = AeroCode::kBaseline;
  /// The strip loop without (values) and with (derivatives) the partial derivatives;
  /// epsilon: the regularization speed (m/s) of U = sqrt(vx² + vz² + ε²).
  void (*strip_flow_values)(const QuasiSteadyFit& fit, double epsilon,
                            const StripFlowArrays& f) = nullptr;
  void (*strip_flow_derivatives)(const QuasiSteadyFit& fit, double epsilon,
                                 const StripFlowArrays& f) = nullptr;
  /// y = A x, A 16 x 16 column-major; row i summed in the order k = 0, 1, ..., 15.
  /// x and y must not alias A or each other.
  void (*matvec16)(const double* a, const double* x, double* y) = nullptr;
};

/// The kernels of `code`. Precondition (PRIMER_DEMAND): AeroCodeAvailable(code).
const AeroKernels& AeroKernelsFor(AeroCode code);

/// The kernels of ActiveAeroCode(), after the first successful call a load of a pointer.
/// @throws primer::Error as ActiveAeroCode.
const AeroKernels& ActiveAeroKernels();

/// What PRIMER_AERO_CODE asks for now (unset or "best": BestAeroCode()), read every call.
/// @throws primer::Error as ActiveAeroCode.
AeroCode AeroCodeFromEnvironment();

/// For tests: makes `kernels` (AeroKernelsFor's, or null: choose again on next use) the
/// process's kernels and returns the previous ones (null if none were chosen yet). Not for use
/// while another thread evaluates aerodynamics.
const AeroKernels* ExchangeActiveAeroKernels(const AeroKernels* kernels);

}  // namespace internal
}  // namespace primer::aero
