// MPC solves on identical problems by the three backends, in one run: BM_MpcSolve/RealTime (one
// real-time SQP iteration per update), /Converge (SQP to tolerance), /Ipopt and /Ceres (to
// tolerance), with solve-time p50/p99 (ms) from the solvers' own timers, mean iterations, time
// in evaluation and in the QP (ms per solve) and failures as counters. BM_MpcSolvePlant/* and
// BM_PredictorJacobian: the plant (see below).
//
// BM_MpcSolve's problem is a documented stand-in of the plant MPC's shape (BM_MpcSolvePlant/*
// has the plant's own): 21 states that enter
// nonlinearly (the rigid body, crank and primers), 48 that enter linearly with coefficients
// that depend on the first 21 (the unsteady-aero block, ξ̇ = -Λ(x1) ξ + E x1), 6 controls with
// stroke bounds and rate limits, 5 nodes over 20 ms (the seed's 5 ms update), cost at the
// nodes. Its Jacobians are dense blocks like the plant's, so the solver's linear algebra does
// the same work; its evaluation is cheap, so the figures are the solver's own cost.

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "common/error.h"
#include "common/rng.h"
#include "control/ceres_reference.h"
#include "control/jet_code.h"
#include "control/plant_predictor.h"
#include "control/ipopt_solver.h"
#include "control/mpc_controller.h"
#include "control/sqp_solver.h"
#include "plant/plant_io.h"
#include "plant/simulate.h"

namespace primer::control {
namespace {

constexpr int kNonlinear = 21;
constexpr int kLinear = 48;
constexpr int kControls = 6;
constexpr int kUpdates = 20;  // consecutive MPC problems cycled through by every benchmark

class SurrogatePlant : public OptimalControlProblem {
 public:
  SurrogatePlant() {
    auto rng = MakeRng(11);
    std::normal_distribution<double> normal(0.0, 1.0);
    auto random = [&](int rows, int cols, double scale) {
      MatrixX m(rows, cols);
      for (int j = 0; j < cols; ++j) {
        for (int i = 0; i < rows; ++i) m(i, j) = scale * normal(rng);
      }
      return m;
    };
    const MatrixX s = random(kNonlinear, kNonlinear, 10.0);
    a11_ = 0.5 * (s - s.transpose()) - 10.0 * MatrixX::Identity(kNonlinear, kNonlinear);
    b1_ = random(kNonlinear, kControls, 50.0);
    c12_ = random(kNonlinear, kLinear, 2.0);
    d_ = random(kNonlinear, kNonlinear, 1.0);
    e_ = random(kLinear, kNonlinear, 20.0);
  }
  int nx() const override { return kNonlinear + kLinear; }
  int nu() const override { return kControls; }
  int nr() const override { return kNonlinear + kControls; }
  bool IsTimeInvariant() const override { return true; }

  void Dynamics(double, const Eigen::Ref<const VectorX>& x, const Eigen::Ref<const VectorX>& u,
                Eigen::Ref<VectorX> f, MatrixX* f_x, MatrixX* f_u) override {
    const auto x1 = x.head(kNonlinear);
    const auto xi = x.tail(kLinear);
    const VectorX dx = d_ * x1;
    f.head(kNonlinear) = a11_ * x1 + b1_ * u + c12_ * xi;
    f.head(kNonlinear).array() += x1.array().sin() * dx.array();
    for (int i = 0; i < kLinear; ++i) {
      const double v = x1[i % kNonlinear];
      f[kNonlinear + i] = -(200.0 + 20.0 * v * v) * xi[i] + e_.row(i).dot(x1);
    }
    if (f_x) {
      f_x->setZero();
      f_x->topLeftCorner(kNonlinear, kNonlinear) = a11_;
      for (int i = 0; i < kNonlinear; ++i) {
        f_x->block(i, 0, 1, kNonlinear) += std::sin(x1[i]) * d_.row(i);
        (*f_x)(i, i) += std::cos(x1[i]) * dx[i];
      }
      f_x->topRightCorner(kNonlinear, kLinear) = c12_;
      f_x->bottomLeftCorner(kLinear, kNonlinear) = e_;
      for (int i = 0; i < kLinear; ++i) {
        const int j = i % kNonlinear;
        (*f_x)(kNonlinear + i, kNonlinear + i) = -(200.0 + 20.0 * x1[j] * x1[j]);
        (*f_x)(kNonlinear + i, j) += -40.0 * x1[j] * xi[i];
      }
    }
    if (f_u) {
      f_u->setZero();
      f_u->topRows(kNonlinear) = b1_;
    }
  }

