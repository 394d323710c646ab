#pragma once

/// @file
/// The MPC's prediction problem: the plant (PlantPredictor's dynamics and Jacobians) in scaled
/// units, with the seed's cost (its Eq. 2, arXiv 2207.12353) taken about a reference attitude
/// and rate (the banking-turn form of issue 11):
///
///   r = [√c1 vec(R_refᵀ R(q) - I);  √c2 (ω_B - ω_ref);  √c_u (u - u_nominal);  √c_v (u - p)],
///   ½‖r‖² = ½(c1‖R_refᵀR - I‖²_F + c2‖ω - ω_ref‖² + c_u‖u - u_nominal‖² + c_v‖u - p‖²)
/// per node (p: the primer lengths; u - p = τ ṗ in the actuator's linear range).
///
/// ## Scaling
/// The primer lengths (states) and the primer commands (controls) are in millimetres here
/// (the plant's are metres): the SQP's tolerances and the QP's interior point then see the
/// controls at order one, and a defect tolerance of 1e-8 is 1e-8 mm on the primers. Every
/// other state is in the plant's units (StateLayout). ToScaled / FromScaled convert.
/// x_s = S⁻¹ x, u_s = 1e3 u, so f_s = S⁻¹ f(S x_s, 1e-3 u_s), ∂f_s/∂x_s = S⁻¹ f_x S,
/// ∂f_s/∂u_s = 1e-3 S⁻¹ f_u.
///
/// ## State vector
/// The state is the predictor's (PlantPredictor, PredictorStates): with kFull the plant state
/// (nx = model.nx(), 69 for the Aerobat); with kReduced the plant state without the 16
/// aerodynamic mode amplitudes G̃, which the lifting line's linear invariant G̃ = P (a1 g_1 +
/// a2 g_2) determines (nx = model.nx() - N, 53). The reduction is exact on the invariant,
/// which holds for every state the plant reaches from ξ = 0, a steady or a trimmed ξ (its time
/// derivative is identically 0); the first 15 + 2 ns states (up to the primer lengths) are the
/// plant's in both. ToScaled takes a plant state, FromScaled gives one.
///
/// ## Primer modes (issue 11, deliverable 7)
/// With MpcPrimerModes::kAll the controls are every primer command of both wings (u, 2 ns:
/// the symmetric and the differential modes). With kDifferential they are the ns
/// differential amplitudes v (mm): u = u_offset + M v, u_left = u_nominal + v and
/// u_right = u_nominal - v, so the symmetric mode (u_left + u_right)/2 stays at its nominal
/// value (to rounding) whatever the solver does; ∂f/∂v = ∂f/∂u M, ∂r/∂v = ∂r/∂u M, and the
/// cost keeps its terms over the plant's commands u.

#include <functional>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "common/eigen_types.h"
#include "common/fields.h"
#include "control/optimal_control_problem.h"
#include "control/plant_predictor.h"
#include "plant/plant_model.h"

namespace primer::control {

/// Which primer modes the MPC's controls span (file comment, "Primer modes").
enum class MpcPrimerModes {
  kAll,           ///< every primer command of both wings: symmetric and differential
  kDifferential,  ///< left minus right only; the symmetric mode held at nominal
};
/// "all" / "differential".
std::string_view ToString(MpcPrimerModes modes);
/// @throws primer::Error naming the text and the valid values.
MpcPrimerModes MpcPrimerModesFromString(std::string_view text);

/// Weights of the MPC cost (the seed's c1, c2 were not published: [choice], documented in
/// MpcOptions).
struct MpcCost {
  /// c1 (>= 0): attitude error ‖R_refᵀR - I‖²_F (≈ 2θ² for a small rotation θ in rad).
  double attitude_weight = 1.0;
  /// c2 (s², >= 0): body-rate error ‖ω - ω_ref‖² (rad²/s²).
  double rate_weight = 1e-3;
  /// c_u (1/mm², >= 0): primer commands about their nominal lengths (a small regularizer that
  /// keeps the step's Hessian positive definite in directions the horizon does not see).
  double effort_weight = 1e-6;
  /// c_v (1/mm², >= 0): the commands' lead over the primer lengths, ‖u - p‖² (= τ²‖ṗ‖²: the
  /// primer rates), against command chatter. [choice] 1e-3, measured on the roll gimbal after
  /// a 6 rad/s kick (1 s, real-time iterations): 0 and 1e-4 leave a bang-bang chatter of the
  /// commands that keeps |p| near 1 rad/s within every cycle (attitude never inside the
  /// band); 1e-3 settles in 1.2 cycles with |p| < 0.01 rad/s after; 1e-2 slows it (2.4).
  double primer_rate_weight = 1e-3;

