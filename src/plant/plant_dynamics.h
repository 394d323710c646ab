#pragma once

/// @file
/// The plant's right-hand side ẋ = f(x, u), generic in the scalar type T (double or
/// ceres::Jet) so that the collocation can differentiate it.
///
/// Method (Kane's equations, e.g. Kane & Levinson 1985, ch. 6). Generalized speeds
/// w = (V_B, ω_B, φ̇): V_B = R_WBᵀ v_WB_W, ω_B the body rates, φ̇ the crank rate. For every rigid
/// part i (the body and the four wing segments) with mass m_i, inertia I_i (body frame, about
/// its CoM), CoM r_i (body frame) and joint motion from constraint (C1) of plant_model.h:
///   a_i = P_i ẇ' + c_i,   α_i = Q_i ẇ' + d_i,   ẇ' = (A_B, ω̇_B, φ̈)                     (K1)
///   P_i = [I | -[r_i]× | ∂r_i/∂φ],  Q_i = [0 | I | ∂ω_i/∂φ̇]                            (K2)
///   c_i = ω×(ω×r_i) + 2 ω×ṙ_i + r̈_i|φ̈=0,   d_i = ω×ω_rel,i + ω̇_rel,i|φ̈=0              (K3)
/// where A_B = R_WBᵀ v̇_WB_W is the body origin's inertial acceleration in B. Then
///   M ẇ' = Σ_i P_iᵀ (F_i - m_i c_i) + Q_iᵀ (-I_i d_i - ω_i × I_i ω_i)
///          + Q_aero + Q_damp + Q_body + τ_m e_φ,
///   M = Σ_i m_i P_iᵀ P_i + Q_iᵀ I_i Q_i  (7 × 7, symmetric positive definite),          (K4)
/// F_i gravity; Q_aero = Σ_strips P_jᵀ F_j (virtual work, aero/generalized_force.h);
/// Q_damp = Σ_wings -c_s θ̇5 h_φ5 - c_e (θ̇6 - θ̇5)(h_φ6 - h_φ5) (joint damping, internal, so
/// only in the crank row); Q_body = (0, -C ω_B, 0) the body damping couple (PlantParameters::
/// body_damping_nms, rotation rows only). The system is solved by Cholesky. Humerus strips sit
/// at the L3c offset of the segment geometry (PlantModel::humerus_strip_root_H); a strip in
/// reversed flow takes its force at the other quarter chord (aero_model.h).
///
/// Crank regulator (§3): CrankMode::kRegulated prescribes φ̈ = k (2π f - φ̇) exactly: the first
/// six rows of (K4) are solved for (A_B, ω̇_B) with that φ̈, and the seventh row gives the
/// motor torque τ_m that realizes it (an ideal torque source between body and crank, so the
/// body feels its reaction). kUnregulated: τ_m = 0 and all seven rows are solved.
///
/// Test stands (PlantOptions::stand, plant_model.h TestStand): a held body coordinate is
/// prescribed like the regulated crank, with zero acceleration: only the free rows of (K4) are
/// solved, and the held row i gives the stand's constraint force or torque λ_i = (M ẇ' - rhs)_i
/// (DynamicsWorkspace::stand_wrench). In a wind tunnel the strips see the freestream: the body's
/// velocity relative to the air is V + U Rᵀ x̂_W.
///
/// Constraint torques (outputs): what the linkage must deliver at each wing's shoulder and
/// elbow, by inverse dynamics of the slaved joints: with the accelerations found, the
/// generalized force each segment needs along its own joint coordinate (θ5, θ6 absolute) minus
/// what gravity, aero and damping supply; converted to joint torques τ_s (body → humerus) and
/// τ_e (humerus → radius), about +x for the left wing and -x for the right (the linkage sign:
/// positive raises the wing). Virtual work: Σ_wings h_φ5 (τ_s - τ_e) + h_φ6 τ_e = τ_m.
///
/// Primers (position sources, §2 [choice]): per site, ṗ = sat_r((sat_range(u) - p)/τ) and
/// p̈ = -ṗ/τ where the rate limit r is inactive (0 where it saturates), u the command.
///
/// Primer curvature: the term h_pp[ṗ, ṗ] of (C1), per wing and joint, only when that wing's
/// ṗ ≠ 0 (else it is zero with all its derivatives). The double path takes the whole of
/// (C1)'s rates from one linkage::SolveMotion along the path of the crank and the primers:
/// θ̇ = h_φ φ̇ + h_p ṗ and θ̈ without the φ̈ term, h_φφ φ̇² + 2 φ̇ h_φp ṗ + ṗᵀ h_pp ṗ + h_p p̈,
/// and h_φ, with no derivative rows and no curvature pass (the same values as the composition
/// below to round-off, tests/linkage; 162 -> 117 ms for a second of flight with the primers
/// moving). The Jet path composes them: the linkage's analytic second derivatives along ṗ
/// (linkage::SolveCurvature, at the configuration of the wing's solve, no extra solves), and
/// their partial derivatives ∂/∂φ = ṗᵀ (h_φ)_pp ṗ,
/// ∂/∂ṗ = 2 h_pp ṗ and ∂/∂p_k = ∂(ṗᵀ h_pp ṗ)/∂p_k. It agrees with the central difference of
/// the analytic h_p it replaced (step 1e-6 m) to 2.0e-7 of the largest value over a cycle
/// (tests/linkage), the difference's own truncation error.
///
/// Jets. The linkage solve is double-only. The T path builds first-order Jets for every
/// linkage quantity q(φ, p) ∈ {θ, h_φ, h_φφ, h_φp, h_p} from its value and its slopes
/// (internal::ReadLinkageSlopes): θ's slopes are the analytic h_φ and h_p; h_φ's the analytic
/// h_φφ and h_φp; ∂h_p/∂φ = h_φp; the parameter slopes of h_p and h_φp, the analytic second
/// derivatives h_pp and (h_φ)_pp, enter only contracted with ṗ and p̈ (so only while the wing's
/// primers move), as the Hessian-vector products h_pp ṗ, (h_φ)_pp ṗ and h_pp p̈ that the
/// curvature pass along ṗ already carries (linkage d_angle_along, d_rate_along; p̈ = c ṗ unless
/// the rate limit holds some sites and not others, which costs one more pass along p̈), not as
/// the ns × ns matrices (which took ns (ns + 1) / 2 more passes); the third crank derivatives
/// ∂h_φφ/∂φ and ∂h_φp/∂φ = ∂h_φφ/∂p are fourth-order central differences of the analytic values
/// along φ (step 1e-3 rad; the linkage has no third crank derivative): the joint kinematics'
/// Jets agree with 4th-order Richardson differences to 1e-10 relative (tests/plant). No
/// difference in p remains. The primer-curvature term's Jet is its double value plus the
/// partial derivatives above times the slopes of φ, p and ṗ. So the Jet's derivative is that
/// of the double function (to the φ-difference's round-off), and its value is the double value
/// exactly while the primers rest (the same solve feeds both) and to round-off while they move
/// (the double path's SolveMotion against the Jet path's composition).

#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "aero/aero_model.h"
#include "common/eigen_types.h"
#include "common/units.h"
#include "linkage/linkage.h"
#include "plant/plant_model.h"