  void StageResidual(double, const Eigen::Ref<const VectorX>& x,
                     const Eigen::Ref<const VectorX>& u, Eigen::Ref<VectorX> r, MatrixX* r_x,
                     MatrixX* r_u) override {
    r.head(kNonlinear) = x.head(kNonlinear);
    r.tail(kControls) = 0.05 * u;
    if (r_x) {
      r_x->setZero();
      r_x->topLeftCorner(kNonlinear, kNonlinear).setIdentity();
    }
    if (r_u) {
      r_u->setZero();
      r_u->bottomRows(kControls) = 0.05 * MatrixX::Identity(kControls, kControls);
    }
  }

 private:
  MatrixX a11_, b1_, c12_, d_, e_;
};

OcpConstraints Constraints(const VectorX& x0) {
  OcpConstraints c;
  c.duration = 0.02;
  c.x_initial = x0;
  c.u_lower = VectorX::Constant(kControls, -1.0);
  c.u_upper = VectorX::Constant(kControls, 1.0);
  c.u_rate_max = VectorX::Constant(kControls, 150.0);
  return c;
}

CollocationOptions Options() {
  CollocationOptions o;
  o.num_nodes = 5;
  o.cost_quadrature = CostQuadrature::kNodes;
  return o;
}

// A closed-loop sequence of MPC problems (start state, warm start), generated once with the
// converged SQP: each update starts from the previous solution's node 1, warm-started by the
// previous solution shifted one node.
struct Sequence {
  std::vector<VectorX> initial_states, warm_starts;
  std::vector<double> optimal_costs;  ///< the converged SQP's cost of each problem (NaN if not)
};

Sequence MakeSequence(OptimalControlProblem* problem, const CollocationOptions& options,
                      const OcpConstraints& constraints, const VectorX& u_hold, int updates) {
  Sequence s;
  HermiteSimpsonTranscription t(problem, options, constraints);
  SqpSolver solver(&t);
  VectorX z = t.RolloutGuess(u_hold, 10);
  solver.Solve(SqpOptions{}, z);
  for (int k = 0; k < updates; ++k) {
    const VectorX x_next = z.segment(t.state_offset(1), t.nx());
    t.ShiftByOneNode(z);
    s.initial_states.push_back(x_next);
    s.warm_starts.push_back(z);
    t.SetInitialState(x_next);
    const SolveSummary converged = solver.Solve(SqpOptions{}, z);
    s.optimal_costs.push_back(converged.IsUsable() ? converged.cost
                                                   : std::numeric_limits<double>::quiet_NaN());
  }
  return s;
}

const Sequence& SurrogateSequence() {
  static const Sequence sequence = [] {
    SurrogatePlant plant;
    auto rng = MakeRng(12);
    std::uniform_real_distribution<double> d(-0.4, 0.4);
    VectorX x0 = VectorX::Zero(kNonlinear + kLinear);
    for (int i = 0; i < kNonlinear; ++i) x0[i] = d(rng);
    return MakeSequence(&plant, Options(), Constraints(x0), VectorX::Zero(kControls), kUpdates);
  }();
  return sequence;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::ceil(p * v.size())) - 1);
  return v[i];
}

enum class Backend { kRealTime, kConverge, kIpopt, kCeres };

// One real-time update's solve, out of line so that benchmarks/track counts exactly it (the
// fixtures' converged solves also call SqpSolver::Solve).
[[gnu::noinline]] SolveSummary RealTimeUpdate(SqpSolver* solver, const SqpOptions& options,
                                              VectorX* z) {
  return solver->Solve(options, *z);
}

