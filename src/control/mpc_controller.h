#pragma once

/// @file
/// The collocation MPC of issue 11 (the seed paper's controller, arXiv 2207.12353 §IV): every
/// update (5 ms) it solves, from the measured state, the Hermite–Simpson transcription
/// (hermite_simpson.h) of the plant over a short horizon (5 nodes, 5 ms apart) with the cost of
/// the seed's Eq. 2 about a reference attitude (mpc_problem.h), and sends the first node's
/// primer commands to the actuators.
///
/// ## The problem of one update
/// - Decisions: node states (the predictor's: by default the 53 of predictor_states = kReduced,
///   the plant's 69 without the aerodynamic mode amplitudes the lifting line's linear invariant
///   fixes, or all 69 with kFull; primers in mm) and node controls (every primer
///   command of both wings, mm: the differential and the symmetric modes; or, with
///   primer_modes = kDifferential, the left-minus-right amplitudes only, mpc_problem.h).
/// - x_0 = the measured state (all components; the crank, primer and aerodynamic states are
///   measured, not estimated).
/// - Controls within the primer stroke ranges, and |u_k - p_k| ≤ actuator_margin · τ ṗ_max at
///   every node: the actuator ṗ = (u - p)/τ then stays below its rate limit, in its linear
///   range, where the linearization the SQP steps on is exact (beyond it ∂ṗ/∂u = 0 and a step
///   sees no authority).
/// - Cost: Σ_nodes ½(c1‖R_refᵀR - I‖²_F + c2‖ω - ω_ref‖² + c_u‖u - u_nom‖² + c_v‖u - p‖²)
///   (kNodes quadrature; the first two terms are the seed's Eq. 2). Defaults [choice]: c1 = 1,
///   c2 = 1e-3 s² (a 1 rad/s rate error costs as much as a 1.3° attitude error), c_u = 1e-6
///   per mm² (a regularizer), c_v = 1e-3 per mm² (the primer rates, against chatter; MpcCost).
/// - R_ref, ω_ref: the base reference — level, pitch and yaw those of the first measured
///   state (on the roll gimbal they are held anyway), at rest; or, after SetReference, a
///   reference along time (in free flight the undisturbed orbit, whose pitch oscillates within
///   each cycle) — banked by roll_target_deg about the base's mean nose direction, the bank
///   shaped from the first update with roll_target_time_constant_s and its rate added to ω_ref,
///   turning at roll_target_turn_rate_radps (bank_reference.h) and, in free flight, its heading
///   corrected every update by the measured sideslip (turn_sideslip_time_constant_s). Without a
///   roll target the reference is the base itself (MakeMpcReference).
///
/// ## Warm start
/// The previous solution shifted by one node (HermiteSimpsonTranscription::ShiftByOneNode),
/// then the states re-integrated from the measured state under the shifted controls (RK4,
/// rollout_substeps per interval, controls linear between nodes as in the transcription), so
/// the defects start at the RK4-vs-collocation difference, not at the model mismatch. The first
/// update starts from the controls equal to the measured primer lengths (actuators at rest).
///
/// ## Modes
/// - kRealTime: real_time_iterations full SQP steps per update (the real-time iteration of
///   Diehl et al.; the solution improves across updates); its status is kIterationLimit by
///   design; a failure is an update that took no step (an infeasible or failed QP, a
///   non-finite step).
/// In both modes the SQP's QPs may stop short of their complementarity tolerance with the
/// residuals ≤ 1e-9 (SqpOptions::accept_inexact_qp; counted in MpcLog::InexactQpSteps).
/// - kConverge: SQP with the ℓ1-merit line search to constraint_tolerance (or IPOPT / Ceres to
///   theirs); a solve that does not converge is a failure.
/// On a failure the previous command is held and the next update restarts from a rollout.

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/eigen_types.h"
#include "control/hermite_simpson.h"
#include "control/mpc_problem.h"
#include "control/solve_summary.h"
#include "plant/plant_model.h"
#include "plant/simulate.h"

