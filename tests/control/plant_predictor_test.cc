#include "control/plant_predictor.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aero/unsteady_lift.h"
#include "common/error.h"
#include "control/hermite_simpson.h"
#include "plant/plant_dynamics.h"
#include "plant/plant_io.h"
#include "plant/simulate.h"
#include "support/derivative_check.h"

namespace primer::control {
namespace {

using plant::StateLayout;

const plant::PlantModel& Aerobat() {
  static const plant::PlantModel* model = new plant::PlantModel(plant::LoadPlant("aerobat"));
  return *model;
}

// A non-trivial flight state: 25 ms of flapping with a roll-rate kick, the primers moving toward
// asymmetric commands (as in benchmarks/plant), and a tilted, not exactly unit quaternion.
struct Flight {
  VectorX x, u;
};

Flight MakeFlight() {
  const plant::PlantModel& model = Aerobat();
  plant::PlantWorkspace ws(model);
  plant::PlantOptions options;
  Flight flight{model.InitialState(), model.NominalCommands()};
  flight.x[StateLayout::kBodyRate] = 2.0;
  for (int i = 0; i < 250; ++i) plant::Step(model, options, flight.u, 1e-4, false, flight.x, &ws);
  // Commands within the actuator's linear range (|command - length| / τ below its rate limit),
  // away from the saturation kinks.
  for (int i = 0; i < model.nu(); ++i) {
    flight.u[i] = flight.x[StateLayout::kPrimers + i] + (i % 2 ? 1e-4 : -1.5e-4);
  }
  flight.x.segment(StateLayout::kAttitude, 4) *= 1.01;
  return flight;
}

// The checker differences primer lengths in millimetres (as tests/plant does): its step
// cbrt(eps) max(1, |v|) suits variables of order one, and 6e-6 m is coarse for lengths whose
// effects vary on a 0.1 mm scale. Returns the scale of each of [x; u] (1e-3 on the primers).
VectorX PrimerScale(const plant::PlantModel& model) {
  VectorX scale = VectorX::Ones(model.nx() + model.nu());
  scale.segment(StateLayout::kPrimers, model.nu()).setConstant(1e-3);
  scale.tail(model.nu()).setConstant(1e-3);
  return scale;
}

// ∂f/∂(x, u) of the predictor against central differences of the plant's double path.
TEST(PlantPredictor, DynamicsJacobianMatchesFiniteDifferences) {
  const plant::PlantModel& model = Aerobat();
  plant::PlantOptions options;
  PlantPredictor predictor(model, options, PredictorCost{});
  const Flight flight = MakeFlight();
  const int nx = model.nx(), nu = model.nu();
  VectorX xu(nx + nu);
  xu << flight.x, flight.u;
  VectorX f(nx);
  MatrixX f_x(nx, nx), f_u(nx, nu);
  predictor.Dynamics(0.0, flight.x, flight.u, f, &f_x, &f_u);
  VectorX f_double(nx);
  predictor.Dynamics(0.0, flight.x, flight.u, f_double, nullptr, nullptr);
  EXPECT_LT((f - f_double).lpNorm<Eigen::Infinity>(), 1e-9 * f_double.lpNorm<Eigen::Infinity>());
  MatrixX jacobian(nx, nx + nu);
  jacobian << f_x, f_u;
  const VectorX scale = PrimerScale(model);
  auto rhs = [&](const VectorX& v) {
    const VectorX si = v.cwiseProduct(scale);
    VectorX out(nx);
    predictor.Dynamics(0.0, si.head(nx), si.tail(nu), out, nullptr, nullptr);
    return out;
  };
  // The plant test's tolerances: default relative, absolute floor 1e-6 of the largest entries
  // (rates of up to ~1e4 per unit).
  primer::testing::DerivativeCheckOptions check;
  check.absolute_tolerance = 1e-5;
  EXPECT_TRUE(primer::testing::JacobianMatches(rhs, xu.cwiseQuotient(scale),
                                               jacobian * scale.asDiagonal(), check));
}

// The cases the structured Jacobian must cover: free flight with the primers moving (the
// flight above) and at rest (commands = lengths), the unregulated crank, a roll gimbal in the
// wind tunnel (held rows, freestream), quasi-steady lift (ξ does not reach the mechanics), no
// aerodynamics (ξ does not enter at all), and primers moving fast enough that one site's rate
// saturates (p̈ = 0 there, not parallel to ṗ).
struct Case {
  std::string name;
  plant::PlantOptions options;
  const plant::PlantModel* model;
  Flight flight;
};

const plant::PlantModel& QuasiSteadyAerobat() {
  static const plant::PlantModel* model = [] {
    plant::PlantParameters parameters = plant::LoadPlant("aerobat");
    parameters.aero.unsteady_lift = false;
    return new plant::PlantModel(parameters);
  }();
  return *model;
}

std::vector<Case> Cases() {
  const plant::PlantModel& model = Aerobat();
  std::vector<Case> cases;
  const Flight moving = MakeFlight();
  cases.push_back({"moving primers", plant::PlantOptions{}, &model, moving});
  Flight rest = moving;
  rest.u = rest.x.segment(StateLayout::kPrimers, model.nu());
  cases.push_back({"primers at rest", plant::PlantOptions{}, &model, rest});
  Flight saturated = moving;
  // Commands inside the stroke (the clamp's kinks are not differentiable) but farther than
  // τ r from the lengths: those sites' rates saturate.
  const int right0 = model.num_sites();
  const double linear_range =
      model.parameters().primer_time_constant_s * model.parameters().primer_rate_limit_mps;
  for (int i : {1, right0}) {
    const int k = i % model.num_sites();
    const double p = saturated.x[StateLayout::kPrimers + i];
    const double end = model.site_max(k) - p > p - model.site_min(k) ? model.site_max(k)
                                                                      : model.site_min(k);
    saturated.u[i] = p + 0.9 * (end - p);
    EXPECT_GT(std::abs(saturated.u[i] - p), 1.2 * linear_range) << "site " << i;
  }
  cases.push_back({"one rate saturated", plant::PlantOptions{}, &model, saturated});
  plant::PlantOptions unregulated;
  unregulated.crank_mode = plant::CrankMode::kUnregulated;
  cases.push_back({"unregulated crank", unregulated, &model, moving});
  plant::PlantOptions gimbal;
  gimbal.stand.kind = plant::StandKind::kWindTunnel;
  gimbal.stand.freestream_speed_mps = 2.08;
  gimbal.stand.free_rotations = {true, false, false};
  cases.push_back({"roll gimbal in the wind tunnel", gimbal, &model, moving});
  plant::PlantOptions no_aero;
  no_aero.aerodynamics = false;
  cases.push_back({"no aerodynamics", no_aero, &model, moving});
  cases.push_back({"quasi-steady lift", plant::PlantOptions{}, &QuasiSteadyAerobat(), moving});
  return cases;
}

MatrixX StackJacobian(const MatrixX& f_x, const MatrixX& f_u) {
  MatrixX jacobian(f_x.rows(), f_x.cols() + f_u.cols());
  jacobian << f_x, f_u;
  return jacobian;
}

// The structured Jacobian (one 24-wide Jet pass, the aerodynamic block from the model's
// matrices) against the all-input chunked Jets (every column by the plant's Jet path): the
// same derivatives by two routes, to 1e-9 relative per entry (absolute floor 1e-9 of the
// largest entry, ~1e4).
TEST(PlantPredictor, StructuredJacobianEqualsTheAllJetReference) {
  for (const Case& c : Cases()) {
    PlantPredictor predictor(*c.model, c.options, PredictorCost{});
    ASSERT_TRUE(predictor.UsesStructuredJacobian());
    const int nx = c.model->nx(), nu = c.model->nu();
    VectorX f(nx), f_ref(nx);
    MatrixX f_x(nx, nx), f_u(nx, nu), f_x_ref(nx, nx), f_u_ref(nx, nu);
    predictor.Dynamics(0.0, c.flight.x, c.flight.u, f, &f_x, &f_u);
    predictor.ReferenceDynamics(c.flight.x, c.flight.u, f_ref, &f_x_ref, &f_u_ref);
    EXPECT_EQ((f - f_ref).lpNorm<Eigen::Infinity>(), 0.0) << c.name;
    const MatrixX jacobian = StackJacobian(f_x, f_u);
    const MatrixX reference = StackJacobian(f_x_ref, f_u_ref);
    primer::testing::DerivativeCheckOptions check;
    check.relative_tolerance = 1e-9;
    check.absolute_tolerance = 1e-9 * reference.lpNorm<Eigen::Infinity>();
    EXPECT_TRUE(primer::testing::MatricesMatch(jacobian, reference, check)) << c.name;
  }
}

// ... and against central differences of Dynamics' double path (the shared checker), in every
// case; the primer lengths in millimetres as above.
TEST(PlantPredictor, StructuredJacobianMatchesFiniteDifferencesInEveryCase) {
  for (const Case& c : Cases()) {
    PlantPredictor predictor(*c.model, c.options, PredictorCost{});
    const int nx = c.model->nx(), nu = c.model->nu();
    VectorX xu(nx + nu);
    xu << c.flight.x, c.flight.u;
    VectorX f(nx);
    MatrixX f_x(nx, nx), f_u(nx, nu);
    predictor.Dynamics(0.0, c.flight.x, c.flight.u, f, &f_x, &f_u);
    const VectorX scale = PrimerScale(*c.model);
    auto rhs = [&](const VectorX& v) {
      const VectorX si = v.cwiseProduct(scale);
      VectorX out(nx);
      predictor.Dynamics(0.0, si.head(nx), si.tail(nu), out, nullptr, nullptr);
      return out;
    };
    primer::testing::DerivativeCheckOptions check;
    check.absolute_tolerance = 1e-5;
    EXPECT_TRUE(primer::testing::JacobianMatches(rhs, xu.cwiseQuotient(scale),
                                                 StackJacobian(f_x, f_u) * scale.asDiagonal(),
                                                 check))
        << c.name;
  }
}

// The 16 mode-amplitude states are redundant: G̃ - P (a1 g_1 + a2 g_2) has zero rate under
// the plant's dynamics at any state (also off the invariant), and a flown state sits on it.
TEST(PlantPredictor, ModeAmplitudeStatesAreALinearInvariant) {
  const plant::PlantModel& model = Aerobat();
  const aero::UnsteadyLiftModel& lifting = model.aero().unsteady();
  const int a0 = model.layout().aero, n = lifting.num_stations();
  const double a1 = lifting.options().wagner.a1, a2 = lifting.options().wagner.a2;
  PlantPredictor predictor(model, plant::PlantOptions{}, PredictorCost{});
  const Flight flight = MakeFlight();
  EXPECT_LT(predictor.AeroInvariantResidual(flight.x), 1e-12);
  Flight off = flight;
  off.x.segment(a0, n).array() += 0.01;  // off the invariant: still a zero rate
  EXPECT_GT(predictor.AeroInvariantResidual(off.x), 1e-3);
  for (const Flight* state : {&flight, static_cast<const Flight*>(&off)}) {
    VectorX f(model.nx());
    predictor.Dynamics(0.0, state->x, state->u, f, nullptr, nullptr);
    const VectorX rate = f.segment(a0, n) - lifting.collocation_inverse() *
                                                (a1 * f.segment(a0 + n, n) +
                                                 a2 * f.segment(a0 + 2 * n, n));
    EXPECT_LT(rate.lpNorm<Eigen::Infinity>(), 1e-12 * f.segment(a0, 3 * n).lpNorm<Eigen::Infinity>());
  }
}

// The reduced predictor (without G̃): its state maps back to the plant's exactly on the
// invariant, its f is the plant's without the G̃ rows, and its Jacobian (chain rule through
// G̃ = P (a1 g_1 + a2 g_2)) matches central differences of its own f and the reference.
TEST(PlantPredictor, ReducedPredictorIsThePlantOnTheInvariant) {
  const plant::PlantModel& model = Aerobat();
  const int a0 = model.layout().aero, n = model.aero().num_strips();
  PlantPredictor full(model, plant::PlantOptions{}, PredictorCost{});
  PlantPredictor reduced(model, plant::PlantOptions{}, PredictorCost{}, PredictorStates::kReduced);
  ASSERT_EQ(reduced.nx(), model.nx() - n);
  EXPECT_EQ(reduced.states(), PredictorStates::kReduced);
  const Flight flight = MakeFlight();
  const VectorX x = reduced.PredictorState(flight.x);
  EXPECT_LT((reduced.PlantState(x) - flight.x).lpNorm<Eigen::Infinity>(), 1e-13);
  const int nx = reduced.nx(), nu = model.nu();
  VectorX f_full(model.nx()), f(nx), f_ref(nx);
  full.Dynamics(0.0, flight.x, flight.u, f_full, nullptr, nullptr);
  MatrixX f_x(nx, nx), f_u(nx, nu), f_x_ref(nx, nx), f_u_ref(nx, nu);
  reduced.Dynamics(0.0, x, flight.u, f, &f_x, &f_u);
  VectorX expected(nx);
  expected << f_full.head(a0), f_full.tail(2 * n);
  EXPECT_LT((f - expected).lpNorm<Eigen::Infinity>(), 1e-12 * expected.lpNorm<Eigen::Infinity>());
  reduced.ReferenceDynamics(x, flight.u, f_ref, &f_x_ref, &f_u_ref);
  const MatrixX reference = StackJacobian(f_x_ref, f_u_ref);
  primer::testing::DerivativeCheckOptions tight;
  tight.relative_tolerance = 1e-9;
  tight.absolute_tolerance = 1e-9 * reference.lpNorm<Eigen::Infinity>();
  EXPECT_TRUE(primer::testing::MatricesMatch(StackJacobian(f_x, f_u), reference, tight));
  VectorX scale = VectorX::Ones(nx + nu);
  scale.segment(StateLayout::kPrimers, nu).setConstant(1e-3);
  scale.tail(nu).setConstant(1e-3);
  VectorX xu(nx + nu);
  xu << x, flight.u;
  auto rhs = [&](const VectorX& v) {
    const VectorX si = v.cwiseProduct(scale);
    VectorX out(nx);
    reduced.Dynamics(0.0, si.head(nx), si.tail(nu), out, nullptr, nullptr);
    return out;
  };
  primer::testing::DerivativeCheckOptions check;
  check.absolute_tolerance = 1e-5;
  EXPECT_TRUE(primer::testing::JacobianMatches(rhs, xu.cwiseQuotient(scale),
                                               StackJacobian(f_x, f_u) * scale.asDiagonal(),
                                               check));
  // The residual sees only attitude and rates: the same in both.
  VectorX r(full.nr()), r_reduced(reduced.nr());
  full.StageResidual(0.0, flight.x, flight.u, r, nullptr, nullptr);
  reduced.StageResidual(0.0, x, flight.u, r_reduced, nullptr, nullptr);
  EXPECT_EQ((r - r_reduced).lpNorm<Eigen::Infinity>(), 0.0);
  EXPECT_THROW(reduced.PlantState(flight.x), primer::Error);
}

// A predictor's Jacobian depends on its arguments alone, not on what it evaluated before: the
// reduced predictor keeps its plant Jacobian's structural zeros between passes instead of
// zeroing it (plant_predictor.cc), so a pass after others — one at another state with the
// primers at rest, a failed one (NaN everywhere), a reference pass — must equal a fresh
// predictor's, bit for bit.
TEST(PlantPredictor, JacobianDoesNotDependOnEarlierEvaluations) {
  const plant::PlantModel& model = Aerobat();
  const Flight flight = MakeFlight();
  for (const PredictorStates states : {PredictorStates::kFull, PredictorStates::kReduced}) {
    SCOPED_TRACE(std::string(ToString(states)));
    PlantPredictor fresh(model, plant::PlantOptions{}, PredictorCost{}, states);
    PlantPredictor used(model, plant::PlantOptions{}, PredictorCost{}, states);
    const int nx = fresh.nx(), nu = model.nu();
    const VectorX x = fresh.PredictorState(flight.x);
    VectorX f(nx), f_expected(nx);
    MatrixX f_x(nx, nx), f_u(nx, nu), f_x_expected(nx, nx), f_u_expected(nx, nu);
    fresh.Dynamics(0.0, x, flight.u, f_expected, &f_x_expected, &f_u_expected);
    ASSERT_TRUE(f_x_expected.allFinite());
    // Elsewhere: primers at rest (commands = lengths), other rates.
    VectorX x_rest = x, u_rest = flight.u;
    x_rest[StateLayout::kBodyRate + 1] += 1.5;
    for (int i = 0; i < nu; ++i) u_rest[i] = x_rest[StateLayout::kPrimers + i];
    used.Dynamics(0.0, x_rest, u_rest, f, &f_x, &f_u);
    ASSERT_TRUE(f_x.allFinite());
    // A failed pass: a primer 0.5 m long, where the linkage cannot close.
    VectorX x_broken = x;
    x_broken[StateLayout::kPrimers] = 0.5;
    used.Dynamics(0.0, x_broken, flight.u, f, &f_x, &f_u);
    EXPECT_FALSE(f.allFinite());
    for (int pass = 0; pass < 2; ++pass) {
      used.Dynamics(0.0, x, flight.u, f, &f_x, &f_u);
      EXPECT_EQ((f - f_expected).cwiseAbs().maxCoeff(), 0.0) << "pass " << pass;
      EXPECT_EQ((f_x - f_x_expected).cwiseAbs().maxCoeff(), 0.0) << "pass " << pass;
      EXPECT_EQ((f_u - f_u_expected).cwiseAbs().maxCoeff(), 0.0) << "pass " << pass;
      // Then a reference pass (which writes every entry) before the second structured one.
      used.ReferenceDynamics(x_rest, u_rest, f, &f_x, &f_u);
    }
  }
}

// ∂f/∂u alone (f_x null: one pass with Jets over the commands only) is the structured pass's
// ∂f/∂u, and f the same, in both state vectors; the f_u columns are checked against central
// differences by the tests above through the structured pass.
TEST(PlantPredictor, ControlJacobianAloneMatchesTheStructuredPass) {
  // Both are forward-mode derivatives of the same operations; only the lanes differ.
  constexpr double kTolerance = 1e-12;
  const plant::PlantModel& model = Aerobat();
  const Flight flight = MakeFlight();
  for (const PredictorStates states : {PredictorStates::kFull, PredictorStates::kReduced}) {
    SCOPED_TRACE(std::string(ToString(states)));
    PlantPredictor predictor(model, plant::PlantOptions{}, PredictorCost{}, states);
    const int nx = predictor.nx(), nu = model.nu();
    const VectorX x = predictor.PredictorState(flight.x);
    VectorX f(nx), f_alone(nx);
    MatrixX f_x(nx, nx), f_u(nx, nu), f_u_alone(nx, nu);
    predictor.Dynamics(0.0, x, flight.u, f, &f_x, &f_u);
    predictor.Dynamics(0.0, x, flight.u, f_alone, nullptr, &f_u_alone);
    EXPECT_LT((f_alone - f).lpNorm<Eigen::Infinity>(), kTolerance * f.lpNorm<Eigen::Infinity>());
    EXPECT_LT((f_u_alone - f_u).lpNorm<Eigen::Infinity>(),
              kTolerance * f_u.lpNorm<Eigen::Infinity>());
    EXPECT_GT(f_u.lpNorm<Eigen::Infinity>(), 0.0);
  }
}

TEST(PlantPredictor, ResidualJacobianMatchesFiniteDifferences) {
  const plant::PlantModel& model = Aerobat();
  PredictorCost cost;
  cost.attitude_weight = 2.0;
  cost.rate_weight = 0.3;
  cost.effort_weight = 1e4;
  PlantPredictor predictor(model, plant::PlantOptions{}, cost);
  const Flight flight = MakeFlight();
  const int nx = model.nx(), nu = model.nu(), nr = predictor.nr();
  VectorX xu(nx + nu);
  xu << flight.x, flight.u;
  VectorX r(nr);
  MatrixX r_x(nr, nx), r_u(nr, nu);
  predictor.StageResidual(0.0, flight.x, flight.u, r, &r_x, &r_u);
  MatrixX jacobian(nr, nx + nu);
  jacobian << r_x, r_u;
  auto residual = [&](const VectorX& v) {
    VectorX out(nr);
    predictor.StageResidual(0.0, v.head(nx), v.tail(nu), out, nullptr, nullptr);
    return out;
  };
  EXPECT_TRUE(primer::testing::JacobianMatches(residual, xu, jacobian));
  // At the identity attitude and zero rates with nominal primers the residual is zero.
  VectorX x = model.InitialState();
  x.segment(StateLayout::kAttitude, 4) << 1, 0, 0, 0;
  x.segment(StateLayout::kBodyRate, 3).setZero();
  predictor.StageResidual(0.0, x, model.NominalCommands(), r, nullptr, nullptr);
  EXPECT_LT(r.lpNorm<Eigen::Infinity>(), 1e-15);
}

// The defect Jacobian of a 5-node, 20 ms horizon over the plant matches central differences:
// the transcription and the predictor together give the MPC's exact linearization.
TEST(PlantPredictor, HorizonDefectJacobianMatchesFiniteDifferences) {
  const plant::PlantModel& model = Aerobat();
  PlantPredictor predictor(model, plant::PlantOptions{}, PredictorCost{});
  const Flight flight = MakeFlight();
  OcpConstraints c;
  c.duration = 0.02;
  c.x_initial = flight.x;
  CollocationOptions options;
  options.num_nodes = 3;
  options.cost_quadrature = CostQuadrature::kNodes;
  HermiteSimpsonTranscription t(&predictor, options, c);
  VectorX z(t.num_variables());
  for (int k = 0; k < 3; ++k) {
    z.segment(t.state_offset(k), model.nx()) = flight.x;
    z.segment(t.control_offset(k), model.nu()) = flight.u;
  }
  t.Evaluate(z, true);
  const VectorX node_scale = PrimerScale(model);
  VectorX scale(t.num_variables());
  for (int k = 0; k < 3; ++k) scale.segment(t.state_offset(k), node_scale.size()) = node_scale;
  const MatrixX analytic = t.constraint_jacobian().ToDense() * scale.asDiagonal();
  auto defects = [&](const VectorX& zz) {
    t.Evaluate(zz.cwiseProduct(scale), false);
    return VectorX(t.constraint_values());
  };
  // Defects are h·f-sized: the plant test's floor times the interval (1e-5 · 1e-2).
  primer::testing::DerivativeCheckOptions check;
  check.absolute_tolerance = 1e-7;
  EXPECT_TRUE(primer::testing::JacobianMatches(defects, z.cwiseQuotient(scale), analytic, check));
}

}  // namespace
}  // namespace primer::control
