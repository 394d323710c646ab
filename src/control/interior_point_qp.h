#pragma once

/// @file
/// A sparse convex QP solved by a primal-dual interior-point method (Mehrotra predictor-corrector;
/// Nocedal & Wright, "Numerical Optimization", 2nd ed., §16.6), the subproblem of the SQP solver
/// (sqp_solver.h):
///
///   minimize ½ dᵀ H d + gᵀ d   subject to   A d = b,   l ≤ d ≤ u,   G d ≤ h.
///
/// ## Method
/// The finite bounds (C_b) and the rows of G form C d ≤ e with slacks s = e - C d > 0 and
/// multipliers λ > 0; y are the multipliers of A d = b. With W = Λ S⁻¹ and t = S⁻¹(Λ r_i - r_c),
/// each iteration solves
///     [ H + C_bᵀ W_b C_b + δ_p I   Gᵀ       Aᵀ     ] [Δd ]   [ -r_d - C_bᵀ t_b ]
///     [ G                          -W_G⁻¹   0      ] [Δλ_G] = [ -W_G⁻¹ t_G      ]
///     [ A                          0        -δ_d I ] [Δy ]   [ -r_e            ]
/// (the bounds eliminated onto the diagonal, the rows of G kept: forming Gᵀ W G loses H to
/// cancellation once W spans many decades), with r_d = H d + g + Aᵀy + Cᵀλ, r_e = A d - b,
/// r_i = C d + s - e, r_c = S λ - σμ (+ the corrector's ΔS_aff Δλ_aff); then
/// Δλ_b = t_b + W_b C_b Δd and Δs = -r_i - C Δd. The matrix is quasi-definite, so an LDLᵀ factorization exists
/// for every symmetric permutation: SuiteSparse AMD orders it once per sparsity pattern, and
/// SuiteSparse LDL factors it each iteration. The small regularizations δ_p, δ_d are removed
/// by iterative refinement against the unregularized matrix.
///
/// ## Infeasibility
/// If A d = b, C d ≤ e has no solution, the multipliers grow without bound along a Farkas
/// certificate (y, λ ≥ 0) with Aᵀy + Cᵀλ = 0 and bᵀy + eᵀλ < 0. When the multipliers exceed
/// `infeasibility_multiplier` the normalized pair is tested; a certificate ends the solve with
/// kInfeasible.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "common/eigen_types.h"
#include "common/error.h"
#include "common/termination.h"

namespace primer::control {

/// The QP data. Matrices are in compressed column form; H holds both triangles.
struct SparseQp {
  Eigen::SparseMatrix<double> hessian;            ///< H, n x n, symmetric positive semidefinite.
  VectorX gradient;                               ///< g, size n.
  Eigen::SparseMatrix<double> equality_matrix;    ///< A, m_e x n.
  VectorX equality_rhs;                           ///< b, size m_e.
  VectorX lower, upper;                           ///< l, u, size n (±infinity where none).
  Eigen::SparseMatrix<double> inequality_matrix;  ///< G, m_i x n (may have 0 rows).
  VectorX inequality_upper;                       ///< h, size m_i.
};

/// Options of the interior-point QP.
struct QpOptions {
  /// Iteration limit (>= 1); a well-scaled QP converges in 10-25.
  int max_iterations = 80;
  /// Tolerance on the scaled primal and dual residuals and on the mean complementarity (> 0).
  double tolerance = 1e-11;
  /// δ_p, δ_d (>= 0): keep the factorization stable; refinement removes their effect.
  double primal_regularization = 1e-10;
  double dual_regularization = 1e-10;
  /// Iterative-refinement steps per solve (>= 0).
  int refinement_steps = 2;
  /// Multiplier size (> 0) beyond which a Farkas certificate of infeasibility is tested.
  double infeasibility_multiplier = 1e6;

  bool IsValid(std::string* why) const;
};

/// Outcome of one QP solve.
struct QpResult {
  Termination termination = Termination::kNotRun;
  VectorX d;        ///< Primal solution, size n.
  VectorX y;        ///< Multipliers of A d = b, size m_e (stationarity: H d + g + Aᵀy + ... = 0).
  VectorX z_lower;  ///< Multipliers of the lower bounds (>= 0), size n.
  VectorX z_upper;  ///< Multipliers of the upper bounds (>= 0), size n.
  VectorX lambda;   ///< Multipliers of G d ≤ h (>= 0), size m_i.
  int iterations = -1;
  double primal_residual = -1.0;  ///< max(|A d - b|, bound and G violations) at the end.
  double dual_residual = -1.0;    ///< |H d + g + Aᵀy + Cᵀλ|∞ at the end.
  double factor_time_s = 0.0;     ///< Time in AMD + LDL factorization (s).
  int symbolic_factorizations = 0;  ///< AMD + symbolic analyses done in this solve (0 = reused).
};

/// Checks that a QP's parts agree in size (SparseQp, or DenseQp of active_set_qp.h: the same
/// field names). Returns n, m_e, m_i. @throws primer::Error naming `solver` and the sizes.
template <typename Qp>
Eigen::Vector3i CheckQpSizes(const Qp& qp, const char* solver) {
  const int n = static_cast<int>(qp.gradient.size());
  const int me = static_cast<int>(qp.equality_rhs.size());
  const int mg = static_cast<int>(qp.inequality_upper.size());
  PRIMER_THROW_UNLESS(qp.hessian.rows() == n && qp.hessian.cols() == n && qp.lower.size() == n &&
                          qp.upper.size() == n && qp.equality_matrix.rows() == me &&
                          (me == 0 || qp.equality_matrix.cols() == n) &&
                          qp.inequality_matrix.rows() == mg &&
                          (mg == 0 || qp.inequality_matrix.cols() == n),
                      solver, ": inconsistent QP sizes (n = ", n, ", m_e = ", me, ", m_i = ", mg,
                      ")");
  return {n, me, mg};
}

/// Interior-point solver. Keeps the symbolic factorization of the last KKT pattern, so solving
/// QPs of one sparsity pattern in a row (an SQP, an MPC loop) orders and analyses it once.
class InteriorPointQpSolver {
 public:
  /// Solves `qp`. Never throws for numerical outcomes (kNumericalFailure, kInfeasible,
  /// kIterationLimit). @throws primer::Error if sizes disagree or options are invalid.
  void Solve(const SparseQp& qp, const QpOptions& options, QpResult* result);

 private:
  bool Factor(int n);
  void SolveFactored(VectorX* x) const;
  void AnalysePattern();

  // KKT matrix (full symmetric, CSC) and its LDL factorization.
  Eigen::SparseMatrix<double> kkt_;
  std::vector<double> kkt_base_values_;
  std::vector<int> pattern_outer_, pattern_inner_;
  std::vector<int> perm_, perm_inv_, lp_, parent_, lnz_, flag_, li_, pattern_work_;
  std::vector<double> lx_, diag_, y_work_;
  mutable VectorX permuted_;
};

}  // namespace primer::control
