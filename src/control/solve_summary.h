#pragma once

/// @file
/// The summary every optimal-control backend (SQP, IPOPT, Ceres) returns for one solve of a
/// HermiteSimpsonTranscription, in the project's Termination taxonomy.

#include <string>
#include <vector>

#include "common/termination.h"

namespace primer::control {

/// One row of the iteration log.
struct SolveIteration {
  int iteration = -1;
  double cost = -1.0;          ///< ½‖R‖² at the start of the iteration.
  double max_defect = -1.0;    ///< max |c| (defects and boundary conditions), state units.
  double step_norm = -1.0;     ///< |α d|∞ of the step taken.
  double step_length = -1.0;   ///< α in (0, 1].
  int qp_iterations = -1;      ///< Interior-point iterations of the subproblem (SQP only).
};

/// Outcome of one solve.
struct SolveSummary {
  /// kConverged: defects and bounds within tolerance and the step (or the backend's optimality
  /// measure) below its tolerance. kIterationLimit: stopped at max_iterations or at the wall-time
  /// limit (time_limit_reached). kInfeasible: the (linearized) constraints have no solution.
  /// kNumericalFailure: NaN/Inf, a failed factorization, a subproblem that did not converge.
  /// kNoProgress: the line search could not reduce the merit function.
  Termination termination = Termination::kNotRun;
  std::string backend;            ///< "sqp", "ipopt" or "ceres".
  int backend_status = 0;         ///< The backend's raw status code (IPOPT, Ceres), else 0.
  std::string message;            ///< Why it stopped, in words.
  bool time_limit_reached = false;
  int iterations = -1;            ///< Major iterations (SQP steps, IPOPT iterations, AL rounds).
  int inner_iterations = -1;      ///< QP iterations (SQP) or Ceres iterations (Ceres), summed.
  double initial_cost = -1.0;     ///< ½‖R‖² at the start point.
  double cost = -1.0;             ///< ½‖R‖² at the returned point.
  double max_defect = -1.0;       ///< max |c| at the returned point.
  double max_bound_violation = -1.0;  ///< Largest bound or rate-limit violation at the point.
  double constraint_tolerance = -1.0; ///< The tolerance max_defect was held to.
  double solve_time_s = -1.0;         ///< Wall time of the solve (s).
  double evaluation_time_s = -1.0;    ///< Of which in the transcription's Evaluate (s).
  double linear_solver_time_s = -1.0; ///< Of which in KKT factorizations (s; SQP only).
  /// SQP steps taken from a QP stopped short of its complementarity tolerance
  /// (SqpOptions::accept_inexact_qp); -1 for the other backends.
  int inexact_qp_steps = -1;
  /// Condensed SQP steps whose active-set QP did not converge (round-off cycling, or its
  /// infeasibility verdict, which the interior point re-examines) and were re-solved by the
  /// interior point (SqpOptions::condensed_qp); -1 for the other backends.
  int qp_fallbacks = -1;
  std::vector<SolveIteration> log;

  /// Converged with the defects within constraint_tolerance.
  bool IsUsable() const {
    return termination == Termination::kConverged && max_defect >= 0.0 &&
           max_defect <= constraint_tolerance;
  }
  /// One line: backend, termination, iterations, cost, defect, time.
  std::string BriefReport() const;
  /// BriefReport plus the message, timings and the iteration log.
  std::string FullReport() const;
};

}  // namespace primer::control
