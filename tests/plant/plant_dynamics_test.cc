// The right-hand side: Jet equals double, its Jacobian matches central differences, the
// constraint torques satisfy virtual work, and a step allocates nothing.

#include "plant/plant_dynamics.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "common/rng.h"
#include "plant/plant_io.h"
#include "plant/simulate.h"
#include "support/allocation_counter.h"
#include "support/derivative_check.h"

namespace primer::plant {
namespace {

const PlantModel& Model() {
  static const PlantModel* model = new PlantModel(LoadPlant("aerobat"));
  return *model;
}

// A random non-zero flight state: rates, aero states, primers off nominal (within the
// actuator's linear range: |command - length| / τ below the rate limit).
void RandomState(const PlantModel& model, VectorX* x, VectorX* u) {
  auto rng = MakeRng();
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  *x = model.InitialState();
  for (int k = 0; k < 3; ++k) {
    (*x)[StateLayout::kVelocity + k] += 0.5 * uni(rng);
    (*x)[StateLayout::kBodyRate + k] = 3.0 * uni(rng);
    (*x)[StateLayout::kPosition + k] = 0.1 * uni(rng);
  }
  Vector4d q = QuaternionFromAttitude(0.2 * uni(rng), 0.3 + 0.1 * uni(rng), 0.2 * uni(rng));
  x->segment<4>(StateLayout::kAttitude) = q;
  (*x)[StateLayout::kCrank] = 0.7 + 0.2 * uni(rng);
  (*x)[StateLayout::kCrankRate] = 60.0 + 5.0 * uni(rng);
  *u = model.NominalCommands();
  for (int i = 0; i < model.nu(); ++i) {
    const int k = i % model.num_sites();
    const double span = model.site_max(k) - model.site_min(k);
    (*x)[StateLayout::kPrimers + i] = model.site_nominal(k) + 0.05 * span * (0.5 + 0.5 * uni(rng));
    (*u)[i] = (*x)[StateLayout::kPrimers + i] + 3e-4 * uni(rng);
  }
  for (int i = model.layout().aero; i < model.nx(); ++i) (*x)[i] = 0.05 * uni(rng);
}

VectorX Rhs(const PlantModel& model, const PlantOptions& options, const VectorX& x,
            const VectorX& u) {
  DynamicsWorkspace<double> ws(model);
  VectorX x_dot(model.nx());
  EXPECT_TRUE(EvaluateDynamics<double>(model, options, x, u, false, &ws, x_dot)) << ws.failure;
  return x_dot;
}

constexpr int kJetSize = 75;  // nx + nu for the Aerobat (3 sites per wing)
using Jet = ceres::Jet<double, kJetSize>;

// The mass-matrix solve (an L D Lᵀ factorization of the leading n x n block): the solution of
// random symmetric positive definite systems of every size to round-off, the block beyond n
// ignored, and a matrix that is not positive definite refused.
TEST(PlantDynamics, MassMatrixSolveSolvesPositiveDefiniteSystemsAndRefusesOthers) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> entry(-1.0, 1.0);
  for (int n = 1; n <= 7; ++n) {
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::Matrix<double, 7, 7> g;
      for (int i = 0; i < 49; ++i) g.data()[i] = entry(rng);
      // A G Gᵀ + 0.1 I block, padded with junk the solve must not read.
      Eigen::Matrix<double, 7, 7> a = Eigen::Matrix<double, 7, 7>::Constant(1e300);
      a.topLeftCorner(n, n) = g.topLeftCorner(n, n) * g.topLeftCorner(n, n).transpose() +
                              0.1 * Eigen::MatrixXd::Identity(n, n);
      Eigen::Matrix<double, 7, 1> b = Eigen::Matrix<double, 7, 1>::Constant(7.0);
      for (int i = 0; i < n; ++i) b[i] = entry(rng);
      const Eigen::MatrixXd a_n = a.topLeftCorner(n, n);
      const Eigen::VectorXd b_n = b.head(n);
      Eigen::Matrix<double, 7, 7> factor = a;
      Eigen::Matrix<double, 7, 1> x = b;
      ASSERT_TRUE(internal::CholeskySolve<double>(&factor, &x, n)) << n;
      const Eigen::VectorXd residual = a_n * x.head(n) - b_n;
      const double scale = a_n.norm() * x.head(n).norm() + b_n.norm();
      EXPECT_LT(residual.norm(), 1e-13 * scale) << "n " << n << " trial " << trial;
      for (int i = n; i < 7; ++i) EXPECT_EQ(x[i], 7.0);  // untouched beyond n
    }
  }
  // Indefinite: eigenvalues 3 and -1.
  Eigen::Matrix<double, 7, 7> a = Eigen::Matrix<double, 7, 7>::Identity();
  a.topLeftCorner(2, 2) << 1.0, 2.0, 2.0, 1.0;
  Eigen::Matrix<double, 7, 1> b = Eigen::Matrix<double, 7, 1>::Ones();
  EXPECT_FALSE(internal::CholeskySolve<double>(&a, &b, 2));
}

