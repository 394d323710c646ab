#pragma once

/// @file
/// Primer sites and their screening numbers (DESIGN.md "Key definitions"): how much a primer
/// that shifts one named mechanism parameter on one wing changes the gait and the cycle-mean
/// aerodynamic wrench, what load it must hold, the work per correction that ranks the sites,
/// their feasibility for an actuator class, and the optimizer's entry point ScreenDesign.
///
/// Reference condition (what is held): "wind tunnel, body held". The body is held at the plant file's flight condition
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
/// includes them). Lift law: where the plant's lift is unsteady, CL is the steady limit of its
/// circulation demand law (aero_model.h; an isolated strip in steady flow, no induced
/// downwash): the fit's CL(α) for quasi_steady_lift (the default, identical to the
/// quasi-steady force), a0 sin α for normal_velocity, a0 α for linear_lift_slope (α the fit
/// angle, signed as the fit's lift in reversed flow); where it is quasi-steady, the fit.
/// So the plant's demand-law variants screen differently (the robustness table). Segment geometry (shoulder pivot, elbow offset, segment centres of mass,
/// planform, masses) is the plant's and is held fixed: a site acts through the joint angles
/// θ5, θ6 and their rates only. Sites that the plant itself takes as fixed geometry (P5x,
/// P5y, L3a, L3c, alpha3, L7a) are flagged `changes_plant_geometry`: their numbers count the
/// gait change only. Alternate reference (HeldFlight::FromTrim, `primer sensitivity --reference
/// trim`): the body held at the trimmed orbit's cycle-mean velocity (mean speed along the mean
/// flight path) and mean pitch; the orbit's periodic body motion (rates, attitude and speed
/// oscillation) is not followed.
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
/// - Requirement M_req (N·m): the cycle-mean roll moment a correction must produce. Default:
///   the moment that stops a roll rate ω0 (6 rad/s, the seed's disturbance) within one
///   wingbeat, M_req = I_xx · ω0 · f, I_xx the roll inertia of the whole robot about the body
///   centre of mass (body + both wings' humerus and radius segments, their own I_xx plus
///   m (y² + z²), averaged over the nominal cycle), f the flapping frequency. A study may set
///   M_req directly (SensitivityOptions::requirement_nm).
/// - Authority A_k = |∂M̄x/∂p_k| per unit of left–right difference: the derivative of the
///   cycle-mean roll moment of the site's own wing (the mirror wing moved the other way adds
///   the same moment, so a left–right difference δ gives A_k·δ whichever way it is split).
/// - Stroke needed s_k = M_req / A_k (unit of the site): the left–right difference that
///   produces M_req in the linear estimate. A correction is one wing's primer moving by s_k
///   (either sign, the mirror wing's primer giving the opposite roll); its work is the same,
///   to first order, as two primers moving ±s_k/2.
/// - States a correction reaches: p0 + s_k and p0 - s_k where they lie within the site's
///   primer range (both for a site without a range; both, for information, if s_k exceeds
///   the range either way). Each is one re-solved cycle of the site's wing with its load.
/// - Peak holding force F̂_k: a Kreisselmeier–Steinhauser smooth maximum of |F_k(φ, p)| over
///   the cycle samples at p0 and at the states reached (SmoothPeak: F̂ = (1/ρ) ln Σ_i (e^{ρF_i} +
///   e^{-ρF_i}), ρ = κ / RMS(F), κ = peak_sharpness). It bounds the sampled maximum from above
///   by at most RMS(F)·ln(2N)/κ, converges to it as κ grows and is differentiable. Without the
///   reached cycles (at_stroke off, or a linkage that cannot close there) only the p0 cycle.
///   Relation to DESIGN.md ("over the cycle and over p0 ± s_k"): that is what is computed when
///   both states lie within the primer range (and always without a range). A state outside the
///   range is left out when the other is inside, on purpose: each wing's primer then only ever
///   moves the other way (the mirror wing's primer, moving the same way, gives the opposite
///   roll), so the primer never holds the load there — and the linkage may not even close
///   there. The price: F̂_k (and W_k) can jump where p0 + s_k or p0 - s_k crosses a range end,
///   as the feasibility does there; an optimizer should treat those as the constraint edges
///   they are. The states in between (p0 + t s_k, 0 < |t| < 1) are not sampled: the load is
///   taken at the correction's ends.
/// - Work per correction W_k = s_k · F̂_k = M_req · F̂_k / A_k (J): what sizes a primer that
///   mostly holds a length and moves now and then; independent of any stroke setting; lower
///   is better.
/// - Stiffness needed k_k = ΔF_k / (ε s_k) (N/mm): the primer stiffness that keeps the length
///   change from the load swing over the cycle within ε (stiffness_tolerance, 10 %) of the
///   correction; ΔF_k = (F̂⁺ + F̂⁻)/2, the smooth peaks of +F_k and of -F_k at p0 (the load's
///   half peak-to-peak).
/// - Electrical power, for the chosen actuator class (actuator.h): holding, P_hold at the load
///   RMS; moving at the actuator's own speed limit against F̂_k, P_move; correction time
///   s_k / v_max.
/// - Linearity λ_k: the RMS over the states reached of ΔM̄x(p0 ± s_k) ∓ a s_k, divided by
///   M_req, a the signed slope ∂M̄x/∂p_k (sqrt(((ΔM̄x(p0+s_k) - a s_k)² + (ΔM̄x(p0-s_k) +
///   a s_k)²) / 2) / M_req when both are reached): 0 for a linear site, smooth in p. Replaces
///   the former bisected "linear range".
/// - Site classes (SiteClass), derived from the mechanism: a parameter the plant holds fixed
///   (P5x, P5y, L3a, L3c, alpha3, L7a) is plant geometry; else one in a ground point's
///   coordinates is a ground pivot; else one in the crank's points is the crank radius; else
///   one in a joint point of a two-joint link is a rod length; else one in a joint point of a
///   link with three or more joints is a pin slider; a parameter in no joint point (e.g. Ltip)
///   is "not a joint".
/// - Feasible site: s_k within the stroke available (max of p_max - p0 and p0 - p_min for a
///   primer range; for a length parameter without one, the actuator class's stroke; no limit
///   for an angle without one), the linkage closes over the cycle at the states reached,
///   λ_k ≤ linearity_tolerance, and F̂_k ≤ the actuator class's rated force (and s_k within its
///   stroke).
/// - Ranking: sites that move nothing (gait RMS 0) are dropped; plant-geometry sites and
///   sites that are not joints are never ranked; angle sites are ranked in their own list
///   (rank_angle, W_k in J as well), never against length sites; the length sites that are
///   feasible are ranked by W_k, lowest first (rank).
/// - Large signal: for each site, the cycle-mean wrench (both wings) and F̂ at
///   large_signal_points parameter values evenly over its whole range (the primer range, or
///   p0 ± the default stroke), each a re-solved cycle; large_signal_stroke = the smallest
///   |p - p0| along that curve where |ΔM̄x| reaches M_req (linear interpolation), NaN if never.
/// - Closure margin of a dyad at a sample: c = ((r1+r2)² - d²)(d² - (r1-r2)²) / (4 r1² r2²),
///   d the distance of its two known joints, r1, r2 its link lengths: the circle-intersection
///   discriminant, = sin² of the transmission angle where the dyad closes, < 0 where it cannot.
///   The closure margin of a design is its minimum over dyads and samples: signed, continuous
///   through the loss of assembly, and < 0 exactly where the solver fails.
/// Right wing: the mirror image (body y -> -y, linkage angles the same): its sensitivities of
/// side force, roll and yaw moment are those of the left site with the opposite sign; it is
/// computed on its own mirrored geometry, not copied.

