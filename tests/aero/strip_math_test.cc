#include "aero/strip_math.h"

#include <cmath>
#include <limits>
#include <random>

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "aero/aero_model.h"
#include "aero/quasi_steady.h"
#include "common/rng.h"

namespace primer::aero {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// fdlibm's atan is within 1 ulp of the exact value and std::atan (glibc) within 1/2 ulp
// (correctly rounded but for rare cases): they differ by at most 1 ulp of the result.
constexpr double kAtanUlps = 1.0;
// fdlibm's sin/cos kernels are within 1 ulp of the exact value on the reduced argument; the
// reduction adds below 1e-16 absolute for |x| <= kSinCosMaxArgument. Compared absolutely (the
// strip loop adds the values to O(1) constants): 2 ulp of 1.
constexpr double kSinCosAbsolute = 2.0 * kEps;
constexpr int kSamples = 200000;

// Distance in units in the last place of `reference`.
double Ulps(double value, double reference) {
  const double ulp = std::nextafter(std::abs(reference), std::numeric_limits<double>::infinity()) -
                     std::abs(reference);
  return std::abs(value - reference) / ulp;
}

TEST(StripMath, AtanWithinOneUlpOfStdAtan) {
  SCOPED_TRACE(::testing::Message() << "seed " << Seed());
  auto rng = MakeRng(40);
  // The strip loop's range |t| <= 1, each of fdlibm's five ranges, and beyond.
  for (const double range : {1.0, 0.5, 3.0, 1e3, 1e20, 1e-10}) {
    std::uniform_real_distribution<double> uniform(-range, range);
    double worst = 0.0;
    for (int i = 0; i < kSamples; ++i) {
      const double t = uniform(rng);
      worst = std::max(worst, Ulps(internal::Atan(t), std::atan(t)));
    }
    EXPECT_LE(worst, kAtanUlps) << "range " << range;
  }
  for (const double t : {0.0, 0.4375, 0.6875, 1.1875, 2.4375, 1.0, 1e300, -1e300}) {
    EXPECT_LE(Ulps(internal::Atan(t), std::atan(t)), kAtanUlps) << "t = " << t;
  }
  EXPECT_TRUE(std::signbit(internal::Atan(-0.0)));
}

TEST(StripMath, SinCosWithinTwoUlpOfStd) {
  SCOPED_TRACE(::testing::Message() << "seed " << Seed());
  auto rng = MakeRng(41);
  for (const double range : {4.2, 0.7, 100.0, internal::kSinCosMaxArgument}) {
    std::uniform_real_distribution<double> uniform(-range, range);
    double worst_sin = 0.0, worst_cos = 0.0;
    for (int i = 0; i < kSamples; ++i) {
      const double x = uniform(rng);
      double s = 0.0, c = 0.0;
      internal::SinCos(x, &s, &c);
      worst_sin = std::max(worst_sin, std::abs(s - std::sin(x)));
      worst_cos = std::max(worst_cos, std::abs(c - std::cos(x)));
    }
    EXPECT_LE(worst_sin, kSinCosAbsolute) << "range " << range;
    EXPECT_LE(worst_cos, kSinCosAbsolute) << "range " << range;
  }
  // The quadrant boundaries and their neighbours, both signs.
  for (int k = -8; k <= 8; ++k) {
    for (const double dx : {-1e-9, 0.0, 1e-9}) {
      const double x = k * (0.25 * kPi) + dx;
      double s = 0.0, c = 0.0;
      internal::SinCos(x, &s, &c);
      EXPECT_NEAR(s, std::sin(x), kSinCosAbsolute) << "x = " << x;
      EXPECT_NEAR(c, std::cos(x), kSinCosAbsolute) << "x = " << x;
    }
  }
}

// The strip loop against the straightforward formulas it replaces (quasi_steady.h with libm:
// ClassifyStripFlow, QuasiSteadyCoefficients, sin α), and its partial derivatives against the
// same formulas evaluated with Jets.
TEST(StripMath, StripLoopMatchesTheReferenceFormulas) {
  SCOPED_TRACE(::testing::Message() << "seed " << Seed());
  constexpr int kStrips = 64;
  // Values: U is the same sqrt (bitwise); α through atan differs by an ulp or two; CL, CD, sin α
  // through sin/cos by a few ulps of their O(1) size.
  constexpr double kAngleTolerance = 4.0 * kEps;  // rad, |α| <= π/2
  constexpr double kCoefficientTolerance = 16.0 * kEps;
  // Partials: two analytic routes, agreement to round-off relative to the row's size.
  constexpr double kPartialTolerance = 1e-12;
  auto rng = MakeRng(42);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  using Jet = ceres::Jet<double, 2>;
  for (const QuasiSteadyModel model :
       {QuasiSteadyModel::kDickinson1999, QuasiSteadyModel::kAerobatLoadCell}) {
    SCOPED_TRACE(ToString(model));
    StripFlowValues f(kStrips);
    for (int j = 0; j < kStrips; ++j) {
      // Flight-like speeds, forward and reversed flow, a few near zero and the signed zeros.
      const double scale = j % 8 == 0 ? 1e-5 : 3.0;
      f.vx[j] = scale * uniform(rng);
      f.vz[j] = scale * uniform(rng);
    }
    f.vx[1] = -0.0;
    f.vx[2] = 0.0;
    f.vz[3] = 0.0;
    internal::EvaluateStripFlows<true>(QuasiSteadyFitOf(model), kDefaultRegularizationSpeed, &f);
    for (int j = 0; j < kStrips; ++j) {
      SCOPED_TRACE(::testing::Message() << "strip " << j << " v = (" << f.vx[j] << ", "
                                        << f.vz[j] << ")");
      const Vector3<Jet> v(Jet(f.vx[j], 0), Jet(0.0), Jet(f.vz[j], 1));
      const StripFlow<Jet> flow = ClassifyStripFlow(v, kDefaultRegularizationSpeed);
      Jet cl, cd;
      QuasiSteadyCoefficients(model, flow.fit_alpha, &cl, &cd);
      cl *= flow.lift_sign;
      using std::sin;
      const Jet sin_alpha = sin(flow.fit_alpha);
      EXPECT_EQ(f.speed[j], flow.speed.a);
      EXPECT_EQ(f.lift_sign[j], flow.lift_sign);
      EXPECT_NEAR(f.alpha[j], flow.fit_alpha.a, kAngleTolerance);
      EXPECT_NEAR(f.lift_coefficient[j], cl.a, kCoefficientTolerance);
      EXPECT_NEAR(f.drag_coefficient[j], cd.a, kCoefficientTolerance);
      EXPECT_NEAR(f.sin_alpha[j], sin_alpha.a, kCoefficientTolerance);
      const double alpha_scale = kPartialTolerance * std::max(1.0, flow.fit_alpha.v.norm());
      EXPECT_NEAR(f.alpha_dvx[j], flow.fit_alpha.v[0], alpha_scale);
      EXPECT_NEAR(f.alpha_dvz[j], flow.fit_alpha.v[1], alpha_scale);
      // Chain rule dCL/dv = dCL/dα dα/dv, likewise CD and sin α (whose derivative is cos α).
      const double cl_scale = kPartialTolerance * std::max(1.0, cl.v.norm());
      EXPECT_NEAR(f.lift_coefficient_dalpha[j] * f.alpha_dvx[j], cl.v[0], cl_scale);
      EXPECT_NEAR(f.lift_coefficient_dalpha[j] * f.alpha_dvz[j], cl.v[1], cl_scale);
      const double cd_scale = kPartialTolerance * std::max(1.0, cd.v.norm());
      EXPECT_NEAR(f.drag_coefficient_dalpha[j] * f.alpha_dvx[j], cd.v[0], cd_scale);
      EXPECT_NEAR(f.drag_coefficient_dalpha[j] * f.alpha_dvz[j], cd.v[1], cd_scale);
      const double s_scale = kPartialTolerance * std::max(1.0, sin_alpha.v.norm());
      EXPECT_NEAR(f.cos_alpha[j] * f.alpha_dvx[j], sin_alpha.v[0], s_scale);
      EXPECT_NEAR(f.cos_alpha[j] * f.alpha_dvz[j], sin_alpha.v[1], s_scale);
    }
  }
}

}  // namespace
}  // namespace primer::aero
