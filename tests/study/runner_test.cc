#include "study/runner.h"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "common/error.h"

namespace primer::study {
namespace {
namespace fs = std::filesystem;

// A synthetic study whose answer is known by construction: three "sites", each with a
// quadratic objective f_s(x) = a_s (x - c_s)^2 + m_s, minimized by a small deterministic
// gradient descent from a task-dependent start. Site 2 has the lowest minimum (m = 0.5);
// x outside [-3, 3] "cannot be built" and is recorded as a failure with a reason.
constexpr double kA[] = {1.0, 2.0, 0.5};
constexpr double kC[] = {1.0, -0.5, 2.0};
constexpr double kM[] = {2.0, 1.0, 0.5};
constexpr int kEvaluations = 8;

std::vector<StudyTask> MakeTasks() {
  std::vector<StudyTask> tasks;
  for (int site = 0; site < 3; ++site) {
    for (int start = 0; start < 2; ++start) {
      StudyTask t;
      t.id = static_cast<int>(tasks.size());
      t.seed = 1000 + t.id;
      t.description = {{"site", site}, {"start", start}};
      tasks.push_back(t);
    }
  }
  return tasks;
}

EvaluationRecord Evaluate(int site, double x) {
  EvaluationRecord r;
  r.design = {{"site", site}, {"x", x}};
  if (std::abs(x) > 3) {
    r.status = "no_assembly";
    r.reason = "x = " + std::to_string(x) + " is outside [-3, 3]";
    r.result = {{"feasible", false}};
    return r;
  }
  r.status = "ok";
  r.result = {{"objective", kA[site] * (x - kC[site]) * (x - kC[site]) + kM[site]},
              {"gradient", 2 * kA[site] * (x - kC[site])},
              {"feasible", true}};
  return r;
}

// The "optimizer": its next step depends on what Evaluate returned, as NLopt's does. Start 1
// of every site begins outside the buildable range, so its first evaluation fails.
// `stop_after` (if >= 0) makes the task throw once that many evaluations were computed, so
// the run stops before its validations, as a killed process would.
struct Killed {};
TaskFunction MakeTaskFunction(std::atomic<int>* computed, int stop_after = -1) {
  return [=](const StudyTask& task, TaskContext* context) {
    const int site = task.description["site"];
    double x = task.description["start"] == 0 ? -1.0 : 3.5;
    for (int i = 0; i < kEvaluations; ++i) {
      if (stop_after >= 0 && computed->load() >= stop_after) throw Killed{};
      const EvaluationRecord r = context->Evaluate(i, [&] {
        ++*computed;
        return Evaluate(site, x);
      });
      x = r.status == "ok" ? x - 0.3 * r.result["gradient"].get<double>() : 2.5;
    }
  };
}

EvaluationRecord Validate(const EvaluationRecord& finalist) {
  EvaluationRecord r;
  r.status = "ok";
  // Site 2's best design "fails in closed loop" only if it is not close to the optimum; by
  // construction it is close, so it passes.
  const double x = finalist.design["x"];
  r.result = {{"passed", std::abs(x - kC[finalist.design["site"].get<int>()]) < 0.5},
              {"settle_cycles", 3}};
  r.timing = {{"wall_s", 0.001}};
  return r;
}

class StudyRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "primer_runner_XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    scratch_ = pattern;
  }
  void TearDown() override { fs::remove_all(scratch_); }

  RunnerSummary RunInto(const std::string& name, int jobs, OpenMode mode, int stop_after = -1) {
    ResultsStore store((scratch_ / name).string(), mode, fingerprint_);
    RunnerOptions options;
    options.jobs = jobs;
    options.top_k = 2;
    options.evaluations_per_task = kEvaluations;
    StudyRunner runner(&store, options);
    std::atomic<int> computed{0};
    return runner.Run(MakeTasks(), MakeTaskFunction(&computed, stop_after), &Validate);
  }
  fs::path scratch_;
  nlohmann::json fingerprint_ = {{"study", "synthetic"}};
};

