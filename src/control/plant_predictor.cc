#include "control/plant_predictor.h"

#include <cmath>
#include <limits>

#include <ceres/jet.h>

#include "common/error.h"
#include "plant/plant_dynamics.h"

namespace primer::control {

using Jet = ceres::Jet<double, kJetChunk>;
using Jet4 = ceres::Jet<double, 4>;

struct PlantPredictor::Workspaces {
  explicit Workspaces(const plant::PlantModel& model)
      : scalar(model), jet(model), x(model.nx()), u(model.nu()), x_dot(model.nx()) {}
  plant::DynamicsWorkspace<double> scalar;
  plant::DynamicsWorkspace<Jet> jet;
  plant::VectorXT<Jet> x, u, x_dot;
};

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
                               const PredictorCost& cost)
    : model_(model), options_(options), cost_(cost), nominal_u_(model.NominalCommands()),
      ws_(std::make_unique<Workspaces>(model)) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(cost.IsValid(&why), why);
}

PlantPredictor::~PlantPredictor() = default;

int PlantPredictor::nx() const { return model_.nx(); }
int PlantPredictor::nu() const { return model_.nu(); }
int PlantPredictor::nr() const { return 12 + model_.nu(); }

void PlantPredictor::Dynamics(double, const Eigen::Ref<const VectorX>& x,
                              const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> f,
                              MatrixX* f_x, MatrixX* f_u) {
  const int nx = model_.nx(), nu = model_.nu(), n = nx + nu;
  if (f_x == nullptr && f_u == nullptr) {
    if (!plant::EvaluateDynamics<double>(model_, options_, x, u, false, &ws_->scalar, f)) {
      f.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    return;
  }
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
  q /= sqrt(q.squaredNorm());
  const Jet4 w = q[0], a = q[1], b = q[2], c = q[3];
  Eigen::Matrix<Jet4, 3, 3> rot;
  rot << 1.0 - 2.0 * (b * b + c * c), 2.0 * (a * b - w * c), 2.0 * (a * c + w * b),
      2.0 * (a * b + w * c), 1.0 - 2.0 * (a * a + c * c), 2.0 * (b * c - w * a),
      2.0 * (a * c - w * b), 2.0 * (b * c + w * a), 1.0 - 2.0 * (a * a + b * b);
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
