#pragma once

/// @file
/// Quasi-steady blade-element aerodynamics of one strip (reference/aerobat-model.md §4).
///
/// Coefficient fits (α in degrees inside the trigonometric functions, as published):
/// - Dickinson, Lehmann & Sane, "Wing rotation and the aerodynamic basis of insect flight",
///   Science 284 (1999), Fig. 3 fits:
///     CL = 0.225 + 1.58 sin(2.13 α_deg - 7.20),  CD = 1.92 - 1.55 cos(2.04 α_deg - 9.82);
/// - the Aerobat load-cell fit (the group's code):
///     CL = -0.4802 + 6.5892 sin(2.4974 α_deg - 6.3210),
///     CD =  2.2481 - 1.7594 cos(2.4843 α_deg - 9.3407).
///
/// Strip kinematics. v = v_SQ_S is the velocity of the strip's quarter-chord point relative to
/// the air (point velocity minus wind), expressed in the segment frame S (x chordwise toward the
/// leading edge, y spanwise, z normal; planform.h). The spanwise component is ignored (strip
/// theory). With vx = v.x, vz = v.z:
///   U = sqrt(vx² + vz² + ε²)                 speed in the chord plane (m/s), ε = regularization
///   α = 2 atan(-vz / (U + vx))               angle of attack (rad) = atan2(-vz, vx) for |v| ≫ ε
///   d = -(vx, 0, vz) / U                     drag direction (along the relative air flow)
///   l = (-vz, 0, vx) / U = y × d             lift direction (⟂ relative flow, +z at α = 0)
///   F = ½ ρ U² A (CL(α) l + CD(α) d)         force (N) at the quarter chord, frame S.
/// The air approaching from below (wing moving down, vz < 0) gives α > 0 and lift toward +z.
///
/// Zero relative velocity. ε > 0 makes U >= ε and U + vx > 0 everywhere, so α, U and F are
/// smooth (C∞) functions of v, finite with finite derivatives at v = 0 (where α = 0 and
/// F = ½ ρ ε A (CL l' + CD d') with l', d' -> 0, i.e. F -> 0 as v -> 0). For |v| ≫ ε the
/// relative change is O(ε²/|v|²): with the default ε = 1e-6 m/s this is invisible at flight
/// speeds. α lies in (-π, π]. Reversed flow (vx < 0) evaluates the fits at the reflected angle
/// α' of StripFlow, which is smooth there; α itself, where atan2 jumps from π to -π (vz
/// crossing 0 with vx < 0), sweeps smoothly from π through 0 to -π within a band |vz| ~ ε (a
/// measure-ε region, but its
/// derivatives there are large, O(1/ε)).
///
/// Double and ceres::Jet evaluations round identically (the code divides only by double
/// scalars or by reciprocals, as Jet does), so the Jet's value part equals the double result.
///
/// Everything here is templated on the scalar T (double or ceres::Jet) and never allocates.

#include <cmath>
#include <string_view>
#include <type_traits>

#include "common/eigen_types.h"
#include "common/units.h"

