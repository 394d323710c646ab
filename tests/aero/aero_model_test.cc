#include "aero/aero_model.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/rng.h"
#include "support/allocation_counter.h"
#include "support/derivative_check.h"

namespace primer::aero {
namespace {

// A non-trivial flight-like state: forward speed with flapping components per strip, and a
// non-zero unsteady state.
void RandomFlightState(const AeroModel& model, std::mt19937_64* rng, Matrix3XT<double>* v_S,
                       VectorX* xi) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  *v_S = Matrix3XT<double>(3, model.num_strips());
  for (int j = 0; j < model.num_strips(); ++j) {
    (*v_S)(0, j) = 2.5 + 1.5 * uniform(*rng);
    (*v_S)(1, j) = 0.5 * uniform(*rng);
    (*v_S)(2, j) = 2.0 * uniform(*rng);
  }
  *xi = VectorX(model.num_states());
  for (int i = 0; i < model.num_states(); ++i) (*xi)[i] = 0.1 * uniform(*rng);
}

TEST(AeroModel, SixteenStripsFortyEightStatesStationsMirrored) {
  const AeroModel model(WingPlanform{}, AeroOptions{});
  EXPECT_EQ(model.num_strips(), 16);
  EXPECT_EQ(model.num_strips_per_wing(), 8);
  EXPECT_EQ(model.num_states(), 48);
  const LiftingLineGeometry& g = model.unsteady().geometry();
  EXPECT_NEAR(g.span_m, 0.414, 1e-15);
  for (int j = 0; j < 8; ++j) {
    EXPECT_EQ(model.wing_of_strip(j), 0);
    EXPECT_EQ(model.wing_of_strip(j + 8), 1);
    EXPECT_EQ(g.station_y_m[j], model.strip(j).span_station_m);
    EXPECT_EQ(g.station_y_m[j + 8], -model.strip(j).span_station_m);
    EXPECT_NEAR(g.width_m[j] * g.chord_m[j], model.strip(j).area_m2, 1e-15);
  }
}

TEST(AeroModel, QuasiSteadyLiftOptionGivesTheStripForces) {
  AeroOptions options;
  options.unsteady_lift = false;
  const AeroModel model(WingPlanform{}, options);
  auto rng = MakeRng(10);
  Matrix3XT<double> v;
  VectorX xi;
  RandomFlightState(model, &rng, &v, &xi);
  AeroWorkspace<double> ws(model);
  EvaluateAero<double>(model, v, xi, &ws);
  for (int j = 0; j < model.num_strips(); ++j) {
    const Vector3d expected =
        QuasiSteadyStripForce<double>(options.quasi_steady_model, options.air_density_kgpm3,
                                      model.strip(j).area_m2, v.col(j));
    EXPECT_TRUE(testing::MatricesMatch(ws.force_S.col(j), expected, {1e-12, 1e-15}));
  }
}

TEST(AeroModel, UnsteadyLiftOfSteadyFlowMatchesTheLiftingLine) {
  // Every strip in the same steady flow; with the lag states at their steady values the lift is
  // the steady lifting line's, and it is below the 2-D quasi-steady lift (induced downwash).
  AeroOptions options;
  options.circulation_demand = CirculationDemand::kQuasiSteadyLift;
  const AeroModel model(WingPlanform{}, options);
  const int n = model.num_strips();
  Matrix3XT<double> v(3, n);
  for (int j = 0; j < n; ++j) v.col(j) = Vector3d(3.0, 0.0, -3.0 * std::tan(0.15));
  AeroWorkspace<double> ws(model);
  EvaluateAero<double>(model, v, VectorX::Zero(model.num_states()), &ws);
  const VectorX xi_steady = SteadyState(model.unsteady(), ws.demand);
  EvaluateAero<double>(model, v, xi_steady, &ws);
  EXPECT_LT(ws.state_dot.cwiseAbs().maxCoeff(), 1e-12);
  for (int j = 0; j < n; ++j) {
    const double qs_lift = 0.5 * options.air_density_kgpm3 * ws.speed[j] * ws.speed[j] *
                           model.strip(j).area_m2 * ws.lift_coefficient[j];
    EXPECT_GT(ws.lift[j], 0.0);
    EXPECT_LT(ws.lift[j], qs_lift) << "strip " << j;
    // Left and right carry the same lift in symmetric flow.
    if (j < 8) {
      EXPECT_NEAR(ws.lift[j], ws.lift[j + 8], 1e-12);
    }
  }
}

TEST(AeroModel, DemandsFollowTheirFormulasAndReversedFlowMovesTheForce) {
  // One strip per demand law, forward and reversed flow: q = ½ c U s CL(α_fit),
  // ½ a0 c s U sin α_fit, ½ a0 c s U α_fit; the force point moves by -c/2 in reversed flow.
  const int n = AeroModel(WingPlanform{}, AeroOptions{}).num_strips();
  Matrix3XT<double> v(3, n);
  for (int j = 0; j < n; ++j) v.col(j) = Vector3d(j % 2 == 0 ? 2.0 : -2.0, 0.0, -1.5 - 0.1 * j);
  for (const CirculationDemand d :
       {CirculationDemand::kLinearLiftSlope, CirculationDemand::kQuasiSteadyLift,
        CirculationDemand::kNormalVelocity}) {
    SCOPED_TRACE(ToString(d));
    AeroOptions o;
    o.circulation_demand = d;
    const AeroModel model(WingPlanform{}, o);
    AeroWorkspace<double> ws(model);
    EvaluateAero<double>(model, v, VectorX::Zero(model.num_states()), &ws);
    for (int j = 0; j < n; ++j) {
      const double c = model.strip(j).chord_m, vx = v(0, j), vz = v(2, j);
      const double u = std::hypot(vx, vz), s = vx < 0.0 ? -1.0 : 1.0;
      const double alpha = std::atan2(-vz, s * vx);
      double cl = 0, cd = 0;
      QuasiSteadyCoefficients(o.quasi_steady_model, alpha, &cl, &cd);
      const double expected = d == CirculationDemand::kQuasiSteadyLift
                                  ? 0.5 * c * u * s * cl
                                  : d == CirculationDemand::kNormalVelocity
                                        ? 0.5 * o.lift_slope_per_rad * c * s * u * std::sin(alpha)
                                        : 0.5 * o.lift_slope_per_rad * c * u * s * alpha;
      EXPECT_NEAR(ws.demand[j], expected, 1e-12 * std::abs(expected)) << "strip " << j;
      EXPECT_EQ(ws.force_offset_x_m[j], vx < 0.0 ? -0.5 * c : 0.0);
    }
  }
  // The default is the bounded demand.
  EXPECT_EQ(AeroOptions{}.circulation_demand, CirculationDemand::kQuasiSteadyLift);
}

TEST(AeroModel, ZeroRelativeVelocityGivesFiniteForcesAndDerivatives) {
  const AeroModel model(WingPlanform{}, AeroOptions{});
  using Jet = ceres::Jet<double, 3>;
  Matrix3XT<Jet> v(3, model.num_strips());
  for (int j = 0; j < model.num_strips(); ++j) {
    for (int r = 0; r < 3; ++r) v(r, j) = Jet(0.0, r);
  }
  const VectorXT<Jet> xi = VectorXT<Jet>::Constant(model.num_states(), Jet(0.0));
  AeroWorkspace<Jet> ws(model);
  EvaluateAero<Jet>(model, v, xi, &ws);
  for (int j = 0; j < model.num_strips(); ++j) {
    for (int r = 0; r < 3; ++r) {
      EXPECT_TRUE(ceres::isfinite(ws.force_S(r, j))) << "strip " << j;
      EXPECT_NEAR(ws.force_S(r, j).a, 0.0, 1e-9);
    }
  }
  for (int i = 0; i < model.num_states(); ++i) EXPECT_TRUE(ceres::isfinite(ws.state_dot[i]));
}

TEST(AeroModel, HotPathDoesNotAllocate) {
  const AeroModel model(WingPlanform{}, AeroOptions{});
  auto rng = MakeRng(11);
  Matrix3XT<double> v;
  VectorX xi;
  RandomFlightState(model, &rng, &v, &xi);
  AeroWorkspace<double> ws(model);
  using Jet = ceres::Jet<double, 8>;
  AeroWorkspace<Jet> wsj(model);
  const Matrix3XT<Jet> vj = v.cast<Jet>();
  const VectorXT<Jet> xij = xi.cast<Jet>();
  {
    const primer::testing::AllocationCounter allocations;
    EvaluateAero<double>(model, v, xi, &ws);
    EvaluateAero<Jet>(model, vj, xij, &wsj);
    EXPECT_EQ(allocations.count(), 0);
  }
  EXPECT_TRUE(ws.force_S.allFinite());
}

TEST(AeroOptions, BadOptionsNameTheField) {
  std::string why;
  AeroOptions o;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.air_density_kgpm3 = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "AeroOptions: field 'air_density_kgpm3': must be > 0, got 0");
  o = AeroOptions{};
  o.regularization_speed_mps = -1e-3;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "AeroOptions: field 'regularization_speed_mps': must be > 0, got -0.001");
  o = AeroOptions{};
  o.wagner.a1 = -0.2;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "AeroOptions: field 'wagner.a1': must be >= 0, got -0.2");
  try {
    AeroModel(WingPlanform{}, o);
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "AeroOptions: field 'wagner.a1': must be >= 0, got -0.2");
  }
  WingPlanform p;
  p.proximal.num_strips = -2;
  try {
    AeroModel(p, AeroOptions{});
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "WingPlanform: proximal.num_strips = -2, must be >= 1");
  }
}

