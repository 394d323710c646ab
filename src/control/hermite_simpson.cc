#include "control/hermite_simpson.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/error.h"

namespace primer::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Fails with a message naming the field; used by the IsValid functions.
bool Fail(std::string* why, const std::string& message) {
  if (why) *why = message;
  return false;
}

bool SizeOk(const VectorX& v, int n) { return v.size() == 0 || v.size() == n; }

}  // namespace

std::string_view ToString(CostQuadrature quadrature) {
  switch (quadrature) {
    case CostQuadrature::kSimpson:
      return "simpson";
    case CostQuadrature::kNodes:
      return "nodes";
  }
  PRIMER_DEMAND(false);
  return {};
}

CostQuadrature CostQuadratureFromString(std::string_view text) {
  if (text == "simpson") return CostQuadrature::kSimpson;
  if (text == "nodes") return CostQuadrature::kNodes;
  PRIMER_THROW("CostQuadrature: '", std::string(text), "' is not one of simpson, nodes");
}

bool CollocationOptions::IsValid(std::string* why) const {
  if (num_nodes < 2) {
    return Fail(why, ::primer::internal::Concatenate("CollocationOptions: num_nodes = ",
                                                     num_nodes, ", must be >= 2"));
  }
  return true;
}

bool OcpConstraints::IsValid(int nx, int nu, std::string* why) const {
  using ::primer::internal::Concatenate;
  if (!std::isfinite(initial_time)) return Fail(why, "OcpConstraints: initial_time must be finite");
  if (!(duration > 0.0) || !std::isfinite(duration)) {
    return Fail(why, Concatenate("OcpConstraints: duration = ", duration, ", must be > 0"));
  }
  if (free_final_time && !(duration_lower > 0.0 && duration_lower <= duration &&
                           duration <= duration_upper)) {
    return Fail(why, Concatenate("OcpConstraints: with free_final_time, need 0 < duration_lower (",
                                 duration_lower, ") <= duration (", duration,
                                 ") <= duration_upper (", duration_upper, ")"));
  }
  struct Sized {
    const char* name;
    const VectorX* v;
    int n;
  };
  const Sized sized[] = {{"x_lower", &x_lower, nx},     {"x_upper", &x_upper, nx},
                         {"u_lower", &u_lower, nu},     {"u_upper", &u_upper, nu},
                         {"u_rate_max", &u_rate_max, nu}, {"x_initial", &x_initial, nx},
                         {"x_final", &x_final, nx}};
  for (const Sized& s : sized) {
    if (!SizeOk(*s.v, s.n)) {
      return Fail(why, Concatenate("OcpConstraints: ", s.name, " has size ", s.v->size(),
                                   ", expected ", s.n, " or 0"));
    }
  }
  auto ordered = [&](const char* lo_name, const VectorX& lo, const char* hi_name,
                     const VectorX& hi) -> bool {
    for (Eigen::Index i = 0; i < std::max(lo.size(), hi.size()); ++i) {
      const double l = lo.size() ? lo[i] : -kInf;
      const double u = hi.size() ? hi[i] : kInf;
      if (std::isnan(l) || std::isnan(u) || !(l <= u)) {
        return Fail(why, Concatenate("OcpConstraints: ", lo_name, "[", i, "] = ", l, " and ",
                                     hi_name, "[", i, "] = ", u, ", need lower <= upper"));
      }
    }
    return true;
  };
  if (!ordered("x_lower", x_lower, "x_upper", x_upper)) return false;
  if (!ordered("u_lower", u_lower, "u_upper", u_upper)) return false;
  for (Eigen::Index i = 0; i < u_rate_max.size(); ++i) {
    if (!(u_rate_max[i] > 0.0)) {
      return Fail(why, Concatenate("OcpConstraints: u_rate_max[", i, "] = ", u_rate_max[i],
                                   ", must be > 0 (infinity for none)"));
    }
  }
  const Eigen::Index path_rows = path_upper.size();
  if ((path_state.size() && (path_state.rows() != path_rows || path_state.cols() != nx)) ||
      (path_control.size() && (path_control.rows() != path_rows || path_control.cols() != nu)) ||
      (path_rows > 0 && !path_state.size() && !path_control.size())) {
    return Fail(why, Concatenate("OcpConstraints: path_state is ", path_state.rows(), " x ",
                                 path_state.cols(), ", path_control ", path_control.rows(), " x ",
                                 path_control.cols(), ", path_upper has size ", path_rows,
                                 "; need rows x nx (", nx, "), rows x nu (", nu,
                                 ") or empty, and rows = path_upper's size"));
  }
  for (Eigen::Index i = 0; i < path_rows; ++i) {
    if (std::isnan(path_upper[i])) {
      return Fail(why, Concatenate("OcpConstraints: path_upper[", i, "] is NaN"));
    }
  }
  for (const VectorX* v : {&x_initial, &x_final}) {
    for (Eigen::Index i = 0; i < v->size(); ++i) {
      if (std::isinf((*v)[i])) {
        return Fail(why, Concatenate("OcpConstraints: ", v == &x_initial ? "x_initial" : "x_final",
                                     "[", i, "] is infinite (NaN means free)"));
      }
    }
  }
  return true;
}

