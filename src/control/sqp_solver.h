#pragma once

/// @file
/// The real-time solver of a HermiteSimpsonTranscription: sequential quadratic programming
/// with a Gauss–Newton Hessian and exact linearized defects.
///
/// ## Step
/// At z, with R, J_R (cost residuals), c, J_c (defects and boundary conditions), G, g (rate
/// limits) from the transcription, the step d solves the sparse QP (interior_point_qp.h)
///     minimize ½ dᵀ (J_Rᵀ J_R + ρ I) d + (J_Rᵀ R)ᵀ d
///     subject to J_c d = -c,  z_lower - z ≤ d ≤ z_upper - z,  G d ≤ g - G z.
/// The defects are linearized exactly, so at convergence they are satisfied (not penalized);
/// the Gauss–Newton Hessian drops the residuals' and the constraints' curvature, which changes
/// the path, not the fixed point. ρ (hessian_regularization) keeps it positive definite on
/// states the cost does not see.
///
/// ## Modes
/// - kConverge: ℓ1-merit backtracking line search (φ = ½‖R‖² + ν‖c‖₁, ν above the largest
///   multiplier), iterate until |c|∞ ≤ constraint_tolerance and |d|∞ ≤ step_tolerance(1+|z|∞).
/// - kRealTimeIteration: max_iterations full steps per call (1 is the classic real-time
///   iteration: the solution improves across MPC updates, warm-started by ShiftByOneNode()).
/// Both stop at max_iterations or max_time_s (kIterationLimit, time_limit_reached).
///
/// ## Linear algebra (KktSolver)
/// - kSparseLdl: the QP over all of z; its KKT systems factored by SuiteSparse AMD + LDL.
/// - kCondensed: when every initial state is fixed and the horizon is fixed, the linearized
///   defects give the state steps as an affine function of the control steps, interval by
///   interval (Δx_0 = -c_0; Δx_{k+1} = -D_{x,k+1}⁻¹(d_k + D_{x,k} Δx_k + D_{u,k} Δu_k +
///   D_{u,k+1} Δu_{k+1}), one dense LU of nx x nx per interval), Δz = T v + t with v the
///   N·nu control steps. The QP over v is small and dense (bounds on states, the final
///   conditions and the rate limits become rows in v), solved by the same interior point. The
///   step is the same as kSparseLdl's (the same QP, reparametrized); the cost per iteration
///   is O(N nx³ + N nx² N nu) instead of a sparse factorization of the whole KKT per
///   interior-point iteration.
///   The condensed QP is solved by the dual active-set method of Goldfarb–Idnani
///   (active_set_qp.h; exact, no barrier: on the plant MPC's QP, 30 control steps and 120
///   rows, ~28 additions and drops in 0.83M instructions, where the interior point took 4.6M,
///   each of its iterations factoring the dense KKT system)
///   or, with condensed_qp = kInteriorPoint, by the interior point. An active-set solve that
///   does not converge (cycling on a degenerate active set) or reports infeasibility is
///   re-solved by the interior point (SolveSummary::qp_fallbacks), so kInfeasible always
///   rests on the interior point's Farkas certificate.
/// - kAuto: kCondensed when it applies, else kSparseLdl.
///
/// ## Evaluations
/// Jacobians are evaluated only at points a QP is built at: a trial point (the full step of
/// a real-time iteration, the line search's points) is evaluated without them, and the
/// Jacobians follow once the next iteration is known to start. A real-time iteration with
/// max_iterations = 1 therefore evaluates 2N-1 dynamics Jacobians (at the start point), not
/// twice that. The node Jacobians are shared by the two intervals that meet there
/// (hermite_simpson.h).
/// The ℓ1-merit penalty uses the multiplier-free rule ν ≥ (gᵀd + ½dᵀHd) / (½‖c‖₁)
/// (Nocedal & Wright eq. 18.36), so both paths globalize alike.

#include <string>
#include <string_view>

#include <Eigen/Core>

#include "common/eigen_types.h"
#include "control/active_set_qp.h"
#include "control/hermite_simpson.h"
#include "control/interior_point_qp.h"
#include "control/solve_summary.h"