namespace primer::control {

/// Which backend solves each update.
enum class MpcSolver { kSqp, kIpopt, kCeres };
/// "sqp" / "ipopt" / "ceres".
std::string_view ToString(MpcSolver solver);
/// @throws primer::Error naming the text and the valid values.
MpcSolver MpcSolverFromString(std::string_view text);

/// How far each update solves.
enum class MpcMode { kRealTime, kConverge };
/// "real_time" / "converge".
std::string_view ToString(MpcMode mode);
/// @throws primer::Error naming the text and the valid values.
MpcMode MpcModeFromString(std::string_view text);

/// Options of the MPC (STYLE §3).
struct MpcOptions {
  /// Horizon nodes N (>= 2); the horizon is (N - 1) node_spacing_s. The seed's: 5.
  int horizon_nodes = 5;
  /// Node spacing h (s, > 0); 5 ms, the seed's update period.
  double node_spacing_s = 5e-3;
  MpcSolver solver = MpcSolver::kSqp;
  MpcMode mode = MpcMode::kRealTime;
  /// SQP steps per update in kRealTime (>= 1).
  int real_time_iterations = 1;
  /// Iteration limit per update in kConverge (>= 1; SQP steps, IPOPT iterations, AL rounds).
  int max_iterations = 50;
  /// Wall-time limit per update (s, > 0).
  double max_solve_time_s = 1.0;
  /// Defect tolerance in kConverge (> 0; state units, primers in mm).
  double constraint_tolerance = 1e-8;
  /// The cost weights (mpc_problem.h).
  MpcCost cost;
  /// Commanded bank (deg, |.| <= 60): the roll of the reference attitude.
  double roll_target_deg = 0.0;
  /// Time constant T of the bank command's shaping (s, >= 0; bank_reference.h): the reference
  /// bank follows the critically damped second-order response to roll_target_deg from the
  /// first update, with the matching rate in ω_ref; 0 is a step. [choice] 0.05 s (half a
  /// gait cycle; within 2 % of the target after 0.29 s): measured in free flight from the trim
  /// with the coordinated turn, after a 10° step the roll is up to 11.9° from its reference
  /// (6.3° in the first cycle's mean), after the shaped command 1.2° (0.6°).
  double roll_target_time_constant_s = 0.05;
  /// Turn rate of the reference at the full bank (rad/s about the world vertical, positive
  /// nose-left, |.| <= 10; bank_reference.h "Turning"): the reference heading turns at this
  /// rate times φ_ref/φ_t. 0: the heading held (a sideslip in free flight). `primer simulate
  /// --roll-target-turn coordinated` sets the coordinated turn rate of the trimmed orbit.
  double roll_target_turn_rate_radps = 0.0;
  /// Sideslip feedback of a turn (s, >= 0; 0 off; only with a turn rate and a reference along
  /// time): the reference heading also turns at β/τ_β, β = v_B,y / V_h the measured sideslip
  /// (body-y velocity over the horizontal speed; the body's pitch oscillation about its y axis
  /// leaves it unchanged), integrated from update to update, so the nose follows the flight
  /// path where the feedforward turn rate alone lets a sideslip build up. [choice] 0.1 s (one
  /// gait cycle).
  double turn_sideslip_time_constant_s = 0.1;
  /// Fraction of the actuator's linear range τ ṗ_max the commands may lead the primer lengths
  /// by, in (0, 1]; the primer rates are then at most actuator_margin · ṗ_max. [choice] 0.1
  /// (10 mm/s on the Aerobat): the joint accelerations hold a term quadratic in ṗ (the primer
  /// curvature h_pp[ṗ, ṗ], plant_model.h) that the linearization at ṗ ≈ 0 does not see; on the
  /// roll gimbal after a 6 rad/s kick the converging SQP took 4 steps to 1e-13 at 0.1 and
  /// cycled without converging at 0.3, and the closed loop (real-time iterations) settled the
  /// bank within one gait cycle at 0.1.
  double actuator_margin = 0.1;
  /// RK4 steps per interval of the warm-start rollout (>= 1).
  int rollout_substeps = 5;
  /// The primer modes the controls span (mpc_problem.h, "Primer modes"): kAll (every primer
  /// command of both wings, the seed's decision vector) or kDifferential (left minus right
  /// only, the symmetric mode held at nominal: the seed's planar-primer roll control, without
  /// the symmetric mode's pitch authority).
  MpcPrimerModes primer_modes = MpcPrimerModes::kAll;
  /// The predictor's state vector (mpc_problem.h, "State vector"): kFull (the plant's 69
  /// states) or kReduced (53: without the 16 aerodynamic mode amplitudes G̃, which the lifting
  /// line's linear invariant determines). [choice] kReduced: exact on the invariant, which every
  /// state the plant reaches from rest, a steady or a trimmed aerodynamic state satisfies (the
  /// same closed loop to round-off, tests/control/mpc_controller_test.cc), and the dense
  /// condensing and defect products scale as nx³ and nx²: one real-time update costs ~40 %
  /// fewer instructions (benchmarks/track mpc_realtime against mpc_realtime_reduced). kFull
  /// for a measured state off the invariant (an aerodynamic state from elsewhere).
  PredictorStates predictor_states = PredictorStates::kReduced;

