#pragma once

/// @file
/// Generalized forces by virtual work (reference/aerobat-model.md §4): a force F applied at a
/// point Q whose velocity is v_Q = J(q) v (J: 3 × nv, v the generalized velocities) does
/// virtual work δW = F · δp_Q = F · J δq, so its generalized force is Q_gen = Jᵀ F (size nv).
/// F and J must be expressed in the same frame (e.g. both in the world frame W; rotate the
/// segment-frame strip forces of aero_model.h first).

#include <Eigen/Core>

#include "common/eigen_types.h"
#include "common/error.h"

namespace primer::aero {

/// Adds Jᵀ F to `generalized_force`.
/// J_v: 3 × nv point Jacobian (m per unit of each generalized velocity; m/rad for angles),
///   frame E. force: F (N) in frame E. generalized_force: size nv (N or N·m per entry),
///   accumulated into (so several strips add up). Never allocates. T = double or ceres::Jet.
template <typename T>
void AddGeneralizedForce(const Eigen::Ref<const Eigen::Matrix<T, 3, Eigen::Dynamic>>& J_v,
                         const Vector3<T>& force,
                         Eigen::Ref<Eigen::Matrix<T, Eigen::Dynamic, 1>> generalized_force) {
  PRIMER_ASSERT(J_v.cols() == generalized_force.size());
  for (Eigen::Index i = 0; i < J_v.cols(); ++i) {
    generalized_force[i] += J_v(0, i) * force[0] + J_v(1, i) * force[1] + J_v(2, i) * force[2];
  }
}

}  // namespace primer::aero