TEST(PlantDynamics, JetRightHandSideEqualsDoubleAndMatchesFiniteDifferences) {
  const PlantModel& model = Model();
  ASSERT_EQ(model.nx() + model.nu(), kJetSize);
  // Free flight with either crank mode, and a roll gimbal in a wind tunnel (held rows removed,
  // the freestream in the strip velocities).
  TestStand gimbal;
  gimbal.kind = StandKind::kWindTunnel;
  gimbal.freestream_speed_mps = 2.08;
  gimbal.free_rotations = {true, false, false};
  const std::pair<CrankMode, TestStand> cases[] = {{CrankMode::kRegulated, TestStand{}},
                                                   {CrankMode::kUnregulated, TestStand{}},
                                                   {CrankMode::kRegulated, gimbal}};
  for (const auto& [mode, stand] : cases) {
    PlantOptions options;
    options.crank_mode = mode;
    options.stand = stand;
    VectorX x, u;
    RandomState(model, &x, &u);
    const VectorX f = Rhs(model, options, x, u);
    VectorXT<Jet> xj(model.nx()), uj(model.nu()), fj(model.nx());
    for (int i = 0; i < model.nx(); ++i) xj[i] = Jet(x[i], i);
    for (int i = 0; i < model.nu(); ++i) uj[i] = Jet(u[i], model.nx() + i);
    DynamicsWorkspace<Jet> wsj(model);
    ASSERT_TRUE(EvaluateDynamics<Jet>(model, options, xj, uj, true, &wsj, fj)) << wsj.failure;
    MatrixX jacobian(model.nx(), kJetSize);
    // Values: the same operations in the same order; only Eigen's 3-vector kernels may round
    // differently, hence a round-off tolerance rather than bit equality.
    constexpr double kValueTolerance = 1e-12;
    for (int i = 0; i < model.nx(); ++i) {
      EXPECT_NEAR(fj[i].a, f[i], kValueTolerance * (1.0 + std::abs(f[i]))) << "row " << i;
      jacobian.row(i) = fj[i].v.transpose();
    }
    // The checker differences in millimetres for the primer lengths (state and commands):
    // its step cbrt(eps) max(1, |z|) is sized for variables of order one, and 6e-6 m is too
    // coarse for lengths whose effects vary on a 0.1 mm scale. J' = J diag(scale).
    VectorX scale = VectorX::Ones(kJetSize);
    scale.segment(StateLayout::kPrimers, model.nu()).setConstant(1e-3);
    scale.tail(model.nu()).setConstant(1e-3);
    VectorX z(kJetSize);
    z << x, u;
    z = z.cwiseQuotient(scale);
    auto fun = [&](const VectorX& zz) {
      const VectorX si = zz.cwiseProduct(scale);
      return Rhs(model, options, si.head(model.nx()), si.tail(model.nu()));
    };
    jacobian = jacobian * scale.asDiagonal();
    // Default relative tolerance; the absolute floor is 1e-6 of the largest entries (rates of
    // up to ~1e4 per unit).
    testing::DerivativeCheckOptions check;
    check.relative_tolerance = 1e-6;
    check.absolute_tolerance = 1e-5;
    EXPECT_TRUE(testing::JacobianMatches(fun, z, jacobian, check))
        << ToString(mode) << ", " << stand.Describe();
  }
}

