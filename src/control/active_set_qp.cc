#include "control/active_set_qp.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "common/error.h"

namespace primer::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Where a row nᵢᵀ d ≥ cᵢ came from (for the multipliers in QpResult's convention).
enum RowKind { kEquality = 0, kUpper = 1, kLower = 2, kGeneral = 3 };

}  // namespace

SparseQp DenseQp::ToSparse() const {
  SparseQp s;
  s.hessian = hessian.sparseView(0.0, 0.0);
  s.gradient = gradient;
  s.equality_matrix = equality_matrix.sparseView(0.0, 0.0);
  if (equality_matrix.rows() == 0) s.equality_matrix.resize(0, gradient.size());
  s.equality_rhs = equality_rhs;
  s.lower = lower;
  s.upper = upper;
  s.inequality_matrix = inequality_matrix.sparseView(0.0, 0.0);
  if (inequality_matrix.rows() == 0) s.inequality_matrix.resize(0, gradient.size());
  s.inequality_upper = inequality_upper;
  return s;
}

bool ActiveSetQpOptions::IsValid(std::string* why) const {
  using ::primer::internal::Concatenate;
  if (max_iterations < 1) {
    if (why) *why = Concatenate("ActiveSetQpOptions: max_iterations = ", max_iterations,
                                ", must be >= 1");
    return false;
  }
  if (!(feasibility_tolerance > 0.0)) {
    if (why) *why = Concatenate("ActiveSetQpOptions: feasibility_tolerance = ",
                                feasibility_tolerance, ", must be > 0");
    return false;
  }
  return true;
}

