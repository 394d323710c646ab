// The aerodynamic kernels' instruction-set variants (aero/aero_code.h): names, availability,
// the environment variable, and every variant bit for bit equal to the baseline.

#include "aero/aero_code.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"

namespace primer::aero {
namespace {

using internal::AeroKernels;
using internal::AeroKernelsFor;
using internal::StripFlowArrays;

constexpr AeroCode kCodes[] = {AeroCode::kBaseline, AeroCode::kAvx2, AeroCode::kAvx512};
constexpr const char* kVariable = "PRIMER_AERO_CODE";

// Sets PRIMER_AERO_CODE for one scope and restores what was there.
class ScopedAeroCodeVariable {
 public:
  explicit ScopedAeroCodeVariable(const char* value) {
    if (const char* old = std::getenv(kVariable)) saved_ = old;
    if (value) {
      ::setenv(kVariable, value, 1);
    } else {
      ::unsetenv(kVariable);
    }
  }
  ~ScopedAeroCodeVariable() {
    if (saved_) {
      ::setenv(kVariable, saved_->c_str(), 1);
    } else {
      ::unsetenv(kVariable);
    }
  }

 private:
  std::optional<std::string> saved_;
};

TEST(AeroCode, NamesRoundTrip) {
  for (AeroCode code : kCodes) EXPECT_EQ(AeroCodeFromString(ToString(code)), code);
  EXPECT_THROW(AeroCodeFromString("avx"), Error);
}

TEST(AeroCode, BaselineIsAlwaysAvailableAndBestIsTheWidest) {
  EXPECT_TRUE(AeroCodeAvailable(AeroCode::kBaseline));
  EXPECT_TRUE(AeroCodeAvailable(BestAeroCode()));
  if (AeroCodeAvailable(AeroCode::kAvx512)) {
    EXPECT_EQ(BestAeroCode(), AeroCode::kAvx512);
  } else if (AeroCodeAvailable(AeroCode::kAvx2)) {
    EXPECT_EQ(BestAeroCode(), AeroCode::kAvx2);
  } else {
    EXPECT_EQ(BestAeroCode(), AeroCode::kBaseline);
  }
  for (AeroCode code : kCodes) {
    if (AeroCodeAvailable(code)) {
      EXPECT_EQ(AeroKernelsFor(code).code, code);
    }
  }
}

TEST(AeroCode, EnvironmentVariableChoosesTheCode) {
  {
    ScopedAeroCodeVariable unset(nullptr);
    EXPECT_EQ(internal::AeroCodeFromEnvironment(), BestAeroCode());
  }
  {
    ScopedAeroCodeVariable best("best");
    EXPECT_EQ(internal::AeroCodeFromEnvironment(), BestAeroCode());
  }
  {
    ScopedAeroCodeVariable baseline("baseline");
    EXPECT_EQ(internal::AeroCodeFromEnvironment(), AeroCode::kBaseline);
  }
  {
    ScopedAeroCodeVariable bad("sse9");
    try {
      internal::AeroCodeFromEnvironment();
      ADD_FAILURE() << "no error for sse9";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("PRIMER_AERO_CODE = 'sse9'"), std::string::npos)
          << e.what();
    }
  }
  for (AeroCode code : kCodes) {
    if (AeroCodeAvailable(code)) continue;
    const std::string name(ToString(code));
    ScopedAeroCodeVariable missing(name.c_str());
    EXPECT_THROW(internal::AeroCodeFromEnvironment(), Error) << name;
  }
}

TEST(AeroCode, ExchangeSetsTheProcessCode) {
  const AeroKernels* before =
      internal::ExchangeActiveAeroKernels(&AeroKernelsFor(AeroCode::kBaseline));
  EXPECT_EQ(ActiveAeroCode(), AeroCode::kBaseline);
  EXPECT_EQ(&internal::ActiveAeroKernels(), &AeroKernelsFor(AeroCode::kBaseline));
  internal::ExchangeActiveAeroKernels(before);
}

// The strip loop's outputs for one set of inputs.
struct StripOutputs {
  explicit StripOutputs(int n)
      : speed(n), alpha(n), sign(n), cl(n), cd(n), sin_alpha(n), alpha_dvx(n), alpha_dvz(n),
        cl_da(n), cd_da(n), cos_alpha(n) {}
  std::vector<double> speed, alpha, sign, cl, cd, sin_alpha, alpha_dvx, alpha_dvz, cl_da, cd_da,
      cos_alpha;