Eigen::SparseMatrix<double> BlockSparseMatrix::ToSparse() const {
  std::vector<Eigen::Triplet<double>> triplets;
  for (const Block& b : blocks) {
    for (Eigen::Index j = 0; j < b.value.cols(); ++j) {
      for (Eigen::Index i = 0; i < b.value.rows(); ++i) {
        triplets.emplace_back(b.row + i, b.col + j, b.value(i, j));
      }
    }
  }
  Eigen::SparseMatrix<double> m(rows, cols);
  m.setFromTriplets(triplets.begin(), triplets.end());
  return m;
}

MatrixX BlockSparseMatrix::ToDense() const {
  MatrixX m = MatrixX::Zero(rows, cols);
  for (const Block& b : blocks) {
    m.block(b.row, b.col, b.value.rows(), b.value.cols()) += b.value;
  }
  return m;
}

HermiteSimpsonTranscription::HermiteSimpsonTranscription(OptimalControlProblem* problem,
                                                         const CollocationOptions& options,
                                                         const OcpConstraints& constraints)
    : problem_(problem), options_(options), constraints_(constraints) {
  PRIMER_THROW_UNLESS(problem != nullptr, "HermiteSimpsonTranscription: problem is null");
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  nx_ = problem->nx();
  nu_ = problem->nu();
  nr_ = problem->nr();
  PRIMER_THROW_UNLESS(nx_ >= 1 && nu_ >= 1 && nr_ >= 1,
                      "HermiteSimpsonTranscription: problem sizes nx = ", nx_, ", nu = ", nu_,
                      ", nr = ", nr_, ", all must be >= 1");
  PRIMER_THROW_UNLESS(constraints.IsValid(nx_, nu_, &why), why);
  PRIMER_THROW_UNLESS(!constraints.free_final_time || problem->IsTimeInvariant(),
                      "HermiteSimpsonTranscription: free_final_time needs a time-invariant "
                      "problem (IsTimeInvariant() is false)");
  num_nodes_ = options.num_nodes;
  const int N = num_nodes_;
  const int nz = nx_ + nu_;
  const bool free_t = constraints.free_final_time;
  num_variables_ = N * nz + (free_t ? 1 : 0);
  duration_index_ = free_t ? N * nz : -1;

  for (int i = 0; i < constraints.x_initial.size(); ++i) {
    if (!std::isnan(constraints.x_initial[i])) initial_components_.push_back(i);
  }
  for (int i = 0; i < constraints.x_final.size(); ++i) {
    if (!std::isnan(constraints.x_final[i])) final_components_.push_back(i);
  }
  num_initial_conditions_ = static_cast<int>(initial_components_.size());
  const int num_final = static_cast<int>(final_components_.size());
  num_constraints_ = num_initial_conditions_ + (N - 1) * nx_ + num_final;

  // Bounds on z.
  variable_lower_ = VectorX::Constant(num_variables_, -kInf);
  variable_upper_ = VectorX::Constant(num_variables_, kInf);
  for (int k = 0; k < N; ++k) {
    if (constraints.x_lower.size()) variable_lower_.segment(state_offset(k), nx_) = constraints.x_lower;
    if (constraints.x_upper.size()) variable_upper_.segment(state_offset(k), nx_) = constraints.x_upper;
    if (constraints.u_lower.size()) variable_lower_.segment(control_offset(k), nu_) = constraints.u_lower;
    if (constraints.u_upper.size()) variable_upper_.segment(control_offset(k), nu_) = constraints.u_upper;
  }
  if (free_t) {
    variable_lower_[duration_index_] = constraints.duration_lower;
    variable_upper_[duration_index_] = constraints.duration_upper;
  }

  // Constraint Jacobian layout: selection blocks for the boundary conditions, one dense block
  // per interval over [x_k u_k x_{k+1} u_{k+1}] and one T column per interval.
  constraint_jacobian_.rows = num_constraints_;
  constraint_jacobian_.cols = num_variables_;
  if (num_initial_conditions_ > 0) {
    MatrixX select = MatrixX::Zero(num_initial_conditions_, nx_);
    for (int r = 0; r < num_initial_conditions_; ++r) select(r, initial_components_[r]) = 1.0;
    constraint_jacobian_.blocks.push_back({0, state_offset(0), select});
  }
  for (int k = 0; k + 1 < N; ++k) {
    defect_block_.push_back(static_cast<int>(constraint_jacobian_.blocks.size()));
    constraint_jacobian_.blocks.push_back({defect_row(k), state_offset(k), MatrixX::Zero(nx_, 2 * nz)});
    if (free_t) {
      defect_duration_block_.push_back(static_cast<int>(constraint_jacobian_.blocks.size()));
      constraint_jacobian_.blocks.push_back({defect_row(k), duration_index_, MatrixX::Zero(nx_, 1)});
    }
  }
  if (num_final > 0) {
    MatrixX select = MatrixX::Zero(num_final, nx_);
    for (int r = 0; r < num_final; ++r) select(r, final_components_[r]) = 1.0;
    constraint_jacobian_.blocks.push_back({defect_row(N - 1), state_offset(N - 1), select});
  }

  // Residual layout: node 0, mid 0, node 1, mid 1, ..., node N-1 (kSimpson) or nodes only.
  residual_jacobian_.cols = num_variables_;
  int row = 0;
  const bool simpson = options.cost_quadrature == CostQuadrature::kSimpson;
  for (int k = 0; k < N; ++k) {
    node_residual_row_.push_back(row);
    node_residual_block_.push_back(static_cast<int>(residual_jacobian_.blocks.size()));
    residual_jacobian_.blocks.push_back({row, state_offset(k), MatrixX::Zero(nr_, nz)});
    if (free_t && simpson) {
      node_residual_duration_block_.push_back(static_cast<int>(residual_jacobian_.blocks.size()));
      residual_jacobian_.blocks.push_back({row, duration_index_, MatrixX::Zero(nr_, 1)});
    }
    row += nr_;
    if (simpson && k + 1 < N) {
      mid_residual_row_.push_back(row);
      mid_residual_block_.push_back(static_cast<int>(residual_jacobian_.blocks.size()));
      residual_jacobian_.blocks.push_back({row, state_offset(k), MatrixX::Zero(nr_, 2 * nz)});
      if (free_t) {
        mid_residual_duration_block_.push_back(static_cast<int>(residual_jacobian_.blocks.size()));
        residual_jacobian_.blocks.push_back({row, duration_index_, MatrixX::Zero(nr_, 1)});
      }
      row += nr_;
    }
  }
  num_residuals_ = row;
  residual_jacobian_.rows = row;

  // Rate limits: two one-sided rows per limited control and interval.
  inequality_matrix_.cols = num_variables_;
  std::vector<double> upper;
  int ineq_row = 0;
  for (int i = 0; i < constraints.u_rate_max.size(); ++i) {
    const double rate = constraints.u_rate_max[i];
    if (std::isinf(rate)) continue;
    for (int k = 0; k + 1 < N; ++k) {
      for (double sign : {1.0, -1.0}) {
        MatrixX a = MatrixX::Zero(1, 1);
        a(0, 0) = -sign;
        inequality_matrix_.blocks.push_back({ineq_row, control_offset(k) + i, a});
        a(0, 0) = sign;
        inequality_matrix_.blocks.push_back({ineq_row, control_offset(k + 1) + i, a});
        if (free_t) {
          a(0, 0) = -rate / (N - 1);
          inequality_matrix_.blocks.push_back({ineq_row, duration_index_, a});
          upper.push_back(0.0);
        } else {
          upper.push_back(rate * constraints.duration / (N - 1));
        }
        ++ineq_row;
      }
    }
  }
  // Path constraints: one row per path row and node, 1 x 1 blocks for the nonzero coefficients.
  for (int k = 0; k < N; ++k) {
    for (int r = 0; r < constraints.path_upper.size(); ++r) {
      MatrixX a(1, 1);
      for (int i = 0; i < constraints.path_state.cols(); ++i) {
        if (constraints.path_state(r, i) == 0.0) continue;
        a(0, 0) = constraints.path_state(r, i);
        inequality_matrix_.blocks.push_back({ineq_row, state_offset(k) + i, a});
      }
      for (int i = 0; i < constraints.path_control.cols(); ++i) {
        if (constraints.path_control(r, i) == 0.0) continue;
        a(0, 0) = constraints.path_control(r, i);
        inequality_matrix_.blocks.push_back({ineq_row, control_offset(k) + i, a});
      }
      upper.push_back(constraints.path_upper[r]);
      ++ineq_row;
    }
  }
  inequality_matrix_.rows = ineq_row;
  inequality_upper_ = Eigen::Map<const VectorX>(upper.data(), static_cast<Eigen::Index>(upper.size()));

  constraint_values_ = VectorX::Zero(num_constraints_);
  residuals_ = VectorX::Zero(num_residuals_);
  node_f_ = MatrixX::Zero(nx_, N);
  node_f_x_.assign(N, MatrixX::Zero(nx_, nx_));
  node_f_u_.assign(N, MatrixX::Zero(nx_, nu_));
  f_m_ = VectorX::Zero(nx_);
  x_m_ = VectorX::Zero(nx_);
  u_m_ = VectorX::Zero(nu_);
  r_ = VectorX::Zero(nr_);
  mid_f_x_.assign(N - 1, MatrixX::Zero(nx_, nx_));
  f_u_m_ = MatrixX::Zero(nx_, nu_);
  r_x_ = MatrixX::Zero(nr_, nx_);
  r_u_ = MatrixX::Zero(nr_, nu_);
  dxm_dk_ = MatrixX::Zero(nx_, nx_);
  dxm_dk1_ = MatrixX::Zero(nx_, nx_);
  dxm_duk_ = MatrixX::Zero(nx_, nu_);
  dxm_duk1_ = MatrixX::Zero(nx_, nu_);
}

