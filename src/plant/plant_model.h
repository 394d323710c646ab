#pragma once

/// @file
/// The full Aerobat plant (reference/aerobat-model.md §3): a floating body plus, per wing, the
/// humerus and radius segments whose joint angles are slaved to that wing's linkage, a
/// regulated crank, first-order primer actuators and the blade-element aerodynamics of
/// src/aero. This header holds the physical data (PlantParameters, from a plant file), the
/// run-time switches (PlantOptions), the immutable PlantModel and the state layout. The
/// right-hand side is in plant_dynamics.h, the RK4 simulation in simulate.h.
///
/// Frames. World W: x forward (initial flight direction), y left, z up; gravity -z. Body B:
/// origin at the body's centre of mass (not the system's), x forward, y left, z up. Each wing's
/// linkage plane is the body frontal plane: linkage x = body +y, linkage y = body +z, so the
/// wing joints rotate about body x. The right wing is the mirror image of the left one
/// (M = diag(1, -1, 1) applied to every body-frame vector, angles negated), computed with the
/// same mechanism and the right primer lengths.
///
/// Generalized coordinates (the holonomic, rheonomic constraint of §3): the body's 6 degrees of
/// freedom and the crank angle φ. The wing joint angles are θ = h(φ, p(t)) with p the primer
/// lengths of that wing (actuator states, position sources), so
///   θ̇ = h_φ φ̇ + h_p ṗ,
///   θ̈ = h_φ φ̈ + h_φφ φ̇² + 2 h_φp[φ̇, ṗ] + h_pp[ṗ, ṗ] + h_p p̈                (C1)
/// exactly. The primer-curvature term h_pp[ṗ, ṗ] = ṗᵀ (∂²h/∂p²) ṗ matters: with the primers
/// at the 0.1 m/s rate limit it reaches ~4e2 rad/s² on a sweep between 0.2 and 0.7 of the
/// ranges and ~8e3 rad/s² on the distal angle near the nominal lengths, against h_φφ φ̇² of
/// ~1e4 rad/s² at 10 Hz. It comes from the linkage's analytic second derivatives along ṗ
/// (plant_dynamics.h, "Primer curvature").

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "aero/aero_model.h"
#include "common/eigen_types.h"
#include "common/error.h"
#include "linkage/linkage.h"
#include "linkage/mechanism.h"

namespace primer::plant {

/// Largest number of primer sites per wing the plant supports (fixed-size scratch).
inline constexpr int kMaxPrimerSites = 8;

/// Mass properties of one rigid part: mass and the principal inertia about its centre of mass,
/// in its own frame (body: B; segments: segment frame S, x chordwise, y spanwise, z normal).
struct MassProperties {
  double mass_kg = 0.0;                          ///< > 0
  /// Principal moments (Ix, Iy, Iz), each > 0 and at most the sum of the other two (kg·m²).
  Vector3d inertia_kgm2 = Vector3d::Zero();

