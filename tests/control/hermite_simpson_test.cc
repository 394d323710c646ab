#include "control/hermite_simpson.h"

#include <cmath>
#include <random>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/rng.h"
#include "control/test_problems.h"
#include "support/derivative_check.h"

namespace primer::control {
namespace {

using testing::DoubleIntegrator;
using testing::ForcedPendulum;
using testing::ScalarRiccati;

VectorX RandomPoint(const HermiteSimpsonTranscription& t, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> d(-0.8, 0.8);
  VectorX z(t.num_variables());
  for (int i = 0; i < z.size(); ++i) z[i] = d(*rng);
  if (t.duration_index() >= 0) z[t.duration_index()] = 0.7;
  return z;
}

OcpConstraints PendulumConstraints(bool free_time) {
  OcpConstraints c;
  c.initial_time = 0.3;
  c.duration = 0.8;
  c.free_final_time = free_time;
  c.x_initial = VectorX::Constant(3, std::nan(""));
  c.x_initial[0] = 0.1;
  c.x_initial[2] = -0.2;
  c.x_final = VectorX::Constant(3, std::nan(""));
  c.x_final[1] = 0.5;
  c.u_rate_max = VectorX::Constant(2, 3.0);
  return c;
}

// The defect, boundary-condition and cost-residual Jacobians against central differences, for
// both quadratures, fixed and free horizon.
TEST(HermiteSimpsonTranscription, JacobiansMatchFiniteDifferences) {
  auto rng = MakeRng();
  for (bool free_time : {false, true}) {
    for (CostQuadrature q : {CostQuadrature::kSimpson, CostQuadrature::kNodes}) {
      SCOPED_TRACE(::testing::Message() << "free_time " << free_time << " quadrature "
                                        << ToString(q) << " seed " << Seed());
      ForcedPendulum problem(/*time_invariant=*/free_time);
      CollocationOptions options;
      options.num_nodes = 4;
      options.cost_quadrature = q;
      HermiteSimpsonTranscription t(&problem, options, PendulumConstraints(free_time));
      const VectorX z = RandomPoint(t, &rng);
      t.Evaluate(z, true);
      const MatrixX c_jac = t.constraint_jacobian().ToDense();
      const MatrixX r_jac = t.residual_jacobian().ToDense();
      auto constraints = [&](const VectorX& zz) {
        t.Evaluate(zz, false);
        return VectorX(t.constraint_values());
      };
      auto residuals = [&](const VectorX& zz) {
        t.Evaluate(zz, false);
        return VectorX(t.residuals());
      };
      EXPECT_TRUE(primer::testing::JacobianMatches(constraints, z, c_jac));
      EXPECT_TRUE(primer::testing::JacobianMatches(residuals, z, r_jac));
    }
  }
}

TEST(HermiteSimpsonTranscription, LayoutAndRateLimits) {
  ForcedPendulum problem;
  CollocationOptions options;
  options.num_nodes = 5;
  HermiteSimpsonTranscription t(&problem, options, PendulumConstraints(false));
  EXPECT_EQ(t.num_variables(), 5 * 5);
  EXPECT_EQ(t.num_constraints(), 2 + 4 * 3 + 1);
  EXPECT_EQ(t.num_residuals(), (5 + 4) * 4);
  EXPECT_EQ(t.num_inequalities(), 2 * 2 * 4);
  // A control ramp at exactly the rate limit is feasible; 1 % faster violates by 1 % of r h.
  VectorX z = VectorX::Zero(t.num_variables());
  const double h = 0.8 / 4;
  for (int k = 0; k < 5; ++k) z[t.control_offset(k)] = 3.0 * h * k;
  EXPECT_NEAR(t.MaxBoundViolation(z), 0.0, 1e-15);
  for (int k = 0; k < 5; ++k) z[t.control_offset(k)] = 1.01 * 3.0 * h * k;
  EXPECT_NEAR(t.MaxBoundViolation(z), 0.01 * 3.0 * h, 1e-12);
}

// Solves the defects and initial condition for ẋ = x² by Newton's method and compares x(T)
// with the exact x0 / (1 - x0 T): the error falls by the scheme's order (4) as h halves.
TEST(HermiteSimpsonTranscription, StateErrorFallsAtFourthOrder) {
  ScalarRiccati problem;
  OcpConstraints c;
  c.duration = 1.0;
  c.x_initial = VectorX::Constant(1, 0.5);
  const double exact = 0.5 / (1.0 - 0.5 * 1.0);
  std::vector<double> errors;
  for (int intervals : {4, 8, 16, 32}) {
    CollocationOptions options;
    options.num_nodes = intervals + 1;
    HermiteSimpsonTranscription t(&problem, options, c);
    VectorX z = t.InitialGuess();
    // The controls do not enter: pin them with extra rows u_k = 0 so the system is square.
    for (int it = 0; it < 30; ++it) {
      t.Evaluate(z, true);
      MatrixX a(t.num_constraints() + options.num_nodes, t.num_variables());
      a << t.constraint_jacobian().ToDense(), MatrixX::Zero(options.num_nodes, t.num_variables());
      VectorX b(a.rows());
      b << t.constraint_values(), VectorX::Zero(options.num_nodes);
      for (int k = 0; k < options.num_nodes; ++k) {
        a(t.num_constraints() + k, t.control_offset(k)) = 1.0;
        b[t.num_constraints() + k] = z[t.control_offset(k)];
      }
      const VectorX step = a.fullPivLu().solve(b);
      z -= step;
      if (step.lpNorm<Eigen::Infinity>() < 1e-14) break;
    }
    t.Evaluate(z, false);
    ASSERT_LT(t.MaxConstraintViolation(), 1e-12);
    errors.push_back(std::abs(z[t.state_offset(options.num_nodes - 1)] - exact));
  }
  for (size_t i = 1; i < errors.size(); ++i) {
    const double ratio = errors[i - 1] / errors[i];
    SCOPED_TRACE(::testing::Message() << "errors " << errors[i - 1] << " -> " << errors[i]);
    // Fourth order: 16x per halving; the asymptotic ratio is approached from either side.
    EXPECT_GT(ratio, 13.0);
    EXPECT_LT(ratio, 19.0);
  }
}

// The Hermite interpolant and the Simpson cost are exact for the minimum-energy transfer's
// optimum (u linear, x cubic): zero defect and J = ∫ ½u² dt = 6 at the analytic solution.
TEST(HermiteSimpsonTranscription, ExactOnCubicTrajectories) {
  DoubleIntegrator problem;
  OcpConstraints c;
  c.x_initial = VectorX::Zero(2);
  c.x_final = (VectorX(2) << 1.0, 0.0).finished();
  CollocationOptions options;
  options.num_nodes = 3;
  HermiteSimpsonTranscription t(&problem, options, c);
  VectorX z(t.num_variables());
  for (int k = 0; k < 3; ++k) {
    const double s = 0.5 * k;
    z.segment(t.state_offset(k), 3) << 3 * s * s - 2 * s * s * s, 6 * s - 6 * s * s, 6 - 12 * s;
  }
  t.Evaluate(z, false);
  EXPECT_LT(t.MaxConstraintViolation(), 1e-14);
  EXPECT_NEAR(t.Cost(), 6.0, 1e-13);
  EXPECT_NEAR(t.StateAt(z, 0.25)[0], 3 * 0.0625 - 2 * 0.015625, 1e-14);
  EXPECT_NEAR(t.ControlAt(z, 0.25)[0], 3.0, 1e-14);
}

// RolloutGuess integrates the dynamics with held controls: for ẍ = u = 0.5 from rest, x = t²/4
// exactly (RK4 is exact on this quadratic), so the defects vanish and the controls are held.
TEST(HermiteSimpsonTranscription, RolloutGuessFollowsTheDynamics) {
  DoubleIntegrator problem;
  OcpConstraints c;
  c.duration = 2.0;
  c.x_initial = VectorX::Zero(2);
  c.u_upper = VectorX::Constant(1, 0.4);
  CollocationOptions options;
  options.num_nodes = 5;
  HermiteSimpsonTranscription t(&problem, options, c);
  const VectorX z = t.RolloutGuess(VectorX::Constant(1, 0.5), 3);
  for (int k = 0; k < 5; ++k) {
    const double time = 0.5 * k;
    EXPECT_DOUBLE_EQ(z[t.control_offset(k)], 0.4);  // clipped to u_upper
    EXPECT_NEAR(z[t.state_offset(k)], 0.2 * time * time, 1e-14);
    EXPECT_NEAR(z[t.state_offset(k) + 1], 0.4 * time, 1e-14);
  }
  t.Evaluate(z, false);
  EXPECT_LT(t.MaxConstraintViolation(), 1e-14);
  EXPECT_THROW(t.RolloutGuess(VectorX::Zero(1), 0), Error);
}

TEST(HermiteSimpsonTranscription, RejectsBadInput) {
  DoubleIntegrator problem;
  CollocationOptions options;
  options.num_nodes = 1;
  try {
    HermiteSimpsonTranscription t(&problem, options, OcpConstraints{});
    FAIL() << "expected primer::Error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "CollocationOptions: num_nodes = 1, must be >= 2");
  }
  OcpConstraints c;
  c.u_lower = VectorX::Constant(2, -1.0);
  EXPECT_THROW(HermiteSimpsonTranscription(&problem, CollocationOptions{}, c), Error);
  ForcedPendulum varying(/*time_invariant=*/false);
  OcpConstraints free_time;
  free_time.free_final_time = true;
  EXPECT_THROW(HermiteSimpsonTranscription(&varying, CollocationOptions{}, free_time), Error);
}

}  // namespace
}  // namespace primer::control