double HermiteSimpsonTranscription::Duration(const Eigen::Ref<const VectorX>& z) const {
  return duration_index_ >= 0 ? z[duration_index_] : constraints_.duration;
}

double HermiteSimpsonTranscription::NodeTime(const Eigen::Ref<const VectorX>& z, int k) const {
  return constraints_.initial_time + k * Duration(z) / (num_nodes_ - 1);
}

void HermiteSimpsonTranscription::Evaluate(const Eigen::Ref<const VectorX>& z, bool jacobians,
                                           bool left_state_blocks) {
  PRIMER_THROW_UNLESS(z.size() == num_variables_, "HermiteSimpsonTranscription::Evaluate: z has size ",
                      z.size(), ", expected ", num_variables_);
  const int N = num_nodes_;
  const int nz = nx_ + nu_;
  const double h = Duration(z) / (N - 1);
  const double dh_dT = 1.0 / (N - 1);
  const bool free_t = duration_index_ >= 0;
  const bool simpson = options_.cost_quadrature == CostQuadrature::kSimpson;
  step_ = h;

  // Without the left state blocks, a fixed x_0 (all components, equal to x_initial) and node
  // cost quadrature, ∂f/∂x at node 0 enters nothing: only ∂d_0/∂x_0 and the Simpson
  // midpoint residual's ∂/∂x_0 use it, and DefectStateJacobianTimes(0, ·) is needed only
  // when x_0 moves. Node 0 then gets ∂f/∂u alone.
  bool skip_x0 = jacobians && !left_state_blocks && !simpson &&
                 num_initial_conditions_ == nx_;
  for (int r = 0; skip_x0 && r < num_initial_conditions_; ++r) {
    const int i = initial_components_[r];
    skip_x0 = z[state_offset(0) + i] == constraints_.x_initial[i];
  }
  node_f_x_valid_0_ = !skip_x0;
  // Node slopes (and Jacobians), each node once.
  for (int k = 0; k < N; ++k) {
    problem_->Dynamics(NodeTime(z, k), z.segment(state_offset(k), nx_),
                       z.segment(control_offset(k), nu_), node_f_.col(k),
                       jacobians && !(k == 0 && skip_x0) ? &node_f_x_[k] : nullptr,
                       jacobians ? &node_f_u_[k] : nullptr);
  }

  // Boundary conditions.
  for (int r = 0; r < num_initial_conditions_; ++r) {
    const int i = initial_components_[r];
    constraint_values_[r] = z[state_offset(0) + i] - constraints_.x_initial[i];
  }
  for (size_t r = 0; r < final_components_.size(); ++r) {
    const int i = final_components_[r];
    constraint_values_[defect_row(N - 1) + static_cast<int>(r)] =
        z[state_offset(N - 1) + i] - constraints_.x_final[i];
  }

  // Node residuals.
  for (int k = 0; k < N; ++k) {
    const double w = simpson ? ((k == 0 || k == N - 1) ? h / 6.0 : h / 3.0) : 1.0;
    const double s = std::sqrt(w);
    problem_->StageResidual(NodeTime(z, k), z.segment(state_offset(k), nx_),
                            z.segment(control_offset(k), nu_), r_, jacobians ? &r_x_ : nullptr,
                            jacobians ? &r_u_ : nullptr);
    residuals_.segment(node_residual_row_[k], nr_) = s * r_;
    if (jacobians) {
      MatrixX& block = residual_jacobian_.blocks[node_residual_block_[k]].value;
      block.leftCols(nx_) = s * r_x_;
      block.rightCols(nu_) = s * r_u_;
      if (free_t && simpson) {
        // ds/dh = s / (2h).
        residual_jacobian_.blocks[node_residual_duration_block_[k]].value =
            (s / (2.0 * h) * dh_dT) * r_;
      }
    }
  }

  // Intervals: midpoint, defect, midpoint residual.
  for (int k = 0; k + 1 < N; ++k) {
    const auto x_k = z.segment(state_offset(k), nx_);
    const auto x_k1 = z.segment(state_offset(k + 1), nx_);
    const auto u_k = z.segment(control_offset(k), nu_);
    const auto u_k1 = z.segment(control_offset(k + 1), nu_);
    const auto f_k = node_f_.col(k);
    const auto f_k1 = node_f_.col(k + 1);
    const double t_m = NodeTime(z, k) + 0.5 * h;
    x_m_ = 0.5 * (x_k + x_k1) + (h / 8.0) * (f_k - f_k1);
    u_m_ = 0.5 * (u_k + u_k1);
    MatrixX& f_x_m = mid_f_x_[k];
    problem_->Dynamics(t_m, x_m_, u_m_, f_m_, jacobians ? &f_x_m : nullptr,
                       jacobians ? &f_u_m_ : nullptr);
    constraint_values_.segment(defect_row(k), nx_) =
        x_k1 - x_k - (h / 6.0) * (f_k + 4.0 * f_m_ + f_k1);
    if (jacobians) {
      // ∂x_m/∂(x_k, u_k, x_{k+1}, u_{k+1}).
      dxm_dk_ = (h / 8.0) * node_f_x_[k];
      dxm_dk_.diagonal().array() += 0.5;
      dxm_dk1_ = (-h / 8.0) * node_f_x_[k + 1];
      dxm_dk1_.diagonal().array() += 0.5;
      dxm_duk_ = (h / 8.0) * node_f_u_[k];
      dxm_duk1_ = (-h / 8.0) * node_f_u_[k + 1];
      MatrixX& block = constraint_jacobian_.blocks[defect_block_[k]].value;
      const double c = h / 6.0;
      if (left_state_blocks) {
        block.block(0, 0, nx_, nx_).noalias() = -c * node_f_x_[k] - 4.0 * c * f_x_m * dxm_dk_;
        block.block(0, 0, nx_, nx_).diagonal().array() -= 1.0;
      }
      block.block(0, nx_, nx_, nu_).noalias() = -c * node_f_u_[k] - 4.0 * c * f_x_m * dxm_duk_;
      block.block(0, nx_, nx_, nu_) -= 2.0 * c * f_u_m_;
      block.block(0, nz, nx_, nx_).noalias() = -c * node_f_x_[k + 1] - 4.0 * c * f_x_m * dxm_dk1_;
      block.block(0, nz, nx_, nx_).diagonal().array() += 1.0;
      block.block(0, nz + nx_, nx_, nu_).noalias() =
          -c * node_f_u_[k + 1] - 4.0 * c * f_x_m * dxm_duk1_;
      block.block(0, nz + nx_, nx_, nu_) -= 2.0 * c * f_u_m_;
      if (free_t) {
        MatrixX& col = constraint_jacobian_.blocks[defect_duration_block_[k]].value;
        col.noalias() = (-(f_k + 4.0 * f_m_ + f_k1) / 6.0) * dh_dT;
        col.noalias() -= (h / 12.0 * dh_dT) * f_x_m * (f_k - f_k1);
      }
    }
    if (simpson) {
      const double s = std::sqrt(4.0 * h / 6.0);
      problem_->StageResidual(t_m, x_m_, u_m_, r_, jacobians ? &r_x_ : nullptr,
                              jacobians ? &r_u_ : nullptr);
      residuals_.segment(mid_residual_row_[k], nr_) = s * r_;
      if (jacobians) {
        MatrixX& block = residual_jacobian_.blocks[mid_residual_block_[k]].value;
        block.block(0, 0, nr_, nx_).noalias() = s * r_x_ * dxm_dk_;
        block.block(0, nx_, nr_, nu_).noalias() = s * r_x_ * dxm_duk_;
        block.block(0, nx_, nr_, nu_) += (0.5 * s) * r_u_;
        block.block(0, nz, nr_, nx_).noalias() = s * r_x_ * dxm_dk1_;
        block.block(0, nz + nx_, nr_, nu_).noalias() = s * r_x_ * dxm_duk1_;
        block.block(0, nz + nx_, nr_, nu_) += (0.5 * s) * r_u_;
        if (free_t) {
          MatrixX& col = residual_jacobian_.blocks[mid_residual_duration_block_[k]].value;
          col.noalias() = (s / (2.0 * h) * dh_dT) * r_;
          col.noalias() += (s / 8.0 * dh_dT) * r_x_ * (f_k - f_k1);
        }
      }
    }
  }
}