#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/eigen_types.h"
#include "common/termination.h"
#include "linkage/linkage.h"
#include "plant/plant_model.h"
#include "sensitivity/actuator.h"

namespace primer::plant {
struct TrimSummary;
}  // namespace primer::plant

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

/// The hardware class of a site (file comment, "Site classes").
enum class SiteClass { kRodLength, kPinSlider, kGroundPivot, kCrankRadius, kPlantGeometry, kNotAJoint };
/// "rod length", "pin slider", "ground pivot", "crank radius", "plant geometry", "not a joint".
std::string_view ToString(SiteClass site_class);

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

/// The Kreisselmeier–Steinhauser smooth maximum of |x_i| (file comment, "Peak holding force"):
/// (1/ρ) ln Σ_i (e^{ρ x_i} + e^{-ρ x_i}), ρ = sharpness / RMS(x), evaluated stably. Bounds
/// max|x_i| from above by at most RMS(x) ln(2N) / sharpness. 0 for an all-zero x. `gradient`
/// (optional) receives ∂/∂x_i, including the dependence of ρ on x.
/// @throws primer::Error for an empty x or sharpness <= 0.
double SmoothPeak(const Eigen::Ref<const VectorX>& x, double sharpness,
                  VectorX* gradient = nullptr);

/// Options of the screening (STYLE §3).
struct SensitivityOptions {
  /// Samples per crank cycle, >= 16. The figures change by < 1 % from 90 samples on (tested);
  /// cost is linear in it.
  int num_samples = 120;
  /// Stroke (m), > 0, of a length parameter without a primer range: its large-signal range is
  /// p0 ± it. (Its stroke available for feasibility is the actuator class's stroke.)
  double default_stroke_m = 2e-3;
  /// The same (rad), > 0, for an angle parameter without a primer range.
  double default_stroke_rad = 2.0 * 3.14159265358979323846 / 180.0;
  /// Roll rate (rad/s), > 0, the default requirement stops within one wingbeat (the seed's 6).
  double roll_rate_to_stop_radps = 6.0;
  /// The requirement M_req (N·m) if > 0; 0 derives it from the roll inertia (file comment).
  double requirement_nm = 0.0;
  /// Sharpness κ of the smooth peak F̂, > 0 (100: F̂ within ~7 % of RMS(F) above the sampled
  /// maximum at 360 samples).
  double peak_sharpness = 100.0;
  /// Largest linearity λ_k of a feasible site, > 0.
  double linearity_tolerance = 0.1;
  /// ε of the stiffness needed, in (0, 1].
  double stiffness_tolerance = 0.1;
  /// Re-solve each site's wing at p0 ± s_k (two cycles with its load): linearity, F̂ over the
  /// correction, assembly at the stroke. Off: F̂ over the nominal cycle only, and no site is
  /// feasible (its reach is unknown).
  bool at_stroke = true;
  /// Points of the large-signal curve over each site's range, 0 (off) or >= 2 (each one
  /// re-solved cycle).
  int large_signal_points = 11;
  /// Samples per crank cycle of the re-solved cycles (p0 ± s_k and the large signal), >= 16,
  /// or 0: num_samples. Their moment changes are taken against the nominal wing at the same
  /// samples (one more cycle if it differs); the large-signal curve is shifted to pass through
  /// the nominal wrench at p0. Fewer samples make an optimizer's screening cheaper.
  int stroke_samples = 0;
  /// Samples per crank cycle of the large-signal cycles, >= 16, or 0: those of the re-solved
  /// cycles (stroke_samples). Their changes are taken against the nominal wing at the same
  /// samples (read from the nominal pass where they divide num_samples, else one more cycle).
  int large_signal_samples = 0;
  /// The large-signal curve's F̂ per point (LargeSignalPoint::peak_force_n). Off (NaN there):
  /// its cycles are solved without the linkage's derivatives, which costs about half; the
  /// curve's wrench and every per-site figure are unchanged.
  bool large_signal_force = true;
  /// The large-signal curve's points (with large_signal_points >= 2): false, large_signal_points
  /// values evenly over the range; true, the range ends, p0 and the states p0 ± s_k a
  /// correction reaches (those inside the range, with at_stroke), sorted. The last three reuse
  /// the nominal pass and the cycles at p0 ± s_k (their samples and loads), so only the two
  /// ends are re-solved: an optimizer's curve at a fifth of the cycles of an 11-point one.
  bool large_signal_at_correction = false;
  /// The verdicts in words (SiteSensitivity::verdict); off for an optimizer, which reads the
  /// figures (empty verdicts).
  bool verdicts = true;
  /// The actuator class feasibility and power refer to (default: the built-in micro_servo).
  ActuatorClass actuator = DefaultActuator();
  /// Keep the per-sample series of each site (gait change, load, roll moment density), the
  /// wingtip paths at its range ends and the linkage drawing, for plots; off saves the copies
  /// and the extra solves.
  bool keep_series = true;

