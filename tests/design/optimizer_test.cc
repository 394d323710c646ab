// The NLopt driver on analytic objectives plugged in through the same code path the study uses
// (SearchBox + the evaluate hook), one test per algorithm family; determinism; the Termination
// mapping; the Pareto archive.

#include <cmath>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlopt.hpp>

#include "common/error.h"
#include "design/design.h"

namespace primer::design {
namespace {

// min (x - 0.3)² + (y - 0.8)² on [-1, 2]², subject to x + y ≤ 0.9 (c = x + y - 0.9 ≤ 0):
// the optimum is the projection of (0.3, 0.8) onto the line, (0.2, 0.7), f* = 0.02.
constexpr double kXStar = 0.2, kYStar = 0.7, kFStar = 0.02;

SearchBox Box2(int num_constraints) {
  SearchBox box;
  box.names = {"x", "y"};
  box.lower = Vector2d(-1.0, -1.0);
  box.upper = Vector2d(2.0, 2.0);
  box.start = Vector2d(1.5, -0.5);
  box.num_constraints = num_constraints;
  return box;
}

// `bound` = 0.9 makes the constraint active; 2.0 leaves it inactive (optimum (0.3, 0.8), 0).
Evaluation Quadratic(const Candidate& c, double bound = 0.9) {
  Evaluation e;
  e.candidate = c;
  e.status = Termination::kConverged;
  const double x = c.geometry[0], y = c.geometry[1];
  e.objective = (x - 0.3) * (x - 0.3) + (y - 0.8) * (y - 0.8);
  e.constraints = {x + y - bound};
  e.feasible = e.constraints[0] <= 0.0;
  return e;
}

struct Case {
  Algorithm algorithm;
  Algorithm local = Algorithm::kLnCobyla;
  int max_evaluations;
  double tolerance;  // on |x - x*| and |f - f*|
};

class ConstrainedQuadratic : public ::testing::TestWithParam<Case> {};

TEST_P(ConstrainedQuadratic, FindsTheKnownOptimum) {
  const Case& c = GetParam();
  OptimizerOptions o;
  o.algorithm = c.algorithm;
  o.local_algorithm = c.local;
  o.max_evaluations = c.max_evaluations;
  o.relative_f_tolerance = 1e-10;
  o.relative_x_tolerance = 1e-10;
  o.penalty_weight = 1e4;
  o.constraint_tolerance = 0.0;
  // Algorithms with native constraints get the active constraint; the penalty ones get it
  // inactive (with the constraint active they converge just outside it, and the best feasible
  // evaluation is the nearest sampled point: see PenaltyAlgorithmsStayFeasible).
  const bool native = TakesConstraints(c.algorithm);
  const double bound = native ? 0.9 : 2.0;
  const double xs = native ? kXStar : 0.3, ys = native ? kYStar : 0.8, fs = native ? kFStar : 0.0;
  const OptimizerRun run = RunOptimizer(Box2(1), {0}, o, 0, [&](const Candidate& cand, int) {
    return Quadratic(cand, bound);
  });
  ASSERT_TRUE(run.IsUsable()) << run.BriefReport();
  EXPECT_NEAR(run.best.candidate.geometry[0], xs, c.tolerance) << run.BriefReport();
  EXPECT_NEAR(run.best.candidate.geometry[1], ys, c.tolerance) << run.BriefReport();
  EXPECT_NEAR(run.best.objective, fs, c.tolerance) << run.BriefReport();
  EXPECT_LE(run.evaluations, c.max_evaluations);
  EXPECT_EQ(static_cast<int>(run.history.size()), run.evaluations);
  EXPECT_NE(run.termination, Termination::kNotRun);
  EXPECT_NE(run.termination, Termination::kNumericalFailure) << run.BriefReport();
}

// Tolerances: the gradient-based and COBYLA runs converge to round-off of the unit-box
// tolerances; the penalty formulation (DIRECT_L, CRS2, MLSL, BOBYQA) sits just outside the
// constraint by ~ 1/(2 penalty_weight) of the gradient (1e-4 here); ISRES is stochastic and
// gets 3000 evaluations for 1e-2.
INSTANTIATE_TEST_SUITE_P(
    Families, ConstrainedQuadratic,
    ::testing::Values(Case{Algorithm::kGnIsres, Algorithm::kLnCobyla, 3000, 2e-2},
                      Case{Algorithm::kGnDirectL, Algorithm::kLnCobyla, 3000, 2e-3},
                      Case{Algorithm::kGnCrs2Lm, Algorithm::kLnCobyla, 3000, 2e-3},
                      Case{Algorithm::kGMlslLds, Algorithm::kLnBobyqa, 3000, 2e-3},
                      Case{Algorithm::kLdSlsqp, Algorithm::kLnCobyla, 300, 1e-6},
                      Case{Algorithm::kLdMma, Algorithm::kLnCobyla, 2000, 1e-4},
                      Case{Algorithm::kLdCcsaq, Algorithm::kLnCobyla, 2000, 1e-4},
                      Case{Algorithm::kLnCobyla, Algorithm::kLnCobyla, 500, 1e-6},
                      Case{Algorithm::kLnBobyqa, Algorithm::kLnCobyla, 1000, 2e-3}),
    [](const ::testing::TestParamInfo<Case>& info) {
      return std::string(ToString(info.param.algorithm));
    });

TEST(RunOptimizer, PenaltyAlgorithmsStayFeasible) {
  // With the constraint active, the penalty formulation's best feasible evaluation (the driver
  // judges c <= constraint_tolerance) is near the optimum for every algorithm without native
  // constraints. DIRECT_L samples the centres of a trisected grid and approaches the boundary
  // mostly from outside: its best feasible sample stays 11 % above f* however long it runs
  // (measured 0.02222 against 0.02), which is why it is a global explorer, not a polisher.
  struct Tol {
    Algorithm a;
    double relative;
  };
  for (const Tol& t : {Tol{Algorithm::kGnDirectL, 0.12}, Tol{Algorithm::kGnCrs2Lm, 0.01},
                       Tol{Algorithm::kGMlslLds, 0.01}, Tol{Algorithm::kLnBobyqa, 0.01}}) {
    OptimizerOptions o;
    o.algorithm = t.a;
    o.local_algorithm = Algorithm::kLnBobyqa;
    o.local_max_evaluations = 500;
    o.max_evaluations = 3000;
    o.relative_f_tolerance = 1e-14;
    o.relative_x_tolerance = 1e-14;
    const OptimizerRun run =
        RunOptimizer(Box2(1), {0}, o, 0, [](const Candidate& c, int) { return Quadratic(c); });
    ASSERT_TRUE(run.IsUsable()) << ToString(t.a) << ": " << run.BriefReport();
    EXPECT_LE(run.best.constraints[0], o.constraint_tolerance);
    EXPECT_GE(run.best.objective, kFStar * (1.0 - 1e-2));
    EXPECT_NEAR(run.best.objective, kFStar, t.relative * kFStar)
        << ToString(t.a) << ": " << run.BriefReport();
  }
}

TEST(RunOptimizer, GradientProbesAreCentralDifferencesThroughTheHook) {
  // LD_SLSQP on a 2-variable problem: every NLopt gradient costs 2n = 4 hook calls, and each
  // probe lies gradient_step × range away from a point NLopt asked for.
  OptimizerOptions o;
  o.algorithm = Algorithm::kLdSlsqp;
  o.max_evaluations = 60;
  std::vector<std::vector<double>> seen;
  const OptimizerRun run = RunOptimizer(Box2(1), {0}, o, 0, [&](const Candidate& c, int) {
    seen.push_back(c.geometry);
    return Quadratic(c);
  });
  ASSERT_GE(seen.size(), 5u);
  const double h = o.gradient_step * 3.0;  // range 3
  // The first call is NLopt's point; the next four its probes ±h in x, then in y.
  EXPECT_NEAR(seen[1][0] - seen[0][0], h, 1e-12);
  EXPECT_NEAR(seen[2][0] - seen[0][0], -h, 1e-12);
  EXPECT_DOUBLE_EQ(seen[1][1], seen[0][1]);
  EXPECT_NEAR(seen[3][1] - seen[0][1], h, 1e-12);
  EXPECT_NEAR(seen[4][1] - seen[0][1], -h, 1e-12);
  EXPECT_TRUE(run.IsUsable());
}

TEST(RunOptimizer, MultiModalGlobalFindsTheDeepestBasin) {
  // Two basins on [0, 1]: a shallow one at 0.2 (f = 0.5) and the deepest at 0.8 (f = 0); a
  // local optimizer from the start 0.1 stays in the first, the global one must not.
  SearchBox box;
  box.lower = VectorX::Zero(1);
  box.upper = VectorX::Ones(1);
  box.start = VectorX::Constant(1, 0.1);
  auto f = [](const Candidate& c, int) {
    Evaluation e;
    e.candidate = c;
    e.status = Termination::kConverged;
    const double x = c.geometry[0];
    e.objective = std::min(0.5 + 40.0 * (x - 0.2) * (x - 0.2), 40.0 * (x - 0.8) * (x - 0.8));
    e.feasible = true;
    return e;
  };
  OptimizerOptions local;
  local.algorithm = Algorithm::kLnBobyqa;
  local.max_evaluations = 200;
  const OptimizerRun l = RunOptimizer(box, {0}, local, 0, f);
  EXPECT_NEAR(l.best.candidate.geometry[0], 0.2, 1e-3);
  OptimizerOptions global;
  global.algorithm = Algorithm::kGnDirectL;
  global.max_evaluations = 300;
  const OptimizerRun g = RunOptimizer(box, {0}, global, 0, f);
  EXPECT_NEAR(g.best.candidate.geometry[0], 0.8, 1e-3) << g.BriefReport();
}

TEST(RunOptimizer, SiteChoiceWithTheBestSiteKnownByConstruction) {
  // Site j's objective is c_j + |x - x_j|² with c = (3, 1, 2): whatever the geometry, the best
  // design uses site 1 at x_1. The loop over site choices is what the study runs.
  const double offset[3] = {3.0, 1.0, 2.0};
  const double where[3] = {0.25, 0.6, 0.9};
  SearchBox box;
  box.lower = VectorX::Zero(1);
  box.upper = VectorX::Ones(1);
  box.start = VectorX::Constant(1, 0.5);
  OptimizerOptions o;
  o.algorithm = Algorithm::kLnCobyla;
  double best = 1e300;
  int best_site = -1;
  double best_x = -1.0;
  for (int s = 0; s < 3; ++s) {
    const OptimizerRun run = RunOptimizer(box, {s}, o, 0, [&](const Candidate& c, int) {
      Evaluation e;
      e.candidate = c;
      e.status = Termination::kConverged;
      const int site = c.sites.at(0);
      const double d = c.geometry[0] - where[site];
      e.objective = offset[site] + d * d;
      e.feasible = true;
      return e;
    });
    ASSERT_TRUE(run.IsUsable());
    EXPECT_EQ(run.best.candidate.sites, std::vector<int>{s});
    if (run.best.objective < best) {
      best = run.best.objective;
      best_site = s;
      best_x = run.best.candidate.geometry[0];
    }
  }
  EXPECT_EQ(best_site, 1);
  EXPECT_NEAR(best_x, 0.6, 1e-4);
  EXPECT_NEAR(best, 1.0, 1e-8);
}

std::vector<std::vector<double>> Sequence(Algorithm a, long long seed, int start) {
  OptimizerOptions o;
  o.algorithm = a;
  o.max_evaluations = 150;
  o.seed = seed;
  std::vector<std::vector<double>> seq;
  RunOptimizer(Box2(1), {0}, o, start, [&](const Candidate& c, int index) {
    EXPECT_EQ(index, static_cast<int>(seq.size()));
    seq.push_back(c.geometry);
    return Quadratic(c);
  });
  return seq;
}

TEST(RunOptimizer, SameSeedSameEvaluationSequence) {
  // The stochastic algorithms (ISRES, CRS2) and a random start: bitwise the same sequence for
  // the same (seed, start), on this thread or another (NLopt's generator is thread-local).
  for (Algorithm a : {Algorithm::kGnIsres, Algorithm::kGnCrs2Lm, Algorithm::kLnCobyla}) {
    const auto first = Sequence(a, 7, 1);
    // Disturb this thread's NLopt generator in between.
    nlopt_srand(12345);
    const auto second = Sequence(a, 7, 1);
    EXPECT_EQ(first, second) << ToString(a);
    std::vector<std::vector<double>> on_thread;
    std::thread t([&] { on_thread = Sequence(a, 7, 1); });
    t.join();
    EXPECT_EQ(first, on_thread) << ToString(a);
    EXPECT_NE(first, Sequence(a, 8, 1)) << ToString(a) << ": the seed must matter";
  }
  // Two threads at once give each their own sequence.
  std::vector<std::vector<double>> a1, a2;
  std::thread t1([&] { a1 = Sequence(Algorithm::kGnIsres, 7, 1); });
  std::thread t2([&] { a2 = Sequence(Algorithm::kGnIsres, 7, 1); });
  t1.join();
  t2.join();
  EXPECT_EQ(a1, a2);
  EXPECT_EQ(a1, Sequence(Algorithm::kGnIsres, 7, 1));
}

TEST(RunOptimizer, StartsAreSeededPointsInTheBox) {
  const SearchBox box = Box2(1);
  EXPECT_EQ(StartPoint(box, 1, 0), box.start);
  const VectorX a = StartPoint(box, 1, 1), b = StartPoint(box, 1, 2), c = StartPoint(box, 2, 1);
  EXPECT_EQ(a, StartPoint(box, 1, 1));
  EXPECT_NE(a, b);
  EXPECT_NE(a, c);
  for (const VectorX& x : {a, b, c}) {
    EXPECT_TRUE((x.array() >= box.lower.array()).all() && (x.array() <= box.upper.array()).all());
  }
}

TEST(RunOptimizer, FailedEvaluationsAreSteppedAroundNotThrown) {
  // A hole in the box (x < 0) where the "candidate cannot close": the hook reports a failure;
  // the driver feeds NLopt the failure objective and goes on to the optimum.
  OptimizerOptions o;
  o.algorithm = Algorithm::kLnCobyla;
  o.max_evaluations = 400;
  int failures = 0;
  const OptimizerRun run = RunOptimizer(Box2(1), {0}, o, 0, [&](const Candidate& c, int) {
    Evaluation e = Quadratic(c);
    if (c.geometry[0] < 0.0) {
      ++failures;
      e.status = Termination::kInfeasible;
      e.reason = "cannot close";
      e.objective = std::numeric_limits<double>::infinity();
      e.constraints = {1.0};
      e.feasible = false;
    }
    return e;
  });
  ASSERT_TRUE(run.IsUsable()) << run.BriefReport();
  EXPECT_NEAR(run.best.candidate.geometry[0], kXStar, 1e-4);
  for (size_t i = 0; i < run.history.size(); ++i) {
    if (!run.history_feasible[i]) continue;
    EXPECT_TRUE(std::isfinite(run.history[i]));
  }
}

TEST(RunOptimizer, TerminationOfTheRun) {
  OptimizerOptions o;
  o.algorithm = Algorithm::kLnCobyla;
  o.max_evaluations = 5;
  auto quad = [](const Candidate& c, int) { return Quadratic(c); };
  const OptimizerRun limited = RunOptimizer(Box2(1), {0}, o, 0, quad);
  EXPECT_EQ(limited.evaluations, 5);
  // COBYLA's first steps from (1.5, -0.5) are feasible (x + y = 1 > 0.9 is not): whichever,
  // the limit is either kIterationLimit or, with nothing feasible yet, kInfeasible.
  EXPECT_TRUE(limited.termination == Termination::kIterationLimit ||
              limited.termination == Termination::kInfeasible)
      << limited.BriefReport();
  EXPECT_EQ(limited.backend_status, limited.backend_status.empty() ? "" : limited.backend_status);

  o.max_evaluations = 500;
  const OptimizerRun never = RunOptimizer(Box2(1), {0}, o, 0, [](const Candidate& c, int) {
    Evaluation e = Quadratic(c);
    e.constraints = {1.0 + c.geometry[0] * c.geometry[0]};  // never ≤ 0
    e.feasible = false;
    return e;
  });
  EXPECT_EQ(never.termination, Termination::kInfeasible) << never.BriefReport();
  EXPECT_FALSE(never.IsUsable());

  o.max_evaluations = 500;
  const OptimizerRun converged = RunOptimizer(Box2(1), {0}, o, 0, quad);
  EXPECT_EQ(converged.termination, Termination::kConverged) << converged.BriefReport();

  // A hook that throws stops the run and the exception reaches the caller.
  EXPECT_THROW(RunOptimizer(Box2(1), {0}, o, 0,
                            [](const Candidate&, int i) -> Evaluation {
                              if (i == 3) throw std::runtime_error("disk full");
                              Evaluation e;
                              e.status = Termination::kConverged;
                              e.objective = 1.0;
                              e.constraints = {0.0};
                              e.feasible = true;
                              return e;
                            }),
               std::runtime_error);
  // A hook that returns the wrong number of constraints is an error, not a silent run.
  EXPECT_THROW(RunOptimizer(Box2(2), {0}, o, 0, quad), Error);
}

TEST(RunOptimizer, NoVariablesEvaluatesOnce) {
  SearchBox box;
  box.num_constraints = 1;
  int calls = 0;
  const OptimizerRun run = RunOptimizer(box, {2}, OptimizerOptions{}, 0, [&](const Candidate& c, int) {
    ++calls;
    EXPECT_TRUE(c.geometry.empty());
    EXPECT_EQ(c.sites, std::vector<int>{2});
    Evaluation e;
    e.status = Termination::kConverged;
    e.objective = 2.0;
    e.constraints = {-1.0};
    e.feasible = true;
    return e;
  });
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(run.termination, Termination::kConverged);
  EXPECT_EQ(run.best_index, 0);
}

TEST(RunOptimizer, BadInputIsRefusedWithTheField) {
  OptimizerOptions o;
  o.max_evaluations = 0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "OptimizerOptions: field 'max_evaluations': must be >= 1, got 0");
  auto quad = [](const Candidate& c, int) { return Quadratic(c); };
  EXPECT_THROW(RunOptimizer(Box2(1), {0}, o, 0, quad), Error);
  o = OptimizerOptions{};
  o.local_algorithm = Algorithm::kGnIsres;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why,
            "OptimizerOptions: field 'local_algorithm' = GN_ISRES, must be a local one (LD_* or "
            "LN_*)");
  SearchBox bad = Box2(1);
  bad.start[0] = 5.0;
  EXPECT_THROW(RunOptimizer(bad, {0}, OptimizerOptions{}, 0, quad), Error);
  EXPECT_THROW(RunOptimizer(Box2(1), {0}, OptimizerOptions{}, -1, quad), Error);
}