namespace primer::plant {

/// Dynamic column vector of scalar T.
template <typename T>
using VectorXT = Eigen::Matrix<T, Eigen::Dynamic, 1>;

namespace internal {

template <typename T>
double Value(const T& x) {
  if constexpr (std::is_arithmetic_v<T>) {
    return x;
  } else {
    return x.a;
  }
}

template <typename T>
Vector3<T> Cross(const Vector3<T>& a, const Vector3<T>& b) {
  return Vector3<T>(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                    a[0] * b[1] - a[1] * b[0]);
}

template <typename T>
T Dot(const Vector3<T>& a, const Vector3<T>& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// Linkage quantities of one wing as one flat array: θ (2), h_φ (2), h_φφ (2), h_φp (2 × ns),
// h_p (2 × ns); joint 0 = shoulder θ5, joint 1 = distal θ6.
inline constexpr int kMaxLinkageQuantities = 2 * (3 + 2 * kMaxPrimerSites);
struct LinkageQuantities {
  int ns = 0;
  double q[kMaxLinkageQuantities] = {};
  static int Theta(int j) { return j; }
  static int Jphi(int j) { return 2 + j; }
  static int Aphi(int j) { return 4 + j; }
  int B(int j, int k) const { return 6 + j * ns + k; }
  int H(int j, int k) const { return 6 + 2 * ns + j * ns + k; }
  int size() const { return 6 + 4 * ns; }
};

// Solves the linkage (crank rate 1, so rate = h_φ, acceleration = h_φφ) and reads the
// quantities. False if the linkage does not close.
inline bool ReadLinkage(const PlantModel& model, const VectorX& params, double phi,
                        bool with_derivatives, linkage::LinkageWorkspace* lw,
                        LinkageQuantities* out) {
  if (linkage::Solve(model.linkage(), params, phi, 1.0, 0.0, with_derivatives, lw) !=
      Termination::kConverged) {
    return false;
  }
  const int ns = model.num_sites();
  out->ns = ns;
  const int angle[2] = {model.shoulder_angle(), model.distal_angle()};
  for (int j = 0; j < 2; ++j) {
    out->q[LinkageQuantities::Theta(j)] = lw->angle(angle[j]);
    out->q[LinkageQuantities::Jphi(j)] = lw->rate(angle[j]);
    out->q[LinkageQuantities::Aphi(j)] = lw->acceleration(angle[j]);
    for (int k = 0; k < ns; ++k) {
      const int p = model.site_parameter(k);
      out->q[out->B(j, k)] = with_derivatives ? lw->d_rate(angle[j])[p] : 0.0;
      out->q[out->H(j, k)] = with_derivatives ? lw->d_angle(angle[j])[p] : 0.0;
    }
  }
  return true;
}

// ṗᵀ h_pp ṗ, the second derivative of θ = h(φ, p) along one wing's primer velocity ṗ, per joint,
// and its partial derivatives (for the Jet path); file comment, "Primer curvature".
struct PrimerCurvature {
  double value[2] = {};  // ṗᵀ h_pp ṗ (rad/s²)
  double d_phi[2] = {};  // ∂/∂φ = ṗᵀ (h_φ)_pp ṗ
  // ∂/∂p_k = Σ_ij ṗ_i ṗ_j ∂³h/∂p_i ∂p_j ∂p_k and ∂/∂ṗ_k = 2 (h_pp ṗ)_k.
  double d_p[2][kMaxPrimerSites] = {};
  double d_pdot[2][kMaxPrimerSites] = {};
  // Hessian-vector products for the Jet path's ∂/∂p of h_p ṗ, h_φp ṗ and h_p p̈ (file
  // comment, "Jets"): (h_pp ṗ)_k, ((h_φ)_pp ṗ)_k and (h_pp p̈)_k.
  double pp_pdot[2][kMaxPrimerSites] = {};
  double phipp_pdot[2][kMaxPrimerSites] = {};
  double pp_pddot[2][kMaxPrimerSites] = {};
};

// The analytic ṗᵀ h_pp ṗ per joint (linkage::SolveCurvature) at the configuration of the last
// ReadLinkage on `lw` (which must differentiate exactly the primer sites, in site order), and
// with `with_gradients` its partial derivatives and the Hessian-vector products along ṗ and p̈
// for the Jet path (file comment, "Primer curvature"). pdot, pddot: size ns (pddot read only
// with gradients). h_pp p̈ = c h_pp ṗ when p̈ = c ṗ (to round-off: every site off its rate
// limit, c = -1/τ, or every moving site on it, c = 0); else (some sites saturated, some not)
// one more pass along p̈. False if a pass is not finite.
inline bool ReadPrimerCurvature(const PlantModel& model, const double* pdot, const double* pddot,
                                bool with_gradients, linkage::LinkageWorkspace* lw,
                                PrimerCurvature* out) {
  const int ns = model.num_sites();
  for (int k = 0; k < ns; ++k) {
    PRIMER_DEMAND(lw->derivative_parameters()[k] == model.site_parameter(k));
  }
  // Without gradients (the double path) only the value is read: the rates are not carried.
  if (linkage::SolveCurvature(model.linkage(), Eigen::Map<const VectorX>(pdot, ns), lw,
                              with_gradients, /*with_rates=*/with_gradients) !=
      Termination::kConverged) {
    return false;
  }
  const int angle[2] = {model.shoulder_angle(), model.distal_angle()};
  for (int j = 0; j < 2; ++j) {
    out->value[j] = lw->curvature(angle[j]);
    if (!with_gradients) continue;
    out->d_phi[j] = lw->curvature_rate(angle[j]);
    for (int k = 0; k < ns; ++k) {
      const int p = model.site_parameter(k);
      out->pp_pdot[j][k] = lw->d_angle_along(angle[j])[p];
      out->phipp_pdot[j][k] = lw->d_rate_along(angle[j])[p];
      out->d_pdot[j][k] = 2.0 * out->pp_pdot[j][k];
      out->d_p[j][k] = lw->d_curvature(angle[j])[p];
    }
  }
  if (!with_gradients) return true;
  // p̈ = c ṗ with one c for every site? (ṗ ≠ 0 at some site: the wing moves.)
  double c = 0.0;
  int anchor = -1;
  for (int k = 0; k < ns; ++k) {
    if (pdot[k] != 0.0 && (anchor < 0 || std::abs(pdot[k]) > std::abs(pdot[anchor]))) anchor = k;
  }
  bool proportional = anchor >= 0;
  if (proportional) {
    c = pddot[anchor] / pdot[anchor];
    for (int k = 0; k < ns; ++k) {
      proportional = proportional && std::abs(pddot[k] - c * pdot[k]) <= 1e-14 * std::abs(pddot[k]);
    }
  }
  if (proportional) {
    for (int j = 0; j < 2; ++j) {
      for (int k = 0; k < ns; ++k) out->pp_pddot[j][k] = c * out->pp_pdot[j][k];
    }
    return true;
  }
  if (linkage::SolveCurvature(model.linkage(), Eigen::Map<const VectorX>(pddot, ns), lw,
                              /*with_gradients=*/true, /*with_rates=*/false) !=
      Termination::kConverged) {
    return false;
  }
  for (int j = 0; j < 2; ++j) {
    for (int k = 0; k < ns; ++k) {
      out->pp_pddot[j][k] = lw->d_angle_along(angle[j])[model.site_parameter(k)];
    }
  }
  return true;
}

// The slopes of the linkage quantities for the Jet path (file comment, "Jets"): dphi[i] =
// ∂q_i/∂φ and dp[k][i] = ∂q_i/∂p_k, with lq from the last ReadLinkage with derivatives on lw
// at (phi, params). Call after ReadPrimerCurvature (this re-solves lw). Analytic:
// ∂θ = (h_φ, h_p), ∂h_φ = (h_φφ, h_φp), ∂h_p/∂φ = h_φp. The parameter slopes of h_p and h_φp
// (h_pp and (h_φ)_pp) are left 0: they enter f only contracted with ṗ and p̈, and
// EvaluateDynamics adds those contractions from PrimerCurvature's Hessian-vector products. The
// third crank derivatives ∂h_φφ/∂φ and ∂h_φp/∂φ (= ∂h_φφ/∂p by symmetry of mixed partials) are
// fourth-order central differences of the analytic h_φφ and h_φp along φ (step 1e-3 rad,
// truncation ~h⁴/30 of the fifth derivative; round-off ~1e-15 |h_φφ| / h): the linkage has no
// third crank derivative. False if a solve fails.
inline bool ReadLinkageSlopes(const PlantModel& model, const VectorX& params, double phi,
                              const LinkageQuantities& lq, linkage::LinkageWorkspace* lw,
                              double* dphi, double (*dp)[kMaxLinkageQuantities]) {
  const int ns = model.num_sites();
  const int nq = lq.size();
  for (int i = 0; i < nq; ++i) {
    dphi[i] = 0.0;
    for (int k = 0; k < ns; ++k) dp[k][i] = 0.0;
  }
  for (int j = 0; j < 2; ++j) {
    dphi[LinkageQuantities::Theta(j)] = lq.q[LinkageQuantities::Jphi(j)];
    dphi[LinkageQuantities::Jphi(j)] = lq.q[LinkageQuantities::Aphi(j)];
    for (int k = 0; k < ns; ++k) {
      dp[k][LinkageQuantities::Theta(j)] = lq.q[lq.H(j, k)];
      dp[k][LinkageQuantities::Jphi(j)] = lq.q[lq.B(j, k)];
      dphi[lq.H(j, k)] = lq.q[lq.B(j, k)];
    }
  }
  constexpr double kStep = 1e-3;
  constexpr double kOffset[4] = {-2.0, -1.0, 1.0, 2.0};
  constexpr double kWeight[4] = {1.0, -8.0, 8.0, -1.0};
  double d_a[2] = {0.0, 0.0};
  double d_b[2][kMaxPrimerSites] = {};
  LinkageQuantities l;
  for (int s = 0; s < 4; ++s) {
    if (!ReadLinkage(model, params, phi + kOffset[s] * kStep, true, lw, &l)) return false;
    const double w = kWeight[s] / (12.0 * kStep);
    for (int j = 0; j < 2; ++j) {
      d_a[j] += w * l.q[LinkageQuantities::Aphi(j)];
      for (int k = 0; k < ns; ++k) d_b[j][k] += w * l.q[l.B(j, k)];
    }
  }
  for (int j = 0; j < 2; ++j) {
    dphi[LinkageQuantities::Aphi(j)] = d_a[j];
    for (int k = 0; k < ns; ++k) {
      dphi[lq.B(j, k)] = d_b[j][k];
      dp[k][LinkageQuantities::Aphi(j)] = d_b[j][k];
    }
  }
  return true;
}

// Kinematics of a point fixed on a wing segment, body frame: position, ∂p/∂θ5, ∂p/∂θ6,
// ∂p/∂φ, the relative velocity and the relative acceleration without the φ̈ term.
template <typename T>
struct PointMotion {
  Vector3<T> p, d5, d6, jv, v_rel, a_bias;
};

}  // namespace internal

/// Scratch and results of EvaluateDynamics, sized once from a model. One per thread.
template <typename T>
class DynamicsWorkspace {
 public:
  explicit DynamicsWorkspace(const PlantModel& model)
      : linkage_left(model.linkage()),
        linkage_right(model.linkage()),
        aero(model.aero()),
        v_S(3, model.aero().num_strips()),
        strip_force_B(3, model.aero().num_strips()),
        strip_p(3, model.aero().num_strips()),
        strip_jv(3, model.aero().num_strips()),
        strip_d5(3, model.aero().num_strips()),
        strip_d6(3, model.aero().num_strips()),
        strip_lift_direction_B(3, model.aero().num_strips()),
        aero_state(model.aero().num_states()) {
    params[0] = model.linkage().nominal_parameters();
    params[1] = model.linkage().nominal_parameters();
    // The plant reads parameter derivatives only at the primer sites: differentiate only those.
    std::vector<int> sites;
    for (int k = 0; k < model.num_sites(); ++k) sites.push_back(model.site_parameter(k));
    linkage_left.SetDerivativeParameters(sites);
    linkage_right.SetDerivativeParameters(sites);
    v_S.setZero();
    strip_force_B.setZero();
    strip_p.setZero();
    strip_jv.setZero();
    strip_d5.setZero();
    strip_d6.setZero();
    strip_lift_direction_B.setZero();
  }

