// Design-study throughput: screening evaluations per second through the whole study path
// (runner, results store with an fsync per record, the design layer) at 1 and 2 jobs (the
// scaling efficiency is the ratio of the rates / jobs), and closed-loop validations per second.

#include <unistd.h>

#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

#include "study/design_study.h"
#include "study/results_store.h"
#include "study/runner.h"
#include "study/study_file.h"

namespace {

namespace fs = std::filesystem;
using namespace primer::study;

// 4 sites x 1 start x 20 evaluations, no validation.
constexpr const char* kScreeningStudy = R"(name: bench
plant: aerobat
design_space:
  geometry:
    - {name: L2b, lower: 3.0, upper: 5.5}
  candidate_sites: [L3b, L5a, L6, L5d]
optimizer: {algorithm: LN_COBYLA, max_evaluations: 20, starts: 1}
validation: {top_k: 0}
compare_with_paper: false
)";

// One site, one evaluation, one finalist: a 5-cycle roll-gimbal flight.
constexpr const char* kValidationStudy = R"(name: bench
plant: aerobat
design_space: {candidate_sites: [L6]}
optimizer: {algorithm: LN_COBYLA, max_evaluations: 1, starts: 1}
validation:
  top_k: 1
  require_attitude_settle: false
  scenarios: [{name: gimbal, stand: roll_gimbal, cycles: 5}]
compare_with_paper: false
)";

std::string Scratch() {
  std::string pattern = (fs::temp_directory_path() / "primer_bench_XXXXXX").string();
  if (::mkdtemp(pattern.data()) == nullptr) return {};
  return pattern;
}

int RunOnce(DesignStudy* study, int jobs, const std::string& dir) {
  ResultsStore store(dir, OpenMode::kFresh, StudyToJson(study->study().spec));
  RunnerOptions options;
  options.jobs = jobs;
  options.top_k = study->study().spec.validation.top_k;
  options.evaluations_per_task = study->study().spec.optimizer.max_evaluations;
  StudyRunner runner(&store, options);
  const RunnerSummary s =
      runner.Run(study->Tasks(), study->MakeTaskFunction(), study->MakeValidationFunction());
  return static_cast<int>(s.screening.size() + s.validations.size());
}

void BM_StudyScreening(benchmark::State& state) {
  DesignStudy study(ParseStudy(kScreeningStudy, "bench.yaml"));
  const std::string scratch = Scratch();
  int evaluations = 0, run = 0;
  for (auto _ : state) {
    const int n = RunOnce(&study, static_cast<int>(state.range(0)),
                          scratch + "/s" + std::to_string(run++));
    benchmark::DoNotOptimize(n);
    evaluations += n;
  }
  fs::remove_all(scratch);
  state.counters["evaluations_per_s"] =
      benchmark::Counter(evaluations, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StudyScreening)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StudyValidation(benchmark::State& state) {
  DesignStudy study(ParseStudy(kValidationStudy, "bench.yaml"));
  const std::string scratch = Scratch();
  int run = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(RunOnce(&study, 1, scratch + "/v" + std::to_string(run++)));
  }
  fs::remove_all(scratch);
  state.counters["validations_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StudyValidation)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
BENCHMARK_MAIN();
