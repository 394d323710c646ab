#pragma once

/// @file
/// Trim and Floquet stability of the flapping plant (DESIGN.md "Trim", issue 8 item 3).
///
/// Flapping flight has no fixed point; it has periodic orbits. The crank is regulated to the
/// rate 2π f (plant_dynamics.h), so a plant started at φ̇ = 2π f flaps with the period T = 1/f
/// exactly, and a **trim** is an initial state at crank phase φ0 that repeats one period later,
/// position aside:
///   P(x0) = x0 in every state but the position,   P = the RK4 map over T (simulate.h, the same
///   steps `primer simulate` takes: T/dt of them, dt = PlantOptions::time_step_s).
/// The flight-path angle is free: the robot may climb or descend (its position drifts by
/// Δp over a period; mean velocity Δp/T).
///
/// ## Trim unknowns (longitudinal, left/right symmetric)
/// z = (v_x, v_z, pitch, q, g_1 left (N/2), g_2 left (N/2)), size 4 + N (20 for the Aerobat):
/// world-frame forward and vertical velocity (m/s), pitch (rad, nose-up positive as in
/// InitialConditions), pitch rate q = ω_B,y (rad/s, body y; nose-up pitching is q < 0), and the
/// Wagner lag states g_1, g_2 of the left wing's lifting-line stations (m²/s, unsteady_lift.h
/// Eq. 5). The right wing's stations (j + N/2) mirror the left's. Fixed at the section:
/// φ = φ0 (the plant file's crank_deg), φ̇ = 2π f (a crank-rate error decays as e^(-k T),
/// e^(-40) at 10 Hz), primers at nominal with nominal commands, roll = yaw = 0, lateral
/// velocity and roll/yaw rates 0 (a symmetric start stays symmetric). The aero mode-amplitude
/// state is not an unknown: G̃ = P (A1 g_1 + A2 g_2) (Eq. 7), the linear invariant every
/// trajectory keeps exactly; counting G̃ as well would add N multipliers equal to 1 and make
/// the shooting Jacobian singular.
/// Residual r(z) = z(T) - z(0) (20 rows). With `speed_mps` fixed, (v_x, v_z) = V (cos γ, sin γ)
/// and the unknown is γ instead: 19 unknowns for 20 residuals, a least-squares problem whose
/// minimum is zero only if an orbit exists at that speed (the summary says when it does not).
///
/// ## Solver and derivatives
/// Ceres (Levenberg-Marquardt, dense QR) on r(z). The Jacobian ∂r/∂z = ∂z(T)/∂z(0) - I is
/// exact forward-mode differentiation of the RK4 map: the same steps evaluated on ceres::Jet
/// states (EvaluateDynamics<Jet>, quaternion normalization included), kTangentChunk tangent
/// directions per pass. No finite differences of the period map are used in the solve; the
/// tests compare this derivative against central differences of the period map.
///
/// ## Floquet multipliers
/// The monodromy matrix Φ = ∂P/∂x at the trim on the full reduced state (ReducedCoordinates):
/// attitude perturbed on the manifold (3 rotation coordinates, not 4 quaternion components),
/// position removed, aero states on the invariant (g_1, g_2 only). Longitudinal and lateral
/// modes both. Its eigenvalues μ are the Floquet multipliers: |μ| > 1 grows by |μ| per cycle
/// (doubling in ln 2 / ln|μ| cycles), |μ| < 1 decays. Expected neutral multipliers (= 1): the
/// crank phase (a time shift along the orbit) and the heading (yaw symmetry).
///
/// Units: SI; angles in rad unless a name says _deg.

#include <complex>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "common/eigen_types.h"
#include "common/fields.h"
#include "common/termination.h"
#include "plant/plant_model.h"