  // ---- Results of the last EvaluateDynamics (valid when it returned true). ----
  /// (A_B, ω̇_B, φ̈): body-origin inertial acceleration in B (m/s²), body angular
  /// acceleration (rad/s², B), crank acceleration (rad/s²).
  Eigen::Matrix<T, 7, 1> acceleration;
  /// Motor torque on the crank (N·m); 0 when unregulated.
  T motor_torque = T(0.0);
  /// What the test stand delivers to the body (always filled): the constraint force (N, body
  /// frame, at the body CoM) in rows 0..2 and torque (N·m, body frame, about the body CoM) in
  /// rows 3..5 of each held coordinate (PlantOptions::stand), 0 in free rows. It equals the
  /// generalized force the held coordinate needs to stay held: λ = (M ẇ' - rhs) in that row.
  Eigen::Matrix<T, 6, 1> stand_wrench = Eigen::Matrix<T, 6, 1>::Zero();
  /// Joint angles θ5, θ6 (rad) and rates (rad/s) per wing [0 left, 1 right][0 θ5, 1 θ6], in
  /// the linkage's sign (the right wing's body-frame angles are their negatives).
  T joint_angle[2][2];
  T joint_rate[2][2];
  /// Joint accelerations θ̈5, θ̈6 (rad/s²), same layout and sign: (C1) of plant_model.h with
  /// the crank acceleration found (always filled).
  T joint_acceleration[2][2];
  /// Constraint torques (N·m) [wing][0 shoulder τ_s, 1 elbow τ_e], linkage sign (only with
  /// outputs requested).
  T joint_torque[2][2];
  /// Aerodynamic force (N) and moment about the body CoM (N·m), body frame (with outputs).
  Vector3<T> aero_force_B = Vector3<T>::Zero();
  Vector3<T> aero_moment_B = Vector3<T>::Zero();
  /// Vertical (world z) aerodynamic force over the total weight m g (with outputs).
  T lift_over_weight = T(0.0);
  /// Power (W, >= 0) dissipated by the joint dampers, c_s θ̇5² + c_e (θ̇6 - θ̇5)² per wing,
  /// and by the body damping couple, Σ C_k ω_k² (with outputs): the energy bookkeeping's
  /// dissipation, dE/dt = motor power - this (aerodynamics aside).
  T damping_power_w = T(0.0);
  /// Why the last evaluation failed (the linkage message), empty otherwise.
  std::string failure;

