// An independent engine (issue 3): the plant's five rigid parts rebuilt in MuJoCo (MJCF from
// the PlantModel's own data), driven by the plant's constraint torques with aero off,
// reproduce the plant's body attitude, body position and the four joint angles over 0.1 s.
//
// Why this checks the plant. The crank and linkage bars are massless, so the wrench they
// exert on the 5-part tree sums to zero: in tree coordinates (free body + 4 hinges) it is
// exactly the joint torques τ_s, τ_e the plant reports (plant_dynamics.h), plus the damping
// the plant subtracts from them. A tree integrator forced by τ(t) therefore follows the
// plant's trajectory when the plant's Kane's equations, mass data, frames, mirror and torque
// outputs are right, and an error in any of them shows as a difference (a flipped right-wing
// sign: > 0.1 rad; a 0.14 % inertia change: 1.3e-4 rad). MuJoCo (Todorov's recursive algorithms,
// its own free-joint and hinge conventions) shares no code with the plant.
//
// Mapping. MuJoCo hinges are relative: shoulder q_s = θ5, elbow q_e = θ6 - θ5 (θ5, θ6 the
// plant's absolute linkage-plane angles). The left wing's hinges turn about +x, the right
// wing's about -x, so every MuJoCo joint coordinate and torque is in the plant's linkage sign
// and the right wing's geometry is the left's with y negated (M = diag(1, -1, 1)).
//
// Torque timing. The plant reports τ at its step starts t_k = k dt. MuJoCo's RK4 evaluates
// forces at t, t + dt/2 (twice) and t + dt and calls mjcb_control at each stage with d->time
// set to that stage's time (checked below). The callback sets qfrc_applied to the cubic
// Lagrange interpolant of the plant's samples at d->time (error O(dt⁴ τ⁗), negligible at
// 10 Hz flapping). A zero-order hold (τ(t_k) over the whole step) delays the forcing by dt/2, an
// O(dt) error that the open-loop tree integrates twice: measured 14 mrad on the joint angles and
// 1.6 mrad on the attitude over 0.1 s, beyond even the 1e-3 rad, so it is not used.
//
// Scope: primers held (ṗ = 0), and primers moving (every rheonomic term of (C1) active, none
// crossing its rate limit: see InitialStateFor). Before the plant's (C1) had its h_pp[ṗ, ṗ]
// term, the moving case disagreed by 21 mrad (joints) and 31 mrad (attitude), a sweep of every
// primer from 0.7 to 0.2 of its range by 19 and 44 mrad; with it, the moving case is held to
// the same tolerances as the others (measured 1.0e-8 and 1.7e-7 rad).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "plant/plant_dynamics.h"
#include "plant/plant_io.h"
#include "plant/plant_model.h"
#include "plant/simulate.h"

#if PRIMER_HAVE_MUJOCO
#include <mujoco/mujoco.h>

#include "support/mujoco_aerobat.h"
#endif

