#pragma once

/// @file
/// Which machine code runs the predictor's Jet passes (plant_predictor.h, "Derivatives").
///
/// The structured Jacobian of the plant is ~5000 operations on 24-wide Jets (ceres::Jet<double,
/// 24>), each a 24-wide vector expression. The portable build (x86-64 baseline: SSE2, two
/// doubles per instruction) runs the whole Jacobian at ~62 µs; the same source compiled for AVX2
/// (four; 16 registers hold fewer than three 24-wide Jets) takes ~50 µs, for AVX-512 (eight, 32
/// registers) ~26 µs (BM_PredictorJacobianCode, benchmarks/README.md). Rather than giving up portability (PRIMER_NATIVE) the build
/// compiles the two Jet passes a second and third time for those instruction sets
/// (jet_code_variant.cc, CMake option PRIMER_JET_VARIANTS, on by default for GCC on x86-64)
/// and PlantPredictor picks one at run time from what the CPU has.
///
/// Results are the same bit for bit whatever code runs: every Jet operation is lane-wise, so a
/// wider vector changes no rounding, and the variants contain no fused multiply-add (compiled
/// with -ffp-contract=off; -mfma is given to the AVX-512 variant only because Eigen demands it
/// with -mavx512f, and the build check below fails on any FMA instruction). The test
/// JetCode.EveryVariantMatchesTheBaselineBitForBit holds the build to it. A study resumed
/// or distributed on machines of different CPU types therefore ends with the same results.
///
/// ## Why this is safe to link
/// Inline functions (Eigen's, Ceres', EvaluateDynamics) instantiated in two translation units
/// with different instruction sets would be merged by the linker into one copy (the
/// one-definition rule), so AVX code could run on a CPU without AVX. Each variant's entry is
/// therefore `flatten`ed: everything it calls that has a body is inlined into it, and the
/// variant's object defines no inline (weak) function for the linker to merge; its remaining
/// calls go to out-of-line functions of the baseline build (the linkage solves, the strip
/// loop), which are portable. cmake/CheckVariantObject.cmake fails the build if a variant's object
/// defines a weak or unique symbol, if its static initializer uses a vector register, or if it
/// contains an FMA instruction.
///
/// ## Layout
/// The variants and the baseline pass Jets, workspaces and the model by reference, so each type
/// must have the same size and alignment in both. Eigen would align its fixed-size objects to the
/// widest vector (64 bytes for AVX-512) and so change the layout of every Jet: the variants are
/// compiled with the baseline's 16-byte alignment (EIGEN_MAX_ALIGN_BYTES and
/// EIGEN_MAX_STATIC_ALIGN_BYTES = 16; wider vectors then load unaligned), and JetCodeAvailable
/// compares a fingerprint of the types' sizes and alignments in both builds (an internal error
/// if they differ).
///
/// ## Choosing
/// PlantPredictor uses BestJetCode() unless told otherwise (PlantPredictor::set_jet_code). The
/// environment variable PRIMER_JET_CODE = baseline | avx2 | avx512 | best overrides the default
/// for every predictor (benchmarks/track pins `baseline` so that its instruction counts do not
/// depend on the CI machine's CPU); any other value, or a code this build or CPU lacks, is an
/// error naming the variable.

#include <cstddef>
#include <string>
#include <string_view>

#include <ceres/jet.h>

#include "plant/plant_dynamics.h"

namespace primer::control {

/// The instruction set of the predictor's Jet passes.
enum class JetCode {
  kBaseline,  ///< the build's own flags (x86-64: SSE2)
  kAvx2,      ///< AVX2, no FMA
  kAvx512,    ///< AVX-512F, no FMA
};

/// "baseline" / "avx2" / "avx512".
std::string_view ToString(JetCode code);
/// @throws primer::Error naming the text and the valid values.
JetCode JetCodeFromString(std::string_view text);

/// True if this build contains `code` and this CPU (and its operating system) can run it.
/// kBaseline always.
bool JetCodeAvailable(JetCode code);

/// The fastest available code: kAvx512, then kAvx2, then kBaseline.
JetCode BestJetCode();

/// The code a new PlantPredictor uses: PRIMER_JET_CODE if set (file comment), else BestJetCode().
/// @throws primer::Error if PRIMER_JET_CODE is not one of baseline, avx2, avx512, best, or names
///   a code that is not available here.
JetCode DefaultJetCode();

/// Jet width of the structured Jacobian: the nonlinear inputs of a plant with up to 3 primer
/// sites per wing (12 + 4 ns).
inline constexpr int kPredictorJetWidth = 24;
/// Jet width of the pass that gives ∂f/∂u alone: the commands of up to 3 sites per wing.
inline constexpr int kControlJetWidth = 6;

namespace internal {

using JetFast = ceres::Jet<double, kPredictorJetWidth>;
using JetControl = ceres::Jet<double, kControlJetWidth>;

/// Sizes and alignments of the types the baseline and a variant share, folded into one number
/// (the same function in every build: jet_code.h, "Layout").
inline std::size_t SharedLayoutFingerprint() {
  std::size_t h = 1469598103934665603ull;
  auto mix = [&h](std::size_t v) { h = (h ^ v) * 1099511628211ull; };
  mix(sizeof(JetFast));
  mix(alignof(JetFast));
  mix(sizeof(JetControl));
  mix(alignof(JetControl));
  mix(sizeof(plant::DynamicsWorkspace<JetFast>));
  mix(alignof(plant::DynamicsWorkspace<JetFast>));
  mix(sizeof(plant::DynamicsWorkspace<JetControl>));
  mix(alignof(plant::DynamicsWorkspace<JetControl>));
  mix(sizeof(plant::VectorXT<JetFast>));
  mix(sizeof(plant::PlantModel));
  mix(alignof(plant::PlantModel));
  mix(sizeof(plant::PlantOptions));
  mix(alignof(plant::PlantOptions));
  mix(sizeof(Eigen::Matrix<JetFast, 7, 7>));
  mix(sizeof(Eigen::Matrix<JetFast, 3, 3>));
  mix(sizeof(Eigen::Matrix3d));
  mix(alignof(Eigen::Matrix3d));
  mix(sizeof(Eigen::Vector4d));
  mix(alignof(Eigen::Vector4d));
  return h;
}

/// plant::EvaluateDynamics without outputs on the structured (JetFast) or control (JetControl)
/// Jets, compiled for `code`. Precondition: JetCodeAvailable(code).
bool EvaluateJetDynamics(JetCode code, const plant::PlantModel& model,
                         const plant::PlantOptions& options, const plant::VectorXT<JetFast>& x,
                         const plant::VectorXT<JetFast>& u, plant::DynamicsWorkspace<JetFast>* ws,
                         plant::VectorXT<JetFast>* x_dot);
bool EvaluateJetDynamics(JetCode code, const plant::PlantModel& model,
                         const plant::PlantOptions& options,
                         const plant::VectorXT<JetControl>& x,
                         const plant::VectorXT<JetControl>& u,
                         plant::DynamicsWorkspace<JetControl>* ws,
                         plant::VectorXT<JetControl>* x_dot);

}  // namespace internal
}  // namespace primer::control