void HermiteSimpsonTranscription::DefectStateJacobianTimes(int k, const Eigen::Ref<const MatrixX>& in,
                                                          Eigen::Ref<MatrixX> out) const {
  PRIMER_DEMAND(k >= 0 && k + 1 < num_nodes_ && in.rows() == nx_ && out.rows() == nx_ &&
                out.cols() == in.cols());
  // ∂d_k/∂x_k = -I - c f_x,k - 4c f_x,m (½I + (h/8) f_x,k), c = h/6:
  // out = -in - c w - f_x,m (2c in + (ch/2) w) with w = f_x,k in.
  PRIMER_DEMAND(k > 0 || node_f_x_valid_0_);
  const double h = step_, c = h / 6.0;
  const MatrixX w = node_f_x_[k] * in;
  const MatrixX inner = (2.0 * c) * in + (0.5 * c * h) * w;
  out.noalias() = -in - c * w;
  out.noalias() -= mid_f_x_[k] * inner;
}

double HermiteSimpsonTranscription::MaxConstraintViolation() const {
  return constraint_values_.size() ? constraint_values_.lpNorm<Eigen::Infinity>() : 0.0;
}

double HermiteSimpsonTranscription::MaxBoundViolation(const Eigen::Ref<const VectorX>& z) const {
  double v = 0.0;
  for (int i = 0; i < num_variables_; ++i) {
    v = std::max({v, variable_lower_[i] - z[i], z[i] - variable_upper_[i]});
  }
  if (num_inequalities() > 0) {
    VectorX g = VectorX::Zero(num_inequalities());
    for (const auto& b : inequality_matrix_.blocks) {
      g.segment(b.row, b.value.rows()).noalias() += b.value * z.segment(b.col, b.value.cols());
    }
    v = std::max(v, (g - inequality_upper_).maxCoeff());
  }
  return v;
}

