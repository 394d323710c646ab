#include "aero/unsteady_lift.h"

#include <cmath>
#include <limits>
#include <functional>
#include <random>
#include <string>

#include <Eigen/Eigenvalues>
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "aero/aero_model.h"
#include "common/error.h"
#include "common/rng.h"
#include "support/allocation_counter.h"
#include "support/derivative_check.h"

namespace primer::aero {
namespace {

constexpr double kPiHere = 3.14159265358979323846;

// The RK4 loop of the tests (the plant has its own); f(t, x) -> ẋ.
using Rhs = std::function<VectorX(double, const VectorX&)>;
VectorX Rk4Step(const Rhs& f, double t, const VectorX& x, double dt) {
  const VectorX k1 = f(t, x);
  const VectorX k2 = f(t + dt / 2, x + dt / 2 * k1);
  const VectorX k3 = f(t + dt / 2, x + dt / 2 * k2);
  const VectorX k4 = f(t + dt, x + dt * k3);
  return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
}

// One 2-D strip: a single station on a wing so long that induced downwash is negligible
// (K = a0 c / (4 b) ~ 1e-7).
UnsteadyLiftModel TwoDimensionalStrip(double chord) {
  LiftingLineGeometry g;
  g.span_m = 1e6;
  g.station_y_m = {0.0};
  g.chord_m = {chord};
  g.width_m = {1.0};
  return UnsteadyLiftModel(g, UnsteadyLiftOptions{});
}

// Φ(s) to 1e-3 relative, as issue 3 asks; the residual error here is RK4's (dt·rate ~ 1e-3,
// error ~ 1e-13) plus the induced downwash of the finite span (~1e-7).
constexpr double kWagnerTolerance = 1e-3;

TEST(UnsteadyLift, StepInDemandFollowsWagnerFunction) {
  // Two speeds and chords: the response must depend on semichords travelled only.
  for (const auto& [speed, chord] : {std::pair{2.0, 0.1}, std::pair{7.0, 0.04}}) {
    SCOPED_TRACE(::testing::Message() << "U = " << speed << ", c = " << chord);
    const UnsteadyLiftModel model = TwoDimensionalStrip(chord);
    UnsteadyLiftWorkspace<double> ws(model);
    const double alpha = 0.05;
    const double rho = model.options().air_density_kgpm3;
    VectorX demand(1), u(1);
    demand << 0.5 * model.options().lift_slope_per_rad * chord * speed * alpha;
    u << speed;
    const double steady_lift = rho * speed * demand[0] * 1.0;
    VectorX xi = VectorX::Zero(3);  // at rest before the step
    VectorX xi_dot(3);
    const Rhs f = [&](double, const VectorX& x) {
      VectorX dx(3);
      EvaluateUnsteadyLift<double>(model, x, demand, u, &ws, dx);
      return dx;
    };
    const double semichord = chord / 2;
    const double dt = 0.01 * semichord / speed;  // 0.01 semichords per step
    double worst = 0.0;
    for (int step = 0; step <= 20000; ++step) {  // up to s = 200 semichords
      const double t = step * dt;
      EvaluateUnsteadyLift<double>(model, xi, demand, u, &ws, xi_dot);
      const double s = speed * t / semichord;
      const double expected = model.options().wagner.Phi(s);
      const double got = ws.lift[0] / steady_lift;
      worst = std::max(worst, std::abs(got - expected) / expected);
      xi = Rk4Step(f, t, xi, dt);
    }
    EXPECT_LT(worst, kWagnerTolerance);
    // Φ(0) = 0.5 and Φ(∞) = 1: the extremes the lag states must bracket.
    EXPECT_NEAR(model.options().wagner.Phi(0.0), 0.5, 1e-15);
  }
}

// Stations at θ_j = (j + ½)π/N with strip edges at the mid-angles make the strip-sum of the
// lift of an elliptic loading a midpoint rule in θ: relative error (π/2N)²/6 = 0.16 % at N = 16.
LiftingLineGeometry EllipticWing(int n, double span, double root_chord) {
  LiftingLineGeometry g;
  g.span_m = span;
  for (int j = 0; j < n; ++j) {
    const double theta = (j + 0.5) * kPiHere / n;
    const double lo = j * kPiHere / n, hi = (j + 1) * kPiHere / n;
    g.station_y_m.push_back(0.5 * span * std::cos(theta));
    g.chord_m.push_back(root_chord * std::sin(theta));
    g.width_m.push_back(0.5 * span * (std::cos(lo) - std::cos(hi)));
  }
  return g;
}

// Issue 3: the lift slope within 1 %.
constexpr double kLiftSlopeTolerance = 0.01;

TEST(UnsteadyLift, SteadyEllipticWingHasPrandtlLiftSlope) {
  const int n = 16;
  const double span = 1.0, root_chord = 0.1, speed = 3.0, alpha = 2.0 * kPiHere / 180;
  const UnsteadyLiftModel model(EllipticWing(n, span, root_chord), UnsteadyLiftOptions{});
  const double a0 = model.options().lift_slope_per_rad, rho = model.options().air_density_kgpm3;
  const double area = kPiHere * span * root_chord / 4;  // ellipse
  const double aspect_ratio = span * span / area;
  const double expected_slope = a0 / (1 + a0 / (kPiHere * aspect_ratio));
  VectorX demand(n), u = VectorX::Constant(n, speed);
  for (int j = 0; j < n; ++j) demand[j] = 0.5 * a0 * model.geometry().chord_m[j] * speed * alpha;
  auto lift_slope = [&](const VectorX& xi) {
    UnsteadyLiftWorkspace<double> ws(model);
    VectorX xi_dot(3 * n);
    EvaluateUnsteadyLift<double>(model, xi, demand, u, &ws, xi_dot);
    return ws.lift.sum() / (0.5 * rho * speed * speed * area) / alpha;
  };

  // (a) The steady lifting line: the elliptic loading is the first mode alone, and the exact
  // spanwise integral ∫Γ dy = (π b / 4) G_1 gives the slope to round-off.
  const VectorX modes = SteadyModes(model, demand);
  EXPECT_LT(modes.tail(n - 1).cwiseAbs().maxCoeff(), 1e-12 * std::abs(modes[0]));
  const double exact_slope =
      rho * speed * kPiHere * span / 4 * modes[0] / (0.5 * rho * speed * speed * area) / alpha;
  EXPECT_NEAR(exact_slope, expected_slope, 1e-10 * expected_slope);
  // (b) The strip lifts of the steady state.
  EXPECT_NEAR(lift_slope(SteadyState(model, demand)), expected_slope,
              kLiftSlopeTolerance * expected_slope);

  // (c) The unsteady model integrated from rest settles to the same slope (s = 400
  // semichords at the root leaves e^(-0.0455·400) ~ 1e-8 of the slow Wagner term).
  VectorX xi = VectorX::Zero(3 * n);
  UnsteadyLiftWorkspace<double> ws(model);
  const Rhs f = [&](double, const VectorX& x) {
    VectorX dx(3 * n);
    EvaluateUnsteadyLift<double>(model, x, demand, u, &ws, dx);
    return dx;
  };
  const double root_semichord = root_chord / 2;
  const double dt = 0.05 * root_semichord / speed;
  for (int step = 0; step < 8000; ++step) xi = Rk4Step(f, step * dt, xi, dt);
  EXPECT_NEAR(lift_slope(xi), expected_slope, kLiftSlopeTolerance * expected_slope);
  EXPECT_NEAR(lift_slope(xi), lift_slope(SteadyState(model, demand)), 1e-6 * expected_slope);
}

UnsteadyLiftModel AerobatModel() {
  return UnsteadyLiftModel(AerobatLiftingLine(WingPlanform{}), UnsteadyLiftOptions{});
}

void RandomInputs(const UnsteadyLiftModel& model, std::mt19937_64* rng, VectorX* xi,
                  VectorX* demand, VectorX* speed) {
  const int n = model.num_stations();
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  *xi = VectorX(3 * n);
  *demand = VectorX(n);
  *speed = VectorX(n);
  for (int i = 0; i < 3 * n; ++i) (*xi)[i] = 0.2 * uniform(*rng);
  for (int j = 0; j < n; ++j) {
    (*demand)[j] = 0.3 * uniform(*rng);
    (*speed)[j] = 4.0 + 3.0 * uniform(*rng);
  }
}

TEST(UnsteadyLift, StateSpaceMatricesReproduceTheEvaluation) {
  SCOPED_TRACE(::testing::Message() << "seed " << Seed());
  const UnsteadyLiftModel model = AerobatModel();
  const int n = model.num_stations();
  ASSERT_EQ(n, 16);
  ASSERT_EQ(model.num_states(), 48);
  auto rng = MakeRng();
  VectorX xi, q, u;
  RandomInputs(model, &rng, &xi, &q, &u);
  UnsteadyLiftWorkspace<double> ws(model);
  VectorX xi_dot(3 * n);
  EvaluateUnsteadyLift<double>(model, xi, q, u, &ws, xi_dot);
  const StateSpace ss = StateSpaceMatrices(model, u);
  const VectorX xi_dot_ss = ss.a * xi + ss.b * q;
  const VectorX lift_ss = ss.c * xi + ss.d * q;
  EXPECT_TRUE(testing::MatricesMatch(xi_dot, xi_dot_ss, {1e-10, 1e-12}));
  EXPECT_TRUE(testing::MatricesMatch(ws.lift, lift_ss, {1e-10, 1e-12}));
}

TEST(UnsteadyLift, AerobatStateMatrixIsStableWithNZeroModes) {
  const UnsteadyLiftModel model = AerobatModel();
  const int n = model.num_stations();
  const StateSpace ss = StateSpaceMatrices(model, VectorX::Constant(n, 10.0));
  const Eigen::VectorXcd eig = ss.a.eigenvalues();
  const double largest = eig.cwiseAbs().maxCoeff();
  int zeros = 0;
  for (Eigen::Index i = 0; i < eig.size(); ++i) {
    EXPECT_LE(eig[i].real(), 1e-9 * largest) << "eigenvalue " << eig[i];
    if (std::abs(eig[i]) < 1e-9 * largest) ++zeros;
  }
  EXPECT_EQ(zeros, n);  // the invariant directions of the 3N realization
  // RK4's stability limit on the negative real axis is |λ dt| < 2.78: the plant's dt = 1e-4 s
  // must be far inside it at 10 m/s.
  EXPECT_LT(largest * 1e-4, 0.5);
}

TEST(UnsteadyLift, Rk4PreservesTheModeInvariant) {
  const UnsteadyLiftModel model = AerobatModel();
  const int n = model.num_stations();
  const WagnerCoefficients& w = model.options().wagner;
  UnsteadyLiftWorkspace<double> ws(model);
  // Time-varying demand and speed, from rest.
  const Rhs f = [&](double t, const VectorX& x) {
    VectorX q(n), u(n), dx(3 * n);
    for (int j = 0; j < n; ++j) {
      q[j] = 0.1 * std::sin(2 * kPiHere * 10 * t + j);
      u[j] = 3.0 + 2.0 * std::cos(2 * kPiHere * 10 * t + 0.3 * j);
    }
    EvaluateUnsteadyLift<double>(model, x, q, u, &ws, dx);
    return dx;
  };
  VectorX xi = VectorX::Zero(3 * n);
  const double dt = 1e-4;
  for (int step = 0; step < 2000; ++step) xi = Rk4Step(f, step * dt, xi, dt);
  const VectorX residual =
      xi.head(n) - model.collocation_inverse() * (w.a1 * xi.segment(n, n) + w.a2 * xi.tail(n));
  EXPECT_GT(xi.head(n).cwiseAbs().maxCoeff(), 1e-3);  // the memory is not trivially zero
  EXPECT_LT(residual.cwiseAbs().maxCoeff(), 1e-13);
}

TEST(UnsteadyLift, JetEqualsDoubleAndJacobianMatchesFiniteDifferences) {
  SCOPED_TRACE(::testing::Message() << "seed " << Seed());
  const UnsteadyLiftModel model = AerobatModel();
  const int n = model.num_stations();
  auto rng = MakeRng(1);
  VectorX xi, q, u;
  RandomInputs(model, &rng, &xi, &q, &u);
  constexpr int kIn = 80;  // ξ (48), q (16), U (16)
  ASSERT_EQ(5 * n, kIn);
  using Jet = ceres::Jet<double, kIn>;
  VectorX x(kIn);
  x << xi, q, u;
  // f(x) = (ξ̇, lift).
  auto f = [&](const VectorX& in) {
    UnsteadyLiftWorkspace<double> ws(model);
    VectorX out(4 * n);
    EvaluateUnsteadyLift<double>(model, in.head(3 * n), in.segment(3 * n, n), in.tail(n), &ws,
                                 out.head(3 * n));
    out.tail(n) = ws.lift;
    return out;
  };
  VectorXT<Jet> xj(kIn);
  for (int i = 0; i < kIn; ++i) xj[i] = Jet(x[i], i);
  UnsteadyLiftWorkspace<Jet> wsj(model);
  VectorXT<Jet> xi_dot_j(3 * n);
  EvaluateUnsteadyLift<Jet>(model, xj.head(3 * n), xj.segment(3 * n, n), xj.tail(n), &wsj,
                            xi_dot_j);
  const VectorX value = f(x);
  MatrixX jacobian(4 * n, kIn);
  for (int r = 0; r < 4 * n; ++r) {
    const Jet& y = r < 3 * n ? xi_dot_j[r] : wsj.lift[r - 3 * n];
    EXPECT_EQ(y.a, value[r]) << "row " << r;
    jacobian.row(r) = y.v.transpose();
  }
  // Absolute floor: ten times the central differences' round-off, eps·max|f|/cbrt(eps).
  const double eps = std::numeric_limits<double>::epsilon();
  const double floor = 10.0 * eps * value.cwiseAbs().maxCoeff() / std::cbrt(eps);
  EXPECT_TRUE(testing::JacobianMatches(f, x, jacobian, {1e-6, floor}));
}

TEST(UnsteadyLift, HotFunctionsDoNotAllocate) {
  const UnsteadyLiftModel model = AerobatModel();
  const int n = model.num_stations();
  auto rng = MakeRng(2);
  VectorX xi, q, u;
  RandomInputs(model, &rng, &xi, &q, &u);
  UnsteadyLiftWorkspace<double> ws(model);
  VectorX xi_dot(3 * n), q_dot = VectorX::Constant(n, 0.1);
  using Jet = ceres::Jet<double, 4>;
  UnsteadyLiftWorkspace<Jet> wsj(model);
  VectorXT<Jet> xij = xi.cast<Jet>(), qj = q.cast<Jet>(), uj = u.cast<Jet>(), dj(3 * n);
  VectorXT<Jet> q_dot_j = q_dot.cast<Jet>();
  {
    const primer::testing::AllocationCounter allocations;
    EvaluateUnsteadyLift<double>(model, xi, q, u, &ws, xi_dot);
    EvaluateWake<double>(model, xi_dot, q_dot, &ws);
    EvaluateUnsteadyLift<Jet>(model, xij, qj, uj, &wsj, dj);
    EvaluateWake<Jet>(model, dj, q_dot_j, &wsj);
    EXPECT_EQ(allocations.count(), 0);
  }
  EXPECT_TRUE(ws.lift.allFinite());
}

// The counter behind the no-allocation tests must see an Eigen heap allocation, or those tests
// could not fail.
TEST(AllocationCounter, SeesAnEigenAllocation) {
  long count = 0;
  {
    primer::testing::AllocationCounter allocations;
#ifdef PRIMER_CHECK_MALLOC
    Eigen::internal::set_is_malloc_allowed(true);  // let this one through Eigen's own guard
#endif
    VectorX v = VectorX::Constant(100, 1.0);
    count = allocations.count();
    EXPECT_EQ(v.sum(), 100.0);
  }
  EXPECT_GE(count, 1);
}

TEST(UnsteadyLift, CirculationSeriesAndWakeOutputs) {
  SCOPED_TRACE(::testing::Message() << "seed " << Seed());
  const UnsteadyLiftModel model = AerobatModel();
  const int n = model.num_stations();
  auto rng = MakeRng(3);
  VectorX xi, q, u;
  RandomInputs(model, &rng, &xi, &q, &u);
  VectorX q_dot(n);
  for (int j = 0; j < n; ++j) q_dot[j] = 0.5 * std::sin(1.0 + j);
  UnsteadyLiftWorkspace<double> ws(model);
  VectorX xi_dot(3 * n);
  EvaluateUnsteadyLift<double>(model, xi, q, u, &ws, xi_dot);
  EvaluateWake<double>(model, xi_dot, q_dot, &ws);
  const VectorX modes = ws.modes;
  // Γ(y) at each station equals the station's circulation, and ∂Γ/∂y there is the trailing
  // output.
  for (int j = 0; j < n; ++j) {
    double gamma = 0, gamma_dy = 0;
    EvaluateCirculation(model, modes, model.geometry().station_y_m[j], &gamma, &gamma_dy);
    EXPECT_NEAR(gamma, ws.circulation[j], 1e-12);
    EXPECT_NEAR(gamma_dy, ws.trailing[j], 1e-9 * std::max(1.0, std::abs(gamma_dy)));
  }
  // ∂Γ/∂y against finite differences of Γ(y).
  const double y0 = 0.1;
  auto gamma_of_y = [&](const VectorX& y) {
    double g = 0, dg = 0;
    EvaluateCirculation(model, modes, y[0], &g, &dg);
    return VectorX::Constant(1, g);
  };
  double g0 = 0, dg0 = 0;
  EvaluateCirculation(model, modes, y0, &g0, &dg0);
  EXPECT_TRUE(testing::JacobianMatches(gamma_of_y, VectorX::Constant(1, y0),
                                       MatrixX::Constant(1, 1, dg0), {1e-6, 1e-9}));
  // -∂Γ/∂t: Γ at the stations is linear in (ξ, q), so its rate along (ξ̇, q̇) is the
  // derivative of h -> Γ(ξ + h ξ̇, q + h q̇) at h = 0.
  auto gamma_along = [&](const VectorX& h) {
    UnsteadyLiftWorkspace<double> w2(model);
    VectorX d2(3 * n);
    const VectorX xi_h = xi + h[0] * xi_dot;
    const VectorX q_h = q + h[0] * q_dot;
    EvaluateUnsteadyLift<double>(model, xi_h, q_h, u, &w2, d2);
    return VectorX(w2.circulation);
  };
  EXPECT_TRUE(testing::JacobianMatches(gamma_along, VectorX::Zero(1), -ws.shed_rate, {1e-6, 1e-9}));
  // The seed's dimensionless amplitudes.
  const VectorX a = DimensionlessModeAmplitudes(model, modes, 2.0);
  EXPECT_NEAR(a[0], modes[0] / (0.5 * 2 * kPiHere * 0.16 * 2.0), 1e-15);
}

TEST(UnsteadyLift, BadGeometryAndOptionsNameTheField) {
  std::string why;
  LiftingLineGeometry g = EllipticWing(4, 1.0, 0.1);
  g.chord_m[2] = -0.1;
  EXPECT_FALSE(g.IsValid(&why));
  EXPECT_NE(why.find("chord_m[2] = -0.1, must be > 0"), std::string::npos) << why;
  g = EllipticWing(4, 1.0, 0.1);
  g.station_y_m[1] = 0.7;
  EXPECT_FALSE(g.IsValid(&why));
  EXPECT_NE(why.find("station_y_m[1] = 0.7, must satisfy |y| < span_m/2"), std::string::npos)
      << why;
  g = EllipticWing(4, 1.0, 0.1);
  g.station_y_m[3] = g.station_y_m[0];
  EXPECT_FALSE(g.IsValid(&why));
  EXPECT_NE(why.find("must differ from station_y_m[0]"), std::string::npos) << why;
  g = EllipticWing(4, 1.0, 0.1);
  g.width_m.pop_back();
  EXPECT_FALSE(g.IsValid(&why));
  EXPECT_NE(why.find("width_m has 3 entries, must have 4"), std::string::npos) << why;

  UnsteadyLiftOptions o;
  o.wagner.eps2 = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("field 'wagner.eps2': must be > 0, got 0"), std::string::npos) << why;
  o = UnsteadyLiftOptions{};
  o.air_density_kgpm3 = -1.0;
  try {
    UnsteadyLiftModel(EllipticWing(4, 1.0, 0.1), o);
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("field 'air_density_kgpm3': must be > 0, got -1"),
              std::string::npos)
        << e.what();
  }
  const UnsteadyLiftModel model(EllipticWing(4, 1.0, 0.1), UnsteadyLiftOptions{});
  double gamma = 0, dgamma = 0;
  EXPECT_THROW(EvaluateCirculation(model, VectorX::Zero(4), 0.5, &gamma, &dgamma), Error);
  EXPECT_THROW(StateSpaceMatrices(model, VectorX::Constant(4, -1.0)), Error);
}

}  // namespace
}  // namespace primer::aero
