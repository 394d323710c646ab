#include "linkage/gait.h"

#include <cmath>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/units.h"
#include "linkage/mechanism_io.h"
#include "test_mechanisms.h"

namespace primer::linkage {
namespace {

TEST(Gait, SamplesStartAtTheGivenAngleAndStepForwardOverOneRevolution) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage);
  Gait gait;
  GaitOptions options;
  options.num_samples = 8;
  const GaitSummary s = ComputeGait(linkage, linkage.nominal_parameters(), options, &ws, &gait);
  ASSERT_TRUE(s.IsUsable()) << s.FullReport();
  for (int i = 0; i < 8; ++i) {
    EXPECT_DOUBLE_EQ(gait.crank_angle[i], -kPi / 2 + 2 * kPi * i / 8);
  }
  EXPECT_EQ(s.num_samples_solved, 8);
  EXPECT_EQ(gait.d_angle.rows(), 8 * linkage.num_angles());
}

TEST(Gait, AgreesWithSingleSolvesAndFillsDerivativeRows) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage), single(linkage);
  Gait gait;
  GaitOptions options;
  options.num_samples = 36;
  const VectorX p = linkage.nominal_parameters();
  ASSERT_TRUE(ComputeGait(linkage, p, options, &ws, &gait).IsUsable());
  const int na = linkage.num_angles();
  for (int i = 0; i < 36; i += 7) {
    ASSERT_EQ(Solve(linkage, p, gait.crank_angle[i], options.crank_rate, 0, true, &single),
              Termination::kConverged);
    for (int a = 0; a < na; ++a) {
      // Not bitwise: the single solve unwraps angles near a different previous solution.
      EXPECT_NEAR(gait.angle(i, a), single.angle(a), 1e-13);
      EXPECT_NEAR(gait.rate(i, a), single.rate(a), 1e-10);
      EXPECT_LT((gait.d_angle.row(i * na + a) - single.d_angle(a)).norm(), 1e-9);
      EXPECT_LT((gait.d_rate.row(i * na + a) - single.d_rate(a)).norm(), 1e-7);
    }
  }
}

TEST(Gait, AerobatGaitIsTheFlapAndFoldCycle) {
  // Qualitative facts of aerobat-model.md §1: a large shoulder stroke, mostly below the
  // horizontal; the handwing folds (elbow flexion changes sign of motion) within the cycle.
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage);
  Gait gait;
  ASSERT_TRUE(ComputeGait(linkage, linkage.nominal_parameters(), {}, &ws, &gait).IsUsable());
  const auto shoulder = gait.angle.col(linkage.AngleIndex("shoulder"));
  const auto elbow = gait.angle.col(linkage.AngleIndex("elbow"));
  const double stroke = RadiansToDegrees(shoulder.maxCoeff() - shoulder.minCoeff());
  EXPECT_GT(stroke, 30.0);
  EXPECT_LT(RadiansToDegrees(shoulder.mean()), 0.0);  // mostly below horizontal
  EXPECT_GT(RadiansToDegrees(elbow.maxCoeff() - elbow.minCoeff()), 10.0);
}

TEST(Gait, FailureIsAStatusWithSampleAngleAndGroup) {
  Mechanism m = testing::TestMechanism("fourbar");
  ApplyOverride("a=40", &m);
  ApplyOverride("c=35", &m);
  m.reference_crank_angle = kPi;  // assembles there (90 mm apart, reach 95), not at 0 (10 < 25)
  const Linkage linkage(m);
  LinkageWorkspace ws(linkage);
  Gait gait;
  GaitOptions options;
  options.start_crank_angle = kPi;
  const GaitSummary s = ComputeGait(linkage, linkage.nominal_parameters(), options, &ws, &gait);
  EXPECT_EQ(s.termination, Termination::kInfeasible);
  EXPECT_FALSE(s.IsUsable());
  EXPECT_GT(s.failed_sample, 0);
  EXPECT_NEAR(s.failed_crank_deg, 180.0 + s.failed_sample, 1e-9);
  EXPECT_NE(s.failed_group.find("dyad coupler-rocker"), std::string::npos);
  EXPECT_NE(s.BriefReport().find("cannot close at crank angle"), std::string::npos)
      << s.BriefReport();
}

TEST(Gait, TransmissionAngleIsTheAcuteAngleBetweenTheDyadLinks) {
  const Linkage linkage(testing::TestMechanism("fourbar"));
  LinkageWorkspace ws(linkage);
  Gait gait;
  GaitOptions options;
  options.num_samples = 90;
  const GaitSummary s = ComputeGait(linkage, linkage.nominal_parameters(), options, &ws, &gait);
  ASSERT_TRUE(s.IsUsable());
  const int coupler = linkage.AngleIndex("coupler"), rocker = linkage.AngleIndex("rocker");
  for (int i = 0; i < 90; ++i) {
    // Coupler points from crank tip to J; rocker from C to J: the angle between the links.
    const double mu = std::abs(std::sin(gait.angle(i, coupler) - gait.angle(i, rocker)));
    EXPECT_NEAR(gait.transmission_deg(i, 0), RadiansToDegrees(std::asin(mu)), 1e-9);
  }
  EXPECT_NEAR(s.min_transmission_angle_deg, gait.transmission_deg.minCoeff(), 1e-12);
}

TEST(Gait, InvalidOptionsThrow) {
  const Linkage linkage(testing::TestMechanism("fourbar"));
  LinkageWorkspace ws(linkage);
  Gait gait;
  GaitOptions options;
  options.num_samples = 1;
  try {
    ComputeGait(linkage, linkage.nominal_parameters(), options, &ws, &gait);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "GaitOptions: field 'num_samples': must be >= 2, got 1");
  }
}

}  // namespace
}  // namespace primer::linkage