  /// CheckFields (common/fields.h): "MpcCost: field '<name>': <problem>".
  /// Field by field.
  bool operator==(const MpcCost&) const = default;
  bool IsValid(std::string* why) const;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("attitude_weight", &attitude_weight).NonNegative()
                 .Doc("c1: weight of the attitude error |R_ref^T R - I|_F^2 (seed Eq. 2)"));
    a->Visit(Field("rate_weight", &rate_weight).NonNegative().Unit("s^2")
                 .Doc("c2: weight of the body-rate error |w - w_ref|^2 (seed Eq. 2)"));
    a->Visit(Field("effort_weight", &effort_weight).NonNegative().Unit("1/mm^2")
                 .Doc("c_u: primer commands about their nominal lengths (a regularizer)"));
    a->Visit(Field("primer_rate_weight", &primer_rate_weight).NonNegative().Unit("1/mm^2")
                 .Doc("c_v: the commands' lead over the primer lengths |u - p|^2, against "
                      "chatter"));
  }
};

/// The plant as the MPC's prediction problem, in the scaled units of the file comment. Holds a
/// reference to `model`, which must outlive it. Not thread-safe.
class MpcProblem : public OptimalControlProblem {
 public:
  /// @throws primer::Error if options or cost are invalid.
  MpcProblem(const plant::PlantModel& model, const plant::PlantOptions& options,
             const MpcCost& cost, MpcPrimerModes modes = MpcPrimerModes::kAll,
             PredictorStates states = PredictorStates::kFull);

  /// The predictor's state count (file comment, "State vector").
  int nx() const override { return predictor_.nx(); }
  /// The controls: model.nu() plant commands (kAll) or model.num_sites() differential
  /// amplitudes (kDifferential); scaled (mm).
  int nu() const override { return static_cast<int>(control_map_.cols()); }
  int nr() const override { return 12 + 2 * model_.nu(); }
  bool IsTimeInvariant() const override { return true; }
  void Dynamics(double t, const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>& u,
                Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u) override;
  void StageResidual(double t, const Eigen::Ref<const VectorX>& x,
                     const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> r, MatrixX* r_x,
                     MatrixX* r_u) override;

  /// A reference along time: R_ref(t) (world from body) and ω_ref(t) (rad/s, body axes).
  using Reference = std::function<void(double time_s, Matrix3d* attitude, Vector3d* body_rate)>;
  /// A constant reference attitude R_ref and body rate ω_ref of the cost.
  void SetReference(const Matrix3d& attitude, const Vector3d& body_rate);
  /// A reference along time (evaluated at every node's time); replaces the constant one.
  void SetReference(Reference reference);

  /// Plant state (size model.nx()) to scaled predictor state (size nx()), and back (in
  /// kReduced FromScaled sets G̃ from the invariant).
  /// @throws primer::Error if the size is wrong.
  VectorX ToScaled(const Eigen::Ref<const VectorX>& x) const;
  VectorX FromScaled(const Eigen::Ref<const VectorX>& x_scaled) const;
  /// The predictor's state vector (file comment, "State vector").
  PredictorStates predictor_states() const { return predictor_.states(); }
  /// Scale of each state (size nx()): x = scale ⊙ x_s (1e-3 on the primer lengths, 1
  /// elsewhere).
  const VectorX& state_scale() const { return state_scale_; }
  /// Control unit: u (m) = kControlScale · u_s (mm).
  static constexpr double kControlScale = 1e-3;

  MpcPrimerModes primer_modes() const { return modes_; }
  /// The plant's commands (scaled, size model.nu()) of controls v (size nu()):
  /// u = control_offset() + control_map() v (kAll: u = v exactly).
  VectorX PlantCommands(const Eigen::Ref<const VectorX>& v) const;
  /// The controls whose plant commands are nearest to u (scaled, size model.nu()) in least
  /// squares: v = M⁺ (u - u_offset) (kAll: v = u; kDifferential: v = ½((u_L - u_nom,L) -
  /// (u_R - u_nom,R))).
  VectorX ControlsOf(const Eigen::Ref<const VectorX>& u) const;
  /// M (model.nu() x nu(); every row one entry ±1) and u_offset (scaled, size model.nu()).
  const MatrixX& control_map() const { return control_map_; }
  const VectorX& control_offset() const { return control_offset_; }

 private:
  const plant::PlantModel& model_;
  PlantPredictor predictor_;
  MpcCost cost_;
  VectorX state_scale_, nominal_u_scaled_;
  Reference reference_;
  VectorX x_plant_, u_plant_;
  MpcPrimerModes modes_ = MpcPrimerModes::kAll;
  MatrixX control_map_;   // M
  VectorX control_offset_;  // u_offset (scaled)
  VectorX u_scaled_;        // the plant's commands (scaled) of the last evaluation
  MatrixX f_u_plant_, r_u_plant_;  // Jacobians over the plant's commands (kDifferential)
};

}  // namespace primer::control