  // ---- Scratch. ----
  linkage::LinkageWorkspace linkage_left, linkage_right;
  VectorX params[2];
  aero::AeroWorkspace<T> aero;
  aero::Matrix3XT<T> v_S, strip_force_B, strip_p, strip_jv, strip_d5, strip_d6;
  /// Per strip (with aerodynamics; filled by the Jet path only, T ≠ double), the body-frame
  /// force of one newton of lift along the strip's lift direction (values): the column
  /// ∂F_B/∂L_j that maps the lifting line's linear dependence on its states into the mechanics
  /// (control/plant_predictor.cc).
  Eigen::Matrix3Xd strip_lift_direction_B;
  VectorXT<T> aero_state;
  Eigen::Matrix<T, 7, 7> mass_matrix;
  Eigen::Matrix<T, 7, 1> rhs;
};

namespace internal {

// In-place solve of the leading n × n block of a symmetric positive definite a (n <= 7):
// a x = b, b overwritten. Factors a = L D Lᵀ (the square-root-free Cholesky; L unit lower
// triangular, kept below the diagonal; D's reciprocals kept on it): no square root and one
// division per column, so the chain of dependent operations that the factorization and the
// substitutions are made of (their cost on a 6 x 6 system, not the arithmetic) holds n
// divisions instead of n square roots and 3n divisions. Returns false if a pivot is not
// positive.
template <typename T>
bool CholeskySolve(Eigen::Matrix<T, 7, 7>* a, Eigen::Matrix<T, 7, 1>* b, int n) {
  Eigen::Matrix<T, 7, 7>& l = *a;
  T d[7];  // the pivots D_jj
  for (int j = 0; j < n; ++j) {
    T w[7];  // w_k = L_jk D_kk, k < j
    T djj = l(j, j);
    for (int k = 0; k < j; ++k) {
      w[k] = l(j, k) * d[k];
      djj -= l(j, k) * w[k];
    }
    if (!(Value(djj) > 0.0)) return false;
    d[j] = djj;
    const T inv = 1.0 / djj;
    l(j, j) = inv;
    for (int i = j + 1; i < n; ++i) {
      T s = l(i, j);
      for (int k = 0; k < j; ++k) s -= l(i, k) * w[k];
      l(i, j) = s * inv;
    }
  }
  Eigen::Matrix<T, 7, 1>& x = *b;
  for (int i = 0; i < n; ++i) {  // L y = b
    T s = x[i];
    for (int k = 0; k < i; ++k) s -= l(i, k) * x[k];
    x[i] = s;
  }
  for (int i = 0; i < n; ++i) x[i] *= l(i, i);  // D z = y
  for (int i = n - 1; i >= 0; --i) {  // Lᵀ x = z
    T s = x[i];
    for (int k = i + 1; k < n; ++k) s -= l(k, i) * x[k];
    x[i] = s;
  }
  return true;
}

// I v for an inertia with x as a principal axis (every part's: the body's is diagonal, the
// segments turn about x): I(0, 1) = I(0, 2) = I(1, 0) = I(2, 0) = 0.
template <typename T>
Vector3<T> MultiplyInertia(const Matrix3<T>& inertia, const Vector3<T>& v) {
  return Vector3<T>(inertia(0, 0) * v[0], inertia(1, 1) * v[1] + inertia(1, 2) * v[2],
                    inertia(2, 1) * v[1] + inertia(2, 2) * v[2]);
}

// Adds the body (at the origin, no joint motion, diagonal inertia) to M and rhs (K4): AddPart
// with r = jv = v_rel = a_bias = 0, jw = w_rel = aw_bias = 0.
template <typename T>
void AddBody(double m, const Vector3d& inertia, const Vector3<T>& force, const Vector3<T>& omega,
             Eigen::Matrix<T, 7, 7>* mm, Eigen::Matrix<T, 7, 1>* rhs) {
  const Vector3<T> i_omega(inertia[0] * omega[0], inertia[1] * omega[1], inertia[2] * omega[2]);
  const Vector3<T> g = -Cross(omega, i_omega);
  for (int k = 0; k < 3; ++k) {
    (*rhs)[k] += force[k];
    (*rhs)[3 + k] += g[k];
    (*mm)(k, k) += m;
    (*mm)(3 + k, 3 + k) += inertia[k];
  }
}

// Adds one rigid part to M and rhs (K4). The inertia has x as a principal axis. jw: ∂ω_rel,x/∂φ̇; w_rel, aw_bias: relative angular
// velocity and bias acceleration about body x.
template <typename T>
void AddPart(double m, const Matrix3<T>& inertia, const Vector3<T>& r, const Vector3<T>& jv,
             const Vector3<T>& v_rel, const Vector3<T>& a_bias, const T& jw, const T& w_rel,
             const T& aw_bias, const Vector3<T>& force, const Vector3<T>& omega,
             Eigen::Matrix<T, 7, 7>* mm, Eigen::Matrix<T, 7, 1>* rhs) {
  const Vector3<T> c = Cross(omega, Cross(omega, r)) + 2.0 * Cross(omega, v_rel) + a_bias;
  const Vector3<T> omega_i(omega[0] + w_rel, omega[1], omega[2]);
  const Vector3<T> d(aw_bias, omega[2] * w_rel, -omega[1] * w_rel);  // ω × (w_rel x̂) + aw x̂
  const Vector3<T> i_omega = MultiplyInertia(inertia, omega_i);
  const Vector3<T> g = -MultiplyInertia(inertia, d) - Cross(omega_i, i_omega);
  const Vector3<T> h = force - m * c;
  const Vector3<T> rh = Cross(r, h);
  for (int k = 0; k < 3; ++k) {
    (*rhs)[k] += h[k];
    (*rhs)[3 + k] += rh[k] + g[k];
  }
  (*rhs)[6] += Dot(jv, h) + jw * g[0];
  Eigen::Matrix<T, 7, 7>& M = *mm;
  // [0:3, 0:3] m I; [0:3, 3:6] -m [r]x; [0:3, 6] m jv.
  for (int k = 0; k < 3; ++k) M(k, k) += m;
  M(0, 4) += m * r[2];
  M(0, 5) -= m * r[1];
  M(1, 3) -= m * r[2];
  M(1, 5) += m * r[0];
  M(2, 3) += m * r[1];
  M(2, 4) -= m * r[0];
  for (int k = 0; k < 3; ++k) M(k, 6) += m * jv[k];
  // [3:6, 3:6] m (|r|² I - r rᵀ) + I; [3:6, 6] m r × jv + jw I e_x; [6, 6].
  const T rr = Dot(r, r);
  for (int a = 0; a < 3; ++a) {
    for (int b = a; b < 3; ++b) {
      M(3 + a, 3 + b) += (a == b ? T(m * rr) : T(0.0)) - m * r[a] * r[b] + inertia(a, b);
    }
  }
  const Vector3<T> rj = Cross(r, jv);
  M(3, 6) += m * rj[0] + jw * inertia(0, 0);  // x is principal: inertia(1, 0) = inertia(2, 0) = 0
  for (int a = 1; a < 3; ++a) M(3 + a, 6) += m * rj[a];
  M(6, 6) += m * Dot(jv, jv) + jw * jw * inertia(0, 0);
}

}  // namespace internal

/// Evaluates ẋ = f(x, u) (plant_dynamics.h file comment).
/// x: size model.nx() (layout in StateLayout; the attitude quaternion need not be exactly
///   unit: R is formed from q/|q|). u: primer commands (m), size model.nu(), clamped to each
///   site's range. x_dot: size nx, must not alias x. `with_outputs`: also fill the constraint
///   torques, aerodynamic force and moment and lift/weight in ws (costs ~10 %).
/// Precondition: options.IsValid(). Never allocates (except to write ws->failure).
/// @return false if a wing's linkage cannot close at this crank angle and primer lengths, or
///   the mass matrix is not positive definite (ws->failure says which); x_dot is then unset.
template <typename T>
bool EvaluateDynamics(const PlantModel& model, const PlantOptions& options,
                      const Eigen::Ref<const VectorXT<T>>& x,
                      const Eigen::Ref<const VectorXT<T>>& u, bool with_outputs,
                      DynamicsWorkspace<T>* ws, Eigen::Ref<VectorXT<T>> x_dot) {
  using internal::Cross;
  using internal::Dot;
  using internal::LinkageQuantities;
  using internal::Value;
  using L = StateLayout;
  using std::sqrt;
  constexpr bool kIsDouble = std::is_same_v<T, double>;
  const PlantParameters& par = model.parameters();
  const StateLayout& lay = model.layout();
  const int ns = model.num_sites();

  // Attitude.
  const T qw = x[L::kAttitude], qx = x[L::kAttitude + 1], qy = x[L::kAttitude + 2],
          qz = x[L::kAttitude + 3];
  const T inv_norm = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz);
  const T w = qw * inv_norm, a = qx * inv_norm, b = qy * inv_norm, c = qz * inv_norm;
  Matrix3<T> R;
  R(0, 0) = 1.0 - 2.0 * (b * b + c * c);
  R(0, 1) = 2.0 * (a * b - w * c);
  R(0, 2) = 2.0 * (a * c + w * b);
  R(1, 0) = 2.0 * (a * b + w * c);
  R(1, 1) = 1.0 - 2.0 * (a * a + c * c);
  R(1, 2) = 2.0 * (b * c - w * a);
  R(2, 0) = 2.0 * (a * c - w * b);
  R(2, 1) = 2.0 * (b * c + w * a);
  R(2, 2) = 1.0 - 2.0 * (a * a + b * b);
  const Vector3<T> v_W(x[L::kVelocity], x[L::kVelocity + 1], x[L::kVelocity + 2]);
  const Vector3<T> omega(x[L::kBodyRate], x[L::kBodyRate + 1], x[L::kBodyRate + 2]);
  const Vector3<T> V = R.transpose() * v_W;
  const T& phi = x[L::kCrank];
  const T& phi_dot = x[L::kCrankRate];
  const double g = options.gravity ? par.gravity_mps2 : 0.0;
  const Vector3<T> g_B(-g * R(2, 0), -g * R(2, 1), -g * R(2, 2));

