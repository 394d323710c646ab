#pragma once

/// @file
/// Fixed-step RK4 simulation of the plant (reference/aerobat-model.md §3: dt = 1e-4 s), its
/// trajectory and the summary `primer simulate` writes. The plant knows only a command source
/// (Controller); the controllers themselves are in src/control (the roll-rate PD baseline in
/// control/roll_rate_pd.h, the MPC in control/mpc_controller.h).
///
/// One step (classic RK4, all states — body, crank, primers, 48 aero states — together):
///   k1 = f(x), k2 = f(x + dt/2 k1), k3 = f(x + dt/2 k2), k4 = f(x + dt k3),
///   x+ = x + dt/6 (k1 + 2 k2 + 2 k3 + k4), then q ← q/|q| (projection onto SO(3); does not
/// change the order). The primer commands are held over the step (and over the controller
/// period). After each step the state is checked: non-finite or beyond the divergence guards
/// of PlantOptions ends the run with kNumericalFailure (so does an initial state beyond them,
/// before any step), a linkage that cannot close with
/// kInfeasible; neither throws.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/eigen_types.h"
#include "common/termination.h"
#include "plant/plant_dynamics.h"
#include "plant/plant_model.h"

namespace primer::plant {

/// The outputs of one dynamics evaluation, all at one instant (a copy out of the workspace,
/// which the later RK4 stages overwrite).
struct InstantOutputs {
  Eigen::Matrix2d joint_angle_rad = Eigen::Matrix2d::Zero();  ///< [wing][joint], linkage sign
  Eigen::Matrix2d joint_torque_nm = Eigen::Matrix2d::Zero();  ///< [wing][joint], linkage sign
  double motor_torque_nm = 0.0;
  Vector3d aero_force_B_n = Vector3d::Zero();
  Vector3d aero_moment_B_nm = Vector3d::Zero();
  double lift_over_weight = 0.0;
  double damping_power_w = 0.0;  ///< DynamicsWorkspace::damping_power_w
  /// The test stand's constraint force (N) and torque (N·m) on the body, body frame (0 free).
  Vector3d stand_force_B_n = Vector3d::Zero();
  Vector3d stand_torque_B_nm = Vector3d::Zero();
  /// Circulation Γ_j (m²/s) at the lifting-line stations.
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 64, 1> circulation_m2ps;

