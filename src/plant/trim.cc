#include "plant/trim.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <memory>
#include <numeric>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <ceres/ceres.h>
#include <ceres/jet.h>
#include <yaml-cpp/yaml.h>

#include "common/builtin_files.h"
#include "common/units.h"
#include "common/yaml_reader.h"
#include "linkage/mechanism_io.h"
#include "plant/plant_dynamics.h"
#include "plant/simulate.h"

namespace primer::plant {

// Defined in the generated builtin_plants.cc (the text of studies/plants/*.yaml).
namespace internal {
std::span<const BuiltinFile> BuiltinPlants();
}  // namespace internal

namespace {

using Jet = ceres::Jet<double, kTangentChunk>;
using L = StateLayout;

std::string Str(double v) { return ::primer::internal::Concatenate(v); }

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

template <typename T>
double ValueOf(const T& x) {
  return ::primer::plant::internal::Value(x);
}

// Steps of one flapping period; the period must be a whole number of RK4 steps so that the
// crank comes back to its phase.
int PeriodSteps(const PlantModel& model, const PlantOptions& options) {
  const double f = model.parameters().flapping_frequency_hz;
  const double ratio = 1.0 / (f * options.time_step_s);
  const long n = std::lround(ratio);
  PRIMER_THROW_UNLESS(n >= 1 && std::abs(ratio - static_cast<double>(n)) <= 1e-6 * ratio,
                      "Trim: the period 1/f = ", Str(1.0 / f), " s is not a whole number of ",
                      "time steps (time_step_s = ", Str(options.time_step_s), ")");
  return static_cast<int>(n);
}

// The RK4 step of simulate.cc's Step() on scalar T (double or Jet): the same stages, the same
// quaternion projection.
template <typename T>
class Integrator {
 public:
  explicit Integrator(const PlantModel& model)
      : model_(model),
        ws_(model),
        k1_(model.nx()),
        k2_(model.nx()),
        k3_(model.nx()),
        k4_(model.nx()),
        stage_(model.nx()),
        u_(model.nu()) {
    const VectorX u = model.NominalCommands();
    for (int i = 0; i < model.nu(); ++i) u_[i] = T(u[i]);
  }

  bool Step(const PlantOptions& options, double dt, VectorXT<T>* x, std::string* why) {
    auto eval = [&](const VectorXT<T>& at, VectorXT<T>* k) {
      if (!EvaluateDynamics<T>(model_, options, at, u_, false, &ws_, *k)) {
        if (why != nullptr) *why = ws_.failure;
        return false;
      }
      return true;
    };
    if (!eval(*x, &k1_)) return false;
    stage_ = *x + (0.5 * dt) * k1_;
    if (!eval(stage_, &k2_)) return false;
    stage_ = *x + (0.5 * dt) * k2_;
    if (!eval(stage_, &k3_)) return false;
    stage_ = *x + dt * k3_;
    if (!eval(stage_, &k4_)) return false;
    *x += (dt / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
    using std::sqrt;
    const T norm = sqrt(x->template segment<4>(L::kAttitude).squaredNorm());
    if (std::isfinite(ValueOf(norm)) && ValueOf(norm) > 0.0) {
      x->template segment<4>(L::kAttitude) /= norm;
    }
    for (int i = 0; i < x->size(); ++i) {
      if (!std::isfinite(ValueOf((*x)[i]))) {
        if (why != nullptr) *why = "state not finite";
        return false;
      }
    }
    double v2 = 0.0, w2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      v2 += ValueOf((*x)[L::kVelocity + k]) * ValueOf((*x)[L::kVelocity + k]);
      w2 += ValueOf((*x)[L::kBodyRate + k]) * ValueOf((*x)[L::kBodyRate + k]);
    }
    if (std::sqrt(v2) > options.max_speed_mps || std::sqrt(w2) > options.max_rate_radps) {
      if (why != nullptr) *why = "state diverged";
      return false;
    }
    return true;
  }

