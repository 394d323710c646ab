#pragma once

/// @file
/// The plant as an OptimalControlProblem: the MPC's prediction model and the seed's cost (its
/// Eq. 2, arXiv 2207.12353):
///   dynamics  ẋ = f(x, u), plant/plant_dynamics.h (EvaluateDynamics), time-invariant (the
///             crank angle is a state);
///   residual  r = [√c1 vec(R_WB(q) - I); √c2 ω_B; √c_u (u - u_nominal)],
///             so ½‖r‖² = ½(c1‖R - I‖²_F + c2‖ω‖² + c_u‖u - u_nominal‖²) per node.
///
/// ## Derivatives (this version)
/// ∂f/∂(x, u) by forward-mode Jets over all nx + nu inputs, in chunks of kJetChunk directions
/// (three passes of 25 for the Aerobat's 69 + 6), so the plant's own Jet path gives every entry.
/// This is exact to the plant's Jet accuracy (its header: the linkage slopes are central
/// differences of analytic values, ~1e-9 relative) and is the reference for the faster
/// predictor the issue asks for — Jets over the ~24 variables that enter nonlinearly, with the
/// 48 aerodynamic states' columns (which enter linearly) filled from the aero model's matrices —
/// which is NOT done here (see the report of issue 11). ∂r by Jets over q (4) and directly.
/// A failed plant evaluation (a linkage that cannot close, a mass matrix that is not positive
/// definite) returns NaN in f, which the solvers report as a numerical failure or backtrack on.

#include <memory>
#include <string>

#include <Eigen/Core>

#include "common/eigen_types.h"
#include "control/optimal_control_problem.h"
#include "plant/plant_model.h"

namespace primer::control {

/// Weights of the seed's cost (its c1, c2 were not published: [choice]).
struct PredictorCost {
  /// c1 (1/s per unit ‖R - I‖²_F, >= 0): attitude error.
  double attitude_weight = 1.0;
  /// c2 (s²/rad² per s, >= 0): body-rate error.
  double rate_weight = 0.01;
  /// c_u (1/m² per s, >= 0): primer effort about the nominal lengths (a small regularizer).
  double effort_weight = 0.0;

  bool IsValid(std::string* why) const;
};

/// Jet chunk width of the predictor's Jacobian.
inline constexpr int kJetChunk = 25;

/// The plant model as the MPC's prediction problem. Holds a reference to `model`, which must
/// outlive it. Not thread-safe (it owns workspaces).
class PlantPredictor : public OptimalControlProblem {
 public:
  /// @throws primer::Error if options or cost are invalid.
  PlantPredictor(const plant::PlantModel& model, const plant::PlantOptions& options,
                 const PredictorCost& cost);
  ~PlantPredictor() override;

  int nx() const override;
  int nu() const override;
  int nr() const override;
  bool IsTimeInvariant() const override { return true; }
  void Dynamics(double t, const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>& u,
                Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u) override;
  void StageResidual(double t, const Eigen::Ref<const VectorX>& x,
                     const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> r, MatrixX* r_x,
                     MatrixX* r_u) override;

 private:
  struct Workspaces;
  const plant::PlantModel& model_;
  plant::PlantOptions options_;
  PredictorCost cost_;
  VectorX nominal_u_;
  std::unique_ptr<Workspaces> ws_;
};

}  // namespace primer::control
