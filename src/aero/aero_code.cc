#include "aero/aero_code.h"

#include <atomic>
#include <cstdlib>
#include <string>

#include "aero/aero_kernels_impl.h"
#include "common/error.h"

namespace primer::aero {
namespace internal {

// The variants' entries (aero_kernels_variant.cc), compiled in when the build has them.
#ifdef PRIMER_HAVE_AERO_AVX2
void StripFlowValuesAvx2(const QuasiSteadyFit& fit, double epsilon, const StripFlowArrays& f);
void StripFlowDerivativesAvx2(const QuasiSteadyFit& fit, double epsilon,
                              const StripFlowArrays& f);
void MatVec16Avx2(const double* a, const double* x, double* y);
#endif
#ifdef PRIMER_HAVE_AERO_AVX512
void StripFlowValuesAvx512(const QuasiSteadyFit& fit, double epsilon, const StripFlowArrays& f);
void StripFlowDerivativesAvx512(const QuasiSteadyFit& fit, double epsilon,
                                const StripFlowArrays& f);
void MatVec16Avx512(const double* a, const double* x, double* y);
#endif

namespace {

void StripFlowValuesBaseline(const QuasiSteadyFit& fit, double epsilon,
                             const StripFlowArrays& f) {
  StripFlowKernel<false>(fit, epsilon, f);
}
void StripFlowDerivativesBaseline(const QuasiSteadyFit& fit, double epsilon,
                                  const StripFlowArrays& f) {
  StripFlowKernel<true>(fit, epsilon, f);
}
void MatVec16Baseline(const double* a, const double* x, double* y) { MatVec16Loop(a, x, y); }

const AeroKernels kBaselineKernels{AeroCode::kBaseline, &StripFlowValuesBaseline,
                                   &StripFlowDerivativesBaseline, &MatVec16Baseline};
#ifdef PRIMER_HAVE_AERO_AVX2
const AeroKernels kAvx2Kernels{AeroCode::kAvx2, &StripFlowValuesAvx2, &StripFlowDerivativesAvx2,
                               &MatVec16Avx2};
#endif
#ifdef PRIMER_HAVE_AERO_AVX512
const AeroKernels kAvx512Kernels{AeroCode::kAvx512, &StripFlowValuesAvx512,
                                 &StripFlowDerivativesAvx512, &MatVec16Avx512};
#endif

constexpr const char* kVariable = "PRIMER_AERO_CODE";

// The process's kernels once chosen (null before): every thread that chooses picks the same.
std::atomic<const AeroKernels*> active_kernels{nullptr};

}  // namespace

const AeroKernels& AeroKernelsFor(AeroCode code) {
  PRIMER_DEMAND(AeroCodeAvailable(code));
  switch (code) {
    case AeroCode::kBaseline:
      break;
    case AeroCode::kAvx2:
#ifdef PRIMER_HAVE_AERO_AVX2
      return kAvx2Kernels;
#endif
      break;
    case AeroCode::kAvx512:
#ifdef PRIMER_HAVE_AERO_AVX512
      return kAvx512Kernels;
#endif
      break;
  }
  return kBaselineKernels;
}

const AeroKernels* ExchangeActiveAeroKernels(const AeroKernels* kernels) {
  return active_kernels.exchange(kernels, std::memory_order_acq_rel);
}

const AeroKernels& ActiveAeroKernels() {
  const AeroKernels* k = active_kernels.load(std::memory_order_acquire);
  if (k != nullptr) return *k;
  k = &AeroKernelsFor(ActiveAeroCode());
  active_kernels.store(k, std::memory_order_release);
  return *k;
}

}  // namespace internal

std::string_view ToString(AeroCode code) {
  switch (code) {
    case AeroCode::kBaseline:
      return "baseline";
    case AeroCode::kAvx2:
      return "avx2";
    case AeroCode::kAvx512:
      return "avx512";
  }
  PRIMER_DEMAND(false);
  return {};
}

AeroCode AeroCodeFromString(std::string_view text) {
  if (text == "baseline") return AeroCode::kBaseline;
  if (text == "avx2") return AeroCode::kAvx2;
  if (text == "avx512") return AeroCode::kAvx512;
  PRIMER_THROW("AeroCode: '", std::string(text), "' is not one of baseline, avx2, avx512");
}

bool AeroCodeAvailable(AeroCode code) {
  switch (code) {
    case AeroCode::kBaseline:
      return true;
    case AeroCode::kAvx2:
#ifdef PRIMER_HAVE_AERO_AVX2
      // libgcc's CPU model also checks that the OS saves the AVX state (XGETBV).
      return __builtin_cpu_supports("avx2");
#else
      return false;
#endif
    case AeroCode::kAvx512:
#ifdef PRIMER_HAVE_AERO_AVX512
      return __builtin_cpu_supports("avx512f");
#else
      return false;
#endif
  }
  return false;
}

AeroCode BestAeroCode() {
  if (AeroCodeAvailable(AeroCode::kAvx512)) return AeroCode::kAvx512;
  if (AeroCodeAvailable(AeroCode::kAvx2)) return AeroCode::kAvx2;
  return AeroCode::kBaseline;
}

AeroCode ActiveAeroCode() {
  const internal::AeroKernels* k = internal::active_kernels.load(std::memory_order_acquire);
  if (k != nullptr) return k->code;
  return internal::AeroCodeFromEnvironment();
}

AeroCode internal::AeroCodeFromEnvironment() {
  const char* text = std::getenv(kVariable);
  if (text == nullptr || std::string_view(text) == "best") return BestAeroCode();
  AeroCode code;
  try {
    code = AeroCodeFromString(text);
  } catch (const Error&) {
    PRIMER_THROW("environment variable ", kVariable, " = '", text,
                 "' is not one of baseline, avx2, avx512, best");
  }
  PRIMER_THROW_UNLESS(AeroCodeAvailable(code), "environment variable ", kVariable,
                      " = '", text, "': this build or CPU cannot run it (best here: ",
                      ToString(BestAeroCode()), ")");
  return code;
}

}  // namespace primer::aero