VectorX HermiteSimpsonTranscription::InitialGuess() const {
  VectorX z = VectorX::Zero(num_variables_);
  VectorX x0 = VectorX::Zero(nx_), x1 = VectorX::Zero(nx_);
  for (int i = 0; i < nx_; ++i) {
    const bool has0 = constraints_.x_initial.size() && !std::isnan(constraints_.x_initial[i]);
    const bool has1 = constraints_.x_final.size() && !std::isnan(constraints_.x_final[i]);
    x0[i] = has0 ? constraints_.x_initial[i] : (has1 ? constraints_.x_final[i] : 0.0);
    x1[i] = has1 ? constraints_.x_final[i] : x0[i];
  }
  for (int k = 0; k < num_nodes_; ++k) {
    const double tau = static_cast<double>(k) / (num_nodes_ - 1);
    z.segment(state_offset(k), nx_) = (1.0 - tau) * x0 + tau * x1;
  }
  z = z.cwiseMax(variable_lower_).cwiseMin(variable_upper_);
  if (duration_index_ >= 0) z[duration_index_] = constraints_.duration;
  return z;
}

VectorX HermiteSimpsonTranscription::RolloutGuess(const Eigen::Ref<const VectorX>& u,
                                                  int substeps) const {
  PRIMER_THROW_UNLESS(u.size() == nu_, "RolloutGuess: u has size ", u.size(), ", expected ", nu_);
  PRIMER_THROW_UNLESS(substeps >= 1, "RolloutGuess: substeps = ", substeps, ", must be >= 1");
  VectorX z = InitialGuess();
  const VectorX u_held = u.cwiseMax(variable_lower_.segment(control_offset(0), nu_))
                             .cwiseMin(variable_upper_.segment(control_offset(0), nu_));
  VectorX x = z.segment(state_offset(0), nx_);
  VectorX k1(nx_), k2(nx_), k3(nx_), k4(nx_);
  const double h = Duration(z) / (num_nodes_ - 1) / substeps;
  bool finite = true;
  for (int k = 0; k < num_nodes_; ++k) {
    z.segment(control_offset(k), nu_) = u_held;
    if (k > 0 && finite) {
      for (int s = 0; s < substeps; ++s) {
        const double t = NodeTime(z, k - 1) + s * h;
        problem_->Dynamics(t, x, u_held, k1, nullptr, nullptr);
        problem_->Dynamics(t + 0.5 * h, x + 0.5 * h * k1, u_held, k2, nullptr, nullptr);
        problem_->Dynamics(t + 0.5 * h, x + 0.5 * h * k2, u_held, k3, nullptr, nullptr);
        problem_->Dynamics(t + h, x + h * k3, u_held, k4, nullptr, nullptr);
        const VectorX next = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        if (!next.allFinite()) {
          finite = false;
          break;
        }
        x = next;
      }
    }
    z.segment(state_offset(k), nx_) = x;
  }
  return z;
}