namespace primer::aero {

/// Which quasi-steady coefficient fit to use.
enum class QuasiSteadyModel {
  kDickinson1999,    ///< Dickinson et al. 1999 (the default).
  kAerobatLoadCell,  ///< The Aerobat load-cell fit.
};

/// "dickinson1999" or "aerobat_load_cell".
std::string_view ToString(QuasiSteadyModel model);

/// Inverse of ToString. @throws primer::Error naming the text and the valid values.
QuasiSteadyModel QuasiSteadyModelFromString(std::string_view text);

/// The constants of a coefficient fit, CL = cl0 + cl1 sin(cl_rate α_deg - cl_phase_deg) and
/// CD = cd0 - cd1 cos(cd_rate α_deg - cd_phase_deg), the trigonometric arguments in degrees.
struct QuasiSteadyFit {
  double cl0, cl1, cl_rate, cl_phase_deg;
  double cd0, cd1, cd_rate, cd_phase_deg;
};

/// The constants of `model` (the file comment's numbers).
constexpr QuasiSteadyFit QuasiSteadyFitOf(QuasiSteadyModel model) {
  switch (model) {
    case QuasiSteadyModel::kDickinson1999:
      return {0.225, 1.58, 2.13, 7.20, 1.92, 1.55, 2.04, 9.82};
    case QuasiSteadyModel::kAerobatLoadCell:
      return {-0.4802, 6.5892, 2.4974, 6.3210, 2.2481, 1.7594, 2.4843, 9.3407};
  }
  return {};
}

/// Lift and drag coefficients (dimensionless) at angle of attack `alpha` (rad) for `model`,
/// with std::sin and std::cos (the reference; EvaluateAero's strip loop evaluates the same
/// expressions with the branch-free functions of strip_math.h).
template <typename T>
void QuasiSteadyCoefficients(QuasiSteadyModel model, const T& alpha, T* cl, T* cd) {
  using std::cos;
  using std::sin;
  const QuasiSteadyFit f = QuasiSteadyFitOf(model);
  const T alpha_deg = alpha * (1.0 / kRadiansPerDegree);
  *cl = f.cl0 + f.cl1 * sin((f.cl_rate * alpha_deg - f.cl_phase_deg) * kRadiansPerDegree);
  *cd = f.cd0 - f.cd1 * cos((f.cd_rate * alpha_deg - f.cd_phase_deg) * kRadiansPerDegree);
}

/// The default regularization speed ε (m/s) for zero relative velocity (see the file comment).
inline constexpr double kDefaultRegularizationSpeed = 1e-6;

/// Speed in the chord plane and angle of attack of a strip.
/// v_S: velocity of the strip point relative to the air, segment frame (m/s).
/// epsilon: regularization speed (m/s), > 0.
/// speed: U (m/s), >= epsilon. alpha: angle of attack (rad), in (-π, π].
template <typename T>
void StripKinematics(const Vector3<T>& v_S, double epsilon, T* speed, T* alpha) {
  using std::atan;
  using std::sqrt;
  const T& vx = v_S[0];
  const T& vz = v_S[2];
  *speed = sqrt(vx * vx + vz * vz + epsilon * epsilon);
  // Half-angle form of atan2: smooth because U + vx > 0 whenever epsilon > 0. Written as a
  // product with the reciprocal because that is how ceres::Jet divides: double and Jet values
  // then round identically.
  *alpha = 2.0 * atan(-vz * (1.0 / (*speed + vx)));
}

/// Flow over a strip as the coefficient fits see it. Forward flow (vx >= 0, the air arriving at
/// the leading edge): the fit angle is α and the force acts at the quarter chord. Reversed flow
/// (vx < 0, the air arriving at the trailing edge): the strip is an airfoil mirrored about its
/// mid-chord, as in the group's code: the fit is evaluated at the reflected angle
/// α' = atan2(-vz, -vx) (π - α for α > 0, -π - α for α < 0), the lift acts along -l (the
/// mirrored airfoil's lift direction), and the force acts at the other quarter chord (three
/// quarters of the chord behind the leading edge). The switch at vx = 0 is discontinuous
/// (by 2 CL(90°) ½ρU²A along l, 0.20 of the dynamic force with the Dickinson fit).
template <typename T>
struct StripFlow {
  T speed;           ///< U (m/s), >= ε
  T fit_alpha;       ///< the angle (rad) the fit is evaluated at: α, or α' in reversed flow
  double lift_sign;  ///< +1 (forward flow) or -1 (reversed): lift = lift_sign · CL(fit_alpha) along l
  bool reversed;     ///< vx < 0
};

/// True if the flow over a strip with relative velocity v_S is reversed (vx < 0; StripFlow).
template <typename T>
bool IsReversedFlow(const Vector3<T>& v_S) {
  if constexpr (std::is_arithmetic_v<T>) {
    return v_S[0] < 0.0;
  } else {
    return v_S[0].a < 0.0;
  }
}

/// StripFlow of relative velocity v_S (segment frame), regularization speed ε (m/s, > 0).
template <typename T>
StripFlow<T> ClassifyStripFlow(const Vector3<T>& v_S, double epsilon) {
  using std::atan;
  using std::sqrt;
  StripFlow<T> flow;
  const T& vx = v_S[0];
  const T& vz = v_S[2];
  flow.speed = sqrt(vx * vx + vz * vz + epsilon * epsilon);
  flow.reversed = IsReversedFlow(v_S);
  flow.lift_sign = flow.reversed ? -1.0 : 1.0;
  // α = atan2(-vz, vx) (StripKinematics), or α' = atan2(-vz, -vx) in reversed flow, in
  // half-angle form: smooth because U + vx > 0, resp. U - vx > 0 there.
  flow.fit_alpha = flow.reversed ? T(2.0 * atan(-vz * (1.0 / (flow.speed - vx))))
                                 : T(2.0 * atan(-vz * (1.0 / (flow.speed + vx))));
  return flow;
}

/// Lift and drag unit directions (segment frame) for relative velocity v_S and its chord-plane
/// speed U (from StripKinematics): l = (-vz, 0, vx)/U, d = -(vx, 0, vz)/U.
template <typename T>
void LiftDragDirections(const Vector3<T>& v_S, const T& speed, Vector3<T>* lift_dir,
                        Vector3<T>* drag_dir) {
  const T inv = 1.0 / speed;
  *lift_dir = Vector3<T>(-v_S[2] * inv, T(0.0), v_S[0] * inv);
  *drag_dir = Vector3<T>(-v_S[0] * inv, T(0.0), -v_S[2] * inv);
}

/// Quasi-steady force (N, segment frame) on a strip of area `area_m2` (m², > 0) moving with
/// velocity v_S (m/s, segment frame) relative to air of density `rho` (kg/m³):
/// F = ½ ρ U² A (s CL(α_fit) l + CD(α_fit) d) with the StripFlow's sign s and fit angle (α in
/// forward flow). The caller applies it at the quarter chord, or in reversed flow at the other
/// quarter chord (StripFlow).
template <typename T>
Vector3<T> QuasiSteadyStripForce(QuasiSteadyModel model, double rho, double area_m2,
                                 const Vector3<T>& v_S,
                                 double epsilon = kDefaultRegularizationSpeed) {
  const StripFlow<T> flow = ClassifyStripFlow(v_S, epsilon);
  T cl(0.0), cd(0.0);
  QuasiSteadyCoefficients(model, flow.fit_alpha, &cl, &cd);
  cl *= flow.lift_sign;
  // ½ ρ U² A (CL l + CD d) with l, d carrying 1/U: one factor U remains.
  const T k = (0.5 * rho * area_m2) * flow.speed;
  return Vector3<T>(k * (-cl * v_S[2] - cd * v_S[0]), T(0.0), k * (cl * v_S[0] - cd * v_S[2]));
}

}  // namespace primer::aero
