#include "design/design.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "plant/plant_io.h"
#include "sensitivity/sensitivity.h"

namespace primer::design {
namespace {

const plant::PlantParameters& AerobatParameters() {
  static const plant::PlantParameters p = plant::LoadPlant("aerobat");
  return p;
}

DesignSpace PaperSpace(int k = 1) {
  DesignSpace s;
  s.geometry = {{"L2a", 33.0, 37.0}, {"L4", 34.0, 38.0}};
  s.candidate_sites = {"L3b", "L5a", "L5b"};
  s.sites_per_wing = k;
  return s;
}

const DesignProblem& Problem() {
  static const DesignProblem problem(AerobatParameters(), PaperSpace(), DesignOptions{});
  return problem;
}

constexpr double kRoundoff = 1e-12;  // relative: the same screening, summed in another order

TEST(DesignProblem, CorrectionTimeIsTheStrokeNeededAtTheActuatorsSpeed) {
  // The micro servo moves at 15 mm/s; at 10 Hz, a stroke s (mm) takes s / 15 * 10 wingbeats.
  // With the limit N_c the constraint is that over N_c minus 1, from the site's own s_k.
  DesignOptions limited;
  limited.max_correction_wingbeats = 2.0;
  const DesignProblem p(AerobatParameters(), PaperSpace(), limited);
  for (int site : {0, 1, 2}) {
    const Evaluation e = p.Baseline({site});
    ASSERT_EQ(e.status, Termination::kConverged) << e.reason;
    ASSERT_EQ(e.sites.size(), 1u);
    const double wingbeats = e.sites[0].stroke_needed_mm / 15.0 * 10.0;
    EXPECT_NEAR(e.constraints[10], std::min(wingbeats / 2.0 - 1.0, 1e6), 1e-12 * (1.0 + wingbeats))
        << e.sites[0].name;
  }
  // L3b needs tens of mm (flat point): far too slow; L5b's 0.7 mm is within one wingbeat.
  EXPECT_GT(p.Baseline({0}).constraints[10], 0.0);
  EXPECT_LT(p.Baseline({2}).constraints[10], 0.0);
}

TEST(DesignProblem, GaitDeviationConstraintIsTheRmsGaitChangeOverItsLimit) {
  // Off by default (-1); with the limit D_max it is D / D_max - 1, D the Pareto figure's RMS
  // gait change from the baseline: -1 at the baseline, positive once L4 moves the gait past it.
  const Evaluation off = Problem().Evaluate({{35.0, 37.0}, {1}});
  ASSERT_EQ(off.status, Termination::kConverged) << off.reason;
  EXPECT_EQ(ConstraintNames()[11], "gait_deviation");
  EXPECT_DOUBLE_EQ(off.constraints[11], -1.0);
  DesignOptions limited;
  limited.gait_deviation_tolerance_deg = 0.5;
  const DesignProblem p(AerobatParameters(), PaperSpace(), limited);
  const Evaluation base = p.Baseline({1});
  ASSERT_EQ(base.status, Termination::kConverged) << base.reason;
  EXPECT_DOUBLE_EQ(base.constraints[11], -1.0);
  const Evaluation moved = p.Evaluate({{35.0, 37.0}, {1}});
  ASSERT_EQ(moved.status, Termination::kConverged) << moved.reason;
  EXPECT_DOUBLE_EQ(moved.figures.gait_deviation_deg, off.figures.gait_deviation_deg);
  EXPECT_DOUBLE_EQ(moved.constraints[11], moved.figures.gait_deviation_deg / 0.5 - 1.0);
  EXPECT_GT(moved.constraints[11], 0.0) << moved.figures.gait_deviation_deg;
  EXPECT_FALSE(moved.feasible);
}

TEST(DesignProblem, BaselineConstraintsSitOnTheirBaselineValues) {
  const DesignProblem& p = Problem();
  const Evaluation e = p.Baseline({1});  // L5a
  ASSERT_EQ(e.status, Termination::kConverged) << e.reason;
  ASSERT_EQ(e.constraints.size(), ConstraintNames().size());
  EXPECT_EQ(ConstraintNames()[0], "closure");
  EXPECT_EQ(ConstraintNames()[9], "crank_torque");
  // Against itself: closure -1, transmission/lift/thrust 0, gait -1, crank torque -tolerance.
  EXPECT_DOUBLE_EQ(e.constraints[0], -1.0);
  EXPECT_DOUBLE_EQ(e.constraints[1], 0.0);
  EXPECT_DOUBLE_EQ(e.constraints[5], 0.0);
  EXPECT_DOUBLE_EQ(e.constraints[6], 0.0);
  EXPECT_DOUBLE_EQ(e.constraints[7], -1.0);
  EXPECT_DOUBLE_EQ(e.constraints[8], -1.0);
  EXPECT_DOUBLE_EQ(e.constraints[9], -p.options().crank_torque_tolerance);
  EXPECT_EQ(ConstraintNames()[10], "correction_time");
  EXPECT_DOUBLE_EQ(e.constraints[10], -1.0);  // no limit by default
  EXPECT_DOUBLE_EQ(e.figures.gait_deviation_deg, 0.0);
  // The Aerobat's least transmission angle is 21.5° (DESIGN issue 12).
  EXPECT_NEAR(e.min_transmission_deg, 21.5, 0.05);
  // The paper's L5a site is not feasible for the micro servo: not linear over the correction
  // (0.24 > 0.1) and its 72 N peak force is over the 30 N rating; the constraints say so.
  EXPECT_GT(e.constraints[2], 0.0);
  EXPECT_GT(e.constraints[4], 0.0);
  EXPECT_FALSE(e.feasible);
  EXPECT_GT(e.lift_n, 0.0);
  EXPECT_GT(e.peak_crank_torque_nm, 0.0);
}

TEST(DesignProblem, ObjectiveIsTheScreeningsWorkPerCorrection) {
  // One site: W is the screening's W_k at the same parameters, options and requirement.
  const DesignProblem& p = Problem();
  const sensitivity::SensitivityModel model(p.baseline_plant());
  const int l5a = p.baseline_plant().linkage().ParameterIndex("L5a");
  VectorX params = p.baseline_plant().linkage().nominal_parameters();
  const int l4 = p.baseline_plant().linkage().ParameterIndex("L4");
  params[l4] = 37e-3;
  const sensitivity::DesignFigures f = sensitivity::ScreenDesign(
      model, params, {{l5a, sensitivity::Side::kLeft}}, p.screening_options());
  ASSERT_TRUE(f.summary.IsUsable());
  const Evaluation e = p.Evaluate({{35.0, 37.0}, {1}});
  ASSERT_EQ(e.status, Termination::kConverged);
  EXPECT_EQ(e.objective, f.sites[0].work_j);
  EXPECT_EQ(e.sites[0].name, "L5a");
  EXPECT_EQ(e.requirement_nm, f.requirement.roll_moment_nm);
  EXPECT_DOUBLE_EQ(e.closure_margin, f.closure.margin);
  EXPECT_GT(e.figures.gait_deviation_deg, 0.0);  // L4 moved the gait
}

TEST(DesignProblem, SitesShareTheCorrectionEqually) {
  // Two sites per wing: each makes M_req / 2, W = mean of the single-site W_i.
  const DesignProblem two(AerobatParameters(), PaperSpace(2), DesignOptions{});
  const Evaluation e = two.Evaluate({{35.0, 36.0}, {1, 2}});
  const Evaluation a = Problem().Evaluate({{35.0, 36.0}, {1}});
  const Evaluation b = Problem().Evaluate({{35.0, 36.0}, {2}});
  ASSERT_EQ(e.status, Termination::kConverged);
  EXPECT_NEAR(e.objective, 0.5 * (a.objective + b.objective), kRoundoff * e.objective);
  EXPECT_NEAR(e.figures.authority_nm_per_mm,
              a.figures.authority_nm_per_mm + b.figures.authority_nm_per_mm,
              kRoundoff * e.figures.authority_nm_per_mm);
  EXPECT_DOUBLE_EQ(e.figures.peak_force_n, std::max(a.figures.peak_force_n, b.figures.peak_force_n));
}

TEST(DesignProblem, CandidateThatCannotCloseIsAnEvaluationWithAReason) {
  const DesignProblem& p = Problem();
  // Rod 4 at 20 mm cannot reach the rocker: no throw, a status, a reason, a positive closure
  // constraint measuring how far it is from closing, every other constraint violated.
  Evaluation e;
  ASSERT_NO_THROW(e = p.Evaluate({{35.0, 20.0}, {0}}));
  EXPECT_EQ(e.status, Termination::kInfeasible);
  EXPECT_NE(e.reason.find("cannot close"), std::string::npos) << e.reason;
  EXPECT_NE(e.reason.find("rod4"), std::string::npos) << e.reason;
  EXPECT_GT(e.constraints[0], 0.0);
  for (size_t j = 1; j < e.constraints.size(); ++j) EXPECT_EQ(e.constraints[j], 1.0);
  EXPECT_TRUE(std::isinf(e.objective));
  EXPECT_FALSE(e.feasible);
  // Nearer closing, a smaller violation: the constraint is a usable measure for the optimizer.
  const Evaluation nearer = p.Evaluate({{35.0, 30.0}, {0}});
  if (nearer.status != Termination::kConverged) {
    EXPECT_LT(nearer.constraints[0], e.constraints[0]);
  }
  // The same geometry cannot be built as a mechanism either.
  const BuiltMechanism m = p.BuildMechanism({{35.0, 20.0}, {0}});
  EXPECT_EQ(m.status, Termination::kInfeasible);
  EXPECT_NE(m.reason.find("cannot be built"), std::string::npos) << m.reason;
  EXPECT_THROW(p.BuildPlantParameters({{35.0, 20.0}, {0}}), Error);
  BuiltPlant plant;
  ASSERT_NO_THROW(plant = p.BuildPlant({{35.0, 20.0}, {0}}));
  EXPECT_EQ(plant.status, Termination::kInfeasible);
  EXPECT_EQ(plant.reason, m.reason);
  EXPECT_EQ(plant.model, nullptr);
  const BuiltPlant good = p.BuildPlant({{35.0, 36.0}, {0}});
  ASSERT_EQ(good.status, Termination::kConverged) << good.reason;
  EXPECT_EQ(good.model->site_name(0), "L3b");
  // A non-finite geometry is a failed evaluation too, not a throw.
  const Evaluation nan = p.Evaluate({{std::nan(""), 36.0}, {0}});
  EXPECT_EQ(nan.status, Termination::kNumericalFailure);
  EXPECT_NE(nan.reason.find("L2a"), std::string::npos);
}

TEST(DesignProblem, MalformedCandidatesAreBadInput) {
  const DesignProblem& p = Problem();
  try {
    p.Evaluate({{35.0}, {0}});
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "Candidate: geometry has 1 values, must have 2 (one per geometry variable)");
  }
  EXPECT_THROW(p.Evaluate({{35.0, 36.0}, {3}}), Error);
  EXPECT_THROW(p.Evaluate({{35.0, 36.0}, {0, 1}}), Error);
  const DesignProblem two(AerobatParameters(), PaperSpace(2), DesignOptions{});
  EXPECT_THROW(two.Evaluate({{35.0, 36.0}, {1, 1}}), Error);
  EXPECT_THROW(two.Evaluate({{35.0, 36.0}, {2, 1}}), Error);
}

TEST(DesignProblem, SpacesThatCannotWorkAreRefused) {
  auto message = [](const DesignSpace& s) {
    try {
      DesignProblem p(AerobatParameters(), s, DesignOptions{});
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  DesignSpace s = PaperSpace();
  s.geometry[0].name = "L99";
  EXPECT_NE(message(s).find("geometry variable 'L99' is not a parameter of mechanism"),
            std::string::npos);
  s = PaperSpace();
  s.geometry.push_back({"L3a", 45.0, 55.0});
  EXPECT_NE(message(s).find("'L3a' is geometry the plant holds fixed"), std::string::npos);
  s = PaperSpace();
  s.candidate_sites.push_back("alpha3");
  EXPECT_NE(message(s).find("alpha3"), std::string::npos);
  s = PaperSpace();
  s.candidate_sites.push_back("L2a");
  EXPECT_NE(message(s).find("both a candidate site and a geometry variable"), std::string::npos);
  s = PaperSpace();
  s.sites_per_wing = 4;
  EXPECT_EQ(message(s),
            "DesignSpace: field 'sites_per_wing' = 4, must be at most 3 (the number of candidate "
            "sites)");
  s.sites_per_wing = 0;
  EXPECT_EQ(message(s), "DesignSpace: field 'sites_per_wing': must be >= 1, got 0");
  s = PaperSpace();
  s.geometry[1].lower = 40.0;
  EXPECT_EQ(message(s),
            "DesignSpace: field 'geometry[1]' (L4) bounds [40, 38], must have lower < upper");
  DesignOptions o;
  o.min_transmission_deg = 95.0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "DesignOptions: field 'min_transmission_deg': must be < 90, got 95");
  o = DesignOptions{};
  o.stroke_samples = 8;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "DesignOptions: field 'stroke_samples': must be 0 or >= 16, got 8");
}

TEST(DesignProblem, SiteChoicesAreEveryCombinationInOrder) {
  EXPECT_EQ(Problem().SiteChoices(), (std::vector<std::vector<int>>{{0}, {1}, {2}}));
  const DesignProblem two(AerobatParameters(), PaperSpace(2), DesignOptions{});
  EXPECT_EQ(two.SiteChoices(), (std::vector<std::vector<int>>{{0, 1}, {0, 2}, {1, 2}}));
  DesignSpace independent = PaperSpace();
  independent.mirrored = false;
  const DesignProblem ind(AerobatParameters(), independent, DesignOptions{});
  const auto choices = ind.SiteChoices();
  ASSERT_EQ(choices.size(), 9u);
  EXPECT_EQ(choices[1], (std::vector<int>{0, 1}));  // left L3b, right L5a
  const Evaluation e = ind.Evaluate({{35.0, 36.0}, choices[1]});
  ASSERT_EQ(e.status, Termination::kConverged) << e.reason;
  ASSERT_EQ(e.sites.size(), 2u);
  EXPECT_EQ(e.sites[0].side, sensitivity::Side::kLeft);
  EXPECT_EQ(e.sites[1].side, sensitivity::Side::kRight);
  EXPECT_EQ(ind.BuildPlantParameters({{35.0, 36.0}, {1, 1}}).primer_sites,
            std::vector<std::string>{"L5a"});
}

TEST(DesignProblem, PlantOfACandidate) {
  DesignSpace s = PaperSpace();
  s.candidate_sites = {"L5a", "L6"};  // L6 has no primer range in the mechanism
  const DesignProblem p(AerobatParameters(), s, DesignOptions{});
  const Candidate c{{34.0, 37.5}, {1}};
  const plant::PlantParameters par = p.BuildPlantParameters(c);
  EXPECT_EQ(par.primer_sites, std::vector<std::string>{"L6"});
  const plant::PlantModel model(par);
  ASSERT_EQ(model.num_sites(), 1);
  // Its range: the micro servo's 20 mm of travel centred on the nominal length (a left-right
  // difference of up to the 20 mm the screening allows, split over both wings), not 20 mm
  // either way (40 mm of travel, twice what the actuator has).
  EXPECT_NEAR(model.site_max(0) - model.site_nominal(0), 10e-3, 1e-15);
  EXPECT_NEAR(model.site_nominal(0) - model.site_min(0), 10e-3, 1e-15);
  // It flies the screened class's speed limit (15 mm/s), not the plant file's 100 mm/s.
  EXPECT_DOUBLE_EQ(AerobatParameters().primer_rate_limit_mps, 0.1);
  EXPECT_DOUBLE_EQ(par.primer_rate_limit_mps, 15e-3);
  EXPECT_DOUBLE_EQ(par.primer_time_constant_s, AerobatParameters().primer_time_constant_s);
  const int l2a = model.linkage().ParameterIndex("L2a"), l4 = model.linkage().ParameterIndex("L4");
  EXPECT_DOUBLE_EQ(model.linkage().nominal_parameters()[l2a], 34e-3);
  EXPECT_DOUBLE_EQ(model.linkage().nominal_parameters()[l4], 37.5e-3);
}

TEST(DesignProblem, PlantOfACandidateFliesTheScreenedActuatorClass) {
  // The voice coil: 6 mm of travel, 500 mm/s (studies/actuators/voice_coil.yaml); the paper's
  // site keeps its own range from the mechanism file.
  DesignSpace s = PaperSpace();
  s.candidate_sites = {"L5a", "L6"};
  DesignOptions o;
  o.actuator = "voice_coil";
  const DesignProblem p(AerobatParameters(), s, o);
  for (int site : {0, 1}) {
    const plant::PlantParameters par = p.BuildPlantParameters({{35.0, 36.0}, {site}});
    EXPECT_DOUBLE_EQ(par.primer_rate_limit_mps, 0.5);
    const plant::PlantModel model(par);
    if (site == 1) {
      EXPECT_NEAR(model.site_max(0) - model.site_nominal(0), 3e-3, 1e-15);
      EXPECT_NEAR(model.site_nominal(0) - model.site_min(0), 3e-3, 1e-15);
    } else {
      const linkage::Parameter& l5a = AerobatParameters().mechanism.parameters[
          AerobatParameters().mechanism.ParameterIndex("L5a")];
      EXPECT_DOUBLE_EQ(model.site_min(0), *l5a.primer_min);
      EXPECT_DOUBLE_EQ(model.site_max(0), *l5a.primer_max);
    }
  }
}

TEST(DesignProblem, CorrectionTimeOfSharedSitesIsTheLargestShare) {
  // Two sites per wing share the correction (each M_req / 2, a stroke s_i / 2, moving at once):
  // the time is that of the larger half-stroke, max_i s_i / 2 / 15 mm/s * 10 Hz wingbeats.
  DesignOptions limited;
  limited.max_correction_wingbeats = 2.0;
  const DesignProblem p(AerobatParameters(), PaperSpace(2), limited);
  for (const std::vector<int>& sites : {std::vector<int>{0, 1}, std::vector<int>{1, 2}}) {
    const Evaluation e = p.Baseline(sites);
    ASSERT_EQ(e.status, Termination::kConverged) << e.reason;
    ASSERT_EQ(e.sites.size(), 2u);
    const double s = std::max(e.sites[0].stroke_needed_mm, e.sites[1].stroke_needed_mm);
    const double wingbeats = s / 2.0 / 15.0 * 10.0;
    EXPECT_NEAR(e.constraints[10], std::min(wingbeats / 2.0 - 1.0, 1e6), 1e-12 * (1.0 + wingbeats))
        << e.sites[0].name << "+" << e.sites[1].name;
  }
}

TEST(DesignProblem, BoxStartsAtTheBaselineScaledByItsWork) {
  const DesignProblem& p = Problem();
  const SearchBox box = p.Box({1});
  EXPECT_EQ(box.names, (std::vector<std::string>{"L2a", "L4"}));
  EXPECT_DOUBLE_EQ(box.start[0], 35.0);
  EXPECT_DOUBLE_EQ(box.start[1], 36.0);
  EXPECT_EQ(box.num_constraints, 12);  // ConstraintNames(): closure .. gait_deviation
  EXPECT_EQ(box.objective_scale, p.Baseline({1}).objective);
}

TEST(DesignProblem, EvaluateIsThreadSafe) {
  // The same candidates evaluated on two threads at once give bitwise the sequential figures.
  const DesignProblem& p = Problem();
  const std::vector<Candidate> cs = {{{34.0, 35.0}, {0}}, {{36.0, 37.0}, {1}}, {{35.5, 34.5}, {2}},
                                     {{33.5, 37.5}, {1}}};
  std::vector<double> sequential;
  for (const Candidate& c : cs) sequential.push_back(p.Evaluate(c).objective);
  std::vector<double> a(cs.size()), b(cs.size());
  std::thread t1([&] {
    for (size_t i = 0; i < cs.size(); ++i) a[i] = p.Evaluate(cs[i]).objective;
  });
  std::thread t2([&] {
    for (size_t i = cs.size(); i-- > 0;) b[i] = p.Evaluate(cs[i]).objective;
  });
  t1.join();
  t2.join();
  EXPECT_EQ(a, sequential);
  EXPECT_EQ(b, sequential);
}

TEST(DesignProblem, ScreeningIsSmoothForCentralDifferences) {
  // The gradient the LD_* algorithms get: central differences of W and of the constraints at
  // the default step and at ten times it agree to 1e-6 relative (the truncation error of the
  // larger step; a kink or noise in the screening would break it).
  constexpr double kAgreement = 1e-6;
  const DesignProblem& p = Problem();
  const double step = OptimizerOptions{}.gradient_step;
  const double range = 4.0;  // mm, both variables
  auto derivative = [&](int var, double h) {
    Candidate plus{{35.3, 36.6}, {1}}, minus = plus;
    plus.geometry[var] += h * range;
    minus.geometry[var] -= h * range;
    const Evaluation ep = p.Evaluate(plus), em = p.Evaluate(minus);
    std::vector<double> d = {(ep.objective - em.objective) / (2 * h)};
    for (size_t j = 0; j < ep.constraints.size(); ++j) {
      d.push_back((ep.constraints[j] - em.constraints[j]) / (2 * h));
    }
    return d;
  };
  for (int var = 0; var < 2; ++var) {
    const std::vector<double> fine = derivative(var, step), coarse = derivative(var, 10 * step);
    for (size_t j = 0; j < fine.size(); ++j) {
      EXPECT_NEAR(fine[j], coarse[j], kAgreement * std::max(1.0, std::abs(fine[j])))
          << "variable " << var << ", entry " << j;
    }
    EXPECT_NE(fine[0], 0.0);
  }
}

TEST(DesignProblem, OptimizerImprovesOnTheAerobatBaseline) {
  // With an actuator class strong enough for the paper's L5a site (200 N) and a looser
  // linearity tolerance, the baseline is feasible; COBYLA over (L2a, L4) from it must find a
  // feasible design with less work per correction. 40 screenings.
  char dir[] = "/tmp/primer_design_test_XXXXXX";
  ASSERT_NE(mkdtemp(dir), nullptr);
  const std::string file = std::string(dir) + "/strong.yaml";
  {
    std::ofstream out(file);
    out << "name: strong\nstroke_mm: 20\nrated_force_n: 200\npeak_force_n: 300\n"
           "max_speed_mmps: 15\nstiffness_npmm: 200\nefficiency: 0.2\nholding_power_w: 0\n"
           "self_locking: true\nmass_g: 15\n";
  }
  DesignOptions o;
  o.actuator = file;
  o.linearity_tolerance = 0.5;
  const DesignProblem p(AerobatParameters(), PaperSpace(), o);
  std::remove(file.c_str());
  rmdir(dir);
  const Evaluation base = p.Baseline({1});
  ASSERT_TRUE(base.feasible) << base.reason;
  OptimizerOptions opt;
  opt.algorithm = Algorithm::kLnCobyla;
  opt.max_evaluations = 40;
  const OptimizerRun run = RunOptimizer(p, {1}, opt, 0, [&](const Candidate& c, int) {
    return p.Evaluate(c);
  });
  ASSERT_TRUE(run.IsUsable()) << run.BriefReport();
  for (double c : run.best.constraints) EXPECT_LE(c, opt.constraint_tolerance);
  EXPECT_LT(run.best.objective, base.objective) << run.BriefReport();
  std::printf("baseline W %.4g J -> %.4g J at L2a %.3f, L4 %.3f (%s)\n", base.objective,
              run.best.objective, run.best.candidate.geometry[0], run.best.candidate.geometry[1],
              run.BriefReport().c_str());
}

}  // namespace
}  // namespace primer::design