  /// Checks the mass (> 0), the moments (> 0) and the rigid-body triangle inequality
  /// I_a <= (I_b + I_c)(1 + kInertiaTriangleSlack) for every axis a. `part` names the part in
  /// messages ("radius").
  /// @throws primer::Error "PlantParameters: radius.inertia_kgm2 = (5.63e-06, 1.63e-06,
  ///   7.27e-06), violates the triangle inequality Iz <= Ix + Iy" (or "<field> = <value>,
  ///   must be > 0").
  void Validate(const std::string& part) const;
};

/// Relative slack of the inertia triangle inequality (MassProperties::Validate). A thin plate
/// sits on the boundary (Iz = Ix + Iy - m t²/6), so rounding alone can push a real part past
/// it: each of three values quoted to 4 significant digits is within 5e-4 of its own size,
/// which moves I_a - (I_b + I_c) by up to ~1e-3 of I_b + I_c (the radius plate's 4-digit values
/// are 1.4e-4 over). A wrong value breaks it by more: a swapped axis, a slipped exponent, or
/// 3-digit rounding of a plate (the radius's former values, 1.4e-3 over).
inline constexpr double kInertiaTriangleSlack = 1e-3;

/// Initial conditions (§3 flight condition), overridable in code.
struct InitialConditions {
  Vector3d position_m = Vector3d::Zero();  ///< body CoM in W (m)
  double forward_speed_mps = 2.08;         ///< velocity along world x (m/s)
  Vector3d velocity_extra_mps = Vector3d::Zero();  ///< added to (forward_speed, 0, 0) (m/s, W)
  double roll_deg = 0.0;   ///< about body x; positive: left wing up
  double pitch_deg = 16.0;  ///< nose-up positive (a rotation by -pitch about body y)
  double yaw_deg = 0.0;    ///< about body z (up); positive: nose left
  Vector3d body_rates_radps = Vector3d::Zero();  ///< ω_B = (p, q, r) (rad/s, body frame)
  double crank_deg = -90.0;                      ///< φ(0) (deg)
  /// φ̇(0) (rad/s); negative means "the regulated speed 2π f".
  double crank_rate_radps = -1.0;
  /// Unsteady-lift state ξ(0) = [G̃; g_1; g_2] (m²/s, aero/unsteady_lift.h), size 3N; empty
  /// means zero (a trimmed condition, trim.h, carries its own).
  std::vector<double> aero_state;
};

/// Where the robot flies.
enum class StandKind {
  kFree,        ///< free flight: all six body coordinates free, still air (the default)
  kWindTunnel,  ///< body translation held, a freestream, a chosen subset of rotations free
};
/// "free" / "wind_tunnel".
std::string_view ToString(StandKind kind);
/// @throws primer::Error naming the text and the valid values.
StandKind StandKindFromString(std::string_view text);

/// A test stand (issue 8): which body coordinates are held and what air flows past.
///
/// Wind tunnel: the body's centre of mass is held at its position (v_WB_W = 0) and the air
/// moves at freestream_speed_mps toward world -x, so the robot sees the relative flow of
/// forward flight at that speed. Each rotation in free_rotations (body roll x, pitch y, yaw z)
/// is free; a locked one has its body-frame rate held at 0. One free axis is a gimbal about that
/// body axis, which then stays fixed in the world ({roll}: the roll gimbal, the rig the seed's
/// authors name as their next experiment); all three a spherical gimbal about the CoM; none
/// holds the body entirely. (A two-axis subset holds one body-frame rate component, which is
/// not a Cardan gimbal.) Locked coordinates are removed from the equations: only the free rows
/// of the Kane mass matrix are solved, with the held accelerations set to zero, and the stand
/// delivers the constraint force and torque DynamicsWorkspace::stand_wrench.
struct TestStand {
  StandKind kind = StandKind::kFree;
  /// Wind tunnel air speed (m/s, >= 0, toward world -x); unused in free flight.
  double freestream_speed_mps = 0.0;
  /// Free rotations about body (x roll, y pitch, z yaw) in a wind tunnel; unused in free flight.
  std::array<bool, 3> free_rotations = {true, true, true};

