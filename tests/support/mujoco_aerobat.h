#pragma once

/// @file
/// The plant's five rigid parts (body, and per wing humerus and radius) as a MuJoCo model: the
/// independent engine of tests/plant/mujoco_crosscheck_test.cc and the peer of
/// benchmarks/plant/mujoco_benchmark.cc. Built only where libmujoco-dev is found
/// (PRIMER_HAVE_MUJOCO).
///
/// The MJCF: a free body with, per wing, a humerus hinge at the shoulder and a radius hinge at
/// the elbow, both about body x (+x left, -x right: every joint coordinate and torque is in the
/// plant's linkage sign, the right wing's geometry the left's with y negated); the parts' mass
/// data as the plant's (the body frame at the body's CoM; each segment's principal axes its
/// hinge frame at zero angle). No geoms, contacts or constraints; RK4 at the given step.
/// MuJoCo hinges are relative: shoulder q_s = θ5, elbow q_e = θ6 - θ5.

#include <memory>
#include <string>

#include <mujoco/mujoco.h>

#include "plant/plant_model.h"

namespace primer::testing {

struct MujocoModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MujocoDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using MujocoModel = std::unique_ptr<mjModel, MujocoModelDeleter>;
using MujocoData = std::unique_ptr<mjData, MujocoDataDeleter>;

/// The MJCF text (file comment). `joint_damping`: the plant's shoulder and elbow damping on
/// the hinges, else none.
std::string AerobatMjcf(const plant::PlantModel& model, bool gravity, bool joint_damping,
                        double time_step_s);

/// Compiles AerobatMjcf and writes the plant's principal inertias into the compiled model.
/// MuJoCo's compiler rejects inertias that break A + B >= C beyond round-off, and a thin plate
/// sits on that boundary (the plant file's radius, a 130 × 70 × 0.5 mm plate, has Ix + Iy =
/// 7.266e-6 < Iz = 7.267e-6 kg·m² at 4 digits): such a part is compiled with the offending axis
/// lowered to the sum of the other two, and the plant's values are then written into
/// mjModel::body_inertia, which MuJoCo reads on every step (mj_comPos); only constraint-solver
/// scalings, unused here, derive from the compiled value.
/// @return null with `error` set if MuJoCo rejects the model.
MujocoModel LoadAerobatMujoco(const plant::PlantModel& model, bool gravity, bool joint_damping,
                              double time_step_s, std::string* error);

}  // namespace primer::testing
