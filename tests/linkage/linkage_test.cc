#include "linkage/linkage.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/rng.h"
#include "common/units.h"
#include "linkage/mechanism_io.h"
#include "support/allocation_counter.h"
#include "support/derivative_check.h"
#include "test_mechanisms.h"

namespace primer::linkage {
namespace {

using testing::TestMechanism;

// Closed-form dyads reach round-off; 1e-10 rad leaves room for the acos in Freudenstein's
// closed form near the rocker's extreme positions.
constexpr double kFreudensteinTolerance = 1e-10;

// Factor from SI to file units per parameter (1e3 for lengths, 180/pi for angles).
VectorX FileUnitScale(const Linkage& linkage) {
  VectorX scale(linkage.num_parameters());
  for (int i = 0; i < linkage.num_parameters(); ++i) {
    scale[i] = linkage.mechanism().parameters[i].ToFileUnit(1.0);
  }
  return scale;
}

// Solves at phi by continuation from the reference crank angle in small steps, so that Newton
// groups stay on their branch however far phi is from the reference.
Termination SolveAt(const Linkage& linkage, const VectorX& p, double phi, double omega,
                    double alpha, bool derivatives, LinkageWorkspace* ws) {
  const double start = linkage.mechanism().reference_crank_angle;
  const int steps = static_cast<int>(std::ceil(std::abs(phi - start) / 0.05));
  for (int i = 1; i < steps; ++i) {
    const Termination t = Solve(linkage, p, start + (phi - start) * i / steps, omega, alpha,
                                false, ws);
    if (t != Termination::kConverged) return t;
  }
  return Solve(linkage, p, phi, omega, alpha, derivatives, ws);
}

// Angles and rates of every output at one crank angle, stacked, as a function of p; the
// workspace (a copy of `seed`) supplies the Newton continuation.
VectorX AnglesAndRates(const Linkage& linkage, const LinkageWorkspace& seed, const VectorX& p,
                       double phi, double omega, double alpha) {
  LinkageWorkspace ws = seed;
  const Termination t = Solve(linkage, p, phi, omega, alpha, false, &ws);
  EXPECT_EQ(t, Termination::kConverged) << ws.failure();
  const int na = linkage.num_angles();
  VectorX out(2 * na);
  for (int i = 0; i < na; ++i) {
    out[i] = ws.angle(i);
    out[na + i] = ws.rate(i);
  }
  return out;
}

TEST(Linkage, FourBarSatisfiesFreudensteinOverACycle) {
  const Mechanism m = TestMechanism("fourbar");
  const Linkage linkage(m);
  const double a = 0.020, b = 0.060, c = 0.045, d = 0.050;
  const double k1 = d / a, k2 = d / c, k3 = (a * a - b * b + c * c + d * d) / (2 * a * c);
  LinkageWorkspace ws(linkage);
  const int rocker = linkage.AngleIndex("rocker");
  for (int i = 0; i < 720; ++i) {
    const double t2 = 2 * kPi * i / 720;
    ASSERT_EQ(Solve(linkage, linkage.nominal_parameters(), t2, 1.0, 0.0, false, &ws),
              Termination::kConverged);
    const double t4 = ws.angle(rocker);
    // Freudenstein: K1 cos θ4 - K2 cos θ2 + K3 = cos(θ2 - θ4).
    EXPECT_NEAR(k1 * std::cos(t4) - k2 * std::cos(t2) + k3, std::cos(t2 - t4), 1e-12);
    // Its closed-form solution A cos θ4 + B sin θ4 + C = 0, on the branch we are on.
    const double A = std::cos(t2) - k1, B = std::sin(t2), C = k2 * std::cos(t2) - k3;
    const double base = std::atan2(B, A), spread = std::acos(-C / std::hypot(A, B));
    const double e1 = std::abs(std::remainder(t4 - (base + spread), 2 * kPi));
    const double e2 = std::abs(std::remainder(t4 - (base - spread), 2 * kPi));
    EXPECT_LT(std::min(e1, e2), kFreudensteinTolerance) << "crank " << RadiansToDegrees(t2);
  }
}

TEST(Linkage, AerobatReferenceConfigurationMatchesThePublishedOne) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage);
  ASSERT_EQ(Solve(linkage, linkage.nominal_parameters(), -kPi / 2, 0, 0, false, &ws),
            Termination::kConverged);
  // aerobat-model.md §1, given to 4 decimals.
  const char* names[] = {"coupler", "rod4", "shoulder", "distal", "rocker", "rod6"};
  const double published[] = {0.8912, 1.4493, 0.1980, -0.2806, 0.4953, -0.8275};
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(ws.angle(linkage.AngleIndex(names[i])), published[i], 1e-3) << names[i];
  }
  EXPECT_EQ(linkage.num_dyads(), 3);
}

TEST(Linkage, AerobatClosesToRoundOffAtEverySampleAndStaysOnOneBranch) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage);
  const int n = 3600;
  VectorX previous(linkage.num_angles());
  double max_step = 0.0, max_residual = 0.0;
  for (int i = 0; i <= n; ++i) {
    const double phi = -kPi / 2 + 2 * kPi * i / n;
    ASSERT_EQ(Solve(linkage, linkage.nominal_parameters(), phi, 1.0, 0.0, false, &ws),
              Termination::kConverged)
        << ws.failure();
    max_residual = std::max(max_residual, ws.residual_m());
    VectorX angles(linkage.num_angles());
    for (int a = 0; a < linkage.num_angles(); ++a) angles[a] = ws.angle(a);
    if (i > 0) {
      // Continuity: over 0.1 deg of crank, |Δθ| <= |dθ/dφ|max * Δφ; a branch jump is ~1 rad.
      for (int a = 0; a < linkage.num_angles(); ++a) {
        if (linkage.angle_names()[a] == "crank") continue;
        max_step = std::max(max_step, std::abs(angles[a] - previous[a]));
      }
    }
    previous = angles;
  }
  EXPECT_LT(max_residual, 1e-12);
  EXPECT_LT(max_step, 0.02);  // 0.1 deg of crank moves no link by more than ~1 deg
  // Periodic: after one revolution every angle is back where it started.
  ASSERT_EQ(Solve(linkage, linkage.nominal_parameters(), -kPi / 2, 1.0, 0.0, false, &ws),
            Termination::kConverged);
  for (int a = 0; a < linkage.num_angles(); ++a) {
    if (linkage.angle_names()[a] == "crank") continue;
    EXPECT_NEAR(ws.angle(a), previous[a], 1e-12) << linkage.angle_names()[a];
  }
}