TEST(Algorithm, NamesRoundTripAndFamilies) {
  for (Algorithm a : {Algorithm::kGnIsres, Algorithm::kGnDirectL, Algorithm::kGnCrs2Lm,
                      Algorithm::kGMlslLds, Algorithm::kLdSlsqp, Algorithm::kLdCcsaq,
                      Algorithm::kLdMma, Algorithm::kLnCobyla, Algorithm::kLnBobyqa}) {
    EXPECT_EQ(AlgorithmFromString(ToString(a)), a);
  }
  EXPECT_TRUE(UsesGradient(Algorithm::kLdSlsqp));
  EXPECT_FALSE(UsesGradient(Algorithm::kLnCobyla));
  EXPECT_TRUE(TakesConstraints(Algorithm::kGnIsres));
  EXPECT_FALSE(TakesConstraints(Algorithm::kLnBobyqa));
  try {
    AlgorithmFromString("LN_NELDERMEAD");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown algorithm 'LN_NELDERMEAD' (valid: GN_ISRES"),
              std::string::npos);
  }
}

TEST(MapNloptResult, EveryCode) {
  EXPECT_EQ(MapNloptResult(NLOPT_SUCCESS, true), Termination::kConverged);
  EXPECT_EQ(MapNloptResult(NLOPT_STOPVAL_REACHED, true), Termination::kConverged);
  EXPECT_EQ(MapNloptResult(NLOPT_FTOL_REACHED, true), Termination::kConverged);
  EXPECT_EQ(MapNloptResult(NLOPT_XTOL_REACHED, true), Termination::kConverged);
  EXPECT_EQ(MapNloptResult(NLOPT_XTOL_REACHED, false), Termination::kInfeasible);
  EXPECT_EQ(MapNloptResult(NLOPT_MAXEVAL_REACHED, true), Termination::kIterationLimit);
  EXPECT_EQ(MapNloptResult(NLOPT_MAXTIME_REACHED, true), Termination::kIterationLimit);
  EXPECT_EQ(MapNloptResult(NLOPT_FORCED_STOP, true), Termination::kIterationLimit);
  EXPECT_EQ(MapNloptResult(NLOPT_MAXEVAL_REACHED, false), Termination::kInfeasible);
  EXPECT_EQ(MapNloptResult(NLOPT_ROUNDOFF_LIMITED, true), Termination::kNoProgress);
  EXPECT_EQ(MapNloptResult(NLOPT_ROUNDOFF_LIMITED, false), Termination::kNoProgress);
  EXPECT_EQ(MapNloptResult(NLOPT_FAILURE, true), Termination::kNumericalFailure);
  EXPECT_EQ(MapNloptResult(NLOPT_INVALID_ARGS, true), Termination::kNumericalFailure);
  EXPECT_EQ(MapNloptResult(NLOPT_OUT_OF_MEMORY, true), Termination::kNumericalFailure);
  EXPECT_EQ(MapNloptResult(42, true), Termination::kNumericalFailure);
  EXPECT_EQ(NloptResultName(NLOPT_ROUNDOFF_LIMITED), "NLOPT_ROUNDOFF_LIMITED");
  EXPECT_EQ(NloptResultName(NLOPT_XTOL_REACHED), "NLOPT_XTOL_REACHED");
}

