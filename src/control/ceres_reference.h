#pragma once

/// @file
/// The exact reference solve of a HermiteSimpsonTranscription with Ceres Solver: an augmented
/// Lagrangian (Nocedal & Wright §17.3–17.4) over Ceres' nonlinear least squares. With Ĝ z ≤ ĝ
/// collecting the rate limits and the finite bounds of z, round j minimizes
///     ½‖R(z)‖² + (ρ/2)‖c(z) + y/ρ‖² + (ρ/2)‖max(0, Ĝ z - ĝ + μ/ρ)‖²
/// (the cost residuals, √ρ (c + y/ρ) and the inequality terms, evaluated once per point and
/// shared by the residual blocks through a ceres::EvaluationCallback), then
/// updates y ← y + ρ c, μ ← max(0, μ + ρ (Ĝ z - ĝ)) and multiplies ρ by 10 when |c|∞ fell less
/// than 4×. Each round's minimizer is stationary for the updated multipliers, so it stops when
/// |c|∞ and the rate-limit violation are below constraint_tolerance. Sparse by default: one
/// parameter block per node ([x_k; u_k], and T when free) and one residual block per run of rows
/// that touch the same nodes (a node's cost, an interval's defect, a rate limit, a bound), so
/// Ceres factors the normal equations with SuiteSparse (SPARSE_NORMAL_CHOLESKY); `sparse` =
/// false puts all of z in one block with dense QR (the cross-check). Independent of the SQP's
/// linear algebra either way: it is what the real-time path is measured against. The bounds are multiplier terms too, not Ceres parameter bounds: with a
/// bound active, Ceres' projected Levenberg–Marquardt steps stalled at its parameter tolerance
/// (measured on Bryson–Denham: |c| stuck near 1e-2 after 40 rounds). IsUsable() requires the
/// defects below tolerance (STYLE §3).

#include <string>

#include <Eigen/Core>

#include "common/eigen_types.h"
#include "control/hermite_simpson.h"
#include "control/solve_summary.h"

namespace primer::control {

/// Options of SolveWithCeres.
struct CeresReferenceOptions {
  /// Augmented-Lagrangian rounds at most (>= 1).
  int max_rounds = 40;
  /// Initial penalty ρ (> 0).
  double initial_penalty = 10.0;
  /// |c|∞ and rate-limit violation at convergence (> 0).
  double constraint_tolerance = 1e-10;
  /// Ceres iterations per round (>= 1).
  int max_ceres_iterations = 200;
  /// Wall-time limit (s, > 0) over all rounds.
  double max_time_s = 60.0;
  /// Per-node blocks and SuiteSparse (true), or one block over z and dense QR (false).
  bool sparse = true;

  bool IsValid(std::string* why) const;
};

/// Solves the transcribed problem from z (in place). Never throws for numerical outcomes.
/// @throws primer::Error for invalid options or a wrongly sized z.
SolveSummary SolveWithCeres(const CeresReferenceOptions& options,
                            HermiteSimpsonTranscription* transcription, Eigen::Ref<VectorX> z);

}  // namespace primer::control