class LinkageDerivatives : public ::testing::TestWithParam<const char*> {};

TEST_P(LinkageDerivatives, EveryParameterDerivativeMatchesCentralDifferences) {
  const Linkage linkage(TestMechanism(GetParam()));
  const VectorX p0 = linkage.nominal_parameters();
  std::mt19937_64 rng = MakeRng();
  std::uniform_real_distribution<double> angle(-kPi, kPi), rate(-70.0, 70.0);
  for (int trial = 0; trial < 6; ++trial) {
    const double phi = angle(rng), omega = rate(rng), alpha = rate(rng) * 10;
    LinkageWorkspace ws(linkage);
    ASSERT_EQ(SolveAt(linkage, p0, phi, omega, alpha, true, &ws), Termination::kConverged)
        << ws.failure();
    const int na = linkage.num_angles();
    MatrixX analytic(2 * na, linkage.num_parameters());
    for (int i = 0; i < na; ++i) {
      analytic.row(i) = ws.d_angle(i);
      analytic.row(na + i) = ws.d_rate(i);
    }
    // Differentiate in file units (mm, deg), where parameters are O(1-100) and the checker's
    // step cbrt(eps)*max(1,|x|) is a small relative step; in metres it would be 1e-3 relative.
    const VectorX to_file = FileUnitScale(linkage);
    auto f = [&](const VectorX& p_file) {
      return AnglesAndRates(linkage, ws, VectorX(p_file.cwiseQuotient(to_file)), phi, omega,
                            alpha);
    };
    const MatrixX analytic_file = analytic * to_file.cwiseInverse().asDiagonal();
    primer::testing::DerivativeCheckOptions options;
    options.relative_tolerance = 1e-6;
    options.absolute_tolerance = 1e-9 * (1.0 + std::abs(omega));  // rad/mm, rad/s/mm near zero
    EXPECT_TRUE(primer::testing::JacobianMatches(f, p0.cwiseProduct(to_file), analytic_file,
                                                 options))
        << GetParam() << " at crank " << RadiansToDegrees(phi) << " deg, seed " << Seed();
  }
}

INSTANTIATE_TEST_SUITE_P(Mechanisms, LinkageDerivatives,
                         ::testing::Values("aerobat", "fourbar", "triad"));

class LinkageRates : public ::testing::TestWithParam<const char*> {};

TEST_P(LinkageRates, RatesAndAccelerationsMatchDifferencesInCrankAngle) {
  const Linkage linkage(TestMechanism(GetParam()));
  const VectorX p = linkage.nominal_parameters();
  const double omega = 2 * kPi * 10, alpha = 35.0;
  const double h = 1e-4;  // rad of crank; central second difference error ~h² θ''''
  for (double phi : {-1.3, 0.2, 1.9, 3.0}) {
    LinkageWorkspace ws(linkage);
    ASSERT_EQ(SolveAt(linkage, p, phi, omega, alpha, false, &ws), Termination::kConverged);
    VectorX rate(linkage.num_angles()), accel(linkage.num_angles()), mid(linkage.num_angles());
    for (int i = 0; i < linkage.num_angles(); ++i) {
      rate[i] = ws.rate(i);
      accel[i] = ws.acceleration(i);
      mid[i] = ws.angle(i);
    }
    VectorX plus(linkage.num_angles()), minus(linkage.num_angles());
    ASSERT_EQ(Solve(linkage, p, phi + h, omega, alpha, false, &ws), Termination::kConverged);
    for (int i = 0; i < linkage.num_angles(); ++i) plus[i] = ws.angle(i);
    ASSERT_EQ(Solve(linkage, p, phi - h, omega, alpha, false, &ws), Termination::kConverged);
    for (int i = 0; i < linkage.num_angles(); ++i) minus[i] = ws.angle(i);
    const VectorX d1 = (plus - minus) / (2 * h);            // dθ/dφ
    const VectorX d2 = (plus - 2 * mid + minus) / (h * h);  // d²θ/dφ²
    // θ̇ = θ' ω; θ̈ = θ'' ω² + θ' α.
    primer::testing::DerivativeCheckOptions rate_tol{1e-7, 1e-7 * omega};
    EXPECT_TRUE(primer::testing::MatricesMatch(rate, d1 * omega, rate_tol)) << GetParam();
    primer::testing::DerivativeCheckOptions accel_tol{1e-5, 1e-5 * omega * omega};
    EXPECT_TRUE(primer::testing::MatricesMatch(accel, d2 * omega * omega + d1 * alpha, accel_tol))
        << GetParam();
  }
}

INSTANTIATE_TEST_SUITE_P(Mechanisms, LinkageRates,
                         ::testing::Values("aerobat", "fourbar", "triad"));

