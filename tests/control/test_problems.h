#pragma once

// Optimal-control problems with known answers, shared by the control tests and benchmarks.

#include <cmath>

#include "control/optimal_control_problem.h"

namespace primer::control::testing {

// ẍ = u, x = (position, velocity); r = u, so J = ∫ ½u² dt with the Simpson quadrature.
class DoubleIntegrator : public OptimalControlProblem {
 public:
  int nx() const override { return 2; }
  int nu() const override { return 1; }
  int nr() const override { return 1; }
  bool IsTimeInvariant() const override { return true; }
  void Dynamics(double, const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>& u,
                Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u) override {
    f << x[1], u[0];
    if (f_x) *f_x << 0, 1, 0, 0;
    if (f_u) *f_u << 0, 1;
  }
  void StageResidual(double, const Eigen::Ref<const VectorX>&, const Eigen::Ref<const VectorX>& u,
                     Eigen::Ref<VectorX> r, MatrixX* r_x, MatrixX* r_u) override {
    r[0] = u[0];
    if (r_x) r_x->setZero();
    if (r_u) (*r_u)(0, 0) = 1.0;
  }
};

// A nonlinear, time-varying problem that exercises every Jacobian term: a forced pendulum with a
// second control, and a residual nonlinear in state and control.
class ForcedPendulum : public OptimalControlProblem {
 public:
  explicit ForcedPendulum(bool time_invariant = false) : time_invariant_(time_invariant) {}
  int nx() const override { return 3; }
  int nu() const override { return 2; }
  int nr() const override { return 4; }
  bool IsTimeInvariant() const override { return time_invariant_; }
  void Dynamics(double t, const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>& u,
                Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u) override {
    const double w = time_invariant_ ? 0.0 : std::sin(3.0 * t);
    f << x[1], -std::sin(x[0]) - 0.1 * x[1] * x[2] + u[0] + w, u[1] * x[0] - x[2] * x[2];
    if (f_x) {
      *f_x << 0, 1, 0, -std::cos(x[0]), -0.1 * x[2], -0.1 * x[1], u[1], 0, -2 * x[2];
    }
    if (f_u) *f_u << 0, 0, 1, 0, 0, x[0];
  }
  void StageResidual(double t, const Eigen::Ref<const VectorX>& x,
                     const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> r, MatrixX* r_x,
                     MatrixX* r_u) override {
    const double c = time_invariant_ ? 1.0 : std::cos(t);
    r << std::sin(x[0]) * c, x[1] * x[2], 0.5 * u[0], u[1] * u[1] + x[0];
    if (r_x) *r_x << std::cos(x[0]) * c, 0, 0, 0, x[2], x[1], 0, 0, 0, 1, 0, 0;
    if (r_u) *r_u << 0, 0, 0, 0, 0.5, 0, 0, 2 * u[1];
  }

 private:
  bool time_invariant_;
};

// ẋ = x² (u unused): x(t) = x0 / (1 - x0 t), smooth for x0 t < 1.
class ScalarRiccati : public OptimalControlProblem {
 public:
  int nx() const override { return 1; }
  int nu() const override { return 1; }
  int nr() const override { return 1; }
  bool IsTimeInvariant() const override { return true; }
  void Dynamics(double, const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>&,
                Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u) override {
    f[0] = x[0] * x[0];
    if (f_x) (*f_x)(0, 0) = 2 * x[0];
    if (f_u) f_u->setZero();
  }
  void StageResidual(double, const Eigen::Ref<const VectorX>&, const Eigen::Ref<const VectorX>& u,
                     Eigen::Ref<VectorX> r, MatrixX* r_x, MatrixX* r_u) override {
    r[0] = u[0];
    if (r_x) r_x->setZero();
    if (r_u) (*r_u)(0, 0) = 1.0;
  }
};

// ẍ = u with r = (u, 1): J = ∫ (½u² + ½) dt, a time penalty for free-horizon tests.
class TimedDoubleIntegrator : public DoubleIntegrator {
 public:
  int nr() const override { return 2; }
  void StageResidual(double, const Eigen::Ref<const VectorX>&, const Eigen::Ref<const VectorX>& u,
                     Eigen::Ref<VectorX> r, MatrixX* r_x, MatrixX* r_u) override {
    r << u[0], 1.0;
    if (r_x) r_x->setZero();
    if (r_u) *r_u << 1.0, 0.0;
  }
};

// Inverted pendulum θ̈ = sin θ - 0.2 θ̇ + u, x = (θ, θ̇); r = (3θ, θ̇, 0.3u) at the nodes.
class InvertedPendulum : public OptimalControlProblem {
 public:
  int nx() const override { return 2; }
  int nu() const override { return 1; }
  int nr() const override { return 3; }
  bool IsTimeInvariant() const override { return true; }
  void Dynamics(double, const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>& u,
                Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u) override {
    f << x[1], std::sin(x[0]) - 0.2 * x[1] + u[0];
    if (f_x) *f_x << 0, 1, std::cos(x[0]), -0.2;
    if (f_u) *f_u << 0, 1;
  }
  void StageResidual(double, const Eigen::Ref<const VectorX>& x,
                     const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> r, MatrixX* r_x,
                     MatrixX* r_u) override {
    r << 3.0 * x[0], x[1], 0.3 * u[0];
    if (r_x) *r_x << 3, 0, 0, 1, 0, 0;
    if (r_u) *r_u << 0, 0, 0.3;
  }
};

}  // namespace primer::control::testing
