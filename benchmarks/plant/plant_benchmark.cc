// The plant: 1 s of flight (10,000 RK4 steps, 16 strips, unsteady aero), one right-hand side,
// and one right-hand side with Jets (its Jacobian with respect to the state and inputs); the
// same second without aerodynamics, and (where MuJoCo is found) MuJoCo stepping the same five
// rigid parts, the peer the rigid-body share is measured against.

#include <cmath>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>
#include <ceres/jet.h>

#include "aero/aero_code.h"
#include "plant/plant_dynamics.h"
#include "plant/plant_io.h"
#include "plant/simulate.h"

#if PRIMER_HAVE_MUJOCO
#include <string>

#include <mujoco/mujoco.h>

#include "support/mujoco_aerobat.h"
#endif

namespace primer::plant {
namespace {

// Builds the Aerobat plant and a non-trivial flight state (after 25 ms of flapping, roll rate
// disturbed, primers moving toward asymmetric commands).
class PlantFixture : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State&) override {
    model_ = std::make_unique<PlantModel>(LoadPlant("aerobat"));
    ws_ = std::make_unique<PlantWorkspace>(*model_);
    x0_ = model_->InitialState();
    x0_[StateLayout::kBodyRate] = 2.0;
    u_ = model_->NominalCommands();
    PlantOptions options;
    for (int i = 0; i < 250; ++i) Step(*model_, options, u_, 1e-4, false, x0_, ws_.get());
    u_[0] += 5e-4;
    u_[model_->num_sites()] -= 5e-4;
  }
  void TearDown(const benchmark::State&) override {
    ws_.reset();
    model_.reset();
  }

 protected:
  std::unique_ptr<PlantModel> model_;
  std::unique_ptr<PlantWorkspace> ws_;
  VectorX x0_, u_;
};