TEST(Linkage, NewtonPathAgreesWithClosedFormDyads) {
  const Mechanism m = LoadMechanism("aerobat");
  const Linkage dyads(m);
  LinkageOptions options;
  options.force_newton = true;
  const Linkage newton(m, options);
  ASSERT_EQ(newton.num_dyads(), 0);
  LinkageWorkspace wd(dyads), wn(newton);
  const VectorX p = dyads.nominal_parameters();
  for (int i = 0; i < 360; ++i) {
    const double phi = -kPi / 2 + 2 * kPi * i / 360;
    ASSERT_EQ(Solve(dyads, p, phi, 60.0, 5.0, true, &wd), Termination::kConverged);
    ASSERT_EQ(Solve(newton, p, phi, 60.0, 5.0, true, &wn), Termination::kConverged)
        << wn.failure();
    for (int a = 0; a < dyads.num_angles(); ++a) {
      ASSERT_NEAR(wd.angle(a), wn.angle(a), 1e-11) << dyads.angle_names()[a] << " sample " << i;
      ASSERT_NEAR(wd.rate(a), wn.rate(a), 1e-8);
      ASSERT_NEAR(wd.acceleration(a), wn.acceleration(a), 1e-5);
      ASSERT_LT((wd.d_angle(a) - wn.d_angle(a)).lpNorm<Eigen::Infinity>(), 1e-7);
      ASSERT_LT((wd.d_rate(a) - wn.d_rate(a)).lpNorm<Eigen::Infinity>(), 1e-5);
    }
  }
}

TEST(Linkage, TriadIsSolvedByNewtonAndCloses) {
  const Linkage linkage(TestMechanism("triad"));
  ASSERT_EQ(linkage.num_dyads(), 0);
  ASSERT_EQ(linkage.groups().size(), 2u);
  EXPECT_EQ(linkage.groups()[1].kind, SolveGroup::Kind::kNewton);
  LinkageWorkspace ws(linkage);
  for (int i = 0; i < 360; ++i) {
    ASSERT_EQ(Solve(linkage, linkage.nominal_parameters(), 2 * kPi * i / 360, 1, 0, false, &ws),
              Termination::kConverged)
        << ws.failure();
    EXPECT_LT(ws.residual_m(), 1e-12);
  }
}

TEST(Linkage, DyadThatCannotCloseIsAStatusNamingDyadAndCrankAngle) {
  // Make the four-bar non-Grashof: the rocker can no longer follow the crank all the way round.
  Mechanism m = TestMechanism("fourbar");
  ApplyOverride("a=40", &m);
  ApplyOverride("c=35", &m);
  m.reference_crank_angle = kPi;  // assembles there (90 mm apart, reach 95), not at 0 (10 < 25)
  const Linkage linkage(m);
  LinkageWorkspace ws(linkage);
  bool failed = false;
  for (int i = 0; i < 360 && !failed; ++i) {
    const Termination t =
        Solve(linkage, linkage.nominal_parameters(), 2 * kPi * i / 360, 1, 0, false, &ws);
    if (t != Termination::kConverged) {
      failed = true;
      EXPECT_EQ(t, Termination::kInfeasible);
      EXPECT_NE(ws.failure().find("dyad coupler-rocker"), std::string::npos) << ws.failure();
      EXPECT_NE(ws.failure().find("cannot close at crank angle " + std::to_string(i)),
                std::string::npos)
          << ws.failure();
      EXPECT_EQ(linkage.groups()[ws.failed_group()].kind, SolveGroup::Kind::kDyad);
    }
  }
  EXPECT_TRUE(failed);
}

TEST(Linkage, RodFarTooShortFailsAtConstructionNamingTheDyad) {
  Mechanism m = LoadMechanism("aerobat");
  m.parameters[m.ParameterIndex("L4")].value = 0.002;  // 2 mm instead of 36 mm
  try {
    Linkage linkage(m);
    FAIL() << "expected primer::Error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("does not assemble at its reference crank angle"), std::string::npos);
    EXPECT_NE(what.find("dyad rod4-rocker"), std::string::npos) << what;
    EXPECT_NE(what.find("-90 deg"), std::string::npos) << what;
  }
}

TEST(Linkage, WrongDegreesOfFreedomIsReported) {
  Mechanism m = TestMechanism("fourbar");
  m.joints.pop_back();  // drop the rocker pivot: two degrees of freedom
  try {
    Linkage linkage(m);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("3*3 - 2*3 = 3 degrees of freedom, expected 1"),
              std::string::npos)
        << e.what();
  }
}

TEST(Linkage, InvalidOptionsNameTheField) {
  LinkageOptions options;
  options.residual_tolerance_m = -1;
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "LinkageOptions: residual_tolerance_m = -1, must be > 0");
  EXPECT_THROW(Linkage(TestMechanism("fourbar"), options), Error);
}

TEST(Linkage, UnknownAngleNameListsTheKnownOnes) {
  const Linkage linkage(LoadMechanism("aerobat"));
  try {
    linkage.AngleIndex("wrist");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no angle 'wrist' (it has: crank, coupler, shoulder"),
              std::string::npos)
        << e.what();
  }
}

TEST(Linkage, PointDerivativeMatchesDifferences) {
  // Bodies on both sides of a dyad, kept (humerus, rocker) and rebuilt on request (rod4,
  // radius), and a ground point.
  const Linkage linkage(LoadMechanism("aerobat"));
  const double phi = 0.7;
  const VectorX to_file = FileUnitScale(linkage);
  const std::pair<const char*, const char*> points[] = {
      {"radius", "tip"}, {"rod4", "rocker_pin"}, {"humerus", "elbow"},
      {"rocker", "rod6_pin"}, {"ground", "P8"}, {"rod6", "radius_pin"}};
  for (const auto& [body, point] : points) {
    // Init-captures: a lambda may not capture structured bindings before C++20 (clang 14).
    auto position = [&, body = body, point = point](const VectorX& p_file) {
      LinkageWorkspace ws(linkage);
      EXPECT_EQ(Solve(linkage, p_file.cwiseQuotient(to_file), phi, 0, 0, false, &ws),
                Termination::kConverged);
      return VectorX(ws.PointPosition(body, point));
    };
    LinkageWorkspace ws(linkage);
    ASSERT_EQ(Solve(linkage, linkage.nominal_parameters(), phi, 0, 0, true, &ws),
              Termination::kConverged);
    Matrix2X d;
    ws.PointPositionDerivative(body, point, &d);
    const MatrixX d_file = d * to_file.cwiseInverse().asDiagonal();
    EXPECT_TRUE(primer::testing::JacobianMatches(
        position, linkage.nominal_parameters().cwiseProduct(to_file), d_file, {1e-6, 1e-12}))
        << body << "." << point;
  }
}

