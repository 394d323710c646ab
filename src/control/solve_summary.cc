#include "control/solve_summary.h"

#include <cstdio>

namespace primer::control {

std::string SolveSummary::BriefReport() const {
  char line[320];
  std::snprintf(line, sizeof(line),
                "%s: %s after %d iterations (%d inner), cost %.10g (from %.6g), max defect %.2e, "
                "bound violation %.2e, %.3f ms%s",
                backend.c_str(), std::string(ToString(termination)).c_str(), iterations,
                inner_iterations, cost, initial_cost, max_defect, max_bound_violation,
                1e3 * solve_time_s, time_limit_reached ? " (time limit)" : "");
  return line;
}

std::string SolveSummary::FullReport() const {
  std::string out = BriefReport() + "\n";
  if (!message.empty()) out += "  " + message + "\n";
  char line[240];
  std::snprintf(line, sizeof(line),
                "  backend status %d; evaluation %.3f ms, linear algebra %.3f ms; tolerance %.1e\n",
                backend_status, 1e3 * evaluation_time_s, 1e3 * linear_solver_time_s,
                constraint_tolerance);
  out += line;
  if (inexact_qp_steps > 0) {
    out += "  " + std::to_string(inexact_qp_steps) +
           " step(s) from a QP stopped short of its complementarity tolerance\n";
  }
  if (qp_fallbacks > 0) {
    out += "  " + std::to_string(qp_fallbacks) +
           " active-set QP(s) re-solved by the interior point\n";
  }
  out += "  iter        cost   max defect    step norm   alpha  qp_iter\n";
  for (const SolveIteration& it : log) {
    std::snprintf(line, sizeof(line), "  %4d %11.5e %12.3e %12.3e %7.4f %8d\n", it.iteration,
                  it.cost, it.max_defect, it.step_norm, it.step_length, it.qp_iterations);
    out += line;
  }
  return out;
}

}  // namespace primer::control
