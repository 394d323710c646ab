#include "sensitivity/sensitivity.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/units.h"
#include "linkage/linkage.h"
#include "plant/plant_dynamics.h"
#include "plant/plant_io.h"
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
    options.linear_range = false;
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

// Scores settle with the samples per cycle: from 90 samples on they stay within 1 % of a
// 720-sample reference, for every site that moves the wing.
TEST(ScreenSites, ScoresAreInvariantToSamplesPerCycleFrom90) {
  constexpr double kRelative = 0.01;
  SensitivityOptions options;
  options.linear_range = false;
  options.num_samples = 720;
  const std::vector<PrimerSite> sites =
      ParseSites(Model().linkage(), "all", {Side::kLeft});
  const SensitivityResult reference = Screen(sites, options);
  for (int n : {90, 120, 180, 360}) {
    options.num_samples = n;
    const SensitivityResult r = Screen(sites, options);
    for (std::size_t k = 0; k < sites.size(); ++k) {
      const SiteSensitivity& a = r.sites[k];
      const SiteSensitivity& b = reference.sites[k];
      if (b.power_w == 0.0) continue;
      EXPECT_NEAR(a.score_roll_per_w, b.score_roll_per_w, kRelative * b.score_roll_per_w)
          << a.name << " at " << n << " samples";
      EXPECT_NEAR(a.score_gait_per_w, b.score_gait_per_w, kRelative * b.score_gait_per_w)
          << a.name << " at " << n << " samples";
      EXPECT_NEAR(a.power_w, b.power_w, kRelative * b.power_w) << a.name << " at " << n;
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
      EXPECT_EQ(s.power_w, 0.0) << s.name;
      EXPECT_EQ(s.wrench_per_unit.cwiseAbs().maxCoeff(), 0.0) << s.name;
      EXPECT_EQ(s.score_roll_per_w, 0.0) << s.name;
      EXPECT_EQ(s.score_gait_per_w, 0.0) << s.name;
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
    EXPECT_NEAR(b.power_w, a.power_w, kRoundOff * a.power_w) << a.name;
    EXPECT_EQ(b.gait_rms_rad_per_unit, a.gait_rms_rad_per_unit) << a.name;
    EXPECT_NEAR(b.score_roll_per_w, a.score_roll_per_w, kRoundOff * a.score_roll_per_w);
  }
  // The symmetric nominal flight has no side force, roll or yaw moment.
  const double lift = std::abs(r.nominal_wrench[kLift]);
  ASSERT_GT(lift, 0.0);
  for (int c : {kSideForce, kRoll, kYaw}) EXPECT_NEAR(r.nominal_wrench[c], 0.0, 1e-12 * lift);
}

TEST(ScreenSites, RanksOrderTheScores) {
  const SensitivityResult r = Screen(ParseSites(Model().linkage(), "all", {Side::kLeft}));
  std::vector<int> roll(r.sites.size()), gait(r.sites.size());
  for (const SiteSensitivity& s : r.sites) {
    ASSERT_GE(s.rank_roll, 1);
    roll[s.rank_roll - 1] = static_cast<int>(&s - r.sites.data());
    gait[s.rank_gait - 1] = static_cast<int>(&s - r.sites.data());
  }
  for (std::size_t i = 1; i < roll.size(); ++i) {
    EXPECT_GE(r.sites[roll[i - 1]].score_roll_per_w, r.sites[roll[i]].score_roll_per_w);
    EXPECT_GE(r.sites[gait[i - 1]].score_gait_per_w, r.sites[gait[i]].score_gait_per_w);
  }
}

TEST(ScreenSites, LinearRangeBracketsTheTolerance) {
  SensitivityOptions options;
  const SensitivityResult r = Screen(Sites({"L3b", "L5a", "L5b", "L6"}, Side::kLeft), options);
  const VectorX& p0 = Model().linkage().nominal_parameters();
  const Wrench nominal = EvaluateWingCycle(Model(), Side::kLeft, p0, options.num_samples).wrench;
  for (const SiteSensitivity& s : r.sites) {
    ASSERT_TRUE(std::isfinite(s.linear_range)) << s.name;
    ASSERT_GT(s.linear_range, 0.0) << s.name;
    ASSERT_LE(s.linear_range, s.stroke) << s.name;
    // Inside the range the roll moment is within 10 % of the linear prediction.
    const double stroke = s.linear_range / s.per_si;
    for (double sign : {1.0, -1.0}) {
      VectorX p = p0;
      p[s.site.parameter] += sign * stroke;
      const WingCycle wc = EvaluateWingCycle(Model(), Side::kLeft, p, options.num_samples);
      ASSERT_EQ(wc.termination, Termination::kConverged) << s.name;
      const double predicted = sign * stroke * s.wrench_per_unit[kRoll] * s.per_si;
      EXPECT_LE(std::abs(wc.wrench[kRoll] - nominal[kRoll] - predicted),
                options.linear_range_tolerance * std::abs(predicted))
          << s.name;
    }
  }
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
  o.control_period_s = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "SensitivityOptions: control_period_s = 0, must be > 0");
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
