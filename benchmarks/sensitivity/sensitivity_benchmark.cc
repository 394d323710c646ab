// Screening one candidate design through the optimizer's entry point ScreenDesign: gait
// sensitivity, wrench derivatives, primer load, closure margins, requirement, authority, stroke
// needed, F̂, work per correction, feasibility and the ranking, for the paper's three sites on
// one wing (Args({0, ...})) and for every mechanism parameter on one wing (Args({1, ...})). The
// second argument ("linear_range", the name the tracker's filter uses) switches the
// large-signal and linearity parts on (1: the two re-solved cycles at p0 ± s_k per site and an
// 11-point large-signal curve) or off (0), at the report's settings (120 samples, every figure).
// BM_ScreenDesignAtStroke: the p0 ± s_k cycles without the large-signal curve.
// BM_ScreenDesignOptimizer: the optimizer's settings; the DESIGN.md target (<= 1 ms for the
// three sites with the large-signal and linearity parts) applies to it.

#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "plant/plant_io.h"
#include "sensitivity/sensitivity.h"

namespace primer::sensitivity {
namespace {

class ScreenFixture : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State& state) override {
    plant_ = std::make_unique<plant::PlantModel>(plant::LoadPlant("aerobat"));
    model_ = std::make_unique<SensitivityModel>(*plant_);
    std::string list;
    for (const std::string& n : PaperSiteNames()) list += (list.empty() ? "" : ",") + n;
    sites_ = ParseSites(model_->linkage(), state.range(0) == 0 ? list : "all", {Side::kLeft});
    options_.at_stroke = state.range(1) != 0;
    options_.large_signal_points = state.range(1) != 0 ? 11 : 0;
    options_.keep_series = false;
    p_ = model_->linkage().nominal_parameters();
  }
  void TearDown(const benchmark::State&) override {
    model_.reset();
    plant_.reset();
  }

 protected:
  std::unique_ptr<plant::PlantModel> plant_;
  std::unique_ptr<SensitivityModel> model_;
  std::vector<PrimerSite> sites_;
  SensitivityOptions options_;
  VectorX p_;
};

BENCHMARK_DEFINE_F(ScreenFixture, BM_ScreenDesign)(benchmark::State& state) {
  for (auto _ : state) {
    const DesignFigures figures = ScreenDesign(*model_, p_, sites_, options_);
    benchmark::DoNotOptimize(figures.summary.termination);
    benchmark::DoNotOptimize(figures.sites.data());
    benchmark::ClobberMemory();
  }
  state.counters["sites"] = static_cast<double>(sites_.size());
  state.counters["samples"] = options_.num_samples;
}
BENCHMARK_REGISTER_F(ScreenFixture, BM_ScreenDesign)
    ->ArgNames({"all_sites", "linear_range"})
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({0, 1})
    ->Args({1, 1})
    ->Unit(benchmark::kMicrosecond);

BENCHMARK_DEFINE_F(ScreenFixture, BM_ScreenDesignAtStroke)(benchmark::State& state) {
  options_.at_stroke = true;
  options_.large_signal_points = 0;
  for (auto _ : state) {
    const DesignFigures figures = ScreenDesign(*model_, p_, sites_, options_);
    benchmark::DoNotOptimize(figures.sites.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK_REGISTER_F(ScreenFixture, BM_ScreenDesignAtStroke)
    ->ArgNames({"all_sites", "unused"})
    ->Args({0, 0})
    ->Unit(benchmark::kMicrosecond);

// The optimizer's settings (sensitivity_test "OptimizerSettings..." bounds their error against
// the defaults): 60 samples per cycle, 36 per cycle at p0 ± s_k, 20 per large-signal cycle.
// Second argument: 0 neither part, 1 the linearity part (the two cycles at p0 ± s_k per site:
// linearity, F̂ over the correction, feasibility), 2 that and a 5-point large-signal curve.
// Third: lean (1) — no verdict text, the curve at the range ends, p0 and p0 ± s_k (only the
// two ends re-solved, derivative-free, no F̂ there: large_signal_at_correction,
// large_signal_force off) — or the full figures (0: 5 even points, each re-solved with its
// load). The DESIGN.md target (<= 1 ms for the three sites with both parts) is parts:2/lean:1.
BENCHMARK_DEFINE_F(ScreenFixture, BM_ScreenDesignOptimizer)(benchmark::State& state) {
  options_ = SensitivityOptions::Optimizer();
  options_.at_stroke = state.range(1) >= 1;
  options_.large_signal_points = state.range(1) >= 2 ? 5 : 0;
  if (state.range(2) == 0) {  // the full figures at the same sample counts
    options_.large_signal_force = true;
    options_.verdicts = true;
    options_.large_signal_at_correction = false;
  }
  for (auto _ : state) {
    const DesignFigures figures = ScreenDesign(*model_, p_, sites_, options_);
    benchmark::DoNotOptimize(figures.sites.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK_REGISTER_F(ScreenFixture, BM_ScreenDesignOptimizer)
    ->ArgNames({"all_sites", "parts", "lean"})
    ->Args({0, 0, 1})
    ->Args({0, 1, 1})
    ->Args({0, 2, 1})
    ->Args({0, 2, 0})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace primer::sensitivity

BENCHMARK_MAIN();