TEST(CirculationDemand, StringsRoundTripAndBadTextThrows) {
  for (const CirculationDemand d :
       {CirculationDemand::kLinearLiftSlope, CirculationDemand::kQuasiSteadyLift,
        CirculationDemand::kNormalVelocity}) {
    EXPECT_EQ(CirculationDemandFromString(ToString(d)), d);
  }
  EXPECT_THROW(CirculationDemandFromString("linear"), Error);
}

// Absolute floor for comparing with the shared central differences: their round-off error is
// about eps·|f|/h with h = cbrt(eps) · max(1, |x|), so entries of a row much
// smaller than the row's values (the weak lifting-line coupling between distant strips, in rows
// whose state derivative is O(100) m²/s² at the narrow tip strips) cannot be resolved below it.
// Ten times that bound.
double FiniteDifferenceFloor(const VectorX& value) {
  const double eps = std::numeric_limits<double>::epsilon();
  return 10.0 * eps * value.cwiseAbs().maxCoeff() / std::cbrt(eps);
}

// One parameterized suite over every aerodynamic model: both quasi-steady fits, each with
// quasi-steady and unsteady lift and both circulation demands.
struct ModelCase {
  QuasiSteadyModel quasi_steady;
  bool unsteady_lift;
  CirculationDemand demand;
};