  /// Copies the results of the last EvaluateDynamics with outputs. Never allocates (N <= 64).
  void CopyFrom(const DynamicsWorkspace<double>& d);
};

/// Scratch for RK4 steps (double), sized once from a model.
class PlantWorkspace {
 public:
  explicit PlantWorkspace(const PlantModel& model);
  DynamicsWorkspace<double> dynamics;  ///< scratch of the stages (the last one's results)
  /// With Step(with_outputs): the outputs at the step's start (the k1 evaluation).
  InstantOutputs start;
  VectorX k1, k2, k3, k4, stage;  ///< size nx
};

/// One RK4 step of length dt (s) from x (size nx, updated in place) with commands u (size nu).
/// `with_outputs`: evaluate k1 with outputs and copy them to ws->start, so it holds the
/// constraint torques, aero force, lift/weight, joint angles and circulation all at the step's
/// start. Never allocates on success.
/// Precondition: options.IsValid().
/// @return kConverged, kInfeasible (a linkage did not close; x unchanged) or kNumericalFailure
///   (non-finite or diverged state).
Termination Step(const PlantModel& model, const PlantOptions& options,
                 const Eigen::Ref<const VectorX>& u, double dt, bool with_outputs,
                 Eigen::Ref<VectorX> x, PlantWorkspace* ws);

/// A controller: given the time (s) and the state x (size nx), writes the primer commands
/// u (m, size nu: left sites then right sites). Called at t = 0 and every controller period.
using Controller =
    std::function<void(double time_s, const Eigen::Ref<const VectorX>& x, Eigen::Ref<VectorX> u)>;

/// One recorded sample (every `decimation` steps, and the final state).
struct TrajectorySample {
  double time_s = 0.0;
  Vector3d position_m = Vector3d::Zero();    ///< body CoM in W
  Vector3d velocity_mps = Vector3d::Zero();  ///< v_WB_W
  /// Attitude (deg, InitialConditions conventions), continuous along the run
  /// (ContinuousAttitude): pitch may pass ±90° and the angles are not wrapped to ±180°.
  double roll_deg = 0.0, pitch_deg = 0.0, yaw_deg = 0.0;
  Vector3d body_rates_radps = Vector3d::Zero();           ///< (p, q, r), body frame
  double crank_rad = 0.0;       ///< φ (unwrapped)
  double crank_rate_radps = 0.0;
  /// Primer lengths (m) [0 left, 1 right][site], sites as PlantModel::site_name.
  Eigen::Matrix<double, 2, kMaxPrimerSites> primer_length_m =
      Eigen::Matrix<double, 2, kMaxPrimerSites>::Zero();
  /// Primer commands in effect (m), same layout.
  Eigen::Matrix<double, 2, kMaxPrimerSites> primer_command_m =
      Eigen::Matrix<double, 2, kMaxPrimerSites>::Zero();
  /// Joint angles θ5, θ6 (rad, linkage sign) [wing][joint].
  Eigen::Matrix2d joint_angle_rad = Eigen::Matrix2d::Zero();
  /// Constraint torques τ_s, τ_e (N·m, linkage sign) [wing][joint] (plant_dynamics.h).
  Eigen::Matrix2d joint_torque_nm = Eigen::Matrix2d::Zero();
  double motor_torque_nm = 0.0;  ///< crank motor torque
  Vector3d aero_force_B_n = Vector3d::Zero();    ///< body frame
  Vector3d aero_moment_B_nm = Vector3d::Zero();  ///< about the body CoM, body frame
  double lift_over_weight = 0.0;  ///< world-vertical aero force / (total mass · g)
  /// Power dissipated by the joint and body dampers (W, >= 0; 0 with the default damping).
  double damping_power_w = 0.0;
  /// The test stand's constraint force (N) and torque (N·m) on the body, body frame; 0 on free
  /// coordinates (TestStand).
  Vector3d stand_force_B_n = Vector3d::Zero();
  Vector3d stand_torque_B_nm = Vector3d::Zero();
  /// Circulation Γ_j (m²/s) at the 16 lifting-line stations (aero_model.h strip order).
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 64, 1> circulation_m2ps;
  /// Attitude quaternion (w, x, y, z) of R_WB: continuous, never wraps.
  Vector4d quaternion = Vector4d(1.0, 0.0, 0.0, 0.0);
  /// Tilt of the body axes: the world-z (up) components of the body x (nose), y (left wing)
  /// and z (top) axes, R_WB row 2. sin(pitch) = nose_up, and the wings are level when
  /// left_up = 0; all are continuous and bounded by ±1, with no jump at pitch ±90°.
  double nose_up = 0.0, left_up = 0.0, top_up = 1.0;
};

/// The recorded trajectory.
struct Trajectory {
  std::vector<std::string> site_names;  ///< primer sites (columns of primer_length_m)
  std::vector<TrajectorySample> samples;
};

/// The Euler triple (roll, pitch, yaw; rad, InitialConditions conventions) of quaternion q
/// nearest to `previous`: of the two triples that give the same rotation, (r, p, y) and
/// (r + π, π - p, y + π), the closer after shifting each angle by whole turns to lie within π
/// of `previous`. Along a sampled run (steps far below a quarter turn) no angle then jumps: a
/// symmetric run that pitches over the top reads pitch > 90° with roll and yaw still 0, not
/// roll and yaw flipping to 180°.
Vector3d ContinuousAttitude(const Vector4d& q, const Vector3d& previous);

/// Body-rate bound (rad/s) beyond which a run is reported as tumbling: 50 rad/s, about three
/// times the peak pitch rate of the plant's inertial pitch oscillation (±16° at 10 Hz is
/// 17.5 rad/s), well above the seed's 6 rad/s roll disturbance, below the 40–80 rad/s spin of
/// a tumbling robot.
inline constexpr double kTumbleRateRadps = 50.0;

/// What a simulation did (STYLE §3). Fields start at sentinels.
struct SimulationSummary {
  /// kConverged: ran the requested duration with a finite state; kNumericalFailure: NaN/Inf
  /// or divergence; kInfeasible: a linkage could not close; kNotRun: nothing ran.
  Termination termination = Termination::kNotRun;
  std::string message;  ///< why it stopped early ("" if it did not)
  double duration_requested_s = -1.0;
  double duration_s = -1.0;  ///< simulated time reached (s)
  double time_step_s = -1.0;
  int steps_requested = -1;
  int steps = -1;  ///< RK4 steps taken
  int samples = -1;  ///< trajectory samples recorded
  bool finite = false;  ///< the final state is finite
  /// Mean of lift/weight over the steps taken (NaN if none).
  double mean_lift_over_weight = -1.0;
  /// f × the earliest time after which |p| < 0.5 rad/s to the end; nullopt if |p| >= 0.5 at
  /// the end (never settled).
  std::optional<double> roll_rate_settle_cycles;
  /// Largest bank of the wings (deg): the angle of the body y axis (the span) above the world
  /// horizontal, asin(R_WB(2, 1)), from the quaternion. It equals |roll| at zero pitch, and
  /// unlike the Euler roll it cannot jump to 180° when the pitch passes ±90°.
  double max_abs_roll_deg = -1.0;
  /// The run tumbled (the body turned over, or spun): from the first sample where the body's
  /// top (z) axis points below the horizontal (|pitch| or |roll| beyond 90°) or |ω_B| exceeds
  /// kTumbleRateRadps. A tumbling run is not usable; the integration itself went on.
  bool tumbled = false;
  double tumble_time_s = -1.0;  ///< when it was first detected (s), -1 if it did not tumble
  std::string tumble_reason;    ///< e.g. "the body turned over (top axis below horizontal)"
  /// Half the peak-to-peak pitch (deg) over the last full flapping cycle (or the whole run if
  /// shorter).
  double pitch_oscillation_amplitude_deg = -1.0;
  double wall_time_s = -1.0;
  VectorX final_state;  ///< x at the end (size nx)

