// The closed-loop metrics of issue 11 (deliverables 7 and 8): angle tracking by samples and by
// gait-cycle means, and the MPC's primer limits.

#include "control/closed_loop_metrics.h"

#include <cmath>

#include <gtest/gtest.h>

#include "common/error.h"
#include "plant/plant_io.h"

namespace primer::control {
namespace {

// A pitch error growing linearly, e = c t, over 3.5 cycles of f = 10 Hz sampled every 1 ms:
// whole cycle k holds the 100 samples k/f + i ms, i = 0..99, so its mean is c (k/f + 0.0495).
TEST(TrackAngle, CycleMeansAndExtremaOfALinearError) {
  constexpr double kRate = 2.0, kFrequency = 10.0;  // deg/s, Hz
  plant::Trajectory run, reference;
  for (int i = 0; i <= 350; ++i) {
    plant::TrajectorySample s;
    s.time_s = 1e-3 * i;
    s.pitch_deg = 5.0 * std::sin(2.0 * M_PI * kFrequency * s.time_s);  // shared oscillation
    reference.samples.push_back(s);
    s.pitch_deg += kRate * s.time_s;
    s.roll_deg = 3.0;
    run.samples.push_back(s);
  }
  const AngleTracking p = TrackAngle(run, reference, EulerAngle::kPitch, {}, kFrequency);
  ASSERT_EQ(p.cycle_mean_error_deg.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(p.cycle_end_s[k], 0.1 * (k + 1), 1e-12);
    EXPECT_NEAR(p.cycle_mean_error_deg[k], kRate * (0.1 * k + 0.0495), 1e-12) << k;
  }
  EXPECT_NEAR(p.max_abs_error_deg, kRate * 0.35, 1e-12);
  EXPECT_NEAR(p.final_cycle_mean_error_deg, kRate * 0.2495, 1e-12);
  EXPECT_NEAR(p.max_abs_cycle_mean_error_deg, kRate * 0.2495, 1e-12);
  // RMS of c t over t = 0..0.35 s in 351 samples: c sqrt(Σ t² / n).
  double sum2 = 0.0;
  for (int i = 0; i <= 350; ++i) sum2 += std::pow(kRate * 1e-3 * i, 2);
  EXPECT_NEAR(p.rms_error_deg, std::sqrt(sum2 / 351), 1e-12);
  // A target along time is subtracted: roll 3° against a 3° target has no error.
  const AngleTracking r =
      TrackAngle(run, reference, EulerAngle::kRoll, [](double) { return 3.0; }, kFrequency);
  EXPECT_NEAR(r.max_abs_error_deg, 0.0, 1e-15);
  EXPECT_THROW(TrackAngle(run, reference, EulerAngle::kRoll, {}, 0.0), Error);
}

TEST(MeasurePrimerLimits, CountsStrokeEndsRateBoundAndModes) {
  const plant::PlantModel model(plant::LoadPlant("aerobat"));
  const int ns = model.num_sites();
  const double lead = 1e-4;  // m
  const VectorX nominal = model.NominalCommands();
  MpcLog log;
  MpcSolveRecord a;
  a.command_m = nominal;
  a.primer_m = nominal;
  a.command_m[0] = model.site_min(0);  // left site 0 at its stroke end
  a.primer_m[0] = model.site_min(0);
  MpcSolveRecord b;
  b.command_m = nominal;
  b.primer_m = nominal;
  b.command_m[ns + 1] = nominal[ns + 1] + 0.3e-3;  // right site 1: 0.3 mm
  b.primer_m[ns + 1] = b.command_m[ns + 1] - lead;  // the command leads by the bound
  log.solves = {a, b};
  const PrimerLimitUsage u = MeasurePrimerLimits(model, log, lead);
  EXPECT_EQ(u.updates, 2);
  EXPECT_EQ(u.at_stroke_fraction[0], 0.5);
  EXPECT_EQ(u.at_stroke_fraction.sum(), 0.5);
  EXPECT_EQ(u.at_rate_fraction[ns + 1], 0.5);
  EXPECT_EQ(u.at_rate_fraction.sum(), 0.5);
  EXPECT_EQ(u.any_at_stroke_fraction, 0.5);
  EXPECT_EQ(u.any_at_rate_fraction, 0.5);
  const double low = 1e3 * (nominal[0] - model.site_min(0));
  EXPECT_NEAR(u.max_symmetric_mm[0], 0.5 * low, 1e-9);
  EXPECT_NEAR(u.max_differential_mm[0], 0.5 * low, 1e-9);
  EXPECT_NEAR(u.max_symmetric_mm[1], 0.15, 1e-9);
  EXPECT_NEAR(u.max_differential_mm[1], 0.15, 1e-9);
  EXPECT_THROW(MeasurePrimerLimits(model, log, 0.0), Error);
}

}  // namespace
}  // namespace primer::control
