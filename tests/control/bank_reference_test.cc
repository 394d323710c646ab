// The MPC's bank reference (issue 11, deliverable 8): the shaped command against its closed
// form and its differential equation, and the banked reference's rates against the
// derivative of its attitude (kinematic consistency).

#include "control/bank_reference.h"

#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "common/error.h"
#include "support/derivative_check.h"

namespace primer::control {
namespace {

// Central differences of a smooth function of time: step and the tolerance they reach.
constexpr double kTimeStep = 1e-5;          // s
constexpr double kDifferenceTolerance = 1e-6;  // relative (truncation ~ h² φ''' ≈ 1e-8)

TEST(ShapeBankCommand, MatchesTheCriticallyDampedResponse) {
  const double target = 0.4, tc = 0.05, start = 0.02;
  // At rest until the start, and at the start.
  for (double t : {-1.0, 0.0, start}) {
    const ShapedBank b = ShapeBankCommand(target, tc, start, t);
    EXPECT_EQ(b.angle_rad, 0.0) << t;
    EXPECT_EQ(b.rate_radps, 0.0) << t;
  }
  // The closed form at t0 + T: φ = φ_t (1 - 2/e), φ̇ = φ_t/(e T) (the peak rate), φ̈ = 0.
  const ShapedBank at_tc = ShapeBankCommand(target, tc, start, start + tc);
  EXPECT_NEAR(at_tc.angle_rad, target * (1.0 - 2.0 / M_E), 1e-15);
  EXPECT_NEAR(at_tc.rate_radps, target / (M_E * tc), 1e-13);
  EXPECT_NEAR(at_tc.acceleration_radps2, 0.0, 1e-12);
  for (double dt : {-1e-3, 1e-3}) {
    EXPECT_LT(ShapeBankCommand(target, tc, start, start + tc + dt).rate_radps, at_tc.rate_radps);
  }
  // Within 2 % of the target from t0 + 5.834 T on, and tending to it.
  EXPECT_GT(ShapeBankCommand(target, tc, start, start + 5.834 * tc).angle_rad, 0.98 * target);
  EXPECT_LT(ShapeBankCommand(target, tc, start, start + 5.8 * tc).angle_rad, 0.98 * target);
  EXPECT_NEAR(ShapeBankCommand(target, tc, start, start + 60.0 * tc).angle_rad, target, 1e-20);
  // Rate and acceleration are the derivatives of angle and rate, and the response solves
  // T² φ̈ + 2T φ̇ + φ = φ_t.
  for (double s : {0.1, 0.5, 1.0, 2.0, 4.0}) {
    const double t = start + s * tc;
    const ShapedBank b = ShapeBankCommand(target, tc, start, t);
    const ShapedBank lo = ShapeBankCommand(target, tc, start, t - kTimeStep);
    const ShapedBank hi = ShapeBankCommand(target, tc, start, t + kTimeStep);
    const double rate = (hi.angle_rad - lo.angle_rad) / (2.0 * kTimeStep);
    const double acc = (hi.rate_radps - lo.rate_radps) / (2.0 * kTimeStep);
    EXPECT_NEAR(b.rate_radps, rate, kDifferenceTolerance * target / tc) << s;
    EXPECT_NEAR(b.acceleration_radps2, acc, kDifferenceTolerance * target / (tc * tc)) << s;
    EXPECT_NEAR(tc * tc * b.acceleration_radps2 + 2.0 * tc * b.rate_radps + b.angle_rad, target,
                1e-14)
        << s;
  }
  // T = 0 is the step.
  const ShapedBank step = ShapeBankCommand(target, 0.0, start, start + 1e-6);
  EXPECT_EQ(step.angle_rad, target);
  EXPECT_EQ(step.rate_radps, 0.0);
  EXPECT_THROW(ShapeBankCommand(target, -1.0, start, start), Error);
}

// A base that oscillates about its body y axis like the free body's orbit: R_0(t) =
// Rz(ψ) Ry(-θ(t)) with θ = θ̄ + A sin(2π f t), so ω_0 = (0, -θ̇, 0) in body axes.
void OscillatingBase(double t, Matrix3d* attitude, Vector3d* rate) {
  constexpr double kMean = 0.28, kAmplitude = 0.28, kFrequency = 10.0, kYaw = 0.1;
  const double w = 2.0 * M_PI * kFrequency;
  const double theta = kMean + kAmplitude * std::sin(w * t);
  const double theta_dot = kAmplitude * w * std::cos(w * t);
  *attitude = (Eigen::AngleAxisd(kYaw, Vector3d::UnitZ()) *
               Eigen::AngleAxisd(-theta, Vector3d::UnitY()))
                  .toRotationMatrix();
  *rate = Vector3d(0.0, -theta_dot, 0.0);
}

// ω of R(t) in body axes by central differences: [ω]x = Rᵀ Ṙ.
Vector3d BodyRateByDifferences(const MpcProblem::Reference& reference, double t) {
  Matrix3d lo, hi, mid;
  Vector3d w;
  reference(t - kTimeStep, &lo, &w);
  reference(t + kTimeStep, &hi, &w);
  reference(t, &mid, &w);
  const Matrix3d skew = mid.transpose() * (hi - lo) / (2.0 * kTimeStep);
  return Vector3d(skew(2, 1), skew(0, 2), skew(1, 0));
}

TEST(BankedReference, RatesMatchTheAttitudeAndTheBodyOscillationIsKept) {
  const double target = 0.35, tc = 0.04, start = 0.0;
  Matrix3d a0;
  Vector3d w0;
  OscillatingBase(0.0, &a0, &w0);
  const Vector3d axis = a0.col(0);
  const MpcProblem::Reference banked = BankedReference(OscillatingBase, axis, target, tc, start);
  for (double t : {0.013, 0.041, 0.077, 0.12, 0.3}) {
    Matrix3d a;
    Vector3d w;
    banked(t, &a, &w);
    EXPECT_NEAR((a.transpose() * a - Matrix3d::Identity()).norm(), 0.0, 1e-14);
    // ω_ref is the body rate of R_ref (kinematically consistent).
    const Vector3d numeric = BodyRateByDifferences(banked, t);
    EXPECT_TRUE(testing::MatricesMatch(w, numeric, {1e-6, 1e-6})) << t;
    // The bank is the shaped command: R_ref R_0ᵀ is a rotation by φ_ref about the axis.
    Matrix3d b0;
    Vector3d bw;
    OscillatingBase(t, &b0, &bw);
    const Eigen::AngleAxisd bank(a * b0.transpose());
    const double phi = ShapeBankCommand(target, tc, start, t).angle_rad;
    EXPECT_NEAR(bank.angle(), phi, 1e-12) << t;
    EXPECT_NEAR(std::abs(bank.axis().dot(axis.normalized())), 1.0, 1e-12) << t;
    // The base's oscillation stays about the body y axis: ω_ref - ω_0 is along R_0ᵀ a only.
    const Vector3d extra = w - bw;
    EXPECT_NEAR(extra.cross(b0.transpose() * axis.normalized()).norm(), 0.0, 1e-12) << t;
  }
}

TEST(BankedReference, ConstantBaseIsTheBodyRollAtRest) {
  const Matrix3d start_attitude =
      (Eigen::AngleAxisd(0.3, Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.2, Vector3d::UnitY()))
          .toRotationMatrix();
  const MpcProblem::Reference base = [start_attitude](double, Matrix3d* a, Vector3d* w) {
    *a = start_attitude;
    w->setZero();
  };
  const double target = -0.5, tc = 0.03;
  const MpcProblem::Reference banked =
      BankedReference(base, start_attitude.col(0), target, tc, 0.0);
  const ShapedBank b = ShapeBankCommand(target, tc, 0.0, 0.05);
  Matrix3d a;
  Vector3d w;
  banked(0.05, &a, &w);
  const Matrix3d expected = start_attitude * Eigen::AngleAxisd(b.angle_rad, Vector3d::UnitX());
  EXPECT_NEAR((a - expected).norm(), 0.0, 1e-14);
  EXPECT_NEAR((w - Vector3d(b.rate_radps, 0.0, 0.0)).norm(), 0.0, 1e-14);
  EXPECT_THROW(BankedReference(base, Vector3d::Zero(), target, tc, 0.0), Error);
  EXPECT_THROW(BankedReference({}, Vector3d::UnitX(), target, tc, 0.0), Error);
}

}  // namespace
}  // namespace primer::control
