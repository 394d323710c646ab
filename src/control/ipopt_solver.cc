#include "control/ipopt_solver.h"

#include <chrono>
#include <cmath>
#include <vector>

#include "common/error.h"

#ifdef PRIMER_HAVE_IPOPT
#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#endif

namespace primer::control {

std::string_view ToString(IpoptHessian hessian) {
  switch (hessian) {
    case IpoptHessian::kGaussNewton:
      return "gauss_newton";
    case IpoptHessian::kLimitedMemory:
      return "limited_memory";
  }
  PRIMER_DEMAND(false);
  return {};
}

IpoptHessian IpoptHessianFromString(std::string_view text) {
  if (text == "gauss_newton") return IpoptHessian::kGaussNewton;
  if (text == "limited_memory") return IpoptHessian::kLimitedMemory;
  PRIMER_THROW("IpoptHessian: '", std::string(text),
               "' is not one of gauss_newton, limited_memory");
}

bool IpoptOptions::IsValid(std::string* why) const {
  using ::primer::internal::Concatenate;
  auto fail = [why](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (!(tolerance > 0.0)) return fail(Concatenate("IpoptOptions: tolerance = ", tolerance, ", must be > 0"));
  if (!(constraint_tolerance > 0.0)) {
    return fail(Concatenate("IpoptOptions: constraint_tolerance = ", constraint_tolerance,
                            ", must be > 0"));
  }
  if (max_iterations < 1) {
    return fail(Concatenate("IpoptOptions: max_iterations = ", max_iterations, ", must be >= 1"));
  }
  if (!(max_time_s > 0.0)) return fail(Concatenate("IpoptOptions: max_time_s = ", max_time_s, ", must be > 0"));
  if (print_level < 0 || print_level > 12) {
    return fail(Concatenate("IpoptOptions: print_level = ", print_level, ", must be in [0, 12]"));
  }
  return true;
}

#ifdef PRIMER_HAVE_IPOPT
namespace {

using Ipopt::Index;
using Ipopt::Number;

constexpr double kIpoptInfinity = 1e19;  // IPOPT's default nlp_{lower,upper}_bound_inf

// The transcription as an IPOPT TNLP. Evaluates the transcription (with Jacobians) once per
// new x and answers f, ∇f, g, J_g and the Gauss–Newton Hessian from that evaluation.
class TranscriptionNlp : public Ipopt::TNLP {
 public:
  TranscriptionNlp(HermiteSimpsonTranscription* t, const VectorX& z0, SolveSummary* summary)
      : t_(*t), z0_(z0), summary_(summary) {
    const Eigen::SparseMatrix<double> g = t_.inequality_matrix().ToSparse();
    rate_ = g;
    // The Gauss–Newton Hessian's pattern: J_Rᵀ J_R of the structural pattern, lower triangle.
    Eigen::SparseMatrix<double> pattern = t_.residual_jacobian().ToSparse();
    for (int i = 0; i < pattern.nonZeros(); ++i) pattern.valuePtr()[i] = 1.0;
    const Eigen::SparseMatrix<double> h = Eigen::SparseMatrix<double>(pattern.transpose()) * pattern;
    for (int j = 0; j < h.outerSize(); ++j) {
      for (Eigen::SparseMatrix<double>::InnerIterator it(h, j); it; ++it) {
        if (it.row() >= j) {
          hess_rows_.push_back(static_cast<int>(it.row()));
          hess_cols_.push_back(j);
        }
      }
    }
  }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = t_.num_variables();
    m = t_.num_constraints() + t_.num_inequalities();
    nnz_jac_g = 0;
    for (const auto& b : t_.constraint_jacobian().blocks) nnz_jac_g += static_cast<Index>(b.value.size());
    for (const auto& b : t_.inequality_matrix().blocks) nnz_jac_g += static_cast<Index>(b.value.size());
    nnz_h_lag = static_cast<Index>(hess_rows_.size());
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l,
                       Number* g_u) override {
    for (Index i = 0; i < n; ++i) {
      x_l[i] = std::isfinite(t_.variable_lower()[i]) ? t_.variable_lower()[i] : -kIpoptInfinity;
      x_u[i] = std::isfinite(t_.variable_upper()[i]) ? t_.variable_upper()[i] : kIpoptInfinity;
    }
    const int mc = t_.num_constraints();
    for (Index i = 0; i < m; ++i) {
      g_l[i] = i < mc ? 0.0 : -kIpoptInfinity;
      g_u[i] = i < mc ? 0.0 : t_.inequality_upper()[i - mc];
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index,
                          bool init_lambda, Number*) override {
    if (!init_x || init_z || init_lambda) return false;
    for (Index i = 0; i < n; ++i) x[i] = z0_[i];
    return true;
  }

  bool eval_f(Index n, const Number* x, bool new_x, Number& obj_value) override {
    if (!Update(n, x, new_x)) return false;
    obj_value = t_.Cost();
    return true;
  }

  bool eval_grad_f(Index n, const Number* x, bool new_x, Number* grad_f) override {
    if (!Update(n, x, new_x)) return false;
    Eigen::Map<VectorX>(grad_f, n).noalias() = j_r_.transpose() * t_.residuals();
    return true;
  }

  bool eval_g(Index n, const Number* x, bool new_x, Index m, Number* g) override {
    if (!Update(n, x, new_x)) return false;
    Eigen::Map<VectorX> out(g, m);
    const int mc = t_.num_constraints();
    out.head(mc) = t_.constraint_values();
    if (m > mc) out.tail(m - mc).noalias() = rate_ * Eigen::Map<const VectorX>(x, n);
    return true;
  }

  bool eval_jac_g(Index n, const Number* x, bool new_x, Index, Index, Index* i_row, Index* j_col,
                  Number* values) override {
    const int mc = t_.num_constraints();
    if (values == nullptr) {
      Index k = 0;
      auto structure = [&](const BlockSparseMatrix& m, int row_offset) {
        for (const auto& b : m.blocks) {
          for (Eigen::Index c = 0; c < b.value.cols(); ++c) {
            for (Eigen::Index r = 0; r < b.value.rows(); ++r) {
              i_row[k] = row_offset + b.row + static_cast<Index>(r);
              j_col[k] = b.col + static_cast<Index>(c);
              ++k;
            }
          }
        }
      };
      structure(t_.constraint_jacobian(), 0);
      structure(t_.inequality_matrix(), mc);
      return true;
    }
    if (!Update(n, x, new_x)) return false;
    Index k = 0;
    for (const BlockSparseMatrix* m : {&t_.constraint_jacobian(), &t_.inequality_matrix()}) {
      for (const auto& b : m->blocks) {
        Eigen::Map<MatrixX>(values + k, b.value.rows(), b.value.cols()) = b.value;
        k += static_cast<Index>(b.value.size());
      }
    }
    return true;
  }

  bool eval_h(Index n, const Number* x, bool new_x, Number obj_factor, Index, const Number*, bool,
              Index, Index* i_row, Index* j_col, Number* values) override {
    if (values == nullptr) {
      for (size_t k = 0; k < hess_rows_.size(); ++k) {
        i_row[k] = hess_rows_[k];
        j_col[k] = hess_cols_[k];
      }
      return true;
    }
    if (!Update(n, x, new_x)) return false;
    const Eigen::SparseMatrix<double> h = Eigen::SparseMatrix<double>(j_r_.transpose()) * j_r_;
    for (size_t k = 0; k < hess_rows_.size(); ++k) {
      values[k] = obj_factor * h.coeff(hess_rows_[k], hess_cols_[k]);
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*,
                         const Number*, Index, const Number*, const Number*, Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    solution_ = Eigen::Map<const VectorX>(x, n);
  }

  const VectorX& solution() const { return solution_; }

 private:
  bool Update(Index n, const Number* x, bool new_x) {
    if (new_x || !evaluated_) {
      const auto start = std::chrono::steady_clock::now();
      t_.Evaluate(Eigen::Map<const VectorX>(x, n), true);
      j_r_ = t_.residual_jacobian().ToSparse();
      summary_->evaluation_time_s +=
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      evaluated_ = true;
    }
    return std::isfinite(t_.Cost()) && t_.constraint_values().allFinite();
  }

  HermiteSimpsonTranscription& t_;
  VectorX z0_, solution_;
  SolveSummary* summary_;
  Eigen::SparseMatrix<double> rate_, j_r_;
  std::vector<int> hess_rows_, hess_cols_;
  bool evaluated_ = false;
};

}  // namespace
#endif

bool HaveIpopt() {
#ifdef PRIMER_HAVE_IPOPT
  return true;
#else
  return false;
#endif
}

SolveSummary SolveWithIpopt(const IpoptOptions& options, HermiteSimpsonTranscription* transcription,
                            Eigen::Ref<VectorX> z) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(transcription != nullptr, "SolveWithIpopt: transcription is null");
  PRIMER_THROW_UNLESS(z.size() == transcription->num_variables(), "SolveWithIpopt: z has size ",
                      z.size(), ", expected ", transcription->num_variables());
  PRIMER_THROW_UNLESS(HaveIpopt(), "SolveWithIpopt: this build has no IPOPT (pkg-config ipopt "
                                   "was not found at configure time)");
  SolveSummary summary;
  summary.backend = "ipopt";
  summary.constraint_tolerance = options.constraint_tolerance;
  summary.evaluation_time_s = 0.0;
#ifdef PRIMER_HAVE_IPOPT
  const auto start = std::chrono::steady_clock::now();
  transcription->Evaluate(z, true);
  summary.initial_cost = transcription->Cost();
  Ipopt::SmartPtr<TranscriptionNlp> nlp = new TranscriptionNlp(transcription, z, &summary);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", options.print_level);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetNumericValue("tol", options.tolerance);
  app->Options()->SetNumericValue("constr_viol_tol", options.constraint_tolerance);
  // IPOPT relaxes every bound (and equality, g_l = g_u) by 1e-8 by default, which leaves defects
  // of 1e-8 at "success"; the defects are to hold exactly.
  app->Options()->SetNumericValue("bound_relax_factor", 0.0);
  app->Options()->SetIntegerValue("max_iter", options.max_iterations);
  app->Options()->SetNumericValue("max_cpu_time", options.max_time_s);
  app->Options()->SetStringValue("hessian_approximation",
                                 options.hessian == IpoptHessian::kGaussNewton ? "exact"
                                                                               : "limited-memory");
  Ipopt::ApplicationReturnStatus status = app->Initialize();
  if (status == Ipopt::Solve_Succeeded) status = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(nlp));
  summary.backend_status = static_cast<int>(status);
  if (Ipopt::IsValid(app->Statistics())) summary.iterations = app->Statistics()->IterationCount();
  if (nlp->solution().size() == z.size()) z = nlp->solution();
  transcription->Evaluate(z, false);
  summary.cost = transcription->Cost();
  summary.max_defect = transcription->MaxConstraintViolation();
  summary.max_bound_violation = transcription->MaxBoundViolation(z);
  switch (status) {
    case Ipopt::Solve_Succeeded:
      // Re-check the constraints before calling it converged (STYLE §3).
      summary.termination = summary.max_defect <= options.constraint_tolerance
                                ? Termination::kConverged
                                : Termination::kNumericalFailure;
      summary.message = "Solve_Succeeded";
      break;
    case Ipopt::Solved_To_Acceptable_Level:
      // Only IPOPT's looser acceptable_tol was met: not converged to the requested tolerance.
      summary.termination = Termination::kNoProgress;
      summary.message = "Solved_To_Acceptable_Level";
      break;
    case Ipopt::Infeasible_Problem_Detected:
      summary.termination = Termination::kInfeasible;
      summary.message = "Infeasible_Problem_Detected";
      break;
    case Ipopt::Maximum_Iterations_Exceeded:
      summary.termination = Termination::kIterationLimit;
      summary.message = "Maximum_Iterations_Exceeded";
      break;
    case Ipopt::Maximum_CpuTime_Exceeded:
      summary.termination = Termination::kIterationLimit;
      summary.time_limit_reached = true;
      summary.message = "Maximum_CpuTime_Exceeded";
      break;
#if defined(IPOPT_VERSION_MAJOR) && (IPOPT_VERSION_MAJOR > 3 || IPOPT_VERSION_MINOR >= 14)
    case Ipopt::Maximum_WallTime_Exceeded:
      summary.termination = Termination::kIterationLimit;
      summary.time_limit_reached = true;
      summary.message = "Maximum_WallTime_Exceeded";
      break;
#endif
    case Ipopt::Search_Direction_Becomes_Too_Small:
      summary.termination = Termination::kNoProgress;
      summary.message = "Search_Direction_Becomes_Too_Small";
      break;
    default:
      summary.termination = Termination::kNumericalFailure;
      summary.message = "IPOPT status " + std::to_string(static_cast<int>(status));
      break;
  }
  summary.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
#endif
  return summary;
}

}  // namespace primer::control
