#include "control/jet_code.h"

#include <cstdlib>

#include "common/error.h"

namespace primer::control {
namespace internal {

// The variants' entries (jet_code_variant.cc), compiled in when the build has them.
#ifdef PRIMER_HAVE_JET_AVX2
std::size_t EvaluateJetDynamicsAvx2Layout();
bool EvaluateJetDynamicsAvx2(const plant::PlantModel& model, const plant::PlantOptions& options,
                             const plant::VectorXT<JetFast>& x, const plant::VectorXT<JetFast>& u,
                             plant::DynamicsWorkspace<JetFast>* ws,
                             plant::VectorXT<JetFast>* x_dot);
bool EvaluateJetDynamicsAvx2(const plant::PlantModel& model, const plant::PlantOptions& options,
                             const plant::VectorXT<JetControl>& x,
                             const plant::VectorXT<JetControl>& u,
                             plant::DynamicsWorkspace<JetControl>* ws,
                             plant::VectorXT<JetControl>* x_dot);
#endif
#ifdef PRIMER_HAVE_JET_AVX512
std::size_t EvaluateJetDynamicsAvx512Layout();
bool EvaluateJetDynamicsAvx512(const plant::PlantModel& model, const plant::PlantOptions& options,
                               const plant::VectorXT<JetFast>& x,
                               const plant::VectorXT<JetFast>& u,
                               plant::DynamicsWorkspace<JetFast>* ws,
                               plant::VectorXT<JetFast>* x_dot);
bool EvaluateJetDynamicsAvx512(const plant::PlantModel& model, const plant::PlantOptions& options,
                               const plant::VectorXT<JetControl>& x,
                               const plant::VectorXT<JetControl>& u,
                               plant::DynamicsWorkspace<JetControl>* ws,
                               plant::VectorXT<JetControl>* x_dot);
#endif

namespace {

template <typename J>
bool Dispatch(JetCode code, const plant::PlantModel& model, const plant::PlantOptions& options,
              const plant::VectorXT<J>& x, const plant::VectorXT<J>& u,
              plant::DynamicsWorkspace<J>* ws, plant::VectorXT<J>* x_dot) {
  switch (code) {
    case JetCode::kBaseline:
      break;
    case JetCode::kAvx2:
#ifdef PRIMER_HAVE_JET_AVX2
      return EvaluateJetDynamicsAvx2(model, options, x, u, ws, x_dot);
#else
      PRIMER_DEMAND(false);
#endif
      break;
    case JetCode::kAvx512:
#ifdef PRIMER_HAVE_JET_AVX512
      return EvaluateJetDynamicsAvx512(model, options, x, u, ws, x_dot);
#else
      PRIMER_DEMAND(false);
#endif
      break;
  }
  return plant::EvaluateDynamics<J>(model, options, x, u, false, ws, *x_dot);
}

}  // namespace

bool EvaluateJetDynamics(JetCode code, const plant::PlantModel& model,
                         const plant::PlantOptions& options, const plant::VectorXT<JetFast>& x,
                         const plant::VectorXT<JetFast>& u, plant::DynamicsWorkspace<JetFast>* ws,
                         plant::VectorXT<JetFast>* x_dot) {
  return Dispatch<JetFast>(code, model, options, x, u, ws, x_dot);
}

bool EvaluateJetDynamics(JetCode code, const plant::PlantModel& model,
                         const plant::PlantOptions& options,
                         const plant::VectorXT<JetControl>& x,
                         const plant::VectorXT<JetControl>& u,
                         plant::DynamicsWorkspace<JetControl>* ws,
                         plant::VectorXT<JetControl>* x_dot) {
  return Dispatch<JetControl>(code, model, options, x, u, ws, x_dot);
}

}  // namespace internal

std::string_view ToString(JetCode code) {
  switch (code) {
    case JetCode::kBaseline:
      return "baseline";
    case JetCode::kAvx2:
      return "avx2";
    case JetCode::kAvx512:
      return "avx512";
  }
  PRIMER_DEMAND(false);
  return {};
}

JetCode JetCodeFromString(std::string_view text) {
  if (text == "baseline") return JetCode::kBaseline;
  if (text == "avx2") return JetCode::kAvx2;
  if (text == "avx512") return JetCode::kAvx512;
  PRIMER_THROW("JetCode: '", std::string(text), "' is not one of baseline, avx2, avx512");
}

bool JetCodeAvailable(JetCode code) {
  switch (code) {
    case JetCode::kBaseline:
      return true;
    case JetCode::kAvx2:
#ifdef PRIMER_HAVE_JET_AVX2
      // libgcc's CPU model also checks that the OS saves the AVX state (XGETBV).
      if (!__builtin_cpu_supports("avx2")) return false;
      // The variant shares these types with this build (jet_code.h, "Layout"); called only
      // where the CPU runs it (the function is compiled for AVX2).
      PRIMER_DEMAND(internal::EvaluateJetDynamicsAvx2Layout() ==
                    internal::SharedLayoutFingerprint());
      return true;
#else
      return false;
#endif
    case JetCode::kAvx512:
#ifdef PRIMER_HAVE_JET_AVX512
      if (!__builtin_cpu_supports("avx512f")) return false;
      PRIMER_DEMAND(internal::EvaluateJetDynamicsAvx512Layout() ==
                    internal::SharedLayoutFingerprint());
      return true;
#else
      return false;
#endif
  }
  return false;
}

JetCode BestJetCode() {
  if (JetCodeAvailable(JetCode::kAvx512)) return JetCode::kAvx512;
  if (JetCodeAvailable(JetCode::kAvx2)) return JetCode::kAvx2;
  return JetCode::kBaseline;
}

JetCode DefaultJetCode() {
  const char* text = std::getenv("PRIMER_JET_CODE");
  if (text == nullptr || std::string_view(text) == "best") return BestJetCode();
  JetCode code;
  try {
    code = JetCodeFromString(text);
  } catch (const Error&) {
    PRIMER_THROW("environment variable PRIMER_JET_CODE = '", text,
                 "' is not one of baseline, avx2, avx512, best");
  }
  PRIMER_THROW_UNLESS(JetCodeAvailable(code),
                      ::primer::internal::Concatenate(
                          "environment variable PRIMER_JET_CODE = '", text,
                          "': this build or CPU cannot run it (best here: ",
                          ToString(BestJetCode()), ")"));
  return code;
}

}  // namespace primer::control