  /// The built-in micro_servo class (cached).
  static const ActuatorClass& DefaultActuator();
  /// An optimizer's settings (ScreenDesign as an objective; the benchmark's
  /// BM_ScreenDesignOptimizer parts:2/lean:1, ~0.8 ms for three sites): 60 samples, 36 per
  /// cycle at p0 ± s_k, 20 per large-signal cycle, the curve at the range ends, p0 and p0 ± s_k
  /// without F̂ at the ends, no verdicts, no series. sensitivity_test bounds their error
  /// against the defaults (A_k 1 %, F̂ and W 5 %, linearity 0.02, the same feasibility).
  static SensitivityOptions Optimizer();
  /// True if usable; else false with "SensitivityOptions: <field> = <value>, must be <rule>".
  bool IsValid(std::string* why) const;
};

/// The held flight condition (file comment), taken from the plant's initial conditions.
struct ReferenceCondition {
  /// How the body is held, in words ("wind tunnel, body held").
  std::string label = "wind tunnel, body held";
  /// The strips' lift coefficient, in words (file comment, "Lift law").
  std::string lift_law;
  double forward_speed_mps = 0.0;  ///< world x
  double climb_speed_mps = 0.0;    ///< world z (0 at the plant file's condition)
  double pitch_rad = 0.0;          ///< nose-up positive
  double frequency_hz = 0.0;       ///< crank rate 2π f
  double start_crank_rad = 0.0;    ///< φ_0
  Matrix3d R_WB = Matrix3d::Identity();  ///< body attitude
  Vector3d v_B_mps = Vector3d::Zero();   ///< body velocity in body axes
  Vector3d g_B_mps2 = Vector3d::Zero();  ///< gravity in body axes
};

