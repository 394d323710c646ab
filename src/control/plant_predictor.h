#pragma once

/// @file
/// The plant as an OptimalControlProblem: the MPC's prediction model and the seed's cost (its
/// Eq. 2, arXiv 2207.12353):
///   dynamics  ẋ = f(x, u), plant/plant_dynamics.h (EvaluateDynamics), time-invariant (the
///             crank angle is a state);
///   residual  r = [√c1 vec(R_WB(q) - I); √c2 ω_B; √c_u (u - u_nominal)],
///             so ½‖r‖² = ½(c1‖R - I‖²_F + c2‖ω‖² + c_u‖u - u_nominal‖²) per node.
///
/// ## Derivatives
/// ∂f/∂(x, u) by one forward-mode pass with fixed-size Jets (ceres::Jet<double,
/// kPredictorJetWidth>) over only the variables that enter f nonlinearly — attitude (4),
/// velocity (3), body rate (3), crank angle and rate (2), primer lengths (2 ns) and commands
/// (2 ns): 24 for the Aerobat's 3 sites — plus the columns the structure gives:
/// - position (3): zero (f does not depend on where the body is);
/// - aerodynamic states ξ = [G̃; g_1; g_2] (3N, aero/unsteady_lift.h): f is linear in ξ with
///   coefficients that depend on the strip speeds U only. Their rows of ξ̇ are the model's
///   A(U) of Eq. (8) (-P W K, -a1 P Λ1, -a2 P Λ2; -Λ_i K, -Λ_i; W = a1 Λ1 + a2 Λ2); with
///   unsteady lift, the lift L_j = ρ w_j U_j (S G)_j moves the mechanics by ∂L/∂G̃ = C's first
///   block, mapped through the strip's generalized force (plant_dynamics.h, K4) and the free
///   rows' mass matrix, M_ff⁻¹ ∂rhs_f; g_1 and g_2 do not enter the mechanics.
/// The plant's Jet path supplies the linkage slopes analytically except the third crank
/// derivatives (plant_dynamics.h, "Jets"). ReferenceDynamics keeps the all-input chunked Jet
/// Jacobian (three passes of kJetChunk = 25) as the reference the structured one is tested
/// and benchmarked against; models with more than kPredictorJetWidth nonlinear inputs (more
/// than 3 sites) use it. ∂r by Jets over q (4) and directly.
/// The Jet passes run in the portable, AVX2 or AVX-512 code the CPU has (control/jet_code.h;
/// the same results bit for bit).
/// A failed plant evaluation (a linkage that cannot close, a mass matrix that is not positive
/// definite) returns NaN in f, which the solvers report as a numerical failure or backtrack on.

#include <memory>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "common/eigen_types.h"
#include "control/jet_code.h"
#include "control/optimal_control_problem.h"
#include "plant/plant_model.h"

namespace primer::control {

/// Weights of the seed's cost (its c1, c2 were not published: [choice]).
struct PredictorCost {
  /// c1 (1/s per unit ‖R - I‖²_F, >= 0): attitude error.
  double attitude_weight = 1.0;
  /// c2 (s²/rad² per s, >= 0): body-rate error.
  double rate_weight = 0.01;
  /// c_u (1/m² per s, >= 0): primer effort about the nominal lengths (a small regularizer).
  double effort_weight = 0.0;