 private:
  const PlantModel& model_;
  DynamicsWorkspace<T> ws_;
  VectorXT<T> k1_, k2_, k3_, k4_, stage_, u_;
};

// Value and Jacobian of read(P(build(z))) - (subtract_initial ? read(build(z)) : 0) with
// respect to z, by Jets over one period, kTangentChunk directions per pass.
template <class Build, class Read>
bool JetPeriod(const PlantModel& model, const PlantOptions& options, const VectorX& z0,
               const Build& build, const Read& read, bool subtract_initial, VectorX* value,
               MatrixX* jacobian, std::string* why) {
  const int n = static_cast<int>(z0.size());
  const int steps = PeriodSteps(model, options);
  const double dt = options.time_step_s;
  Integrator<Jet> integrator(model);
  for (int start = 0; start < std::max(n, 1); start += kTangentChunk) {
    VectorXT<Jet> z(n);
    for (int i = 0; i < n; ++i) {
      z[i] = Jet(z0[i]);
      if (i >= start && i < start + kTangentChunk) z[i].v[i - start] = 1.0;
    }
    VectorXT<Jet> x = build(z);
    const VectorXT<Jet> out0 = read(x);
    for (int s = 0; s < steps; ++s) {
      if (!integrator.Step(options, dt, &x, why)) return false;
    }
    VectorXT<Jet> out = read(x);
    if (subtract_initial) out -= out0;
    if (start == 0) {
      value->resize(out.size());
      jacobian->resize(out.size(), n);
      for (int i = 0; i < out.size(); ++i) (*value)[i] = out[i].a;
    }
    for (int j = start; j < std::min(n, start + kTangentChunk); ++j) {
      for (int i = 0; i < out.size(); ++i) (*jacobian)(i, j) = out[i].v[j - start];
    }
  }
  return true;
}

// q_a ⊗ q_b, (w, x, y, z).
template <typename T, typename A, typename B>
Eigen::Matrix<T, 4, 1> QuatMul(const A& a, const B& b) {
  Eigen::Matrix<T, 4, 1> r;
  r[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
  r[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
  r[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
  r[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
  return r;
}

// x_ref ⊕ δ on scalar T (ReducedCoordinates).
template <typename T>
VectorXT<T> RetractT(const PlantModel& model, const VectorX& x_ref, const VectorXT<T>& d) {
  const int nx = model.nx(), ns = model.num_sites();
  const aero::UnsteadyLiftModel& ul = model.aero().unsteady();
  const int N = ul.num_stations();
  VectorXT<T> x(nx);
  for (int i = 0; i < nx; ++i) x[i] = T(x_ref[i]);
  using std::sqrt;
  Eigen::Matrix<T, 4, 1> e;
  e << T(1.0), 0.5 * d[0], 0.5 * d[1], 0.5 * d[2];
  e /= sqrt(e.squaredNorm());
  const Eigen::Matrix<T, 4, 1> q = QuatMul<T>(x_ref.segment<4>(L::kAttitude), e);
  for (int k = 0; k < 4; ++k) x[L::kAttitude + k] = q[k];
  for (int k = 0; k < 3; ++k) {
    x[L::kVelocity + k] += d[3 + k];
    x[L::kBodyRate + k] += d[6 + k];
  }
  x[L::kCrank] += d[9];
  x[L::kCrankRate] += d[10];
  for (int k = 0; k < 2 * ns; ++k) x[L::kPrimers + k] += d[11 + k];
  const int a = model.layout().aero, r = 11 + 2 * ns;
  const double a1 = ul.options().wagner.a1, a2 = ul.options().wagner.a2;
  VectorXT<T> mix(N);
  for (int j = 0; j < N; ++j) {
    x[a + N + j] += d[r + j];
    x[a + 2 * N + j] += d[r + N + j];
    mix[j] = a1 * d[r + j] + a2 * d[r + N + j];
  }
  const MatrixX& P = ul.collocation_inverse();
  for (int i = 0; i < N; ++i) {
    T s = T(0.0);
    for (int j = 0; j < N; ++j) s += P(i, j) * mix[j];
    x[a + i] += s;
  }
  return x;
}

// x ⊖ x_ref on scalar T.
template <typename T>
VectorXT<T> LocalT(const PlantModel& model, const VectorX& x_ref, const VectorXT<T>& x) {
  const int ns = model.num_sites();
  const int N = model.aero().unsteady().num_stations();
  const int nr = 11 + 2 * ns + 2 * N;
  VectorXT<T> d(nr);
  const Vector4d r = x_ref.segment<4>(L::kAttitude);
  Eigen::Matrix<T, 4, 1> conj;
  conj << T(r[0]), T(-r[1]), T(-r[2]), T(-r[3]);
  const Eigen::Matrix<T, 4, 1> rel = QuatMul<T>(conj, x.template segment<4>(L::kAttitude));
  for (int k = 0; k < 3; ++k) {
    d[k] = 2.0 * rel[1 + k] / rel[0];
    d[3 + k] = x[L::kVelocity + k] - x_ref[L::kVelocity + k];
    d[6 + k] = x[L::kBodyRate + k] - x_ref[L::kBodyRate + k];
  }
  d[9] = x[L::kCrank] - x_ref[L::kCrank];
  d[10] = x[L::kCrankRate] - x_ref[L::kCrankRate];
  for (int k = 0; k < 2 * ns; ++k) d[11 + k] = x[L::kPrimers + k] - x_ref[L::kPrimers + k];
  const int a = model.layout().aero, o = 11 + 2 * ns;
  for (int j = 0; j < 2 * N; ++j) d[o + j] = x[a + N + j] - x_ref[a + N + j];
  return d;
}

// ---- The trim problem (file comment of trim.h). ----
class TrimProblem : public ShootingProblem {
 public:
  TrimProblem(const PlantModel& model, const PlantOptions& options, double speed)
      : model_(model),
        options_(options),
        speed_(speed),
        n_half_(model.aero().unsteady().num_stations() / 2),
        base_(model.InitialState()) {
    // The section: the plant file's crank phase and position, regulated crank rate, primers
    // at nominal, level wings, zero lateral motion, aero states set from the unknowns.
    base_.segment<4>(L::kAttitude) = Vector4d(1.0, 0.0, 0.0, 0.0);
    base_.segment<3>(L::kVelocity).setZero();
    base_.segment<3>(L::kBodyRate).setZero();
    base_[L::kCrankRate] = 2.0 * kPi * model.parameters().flapping_frequency_hz;
    base_.tail(model.aero().num_states()).setZero();
  }
  bool fixed_speed() const { return std::isfinite(speed_); }
  int num_unknowns() const override { return (fixed_speed() ? 3 : 4) + 2 * n_half_; }
  int num_residuals() const override { return 4 + 2 * n_half_; }

  // The state of the unknowns z.
  template <typename T>
  VectorXT<T> Build(const VectorXT<T>& z) const {
    const int N = 2 * n_half_;
    VectorXT<T> x(model_.nx());
    for (int i = 0; i < model_.nx(); ++i) x[i] = T(base_[i]);
    int i = 0;
    using std::cos;
    using std::sin;
    if (fixed_speed()) {
      x[L::kVelocity] = speed_ * cos(z[0]);
      x[L::kVelocity + 2] = speed_ * sin(z[0]);
      i = 1;
    } else {
      x[L::kVelocity] = z[0];
      x[L::kVelocity + 2] = z[1];
      i = 2;
    }
    const T half = -0.5 * z[i];  // nose-up pitch is a rotation by -pitch about body y
    x[L::kAttitude] = cos(half);
    x[L::kAttitude + 2] = sin(half);
    x[L::kBodyRate + 1] = z[i + 1];
    const int o = i + 2;
    const int a = model_.layout().aero;
    const aero::UnsteadyLiftModel& ul = model_.aero().unsteady();
    const double a1 = ul.options().wagner.a1, a2 = ul.options().wagner.a2;
    VectorXT<T> mix(N);
    for (int side = 0; side < 2; ++side) {
      for (int j = 0; j < n_half_; ++j) {
        const int station = side * n_half_ + j;
        const T g1 = z[o + j], g2 = z[o + n_half_ + j];
        x[a + N + station] = g1;
        x[a + 2 * N + station] = g2;
        mix[station] = a1 * g1 + a2 * g2;
      }
    }
    const MatrixX& P = ul.collocation_inverse();
    for (int r = 0; r < N; ++r) {
      T s = T(0.0);
      for (int j = 0; j < N; ++j) s += P(r, j) * mix[j];
      x[a + r] = s;
    }
    return x;
  }

  // The residual coordinates of a state: (v_x, v_z, pitch, q, g_1 left, g_2 left).
  template <typename T>
  VectorXT<T> Read(const VectorXT<T>& x) const {
    const int N = 2 * n_half_;
    VectorXT<T> out(num_residuals());
    out[0] = x[L::kVelocity];
    out[1] = x[L::kVelocity + 2];
    const T w = x[L::kAttitude], qx = x[L::kAttitude + 1], qy = x[L::kAttitude + 2],
            qz = x[L::kAttitude + 3];
    using std::atan2;
    // A level-winged attitude is q = (cos(-pitch/2), 0, sin(-pitch/2), 0): pitch =
    // -2 atan2(q_y, q_w), unique in (-2π, 2π] so that a body that flips over in one period
    // (pitch -> pitch ± 2π, q -> -q) is not mistaken for a periodic one (asin(R(2, 0)) would
    // also confuse pitch with π - pitch). Roll and yaw stay 0 on a symmetric orbit.
    (void)qx;
    (void)qz;
    out[2] = -2.0 * atan2(qy, w);
    out[3] = x[L::kBodyRate + 1];
    const int a = model_.layout().aero;
    for (int j = 0; j < n_half_; ++j) {
      out[4 + j] = x[a + N + j];
      out[4 + n_half_ + j] = x[a + 2 * N + j];
    }
    return out;
  }

  bool Evaluate(const VectorX& z, VectorX* residual, MatrixX* jacobian,
                std::string* why) const override {
    ++evaluations_;
    if (jacobian != nullptr) {
      ++jacobians_;
      auto build = [this](const VectorXT<Jet>& zz) { return Build<Jet>(zz); };
      auto read = [this](const VectorXT<Jet>& xx) { return Read<Jet>(xx); };
      return JetPeriod(model_, options_, z, build, read, true, residual, jacobian, why);
    }
    VectorX x = Build<double>(z);
    const VectorX out0 = Read<double>(x);
    const Termination t = PeriodMap(model_, options_, &x);
    if (t != Termination::kConverged) {
      if (why != nullptr) *why = "the period map failed: " + std::string(ToString(t));
      return false;
    }
    *residual = Read<double>(x) - out0;
    return true;
  }

  // The unknowns of a guess (Wagner lag states 0).
  VectorX Guess(const TrimOptions::Guess& o) const {
    VectorX z = VectorX::Zero(num_unknowns());
    const double gamma = DegreesToRadians(o.flight_path_deg);
    int i = 0;
    if (fixed_speed()) {
      z[0] = gamma;
      i = 1;
    } else {
      z[0] = o.speed_mps * std::cos(gamma);
      z[1] = o.speed_mps * std::sin(gamma);
      i = 2;
    }
    z[i] = DegreesToRadians(o.pitch_deg);
    return z;
  }

  mutable int evaluations_ = 0, jacobians_ = 0;

 private:
  const PlantModel& model_;
  PlantOptions options_;
  double speed_;
  int n_half_;
  VectorX base_;
};

class ShootingCost : public ceres::CostFunction {
 public:
  explicit ShootingCost(const ShootingProblem& problem) : problem_(problem) {
    set_num_residuals(problem.num_residuals());
    mutable_parameter_block_sizes()->push_back(problem.num_unknowns());
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int n = problem_.num_unknowns(), m = problem_.num_residuals();
    const VectorX z = Eigen::Map<const VectorX>(parameters[0], n);
    VectorX r;
    MatrixX j;
    const bool want = jacobians != nullptr && jacobians[0] != nullptr;
    if (!problem_.Evaluate(z, &r, want ? &j : nullptr, &last_failure_)) return false;
    Eigen::Map<VectorX>(residuals, m) = r;
    if (want) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          jacobians[0], m, n) = j;
    }
    return true;
  }
  mutable std::string last_failure_;

 private:
  const ShootingProblem& problem_;
};

// Stops Ceres once max |r| <= tolerance is guaranteed (|r|_max <= |r|_2 = sqrt(2 cost)).
class ToleranceCallback : public ceres::IterationCallback {
 public:
  explicit ToleranceCallback(double tolerance) : tolerance_(tolerance) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (std::sqrt(2.0 * s.cost) <= tolerance_) return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    return ceres::SOLVER_CONTINUE;
  }

 private:
  double tolerance_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------

bool ShootingOptions::IsValid(std::string* why) const {
  std::string problem;
  if (CheckFields(*this, &problem)) return true;
  if (why != nullptr) *why = "ShootingOptions: " + problem;
  return false;
}

ShootingSummary SolveShooting(const ShootingProblem& problem, const ShootingOptions& options,
                              VectorX* z) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(z != nullptr && z->size() == problem.num_unknowns(),
                      "SolveShooting: the guess has size ", z == nullptr ? -1 : z->size(),
                      ", must be ", problem.num_unknowns());
  PRIMER_THROW_UNLESS(problem.num_residuals() >= problem.num_unknowns(),
                      "SolveShooting: fewer residuals (", problem.num_residuals(),
                      ") than unknowns (", problem.num_unknowns(), ")");
  const auto start = std::chrono::steady_clock::now();
  ShootingSummary summary;
  VectorX r;
  if (!problem.Evaluate(*z, &r, nullptr, &why)) {
    summary.termination = Termination::kNumericalFailure;
    summary.message = "at the initial guess: " + why;
    summary.wall_time_s = Seconds(start);
    return summary;
  }
  summary.initial_max_residual = r.lpNorm<Eigen::Infinity>();
  ceres::Problem ceres_problem;
  auto* cost = new ShootingCost(problem);
  ceres_problem.AddResidualBlock(cost, nullptr, z->data());
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.initial_trust_region_radius = options.initial_trust_region_radius;
  so.function_tolerance = 1e-30;
  so.gradient_tolerance = 1e-30;
  so.parameter_tolerance = 1e-15;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ToleranceCallback callback(options.residual_tolerance);
  so.callbacks.push_back(&callback);
  so.update_state_every_iteration = true;
  ceres::Solver::Summary cs;
  ceres::Solve(so, &ceres_problem, &cs);
  summary.iterations = static_cast<int>(cs.iterations.size()) - 1;
  summary.residual_evaluations = cs.num_residual_evaluations;
  summary.jacobian_evaluations = cs.num_jacobian_evaluations;
  summary.backend_status = std::string(ceres::TerminationTypeToString(cs.termination_type)) +
                           ": " + cs.message;
  if (!problem.Evaluate(*z, &r, nullptr, &why)) {
    summary.termination = Termination::kNumericalFailure;
    summary.message = "at the solution: " + why;
  } else {
    summary.final_max_residual = r.lpNorm<Eigen::Infinity>();
    if (summary.final_max_residual <= options.residual_tolerance) {
      summary.termination = Termination::kConverged;
    } else if (cs.termination_type == ceres::NO_CONVERGENCE) {
      summary.termination = Termination::kIterationLimit;
      summary.message = "iteration limit with max |r| = " + Str(summary.final_max_residual);
    } else {
      summary.termination = Termination::kNoProgress;
      summary.message = "stopped at a least-squares minimum with max |r| = " +
                        Str(summary.final_max_residual) + " (no periodic orbit there)";
    }
  }
  summary.wall_time_s = Seconds(start);
  return summary;
}

// ---------------------------------------------------------------------------------------------

ReducedCoordinates::ReducedCoordinates(const PlantModel& model)
    : model_(&model),
      num_sites_(model.num_sites()),
      num_stations_(model.aero().unsteady().num_stations()) {
  size_ = 11 + 2 * num_sites_ + 2 * num_stations_;
  names_ = {"roll",       "pitch",      "yaw",        "forward velocity", "lateral velocity",
            "vertical velocity", "roll rate", "pitch rate", "yaw rate", "crank phase",
            "crank rate"};
  for (int side = 0; side < 2; ++side) {
    for (int k = 0; k < num_sites_; ++k) {
      names_.push_back("primer " + model.site_name(k) + (side == 0 ? " left" : " right"));
    }
  }
  for (int lag = 0; lag < 2; ++lag) {
    for (int j = 0; j < num_stations_; ++j) {
      names_.push_back(model.aero().wing_of_strip(j) == 0 ? "wake memory left"
                                                          : "wake memory right");
    }
  }
}

VectorX ReducedCoordinates::Retract(const VectorX& x_ref, const VectorX& delta) const {
  PRIMER_THROW_UNLESS(x_ref.size() == model_->nx() && delta.size() == size_,
                      "ReducedCoordinates::Retract: wrong sizes");
  return RetractT<double>(*model_, x_ref, delta);
}

VectorX ReducedCoordinates::Local(const VectorX& x_ref, const VectorX& x) const {
  PRIMER_THROW_UNLESS(x_ref.size() == model_->nx() && x.size() == model_->nx(),
                      "ReducedCoordinates::Local: wrong sizes");
  return LocalT<double>(*model_, x_ref, x);
}

Termination PeriodMap(const PlantModel& model, const PlantOptions& options, VectorX* x) {
  const int steps = PeriodSteps(model, options);
  PlantWorkspace ws(model);
  const VectorX u = model.NominalCommands();
  for (int s = 0; s < steps; ++s) {
    const Termination t = Step(model, options, u, options.time_step_s, false, *x, &ws);
    if (t != Termination::kConverged) return t;
  }
  return Termination::kConverged;
}

MatrixX Monodromy(const PlantModel& model, const PlantOptions& options, const VectorX& x0) {
  const ReducedCoordinates rc(model);
  // The base point's image P(x0), for Local at the end: the Jets' values are exactly it.
  VectorX end = x0;
  if (PeriodMap(model, options, &end) != Termination::kConverged) return MatrixX();
  auto build = [&](const VectorXT<Jet>& d) { return RetractT<Jet>(model, x0, d); };
  auto read = [&](const VectorXT<Jet>& x) { return LocalT<Jet>(model, end, x); };
  VectorX value;
  MatrixX jacobian;
  std::string why;
  if (!JetPeriod(model, options, VectorX::Zero(rc.size()), build, read, false, &value, &jacobian,
                 &why)) {
    return MatrixX();
  }
  return jacobian;
}

MatrixX MonodromyByDifferences(const PlantModel& model, const PlantOptions& options,
                               const VectorX& x0, double step) {
  const ReducedCoordinates rc(model);
  VectorX end = x0;
  if (PeriodMap(model, options, &end) != Termination::kConverged) return MatrixX();
  MatrixX m(rc.size(), rc.size());
  for (int j = 0; j < rc.size(); ++j) {
    VectorX d = VectorX::Zero(rc.size());
    d[j] = step;
    VectorX xp = rc.Retract(x0, d), xm = rc.Retract(x0, -d);
    if (PeriodMap(model, options, &xp) != Termination::kConverged ||
        PeriodMap(model, options, &xm) != Termination::kConverged) {
      return MatrixX();
    }
    m.col(j) = (rc.Local(end, xp) - rc.Local(end, xm)) / (2.0 * step);
  }
  return m;
}

MatrixX ReducedMirror(const PlantModel& model) {
  const ReducedCoordinates rc(model);
  const int ns = model.num_sites(), N = model.aero().unsteady().num_stations();
  MatrixX m = MatrixX::Zero(rc.size(), rc.size());
  const double body[11] = {-1, 1, -1, 1, -1, 1, -1, 1, -1, 1, 1};
  for (int i = 0; i < 11; ++i) m(i, i) = body[i];
  for (int k = 0; k < ns; ++k) {
    m(11 + k, 11 + ns + k) = 1.0;
    m(11 + ns + k, 11 + k) = 1.0;
  }
  const int o = rc.aero(), h = N / 2;
  for (int lag = 0; lag < 2; ++lag) {
    for (int j = 0; j < h; ++j) {
      m(o + lag * N + j, o + lag * N + h + j) = 1.0;
      m(o + lag * N + h + j, o + lag * N + j) = 1.0;
    }
  }
  return m;
}

std::vector<FloquetMode> AnalyzeFloquet(const MatrixX& monodromy,
                                        const std::vector<std::string>& names,
                                        const MatrixX& mirror) {
  const int n = static_cast<int>(monodromy.rows());
  PRIMER_THROW_UNLESS(monodromy.cols() == n && static_cast<int>(names.size()) == n &&
                          (mirror.size() == 0 || (mirror.rows() == n && mirror.cols() == n)),
                      "AnalyzeFloquet: inconsistent sizes");
  std::vector<FloquetMode> modes;
  if (n == 0) return modes;
  // Eigen-decomposition, block by block: on a left/right symmetric orbit the monodromy
  // commutes with the mirror S, so it is block diagonal on S's +1 (symmetric: longitudinal)
  // and -1 (antisymmetric: lateral) eigenspaces, and each block's modes are purely one or the
  // other, even where a multiplier repeats across the blocks (heading and crank phase are
  // both 1). Without a mirror, or if M does not commute with it, one block.
  std::vector<MatrixX> bases;
  std::vector<bool> block_longitudinal;
  const double scale = std::max(1.0, monodromy.lpNorm<Eigen::Infinity>());
  if (mirror.size() != 0 &&
      (monodromy * mirror - mirror * monodromy).lpNorm<Eigen::Infinity>() <= 1e-9 * scale) {
    Eigen::SelfAdjointEigenSolver<MatrixX> ms(0.5 * (mirror + mirror.transpose()));
    std::vector<int> plus, minus;
    for (int i = 0; i < n; ++i) (ms.eigenvalues()[i] > 0.0 ? plus : minus).push_back(i);
    for (const auto& [idx, lon] : {std::pair{plus, true}, std::pair{minus, false}}) {
      if (idx.empty()) continue;
      MatrixX b(n, static_cast<int>(idx.size()));
      for (std::size_t c = 0; c < idx.size(); ++c) b.col(c) = ms.eigenvectors().col(idx[c]);
      bases.push_back(b);
      block_longitudinal.push_back(lon);
    }
  } else {
    bases.push_back(MatrixX::Identity(n, n));
    block_longitudinal.push_back(true);
  }
  Eigen::VectorXcd mu(n);
  Eigen::MatrixXcd right(n, n), left(n, n);
  std::vector<bool> longitudinal(n, true);
  for (std::size_t b = 0, at = 0; b < bases.size(); ++b) {
    const MatrixX& basis = bases[b];
    const int nb = static_cast<int>(basis.cols());
    Eigen::EigenSolver<MatrixX> es(basis.transpose() * monodromy * basis, true);
    const Eigen::MatrixXcd rb = es.eigenvectors();
    // Left eigenvectors: the rows of V⁻¹ (so that l_k · r_k = 1), mapped back by the basis.
    const Eigen::MatrixXcd lb = rb.fullPivLu().inverse();
    mu.segment(at, nb) = es.eigenvalues();
    right.middleCols(at, nb) = basis.cast<std::complex<double>>() * rb;
    left.middleRows(at, nb) = lb * basis.transpose().cast<std::complex<double>>();
    for (int k = 0; k < nb; ++k) longitudinal[at + k] = block_longitudinal[b];
    at += nb;
  }
  for (int k = 0; k < n; ++k) {
    FloquetMode m;
    m.multiplier = mu[k];
    m.magnitude = std::abs(mu[k]);
    const double log_mag = std::log(m.magnitude);
    m.cycles_to_double = std::abs(log_mag) < 1e-6 ? std::numeric_limits<double>::infinity()
                                                  : std::log(2.0) / log_mag;
    m.stability = m.magnitude > 1.0 + 1e-6   ? "unstable"
                  : m.magnitude < 1.0 - 1e-6 ? "stable"
                                             : "neutral";
    const Eigen::VectorXcd r = right.col(k);
    m.eigenvector = r / r.norm();
    m.longitudinal = longitudinal[k];
    // Participation factors |l_ki r_ik| / Σ_i |l_ki r_ik|: unit-free, so states in m/s, rad and
    // m²/s compare fairly; grouped by name.
    std::vector<std::pair<std::string, double>> groups;
    double total = 0.0;
    for (int i = 0; i < n; ++i) total += std::abs(left(k, i) * r[i]);
    for (int i = 0; i < n; ++i) {
      const double e = std::abs(left(k, i) * r[i]) / (total > 0.0 ? total : 1.0);
      auto it = std::find_if(groups.begin(), groups.end(),
                             [&](const auto& g) { return g.first == names[i]; });
      if (it == groups.end()) {
        groups.emplace_back(names[i], e);
      } else {
        it->second += e;
      }
    }
    std::stable_sort(groups.begin(), groups.end(),
                     [](const auto& a, const auto& b) { return a.second > b.second; });
    double covered = 0.0;
    for (const auto& g : groups) {
      if (covered >= 0.8 || m.dominant.size() >= 4) break;
      m.dominant.push_back(g);
      covered += g.second;
    }
    // Name: the leading groups (those above a quarter of the energy, at least one), then the
    // kind of motion.
    std::string what;
    for (std::size_t i = 0; i < m.dominant.size() && i < 2; ++i) {
      if (i > 0 && m.dominant[i].second < 0.25) break;
      what += (i > 0 ? " / " : "") + m.dominant[i].first;
    }
    const bool complex = std::abs(mu[k].imag()) > 1e-9 * std::max(1.0, m.magnitude);
    std::string kind;
    if (m.stability == "neutral") {
      kind = complex ? "neutral oscillation" : "neutral";
    } else if (complex) {
      kind = m.stability == "unstable" ? "growing oscillation" : "decaying oscillation";
    } else if (mu[k].real() < 0.0) {
      kind = m.stability == "unstable" ? "growing flip (sign change every cycle)"
                                       : "decaying flip (sign change every cycle)";
    } else {
      kind = m.stability == "unstable" ? "divergence" : "subsidence";
    }
    m.name = what + " " + kind;
    const std::string& top = m.dominant.front().first;
    if (m.stability == "neutral" && !complex && top == "crank phase") {
      m.name = "crank phase neutral (a time shift along the orbit)";
    } else if (m.stability == "neutral" && !complex && top == "yaw") {
      m.name = "heading neutral (yaw symmetry)";
    }
    modes.push_back(std::move(m));
  }
  std::stable_sort(modes.begin(), modes.end(),
                   [](const FloquetMode& a, const FloquetMode& b) {
                     return a.magnitude > b.magnitude;
                   });
  return modes;
}

std::string FloquetMode::Describe() const {
  std::ostringstream out;
  out << std::setprecision(4) << name << " (" << (longitudinal ? "longitudinal" : "lateral")
      << "), |mu| = " << magnitude << " per cycle";
  if (std::abs(multiplier.imag()) > 1e-9 * std::max(1.0, magnitude)) {
    out << " (mu = " << multiplier.real() << (multiplier.imag() < 0 ? " - " : " + ")
        << std::abs(multiplier.imag()) << "i, "
        << std::abs(std::arg(multiplier)) / (2.0 * kPi) << " turns per cycle)";
  } else {
    out << " (mu = " << multiplier.real() << ")";
  }
  if (std::isinf(cycles_to_double)) {
    out << ", neither grows nor decays";
  } else if (cycles_to_double > 0.0) {
    out << ", doubling in " << cycles_to_double << " cycles";
  } else if (magnitude > 1e-12) {
    out << ", halving in " << -cycles_to_double << " cycles";
  } else {
    out << ", gone within a cycle";
  }
  return out.str();
}

// ---------------------------------------------------------------------------------------------

bool TrimOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!CheckFields(*this, &problem)) {
    if (why != nullptr) *why = "TrimOptions: " + problem;
    return false;
  }
  if (guesses.empty()) {
    if (why != nullptr) *why = "TrimOptions: field 'guesses': is empty, must hold at least one guess";
    return false;
  }
  return true;
}

TrimSummary Trim(const PlantModel& model, const PlantOptions& options,
                 const TrimOptions& trim_options) {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(trim_options.IsValid(&why), why);
  PeriodSteps(model, options);  // throws if the period is not a whole number of steps
  PRIMER_THROW_UNLESS(options.stand.kind == StandKind::kFree,
                      "Trim: the stand is '", ToString(options.stand.kind),
                      "', must be 'free' (a trim is a free-flight orbit)");
  const auto start = std::chrono::steady_clock::now();
  TrimSummary s;
  s.speed_fixed = std::isfinite(trim_options.speed_mps);
  s.speed_requested_mps = s.speed_fixed ? trim_options.speed_mps : -1.0;
  const TrimProblem problem(model, options, trim_options.speed_mps);
  VectorX z = problem.Guess(trim_options.guesses.front());
  s.guess_used = 0;
  // The coarse step: the one nearest coarse_time_step_s that divides the period (4e-4 s does
  // not divide an 8 Hz period, say); none if that is not coarser than the step itself.
  const double period_s = 1.0 / model.parameters().flapping_frequency_hz;
  const double coarse_step_s =
      trim_options.coarse_time_step_s > 0.0
          ? period_s / std::max(1.0, std::round(period_s / trim_options.coarse_time_step_s))
          : 0.0;
  if (coarse_step_s > options.time_step_s * (1.0 + 1e-9)) {
    PlantOptions coarse = options;
    coarse.time_step_s = coarse_step_s;
    coarse.controller_period_s = std::max(coarse.controller_period_s, coarse.time_step_s);
    PeriodSteps(model, coarse);  // throws if not a whole number of steps
    const TrimProblem coarse_problem(model, coarse, trim_options.speed_mps);
    ShootingOptions so = trim_options.shooting;
    so.residual_tolerance = std::max(so.residual_tolerance,
                                     trim_options.coarse_residual_tolerance);
    so.max_iterations = std::min(trim_options.coarse_max_iterations, so.max_iterations);
    so.initial_trust_region_radius = 1e8;
    s.coarse_time_step_s = coarse.time_step_s;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t g = 0; g < trim_options.guesses.size(); ++g) {
      VectorX zc = coarse_problem.Guess(trim_options.guesses[g]);
      const ShootingSummary attempt = SolveShooting(coarse_problem, so, &zc);
      ++s.guesses_tried;
      // Keep the attempt that got nearest an orbit; stop at the first that converged.
      if (attempt.final_max_residual >= 0.0 && attempt.final_max_residual < best) {
        best = attempt.final_max_residual;
        s.coarse_shooting = attempt;
        s.guess_used = static_cast<int>(g);
        z = zc;
      }
      if (attempt.termination == Termination::kConverged) break;
    }
  }
  ShootingOptions fine = trim_options.shooting;
  if (s.coarse_shooting.termination == Termination::kConverged) {
    // Near the orbit: full Newton steps (ShootingOptions::initial_trust_region_radius).
    fine.initial_trust_region_radius = std::max(fine.initial_trust_region_radius, 1e10);
  } else if (s.coarse_shooting.termination != Termination::kNotRun) {
    // No guess reached an orbit at the coarse step: the fine solve only measures the least
    // residual near the best coarse point at the plant's own step (kFineAfterFailure).
    fine.max_iterations = std::min(fine.max_iterations, kFineIterationsAfterCoarseFailure);
  }
  s.shooting = SolveShooting(problem, fine, &z);
  s.trim_time_s = Seconds(start);
  s.termination = s.shooting.termination;
  s.message = s.shooting.message;
  s.initial_state = problem.Build<double>(z);
  if (s.shooting.termination == Termination::kNumericalFailure) return s;

