#include "control/jet_code.h"

#include <cstdlib>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "common/error.h"
#include "control/plant_predictor.h"
#include "plant/plant_io.h"
#include "plant/simulate.h"

namespace primer::control {
namespace {

using plant::StateLayout;

constexpr JetCode kCodes[] = {JetCode::kBaseline, JetCode::kAvx2, JetCode::kAvx512};

// Sets PRIMER_JET_CODE for one scope and restores what was there.
class ScopedJetCodeVariable {
 public:
  explicit ScopedJetCodeVariable(const char* value) {
    if (const char* old = std::getenv("PRIMER_JET_CODE")) saved_ = old;
    if (value) {
      ::setenv("PRIMER_JET_CODE", value, 1);
    } else {
      ::unsetenv("PRIMER_JET_CODE");
    }
  }
  ~ScopedJetCodeVariable() {
    if (saved_) {
      ::setenv("PRIMER_JET_CODE", saved_->c_str(), 1);
    } else {
      ::unsetenv("PRIMER_JET_CODE");
    }
  }

 private:
  std::optional<std::string> saved_;
};

TEST(JetCode, NamesRoundTrip) {
  for (JetCode code : kCodes) EXPECT_EQ(JetCodeFromString(ToString(code)), code);
  EXPECT_THROW(JetCodeFromString("avx"), Error);
}

TEST(JetCode, BaselineIsAlwaysAvailableAndBestIsAvailable) {
  EXPECT_TRUE(JetCodeAvailable(JetCode::kBaseline));
  EXPECT_TRUE(JetCodeAvailable(BestJetCode()));
  // Best means the widest available.
  if (JetCodeAvailable(JetCode::kAvx512)) {
    EXPECT_EQ(BestJetCode(), JetCode::kAvx512);
  }
}

TEST(JetCode, EnvironmentVariableChoosesTheDefault) {
  {
    ScopedJetCodeVariable unset(nullptr);
    EXPECT_EQ(DefaultJetCode(), BestJetCode());
  }
  {
    ScopedJetCodeVariable best("best");
    EXPECT_EQ(DefaultJetCode(), BestJetCode());
  }
  {
    ScopedJetCodeVariable baseline("baseline");
    EXPECT_EQ(DefaultJetCode(), JetCode::kBaseline);
    const plant::PlantModel model(plant::LoadPlant("aerobat"));
    const PlantPredictor predictor(model, plant::PlantOptions{}, PredictorCost{});
    EXPECT_EQ(predictor.jet_code(), JetCode::kBaseline);
  }
  {
    ScopedJetCodeVariable misspelled("AVX2");
    try {
      DefaultJetCode();
      ADD_FAILURE() << "no error for PRIMER_JET_CODE=AVX2";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("PRIMER_JET_CODE"), std::string::npos) << what;
      EXPECT_NE(what.find("'AVX2'"), std::string::npos) << what;
      EXPECT_NE(what.find("baseline, avx2, avx512, best"), std::string::npos) << what;
    }
  }
  for (JetCode code : kCodes) {
    if (JetCodeAvailable(code)) continue;
    ScopedJetCodeVariable missing(std::string(ToString(code)).c_str());
    EXPECT_THROW(DefaultJetCode(), Error) << ToString(code);
  }
}

// The variants are the baseline's source compiled for wider vectors without FMA: every result
// must be the same bit for bit (jet_code.h), in the structured pass and the ∂f/∂u-only pass, with
// the primers moving, at rest and rate-saturated, on a stand and free.
TEST(JetCode, EveryVariantMatchesTheBaselineBitForBit) {
  const plant::PlantModel model(plant::LoadPlant("aerobat"));
  plant::PlantWorkspace ws(model);
  VectorX x = model.InitialState();
  x[StateLayout::kBodyRate] = 2.0;
  const VectorX nominal = model.NominalCommands();
  for (int i = 0; i < 250; ++i) {
    plant::Step(model, plant::PlantOptions{}, nominal, 1e-4, false, x, &ws);
  }
  const int nu = model.nu();
  VectorX moving(nu), rest(nu), saturated(nu);
  for (int i = 0; i < nu; ++i) {
    const double p = x[StateLayout::kPrimers + i];
    const int k = i % model.num_sites();
    moving[i] = p + (i % 2 ? 1e-4 : -1.5e-4);
    rest[i] = p;
    saturated[i] = i % 3 == 0 ? p + 0.9 * (model.site_max(k) - p) : moving[i];
  }
  plant::PlantOptions free_flight;
  plant::PlantOptions gimbal;
  gimbal.stand.kind = plant::StandKind::kWindTunnel;
  gimbal.stand.freestream_speed_mps = 2.08;
  gimbal.stand.free_rotations = {true, false, false};
  plant::PlantOptions unregulated;
  unregulated.crank_mode = plant::CrankMode::kUnregulated;
  int variants_run = 0;
  for (const plant::PlantOptions& options : {free_flight, gimbal, unregulated}) {
    for (const VectorX& u : {moving, rest, saturated}) {
      for (const PredictorStates states : {PredictorStates::kFull, PredictorStates::kReduced}) {
        PlantPredictor baseline(model, options, PredictorCost{}, states);
        baseline.set_jet_code(JetCode::kBaseline);
        const VectorX xp = baseline.PredictorState(x);
        const int n = baseline.nx();
        VectorX f0(n), fc0(n);
        MatrixX f_x0(n, n), f_u0(n, nu), f_uc0(n, nu);
        baseline.Dynamics(0.0, xp, u, f0, &f_x0, &f_u0);
        baseline.Dynamics(0.0, xp, u, fc0, nullptr, &f_uc0);
        ASSERT_TRUE(f_x0.allFinite());
        for (JetCode code : kCodes) {
          if (code == JetCode::kBaseline || !JetCodeAvailable(code)) continue;
          SCOPED_TRACE(std::string(ToString(code)) + ", " + std::string(ToString(states)));
          PlantPredictor variant(model, options, PredictorCost{}, states);
          variant.set_jet_code(code);
          VectorX f(n), fc(n);
          MatrixX f_x(n, n), f_u(n, nu), f_uc(n, nu);
          variant.Dynamics(0.0, xp, u, f, &f_x, &f_u);
          variant.Dynamics(0.0, xp, u, fc, nullptr, &f_uc);
          EXPECT_TRUE(f == f0);
          EXPECT_TRUE(f_x == f_x0) << "max difference " << (f_x - f_x0).cwiseAbs().maxCoeff();
          EXPECT_TRUE(f_u == f_u0) << "max difference " << (f_u - f_u0).cwiseAbs().maxCoeff();
          EXPECT_TRUE(fc == fc0);
          EXPECT_TRUE(f_uc == f_uc0);
          ++variants_run;
        }
      }
    }
  }
  if (variants_run == 0) GTEST_SKIP() << "no vector variant in this build or on this CPU";
}

TEST(JetCode, UnavailableCodeIsRefused) {
  const plant::PlantModel model(plant::LoadPlant("aerobat"));
  PlantPredictor predictor(model, plant::PlantOptions{}, PredictorCost{});
  bool any_missing = false;
  for (JetCode code : kCodes) {
    if (JetCodeAvailable(code)) {
      EXPECT_NO_THROW(predictor.set_jet_code(code));
      EXPECT_EQ(predictor.jet_code(), code);
    } else {
      any_missing = true;
      EXPECT_THROW(predictor.set_jet_code(code), Error) << ToString(code);
    }
  }
  if (!any_missing) GTEST_SKIP() << "every code is available here; the refusal is not exercised";
}

}  // namespace
}  // namespace primer::control