  bool IsValid(std::string* why) const;
};

/// Which aerodynamic states the predictor's state vector carries.
enum class PredictorStates {
  /// All of the plant's: x is the plant state (nx = model.nx(), 69 for the Aerobat).
  kFull,
  /// Without the 16 mode-amplitude states G̃, which the lifting line's linear invariant
  /// G̃ = P (a1 g_1 + a2 g_2) (aero/unsteady_lift.h, Eq. 7) determines: x = [plant state up to
  /// the aerodynamic states; g_1; g_2] (nx = model.nx() - N, 53 for the Aerobat). Exact for
  /// every plant state on the invariant — ξ = 0, a steady or trimmed ξ, and anything RK4
  /// integrates from those (PlantPredictor::AeroInvariantResidual checks a state).
  kReduced,
};

/// "full" / "reduced".
std::string_view ToString(PredictorStates states);
/// @throws primer::Error naming the text and the valid values.
PredictorStates PredictorStatesFromString(std::string_view text);

/// Jet chunk width of the reference (all-input) Jacobian, PlantPredictor::ReferenceDynamics.
inline constexpr int kJetChunk = 25;

/// The plant model as the MPC's prediction problem. Holds a reference to `model`, which must
/// outlive it. Not thread-safe (it owns workspaces).
class PlantPredictor : public OptimalControlProblem {
 public:
  /// @throws primer::Error if options or cost are invalid.
  PlantPredictor(const plant::PlantModel& model, const plant::PlantOptions& options,
                 const PredictorCost& cost, PredictorStates states = PredictorStates::kFull);
  ~PlantPredictor() override;

  int nx() const override;
  int nu() const override;
  int nr() const override;
  bool IsTimeInvariant() const override { return true; }
  void Dynamics(double t, const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>& u,
                Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u) override;
  void StageResidual(double t, const Eigen::Ref<const VectorX>& x,
                     const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> r, MatrixX* r_x,
                     MatrixX* r_u) override;

  /// The state vector this predictor works in.
  PredictorStates states() const { return states_; }
  /// The predictor's state (size nx()) of a plant state (size model.nx()): the plant state
  /// itself, or in kReduced without G̃.
  VectorX PredictorState(const Eigen::Ref<const VectorX>& plant_state) const;
  /// The plant state (size model.nx()) of a predictor state (size nx()); in kReduced G̃ from
  /// the invariant.
  VectorX PlantState(const Eigen::Ref<const VectorX>& predictor_state) const;
  /// max |G̃ - P (a1 g_1 + a2 g_2)| (m²/s) of a plant state: 0 to round-off where kReduced is
  /// exact. Its time derivative is identically 0 under the plant's dynamics.
  double AeroInvariantResidual(const Eigen::Ref<const VectorX>& plant_state) const;

  /// The reference Jacobian: f and ∂f/∂(x, u) by Jets over all plant inputs in chunks of
  /// kJetChunk (what Dynamics computed before the structured path; ~3× slower for the
  /// Aerobat), reduced like Dynamics in kReduced. Same contract as Dynamics with f_x or f_u
  /// non-null.
  void ReferenceDynamics(const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>& u,
                         Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u);

  /// True if Dynamics differentiates by the structured path (at most kPredictorJetWidth
  /// nonlinear inputs), false if it falls back to ReferenceDynamics.
  bool UsesStructuredJacobian() const;

  /// The machine code of the structured Jet passes (jet_code.h): DefaultJetCode() at
  /// construction. Every code gives the same results bit for bit.
  JetCode jet_code() const { return jet_code_; }
  /// @throws primer::Error if `code` is not available in this build or on this CPU.
  void set_jet_code(JetCode code);

 private:
  // The aerodynamic states' columns of ∂f/∂x after a structured Jet pass (file comment).
  void FillAerodynamicColumns(const Eigen::Ref<const VectorX>& x, MatrixX* f_x);
  // Dynamics and ReferenceDynamics on the plant state (full sizes).
  void FullDynamics(const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>& u,
                    Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u);
  void FullReferenceDynamics(const Eigen::Ref<const VectorX>& x,
                             const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> f,
                             MatrixX* f_x, MatrixX* f_u);
  // kReduced: the plant state of x into the workspace, and the plant's f and Jacobians (in the
  // workspace) onto the predictor's.
  void Expand(const Eigen::Ref<const VectorX>& x) const;
  void Reduce(Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u, bool with_jacobians) const;

  struct Workspaces;
  const plant::PlantModel& model_;
  plant::PlantOptions options_;
  PredictorCost cost_;
  VectorX nominal_u_;
  PredictorStates states_;
  JetCode jet_code_;
  std::unique_ptr<Workspaces> ws_;
};

}  // namespace primer::control
