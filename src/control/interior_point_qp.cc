#include "control/interior_point_qp.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <amd.h>
// ldl.h has no extern "C" guard of its own.
extern "C" {
#include <ldl.h>
}

#include "common/error.h"

namespace primer::control {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

double InfNorm(const VectorX& v) { return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0; }

// Largest step in (0, 1] keeping v + a dv > 0, times the fraction to the boundary.
double StepToBoundary(const VectorX& v, const VectorX& dv, double fraction) {
  double alpha = 1.0;
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (dv[i] < 0.0) alpha = std::min(alpha, -fraction * v[i] / dv[i]);
  }
  return alpha;
}

// Position of entry (row, col) in a compressed column matrix; -1 if not structural.
int Position(const Eigen::SparseMatrix<double>& m, int row, int col) {
  const int* begin = m.innerIndexPtr() + m.outerIndexPtr()[col];
  const int* end = m.innerIndexPtr() + m.outerIndexPtr()[col + 1];
  const int* it = std::lower_bound(begin, end, row);
  return (it != end && *it == row) ? static_cast<int>(it - m.innerIndexPtr()) : -1;
}

}  // namespace

bool QpOptions::IsValid(std::string* why) const {
  using ::primer::internal::Concatenate;
  auto fail = [why](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (max_iterations < 1) {
    return fail(Concatenate("QpOptions: max_iterations = ", max_iterations, ", must be >= 1"));
  }
  if (!(tolerance > 0.0)) {
    return fail(Concatenate("QpOptions: tolerance = ", tolerance, ", must be > 0"));
  }
  if (!(primal_regularization >= 0.0) || !(dual_regularization >= 0.0)) {
    return fail(Concatenate("QpOptions: primal_regularization = ", primal_regularization,
                            ", dual_regularization = ", dual_regularization, ", must be >= 0"));
  }
  if (refinement_steps < 0) {
    return fail(Concatenate("QpOptions: refinement_steps = ", refinement_steps, ", must be >= 0"));
  }
  if (!(infeasibility_multiplier > 0.0)) {
    return fail(Concatenate("QpOptions: infeasibility_multiplier = ", infeasibility_multiplier,
                            ", must be > 0"));
  }
  return true;
}

void InteriorPointQpSolver::AnalysePattern() {
  const int n = static_cast<int>(kkt_.rows());
  const int* ap = kkt_.outerIndexPtr();
  const int* ai = kkt_.innerIndexPtr();
  pattern_outer_.assign(ap, ap + n + 1);
  pattern_inner_.assign(ai, ai + kkt_.nonZeros());
  perm_.resize(n);
  perm_inv_.resize(n);
  double control[AMD_CONTROL];
  double info[AMD_INFO];
  amd_defaults(control);
  const int status = amd_order(n, ap, ai, perm_.data(), control, info);
  PRIMER_DEMAND(status == AMD_OK || status == AMD_OK_BUT_JUMBLED);
  lp_.resize(n + 1);
  parent_.resize(n);
  lnz_.resize(n);
  flag_.resize(n);
  ldl_symbolic(n, pattern_outer_.data(), pattern_inner_.data(), lp_.data(), parent_.data(),
               lnz_.data(), flag_.data(), perm_.data(), perm_inv_.data());
  li_.resize(std::max(1, lp_[n]));
  lx_.resize(std::max(1, lp_[n]));
  diag_.resize(n);
  y_work_.resize(n);
  pattern_work_.resize(n);
  permuted_.resize(n);
}

bool InteriorPointQpSolver::Factor(int n) {
  const int done = ldl_numeric(n, pattern_outer_.data(), pattern_inner_.data(), kkt_.valuePtr(),
                               lp_.data(), parent_.data(), lnz_.data(), li_.data(), lx_.data(),
                               diag_.data(), y_work_.data(), pattern_work_.data(), flag_.data(),
                               perm_.data(), perm_inv_.data());
  if (done != n) return false;
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(diag_[i])) return false;
  }
  return true;
}

void InteriorPointQpSolver::SolveFactored(VectorX* x) const {
  const int n = static_cast<int>(x->size());
  // ldl_* take non-const pointers but do not modify the factors.
  auto* self = const_cast<InteriorPointQpSolver*>(this);
  ldl_perm(n, permuted_.data(), x->data(), self->perm_.data());
  ldl_lsolve(n, permuted_.data(), self->lp_.data(), self->li_.data(), self->lx_.data());
  ldl_dsolve(n, permuted_.data(), self->diag_.data());
  ldl_ltsolve(n, permuted_.data(), self->lp_.data(), self->li_.data(), self->lx_.data());
  ldl_permt(n, x->data(), permuted_.data(), self->perm_.data());
}

