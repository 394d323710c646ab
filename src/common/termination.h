#pragma once

/// @file
/// The one termination type shared by every iterative or numerical procedure in primer.

#include <string>
#include <string_view>
#include <vector>

namespace primer {

/// How a solve, simulation or evaluation ended.
enum class Termination {
  kNotRun,            ///< Nothing was attempted yet (the sentinel every Summary starts at).
  kConverged,         ///< Met its tolerances.
  kIterationLimit,    ///< Stopped at the iteration or time limit before converging.
  kNoProgress,        ///< Steps stopped reducing the error.
  kNumericalFailure,  ///< NaN/Inf, a singular matrix, or divergence.
  kInfeasible,        ///< The problem has no solution at some point (e.g. a linkage that
                      ///< cannot close at some crank angle).
};

/// "converged", "iteration_limit", ... (lower snake case, as written in files and reports).
std::string_view ToString(Termination termination);

/// Every Termination, in declaration order (e.g. for a field list's Enum table).
const std::vector<Termination>& AllTerminations();

/// Inverse of ToString. @throws primer::Error naming the text and the valid values.
Termination TerminationFromString(std::string_view text);

}  // namespace primer