void HermiteSimpsonTranscription::ShiftByOneNode(Eigen::Ref<VectorX> z) const {
  PRIMER_THROW_UNLESS(z.size() == num_variables_, "ShiftByOneNode: z has size ", z.size(),
                      ", expected ", num_variables_);
  const int nz = nx_ + nu_;
  for (int k = 0; k + 1 < num_nodes_; ++k) {
    z.segment(k * nz, nz) = z.segment((k + 1) * nz, nz);
  }
  // The new last node: one explicit Euler step of the dynamics from the node before it, holding
  // its control (a guess the next solve corrects; duplicating the node would leave a defect of
  // h·f in the last interval).
  const int last = num_nodes_ - 1;
  VectorX f(nx_);
  problem_->Dynamics(NodeTime(z, last - 1) + Duration(z) / (num_nodes_ - 1),
                     z.segment(state_offset(last - 1), nx_), z.segment(control_offset(last - 1), nu_),
                     f, nullptr, nullptr);
  if (f.allFinite()) {
    z.segment(state_offset(last), nx_) =
        z.segment(state_offset(last - 1), nx_) + (Duration(z) / (num_nodes_ - 1)) * f;
  }
  z.segment(state_offset(last), nx_) = z.segment(state_offset(last), nx_)
                                           .cwiseMax(variable_lower_.segment(state_offset(last), nx_))
                                           .cwiseMin(variable_upper_.segment(state_offset(last), nx_));
}

