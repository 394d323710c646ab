#include "report/trim_report.h"

#include <cmath>
#include <sstream>

#include "common/units.h"

namespace primer::report {
namespace {

nlohmann::json Vec(const Vector3d& v) { return {v[0], v[1], v[2]}; }

// JSON has no infinity or NaN: null instead.
nlohmann::json Number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

std::string Fmt(double v, int digits = 4) {
  std::ostringstream out;
  out.precision(digits);
  out << v;
  return out.str();
}

}  // namespace

nlohmann::json TrimJson(const plant::PlantModel& model, const plant::TrimSummary& t,
                        const std::string& plant_source) {
  using plant::StateLayout;
  nlohmann::json j;
  j["plant"] = {{"source", plant_source},
                {"name", model.parameters().name},
                {"file", model.parameters().file}};
  j["termination"] = std::string(ToString(t.termination));
  j["usable"] = t.IsUsable();
  j["message"] = t.message;
  j["summary"] = t.BriefReport();
  j["speed_fixed"] = t.speed_fixed;
  j["speed_requested_mps"] = t.speed_fixed ? Number(t.speed_requested_mps) : nlohmann::json();
  j["shooting"] = {{"termination", std::string(ToString(t.shooting.termination))},
                   {"iterations", t.shooting.iterations},
                   {"residual_evaluations", t.shooting.residual_evaluations},
                   {"jacobian_evaluations", t.shooting.jacobian_evaluations},
                   {"initial_max_residual", Number(t.shooting.initial_max_residual)},
                   {"final_max_residual", Number(t.shooting.final_max_residual)},
                   {"backend_status", t.shooting.backend_status},
                   {"wall_time_s", Number(t.trim_time_s)}};
  j["orbit_residual"] = Number(t.orbit_residual);
  if (t.initial_state.size() == model.nx()) {
    const VectorX& x = t.initial_state;
    std::vector<double> aero(x.data() + model.layout().aero,
                             x.data() + model.layout().aero + model.aero().num_states());
    j["orbit"] = {
        {"section",
         {{"crank_deg", RadiansToDegrees(x[StateLayout::kCrank])},
          {"crank_rate_radps", x[StateLayout::kCrankRate]},
          {"velocity_W_mps", Vec(x.segment<3>(StateLayout::kVelocity))},
          {"pitch_deg", t.pitch_deg},
          {"body_rates_radps", Vec(x.segment<3>(StateLayout::kBodyRate))},
          {"aero_state", aero}}},
        {"mean_speed_mps", Number(t.mean_speed_mps)},
        {"flight_path_deg", Number(t.flight_path_deg)},
        {"descent_rate_mps", Number(t.descent_rate_mps)},
        {"mean_pitch_deg", Number(t.mean_pitch_deg)},
        {"pitch_oscillation_deg", Number(t.pitch_oscillation_deg)}};
    j["cycle_mean"] = {{"aero_force_W_n", Vec(t.mean_aero_force_W_n)},
                       {"aero_force_B_n", Vec(t.mean_aero_force_B_n)},
                       {"aero_moment_B_nm", Vec(t.mean_aero_moment_B_nm)},
                       {"lift_over_weight", Number(t.mean_lift_over_weight)},
                       {"motor_torque_nm", Number(t.mean_motor_torque_nm)},
                       {"motor_power_w", Number(t.mean_motor_power_w)}};
  }
  nlohmann::json modes = nlohmann::json::array();
  for (const plant::FloquetMode& m : t.modes) {
    nlohmann::json dominant = nlohmann::json::array();
    for (const auto& [name, share] : m.dominant) dominant.push_back({{"state", name}, {"share", share}});
    modes.push_back({{"re", m.multiplier.real()},
                     {"im", m.multiplier.imag()},
                     {"magnitude", m.magnitude},
                     {"cycles_to_double", Number(m.cycles_to_double)},
                     {"stability", m.stability},
                     {"longitudinal", m.longitudinal},
                     {"name", m.name},
                     {"description", m.Describe()},
                     {"dominant", dominant}});
  }
  j["floquet"] = {{"multipliers", modes}, {"wall_time_s", Number(t.floquet_time_s)}};
  j["definitions"] = {
      {"trim",
       "an initial state at the crank phase of the plant file that repeats one flapping period "
       "T = 1/f later (RK4, the simulate steps), position aside; flight-path angle free"},
      {"orbit_residual",
       "max over the reduced state (rotation vector, velocity, body rates, crank, primers, "
       "Wagner lag states) of |x(T) - x(0)|, crank advance 2 pi removed"},
      {"flight_path_deg", "atan2 of the vertical and horizontal position drift over one period "
                          "(negative: descending)"},
      {"aero_moment_B_nm", "cycle-mean aerodynamic moment about the body centre of mass, body "
                           "frame (gravity on the wings and their inertia balance the rest)"},
      {"multipliers",
       "eigenvalues of the monodromy (Jacobian of the one-period map, by Jets through the RK4 "
       "steps) on the reduced state; |mu| > 1 grows by |mu| per cycle"},
      {"cycles_to_double", "ln 2 / ln |mu|; negative: cycles to halve; null: neutral"},
      {"dominant", "participation factors |l_i r_i| / sum |l_j r_j| of the state groups (r, l "
                   "right and left eigenvectors): unit-free shares of the mode"}};
  return j;
}

HtmlReport TrimReport(const plant::PlantModel& model, const plant::TrimSummary& t,
                      const std::string& plant_source) {
  HtmlReport r("primer trim: " + model.parameters().name);
  r.AddMetadata("plant", plant_source + " (" + model.parameters().file + ")");
  r.AddMetadata("result", t.BriefReport());
  r.AddSection("The orbit");
  if (!t.IsUsable()) {
    r.AddNote("No periodic orbit was found: " + t.message +
              ". The numbers below are the nearest point reached, not an orbit.");
  }
  r.AddPreformatted(t.FullReport());
  if (t.mean_speed_mps >= 0.0) {
    Table orbit;
    orbit.caption = "The trimmed condition (cycle means from the position drift over one period)";
    orbit.header = {"quantity", "value"};
    orbit.rows = {{"mean speed (m/s)", Fmt(t.mean_speed_mps)},
                  {"flight-path angle (deg, climb positive)", Fmt(t.flight_path_deg)},
                  {"descent rate (m/s)", Fmt(t.descent_rate_mps)},
                  {"pitch, cycle mean (deg)", Fmt(t.mean_pitch_deg)},
                  {"pitch, half peak-to-peak over the cycle (deg)", Fmt(t.pitch_oscillation_deg)},
                  {"pitch at the section (deg)", Fmt(t.pitch_deg)},
                  {"velocity at the section, world x / z (m/s)",
                   Fmt(t.forward_velocity_mps) + " / " + Fmt(t.vertical_velocity_mps)},
                  {"pitch rate q at the section (rad/s, body y)", Fmt(t.pitch_rate_radps)},
                  {"orbit residual (max over the reduced state)", Fmt(t.orbit_residual, 3)},
                  {"cycle-mean lift / weight", Fmt(t.mean_lift_over_weight)},
                  {"cycle-mean aero moment about the body CoM, pitch (N·m)",
                   Fmt(t.mean_aero_moment_B_nm[1])},
                  {"mean motor power (W)", Fmt(t.mean_motor_power_w)}};
    r.AddTable(orbit);
  }
  if (!t.modes.empty()) {
    r.AddSection("Floquet multipliers");
    r.AddParagraph(
        "Eigenvalues of the monodromy: the Jacobian of the one-period map at the orbit, by Jets "
        "through the RK4 steps, on the reduced state (rotation vector, velocity, body rates, "
        "crank, primers, Wagner lag states; position removed). |mu| > 1 grows by |mu| per "
        "flapping cycle. Each mode is named by the state groups with the largest participation "
        "factors. A complex pair is listed once.");
    Table modes;
    modes.header = {"mode", "type", "|mu| per cycle", "mu", "cycles to double (neg.: halve)",
                    "dominant states (participation)"};
    for (const plant::FloquetMode& m : t.modes) {
      if (m.multiplier.imag() < -1e-9 * std::max(1.0, m.magnitude)) continue;
      std::string dominant;
      for (const auto& [name, share] : m.dominant) {
        dominant += (dominant.empty() ? "" : ", ") + name + " " + Fmt(share, 2);
      }
      const std::string mu =
          Fmt(m.multiplier.real()) +
          (std::abs(m.multiplier.imag()) > 0.0 ? " ± " + Fmt(std::abs(m.multiplier.imag())) + "i"
                                                : "");
      modes.rows.push_back({m.name, m.longitudinal ? "longitudinal" : "lateral",
                            Fmt(m.magnitude), mu,
                            std::isfinite(m.cycles_to_double) ? Fmt(m.cycles_to_double, 3)
                                                              : "neutral",
                            dominant});
    }
    r.AddTable(modes);
  }
  r.AddSection("Definitions");
  r.AddPreformatted(TrimJson(model, t, plant_source)["definitions"].dump(2));
  return r;
}

}  // namespace primer::report
