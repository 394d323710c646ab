#include "control/mpc_problem.h"

#include <cmath>

#include <ceres/jet.h>

#include "common/error.h"

namespace primer::control {

bool MpcCost::IsValid(std::string* why) const {
  std::string problem;
  if (CheckFields(*this, &problem)) return true;
  if (why) *why = "MpcCost: " + problem;
  return false;
}

std::string_view ToString(MpcPrimerModes modes) {
  switch (modes) {
    case MpcPrimerModes::kAll:
      return "all";
    case MpcPrimerModes::kDifferential:
      return "differential";
  }
  PRIMER_DEMAND(false);
  return {};
}

MpcPrimerModes MpcPrimerModesFromString(std::string_view text) {
  if (text == "all") return MpcPrimerModes::kAll;
  if (text == "differential") return MpcPrimerModes::kDifferential;
  PRIMER_THROW("MpcPrimerModes: '", std::string(text), "' is not one of all, differential");
}

namespace {
PredictorCost UnusedCost() { return PredictorCost{}; }
}  // namespace

MpcProblem::MpcProblem(const plant::PlantModel& model, const plant::PlantOptions& options,
                       const MpcCost& cost, MpcPrimerModes modes, PredictorStates states)
    : model_(model), predictor_(model, options, UnusedCost(), states), cost_(cost),
      modes_(modes) {
  std::string why;
  PRIMER_THROW_UNLESS(cost.IsValid(&why), why);
  state_scale_ = VectorX::Ones(predictor_.nx());
  state_scale_.segment(plant::StateLayout::kPrimers, model.nu()).setConstant(kControlScale);
  nominal_u_scaled_ = model.NominalCommands() / kControlScale;
  x_plant_.resize(predictor_.nx());
  u_plant_.resize(model.nu());
  const int nu = model.nu(), ns = model.num_sites();
  if (modes == MpcPrimerModes::kAll) {
    control_map_ = MatrixX::Identity(nu, nu);
    control_offset_ = VectorX::Zero(nu);
  } else {
    PRIMER_THROW_UNLESS(ns >= 1, "MpcProblem: primer_modes = differential, but the plant has no "
                        "primer sites");
    control_map_ = MatrixX::Zero(nu, ns);
    control_map_.topRows(ns).setIdentity();
    control_map_.bottomRows(ns) = -MatrixX::Identity(ns, ns);
    control_offset_ = nominal_u_scaled_;
    f_u_plant_.resize(model.nx(), nu);
    r_u_plant_.resize(nr(), nu);
  }
  u_scaled_.resize(nu);
}

VectorX MpcProblem::PlantCommands(const Eigen::Ref<const VectorX>& v) const {
  PRIMER_THROW_UNLESS(v.size() == nu(), "MpcProblem::PlantCommands: v has size ", v.size(),
                      ", expected ", nu());
  if (modes_ == MpcPrimerModes::kAll) return v;
  return control_offset_ + control_map_ * v;
}

VectorX MpcProblem::ControlsOf(const Eigen::Ref<const VectorX>& u) const {
  PRIMER_THROW_UNLESS(u.size() == model_.nu(), "MpcProblem::ControlsOf: u has size ", u.size(),
                      ", expected ", model_.nu());
  if (modes_ == MpcPrimerModes::kAll) return u;
  // M has orthogonal columns of squared norm 2: M⁺ = ½ Mᵀ.
  return 0.5 * control_map_.transpose() * (u - control_offset_);
}

void MpcProblem::SetReference(const Matrix3d& attitude, const Vector3d& body_rate) {
  reference_ = [attitude, body_rate](double, Matrix3d* a, Vector3d* w) {
    *a = attitude;
    *w = body_rate;
  };
}

void MpcProblem::SetReference(Reference reference) {
  PRIMER_THROW_UNLESS(static_cast<bool>(reference), "MpcProblem::SetReference: empty reference");
  reference_ = std::move(reference);
}

VectorX MpcProblem::ToScaled(const Eigen::Ref<const VectorX>& x) const {
  return predictor_.PredictorState(x).cwiseQuotient(state_scale_);
}

VectorX MpcProblem::FromScaled(const Eigen::Ref<const VectorX>& x_scaled) const {
  PRIMER_THROW_UNLESS(x_scaled.size() == nx(), "MpcProblem::FromScaled: size ", x_scaled.size(),
                      ", must be ", nx());
  return predictor_.PlantState(x_scaled.cwiseProduct(state_scale_));
}

void MpcProblem::Dynamics(double t, const Eigen::Ref<const VectorX>& x,
                          const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> f, MatrixX* f_x,
                          MatrixX* f_u) {
  const bool mapped = modes_ != MpcPrimerModes::kAll;
  x_plant_ = x.cwiseProduct(state_scale_);
  if (mapped) {
    u_scaled_.noalias() = control_map_ * u;
    u_scaled_ += control_offset_;
    u_plant_ = kControlScale * u_scaled_;
  } else {
    u_plant_ = kControlScale * u;
  }
  MatrixX* f_u_plant = mapped && f_u ? &f_u_plant_ : f_u;
  predictor_.Dynamics(t, x_plant_, u_plant_, f, f_x, f_u_plant);
  f.array() /= state_scale_.array();
  if (f_x) {
    // S⁻¹ f_x S: rows divided, columns multiplied by the scale.
    f_x->array().colwise() /= state_scale_.array();
    f_x->array().rowwise() *= state_scale_.transpose().array();
  }
  if (f_u_plant) {
    f_u_plant->array().colwise() /= state_scale_.array();
    *f_u_plant *= kControlScale;
  }
  if (mapped && f_u) f_u->noalias() = f_u_plant_ * control_map_;
}

void MpcProblem::StageResidual(double t, const Eigen::Ref<const VectorX>& x,
                               const Eigen::Ref<const VectorX>& v, Eigen::Ref<VectorX> r,
                               MatrixX* r_x, MatrixX* r_v) {
  using L = plant::StateLayout;
  // The cost is over the plant's commands u = u_offset + M v (kAll: u = v).
  const bool mapped = modes_ != MpcPrimerModes::kAll;
  if (mapped) {
    u_scaled_.noalias() = control_map_ * v;
    u_scaled_ += control_offset_;
  }
  const Eigen::Ref<const VectorX> u = mapped ? Eigen::Ref<const VectorX>(u_scaled_) : v;
  MatrixX* r_u = mapped && r_v ? &r_u_plant_ : r_v;
  using Jet4 = ceres::Jet<double, 4>;
  const int nu = model_.nu();
  const double s1 = std::sqrt(cost_.attitude_weight);
  const double s2 = std::sqrt(cost_.rate_weight);
  const double su = std::sqrt(cost_.effort_weight);
  Matrix3d reference_attitude = Matrix3d::Identity();
  Vector3d reference_rate = Vector3d::Zero();
  if (reference_) reference_(t, &reference_attitude, &reference_rate);
  // R(q/|q|), differentiated by Jets over the quaternion; the residual is R_refᵀ R - I.
  Eigen::Matrix<Jet4, 4, 1> q;
  for (int i = 0; i < 4; ++i) q[i] = Jet4(x[L::kAttitude + i], i);
  const Eigen::Matrix<Jet4, 3, 3> rot = plant::RotationFromQuaternion(q);
  if (r_x) r_x->setZero();
  if (r_u) r_u->setZero();
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) {
      // (R_refᵀ R)(i, j) = Σ_k R_ref(k, i) R(k, j).
      Jet4 e(0.0);
      for (int k = 0; k < 3; ++k) e += reference_attitude(k, i) * rot(k, j);
      const int row = 3 * j + i;
      r[row] = s1 * (e.a - (i == j ? 1.0 : 0.0));
      if (r_x) {
        for (int k = 0; k < 4; ++k) (*r_x)(row, L::kAttitude + k) = s1 * e.v[k];
      }
    }
  }
  for (int i = 0; i < 3; ++i) {
    r[9 + i] = s2 * (x[L::kBodyRate + i] - reference_rate[i]);
    if (r_x) (*r_x)(9 + i, L::kBodyRate + i) = s2;
  }
  r.segment(12, nu) = su * (u - nominal_u_scaled_);
  if (r_u) r_u->middleRows(12, nu).diagonal().setConstant(su);
  const double sv = std::sqrt(cost_.primer_rate_weight);
  r.tail(nu) = sv * (u - x.segment(L::kPrimers, nu));
  if (r_u) r_u->bottomRows(nu).diagonal().setConstant(sv);
  if (r_x) r_x->bottomRows(nu).middleCols(L::kPrimers, nu).diagonal().setConstant(-sv);
  if (mapped && r_v) r_v->noalias() = r_u_plant_ * control_map_;
}

}  // namespace primer::control
