// The study path with the real NLopt driver (design::RunOptimizer) on an analytic objective:
// each algorithm family finds the known optimum through the runner and the record round trip,
// and a stochastic global run (GN_ISRES, seeded) interrupted and resumed on two jobs ends with
// the records of an uninterrupted one.

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "design/design.h"
#include "study/design_study.h"
#include "study/runner.h"

namespace primer::study {
namespace {
namespace fs = std::filesystem;

// f(x) = (x0 - 0.3)^2 + (x1 + 0.2)^2 + m_site on [-1, 1]^2, with the constraint x0 + x1 <= 0.5
// (inactive at the optimum (0.3, -0.2)). Site 1 has the lower floor: the best design is site 1
// at (0.3, -0.2) by construction.
constexpr double kFloor[] = {0.5, 0.1};

design::SearchBox Box() {
  design::SearchBox box;
  box.names = {"x0", "x1"};
  box.lower = Eigen::Vector2d(-1, -1);
  box.upper = Eigen::Vector2d(1, 1);
  box.start = Eigen::Vector2d(-0.7, 0.6);
  box.num_constraints = 1;
  box.objective_scale = 1.0;
  return box;
}

design::Evaluation Analytic(const design::Candidate& c) {
  design::Evaluation e;
  e.candidate = c;
  const double x0 = c.geometry[0], x1 = c.geometry[1];
  e.status = Termination::kConverged;
  e.objective = (x0 - 0.3) * (x0 - 0.3) + (x1 + 0.2) * (x1 + 0.2) + kFloor[c.sites[0]];
  e.constraints = {x0 + x1 - 0.5};
  e.feasible = e.constraints[0] <= 0;
  e.sites.resize(1);
  e.sites[0].name = c.sites[0] == 0 ? "a" : "b";
  return e;
}

struct Killed {};

TaskFunction MakeTask(const design::OptimizerOptions& options, std::atomic<int>* computed,
                      int stop_after) {
  return [=](const StudyTask& task, TaskContext* context) {
    const std::vector<int> sites = {task.description["site"].get<int>()};
    design::RunOptimizer(Box(), sites, options, task.description["start"].get<int>(),
                         [&](const design::Candidate& c, int index) {
                           if (stop_after >= 0 && computed->load() >= stop_after) throw Killed{};
                           const EvaluationRecord r = context->Evaluate(index, [&] {
                             ++*computed;
                             return EvaluationToRecord(Analytic(c), {sites[0] ? "b" : "a"});
                           });
                           return EvaluationFromRecord(r);
                         });
  };
}

std::vector<StudyTask> Tasks(int starts) {
  std::vector<StudyTask> tasks;
  for (int site = 0; site < 2; ++site) {
    for (int s = 0; s < starts; ++s) {
      StudyTask t;
      t.id = static_cast<int>(tasks.size());
      t.seed = 5;
      t.description = {{"site", site}, {"start", s}};
      tasks.push_back(t);
    }
  }
  return tasks;
}

class NloptStudyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "primer_nlopt_study_XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    scratch_ = pattern;
  }
  void TearDown() override { fs::remove_all(scratch_); }
  RunnerSummary Run(const std::string& name, const design::OptimizerOptions& o, int jobs,
                    OpenMode mode, int stop_after = -1) {
    ResultsStore store((scratch_ / name).string(), mode, {{"algorithm", name}});
    RunnerOptions options;
    options.jobs = jobs;
    options.top_k = 0;
    options.evaluations_per_task = o.max_evaluations;
    StudyRunner runner(&store, options);
    std::atomic<int> computed{0};
    return runner.Run(Tasks(o.starts), MakeTask(o, &computed, stop_after),
                      [](const EvaluationRecord&) { return EvaluationRecord{}; });
  }
  fs::path scratch_;
};

// The best feasible record of a run.
EvaluationRecord Best(const RunnerSummary& s) {
  const std::vector<EvaluationRecord> f = SelectFinalists(s.screening, 1);
  EXPECT_EQ(f.size(), 1u);
  return f.empty() ? EvaluationRecord{} : f[0];
}

TEST_F(NloptStudyTest, EachAlgorithmFamilyFindsTheKnownOptimum) {
  struct Case {
    design::Algorithm algorithm;
    int evaluations;
    double tolerance;  // on each coordinate: local methods converge, global ones sample
  };
  const std::vector<Case> cases = {
      {design::Algorithm::kLnCobyla, 80, 1e-3},
      {design::Algorithm::kLnBobyqa, 80, 1e-3},
      {design::Algorithm::kLdSlsqp, 80, 1e-3},
      {design::Algorithm::kLdMma, 150, 1e-2},
      {design::Algorithm::kGnIsres, 500, 0.1},
      {design::Algorithm::kGnDirectL, 300, 5e-2},
  };
  for (const Case& c : cases) {
    design::OptimizerOptions o;
    o.algorithm = c.algorithm;
    o.max_evaluations = c.evaluations;
    o.seed = 5;
    const std::string name(design::ToString(c.algorithm));
    const EvaluationRecord best = Best(Run(name, o, 2, OpenMode::kFresh));
    EXPECT_EQ(best.design["sites"][0], 1) << name;
    EXPECT_NEAR(best.design["geometry"][0].get<double>(), 0.3, c.tolerance) << name;
    EXPECT_NEAR(best.design["geometry"][1].get<double>(), -0.2, c.tolerance) << name;
  }
}

TEST_F(NloptStudyTest, SeededGlobalRunInterruptedAndResumedEqualsUninterrupted) {
  design::OptimizerOptions o;
  o.algorithm = design::Algorithm::kGnIsres;
  o.max_evaluations = 80;
  o.starts = 2;
  o.seed = 9;
  const RunnerSummary whole = Run("whole", o, 1, OpenMode::kFresh);
  EXPECT_THROW(Run("cut", o, 2, OpenMode::kFresh, 157), Killed);
  const RunnerSummary resumed = Run("cut", o, 2, OpenMode::kResume);
  EXPECT_EQ(resumed.screening, whole.screening);
  EXPECT_GT(resumed.num_served, 0);
  EXPECT_GT(resumed.num_computed, 0);
}

}  // namespace
}  // namespace primer::study
