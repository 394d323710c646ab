#pragma once

/// @file
/// Primer sites and their screening numbers (DESIGN.md "Key definitions"): how much a primer
/// that shifts one named mechanism parameter on one wing changes the gait and the cycle-mean
/// aerodynamic wrench, what load it must hold, what power it needs, and the scores that rank
/// the sites.
///
/// Reference condition (what is held). The body is held at the plant file's flight condition
/// over one crank cycle: velocity (forward_speed, 0, 0) in the world frame W (x forward,
/// y left, z up), attitude pitch `pitch_deg` nose-up with roll = yaw = 0, body rates zero,
/// body acceleration zero, air at rest. The crank is held by its motor at the constant rate
/// 2π f (f the plant's flapping frequency), starting at the plant's initial crank angle; the
/// cycle is sampled at φ_i = φ_0 + 2π i / N, i = 0..N-1, and "mean over the cycle" is the
/// mean over these samples (the rectangle rule, spectrally accurate for smooth periodic
/// integrands). Both wings sit at their nominal parameters; only the site's wing changes.
/// Unsteady aerodynamics: not used. Every strip's force is the quasi-steady blade-element
/// force F = ½ ρ U² A (CL(α) l + CD(α) d) (aero/quasi_steady.h, the plant's coefficient fit,
/// density and regularization speed), so the screening has no aerodynamic memory; the
/// Wagner/lifting-line states of the plant are left out (the plant's closed-loop validation
/// includes them). Segment geometry (shoulder pivot, elbow offset, segment centres of mass,
/// planform, masses) is the plant's and is held fixed: a site acts through the joint angles
/// θ5, θ6 and their rates only. Sites that the plant itself takes as fixed geometry (P5x,
/// P5y, L3a, L3c, alpha3, L7a) are flagged `changes_plant_geometry`: their numbers count the
/// gait change only.
///
/// Definitions, as implemented (p_k a site's parameter, SI inside; "per unit" = per mm for
/// lengths, per degree for angles, the parameter's file unit):
/// - Gait sensitivity J_k(φ) = ∂(θ5, θ6)(φ)/∂p_k, from the linkage's analytic derivatives;
///   gait RMS = sqrt(mean over φ of |J_k(φ)|²) (rad per unit), |J|² = (∂θ5/∂p)² + (∂θ6/∂p)².
/// - Wingtip path change: tip = elbow + L_tip e(θ6) in the linkage plane with the tip length
///   held (the membrane does not stretch); RMS over φ of |∂tip/∂p_k| (mm per unit).
/// - Cycle-mean aerodynamic wrench W = mean over φ of the sum over both wings' strips of
///   (F_W; M_B): lift = F_W,z (up), thrust = F_W,x (forward), side force = F_W,y (left), in N;
///   roll, pitch, yaw moment = M_B,x, M_B,y, M_B,z about the body centre of mass in body axes,
///   in N·m (body x forward, y left, z up: positive roll raises the left wing, positive pitch
///   moment is nose-down, positive yaw is nose-left). ∂W/∂p_k by the exact chain rule
///   mean_φ (∂w/∂(θ, θ̇))(φ) · (∂(θ, θ̇)/∂p_k)(φ), the first factor by forward-mode automatic
///   differentiation of the strip forces, the second from the linkage.
/// - Joint loads Q(φ) = (Q5, Q6): the generalized forces on the wing's joint coordinates
///   (θ5, θ6 absolute, the linkage's sign: positive raises the wing) of the aerodynamic strip
///   forces, gravity and the segments' inertia (d'Alembert: -m a·∂r/∂θ_j - I_xx θ̈_seg), with
///   the body held and the crank held by its motor. Joint damping is not included. N·m.
/// - Primer load F_k(φ) = -J_k(φ)ᵀ Q(φ): the force (N; N·m for an angle site) the primer must
///   exert along +p_k to hold the wing, by virtual work (F_k δp + Qᵀ J_k δp = 0); load RMS =
///   sqrt(mean over φ of F_k²).
/// - Actuation power P_k = mean over φ of |F_k(φ)| · v_ref (W), v_ref = stroke / control
///   period: the site's full stroke (primer range max - min, or the default stroke for a
///   parameter without a range) in one control period (5 ms by default).
/// - Scores: score_roll = |∂(cycle-mean roll moment)/∂p_k| / P_k (N·m per unit per W);
///   score_gait = gait RMS / P_k (rad per unit per W). A site with P_k = 0 (it moves nothing)
///   scores 0.
/// - Linear range: the largest stroke s (file unit, up to the full stroke) such that the
///   change of the cycle-mean roll moment at both p_k + s and p_k - s (the wing re-solved)
///   stays within `linear_range_tolerance` (10 %) of its linear prediction ±s·∂M̄x/∂p_k;
///   found by doubling s from stroke/64 and bisecting. A linkage that cannot close counts as
///   outside the range. Undefined (NaN) for a site with no roll sensitivity.
/// Right wing: the mirror image (body y -> -y, linkage angles the same): its sensitivities of
/// side force, roll and yaw moment are those of the left site with the opposite sign; it is
/// computed on its own mirrored geometry, not copied.

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "common/eigen_types.h"
#include "common/termination.h"
#include "linkage/linkage.h"
#include "plant/plant_model.h"