namespace primer::control {

/// How many SQP steps a call takes.
enum class SqpMode {
  kConverge,           ///< Line search, until the tolerances hold.
  kRealTimeIteration,  ///< max_iterations full steps (no line search).
};

/// "converge" / "real_time_iteration".
std::string_view ToString(SqpMode mode);
/// Inverse of ToString. @throws primer::Error naming the text and the valid values.
SqpMode SqpModeFromString(std::string_view text);

/// How the SQP step's QP is solved (see the file comment).
enum class KktSolver {
  kAuto,
  kSparseLdl,
  kCondensed,
};

/// "auto" / "sparse_ldl" / "condensed".
std::string_view ToString(KktSolver solver);
/// Inverse of ToString. @throws primer::Error naming the text and the valid values.
KktSolver KktSolverFromString(std::string_view text);

/// How the condensed QP is solved (see the file comment).
enum class CondensedQp {
  kActiveSet,      ///< Goldfarb–Idnani (active_set_qp.h), the interior point as fallback.
  kInteriorPoint,  ///< The interior point (interior_point_qp.h).
};

/// "active_set" / "interior_point".
std::string_view ToString(CondensedQp solver);
/// Inverse of ToString. @throws primer::Error naming the text and the valid values.
CondensedQp CondensedQpFromString(std::string_view text);

/// Options of SqpSolver::Solve.
struct SqpOptions {
  SqpMode mode = SqpMode::kConverge;
  /// SQP steps at most (>= 1). In kRealTimeIteration the number of steps per call (1-3).
  int max_iterations = 50;
  /// Wall-time limit (s, > 0): no new step starts after it (the MPC update is 5 ms).
  double max_time_s = 10.0;
  /// |c|∞ at convergence (state units, > 0).
  double constraint_tolerance = 1e-10;
  /// |d|∞ at convergence, relative to 1 + |z|∞ (> 0).
  double step_tolerance = 1e-9;
  /// ρ >= 0 added to the Gauss–Newton Hessian's diagonal.
  double hessian_regularization = 1e-9;
  /// Armijo constant (0, 0.5) and the number of halvings (>= 0) of the line search.
  double armijo = 1e-4;
  int max_line_search_steps = 20;
  /// The QP's linear algebra; kCondensed needs every initial state fixed and a fixed horizon
  /// (else Solve throws).
  KktSolver kkt_solver = KktSolver::kAuto;
  /// The condensed QP's solver (kCondensed only).
  CondensedQp condensed_qp = CondensedQp::kActiveSet;
  /// The interior-point QP's options.
  QpOptions qp;
  /// The active-set QP's options.
  ActiveSetQpOptions active_set;
  /// Take the QP's last iterate as the step when the QP stops at its iteration limit with its
  /// primal and dual residuals ≤ 1e-9 (feasible for the linearized constraints and bounds,
  /// stationary; only the complementarity short of the QP tolerance). Counted in
  /// SolveSummary::inexact_qp_steps. Off by default; the MPC turns it on: on the plant's MPC
  /// QPs the interior point can stall with μ alternating near 3e-7..6e-7 (a degenerate active
  /// set). Convergence of the SQP is still judged by its own defect and step tolerances (an
  /// inexact step only changes the path): with it, 200 of 200 converged updates in free flight
  /// after the 6 rad/s kick, max defect 3.4e-11; without it 67 of 200 stopped at a QP limit.
  bool accept_inexact_qp = false;

  bool IsValid(std::string* why) const;
};

/// Sparse SQP over a transcription. Keeps the QP solver (its symbolic factorization) and the
/// constant rate-limit matrix across calls. Holds a pointer to `transcription`, which must
/// outlive it.
class SqpSolver {
 public:
  explicit SqpSolver(HermiteSimpsonTranscription* transcription);

  /// True if kCondensed applies to the transcription.
  bool CanCondense() const;

  /// Improves z (size num_variables(); the start point, e.g. the previous solution shifted) in
  /// place. Never throws for numerical outcomes. @throws primer::Error for invalid options or a
  /// wrongly sized z.
  SolveSummary Solve(const SqpOptions& options, Eigen::Ref<VectorX> z);

  /// The condensed QP of the last kCondensed iteration, over the control steps v (tests).
  const DenseQp& condensed_qp() const { return dense_qp_; }

 private:
  // The condensed QP at the current point: fills dense_qp_ over v and condensed_map_ /
  // condensed_offset_ (Δz = T v + t).
  void BuildCondensedQp(const VectorX& point, double regularization);

  HermiteSimpsonTranscription* transcription_;
  InteriorPointQpSolver qp_solver_, condensed_qp_solver_;
  ActiveSetQpSolver active_set_solver_;
  DenseQp dense_qp_;
  MatrixX condensed_jt_;      // J_R T
  VectorX condensed_r0_;      // R + J_R t
  MatrixX condensed_map_;      // T, n x N nu
  VectorX condensed_offset_;   // t, size n
  SparseQp qp_;
  QpResult qp_result_;
  Eigen::SparseMatrix<double> rate_matrix_;
};

}  // namespace primer::control