  // The orbit over one period: residual, drift, cycle means.
  const ReducedCoordinates rc(model);
  const int steps = PeriodSteps(model, options);
  const double dt = options.time_step_s, period = steps * dt;
  PlantWorkspace ws(model);
  const VectorX u = model.NominalCommands();
  VectorX x = s.initial_state;
  Vector3d force_W = Vector3d::Zero(), force_B = Vector3d::Zero(), moment_B = Vector3d::Zero();
  double lift = 0.0, torque = 0.0, power = 0.0, pitch_sum = 0.0;
  double pitch_lo = std::numeric_limits<double>::infinity(), pitch_hi = -pitch_lo;
  for (int k = 0; k < steps; ++k) {
    const Matrix3d R = RotationFromQuaternion(x.segment<4>(L::kAttitude));
    const double pitch = RadiansToDegrees(AttitudeFromQuaternion(x.segment<4>(L::kAttitude))[1]);
    const double crank_rate = x[L::kCrankRate];
    if (Step(model, options, u, dt, true, x, &ws) != Termination::kConverged) {
      s.termination = Termination::kNumericalFailure;
      s.message = "the trimmed orbit could not be integrated: " + ws.dynamics.failure;
      return s;
    }
    force_B += ws.dynamics.aero_force_B;
    force_W += R * ws.dynamics.aero_force_B;
    moment_B += ws.dynamics.aero_moment_B;
    lift += ws.dynamics.lift_over_weight;
    torque += ws.dynamics.motor_torque;
    power += ws.dynamics.motor_torque * crank_rate;
    pitch_sum += pitch;
    pitch_lo = std::min(pitch_lo, pitch);
    pitch_hi = std::max(pitch_hi, pitch);
  }
  // The crank phase advances by 2π exactly on the orbit; Local counts it, so take it out.
  {
    VectorX d = rc.Local(s.initial_state, x);
    d[9] -= 2.0 * kPi;
    s.orbit_residual = d.lpNorm<Eigen::Infinity>();
  }
  const Vector3d drift = x.segment<3>(L::kPosition) - s.initial_state.segment<3>(L::kPosition);
  s.mean_speed_mps = drift.norm() / period;
  s.flight_path_deg = RadiansToDegrees(std::atan2(drift[2], std::hypot(drift[0], drift[1])));
  s.descent_rate_mps = -drift[2] / period;
  s.mean_pitch_deg = pitch_sum / steps;
  s.pitch_oscillation_deg = 0.5 * (pitch_hi - pitch_lo);
  s.mean_aero_force_W_n = force_W / steps;
  s.mean_aero_force_B_n = force_B / steps;
  s.mean_aero_moment_B_nm = moment_B / steps;
  s.mean_lift_over_weight = lift / steps;
  s.mean_motor_torque_nm = torque / steps;
  s.mean_motor_power_w = power / steps;
  s.forward_velocity_mps = s.initial_state[L::kVelocity];
  s.vertical_velocity_mps = s.initial_state[L::kVelocity + 2];
  s.pitch_deg =
      RadiansToDegrees(AttitudeFromQuaternion(s.initial_state.segment<4>(L::kAttitude))[1]);
  s.pitch_rate_radps = s.initial_state[L::kBodyRate + 1];
  if (s.termination == Termination::kConverged && s.orbit_residual > 1e-8) {
    s.termination = Termination::kNoProgress;
    s.message = "the shooting converged but the orbit residual is " + Str(s.orbit_residual);
  }