TEST(Linkage, SolveWithDerivativesDoesNotAllocate) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage);
  VectorX p = linkage.nominal_parameters();
  ASSERT_EQ(Solve(linkage, p, 0.1, 60, 0, true, &ws), Termination::kConverged);
  p[linkage.ParameterIndex("L3b")] += 1e-4;  // a new parameter vector re-evaluates the points
  long allocations = -1;
  Termination t = Termination::kNotRun;
  {
    primer::testing::AllocationCounter counter;
    t = Solve(linkage, p, 0.3, 60, 0, true, &ws);
    allocations = counter.count();
  }
  EXPECT_EQ(t, Termination::kConverged);
  EXPECT_EQ(allocations, 0);
}

TEST(Linkage, AllocationCounterSeesAnAllocation) {
  // The check above can fail: a workspace construction allocates and is counted.
  const Linkage linkage(LoadMechanism("aerobat"));
  primer::testing::AllocationCounter counter;
  LinkageWorkspace ws(linkage);
  EXPECT_GT(counter.count(), 0);
}

// ---------------------------------------------------------------------------------------------
// Second derivatives along a direction (SolveCurvature).

// Size of a parameter: its value, at least 1 cm or 1 rad.
double ParameterSize(const Parameter& par) {
  return par.dimension == Dimension::kAngle ? std::max(std::abs(par.value), 1.0)
                                            : std::max(std::abs(par.value), 1e-2);
}

// A direction with every differentiated parameter moving: 0.1 of its size per unit ε, signs
// and magnitudes varied (the checker's step in ε, 6e-6, is then a relative step of ~6e-7 in
// the parameters: small truncation error, round-off ~1e-10).
VectorX TestDirection(const Linkage& linkage, const LinkageWorkspace& ws, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u(0.3, 1.0);
  const std::vector<int>& params = ws.derivative_parameters();
  VectorX v(static_cast<int>(params.size()));
  for (std::size_t c = 0; c < params.size(); ++c) {
    const double size = ParameterSize(linkage.mechanism().parameters[params[c]]);
    v[static_cast<int>(c)] = (c % 2 == 0 ? 1.0 : -1.0) * 0.1 * size * u(*rng);
  }
  return v;
}

// p + t v with v over the differentiated parameters.
VectorX Along(const LinkageWorkspace& ws, const VectorX& p, const VectorX& v, double t) {
  VectorX q = p;
  for (std::size_t c = 0; c < ws.derivative_parameters().size(); ++c) {
    q[ws.derivative_parameters()[c]] += t * v[static_cast<int>(c)];
  }
  return q;
}

class LinkageCurvature : public ::testing::TestWithParam<const char*> {};

// (∂²θ/∂p²) v, (∂²θ̇/∂p²) v, vᵀ(∂²θ/∂p²)v and vᵀ(∂²θ̇/∂p²)v against central differences of
// the analytic first derivatives d_angle, d_rate, d_angle·v and d_rate·v along v.
TEST_P(LinkageCurvature, SecondDerivativesAlongADirectionMatchDifferencesOfTheFirst) {
  const Linkage linkage(TestMechanism(GetParam()));
  const VectorX p0 = linkage.nominal_parameters();
  const int na = linkage.num_angles(), np = linkage.num_parameters();
  std::mt19937_64 rng = MakeRng();
  std::uniform_real_distribution<double> angle(-kPi, kPi), rate(-70.0, 70.0);
  for (int trial = 0; trial < 6; ++trial) {
    const double phi = angle(rng), omega = rate(rng);
    LinkageWorkspace ws(linkage);
    ASSERT_EQ(SolveAt(linkage, p0, phi, omega, 0.0, false, &ws), Termination::kConverged)
        << ws.failure();
    const VectorX v = TestDirection(linkage, ws, &rng);
    ASSERT_EQ(SolveCurvature(linkage, v, &ws), Termination::kConverged);
    MatrixX analytic(na * (2 * np + 2), 1);
    for (int i = 0; i < na; ++i) {
      analytic.block(i * np, 0, np, 1) = ws.d_angle_along(i).transpose();
      analytic(na * np + i, 0) = ws.curvature(i);
      analytic(na * np + na + i, 0) = ws.curvature_rate(i);
      analytic.block(na * (np + 2) + i * np, 0, np, 1) = ws.d_rate_along(i).transpose();
    }
    auto f = [&](const VectorX& t) {
      LinkageWorkspace w = ws;
      EXPECT_EQ(Solve(linkage, Along(ws, p0, v, t[0]), phi, omega, 0.0, true, &w),
                Termination::kConverged);
      VectorX out(na * (2 * np + 2));
      for (int i = 0; i < na; ++i) {
        out.segment(i * np, np) = w.d_angle(i).transpose();
        out[na * np + i] = w.d_angle(i).dot(Along(ws, VectorX::Zero(np), v, 1.0).transpose());
        out[na * np + na + i] = w.d_rate(i).dot(Along(ws, VectorX::Zero(np), v, 1.0).transpose());
        out.segment(na * (np + 2) + i * np, np) = w.d_rate(i).transpose();
      }
      return out;
    };
    primer::testing::DerivativeCheckOptions options;
    options.relative_tolerance = 1e-6;
    options.absolute_tolerance = 1e-9 * analytic.cwiseAbs().maxCoeff();
    EXPECT_TRUE(primer::testing::JacobianMatches(f, VectorX::Zero(1), analytic, options))
        << GetParam() << " at crank " << RadiansToDegrees(phi) << " deg, seed " << Seed();
  }
}

