// The Aerobat's trimmed periodic orbit and its Floquet multipliers (label "slow": one trim,
// one Jet monodromy, one central-difference monodromy, a few periods of simulation; ~10 s in
// Release).

#include <cmath>
#include <complex>
#include <vector>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "common/units.h"
#include "plant/plant_io.h"
#include "plant/simulate.h"
#include "plant/trim.h"

namespace primer::plant {
namespace {

// The trim promises an orbit residual <= 1e-8 (trim.h); the shooting stops at 1e-10.
constexpr double kOrbitResidual = 1e-8;
// A simulation from the orbit repeats, period after period, to this relative accuracy.
constexpr double kRepeatTolerance = 1e-6;
// Jet and central-difference multipliers agree to this (relative to max(1, |μ|)).
constexpr double kMultiplierTolerance = 1e-4;
// Step of the central differences in every reduced coordinate (rad, m/s, rad/s, m, m²/s):
// truncation ~ h² |P'''| ~ 1e-10, round-off ~ 1e-16 |x| / h ~ 1e-11.
constexpr double kDifferenceStep = 1e-5;

struct Fixture {
  PlantModel model{LoadPlant("aerobat")};
  PlantOptions options;
  TrimSummary trim;
  Fixture() { trim = Trim(model, options, TrimOptions()); }
};

const Fixture& Get() {
  static const Fixture* f = new Fixture();
  return *f;
}

void FindsAPeriodicOrbitThatBalancesTheWeight() {
  const Fixture& f = Get();
  ASSERT_TRUE(f.trim.IsUsable()) << f.trim.FullReport();
  EXPECT_LE(f.trim.orbit_residual, kOrbitResidual);
  // Over a period the velocity returns, so the mean external force is zero: the cycle-mean
  // aero force in the world frame is the weight, straight up (rectangle rule over the RK4
  // step starts; a periodic integrand makes it converge fast).
  const double weight = f.model.total_mass_kg() * f.model.parameters().gravity_mps2;
  EXPECT_NEAR(f.trim.mean_aero_force_W_n[0], 0.0, 1e-4 * weight);
  EXPECT_NEAR(f.trim.mean_aero_force_W_n[1], 0.0, 1e-9);
  EXPECT_NEAR(f.trim.mean_aero_force_W_n[2], weight, 1e-4 * weight);
  // The finding: net drag at every condition, so the orbit descends.
  EXPECT_LT(f.trim.flight_path_deg, 0.0);
  EXPECT_GT(f.trim.descent_rate_mps, 0.0);
  EXPECT_GT(f.trim.mean_speed_mps, 1.0);
  // Symmetric: no lateral motion.
  const VectorX& x = f.trim.initial_state;
  EXPECT_EQ(x[StateLayout::kVelocity + 1], 0.0);
  EXPECT_EQ(x[StateLayout::kBodyRate], 0.0);
  EXPECT_EQ(x[StateLayout::kBodyRate + 2], 0.0);
}

void ASimulationFromTheOrbitRepeatsForThreePeriods() {
  const Fixture& f = Get();
  ASSERT_TRUE(f.trim.IsUsable());
  const ReducedCoordinates rc(f.model);
  const double period = 1.0 / f.model.parameters().flapping_frequency_hz;
  const VectorX& x0 = f.trim.initial_state;
  // Relative to the state's size: the speed (~5 m/s) bounds every component's magnitude.
  const double size = std::max(1.0, x0.segment<3>(StateLayout::kVelocity).norm());
  VectorX x = x0;
  for (int cycle = 1; cycle <= 3; ++cycle) {
    // Simulate(), the path `primer simulate` takes.
    const SimulationSummary s =
        Simulate(f.model, f.options, x, f.model.NominalCommands(), period, nullptr);
    ASSERT_TRUE(s.IsUsable()) << s.BriefReport();
    x = s.final_state;
    VectorX d = rc.Local(x0, x);
    d[9] -= 2.0 * kPi * cycle;  // the crank advances one turn per period
    for (int i = 0; i < d.size(); ++i) {
      EXPECT_LE(std::abs(d[i]), kRepeatTolerance * size)
          << rc.names()[i] << " (coordinate " << i << ") after " << cycle << " periods";
    }
  }
}

void MultipliersMatchACentralDifferenceMonodromy() {
  const Fixture& f = Get();
  ASSERT_TRUE(f.trim.IsUsable());
  const MatrixX& jet = f.trim.monodromy;
  const MatrixX fd = MonodromyByDifferences(f.model, f.options, f.trim.initial_state,
                                            kDifferenceStep);
  ASSERT_EQ(jet.rows(), fd.rows());
  // Entry by entry first (the derivative itself), relative to the largest entry.
  EXPECT_LE((jet - fd).lpNorm<Eigen::Infinity>(), 1e-5 * jet.lpNorm<Eigen::Infinity>());
  const Eigen::VectorXcd mu_jet = Eigen::EigenSolver<MatrixX>(jet).eigenvalues();
  const Eigen::VectorXcd mu_fd = Eigen::EigenSolver<MatrixX>(fd).eigenvalues();
  std::vector<bool> used(mu_fd.size(), false);
  for (int i = 0; i < mu_jet.size(); ++i) {
    int best = -1;
    for (int k = 0; k < mu_fd.size(); ++k) {
      if (!used[k] && (best < 0 || std::abs(mu_fd[k] - mu_jet[i]) < std::abs(mu_fd[best] - mu_jet[i]))) {
        best = k;
      }
    }
    used[best] = true;
    EXPECT_LE(std::abs(mu_fd[best] - mu_jet[i]),
              kMultiplierTolerance * std::max(1.0, std::abs(mu_jet[i])))
        << "multiplier " << mu_jet[i] << " vs " << mu_fd[best];
  }
}

void ThePitchDivergenceGrowsByItsMultiplierAndTheNeutralModesAreThere() {
  const Fixture& f = Get();
  ASSERT_TRUE(f.trim.IsUsable());
  ASSERT_FALSE(f.trim.modes.empty());
  const FloquetMode& top = f.trim.modes.front();
  EXPECT_EQ(top.stability, "unstable");
  EXPECT_TRUE(top.longitudinal);
  EXPECT_NE(top.name.find("pitch"), std::string::npos) << top.name;
  ASSERT_LT(std::abs(top.multiplier.imag()), 1e-12);
  // Two exact neutral multipliers: heading (yaw symmetry) and crank phase (time shift).
  // The symmetric/antisymmetric blocks put the crank phase with the longitudinal modes and
  // the heading with the lateral ones.
  int neutral_longitudinal = 0, neutral_lateral = 0;
  for (const FloquetMode& m : f.trim.modes) {
    if (std::abs(m.multiplier - 1.0) >= 1e-6) continue;
    (m.longitudinal ? neutral_longitudinal : neutral_lateral) += 1;
    EXPECT_NE(m.name.find(m.longitudinal ? "crank phase" : "heading"), std::string::npos)
        << m.name;
  }
  EXPECT_EQ(neutral_longitudinal, 1);
  EXPECT_EQ(neutral_lateral, 1);
  // Start on the orbit plus a small push along the unstable eigenvector: after two periods
  // the push has grown by μ² (nonlinear terms ~ ε μ⁴ relative).
  const ReducedCoordinates rc(f.model);
  const double eps = 1e-7;
  const VectorX v = top.eigenvector.real() / top.eigenvector.real().norm();
  VectorX base = f.trim.initial_state, pushed = rc.Retract(base, eps * v);
  for (int k = 0; k < 2; ++k) {
    ASSERT_EQ(PeriodMap(f.model, f.options, &base), Termination::kConverged);
    ASSERT_EQ(PeriodMap(f.model, f.options, &pushed), Termination::kConverged);
  }
  const VectorX d = rc.Local(base, pushed);
  const double mu = top.multiplier.real();
  EXPECT_NEAR(d.norm() / eps, mu * mu, 1e-3 * mu * mu);
  EXPECT_NEAR(std::abs(d.dot(v)) / d.norm(), 1.0, 1e-6);  // still along the eigenvector
}

// One test, so that ctest (which runs each discovered test in its own process) computes the
// trim once.
TEST(TrimAerobat, OrbitRepeatsAndMultipliersAreRight) {
  ASSERT_TRUE(Get().trim.IsUsable()) << Get().trim.FullReport();
  {
    SCOPED_TRACE("FindsAPeriodicOrbitThatBalancesTheWeight");
    FindsAPeriodicOrbitThatBalancesTheWeight();
  }
  {
    SCOPED_TRACE("ASimulationFromTheOrbitRepeatsForThreePeriods");
    ASimulationFromTheOrbitRepeatsForThreePeriods();
  }
  {
    SCOPED_TRACE("MultipliersMatchACentralDifferenceMonodromy");
    MultipliersMatchACentralDifferenceMonodromy();
  }
  {
    SCOPED_TRACE("ThePitchDivergenceGrowsByItsMultiplierAndTheNeutralModesAreThere");
    ThePitchDivergenceGrowsByItsMultiplierAndTheNeutralModesAreThere();
  }
}

}  // namespace
}  // namespace primer::plant