  /// True if generalized speed i of (V_B (0..2), ω_B (3..5)) is held by the stand.
  bool Holds(int i) const {
    return kind == StandKind::kWindTunnel && (i < 3 || !free_rotations[i - 3]);
  }
  /// "free", or "wind_tunnel at 2.08 m/s, free rotations: roll".
  std::string Describe() const;
  /// True if usable; else false and "TestStand: <field> = <value>, must be <rule>".
  bool IsValid(std::string* why) const;
};

/// Free-rotation list from text: "none", or names from roll, pitch, yaw separated by commas
/// ("roll", "roll,pitch,yaw"). @throws primer::Error naming the bad name.
std::array<bool, 3> FreeRotationsFromString(std::string_view text);
/// "none", "roll", "roll,pitch,yaw", ...
std::string FreeRotationsToString(const std::array<bool, 3>& free_rotations);

/// The physical plant as a plant file describes it (SI inside; the file uses g, mm, deg).
struct PlantParameters {
  std::string name;
  std::string description;
  std::string file;  ///< where it came from, for messages
  linkage::Mechanism mechanism;  ///< the left wing's mechanism (the right one is its mirror)
  MassProperties body;     ///< §3 body
  MassProperties humerus;  ///< §3 humerus segment (link 3 + proximal membrane)
  MassProperties radius;   ///< §3 radius/handwing segment (link 7 + distal membrane)
  double shoulder_offset_x_m = -0.042;  ///< body x of the shoulder pivot (m), §3 offset_x
  double gravity_mps2 = 9.81;           ///< >= 0
  /// Shoulder and elbow viscous damping (N·m·s/rad, >= 0). 0 by default (§3): the MuJoCo
  /// model's 0.01 / 0.02 sit on position-servoed joints; with the crank regulated they do
  /// nothing to the body and only add ~94 W per wing to the motor.
  double shoulder_damping_nms = 0.0;
  double elbow_damping_nms = 0.0;  ///< see shoulder_damping_nms
  /// Body aerodynamic damping (roll, pitch, yaw) about the body axes (N·m·s/rad, each >= 0): a
  /// pure couple -C ω_B on the body (no force). 0 by default: the wings' own aerodynamic
  /// damping is already in the strip model (roll L_p ≈ -2.4e-3, pitch M_q ≈ -6.8e-4 N·m·s/rad
  /// on the plant) and a 50 mm body adds far less; the group's MATLAB block lists
  /// (0.01, 0.05, 0.01) (plant `aerobat_group`).
  Vector3d body_damping_nms = Vector3d::Zero();
  double flapping_frequency_hz = 10.0;  ///< f, > 0 (seed paper)
  double crank_gain_per_s = 400.0;      ///< k of the crank regulator, > 0 (§3)
  double primer_time_constant_s = 0.01;  ///< first-order lag τ, > 0 (§2 [choice])
  double primer_rate_limit_mps = 0.1;    ///< |ṗ| limit, > 0 (§2 [choice], 100 mm/s)
  /// Names of the mechanism parameters driven by primers (each must have a primer range);
  /// empty = every parameter with a range, in file order.
  std::vector<std::string> primer_sites;
  aero::WingPlanform planform;  ///< §4 (the aero default)
  aero::AeroOptions aero;       ///< density, coefficient fit, unsteady lift
  InitialConditions initial;
  /// The plant file's test stand (`stand:`); the dynamics read PlantOptions::stand, which
  /// simulate takes from here unless overridden (--stand).
  TestStand stand;

  /// @throws primer::Error "PlantParameters: <field> = <value>, must be <rule>".
  void Validate() const;
};

/// How the crank moves.
enum class CrankMode {
  /// A motor torque τ_m such that φ̈ = k (2π f - φ̇) exactly (inverse dynamics of the crank
  /// row; τ_m is an output).
  kRegulated,
  /// No motor torque: φ is a free coordinate (for energy tests).
  kUnregulated,
};
/// "regulated" / "unregulated".
std::string_view ToString(CrankMode mode);
/// @throws primer::Error naming the text and the valid values.
CrankMode CrankModeFromString(std::string_view text);

/// Run-time switches and integrator settings (STYLE §3).
struct PlantOptions {
  /// RK4 step (s), in (0, 1e-2]. 1e-4 (seed); the error falls 16× per halving.
  double time_step_s = 1e-4;
  /// Record every n-th step in the trajectory (>= 1); 10 gives 1 kHz at dt = 1e-4.
  int decimation = 10;
  /// Controller update period (s), >= time_step_s; commands are held between updates
  /// (rounded to a whole number of steps). 5 ms in the seed.
  double controller_period_s = 5e-3;
  bool aerodynamics = true;   ///< aerodynamic forces and unsteady states
  bool gravity = true;        ///< gravity on every part
  bool joint_damping = true;  ///< shoulder and elbow viscous damping (PlantParameters values)
  bool body_damping = true;   ///< the body damping couple (PlantParameters::body_damping_nms)
  CrankMode crank_mode = CrankMode::kRegulated;
  /// The test stand (free flight by default). Start from a state the stand holds (ApplyStand).
  TestStand stand;
  /// Divergence guards (> 0): a state with |v| (m/s), |ω| (rad/s) or |φ̇| (rad/s) above these
  /// ends the run with kNumericalFailure.
  double max_speed_mps = 1e3;
  double max_rate_radps = 1e4;

