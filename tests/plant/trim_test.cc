// Shooting and Floquet machinery on a system with a closed-form periodic orbit, the reduced
// coordinates and the option checks. The Aerobat's own trim is in trim_aerobat_test.cc
// (label "slow").

#include "plant/trim.h"

#include <cmath>
#include <complex>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/units.h"
#include "plant/plant_io.h"

namespace primer::plant {
namespace {

// x'' + 2 ζ ω x' + ω² x = F cos(Ω t), integrated by RK4 over T = 2π/Ω. The map is affine, so
// its Jacobian is the RK4 propagator of the homogeneous part (exact, propagated alongside).
class ForcedOscillator : public ShootingProblem {
 public:
  static constexpr double kOmega = 2.0 * kPi * 1.3, kZeta = 0.1, kForcing = 2.0;
  static constexpr double kDrive = 2.0 * kPi;  // Ω: period 1 s
  static constexpr int kSteps = 2000;
  int num_unknowns() const override { return 2; }
  int num_residuals() const override { return 2; }
  bool Evaluate(const VectorX& z, VectorX* residual, MatrixX* jacobian,
                std::string*) const override {
    Eigen::Vector2d x = z;
    Eigen::Matrix2d phi = Eigen::Matrix2d::Identity();
    Eigen::Matrix2d a;
    a << 0.0, 1.0, -kOmega * kOmega, -2.0 * kZeta * kOmega;
    const double period = 2.0 * kPi / kDrive, dt = period / kSteps;
    auto f = [&](double t, const Eigen::Vector2d& s) {
      return Eigen::Vector2d(a * s + Eigen::Vector2d(0.0, kForcing * std::cos(kDrive * t)));
    };
    for (int k = 0; k < kSteps; ++k) {
      const double t = k * dt;
      const Eigen::Vector2d k1 = f(t, x), k2 = f(t + dt / 2, x + dt / 2 * k1),
                            k3 = f(t + dt / 2, x + dt / 2 * k2), k4 = f(t + dt, x + dt * k3);
      x += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      const Eigen::Matrix2d p1 = a * phi, p2 = a * (phi + dt / 2 * p1),
                            p3 = a * (phi + dt / 2 * p2), p4 = a * (phi + dt * p3);
      phi += dt / 6 * (p1 + 2 * p2 + 2 * p3 + p4);
    }
    *residual = x - z;
    if (jacobian != nullptr) *jacobian = phi - Eigen::Matrix2d::Identity();
    return true;
  }
  // The steady response x = Re(H F e^{iΩt}), H = 1/(ω² - Ω² + 2iζωΩ), at t = 0.
  static Eigen::Vector2d ClosedFormOrbit() {
    const std::complex<double> h =
        1.0 / std::complex<double>(kOmega * kOmega - kDrive * kDrive, 2 * kZeta * kOmega * kDrive);
    const std::complex<double> x0 = h * kForcing;
    const std::complex<double> v0 = std::complex<double>(0.0, kDrive) * x0;
    return Eigen::Vector2d(x0.real(), v0.real());
  }
};

// RK4 at 2000 steps per period: error ~ (ω dt)⁴ ~ 1e-11, far below the tolerances.
constexpr double kOrbitTolerance = 1e-6;
constexpr double kMultiplierTolerance = 1e-6;

TEST(Shooting, FindsTheForcedOscillatorsClosedFormOrbit) {
  ForcedOscillator problem;
  VectorX z = VectorX::Zero(2);
  const ShootingSummary s = SolveShooting(problem, ShootingOptions(), &z);
  EXPECT_EQ(s.termination, Termination::kConverged) << s.message << " " << s.backend_status;
  EXPECT_LE(s.final_max_residual, 1e-10);
  const Eigen::Vector2d exact = ForcedOscillator::ClosedFormOrbit();
  EXPECT_NEAR(z[0], exact[0], kOrbitTolerance);
  EXPECT_NEAR(z[1], exact[1], kOrbitTolerance);
  EXPECT_GT(std::abs(exact[0]), 1e-3);  // a non-trivial orbit
}

TEST(Shooting, OscillatorMultipliersAreExpOfTheEigenvaluesTimesThePeriod) {
  ForcedOscillator problem;
  VectorX z = ForcedOscillator::ClosedFormOrbit(), r;
  MatrixX j;
  ASSERT_TRUE(problem.Evaluate(z, &r, &j, nullptr));
  const MatrixX monodromy = j + MatrixX::Identity(2, 2);
  const std::vector<FloquetMode> modes =
      AnalyzeFloquet(monodromy, {"position", "velocity"}, MatrixX());
  ASSERT_EQ(modes.size(), 2u);
  const double w = ForcedOscillator::kOmega, zeta = ForcedOscillator::kZeta;
  const std::complex<double> lambda(-zeta * w, w * std::sqrt(1 - zeta * zeta));
  const std::complex<double> mu = std::exp(lambda * 1.0);  // T = 1 s
  for (const FloquetMode& m : modes) {
    const std::complex<double> expected = m.multiplier.imag() >= 0 ? mu : std::conj(mu);
    EXPECT_NEAR(std::abs(m.multiplier - expected), 0.0, kMultiplierTolerance);
    EXPECT_EQ(m.stability, "stable");
    EXPECT_NEAR(m.cycles_to_double, std::log(2.0) / (-zeta * w), 1e-6);
    EXPECT_NE(m.name.find("decaying oscillation"), std::string::npos) << m.name;
    EXPECT_NEAR(m.eigenvector.norm(), 1.0, 1e-12);
  }
}

TEST(Shooting, AnOverDeterminedProblemWithoutASolutionEndsAtItsLeastResidual) {
  // r(z) = (z - 1, z + 1): least squares z = 0 with max |r| = 1.
  class NoSolution : public ShootingProblem {
   public:
    int num_unknowns() const override { return 1; }
    int num_residuals() const override { return 2; }
    bool Evaluate(const VectorX& z, VectorX* r, MatrixX* j, std::string*) const override {
      *r = Eigen::Vector2d(z[0] - 1.0, z[0] + 1.0);
      if (j != nullptr) *j = Eigen::Vector2d(1.0, 1.0);
      return true;
    }
  } problem;
  VectorX z = VectorX::Constant(1, 3.0);
  const ShootingSummary s = SolveShooting(problem, ShootingOptions(), &z);
  EXPECT_EQ(s.termination, Termination::kNoProgress);
  EXPECT_NEAR(z[0], 0.0, 1e-8);
  EXPECT_NEAR(s.final_max_residual, 1.0, 1e-8);
  EXPECT_NE(s.message.find("no periodic orbit"), std::string::npos) << s.message;
}

TEST(Shooting, NamesAModeByItsParticipationNotByUnits) {
  // A one-way coupling: state 0 (fast decay) drives state 1 (slow decay) with a large gain,
  // so mode 0's right eigenvector is mostly state 1 but its participation is state 0's.
  MatrixX m(2, 2);
  m << 0.01, 0.0, 100.0, 0.5;
  const std::vector<FloquetMode> modes = AnalyzeFloquet(m, {"primer", "wake"}, MatrixX());
  ASSERT_EQ(modes.size(), 2u);
  EXPECT_NEAR(modes[0].magnitude, 0.5, 1e-12);
  EXPECT_EQ(modes[0].dominant.front().first, "wake");
  EXPECT_NEAR(modes[1].magnitude, 0.01, 1e-12);
  EXPECT_EQ(modes[1].dominant.front().first, "primer");
  EXPECT_NEAR(modes[1].dominant.front().second, 1.0, 1e-12);
}

TEST(Shooting, RejectsBadOptions) {
  ForcedOscillator problem;
  VectorX z = VectorX::Zero(2);
  ShootingOptions o;
  o.residual_tolerance = 0.0;
  try {
    SolveShooting(problem, o, &z);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("field 'residual_tolerance': must be > 0, got 0"),
              std::string::npos)
        << e.what();
  }
  VectorX wrong = VectorX::Zero(3);
  EXPECT_THROW(SolveShooting(problem, ShootingOptions(), &wrong), Error);
}

TEST(TrimOptions, NamesTheBrokenField) {
  TrimOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid(&why)) << why;
  o.speed_mps = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "TrimOptions: field 'speed_mps': must be > 0, got -1");
  o = TrimOptions();
  o.guesses[1].pitch_deg = 95.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "TrimOptions: field 'guesses[1].pitch_deg': must be < 90, got 95");
  o = TrimOptions();
  o.shooting.max_iterations = 0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "TrimOptions: field 'shooting.max_iterations': must be >= 1, got 0");
  o = TrimOptions();
  o.guesses.clear();
  EXPECT_FALSE(o.IsValid(&why));
}