  if (trim_options.floquet && s.termination == Termination::kConverged) {
    const auto f_start = std::chrono::steady_clock::now();
    s.monodromy = Monodromy(model, options, s.initial_state);
    if (s.monodromy.size() != 0) {
      s.modes = AnalyzeFloquet(s.monodromy, rc.names(), ReducedMirror(model));
    } else {
      s.message = "the monodromy could not be computed (the flow failed)";
    }
    s.floquet_time_s = Seconds(f_start);
  }
  return s;
}

std::string TrimSummary::BriefReport() const {
  std::ostringstream out;
  out << std::setprecision(4) << "trim: " << ToString(termination);
  if (termination == Termination::kConverged) {
    out << ", speed " << mean_speed_mps << " m/s, flight path " << flight_path_deg
        << " deg, descent " << descent_rate_mps << " m/s, pitch " << mean_pitch_deg
        << " deg (cycle mean), orbit residual " << orbit_residual;
  }
  if (!message.empty()) out << " (" << message << ")";
  return out.str();
}

std::string TrimSummary::FullReport() const {
  std::ostringstream out;
  out << BriefReport() << "\n" << std::setprecision(4);
  if (coarse_shooting.termination != Termination::kNotRun) {
    out << "  coarse shooting (dt " << coarse_time_step_s << " s, guess " << guess_used + 1
        << " of " << guesses_tried << " tried): "
        << ToString(coarse_shooting.termination) << ", " << coarse_shooting.iterations
        << " iterations, " << coarse_shooting.jacobian_evaluations << " Jacobians, max |r| "
        << coarse_shooting.initial_max_residual << " -> " << coarse_shooting.final_max_residual
        << ", " << coarse_shooting.wall_time_s << " s\n";
  }
  out << "  shooting: " << shooting.iterations << " iterations, " << shooting.residual_evaluations
      << " period maps, " << shooting.jacobian_evaluations << " Jacobians (Jets), max |r| "
      << shooting.initial_max_residual << " -> " << shooting.final_max_residual << ", "
      << trim_time_s << " s (" << shooting.backend_status << ")\n";
  if (speed_fixed) out << "  speed fixed at " << speed_requested_mps << " m/s\n";
  if (mean_speed_mps < 0.0) return out.str();  // the orbit was never integrated
  if (termination != Termination::kConverged) {
    out << "  the nearest point reached (not an orbit):\n";
  }
  out << "  at the section: v = (" << forward_velocity_mps << ", 0, " << vertical_velocity_mps
      << ") m/s (world x forward, z up), pitch " << pitch_deg << " deg, pitch rate q "
      << pitch_rate_radps << " rad/s\n";
  out << "  over the cycle: mean speed " << mean_speed_mps << " m/s, flight-path angle "
      << flight_path_deg << " deg" << (flight_path_deg < 0 ? " (descending)" : " (climbing)")
      << ", descent rate " << descent_rate_mps << " m/s, pitch " << mean_pitch_deg << " ± "
      << pitch_oscillation_deg << " deg\n";
  out << "  cycle-mean aero force (world) (" << mean_aero_force_W_n.transpose()
      << ") N, lift/weight " << mean_lift_over_weight << "; body frame ("
      << mean_aero_force_B_n.transpose() << ") N; moment about the body CoM ("
      << mean_aero_moment_B_nm.transpose() << ") N·m\n";
  out << "  motor: mean torque " << mean_motor_torque_nm << " N·m, mean power "
      << mean_motor_power_w << " W\n";
  if (!modes.empty()) {
    int unstable = 0;
    for (const FloquetMode& m : modes) unstable += m.stability == "unstable" ? 1 : 0;
    out << "  Floquet multipliers (" << modes.size() << ", " << unstable << " unstable, "
        << floquet_time_s << " s):\n";
    for (const FloquetMode& m : modes) {
      if (m.multiplier.imag() < -1e-9 * std::max(1.0, m.magnitude)) continue;  // pair shown once
      out << "    " << m.Describe() << "\n";
    }
  }
  return out.str();
}

