#include "support/derivative_check.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace primer::testing {

MatrixX NumericalJacobian(const VectorFunction& f, const VectorX& x) {
  const double cbrt_eps = std::cbrt(std::numeric_limits<double>::epsilon());
  const VectorX f0 = f(x);
  MatrixX jacobian(f0.size(), x.size());
  VectorX xp = x;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double h = cbrt_eps * std::max(1.0, std::abs(x[i]));
    xp[i] = x[i] + h;
    const VectorX fp = f(xp);
    xp[i] = x[i] - h;
    const VectorX fm = f(xp);
    xp[i] = x[i];
    // Divide by the step actually represented in floating point.
    jacobian.col(i) = (fp - fm) / ((x[i] + h) - (x[i] - h));
  }
  return jacobian;
}

::testing::AssertionResult MatricesMatch(const MatrixX& analytic, const MatrixX& numeric,
                                         const DerivativeCheckOptions& options) {
  if (analytic.rows() != numeric.rows() || analytic.cols() != numeric.cols()) {
    return ::testing::AssertionFailure()
           << "shape mismatch: analytic " << analytic.rows() << "x" << analytic.cols()
           << ", numeric " << numeric.rows() << "x" << numeric.cols();
  }
  double worst_excess = -1.0;
  Eigen::Index wr = 0, wc = 0;
  bool ok = true;
  for (Eigen::Index r = 0; r < analytic.rows(); ++r) {
    for (Eigen::Index c = 0; c < analytic.cols(); ++c) {
      const double a = analytic(r, c), n = numeric(r, c);
      const double allowed =
          options.relative_tolerance * std::max(std::abs(a), std::abs(n)) +
          options.absolute_tolerance;
      const double error = std::abs(a - n);
      const bool entry_ok = std::isfinite(a) && std::isfinite(n) && error <= allowed;
      const double excess = std::isfinite(error) ? error / allowed
                                                 : std::numeric_limits<double>::infinity();
      if (!entry_ok) ok = false;
      if (excess > worst_excess) {
        worst_excess = excess;
        wr = r;
        wc = c;
      }
    }
  }
  if (ok) return ::testing::AssertionSuccess();
  std::ostringstream out;
  out.precision(12);
  out << "derivative mismatch; worst entry (" << wr << ", " << wc << "): analytic "
      << analytic(wr, wc) << ", numeric " << numeric(wr, wc) << " (error "
      << std::abs(analytic(wr, wc) - numeric(wr, wc)) << ", " << worst_excess
      << "x the allowed)\nanalytic:\n"
      << analytic << "\nnumeric:\n"
      << numeric << "\n";
  return ::testing::AssertionFailure() << out.str();
}

::testing::AssertionResult JacobianMatches(const VectorFunction& f, const VectorX& x,
                                           const MatrixX& analytic,
                                           const DerivativeCheckOptions& options) {
  return MatricesMatch(analytic, NumericalJacobian(f, x), options);
}

}  // namespace primer::testing
