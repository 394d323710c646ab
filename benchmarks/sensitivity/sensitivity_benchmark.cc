// Screening one candidate design: every score (gait sensitivity, wrench derivatives, primer
// load, power, both scores and the ranking) for the paper's three sites on one wing
// (Args({0, ...})) and for every mechanism parameter on one wing (Args({1, ...})); the second
// argument switches the linear-range search on (1) or off (0). DESIGN.md target: <= 1 ms for
// the three sites; <= 10 ms for all sites.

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
    options_.linear_range = state.range(1) != 0;
    options_.keep_series = false;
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
};

BENCHMARK_DEFINE_F(ScreenFixture, BM_ScreenDesign)(benchmark::State& state) {
  SensitivityResult result;
  for (auto _ : state) {
    const SensitivitySummary summary = ScreenSites(*model_, sites_, options_, &result);
    benchmark::DoNotOptimize(summary.termination);
    benchmark::DoNotOptimize(result.sites.data());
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

}  // namespace
}  // namespace primer::sensitivity

BENCHMARK_MAIN();