BENCHMARK_DEFINE_F(PlantFixture, BM_PlantOneSecond)(benchmark::State& state) {
  PlantOptions options;
  VectorX x = x0_;
  const VectorX u_fixed = model_->NominalCommands();
  for (auto _ : state) {
    x = x0_;
    for (int i = 0; i < 10000; ++i) {
      // Commands held at nominal (primers settle) as in `primer simulate --controller none`.
      Step(*model_, options, u_fixed, 1e-4, false, x, ws_.get());
    }
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
  }
  state.counters["steps_per_s"] =
      benchmark::Counter(10000.0 * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}
BENCHMARK_REGISTER_F(PlantFixture, BM_PlantOneSecond)->Unit(benchmark::kMillisecond);

// The same second without aerodynamics (primers settling at nominal): the five rigid parts,
// the wings slaved to the linkage (one linkage solve per wing and right-hand side) and RK4,
// what MuJoCo is compared with below.
BENCHMARK_DEFINE_F(PlantFixture, BM_PlantOneSecondNoAero)(benchmark::State& state) {
  PlantOptions options;
  options.aerodynamics = false;
  VectorX x = x0_;
  const VectorX u_fixed = model_->NominalCommands();
  for (auto _ : state) {
    x = x0_;
    for (int i = 0; i < 10000; ++i) Step(*model_, options, u_fixed, 1e-4, false, x, ws_.get());
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK_REGISTER_F(PlantFixture, BM_PlantOneSecondNoAero)
    ->Name("PlantFixture/BM_PlantOneSecond/no_aero")
    ->Unit(benchmark::kMillisecond);

#if PRIMER_HAVE_MUJOCO
// MuJoCo (Todorov's recursive algorithms) stepping the plant's five rigid parts — a free body
// and four hinges, tests/support/mujoco_aerobat.h — for 1 s by RK4 at 1e-4 s, gravity on, no
// contacts or constraints, hinge torques applied as a 10 Hz flapping pattern. Its cost per step
// does not depend on the forcing. The plant does more per step (the linkage that drives the
// wings, the primers, the aerodynamics): the fair comparison is with the plant's rigid-body and
// integrator share (benchmarks/README.md).
void BM_MujocoOneSecond(benchmark::State& state) {
  const PlantModel model(LoadPlant("aerobat"));
  std::string error;
  const testing::MujocoModel m = testing::LoadAerobatMujoco(model, true, false, 1e-4, &error);
  if (m == nullptr) {
    state.SkipWithError(error.c_str());
    return;
  }
  const testing::MujocoData d(mj_makeData(m.get()));
  int dof[4];
  const char* joints[4] = {"shoulder_left", "elbow_left", "shoulder_right", "elbow_right"};
  for (int j = 0; j < 4; ++j) dof[j] = m->jnt_dofadr[mj_name2id(m.get(), mjOBJ_JOINT, joints[j])];
  for (auto _ : state) {
    mj_resetData(m.get(), d.get());
    for (int i = 0; i < 10000; ++i) {
      const double torque = (i / 500) % 2 == 0 ? 2e-3 : -2e-3;  // N·m, flips every 50 ms
      for (int j = 0; j < 4; ++j) d->qfrc_applied[dof[j]] = torque;
      mj_step(m.get(), d.get());
    }
    benchmark::DoNotOptimize(d->qpos);
    benchmark::ClobberMemory();
  }
  if (!std::isfinite(d->qpos[0])) state.SkipWithError("MuJoCo's state is not finite");
}
BENCHMARK(BM_MujocoOneSecond)->Unit(benchmark::kMillisecond);
#endif

// 1 s of flight with the primers moving, as a controller makes them: square-wave commands that
// flip every 5 ms between a quarter of each site's stroke above and below nominal, the two
// wings in opposite phase (a roll command). Every right-hand side then needs the linkage
// derivatives and the primer-curvature term.
// One second with square-wave primer commands every 5 ms, as a controller produces.
void FlyMovingSecond(const PlantModel& model, const VectorX& x0, PlantWorkspace* ws,
                     benchmark::State& state) {
  PlantOptions options;
  VectorX x = x0;
  const int ns = model.num_sites();
  const VectorX nominal = model.NominalCommands();
  VectorX u_high = nominal, u_low = nominal;
  for (int k = 0; k < ns; ++k) {
    const double quarter = 0.25 * (model.site_max(k) - model.site_min(k));
    u_high[k] += quarter;
    u_high[ns + k] -= quarter;
    u_low[k] -= quarter;
    u_low[ns + k] += quarter;
  }
  constexpr int kStepsPerFlip = 50;  // 5 ms at 1e-4 s
  for (auto _ : state) {
    x = x0;
    for (int i = 0; i < 10000; ++i) {
      const VectorX& u = (i / kStepsPerFlip) % 2 == 0 ? u_high : u_low;
      if (Step(model, options, u, 1e-4, false, x, ws) != Termination::kConverged) {
        state.SkipWithError("the flight failed");
        return;
      }
    }
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
  }
  state.counters["steps_per_s"] =
      benchmark::Counter(10000.0 * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate);
}

BENCHMARK_DEFINE_F(PlantFixture, BM_PlantOneSecondMoving)(benchmark::State& state) {
  FlyMovingSecond(*model_, x0_, ws_.get(), state);
}
BENCHMARK_REGISTER_F(PlantFixture, BM_PlantOneSecondMoving)
    ->Name("PlantFixture/BM_PlantOneSecond/primers_moving")
    ->Unit(benchmark::kMillisecond);

// The same moving second with the aerodynamic kernels in each instruction set side by side
// (aero/aero_code.h: 0 baseline, 1 AVX2, 2 AVX-512; a code this build or CPU lacks is
// skipped). The benchmarks above run the process's code (the best, or PRIMER_AERO_CODE).
BENCHMARK_DEFINE_F(PlantFixture, BM_PlantOneSecondMovingCode)(benchmark::State& state) {
  const aero::AeroCode code = static_cast<aero::AeroCode>(state.range(0));
  if (!aero::AeroCodeAvailable(code)) {
    state.SkipWithError("this build or CPU cannot run this code");
    return;
  }
  const aero::internal::AeroKernels* before =
      aero::internal::ExchangeActiveAeroKernels(&aero::internal::AeroKernelsFor(code));
  FlyMovingSecond(*model_, x0_, ws_.get(), state);
  aero::internal::ExchangeActiveAeroKernels(before);
  state.SetLabel(std::string(aero::ToString(code)));
}
BENCHMARK_REGISTER_F(PlantFixture, BM_PlantOneSecondMovingCode)
    ->Name("PlantFixture/BM_PlantOneSecond/primers_moving/code")
    ->ArgName("code")
    ->DenseRange(0, 2)
    ->Unit(benchmark::kMillisecond);

BENCHMARK_DEFINE_F(PlantFixture, BM_PlantRhs)(benchmark::State& state) {
  PlantOptions options;
  VectorX x_dot(model_->nx());
  for (auto _ : state) {
    EvaluateDynamics<double>(*model_, options, x0_, u_, false, &ws_->dynamics, x_dot);
    benchmark::DoNotOptimize(x_dot.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK_REGISTER_F(PlantFixture, BM_PlantRhs);

// Jets over the full state and input (nx + nu = 75): one evaluation gives the whole Jacobian.
using Jet75 = ceres::Jet<double, 75>;
BENCHMARK_DEFINE_F(PlantFixture, BM_PlantRhsJet)(benchmark::State& state) {
  PlantOptions options;
  const int nx = model_->nx(), nu = model_->nu();
  if (nx + nu != 75) {
    state.SkipWithError("nx + nu != 75");
    return;
  }
  VectorXT<Jet75> x(nx), u(nu), x_dot(nx);
  for (int i = 0; i < nx; ++i) x[i] = Jet75(x0_[i], i);
  for (int i = 0; i < nu; ++i) u[i] = Jet75(u_[i], nx + i);
  DynamicsWorkspace<Jet75> ws(*model_);
  for (auto _ : state) {
    EvaluateDynamics<Jet75>(*model_, options, x, u, false, &ws, x_dot);
    benchmark::DoNotOptimize(x_dot.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK_REGISTER_F(PlantFixture, BM_PlantRhsJet)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace primer::plant

BENCHMARK_MAIN();