// One converging solve (SqpOptions' defaults), out of line for the same reason. Its own
// options inside keep it from being folded with RealTimeUpdate (identical code would be merged
// under one name, and benchmarks/track would find neither).
[[gnu::noinline]] SolveSummary ConvergeSolve(SqpSolver* solver, VectorX* z) {
  return solver->Solve(SqpOptions{}, *z);
}

// Solves the sequence's problems in turn (cycling) with one backend; counters from the solvers'
// own timers.
void RunMpc(benchmark::State& state, Backend backend, OptimalControlProblem* problem,
            const CollocationOptions& options, OcpConstraints constraints,
            const Sequence& sequence) {
  if (backend == Backend::kIpopt && !HaveIpopt()) {
    state.SkipWithError("built without IPOPT");
    return;
  }
  constraints.x_initial = sequence.initial_states[0];
  HermiteSimpsonTranscription t(problem, options, constraints);
  SqpSolver solver(&t);
  SqpOptions rti;
  rti.mode = SqpMode::kRealTimeIteration;
  rti.max_iterations = 1;
  rti.accept_inexact_qp = true;  // as the MPC's real-time mode
  std::vector<double> times_ms;
  double iterations = 0.0, max_defect = 0.0, failures = 0.0, eval_ms = 0.0, linalg_ms = 0.0;
  double max_cost_gap = 0.0;
  size_t k = 0;
  VectorX z;
  for (auto _ : state) {
    state.PauseTiming();
    t.SetInitialState(sequence.initial_states[k]);
    z = sequence.warm_starts[k];
    const double optimum = sequence.optimal_costs[k];
    k = (k + 1) % sequence.initial_states.size();
    state.ResumeTiming();
    SolveSummary s;
    switch (backend) {
      case Backend::kRealTime:
        s = RealTimeUpdate(&solver, rti, &z);
        break;
      case Backend::kConverge:
        s = ConvergeSolve(&solver, &z);
        break;
      case Backend::kIpopt:
        s = SolveWithIpopt(IpoptOptions{}, &t, z);
        break;
      case Backend::kCeres:
        s = SolveWithCeres(CeresReferenceOptions{}, &t, z);
        break;
    }
    benchmark::DoNotOptimize(z.data());
    benchmark::ClobberMemory();
    times_ms.push_back(1e3 * s.solve_time_s);
    iterations += s.iterations;
    eval_ms += 1e3 * s.evaluation_time_s;
    linalg_ms += 1e3 * std::max(0.0, s.linear_solver_time_s);
    max_defect = std::max(max_defect, s.max_defect);
    // Relative cost above the converged SQP's optimum of the same problem (RTI: its gap after
    // one iteration; the others: their agreement with the SQP).
    if (std::isfinite(optimum)) max_cost_gap = std::max(max_cost_gap, std::abs(s.cost - optimum) / optimum);
    const bool ok = backend == Backend::kRealTime
                        ? (s.termination == Termination::kConverged ||
                           (s.termination == Termination::kIterationLimit && s.iterations > 0))
                        : s.IsUsable();
    if (!ok) failures += 1.0;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["p50_ms"] = Percentile(times_ms, 0.50);
  state.counters["p99_ms"] = Percentile(times_ms, 0.99);
  state.counters["iterations"] = iterations / n;
  state.counters["max_defect"] = max_defect;
  state.counters["eval_ms"] = eval_ms / n;
  state.counters["qp_ms"] = linalg_ms / n;
  state.counters["failures"] = failures;
  state.counters["max_rel_cost_gap"] = max_cost_gap;
}

void RunSurrogate(benchmark::State& state, Backend backend) {
  SurrogatePlant plant;
  RunMpc(state, backend, &plant, Options(), Constraints(VectorX()), SurrogateSequence());
}

void BM_MpcSolve_RealTime(benchmark::State& state) { RunSurrogate(state, Backend::kRealTime); }
void BM_MpcSolve_Converge(benchmark::State& state) { RunSurrogate(state, Backend::kConverge); }
void BM_MpcSolve_Ipopt(benchmark::State& state) { RunSurrogate(state, Backend::kIpopt); }
void BM_MpcSolve_Ceres(benchmark::State& state) { RunSurrogate(state, Backend::kCeres); }
BENCHMARK(BM_MpcSolve_RealTime)->Name("BM_MpcSolve/RealTime")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MpcSolve_Converge)->Name("BM_MpcSolve/Converge")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MpcSolve_Ipopt)->Name("BM_MpcSolve/Ipopt")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MpcSolve_Ceres)->Name("BM_MpcSolve/Ceres")->Unit(benchmark::kMillisecond);