bool TrimSummary::IsUsable() const {
  return termination == Termination::kConverged && orbit_residual >= 0.0 &&
         orbit_residual <= 1e-8;
}

// ---------------------------------------------------------------------------------------------

std::string TrimmedPlantFile(std::string_view path_or_builtin, const PlantModel& model,
                             const TrimSummary& trim) {
  PRIMER_THROW_UNLESS(trim.initial_state.size() == model.nx(),
                      "TrimmedPlantFile: the trim has no state");
  std::string text, source;
  bool builtin = false;
  if (const BuiltinFile* b = FindBuiltin(internal::BuiltinPlants(), path_or_builtin)) {
    text = std::string(b->text);
    source = b->source_path;
    builtin = true;
  } else {
    text = ReadTextFile(path_or_builtin, "plant file");
    source = std::string(path_or_builtin);
  }
  YAML::Node root = ParseYaml(text, source);
  if (!builtin && root["mechanism"]) {
    const std::string mech = root["mechanism"].as<std::string>();
    bool is_builtin = false;
    for (const std::string& name : linkage::BuiltinMechanismNames()) is_builtin |= name == mech;
    std::filesystem::path path(mech);
    if (!is_builtin && path.is_relative()) {
      root["mechanism"] = std::filesystem::absolute(
                              std::filesystem::path(source).parent_path() / path)
                              .lexically_normal()
                              .string();
    }
  }
  const VectorX& x = trim.initial_state;
  const Vector3d att = AttitudeFromQuaternion(x.segment<4>(L::kAttitude));
  YAML::Node initial;
  initial["forward_speed_mps"] = x[L::kVelocity];
  initial["vertical_speed_mps"] = x[L::kVelocity + 2];
  initial["pitch_deg"] = RadiansToDegrees(att[1]);
  initial["roll_deg"] = RadiansToDegrees(att[0]);
  initial["yaw_deg"] = RadiansToDegrees(att[2]);
  initial["crank_deg"] = RadiansToDegrees(x[L::kCrank]);
  initial["crank_rate_hz"] = x[L::kCrankRate] / (2.0 * kPi);
  YAML::Node rates(YAML::NodeType::Sequence), position(YAML::NodeType::Sequence);
  for (int k = 0; k < 3; ++k) {
    rates.push_back(x[L::kBodyRate + k]);
    position.push_back(x[L::kPosition + k]);
  }
  rates.SetStyle(YAML::EmitterStyle::Flow);
  position.SetStyle(YAML::EmitterStyle::Flow);
  initial["body_rates_radps"] = rates;
  initial["position_m"] = position;
  YAML::Node aero(YAML::NodeType::Sequence);
  for (int i = 0; i < model.aero().num_states(); ++i) aero.push_back(x[model.layout().aero + i]);
  aero.SetStyle(YAML::EmitterStyle::Flow);
  initial["aero_state"] = aero;
  root["initial"] = initial;
  root["name"] = root["name"].as<std::string>() + "_trim";
  YAML::Emitter emitter;
  emitter.SetDoublePrecision(17);
  emitter << root;
  std::ostringstream out;
  out << "# Written by `primer trim` from " << source << ": the same plant with the trimmed\n"
      << "# periodic orbit as its initial condition (" << trim.BriefReport() << ").\n"
      << "# aero_state: the unsteady-lift state [G~; g1; g2] (m^2/s) at the section.\n"
      << emitter.c_str() << "\n";
  return out.str();
}

}  // namespace primer::plant