  /// True if usable; else false and `why` = "PlantOptions: <field> = <value>, must be <rule>".
  bool IsValid(std::string* why) const;
};

/// Offsets into the state vector x (size nx) and input u (size nu). Quaternion (w, x, y, z)
/// of R_WB. Velocities: v_WB_W (world frame), ω_B (body frame).
struct StateLayout {
  static constexpr int kPosition = 0;   ///< p_WB_W (3, m)
  static constexpr int kAttitude = 3;   ///< q_WB (4)
  static constexpr int kVelocity = 7;   ///< v_WB_W (3, m/s)
  static constexpr int kBodyRate = 10;  ///< ω_B (3, rad/s)
  static constexpr int kCrank = 13;     ///< φ (rad)
  static constexpr int kCrankRate = 14;  ///< φ̇ (rad/s)
  static constexpr int kPrimers = 15;    ///< left sites then right sites (m), 2·num_sites
  int num_sites = 0;
  int aero = 0;  ///< first aero state ξ (48)
  int nx = 0;
  int nu = 0;  ///< primer commands (m): left sites then right sites
  int PrimerIndex(int wing, int site) const { return kPrimers + wing * num_sites + site; }
};

/// The immutable plant: parameters, compiled linkage, aero model and derived constants.
/// Thread-safe to share; each thread needs its own workspaces.
class PlantModel {
 public:
  /// Compiles the linkage, builds the aero model and the geometry.
  /// @throws primer::Error if the parameters are invalid (PlantParameters::Validate), a
  ///   primer site is unknown or has no range, or a site changes geometry the plant takes as
  ///   fixed (P5x, P5y, L3a, L3c, alpha3, L7a).
  explicit PlantModel(PlantParameters parameters);

  const PlantParameters& parameters() const { return parameters_; }
  const linkage::Linkage& linkage() const { return linkage_; }
  const aero::AeroModel& aero() const { return aero_; }
  const StateLayout& layout() const { return layout_; }
  int nx() const { return layout_.nx; }
  int nu() const { return layout_.nu; }
  int num_sites() const { return layout_.num_sites; }
  /// Mechanism parameter index of primer site k.
  int site_parameter(int k) const { return site_parameter_[k]; }
  const std::string& site_name(int k) const { return site_names_[k]; }
  double site_min(int k) const { return site_min_[k]; }  ///< stroke range (m)
  double site_max(int k) const { return site_max_[k]; }
  double site_nominal(int k) const { return linkage_.nominal_parameters()[site_parameter_[k]]; }
  /// Output angle indices of the shoulder (θ5) and distal (θ6) angles.
  int shoulder_angle() const { return shoulder_angle_; }
  int distal_angle() const { return distal_angle_; }
  /// Total mass (kg): body + 2 (humerus + radius).
  double total_mass_kg() const { return total_mass_; }
  /// Left-wing geometry in the body frame, before the mirror (m): the shoulder pivot, the
  /// elbow relative to the shoulder in the humerus frame Rx(θ5), the humerus CoM in that
  /// frame, the radius CoM relative to the elbow in the radius frame Rx(θ6).
  const Vector3d& shoulder_B() const { return shoulder_B_; }
  const Vector3d& elbow_H() const { return elbow_H_; }
  const Vector3d& humerus_com_H() const { return humerus_com_H_; }
  const Vector3d& radius_com_R() const { return radius_com_R_; }
  /// Root of the proximal membrane relative to the shoulder in the humerus frame (m): the L3c
  /// offset of the segment geometry, (0, L3c sin α3, L3c cos α3); the humerus strips sit at
  /// this root + (x, y, 0) of their segment-frame quarter-chord point.
  const Vector3d& humerus_strip_root_H() const { return humerus_strip_root_H_; }
  /// Wingtip distance from the elbow along the radius (m), for plots.
  double tip_length_m() const { return tip_length_; }