  /// True if usable; else false and "MpcOptions: field '<name>': <problem>" (CheckFields).
  bool IsValid(std::string* why) const;
  /// Field by field.
  bool operator==(const MpcOptions&) const = default;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("horizon_nodes", &horizon_nodes).AtLeast(2)
                 .Doc("horizon nodes N; the horizon is (N - 1) node_spacing_s"));
    a->Visit(Field("node_spacing_s", &node_spacing_s).Positive().Unit("s")
                 .Doc("node spacing h (the update period)"));
    a->Visit(Field("solver", &solver)
                 .Enum({{"sqp", MpcSolver::kSqp}, {"ipopt", MpcSolver::kIpopt},
                        {"ceres", MpcSolver::kCeres}})
                 .Doc("backend of every update"));
    a->Visit(Field("mode", &mode)
                 .Enum({{"real_time", MpcMode::kRealTime}, {"converge", MpcMode::kConverge}})
                 .Doc("real_time: real_time_iterations SQP steps per update; converge: to "
                      "constraint_tolerance"));
    a->Visit(Field("real_time_iterations", &real_time_iterations).AtLeast(1)
                 .Doc("SQP steps per update in real_time mode"));
    a->Visit(Field("max_iterations", &max_iterations).AtLeast(1)
                 .Doc("iteration limit per update in converge mode"));
    a->Visit(Field("max_solve_time_s", &max_solve_time_s).Positive().Unit("s")
                 .Doc("wall-time limit per update"));
    a->Visit(Field("constraint_tolerance", &constraint_tolerance).Positive()
                 .Doc("defect tolerance in converge mode (state units, primers in mm)"));
    a->Visit(Field("cost", &cost).Doc("the cost weights"));
    a->Visit(Field("roll_target_deg", &roll_target_deg).InRange(-60.0, 60.0).Unit("deg")
                 .Doc("commanded bank: the roll of the reference attitude"));
    a->Visit(Field("roll_target_time_constant_s", &roll_target_time_constant_s).NonNegative()
                 .Unit("s")
                 .Doc("time constant of the bank command's critically damped second-order "
                      "shaping (0: a step)"));
    a->Visit(Field("roll_target_turn_rate_radps", &roll_target_turn_rate_radps)
                 .InRange(-10.0, 10.0).Unit("rad/s")
                 .Doc("turn rate of the reference heading at the full bank (0: heading held)"));
    a->Visit(Field("turn_sideslip_time_constant_s", &turn_sideslip_time_constant_s)
                 .NonNegative().Unit("s")
                 .Doc("time constant of the turn's sideslip feedback on the reference heading "
                      "(0: off)"));
    a->Visit(Field("actuator_margin", &actuator_margin).Above(0.0).AtMost(1.0)
                 .Doc("fraction of the actuator's linear range the commands may lead the "
                      "primer lengths by"));
    a->Visit(Field("rollout_substeps", &rollout_substeps).AtLeast(1)
                 .Doc("RK4 steps per interval of the warm-start rollout"));
    a->Visit(Field("primer_modes", &primer_modes)
                 .Enum({{"all", MpcPrimerModes::kAll},
                        {"differential", MpcPrimerModes::kDifferential}})
                 .Doc("all: every primer command of both wings (symmetric and differential "
                      "modes); differential: left minus right only, the symmetric mode at "
                      "nominal"));
    a->Visit(Field("predictor_states", &predictor_states)
                 .Enum({{"full", PredictorStates::kFull}, {"reduced", PredictorStates::kReduced}})
                 .Doc("full: the plant's states; reduced: without the aerodynamic mode "
                      "amplitudes the lifting line's linear invariant determines (exact on "
                      "the invariant)"));
  }
};

