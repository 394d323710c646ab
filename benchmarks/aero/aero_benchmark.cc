// Aerodynamic forces and unsteady state derivative for all 16 strips (one plant RHS's aero).

#include <memory>
#include <random>

#include <benchmark/benchmark.h>
#include <ceres/jet.h>

#include "aero/aero_model.h"
#include "common/rng.h"

namespace primer::aero {
namespace {

// Builds the Aerobat aero model, its workspace and a non-trivial flight-like state.
template <typename T>
class AeroFixture : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State&) override {
    model_ = std::make_unique<AeroModel>(WingPlanform{}, AeroOptions{});
    workspace_ = std::make_unique<AeroWorkspace<T>>(*model_);
    auto rng = MakeRng();
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    const int n = model_->num_strips();
    v_S_ = Matrix3XT<T>(3, n);
    for (int j = 0; j < n; ++j) {
      v_S_(0, j) = T(2.5 + 1.5 * uniform(rng));
      v_S_(1, j) = T(0.5 * uniform(rng));
      v_S_(2, j) = T(2.0 * uniform(rng));
    }
    state_ = VectorXT<T>(model_->num_states());
    for (int i = 0; i < model_->num_states(); ++i) state_[i] = T(0.1 * uniform(rng));
  }
  void TearDown(const benchmark::State&) override {
    workspace_.reset();
    model_.reset();
  }

 protected:
  std::unique_ptr<AeroModel> model_;
  std::unique_ptr<AeroWorkspace<T>> workspace_;
  Matrix3XT<T> v_S_;
  VectorXT<T> state_;
};

BENCHMARK_TEMPLATE_DEFINE_F(AeroFixture, BM_AeroForces, double)(benchmark::State& state) {
  for (auto _ : state) {
    EvaluateAero<double>(*model_, v_S_, state_, workspace_.get());
    benchmark::DoNotOptimize(workspace_->force_S.data());
    benchmark::DoNotOptimize(workspace_->state_dot.data());
    benchmark::ClobberMemory();
  }
  state.counters["strips_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * model_->num_strips(), benchmark::Counter::kIsRate);
}
BENCHMARK_REGISTER_F(AeroFixture, BM_AeroForces);

// The same with first derivatives with respect to 8 variables (e.g. a collocation node's
// controls), as the controller will evaluate it.
using Jet8 = ceres::Jet<double, 8>;
BENCHMARK_TEMPLATE_DEFINE_F(AeroFixture, BM_AeroForcesJet8, Jet8)(benchmark::State& state) {
  for (auto _ : state) {
    EvaluateAero<Jet8>(*model_, v_S_, state_, workspace_.get());
    benchmark::DoNotOptimize(workspace_->force_S.data());
    benchmark::DoNotOptimize(workspace_->state_dot.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK_REGISTER_F(AeroFixture, BM_AeroForcesJet8);

}  // namespace
}  // namespace primer::aero

BENCHMARK_MAIN();
