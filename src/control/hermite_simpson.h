#pragma once

/// @file
/// Hermite–Simpson direct collocation of an OptimalControlProblem (the seed paper's Eqs. 7–11,
/// arXiv 2207.12353; Betts, "Practical Methods for Optimal Control", 2nd ed., §4.6.4; Kelly,
/// "An Introduction to Trajectory Optimization", SIAM Review 59(4), 2017, §4).
///
/// ## Transcription
/// - N nodes t_k = t0 + k h, k = 0..N-1, h = T/(N-1) (uniform).
/// - Decision vector (the seed's Eq. 8), node by node, then the horizon if it is free:
///     z = [x_0; u_0; x_1; u_1; ...; x_{N-1}; u_{N-1}; (T)],  size N (nx + nu) (+1).
/// - Controls are linear between nodes: u(t_k + τh) = (1-τ) u_k + τ u_{k+1}.
/// - States are cubic Hermite between nodes with the dynamics' slopes at both ends
///   (the seed's Eq. 10), f_k = f(t_k, x_k, u_k):
///     x(t_k + τh) = (2τ³-3τ²+1) x_k + (τ³-2τ²+τ) h f_k + (-2τ³+3τ²) x_{k+1} + (τ³-τ²) h f_{k+1},
///   so at the midpoint  x_m = ½(x_k + x_{k+1}) + (h/8)(f_k - f_{k+1}),  u_m = ½(u_k + u_{k+1}).
///
/// ## Defects (compressed form)
/// The interpolant's slope must equal the dynamics at the interval midpoint. With the cubic's
/// derivative there, ẋ(t_m) = 3/(2h) (x_{k+1} - x_k) - ¼(f_k + f_{k+1}), the condition
/// ẋ(t_m) = f_m := f(t_m, x_m, u_m), multiplied by 2h/3, is Simpson's rule:
///     d_k = x_{k+1} - x_k - (h/6)(f_k + 4 f_m + f_{k+1}) = 0   (nx rows per interval).
/// This is the *compressed* form: the midpoint state is not a decision variable, it is the
/// Hermite value above (the separated form would add x_m, u_m and a second defect per
/// interval). Each interval fills its own nx rows and one dense nx x 2(nx+nu) block over
/// [x_k u_k x_{k+1} u_{k+1}] (plus a column for T):
///     ∂d/∂x_k     = -I - (h/6)(f_x,k + 4 f_x,m (½I + (h/8) f_x,k))
///     ∂d/∂x_{k+1} =  I - (h/6)(f_x,k+1 + 4 f_x,m (½I - (h/8) f_x,k+1))
///     ∂d/∂u_k     =    - (h/6)(f_u,k + 4 (f_x,m (h/8) f_u,k + ½ f_u,m))
///     ∂d/∂u_{k+1} =    - (h/6)(f_u,k+1 + 4 (-f_x,m (h/8) f_u,k+1 + ½ f_u,m))
///     ∂d/∂h       =    - (1/6)(f_k + 4 f_m + f_{k+1}) - (h/12) f_x,m (f_k - f_{k+1}),
///   ∂h/∂T = 1/(N-1) (time-invariant dynamics only).
/// The scheme is fourth order (it is the three-stage Lobatto IIIA method): the state error of
/// a smooth problem falls 16x when h halves.
///
/// ## Boundary conditions and limits (the seed's Eq. 11)
/// Equality rows, before and after the defects: x_0,i = x_initial,i and x_{N-1,i} = x_final,i
/// for the components that are not NaN. State and control bounds are bounds on z at the
/// nodes. Rate limits are linear inequalities G z ≤ g: ±(u_{k+1,i} - u_{k,i}) - r_i T/(N-1) ≤ 0,
/// exact for piecewise-linear controls (T moves to g when it is fixed); the linear path
/// constraints P_x x_k + P_u u_k ≤ p add one row per node each.
///
/// ## Cost (least squares)
/// J = ½‖R(z)‖² with R stacked from the stage residuals:
/// - kSimpson: J ≈ ∫ ½‖r‖² dt by Simpson's rule on each interval, weights h/6 at the nodes
///   (2h/6 where two intervals meet) and 4h/6 at the midpoints; R holds √w · r. Exact when
///   ‖r‖² is a cubic in t over each interval (e.g. r = u, piecewise linear).
/// - kNodes: J = Σ_k ½‖r(t_k, x_k, u_k)‖² (the seed's Eq. 2 sums over the nodes).
/// R's Jacobian has one dense block per node (and per midpoint, over both nodes).
///
/// ## Scaling
/// Defects are in the units of the state (state per s times s); a solver's tolerance on the
/// defect is therefore in state units. Problems whose states differ by orders of magnitude
/// should be posed in scaled states (the plant predictor does this).

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "common/eigen_types.h"
#include "control/optimal_control_problem.h"

