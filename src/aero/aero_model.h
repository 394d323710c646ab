#pragma once

/// @file
/// The Aerobat's aerodynamics for the plant: 16 blade-element strips (2 proximal + 6 distal
/// per wing), quasi-steady drag, and lift either quasi-steady or from the unsteady
/// Wagner/lifting-line model Σ_Aero (unsteady_lift.h; reference/aerobat-model.md §4).
///
/// Strip order (N = 16): strips 0..7 are the left wing, 8..15 the right wing; within a wing
/// the proximal strips root to tip, then the distal ones (MakeStrips order). Strip j of
/// either wing has the same segment-frame geometry (AeroModel::strip). Lifting-line station j
/// sits at y = +span_station (left) or -span_station (right), span_station being the strip's
/// distance from the symmetry plane with the wing spread flat (the seed's fixed stations; the
/// lifting line does not follow the wing's dihedral or folding). No station lies over the body
/// (|y| < body radius): Γ(y) there is only the series' interpolation.
///
/// Per strip j, from v_j = velocity of its quarter-chord point relative to the air in its
/// segment frame (quasi_steady.h for U_j, l_j, d_j, and StripFlow for the fit angle α_j and the
/// sign s_j, -1 in reversed flow):
///   q_j = ½ c_j U_j s_j CL(α_j)   (kQuasiSteadyLift, the default)
///       = ½ a0 c_j s_j U_j sin α_j (kNormalVelocity: ½ a0 c_j times the normal velocity)
///       = ½ a0 c_j U_j s_j α_j    (kLinearLiftSlope, valid at small α only)
///   lift L_j = ρ U_j Γ_j w_j (unsteady, w_j = area_j / c_j)  or  ½ ρ U_j² A_j s_j CL(α_j)
///   drag D_j = ½ ρ U_j² A_j CD(α_j)          (always quasi-steady)
///   F_j = L_j l_j + D_j d_j                  (N, segment frame)
/// applied at the quarter chord, or in reversed flow at the other quarter chord: the point
/// p_SQ_S + (force_offset_x_m[j], 0, 0), force_offset_x_m[j] = -c_j/2 (StripFlow).
///
/// Why the fit demand is the default. The linear demand gives C_L = a0 α of 6–9 on the distal
/// strips at α = 60–80°, on top of Dickinson drag; the normal-velocity forcing bounds C_L by
/// a0 = 2π only; the fit's C_L stays below 1.8. Measured on the `aerobat` plant with the body
/// held at the reference condition (2.08 m/s, 16°, gravity off), cycle-2 means of the nose-up
/// aerodynamic moment about the system centre of mass, the distal strips' world-x force and
/// lift/weight (tests/plant/flight_condition_test.cc):
///   kQuasiSteadyLift  0.0041 N·m   -0.25 N (net drag)   0.37
///   kNormalVelocity   0.028 N·m     0.07 N              0.62
///   kLinearLiftSlope  0.038 N·m     0.18 N              0.71
/// With w_j = A_j / c_j the unsteady lift of an isolated strip in steady flow equals the
/// quasi-steady lift ½ ρ U² A C_l.

#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "aero/planform.h"
#include "aero/quasi_steady.h"
#include "aero/unsteady_lift.h"
#include "common/eigen_types.h"
#include "common/error.h"
#include "common/units.h"