namespace primer::design {
namespace {

// JSON -> YAML (YAML reads JSON) -> struct, and JSON -> struct: both give back the same JSON.
template <typename T>
void ExpectRoundTrip(const T& original, const char* what) {
  const nlohmann::json j = FieldsToJson(original);
  T from_json;
  FieldsFromJson(j, what, &from_json);
  EXPECT_EQ(FieldsToJson(from_json), j) << what;
  T from_yaml;
  ReadFields(YAML::Load(j.dump()), "test.yaml", "", &from_yaml);
  EXPECT_EQ(FieldsToJson(from_yaml), j) << what;
}

TEST(DesignFields, EveryOptionsStructRoundTrips) {
  DesignSpace s = PaperSpace(2);
  s.mirrored = false;
  s.site_half_range_mm = 1.5;
  ExpectRoundTrip(s, "DesignSpace");
  DesignOptions o;
  o.num_samples = 90;
  o.actuator = "voice_coil";
  o.min_transmission_deg = 25.0;
  o.gait_tolerance_deg = 1.25;
  ExpectRoundTrip(o, "DesignOptions");
  OptimizerOptions opt;
  opt.algorithm = Algorithm::kGMlslLds;
  opt.local_algorithm = Algorithm::kLdSlsqp;
  opt.seed = 99;
  opt.starts = 4;
  ExpectRoundTrip(opt, "OptimizerOptions");
  EXPECT_EQ(FieldsToJson(opt)["algorithm"], "G_MLSL_LDS");
  // A YAML study section with an unknown key is refused with the key and the allowed ones.
  OptimizerOptions bad;
  try {
    ReadFields(YAML::Load("algorithm: LN_COBYLA\nmax_evals: 3\n"), "study.yaml", "optimizer", &bad);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("max_evals"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("study.yaml:2"), std::string::npos) << e.what();
  }
}

TEST(DesignFields, EvaluationsRoundTripExactly) {
  // What a resumed study serves the driver must be bitwise what was recorded: a screened
  // candidate (every figure) and one that cannot close (an infinite objective).
  for (const Candidate& c : {Candidate{{35.3, 36.7}, {1}}, Candidate{{35.0, 20.0}, {0}}}) {
    const Evaluation e = Problem().Evaluate(c);
    const nlohmann::json j = FieldsToJson(e);
    Evaluation back;
    FieldsFromJson(nlohmann::json::parse(j.dump()), "evaluation", &back);
    EXPECT_EQ(FieldsToJson(back), j);
    EXPECT_EQ(back.objective, e.objective);
    EXPECT_EQ(back.constraints, e.constraints);
    EXPECT_EQ(back.status, e.status);
    EXPECT_EQ(back.candidate.geometry, e.candidate.geometry);
  }
}

}  // namespace
}  // namespace primer::design