namespace primer::control {

/// How the stage cost is summed.
enum class CostQuadrature {
  kSimpson,  ///< ∫ ½‖r‖² dt by Simpson's rule (node and midpoint residuals).
  kNodes,    ///< Σ_k ½‖r_k‖² over the nodes (the seed's Eq. 2).
};

/// "simpson" / "nodes".
std::string_view ToString(CostQuadrature quadrature);
/// Inverse of ToString. @throws primer::Error naming the text and the valid values.
CostQuadrature CostQuadratureFromString(std::string_view text);

/// Options of the transcription.
struct CollocationOptions {
  /// Number of nodes N (>= 2). The seed's MPC uses 5. Cost per evaluation is 2N-1 dynamics
  /// Jacobians; accuracy is fourth order in h = T/(N-1).
  int num_nodes = 5;
  /// Stage-cost summation (see the file comment).
  CostQuadrature cost_quadrature = CostQuadrature::kSimpson;

  /// Names the field, its value and the rule broken.
  bool IsValid(std::string* why) const;
};

/// A sparse matrix stored as dense blocks at fixed positions. The block layout is fixed when the
/// owner is constructed; evaluations overwrite the values only. Blocks do not overlap.
struct BlockSparseMatrix {
  /// One dense block whose top-left entry is at (row, col).
  struct Block {
    int row = 0;
    int col = 0;
    MatrixX value;
  };
  int rows = 0;
  int cols = 0;
  std::vector<Block> blocks;

  /// The same matrix as an Eigen sparse matrix (every block entry is structural).
  Eigen::SparseMatrix<double> ToSparse() const;
  /// The same matrix dense (tests, small problems).
  MatrixX ToDense() const;
};

/// The transcribed problem: sizes, index maps, bounds and the evaluation of the defects,
/// boundary conditions and cost residuals with their Jacobians.
///
/// Holds a pointer to `problem`, which must outlive it; Evaluate() calls it.
class HermiteSimpsonTranscription {
 public:
  /// @throws primer::Error if options or constraints are invalid for the problem's sizes, or a
  /// free final time is asked for a time-varying problem.
  HermiteSimpsonTranscription(OptimalControlProblem* problem, const CollocationOptions& options,
                              const OcpConstraints& constraints);

  int num_nodes() const { return num_nodes_; }
  int nx() const { return nx_; }
  int nu() const { return nu_; }
  int nr() const { return nr_; }
  /// Size of z.
  int num_variables() const { return num_variables_; }
  /// Equality rows: initial conditions, N-1 defects of nx rows, final conditions.
  int num_constraints() const { return num_constraints_; }
  /// Rows of R.
  int num_residuals() const { return num_residuals_; }
  /// Rows of the rate-limit and path inequalities G z ≤ g.
  int num_inequalities() const { return inequality_matrix_.rows; }
  /// First row of interval k's defect.
  int defect_row(int k) const { return num_initial_conditions_ + k * nx_; }
  /// Offsets of x_k and u_k in z.
  int state_offset(int k) const { return k * (nx_ + nu_); }
  int control_offset(int k) const { return k * (nx_ + nu_) + nx_; }
  /// Index of T in z, or -1 if the horizon is fixed.
  int duration_index() const { return duration_index_; }
  const CollocationOptions& options() const { return options_; }
  const OcpConstraints& constraints() const { return constraints_; }

  /// Horizon T (s) at z.
  double Duration(const Eigen::Ref<const VectorX>& z) const;
  /// Time of node k (s) at z.
  double NodeTime(const Eigen::Ref<const VectorX>& z, int k) const;

  /// Bounds on z (±infinity where none), size num_variables().
  const VectorX& variable_lower() const { return variable_lower_; }
  const VectorX& variable_upper() const { return variable_upper_; }
  /// The constant matrix G and right side g (G z ≤ g) of the rate limits, then the path
  /// constraints node by node. Every block is 1 x 1.
  const BlockSparseMatrix& inequality_matrix() const { return inequality_matrix_; }
  const VectorX& inequality_upper() const { return inequality_upper_; }