  std::string BriefReport() const;
  std::string FullReport() const;
  /// termination == kConverged, finite and not tumbled.
  bool IsUsable() const;
};

/// Simulates `duration_s` (> 0) from x0 (size nx) with the controller called every
/// options.controller_period_s. `trajectory` may be null.
/// @throws primer::Error for invalid options (PlantOptions::IsValid), a wrong x0 size, an x0
///   that moves a coordinate options.stand holds (StateRespectsStand),
///   duration_s <= 0, or a controller writing a non-finite command.
SimulationSummary Simulate(const PlantModel& model, const PlantOptions& options,
                           const Eigen::Ref<const VectorX>& x0, const Controller& controller,
                           double duration_s, Trajectory* trajectory);

/// The same with fixed primer commands u (m, size nu).
SimulationSummary Simulate(const PlantModel& model, const PlantOptions& options,
                           const Eigen::Ref<const VectorX>& x0, const Eigen::Ref<const VectorX>& u,
                           double duration_s, Trajectory* trajectory);

/// Energy and momenta of a state (analysis; allocates), for conservation tests and reports.
struct Mechanics {
  double kinetic_j = 0.0;
  double potential_j = 0.0;  ///< m g z over all parts (z of each CoM, W)
  Vector3d linear_momentum_W = Vector3d::Zero();   ///< kg·m/s
  Vector3d angular_momentum_W = Vector3d::Zero();  ///< about the system CoM, kg·m²/s
  Vector3d com_W = Vector3d::Zero();               ///< system CoM (m)
};
/// Evaluates Mechanics at x with commands u (the primer rates follow from them).
/// @throws primer::Error if a linkage does not close at x.
Mechanics EvaluateMechanics(const PlantModel& model, const PlantOptions& options,
                            const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>& u);

}  // namespace primer::plant
