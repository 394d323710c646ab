#include "control/plant_predictor.h"

#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <ceres/jet.h>

#include "common/error.h"
#include "plant/plant_dynamics.h"

namespace primer::control {

using Jet = ceres::Jet<double, kJetChunk>;
using Jet4 = ceres::Jet<double, 4>;
using internal::JetControl;
using internal::JetFast;

namespace {

// The state variables that enter f nonlinearly: attitude, velocity, body rate, crank angle and
// rate, primer lengths — x[3, 3 + count) (StateLayout). The position does not enter f; the
// aerodynamic states enter linearly (file comment of plant_predictor.h).
constexpr int kFirstNonlinearState = plant::StateLayout::kAttitude;
int NonlinearStateCount(const plant::PlantModel& model) {
  return plant::StateLayout::kPrimers + 2 * model.num_sites() - kFirstNonlinearState;
}

}  // namespace

struct PlantPredictor::Workspaces {
  explicit Workspaces(const plant::PlantModel& model)
      : scalar(model), jet(model), fast(model), x(model.nx()), u(model.nu()),
        x_dot(model.nx()), fast_x(model.nx()), fast_u(model.nu()), fast_x_dot(model.nx()),
        control(model), control_x(model.nx()), control_u(model.nu()), control_x_dot(model.nx()),
        lift_rhs(7, model.aero().num_strips()),
        scaled_induction(model.aero().num_strips(), model.aero().num_strips()),
        lift_generalized(7, model.aero().num_strips()), lift_free(7, model.aero().num_strips()),
        lag_rate_1(model.aero().num_strips()), lag_rate_2(model.aero().num_strips()),
        plant_x(model.nx()), plant_f(model.nx()), plant_f_x(model.nx(), model.nx()),
        plant_f_u(model.nx(), model.nu()),
        reduce_chain(model.nx() - model.aero().num_strips(), model.aero().num_strips()) {}
  plant::DynamicsWorkspace<double> scalar;
  plant::DynamicsWorkspace<Jet> jet;
  plant::DynamicsWorkspace<JetFast> fast;
  plant::VectorXT<Jet> x, u, x_dot;
  plant::VectorXT<JetFast> fast_x, fast_u, fast_x_dot;
  plant::DynamicsWorkspace<JetControl> control;
  plant::VectorXT<JetControl> control_x, control_u, control_x_dot;
  // ∂rhs/∂G̃ (7 × N) and W K (N × N) of the aerodynamic block; the strips' generalized
  // lift columns g_j (7 × N) and M_ff⁻¹ ∂rhs_f/∂G̃ (n_free × N, capacity 7 × N).
  MatrixX lift_rhs, scaled_induction, lift_generalized, lift_free;
  // λ_1,j = ε1 U_j / b_j and λ_2,j (1/s), size N.
  VectorX lag_rate_1, lag_rate_2;
  // kReduced: the plant state, its f and Jacobians.
  VectorX plant_x, plant_f;
  MatrixX plant_f_x, plant_f_u;
  // plant_f_x holds the structured pass's zeros: its last write was a successful structured
  // pass (which writes the same entries every time, the rest 0), so the next one need not
  // zero its 8 × nx² bytes again (~7 % of the pass).
  bool plant_f_x_zeros_kept = false;
  // kReduced: (∂f/∂G̃) P on the predictor's rows (nx() × N), Reduce's scratch.
  mutable MatrixX reduce_chain;
};

std::string_view ToString(PredictorStates states) {
  switch (states) {
    case PredictorStates::kFull:
      return "full";
    case PredictorStates::kReduced:
      return "reduced";
  }
  PRIMER_DEMAND(false);
  return {};
}

PredictorStates PredictorStatesFromString(std::string_view text) {
  if (text == "full") return PredictorStates::kFull;
  if (text == "reduced") return PredictorStates::kReduced;
  PRIMER_THROW("PredictorStates: '", std::string(text), "' is not one of full, reduced");
}

bool PredictorCost::IsValid(std::string* why) const {
  using ::primer::internal::Concatenate;
  auto fail = [why](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (!(attitude_weight >= 0.0) || !std::isfinite(attitude_weight)) {
    return fail(Concatenate("PredictorCost: attitude_weight = ", attitude_weight, ", must be >= 0"));
  }
  if (!(rate_weight >= 0.0) || !std::isfinite(rate_weight)) {
    return fail(Concatenate("PredictorCost: rate_weight = ", rate_weight, ", must be >= 0"));
  }
  if (!(effort_weight >= 0.0) || !std::isfinite(effort_weight)) {
    return fail(Concatenate("PredictorCost: effort_weight = ", effort_weight, ", must be >= 0"));
  }
  return true;
}

PlantPredictor::PlantPredictor(const plant::PlantModel& model, const plant::PlantOptions& options,
                               const PredictorCost& cost, PredictorStates states)
    : model_(model), options_(options), cost_(cost), nominal_u_(model.NominalCommands()),
      states_(states), jet_code_(DefaultJetCode()), ws_(std::make_unique<Workspaces>(model)) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(cost.IsValid(&why), why);
}

PlantPredictor::~PlantPredictor() = default;

void PlantPredictor::set_jet_code(JetCode code) {
  PRIMER_THROW_UNLESS(JetCodeAvailable(code),
                      ::primer::internal::Concatenate("PlantPredictor::set_jet_code: '",
                                                      ToString(code),
                                                      "' is not available in this build or CPU"));
  jet_code_ = code;
}

int PlantPredictor::nx() const {
  return states_ == PredictorStates::kFull ? model_.nx() : model_.nx() - model_.aero().num_strips();
}

VectorX PlantPredictor::PredictorState(const Eigen::Ref<const VectorX>& plant_state) const {
  PRIMER_THROW_UNLESS(plant_state.size() == model_.nx(),
                      ::primer::internal::Concatenate("PlantPredictor::PredictorState: size ",
                                                      plant_state.size(), ", must be ",
                                                      model_.nx()));
  if (states_ == PredictorStates::kFull) return plant_state;
  const int a0 = model_.layout().aero, n = model_.aero().num_strips();
  VectorX x(nx());
  x << plant_state.head(a0), plant_state.tail(2 * n);
  return x;
}

VectorX PlantPredictor::PlantState(const Eigen::Ref<const VectorX>& predictor_state) const {
  PRIMER_THROW_UNLESS(predictor_state.size() == nx(),
                      ::primer::internal::Concatenate("PlantPredictor::PlantState: size ",
                                                      predictor_state.size(), ", must be ", nx()));
  if (states_ == PredictorStates::kFull) return predictor_state;
  ws_->plant_x.setZero();
  Expand(predictor_state);
  return ws_->plant_x;
}

double PlantPredictor::AeroInvariantResidual(const Eigen::Ref<const VectorX>& plant_state) const {
  const aero::UnsteadyLiftModel& lifting = model_.aero().unsteady();
  const aero::WagnerCoefficients& wagner = lifting.options().wagner;
  const int a0 = model_.layout().aero, n = lifting.num_stations();
  const VectorX lag = wagner.a1 * plant_state.segment(a0 + n, n) +
                      wagner.a2 * plant_state.segment(a0 + 2 * n, n);
  return (plant_state.segment(a0, n) - lifting.collocation_inverse() * lag)
      .lpNorm<Eigen::Infinity>();
}

void PlantPredictor::Expand(const Eigen::Ref<const VectorX>& x) const {
  const aero::UnsteadyLiftModel& lifting = model_.aero().unsteady();
  const aero::WagnerCoefficients& wagner = lifting.options().wagner;
  const int a0 = model_.layout().aero, n = lifting.num_stations();
  VectorX& p = ws_->plant_x;
  p.head(a0) = x.head(a0);
  p.tail(2 * n) = x.tail(2 * n);
  const MatrixX& P = lifting.collocation_inverse();
  for (int i = 0; i < n; ++i) {
    double s = 0.0;
    for (int j = 0; j < n; ++j) {
      s += P(i, j) * (wagner.a1 * x[a0 + j] + wagner.a2 * x[a0 + n + j]);
    }
    p[a0 + i] = s;
  }
}

void PlantPredictor::Reduce(Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u,
                            bool with_jacobians) const {
  const aero::UnsteadyLiftModel& lifting = model_.aero().unsteady();
  const aero::WagnerCoefficients& wagner = lifting.options().wagner;
  const int a0 = model_.layout().aero, n = lifting.num_stations();
  const Workspaces& w = *ws_;
  // Rows and columns of the predictor = the plant's without [a0, a0 + n): the plant's first a0
  // and its last 2n, copied as blocks.
  f.head(a0) = w.plant_f.head(a0);
  f.tail(2 * n) = w.plant_f.tail(2 * n);
  if (!with_jacobians) return;
  if (f_u) {
    f_u->topRows(a0) = w.plant_f_u.topRows(a0);
    f_u->bottomRows(2 * n) = w.plant_f_u.bottomRows(2 * n);
  }
  if (f_x == nullptr) return;
  const MatrixX& F = w.plant_f_x;
  f_x->topLeftCorner(a0, a0) = F.topLeftCorner(a0, a0);
  f_x->topRightCorner(a0, 2 * n) = F.topRightCorner(a0, 2 * n);
  f_x->bottomLeftCorner(2 * n, a0) = F.bottomLeftCorner(2 * n, a0);
  f_x->bottomRightCorner(2 * n, 2 * n) = F.bottomRightCorner(2 * n, 2 * n);
  // Chain rule through G̃ = P (a1 g_1 + a2 g_2): the g_k columns gain a_k (∂f/∂G̃) P, with
  // ∂f/∂G̃ the plant's G̃ columns on the predictor's rows.
  const MatrixX& P = lifting.collocation_inverse();
  auto& chain = w.reduce_chain;
  chain.topRows(a0).noalias() = F.block(0, a0, a0, n) * P;
  chain.bottomRows(2 * n).noalias() = F.block(a0 + n, a0, 2 * n, n) * P;
  f_x->middleCols(a0, n) += wagner.a1 * chain;
  f_x->middleCols(a0 + n, n) += wagner.a2 * chain;
}
int PlantPredictor::nu() const { return model_.nu(); }
int PlantPredictor::nr() const { return 12 + model_.nu(); }

void PlantPredictor::Dynamics(double, const Eigen::Ref<const VectorX>& x,
                              const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> f,
                              MatrixX* f_x, MatrixX* f_u) {
  if (states_ == PredictorStates::kFull) {
    FullDynamics(x, u, f, f_x, f_u);
    return;
  }
  Workspaces& w = *ws_;
  Expand(x);
  const bool with_jacobians = f_x != nullptr || f_u != nullptr;
  FullDynamics(w.plant_x, u, w.plant_f, f_x ? &w.plant_f_x : nullptr,
               f_u ? &w.plant_f_u : nullptr);
  Reduce(f, f_x, f_u, with_jacobians);
}

void PlantPredictor::ReferenceDynamics(const Eigen::Ref<const VectorX>& x,
                                       const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> f,
                                       MatrixX* f_x, MatrixX* f_u) {
  if (states_ == PredictorStates::kFull) {
    FullReferenceDynamics(x, u, f, f_x, f_u);
    return;
  }
  Workspaces& w = *ws_;
  Expand(x);
  w.plant_f_x_zeros_kept = false;
  FullReferenceDynamics(w.plant_x, u, w.plant_f, &w.plant_f_x, &w.plant_f_u);
  Reduce(f, f_x, f_u, true);
}

void PlantPredictor::FullDynamics(const Eigen::Ref<const VectorX>& x,
                                  const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> f,
                                  MatrixX* f_x, MatrixX* f_u) {
  if (f_x == nullptr && f_u == nullptr) {
    if (!plant::EvaluateDynamics<double>(model_, options_, x, u, false, &ws_->scalar, f)) {
      f.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    return;
  }
  Workspaces& w = *ws_;
  if (!UsesStructuredJacobian()) {
    if (f_x == &w.plant_f_x) w.plant_f_x_zeros_kept = false;
    FullReferenceDynamics(x, u, f, f_x, f_u);
    return;
  }
  const int nx = model_.nx(), nu = model_.nu();
  const int n_state = NonlinearStateCount(model_);
  if (f_x == nullptr && nu <= kControlJetWidth) {
    // ∂f/∂u only (the condensed SQP step needs no ∂f/∂x at a fixed initial node): one pass
    // with Jets over the commands, a quarter of the structured pass's width.
    for (int i = 0; i < nx; ++i) w.control_x[i] = JetControl(x[i]);
    for (int i = 0; i < nu; ++i) w.control_u[i] = JetControl(u[i], i);
    if (!internal::EvaluateJetDynamics(jet_code_, model_, options_, w.control_x, w.control_u,
                                       &w.control, &w.control_x_dot)) {
      f.setConstant(std::numeric_limits<double>::quiet_NaN());
      f_u->setConstant(std::numeric_limits<double>::quiet_NaN());
      return;
    }
    for (int r = 0; r < nx; ++r) f[r] = w.control_x_dot[r].a;
    for (int c = 0; c < nu; ++c) {
      for (int r = 0; r < nx; ++r) (*f_u)(r, c) = w.control_x_dot[r].v[c];
    }
    return;
  }
  const bool owned_f_x = f_x == &w.plant_f_x;
  auto fail = [&] {
    if (owned_f_x) w.plant_f_x_zeros_kept = false;
    f.setConstant(std::numeric_limits<double>::quiet_NaN());
    if (f_x) f_x->setConstant(std::numeric_limits<double>::quiet_NaN());
    if (f_u) f_u->setConstant(std::numeric_limits<double>::quiet_NaN());
  };
  // One Jet pass over the variables that enter nonlinearly; the aerodynamic states ride along
  // as constants.
  for (int i = 0; i < nx; ++i) {
    w.fast_x[i] = JetFast(x[i]);
    const int lane = i - kFirstNonlinearState;
    if (lane >= 0 && lane < n_state) w.fast_x[i].v[lane] = 1.0;
  }
  for (int i = 0; i < nu; ++i) w.fast_u[i] = JetFast(u[i], n_state + i);
  if (!internal::EvaluateJetDynamics(jet_code_, model_, options_, w.fast_x, w.fast_u, &w.fast,
                                     &w.fast_x_dot)) {
    fail();
    return;
  }
  for (int r = 0; r < nx; ++r) f[r] = w.fast_x_dot[r].a;
  if (f_u) {
    for (int c = 0; c < nu; ++c) {
      for (int r = 0; r < nx; ++r) (*f_u)(r, c) = w.fast_x_dot[r].v[n_state + c];
    }
  }
  if (f_x == nullptr) return;
  if (!(owned_f_x && w.plant_f_x_zeros_kept)) f_x->setZero();
  for (int c = 0; c < n_state; ++c) {
    double* column = f_x->col(kFirstNonlinearState + c).data();
    for (int r = 0; r < nx; ++r) column[r] = w.fast_x_dot[r].v[c];
  }
  if (options_.aerodynamics) FillAerodynamicColumns(x, f_x);
  if (owned_f_x) w.plant_f_x_zeros_kept = true;
}

bool PlantPredictor::UsesStructuredJacobian() const {
  return NonlinearStateCount(model_) + model_.nu() <= kPredictorJetWidth;
}

void PlantPredictor::FillAerodynamicColumns(const Eigen::Ref<const VectorX>& x, MatrixX* f_x) {
  Workspaces& w = *ws_;
  const aero::AeroModel& am = model_.aero();
  const aero::UnsteadyLiftModel& lifting = am.unsteady();
  const aero::WagnerCoefficients& wagner = lifting.options().wagner;
  const int n = am.num_strips();
  const int a0 = model_.layout().aero;
  const MatrixX& P = lifting.collocation_inverse();
  const MatrixX& K = lifting.induction();
  const MatrixX& S = lifting.sine();
  MatrixX& J = *f_x;
  // ξ̇ = A(U) ξ + B(U) q (unsteady_lift.h, Eq. 8) with U the strip speeds of this evaluation,
  // written column by column (J is column-major).
  double* l1 = w.lag_rate_1.data();
  double* l2 = w.lag_rate_2.data();
  for (int j = 0; j < n; ++j) {
    const double rate = w.fast.aero.speed[j].a / lifting.semichord()[j];
    l1[j] = wagner.eps1 * rate;
    l2[j] = wagner.eps2 * rate;
  }
  for (int m = 0; m < n; ++m) {
    // G̃_m's column: -Λ_i K on the lag rows; W K for the G̃ rows below.
    double* column = J.col(a0 + m).data();
    const double* k = K.col(m).data();
    double* wk = w.scaled_induction.col(m).data();
    for (int j = 0; j < n; ++j) {
      column[a0 + n + j] = -l1[j] * k[j];
      column[a0 + 2 * n + j] = -l2[j] * k[j];
      wk[j] = (wagner.a1 * l1[j] + wagner.a2 * l2[j]) * k[j];
    }
  }
  for (int j = 0; j < n; ++j) {
    // g_1,j's and g_2,j's columns: -a_k λ_k,j P(:, j) on the G̃ rows, -λ_k,j on their own row.
    double* c1 = J.col(a0 + n + j).data();
    double* c2 = J.col(a0 + 2 * n + j).data();
    const double* pj = P.col(j).data();
    const double s1 = -wagner.a1 * l1[j], s2 = -wagner.a2 * l2[j];
    for (int i = 0; i < n; ++i) {
      c1[a0 + i] = s1 * pj[i];
      c2[a0 + i] = s2 * pj[i];
    }
    c1[a0 + n + j] = -l1[j];
    c2[a0 + 2 * n + j] = -l2[j];
  }
  // -P W K: a 16 × 16 product, cheaper coefficient by coefficient than through Eigen's
  // blocked GEMM at this size.
  J.block(a0, a0, n, n).noalias() = -(P.lazyProduct(w.scaled_induction));
  if (!am.options().unsteady_lift) return;  // the mechanics see the quasi-steady lift only
  // The mechanics: L_j = ρ w_j U_j (S G)_j with G = ψ0 P q + G̃, so ∂L_j/∂G̃ = ρ w_j U_j S_j·;
  // one newton of lift on strip j adds g_j = [F; p × F; jv · F] to the right-hand side of (K4):
  // ∂rhs/∂G̃ = [g_0 ... g_N-1] S.
  const double rho = lifting.options().air_density_kgpm3;
  const auto& width = lifting.geometry().width_m;
  MatrixX& g_columns = w.lift_generalized;
  for (int j = 0; j < n; ++j) {
    const Vector3d force = w.fast.strip_lift_direction_B.col(j);
    Vector3d p, jv;
    for (int k = 0; k < 3; ++k) {
      p[k] = w.fast.strip_p(k, j).a;
      jv[k] = w.fast.strip_jv(k, j).a;
    }
    const double c = rho * width[j] * w.fast.aero.speed[j].a;
    g_columns.col(j) << c * force, c * p.cross(force), c * jv.dot(force);
  }
  w.lift_rhs.noalias() = g_columns.lazyProduct(S);
  // ∂ẇ'/∂G̃ on the free rows of (K4) (plant_dynamics.h): M_ff⁻¹ ∂rhs_f, all N columns in one
  // solve; prescribed rows 0.
  bool prescribed[7];
  for (int i = 0; i < 6; ++i) prescribed[i] = options_.stand.Holds(i);
  prescribed[6] = options_.crank_mode == plant::CrankMode::kRegulated;
  int free_rows[7];
  int n_free = 0;
  for (int i = 0; i < 7; ++i) {
    if (!prescribed[i]) free_rows[n_free++] = i;
  }
  using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 7, 7>;
  SmallMatrix mf(n_free, n_free);
  for (int a = 0; a < n_free; ++a) {
    for (int b = 0; b < n_free; ++b) mf(a, b) = w.fast.mass_matrix(free_rows[a], free_rows[b]).a;
  }
  const Eigen::LLT<SmallMatrix> llt(mf);
  auto b = w.lift_free.topRows(n_free);
  for (int a = 0; a < n_free; ++a) b.row(a) = w.lift_rhs.row(free_rows[a]);
  llt.solveInPlace(b);
  // R_WB from q/|q| (the plant's formula).
  using L = plant::StateLayout;
  Eigen::Quaterniond q(x[L::kAttitude], x[L::kAttitude + 1], x[L::kAttitude + 2],
                       x[L::kAttitude + 3]);
  q.normalize();
  const Matrix3d R = q.toRotationMatrix();
  Eigen::Matrix<double, 7, 1> rhs;
  for (int m = 0; m < n; ++m) {
    rhs.setZero();
    for (int a = 0; a < n_free; ++a) rhs[free_rows[a]] = b(a, m);
    const Vector3d a_w = R * rhs.head<3>();
    double* column = J.col(a0 + m).data();
    for (int k = 0; k < 3; ++k) {
      column[L::kVelocity + k] = a_w[k];
      column[L::kBodyRate + k] = rhs[3 + k];
    }
    column[L::kCrankRate] = rhs[6];
  }
}

void PlantPredictor::FullReferenceDynamics(const Eigen::Ref<const VectorX>& x,
                                           const Eigen::Ref<const VectorX>& u,
                                           Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u) {
  const int nx = model_.nx(), nu = model_.nu(), n = nx + nu;
  Workspaces& w = *ws_;
  for (int start = 0; start < n; start += kJetChunk) {
    for (int i = 0; i < nx; ++i) {
      w.x[i] = Jet(x[i]);
      if (i >= start && i < start + kJetChunk) w.x[i].v[i - start] = 1.0;
    }
    for (int i = 0; i < nu; ++i) {
      w.u[i] = Jet(u[i]);
      if (nx + i >= start && nx + i < start + kJetChunk) w.u[i].v[nx + i - start] = 1.0;
    }
    if (!plant::EvaluateDynamics<Jet>(model_, options_, w.x, w.u, false, &w.jet, w.x_dot)) {
      f.setConstant(std::numeric_limits<double>::quiet_NaN());
      if (f_x) f_x->setConstant(std::numeric_limits<double>::quiet_NaN());
      if (f_u) f_u->setConstant(std::numeric_limits<double>::quiet_NaN());
      return;
    }
    for (int r = 0; r < nx; ++r) {
      if (start == 0) f[r] = w.x_dot[r].a;
      for (int c = start; c < std::min(n, start + kJetChunk); ++c) {
        const double value = w.x_dot[r].v[c - start];
        if (c < nx) {
          if (f_x) (*f_x)(r, c) = value;
        } else if (f_u) {
          (*f_u)(r, c - nx) = value;
        }
      }
    }
  }
}

void PlantPredictor::StageResidual(double, const Eigen::Ref<const VectorX>& x,
                                   const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> r,
                                   MatrixX* r_x, MatrixX* r_u) {
  using L = plant::StateLayout;
  const int nu = model_.nu();
  const double s1 = std::sqrt(cost_.attitude_weight);
  const double s2 = std::sqrt(cost_.rate_weight);
  const double su = std::sqrt(cost_.effort_weight);
  // R(q/|q|) - I, differentiated by Jets over the quaternion.
  Eigen::Matrix<Jet4, 4, 1> q;
  for (int i = 0; i < 4; ++i) q[i] = Jet4(x[L::kAttitude + i], i);
  const Eigen::Matrix<Jet4, 3, 3> rot = plant::RotationFromQuaternion(q);
  if (r_x) r_x->setZero();
  if (r_u) r_u->setZero();
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      const int row = 3 * j + i;
      r[row] = s1 * (rot(i, j).a - (i == j ? 1.0 : 0.0));
      if (r_x) {
        for (int k = 0; k < 4; ++k) (*r_x)(row, L::kAttitude + k) = s1 * rot(i, j).v[k];
      }
    }
  }
  for (int i = 0; i < 3; ++i) {
    r[9 + i] = s2 * x[L::kBodyRate + i];
    if (r_x) (*r_x)(9 + i, L::kBodyRate + i) = s2;
  }
  r.tail(nu) = su * (u - nominal_u_);
  if (r_u) r_u->bottomRows(nu).diagonal().setConstant(su);
}

}  // namespace primer::control