// The linkage part of the Jet path is exact, not a difference in p: the joint angles, rates
// and accelerations (with the primer-curvature term ṗᵀ h_pp ṗ and the slopes of h_φφ, h_φp,
// h_p) as functions of the crank angle and rate, the primer lengths and the commands, against
// the shared checker at 1e-10 relative — two orders tighter than the whole right-hand side's
// check, beyond what the former p-differences (step 1e-6 m, ~1e-9) could pass. The regulated
// crank's φ̈ depends on φ̇ only, so these outputs are the kinematics alone. Primers moving
// (commands off the lengths) at three random states, then with the rate limit holding the
// first site of each wing only (p̈ no longer proportional to ṗ: the extra curvature pass along
// p̈) and holding every site (p̈ = 0).
TEST(PlantDynamics, JetLinkageKinematicsAreExactToTheChecker) {
  const PlantModel& model = Model();
  const int ns = model.num_sites(), nu = model.nu();
  constexpr int kInputs = 2 + 4 * 3;
  ASSERT_EQ(2 + 2 * nu, kInputs);
  using JetK = ceres::Jet<double, kInputs>;
  PlantOptions options;
  auto rng = MakeRng();
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    VectorX x, u;
    RandomState(model, &x, &u);
    x[StateLayout::kCrank] = 2.0 * uni(rng);  // anywhere in the cycle
    if (trial >= 3) {
      // 1.5 mm off the length: (u - p) / τ = 150 mm/s, 1.5 times the rate limit.
      ASSERT_GT(1.5e-3 / model.parameters().primer_time_constant_s,
                1.2 * model.parameters().primer_rate_limit_mps);
      for (int side = 0; side < 2; ++side) {
        for (int k = 0; k < (trial == 3 ? 1 : ns); ++k) {
          const int i = side * ns + k;
          const double p = x[StateLayout::kPrimers + i];
          u[i] = p + 1.5e-3 < model.site_max(k) ? p + 1.5e-3 : p - 1.5e-3;
          ASSERT_GT(u[i], model.site_min(k));
          ASSERT_LT(u[i], model.site_max(k));
        }
      }
    }
    // z = (φ, φ̇, p (mm), u (mm)): the checker's step suits variables of order one.
    VectorX z(kInputs);
    z[0] = x[StateLayout::kCrank];
    z[1] = x[StateLayout::kCrankRate];
    z.segment(2, nu) = 1e3 * x.segment(StateLayout::kPrimers, nu);
    z.tail(nu) = 1e3 * u;
    auto kinematics = [&](const VectorX& zz) {
      VectorX xx = x, uu = zz.tail(nu) * 1e-3;
      xx[StateLayout::kCrank] = zz[0];
      xx[StateLayout::kCrankRate] = zz[1];
      xx.segment(StateLayout::kPrimers, nu) = zz.segment(2, nu) * 1e-3;
      DynamicsWorkspace<double> ws(model);
      VectorX x_dot(model.nx());
      EXPECT_TRUE(EvaluateDynamics<double>(model, options, xx, uu, false, &ws, x_dot));
      VectorX out(12);
      for (int side = 0; side < 2; ++side) {
        for (int j = 0; j < 2; ++j) {
          out[6 * side + j] = ws.joint_angle[side][j];
          out[6 * side + 2 + j] = ws.joint_rate[side][j];
          out[6 * side + 4 + j] = ws.joint_acceleration[side][j];
        }
      }
      return out;
    };
    VectorXT<JetK> xj(model.nx()), uj(nu), fj(model.nx());
    for (int i = 0; i < model.nx(); ++i) xj[i] = JetK(x[i]);
    xj[StateLayout::kCrank] = JetK(x[StateLayout::kCrank], 0);
    xj[StateLayout::kCrankRate] = JetK(x[StateLayout::kCrankRate], 1);
    for (int i = 0; i < nu; ++i) {
      xj[StateLayout::kPrimers + i] = JetK(x[StateLayout::kPrimers + i], 2 + i);
      uj[i] = JetK(u[i], 2 + nu + i);
    }
    DynamicsWorkspace<JetK> wsj(model);
    ASSERT_TRUE(EvaluateDynamics<JetK>(model, options, xj, uj, false, &wsj, fj)) << wsj.failure;
    MatrixX jacobian(12, kInputs);
    for (int side = 0; side < 2; ++side) {
      for (int j = 0; j < 2; ++j) {
        jacobian.row(6 * side + j) = wsj.joint_angle[side][j].v.transpose();
        jacobian.row(6 * side + 2 + j) = wsj.joint_rate[side][j].v.transpose();
        jacobian.row(6 * side + 4 + j) = wsj.joint_acceleration[side][j].v.transpose();
      }
    }
    VectorX scale = VectorX::Ones(kInputs);
    scale.tail(2 * nu).setConstant(1e-3);
    jacobian = jacobian * scale.asDiagonal();
    // The shared checker (second-order central differences, step cbrt(eps) max(1, |z|)) at
    // its own resolution here: 1-2e-10 relative on the φ̇, p and u columns (measured worst
    // 2.1e-10), and on the φ column its round-off, ~2e-16 · 1e4 rad/s² / 6e-6 rad ~ 3e-7
    // (measured 2.9e-7), hence relative 5e-10 with an absolute floor of 5e-7.
    testing::DerivativeCheckOptions check;
    check.relative_tolerance = 5e-10;
    check.absolute_tolerance = 5e-7;
    EXPECT_TRUE(testing::JacobianMatches(kinematics, z, jacobian, check)) << "trial " << trial;
    // Exact to 1e-10: against Richardson-extrapolated central differences (fourth order,
    // steps h and h/2 with h = 1e-4 max(1, |z|), 2e-3 rad on φ where round-off dominates)
    // through the same checker's comparison rule.
    MatrixX numeric(12, kInputs);
    for (int c = 0; c < kInputs; ++c) {
      const double h = (c == 0 ? 2e-3 : 1e-4) * std::max(1.0, std::abs(z[c]));
      auto central = [&](double step) {
        VectorX zp = z, zm = z;
        zp[c] += step;
        zm[c] -= step;
        return VectorX((kinematics(zp) - kinematics(zm)) / (2.0 * step));
      };
      numeric.col(c) = (4.0 * central(0.5 * h) - central(h)) / 3.0;
    }
    check.relative_tolerance = 1e-10;
    check.absolute_tolerance = 1e-8;
    EXPECT_TRUE(testing::MatricesMatch(jacobian, numeric, check)) << "trial " << trial;
  }
}