TEST_F(StudyRunnerTest, FindsTheSiteThatIsBestByConstructionAndRecordsFailures) {
  const RunnerSummary s = RunInto("a", 1, OpenMode::kFresh);
  ASSERT_EQ(s.screening.size(), 6u * kEvaluations);
  for (std::size_t i = 1; i < s.screening.size(); ++i) {
    EXPECT_LT(std::make_pair(s.screening[i - 1].task, s.screening[i - 1].index),
              std::make_pair(s.screening[i].task, s.screening[i].index));
  }
  EXPECT_EQ(s.num_failed, 3);  // the first evaluation of each site's second start
  for (const EvaluationRecord& r : s.screening) {
    if (r.status != "ok") {
      EXPECT_NE(r.reason.find("outside"), std::string::npos);
    }
  }
  ASSERT_EQ(s.validations.size(), 2u);
  ASSERT_GE(s.best, 0);
  EXPECT_EQ(s.validations[s.best].design["site"], 2);
  EXPECT_NEAR(s.validations[s.best].design["x"].get<double>(), kC[2], 0.3);
  // Finalists are distinct designs.
  EXPECT_NE(s.validations[0].design, s.validations[1].design);
  EXPECT_EQ(ReadLog((scratch_ / "a").string()).size(), 6u * kEvaluations + 2u);
}

TEST_F(StudyRunnerTest, TwoJobsGiveTheSameRecordsAsOne) {
  const RunnerSummary one = RunInto("one", 1, OpenMode::kFresh);
  const RunnerSummary two = RunInto("two", 2, OpenMode::kFresh);
  EXPECT_EQ(one.screening, two.screening);
  EXPECT_EQ(one.validations, two.validations);
  EXPECT_EQ(one.best, two.best);
}

TEST_F(StudyRunnerTest, InterruptedThenResumedEqualsUninterrupted) {
  const RunnerSummary whole = RunInto("whole", 1, OpenMode::kFresh);
  for (int stop_after : {0, 1, 13, 47}) {
    const std::string name = "cut" + std::to_string(stop_after);
    EXPECT_THROW(RunInto(name, 2, OpenMode::kFresh, stop_after), Killed);
    const RunnerSummary resumed = RunInto(name, 2, OpenMode::kResume);
    EXPECT_EQ(resumed.screening, whole.screening) << "stopped after " << stop_after;
    EXPECT_EQ(resumed.validations, whole.validations) << "stopped after " << stop_after;
    EXPECT_EQ(resumed.best, whole.best);
    EXPECT_EQ(resumed.num_served + resumed.num_computed,
              static_cast<int>(whole.screening.size() + whole.validations.size()))
        << "stopped after " << stop_after << ": an evaluation was repeated or lost";
  }
  // Resuming a finished study computes nothing.
  const RunnerSummary again = RunInto("whole", 1, OpenMode::kResume);
  EXPECT_EQ(again.num_computed, 0);
  EXPECT_EQ(again.screening, whole.screening);
}

TEST(SelectFinalists, OrdersByObjectiveThenKeyAndSkipsInfeasibleAndDuplicates) {
  std::vector<EvaluationRecord> records(4);
  for (int i = 0; i < 4; ++i) {
    records[i].task = 0;
    records[i].index = i;
    records[i].status = "ok";
    records[i].design = {{"x", i}};
    records[i].result = {{"objective", 1.0}, {"feasible", true}};
  }
  records[0].result["feasible"] = false;
  records[2].design = records[1].design;  // the same design again
  records[3].result["objective"] = 0.5;
  const std::vector<EvaluationRecord> f = SelectFinalists(records, 3);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].index, 3);
  EXPECT_EQ(f[1].index, 1);
}

TEST(RunnerOptions, IsValidNamesTheField) {
  RunnerOptions o;
  o.jobs = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("jobs = 0"), std::string::npos);
}

}  // namespace
}  // namespace primer::study