/// The flight condition the body is held at (ReferenceCondition): the plant file's initial
/// condition (FromPlant: forward speed, level, its pitch), or the trimmed orbit's cycle means
/// (FromTrim: mean speed |Δp|/T along the mean flight path, mean pitch) — the body still held
/// at that constant velocity and attitude, its periodic motion over the orbit left out.
struct HeldFlight {
  std::string label = "wind tunnel, body held";  ///< ReferenceCondition::label
  double speed_mps = 0.0;        ///< along the flight path
  double flight_path_rad = 0.0;  ///< climb positive (world x forward, z up)
  double pitch_rad = 0.0;        ///< nose-up positive
  /// The plant file's initial condition.
  static HeldFlight FromPlant(const plant::PlantModel& plant);
  /// The trim's cycle means (plant/trim.h TrimSummary). @throws primer::Error if unusable.
  static HeldFlight FromTrim(const plant::TrimSummary& trim);
};

/// One dyad's geometry as the closure margin reads it (from the mechanism's points and joints).
struct DyadGeometry {
  std::string name;      ///< Linkage::dyad_name
  int dyad = -1;         ///< index into Linkage's dyads (transmission_deg)
  int group = -1;        ///< index into Linkage::groups()
  std::string k1_body, k1_point, k2_body, k2_point;  ///< the known joints (names)
  const linkage::PointDefinition* a1 = nullptr;  ///< link A's points at K1 and at J
  const linkage::PointDefinition* aj = nullptr;
  const linkage::PointDefinition* bj = nullptr;  ///< link B's points at J and at K2
  const linkage::PointDefinition* b2 = nullptr;
};

/// An immutable screening model over a plant: its linkage, aero strips, masses and geometry,
/// and the reference condition. Holds a reference to `plant`, which must outlive it.
class SensitivityModel {
 public:
  /// @throws primer::Error if the distal link has no point named "elbow", or the plant's
  ///   initial condition is not finite.
  explicit SensitivityModel(const plant::PlantModel& plant);
  /// The same with the body held at `held` (HeldFlight::FromTrim: the trimmed orbit's means).
  /// @throws primer::Error as above, or for a non-finite held condition.
  SensitivityModel(const plant::PlantModel& plant, const HeldFlight& held);

