#include "sensitivity/sensitivity.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/yaml_reader.h"
#include "common/units.h"
#include "linkage/linkage.h"
#include "linkage/mechanism_io.h"
#include "plant/plant_dynamics.h"
#include "plant/plant_io.h"
#include "plant/trim.h"
#include "support/derivative_check.h"

namespace primer::sensitivity {
namespace {

using testing::DerivativeCheckOptions;
using testing::JacobianMatches;

const plant::PlantModel& Aerobat() {
  static const plant::PlantModel model(plant::LoadPlant("aerobat"));
  return model;
}

const SensitivityModel& Model() {
  static const SensitivityModel model(Aerobat());
  return model;
}

int Param(const std::string& name) { return Model().linkage().ParameterIndex(name); }

// A mix of sites from every loop: the paper's three, the crank and coupler, the rocker's far
// pin, rod 6, the radius pin, a ground pivot and the humerus bend angle.
const std::vector<std::string>& CheckedSites() {
  static const std::vector<std::string> kSites = {"L3b", "L5a", "L5b", "L1", "L2a", "L2b",
                                                  "L5c", "L6",  "L7b", "P1x", "alpha3"};
  return kSites;
}

std::vector<PrimerSite> Sites(const std::vector<std::string>& names, Side side) {
  std::vector<PrimerSite> sites;
  for (const std::string& n : names) sites.push_back({Param(n), side});
  return sites;
}

SensitivityResult Screen(const std::vector<PrimerSite>& sites, SensitivityOptions options = {}) {
  SensitivityResult result;
  const SensitivitySummary summary = ScreenSites(Model(), sites, options, &result);
  EXPECT_TRUE(summary.IsUsable()) << summary.FullReport();
  return result;
}

TEST(SensitivityModel, HoldsThePlantsFlightCondition) {
  const ReferenceCondition& ref = Model().reference();
  EXPECT_DOUBLE_EQ(ref.forward_speed_mps, 2.08);
  EXPECT_NEAR(ref.pitch_rad, DegreesToRadians(16.0), 1e-15);
  EXPECT_DOUBLE_EQ(ref.frequency_hz, 10.0);
  EXPECT_NEAR(ref.start_crank_rad, -kPi / 2, 1e-15);
  // Nose up: the world velocity seen from the body has a component toward body -z
  // (air from below), and gravity points down and aft in body axes.
  EXPECT_NEAR(ref.v_B_mps.norm(), 2.08, 1e-12);
  EXPECT_LT(ref.v_B_mps[2], 0.0);
  EXPECT_LT(ref.g_B_mps2[0], 0.0);
}

// The screening's cycle-mean wrench is the plant's own aerodynamic force and moment (with
// quasi-steady lift) averaged over the held cycle: same strips, frames and mirror.
TEST(EvaluateWingCycle, BothWingsMatchThePlantsAeroWrenchWithQuasiSteadyLift) {
  plant::PlantParameters parameters = plant::LoadPlant("aerobat");
  parameters.aero.unsteady_lift = false;
  const plant::PlantModel pm(parameters);
  const SensitivityModel model(pm);
  constexpr int kSamples = 24;
  plant::DynamicsWorkspace<double> ws(pm);
  const plant::PlantOptions options;
  VectorX x = pm.InitialState();
  const VectorX u = pm.NominalCommands();
  VectorX x_dot(pm.nx());
  Wrench plant_mean = Wrench::Zero();
  const Matrix3d& R = model.reference().R_WB;
  for (int i = 0; i < kSamples; ++i) {
    x[plant::StateLayout::kCrank] = model.reference().start_crank_rad + 2.0 * kPi * i / kSamples;
    ASSERT_TRUE(plant::EvaluateDynamics<double>(pm, options, x, u, true, &ws, x_dot));
    const Vector3d f_W = R * ws.aero_force_B;
    plant_mean[kThrust] += f_W[0] / kSamples;
    plant_mean[kSideForce] += f_W[1] / kSamples;
    plant_mean[kLift] += f_W[2] / kSamples;
    plant_mean.tail<3>() += ws.aero_moment_B / kSamples;
  }
  const VectorX& p0 = pm.linkage().nominal_parameters();
  const Wrench ours = EvaluateWingCycle(model, Side::kLeft, p0, kSamples).wrench +
                      EvaluateWingCycle(model, Side::kRight, p0, kSamples).wrench;
  constexpr double kRoundOff = 1e-12;
  for (int c = 0; c < 6; ++c) {
    EXPECT_NEAR(ours[c], plant_mean[c], kRoundOff * plant_mean.cwiseAbs().maxCoeff())
        << WrenchComponentName(c);
  }
  EXPECT_GT(ours[kLift], 0.0);
}

// F_k(φ) = -J_k(φ)ᵀ Q(φ) must equal the rate of work done against the joint loads Q(φ)
// (held fixed) when the primer moves: W(δ) = -Q·(θ(p + δ e_k) - θ(p)), by central differences.
TEST(ScreenSites, PrimerLoadEqualsVirtualWorkAgainstJointLoads) {
  const SensitivityResult r = Screen(Sites(CheckedSites(), Side::kLeft));
  const linkage::Linkage& L = Model().linkage();
  linkage::LinkageWorkspace lw(L);
  const int i5 = Aerobat().shoulder_angle(), i6 = Aerobat().distal_angle();
  DerivativeCheckOptions tolerance;
  tolerance.relative_tolerance = 1e-4;  // the bar for the virtual-work identity
  tolerance.absolute_tolerance = 1e-12;  // N·m per mm: loads are ~1e-3 N·m per mm
  const int n = static_cast<int>(r.crank_angle.size());
  for (const SiteSensitivity& s : r.sites) {
    for (int i : {0, n / 5, n / 2, (4 * n) / 5 + 1}) {
      const Eigen::Vector2d q = r.joint_load[0].row(i).transpose();
      const double phi = r.crank_angle[i];
      // x in the file unit (mm or deg), as in the wrench check; F_k is per SI unit.
      auto work = [&](const VectorX& x) {
        VectorX p = L.nominal_parameters();
        p[s.site.parameter] = x[0] / s.per_si;
        EXPECT_EQ(linkage::Solve(L, p, phi, 1.0, 0.0, false, &lw), Termination::kConverged);
        return VectorX::Constant(1, -(q[0] * lw.angle(i5) + q[1] * lw.angle(i6)));
      };
      const VectorX x =
          VectorX::Constant(1, L.nominal_parameters()[s.site.parameter] * s.per_si);
      EXPECT_TRUE(
          JacobianMatches(work, x, MatrixX::Constant(1, 1, s.load[i] / s.per_si), tolerance))
          << s.name << " at sample " << i;
    }
  }
}

// ∂W̄/∂p_k (chain rule through the joint angles and rates) against central differences of
// the re-solved cycle-mean wrench of the site's wing.
TEST(ScreenSites, WrenchDerivativesMatchFiniteDifferencesOfTheCycleMean) {
  for (Side side : {Side::kLeft, Side::kRight}) {
    SensitivityOptions options;
    options.at_stroke = false;
    options.large_signal_points = 0;
    const SensitivityResult r = Screen(Sites(CheckedSites(), side), options);
    for (const SiteSensitivity& s : r.sites) {
      // x in the parameter's file unit (mm or deg), where the checker's step
      // cbrt(eps)·max(1, |x|) is well scaled for Aerobat-sized parameters.
      auto wrench = [&](const VectorX& x) {
        VectorX p = Model().linkage().nominal_parameters();
        p[s.site.parameter] = x[0] / s.per_si;
        const WingCycle wc = EvaluateWingCycle(Model(), side, p, options.num_samples);
        EXPECT_EQ(wc.termination, Termination::kConverged) << wc.message;
        return VectorX(wc.wrench);
      };
      const VectorX x = VectorX::Constant(
          1, Model().linkage().nominal_parameters()[s.site.parameter] * s.per_si);
      EXPECT_TRUE(JacobianMatches(wrench, x, MatrixX(s.wrench_per_unit)))
          << s.name << " " << ToString(side);
    }
  }
}

// The figures settle with the samples per cycle: from 90 samples on the authority stays within
// 1 % of a 720-sample reference, and F̂ and W within 2 % (the smooth peak's gap above the
// sampled maximum, at most RMS·ln(2N)/κ, itself changes with N by ~1 % of the peak at κ = 100),
// for every site with roll authority.
TEST(ScreenSites, FiguresSettleWithSamplesPerCycleFrom90) {
  SensitivityOptions options;
  options.large_signal_points = 0;
  options.keep_series = false;
  options.num_samples = 720;
  const std::vector<PrimerSite> sites = Sites({"L3b", "L5a", "L5b", "L6", "L2a", "P8y"}, Side::kLeft);
  const SensitivityResult reference = Screen(sites, options);
  for (int n : {90, 120, 180, 360}) {
    options.num_samples = n;
    const SensitivityResult r = Screen(sites, options);
    for (std::size_t k = 0; k < sites.size(); ++k) {
      const SiteSensitivity& a = r.sites[k];
      const SiteSensitivity& b = reference.sites[k];
      ASSERT_GT(b.authority_nm_per_unit, 0.0) << b.name;
      EXPECT_NEAR(a.authority_nm_per_unit, b.authority_nm_per_unit,
                  0.01 * b.authority_nm_per_unit) << a.name << " at " << n << " samples";
      EXPECT_NEAR(a.peak_force_n, b.peak_force_n, 0.02 * b.peak_force_n) << a.name << " at " << n;
      EXPECT_NEAR(a.work_j, b.work_j, 0.02 * b.work_j) << a.name << " at " << n;
    }
  }
}

// Which parameters can reach θ5 and the gait at all, from the mechanism's structure (not
// from numbers of a run): θ5 is fixed by the solve groups up to the one that places the
// humerus, so parameters used only by later links (and their ground pivots) cannot move it;
// parameters used by no jointed point cannot move any link.
struct Reach {
  std::set<int> shoulder;  // may move θ5
  std::set<int> gait;      // may move any link
};

Reach StructuralReach() {
  const linkage::Linkage& L = Model().linkage();
  const linkage::Mechanism& m = L.mechanism();
  const int humerus = m.LinkIndex("shoulder");
  std::set<int> early_bodies = {0};
  for (const linkage::SolveGroup& g : L.groups()) {
    for (int link : g.links) early_bodies.insert(link + 1);
    if (std::find(g.links.begin(), g.links.end(), humerus) != g.links.end()) break;
  }
  auto add = [&](const linkage::PointReference& ref, std::set<int>* to) {
    const linkage::PointDefinition& p =
        ref.body == 0 ? m.ground[ref.point] : m.links[ref.body - 1].points[ref.point];
    to->insert(p.x.dependencies().begin(), p.x.dependencies().end());
    to->insert(p.y.dependencies().begin(), p.y.dependencies().end());
  };
  Reach reach;
  for (const linkage::JointDefinition& j : m.joints) {
    add(j.a, &reach.gait);
    add(j.b, &reach.gait);
    // A joint between two early bodies belongs to the loops that place the humerus.
    if (early_bodies.count(j.a.body) && early_bodies.count(j.b.body)) {
      add(j.a, &reach.shoulder);
      add(j.b, &reach.shoulder);
    }
  }
  return reach;
}

TEST(ScreenSites, StructuralZerosFollowTheLoops) {
  const Reach reach = StructuralReach();
  // The structure has the expected shape (else the test would pass vacuously).
  ASSERT_FALSE(reach.gait.count(Param("Ltip")));
  ASSERT_FALSE(reach.gait.count(Param("L7a")));
  ASSERT_FALSE(reach.shoulder.count(Param("L6")));
  ASSERT_FALSE(reach.shoulder.count(Param("L5a")));
  ASSERT_TRUE(reach.shoulder.count(Param("L3b")));
  const SensitivityResult r = Screen(ParseSites(Model().linkage(), "all", {Side::kLeft}));
  int distal_only = 0, still = 0;
  for (const SiteSensitivity& s : r.sites) {
    const int p = s.site.parameter;
    if (!reach.gait.count(p)) {
      ++still;
      EXPECT_EQ(s.gait_rms_rad_per_unit, 0.0) << s.name;
      EXPECT_EQ(s.tip_path_rms_mm_per_unit, 0.0) << s.name;
      EXPECT_EQ(s.load_rms, 0.0) << s.name;
      EXPECT_EQ(s.wrench_per_unit.cwiseAbs().maxCoeff(), 0.0) << s.name;
      EXPECT_EQ(s.authority_nm_per_unit, 0.0) << s.name;
      EXPECT_FALSE(s.moves) << s.name;
      EXPECT_FALSE(s.feasible) << s.name;
      EXPECT_EQ(s.rank, -1) << s.name << ": a site that moves nothing is dropped";
      EXPECT_EQ(s.rank_angle, -1) << s.name;
    } else if (!reach.shoulder.count(p)) {
      ++distal_only;
      EXPECT_EQ(s.d_shoulder.cwiseAbs().maxCoeff(), 0.0) << s.name << ": dθ5/dp must be 0";
      EXPECT_GT(s.d_distal.cwiseAbs().maxCoeff(), 1e-6) << s.name << " moves θ6";
    } else {
      EXPECT_GT(s.gait_rms_rad_per_unit, 0.0) << s.name;
    }
  }
  EXPECT_EQ(still, 2) << "Ltip and L7a";
  // L3a, L4, L5a, L5b, L5c, L5d, L6, L7b, L7c, P8x, P8y on the Aerobat.
  EXPECT_GE(distal_only, 10);
}

TEST(ScreenSites, RightWingIsTheMirror) {
  const std::vector<std::string> names = {"L3b", "L5a", "L5b", "L2a", "L6", "P1y"};
  const std::vector<PrimerSite> left = Sites(names, Side::kLeft);
  std::vector<PrimerSite> both = left;
  for (const PrimerSite& s : Sites(names, Side::kRight)) both.push_back(s);
  const SensitivityResult r = Screen(both);
  const std::size_t n = names.size();
  for (std::size_t k = 0; k < n; ++k) {
    const SiteSensitivity& a = r.sites[k];
    const SiteSensitivity& b = r.sites[n + k];
    ASSERT_EQ(a.name, b.name);
    const double scale = a.wrench_per_unit.cwiseAbs().maxCoeff();
    ASSERT_GT(scale, 0.0) << a.name;
    constexpr double kRoundOff = 1e-12;
    for (int c : {kLift, kThrust, kPitch}) {
      EXPECT_NEAR(b.wrench_per_unit[c], a.wrench_per_unit[c], kRoundOff * scale) << a.name;
    }
    for (int c : {kSideForce, kRoll, kYaw}) {
      EXPECT_NEAR(b.wrench_per_unit[c], -a.wrench_per_unit[c], kRoundOff * scale) << a.name;
    }
    EXPECT_GT(std::abs(a.wrench_per_unit[kRoll]), 0.0) << a.name;
    EXPECT_NEAR(b.load_rms, a.load_rms, kRoundOff * a.load_rms) << a.name;
    EXPECT_EQ(b.gait_rms_rad_per_unit, a.gait_rms_rad_per_unit) << a.name;
    EXPECT_NEAR(b.authority_nm_per_unit, a.authority_nm_per_unit,
                kRoundOff * a.authority_nm_per_unit) << a.name;
    EXPECT_NEAR(b.peak_force_n, a.peak_force_n, 1e-9 * a.peak_force_n) << a.name;
    if (std::isfinite(a.work_j)) {
      EXPECT_NEAR(b.work_j, a.work_j, 1e-9 * a.work_j) << a.name;
    }
    EXPECT_EQ(b.feasible, a.feasible) << a.name;
  }
  // The symmetric nominal flight has no side force, roll or yaw moment.
  const double lift = std::abs(r.nominal_wrench[kLift]);
  ASSERT_GT(lift, 0.0);
  for (int c : {kSideForce, kRoll, kYaw}) EXPECT_NEAR(r.nominal_wrench[c], 0.0, 1e-12 * lift);
}

TEST(ScreenSites, RanksOrderFeasibleLengthSitesByWorkAndKeepOthersApart) {
  const SensitivityResult r = Screen(ParseSites(Model().linkage(), "all", {Side::kLeft}));
  std::vector<const SiteSensitivity*> ranked(r.sites.size(), nullptr);
  int num_ranked = 0, num_plant = 0;
  for (const SiteSensitivity& s : r.sites) {
    if (s.site_class == SiteClass::kPlantGeometry) {
      ++num_plant;
      EXPECT_EQ(s.rank, -1) << s.name << ": plant geometry is never ranked";
      EXPECT_EQ(s.rank_angle, -1) << s.name;
    }
    if (s.is_angle) {
      EXPECT_EQ(s.rank, -1) << s.name << ": angles are not ranked with lengths";
    }
    if (s.rank > 0) {
      ++num_ranked;
      EXPECT_TRUE(s.feasible && s.moves && !s.is_angle) << s.name;
      EXPECT_TRUE(s.fits_stroke && s.closes_at_stroke && s.fits_linear && s.fits_force) << s.name;
      ASSERT_LE(s.rank, static_cast<int>(r.sites.size()));
      ASSERT_EQ(ranked[s.rank - 1], nullptr) << "rank " << s.rank << " given twice";
      ranked[s.rank - 1] = &s;
    } else if (s.feasible && !s.is_angle) {
      EXPECT_EQ(s.site_class, SiteClass::kPlantGeometry) << s.name << " feasible but unranked";
    }
  }
  EXPECT_EQ(num_plant, 6);  // P5x, P5y, L3a, L3c, alpha3, L7a
  ASSERT_GT(num_ranked, 0) << "the Aerobat has feasible length sites for the micro servo";
  for (int i = 1; i < num_ranked; ++i) {
    ASSERT_NE(ranked[i], nullptr);
    EXPECT_LE(ranked[i - 1]->work_j, ranked[i]->work_j);
  }
}

// The rule on constructed figures: the site built to need the least work ranks first; a site
// that moves nothing, a plant-geometry site with a smaller W, an infeasible site with the
// smallest W and an angle site stay out of the length ranking.
TEST(RankSites, ASyntheticBestSiteRanksFirstAndTheOthersStayApart) {
  auto site = [](const std::string& name, SiteClass c, double w, bool feasible) {
    SiteSensitivity s;
    s.name = name;
    s.site_class = c;
    s.work_j = w;
    s.feasible = feasible;
    s.moves = true;
    return s;
  };
  std::vector<SiteSensitivity> v = {
      site("rodA", SiteClass::kRodLength, 0.30, true),
      site("best", SiteClass::kPinSlider, 0.05, true),
      site("fixed", SiteClass::kPlantGeometry, 0.01, true),
      site("cheap_but_infeasible", SiteClass::kGroundPivot, 0.001, false),
      site("still", SiteClass::kRodLength, 0.0, true),
      site("angle", SiteClass::kPinSlider, 0.02, true),
      site("crank", SiteClass::kCrankRadius, 0.10, true),
  };
  v[4].moves = false;
  v[5].is_angle = true;
  RankSites(&v);
  EXPECT_EQ(v[1].rank, 1);
  EXPECT_EQ(v[6].rank, 2);
  EXPECT_EQ(v[0].rank, 3);
  EXPECT_EQ(v[2].rank, -1);
  EXPECT_EQ(v[3].rank, -1);
  EXPECT_EQ(v[4].rank, -1);
  EXPECT_EQ(v[5].rank, -1);
  EXPECT_EQ(v[5].rank_angle, 1);
}

// A synthetic mechanism whose best site is known by construction. The rocker's rod-4 pin of the
// Aerobat moves, for a parameter K entering it as pin += K (-cos ψ, sin ψ), along a direction ψ
// between L5a's (ψ = 0) and L5b's (ψ = 90°). The linkage's derivatives are linear in that
// motion, so K's load and roll derivative are exactly F_K(φ) = cos ψ F_L5a(φ) + sin ψ F_L5b(φ)
// and a_K = cos ψ a_L5a + sin ψ a_L5b, and its work W(ψ) = M_req F̂(F_K) / |a_K| is known from
// the two screened sites alone. "Kbest" is built at the ψ* that minimizes W(ψ) (a tiny M_req,
// so the re-solved cycles at p0 ± s_k carry the nominal loads to O(s_k)); it must rank first,
// ahead of L5a, L5b and two sites 25° either side. L3c (plant geometry by name) is made to move
// the pin exactly as Kbest does (the humerus bend reads a copy, Lbend = 6 mm), so it is as good and
// feasible, yet never ranked; "Kzero" enters the pin as K - K and moves nothing: dropped.
TEST(RankSites, ASyntheticMechanismsBestSiteByConstructionRanksFirst) {
  SensitivityOptions options;
  options.num_samples = 60;
  options.large_signal_points = 0;
  options.keep_series = true;
  options.requirement_nm = 1e-7;  // s_k ~ 1e-4 mm: the p0 ± s_k loads are the nominal ones
  options.actuator.rated_force_n = 1e4;  // force is ranked, not a filter, in this test
  const SensitivityResult base = Screen(Sites({"L5a", "L5b"}, Side::kLeft), options);
  const SiteSensitivity& fa = base.sites[0];
  const SiteSensitivity& fb = base.sites[1];
  const double m_req = base.requirement.roll_moment_nm;
  auto model_work = [&](double psi) {
    const VectorX f = std::cos(psi) * fa.load + std::sin(psi) * fb.load;
    VectorX three(3 * f.size());
    three << f, f, f;  // the cycle at p0 and at p0 ± s_k
    const double a = std::cos(psi) * fa.wrench_per_unit[kRoll] + std::sin(psi) * fb.wrench_per_unit[kRoll];
    return m_req * SmoothPeak(three, options.peak_sharpness) / std::abs(a * fa.per_si);
  };
  double best_psi = 0.0, best_w = model_work(0.0);
  for (int i = 1; i < 3600; ++i) {
    const double psi = kPi * i / 3600.0;
    const double w = model_work(psi);
    if (w < best_w) {
      best_w = w;
      best_psi = psi;
    }
  }
  const double side_step = DegreesToRadians(25.0);
  // The construction is not degenerate: the optimum is strictly better than both pins' own
  // directions and its neighbours.
  for (double w : {model_work(0.0), model_work(kPi / 2), model_work(best_psi + side_step),
                   model_work(best_psi - side_step)}) {
    ASSERT_GT(w, best_w * (1.0 + 1e-3));
  }

  std::string text = ReadTextFile(PRIMER_SOURCE_DIR "/studies/mechanisms/aerobat.yaml", "mechanism");
  auto replace = [&](const std::string& from, const std::string& to, bool all) {
    std::size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    do {
      text.replace(at, from.size(), to);
      at = text.find(from, at + to.size());
    } while (all && at != std::string::npos);
  };
  auto num = [](double v) {
    std::ostringstream s;
    s.precision(17);
    s << "(" << v << ")";
    return s.str();
  };
  auto term = [&](const std::string& name, double psi, bool x) {
    return " + " + num(x ? -std::cos(psi) : std::sin(psi)) + "*" + name;
  };
  std::string px = "-L5a", py = "L5b";
  for (const auto& [name, psi] : std::vector<std::pair<std::string, double>>{
           {"Kbest", best_psi}, {"Kplus", best_psi + side_step}, {"Kminus", best_psi - side_step},
           {"(L3c - Lbend)", best_psi}}) {
    px += term(name, psi, true);
    py += term(name, psi, false);
  }
  px += " + Kzero - Kzero";
  replace("rod4_pin: [\"-L5a\", L5b]", "rod4_pin: [\"" + px + "\", \"" + py + "\"]", false);
  replace("L3c*", "Lbend*", true);  // the humerus bend no longer reads L3c
  replace("  Ltip:", "  Kbest: {value: 0, unit: mm}\n  Kplus: {value: 0, unit: mm}\n"
                     "  Kminus: {value: 0, unit: mm}\n  Kzero: {value: 0, unit: mm}\n"
                     "  Lbend: {value: 6.0, unit: mm}\n  Ltip:", false);
  plant::PlantParameters parameters = plant::LoadPlant("aerobat");
  parameters.mechanism = linkage::ParseMechanism(text, "synthetic.yaml");
  const plant::PlantModel plant(parameters);
  const SensitivityModel model(plant);
  SensitivityResult r;
  ASSERT_TRUE(ScreenSites(model,
                          ParseSites(model.linkage(), "L5a,L5b,Kplus,Kminus,L3c,Kzero,Kbest,Ltip",
                                     {Side::kLeft}),
                          options, &r)
                  .IsUsable());
  auto site = [&](const std::string& name) -> const SiteSensitivity& {
    for (const SiteSensitivity& s : r.sites) {
      if (s.name == name) return s;
    }
    ADD_FAILURE() << name;
    return r.sites.front();
  };
  const SiteSensitivity& kbest = site("Kbest");
  EXPECT_EQ(kbest.rank, 1) << kbest.verdict;
  EXPECT_TRUE(kbest.feasible);
  EXPECT_EQ(kbest.site_class, SiteClass::kPinSlider);
  // The screened figures are the constructed ones: the linkage is linear in the pin motion.
  EXPECT_NEAR(kbest.work_j, best_w, 1e-4 * best_w);
  EXPECT_NEAR(site("L5a").work_j, model_work(0.0), 1e-4 * best_w);
  EXPECT_NEAR(site("Kplus").work_j, model_work(best_psi + side_step), 1e-4 * best_w);
  int ranked = 0;
  for (const SiteSensitivity& s : r.sites) {
    if (s.rank > 0) {
      ++ranked;
      if (s.rank > 1) {
        EXPECT_GT(s.work_j, kbest.work_j * (1.0 + 1e-3)) << s.name << " rank " << s.rank;
      }
    }
  }
  EXPECT_EQ(ranked, 5);  // Kbest, L5a, L5b, Kplus, Kminus
  const SiteSensitivity& l3c = site("L3c");
  EXPECT_EQ(l3c.site_class, SiteClass::kPlantGeometry);
  EXPECT_TRUE(l3c.feasible) << l3c.verdict;
  EXPECT_NEAR(l3c.work_j, kbest.work_j, 1e-9 * kbest.work_j) << "moves the pin as Kbest does";
  EXPECT_EQ(l3c.rank, -1) << "plant geometry is never ranked";
  EXPECT_EQ(l3c.rank_angle, -1);
  const SiteSensitivity& kzero = site("Kzero");
  EXPECT_EQ(kzero.site_class, SiteClass::kPinSlider) << "it is in a joint point";
  EXPECT_FALSE(kzero.moves);
  EXPECT_EQ(kzero.gait_rms_rad_per_unit, 0.0);
  EXPECT_EQ(kzero.rank, -1) << "a site that moves nothing is dropped";
  EXPECT_NE(kzero.verdict.find("moves nothing"), std::string::npos) << kzero.verdict;
  EXPECT_EQ(site("Ltip").rank, -1);
}

TEST(ScreenSites, WorkPerCorrectionIsInvariantToTheStrokeSetting) {
  SensitivityOptions options;
  options.keep_series = false;
  const std::vector<PrimerSite> sites = ParseSites(Model().linkage(), "all", {Side::kLeft});
  const SensitivityResult a = Screen(sites, options);
  options.default_stroke_m = 8e-3;
  const SensitivityResult b = Screen(sites, options);
  int compared = 0;
  for (std::size_t k = 0; k < sites.size(); ++k) {
    const SiteSensitivity& x = a.sites[k];
    const SiteSensitivity& y = b.sites[k];
    if (!x.has_range && x.moves && !x.is_angle) {
      // The setting did change what it sets (the large-signal range of an unranged site).
      EXPECT_NE(x.range_max, y.range_max) << x.name;
    }
    if (!std::isfinite(x.work_j)) continue;
    ++compared;
    EXPECT_EQ(x.work_j, y.work_j) << x.name;
    EXPECT_EQ(x.stroke_needed, y.stroke_needed) << x.name;
    EXPECT_EQ(x.peak_force_n, y.peak_force_n) << x.name;
  }
  EXPECT_GT(compared, 15);
}

TEST(ScreenSites, WorkIsStrokeNeededTimesPeakForceAndTheRequirementIsStated) {
  const SensitivityResult r = Screen(Sites({"L5a", "L5b", "L6"}, Side::kLeft));
  const Requirement& q = r.requirement;
  EXPECT_TRUE(q.from_inertia);
  EXPECT_GT(q.roll_inertia_kgm2, Aerobat().parameters().body.inertia_kgm2[0]);
  EXPECT_DOUBLE_EQ(q.roll_moment_nm, q.roll_inertia_kgm2 * 6.0 * 10.0);
  EXPECT_NE(q.formula.find("I_xx * w0 * f"), std::string::npos);
  for (const SiteSensitivity& s : r.sites) {
    EXPECT_NEAR(s.authority_nm_per_unit, std::abs(s.wrench_per_unit[kRoll]), 0.0);
    EXPECT_NEAR(s.stroke_needed * s.authority_nm_per_unit, q.roll_moment_nm, 1e-15);
    EXPECT_NEAR(s.work_j, s.stroke_needed / s.per_si * s.peak_force_n, 1e-15);
    EXPECT_GE(s.peak_force_n, s.sampled_peak_force_n);
    EXPECT_GE(s.sampled_peak_force_n, s.load.cwiseAbs().maxCoeff());
    EXPECT_NE(s.verdict.find(s.name), std::string::npos);
  }
  SensitivityOptions set;
  set.requirement_nm = 2e-3;
  const SensitivityResult r2 = Screen(Sites({"L5a"}, Side::kLeft), set);
  EXPECT_FALSE(r2.requirement.from_inertia);
  EXPECT_EQ(r2.requirement.roll_moment_nm, 2e-3);
  EXPECT_NEAR(r2.sites[0].stroke_needed, r.sites[0].stroke_needed * 2e-3 / q.roll_moment_nm,
              1e-12 * r.sites[0].stroke_needed);
}

// Re-solved at p0 ± a tiny s_k (a tiny requirement), the cycle-mean roll moment changes by
// ±A_k s_k: the symmetric part of the large-signal moments matches the linear authority to
// 1e-4 relative, and the linearity measure (the quadratic part) shrinks in proportion to s_k.
TEST(ScreenSites, LargeSignalMomentAtASmallStepMatchesTheLinearAuthority) {
  SensitivityOptions options;
  const std::vector<PrimerSite> sites = Sites({"L3b", "L5a", "L5b", "L6", "L2a", "P1x"}, Side::kLeft);
  options.requirement_nm = 1e-7;
  const SensitivityResult r = Screen(sites, options);
  options.requirement_nm = 1e-8;
  const SensitivityResult r10 = Screen(sites, options);
  for (std::size_t k = 0; k < sites.size(); ++k) {
    const SiteSensitivity& s = r.sites[k];
    ASSERT_TRUE(s.closes_at_stroke) << s.name;
    const double a = s.wrench_per_unit[kRoll] * s.per_si;  // signed, per SI
    const double step = s.stroke_needed / s.per_si;
    const double symmetric = 0.5 * (s.moment_plus_nm - s.moment_minus_nm);
    EXPECT_NEAR(symmetric, a * step, 1e-4 * std::abs(a * step)) << s.name;
    EXPECT_LT(s.linearity, 1e-2) << s.name;
    EXPECT_NEAR(r10.sites[k].linearity / s.linearity, 0.1, 0.01) << s.name;
    // A large-signal point is a re-solved cycle (both wings): check one against
    // EvaluateWingCycle.
    ASSERT_FALSE(s.large_signal.empty());
    const LargeSignalPoint& lp = s.large_signal.back();
    VectorX p = Model().linkage().nominal_parameters();
    p[s.site.parameter] = lp.value / s.per_si;
    const WingCycle w = EvaluateWingCycle(Model(), Side::kLeft, p, options.num_samples);
    const WingCycle right = EvaluateWingCycle(Model(), Side::kRight,
                                              Model().linkage().nominal_parameters(),
                                              options.num_samples);
    ASSERT_EQ(lp.closes, w.termination == Termination::kConverged) << s.name;
    if (lp.closes) {
      EXPECT_NEAR(lp.wrench[kRoll], w.wrench[kRoll] + right.wrench[kRoll], 1e-12) << s.name;
    }
  }
}

// The optimizer's cheaper settings (SensitivityOptions::Optimizer(): 60 samples, 36 per cycle at
// p0 ± s_k, 20 per large-signal cycle, no curve F̂, no verdicts) keep the figures close to the
// defaults': A_k within 1 %, F̂ and W within 5 %, the linearity within 0.02, the same
// feasibility, and the large-signal roll moment change within 2 % (of itself or of M_req,
// whichever is larger) and the lift within 1 % at every point of a 5-point curve.
TEST(ScreenSites, OptimizerSettingsStayCloseToTheDefaults) {
  SensitivityOptions fine, cheap = SensitivityOptions::Optimizer();
  fine.keep_series = false;
  fine.large_signal_points = 5;
  cheap.large_signal_at_correction = false;  // the same 5 even points, compared one by one
                                             // (the reused curve: the next test)
  const std::vector<PrimerSite> sites = Sites({"L3b", "L5a", "L5b", "L6", "L5d"}, Side::kLeft);
  const SensitivityResult a = Screen(sites, fine), b = Screen(sites, cheap);
  const double m_req = a.requirement.roll_moment_nm;
  for (std::size_t k = 0; k < sites.size(); ++k) {
    const SiteSensitivity& x = a.sites[k];
    const SiteSensitivity& y = b.sites[k];
    EXPECT_NEAR(y.authority_nm_per_unit, x.authority_nm_per_unit, 0.01 * x.authority_nm_per_unit)
        << x.name;
    EXPECT_NEAR(y.peak_force_n, x.peak_force_n, 0.05 * x.peak_force_n) << x.name;
    EXPECT_NEAR(y.work_j, x.work_j, 0.05 * x.work_j) << x.name;
    if (std::isfinite(x.linearity)) {
      EXPECT_NEAR(y.linearity, x.linearity, 0.02) << x.name;
    }
    EXPECT_EQ(y.feasible, x.feasible) << x.name;
    EXPECT_TRUE(y.verdict.empty());
    ASSERT_EQ(y.large_signal.size(), 5u);
    for (int j = 0; j < 5; ++j) {
      const LargeSignalPoint& u = x.large_signal[j];
      const LargeSignalPoint& v = y.large_signal[j];
      ASSERT_EQ(u.closes, v.closes) << x.name << " point " << j;
      if (!u.closes) continue;
      const double change = std::abs(u.wrench[kRoll] - a.nominal_wrench[kRoll]);
      EXPECT_NEAR(v.wrench[kRoll], u.wrench[kRoll], 0.02 * std::max(m_req, change))
          << x.name << " point " << j;
      EXPECT_NEAR(v.wrench[kLift], u.wrench[kLift], 0.01 * std::abs(u.wrench[kLift]))
          << x.name << " point " << j;
      EXPECT_TRUE(std::isnan(v.peak_force_n));
      EXPECT_GT(u.peak_force_n, 0.0);
    }
  }
}

// The optimizer's curve (large_signal_at_correction): the range ends re-solved as the even
// curve's ends, p0 the nominal pass and p0 ± s_k the correction's own cycles, sorted.
TEST(ScreenSites, LargeSignalAtCorrectionReusesTheNominalAndCorrectionCycles) {
  SensitivityOptions even, reuse;
  even.keep_series = reuse.keep_series = false;
  even.large_signal_points = reuse.large_signal_points = 5;
  reuse.large_signal_at_correction = true;
  const std::vector<PrimerSite> sites = Sites({"L3b", "L5a", "L5b", "L6"}, Side::kLeft);
  const SensitivityResult a = Screen(sites, even), b = Screen(sites, reuse);
  for (std::size_t k = 0; k < sites.size(); ++k) {
    const SiteSensitivity& x = a.sites[k];
    const SiteSensitivity& y = b.sites[k];
    ASSERT_GE(y.large_signal.size(), 3u) << y.name;
    for (std::size_t j = 1; j < y.large_signal.size(); ++j) {
      EXPECT_LT(y.large_signal[j - 1].value, y.large_signal[j].value) << y.name;
    }
    for (int end : {0, 1}) {
      const LargeSignalPoint& u = end == 0 ? x.large_signal.front() : x.large_signal.back();
      const LargeSignalPoint& v = end == 0 ? y.large_signal.front() : y.large_signal.back();
      EXPECT_DOUBLE_EQ(v.value, u.value) << y.name;
      ASSERT_EQ(v.closes, u.closes) << y.name;
      if (!u.closes) continue;
      for (int c = 0; c < 6; ++c) {
        EXPECT_NEAR(v.wrench[c], u.wrench[c], 1e-12 * u.wrench.cwiseAbs().maxCoeff()) << y.name;
      }
      EXPECT_NEAR(v.peak_force_n, u.peak_force_n, 1e-12 * u.peak_force_n) << y.name;
    }
    int found = 0;
    for (const LargeSignalPoint& v : y.large_signal) {
      if (std::abs(v.value - y.value) < 1e-12 * y.value) {
        ++found;
        EXPECT_EQ(v.wrench, b.nominal_wrench) << y.name;
      }
      for (int sign : {1, -1}) {
        const double moment = sign > 0 ? y.moment_plus_nm : y.moment_minus_nm;
        if (std::isnan(moment) || std::abs(v.value - (y.value + sign * y.stroke_needed)) >
                                      1e-9 * y.stroke_needed) {
          continue;
        }
        ++found;
        EXPECT_NEAR(v.wrench[kRoll] - b.nominal_wrench[kRoll], moment, 1e-15) << y.name;
      }
    }
    // p0 and every state of the correction inside the range.
    int expected = 1;
    for (int sign : {1, -1}) {
      const double v = y.value + sign * y.stroke_needed;
      const double moment = sign > 0 ? y.moment_plus_nm : y.moment_minus_nm;
      expected += !std::isnan(moment) && v > y.range_min && v < y.range_max ? 1 : 0;
    }
    EXPECT_EQ(found, expected) << y.name;
    EXPECT_EQ(y.large_signal.size(), 2u + expected) << y.name;
  }
}

// F̂_k is the smooth peak over the nominal cycle and the cycles at p0 ± s_k (DESIGN.md), a
// state outside the primer range left out when the other is inside (sensitivity.h): rebuilt
// here from EvaluateWingCycle's loads, for sites with and without a range.
TEST(ScreenSites, PeakForceIsOverTheCycleAndTheCorrectionStates) {
  SensitivityOptions options;
  options.large_signal_points = 0;
  options.requirement_nm = 1.5e-2;  // large enough that some s_k leave their range
  const SensitivityResult r = Screen(Sites(CheckedSites(), Side::kLeft), options);
  const linkage::Mechanism& mech = Model().linkage().mechanism();
  int one_state = 0, two_states = 0;
  for (const SiteSensitivity& s : r.sites) {
    if (!std::isfinite(s.stroke_needed) || !s.moves) continue;
    const int pk = s.site.parameter;
    const linkage::Parameter& par = mech.parameters[pk];
    const VectorX& p0 = Model().linkage().nominal_parameters();
    bool reach[2];
    for (int j = 0; j < 2; ++j) {
      const double v = p0[pk] + (j == 0 ? 1 : -1) * s.stroke_needed / s.per_si;
      reach[j] = !par.has_primer() || (v >= *par.primer_min && v <= *par.primer_max);
    }
    if (!reach[0] && !reach[1]) reach[0] = reach[1] = true;
    std::vector<double> all(s.load.data(), s.load.data() + s.load.size());
    bool closes = true;
    std::vector<double> extra;
    for (int j = 0; j < 2; ++j) {
      if (!reach[j]) continue;
      VectorX p = p0;
      p[pk] += (j == 0 ? 1 : -1) * s.stroke_needed / s.per_si;
      const WingCycle c = EvaluateWingCycle(Model(), Side::kLeft, p, options.num_samples, pk);
      closes &= c.termination == Termination::kConverged;
      if (closes) extra.insert(extra.end(), c.load.data(), c.load.data() + c.load.size());
    }
    EXPECT_EQ(s.closes_at_stroke, closes) << s.name;
    if (closes) all.insert(all.end(), extra.begin(), extra.end());
    (reach[0] && reach[1] ? two_states : one_state) += closes ? 1 : 0;
    const Eigen::Map<const VectorX> loads(all.data(), static_cast<Eigen::Index>(all.size()));
    EXPECT_NEAR(s.peak_force_n, SmoothPeak(loads, options.peak_sharpness),
                1e-12 * s.peak_force_n) << s.name;
    const double max_abs = loads.cwiseAbs().maxCoeff();
    EXPECT_GE(s.peak_force_n, max_abs * (1 - 1e-12)) << s.name;
    EXPECT_NEAR(s.sampled_peak_force_n, max_abs, 1e-12 * max_abs) << s.name;
  }
  EXPECT_GT(two_states, 0);
  EXPECT_GT(one_state, 0) << "no site had one state out of its range: raise requirement_nm";
}

// The lift law follows the plant's circulation demand (sensitivity.h "Lift law"): with
// normal_velocity or linear_lift_slope the strip lift is a0 times a function of α, so the
// cycle-mean wrench is affine in a0 (equal second differences over a0 = 1, 2, 3 /rad) and moves
// with it; with the fit demand a0 plays no part.
TEST(EvaluateWingCycle, LiftFollowsThePlantsCirculationDemandLaw) {
  const VectorX p0 = Model().linkage().nominal_parameters();
  auto wrench = [&](aero::CirculationDemand law, double a0, std::string* label) {
    plant::PlantParameters parameters = plant::LoadPlant("aerobat");
    parameters.aero.unsteady_lift = true;
    parameters.aero.circulation_demand = law;
    parameters.aero.lift_slope_per_rad = a0;
    const plant::PlantModel pm(parameters);
    const SensitivityModel model(pm);
    if (label != nullptr) *label = model.reference().lift_law;
    return Wrench(EvaluateWingCycle(model, Side::kLeft, p0, 60).wrench);
  };
  for (aero::CirculationDemand law :
       {aero::CirculationDemand::kNormalVelocity, aero::CirculationDemand::kLinearLiftSlope}) {
    std::string label;
    const Wrench w1 = wrench(law, 1.0, &label), w2 = wrench(law, 2.0, nullptr),
                 w3 = wrench(law, 3.0, nullptr);
    EXPECT_NE(label.find(std::string(aero::ToString(law))), std::string::npos) << label;
    const double scale = w3.cwiseAbs().maxCoeff();
    EXPECT_GT((w2 - w1).cwiseAbs().maxCoeff(), 1e-3 * scale) << aero::ToString(law);
    EXPECT_LT((w3 - 2 * w2 + w1).cwiseAbs().maxCoeff(), 1e-12 * scale) << aero::ToString(law);
  }
  std::string label;
  const Wrench f1 = wrench(aero::CirculationDemand::kQuasiSteadyLift, 1.0, &label);
  EXPECT_EQ(f1, wrench(aero::CirculationDemand::kQuasiSteadyLift, 3.0, nullptr));
  EXPECT_NE(label.find("quasi_steady_lift"), std::string::npos) << label;
  // The default plant's lift is the fit (the screening as before: the plant's own quasi-steady
  // wrench, BothWingsMatchThePlantsAeroWrenchWithQuasiSteadyLift).
  EXPECT_EQ(f1, Wrench(EvaluateWingCycle(Model(), Side::kLeft, p0, 60).wrench));
}

// The held flight condition: the plant file's (the default model's, bit for bit) or a trim's
// cycle means, the body velocity along the flight path seen in body axes.
TEST(SensitivityModel, HoldsTheBodyAtAGivenFlightCondition) {
  const HeldFlight file = HeldFlight::FromPlant(Aerobat());
  const SensitivityModel same(Aerobat(), file);
  EXPECT_EQ(same.reference().v_B_mps, Model().reference().v_B_mps);
  EXPECT_EQ(same.reference().climb_speed_mps, 0.0);
  plant::TrimSummary trim;
  EXPECT_THROW(HeldFlight::FromTrim(trim), Error) << "an unusable trim";
  trim.termination = Termination::kConverged;
  trim.orbit_residual = 1e-10;
  trim.mean_speed_mps = 2.5;
  trim.flight_path_deg = -10.0;
  trim.mean_pitch_deg = 5.0;
  const HeldFlight held = HeldFlight::FromTrim(trim);
  const SensitivityModel model(Aerobat(), held);
  const ReferenceCondition& ref = model.reference();
  EXPECT_NE(ref.label.find("trim"), std::string::npos);
  EXPECT_NEAR(ref.pitch_rad, DegreesToRadians(5.0), 1e-15);
  const Vector3d v_W = ref.R_WB * ref.v_B_mps;
  const double g = DegreesToRadians(-10.0);
  EXPECT_NEAR(v_W[0], 2.5 * std::cos(g), 1e-14);
  EXPECT_NEAR(v_W[1], 0.0, 1e-14);
  EXPECT_NEAR(v_W[2], 2.5 * std::sin(g), 1e-14);  // descending
  EXPECT_NEAR(ref.forward_speed_mps, 2.5 * std::cos(g), 1e-14);
  // It is what the wings see: another condition, another wrench.
  const VectorX& p0 = Model().linkage().nominal_parameters();
  EXPECT_NE(EvaluateWingCycle(model, Side::kLeft, p0, 36).wrench,
            EvaluateWingCycle(Model(), Side::kLeft, p0, 36).wrench);
  HeldFlight bad = held;
  bad.speed_mps = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(SensitivityModel(Aerobat(), bad), Error);
}

TEST(SmoothPeak, BoundsTheSampledMaximumAndConvergesAsSharpnessGrows) {
  VectorX x(50);
  for (int i = 0; i < x.size(); ++i) x[i] = std::sin(0.37 * i) * (1.0 + 0.1 * i) - 0.3;
  const double max_abs = x.cwiseAbs().maxCoeff();
  const double rms = std::sqrt(x.squaredNorm() / x.size());
  double previous = std::numeric_limits<double>::infinity();
  for (double kappa : {1.0, 10.0, 100.0, 1000.0, 1e4}) {
    const double peak = SmoothPeak(x, kappa);
    EXPECT_GE(peak, max_abs) << kappa;
    EXPECT_LE(peak - max_abs, rms * std::log(2.0 * x.size()) / kappa * (1 + 1e-12)) << kappa;
    EXPECT_LE(peak, previous) << kappa;  // equal once the others underflow
    previous = peak;
  }
  EXPECT_NEAR(SmoothPeak(x, 1e4), max_abs, 1e-3 * max_abs);
  EXPECT_EQ(SmoothPeak(VectorX::Zero(4), 100.0), 0.0);
  EXPECT_THROW(SmoothPeak(VectorX(), 100.0), Error);
  EXPECT_THROW(SmoothPeak(x, 0.0), Error);
}

TEST(SmoothPeak, GradientMatchesFiniteDifferences) {
  VectorX x(12);
  for (int i = 0; i < x.size(); ++i) x[i] = 3.0 * std::cos(0.9 * i + 0.2) + 0.5;
  for (double kappa : {2.0, 20.0, 100.0}) {
    VectorX g;
    SmoothPeak(x, kappa, &g);
    auto f = [&](const VectorX& y) { return VectorX::Constant(1, SmoothPeak(y, kappa)); };
    EXPECT_TRUE(JacobianMatches(f, x, MatrixX(g.transpose()))) << kappa;
  }
}

TEST(SensitivityModel, SiteClassesComeFromTheMechanism) {
  const SensitivityModel& m = Model();
  EXPECT_EQ(m.site_class(Param("L4")), SiteClass::kRodLength);
  EXPECT_EQ(m.site_class(Param("L6")), SiteClass::kRodLength);
  EXPECT_EQ(m.site_class(Param("L5a")), SiteClass::kPinSlider);
  EXPECT_EQ(m.site_class(Param("L3b")), SiteClass::kPinSlider);
  EXPECT_EQ(m.site_class(Param("P8x")), SiteClass::kGroundPivot);
  EXPECT_EQ(m.site_class(Param("P1y")), SiteClass::kGroundPivot);
  EXPECT_EQ(m.site_class(Param("L1")), SiteClass::kCrankRadius);
  EXPECT_EQ(m.site_class(Param("L3c")), SiteClass::kPlantGeometry);
  EXPECT_EQ(m.site_class(Param("alpha3")), SiteClass::kPlantGeometry);
  EXPECT_EQ(m.site_class(Param("Ltip")), SiteClass::kNotAJoint);
}

// The closure margin at the nominal design is sin² of the solver's smallest transmission angle
// per dyad.
TEST(EvaluateClosure, IsTheSquaredSineOfTheSmallestTransmissionAngle) {
  const ClosureMargins c = EvaluateClosure(Model(), Model().linkage().nominal_parameters(), 120);
  ASSERT_EQ(c.dyad_margin.size(), 3u);
  EXPECT_TRUE(c.closes());
  for (std::size_t d = 0; d < 3; ++d) {
    EXPECT_NEAR(RadiansToDegrees(std::asin(std::sqrt(c.dyad_margin[d]))),
                c.dyad_min_transmission_deg[d], 1e-8);
  }
  EXPECT_EQ(c.margin, *std::min_element(c.dyad_margin.begin(), c.dyad_margin.end()));
}

// Lengthening rod 4 until loop B cannot close: the margin is continuous through the loss of
// assembly, changes sign exactly where the solver starts to fail, and ScreenDesign returns it
// without throwing on the far side.
TEST(EvaluateClosure, IsContinuousThroughTheLossOfAssemblyAndMatchesTheSolver) {
  const int l4 = Param("L4");
  const VectorX p0 = Model().linkage().nominal_parameters();
  auto at = [&](double value) {
    VectorX p = p0;
    p[l4] = value;
    return EvaluateClosure(Model(), p, 120);
  };
  double lo = p0[l4], hi = p0[l4] + 0.04;
  ASSERT_TRUE(at(lo).closes());
  ASSERT_FALSE(at(hi).closes());
  // Sweep: the sign of the margin is the solver's verdict everywhere.
  for (int i = 0; i <= 40; ++i) {
    const ClosureMargins c = at(lo + (hi - lo) * i / 40.0);
    EXPECT_EQ(c.margin > 0, c.closes()) << i << ": margin " << c.margin;
  }
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (lo + hi);
    (at(mid).closes() ? lo : hi) = mid;
  }
  const ClosureMargins inside = at(lo), outside = at(hi);
  EXPECT_GT(inside.margin, 0.0);
  EXPECT_LT(outside.margin, 0.0);
  EXPECT_LT(inside.margin - outside.margin, 1e-6) << "continuous at the boundary";
  // Farther out it keeps falling (a usable constraint value, not a flag).
  EXPECT_LT(at(hi + 0.01).margin, outside.margin);
  VectorX p = p0;
  p[l4] = hi + 0.01;
  DesignFigures f;
  ASSERT_NO_THROW(f = ScreenDesign(Model(), p, Sites({"L5a"}, Side::kLeft), SensitivityOptions{}));
  EXPECT_EQ(f.summary.termination, Termination::kInfeasible);
  EXPECT_LT(f.closure.margin, 0.0);
  EXPECT_TRUE(f.sites.empty());
  EXPECT_EQ(f.closure.dyad_margin.size(), 3u);
  const DesignFigures g = ScreenDesign(Model(), p0, Sites({"L5a", "L5b"}, Side::kLeft), {});
  EXPECT_TRUE(g.summary.IsUsable());
  EXPECT_GT(g.closure.margin, 0.0);
  ASSERT_EQ(g.sites.size(), 2u);
  EXPECT_GT(g.sites[1].work_j, 0.0);
}

TEST(ParseSites, AllListsEveryParameterPerSide) {
  const auto sites = ParseSites(Model().linkage(), "all", {Side::kLeft, Side::kRight});
  EXPECT_EQ(static_cast<int>(sites.size()), 2 * Model().num_parameters());
  EXPECT_EQ(sites.front().side, Side::kLeft);
  EXPECT_EQ(sites.back().side, Side::kRight);
  const auto two = ParseSites(Model().linkage(), "L5b,L3b", {Side::kRight});
  ASSERT_EQ(two.size(), 2u);
  EXPECT_EQ(two[0].parameter, Param("L5b"));
  EXPECT_EQ(two[1].side, Side::kRight);
}

TEST(ParseSites, BadNamesAreNamedWithTheValidOnes) {
  try {
    ParseSites(Model().linkage(), "L3b,L9,L3x", {Side::kLeft});
    FAIL() << "no throw";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'L9'"), std::string::npos) << m;
    EXPECT_NE(m.find("'L3x'"), std::string::npos) << m;
    EXPECT_NE(m.find("valid sites"), std::string::npos) << m;
    EXPECT_NE(m.find("L5a"), std::string::npos) << m;
  }
  EXPECT_THROW(ParseSites(Model().linkage(), "L3b,L3b", {Side::kLeft}), Error);
  EXPECT_THROW(ParseSites(Model().linkage(), "", {Side::kLeft}), Error);
  EXPECT_THROW(SideFromString("up"), Error);
}

TEST(SensitivityOptions, IsValidNamesFieldValueAndRule) {
  SensitivityOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why));
  o.num_samples = 4;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "SensitivityOptions: num_samples = 4, must be >= 16");
  o = {};
  o.peak_sharpness = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "SensitivityOptions: peak_sharpness = 0, must be > 0");
  o = {};
  o.large_signal_points = 1;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "SensitivityOptions: large_signal_points = 1, must be 0 or in [2, 1000]");
  SensitivityResult r;
  EXPECT_THROW(ScreenSites(Model(), {}, o, &r), Error);
}

TEST(WingtipPath, FollowsTheRadiusAtTheTipLength) {
  Eigen::Matrix2Xd path;
  ASSERT_TRUE(WingtipPath(Model(), Model().linkage().nominal_parameters(), 36, &path));
  ASSERT_EQ(path.cols(), 36);
  // The tip sweeps a large arc: tens of millimetres up and down over the cycle.
  EXPECT_GT(path.row(1).maxCoeff() - path.row(1).minCoeff(), 0.05);
}

}  // namespace
}  // namespace primer::sensitivity