TEST(TrimOptions, FieldListRoundTripsThroughJsonAndYaml) {
  TrimOptions o;
  o.speed_mps = 4.25;
  o.guesses = {{3.5, -41.0, -12.5}};
  o.shooting.max_iterations = 7;
  o.floquet = false;
  const nlohmann::json json = FieldsToJson(o);
  TrimOptions from_json;
  FieldsFromJson(json, "trim options", &from_json);
  EXPECT_EQ(FieldsToJson(from_json), json);
  EXPECT_EQ(from_json.guesses[0].pitch_deg, -12.5);
  TrimOptions from_yaml;
  ReadFields(ParseYaml(json.dump(), "t.yaml"), "t.yaml", "", &from_yaml);
  EXPECT_EQ(FieldsToJson(from_yaml), json);
  // The default's free speed (NaN) survives as null.
  TrimOptions free_speed;
  FieldsFromJson(FieldsToJson(TrimOptions()), "trim options", &free_speed);
  EXPECT_TRUE(std::isnan(free_speed.speed_mps));
}

const PlantModel& Aerobat() {
  static const PlantModel* model = new PlantModel(LoadPlant("aerobat"));
  return *model;
}

TEST(ReducedCoordinates, RetractAndLocalAreInverseAndKeepTheAeroInvariant) {
  const PlantModel& model = Aerobat();
  const ReducedCoordinates rc(model);
  EXPECT_EQ(rc.size(), 11 + 2 * model.num_sites() + 2 * model.aero().num_strips());
  EXPECT_EQ(static_cast<int>(rc.names().size()), rc.size());
  const VectorX x0 = model.InitialState();
  VectorX d(rc.size());
  for (int i = 0; i < rc.size(); ++i) d[i] = 1e-3 * std::sin(1.0 + 0.7 * i);
  const VectorX x = rc.Retract(x0, d);
  EXPECT_NEAR(x.segment<4>(StateLayout::kAttitude).norm(), 1.0, 1e-15);
  // Round-off of the quaternion product and division (values up to ~1): a few ulps.
  EXPECT_LT((rc.Local(x0, x) - d).lpNorm<Eigen::Infinity>(), 1e-14);
  // G̃ = P (A1 g1 + A2 g2) holds for the perturbation (x0's aero states are zero).
  const aero::UnsteadyLiftModel& ul = model.aero().unsteady();
  const int n = ul.num_stations(), a = model.layout().aero;
  const VectorX g = ul.collocation_inverse() * (ul.options().wagner.a1 * x.segment(a + n, n) +
                                                ul.options().wagner.a2 * x.segment(a + 2 * n, n));
  EXPECT_LT((x.segment(a, n) - g).lpNorm<Eigen::Infinity>(), 1e-14);
  // The mirror is an involution.
  const MatrixX m = ReducedMirror(model);
  EXPECT_EQ((m * m - MatrixX::Identity(rc.size(), rc.size())).lpNorm<Eigen::Infinity>(), 0.0);
}

