#include "support/derivative_check.h"

#include <cmath>

#include <gtest/gtest.h>

namespace primer::testing {
namespace {

// f(x) = (sin(x0) * x1, exp(x1) + x0^3)
VectorX F(const VectorX& x) {
  VectorX y(2);
  y << std::sin(x[0]) * x[1], std::exp(x[1]) + x[0] * x[0] * x[0];
  return y;
}

MatrixX DF(const VectorX& x) {
  MatrixX j(2, 2);
  j << std::cos(x[0]) * x[1], std::sin(x[0]), 3 * x[0] * x[0], std::exp(x[1]);
  return j;
}

TEST(DerivativeCheck, AcceptsTheRightJacobian) {
  VectorX x(2);
  x << 0.7, -1.3;
  EXPECT_TRUE(JacobianMatches(F, x, DF(x)));
}

TEST(DerivativeCheck, RejectsAWrongJacobian) {
  VectorX x(2);
  x << 0.7, -1.3;
  MatrixX wrong = DF(x);
  wrong(1, 0) *= 1.0 + 1e-4;  // a small, realistic slip (a missing term would be far bigger)
  const ::testing::AssertionResult result = JacobianMatches(F, x, wrong);
  EXPECT_FALSE(result);
  EXPECT_NE(std::string(result.message()).find("worst entry (1, 0)"), std::string::npos);
}

TEST(DerivativeCheck, RejectsNonFiniteEntries) {
  VectorX x(2);
  x << 0.7, -1.3;
  MatrixX wrong = DF(x);
  wrong(0, 1) = std::nan("");
  EXPECT_FALSE(JacobianMatches(F, x, wrong));
}

}  // namespace
}  // namespace primer::testing