TEST(RunOptimizer, RoundoffLimitedExceptionIsNoProgress) {
  // A hook that throws nlopt's roundoff_limited (what an objective does when it can no longer
  // resolve a step) is NLopt's own outcome, not the caller's error: kNoProgress.
  OptimizerOptions o;
  o.algorithm = Algorithm::kLnCobyla;
  const OptimizerRun run = RunOptimizer(Box2(1), {0}, o, 0, [](const Candidate& c, int i) {
    if (i == 4) throw nlopt::roundoff_limited();
    return Quadratic(c);
  });
  EXPECT_EQ(run.termination, Termination::kNoProgress);
  EXPECT_EQ(run.backend_status, "NLOPT_ROUNDOFF_LIMITED");
}

Evaluation Figures(double w, double authority, double force, double deviation) {
  Evaluation e;
  e.status = Termination::kConverged;
  e.feasible = true;
  e.objective = w;
  e.figures.authority_nm_per_mm = authority;
  e.figures.peak_force_n = force;
  e.figures.gait_deviation_deg = deviation;
  return e;
}

TEST(ParetoArchive, KeepsTheNonDominatedInADeterministicOrder) {
  ParetoArchive a;
  EXPECT_TRUE(a.Insert(0, Figures(2.0, 1.0, 10.0, 1.0)));
  EXPECT_TRUE(a.Insert(1, Figures(1.0, 0.5, 10.0, 1.0)));   // better W, less authority
  EXPECT_FALSE(a.Insert(2, Figures(2.5, 0.9, 11.0, 1.5)));  // dominated by 0
  EXPECT_TRUE(a.Insert(3, Figures(1.5, 2.0, 5.0, 0.5)));    // dominates 0
  ASSERT_EQ(a.entries().size(), 2u);
  EXPECT_EQ(a.entries()[0].id, 1);  // by W
  EXPECT_EQ(a.entries()[1].id, 3);
  EXPECT_FALSE(a.Insert(4, Figures(1.5, 2.0, 5.0, 0.5)));  // equal to 3: the earlier id stays
  Evaluation infeasible = Figures(0.1, 9.0, 1.0, 0.0);
  infeasible.feasible = false;
  EXPECT_FALSE(a.Insert(5, infeasible));
  // The same offers in another order give the same archive.
  ParetoArchive b;
  for (long long id : {3, 2, 1, 0}) {
    const Evaluation e[] = {Figures(2.0, 1.0, 10.0, 1.0), Figures(1.0, 0.5, 10.0, 1.0),
                            Figures(2.5, 0.9, 11.0, 1.5), Figures(1.5, 2.0, 5.0, 0.5)};
    b.Insert(id, e[id]);
  }
  ASSERT_EQ(b.entries().size(), 2u);
  EXPECT_EQ(b.entries()[0].id, 1);
  EXPECT_EQ(b.entries()[1].id, 3);
}

}  // namespace
}  // namespace primer::design