  const plant::PlantModel& plant() const { return plant_; }
  const linkage::Linkage& linkage() const { return plant_.linkage(); }
  const ReferenceCondition& reference() const { return reference_; }
  int num_parameters() const { return linkage().num_parameters(); }
  /// Name of the link carrying the distal angle and of its elbow point (for the tip path).
  const std::string& distal_link() const { return distal_link_; }
  /// Stroke available (SI) of parameter i, either way from p: its primer range (max of
  /// p_max - p and p - p_min), else the actuator's stroke for a length (inf for an angle).
  double StrokeAvailable(int parameter, double p, const SensitivityOptions& options) const;
  /// The large-signal range [lo, hi] (SI) of parameter i: its primer range, or nominal ± the
  /// default stroke.
  std::pair<double, double> Range(int parameter, const SensitivityOptions& options) const;
  /// True if parameter i is geometry the plant holds fixed (P5x, P5y, L3a, L3c, alpha3, L7a).
  bool ChangesPlantGeometry(int parameter) const;
  /// The hardware class of parameter i (file comment).
  SiteClass site_class(int parameter) const { return site_class_.at(parameter); }
  /// The dyads in solve order, for the closure margin.
  const std::vector<DyadGeometry>& dyads() const { return dyads_; }

 private:
  const plant::PlantModel& plant_;
  ReferenceCondition reference_;
  std::string distal_link_;
  std::vector<bool> plant_geometry_;
  std::vector<SiteClass> site_class_;
  std::vector<DyadGeometry> dyads_;
};

/// One wing over one cycle at parameter values p: the wing's own share of the cycle-mean
/// wrench (no derivatives). Both wings' total at nominal is this for each side.
struct WingCycle {
  Termination termination = Termination::kNotRun;  ///< kConverged, or kInfeasible
  std::string message;  ///< why the linkage failed, if it did
  Wrench wrench = Wrench::Zero();  ///< this wing's cycle-mean wrench
  /// Primer load F_k(φ_i) (N) of the parameter asked for, if one was (EvaluateWingCycle).
  VectorX load;
};

/// The cycle-mean wrench of one wing (`side`) at parameters p (SI, size num_parameters),
/// num_samples >= 2 samples; with `load_parameter` >= 0 also that parameter's primer load
/// per sample. Allocates (a linkage workspace).
/// @throws primer::Error for a wrong size of p, num_samples < 2 or a parameter out of range.
WingCycle EvaluateWingCycle(const SensitivityModel& model, Side side,
                            const Eigen::Ref<const VectorX>& p, int num_samples,
                            int load_parameter = -1);

/// The wingtip path over one cycle in the linkage plane (m): column i = tip at sample i
/// (x outboard, y up), 2 × num_samples; false (path unset) if the linkage cannot close.
bool WingtipPath(const SensitivityModel& model, const Eigen::Ref<const VectorX>& p,
                 int num_samples, Eigen::Matrix2Xd* path);

/// The closure constraints of a design (file comment, "Closure margin").
struct ClosureMargins {
  /// min over dyads and samples of c; -inf if a non-dyad (Newton) group or the residual
  /// check failed; +inf for a mechanism without dyads that closes; -1 for a dyad with a
  /// zero-length or non-finite link.
  double margin = 0.0;
  int worst_dyad = -1;          ///< index into SensitivityModel::dyads()
  double worst_crank_rad = 0.0;  ///< the sample where it is reached
  std::vector<double> dyad_margin;  ///< per dyad, min over samples of c
  /// Per dyad, min over the samples where it closes of the solver's transmission angle
  /// (deg); asin(sqrt(c)) of the same sample; 0 if it never closes.
  std::vector<double> dyad_min_transmission_deg;
  int samples_failed = 0;  ///< samples at which the linkage could not close
  bool closes() const { return samples_failed == 0; }
};

/// The closure margins of parameters p over num_samples >= 2 crank samples (no derivatives).
/// Never throws for a geometry that cannot close. @throws primer::Error for a wrong size of p.
ClosureMargins EvaluateClosure(const SensitivityModel& model, const Eigen::Ref<const VectorX>& p,
                               int num_samples);