void ActiveSetQpSolver::Solve(const DenseQp& qp, const ActiveSetQpOptions& options,
                              QpResult* result) {
  PRIMER_DEMAND(result != nullptr);
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  const Eigen::Vector3i sizes = CheckQpSizes(qp, "ActiveSetQpSolver");
  const int n = sizes[0], me = sizes[1], mg = sizes[2];
  *result = QpResult{};
  result->iterations = 0;

  // Rows nᵢᵀ d ≥ cᵢ: A d = b; -d_j ≥ -u_j; d_j ≥ l_j; -G d ≥ -h.
  int m = me + mg;
  for (int j = 0; j < n; ++j) m += std::isfinite(qp.upper[j]) + std::isfinite(qp.lower[j]);
  normals_.setZero(n, m);
  rhs_.resize(m);
  kind_.resize(m);
  std::vector<int> origin(m);
  int row = 0;
  for (int i = 0; i < me; ++i, ++row) {
    normals_.col(row) = qp.equality_matrix.row(i).transpose();
    rhs_[row] = qp.equality_rhs[i];
    kind_[row] = kEquality;
    origin[row] = i;
  }
  for (int j = 0; j < n; ++j) {
    if (std::isfinite(qp.upper[j])) {
      normals_(j, row) = -1.0;
      rhs_[row] = -qp.upper[j];
      kind_[row] = kUpper;
      origin[row++] = j;
    }
    if (std::isfinite(qp.lower[j])) {
      normals_(j, row) = 1.0;
      rhs_[row] = qp.lower[j];
      kind_[row] = kLower;
      origin[row++] = j;
    }
  }
  for (int i = 0; i < mg; ++i, ++row) {
    normals_.col(row) = -qp.inequality_matrix.row(i).transpose();
    rhs_[row] = -qp.inequality_upper[i];
    kind_[row] = kGeneral;
    origin[row] = i;
  }
  if (!qp.hessian.allFinite() || !qp.gradient.allFinite() || !normals_.allFinite() ||
      (m > 0 && rhs_.hasNaN())) {
    result->termination = Termination::kNumericalFailure;
    return;
  }
  norms_ = normals_.colwise().norm().transpose();
  double rhs_scale = 0.0;
  for (int i = 0; i < m; ++i) {
    if (std::isfinite(rhs_[i])) rhs_scale = std::max(rhs_scale, std::abs(rhs_[i]));
  }
  const double tolerance = options.feasibility_tolerance * (1.0 + rhs_scale);

  // H = L Lᵀ, J = L⁻ᵀ (J Jᵀ = H⁻¹), x = -H⁻¹ g.
  const Eigen::LLT<MatrixX> llt(qp.hessian);
  if (llt.info() != Eigen::Success) {
    result->termination = Termination::kNumericalFailure;
    return;
  }
  j_.setIdentity(n, n);
  llt.matrixU().solveInPlace(j_);
  x_ = llt.solve(-qp.gradient);
  r_.setZero(n, n);
  u_.setZero(n);
  d_.resize(n);
  z_.resize(n);
  dual_.resize(n);
  active_.clear();
  std::vector<double> sign;  // per active row: the direction it was added with (equalities)
  is_active_.assign(m, 0);
  int q = 0;

  // Adds row p (normal s nₚ, d = Jᵀ s nₚ) to the active set: Givens rotations zero d below q.
  auto add = [&](int p, double s, double multiplier) {
    for (int j = n - 1; j > q; --j) {
      const double a = d_[j - 1], b = d_[j];
      if (b == 0.0) continue;
      const double h = std::hypot(a, b), c = a / h, sn = b / h;
      d_[j - 1] = h;
      d_[j] = 0.0;
      for (int i = 0; i < n; ++i) {
        const double x0 = j_(i, j - 1), x1 = j_(i, j);
        j_(i, j - 1) = c * x0 + sn * x1;
        j_(i, j) = -sn * x0 + c * x1;
      }
    }
    r_.col(q).head(q + 1) = d_.head(q + 1);
    u_[q] = multiplier;
    active_.push_back(p);
    sign.push_back(s);
    is_active_[p] = 1;
    ++q;
  };
  // Drops the active row at position l: shift R's columns, restore its triangle.
  auto drop = [&](int l) {
    is_active_[active_[l]] = 0;
    for (int k = l; k + 1 < q; ++k) {
      r_.col(k).head(q) = r_.col(k + 1).head(q);
      u_[k] = u_[k + 1];
    }
    r_.col(q - 1).setZero();
    u_[q - 1] = 0.0;
    active_.erase(active_.begin() + l);
    sign.erase(sign.begin() + l);
    --q;
    for (int j = l; j < q; ++j) {
      const double a = r_(j, j), b = r_(j + 1, j);
      if (b == 0.0) continue;
      const double h = std::hypot(a, b), c = a / h, sn = b / h;
      for (int k = j; k < q; ++k) {
        const double r0 = r_(j, k), r1 = r_(j + 1, k);
        r_(j, k) = c * r0 + sn * r1;
        r_(j + 1, k) = -sn * r0 + c * r1;
      }
      r_(j + 1, j) = 0.0;
      for (int i = 0; i < n; ++i) {
        const double x0 = j_(i, j), x1 = j_(i, j + 1);
        j_(i, j) = c * x0 + sn * x1;
        j_(i, j + 1) = -sn * x0 + c * x1;
      }
    }
  };

  constexpr double kDependent = 1e-12;  // ‖d₂‖ / ‖d‖ below this: nₚ in the active span
  Termination termination = Termination::kNotRun;
  while (termination == Termination::kNotRun) {
    // The most violated row, relative to its normal's length.
    slack_.noalias() = normals_.transpose() * x_;
    slack_ -= rhs_;
    int p = -1;
    double best = 0.0;
    for (int i = 0; i < m; ++i) {
      if (is_active_[i]) continue;
      const double violation = kind_[i] == kEquality ? std::abs(slack_[i]) : -slack_[i];
      if (!(violation > tolerance)) continue;
      const double score = norms_[i] > 0.0 ? violation / norms_[i] : kInf;
      if (score > best) {
        best = score;
        p = i;
      }
    }
    if (p < 0) {
      termination = Termination::kConverged;
      break;
    }
    if (!(norms_[p] > 0.0)) {  // 0 ≥ c with c > 0
      termination = Termination::kInfeasible;
      break;
    }
    const double s = (kind_[p] == kEquality && slack_[p] > 0.0) ? -1.0 : 1.0;
    double multiplier = 0.0;
    for (;;) {
      if (result->iterations >= options.max_iterations) {
        termination = Termination::kIterationLimit;
        break;
      }
      d_.noalias() = j_.transpose() * normals_.col(p);
      d_ *= s;
      const int free = n - q;
      z_.noalias() = j_.rightCols(free) * d_.tail(free);
      if (q > 0) {
        dual_.head(q) = r_.topLeftCorner(q, q).triangularView<Eigen::Upper>().solve(d_.head(q));
      }
      // Partial step: the first active inequality whose multiplier reaches 0.
      double t1 = kInf;
      int l = -1;
      for (int j = 0; j < q; ++j) {
        if (kind_[active_[j]] == kEquality || !(dual_[j] > 0.0)) continue;
        const double ratio = u_[j] / dual_[j];
        if (ratio < t1) {
          t1 = ratio;
          l = j;
        }
      }
      // Full step: row p becomes active.
      const double d2 = free > 0 ? d_.tail(free).squaredNorm() : 0.0;
      const bool dependent = !(d2 > kDependent * kDependent * d_.squaredNorm());
      const double violation = s * (normals_.col(p).dot(x_) - rhs_[p]);  // < 0
      const double t2 = dependent ? kInf : -violation / d2;               // zᵀ s nₚ = ‖d₂‖²
      if (!(t1 < kInf) && !(t2 < kInf)) {
        termination = Termination::kInfeasible;
        break;
      }
      const double t = std::min(t1, t2);
      if (q > 0) u_.head(q) -= t * dual_.head(q);
      multiplier += t;
      ++result->iterations;
      if (t2 < kInf) x_.noalias() += t * z_;
      if (t2 <= t1) {
        add(p, s, multiplier);
        break;
      }
      drop(l);
    }
  }

  result->termination = termination;
  result->d = x_;
  result->y = VectorX::Zero(me);
  result->z_lower = VectorX::Zero(n);
  result->z_upper = VectorX::Zero(n);
  result->lambda = VectorX::Zero(mg);
  VectorX stationarity = qp.hessian * x_ + qp.gradient;
  for (int j = 0; j < q; ++j) {
    const int i = active_[j];
    const double value = u_[j] * sign[j];
    stationarity.noalias() -= value * normals_.col(i);
    switch (kind_[i]) {
      case kEquality:
        result->y[origin[i]] = -value;
        break;
      case kUpper:
        result->z_upper[origin[i]] = value;
        break;
      case kLower:
        result->z_lower[origin[i]] = value;
        break;
      default:
        result->lambda[origin[i]] = value;
        break;
    }
  }
  result->dual_residual = n ? stationarity.lpNorm<Eigen::Infinity>() : 0.0;
  slack_.noalias() = normals_.transpose() * x_;
  slack_ -= rhs_;
  double primal = 0.0;
  for (int i = 0; i < m; ++i) {
    primal = std::max(primal, kind_[i] == kEquality ? std::abs(slack_[i]) : -slack_[i]);
  }
  result->primal_residual = primal;
}

}  // namespace primer::control