// The same on the plant itself: the problems MpcController solves on the roll gimbal (the
// Aerobat in the wind tunnel at 2.08 m/s, roll free) in closed loop after the seed's 6 rad/s
// roll kick, 20 ms into the run: 4 consecutive 5 ms updates, each the controller's own
// transcription (MpcProblem: primers and commands in mm, the cost of the seed's Eq. 2 with the
// primer-rate term, commands within 0.1 of the actuator's linear range) and start point
// (Prepare: the previous solution shifted, re-rolled from the measured state). The plant
// moves on with each update's converged command. /Ceres solves the same (sparse: per-node
// blocks, SuiteSparse; ceres_reference.h), on the 5-node horizon and on the 3-node one.
struct PlantMpc {
  std::unique_ptr<plant::PlantModel> model;
  std::unique_ptr<MpcController> controller;
  Sequence sequence;
};

PlantMpc MakePlantMpc(int nodes, PredictorStates states) {
  PlantMpc m;
  m.model = std::make_unique<plant::PlantModel>(plant::LoadPlant("aerobat"));
  plant::PlantOptions options;
  options.stand.kind = plant::StandKind::kWindTunnel;
  options.stand.freestream_speed_mps = m.model->parameters().initial.forward_speed_mps;
  options.stand.free_rotations = {true, false, false};
  MpcOptions mpc;
  mpc.horizon_nodes = nodes;
  mpc.predictor_states = states;
  mpc.mode = MpcMode::kConverge;
  mpc.constraint_tolerance = 1e-10;
  // No wall-time limit on the fixture's solves: under callgrind (~50x slower) the default 1 s
  // would cut them at a time-dependent iterate, and benchmarks/track's counts would vary.
  mpc.max_solve_time_s = 1e4;
  m.controller = std::make_unique<MpcController>(*m.model, options, mpc);
  plant::PlantWorkspace ws(*m.model);
  VectorX x = m.model->InitialState();
  plant::ApplyStand(options.stand, x);
  x[plant::StateLayout::kBodyRate] = 6.0;
  VectorX u = m.model->NominalCommands();
  double t = 0.0;
  for (int k = 0; k < 8; ++k) {
    if (k >= 4) {
      const VectorX& start = m.controller->Prepare(t, x);
      m.sequence.initial_states.push_back(m.controller->transcription()->constraints().x_initial);
      m.sequence.warm_starts.push_back(start);
    }
    m.controller->Update(t, x, u, nullptr);
    const SolveSummary& s = m.controller->last_summary();
    if (k >= 4) {
      m.sequence.optimal_costs.push_back(s.IsUsable() ? s.cost
                                                      : std::numeric_limits<double>::quiet_NaN());
    }
    for (int i = 0; i < 50; ++i) plant::Step(*m.model, options, u, 1e-4, false, x, &ws);
    t += 5e-3;
  }
  return m;
}

// `states`: the predictor's state vector. The benchmarks without a /reduced suffix keep kFull
// (the 69 plant states) so that their tracked counts stay comparable across commits; /reduced
// is MpcOptions' default (53 states, mpc_problem.h "State vector").
PlantMpc& Plant(int nodes, PredictorStates states = PredictorStates::kFull) {
  if (states == PredictorStates::kReduced) {
    PRIMER_DEMAND(nodes == 5);
    static PlantMpc* reduced = new PlantMpc(MakePlantMpc(5, PredictorStates::kReduced));
    return *reduced;
  }
  static PlantMpc* five = new PlantMpc(MakePlantMpc(5, PredictorStates::kFull));
  if (nodes == 5) return *five;
  static PlantMpc* three = new PlantMpc(MakePlantMpc(3, PredictorStates::kFull));
  return *three;
}