TEST(PlantDynamics, JacobianCheckRejectsAWrongJacobian) {
  const PlantModel& model = Model();
  PlantOptions options;
  VectorX x, u;
  RandomState(model, &x, &u);
  VectorX z(model.nx() + model.nu());
  z << x, u;
  auto fun = [&](const VectorX& zz) {
    return Rhs(model, options, zz.head(model.nx()), zz.tail(model.nu()));
  };
  MatrixX wrong = testing::NumericalJacobian(fun, z);
  wrong(StateLayout::kBodyRate, StateLayout::kCrank) *= 1.01;
  testing::DerivativeCheckOptions check;
  check.relative_tolerance = 1e-5;
  check.absolute_tolerance = 1e-4;
  EXPECT_FALSE(testing::JacobianMatches(fun, z, wrong, check));
}

TEST(PlantDynamics, ConstraintTorquesDoTheMotorsVirtualWork) {
  // Σ_wings h_φ5 (τ_s - τ_e) + h_φ6 τ_e = τ_m (plant_dynamics.h): the joint torques the linkage
  // delivers, projected through the linkage, are exactly what the crank motor supplies.
  const PlantModel& model = Model();
  PlantOptions options;
  VectorX x, u;
  RandomState(model, &x, &u);
  for (int i = 0; i < model.nu(); ++i) u[i] = x[StateLayout::kPrimers + i];  // ṗ = 0
  DynamicsWorkspace<double> ws(model);
  VectorX x_dot(model.nx());
  ASSERT_TRUE(EvaluateDynamics<double>(model, options, x, u, true, &ws, x_dot));
  linkage::LinkageWorkspace lw(model.linkage());
  double work = 0.0;
  for (int side = 0; side < 2; ++side) {
    VectorX p = model.linkage().nominal_parameters();
    for (int k = 0; k < model.num_sites(); ++k) {
      p[model.site_parameter(k)] = x[model.layout().PrimerIndex(side, k)];
    }
    ASSERT_EQ(linkage::Solve(model.linkage(), p, x[StateLayout::kCrank], 1.0, 0.0, false, &lw),
              Termination::kConverged);
    const double j5 = lw.rate(model.shoulder_angle()), j6 = lw.rate(model.distal_angle());
    work += j5 * (ws.joint_torque[side][0] - ws.joint_torque[side][1]) +
            j6 * ws.joint_torque[side][1];
  }
  constexpr double kTolerance = 1e-9;  // round-off on torques of order 1 N·m
  EXPECT_NEAR(work, ws.motor_torque, kTolerance * (1.0 + std::abs(ws.motor_torque)));
  EXPECT_GT(std::abs(ws.motor_torque), 1e-3);
}