  StripFlowArrays Arrays(const std::vector<double>& vx, const std::vector<double>& vz) {
    StripFlowArrays a;
    a.n = static_cast<int>(vx.size());
    a.vx = vx.data();
    a.vz = vz.data();
    a.speed = speed.data();
    a.alpha = alpha.data();
    a.lift_sign = sign.data();
    a.lift_coefficient = cl.data();
    a.drag_coefficient = cd.data();
    a.sin_alpha = sin_alpha.data();
    a.alpha_dvx = alpha_dvx.data();
    a.alpha_dvz = alpha_dvz.data();
    a.lift_coefficient_dalpha = cl_da.data();
    a.drag_coefficient_dalpha = cd_da.data();
    a.cos_alpha = cos_alpha.data();
    return a;
  }
  std::vector<const std::vector<double>*> All() const {
    return {&speed, &alpha, &sign, &cl, &cd, &sin_alpha, &alpha_dvx, &alpha_dvz, &cl_da, &cd_da,
            &cos_alpha};
  }
};

bool SameBits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// Strip velocities as the plant produces them (a few m/s either way, either sign) plus the
// edge cases of the branch-free code: ±0, equal magnitudes, tiny and large components. The
// counts are not multiples of 2, 4 or 8, so every variant also runs its remainder loop.
void StripInputs(std::mt19937_64* rng, int n, std::vector<double>* vx, std::vector<double>* vz) {
  std::uniform_real_distribution<double> speed(-12.0, 12.0);
  vx->clear();
  vz->clear();
  const double edge[][2] = {{0.0, 0.0},   {-0.0, 0.0},  {0.0, -0.0}, {-0.0, -1.0}, {1.0, 1.0},
                            {-1.0, 1.0},  {1e-300, 1.0}, {3.0, -3.0}, {-40.0, 0.5}, {1e-9, -1e-9},
                            {0.25, -7.0}};
  for (const auto& e : edge) {
    vx->push_back(e[0]);
    vz->push_back(e[1]);
  }
  while (static_cast<int>(vx->size()) < n) {
    vx->push_back(speed(*rng));
    vz->push_back(speed(*rng));
  }
}

TEST(AeroCode, EveryVariantMatchesTheBaselineBitForBit) {
  std::mt19937_64 rng(20261222);
  const AeroKernels& baseline = AeroKernelsFor(AeroCode::kBaseline);
  int compared = 0;
  for (AeroCode code : kCodes) {
    if (code == AeroCode::kBaseline || !AeroCodeAvailable(code)) continue;
    const AeroKernels& variant = AeroKernelsFor(code);
    for (const QuasiSteadyModel model :
         {QuasiSteadyModel::kDickinson1999, QuasiSteadyModel::kAerobatLoadCell}) {
      const QuasiSteadyFit fit = QuasiSteadyFitOf(model);
      for (const int n : {1, 3, 16, 37}) {
        for (const double epsilon : {0.0, 1e-3, 0.05}) {
          std::vector<double> vx, vz;
          StripInputs(&rng, n, &vx, &vz);
          vx.resize(n);
          vz.resize(n);
          for (const bool derivatives : {false, true}) {
            StripOutputs expected(n), actual(n);
            (derivatives ? baseline.strip_flow_derivatives : baseline.strip_flow_values)(
                fit, epsilon, expected.Arrays(vx, vz));
            (derivatives ? variant.strip_flow_derivatives : variant.strip_flow_values)(
                fit, epsilon, actual.Arrays(vx, vz));
            const auto e = expected.All(), a = actual.All();
            for (std::size_t k = 0; k < e.size(); ++k) {
              // Without derivatives the derivative outputs stay as they were (zero here).
              EXPECT_TRUE(SameBits(*e[k], *a[k]))
                  << ToString(code) << " output " << k << ", n " << n << ", epsilon " << epsilon
                  << ", derivatives " << derivatives;
            }
            ++compared;
          }
        }
      }
    }
    std::uniform_real_distribution<double> entry(-3.0, 3.0);
    for (int trial = 0; trial < 20; ++trial) {
      std::vector<double> a(256), x(16), y_expected(16), y_actual(16);
      for (double& v : a) v = entry(rng);
      for (double& v : x) v = entry(rng);
      baseline.matvec16(a.data(), x.data(), y_expected.data());
      variant.matvec16(a.data(), x.data(), y_actual.data());
      EXPECT_TRUE(SameBits(y_expected, y_actual)) << ToString(code) << " trial " << trial;
      ++compared;
    }
  }
  if (compared == 0) GTEST_SKIP() << "this build or CPU has no variant besides the baseline";
}

// The kernels compute what their comment says, whichever code: U, the fit angle and the
// coefficients from their closed forms (libm), and A x as the sum in row order.
TEST(AeroCode, KernelsComputeTheQuasiSteadyFormulas) {
  std::mt19937_64 rng(7);
  const QuasiSteadyFit fit = QuasiSteadyFitOf(QuasiSteadyModel::kDickinson1999);
  const double epsilon = 1e-3;
  std::vector<double> vx, vz;
  StripInputs(&rng, 29, &vx, &vz);
  for (AeroCode code : kCodes) {
    if (!AeroCodeAvailable(code)) continue;
    StripOutputs out(29);
    AeroKernelsFor(code).strip_flow_derivatives(fit, epsilon, out.Arrays(vx, vz));
    for (int j = 0; j < 29; ++j) {
      const double u = std::sqrt(vx[j] * vx[j] + vz[j] * vz[j] + epsilon * epsilon);
      EXPECT_EQ(out.speed[j], u) << j;
      const double s = vx[j] < 0.0 ? -1.0 : 1.0;
      EXPECT_EQ(out.sign[j], s) << j;
      // α = 2 atan(-vz / (U + |vx|)) is the flow angle, atan2(-vz, s vx) folded by s.
      const double alpha = 2.0 * std::atan(-vz[j] / (u + std::abs(vx[j])));
      EXPECT_NEAR(out.alpha[j], alpha, 4e-16 * (1.0 + std::abs(alpha))) << j;
      const double deg = alpha * 180.0 / M_PI;
      const double cl = s * (fit.cl0 + fit.cl1 * std::sin((fit.cl_rate * deg - fit.cl_phase_deg) *
                                                          M_PI / 180.0));
      const double cd = fit.cd0 - fit.cd1 * std::cos((fit.cd_rate * deg - fit.cd_phase_deg) *
                                                     M_PI / 180.0);
      EXPECT_NEAR(out.cl[j], cl, 1e-14) << j;
      EXPECT_NEAR(out.cd[j], cd, 1e-14) << j;
      EXPECT_NEAR(out.sin_alpha[j], std::sin(alpha), 1e-15) << j;
      EXPECT_NEAR(out.cos_alpha[j], std::cos(alpha), 1e-15) << j;
    }
    std::vector<double> a(256), x(16), y(16);
    std::uniform_real_distribution<double> entry(-1.0, 1.0);
    for (double& v : a) v = entry(rng);
    for (double& v : x) v = entry(rng);
    AeroKernelsFor(code).matvec16(a.data(), x.data(), y.data());
    for (int i = 0; i < 16; ++i) {
      double sum = a[i] * x[0];
      for (int k = 1; k < 16; ++k) sum += a[16 * k + i] * x[k];
      EXPECT_EQ(y[i], sum) << ToString(code) << " row " << i;
    }
  }
}

}  // namespace
}  // namespace primer::aero
