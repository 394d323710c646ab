#pragma once

/// @file
/// The one shared checker of analytic derivatives against central finite differences.
///
/// Step for coordinate i: h_i = cbrt(eps) * max(1, |x_i|) (the step that balances truncation and
/// round-off for central differences). An entry passes if
///   |analytic - numeric| <= relative_tolerance * max(|analytic|, |numeric|) + absolute_tolerance.
/// A failure report prints both matrices and the worst entry.

#include <functional>
#include <string>

#include <gtest/gtest.h>

#include "common/eigen_types.h"

namespace primer::testing {

/// f: R^n -> R^m.
using VectorFunction = std::function<VectorX(const VectorX&)>;

struct DerivativeCheckOptions {
  /// Relative tolerance per entry; 1e-6 is the project-wide default for smooth functions.
  double relative_tolerance = 1e-6;
  /// Absolute floor near zero, in the units of the derivative.
  double absolute_tolerance = 1e-9;
};

/// Central-difference Jacobian of f at x (m x n).
MatrixX NumericalJacobian(const VectorFunction& f, const VectorX& x);

/// Compares `analytic` (m x n) with NumericalJacobian(f, x); success or a report that prints
/// both matrices, the worst entry and its error.
::testing::AssertionResult JacobianMatches(const VectorFunction& f, const VectorX& x,
                                           const MatrixX& analytic,
                                           const DerivativeCheckOptions& options = {});

/// Compares two matrices entry by entry with the same rule (for derivatives computed by
/// differencing something other than a plain function of x, e.g. along a trajectory).
::testing::AssertionResult MatricesMatch(const MatrixX& analytic, const MatrixX& numeric,
                                         const DerivativeCheckOptions& options = {});

}  // namespace primer::testing
