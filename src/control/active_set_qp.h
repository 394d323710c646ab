#pragma once

/// @file
/// A small dense strictly convex QP solved by the dual active-set method of Goldfarb & Idnani
/// ("A numerically stable dual method for solving strictly convex quadratic programs",
/// Math. Programming 27, 1983), the solver of the SQP's condensed step (sqp_solver.h):
///
///   minimize ½ dᵀ H d + gᵀ d   subject to   A d = b,   l ≤ d ≤ u,   G d ≤ h,
///
/// H symmetric positive definite (n x n, dense).
///
/// ## Method
/// Start at the unconstrained minimum d = -H⁻¹g with no active constraint. Repeatedly pick the
/// most violated constraint (relative to its row norm) and move the primal-dual pair along the
/// direction that reduces its violation while keeping the active ones satisfied and their
/// multipliers ≥ 0: a full step makes it active; a partial step drops the active inequality
/// whose multiplier reaches 0 first. Every step increases the dual objective, so no active set
/// repeats (finite termination in exact arithmetic). The active normals N enter only through
/// J = L⁻ᵀ Q and the upper triangle R with Jᵀ N = [R; 0] (H = L Lᵀ), updated by Givens
/// rotations in O(n²) per added or dropped constraint: the primal direction is J₂ J₂ᵀ n_p, the
/// dual one R⁻¹ J₁ᵀ n_p.
///
/// ## Outcome
/// - kConverged: every constraint holds to feasibility_tolerance · (1 + |rhs|∞), multipliers ≥ 0
///   (the exact optimum to round-off: no barrier, no complementarity tolerance);
/// - kInfeasible: a violated constraint cannot be reduced by any step (its normal is a
///   non-negative combination of the active ones: a Farkas certificate);
/// - kNumericalFailure: H is not positive definite, or non-finite data;
/// - kIterationLimit: more than max_iterations additions and drops (round-off cycling on a
///   degenerate active set). The SQP then falls back to the interior point.
/// Cost per solve: one n³/3 Cholesky plus O(n² + n m) per step, with m the number of rows; on
/// the MPC's condensed QP (n = 30, 120 rows) a few dozen microseconds.

#include <string>

#include <Eigen/Core>

#include "common/eigen_types.h"
#include "control/interior_point_qp.h"

namespace primer::control {

/// The QP data, dense. Empty matrices (0 rows) for no equality or no general inequality.
struct DenseQp {
  MatrixX hessian;            ///< H, n x n, symmetric positive definite.
  VectorX gradient;           ///< g, size n.
  MatrixX equality_matrix;    ///< A, m_e x n.
  VectorX equality_rhs;       ///< b, size m_e.
  VectorX lower, upper;       ///< l, u, size n (±infinity where none).
  MatrixX inequality_matrix;  ///< G, m_i x n.
  VectorX inequality_upper;   ///< h, size m_i.

  /// The same QP in the interior point's sparse form.
  SparseQp ToSparse() const;
};

/// Options of the active-set QP.
struct ActiveSetQpOptions {
  /// Additions plus drops at most (>= 1).
  int max_iterations = 1000;
  /// A constraint holds when its violation is at most this times 1 + the largest |rhs| (> 0).
  double feasibility_tolerance = 1e-13;

  bool IsValid(std::string* why) const;
};

/// Goldfarb–Idnani solver; keeps its workspaces between calls (no allocation once sized).
class ActiveSetQpSolver {
 public:
  /// Solves `qp` into `result` (d and the multipliers in the sign convention of QpResult,
  /// iterations = additions plus drops). Never throws for numerical outcomes.
  /// @throws primer::Error if sizes disagree or options are invalid.
  void Solve(const DenseQp& qp, const ActiveSetQpOptions& options, QpResult* result);

 private:
  // Rows in the form nᵢᵀ d ≥ cᵢ (equalities first, then bounds and G).
  MatrixX normals_;  // n x m, one column per row
  VectorX rhs_, norms_, slack_;
  std::vector<int> kind_;  // 0 equality, 1 inequality
  MatrixX j_, r_;
  VectorX d_, z_, dual_, u_, x_;
  std::vector<int> active_;
  std::vector<char> is_active_;
};

}  // namespace primer::control