TEST(PlantDynamics, JointAccelerationIsTheSecondDerivativeOfTheLinkageAlongARun) {
  // θ = h(φ, p) exactly, so along any run the plant's θ̈ (its dynamics outputs) must be the
  // second time derivative of h(φ(t), p(t)) recomputed by the linkage from the recorded crank
  // angle and primer lengths, including the term h_pp[ṗ, ṗ] of (C1). The primers sweep
  // (left from 0.7 to 0.2 of each range, right the reverse, every site): each starts on its
  // 0.1 m/s rate limit and leaves it at its own time, so the run covers ṗ saturated and in
  // the linear zone.
  const PlantModel& model = Model();
  const int ns = model.num_sites();
  PlantOptions options;
  VectorX x = model.InitialState();
  VectorX u = model.NominalCommands();
  for (int k = 0; k < ns; ++k) {
    const double lo = model.site_min(k), span = model.site_max(k) - lo;
    x[model.layout().PrimerIndex(0, k)] = lo + 0.7 * span;
    u[k] = lo + 0.2 * span;
    x[model.layout().PrimerIndex(1, k)] = lo + 0.2 * span;
    u[ns + k] = lo + 0.7 * span;
  }
  constexpr double kDt = 1e-4;
  constexpr int kSteps = 1000;  // 0.1 s, one flapping cycle
  PlantWorkspace ws(model);
  DynamicsWorkspace<double> outputs(model);
  linkage::LinkageWorkspace lw(model.linkage());
  VectorX x_dot(model.nx());
  std::vector<Eigen::Matrix2d> theta, theta_ddot;
  std::vector<unsigned> saturated;  // bit per (wing, site): on the rate limit
  for (int step = 0; step <= kSteps; ++step) {
    ASSERT_TRUE(EvaluateDynamics<double>(model, options, x, u, true, &outputs, x_dot))
        << outputs.failure;
    Eigen::Matrix2d angle, acceleration;
    unsigned bits = 0;
    for (int side = 0; side < 2; ++side) {
      VectorX p = model.linkage().nominal_parameters();
      for (int k = 0; k < ns; ++k) {
        const int i = model.layout().PrimerIndex(side, k);
        p[model.site_parameter(k)] = x[i];
        const double rate = (u[side * ns + k] - x[i]) / model.parameters().primer_time_constant_s;
        if (std::abs(rate) > model.parameters().primer_rate_limit_mps) {
          bits |= 1u << (side * ns + k);
        }
      }
      ASSERT_EQ(linkage::Solve(model.linkage(), p, x[StateLayout::kCrank], 1.0, 0.0, false, &lw),
                Termination::kConverged);
      angle(side, 0) = lw.angle(model.shoulder_angle());
      angle(side, 1) = lw.angle(model.distal_angle());
      for (int j = 0; j < 2; ++j) acceleration(side, j) = outputs.joint_acceleration[side][j];
    }
    theta.push_back(angle);
    theta_ddot.push_back(acceleration);
    saturated.push_back(bits);
    if (step < kSteps) {
      ASSERT_EQ(Step(model, options, u, kDt, false, x, &ws), Termination::kConverged);
    }
  }
  // Fourth-order central second difference; skipped where a site enters or leaves its rate
  // limit inside the five-point stencil (p̈ jumps there, so θ̈ does).
  double worst = 0.0, largest = 0.0, worst_at = -1.0;
  int compared = 0, compared_saturated = 0;
  for (int k = 2; k + 2 <= kSteps; ++k) {
    bool same = true;
    for (int i = k - 2; i <= k + 2; ++i) same = same && saturated[i] == saturated[k];
    if (!same) continue;
    ++compared;
    if (saturated[k] != 0) ++compared_saturated;
    const Eigen::Matrix2d fd = (-theta[k + 2] + 16.0 * theta[k + 1] - 30.0 * theta[k] +
                                16.0 * theta[k - 1] - theta[k - 2]) /
                               (12.0 * kDt * kDt);
    const double e = (fd - theta_ddot[k]).cwiseAbs().maxCoeff();
    largest = std::max(largest, theta_ddot[k].cwiseAbs().maxCoeff());
    if (e > worst) {
      worst = e;
      worst_at = k * kDt;
    }
  }
  // Both regimes are covered, and nearly every step is compared.
  EXPECT_GT(compared_saturated, 300);
  EXPECT_GT(compared - compared_saturated, 300);
  EXPECT_GT(compared, kSteps - 40);
  // Tolerance: the stencil's truncation error dt⁴/90 θ⁽⁶⁾ and round-off ~5 eps |θ| / dt²
  // (~1e-7 rad/s²), the RK4 error of the recorded φ, p, and the O(δ²) error of the plant's
  // central difference for h_pp (plant_dynamics.h). Without h_pp the error is ~4e2 rad/s².
  constexpr double kAccelerationTolerance = 1e-2;  // rad/s², against θ̈ up to ~1.4e4 rad/s²
  EXPECT_LT(worst, kAccelerationTolerance) << "at t = " << worst_at << " s, max |θ̈| = " << largest;
  std::printf(
      "[ joint acceleration ] max |θ̈ - Δ²h| = %.3e rad/s² (t = %.4f s), max |θ̈| = %.3e, "
      "%d steps compared (%d on the rate limit)\n",
      worst, worst_at, largest, compared, compared_saturated);
}

