// The design loop's unit costs. BM_DesignEvaluate: one DesignProblem::Evaluate (screening of the
// chosen sites at the candidate's geometry with the p0 ± s_k cycles, the constraints and the
// Pareto figures) for 1, 2 or 3 of the paper's sites per wing (Args), at 60 samples per cycle
// (the DesignOptions default). Counter: evaluations per second. BM_DesignEvaluateFailing: a
// candidate that cannot close (what a failing screening costs). BM_ValidateGimbal: one
// validation flight, 1 s (10 wingbeats) on the roll gimbal with the PD baseline and a 0.5 rad/s
// kick. Counter: validations per second.

#include <memory>
#include <vector>

#include <benchmark/benchmark.h>

#include "design/design.h"
#include "design/validation.h"
#include "plant/plant_io.h"

namespace primer::design {
namespace {

DesignSpace Space(int k) {
  DesignSpace s;
  s.geometry = {{"L2a", 33.0, 37.0}, {"L4", 34.0, 38.0}};
  s.candidate_sites = {"L3b", "L5a", "L5b"};
  s.sites_per_wing = k;
  return s;
}

void BM_DesignEvaluate(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  const DesignProblem problem(plant::LoadPlant("aerobat"), Space(k), DesignOptions{});
  std::vector<int> sites;
  for (int i = 0; i < k; ++i) sites.push_back(i);
  const Candidate c{{35.5, 36.5}, sites};
  for (auto _ : state) {
    Evaluation e = problem.Evaluate(c);
    benchmark::DoNotOptimize(e.objective);
    benchmark::ClobberMemory();
  }
  state.counters["evaluations_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DesignEvaluate)->ArgName("sites")->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMicrosecond);

void BM_DesignEvaluateFailing(benchmark::State& state) {
  const DesignProblem problem(plant::LoadPlant("aerobat"), Space(1), DesignOptions{});
  const Candidate c{{35.0, 20.0}, {1}};
  for (auto _ : state) {
    Evaluation e = problem.Evaluate(c);
    benchmark::DoNotOptimize(e.constraints.data());
    benchmark::ClobberMemory();
  }
  state.counters["evaluations_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DesignEvaluateFailing)->Unit(benchmark::kMicrosecond);

void BM_ValidateGimbal(benchmark::State& state) {
  const DesignProblem problem(plant::LoadPlant("aerobat"), Space(1), DesignOptions{});
  ValidationOptions o;
  o.scenarios = {{"roll_gimbal", ScenarioStand::kRollGimbal, false, 0.5, 0.0, 0.0, 10.0}};
  o.require_attitude_settle = false;
  const ControllerFactory pd = MakePdFactory();
  const Candidate c{{35.0, 36.0}, {1}};
  for (auto _ : state) {
    ValidationResult r = ValidateDesign(problem, c, o, pd);
    benchmark::DoNotOptimize(r.peak_primer_force_n);
  }
  state.counters["validations_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ValidateGimbal)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace primer::design

BENCHMARK_MAIN();