namespace primer::sensitivity {

/// Aerodynamic wrench: (lift, thrust, side force) in N (world axes), then (roll, pitch, yaw)
/// moment in N·m about the body centre of mass (body axes). See the file comment.
using Wrench = Eigen::Matrix<double, 6, 1>;

/// Indices into Wrench.
enum WrenchComponent : int { kLift = 0, kThrust, kSideForce, kRoll, kPitch, kYaw };
/// "lift", "thrust", "side_force", "roll_moment", "pitch_moment", "yaw_moment".
std::string_view WrenchComponentName(int component);

/// Which wing a site is on.
enum class Side { kLeft, kRight };
/// "left" / "right".
std::string_view ToString(Side side);
/// @throws primer::Error naming the text and the valid values.
Side SideFromString(std::string_view text);

/// A primer site: one mechanism parameter on one wing.
struct PrimerSite {
  int parameter = -1;  ///< index into the mechanism's parameters
  Side side = Side::kLeft;
};

/// Sites from a list "all" or "NAME,NAME,..." (mechanism parameter names) on `sides` (one or
/// both, each site listed for every side in the order given: left first).
/// @throws primer::Error naming every unknown or repeated name and listing the valid ones.
std::vector<PrimerSite> ParseSites(const linkage::Linkage& linkage, std::string_view list,
                                   const std::vector<Side>& sides);

/// The paper's three primer sites as named in the mechanism: L3b (the code's humerus lever,
/// the seed paper's "L3a"), L5a, L5b.
const std::vector<std::string>& PaperSiteNames();

/// Options of the screening (STYLE §3).
struct SensitivityOptions {
  /// Samples per crank cycle, >= 16. The scores change by < 1 % from 90 samples on (tested);
  /// cost is linear in it.
  int num_samples = 120;
  /// Control period (s), > 0: v_ref = stroke / control_period_s (DESIGN.md: 5 ms).
  double control_period_s = 5e-3;
  /// Stroke (m), > 0, of a length parameter without a primer range.
  double default_stroke_m = 2e-3;
  /// Stroke (rad), > 0, of an angle parameter without a primer range.
  double default_stroke_rad = 2.0 * 3.14159265358979323846 / 180.0;
  /// Compute the linear range (about 2 extra gait solves without derivatives per search
  /// step, ~10 steps per site).
  bool linear_range = true;
  /// Relative deviation from the linear prediction that ends the linear range, in (0, 1).
  double linear_range_tolerance = 0.1;
  /// Bisection steps after the doubling search, in [0, 30]; each halves the bracket.
  int linear_range_bisections = 4;
  /// Keep the per-sample series of each site (gait change, load, roll moment density) for
  /// plots; off saves the copies.
  bool keep_series = true;

  /// True if usable; else false with "SensitivityOptions: <field> = <value>, must be <rule>".
  bool IsValid(std::string* why) const;
};

/// The held flight condition (file comment), taken from the plant's initial conditions.
struct ReferenceCondition {
  double forward_speed_mps = 0.0;  ///< world x
  double pitch_rad = 0.0;          ///< nose-up positive
  double frequency_hz = 0.0;       ///< crank rate 2π f
  double start_crank_rad = 0.0;    ///< φ_0
  Matrix3d R_WB = Matrix3d::Identity();  ///< body attitude
  Vector3d v_B_mps = Vector3d::Zero();   ///< body velocity in body axes
  Vector3d g_B_mps2 = Vector3d::Zero();  ///< gravity in body axes
};

/// An immutable screening model over a plant: its linkage, aero strips, masses and geometry,
/// and the reference condition. Holds a reference to `plant`, which must outlive it.
class SensitivityModel {
 public:
  /// @throws primer::Error if the distal link has no point named "elbow", or the plant's
  ///   initial condition is not finite.
  explicit SensitivityModel(const plant::PlantModel& plant);

  const plant::PlantModel& plant() const { return plant_; }
  const linkage::Linkage& linkage() const { return plant_.linkage(); }
  const ReferenceCondition& reference() const { return reference_; }
  int num_parameters() const { return linkage().num_parameters(); }
  /// Name of the link carrying the distal angle and of its elbow point (for the tip path).
  const std::string& distal_link() const { return distal_link_; }
  /// Stroke (SI) of parameter i: its primer range, or the default stroke of `options`.
  double Stroke(int parameter, const SensitivityOptions& options) const;
  /// True if parameter i is geometry the plant holds fixed (P5x, P5y, L3a, L3c, alpha3, L7a).
  bool ChangesPlantGeometry(int parameter) const;