void InteriorPointQpSolver::Solve(const SparseQp& qp, const QpOptions& options, QpResult* result) {
  PRIMER_DEMAND(result != nullptr);
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  const Eigen::Vector3i sizes = CheckQpSizes(qp, "InteriorPointQpSolver");
  const int n = sizes[0], me = sizes[1], mg = sizes[2];
  *result = QpResult{};
  const auto start = Clock::now();

  // C d ≤ e: finite upper bounds (+d_j), finite lower bounds (-d_j), then G.
  std::vector<int> box_var;
  std::vector<double> box_sign;
  std::vector<double> e_values;
  for (int j = 0; j < n; ++j) {
    if (std::isfinite(qp.upper[j])) {
      box_var.push_back(j);
      box_sign.push_back(1.0);
      e_values.push_back(qp.upper[j]);
    }
  }
  for (int j = 0; j < n; ++j) {
    if (std::isfinite(qp.lower[j])) {
      box_var.push_back(j);
      box_sign.push_back(-1.0);
      e_values.push_back(-qp.lower[j]);
    }
  }
  const int mb = static_cast<int>(box_var.size());
  const int m = mb + mg;
  VectorX e(m);
  for (int i = 0; i < mb; ++i) e[i] = e_values[i];
  if (mg) e.tail(mg) = qp.inequality_upper;
  const Eigen::SparseMatrix<double, Eigen::RowMajor> g_rows = qp.inequality_matrix;
  auto apply_c = [&](const VectorX& d, VectorX* out) {
    for (int i = 0; i < mb; ++i) (*out)[i] = box_sign[i] * d[box_var[i]];
    if (mg) out->tail(mg).noalias() = g_rows * d;
  };
  auto apply_ct = [&](const VectorX& v, VectorX* out) {
    out->setZero();
    for (int i = 0; i < mb; ++i) (*out)[box_var[i]] += box_sign[i] * v[i];
    if (mg) out->noalias() += g_rows.transpose() * v.tail(mg);
  };

  // KKT pattern, unknowns (Δd, Δλ_G, Δy): H + δ_p I (+ W on the bounded diagonal), G and Gᵀ
  // with -W_G⁻¹ on its diagonal, A and Aᵀ with -δ_d I. The rows of G stay in the system
  // instead of adding Gᵀ W G to H: as W spans 1e±20 near the solution, Gᵀ W G loses H to
  // cancellation (measured on a condensed Bryson–Denham QP: the dual residual stalled at 1e-7).
  const int nk = n + mg + me;
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(qp.hessian.nonZeros() + 2 * qp.inequality_matrix.nonZeros() +
                   2 * qp.equality_matrix.nonZeros() + nk);
  for (int j = 0; j < n; ++j) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(qp.hessian, j); it; ++it) {
      triplets.emplace_back(static_cast<int>(it.row()), j, it.value());
    }
    triplets.emplace_back(j, j, options.primal_regularization);
  }
  for (int r = 0; r < mg; ++r) {
    for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(g_rows, r); it; ++it) {
      triplets.emplace_back(n + r, static_cast<int>(it.col()), it.value());
      triplets.emplace_back(static_cast<int>(it.col()), n + r, it.value());
    }
    triplets.emplace_back(n + r, n + r, 0.0);  // -1/W_G, set per iteration
  }
  for (int j = 0; j < (me ? n : 0); ++j) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(qp.equality_matrix, j); it; ++it) {
      triplets.emplace_back(n + mg + static_cast<int>(it.row()), j, it.value());
      triplets.emplace_back(j, n + mg + static_cast<int>(it.row()), it.value());
    }
  }
  for (int i = 0; i < me; ++i) {
    triplets.emplace_back(n + mg + i, n + mg + i, -options.dual_regularization);
  }
  kkt_.resize(nk, nk);
  kkt_.setFromTriplets(triplets.begin(), triplets.end());
  kkt_.makeCompressed();
  const bool same_pattern =
      static_cast<int>(pattern_outer_.size()) == nk + 1 &&
      std::equal(pattern_outer_.begin(), pattern_outer_.end(), kkt_.outerIndexPtr()) &&
      static_cast<int>(pattern_inner_.size()) == kkt_.nonZeros() &&
      std::equal(pattern_inner_.begin(), pattern_inner_.end(), kkt_.innerIndexPtr());
  if (!same_pattern) {
    AnalysePattern();
    result->symbolic_factorizations = 1;
  }
  kkt_base_values_.assign(kkt_.valuePtr(), kkt_.valuePtr() + kkt_.nonZeros());
  std::vector<int> diag_pos(n + mg);
  for (int j = 0; j < n + mg; ++j) diag_pos[j] = Position(kkt_, j, j);
  // The unregularized matrix times v, for iterative refinement.
  auto kkt_times = [&](const VectorX& v, const VectorX& w_diag, VectorX* out) {
    out->head(n).noalias() = qp.hessian * v.head(n);
    for (int i = 0; i < mb; ++i) (*out)[box_var[i]] += w_diag[i] * v[box_var[i]];
    if (mg) {
      out->head(n).noalias() += g_rows.transpose() * v.segment(n, mg);
      out->segment(n, mg).noalias() = g_rows * v.head(n);
      out->segment(n, mg) -= v.segment(n, mg).cwiseQuotient(w_diag.tail(mg));
    }
    if (me) {
      out->head(n).noalias() += qp.equality_matrix.transpose() * v.tail(me);
      out->tail(me).noalias() = qp.equality_matrix * v.head(n);
    }
  };
  auto factor = [&](const VectorX& w_diag) {
    const auto factor_start = Clock::now();
    double* values = kkt_.valuePtr();
    std::copy(kkt_base_values_.begin(), kkt_base_values_.end(), values);
    for (int i = 0; i < mb; ++i) values[diag_pos[box_var[i]]] += w_diag[i];
    for (int r = 0; r < mg; ++r) values[diag_pos[n + r]] = -1.0 / w_diag[mb + r];
    const bool ok = Factor(nk);
    result->factor_time_s += Seconds(factor_start);
    return ok;
  };
  auto solve = [&](const VectorX& rhs, const VectorX& w_diag, VectorX* x) {
    *x = rhs;
    SolveFactored(x);
    VectorX residual(nk), correction(nk);
    for (int k = 0; k < options.refinement_steps; ++k) {
      kkt_times(*x, w_diag, &residual);
      correction = rhs - residual;
      SolveFactored(&correction);
      *x += correction;
    }
  };
  // C_boxᵀ v_box (the bound rows of C only).
  auto apply_box_t = [&](const VectorX& v, VectorX* out) {
    out->setZero();
    for (int i = 0; i < mb; ++i) (*out)[box_var[i]] += box_sign[i] * v[i];
  };

  VectorX d = VectorX::Zero(n), y = VectorX::Zero(me), s(m), lambda(m);
  VectorX w(m), cd(m), rhs(nk), sol(nk), ctv(n);
  // Starting point (Mehrotra's heuristic): d, y from the KKT system with W = I and the
  // inequalities as a penalty, then slacks and multipliers shifted into the interior.
  w.setOnes();
  if (!factor(w)) {
    result->termination = Termination::kNumericalFailure;
    return;
  }
  apply_box_t(e, &ctv);
  rhs.head(n) = -qp.gradient + ctv;
  if (mg) rhs.segment(n, mg) = e.tail(mg);
  if (me) rhs.tail(me) = qp.equality_rhs;
  solve(rhs, w, &sol);
  d = sol.head(n);
  apply_c(d, &cd);
  s = e - cd;
  lambda = s.cwiseAbs().cwiseMax(1e-8 * (1.0 + InfNorm(e)));
  if (m > 0) {
    const double shift_s = std::max(-1.5 * s.minCoeff(), 0.0);
    s.array() += shift_s;
    const double sl = s.dot(lambda);
    s.array() += std::max(0.5 * sl / lambda.sum(), 1e-12);
    lambda.array() += std::max(0.5 * sl / s.sum(), 1e-12);
  }

  const double g_scale = 1.0 + InfNorm(qp.gradient);
  const double b_scale = 1.0 + InfNorm(qp.equality_rhs);
  const double e_scale = 1.0 + InfNorm(e);
  VectorX r_d(n), r_e(me), r_i(m), r_c(m), ds(m), dlambda(m), ds_aff(m), dl_aff(m), dd(n), dy(me);
  for (int iteration = 0;; ++iteration) {
    // Residuals.
    r_d.noalias() = qp.hessian * d;
    r_d += qp.gradient;
    if (me) r_d.noalias() += qp.equality_matrix.transpose() * y;
    apply_ct(lambda, &ctv);
    r_d += ctv;
    if (me) {
      r_e.noalias() = qp.equality_matrix * d;
      r_e -= qp.equality_rhs;
    }
    apply_c(d, &cd);
    r_i = cd + s - e;
    const double mu = m ? s.dot(lambda) / m : 0.0;
    result->iterations = iteration;
    result->dual_residual = InfNorm(r_d);
    result->primal_residual = std::max(InfNorm(r_e), m ? (cd - e).cwiseMax(0.0).maxCoeff() : 0.0);
    if (!std::isfinite(result->dual_residual) || !std::isfinite(result->primal_residual) ||
        !std::isfinite(mu)) {
      result->termination = Termination::kNumericalFailure;
      break;
    }
    if (InfNorm(r_d) <= options.tolerance * g_scale &&
        InfNorm(r_e) <= options.tolerance * b_scale &&
        InfNorm(r_i) <= options.tolerance * e_scale && mu <= options.tolerance * g_scale) {
      result->termination = Termination::kConverged;
      break;
    }
    // Farkas certificate: large multipliers with Aᵀŷ + Cᵀλ̂ ≈ 0 and bᵀŷ + eᵀλ̂ < 0.
    const double multiplier_norm = std::max(InfNorm(y), InfNorm(lambda));
    if (multiplier_norm > options.infeasibility_multiplier * g_scale) {
      const VectorX y_hat = y / multiplier_norm;
      const VectorX l_hat = lambda / multiplier_norm;
      VectorX certificate(n);
      apply_ct(l_hat, &certificate);
      if (me) certificate.noalias() += qp.equality_matrix.transpose() * y_hat;
      const double gap = (me ? qp.equality_rhs.dot(y_hat) : 0.0) + e.dot(l_hat);
      if (InfNorm(certificate) <= 1e-6 && gap < -1e-6 * std::max(b_scale, e_scale) / g_scale) {
        result->termination = Termination::kInfeasible;
        break;
      }
    }
    if (iteration >= options.max_iterations) {
      result->termination = Termination::kIterationLimit;
      break;
    }
    w = lambda.cwiseQuotient(s);
    if (!factor(w)) {
      result->termination = Termination::kNumericalFailure;
      break;
    }
    // Δλ = S⁻¹(Λ r_i - r_c) + W C Δd;  Δs = -r_i - C Δd.
    auto direction = [&](const VectorX& rc) {
      const VectorX t = (lambda.cwiseProduct(r_i) - rc).cwiseQuotient(s);
      apply_box_t(t, &ctv);
      rhs.head(n) = -r_d - ctv;
      if (mg) rhs.segment(n, mg) = -t.tail(mg).cwiseQuotient(w.tail(mg));
      if (me) rhs.tail(me) = -r_e;
      solve(rhs, w, &sol);
      dd = sol.head(n);
      dy = sol.tail(me);
      apply_c(dd, &cd);
      ds = -r_i - cd;
      dlambda.head(mb) = t.head(mb) + w.head(mb).cwiseProduct(cd.head(mb));
      if (mg) dlambda.tail(mg) = sol.segment(n, mg);
    };
    // Predictor (affine scaling).
    r_c = s.cwiseProduct(lambda);
    direction(r_c);
    double alpha = std::min(StepToBoundary(s, ds, 1.0), StepToBoundary(lambda, dlambda, 1.0));
    double sigma = 0.0;
    if (m > 0) {
      const double mu_aff = (s + alpha * ds).dot(lambda + alpha * dlambda) / m;
      sigma = std::pow(mu_aff / mu, 3);
      ds_aff = ds;
      dl_aff = dlambda;
      // Corrector: centring plus the second-order term.
      r_c = s.cwiseProduct(lambda) + ds_aff.cwiseProduct(dl_aff);
      r_c.array() -= sigma * mu;
      direction(r_c);
      alpha = std::min(StepToBoundary(s, ds, 0.995), StepToBoundary(lambda, dlambda, 0.995));
    }
    d += alpha * dd;
    if (me) y += alpha * dy;
    s += alpha * ds;
    lambda += alpha * dlambda;
  }
  result->d = d;
  result->y = y;
  result->z_lower = VectorX::Zero(n);
  result->z_upper = VectorX::Zero(n);
  for (int i = 0; i < mb; ++i) {
    (box_sign[i] > 0 ? result->z_upper : result->z_lower)[box_var[i]] = lambda[i];
  }
  result->lambda = lambda.tail(mg);
  (void)start;
}

}  // namespace primer::control