void RunPlant(benchmark::State& state, Backend backend, int nodes,
              PredictorStates states = PredictorStates::kFull) {
  PlantMpc& mpc = Plant(nodes, states);
  HermiteSimpsonTranscription* t = mpc.controller->transcription();
  RunMpc(state, backend, mpc.controller->problem(), t->options(), t->constraints(),
         mpc.sequence);
}
void BM_MpcSolvePlant_RealTime(benchmark::State& state) { RunPlant(state, Backend::kRealTime, 5); }
void BM_MpcSolvePlant_Converge(benchmark::State& state) { RunPlant(state, Backend::kConverge, 5); }
void BM_MpcSolvePlant_Ipopt(benchmark::State& state) { RunPlant(state, Backend::kIpopt, 5); }
void BM_MpcSolvePlant_Converge3(benchmark::State& state) { RunPlant(state, Backend::kConverge, 3); }
void BM_MpcSolvePlant_Ceres(benchmark::State& state) { RunPlant(state, Backend::kCeres, 5); }
void BM_MpcSolvePlant_Ceres3(benchmark::State& state) { RunPlant(state, Backend::kCeres, 3); }
void BM_MpcSolvePlant_RealTimeReduced(benchmark::State& state) {
  RunPlant(state, Backend::kRealTime, 5, PredictorStates::kReduced);
}
void BM_MpcSolvePlant_ConvergeReduced(benchmark::State& state) {
  RunPlant(state, Backend::kConverge, 5, PredictorStates::kReduced);
}
BENCHMARK(BM_MpcSolvePlant_RealTime)->Name("BM_MpcSolvePlant/RealTime")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MpcSolvePlant_Converge)->Name("BM_MpcSolvePlant/Converge")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MpcSolvePlant_Ipopt)->Name("BM_MpcSolvePlant/Ipopt")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MpcSolvePlant_Ceres)
    ->Name("BM_MpcSolvePlant/Ceres")
    ->Iterations(2)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MpcSolvePlant_RealTimeReduced)
    ->Name("BM_MpcSolvePlant/RealTime/reduced")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MpcSolvePlant_ConvergeReduced)
    ->Name("BM_MpcSolvePlant/Converge/reduced")
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MpcSolvePlant_Converge3)->Name("BM_MpcSolvePlant/Converge/nodes:3")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MpcSolvePlant_Ceres3)
    ->Name("BM_MpcSolvePlant/Ceres/nodes:3")
    ->Iterations(2)
    ->Unit(benchmark::kMillisecond);

// One plant right-hand side with its full Jacobian (∂f/∂x, ∂f/∂u) as the predictor forms it,
// at the MPC benchmark's state (the Aerobat after 25 ms with a 6 rad/s roll kick).
// path: 0 = the structured Jacobian (Dynamics: one 24-wide Jet pass, the aerodynamic block
// from the model's matrices), 1 = the all-input chunked Jets (ReferenceDynamics, what Dynamics
// did before). primers: 0 = at rest (commands = lengths), 1 = moving (commands 0.1-0.15 mm
// from the lengths, in the actuator's linear range: the linkage's second derivatives and the
// primer-curvature term enter). aero: 1 = the plant's aerodynamics, 0 = none (a diagnostic of
// where the Jet pass spends its time).
// The state without the MPC fixture's set-up (its warm-start solves would also call Dynamics,
// which benchmarks/track counts).
struct PredictorFixture {
  std::unique_ptr<plant::PlantModel> model;
  VectorX x;
};
const PredictorFixture& PredictorState() {
  static const PredictorFixture* fixture = [] {
    auto* p = new PredictorFixture;
    p->model = std::make_unique<plant::PlantModel>(plant::LoadPlant("aerobat"));
    plant::PlantWorkspace ws(*p->model);
    p->x = p->model->InitialState();
    p->x[plant::StateLayout::kBodyRate] = 6.0;
    const VectorX u = p->model->NominalCommands();
    for (int i = 0; i < 250; ++i) {
      plant::Step(*p->model, plant::PlantOptions{}, u, 1e-4, false, p->x, &ws);
    }
    return p;
  }();
  return *fixture;
}