// ∂/∂p (vᵀ(∂²θ/∂p²)v) at fixed v (third derivatives) against differences of the curvature.
TEST_P(LinkageCurvature, CurvatureGradientMatchesDifferencesOfTheCurvature) {
  const Linkage linkage(TestMechanism(GetParam()));
  const VectorX p0 = linkage.nominal_parameters();
  const int na = linkage.num_angles();
  std::mt19937_64 rng = MakeRng();
  std::uniform_real_distribution<double> angle(-kPi, kPi), rate(-70.0, 70.0);
  for (int trial = 0; trial < 4; ++trial) {
    const double phi = angle(rng), omega = rate(rng);
    LinkageWorkspace ws(linkage);
    ASSERT_EQ(SolveAt(linkage, p0, phi, omega, 0.0, false, &ws), Termination::kConverged)
        << ws.failure();
    const VectorX v = TestDirection(linkage, ws, &rng);
    ASSERT_EQ(SolveCurvature(linkage, v, &ws), Termination::kConverged);
    MatrixX analytic(na, linkage.num_parameters());
    for (int i = 0; i < na; ++i) analytic.row(i) = ws.d_curvature(i);
    // Differentiate in offsets from p0 in units of 0.1 of each parameter's size: the checker's
    // step (6e-6 at 0) is then a relative step of ~6e-7. (In file units it would be 6e-6
    // relative, and near the triad's locking pose the third derivatives change fast enough
    // for its truncation error to reach 3e-7.)
    VectorX unit(linkage.num_parameters());
    for (int i = 0; i < linkage.num_parameters(); ++i) {
      unit[i] = 0.1 * ParameterSize(linkage.mechanism().parameters[i]);
    }
    auto f = [&](const VectorX& x) {
      LinkageWorkspace w = ws;
      EXPECT_EQ(Solve(linkage, VectorX(p0 + x.cwiseProduct(unit)), phi, omega, 0.0, false, &w),
                Termination::kConverged);
      EXPECT_EQ(SolveCurvature(linkage, v, &w), Termination::kConverged);
      VectorX out(na);
      for (int i = 0; i < na; ++i) out[i] = w.curvature(i);
      return out;
    };
    const MatrixX analytic_unit = analytic * unit.asDiagonal();
    primer::testing::DerivativeCheckOptions options;
    options.relative_tolerance = 1e-6;
    options.absolute_tolerance = 1e-9 * analytic_unit.cwiseAbs().maxCoeff();
    EXPECT_TRUE(primer::testing::JacobianMatches(f, VectorX::Zero(linkage.num_parameters()),
                                                 analytic_unit, options))
        << GetParam() << " at crank " << RadiansToDegrees(phi) << " deg, seed " << Seed();
  }
}

// Without gradients: the same curvature and curvature rate, the rows left as they were.
TEST_P(LinkageCurvature, ValuesOnlyPassEqualsTheFullOne) {
  const Linkage linkage(TestMechanism(GetParam()));
  const VectorX p0 = linkage.nominal_parameters();
  std::mt19937_64 rng = MakeRng();
  std::uniform_real_distribution<double> angle(-kPi, kPi), rate(-70.0, 70.0);
  for (int trial = 0; trial < 4; ++trial) {
    const double phi = angle(rng), omega = rate(rng);
    LinkageWorkspace ws(linkage);
    ASSERT_EQ(SolveAt(linkage, p0, phi, omega, 0.0, trial % 2 == 0, &ws), Termination::kConverged);
    const VectorX v = TestDirection(linkage, ws, &rng);
    ASSERT_EQ(SolveCurvature(linkage, v, &ws), Termination::kConverged);
    const LinkageWorkspace full = ws;
    ASSERT_EQ(SolveCurvature(linkage, 0.5 * v, &ws, false), Termination::kConverged);
    for (int i = 0; i < linkage.num_angles(); ++i) {
      EXPECT_NEAR(ws.curvature(i), 0.25 * full.curvature(i),
                  1e-12 * (std::abs(full.curvature(i)) + 1.0));
      EXPECT_NEAR(ws.curvature_rate(i), 0.25 * full.curvature_rate(i),
                  1e-12 * (std::abs(full.curvature_rate(i)) + 1.0));
      EXPECT_EQ(ws.d_angle_along(i), full.d_angle_along(i));
      EXPECT_EQ(ws.d_curvature(i), full.d_curvature(i));
    }
  }
}