namespace primer::plant {

/// Tangent directions propagated per Jet pass (the Jet's compile-time dimension).
inline constexpr int kTangentChunk = 20;

// ---------------------------------------------------------------------------------------------
// Generic shooting.

/// A square or over-determined shooting problem: residual r(z) (size m) of unknowns z
/// (size n <= m), with its Jacobian.
class ShootingProblem {
 public:
  virtual ~ShootingProblem() = default;
  virtual int num_unknowns() const = 0;
  virtual int num_residuals() const = 0;
  /// Writes r(z) (size m) and, if `jacobian` is not null, ∂r/∂z (m × n). Returns false (and
  /// a reason in `why`) if the flow could not be computed (diverged, linkage did not close).
  virtual bool Evaluate(const VectorX& z, VectorX* residual, MatrixX* jacobian,
                        std::string* why) const = 0;
};

/// Options of SolveShooting.
struct ShootingOptions {
  /// Converged when max_i |r_i| <= this (units of the residual). 1e-10 leaves margin under
  /// the 1e-8 the trim promises; round-off of one period is ~1e-13.
  double residual_tolerance = 1e-10;
  /// Levenberg-Marquardt iterations, >= 1. Newton from a fair guess needs 5-10.
  int max_iterations = 50;
  /// Ceres's initial trust-region radius (> 0): Levenberg-Marquardt damps the Gauss-Newton
  /// step by diag(JᵀJ)/radius. 1e4 (Ceres's default) is safe from a far guess; near the orbit
  /// a large radius (1e10) takes full Newton steps and converges quadratically.
  double initial_trust_region_radius = 1e4;
  /// True if usable; else false and "ShootingOptions: field '<field>': <problem>".
  bool IsValid(std::string* why) const;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("residual_tolerance", &residual_tolerance).Positive()
                 .Doc("converged when max |r| is at most this"));
    a->Visit(Field("max_iterations", &max_iterations).AtLeast(1)
                 .Doc("Levenberg-Marquardt iterations"));
    a->Visit(Field("initial_trust_region_radius", &initial_trust_region_radius).Positive());
  }
};

/// What SolveShooting did.
struct ShootingSummary {
  /// kConverged (max |r| <= tolerance), kNoProgress (a local minimum with max |r| above it:
  /// no orbit there), kIterationLimit, kNumericalFailure (the flow failed at the start).
  Termination termination = Termination::kNotRun;
  std::string message;
  int iterations = -1;            ///< Ceres iterations
  int residual_evaluations = -1;  ///< period maps evaluated (with or without Jacobian)
  int jacobian_evaluations = -1;
  double initial_max_residual = -1.0;
  double final_max_residual = -1.0;  ///< max_i |r_i(z)| at the solution
  std::string backend_status;        ///< Ceres's termination type and message
  double wall_time_s = -1.0;
};

/// Minimizes ½ |r(z)|² from the guess z (size n, updated in place).
/// @throws primer::Error for invalid options or a guess of the wrong size.
ShootingSummary SolveShooting(const ShootingProblem& problem, const ShootingOptions& options,
                              VectorX* z);

// ---------------------------------------------------------------------------------------------
// The plant's reduced state.

/// Coordinates of a perturbation of the plant's state with position removed, attitude on the
/// manifold and aero states on their invariant (file comment). Size nr = 11 + 2 ns + 2N
/// (49 for the Aerobat):
///   [0, 3) δθ: rotation (rad), body frame: q = q_ref ⊗ normalize(1, δθ/2)
///   [3, 6) δv_W (m/s), [6, 9) δω_B (rad/s), 9 δφ (rad), 10 δφ̇ (rad/s),
///   [11, 11 + 2ns) δp primer lengths (m), left sites then right,
///   then δg_1 (N), δg_2 (N) (m²/s), and δG̃ = P (A1 δg_1 + A2 δg_2).
class ReducedCoordinates {
 public:
  explicit ReducedCoordinates(const PlantModel& model);
  int size() const { return size_; }
  int primers() const { return 11; }
  int aero() const { return 11 + 2 * num_sites_; }
  /// The state x_ref ⊕ δ (size nx); x_ref's position is kept.
  VectorX Retract(const VectorX& x_ref, const VectorX& delta) const;
  /// The δ with Retract(x_ref, δ) = x in every state but the position and G̃.
  VectorX Local(const VectorX& x_ref, const VectorX& x) const;
  /// Human names of the coordinates ("pitch angle", "forward velocity", "g1 left 3", ...).
  const std::vector<std::string>& names() const { return names_; }

 private:
  const PlantModel* model_;
  int num_sites_ = 0, num_stations_ = 0, size_ = 0;
  std::vector<std::string> names_;
};

// ---------------------------------------------------------------------------------------------
// Trim and Floquet of the plant.

/// Iterations of the final (plant-step) solve when no coarse solve converged: enough to
/// report the least residual at the plant's step near the best coarse point, without paying
/// a full solve for an orbit that is not there.
inline constexpr int kFineIterationsAfterCoarseFailure = 3;

/// Options of Trim.
struct TrimOptions {
  /// Fixed flight speed |v| (m/s), > 0; NaN (default): speed free.
  double speed_mps = std::numeric_limits<double>::quiet_NaN();
  /// One initial guess at the section: speed (m/s, > 0; ignored when speed_mps is fixed),
  /// flight-path angle (deg, climb positive, in (-90, 90)) and pitch (deg, in (-90, 90)); the
  /// Wagner lag states start at 0.
  struct Guess {
    double speed_mps = 4.8;
    double flight_path_deg = -54.0;
    double pitch_deg = -26.0;