/// The requirement (file comment) and how it was obtained.
struct Requirement {
  double roll_moment_nm = 0.0;      ///< M_req
  double roll_inertia_kgm2 = 0.0;   ///< I_xx of the robot about the body CoM, cycle mean
  double roll_rate_radps = 0.0;     ///< ω0
  double frequency_hz = 0.0;        ///< f
  bool from_inertia = true;         ///< false: set by the study (requirement_nm)
  /// The formula with its numbers, in words.
  std::string formula;
};

/// One point of a site's large-signal curve.
struct LargeSignalPoint {
  double value = 0.0;     ///< parameter value (file unit)
  bool closes = false;    ///< the linkage closes over the cycle there
  Wrench wrench = Wrench::Zero();  ///< both wings' cycle-mean wrench (the other at nominal)
  double peak_force_n = 0.0;  ///< F̂ over that cycle
};

/// Everything screened for one site. Per-unit values are per file unit of the parameter
/// (mm or deg, `unit`). Sentinels: -1 (or NaN where a value may be undefined).
struct SiteSensitivity {
  PrimerSite site;
  std::string name;         ///< parameter name
  std::string unit;         ///< "mm" or "deg"
  double per_si = 1.0;      ///< file units per SI unit (1000 for mm, 180/π for deg)
  bool has_range = false;   ///< a primer range is given in the mechanism
  double value = 0.0;       ///< p0 (file unit)
  double range_min = 0.0, range_max = 0.0;  ///< large-signal range (file unit)
  bool changes_plant_geometry = false;
  SiteClass site_class = SiteClass::kNotAJoint;
  bool moves = false;       ///< gait RMS > 0
  bool is_angle = false;
  double gait_rms_rad_per_unit = -1.0;
  double tip_path_rms_mm_per_unit = -1.0;
  Wrench wrench_per_unit = Wrench::Zero();  ///< ∂W/∂p (N or N·m per unit)
  double load_rms = -1.0;   ///< N (N·m for an angle site), nominal cycle
  double authority_nm_per_unit = -1.0;  ///< A_k
  double stroke_needed = kNaN;          ///< s_k (file unit); inf if A_k = 0
  double stroke_available = -1.0;       ///< file unit
  double peak_force_n = -1.0;           ///< F̂_k
  double sampled_peak_force_n = -1.0;   ///< max |F| over the same samples
  double work_j = kNaN;                 ///< W_k; inf if A_k = 0
  double stiffness_needed_npmm = kNaN;  ///< N/mm (N·m/deg for an angle site)
  double hold_power_w = -1.0;           ///< actuator holding the load RMS
  double move_power_w = -1.0;           ///< actuator moving at v_max against F̂_k
  double correction_time_s = kNaN;      ///< s_k / v_max
  double linearity = kNaN;              ///< λ_k
  /// ΔM̄x at p0 + s_k and p0 - s_k (NaN for a state not reached or not evaluated).
  double moment_plus_nm = kNaN, moment_minus_nm = kNaN;
  bool closes_at_stroke = false;
  bool fits_stroke = false, fits_linear = false, fits_force = false;
  bool feasible = false;
  int rank = -1;        ///< by W_k among feasible length sites (1 = best); -1 unranked
  int rank_angle = -1;  ///< the same among angle sites
  std::string verdict;  ///< the site's verdict in words
  std::vector<LargeSignalPoint> large_signal;
  double large_signal_stroke = kNaN;  ///< file unit
  /// Per sample (size num_samples, if options.keep_series): ∂θ5/∂p, ∂θ6/∂p (rad per unit),
  /// primer load F_k (N), ∂(roll moment)(φ)/∂p (N·m per unit, before the mean).
  VectorX d_shoulder, d_distal, load, d_roll;
  /// Wingtip paths (m, linkage plane) at range_min, p0, range_max (keep_series); empty where
  /// the linkage cannot close.
  Eigen::Matrix2Xd tip_path[3];

  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
};