// Without rates: the angles' curvature bitwise that of the pass with rates (whose angle terms
// never read the rates), the rate NaN, the rows left as they were.
TEST_P(LinkageCurvature, AnglesOnlyPassEqualsTheValuesOnlyOne) {
  const Linkage linkage(TestMechanism(GetParam()));
  const VectorX p0 = linkage.nominal_parameters();
  std::mt19937_64 rng = MakeRng();
  std::uniform_real_distribution<double> angle(-kPi, kPi), rate(-70.0, 70.0);
  for (int trial = 0; trial < 4; ++trial) {
    const double phi = angle(rng), omega = rate(rng);
    LinkageWorkspace ws(linkage);
    ASSERT_EQ(SolveAt(linkage, p0, phi, omega, 0.0, trial % 2 == 0, &ws), Termination::kConverged);
    const VectorX v = TestDirection(linkage, ws, &rng);
    ASSERT_EQ(SolveCurvature(linkage, v, &ws), Termination::kConverged);
    ASSERT_EQ(SolveCurvature(linkage, v, &ws, false), Termination::kConverged);
    const LinkageWorkspace with_rates = ws;
    ASSERT_EQ(SolveCurvature(linkage, v, &ws, false, false), Termination::kConverged);
    for (int i = 0; i < linkage.num_angles(); ++i) {
      EXPECT_EQ(ws.curvature(i), with_rates.curvature(i)) << linkage.angle_names()[i];
      EXPECT_TRUE(std::isnan(ws.curvature_rate(i)));
      EXPECT_EQ(ws.d_angle_along(i), with_rates.d_angle_along(i));
      EXPECT_EQ(ws.d_curvature(i), with_rates.d_curvature(i));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Mechanisms, LinkageCurvature,
                         ::testing::Values("aerobat", "fourbar", "triad"));

// The plant's use: only the primer sites differentiated, the direction their velocities. The
// rows equal the all-parameter pass with the direction zero elsewhere, and ṗᵀh_ppṗ equals the
// plant's former finite difference |ṗ| ṗᵀ (h_p(p + δe) - h_p(p - δe)) / 2δ, δ = 1e-6 m, to its
// documented truncation error (2.3e-7 of the largest value over a cycle).
TEST(Linkage, CurvatureOfPrimerSitesMatchesTheFullPassAndTheFormerDifference) {
  const Linkage linkage(LoadMechanism("aerobat"));
  const VectorX p = linkage.nominal_parameters();
  const std::vector<int> sites = {linkage.ParameterIndex("L3b"), linkage.ParameterIndex("L5a"),
                                  linkage.ParameterIndex("L5b")};
  LinkageWorkspace full(linkage), subset(linkage), fd(linkage);
  subset.SetDerivativeParameters(sites);
  fd.SetDerivativeParameters(sites);
  const VectorX pdot = VectorX::Constant(3, 0.1);  // m/s
  VectorX v_full = VectorX::Zero(linkage.num_parameters());
  for (int k = 0; k < 3; ++k) v_full[sites[k]] = pdot[k];
  const double speed = pdot.norm();
  constexpr double kDelta = 1e-6;
  double largest = 0.0, worst = 0.0;
  for (int s = 0; s < 72; ++s) {
    const double phi = (2.0 * kPi) * s / 72.0;
    ASSERT_EQ(Solve(linkage, p, phi, 1.0, 0.0, false, &full), Termination::kConverged);
    ASSERT_EQ(Solve(linkage, p, phi, 1.0, 0.0, true, &subset), Termination::kConverged);
    ASSERT_EQ(SolveCurvature(linkage, v_full, &full), Termination::kConverged);
    ASSERT_EQ(SolveCurvature(linkage, pdot, &subset), Termination::kConverged);
    VectorX plus = p, minus = p;
    for (int k = 0; k < 3; ++k) {
      plus[sites[k]] += kDelta * pdot[k] / speed;
      minus[sites[k]] -= kDelta * pdot[k] / speed;
    }
    RowMajorMatrixX d_plus(linkage.num_angles(), linkage.num_parameters());
    ASSERT_EQ(Solve(linkage, plus, phi, 1.0, 0.0, true, &fd), Termination::kConverged);
    for (int i = 0; i < linkage.num_angles(); ++i) d_plus.row(i) = fd.d_angle(i);
    ASSERT_EQ(Solve(linkage, minus, phi, 1.0, 0.0, true, &fd), Termination::kConverged);
    for (int i = 0; i < linkage.num_angles(); ++i) {
      double difference = 0.0;
      for (int k = 0; k < 3; ++k)
        difference += pdot[k] * (d_plus(i, sites[k]) - fd.d_angle(i)[sites[k]]);
      difference *= speed / (2.0 * kDelta);
      largest = std::max(largest, std::abs(subset.curvature(i)));
      worst = std::max(worst, std::abs(subset.curvature(i) - difference));
      const double scale = 1e-12 * (std::abs(full.curvature(i)) + 1.0);
      EXPECT_NEAR(subset.curvature(i), full.curvature(i), scale);
      EXPECT_NEAR(subset.curvature_rate(i), full.curvature_rate(i),
                  1e-12 * (std::abs(full.curvature_rate(i)) + 1.0));
      for (int k = 0; k < linkage.num_parameters(); ++k) {
        const bool site = std::find(sites.begin(), sites.end(), k) != sites.end();
        const double along = full.d_angle_along(i)[k], curv = full.d_curvature(i)[k];
        EXPECT_NEAR(subset.d_angle_along(i)[k], site ? along : 0.0,
                    1e-12 * (std::abs(along) + 1.0));
        EXPECT_NEAR(subset.d_curvature(i)[k], site ? curv : 0.0, 1e-12 * (std::abs(curv) + 1.0));
      }
    }
  }
  EXPECT_GT(largest, 1.0);  // rad/s², a real curvature
  EXPECT_LE(worst, 2.5e-7 * largest) << "worst " << worst << " of " << largest;
  std::printf("curvature vs former difference: worst %.3g of largest %.3g rad/s^2 (%.3g)\n", worst,
              largest, worst / largest);
}

TEST(Linkage, UnitVectorsAreTheCosineAndSineOfEveryOutputAngle) {
  for (const char* name : {"aerobat", "fourbar", "triad"}) {
    const Linkage linkage(TestMechanism(name));
    LinkageWorkspace ws(linkage);
    for (int s = 0; s < 36; ++s) {
      const double phi = linkage.mechanism().reference_crank_angle + 2.0 * kPi * s / 36.0;
      ASSERT_EQ(SolveAt(linkage, linkage.nominal_parameters(), phi, 1.0, 0.0, false, &ws),
                Termination::kConverged);
      for (int i = 0; i < linkage.num_angles(); ++i) {
        EXPECT_NEAR(ws.unit(i).x(), std::cos(ws.angle(i)), 1e-14) << name << " " << i;
        EXPECT_NEAR(ws.unit(i).y(), std::sin(ws.angle(i)), 1e-14) << name << " " << i;
      }
    }
  }
}

TEST(Linkage, SolveCurvatureDoesNotAllocate) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage);
  ws.SetDerivativeParameters({linkage.ParameterIndex("L3b"), linkage.ParameterIndex("L5b")});
  VectorX p = linkage.nominal_parameters();
  const VectorX v = VectorX::Constant(2, 0.05);
  ASSERT_EQ(Solve(linkage, p, 0.1, 1.0, 0, true, &ws), Termination::kConverged);
  long allocations = -1;
  Termination t = Termination::kNotRun;
  {
    primer::testing::AllocationCounter counter;
    t = SolveCurvature(linkage, v, &ws);
    allocations = counter.count();
  }
  EXPECT_EQ(t, Termination::kConverged);
  EXPECT_EQ(allocations, 0);
}