void HermiteSimpsonTranscription::SetInitialState(const Eigen::Ref<const VectorX>& x_initial) {
  PRIMER_THROW_UNLESS(x_initial.size() == nx_, "SetInitialState: x_initial has size ",
                      x_initial.size(), ", expected ", nx_);
  int count = 0;
  for (int i = 0; i < nx_; ++i) {
    if (std::isnan(x_initial[i])) continue;
    PRIMER_THROW_UNLESS(count < num_initial_conditions_ && initial_components_[count] == i,
                        "SetInitialState: component ", i,
                        " is fixed now but was free at construction");
    ++count;
  }
  PRIMER_THROW_UNLESS(count == num_initial_conditions_, "SetInitialState: ", count,
                      " fixed components, expected ", num_initial_conditions_);
  constraints_.x_initial = x_initial;
}

VectorX HermiteSimpsonTranscription::StateAt(const Eigen::Ref<const VectorX>& z, double t) const {
  const double h = Duration(z) / (num_nodes_ - 1);
  const double s = std::clamp((t - constraints_.initial_time) / h, 0.0, num_nodes_ - 1.0);
  const int k = std::min(static_cast<int>(s), num_nodes_ - 2);
  const double tau = s - k;
  const double t2 = tau * tau, t3 = t2 * tau;
  return (2 * t3 - 3 * t2 + 1) * z.segment(state_offset(k), nx_) +
         (t3 - 2 * t2 + tau) * h * node_f_.col(k) +
         (-2 * t3 + 3 * t2) * z.segment(state_offset(k + 1), nx_) + (t3 - t2) * h * node_f_.col(k + 1);
}

VectorX HermiteSimpsonTranscription::ControlAt(const Eigen::Ref<const VectorX>& z, double t) const {
  const double h = Duration(z) / (num_nodes_ - 1);
  const double s = std::clamp((t - constraints_.initial_time) / h, 0.0, num_nodes_ - 1.0);
  const int k = std::min(static_cast<int>(s), num_nodes_ - 2);
  const double tau = s - k;
  return (1.0 - tau) * z.segment(control_offset(k), nu_) + tau * z.segment(control_offset(k + 1), nu_);
}

}  // namespace primer::control