namespace primer::aero {

/// 3 × N matrix of scalar T (one column per strip).
template <typename T>
using Matrix3XT = Eigen::Matrix<T, 3, Eigen::Dynamic>;

/// What circulation the unsteady model is asked to reach per strip (its input y1).
enum class CirculationDemand {
  /// q = ½ a0 c U α: thin-airfoil lift slope, as in the seed's Σ_Aero (small α only).
  kLinearLiftSlope,
  /// q = ½ c U CL(α) with the quasi-steady fit (the default): the unsteady lift then relaxes
  /// to the quasi-steady lift (less the induced-downwash loss) at high angles of attack too.
  kQuasiSteadyLift,
  /// q = ½ a0 c v_n with v_n = U sin α the strip's normal velocity: the group's forcing in its
  /// dimensionally consistent form; bounded, but by C_L = a0 (2π) rather than the fit's 1.8.
  kNormalVelocity,
};

/// "linear_lift_slope", "quasi_steady_lift" or "normal_velocity".
std::string_view ToString(CirculationDemand demand);

/// Inverse of ToString. @throws primer::Error naming the text and the valid values.
CirculationDemand CirculationDemandFromString(std::string_view text);

/// Options of the Aerobat aerodynamics (STYLE §3 shape).
struct AeroOptions {
  /// The quasi-steady coefficient fit (drag always; lift when unsteady_lift is false).
  QuasiSteadyModel quasi_steady_model = QuasiSteadyModel::kDickinson1999;
  /// Lift from the unsteady Wagner/lifting-line model (true) or quasi-steady (false). The
  /// unsteady states are integrated either way; only the lift reported changes.
  bool unsteady_lift = true;
  /// The unsteady model's input (bounded by default; the file comment says why).
  CirculationDemand circulation_demand = CirculationDemand::kQuasiSteadyLift;
  /// Air density ρ (kg/m³), > 0. 1.225 by default [choice]; the group's code uses 1.0.
  double air_density_kgpm3 = 1.225;
  /// 2-D lift slope a0 (1/rad), > 0; 2π (thin airfoil).
  double lift_slope_per_rad = 2.0 * kPi;
  /// Root chord c0 (m), > 0; scales the seed's dimensionless mode amplitudes only.
  double root_chord_m = 0.16;
  /// Regularization speed ε (m/s), > 0, that keeps U, α and the forces smooth at zero relative
  /// velocity (quasi_steady.h). Larger values smooth more but bias forces at speeds near ε.
  double regularization_speed_mps = kDefaultRegularizationSpeed;
  /// The Wagner approximation (R.T. Jones by default).
  WagnerCoefficients wagner;

  /// True if usable; otherwise false and "AeroOptions: field '<field>': <problem>".
  bool IsValid(std::string* why) const;

  template <typename Archive>
  void Serialize(Archive* a) {
    using QS = QuasiSteadyModel;
    using CD = CirculationDemand;
    a->Visit(Field("quasi_steady_model", &quasi_steady_model)
                 .Enum({QS::kDickinson1999, QS::kAerobatLoadCell},
                       [](QS m) { return ToString(m); }));
    a->Visit(Field("unsteady_lift", &unsteady_lift).Doc("lift from the unsteady model"));
    a->Visit(Field("circulation_demand", &circulation_demand)
                 .Enum({CD::kLinearLiftSlope, CD::kQuasiSteadyLift, CD::kNormalVelocity},
                       [](CD d) { return ToString(d); }));
    a->Visit(Field("air_density_kgpm3", &air_density_kgpm3).Positive().Unit("kg/m^3"));
    a->Visit(Field("lift_slope_per_rad", &lift_slope_per_rad).Positive().Unit("1/rad"));
    a->Visit(Field("root_chord_m", &root_chord_m).Positive().Unit("m"));
    a->Visit(Field("regularization_speed_mps", &regularization_speed_mps).Positive()
                 .Unit("m/s"));
    a->Visit(Field("wagner", &wagner));
  }
};

/// Immutable model: strips, lifting-line stations and the factored unsteady model.
class AeroModel {
 public:
  /// Number of wings (left, right).
  static constexpr int kNumWings = 2;

  /// @throws primer::Error if the planform or the options are invalid (message names the
  ///   field), or the stations make the lifting line singular.
  AeroModel(const WingPlanform& planform, const AeroOptions& options);

