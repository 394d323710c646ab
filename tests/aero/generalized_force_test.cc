#include "aero/generalized_force.h"

#include <cmath>
#include <random>

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "common/rng.h"
#include "support/allocation_counter.h"
#include "support/derivative_check.h"

namespace primer::aero {
namespace {

constexpr int kNv = 4;

// A point on a little spatial arm: roll q0 about x, then a hinge q1 about the rotated z, a
// slider q2 along y and a translation q3 of the base along x (m, rad).
template <typename T>
Vector3<T> Point(const Eigen::Matrix<T, kNv, 1>& q) {
  using std::cos;
  using std::sin;
  const T l = T(0.09) + q[2];
  const Vector3<T> local(l * cos(q[1]), l * sin(q[1]), T(0.02));
  const Vector3<T> rolled(local[0], cos(q[0]) * local[1] - sin(q[0]) * local[2],
                          sin(q[0]) * local[1] + cos(q[0]) * local[2]);
  return rolled + Vector3<T>(q[3], T(0.0), T(0.0));
}

TEST(AddGeneralizedForce, MatchesFiniteDifferencesOfVirtualWork) {
  SCOPED_TRACE(::testing::Message() << "seed " << Seed());
  auto rng = MakeRng(20);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Eigen::Matrix<double, kNv, 1> q;
  for (int i = 0; i < kNv; ++i) q[i] = uniform(rng);
  const Vector3d force(uniform(rng), uniform(rng), uniform(rng));
  // The point Jacobian by automatic differentiation (independent of the finite differences).
  using Jet = ceres::Jet<double, kNv>;
  Eigen::Matrix<Jet, kNv, 1> qj;
  for (int i = 0; i < kNv; ++i) qj[i] = Jet(q[i], i);
  const Vector3<Jet> pj = Point<Jet>(qj);
  Eigen::Matrix<double, 3, Eigen::Dynamic> jacobian(3, kNv);
  for (int r = 0; r < 3; ++r) jacobian.row(r) = pj[r].v.transpose();

  VectorX generalized = VectorX::Zero(kNv);
  AddGeneralizedForce<double>(jacobian, force, generalized);
  // Virtual work W(q) = F · p(q) with F held fixed: Q = ∂W/∂q.
  auto work = [&](const VectorX& x) {
    return VectorX::Constant(1, force.dot(Point<double>(x)));
  };
  EXPECT_TRUE(testing::JacobianMatches(work, q, generalized.transpose(), {1e-6, 1e-12}));

  // Two forces at the same point accumulate.
  AddGeneralizedForce<double>(jacobian, force, generalized);
  VectorX twice = VectorX::Zero(kNv);
  AddGeneralizedForce<double>(jacobian, Vector3d(2 * force), twice);
  EXPECT_TRUE(testing::MatricesMatch(generalized, twice, {1e-15, 1e-15}));
}

TEST(AddGeneralizedForce, WorksWithJetsWithoutAllocating) {
  using Jet = ceres::Jet<double, 2>;
  Eigen::Matrix<Jet, 3, Eigen::Dynamic> jacobian(3, kNv);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < kNv; ++c) jacobian(r, c) = Jet(0.1 * (r + 1) * (c + 1));
  }
  const Vector3<Jet> force(Jet(1.0, 0), Jet(2.0, 1), Jet(-1.0));
  Eigen::Matrix<Jet, Eigen::Dynamic, 1> generalized = Eigen::Matrix<Jet, Eigen::Dynamic, 1>::Constant(kNv, Jet(0.0));
  {
    const primer::testing::AllocationCounter allocations;
    AddGeneralizedForce<Jet>(jacobian, force, generalized);
    EXPECT_EQ(allocations.count(), 0);
  }
  // Q_c = Σ_r J(r, c) F_r = 0.1 (c + 1)(1·1 + 2·2 + 3·(-1)) = 0.2 (c + 1); ∂Q_c/∂F_0 = 0.1(c+1).
  for (int c = 0; c < kNv; ++c) {
    EXPECT_NEAR(generalized[c].a, 0.2 * (c + 1), 1e-15);
    EXPECT_NEAR(generalized[c].v[0], 0.1 * (c + 1), 1e-15);
    EXPECT_NEAR(generalized[c].v[1], 0.2 * (c + 1), 1e-15);
  }
}

}  // namespace
}  // namespace primer::aero
