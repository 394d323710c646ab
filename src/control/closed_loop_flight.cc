#include "control/closed_loop_flight.h"

#include <array>
#include <chrono>
#include <cmath>

#include "aero/aero_model.h"
#include "common/error.h"
#include "plant/plant_io.h"
#include "plant/trim.h"

namespace primer::control {
namespace {

std::string Signed(double v) {
  std::string s = ::primer::internal::Concatenate(std::abs(v));
  return (v < 0 ? "-" : "+") + s;
}

bool SameMassSet(const plant::PlantParameters& a, const plant::PlantParameters& b) {
  auto same = [](const plant::MassProperties& x, const plant::MassProperties& y) {
    return x.mass_kg == y.mass_kg && x.inertia_kgm2 == y.inertia_kgm2;
  };
  return same(a.body, b.body) && same(a.humerus, b.humerus) && same(a.radius, b.radius) &&
         a.shoulder_offset_x_m == b.shoulder_offset_x_m;
}

// The group's MATLAB body damping (plant aerobat_group), N·m·s/rad.
const Vector3d kGroupBodyDamping(0.01, 0.05, 0.01);

}  // namespace

std::string_view ToString(FlightController controller) {
  switch (controller) {
    case FlightController::kOpenLoop:
      return "open_loop";
    case FlightController::kRollRatePd:
      return "pd";
    case FlightController::kMpc:
      return "mpc";
  }
  return "?";
}

FlightController FlightControllerFromString(std::string_view text) {
  if (text == "open_loop" || text == "none") return FlightController::kOpenLoop;
  if (text == "pd") return FlightController::kRollRatePd;
  if (text == "mpc") return FlightController::kMpc;
  PRIMER_THROW("controller '", std::string(text), "', must be one of: open_loop, pd, mpc");
}

ClosedLoopMetrics MeasureClosedLoop(const plant::PlantModel& model,
                                    const plant::SimulationSummary& summary,
                                    const plant::Trajectory& run,
                                    const plant::Trajectory& reference, double roll_target_deg,
                                    const AttitudeBand& band, const MpcLog* mpc_log) {
  ClosedLoopMetrics m;
  const double f = model.parameters().flapping_frequency_hz;
  m.attitude_settle_cycles = AttitudeSettleCycles(run, reference, roll_target_deg, band, f);
  m.roll_rate_settle_cycles = summary.roll_rate_settle_cycles;
  m.peak_attitude_error_deg = PeakAttitudeErrorDeg(run, reference, roll_target_deg);
  m.peak_bank_error_deg = PeakBankErrorDeg(run, reference);
  m.max_abs_roll_deg = summary.max_abs_roll_deg;
  m.primer = ComputePrimerLoads(model, run);
  if (mpc_log != nullptr) {
    m.solves = static_cast<int>(mpc_log->solves.size());
    m.solve_time_p50_s = mpc_log->SolveTimeQuantile(0.5);
    m.solve_time_p99_s = mpc_log->SolveTimeQuantile(0.99);
    m.solve_time_max_s = mpc_log->SolveTimeQuantile(1.0);
    m.failures = mpc_log->Failures();
    m.max_defect = mpc_log->MaxDefect();
  }
  m.usable = summary.IsUsable();
  m.status = summary.IsUsable() ? std::string(ToString(summary.termination))
             : summary.tumbled  ? "tumbled: " + summary.tumble_reason
                                : std::string(ToString(summary.termination)) +
                                     (summary.message.empty() ? "" : ": " + summary.message);
  m.duration_s = summary.duration_s;
  m.wall_time_s = summary.wall_time_s;
  return m;
}

ClosedLoopFlight FlyClosedLoop(const plant::PlantModel& model, const plant::PlantOptions& options,
                               const Eigen::Ref<const VectorX>& x0,
                               const Eigen::Ref<const VectorX>& x0_reference, double duration_s,
                               const FlightSetup& setup,
                               std::shared_ptr<const plant::Trajectory> reference) {
  PRIMER_THROW_UNLESS(duration_s > 0.0 && std::isfinite(duration_s),
                      "FlyClosedLoop: duration_s = ", duration_s, ", must be > 0");
  ClosedLoopFlight flight;
  flight.controller = setup.controller;
  const bool mpc = setup.controller == FlightController::kMpc;
  if (reference == nullptr) {
    auto run = std::make_shared<plant::Trajectory>();
    const double horizon_s = mpc ? (setup.mpc.horizon_nodes - 1) * setup.mpc.node_spacing_s : 0.0;
    plant::Simulate(model, options, x0_reference, model.NominalCommands(), duration_s + horizon_s,
                    run.get());
    reference = run;
  }
  flight.reference = reference;
  plant::Controller controller;
  switch (setup.controller) {
    case FlightController::kOpenLoop: {
      const VectorX u = setup.open_loop_commands_m.size() > 0 ? setup.open_loop_commands_m
                                                              : model.NominalCommands();
      PRIMER_THROW_UNLESS(u.size() == model.nu(), "FlyClosedLoop: open_loop_commands_m has ",
                          u.size(), " values, must have ", model.nu());
      controller = [u](double, const Eigen::Ref<const VectorX>&, Eigen::Ref<VectorX> command) {
        command = u;
      };
      break;
    }
    case FlightController::kRollRatePd:
      controller = MakeRollRatePd(model, setup.pd);
      break;
    case FlightController::kMpc: {
      MpcProblem::Reference tracked;
      if (options.stand.kind == plant::StandKind::kFree) tracked = TrackTrajectory(reference);
      controller = MakeMpcController(model, options, setup.mpc, &flight.mpc_log, tracked);
      break;
    }
  }
  flight.summary = plant::Simulate(model, options, x0, controller, duration_s, &flight.trajectory);
  const double target = mpc ? setup.mpc.roll_target_deg : 0.0;
  flight.metrics = MeasureClosedLoop(model, flight.summary, flight.trajectory, *reference, target,
                                     setup.band, mpc ? &flight.mpc_log : nullptr);
  return flight;
}

std::vector<RobustnessScenario> RobustnessScenarios(const plant::PlantParameters& base,
                                                    const plant::TestStand& stand,
                                                    const std::vector<double>& roll_kicks_radps,
                                                    double pitch_yaw_kick_radps) {
  std::vector<RobustnessScenario> rows;
  const char* axis[3] = {"roll", "pitch", "yaw"};
  auto kick_row = [&](int k, double size) {
    RobustnessScenario r;
    r.name = std::string(axis[k]) + " kick " + Signed(size) + " rad/s";
    r.kind = "kick";
    r.kick_radps[k] = size;
    if (stand.Holds(3 + k)) {
      r.skipped = std::string("the stand holds ") + axis[k] + " (" + stand.Describe() + ")";
    }
    rows.push_back(r);
  };
  for (double size : roll_kicks_radps) {
    PRIMER_THROW_UNLESS(size > 0.0 && std::isfinite(size), "RobustnessScenarios: roll kick ", size,
                        ", must be > 0 (both signs are flown)");
    kick_row(0, size);
    kick_row(0, -size);
  }
  if (pitch_yaw_kick_radps != 0.0) {
    kick_row(1, pitch_yaw_kick_radps);
    kick_row(2, pitch_yaw_kick_radps);
  }
  auto variant_row = [&](std::string name, plant::PlantParameters p) {
    RobustnessScenario r;
    r.name = std::move(name);
    r.kind = "plant";
    r.kick_radps[0] = kVariantRollKickRadps;
    if (stand.Holds(3)) r.skipped = "the stand holds roll (" + stand.Describe() + ")";
    p.name = base.name + " [" + r.name + "]";
    r.plant = std::make_shared<const plant::PlantParameters>(std::move(p));
    rows.push_back(r);
  };
  // Mass sets: the two of the built-in plants.
  const std::array<std::pair<const char*, const char*>, 2> mass_sets = {
      std::pair{"aerobat", "group's simulation"}, std::pair{"aerobat_cad", "CAD"}};
  for (const auto& [builtin, label] : mass_sets) {
    const plant::PlantParameters other = plant::LoadPlant(builtin);
    if (SameMassSet(other, base)) continue;
    plant::PlantParameters p = base;
    p.body = other.body;
    p.humerus = other.humerus;
    p.radius = other.radius;
    p.shoulder_offset_x_m = other.shoulder_offset_x_m;
    variant_row(std::string("mass set: ") + label + " (" + builtin + ")", std::move(p));
  }
  for (aero::CirculationDemand d :
       {aero::CirculationDemand::kLinearLiftSlope, aero::CirculationDemand::kQuasiSteadyLift,
        aero::CirculationDemand::kNormalVelocity}) {
    if (d == base.aero.circulation_demand) continue;
    plant::PlantParameters p = base;
    p.aero.circulation_demand = d;
    variant_row("demand law: " + std::string(aero::ToString(d)), std::move(p));
  }
  {
    plant::PlantParameters p = base;
    const bool damped = base.body_damping_nms != Vector3d::Zero();
    p.body_damping_nms = damped ? Vector3d::Zero() : kGroupBodyDamping;
    variant_row(damped ? "body damping: off" : "body damping: on, (0.01, 0.05, 0.01) N·m·s/rad",
                std::move(p));
  }
  return rows;
}

std::vector<RobustnessRow> FlyRobustness(
    const plant::PlantModel& model, const plant::PlantOptions& options,
    const Eigen::Ref<const VectorX>& x0_reference, RobustnessStart start, double duration_s,
    const FlightSetup& setup, const std::vector<RobustnessScenario>& scenarios,
    const std::function<void(int, const std::string&)>& progress) {
  PRIMER_THROW_UNLESS(
      start == RobustnessStart::kFile || options.stand.kind == plant::StandKind::kFree,
      "FlyRobustness: a trimmed start needs free flight");
  std::vector<RobustnessRow> rows;
  // Undisturbed runs of the run's plant, shared by its kick rows (the reference depends only
  // on the start).
  std::shared_ptr<const plant::Trajectory> base_reference;
  for (int i = 0; i < static_cast<int>(scenarios.size()); ++i) {
    const RobustnessScenario& sc = scenarios[i];
    RobustnessRow row;
    row.name = sc.name;
    row.kind = sc.kind;
    row.kick_radps = sc.kick_radps;
    if (!sc.skipped.empty()) {
      row.note = "not flown: " + sc.skipped;
      rows.push_back(row);
      continue;
    }
    if (progress) progress(i, sc.name);
    std::unique_ptr<plant::PlantModel> variant;
    const plant::PlantModel* m = &model;
    VectorX x_ref = x0_reference;
    if (sc.plant != nullptr) {
      variant = std::make_unique<plant::PlantModel>(*sc.plant);
      m = variant.get();
      plant::InitialConditions undisturbed = sc.plant->initial;
      undisturbed.body_rates_radps = Vector3d::Zero();
      x_ref = m->InitialState(undisturbed);
      if (start == RobustnessStart::kTrim) {
        plant::TrimOptions to;
        to.floquet = false;
        const plant::TrimSummary trim = plant::Trim(*m, options, to);
        if (!trim.IsUsable()) {
          row.note = "not flown: no trimmed orbit of this variant (" + trim.BriefReport() + ")";
          rows.push_back(row);
          continue;
        }
        x_ref = trim.initial_state;
      }
      plant::ApplyStand(options.stand, x_ref);
    }
    VectorX x0 = x_ref;
    x0.segment<3>(plant::StateLayout::kBodyRate) += sc.kick_radps;
    plant::ApplyStand(options.stand, x0);
    ClosedLoopFlight flight = FlyClosedLoop(*m, options, x0, x_ref, duration_s, setup,
                                            sc.plant == nullptr ? base_reference : nullptr);
    if (sc.plant == nullptr) base_reference = flight.reference;
    row.flown = true;
    row.start_state = x_ref;
    row.metrics = flight.metrics;
    rows.push_back(row);
  }
  return rows;
}

}  // namespace primer::control