 private:
  const plant::PlantModel& plant_;
  ReferenceCondition reference_;
  std::string distal_link_;
  std::vector<bool> plant_geometry_;
};

/// One wing over one cycle at parameter values p: the wing's own share of the cycle-mean
/// wrench (no derivatives). Both wings' total at nominal is this for each side.
struct WingCycle {
  Termination termination = Termination::kNotRun;  ///< kConverged, or kInfeasible
  std::string message;  ///< why the linkage failed, if it did
  Wrench wrench = Wrench::Zero();  ///< this wing's cycle-mean wrench
};

/// The cycle-mean wrench of one wing (`side`) at parameters p (SI, size num_parameters),
/// num_samples >= 2 samples. Allocates (a linkage workspace).
/// @throws primer::Error for a wrong size of p or num_samples < 2.
WingCycle EvaluateWingCycle(const SensitivityModel& model, Side side,
                            const Eigen::Ref<const VectorX>& p, int num_samples);

/// The wingtip path over one cycle in the linkage plane (m): column i = tip at sample i
/// (x outboard, y up), 2 × num_samples; false (path unset) if the linkage cannot close.
bool WingtipPath(const SensitivityModel& model, const Eigen::Ref<const VectorX>& p,
                 int num_samples, Eigen::Matrix2Xd* path);

/// Everything screened for one site. Per-unit values are per file unit of the parameter
/// (mm or deg, `unit`). Sentinels: -1 (or NaN where a value may be undefined).
struct SiteSensitivity {
  PrimerSite site;
  std::string name;         ///< parameter name
  std::string unit;         ///< "mm" or "deg"
  double per_si = 1.0;      ///< file units per SI unit (1000 for mm, 180/π for deg)
  bool has_range = false;   ///< a primer range is given in the mechanism
  double stroke = -1.0;     ///< full stroke (file unit)
  bool changes_plant_geometry = false;
  double gait_rms_rad_per_unit = -1.0;
  double tip_path_rms_mm_per_unit = -1.0;
  Wrench wrench_per_unit = Wrench::Zero();  ///< ∂W/∂p (N or N·m per unit)
  double load_rms = -1.0;   ///< N (N·m for an angle site)
  double v_ref = -1.0;      ///< SI per s (m/s or rad/s)
  double power_w = -1.0;
  double score_roll_per_w = -1.0;  ///< N·m per unit per W
  double score_gait_per_w = -1.0;  ///< rad per unit per W
  double linear_range = -1.0;      ///< file unit; NaN if undefined; -1 if not computed
  int rank_roll = -1;  ///< 1 = best score_roll among the screened sites
  int rank_gait = -1;  ///< 1 = best score_gait
  /// Per sample (size num_samples, if options.keep_series): ∂θ5/∂p, ∂θ6/∂p (rad per unit),
  /// primer load F_k (N), ∂(roll moment)(φ)/∂p (N·m per unit, before the mean).
  VectorX d_shoulder, d_distal, load, d_roll;
};

/// The results: per-cycle nominal quantities and one entry per site, in the order given.
struct SensitivityResult {
  VectorX crank_angle;  ///< φ_i (rad), size N
  /// Nominal θ5, θ6 (rad) and Q5, Q6 (N·m) per sample of each wing [0 left, 1 right]
  /// (Q of a side not screened stays empty).
  VectorX shoulder, distal;
  MatrixX joint_load[2];  ///< N × 2
  Wrench nominal_wrench = Wrench::Zero();  ///< both wings, nominal
  std::vector<SiteSensitivity> sites;
};

/// What the screening did (STYLE §3).
struct SensitivitySummary {
  /// kConverged; kInfeasible if the nominal linkage cannot close over the cycle.
  Termination termination = Termination::kNotRun;
  std::string message;
  int num_samples = -1;
  int num_sites = -1;
  double gait_time_s = -1.0;          ///< linkage solves with derivatives
  double aero_time_s = -1.0;          ///< wrench, loads, chain rule
  double linear_range_time_s = -1.0;  ///< re-solved gaits for the linear range
  double total_time_s = -1.0;

  bool IsUsable() const { return termination == Termination::kConverged; }
  std::string BriefReport() const;
  std::string FullReport() const;
};

/// Screens `sites` (each parameter and side) at the reference condition; fills `result`
/// (ranks over the screened sites, ties broken by name then side). Allocates.
/// @throws primer::Error for invalid options (IsValid text) or a site index out of range.
SensitivitySummary ScreenSites(const SensitivityModel& model, const std::vector<PrimerSite>& sites,
                               const SensitivityOptions& options, SensitivityResult* result);

}  // namespace primer::sensitivity