namespace primer::plant {
namespace {

struct Case {
  const char* name;
  bool gravity;
  bool joint_damping;
  bool asymmetric;              // body rates and left/right primer lengths that differ
  bool moving_primers = false;  // every primer moving all run (InitialStateFor)
};
// gtest prints parameters in test names (and ctest's): the name, not the bytes.
void PrintTo(const Case& c, std::ostream* out) { *out << c.name; }

#if PRIMER_HAVE_MUJOCO

constexpr double kTimeStep = 1e-4;  // s, the plant's default and MuJoCo's
constexpr int kSteps = 1000;        // 0.1 s (one flapping cycle at 10 Hz)

// Tolerances. Issue 3 asks for 1e-3 rad; the test holds the engines 100× tighter, because
// 1e-3 would pass real modelling errors: writing MuJoCo's balanced radius inertia (Iz 0.14 %
// low, see LoadAerobatMujoco in tests/support/mujoco_aerobat.h) instead of the plant's already
// moves the attitude by 1.3e-4 rad. The two engines integrate the same ODE by RK4 at the same
// step, so what remains is RK4's own error in each formulation, the torque interpolation and
// the open-loop drift of a torque-driven tree: measured maxima 2.9e-7 rad (attitude, asymmetric case), 2.5e-8 rad (joints) and
// 2.3e-9 m (position) over 0.1 s, i.e. >= 35× inside the bounds below.
constexpr double kAngleTolerance = 1e-5;     // rad, attitude and the four joint angles
constexpr double kPositionTolerance = 1e-7;  // m, body CoM (it travels ~0.2 m in 0.1 s)

// One plant run: per step k = 0..kSteps the state and the outputs at t_k.
struct PlantRecord {
  std::vector<Vector3d> position;                          // p_WB_W
  std::vector<Vector4d> attitude;                          // q_WB (w, x, y, z)
  std::vector<Eigen::Matrix2d> joint_angle, joint_torque;  // [wing][θ5/τ_s, θ6/τ_e]
  Eigen::Matrix2d joint_rate0;                             // at t = 0
  Vector3d velocity0_W, body_rate0_B;
  int rate_limit_switches = 0;  // primers entering or leaving their rate limit during the run
};

const PlantModel& Model() {
  // The plant files carry joint damping 0 (reference §3); the damping cases need a value to
  // compare, so they get the MuJoCo model's own 0.01 / 0.02 N·m·s/rad here.
  static const PlantModel* model = [] {
    PlantParameters p = LoadPlant("aerobat");
    p.shoulder_damping_nms = 0.01;
    p.elbow_damping_nms = 0.02;
    return new PlantModel(p);
  }();
  return *model;
}

PlantOptions OptionsFor(const Case& c) {
  PlantOptions options;
  options.time_step_s = kTimeStep;
  options.aerodynamics = false;
  options.gravity = c.gravity;
  options.joint_damping = c.joint_damping;
  options.crank_mode = CrankMode::kRegulated;
  return options;
}

// Initial state and (held) commands. Asymmetric: body rates about all three axes and each
// wing's primers at its own fixed length (command = length, so ṗ = 0).
//
// Moving primers: every primer moves all run, the left wing's down its range and the right
// wing's up, and none enters or leaves its rate limit (checked): a site whose stroke allows it
// (L3b) sweeps 0.8 of its range on the 0.1 m/s limit for the whole 0.1 s; the others start in
// the linear zone with the largest gap that keeps them there (0.99 of r τ, so ṗ(0) = 0.099
// m/s, then ṗ decays with τ). Every rheonomic term of (C1), h_pp[ṗ, ṗ] among them, acts. A
// primer leaving its limit mid-run makes p̈, hence θ̈ and the torques, jump; fixed-step RK4
// integrates such a jump with an O(jump · dt) error that differs between the plant (θ from p)
// and the tree (θ from θ̈): measured 3e-5 rad (joints) and 1.4e-4 rad (attitude) for a sweep
// from 0.7 to 0.2 of each range, in steps at the three exits and flat in between. That is
// the integrator's, not the model's, so this case avoids it; the sweep's θ̈ is checked
// against the linkage in plant_dynamics_test.cc instead.
void InitialStateFor(const Case& c, VectorX* x, VectorX* u) {
  const PlantModel& model = Model();
  *x = model.InitialState();
  *u = model.NominalCommands();
  if (!c.asymmetric) return;
  x->segment<3>(StateLayout::kBodyRate) << 2.0, -1.0, 0.5;
  const double rate_limit = model.parameters().primer_rate_limit_mps;
  const double tau = model.parameters().primer_time_constant_s;
  for (int k = 0; k < model.num_sites(); ++k) {
    const double lo = model.site_min(k), hi = model.site_max(k);
    double left = lo + 0.7 * (hi - lo), right = lo + 0.2 * (hi - lo);
    double left_command = left, right_command = right;
    if (c.moving_primers) {
      const double sweep = 0.8 * (hi - lo);
      if (sweep > rate_limit * (tau + 1.02 * kSteps * kTimeStep)) {  // on the limit all run
        left = right_command = lo + 0.9 * (hi - lo);
        right = left_command = left - sweep;
      } else {  // linear zone from the start
        const double mid = 0.5 * (lo + hi), gap = 0.99 * rate_limit * tau;
        left = right_command = mid + 0.5 * gap;
        right = left_command = mid - 0.5 * gap;
      }
    }
    (*x)[model.layout().PrimerIndex(0, k)] = left;
    (*x)[model.layout().PrimerIndex(1, k)] = right;
    (*u)[k] = left_command;
    (*u)[model.num_sites() + k] = right_command;
  }
}

PlantRecord RunPlant(const Case& c) {
  const PlantModel& model = Model();
  const PlantOptions options = OptionsFor(c);
  VectorX x, u;
  InitialStateFor(c, &x, &u);
  PlantWorkspace ws(model);
  DynamicsWorkspace<double> outputs(model);
  VectorX x_dot(model.nx());
  PlantRecord r;
  r.velocity0_W = x.segment<3>(StateLayout::kVelocity);
  r.body_rate0_B = x.segment<3>(StateLayout::kBodyRate);
  const int nu = model.nu();
  const double tau = model.parameters().primer_time_constant_s;
  const double rate_limit = model.parameters().primer_rate_limit_mps;
  std::vector<int> saturated(nu, -1);
  for (int k = 0; k <= kSteps; ++k) {
    for (int i = 0; i < nu; ++i) {
      const int now = std::abs(u[i] - x[StateLayout::kPrimers + i]) / tau > rate_limit;
      if (k > 0 && now != saturated[i]) ++r.rate_limit_switches;
      saturated[i] = now;
    }
    // Outputs at x_k from their own evaluation (Step's workspace ends on its k4 stage).
    EXPECT_TRUE(EvaluateDynamics<double>(model, options, x, u, true, &outputs, x_dot))
        << outputs.failure;
    Eigen::Matrix2d angle, torque;
    for (int w = 0; w < 2; ++w) {
      for (int j = 0; j < 2; ++j) {
        angle(w, j) = outputs.joint_angle[w][j];
        torque(w, j) = outputs.joint_torque[w][j];
        if (k == 0) r.joint_rate0(w, j) = outputs.joint_rate[w][j];
      }
    }
    r.position.push_back(x.segment<3>(StateLayout::kPosition));
    r.attitude.push_back(x.segment<4>(StateLayout::kAttitude));
    r.joint_angle.push_back(angle);
    r.joint_torque.push_back(torque);
    if (k < kSteps) {
      EXPECT_EQ(Step(model, options, u, kTimeStep, false, x, &ws), Termination::kConverged);
    }
  }
  return r;
}

// Cubic Lagrange interpolation of samples y_k at t_k = k dt (k = 0..n-1, n >= 4).
double Interpolate(const std::vector<Eigen::Matrix2d>& y, int w, int j, double t) {
  const int n = static_cast<int>(y.size());
  const double s = t / kTimeStep;
  const int i0 = std::clamp(static_cast<int>(std::floor(s)) - 1, 0, n - 4);
  double sum = 0.0;
  for (int a = 0; a < 4; ++a) {
    double l = 1.0;
    for (int b = 0; b < 4; ++b) {
      if (b != a) l *= (s - (i0 + b)) / static_cast<double>(a - b);
    }
    sum += l * y[i0 + a](w, j);
  }
  return sum;
}

// What mjcb_control reads (a C callback: no closure).
struct Replay {
  const PlantRecord* record = nullptr;
  int dof[2][2] = {};               // [wing][shoulder, elbow] dof addresses
  double right_sign = 1.0;          // -1: the control case with the right wing's torques flipped
  std::vector<double> stage_times;  // d->time at each call (first step only)
};
Replay* g_replay = nullptr;

void ApplyPlantTorques(const mjModel* /*m*/, mjData* d) {
  Replay& r = *g_replay;
  if (r.stage_times.size() < 5) r.stage_times.push_back(d->time);
  for (int w = 0; w < 2; ++w) {
    const double sign = w == 0 ? 1.0 : r.right_sign;
    for (int j = 0; j < 2; ++j) {
      d->qfrc_applied[r.dof[w][j]] = sign * Interpolate(r.record->joint_torque, w, j, d->time);
    }
  }
}

struct Difference {
  double attitude_rad = 0.0, position_m = 0.0, joint_rad = 0.0;
  double attitude_at_s = 0.0, joint_at_s = 0.0;
  std::vector<double> stage_times;
};

// Runs MuJoCo from the plant's initial state with the plant's torques and returns the largest
// differences over the run (every step).
Difference RunMuJoCo(const Case& c, const PlantRecord& rec, double right_sign = 1.0) {
  std::string error;
  // The MJCF (tests/support/mujoco_aerobat.h) with the plant's inertias written back.
  const primer::testing::MujocoModel m = primer::testing::LoadAerobatMujoco(
      Model(), c.gravity, c.joint_damping, kTimeStep, &error);
  EXPECT_NE(m, nullptr) << error;
  if (m == nullptr) return {};
  const primer::testing::MujocoData d(mj_makeData(m.get()));
  // The model is what the plant says it is.
  EXPECT_EQ(m->nq, 7 + 4);
  EXPECT_EQ(m->nv, 6 + 4);
  double mass = 0.0;
  for (int b = 1; b < m->nbody; ++b) mass += m->body_mass[b];
  EXPECT_NEAR(mass, Model().total_mass_kg(), 1e-15);

  Replay replay;
  replay.record = &rec;
  replay.right_sign = right_sign;
  int qadr[2][2];
  for (int w = 0; w < 2; ++w) {
    const std::string wing = w == 0 ? "left" : "right";
    const std::string names[2] = {"shoulder_" + wing, "elbow_" + wing};
    for (int j = 0; j < 2; ++j) {
      const int id = mj_name2id(m.get(), mjOBJ_JOINT, names[j].c_str());
      EXPECT_GE(id, 0) << names[j];
      replay.dof[w][j] = m->jnt_dofadr[id];
      qadr[w][j] = m->jnt_qposadr[id];
    }
  }
  const int root = mj_name2id(m.get(), mjOBJ_JOINT, "root");
  const int q0 = m->jnt_qposadr[root], v0 = m->jnt_dofadr[root];

  // Same start: free joint (position, quaternion; world linear velocity, body-frame angular
  // velocity: MuJoCo's free-joint convention and the plant's), hinges from the linkage.
  for (int a = 0; a < 3; ++a) d->qpos[q0 + a] = rec.position[0][a];
  for (int a = 0; a < 4; ++a) d->qpos[q0 + 3 + a] = rec.attitude[0][a];
  for (int a = 0; a < 3; ++a) {
    d->qvel[v0 + a] = rec.velocity0_W[a];
    d->qvel[v0 + 3 + a] = rec.body_rate0_B[a];
  }
  for (int w = 0; w < 2; ++w) {
    d->qpos[qadr[w][0]] = rec.joint_angle[0](w, 0);
    d->qpos[qadr[w][1]] = rec.joint_angle[0](w, 1) - rec.joint_angle[0](w, 0);
    d->qvel[replay.dof[w][0]] = rec.joint_rate0(w, 0);
    d->qvel[replay.dof[w][1]] = rec.joint_rate0(w, 1) - rec.joint_rate0(w, 0);
  }
  d->time = 0.0;

  g_replay = &replay;
  mjcb_control = ApplyPlantTorques;
  Difference diff;
  for (int k = 0; k <= kSteps; ++k) {
    if (k > 0) mj_step(m.get(), d.get());
    const double t = k * kTimeStep;
    const Vector4d& qp = rec.attitude[k];
    const Vector4d qm(d->qpos[q0 + 3], d->qpos[q0 + 4], d->qpos[q0 + 5], d->qpos[q0 + 6]);
    // Attitude: the rotation angle of q_plant⁻¹ q_mujoco (atan2 form: acos near 1 would
    // floor at ~4e-8 rad).
    const Vector4d a = qp / qp.norm(), b = qm / qm.norm();
    const Vector3d av(a[1], a[2], a[3]), bv(b[1], b[2], b[3]);
    const Vector3d relative_xyz = a[0] * bv - b[0] * av - av.cross(bv);
    const double attitude = 2.0 * std::atan2(relative_xyz.norm(), std::abs(a.dot(b)));
    if (attitude > diff.attitude_rad) {
      diff.attitude_rad = attitude;
      diff.attitude_at_s = t;
    }
    const Vector3d pm(d->qpos[q0], d->qpos[q0 + 1], d->qpos[q0 + 2]);
    diff.position_m = std::max(diff.position_m, (pm - rec.position[k]).norm());
    for (int w = 0; w < 2; ++w) {
      const double shoulder = d->qpos[qadr[w][0]];
      const double distal = shoulder + d->qpos[qadr[w][1]];
      const double e = std::max(std::abs(shoulder - rec.joint_angle[k](w, 0)),
                                std::abs(distal - rec.joint_angle[k](w, 1)));
      if (e > diff.joint_rad) {
        diff.joint_rad = e;
        diff.joint_at_s = t;
      }
    }
  }
  mjcb_control = nullptr;
  g_replay = nullptr;
  EXPECT_NEAR(d->time, kSteps * kTimeStep, 1e-12);
  diff.stage_times = replay.stage_times;
  return diff;
}

#endif  // PRIMER_HAVE_MUJOCO

class MuJoCoCrossCheck : public ::testing::TestWithParam<Case> {};

TEST_P(MuJoCoCrossCheck, ReproducesBodyAndJointTrajectories) {
#if !PRIMER_HAVE_MUJOCO
  GTEST_SKIP() << "MuJoCo not found at configure time (install libmujoco-dev; "
                  "scripts/ci-deps.sh does)";
#else
  const Case& c = GetParam();
  const PlantRecord rec = RunPlant(c);
  ASSERT_EQ(static_cast<int>(rec.joint_torque.size()), kSteps + 1);
  const Difference diff = RunMuJoCo(c, rec);
  // RK4 stages call the control callback at t, t + dt/2, t + dt/2, t + dt (the interpolation
  // relies on it); mj_step's own mj_forward is the first call.
  ASSERT_GE(diff.stage_times.size(), 4u);
  EXPECT_DOUBLE_EQ(diff.stage_times[0], 0.0);
  EXPECT_DOUBLE_EQ(diff.stage_times[1], 0.5 * kTimeStep);
  EXPECT_DOUBLE_EQ(diff.stage_times[2], 0.5 * kTimeStep);
  EXPECT_DOUBLE_EQ(diff.stage_times[3], kTimeStep);
  EXPECT_LT(diff.attitude_rad, kAngleTolerance) << "at t = " << diff.attitude_at_s << " s";
  EXPECT_LT(diff.joint_rad, kAngleTolerance) << "at t = " << diff.joint_at_s << " s";
  EXPECT_LT(diff.position_m, kPositionTolerance);
  // The wings did move and the body did respond (the comparison is not trivially passed).
  double stroke = 0.0;
  for (const Eigen::Matrix2d& a : rec.joint_angle) {
    stroke = std::max(stroke, std::abs(a(0, 0) - rec.joint_angle[0](0, 0)));
  }
  EXPECT_GT(stroke, 0.5);
  // Forcing smooth in time: no primer entered or left its rate limit (InitialStateFor).
  EXPECT_EQ(rec.rate_limit_switches, 0);
  std::printf(
      "[ %s ] max |Δ| attitude %.3e rad (t = %.4f s), joints %.3e rad (t = %.4f s), "
      "position %.3e m\n",
      c.name, diff.attitude_rad, diff.attitude_at_s, diff.joint_rad, diff.joint_at_s,
      diff.position_m);
#endif
}

INSTANTIATE_TEST_SUITE_P(Plant, MuJoCoCrossCheck,
                         ::testing::Values(Case{"GravityOff", false, false, false},
                                           Case{"GravityOn", true, false, false},
                                           Case{"GravityOnDampingMatched", true, true, false},
                                           Case{"AsymmetricGravityDamping", true, true, true},
                                           Case{"MovingPrimers", true, true, true, true}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return std::string(info.param.name);
                         });

TEST(MuJoCoCrossCheck, NoticesAWrongMirrorSign) {
#if !PRIMER_HAVE_MUJOCO
  GTEST_SKIP() << "MuJoCo not found at configure time (install libmujoco-dev)";
#else
  // The right wing's torques applied about +x instead of -x (the mirror error the test is
  // meant to catch) puts the joints far outside the tolerance.
  const Case c{"Asymmetric", true, true, true};
  const PlantRecord rec = RunPlant(c);
  const Difference diff = RunMuJoCo(c, rec, -1.0);
  EXPECT_GT(diff.joint_rad, 100.0 * kAngleTolerance);
#endif
}

}  // namespace
}  // namespace primer::plant