  /// N = 16 for the Aerobat: strips over both wings (= lifting-line stations = modes).
  int num_strips() const { return static_cast<int>(2 * wing_strips_.size()); }
  /// Strips of one wing (8 for the Aerobat).
  int num_strips_per_wing() const { return static_cast<int>(wing_strips_.size()); }
  /// 3N = 48: the unsteady state size.
  int num_states() const { return unsteady_.num_states(); }
  /// Geometry of strip j in [0, N) in its segment frame (strip j mod num_strips_per_wing).
  const Strip& strip(int j) const { return wing_strips_[j % wing_strips_.size()]; }
  /// 0 for the left wing's strips, 1 for the right wing's.
  int wing_of_strip(int j) const { return j / num_strips_per_wing(); }
  /// The strips of one wing (MakeStrips order), shared by both wings.
  const std::vector<Strip>& wing_strips() const { return wing_strips_; }
  /// The planform the model was built from (a copy).
  const WingPlanform& planform() const { return planform_; }
  /// The options in effect (a copy), for reports.
  const AeroOptions& options() const { return options_; }
  /// The unsteady lifting-line model over the N stations.
  const UnsteadyLiftModel& unsteady() const { return unsteady_; }
  /// Chord c_j (m) of strip j, size N (strip(j).chord_m, contiguous for the strip loop).
  const Eigen::VectorXd& strip_chord_m() const { return strip_chord_m_; }
  /// Area A_j (m²) of strip j, size N (strip(j).area_m2).
  const Eigen::VectorXd& strip_area_m2() const { return strip_area_m2_; }

 private:
  WingPlanform planform_;
  AeroOptions options_;
  std::vector<Strip> wing_strips_;
  UnsteadyLiftModel unsteady_;
  Eigen::VectorXd strip_chord_m_, strip_area_m2_;
};

/// Per-strip values on doubles (for a Jet, of its value parts), computed by the strip loop of
/// EvaluateAero in one pass over all strips that GCC vectorizes. Size N each. With τ_j =
/// tan(α_j/2) = -vz_j / (U_j + |vx_j|) (quasi_steady.h, StripFlow):
struct StripFlowValues {
  /// Sizes every member for n strips.
  explicit StripFlowValues(int n);

  Eigen::VectorXd vx, vz;            ///< chord-plane components of v_S (m/s), copied
  Eigen::VectorXd speed;             ///< U_j (m/s)
  Eigen::VectorXd alpha;             ///< fit angle α_j = 2 atan τ_j (rad)
  Eigen::VectorXd lift_sign;         ///< s_j: +1 forward flow, -1 reversed
  Eigen::VectorXd lift_coefficient;  ///< s_j CL(α_j)
  Eigen::VectorXd drag_coefficient;  ///< CD(α_j)
  Eigen::VectorXd sin_alpha;         ///< sin α_j = 2 τ_j / (1 + τ_j²) (exact identity)
  /// Partial derivatives, filled for a Jet evaluation only: ∂α/∂vx, ∂α/∂vz (rad s/m),
  /// s_j dCL/dα, dCD/dα (1/rad) and cos α_j = (1 - τ_j²) / (1 + τ_j²).
  Eigen::VectorXd alpha_dvx, alpha_dvz, lift_coefficient_dalpha, drag_coefficient_dalpha,
      cos_alpha;
};

namespace internal {

/// The strip loop: fills every value of `f` from f->vx, f->vz (sizes n); the partial
/// derivatives too if kDerivatives. Straight-line code over doubles (no libm call: the
/// branch-free functions of strip_math.h), vectorized by GCC. Never allocates.
template <bool kDerivatives>
void EvaluateStripFlows(const QuasiSteadyFit& fit, double epsilon, StripFlowValues* f);

/// A function of (vx, vz) with value `value` and partial derivatives d_dvx, d_dvz, as a T:
/// the value alone for double; for a Jet, its derivative part by the chain rule through the
/// Jets vx and vz (whose values the caller used).
template <typename T>
T ComposeStripValue(double value, double d_dvx, double d_dvz, const T& vx, const T& vz) {
  if constexpr (std::is_arithmetic_v<T>) {
    return value;
  } else {
    T result;
    result.a = value;
    result.v = d_dvx * vx.v + d_dvz * vz.v;
    return result;
  }
}

/// The value part of a double or a Jet.
template <typename T>
double ValueOf(const T& x) {
  if constexpr (std::is_arithmetic_v<T>) {
    return x;
  } else {
    return x.a;
  }
}

}  // namespace internal

/// Scratch and results of EvaluateAero, sized once from the model (N strips).
template <typename T>
struct AeroWorkspace {
  /// Sizes every member from `model`; the workspace must be used with that model only.
  explicit AeroWorkspace(const AeroModel& model)
      : unsteady(model.unsteady()),
        flow(model.num_strips()),
        speed(model.num_strips()),
        alpha(model.num_strips()),
        lift_coefficient(model.num_strips()),
        drag_coefficient(model.num_strips()),
        demand(model.num_strips()),
        force_offset_x_m(Eigen::VectorXd::Zero(model.num_strips())),
        lift(model.num_strips()),
        drag(model.num_strips()),
        force_S(3, model.num_strips()),
        state_dot(model.num_states()) {}

