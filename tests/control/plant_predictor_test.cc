#include "control/plant_predictor.h"

#include <cmath>

#include <gtest/gtest.h>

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