TEST(Linkage, SolveCurvatureNeedsASolveAndADirectionPerDifferentiatedParameter) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage);
  ws.SetDerivativeParameters({linkage.ParameterIndex("L3b")});
  EXPECT_THROW(SolveCurvature(linkage, VectorX::Constant(1, 0.1), &ws), Error);
  ASSERT_EQ(Solve(linkage, linkage.nominal_parameters(), 0.1, 1.0, 0, false, &ws),
            Termination::kConverged);
  EXPECT_THROW(SolveCurvature(linkage, VectorX::Constant(2, 0.1), &ws), Error);
  EXPECT_EQ(SolveCurvature(linkage, VectorX::Constant(1, 0.1), &ws), Termination::kConverged);
}

// ---------------------------------------------------------------------------------------------
// Motion along a path of the crank and the parameters (SolveMotion).

class LinkageMotion : public ::testing::TestWithParam<const char*> {};

// Along φ(t) = φ + φ̇ t + φ̈ t²/2, p(t) = p + ṗ t + p̈ t²/2 (every parameter moving): SolveMotion's
// total rate and acceleration against central differences in t of the angle and of the total
// rate that Solve's first derivatives give along the path (h_φ φ̇(t) + h_p ṗ(t)); its crank
// partial equals Solve's rate at unit crank rate.
TEST_P(LinkageMotion, TotalRatesMatchTimeDifferencesAlongThePath) {
  const Linkage linkage(TestMechanism(GetParam()));
  const VectorX p0 = linkage.nominal_parameters();
  const int na = linkage.num_angles(), np = linkage.num_parameters();
  std::mt19937_64 rng = MakeRng();
  std::uniform_real_distribution<double> angle(-kPi, kPi), rate(-70.0, 70.0);
  for (int trial = 0; trial < 6; ++trial) {
    const double phi = angle(rng), omega = rate(rng), alpha = 40.0 * rate(rng);
    LinkageWorkspace ws(linkage);
    ASSERT_EQ(SolveAt(linkage, p0, phi, omega, 0.0, false, &ws), Termination::kConverged)
        << ws.failure();
    const LinkageWorkspace seed = ws;
    const VectorX v = TestDirection(linkage, ws, &rng);
    const VectorX a = 30.0 * TestDirection(linkage, ws, &rng);
    ASSERT_EQ(SolveMotion(linkage, p0, phi, omega, alpha, v, a, &ws), Termination::kConverged)
        << ws.failure();
    LinkageWorkspace unit = seed;
    ASSERT_EQ(Solve(linkage, p0, phi, 1.0, 0.0, false, &unit), Termination::kConverged);
    MatrixX analytic(2 * na, 1);
    for (int i = 0; i < na; ++i) {
      analytic(i, 0) = ws.rate(i);
      analytic(na + i, 0) = ws.acceleration(i);
      EXPECT_NEAR(ws.crank_partial(i), unit.rate(i), 1e-12 * (1.0 + std::abs(unit.rate(i))));
      EXPECT_EQ(ws.angle(i), unit.angle(i));
    }
    // In units of kTime of t: the path turns at up to 70 rad/s, and the checker's step (6e-6)
    // in t itself would leave a truncation error of 1e-6 relative (it falls as the step
    // squared: 6e-10 at a step of 3e-7).
    constexpr double kTime = 0.01;
    analytic *= kTime;
    auto f = [&](const VectorX& s) {
      const double t = kTime * s[0];
      LinkageWorkspace w = seed;
      const VectorX pt = p0 + v * t + 0.5 * a * t * t, pdot = v + a * t;
      EXPECT_EQ(Solve(linkage, pt, phi + omega * t + 0.5 * alpha * t * t, omega + alpha * t,
                      0.0, true, &w),
                Termination::kConverged);
      VectorX out(2 * na);
      for (int i = 0; i < na; ++i) {
        out[i] = w.angle(i);
        out[na + i] = w.rate(i) + w.d_angle(i).dot(pdot.head(np).transpose());
      }
      return out;
    };
    primer::testing::DerivativeCheckOptions options;
    options.relative_tolerance = 1e-6;
    options.absolute_tolerance = 1e-9 * analytic.cwiseAbs().maxCoeff();
    EXPECT_TRUE(primer::testing::JacobianMatches(f, VectorX::Zero(1), analytic, options))
        << GetParam() << " at crank " << RadiansToDegrees(phi) << " deg, seed " << Seed();
  }
}

INSTANTIATE_TEST_SUITE_P(Mechanisms, LinkageMotion,
                         ::testing::Values("aerobat", "fourbar", "triad"));

// The plant's use (only the primer sites moving): the same θ̇ and θ̈ as the former composition
// of Solve with the sites' derivatives and SolveCurvature along ṗ,
//   θ̇ = rate + h_p ṗ,  θ̈ = acceleration + h_p p̈ + 2 h_φp φ̇ ṗ + ṗᵀ h_pp ṗ,
// over a cycle, to round-off; with every rate zero, Solve's own rate and acceleration.
TEST(LinkageMotion, PrimerSitesEqualSolveWithDerivativesAndCurvature) {
  const Linkage linkage(LoadMechanism("aerobat"));
  const VectorX p = linkage.nominal_parameters();
  const std::vector<int> sites = {linkage.ParameterIndex("L3b"), linkage.ParameterIndex("L5a"),
                                  linkage.ParameterIndex("L5b")};
  LinkageWorkspace motion(linkage), former(linkage);
  motion.SetDerivativeParameters(sites);
  former.SetDerivativeParameters(sites);
  VectorX pdot(3), pddot(3);
  pdot << 0.1, -0.05, 0.02;  // m/s
  pddot << -10.0, 5.0, 0.0;  // m/s²: the lag's -ṗ/τ on two sites, one held at its rate limit
  const double omega = 62.8, alpha = 3.0;
  for (int k = 0; k < 36; ++k) {
    const double phi = -0.5 * kPi + k * 2.0 * kPi / 36;
    ASSERT_EQ(Solve(linkage, p, phi, omega, alpha, true, &former), Termination::kConverged);
    ASSERT_EQ(SolveCurvature(linkage, pdot, &former, false, false), Termination::kConverged);
    ASSERT_EQ(SolveMotion(linkage, p, phi, omega, alpha, pdot, pddot, &motion),
              Termination::kConverged);
    for (int i = 0; i < linkage.num_angles(); ++i) {
      double hp = 0.0, hpp = 0.0, bp = 0.0;
      for (int c = 0; c < 3; ++c) {
        hp += former.d_angle(i)[sites[c]] * pdot[c];
        hpp += former.d_angle(i)[sites[c]] * pddot[c];
        bp += former.d_rate(i)[sites[c]] * pdot[c];  // φ̇ h_φp ṗ
      }
      const double rate = former.rate(i) + hp;
      const double acceleration = former.acceleration(i) + hpp + 2.0 * bp + former.curvature(i);
      EXPECT_NEAR(motion.rate(i), rate, 1e-12 * std::abs(omega))
          << linkage.angle_names()[i] << " at crank " << RadiansToDegrees(phi) << " deg";
      EXPECT_NEAR(motion.acceleration(i), acceleration, 1e-11 * omega * omega)
          << linkage.angle_names()[i] << " at crank " << RadiansToDegrees(phi) << " deg";
    }
    const VectorX zero = VectorX::Zero(3);
    ASSERT_EQ(SolveMotion(linkage, p, phi, omega, alpha, zero, zero, &motion),
              Termination::kConverged);
    for (int i = 0; i < linkage.num_angles(); ++i) {
      EXPECT_NEAR(motion.rate(i), former.rate(i), 1e-13 * omega);
      EXPECT_NEAR(motion.acceleration(i), former.acceleration(i), 1e-12 * omega * omega);
    }
  }
}