std::string CaseName(const ::testing::TestParamInfo<ModelCase>& info) {
  return std::string(ToString(info.param.quasi_steady)) +
         (info.param.unsteady_lift ? "_unsteady_" : "_quasi_steady_") +
         std::string(ToString(info.param.demand));
}

class AeroModels : public ::testing::TestWithParam<ModelCase> {
 protected:
  AeroOptions Options() const {
    AeroOptions o;
    o.quasi_steady_model = GetParam().quasi_steady;
    o.unsteady_lift = GetParam().unsteady_lift;
    o.circulation_demand = GetParam().demand;
    return o;
  }
};

TEST_P(AeroModels, JetEqualsDoubleAndJacobianMatchesFiniteDifferences) {
  SCOPED_TRACE(::testing::Message() << "seed " << Seed());
  const AeroModel model(WingPlanform{}, Options());
  const int n = model.num_strips(), nx = model.num_states();
  constexpr int kIn = 96;  // v (3 × 16) then ξ (48)
  ASSERT_EQ(3 * n + nx, kIn);
  using Jet = ceres::Jet<double, kIn>;
  auto rng = MakeRng(12);
  Matrix3XT<double> v;
  VectorX xi;
  RandomFlightState(model, &rng, &v, &xi);
  VectorX x(kIn);
  x << v.reshaped(), xi;
  // f(x) = (forces (3 × 16, column-major), ξ̇).
  auto f = [&](const VectorX& in) {
    AeroWorkspace<double> ws(model);
    const Matrix3XT<double> vin = in.head(3 * n).reshaped(3, n);
    EvaluateAero<double>(model, vin, in.tail(nx), &ws);
    VectorX out(3 * n + nx);
    out << ws.force_S.reshaped(), ws.state_dot;
    return out;
  };
  Matrix3XT<Jet> vj(3, n);
  VectorXT<Jet> xij(nx);
  for (int i = 0; i < 3 * n; ++i) vj(i % 3, i / 3) = Jet(x[i], i);
  for (int i = 0; i < nx; ++i) xij[i] = Jet(x[3 * n + i], 3 * n + i);
  AeroWorkspace<Jet> wsj(model);
  EvaluateAero<Jet>(model, vj, xij, &wsj);
  const VectorX value = f(x);
  MatrixX jacobian(3 * n + nx, kIn);
  for (int r = 0; r < 3 * n + nx; ++r) {
    const Jet& y = r < 3 * n ? wsj.force_S(r % 3, r / 3) : wsj.state_dot[r - 3 * n];
    EXPECT_EQ(y.a, value[r]) << "row " << r;
    jacobian.row(r) = y.v.transpose();
  }
  EXPECT_TRUE(testing::JacobianMatches(f, x, jacobian, {1e-6, FiniteDifferenceFloor(value)}));
}