TEST(PlantDynamics, Rk4StepDoesNotAllocate) {
  const PlantModel& model = Model();
  PlantOptions options;
  VectorX x, u;
  RandomState(model, &x, &u);
  PlantWorkspace ws(model);
  ASSERT_EQ(Step(model, options, u, 1e-4, true, x, &ws), Termination::kConverged);  // warm
  long count = -1;
  Termination status;
  {
    testing::AllocationCounter counter;
    status = Step(model, options, u, 1e-4, true, x, &ws);
    status = Step(model, options, u, 1e-4, false, x, &ws);
    count = counter.count();
  }
  EXPECT_EQ(status, Termination::kConverged);
  EXPECT_EQ(count, 0);
}

TEST(PlantDynamics, AllocationCounterSeesAnAllocation) {
  // The check above can fail: building a workspace allocates and is counted.
  testing::AllocationCounter counter;
  PlantWorkspace ws(Model());
  EXPECT_GT(counter.count(), 0);
}

TEST(PlantDynamics, NonFiniteStateIsATerminationNotAnException) {
  const PlantModel& model = Model();
  PlantOptions options;
  VectorX x = model.InitialState();
  x[model.layout().aero] = std::numeric_limits<double>::quiet_NaN();
  PlantWorkspace ws(model);
  EXPECT_EQ(Step(model, options, model.NominalCommands(), 1e-4, false, x, &ws),
            Termination::kNumericalFailure);
}

TEST(PlantOptions, IsValidNamesFieldValueAndRule) {
  std::string why;
  PlantOptions o;
  EXPECT_TRUE(o.IsValid(&why));
  o.time_step_s = -1e-4;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "PlantOptions: time_step_s = -0.0001, must be in (0, 0.01]");
  o = PlantOptions();
  o.decimation = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "PlantOptions: decimation = 0, must be >= 1");
  o = PlantOptions();
  o.controller_period_s = 1e-5;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("controller_period_s"), std::string::npos);
  EXPECT_EQ(CrankModeFromString("unregulated"), CrankMode::kUnregulated);
  EXPECT_THROW(CrankModeFromString("free"), Error);
}

TEST(PlantModel, BadParametersThrowNamingTheField) {
  PlantParameters p = LoadPlant("aerobat");
  p.radius.mass_kg = -1.0;
  try {
    PlantModel model(p);
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("radius.mass_kg = -1"), std::string::npos) << e.what();
  }
  p = LoadPlant("aerobat");
  p.primer_sites = {"L3a"};
  EXPECT_THROW(PlantModel model(p), Error);
}

}  // namespace
}  // namespace primer::plant