  /// Evaluates c(z) (defects and boundary conditions) and R(z); with `jacobians` also their
  /// Jacobians (block values only; the layout is fixed). z: size num_variables().
  /// `left_state_blocks` = false leaves the defect blocks' ∂d_k/∂x_k columns unset (stale) and
  /// saves their nx x nx x nx products: for a caller that needs them only times a few columns
  /// (DefectStateJacobianTimes), e.g. the condensed SQP step. If then also x_0 equals
  /// x_initial in every component and the cost is at the nodes, ∂f/∂x at node 0 is not
  /// evaluated (nothing uses it; DefectStateJacobianTimes(0, ·) must not be called).
  void Evaluate(const Eigen::Ref<const VectorX>& z, bool jacobians, bool left_state_blocks = true);
  /// out = ∂d_k/∂x_k · in (in, out: nx rows, as many columns) from the node and midpoint
  /// Jacobians of the last Evaluate with jacobians (whether or not it formed that block);
  /// O(nx² cols) instead of forming the block.
  void DefectStateJacobianTimes(int k, const Eigen::Ref<const MatrixX>& in,
                                Eigen::Ref<MatrixX> out) const;
  /// Results of the last Evaluate().
  const VectorX& constraint_values() const { return constraint_values_; }
  const VectorX& residuals() const { return residuals_; }
  const BlockSparseMatrix& constraint_jacobian() const { return constraint_jacobian_; }
  const BlockSparseMatrix& residual_jacobian() const { return residual_jacobian_; }
  /// Interval k's defect Jacobian block of the last Evaluate(with jacobians): nx x 2(nx+nu)
  /// over [x_k u_k x_{k+1} u_{k+1}].
  const MatrixX& defect_jacobian(int k) const {
    return constraint_jacobian_.blocks[defect_block_[k]].value;
  }
  /// State components fixed by x_initial / x_final, ascending (their rows come in this order).
  const std::vector<int>& initial_components() const { return initial_components_; }
  const std::vector<int>& final_components() const { return final_components_; }
  /// ½‖R‖² of the last Evaluate().
  double Cost() const { return 0.5 * residuals_.squaredNorm(); }
  /// Largest |defect| or boundary-condition violation of the last Evaluate().
  double MaxConstraintViolation() const;
  /// Largest violation of the variable bounds and rate limits at z (0 if none).
  double MaxBoundViolation(const Eigen::Ref<const VectorX>& z) const;

  /// A starting point: states linear from x_initial to x_final (free components 0, missing
  /// ends copied from the other), controls 0 clipped to their bounds, T = duration.
  VectorX InitialGuess() const;
  /// A starting point on the dynamics: controls held at `u` (size nu, clipped to the bounds) at
  /// every node, states from x_initial (free components 0) by `substeps` RK4 steps per interval
  /// (>= 1). Near-feasible where InitialGuess() is far (e.g. a flapping plant, whose crank turns
  /// by T·φ̇ over the horizon). Calls the problem's Dynamics. A non-finite rollout stops at the
  /// last finite node, whose state is repeated. @throws primer::Error if sizes are wrong.
  VectorX RolloutGuess(const Eigen::Ref<const VectorX>& u, int substeps) const;
  /// z shifted by one node for the next MPC update: node k takes node k+1's values; the last
  /// node holds the control before it and takes one explicit Euler step of the dynamics (clipped
  /// to the state bounds). Node times are those of the current initial_time (call before
  /// SetInitialTime). z: size num_variables(), in place.
  void ShiftByOneNode(Eigen::Ref<VectorX> z) const;  // calls the problem's Dynamics
  /// Sets x_initial (size nx, NaN = free) without changing the layout; the set of fixed
  /// components must be the same as at construction. @throws primer::Error otherwise.
  void SetInitialState(const Eigen::Ref<const VectorX>& x_initial);
  /// Sets t0 (s).
  void SetInitialTime(double t0) { constraints_.initial_time = t0; }

  /// State at time t (Hermite cubic; clamped to the horizon), from z and the node slopes of the
  /// last Evaluate() at that z. Size nx.
  VectorX StateAt(const Eigen::Ref<const VectorX>& z, double t) const;
  /// Control at time t (linear between nodes, clamped to the horizon). Size nu.
  VectorX ControlAt(const Eigen::Ref<const VectorX>& z, double t) const;

 private:
  OptimalControlProblem* problem_;
  CollocationOptions options_;
  OcpConstraints constraints_;
  int num_nodes_, nx_, nu_, nr_;
  int num_variables_ = 0, num_constraints_ = 0, num_residuals_ = 0;
  int duration_index_ = -1;
  std::vector<int> initial_components_, final_components_;
  int num_initial_conditions_ = 0;
  VectorX variable_lower_, variable_upper_;
  BlockSparseMatrix inequality_matrix_;
  VectorX inequality_upper_;
  // Index in constraint_jacobian_.blocks of interval k's block (and its T column block).
  std::vector<int> defect_block_, defect_duration_block_;
  // Index in residual_jacobian_.blocks of node k's / midpoint k's block (and T column).
  std::vector<int> node_residual_block_, node_residual_duration_block_;
  std::vector<int> mid_residual_block_, mid_residual_duration_block_;
  std::vector<int> node_residual_row_, mid_residual_row_;
  VectorX constraint_values_, residuals_;
  BlockSparseMatrix constraint_jacobian_, residual_jacobian_;
  // Scratch, sized at construction: per-node slopes and Jacobians, one midpoint's.
  MatrixX node_f_;  // nx x N
  std::vector<MatrixX> node_f_x_, node_f_u_;
  bool node_f_x_valid_0_ = true;  // false: the last Evaluate skipped ∂f/∂x at node 0
  VectorX f_m_, x_m_, u_m_, r_;
  // The midpoint Jacobians ∂f/∂x of every interval (DefectStateJacobianTimes), the node
  // spacing h of the last Evaluate.
  std::vector<MatrixX> mid_f_x_;
  double step_ = 0.0;
  MatrixX f_u_m_, r_x_, r_u_, dxm_dk_, dxm_dk1_, dxm_duk_, dxm_duk1_;
};

}  // namespace primer::control