    template <typename Archive>
    void Serialize(Archive* a) {
      a->Visit(Field("speed_mps", &speed_mps).Positive().Unit("m/s"));
      a->Visit(Field("flight_path_deg", &flight_path_deg).Above(-90.0).Below(90.0)
                   .Unit("deg").Doc("climb positive"));
      a->Visit(Field("pitch_deg", &pitch_deg).Above(-90.0).Below(90.0).Unit("deg"));
    }
  };
  /// Guesses tried in turn until a coarse solve converges (at least one). The first is near
  /// the Aerobat's orbit with the bounded demand (4.8 m/s, -54°, pitch -26° at crank -90°); the
  /// others cover shallower, steeper and faster glides for other plants.
  std::vector<Guess> guesses = {{4.8, -54.0, -26.0}, {4.0, -40.0, -10.0}, {3.0, -65.0, -35.0},
                                {6.0, -45.0, -20.0}};
  /// Shooting settings (of the final solve, at PlantOptions::time_step_s).
  ShootingOptions shooting;
  /// A first solve at this coarser RK4 step (s) brings the guess near the orbit at a fraction
  /// of the cost (Jets through 1/f / step steps); the final solve then polishes it at the
  /// plant's step in 2-3 iterations. 0 or a value <= the plant's step: no coarse solve. The
  /// step used is the one nearest this that divides the period into whole steps. 4e-4 (250 steps at 10 Hz): RK4 stays accurate
  /// (orbit within ~1e-3 of the fine one) and stable (k dt = 0.16).
  double coarse_time_step_s = 4e-4;
  /// Converged tolerance of the coarse solve (max |r|).
  double coarse_residual_tolerance = 1e-6;
  /// Iteration limit of each coarse solve (>= 1; also at most shooting.max_iterations): a
  /// guess that has not converged by then is dropped for the next.
  int coarse_max_iterations = 30;
  /// Also compute the monodromy and its multipliers.
  bool floquet = true;
  /// True if usable; else false and "TrimOptions: field '<field>': <problem>".
  bool IsValid(std::string* why) const;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("speed_mps", &speed_mps).Positive().AllowNan().Unit("m/s")
                 .Doc("fixed flight speed; null: free"));
    a->Visit(Field("guesses", &guesses).Doc("initial guesses, tried in turn (at least one)"));
    a->Visit(Field("shooting", &shooting));
    a->Visit(Field("coarse_time_step_s", &coarse_time_step_s).InRange(0.0, 1e-2).Unit("s")
                 .Doc("RK4 step of the first, coarse solve; 0: none"));
    a->Visit(Field("coarse_residual_tolerance", &coarse_residual_tolerance).Positive());
    a->Visit(Field("coarse_max_iterations", &coarse_max_iterations).AtLeast(1));
    a->Visit(Field("floquet", &floquet).Doc("also compute the Floquet multipliers"));
  }
};

/// One Floquet mode.
struct FloquetMode {
  std::complex<double> multiplier;  ///< μ (per cycle)
  double magnitude = 0.0;           ///< |μ|
  /// ln 2 / ln|μ|: cycles to double (|μ| > 1) or, negative, to halve (|μ| < 1); inf if
  /// |μ| = 1 to 1e-6.
  double cycles_to_double = 0.0;
  bool longitudinal = true;  ///< the eigenvector's energy is mostly in the symmetric states
  /// "unstable" (|μ| > 1 + 1e-6), "neutral", or "stable".
  std::string stability;
  /// E.g. "pitch divergence" or "roll rate / yaw rate oscillation".
  std::string name;
  /// The dominant state groups and their participation factors (0..1, AnalyzeFloquet),
  /// largest first, until 80 % is covered (at most 4).
  std::vector<std::pair<std::string, double>> dominant;
  /// The right eigenvector (size n, unit 2-norm, in the monodromy's coordinates).
  Eigen::VectorXcd eigenvector;
  /// "pitch divergence, |μ| = 3.1 per cycle, doubling in 0.6 cycles".
  std::string Describe() const;
};