TEST(Trim, RefusesAStandAndAPeriodThatIsNotWholeSteps) {
  PlantOptions options;
  options.time_step_s = 3e-4;  // 0.1 s / 3e-4 s is not whole
  try {
    Trim(Aerobat(), options, TrimOptions());
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a whole number of time steps"), std::string::npos)
        << e.what();
  }
  options = PlantOptions();
  options.stand.kind = StandKind::kWindTunnel;
  options.stand.freestream_speed_mps = 3.0;
  EXPECT_THROW(Trim(Aerobat(), options, TrimOptions()), Error);
}

TEST(TrimmedPlantFile, RoundTripsTheTrimmedStateThroughAPlantFile) {
  // A trim-shaped state with every field the file must carry: descending velocity, pitch,
  // pitch rate, regulated crank, non-zero aero states.
  const PlantModel& model = Aerobat();
  TrimSummary trim;
  trim.termination = Termination::kConverged;
  VectorX x = model.InitialState();
  x.segment<3>(StateLayout::kVelocity) = Vector3d(2.6, 0.0, -4.1);
  x.segment<4>(StateLayout::kAttitude) = QuaternionFromAttitude(0.0, DegreesToRadians(-25.7), 0.0);
  x[StateLayout::kBodyRate + 1] = 8.95;
  for (int i = 0; i < model.aero().num_states(); ++i) {
    x[model.layout().aero + i] = 0.1 * std::sin(0.3 * i + 0.2);
  }
  trim.initial_state = x;
  const std::string text = TrimmedPlantFile("aerobat", model, trim);
  EXPECT_NE(text.find("aero_state"), std::string::npos);
  EXPECT_NE(text.find("vertical_speed_mps"), std::string::npos);
  const PlantModel back(ParsePlant(text, "trim.yaml"));
  EXPECT_EQ(back.parameters().name, "aerobat_trim");
  const VectorX y = back.InitialState();
  // Degrees in the file: the pitch goes rad -> deg -> rad (a few ulps).
  EXPECT_LT((y - x).lpNorm<Eigen::Infinity>(), 1e-14) << (y - x).transpose();
}

TEST(TrimmedPlantFile, AWrongNumberOfAeroStatesIsRefused) {
  PlantParameters p = LoadPlant("aerobat");
  p.initial.aero_state = {0.1, 0.2};
  try {
    PlantModel model(p);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("initial.aero_state has 2 values, must have 48"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace primer::plant