  /// The state for the given initial conditions, primers at nominal, aero states zero.
  VectorX InitialState(const InitialConditions& initial) const;
  VectorX InitialState() const { return InitialState(parameters_.initial); }
  /// Every primer command at its nominal length (size nu).
  VectorX NominalCommands() const;

 private:
  PlantParameters parameters_;
  linkage::Linkage linkage_;
  aero::AeroModel aero_;
  StateLayout layout_;
  std::vector<int> site_parameter_;
  std::vector<std::string> site_names_;
  std::vector<double> site_min_, site_max_;
  int shoulder_angle_ = -1, distal_angle_ = -1;
  double total_mass_ = 0.0;
  Vector3d shoulder_B_, elbow_H_, humerus_com_H_, radius_com_R_, humerus_strip_root_H_;
  double tip_length_ = 0.132;
};

/// Sets the coordinates `stand` holds in state x (size nx): in a wind tunnel the velocity to 0
/// and each locked body rate to 0 (position and attitude are kept: they are held where they
/// are). Free flight: x unchanged.
void ApplyStand(const TestStand& stand, Eigen::Ref<VectorX> x);
/// True if x has every held coordinate of `stand` at 0 (ApplyStand's result).
bool StateRespectsStand(const TestStand& stand, const Eigen::Ref<const VectorX>& x);

/// Rotation matrix R_WB from a quaternion (w, x, y, z), normalized first (so its derivative
/// is that of R(q/|q|)). Generic in the scalar: double, or Ceres Jets for the MPC's cost.
template <typename T>
Eigen::Matrix<T, 3, 3> RotationFromQuaternion(const Eigen::Matrix<T, 4, 1>& q) {
  using std::sqrt;
  const Eigen::Matrix<T, 4, 1> n = q / sqrt(q.squaredNorm());
  const T w = n[0], a = n[1], b = n[2], c = n[3];
  Eigen::Matrix<T, 3, 3> r;
  r << 1.0 - 2.0 * (b * b + c * c), 2.0 * (a * b - w * c), 2.0 * (a * c + w * b),  //
      2.0 * (a * b + w * c), 1.0 - 2.0 * (a * a + c * c), 2.0 * (b * c - w * a),   //
      2.0 * (a * c - w * b), 2.0 * (b * c + w * a), 1.0 - 2.0 * (a * a + b * b);
  return r;
}
/// The double case, for any 4-vector expression (a state's segment<4>).
inline Matrix3d RotationFromQuaternion(const Vector4d& q) {
  return RotationFromQuaternion<double>(q);
}
/// Unit quaternion (w, x, y, z) of R = Rz(yaw) Ry(-pitch) Rx(roll) (angles in rad, the
/// conventions of InitialConditions: pitch nose-up positive, yaw nose-left positive).
Vector4d QuaternionFromAttitude(double roll, double pitch, double yaw);
/// Inverse of QuaternionFromAttitude (rad): roll in (-π, π], pitch in [-π/2, π/2], yaw in
/// (-π, π]. Only for output; the dynamics never use Euler angles.
Vector3d AttitudeFromQuaternion(const Vector4d& q);

}  // namespace primer::plant
