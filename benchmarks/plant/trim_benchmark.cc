// Trim and Floquet of the Aerobat (issue 8): BM_TrimAerobat, one trim from the built-in
// guesses (coarse solve at 4e-4 s, Newton polish at 1e-4 s); BM_FloquetAerobat, the monodromy
// by Jets on the 49 reduced coordinates and its eigen-analysis; BM_PeriodMapAerobat, one
// period of RK4 (1000 steps, double), the unit both are made of. Counters: iterations, Jacobians,
// period maps.

#include <benchmark/benchmark.h>

#include "plant/plant_io.h"
#include "plant/trim.h"

namespace primer::plant {
namespace {

const PlantModel& Aerobat() {
  static const PlantModel* model = new PlantModel(LoadPlant("aerobat"));
  return *model;
}

const TrimSummary& Trimmed() {
  static const TrimSummary* trim = new TrimSummary(Trim(Aerobat(), PlantOptions(), TrimOptions()));
  return *trim;
}

void BM_TrimAerobat(benchmark::State& state) {
  TrimOptions options;
  options.floquet = false;
  TrimSummary s;
  for (auto _ : state) {
    s = Trim(Aerobat(), PlantOptions(), options);
    benchmark::DoNotOptimize(s.orbit_residual);
    benchmark::ClobberMemory();
  }
  state.counters["coarse_iterations"] = s.coarse_shooting.iterations;
  state.counters["coarse_jacobians"] = s.coarse_shooting.jacobian_evaluations;
  state.counters["fine_iterations"] = s.shooting.iterations;
  state.counters["fine_jacobians"] = s.shooting.jacobian_evaluations;
  state.counters["orbit_residual"] = s.orbit_residual;
  if (!s.IsUsable()) state.SkipWithError("the trim did not converge");
}
BENCHMARK(BM_TrimAerobat)->Unit(benchmark::kSecond)->Iterations(1);

void BM_FloquetAerobat(benchmark::State& state) {
  const TrimSummary& trim = Trimmed();
  if (!trim.IsUsable()) {
    state.SkipWithError("the trim did not converge");
    return;
  }
  const ReducedCoordinates rc(Aerobat());
  const MatrixX mirror = ReducedMirror(Aerobat());
  std::size_t modes = 0;
  for (auto _ : state) {
    const MatrixX m = Monodromy(Aerobat(), PlantOptions(), trim.initial_state);
    const std::vector<FloquetMode> f = AnalyzeFloquet(m, rc.names(), mirror);
    modes = f.size();
    benchmark::DoNotOptimize(f.data());
    benchmark::ClobberMemory();
  }
  state.counters["modes"] = static_cast<double>(modes);
  state.counters["jet_passes"] = (rc.size() + kTangentChunk - 1) / kTangentChunk;
}
BENCHMARK(BM_FloquetAerobat)->Unit(benchmark::kSecond)->Iterations(1);

void BM_PeriodMapAerobat(benchmark::State& state) {
  const VectorX x0 = Aerobat().InitialState();
  for (auto _ : state) {
    VectorX x = x0;
    benchmark::DoNotOptimize(PeriodMap(Aerobat(), PlantOptions(), &x));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PeriodMapAerobat)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace primer::plant

BENCHMARK_MAIN();