/// The linkage at one crank angle with every site as an arrow along +p, for the report.
struct LinkageDrawing {
  double crank_rad = 0.0;  ///< the crank angle drawn (the reference start angle)
  /// One polyline per moving link through its joint points (m, linkage plane), and the ground
  /// points.
  std::vector<std::vector<Vector2d>> links;
  std::vector<std::string> link_names;  ///< per entry of links
  std::vector<Vector2d> ground;
  /// Per site (index into SensitivityResult::sites) whose parameter moves a point: where the
  /// arrow starts (that point) and the point's motion per file unit of +p in the link's own
  /// frame rotated to the plane (m per unit).
  struct Arrow {
    int site = -1;                          ///< index into SensitivityResult::sites
    Vector2d base = Vector2d::Zero();       ///< the point it moves (m)
    Vector2d direction = Vector2d::Zero();  ///< its motion per file unit of +p (m per unit)
  };
  std::vector<Arrow> arrows;  ///< one per site whose parameter moves a joint point
};

/// The results: per-cycle nominal quantities and one entry per site, in the order given.
struct SensitivityResult {
  VectorX crank_angle;  ///< φ_i (rad), size N
  /// Nominal θ5, θ6 (rad) and Q5, Q6 (N·m) per sample of each wing [0 left, 1 right]
  /// (Q of a side not screened stays empty).
  VectorX shoulder, distal;
  MatrixX joint_load[2];  ///< N × 2
  Wrench nominal_wrench = Wrench::Zero();  ///< both wings, nominal
  Requirement requirement;
  ClosureMargins closure;
  LinkageDrawing drawing;  ///< if keep_series
  std::vector<SiteSensitivity> sites;
};

/// What the screening did (STYLE §3).
struct SensitivitySummary {
  /// kConverged; kInfeasible if the nominal linkage cannot close over the cycle.
  Termination termination = Termination::kNotRun;
  std::string message;
  int num_samples = -1;
  int num_sites = -1;
  int num_feasible = -1;
  double gait_time_s = -1.0;       ///< linkage solves with derivatives
  double aero_time_s = -1.0;       ///< wrench, loads, chain rule
  double at_stroke_time_s = -1.0;  ///< re-solved cycles at p0 ± s_k and the large signal
  double total_time_s = -1.0;

  bool IsUsable() const { return termination == Termination::kConverged; }
  std::string BriefReport() const;
  std::string FullReport() const;
};

/// Screens `sites` (each parameter and side) at the reference condition with the mechanism's
/// nominal parameters; fills `result` (ranks over the screened sites, ties broken by name
/// then side). Allocates.
/// @throws primer::Error for invalid options (IsValid text) or a site index out of range.
SensitivitySummary ScreenSites(const SensitivityModel& model, const std::vector<PrimerSite>& sites,
                               const SensitivityOptions& options, SensitivityResult* result);

/// The same at parameters p (SI, size num_parameters) instead of the nominal ones; the
/// linkage keeps the assembly branches it chose at its nominal parameters.
SensitivitySummary ScreenSitesAt(const SensitivityModel& model, const Eigen::Ref<const VectorX>& p,
                                 const std::vector<PrimerSite>& sites,
                                 const SensitivityOptions& options, SensitivityResult* result);

/// Orders sites by the ranking rule (file comment) and writes rank and rank_angle; exposed so
/// the rule can be tested on constructed figures.
void RankSites(std::vector<SiteSensitivity>* sites);

/// The optimizer's figures of one design: constraint values and per-site objectives.
struct DesignFigures {
  SensitivitySummary summary;  ///< kInfeasible (no site figures) if the linkage cannot close
  ClosureMargins closure;      ///< always filled
  Requirement requirement;
  std::vector<SiteSensitivity> sites;  ///< empty unless the linkage closes
};

/// The optimizer's entry point: screens `sites` at parameters p. Never throws for a geometry
/// that cannot close: the closure margins are then negative and the summary kInfeasible.
/// @throws primer::Error only for invalid options, a wrong size of p or a site out of range.
DesignFigures ScreenDesign(const SensitivityModel& model, const Eigen::Ref<const VectorX>& p,
                           const std::vector<PrimerSite>& sites, const SensitivityOptions& options);

}  // namespace primer::sensitivity