TEST_P(AeroModels, DragOpposesTheMotionAndLiftIsNormalToIt) {
  const AeroModel model(WingPlanform{}, Options());
  auto rng = MakeRng(13);
  Matrix3XT<double> v;
  VectorX xi;
  RandomFlightState(model, &rng, &v, &xi);
  AeroWorkspace<double> ws(model);
  EvaluateAero<double>(model, v, xi, &ws);
  for (int j = 0; j < model.num_strips(); ++j) {
    const Vector3d chord_plane(v(0, j), 0.0, v(2, j));
    const Vector3d drag_dir = -chord_plane.normalized();
    const Vector3d lift_dir = Vector3d::UnitY().cross(drag_dir);
    const Vector3d f = ws.force_S.col(j);
    EXPECT_NEAR(f.dot(drag_dir), ws.drag[j], 1e-12);
    EXPECT_NEAR(f.dot(lift_dir), ws.lift[j], 1e-12);
    EXPECT_GT(ws.drag[j], 0.0);  // both fits have CD > 0 everywhere
  }
}

INSTANTIATE_TEST_SUITE_P(
    AllModels, AeroModels,
    ::testing::Values(
        ModelCase{QuasiSteadyModel::kDickinson1999, true, CirculationDemand::kLinearLiftSlope},
        ModelCase{QuasiSteadyModel::kDickinson1999, true, CirculationDemand::kQuasiSteadyLift},
        ModelCase{QuasiSteadyModel::kDickinson1999, true, CirculationDemand::kNormalVelocity},
        ModelCase{QuasiSteadyModel::kDickinson1999, false, CirculationDemand::kLinearLiftSlope},
        ModelCase{QuasiSteadyModel::kAerobatLoadCell, true, CirculationDemand::kLinearLiftSlope},
        ModelCase{QuasiSteadyModel::kAerobatLoadCell, true, CirculationDemand::kQuasiSteadyLift},
        ModelCase{QuasiSteadyModel::kAerobatLoadCell, false,
                  CirculationDemand::kLinearLiftSlope}),
    CaseName);

}  // namespace
}  // namespace primer::aero