/// One update's record.
struct MpcSolveRecord {
  double time_s = 0.0;
  SolveSummary summary;  ///< without its iteration log
  bool failed = false;   ///< see the file comment (Modes)
  VectorX command_m;     ///< the commands sent (m, size nu)
  VectorX primer_m;      ///< the measured primer lengths at the update (m, size nu)
};

/// The solves of a run, and their statistics.
struct MpcLog {
  std::vector<MpcSolveRecord> solves;

  /// The q-quantile (0..1, nearest rank) of the solve times (s); -1 if there are none.
  double SolveTimeQuantile(double q) const;
  /// Largest max_defect over the solves (-1 if none).
  double MaxDefect() const;
  /// Solves that failed.
  int Failures() const;
  /// Mean SQP/IPOPT iterations (or AL rounds) per solve (-1 if none).
  double MeanIterations() const;
  /// SQP steps taken from an inexact QP (SqpOptions::accept_inexact_qp), summed.
  int InexactQpSteps() const;
};

/// The MPC: one instance per run (it keeps the warm start). Not thread-safe. Holds a reference
/// to `model`, which must outlive it.
class MpcController {
 public:
  /// @throws primer::Error for invalid options, or a backend missing from the build (IPOPT).
  MpcController(const plant::PlantModel& model, const plant::PlantOptions& plant_options,
                const MpcOptions& options);
  ~MpcController();

  /// Solves the update at time t (s) from the measured plant state x (size nx) and writes the
  /// primer commands (m, size nu). Appends the update's record to `log` if non-null.
  void Update(double time_s, const Eigen::Ref<const VectorX>& x, Eigen::Ref<VectorX> u,
              MpcLog* log);

  /// Makes the cost track R_ref(t) and ω_ref(t) (e.g. an undisturbed run's attitude and rates),
  /// banked by the roll target (file comment), instead of the constant base of the file
  /// comment. @throws primer::Error if empty or called after the first update.
  void SetReference(MpcProblem::Reference reference);

  /// The first half of Update: the reference (first call), the warm start (or the restart
  /// guess) and the rollout from x; returns the start point of the solve (scaled decision
  /// vector of transcription()). Update calls it; tests and benchmarks call it to hand the
  /// identical problem to each backend.
  const VectorX& Prepare(double time_s, const Eigen::Ref<const VectorX>& x);
  /// The transcription of the current update (its x_initial is the last prepared state).
  HermiteSimpsonTranscription* transcription();
  /// The prediction problem (scaling, reference).
  MpcProblem* problem();

  /// The last solution (scaled decision vector), for tests.
  const VectorX& solution() const { return z_; }
  const SolveSummary& last_summary() const { return last_summary_; }
  const MpcOptions& options() const { return options_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  MpcOptions options_;
  VectorX z_;
  SolveSummary last_summary_;
};

/// A plant::Controller running an MpcController (shared by the copies of the std::function).
/// `log` (may be null) receives every update's record and must outlive the controller.
/// `reference` (may be empty: the constant reference) as MpcController::SetReference.
/// @throws primer::Error as MpcController.
/// A reference along time that follows a recorded flight (in free flight: the undisturbed
/// orbit), linear between its samples (quaternions normalized), held at its ends. The
/// trajectory is shared, so the reference may outlive the caller's copy.
MpcProblem::Reference TrackTrajectory(std::shared_ptr<const plant::Trajectory> trajectory);

/// The reference the MPC's cost tracks (file comment, bank_reference.h): `base` (R_0(t),
/// ω_0(t); empty: the constant base of the file comment from the state x0, level with its
/// pitch and yaw, at rest) banked by options.roll_target_deg about the base's mean nose axis
/// over its first gait cycle from start_s, shaped with roll_target_time_constant_s and turning
/// at roll_target_turn_rate_radps; the base itself without a roll target. MpcController's
/// first update builds its reference with it (x0 the measured state, start_s its time).
/// @throws primer::Error for an x0 of the wrong size or not finite.
MpcProblem::Reference MakeMpcReference(const plant::PlantModel& model, const MpcOptions& options,
                                       MpcProblem::Reference base,
                                       const Eigen::Ref<const VectorX>& x0, double start_s);

plant::Controller MakeMpcController(const plant::PlantModel& model,
                                    const plant::PlantOptions& plant_options,
                                    const MpcOptions& options, MpcLog* log,
                                    MpcProblem::Reference reference = {});

}  // namespace primer::control
