// The roll-rate PD baseline (moved with the controller from tests/plant/simulate_test.cc).

#include "control/roll_rate_pd.h"

#include <gtest/gtest.h>

#include "common/error.h"
#include "plant/plant_io.h"

namespace primer::control {
namespace {

using plant::StateLayout;

const plant::PlantModel& Model() {
  static const plant::PlantModel* model = new plant::PlantModel(plant::LoadPlant("aerobat"));
  return *model;
}

TEST(RollRatePd, ActsOnThePrimerDifference) {
  const plant::PlantModel& model = Model();
  RollRatePdOptions pd;
  pd.kp_m_per_radps = 1e-3;
  const plant::Controller controller = MakeRollRatePd(model, pd);
  VectorX x = model.InitialState();
  x[StateLayout::kBodyRate] = 2.0;
  VectorX u = model.NominalCommands();
  controller(0.0, x, u);
  EXPECT_NEAR(u[0] - u[model.num_sites()], -2e-3, 1e-15);
  EXPECT_NEAR(u[0] + u[model.num_sites()], 2.0 * model.site_nominal(0), 1e-15);
  pd.site = "L9";
  EXPECT_THROW(MakeRollRatePd(model, pd), Error);
}

}  // namespace
}  // namespace primer::control