TEST(LinkageMotion, DoesNotAllocateAndTheCurvatureRefusesItsTotalRates) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage);
  ws.SetDerivativeParameters({linkage.ParameterIndex("L3b"), linkage.ParameterIndex("L5b")});
  VectorX p = linkage.nominal_parameters();
  const VectorX v = VectorX::Constant(2, 0.05), a = VectorX::Constant(2, -5.0);
  ASSERT_EQ(SolveMotion(linkage, p, 0.1, 60.0, 0.0, v, a, &ws), Termination::kConverged);
  p[linkage.ParameterIndex("L3b")] += 1e-4;  // a new parameter vector: local points again
  long allocations = -1;
  Termination t = Termination::kNotRun;
  {
    primer::testing::AllocationCounter counter;
    t = SolveMotion(linkage, p, 0.2, 60.0, 0.0, v, a, &ws);
    allocations = counter.count();
  }
  EXPECT_EQ(t, Termination::kConverged);
  EXPECT_EQ(allocations, 0);
  EXPECT_THROW(SolveCurvature(linkage, v, &ws), Error);
  EXPECT_THROW(SolveMotion(linkage, p, 0.2, 60.0, 0.0, VectorX::Zero(3), a, &ws), Error);
  ASSERT_EQ(Solve(linkage, p, 0.2, 60.0, 0.0, false, &ws), Termination::kConverged);
  EXPECT_EQ(SolveCurvature(linkage, v, &ws), Termination::kConverged);
}

}  // namespace
}  // namespace primer::linkage

namespace primer::linkage {
namespace {

class LinkageSubsetDerivatives : public ::testing::TestWithParam<const char*> {};

TEST_P(LinkageSubsetDerivatives, RestrictedColumnsEqualTheFullOnesAndTheRestAreZero) {
  const Linkage linkage(TestMechanism(GetParam()));
  const VectorX p = linkage.nominal_parameters();
  // Every other parameter, in reverse order (a non-trivial permutation).
  std::vector<int> subset;
  for (int i = linkage.num_parameters() - 1; i >= 0; i -= 2) subset.push_back(i);
  LinkageWorkspace full(linkage), part(linkage);
  part.SetDerivativeParameters(subset);
  std::vector<bool> in_subset(linkage.num_parameters(), false);
  for (int i : subset) in_subset[i] = true;
  const double phi0 = linkage.mechanism().reference_crank_angle;
  for (int step = 0; step < 40; ++step) {
    const double phi = phi0 + 0.05 * step;
    ASSERT_EQ(Solve(linkage, p, phi, 50.0, 3.0, true, &full), Termination::kConverged);
    ASSERT_EQ(Solve(linkage, p, phi, 50.0, 3.0, true, &part), Termination::kConverged);
    for (int a = 0; a < linkage.num_angles(); ++a) {
      ASSERT_EQ(part.angle(a), full.angle(a));
      for (int j = 0; j < linkage.num_parameters(); ++j) {
        const double want_angle = in_subset[j] ? full.d_angle(a)[j] : 0.0;
        const double want_rate = in_subset[j] ? full.d_rate(a)[j] : 0.0;
        ASSERT_NEAR(part.d_angle(a)[j], want_angle, 1e-12 * (1 + std::abs(want_angle)))
            << GetParam() << " angle " << a << " parameter " << j;
        ASSERT_NEAR(part.d_rate(a)[j], want_rate, 1e-10 * (1 + std::abs(want_rate)));
      }
    }
  }
  Matrix2X d_full, d_part;
  const std::string body = linkage.mechanism().links.back().name;
  const std::string point = linkage.mechanism().links.back().points.back().name;
  full.PointPositionDerivative(body, point, &d_full);
  part.PointPositionDerivative(body, point, &d_part);
  for (int j = 0; j < linkage.num_parameters(); ++j) {
    const Vector2d want = in_subset[j] ? Vector2d(d_full.col(j)) : Vector2d::Zero();
    EXPECT_NEAR((Vector2d(d_part.col(j)) - want).norm(), 0.0, 1e-13);
  }
}

INSTANTIATE_TEST_SUITE_P(Mechanisms, LinkageSubsetDerivatives,
                         ::testing::Values("aerobat", "fourbar", "triad"));

TEST(Linkage, DerivativeSubsetRejectsBadIndices) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage);
  EXPECT_THROW(ws.SetDerivativeParameters({0, 99}), Error);
  try {
    ws.SetDerivativeParameters({3, 3});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("parameter 'P5y' is listed twice"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace primer::linkage
