// Kinematics engine benchmarks: one crank cycle of the Aerobat armwing, and one configuration.
#include <memory>

#include <benchmark/benchmark.h>

#include "linkage/gait.h"
#include "linkage/linkage.h"
#include "linkage/mechanism_io.h"

namespace primer::linkage {
namespace {

class AerobatFixture : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State&) override {
    linkage_ = std::make_unique<Linkage>(LoadMechanism("aerobat"));
    workspace_ = std::make_unique<LinkageWorkspace>(*linkage_);
    p_ = linkage_->nominal_parameters();
    p_[linkage_->ParameterIndex("L3b")] += 1e-3;  // off-nominal, as a primer would set it
  }
  void TearDown(const benchmark::State&) override {
    workspace_.reset();
    linkage_.reset();
  }

 protected:
  std::unique_ptr<Linkage> linkage_;
  std::unique_ptr<LinkageWorkspace> workspace_;
  VectorX p_;
  Gait gait_;
};

// DESIGN.md target: <= 100 us for 360 samples with positions, rates and all derivatives.
BENCHMARK_DEFINE_F(AerobatFixture, BM_GaitCycle)(benchmark::State& state) {
  GaitOptions options;
  options.num_samples = static_cast<int>(state.range(0));
  options.parameter_derivatives = state.range(1) != 0;
  for (auto _ : state) {
    GaitSummary summary = ComputeGait(*linkage_, p_, options, workspace_.get(), &gait_);
    benchmark::DoNotOptimize(summary);
    benchmark::DoNotOptimize(gait_.d_rate.data());
    benchmark::ClobberMemory();
  }
  state.counters["samples_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * options.num_samples, benchmark::Counter::kIsRate);
  state.counters["parameters"] = linkage_->num_parameters();
}
BENCHMARK_REGISTER_F(AerobatFixture, BM_GaitCycle)
    ->ArgNames({"samples", "derivatives"})
    ->Args({360, 1})
    ->Args({360, 0})
    ->Args({3600, 1})
    ->Unit(benchmark::kMicrosecond);

// One configuration (what the plant calls per right-hand side).
BENCHMARK_DEFINE_F(AerobatFixture, BM_LinkageSolve)(benchmark::State& state) {
  const bool derivatives = state.range(0) != 0;
  double phi = 0.3;
  for (auto _ : state) {
    phi += 1e-3;
    const Termination t = Solve(*linkage_, p_, phi, 62.8, 0.0, derivatives, workspace_.get());
    benchmark::DoNotOptimize(t);
    benchmark::ClobberMemory();
  }
}
BENCHMARK_REGISTER_F(AerobatFixture, BM_LinkageSolve)
    ->ArgNames({"derivatives"})
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kNanosecond);

// What a plant with moving primers needs per wing and right-hand side: a Solve with the
// derivatives of its 3 primer sites, then the second derivatives along ṗ (curvature 1: with
// their parameter gradients, as the Jet path needs; 2: values only; 3: the angles' values only,
// without the rates, all a double RHS reads).
BENCHMARK_DEFINE_F(AerobatFixture, BM_LinkagePrimerSites)(benchmark::State& state) {
  const int curvature = static_cast<int>(state.range(0));
  workspace_->SetDerivativeParameters({linkage_->ParameterIndex("L3b"),
                                       linkage_->ParameterIndex("L5a"),
                                       linkage_->ParameterIndex("L5b")});
  const VectorX pdot = VectorX::Constant(3, 0.1);
  double phi = 0.3;
  for (auto _ : state) {
    phi += 1e-3;
    Termination t = Solve(*linkage_, p_, phi, 1.0, 0.0, true, workspace_.get());
    if (curvature > 0) {
      t = SolveCurvature(*linkage_, pdot, workspace_.get(), curvature == 1, curvature < 3);
    }
    benchmark::DoNotOptimize(t);
    benchmark::ClobberMemory();
  }
}
BENCHMARK_REGISTER_F(AerobatFixture, BM_LinkagePrimerSites)
    ->ArgNames({"curvature"})
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Arg(3)
    ->Unit(benchmark::kNanosecond);

// What a plant's double right-hand side calls instead since SolveMotion (per wing, primers
// moving): positions and the total rates along the path of the crank and the 3 sites, with
// the site lengths changing from call to call as in a flight (the local points are evaluated
// again each time; BM_LinkagePrimerSites keeps them).
BENCHMARK_DEFINE_F(AerobatFixture, BM_LinkageMotion)(benchmark::State& state) {
  const std::vector<int> sites = {linkage_->ParameterIndex("L3b"), linkage_->ParameterIndex("L5a"),
                                  linkage_->ParameterIndex("L5b")};
  workspace_->SetDerivativeParameters(sites);
  VectorX pdot = VectorX::Constant(3, 0.015), pddot = VectorX::Constant(3, -1.5);
  VectorX p = p_;
  double phi = 0.3;
  for (auto _ : state) {
    phi += 1e-3;
    for (int s : sites) p[s] += 1e-9;
    const Termination t = SolveMotion(*linkage_, p, phi, 62.8, 0.0, pdot, pddot, workspace_.get());
    benchmark::DoNotOptimize(t);
    benchmark::ClobberMemory();
  }
}
BENCHMARK_REGISTER_F(AerobatFixture, BM_LinkageMotion)->Unit(benchmark::kNanosecond);

}  // namespace
}  // namespace primer::linkage

BENCHMARK_MAIN();