/// What Trim found. Fields start at sentinels.
struct TrimSummary {
  Termination termination = Termination::kNotRun;
  std::string message;
  /// The coarse solve (TrimOptions::coarse_time_step_s; termination kNotRun if none) and the
  /// final one.
  ShootingSummary coarse_shooting;
  double coarse_time_step_s = -1.0;
  /// Guesses tried (TrimOptions::guesses) and the index of the one the orbit came from.
  int guesses_tried = 0;
  int guess_used = -1;
  ShootingSummary shooting;
  bool speed_fixed = false;
  double speed_requested_mps = -1.0;
  /// The trimmed state at the section (size nx; position = the plant file's).
  VectorX initial_state;
  /// max over the reduced state (ReducedCoordinates) of |x(T) ⊖ x(0)| (m/s, rad, rad/s,
  /// m, m²/s mixed; every component should be ~0).
  double orbit_residual = -1.0;
  /// Initial velocity at the section (world x forward, z up; m/s), pitch (deg), pitch rate q
  /// (rad/s, body y).
  double forward_velocity_mps = 0.0, vertical_velocity_mps = 0.0, pitch_deg = 0.0,
         pitch_rate_radps = 0.0;
  /// Cycle means from the position drift Δp over one period: speed |Δp|/T, flight-path angle
  /// atan2(Δz, Δx) (deg, climb positive), descent rate -Δz/T (m/s).
  double mean_speed_mps = -1.0, flight_path_deg = 0.0, descent_rate_mps = 0.0;
  /// Cycle-mean pitch (deg) and half the peak-to-peak pitch over the cycle (deg).
  double mean_pitch_deg = 0.0, pitch_oscillation_deg = 0.0;
  /// Cycle-mean aerodynamic force in the world frame and body frame (N) and moment about the
  /// body CoM in the body frame (N·m); lift/weight = world-vertical force / m g.
  Vector3d mean_aero_force_W_n = Vector3d::Zero();
  Vector3d mean_aero_force_B_n = Vector3d::Zero();
  Vector3d mean_aero_moment_B_nm = Vector3d::Zero();
  double mean_lift_over_weight = -1.0;
  /// Mean motor torque (N·m) and mechanical power τ_m φ̇ (W).
  double mean_motor_torque_nm = 0.0, mean_motor_power_w = 0.0;
  /// The monodromy (nr × nr, ReducedCoordinates) and its modes, largest |μ| first.
  MatrixX monodromy;
  std::vector<FloquetMode> modes;
  double trim_time_s = -1.0, floquet_time_s = -1.0;

  std::string BriefReport() const;
  /// The orbit, forces and every mode in words.
  std::string FullReport() const;
  /// termination == kConverged and orbit_residual <= 1e-8.
  bool IsUsable() const;
};

/// Finds the trim (file comment) from the plant's own initial crank phase.
/// @throws primer::Error for invalid options.
TrimSummary Trim(const PlantModel& model, const PlantOptions& options,
                 const TrimOptions& trim_options);

/// The RK4 period map: x (size nx) advanced over T = 1/f with nominal primer commands, the
/// steps of Step() (simulate.h). Returns kConverged or the failure.
Termination PeriodMap(const PlantModel& model, const PlantOptions& options, VectorX* x);

/// Monodromy on ReducedCoordinates at x0 (need not be periodic: columns are
/// Local(P(x0), P(x0 ⊕ δ))), by Jets. Returns an empty matrix if the flow failed.
MatrixX Monodromy(const PlantModel& model, const PlantOptions& options, const VectorX& x0);

/// The same by central differences of the period map with step h in every reduced coordinate.
MatrixX MonodromyByDifferences(const PlantModel& model, const PlantOptions& options,
                               const VectorX& x0, double step);

/// Multipliers (largest |μ| first) of a monodromy (n × n) with their modes named from `names`
/// (size n; coordinates of equal name are one group, e.g. every wake state of one wing) by
/// participation factors p_i = |l_i r_i| / Σ_j |l_j r_j| (r the right, l the left
/// eigenvector, l·r = 1): unit-free, so a state in m/s and one in m²/s compare fairly, and a
/// one-way coupled state (a primer driving the wake) names its own mode. `mirror` (n × n, or
/// empty: every mode longitudinal) maps a perturbation to its left/right mirror image; when
/// the monodromy commutes with it (a symmetric orbit, to 1e-9), the symmetric (longitudinal)
/// and antisymmetric (lateral) blocks are decomposed apart, so every mode is one or the other
/// even where a multiplier repeats across them.
std::vector<FloquetMode> AnalyzeFloquet(const MatrixX& monodromy,
                                        const std::vector<std::string>& names,
                                        const MatrixX& mirror);

/// The mirror map of ReducedCoordinates (roll, yaw, lateral velocity, roll and yaw rates
/// negated; left and right primers and wake stations swapped), nr × nr.
MatrixX ReducedMirror(const PlantModel& model);

/// A plant file (YAML text) equal to the one `path_or_builtin` names but with the trimmed
/// initial condition (velocity, pitch, pitch rate, crank, aero state) of `trim`; a relative
/// mechanism path is made absolute so the file can live anywhere.
/// @throws primer::Error if the source cannot be read.
std::string TrimmedPlantFile(std::string_view path_or_builtin, const PlantModel& model,
                             const TrimSummary& trim);

}  // namespace primer::plant