void BM_PredictorJacobian(benchmark::State& state) {
  const PredictorFixture& fixture = PredictorState();
  const bool reference = state.range(0) == 1;
  const bool moving = state.range(1) == 1;
  const bool aero = state.range(2) == 1;
  const plant::PlantModel& model = *fixture.model;
  const int nx = model.nx(), nu = model.nu();
  plant::PlantOptions options;
  options.aerodynamics = aero;
  PlantPredictor predictor(model, options, PredictorCost{});
  const VectorX x = fixture.x;
  VectorX u = x.segment(plant::StateLayout::kPrimers, nu);
  if (moving) {
    for (int i = 0; i < nu; ++i) u[i] += i % 2 ? 1e-4 : -1.5e-4;
  }
  VectorX f(nx);
  MatrixX f_x(nx, nx), f_u(nx, nu);
  for (auto _ : state) {
    if (reference) {
      predictor.ReferenceDynamics(x, u, f, &f_x, &f_u);
    } else {
      predictor.Dynamics(0.0, x, u, f, &f_x, &f_u);
    }
    benchmark::DoNotOptimize(f_x.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PredictorJacobian)
    ->ArgNames({"reference", "moving", "aero"})
    ->Args({0, 0, 1})
    ->Args({0, 1, 1})
    ->Args({1, 0, 1})
    ->Args({1, 1, 1})
    ->Args({0, 0, 0})
    ->Unit(benchmark::kMicrosecond);

// The same Jacobian (primers moving, aerodynamics on) in each machine code of the Jet passes
// (control/jet_code.h) side by side: 0 baseline (SSE2), 1 AVX2, 2 AVX-512. BM_PredictorJacobian
// runs the default code (the best this CPU has, or PRIMER_JET_CODE).
void BM_PredictorJacobianCode(benchmark::State& state) {
  const JetCode code = static_cast<JetCode>(state.range(0));
  if (!JetCodeAvailable(code)) {
    state.SkipWithError("this build or CPU does not have this code");
    return;
  }
  const PredictorFixture& fixture = PredictorState();
  const plant::PlantModel& model = *fixture.model;
  const int nx = model.nx(), nu = model.nu();
  PlantPredictor predictor(model, plant::PlantOptions{}, PredictorCost{});
  predictor.set_jet_code(code);
  const VectorX x = fixture.x;
  VectorX u = x.segment(plant::StateLayout::kPrimers, nu);
  for (int i = 0; i < nu; ++i) u[i] += i % 2 ? 1e-4 : -1.5e-4;
  VectorX f(nx);
  MatrixX f_x(nx, nx), f_u(nx, nu);
  for (auto _ : state) {
    predictor.Dynamics(0.0, x, u, f, &f_x, &f_u);
    benchmark::DoNotOptimize(f_x.data());
    benchmark::ClobberMemory();
  }
  state.SetLabel(std::string(ToString(code)));
}
BENCHMARK(BM_PredictorJacobianCode)
    ->ArgName("code")
    ->DenseRange(0, 2)
    ->Unit(benchmark::kMicrosecond);

// One double right-hand side at the same states (the floor a Jacobian is measured against).
void BM_PredictorRightHandSide(benchmark::State& state) {
  const PredictorFixture& fixture = PredictorState();
  const plant::PlantModel& model = *fixture.model;
  const int nx = model.nx(), nu = model.nu();
  PlantPredictor predictor(model, plant::PlantOptions{}, PredictorCost{});
  const VectorX x = fixture.x;
  VectorX u = x.segment(plant::StateLayout::kPrimers, nu);
  if (state.range(0) == 1) {
    for (int i = 0; i < nu; ++i) u[i] += i % 2 ? 1e-4 : -1.5e-4;
  }
  VectorX f(nx);
  for (auto _ : state) {
    predictor.Dynamics(0.0, x, u, f, nullptr, nullptr);
    benchmark::DoNotOptimize(f.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PredictorRightHandSide)->ArgName("moving")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace primer::control

BENCHMARK_MAIN();