  UnsteadyLiftWorkspace<T> unsteady;  ///< modes, circulation Γ_j, circulatory lift, wake
  StripFlowValues flow;               ///< the strip loop's values on doubles
  VectorXT<T> speed;                  ///< U_j (m/s), size N
  VectorXT<T> alpha;                  ///< fit angle α_j (rad; reflected in reversed flow), size N
  VectorXT<T> lift_coefficient;       ///< quasi-steady s_j CL(α_j) along l_j, size N
  VectorXT<T> drag_coefficient;       ///< quasi-steady CD(α_j), size N
  VectorXT<T> demand;                 ///< q_j (m²/s), the unsteady model's input, size N
  /// Chordwise (segment x) offset (m) of strip j's force from its quarter-chord point: 0, or
  /// -c_j/2 in reversed flow (the other quarter chord). Size N.
  Eigen::VectorXd force_offset_x_m;
  VectorXT<T> lift;                   ///< L_j (N), magnitude along l_j, size N
  VectorXT<T> drag;                   ///< D_j (N), magnitude along d_j, size N
  Matrix3XT<T> force_S;               ///< F_j (N) in strip j's segment frame, 3 × N
  VectorXT<T> state_dot;              ///< ξ̇ (m²/s²), size 3N
};

/// The hot aerodynamic evaluation: forces on all strips and the unsteady state derivative.
/// v_S: 3 × N, column j = velocity (m/s) of strip j's quarter-chord point relative to the air,
///   in strip j's segment frame. state: ξ, size 3N (unsteady_lift.h Eq. 7).
/// Results in ws: force_S (N, apply at model.strip(j).p_SQ_S), state_dot, and the per-strip
/// intermediates. Never allocates. T = double or ceres::Jet.
template <typename T>
void EvaluateAero(const AeroModel& model, const Eigen::Ref<const Matrix3XT<T>>& v_S,
                  const Eigen::Ref<const VectorXT<T>>& state, AeroWorkspace<T>* ws) {
  constexpr bool kIsDouble = std::is_arithmetic_v<T>;
  const AeroOptions& o = model.options();
  const int n = model.num_strips();
  PRIMER_ASSERT(v_S.cols() == n && state.size() == model.num_states());
  const double rho = o.air_density_kgpm3;
  const Eigen::VectorXd& chord = model.strip_chord_m();
  const Eigen::VectorXd& area = model.strip_area_m2();
  // Speed, fit angle and coefficients of every strip in one vectorized pass on doubles (for a
  // Jet on the value parts: both evaluations then round identically), then the Jets' derivative
  // parts from the partials by the chain rule.
  StripFlowValues& f = ws->flow;
  for (int j = 0; j < n; ++j) {
    f.vx[j] = internal::ValueOf(v_S(0, j));
    f.vz[j] = internal::ValueOf(v_S(2, j));
  }
  internal::EvaluateStripFlows<!kIsDouble>(QuasiSteadyFitOf(o.quasi_steady_model),
                                          o.regularization_speed_mps, &f);
  for (int j = 0; j < n; ++j) {
    const T& vx = v_S(0, j);
    const T& vz = v_S(2, j);
    const double inv_u = kIsDouble ? 0.0 : 1.0 / f.speed[j];
    const double a_dvx = kIsDouble ? 0.0 : f.alpha_dvx[j];
    const double a_dvz = kIsDouble ? 0.0 : f.alpha_dvz[j];
    const double cl_da = kIsDouble ? 0.0 : f.lift_coefficient_dalpha[j];
    const double cd_da = kIsDouble ? 0.0 : f.drag_coefficient_dalpha[j];
    ws->speed[j] = internal::ComposeStripValue<T>(f.speed[j], f.vx[j] * inv_u, f.vz[j] * inv_u,
                                                  vx, vz);
    ws->alpha[j] = internal::ComposeStripValue<T>(f.alpha[j], a_dvx, a_dvz, vx, vz);
    ws->lift_coefficient[j] = internal::ComposeStripValue<T>(
        f.lift_coefficient[j], cl_da * a_dvx, cl_da * a_dvz, vx, vz);
    ws->drag_coefficient[j] = internal::ComposeStripValue<T>(
        f.drag_coefficient[j], cd_da * a_dvx, cd_da * a_dvz, vx, vz);
    ws->force_offset_x_m[j] = f.lift_sign[j] < 0.0 ? -0.5 * chord[j] : 0.0;
  }
  switch (o.circulation_demand) {
    case CirculationDemand::kQuasiSteadyLift:
      for (int j = 0; j < n; ++j) {
        ws->demand[j] = ((0.5 * chord[j]) * ws->speed[j]) * ws->lift_coefficient[j];
      }
      break;
    case CirculationDemand::kNormalVelocity:
      for (int j = 0; j < n; ++j) {
        const double cos_a = kIsDouble ? 0.0 : f.cos_alpha[j];
        const double a_dvx = kIsDouble ? 0.0 : f.alpha_dvx[j];
        const double a_dvz = kIsDouble ? 0.0 : f.alpha_dvz[j];
        const T sin_alpha = internal::ComposeStripValue<T>(f.sin_alpha[j], cos_a * a_dvx,
                                                           cos_a * a_dvz, v_S(0, j), v_S(2, j));
        ws->demand[j] = ((0.5 * chord[j]) * ws->speed[j]) *
                        ((f.lift_sign[j] * o.lift_slope_per_rad) * sin_alpha);
      }
      break;
    case CirculationDemand::kLinearLiftSlope:
      for (int j = 0; j < n; ++j) {
        ws->demand[j] = ((0.5 * chord[j]) * ws->speed[j]) *
                        ((f.lift_sign[j] * o.lift_slope_per_rad) * ws->alpha[j]);
      }
      break;
  }
  EvaluateUnsteadyLift<T>(model.unsteady(), state, ws->demand, ws->speed, &ws->unsteady,
                          ws->state_dot);
  for (int j = 0; j < n; ++j) {
    const T dynamic_force = (0.5 * rho * area[j]) * ws->speed[j] * ws->speed[j];
    ws->lift[j] = o.unsteady_lift ? T(ws->unsteady.lift[j])
                                  : T(dynamic_force * ws->lift_coefficient[j]);
    ws->drag[j] = dynamic_force * ws->drag_coefficient[j];
    // l = (-vz, 0, vx)/U, d = -(vx, 0, vz)/U.
    const T inv_speed = 1.0 / ws->speed[j];
    const T& vx = v_S(0, j);
    const T& vz = v_S(2, j);
    ws->force_S(0, j) = (-ws->lift[j] * vz - ws->drag[j] * vx) * inv_speed;
    ws->force_S(1, j) = T(0.0);
    ws->force_S(2, j) = (ws->lift[j] * vx - ws->drag[j] * vz) * inv_speed;
  }
}

/// The lifting-line geometry AeroModel builds from a planform: N = 2 × strips per wing
/// stations at ±span_station, chord = strip chord, width = area / chord, span = full span.
/// @throws primer::Error if the planform is invalid.
LiftingLineGeometry AerobatLiftingLine(const WingPlanform& planform);

}  // namespace primer::aero
