#pragma once

/// @file
/// IPOPT (Wächter & Biegler, Math. Prog. 106, 2006; Debian's coinor-libipopt-dev) on the same NLP
/// as SqpSolver, with the same derivatives: objective ½‖R‖², gradient J_Rᵀ R, constraints
/// [c; G z] with c = 0 and G z ≤ g, their Jacobian from the transcription's blocks, and as
/// "Hessian of the Lagrangian" the Gauss–Newton matrix σ J_Rᵀ J_R (the constraints' curvature
/// is dropped exactly as in the SQP; hessian = kLimitedMemory lets IPOPT build L-BFGS instead).
/// Built only when pkg-config finds `ipopt` (PRIMER_HAVE_IPOPT).

#include <string>
#include <string_view>

#include <Eigen/Core>

#include "common/eigen_types.h"
#include "control/hermite_simpson.h"
#include "control/solve_summary.h"

namespace primer::control {

/// Which second-derivative information IPOPT gets.
enum class IpoptHessian {
  kGaussNewton,    ///< σ J_Rᵀ J_R (as the SQP).
  kLimitedMemory,  ///< IPOPT's L-BFGS approximation.
};

/// "gauss_newton" / "limited_memory".
std::string_view ToString(IpoptHessian hessian);
/// Inverse of ToString. @throws primer::Error naming the text and the valid values.
IpoptHessian IpoptHessianFromString(std::string_view text);

/// Options of SolveWithIpopt.
struct IpoptOptions {
  /// IPOPT's `tol` (scaled NLP error, > 0).
  double tolerance = 1e-10;
  /// IPOPT's `constr_viol_tol` (> 0), also the defect tolerance of the summary.
  double constraint_tolerance = 1e-10;
  /// IPOPT's `max_iter` (>= 1) and `max_cpu_time` (s, > 0).
  int max_iterations = 500;
  double max_time_s = 10.0;
  IpoptHessian hessian = IpoptHessian::kGaussNewton;
  /// IPOPT's `print_level` (0-12); 0 keeps the library silent.
  int print_level = 0;

  bool IsValid(std::string* why) const;
};

/// True if this build has the IPOPT backend.
bool HaveIpopt();

/// Solves the transcribed problem from z (in place). IPOPT's status goes to backend_status and
/// is mapped to Termination (Solve_Succeeded → kConverged once the defects are re-checked;
/// Infeasible_Problem_Detected → kInfeasible; iteration and CPU-time limits → kIterationLimit;
/// the rest → kNumericalFailure or kNoProgress). Never throws for numerical outcomes.
/// @throws primer::Error for invalid options, a wrongly sized z, or a build without IPOPT.
SolveSummary SolveWithIpopt(const IpoptOptions& options, HermiteSimpsonTranscription* transcription,
                            Eigen::Ref<VectorX> z);

}  // namespace primer::control
