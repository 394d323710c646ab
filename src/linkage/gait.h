#pragma once

/// @file
/// One crank cycle of a mechanism: the gait. Samples start at `start_crank_angle` and step
/// forward (crank angle increasing) over one revolution: φ_i = φ_0 + 2π i / N, i = 0..N-1.

#include <string>
#include <vector>

#include "common/eigen_types.h"
#include "common/fields.h"
#include "common/termination.h"
#include "linkage/linkage.h"

namespace primer::linkage {

struct GaitOptions {
  /// Samples per cycle, >= 2. 360 gives one per degree.
  int num_samples = 360;
  /// First crank angle, rad (default -90 deg, where the Aerobat cycle starts).
  double start_crank_angle = -Mechanism::kHalfPi;
  /// Constant crank rate, rad/s, for the rates and accelerations (default 10 Hz flapping).
  double crank_rate = 2.0 * 3.14159265358979323846 * 10.0;
  /// Crank acceleration, rad/s² (0 for a steady crank).
  double crank_acceleration = 0.0;
  /// Also compute d(angle)/dp and d(rate)/dp for every parameter.
  bool parameter_derivatives = true;

  /// True if usable; else false and "GaitOptions: field '<field>': <problem>".
  bool IsValid(std::string* why) const;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("num_samples", &num_samples).AtLeast(2).Doc("samples per cycle"));
    a->Visit(Field("start_crank_angle", &start_crank_angle).Unit("rad").Doc("first crank angle"));
    a->Visit(Field("crank_rate", &crank_rate).Unit("rad/s"));
    a->Visit(Field("crank_acceleration", &crank_acceleration).Unit("rad/s^2"));
    a->Visit(Field("parameter_derivatives", &parameter_derivatives)
                 .Doc("also d(angle)/dp and d(rate)/dp for every parameter"));
  }
};

/// The gait over one cycle. na = Linkage::num_angles(), np = Linkage::num_parameters().
struct Gait {
  VectorX crank_angle;     ///< rad, size num_samples.
  MatrixX angle;           ///< rad, num_samples x na.
  MatrixX rate;            ///< rad/s, num_samples x na.
  MatrixX acceleration;    ///< rad/s², num_samples x na.
  /// d angle / d p: row (sample * na + angle), np columns (rad per SI parameter unit).
  RowMajorMatrixX d_angle;
  /// d rate / d p, same layout.
  RowMajorMatrixX d_rate;
  MatrixX transmission_deg;  ///< num_samples x num_dyads, deg in [0, 90].
  VectorX residual_m;        ///< Loop-closure residual per sample, m.

  int num_samples() const { return static_cast<int>(crank_angle.size()); }
};

/// Where a dyad comes closest to a dead point over the cycle.
struct DyadDiagnostics {
  std::string dyad;
  double min_transmission_deg = -1.0;
  double at_crank_deg = 0.0;
  bool near_singular = false;  ///< min_transmission_deg < LinkageOptions::singularity_warning_deg
};

struct GaitSummary {
  Termination termination = Termination::kNotRun;
  /// Empty on success; else which group failed, at which crank angle, and why.
  std::string message;
  int num_samples_requested = -1;
  int num_samples_solved = -1;
  int failed_sample = -1;
  double failed_crank_deg = 0.0;
  std::string failed_group;
  double max_loop_residual_m = -1.0;
  /// Smallest transmission angle over all dyads and samples (deg); -1 if there are no dyads.
  double min_transmission_angle_deg = -1.0;
  std::vector<DyadDiagnostics> dyads;
  /// Largest change of any link angle between consecutive samples (rad): a jump reveals a
  /// branch switch.
  double max_step_change_rad = -1.0;
  double solve_time_s = -1.0;

  bool IsUsable() const { return termination == Termination::kConverged; }
  /// One line.
  std::string BriefReport() const;
  /// Several lines, with per-dyad diagnostics.
  std::string FullReport() const;
};

/// Solves `num_samples` configurations over one crank cycle at parameters p (SI). `gait` is
/// resized as needed (no allocation when it already has the right shape). On failure the
/// summary names the sample, crank angle and group; samples before it are valid.
/// @throws primer::Error if options are invalid or p has the wrong size.
GaitSummary ComputeGait(const Linkage& linkage, const Eigen::Ref<const VectorX>& p,
                        const GaitOptions& options, LinkageWorkspace* workspace, Gait* gait);

}  // namespace primer::linkage
