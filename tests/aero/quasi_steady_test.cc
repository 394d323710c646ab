#include "aero/quasi_steady.h"

#include <cmath>
#include <string>

#include <Eigen/Geometry>
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "common/error.h"
#include "support/derivative_check.h"

namespace primer::aero {
namespace {

// The fits evaluated in double precision by two routes (degrees converted here by hand):
// agreement to a few ulps.
constexpr double kCoefficientTolerance = 1e-12;
constexpr double kPiHere = 3.14159265358979323846;

double SinDeg(double deg) { return std::sin(deg * kPiHere / 180.0); }
double CosDeg(double deg) { return std::cos(deg * kPiHere / 180.0); }

TEST(QuasiSteadyCoefficients, DickinsonAtAFewAngles) {
  for (const double alpha_deg : {-10.0, 0.0, 20.0, 45.0, 90.0}) {
    SCOPED_TRACE(alpha_deg);
    const double cl_expected = 0.225 + 1.58 * SinDeg(2.13 * alpha_deg - 7.20);
    const double cd_expected = 1.92 - 1.55 * CosDeg(2.04 * alpha_deg - 9.82);
    double cl = 0, cd = 0;
    QuasiSteadyCoefficients(QuasiSteadyModel::kDickinson1999, alpha_deg * kPiHere / 180.0, &cl,
                            &cd);
    EXPECT_NEAR(cl, cl_expected, kCoefficientTolerance);
    EXPECT_NEAR(cd, cd_expected, kCoefficientTolerance);
  }
  // Hand values: at 45° CL = 0.225 + 1.58 sin(88.65°) = 1.804561..., CD = 1.92 - 1.55
  // cos(81.98°) = 1.703746...
  double cl = 0, cd = 0;
  QuasiSteadyCoefficients(QuasiSteadyModel::kDickinson1999, kPiHere / 4.0, &cl, &cd);
  EXPECT_NEAR(cl, 1.8045612, 1e-6);
  EXPECT_NEAR(cd, 1.7037459, 1e-6);
}

TEST(QuasiSteadyCoefficients, AerobatLoadCellAtAFewAngles) {
  for (const double alpha_deg : {-10.0, 0.0, 20.0, 45.0, 90.0}) {
    SCOPED_TRACE(alpha_deg);
    const double cl_expected = -0.4802 + 6.5892 * SinDeg(2.4974 * alpha_deg - 6.3210);
    const double cd_expected = 2.2481 - 1.7594 * CosDeg(2.4843 * alpha_deg - 9.3407);
    double cl = 0, cd = 0;
    QuasiSteadyCoefficients(QuasiSteadyModel::kAerobatLoadCell, alpha_deg * kPiHere / 180.0, &cl,
                            &cd);
    EXPECT_NEAR(cl, cl_expected, kCoefficientTolerance);
    EXPECT_NEAR(cd, cd_expected, kCoefficientTolerance);
  }
  // Hand value at 0°: CL = -0.4802 + 6.5892 sin(-6.321°) = -1.205662...
  double cl = 0, cd = 0;
  QuasiSteadyCoefficients(QuasiSteadyModel::kAerobatLoadCell, 0.0, &cl, &cd);
  EXPECT_NEAR(cl, -1.2056618, 1e-6);
}

TEST(QuasiSteadyModel, StringsRoundTripAndBadTextThrows) {
  for (const QuasiSteadyModel m :
       {QuasiSteadyModel::kDickinson1999, QuasiSteadyModel::kAerobatLoadCell}) {
    EXPECT_EQ(QuasiSteadyModelFromString(ToString(m)), m);
  }
  EXPECT_EQ(ToString(QuasiSteadyModel::kDickinson1999), "dickinson1999");
  try {
    QuasiSteadyModelFromString("dickinson");
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("quasi_steady_model 'dickinson' is not one of"),
              std::string::npos)
        << e.what();
  }
}

TEST(StripKinematics, AngleOfAttackFromChordwiseAndNormalComponents) {
  double speed = 0, alpha = 0;
  // Moving forward and down: air from below, positive α.
  StripKinematics(Vector3d(3.0, 0.7, -1.0), 0.0, &speed, &alpha);
  EXPECT_NEAR(speed, std::sqrt(10.0), 1e-14);  // spanwise component ignored
  EXPECT_NEAR(alpha, std::atan2(1.0, 3.0), 1e-14);
  // Moving backward (reversed flow) and up.
  StripKinematics(Vector3d(-2.0, 0.0, 1.0), 0.0, &speed, &alpha);
  EXPECT_NEAR(alpha, std::atan2(-1.0, -2.0), 1e-14);
}

TEST(QuasiSteadyStripForce, LiftIsNormalToTheFlowAndDragAlongIt) {
  const double rho = 1.2, area = 0.003;
  const Vector3d v(2.5, 0.4, -1.2);
  const Vector3d f = QuasiSteadyStripForce(QuasiSteadyModel::kDickinson1999, rho, area, v);
  const Vector3d v_chord(v.x(), 0.0, v.z());
  const double speed = v_chord.norm();
  const double alpha = std::atan2(-v.z(), v.x());
  double cl = 0, cd = 0;
  QuasiSteadyCoefficients(QuasiSteadyModel::kDickinson1999, alpha, &cl, &cd);
  const double q = 0.5 * rho * speed * speed * area;
  const Vector3d drag_dir = -v_chord / speed;
  const Vector3d lift_dir = Vector3d::UnitY().cross(drag_dir);
  EXPECT_NEAR(f.dot(drag_dir), q * cd, 1e-12);
  EXPECT_NEAR(f.dot(lift_dir), q * cl, 1e-12);
  EXPECT_EQ(f.y(), 0.0);
  EXPECT_GT(lift_dir.z(), 0.0);  // air from below lifts toward +z
}

TEST(QuasiSteadyStripForce, ReversedFlowIsTheMirroredAirfoil) {
  // Air arriving at the trailing edge (vx < 0): the strip is the airfoil mirrored about its
  // mid-chord (x -> -x), so the force is the forward-flow force of the mirrored velocity,
  // mirrored back: F(-vx, vz) = (-Fx, Fz)(vx, vz). The fit sees the reflected angle.
  for (const double vz : {-1.2, -0.1, 0.3, 2.0}) {
    SCOPED_TRACE(vz);
    const Vector3d forward(2.5, 0.0, vz), reversed(-2.5, 0.0, vz);
    const Vector3d f = QuasiSteadyStripForce(QuasiSteadyModel::kDickinson1999, 1.2, 0.003,
                                             forward);
    const Vector3d g = QuasiSteadyStripForce(QuasiSteadyModel::kDickinson1999, 1.2, 0.003,
                                             reversed);
    EXPECT_NEAR(g.x(), -f.x(), 1e-14);
    EXPECT_NEAR(g.z(), f.z(), 1e-14);
    const StripFlow<double> flow = ClassifyStripFlow(reversed, kDefaultRegularizationSpeed);
    EXPECT_TRUE(flow.reversed);
    EXPECT_EQ(flow.lift_sign, -1.0);
    EXPECT_NEAR(flow.fit_alpha, std::atan2(-vz, 2.5), 1e-12);  // ε = 1e-6 regularization
  }
  // A plate moving down and backward is pushed up (lift and drag both up here), not down as the
  // unreflected fit at α near 180° would give.
  const Vector3d down_back(-3.0, 0.0, -0.5);
  EXPECT_GT(QuasiSteadyStripForce(QuasiSteadyModel::kDickinson1999, 1.2, 0.003, down_back).z(),
            0.0);
  EXPECT_FALSE(ClassifyStripFlow(Vector3d(0.0, 0.0, -1.0), 1e-6).reversed);
}

TEST(QuasiSteadyStripForce, ZeroRelativeVelocityIsFiniteAndSmooth) {
  using Jet = ceres::Jet<double, 3>;
  const Vector3<Jet> v(Jet(0.0, 0), Jet(0.0, 1), Jet(0.0, 2));
  const Vector3<Jet> f = QuasiSteadyStripForce(QuasiSteadyModel::kDickinson1999, 1.225, 0.003, v);
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(std::isfinite(f[i].a));
    EXPECT_NEAR(f[i].a, 0.0, 1e-8);
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(std::isfinite(f[i].v[k]));
  }
  // And the double path agrees with the limit: the force vanishes with the velocity.
  const Vector3d small = QuasiSteadyStripForce(QuasiSteadyModel::kDickinson1999, 1.225, 0.003,
                                               Vector3d(1e-4, 0.0, -1e-4));
  EXPECT_LT(small.norm(), 1e-8);
}

}  // namespace
}  // namespace primer::aero