  // Primers: ṗ and p̈ per wing and site.
  T pdot[2][kMaxPrimerSites], pddot[2][kMaxPrimerSites];
  bool moving[2] = {false, false};
  const double tau = par.primer_time_constant_s;
  const double rmax = par.primer_rate_limit_mps;
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < ns; ++k) {
      T cmd = u[side * ns + k];
      if (Value(cmd) < model.site_min(k)) cmd = T(model.site_min(k));
      if (Value(cmd) > model.site_max(k)) cmd = T(model.site_max(k));
      T rate = (cmd - x[lay.PrimerIndex(side, k)]) * (1.0 / tau);
      T acc = rate * (-1.0 / tau);
      if (Value(rate) > rmax) {
        rate = T(rmax);
        acc = T(0.0);
      } else if (Value(rate) < -rmax) {
        rate = T(-rmax);
        acc = T(0.0);
      }
      pdot[side][k] = rate;
      pddot[side][k] = acc;
      if (Value(rate) != 0.0) moving[side] = true;
    }
  }

  // Linkage per wing: θ, h_φ, h_φφ, h_φp, h_p as T (file comment, "Jets").
  T th[2][2], J[2][2], thd[2][2], thdd_b[2][2];
  // (cos, sin) of θ per wing and joint as the solve found them (LinkageWorkspace::unit): no
  // sin and cos of the angle again.
  double unit_cos[2][2], unit_sin[2][2];
  const double phi_value = Value(phi);
  for (int side = 0; side < 2; ++side) {
    linkage::LinkageWorkspace* lw = side == 0 ? &ws->linkage_left : &ws->linkage_right;
    VectorX& params = ws->params[side];
    for (int k = 0; k < ns; ++k) {
      params[model.site_parameter(k)] = Value(x[lay.PrimerIndex(side, k)]);
    }
    if constexpr (kIsDouble) {
      if (moving[side]) {
        // The total θ̇ and the θ̈ of (C1) without the φ̈ term, in one solve along the path of
        // the crank and the primers (linkage::SolveMotion; file comment, "Primer curvature"):
        // no derivative rows, no curvature pass.
        double pdot_value[kMaxPrimerSites], pddot_value[kMaxPrimerSites];
        for (int k = 0; k < ns; ++k) {
          PRIMER_DEMAND(lw->derivative_parameters()[k] == model.site_parameter(k));
          pdot_value[k] = pdot[side][k];
          pddot_value[k] = pddot[side][k];
        }
        if (linkage::SolveMotion(model.linkage(), params, phi_value, phi_dot, 0.0,
                                 Eigen::Map<const VectorX>(pdot_value, ns),
                                 Eigen::Map<const VectorX>(pddot_value, ns),
                                 lw) != Termination::kConverged) {
          ws->failure = (side == 0 ? "left wing: " : "right wing: ") + lw->failure();
          return false;
        }
        const int angle[2] = {model.shoulder_angle(), model.distal_angle()};
        for (int j = 0; j < 2; ++j) {
          const Vector2d unit = lw->unit(angle[j]);
          unit_cos[side][j] = unit.x();
          unit_sin[side][j] = unit.y();
          th[side][j] = lw->angle(angle[j]);
          J[side][j] = lw->crank_partial(angle[j]);
          thd[side][j] = lw->rate(angle[j]);
          thdd_b[side][j] = lw->acceleration(angle[j]);
          ws->joint_angle[side][j] = th[side][j];
          ws->joint_rate[side][j] = thd[side][j];
        }
        continue;
      }
    }
    LinkageQuantities lq;
    // A double pass gets here only with the wing's primers at rest (moving ones took
    // SolveMotion above): no derivative rows.
    const bool with_derivatives = !kIsDouble;
    if (!internal::ReadLinkage(model, params, phi_value, with_derivatives, lw, &lq)) {
      ws->failure = (side == 0 ? "left wing: " : "right wing: ") + lw->failure();
      return false;
    }
    {
      const int angle[2] = {model.shoulder_angle(), model.distal_angle()};
      for (int j = 0; j < 2; ++j) {
        const Vector2d u = lw->unit(angle[j]);
        unit_cos[side][j] = u.x();
        unit_sin[side][j] = u.y();
      }
    }
    // ṗᵀ h_pp ṗ of (C1), zero (with all its derivatives) while the wing's primers rest.
    internal::PrimerCurvature curvature;
    double pdot_value[kMaxPrimerSites], pddot_value[kMaxPrimerSites];
    for (int k = 0; k < ns; ++k) {
      pdot_value[k] = Value(pdot[side][k]);
      pddot_value[k] = Value(pddot[side][k]);
    }
    if (moving[side] &&
        !internal::ReadPrimerCurvature(model, pdot_value, pddot_value,
                                       /*with_gradients=*/!kIsDouble, lw, &curvature)) {
      ws->failure =
          (side == 0 ? "left wing (primer curvature): " : "right wing (primer curvature): ") +
          lw->failure();
      return false;
    }
    T qT[internal::kMaxLinkageQuantities];
    T hpp[2];
    // The p-slopes of h_p ṗ, h_φp ṗ and h_p p̈ through h_pp and (h_φ)_pp (Jet path, moving
    // wing; ReadLinkageSlopes leaves those second derivatives out of qT): value 0.
    T pp_pdot[2] = {T(0.0), T(0.0)}, phipp_pdot[2] = {T(0.0), T(0.0)},
      pp_pddot[2] = {T(0.0), T(0.0)};
    const int nq = lq.size();
    if constexpr (kIsDouble) {
      for (int i = 0; i < nq; ++i) qT[i] = lq.q[i];
      for (int j = 0; j < 2; ++j) hpp[j] = curvature.value[j];
    } else {
      // Slopes dq/dφ and dq/dp_k (file comment, "Jets"): analytic except the third crank
      // derivatives, which difference the analytic h_φφ and h_φp along φ.
      double dphi[internal::kMaxLinkageQuantities];
      double dp[kMaxPrimerSites][internal::kMaxLinkageQuantities];
      if (!internal::ReadLinkageSlopes(model, params, phi_value, lq, lw, dphi, dp)) {
        ws->failure = (side == 0 ? "left wing (derivatives): " : "right wing (derivatives): ") +
                      lw->failure();
        return false;
      }
      const T delta_phi = phi - T(phi_value);
      T delta_p[kMaxPrimerSites];
      for (int k = 0; k < ns; ++k) {
        delta_p[k] = x[lay.PrimerIndex(side, k)] - T(params[model.site_parameter(k)]);
      }
      for (int i = 0; i < nq; ++i) {
        T v = T(lq.q[i]) + dphi[i] * delta_phi;
        for (int k = 0; k < ns; ++k) v += dp[k][i] * delta_p[k];
        qT[i] = v;
      }
      for (int j = 0; j < 2; ++j) {
        T v = T(curvature.value[j]) + curvature.d_phi[j] * delta_phi;
        for (int k = 0; k < ns; ++k) {
          v += curvature.d_p[j][k] * delta_p[k] +
               curvature.d_pdot[j][k] * (pdot[side][k] - T(pdot_value[k]));
        }
        hpp[j] = v;
        if (moving[side]) {
          for (int k = 0; k < ns; ++k) {
            pp_pdot[j] += curvature.pp_pdot[j][k] * delta_p[k];
            phipp_pdot[j] += curvature.phipp_pdot[j][k] * delta_p[k];
            pp_pddot[j] += curvature.pp_pddot[j][k] * delta_p[k];
          }
        }
      }
    }
    for (int j = 0; j < 2; ++j) {
      th[side][j] = qT[LinkageQuantities::Theta(j)];
      J[side][j] = qT[LinkageQuantities::Jphi(j)];
      T vp = pp_pdot[j], bp = phipp_pdot[j], hp = pp_pddot[j];
      for (int k = 0; k < ns; ++k) {
        vp += qT[lq.H(j, k)] * pdot[side][k];
        bp += qT[lq.B(j, k)] * pdot[side][k];
        hp += qT[lq.H(j, k)] * pddot[side][k];
      }
      thd[side][j] = J[side][j] * phi_dot + vp;
      // (C1) without the φ̈ term.
      thdd_b[side][j] =
          qT[LinkageQuantities::Aphi(j)] * phi_dot * phi_dot + T(2.0) * phi_dot * bp + hpp[j] + hp;
      ws->joint_angle[side][j] = th[side][j];
      ws->joint_rate[side][j] = thd[side][j];
    }
  }

  // Mass matrix and right-hand side (K4).
  auto& M = ws->mass_matrix;
  auto& rhs = ws->rhs;
  M.setConstant(T(0.0));
  rhs.setConstant(T(0.0));
  internal::AddBody<T>(par.body.mass_kg, par.body.inertia_kgm2, par.body.mass_kg * g_B, omega,
                       &M, &rhs);
  const Vector3d& s0 = model.shoulder_B();
  const Vector3d& e0 = model.elbow_H();
  // Rotated vector Rx(θ) v for v = (v0, v1, v2) given cos/sin.
  auto rot = [](const T& cs, const T& sn, const Vector3d& v) {
    return Vector3<T>(T(v[0]), cs * v[1] - sn * v[2], sn * v[1] + cs * v[2]);
  };
  auto perp = [](const Vector3<T>& v) { return Vector3<T>(T(0.0), -v[2], v[1]); };  // x̂ × v
  // The right wing's vectors are the left's with y negated. For doubles a multiplication by
  // sigma = ±1 (exact, so the same bits as a negation), not a branch on it, which was the strip
  // loop's hottest line; a Jet keeps the branch (multiplying its 25 parts by 1 costs more).
  auto mirror = [](double sigma, Vector3<T>* v) {
    if constexpr (kIsDouble) {
      (*v)[1] *= sigma;
    } else if (sigma < 0.0) {
      (*v)[1] = -(*v)[1];
    }
  };
  internal::PointMotion<T> com[2][2];  // per wing, segment (0 humerus, 1 radius)
  Matrix3<T> inertia_B[2][2];
  T cs[2][2], sn[2][2];
  for (int side = 0; side < 2; ++side) {
    const double sigma = side == 0 ? 1.0 : -1.0;
    for (int j = 0; j < 2; ++j) {
      if constexpr (kIsDouble) {
        cs[side][j] = unit_cos[side][j];
        sn[side][j] = unit_sin[side][j];
      } else {
        // cos and sin of the Jet θ to first order about its value, whose cos and sin are the
        // solve's unit vector: the same values as the double path.
        const T delta = th[side][j] - T(Value(th[side][j]));
        cs[side][j] = T(unit_cos[side][j]) - unit_sin[side][j] * delta;
        sn[side][j] = T(unit_sin[side][j]) + unit_cos[side][j] * delta;
      }
    }
    // Point on segment `seg` at local vector l (the segment's rotated frame, left wing).
    auto motion = [&](int seg, const Vector3d& l) {
      internal::PointMotion<T> pm;
      const T& t5d = thd[side][0];
      const T& t6d = thd[side][1];
      if (seg == 0) {
        const Vector3<T> w1 = rot(cs[side][0], sn[side][0], l);
        pm.p = Vector3<T>(T(s0[0]), T(s0[1]), T(s0[2])) + w1;
        pm.d5 = perp(w1);
        pm.d6.setConstant(T(0.0));
        pm.jv = pm.d5 * J[side][0];
        pm.v_rel = pm.d5 * t5d;
        pm.a_bias = pm.d5 * thdd_b[side][0] - w1 * (t5d * t5d);
        pm.a_bias[0] = T(0.0);
      } else {
        const Vector3<T> w1 = rot(cs[side][0], sn[side][0], e0);
        const Vector3<T> w2 = rot(cs[side][1], sn[side][1], l);
        pm.p = Vector3<T>(T(s0[0]), T(s0[1]), T(s0[2])) + w1 + w2;
        pm.d5 = perp(w1);
        pm.d6 = perp(w2);
        pm.jv = pm.d5 * J[side][0] + pm.d6 * J[side][1];
        pm.v_rel = pm.d5 * t5d + pm.d6 * t6d;
        pm.a_bias = pm.d5 * thdd_b[side][0] + pm.d6 * thdd_b[side][1] - w1 * (t5d * t5d) -
                    w2 * (t6d * t6d);
        pm.a_bias[0] = T(0.0);
      }
      mirror(sigma, &pm.p);
      mirror(sigma, &pm.d5);
      mirror(sigma, &pm.d6);
      mirror(sigma, &pm.jv);
      mirror(sigma, &pm.v_rel);
      mirror(sigma, &pm.a_bias);
      return pm;
    };
    for (int seg = 0; seg < 2; ++seg) {
      const MassProperties& mp = seg == 0 ? par.humerus : par.radius;
      com[side][seg] = motion(seg, seg == 0 ? model.humerus_com_H() : model.radius_com_R());
      // I_B = M Rx(θ) I_S Rx(θ)ᵀ M.
      const T& cc = cs[side][seg];
      const T& ss = sn[side][seg];
      const double ix = mp.inertia_kgm2[0], iy = mp.inertia_kgm2[1], iz = mp.inertia_kgm2[2];
      Matrix3<T>& I = inertia_B[side][seg];
      I.setConstant(T(0.0));
      I(0, 0) = T(ix);
      I(1, 1) = iy * cc * cc + iz * ss * ss;
      I(2, 2) = iy * ss * ss + iz * cc * cc;
      I(1, 2) = sigma * (iy - iz) * cc * ss;
      I(2, 1) = I(1, 2);
      const T jw = sigma * J[side][seg];
      const T w_rel = sigma * thd[side][seg];
      const T aw = sigma * thdd_b[side][seg];
      const internal::PointMotion<T>& pm = com[side][seg];
      internal::AddPart<T>(mp.mass_kg, I, pm.p, pm.jv, pm.v_rel, pm.a_bias, jw, w_rel, aw,
                           mp.mass_kg * g_B, omega, &M, &rhs);
    }
    // Joint damping (internal torques: crank row only).
    if (options.joint_damping) {
      const T tau_s = -par.shoulder_damping_nms * thd[side][0];
      const T tau_e = -par.elbow_damping_nms * (thd[side][1] - thd[side][0]);
      rhs[6] += tau_s * J[side][0] + tau_e * (J[side][1] - J[side][0]);
    }
  }

  // Body origin's velocity relative to the air (B): V, plus the freestream in a wind tunnel
  // (air moving toward world -x at U: V - Rᵀ (-U, 0, 0)).
  Vector3<T> V_air = V;
  if (options.stand.kind == StandKind::kWindTunnel) {
    const double u_inf = options.stand.freestream_speed_mps;
    for (int k = 0; k < 3; ++k) V_air[k] += u_inf * R(0, k);
  }

  // Body damping: a pure couple -C ω_B (the rotation rows only).
  if (options.body_damping) {
    for (int k = 0; k < 3; ++k) rhs[3 + k] -= par.body_damping_nms[k] * omega[k];
  }

  // Aerodynamics: strip velocities in their segment frames, forces back by virtual work.
  const Vector3d& humerus_root = model.humerus_strip_root_H();
  const aero::AeroModel& am = model.aero();
  const int n_strips = am.num_strips();
  const int nxi = am.num_states();
  for (int i = 0; i < nxi; ++i) ws->aero_state[i] = x[lay.aero + i];
  if (options.aerodynamics) {
    // The elbow's offset and its ∂/∂θ5 per wing (left-wing frame), shared by the distal strips.
    Vector3<T> elbow[2], elbow_d5[2];
    for (int side = 0; side < 2; ++side) {
      elbow[side] = rot(cs[side][0], sn[side][0], e0);
      elbow_d5[side] = perp(elbow[side]);
    }
    for (int jx = 0; jx < n_strips; ++jx) {
      const int side = am.wing_of_strip(jx);
      const aero::Strip& st = am.strip(jx);
      const int seg = st.segment == aero::Segment::kProximal ? 0 : 1;
      const double sigma = side == 0 ? 1.0 : -1.0;
      // Humerus strips: from the proximal membrane's root at the L3c offset.
      const Vector3d l = seg == 0 ? Vector3d(st.p_SQ_S[0], st.p_SQ_S[1] + humerus_root[1],
                                             humerus_root[2])
                                  : Vector3d(st.p_SQ_S[0], st.p_SQ_S[1], 0.0);
      const Vector3<T> w2 = rot(cs[side][seg], sn[side][seg], l);
      Vector3<T> p = Vector3<T>(T(s0[0]), T(s0[1]), T(s0[2])) + w2;
      Vector3<T> d5, d6;
      if (seg == 0) {
        d5 = perp(w2);
        d6.setConstant(T(0.0));
      } else {
        p += elbow[side];
        d5 = elbow_d5[side];
        d6 = perp(w2);
      }
      Vector3<T> v_rel = d5 * thd[side][0] + d6 * thd[side][1];
      Vector3<T> jv = d5 * J[side][0] + d6 * J[side][1];
      mirror(sigma, &p);
      mirror(sigma, &d5);
      mirror(sigma, &d6);
      mirror(sigma, &v_rel);
      mirror(sigma, &jv);
      const Vector3<T> v_B = V_air + Cross(omega, p) + v_rel;
      // R_BS = M Rx(θ): v_S = R_BSᵀ v_B.
      const T& cc = cs[side][seg];
      const T& ss = sn[side][seg];
      ws->v_S(0, jx) = v_B[0];
      ws->v_S(1, jx) = sigma * cc * v_B[1] + ss * v_B[2];
      ws->v_S(2, jx) = -sigma * ss * v_B[1] + cc * v_B[2];
      ws->strip_p.col(jx) = p;
      ws->strip_jv.col(jx) = jv;
      ws->strip_d5.col(jx) = d5;
      ws->strip_d6.col(jx) = d6;
    }
    aero::EvaluateAero<T>(am, ws->v_S, ws->aero_state, &ws->aero);
    for (int jx = 0; jx < n_strips; ++jx) {
      const int side = am.wing_of_strip(jx);
      const int seg = am.strip(jx).segment == aero::Segment::kProximal ? 0 : 1;
      const double sigma = side == 0 ? 1.0 : -1.0;
      const T& cc = cs[side][seg];
      const T& ss = sn[side][seg];
      const T fx = ws->aero.force_S(0, jx), fy = ws->aero.force_S(1, jx),
              fz = ws->aero.force_S(2, jx);
      // F_B = R_BS F_S.
      const Vector3<T> f(fx, sigma * (cc * fy - ss * fz), ss * fy + cc * fz);
      ws->strip_force_B.col(jx) = f;
      if constexpr (!kIsDouble) {
        // l_S = (-vz, 0, vx)/U (aero_model.h), rotated to B like the force.
        const double inv_u = 1.0 / Value(ws->aero.speed[jx]);
        const double lx = -Value(ws->v_S(2, jx)) * inv_u, lz = Value(ws->v_S(0, jx)) * inv_u;
        const double c = Value(cc), s_ = Value(ss);
        ws->strip_lift_direction_B.col(jx) = Vector3d(lx, -sigma * s_ * lz, c * lz);
      }
      // Reversed flow: the force acts at the other quarter chord, a shift along segment x =
      // body x, the joint axis, so only the point moves (its Jacobians are unchanged).
      ws->strip_p(0, jx) += ws->aero.force_offset_x_m[jx];
    }
  }
  if (options.aerodynamics) {
    for (int jx = 0; jx < n_strips; ++jx) {
      const Vector3<T> f = ws->strip_force_B.col(jx);
      const Vector3<T> p = ws->strip_p.col(jx);
      const Vector3<T> jv = ws->strip_jv.col(jx);
      const Vector3<T> pf = Cross(p, f);
      for (int k = 0; k < 3; ++k) {
        rhs[k] += f[k];
        rhs[3 + k] += pf[k];
      }
      rhs[6] += Dot(jv, f);
    }
  }

  // Solve (K4) on the free rows only: the crank regulator prescribes φ̈, the stand holds its
  // coordinates at zero acceleration; λ = M ẇ' - rhs in a prescribed row is what the motor or
  // the stand must deliver.
  for (int i = 0; i < 7; ++i) {
    for (int j = 0; j < i; ++j) M(i, j) = M(j, i);
  }
  Eigen::Matrix<T, 7, 1>& acc = ws->acceleration;
  bool prescribed[7];
  for (int i = 0; i < 6; ++i) prescribed[i] = options.stand.Holds(i);
  prescribed[6] = options.crank_mode == CrankMode::kRegulated;
  for (int i = 0; i < 6; ++i) acc[i] = T(0.0);
  acc[6] = prescribed[6]
               ? T(par.crank_gain_per_s * (2.0 * kPi * par.flapping_frequency_hz - phi_dot))
               : T(0.0);
  int free_rows[7];
  int n_free = 0;
  for (int i = 0; i < 7; ++i) {
    if (!prescribed[i]) free_rows[n_free++] = i;
  }
  if (n_free > 0) {
    Eigen::Matrix<T, 7, 7> mf;
    Eigen::Matrix<T, 7, 1> bf;
    for (int a = 0; a < n_free; ++a) {
      const int i = free_rows[a];
      for (int b = 0; b < n_free; ++b) mf(a, b) = M(i, free_rows[b]);
      T bi = rhs[i];
      if (prescribed[6]) bi -= M(i, 6) * acc[6];  // the other prescribed accelerations are 0
      bf[a] = bi;
    }
    if (!internal::CholeskySolve<T>(&mf, &bf, n_free)) {
      ws->failure = "mass matrix not positive definite";
      return false;
    }
    for (int a = 0; a < n_free; ++a) acc[free_rows[a]] = bf[a];
  }
  T motor = T(0.0);
  for (int i = 0; i < 7; ++i) {
    if (i < 6) ws->stand_wrench[i] = T(0.0);
    if (!prescribed[i]) continue;
    T lambda = -rhs[i];
    for (int k = 0; k < 7; ++k) lambda += M(i, k) * acc[k];
    if (i < 6) {
      ws->stand_wrench[i] = lambda;
    } else {
      motor = lambda;
    }
  }
  ws->motor_torque = motor;
  for (int side = 0; side < 2; ++side) {
    for (int j = 0; j < 2; ++j) {
      ws->joint_acceleration[side][j] = J[side][j] * acc[6] + thdd_b[side][j];
    }
  }

  // ẋ.
  for (int k = 0; k < 3; ++k) x_dot[L::kPosition + k] = v_W[k];
  x_dot[L::kAttitude] = -0.5 * (qx * omega[0] + qy * omega[1] + qz * omega[2]);
  x_dot[L::kAttitude + 1] = 0.5 * (qw * omega[0] + qy * omega[2] - qz * omega[1]);
  x_dot[L::kAttitude + 2] = 0.5 * (qw * omega[1] + qz * omega[0] - qx * omega[2]);
  x_dot[L::kAttitude + 3] = 0.5 * (qw * omega[2] + qx * omega[1] - qy * omega[0]);
  const Vector3<T> a_B(acc[0], acc[1], acc[2]);
  const Vector3<T> a_W = R * a_B;
  for (int k = 0; k < 3; ++k) {
    x_dot[L::kVelocity + k] = a_W[k];
    x_dot[L::kBodyRate + k] = acc[3 + k];
  }
  x_dot[L::kCrank] = phi_dot;
  x_dot[L::kCrankRate] = acc[6];
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < ns; ++k) x_dot[lay.PrimerIndex(side, k)] = pdot[side][k];
  }
  for (int i = 0; i < nxi; ++i) {
    x_dot[lay.aero + i] = options.aerodynamics ? T(ws->aero.state_dot[i]) : T(0.0);
  }

  if (with_outputs) {
    Vector3<T> force = Vector3<T>::Zero(), moment = Vector3<T>::Zero();
    for (int jx = 0; options.aerodynamics && jx < n_strips; ++jx) {
      const Vector3<T> f = ws->strip_force_B.col(jx);
      const Vector3<T> p = ws->strip_p.col(jx);
      force += f;
      moment += Cross(p, f);
    }
    ws->aero_force_B = force;
    ws->aero_moment_B = moment;
    const T lift_W = R(2, 0) * force[0] + R(2, 1) * force[1] + R(2, 2) * force[2];
    ws->lift_over_weight = lift_W * (1.0 / (model.total_mass_kg() * par.gravity_mps2));
    T dissipated = T(0.0);
    if (options.body_damping) {
      for (int k = 0; k < 3; ++k) dissipated += par.body_damping_nms[k] * omega[k] * omega[k];
    }
    if (options.joint_damping) {
      for (int side = 0; side < 2; ++side) {
        const T elbow_rate = thd[side][1] - thd[side][0];
        dissipated += par.shoulder_damping_nms * thd[side][0] * thd[side][0] +
                      par.elbow_damping_nms * elbow_rate * elbow_rate;
      }
    }
    ws->damping_power_w = dissipated;
    const Vector3<T> omega_dot(acc[3], acc[4], acc[5]);
    for (int side = 0; side < 2; ++side) {
      const double sigma = side == 0 ? 1.0 : -1.0;
      T gen[2] = {T(0.0), T(0.0)};  // generalized force needed on θ5, θ6 (absolute)
      for (int seg = 0; seg < 2; ++seg) {
        const MassProperties& mp = seg == 0 ? par.humerus : par.radius;
        const internal::PointMotion<T>& pm = com[side][seg];
        const Vector3<T> c_i = Cross(omega, Cross(omega, pm.p)) +
                               T(2.0) * Cross(omega, pm.v_rel) + pm.a_bias;
        const Vector3<T> a_i = a_B + Cross(omega_dot, pm.p) + pm.jv * acc[6] + c_i;
        const Vector3<T> f_i = mp.mass_kg * a_i - T(mp.mass_kg) * g_B;
        const T w_rel = sigma * thd[side][seg];
        const Vector3<T> omega_i(omega[0] + w_rel, omega[1], omega[2]);
        const Vector3<T> alpha_i(omega_dot[0] + sigma * (J[side][seg] * acc[6] +
                                                         thdd_b[side][seg]),
                                 omega_dot[1] + omega[2] * w_rel,
                                 omega_dot[2] - omega[1] * w_rel);
        const Matrix3<T>& I = inertia_B[side][seg];
        const Vector3<T> t_i = I * alpha_i + Cross(omega_i, Vector3<T>(I * omega_i));
        gen[0] += Dot(pm.d5, f_i);
        gen[1] += Dot(pm.d6, f_i);
        gen[seg] += sigma * t_i[0];
      }
      if (options.aerodynamics) {
        for (int jx = 0; jx < n_strips; ++jx) {
          if (am.wing_of_strip(jx) != side) continue;
          const Vector3<T> f = ws->strip_force_B.col(jx);
          gen[0] -= Dot(Vector3<T>(ws->strip_d5.col(jx)), f);
          gen[1] -= Dot(Vector3<T>(ws->strip_d6.col(jx)), f);
        }
      }
      T tau_ds = T(0.0), tau_de = T(0.0);
      if (options.joint_damping) {
        tau_ds = -par.shoulder_damping_nms * thd[side][0];
        tau_de = -par.elbow_damping_nms * (thd[side][1] - thd[side][0]);
      }
      ws->joint_torque[side][1] = gen[1] - tau_de;
      ws->joint_torque[side][0] = gen[0] + gen[1] - tau_ds;
    }
  }
  return true;
}

}  // namespace primer::plant
