#include "report/simulation_report.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <sstream>
#include <string>

#include "common/termination.h"
#include "common/units.h"

namespace primer::report {
namespace {

using plant::PlantModel;
using plant::SimulationSummary;
using plant::Trajectory;
using plant::TrajectorySample;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Time plots keep at most this many points per series (every k-th sample beyond it): enough
// for 50 points per cycle over 100 cycles, and the SVG stays a few hundred kB.
constexpr std::size_t kMaxPlotPoints = 5000;
// Snapshots of the wings (front view) and of the spanwise circulation over one cycle.
constexpr int kFrontViewSnapshots = 12;
constexpr int kCirculationSnapshots = 8;
const char* const kSide[2] = {"left", "right"};

std::string Num(double v) { return FormatNumber(v, 6); }

// Indices of the samples shown in time plots.
std::vector<std::size_t> PlotIndices(std::size_t n) {
  std::vector<std::size_t> picked;
  const std::size_t stride = n <= kMaxPlotPoints ? 1 : (n + kMaxPlotPoints - 1) / kMaxPlotPoints;
  for (std::size_t i = 0; i < n; i += stride) picked.push_back(i);
  if (n > 0 && picked.back() != n - 1) picked.push_back(n - 1);
  return picked;
}

// A time series of one quantity of the samples.
template <typename Getter>
Series TimeSeries(const Trajectory& trajectory, const std::vector<std::size_t>& indices,
                  std::string name, Getter get) {
  Series s;
  s.name = std::move(name);
  s.x.reserve(indices.size());
  s.y.reserve(indices.size());
  for (std::size_t i : indices) {
    s.x.push_back(trajectory.samples[i].time_s);
    s.y.push_back(get(trajectory.samples[i]));
  }
  return s;
}

Plot TimePlot(std::string title, std::string y_label) {
  Plot plot;
  plot.title = std::move(title);
  plot.x_label = "time (s)";
  plot.y_label = std::move(y_label);
  return plot;
}

// Rx(θ) v.
Vector3d RotateX(double theta, const Vector3d& v) {
  const double c = std::cos(theta), s = std::sin(theta);
  return Vector3d(v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]);
}

// Shoulder, elbow and tip of one wing in the body frame (m), from the joint angles in the
// linkage sign: the plant's geometry (plant_model.h), the right wing mirrored in y.
struct WingPoints {
  Vector3d shoulder, elbow, tip;
};
WingPoints Wing(const PlantModel& model, const TrajectorySample& s, int side) {
  WingPoints w;
  w.shoulder = model.shoulder_B();
  w.elbow = w.shoulder + RotateX(s.joint_angle_rad(side, 0), model.elbow_H());
  w.tip = w.elbow + RotateX(s.joint_angle_rad(side, 1), Vector3d(0.0, model.tip_length_m(), 0.0));
  if (side == 1) {
    w.shoulder[1] = -w.shoulder[1];
    w.elbow[1] = -w.elbow[1];
    w.tip[1] = -w.tip[1];
  }
  return w;
}

// The samples of the last full flapping cycle: [first, last] indices, or the whole run if it
// is shorter than a cycle (then *full = false).
std::pair<std::size_t, std::size_t> LastCycle(const Trajectory& t, double frequency_hz,
                                              bool* full) {
  const std::size_t n = t.samples.size();
  const double t_end = t.samples.back().time_s;
  const double from = t_end - 1.0 / frequency_hz;
  *full = t.samples.front().time_s <= from + 1e-12;
  std::size_t first = 0;
  if (*full) {
    while (first + 1 < n && t.samples[first].time_s + 1e-12 < from) ++first;
  }
  return {first, n - 1};
}

std::string Degrees(double deg) { return FormatNumber(deg, 4) + "°"; }

void AddSummaryTable(const SimulationSummary& s, const PlantModel& model, HtmlReport* report) {
  Table t;
  t.caption = "Summary (summary.json)";
  t.header = {"key", "value", "unit", "definition"};
  const double f = model.parameters().flapping_frequency_hz;
  t.rows.push_back({"duration_s", Num(s.duration_s), "s",
                    "simulated time reached (requested " + Num(s.duration_requested_s) + " s)"});
  t.rows.push_back({"steps", std::to_string(s.steps), "",
                    "RK4 steps taken, of " + Num(s.time_step_s) + " s each (requested " +
                        std::to_string(s.steps_requested) + ")"});
  t.rows.push_back({"finite", s.finite ? "true" : "false", "",
                    "every component of the final state is a finite number"});
  t.rows.push_back({"mean_lift_over_weight", Num(s.mean_lift_over_weight), "",
                    "mean over the steps taken of the world-vertical (+z) aerodynamic force "
                    "divided by the total weight m g, m = " +
                        Num(model.total_mass_kg()) + " kg (body and both wings' segments)"});
  t.rows.push_back(
      {"roll_rate_settle_cycles",
       s.roll_rate_settle_cycles ? Num(*s.roll_rate_settle_cycles) : "null (never settled)",
       "cycles",
       "flapping frequency f = " + Num(f) +
           " Hz times the earliest time after which the roll rate |p| stays below 0.5 rad/s "
           "to the end of the run; 0 if it never reached 0.5 rad/s; null if |p| >= 0.5 rad/s "
           "at the end"});
  t.rows.push_back({"max_abs_roll_deg", Num(s.max_abs_roll_deg), "deg",
                    "largest bank of the wings over the run: the angle of the body y axis "
                    "(the span) above the horizontal, from the quaternion (|roll| at zero "
                    "pitch; no jump at pitch ±90°)"});
  t.rows.push_back({"tumbled", s.tumbled ? "true at t = " + Num(s.tumble_time_s) + " s" : "false",
                    "",
                    s.tumbled ? s.tumble_reason
                              : "the body never turned over (top axis below the horizontal) "
                                "and never spun faster than " +
                                    Num(plant::kTumbleRateRadps) + " rad/s"});
  t.rows.push_back({"pitch_oscillation_amplitude_deg", Num(s.pitch_oscillation_amplitude_deg),
                    "deg",
                    "half the peak-to-peak pitch over the last full flapping cycle (the whole "
                    "run if shorter than one cycle)"});
  t.rows.push_back({"wall_time_s", Num(s.wall_time_s), "s",
                    "wall-clock time of the simulation (not of writing the outputs)"});
  report->AddTable(std::move(t));
}

void AddTimePlots(const PlantModel& model, const Trajectory& traj, HtmlReport* report) {
  const std::vector<std::size_t> idx = PlotIndices(traj.samples.size());
  if (idx.size() < traj.samples.size()) {
    report->AddNote("The time plots show " + std::to_string(idx.size()) + " of the " +
                    std::to_string(traj.samples.size()) +
                    " recorded samples (evenly spaced); trajectory.csv has them all.");
  }
  report->AddSection("Attitude and body rates");
  report->AddParagraph(
      "Roll is the rotation about the body x axis (positive: left wing up), pitch is nose-up "
      "positive, yaw is about the body z axis, nose-left positive; they are the Euler angles "
      "of R_WB = Rz(yaw) Ry(-pitch) Rx(roll), computed from the attitude quaternion for "
      "output only and kept continuous (of the two equivalent triples, the one nearest the "
      "previous sample; no wrapping to ±180°), so a pitch over the top reads beyond 90° "
      "instead of roll and yaw flipping by 180°. The tilt plot shows how far each body axis "
      "points up (the world-z component of the nose x, left-wing y and top z axes), which "
      "never jumps. p, q, r are the body angular velocity components about the body x "
      "(forward), y (left) and z (up) axes, in rad/s.");
  {
    Plot plot = TimePlot("Attitude", "angle (deg)");
    plot.series = {
        TimeSeries(traj, idx, "roll", [](const TrajectorySample& s) { return s.roll_deg; }),
        TimeSeries(traj, idx, "pitch", [](const TrajectorySample& s) { return s.pitch_deg; }),
        TimeSeries(traj, idx, "yaw", [](const TrajectorySample& s) { return s.yaw_deg; })};
    report->AddPlot(std::move(plot));
  }
  {
    Plot plot = TimePlot("Tilt of the body axes", "world-z component (-1 to 1)");
    plot.series = {
        TimeSeries(traj, idx, "nose (x) up", [](const TrajectorySample& s) { return s.nose_up; }),
        TimeSeries(traj, idx, "left wing (y) up",
                   [](const TrajectorySample& s) { return s.left_up; }),
        TimeSeries(traj, idx, "top (z) up", [](const TrajectorySample& s) { return s.top_up; })};
    report->AddPlot(std::move(plot));
  }
  {
    Plot plot = TimePlot("Body rates", "angular rate (rad/s)");
    const char* names[3] = {"p (roll rate)", "q (pitch rate)", "r (yaw rate)"};
    for (int k = 0; k < 3; ++k) {
      plot.series.push_back(TimeSeries(
          traj, idx, names[k], [k](const TrajectorySample& s) { return s.body_rates_radps[k]; }));
    }
    report->AddPlot(std::move(plot));
  }

  report->AddSection("Primers");
  const int ns = static_cast<int>(traj.site_names.size());
  if (ns == 0) {
    report->AddNote("The plant has no primer sites: no primer lengths to show.");
  } else {
    report->AddParagraph(
        "Primer length of each site on each wing (mm, the mechanism file's unit): the "
        "actuator state, which follows its command with a first-order lag of " +
        Num(1e3 * model.parameters().primer_time_constant_s) + " ms and a rate limit of " +
        Num(1e3 * model.parameters().primer_rate_limit_mps) + " mm/s, within the stroke range.");
    Plot plot = TimePlot("Primer lengths", "length (mm)");
    for (int side = 0; side < 2; ++side) {
      for (int k = 0; k < ns; ++k) {
        plot.series.push_back(TimeSeries(
            traj, idx, traj.site_names[k] + " " + kSide[side],
            [side, k](const TrajectorySample& s) { return 1e3 * s.primer_length_m(side, k); }));
      }
    }
    report->AddPlot(std::move(plot));
  }

  report->AddSection("Aerodynamic loads");
  report->AddParagraph(
      "Sum over all blade-element strips of both wings of the aerodynamic force (N) and its "
      "moment about the body centre of mass (N·m), in the body frame (x forward, y left, z "
      "up). Lift/weight is the world-vertical component of the aerodynamic force divided by "
      "the total weight m g (m = " +
      Num(model.total_mass_kg()) + " kg); 1 means the weight is carried.");
  {
    Plot plot = TimePlot("Aerodynamic force (body frame)", "force (N)");
    const char* names[3] = {"Fx", "Fy", "Fz"};
    for (int k = 0; k < 3; ++k) {
      plot.series.push_back(TimeSeries(
          traj, idx, names[k], [k](const TrajectorySample& s) { return s.aero_force_B_n[k]; }));
    }
    report->AddPlot(std::move(plot));
  }
  {
    Plot plot = TimePlot("Aerodynamic moment about the body CoM (body frame)", "moment (N·m)");
    const char* names[3] = {"Mx (roll)", "My (pitch)", "Mz (yaw)"};
    for (int k = 0; k < 3; ++k) {
      plot.series.push_back(TimeSeries(
          traj, idx, names[k], [k](const TrajectorySample& s) { return s.aero_moment_B_nm[k]; }));
    }
    report->AddPlot(std::move(plot));
  }
  {
    Plot plot = TimePlot("Lift over weight", "lift / weight");
    plot.series.push_back(TimeSeries(traj, idx, "lift/weight",
                                     [](const TrajectorySample& s) { return s.lift_over_weight; }));
    // Mean over each full flapping cycle, drawn at the cycle's middle.
    const double period = 1.0 / model.parameters().flapping_frequency_hz;
    Series mean{"cycle mean", {}, {}, SeriesStyle::kLinesPoints, 2.0};
    const double t0 = traj.samples.front().time_s;
    double sum = 0.0;
    int count = 0, cycle = 0;
    for (const TrajectorySample& s : traj.samples) {
      const int c = static_cast<int>(std::floor((s.time_s - t0) / period + 1e-9));
      if (c != cycle) {
        if (count > 0) {
          mean.x.push_back(t0 + (cycle + 0.5) * period);
          mean.y.push_back(sum / count);
        }
        cycle = c;
        sum = 0.0;
        count = 0;
      }
      sum += s.lift_over_weight;
      ++count;
    }
    if (!mean.x.empty()) plot.series.push_back(std::move(mean));
    report->AddPlot(std::move(plot),
                    "The cycle mean is the mean of the recorded samples of "
                    "each complete flapping cycle.");
  }

  report->AddSection("Wing joints");
  report->AddParagraph(
      "Shoulder θ5 and distal θ6 joint angles of each wing (deg) in the linkage's sign "
      "(positive raises the wing; the right wing's body-frame angles are their negatives), "
      "slaved to that wing's linkage and primer lengths.");
  {
    Plot plot = TimePlot("Wing joint angles", "angle (deg)");
    for (int side = 0; side < 2; ++side) {
      for (int j = 0; j < 2; ++j) {
        plot.series.push_back(
            TimeSeries(traj, idx, std::string(j == 0 ? "shoulder θ5 " : "distal θ6 ") + kSide[side],
                       [side, j](const TrajectorySample& s) {
                         return RadiansToDegrees(s.joint_angle_rad(side, j));
                       }));
      }
    }
    report->AddPlot(std::move(plot));
  }
}

void AddCyclePlots(const PlantModel& model, const Trajectory& traj, HtmlReport* report) {
  const double f = model.parameters().flapping_frequency_hz;
  bool full = false;
  const auto [first, last] = LastCycle(traj, f, &full);
  const double t_start = traj.samples[first].time_s;
  const std::string window =
      full ? "the last full flapping cycle, t = " + Num(t_start) + " to " +
                 Num(traj.samples[last].time_s) + " s"
           : "the whole run, shorter than one flapping cycle (" + Num(1.0 / f) + " s)";
  if (!full) {
    report->AddNote(
        "The run is shorter than one flapping cycle: the cycle plots below cover "
        "only the " +
        Num(traj.samples[last].time_s - t_start) + " s simulated.");
  }

  report->AddSection("Front view of both wings over one cycle");
  report->AddParagraph(
      "Shoulder, elbow and wingtip of both wings in the body's frontal plane (body y to the "
      "left, z up, mm), seen from the front (the robot's left wing on the right), at " +
      std::to_string(kFrontViewSnapshots) + " instants evenly spaced over " + window +
      ", and the path of each wingtip. Each wing is drawn as the humerus (shoulder to elbow) "
      "and the radius (elbow to the tip, " +
      Num(1e3 * model.tip_length_m()) + " mm), from the recorded joint angles.");
  {
    Plot plot;
    plot.title = "Front view of the wings (body frame)";
    plot.x_label = "body y, left (mm)";
    plot.y_label = "body z, up (mm)";
    plot.equal_axes = true;
    plot.height_px = 480;
    for (int side = 0; side < 2; ++side) {
      Series wing{std::string(kSide[side]) + " wing", {}, {}, SeriesStyle::kLinesPoints, 1.2};
      Series path{std::string(kSide[side]) + " tip path", {}, {}, SeriesStyle::kLines, 1.0};
      const std::size_t count = last - first + 1;
      for (int k = 0; k < kFrontViewSnapshots; ++k) {
        const std::size_t i =
            first +
            static_cast<std::size_t>(std::llround(
                static_cast<double>(k) * static_cast<double>(count - 1) / kFrontViewSnapshots));
        const WingPoints w = Wing(model, traj.samples[i], side);
        for (const Vector3d& p : {w.shoulder, w.elbow, w.tip}) {
          wing.x.push_back(1e3 * p[1]);
          wing.y.push_back(1e3 * p[2]);
        }
        wing.x.push_back(kNaN);  // a gap between snapshots
        wing.y.push_back(kNaN);
      }
      for (std::size_t i = first; i <= last; ++i) {
        const WingPoints w = Wing(model, traj.samples[i], side);
        path.x.push_back(1e3 * w.tip[1]);
        path.y.push_back(1e3 * w.tip[2]);
      }
      plot.series.push_back(std::move(wing));
      plot.series.push_back(std::move(path));
    }
    report->AddPlot(std::move(plot));
  }

  report->AddSection("Spanwise circulation and shed vorticity");
  const int n_stations = model.aero().num_strips();
  bool have_circulation = n_stations > 0;
  for (std::size_t i = first; i <= last && have_circulation; ++i) {
    have_circulation = traj.samples[i].circulation_m2ps.size() == n_stations;
  }
  if (!have_circulation) {
    report->AddNote(
        "The trajectory holds no circulation at the lifting-line stations: the "
        "spanwise circulation and shed vorticity plots are not available.");
    return;
  }
  // Stations across the span, right tip (y < 0) to left tip (y > 0).
  std::vector<int> order(n_stations);
  std::vector<double> station_y(n_stations);
  for (int j = 0; j < n_stations; ++j) {
    const double y = model.aero().strip(j).span_station_m;
    station_y[j] = model.aero().wing_of_strip(j) == 0 ? y : -y;
  }
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return station_y[a] < station_y[b]; });
  report->AddParagraph(
      "Circulation Γ (m²/s) of the unsteady lifting-line model at its " +
      std::to_string(n_stations) +
      " stations across the span (y > 0 left wing, y < 0 right wing, at the stations' "
      "positions with the wings spread flat), over " +
      window + ". Cycle phase is 360° × f × (t − t_start), t_start = " + Num(t_start) +
      " s (crank " + Degrees(RadiansToDegrees(traj.samples[first].crank_rad)) +
      " there). The shed vorticity released into the wake is proportional to −∂Γ/∂t; here it "
      "is estimated at the outermost station of each wing by central differences of the "
      "recorded Γ (recording interval " +
      Num(traj.samples.size() > 1 ? traj.samples[1].time_s - traj.samples[0].time_s : 0.0) +
      " s).");
  {
    Plot plot;
    plot.title = "Spanwise circulation over one cycle";
    plot.x_label = "spanwise station y (mm)";
    plot.y_label = "circulation Γ (m²/s)";
    const std::size_t count = last - first + 1;
    for (int k = 0; k < kCirculationSnapshots; ++k) {
      const std::size_t i =
          first +
          static_cast<std::size_t>(std::llround(
              static_cast<double>(k) * static_cast<double>(count - 1) / kCirculationSnapshots));
      const TrajectorySample& s = traj.samples[i];
      Series series{"phase " + Degrees(360.0 * f * (s.time_s - t_start)),
                    {},
                    {},
                    SeriesStyle::kLinesPoints,
                    1.2};
      for (int j : order) {
        series.x.push_back(1e3 * station_y[j]);
        series.y.push_back(s.circulation_m2ps[j]);
      }
      plot.series.push_back(std::move(series));
    }
    report->AddPlot(std::move(plot));
  }
  const std::size_t count = last - first + 1;
  if (count >= 2) {
    Plot plot;
    plot.title = "Circulation across the span over one cycle";
    plot.x_label = "cycle phase (deg)";
    plot.y_label = "spanwise station y (mm)";
    plot.height_px = 480;
    HeatMap map;
    map.value_label = "Γ (m²/s)";
    for (std::size_t i = first; i <= last; ++i) {
      map.x.push_back(360.0 * f * (traj.samples[i].time_s - t_start));
    }
    // One row per station, in spanwise order, labelled with its position (rows of equal
    // height, so that the map is an image rather than 16 × n boxes).
    for (int r = 0; r < n_stations; ++r) {
      map.y.push_back(r);
      map.y_tick_labels.push_back(FormatNumber(1e3 * station_y[order[r]], 3));
    }
    map.values.resize(n_stations, static_cast<Eigen::Index>(count));
    for (int r = 0; r < n_stations; ++r) {
      for (std::size_t i = first; i <= last; ++i) {
        map.values(r, static_cast<Eigen::Index>(i - first)) =
            traj.samples[i].circulation_m2ps[order[r]];
      }
    }
    // Samples closer than the time resolution would make x non-increasing; such a map is
    // skipped rather than drawn wrong.
    bool increasing = true;
    for (std::size_t i = 1; i < map.x.size(); ++i)
      increasing = increasing && map.x[i] > map.x[i - 1];
    if (increasing) {
      plot.heat_map = std::move(map);
      report->AddPlot(std::move(plot));
    } else {
      report->AddNote(
          "The circulation map is not drawn: its samples are not strictly "
          "ordered in time.");
    }
  }
  if (count >= 3) {
    Plot plot;
    plot.title = "Shed vorticity near the wingtips";
    plot.x_label = "cycle phase (deg)";
    plot.y_label = "−∂Γ/∂t (m²/s²)";
    const int tips[2] = {order.back(), order.front()};  // left tip (max y), right tip (min y)
    for (int side = 0; side < 2; ++side) {
      const int j = tips[side];
      Series s{std::string(kSide[side]) + " tip station, y = " + Num(1e3 * station_y[j]) + " mm",
               {},
               {}};
      for (std::size_t i = std::max<std::size_t>(first, 1);
           i <= last && i + 1 < traj.samples.size(); ++i) {
        const TrajectorySample& a = traj.samples[i - 1];
        const TrajectorySample& b = traj.samples[i + 1];
        const double dt = b.time_s - a.time_s;
        if (!(dt > 0)) continue;
        s.x.push_back(360.0 * f * (traj.samples[i].time_s - t_start));
        s.y.push_back(-(b.circulation_m2ps[j] - a.circulation_m2ps[j]) / dt);
      }
      plot.series.push_back(std::move(s));
    }
    report->AddPlot(std::move(plot));
  }
}

}  // namespace

std::vector<std::string> TrajectoryCsvColumns(const std::vector<std::string>& site_names) {
  std::vector<std::string> c = {"time_s",  "x_m",     "y_m",      "z_m",       "vx_mps",
                                "vy_mps",  "vz_mps",  "roll_deg", "pitch_deg", "yaw_deg",
                                "p_radps", "q_radps", "r_radps",  "crank_deg", "crank_rate_radps"};
  for (const char* kind : {"primer", "command"}) {
    for (const char* side : kSide) {
      for (const std::string& site : site_names) {
        c.push_back(std::string(kind) + "_" + side + "_" + site + "_mm");
      }
    }
  }
  for (const char* side : kSide) {
    c.push_back(std::string("shoulder_") + side + "_deg");
    c.push_back(std::string("distal_") + side + "_deg");
  }
  for (const char* side : kSide) {
    c.push_back(std::string("tau_shoulder_") + side + "_nm");
    c.push_back(std::string("tau_elbow_") + side + "_nm");
  }
  for (const char* name : {"motor_torque_nm", "aero_fx_n", "aero_fy_n", "aero_fz_n", "aero_mx_nm",
                           "aero_my_nm", "aero_mz_nm", "lift_over_weight", "qw", "qx", "qy", "qz",
                           "nose_up", "left_up", "top_up", "stand_fx_n", "stand_fy_n",
                           "stand_fz_n", "stand_mx_nm", "stand_my_nm", "stand_mz_nm",
                           "damping_power_w"}) {
    c.push_back(name);
  }
  return c;
}

std::string TrajectoryCsv(const Trajectory& trajectory) {
  std::ostringstream out;
  out.precision(10);
  const std::vector<std::string> columns = TrajectoryCsvColumns(trajectory.site_names);
  for (std::size_t i = 0; i < columns.size(); ++i) out << (i > 0 ? "," : "") << columns[i];
  out << "\n";
  const int ns = static_cast<int>(trajectory.site_names.size());
  for (const TrajectorySample& s : trajectory.samples) {
    out << s.time_s;
    for (int k = 0; k < 3; ++k) out << "," << s.position_m[k];
    for (int k = 0; k < 3; ++k) out << "," << s.velocity_mps[k];
    out << "," << s.roll_deg << "," << s.pitch_deg << "," << s.yaw_deg;
    for (int k = 0; k < 3; ++k) out << "," << s.body_rates_radps[k];
    out << "," << RadiansToDegrees(s.crank_rad) << "," << s.crank_rate_radps;
    for (int side = 0; side < 2; ++side) {
      for (int k = 0; k < ns; ++k) out << "," << 1e3 * s.primer_length_m(side, k);
    }
    for (int side = 0; side < 2; ++side) {
      for (int k = 0; k < ns; ++k) out << "," << 1e3 * s.primer_command_m(side, k);
    }
    for (int side = 0; side < 2; ++side) {
      for (int j = 0; j < 2; ++j) out << "," << RadiansToDegrees(s.joint_angle_rad(side, j));
    }
    for (int side = 0; side < 2; ++side) {
      for (int j = 0; j < 2; ++j) out << "," << s.joint_torque_nm(side, j);
    }
    out << "," << s.motor_torque_nm;
    for (int k = 0; k < 3; ++k) out << "," << s.aero_force_B_n[k];
    for (int k = 0; k < 3; ++k) out << "," << s.aero_moment_B_nm[k];
    out << "," << s.lift_over_weight;
    for (int k = 0; k < 4; ++k) out << "," << s.quaternion[k];
    out << "," << s.nose_up << "," << s.left_up << "," << s.top_up;
    for (int k = 0; k < 3; ++k) out << "," << s.stand_force_B_n[k];
    for (int k = 0; k < 3; ++k) out << "," << s.stand_torque_B_nm[k];
    out << "," << s.damping_power_w << "\n";
  }
  return out.str();
}

nlohmann::json SimulationSummaryJson(const SimulationSummary& s, const SimulationRunInfo& info) {
  using nlohmann::json;
  // nlohmann writes NaN and infinities as null; the keys are always present.
  json j;
  j["duration_s"] = s.duration_s;
  j["steps"] = s.steps;
  j["finite"] = s.finite;
  j["mean_lift_over_weight"] = s.mean_lift_over_weight;
  j["roll_rate_settle_cycles"] =
      s.roll_rate_settle_cycles ? json(*s.roll_rate_settle_cycles) : json(nullptr);
  j["max_abs_roll_deg"] = s.max_abs_roll_deg;
  j["pitch_oscillation_amplitude_deg"] = s.pitch_oscillation_amplitude_deg;
  j["tumbled"] = s.tumbled;
  j["tumble_time_s"] = s.tumbled ? json(s.tumble_time_s) : json(nullptr);
  j["tumble_reason"] = s.tumble_reason;
  j["wall_time_s"] = s.wall_time_s;
  j["status"] = std::string(ToString(s.termination));
  j["usable"] = s.IsUsable();
  j["message"] = s.message;
  if (!s.IsUsable()) {
    j["unusable_reason"] = s.tumbled ? "tumbled: " + s.tumble_reason
                                     : std::string(ToString(s.termination)) +
                                           (s.message.empty() ? "" : ": " + s.message);
  }
  j["stand"] = info.stand;
  j["duration_requested_s"] = s.duration_requested_s;
  j["steps_requested"] = s.steps_requested;
  j["time_step_s"] = s.time_step_s;
  j["samples"] = s.samples;
  j["plant"] = info.plant_source;
  j["controller"] = info.controller;
  j["primer_settings"] = info.primer_settings;
  j["settings"] = info.settings;
  for (const auto& [key, value] : info.results.items()) j[key] = value;
  if (!info.comparison.is_null()) j["compare"] = info.comparison;
  if (!info.robustness.is_null()) j["robustness"] = info.robustness;
  for (const auto& [key, value] : info.analysis.items()) j[key] = value;
  return j;
}

// The closed-loop results (SimulationRunInfo::results) and, with the MPC, its updates.
void AddClosedLoop(const Trajectory& traj, const SimulationRunInfo& info, HtmlReport* report) {
  if (info.results.empty()) return;
  report->AddSection("Closed loop");
  Table t;
  t.caption = "Recovery and controller results (summary.json)";
  t.header = {"key", "value"};
  for (const auto& [key, value] : info.results.items()) {
    if (value.is_object()) {
      for (const auto& [sub, v] : value.items()) {
        t.rows.push_back({key + "." + sub, v.is_string() ? v.get<std::string>() : v.dump()});
      }
    } else {
      t.rows.push_back({key, value.dump()});
    }
  }
  report->AddTable(std::move(t));
  const int ns = static_cast<int>(traj.site_names.size());
  if (ns > 0 && !traj.samples.empty()) {
    const std::vector<std::size_t> idx = PlotIndices(traj.samples.size());
    report->AddParagraph(
        "The differential primer mode: left minus right length of each site (mm; the "
        "seed's Fig. 4 shows both wings' lengths, the Primers section above has them).");
    Plot plot = TimePlot("Left minus right primer length", "difference (mm)");
    for (int k = 0; k < ns; ++k) {
      plot.series.push_back(TimeSeries(traj, idx, traj.site_names[k], [k](const TrajectorySample& s) {
        return 1e3 * (s.primer_length_m(0, k) - s.primer_length_m(1, k));
      }));
    }
    report->AddPlot(std::move(plot));
  }
  if (info.mpc_log == nullptr || info.mpc_log->solves.empty()) return;
  report->AddParagraph(
      "Each MPC update (every controller period): its wall time and the largest defect left "
      "at the point whose first control was sent (real-time iterations leave a defect by "
      "design; the next update starts from it).");
  Series time{"solve time", {}, {}}, defect{"max defect", {}, {}};
  for (const auto& r : info.mpc_log->solves) {
    time.x.push_back(r.time_s);
    time.y.push_back(1e3 * r.summary.solve_time_s);
    defect.x.push_back(r.time_s);
    defect.y.push_back(r.summary.max_defect);
  }
  Plot solve_plot = TimePlot("MPC solve time per update", "wall time (ms)");
  solve_plot.series.push_back(std::move(time));
  report->AddPlot(std::move(solve_plot));
  Plot defect_plot = TimePlot("MPC largest defect per update", "max |defect| (state units)");
  defect_plot.series.push_back(std::move(defect));
  report->AddPlot(std::move(defect_plot));
}

namespace {

// --compare, --robustness and the recovery figures (issue 11, deliverables 6 and 9).

// run - reference of one quantity, sample by sample over the shorter of the two (both are
// recorded with the same step and decimation), at most kMaxPlotPoints points.
template <typename Getter>
Series DifferenceSeries(const Trajectory& run, const Trajectory& reference, std::string name,
                        Getter get) {
  Series s;
  s.name = std::move(name);
  const std::size_t n = std::min(run.samples.size(), reference.samples.size());
  for (std::size_t i : PlotIndices(n)) {
    s.x.push_back(run.samples[i].time_s);
    s.y.push_back(get(run.samples[i]) - get(reference.samples[i]));
  }
  return s;
}

// A horizontal line y over [t0, t1] (a band edge).
Series LevelLine(double t0, double t1, double y, std::string name) {
  return Series{std::move(name), {t0, t1}, {y, y}, SeriesStyle::kLines, 1.0};
}

// A JSON number for a table cell, scaled; `missing` for null.
std::string Cell(const nlohmann::json& v, const std::string& missing, double scale = 1.0) {
  if (v.is_number()) return Num(scale * v.get<double>());
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_string()) return v.get<std::string>();
  return missing;
}

// The end time of the shortest recorded run (for band lines).
double EndTime(const std::vector<ComparedRun>& runs) {
  double t = 0.0;
  for (const ComparedRun& r : runs) {
    if (r.trajectory != nullptr && !r.trajectory->samples.empty()) {
      t = std::max(t, r.trajectory->samples.back().time_s);
    }
  }
  return t;
}

void AddComparison(const SimulationRunInfo& info, HtmlReport* report) {
  if (info.comparison.is_null() || info.compared.empty()) return;
  report->AddSection("Comparison on the same disturbance");
  const nlohmann::json band = info.results.value("attitude_band", nlohmann::json::object());
  report->AddParagraph(
      "The run's start (the same kick at t = 0, the same stand and plant) flown by each "
      "controller for the run's duration: open loop keeps every primer at its nominal length; "
      "pd is the roll-rate PD baseline (control/roll_rate_pd.h), δ = kp (p_target - p) - "
      "kd ṗ on the left/right difference of one site (the --pd-* gains; it feeds back the roll "
      "rate only, with no bank term, so at best it stops the roll and leaves the bank); mpc is "
      "the collocation MPC with the run's --mpc-* options. Settle cycles, the attitude error "
      "and the bank error are measured against the undisturbed run (same start without the "
      "kick, nominal primers) sample by sample; the attitude band is " +
      Cell(band.value("angle_deg", nlohmann::json()), "?") + "° on roll, pitch and yaw and " +
      Cell(band.value("rate_radps", nlohmann::json()), "?") +
      " rad/s on each body rate. Primer work: Σ |F̄ Δp| over sites, wings and samples, F the "
      "primer force the plant's joint loads put on it (virtual work). Each run's trajectory is "
      "in trajectory_<controller>.csv (the run's own in trajectory.csv).");
  Table t;
  t.caption = "The same disturbance, by controller (summary.json \"compare\")";
  t.header = {"controller",
              "attitude settle (cycles)",
              "roll-rate settle (cycles)",
              "peak attitude error (deg)",
              "peak bank error (deg)",
              "primer work (J)",
              "peak primer force (N)",
              "solve p50 / p99 (ms)",
              "failed solves",
              "status"};
  for (const nlohmann::json& r : info.comparison) {
    t.rows.push_back(
        {Cell(r.value("controller", nlohmann::json()), "?") +
             (r.value("run", "") == "this run" ? " (this run)" : ""),
         Cell(r["attitude_settle_cycles"], "never"), Cell(r["roll_rate_settle_cycles"], "never"),
         Cell(r["peak_attitude_error_deg"], "-"), Cell(r["peak_bank_error_deg"], "-"),
         Cell(r["primer_work_j"], "-"), Cell(r["peak_primer_force_n"], "-"),
         r["solve_time_p50_s"].is_number()
             ? Cell(r["solve_time_p50_s"], "-", 1e3) + " / " + Cell(r["solve_time_p99_s"], "-", 1e3)
             : "-",
         Cell(r["failures"], "-"), Cell(r["status"], "?")});
  }
  report->AddTable(std::move(t));
  const double t_end = EndTime(info.compared);
  const double band_deg = band.value("angle_deg", 2.0);
  const double rate_band = band.value("rate_radps", 0.5);
  if (info.reference_run != nullptr) {
    Plot plot = TimePlot("Bank against the undisturbed run, same kick",
                         "roll - roll of the undisturbed run (deg)");
    for (const ComparedRun& r : info.compared) {
      plot.series.push_back(DifferenceSeries(*r.trajectory, *info.reference_run, r.controller,
                                             [](const TrajectorySample& s) { return s.roll_deg; }));
    }
    plot.series.push_back(LevelLine(0.0, t_end, band_deg, "+band"));
    plot.series.push_back(LevelLine(0.0, t_end, -band_deg, "-band"));
    report->AddPlot(std::move(plot));
  }
  {
    Plot plot = TimePlot("Roll rate, same kick", "p (rad/s)");
    for (const ComparedRun& r : info.compared) {
      plot.series.push_back(
          TimeSeries(*r.trajectory, PlotIndices(r.trajectory->samples.size()), r.controller,
                     [](const TrajectorySample& s) { return s.body_rates_radps[0]; }));
    }
    plot.series.push_back(LevelLine(0.0, t_end, rate_band, "+band"));
    plot.series.push_back(LevelLine(0.0, t_end, -rate_band, "-band"));
    report->AddPlot(std::move(plot));
  }
  const int ns = static_cast<int>(info.compared.front().trajectory->site_names.size());
  if (ns > 0) {
    Plot plot = TimePlot("Differential primer mode, same kick",
                         "left - right length, summed over the sites (mm)");
    for (const ComparedRun& r : info.compared) {
      plot.series.push_back(TimeSeries(*r.trajectory, PlotIndices(r.trajectory->samples.size()),
                                       r.controller, [ns](const TrajectorySample& s) {
                                         double d = 0.0;
                                         for (int k = 0; k < ns; ++k) {
                                           d += s.primer_length_m(0, k) - s.primer_length_m(1, k);
                                         }
                                         return 1e3 * d;
                                       }));
    }
    report->AddPlot(std::move(plot));
  }
}

void AddRobustness(const SimulationRunInfo& info, HtmlReport* report) {
  if (info.robustness.is_null()) return;
  report->AddSection("Robustness");
  const nlohmann::json rs = info.settings.value("robustness", nlohmann::json::object());
  report->AddParagraph(
      "The run's controller (" + Cell(rs.value("controller", nlohmann::json()), "?") +
      ") flies each row for " + Cell(rs.value("duration_s", nlohmann::json()), "?") +
      " s (short flights: a 0.5 s MPC row costs about 1 s of wall time on an idle core) on "
      "the run's stand. Kick rows: the undisturbed start (" +
      Cell(rs.value("start", nlohmann::json()), "?") +
      ") with the kick added to its body rates; a kick about a rotation the stand holds is "
      "listed and not flown. Plant rows: the run's plant with one change (the other mass set "
      "of the built-in plants: body, humerus, radius and shoulder offset; another "
      "circulation-demand law of the unsteady lift; the body damping switched), each from its "
      "own start, with a +" +
      Cell(rs.value("variant_roll_kick_radps", nlohmann::json()), "?") +
      " rad/s roll kick. Settle cycles and the peak attitude error are against each row's own "
      "undisturbed run, as in the comparison; roll-rate settle: |p| < 0.5 rad/s to the end. "
      "'never' means not settled by the end of the row's flight.");
  Table t;
  t.caption = "Robustness of the closed loop (summary.json \"robustness\")";
  t.header = {"scenario",
              "kick p, q, r (rad/s)",
              "attitude settle (cycles)",
              "roll-rate settle (cycles)",
              "peak attitude error (deg)",
              "primer work (J)",
              "solve p50 (ms)",
              "solve p99 (ms)",
              "failed solves",
              "result"};
  for (const nlohmann::json& r : info.robustness) {
    std::string kick;
    for (const nlohmann::json& k : r["kick_radps"])
      kick += (kick.empty() ? "" : ", ") + Cell(k, "?");
    const bool flown = r.value("flown", false);
    if (!flown) {
      t.rows.push_back({Cell(r["scenario"], "?"), kick, "-", "-", "-", "-", "-", "-", "-",
                        Cell(r["note"], "not flown")});
      continue;
    }
    std::string result = Cell(r["status"], "?");
    if (!r.value("usable", false)) result = "FAILED: " + result;
    t.rows.push_back({Cell(r["scenario"], "?"), kick, Cell(r["attitude_settle_cycles"], "never"),
                      Cell(r["roll_rate_settle_cycles"], "never"),
                      Cell(r["peak_attitude_error_deg"], "-"), Cell(r["primer_work_j"], "-"),
                      Cell(r["solve_time_p50_s"], "-", 1e3), Cell(r["solve_time_p99_s"], "-", 1e3),
                      Cell(r["failures"], "-"), result});
  }
  report->AddTable(std::move(t));
}

// The seed's Fig. 4 (attitude, rates and left/right primer lengths against time, here as
// errors against the undisturbed run) and Fig. 5 (front views of both wings over the first
// cycles after the kick).
void AddRecoveryFigures(const PlantModel& model, const Trajectory& traj,
                        const SimulationRunInfo& info, HtmlReport* report) {
  const Trajectory* ref = info.reference_run;
  if (ref == nullptr || ref->samples.empty() || traj.samples.empty()) return;
  const TrajectorySample& a0 = traj.samples.front();
  const TrajectorySample& b0 = ref->samples.front();
  if ((a0.body_rates_radps - b0.body_rates_radps).norm() == 0.0 && a0.quaternion == b0.quaternion) {
    return;  // not disturbed: nothing to recover from
  }
  const double f = model.parameters().flapping_frequency_hz;
  const double t_end = traj.samples.back().time_s;
  const double band_deg =
      info.results.value("attitude_band", nlohmann::json::object()).value("angle_deg", 2.0);
  const double rate_band =
      info.results.value("attitude_band", nlohmann::json::object()).value("rate_radps", 0.5);
  report->AddSection("Recovery against time (the seed's Fig. 4)");
  report->AddParagraph(
      "The run against its undisturbed run (the same start without the kick, primers at "
      "nominal), sample by sample: attitude and body-rate errors with the settle band (±" +
      Num(band_deg) + "°, ±" + Num(rate_band) +
      " rad/s), and each primer site's left and right length (the actuator state) with the "
      "commands the controller sent (held between updates). In free flight the undisturbed "
      "run's own pitch oscillates within each wingbeat; the errors remove it.");
  {
    Plot plot = TimePlot("Attitude error against the undisturbed run", "angle (deg)");
    plot.series = {
        DifferenceSeries(traj, *ref, "roll", [](const TrajectorySample& s) { return s.roll_deg; }),
        DifferenceSeries(traj, *ref, "pitch",
                         [](const TrajectorySample& s) { return s.pitch_deg; }),
        DifferenceSeries(traj, *ref, "yaw", [](const TrajectorySample& s) { return s.yaw_deg; }),
        LevelLine(0.0, t_end, band_deg, "+band"), LevelLine(0.0, t_end, -band_deg, "-band")};
    report->AddPlot(std::move(plot));
  }
  {
    Plot plot = TimePlot("Body-rate error against the undisturbed run", "rate (rad/s)");
    const char* names[3] = {"p (roll rate)", "q (pitch rate)", "r (yaw rate)"};
    for (int k = 0; k < 3; ++k) {
      plot.series.push_back(DifferenceSeries(
          traj, *ref, names[k], [k](const TrajectorySample& s) { return s.body_rates_radps[k]; }));
    }
    plot.series.push_back(LevelLine(0.0, t_end, rate_band, "+band"));
    plot.series.push_back(LevelLine(0.0, t_end, -rate_band, "-band"));
    report->AddPlot(std::move(plot));
  }
  const int ns = static_cast<int>(traj.site_names.size());
  const std::vector<std::size_t> idx = PlotIndices(traj.samples.size());
  for (int k = 0; k < ns; ++k) {
    const double lo = 1e3 * model.site_min(k), hi = 1e3 * model.site_max(k);
    Plot plot = TimePlot("Primer " + traj.site_names[k] + ": left and right (stroke " + Num(lo) +
                             " to " + Num(hi) + " mm)",
                         "length (mm)");
    for (int side = 0; side < 2; ++side) {
      plot.series.push_back(TimeSeries(
          traj, idx, std::string(kSide[side]) + " length",
          [side, k](const TrajectorySample& s) { return 1e3 * s.primer_length_m(side, k); }));
    }
    for (int side = 0; side < 2; ++side) {
      Series c = TimeSeries(
          traj, idx, std::string(kSide[side]) + " command",
          [side, k](const TrajectorySample& s) { return 1e3 * s.primer_command_m(side, k); });
      c.line_width = 0.8;
      plot.series.push_back(std::move(c));
    }
    report->AddPlot(std::move(plot));
  }

  // Fig. 5: the first cycles after the kick (at t = 0), the right wing mirrored onto the left.
  const int cycles = std::min(3, static_cast<int>(std::ceil(f * t_end - 1e-9)));
  if (cycles < 1) return;
  report->AddSection("Front views over the first cycles after the kick (the seed's Fig. 5)");
  report->AddParagraph(
      "Both wings in the body's frontal plane (body y, z in mm, seen from the front) over "
      "each of the first " +
      std::to_string(cycles) +
      " flapping cycles after the kick, the right wing mirrored onto the left side (y → -y) so "
      "that a symmetric stroke draws one wing over the other: the gap between the left and the "
      "mirrored right wing is the asymmetry the primers command (and, early on, the rolling "
      "body's own). Each plot shows " +
      std::to_string(kFrontViewSnapshots / 2) +
      " snapshots of both wings (humerus: shoulder to elbow, radius: elbow to tip), both tip "
      "paths, and the tip path of the undisturbed run. The table gives, per cycle, the largest "
      "left - right difference of the shoulder θ5 and distal θ6 angles, each tip's vertical "
      "excursion, and the mean left - right primer length per site.");
  Table table;
  table.caption = "Asymmetry of the first cycles after the kick";
  table.header = {"cycle",
                  "t (s)",
                  "max |θ5 L - R| (deg)",
                  "max |θ6 L - R| (deg)",
                  "left tip z range (mm)",
                  "right tip z range (mm)",
                  "mean L - R primer length (mm)"};
  const int snapshots = kFrontViewSnapshots / 2;
  for (int c = 0; c < cycles; ++c) {
    const double t0 = c / f, t1 = std::min((c + 1) / f, t_end);
    std::vector<std::size_t> in;
    for (std::size_t i = 0; i < traj.samples.size(); ++i) {
      const double t = traj.samples[i].time_s;
      if (t >= t0 - 1e-12 && t <= t1 + 1e-12) in.push_back(i);
    }
    if (in.size() < 2) break;
    Plot plot;
    plot.title = "Cycle " + std::to_string(c + 1) + " after the kick (t = " + Num(t0) + " to " +
                 Num(t1) + " s), right wing mirrored";
    plot.x_label = "body y, left (mm)";
    plot.y_label = "body z, up (mm)";
    plot.equal_axes = true;
    plot.height_px = 480;
    double dt5 = 0.0, dt6 = 0.0;
    double zmin[2] = {1e300, 1e300}, zmax[2] = {-1e300, -1e300};
    std::vector<double> mean_diff(ns, 0.0);
    for (int side = 0; side < 2; ++side) {
      const std::string label = side == 0 ? "left" : "right (mirrored)";
      Series wing{label + " wing", {}, {}, SeriesStyle::kLinesPoints, 1.2};
      Series path{label + " tip path", {}, {}, SeriesStyle::kLines, 1.0};
      for (int k = 0; k < snapshots; ++k) {
        const std::size_t i = in[static_cast<std::size_t>(
            std::llround(static_cast<double>(k) * static_cast<double>(in.size() - 1) / snapshots))];
        const WingPoints w = Wing(model, traj.samples[i], side);
        for (const Vector3d& p : {w.shoulder, w.elbow, w.tip}) {
          wing.x.push_back(1e3 * (side == 0 ? p[1] : -p[1]));
          wing.y.push_back(1e3 * p[2]);
        }
        wing.x.push_back(kNaN);
        wing.y.push_back(kNaN);
      }
      for (std::size_t i : in) {
        const WingPoints w = Wing(model, traj.samples[i], side);
        path.x.push_back(1e3 * (side == 0 ? w.tip[1] : -w.tip[1]));
        path.y.push_back(1e3 * w.tip[2]);
        zmin[side] = std::min(zmin[side], 1e3 * w.tip[2]);
        zmax[side] = std::max(zmax[side], 1e3 * w.tip[2]);
      }
      plot.series.push_back(std::move(wing));
      plot.series.push_back(std::move(path));
    }
    Series undisturbed{"undisturbed tip path", {}, {}, SeriesStyle::kLines, 0.8};
    for (std::size_t i : in) {
      if (i >= ref->samples.size()) break;
      const WingPoints w = Wing(model, ref->samples[i], 0);
      undisturbed.x.push_back(1e3 * w.tip[1]);
      undisturbed.y.push_back(1e3 * w.tip[2]);
    }
    if (!undisturbed.x.empty()) plot.series.push_back(std::move(undisturbed));
    report->AddPlot(std::move(plot));
    for (std::size_t i : in) {
      const TrajectorySample& s = traj.samples[i];
      dt5 = std::max(dt5, std::abs(s.joint_angle_rad(0, 0) - s.joint_angle_rad(1, 0)));
      dt6 = std::max(dt6, std::abs(s.joint_angle_rad(0, 1) - s.joint_angle_rad(1, 1)));
      for (int k = 0; k < ns; ++k) {
        mean_diff[k] += 1e3 * (s.primer_length_m(0, k) - s.primer_length_m(1, k)) /
                        static_cast<double>(in.size());
      }
    }
    std::string diffs;
    for (int k = 0; k < ns; ++k) {
      diffs += (k > 0 ? ", " : "") + traj.site_names[k] + " " + FormatNumber(mean_diff[k], 3);
    }
    table.rows.push_back({std::to_string(c + 1), Num(t0) + " to " + Num(t1),
                          Num(RadiansToDegrees(dt5)), Num(RadiansToDegrees(dt6)),
                          Num(zmax[0] - zmin[0]), Num(zmax[1] - zmin[1]),
                          diffs.empty() ? "-" : diffs});
  }
  report->AddTable(std::move(table));
  {
    Plot plot = TimePlot("Left minus right joint angles, first cycles after the kick",
                         "angle difference (deg)");
    const double t_stop = std::min(cycles / f, t_end);
    std::vector<std::size_t> first;
    for (std::size_t i = 0; i < traj.samples.size() && traj.samples[i].time_s <= t_stop + 1e-12;
         ++i) {
      first.push_back(i);
    }
    for (int j = 0; j < 2; ++j) {
      plot.series.push_back(
          TimeSeries(traj, first, j == 0 ? "shoulder θ5, left - right" : "distal θ6, left - right",
                     [j](const TrajectorySample& s) {
                       return RadiansToDegrees(s.joint_angle_rad(0, j) - s.joint_angle_rad(1, j));
                     }));
    }
    report->AddPlot(std::move(plot));
  }
}

// A JSON number as text ("null" for a missing or null value).
std::string JsonNum(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_number()) return "null";
  return Num(j[key].get<double>());
}

// The error of one angle against the undisturbed run (and a target along time), sample by
// sample, and its mean over each whole gait cycle (the AngleTracking JSON's arrays).
// Samples after `until_s` (a tumble: the angles of a tumbling body would hide the rest) are
// left out.
void AddAngleErrorSeries(const Trajectory& run, const Trajectory& reference,
                         const std::string& name, double (*angle)(const TrajectorySample&),
                         const std::function<double(double)>& target,
                         const nlohmann::json& tracking, Plot* plot,
                         double until_s = std::numeric_limits<double>::infinity()) {
  const std::size_t n = std::min(run.samples.size(), reference.samples.size());
  const std::vector<std::size_t> idx = PlotIndices(n);
  Series s{name, {}, {}};
  for (std::size_t i : idx) {
    const double t = run.samples[i].time_s;
    if (t > until_s) break;
    s.x.push_back(t);
    s.y.push_back(angle(run.samples[i]) - angle(reference.samples[i]) - (target ? target(t) : 0.0));
  }
  plot->series.push_back(std::move(s));
  if (tracking.contains("cycle_end_s") && tracking["cycle_end_s"].is_array()) {
    Series m{name + ", mean over each gait cycle", {}, {}, SeriesStyle::kLinesPoints, 2.5};
    const auto& ends = tracking["cycle_end_s"];
    const auto& means = tracking["cycle_mean_error_deg"];
    for (std::size_t k = 0; k < ends.size() && k < means.size(); ++k) {
      if (ends[k].get<double>() > until_s) break;
      m.x.push_back(ends[k].get<double>());
      m.y.push_back(means[k].get<double>());
    }
    plot->series.push_back(std::move(m));
  }
}

double PitchOf(const TrajectorySample& s) { return s.pitch_deg; }
double RollOf(const TrajectorySample& s) { return s.roll_deg; }
double YawOf(const TrajectorySample& s) { return s.yaw_deg; }

// Issue 11, deliverable 7: pitch with and without the symmetric primer mode.
void AddPitchSection(const PlantModel& model, const Trajectory& traj,
                     const SimulationSummary& summary, const SimulationRunInfo& info,
                     HtmlReport* report) {
  if (!info.analysis.contains("pitch") || info.reference_run == nullptr) return;
  const nlohmann::json& pitch = info.analysis["pitch"];
  report->AddSection("Pitch and the primer modes");
  report->AddParagraph(
      "Whether the MPC holds pitch with the symmetric primer mode (both wings' primers moved "
      "together change the thrust below the centre of mass: pitch authority). The MPC's "
      "controls are every primer of both wings (--mpc-primer-modes all: the symmetric and the "
      "differential modes) or the left-minus-right mode only (differential: u_left = nominal + "
      "v, u_right = nominal - v, the symmetric mode held at nominal, as the seed's planar-primer "
      "roll control). Pitch error: the run's pitch minus the undisturbed run's (same start "
      "without the rate kick, nominal primers) at the same time, which the MPC's cost tracks in "
      "free flight; its mean over each gait cycle removes the inertial oscillation the two "
      "share. The limits are counted per MPC update (summary.json \"pitch\")."
      );
  const int ns = static_cast<int>(traj.site_names.size());
  {
    Plot plot = TimePlot("Pitch error against the undisturbed run", "pitch - reference (deg)");
    const double inf = std::numeric_limits<double>::infinity();
    std::string cut;
    const double main_until = summary.tumbled ? summary.tumble_time_s : inf;
    if (summary.tumbled) cut += "modes " + info.primer_modes + " tumbled at " + Num(main_until) + " s";
    AddAngleErrorSeries(traj, *info.reference_run, "modes " + info.primer_modes, PitchOf, {},
                        pitch.value("run", nlohmann::json::object()).value("pitch", nlohmann::json::object()),
                        &plot, main_until);
    if (info.primer_mode_companion != nullptr && pitch.contains("companion")) {
      const nlohmann::json& c = pitch["companion"];
      const double until = c.contains("tumble_time_s") && c["tumble_time_s"].is_number()
                               ? c["tumble_time_s"].get<double>()
                               : inf;
      if (until < inf) {
        cut += std::string(cut.empty() ? "" : "; ") + "modes " + info.companion_primer_modes +
               " tumbled at " + Num(until) + " s";
      }
      AddAngleErrorSeries(*info.primer_mode_companion, *info.reference_run,
                          "modes " + info.companion_primer_modes, PitchOf, {},
                          c.value("pitch", nlohmann::json::object()), &plot, until);
    }
    report->AddPlot(std::move(plot));
    if (!cut.empty()) {
      report->AddNote("The pitch error is drawn up to the tumble (" + cut +
                      "); summary.json has the whole run.");
    }
  }
  if (ns > 0) {
    const VectorX nominal = model.NominalCommands();
    Plot plot = TimePlot("Symmetric primer mode", "(left + right)/2 - nominal (mm)");
    auto add = [&](const Trajectory& t, const std::string& label) {
      const std::vector<std::size_t> idx = PlotIndices(t.samples.size());
      for (int k = 0; k < ns; ++k) {
        plot.series.push_back(TimeSeries(t, idx, t.site_names[k] + " (" + label + ")",
                                         [k, ns, &nominal](const TrajectorySample& s) {
                                           return 1e3 * (0.5 * (s.primer_length_m(0, k) +
                                                                s.primer_length_m(1, k)) -
                                                         0.5 * (nominal[k] + nominal[ns + k]));
                                         }));
      }
    };
    add(traj, "modes " + info.primer_modes);
    if (info.primer_mode_companion != nullptr) {
      add(*info.primer_mode_companion, "modes " + info.companion_primer_modes);
    }
    report->AddPlot(std::move(plot));
  }
  Table t;
  t.caption = "Pitch over the run and the primers' limits (summary.json pitch.run, pitch.companion)";
  t.header = {"primer modes", "usable", "max |pitch error| (deg)", "RMS (deg)",
              "max |cycle-mean error| (deg)", "last cycle mean (deg)",
              "updates with a command at a stroke end", "updates at the MPC's rate bound",
              "max |symmetric| per site (mm)", "max |differential| per site (mm)"};
  for (const char* which : {"run", "companion"}) {
    if (!pitch.contains(which)) continue;
    const nlohmann::json& r = pitch[which];
    const nlohmann::json& p = r["pitch"];
    const nlohmann::json& l = r["limits"];
    std::string sym, diff;
    for (const auto& [site, v] : l["modes"].items()) {
      sym += (sym.empty() ? "" : ", ") + site + " " + Num(v["max_symmetric_mm"].get<double>());
      diff += (diff.empty() ? "" : ", ") + site + " " + Num(v["max_differential_mm"].get<double>());
    }
    t.rows.push_back({r["primer_modes"].get<std::string>(),
                      r.contains("usable") ? (r["usable"].get<bool>() ? "true" : "false: " +
                                                  r["tumble_reason"].get<std::string>())
                                           : "true",
                      JsonNum(p, "max_abs_error_deg"), JsonNum(p, "rms_error_deg"),
                      JsonNum(p, "max_abs_cycle_mean_error_deg"),
                      JsonNum(p, "final_cycle_mean_error_deg"),
                      Num(100.0 * l["any_at_stroke_fraction"].get<double>()) + " %",
                      Num(100.0 * l["any_at_rate_bound_fraction"].get<double>()) + " % (bound " +
                          Num(l["rate_bound_mmps"].get<double>()) + " mm/s)",
                      sym, diff});
  }
  report->AddTable(std::move(t));
  if (pitch.contains("authority")) {
    const nlohmann::json& a = pitch["authority"];
    Table at;
    at.caption = "Primer authority at the reference condition (" +
                 a["reference"].get<std::string>() + ", " + JsonNum(a, "speed_mps") + " m/s, pitch " +
                 JsonNum(a, "pitch_deg") + "°): " + a["definition"].get<std::string>();
    at.header = {"site", "pitch moment per mm symmetric (N·m/mm)",
                 "roll moment per mm left-right (N·m/mm)", "symmetric stroke about nominal (mm)",
                 "pitch moment at the symmetric stroke ends (N·m)",
                 "differential stroke with the symmetric mode at nominal (±mm)"};
    for (const auto& [site, v] : a["sites"].items()) {
      at.rows.push_back(
          {site, JsonNum(v, "pitch_moment_nm_per_mm_symmetric"),
           JsonNum(v, "roll_moment_nm_per_mm_difference"),
           Num(v["symmetric_stroke_mm"][0].get<double>()) + " … " +
               Num(v["symmetric_stroke_mm"][1].get<double>()),
           Num(v["pitch_moment_at_symmetric_stroke_nm"][0].get<double>()) + " … " +
               Num(v["pitch_moment_at_symmetric_stroke_nm"][1].get<double>()),
           JsonNum(v, "differential_stroke_mm")});
    }
    report->AddTable(std::move(at));
  }
}

// Issue 11, deliverable 8: the bank against its target.
void AddBankSection(const Trajectory& traj, const SimulationSummary& summary,
                    const SimulationRunInfo& info, HtmlReport* report) {
  if (!info.analysis.contains("bank") || info.reference_run == nullptr ||
      info.mpc_reference_run == nullptr) {
    return;
  }
  const nlohmann::json& b = info.analysis["bank"];
  report->AddSection("Bank tracking");
  report->AddParagraph(
      "The commanded bank (--roll-target " + JsonNum(b, "roll_target_deg") +
      "°) reaches the MPC's cost as a reference along time (control/bank_reference.h): the "
      "orbit the MPC tracks (the undisturbed run in free flight, the start attitude on a "
      "stand) rotated about its mean nose axis by the shaped command, the critically damped "
      "response target·(1 - (1 + t/T) e^(-t/T)) with T = " +
      JsonNum(b, "time_constant_s") +
      " s (--roll-target-time-constant; 0: a step; within 2 % of the target from t = " +
      JsonNum(b, "reference_within_2_percent_s") +
      " s), its rate in the rate reference, and turning about the vertical at " +
      JsonNum(b, "turn_rate_degps") +
      " °/s at the full bank (--roll-target-turn coordinated: the rate at which the banked "
      "aerodynamic force bends the orbit's flight path; 0: the heading held, which in free "
      "flight makes the bank a sideslip). Bank: the run's roll minus the undisturbed run's; "
      "the reference's likewise (its Euler roll differs from the bank about the nose axis "
      "within each cycle, as the orbit pitches by ±16°).");
  {
    Plot plot = TimePlot("Bank against the target", "bank (deg)");
    const std::size_t n = std::min({traj.samples.size(), info.reference_run->samples.size(),
                                    info.mpc_reference_run->samples.size()});
    const std::vector<std::size_t> idx = PlotIndices(n);
    Series bank{"bank (roll - undisturbed roll)", {}, {}};
    Series ref{"the MPC's reference", {}, {}, SeriesStyle::kLines, 2.5};
    Series target{"target", {}, {}};
    for (std::size_t i : idx) {
      const double t = traj.samples[i].time_s;
      if (summary.tumbled && t > summary.tumble_time_s) break;
      const double orbit = info.reference_run->samples[i].roll_deg;
      bank.x.push_back(t);
      bank.y.push_back(traj.samples[i].roll_deg - orbit);
      ref.x.push_back(t);
      ref.y.push_back(info.mpc_reference_run->samples[i].roll_deg - orbit);
      target.x.push_back(t);
      target.y.push_back(b["roll_target_deg"].get<double>());
    }
    plot.series = {std::move(bank), std::move(ref), std::move(target)};
    report->AddPlot(std::move(plot));
  }
  {
    Plot plot = TimePlot("Attitude against the MPC's reference", "run - reference (deg)");
    const double until =
        summary.tumbled ? summary.tumble_time_s : std::numeric_limits<double>::infinity();
    AddAngleErrorSeries(traj, *info.mpc_reference_run, "roll", RollOf, {},
                        b["roll_against_reference"], &plot, until);
    AddAngleErrorSeries(traj, *info.mpc_reference_run, "pitch", PitchOf, {},
                        b["pitch_against_reference"], &plot, until);
    AddAngleErrorSeries(traj, *info.mpc_reference_run, "yaw", YawOf, {},
                        b["yaw_against_reference"], &plot, until);
    report->AddPlot(std::move(plot));
    if (summary.tumbled) {
      report->AddNote("The robot tumbled at t = " + Num(summary.tumble_time_s) +
                      " s: the bank plots stop there; summary.json has the whole run.");
    }
  }
  Table t;
  t.caption = "Attitude against the reference and the bank against the target (summary.json "
              "bank; attitude error angle max " +
              JsonNum(b["attitude_error_angle"], "max_deg") + "°, RMS " +
              JsonNum(b["attitude_error_angle"], "rms_deg") + "°, max over the last second " +
              JsonNum(b["attitude_error_angle"], "max_last_second_deg") + "°)";
  t.header = {"angle", "max |error| (deg)", "RMS (deg)", "max |error|, last second (deg)",
              "max |cycle-mean error| (deg)", "last cycle mean (deg)"};
  for (const auto& [key, label] :
       {std::pair<const char*, const char*>{"roll_against_reference", "roll - reference"},
        {"pitch_against_reference", "pitch - reference"},
        {"yaw_against_reference", "yaw - reference"},
        {"bank_against_target", "bank - target"}}) {
    const nlohmann::json& r = b[key];
    t.rows.push_back({label, JsonNum(r, "max_abs_error_deg"), JsonNum(r, "rms_error_deg"),
                      JsonNum(r, "max_abs_error_last_second_deg"),
                      JsonNum(r, "max_abs_cycle_mean_error_deg"),
                      JsonNum(r, "final_cycle_mean_error_deg")});
  }
  report->AddTable(std::move(t));
}

}  // namespace

HtmlReport SimulationReport(const PlantModel& model, const Trajectory& trajectory,
                            const SimulationSummary& summary, const SimulationRunInfo& info) {
  const plant::PlantParameters& par = model.parameters();
  HtmlReport report("primer simulate: " + par.name);
  report.AddMetadata("plant", par.name + " (" + info.plant_source + ")");
  if (!par.description.empty()) report.AddMetadata("plant description", par.description);
  report.AddMetadata("controller", info.controller);
  std::string settings;
  for (const std::string& p : info.primer_settings) settings += (settings.empty() ? "" : ", ") + p;
  report.AddMetadata("fixed primer settings", settings.empty() ? "none (nominal)" : settings);
  report.AddMetadata("status", std::string(ToString(summary.termination)) +
                                   (summary.IsUsable() ? " (usable)" : " (not usable)"));
  report.AddMetadata("simulated", Num(summary.duration_s) + " s of " +
                                      Num(summary.duration_requested_s) + " s requested, " +
                                      std::to_string(summary.steps) + " RK4 steps of " +
                                      Num(summary.time_step_s) + " s");
  report.AddMetadata("flapping frequency", Num(par.flapping_frequency_hz) + " Hz");
  report.AddMetadata("test stand", info.stand);
  report.AddMetadata(
      "wall time", Num(summary.wall_time_s) + " s" +
                       (summary.wall_time_s > 0 && summary.duration_s > 0
                            ? " (" + Num(summary.duration_s / summary.wall_time_s) + "× real time)"
                            : ""));
  report.AddMetadata("recorded samples",
                     std::to_string(trajectory.samples.size()) + " (trajectory.csv)");

  report.AddSection("Result");
  if (summary.tumbled) {
    report.AddNote("The run is not usable: the robot tumbled at t = " +
                   Num(summary.tumble_time_s) + " s: " + summary.tumble_reason +
                   ". The flight diverges from this start with the run's controller (" +
                   (info.controller == "none" ? std::string("open loop") : info.controller) +
                   "), so what follows that instant is a tumbling body, not "
                   "flight. The plots show the whole run.");
  } else if (!summary.IsUsable()) {
    report.AddNote("The run is not usable: " + std::string(ToString(summary.termination)) +
                   (summary.message.empty() ? "" : " (" + summary.message + ")") +
                   ". The plots show the trajectory recorded up to that point.");
  }
  if (!info.trim_lines.empty()) {
    report.AddSection("Trimmed start");
    report.AddParagraph(
        "The run started from a trimmed periodic orbit; its Floquet multipliers say how a "
        "perturbation grows per flapping cycle (|mu| > 1: an unstable mode).");
    std::string lines;
    for (const std::string& l : info.trim_lines) lines += l + "\n";
    report.AddPreformatted(lines);
  }
  report.AddParagraph(
      "The full plant: a floating body with two armwings whose shoulder and elbow angles are "
      "slaved to each wing's linkage and primer lengths, a regulated crank, primer actuators, "
      "gravity, joint and body damping (as the plant file sets them; 0 by default) and "
      "blade-element aerodynamics with the unsteady Wagner/lifting-line lift, integrated by "
      "fixed-step RK4. Frames: world W has x forward "
      "(the initial flight direction), y left, z up; the body frame B has its origin at the "
      "body's centre of mass, x forward, y left, z up.");
  AddSummaryTable(summary, model, &report);
  AddClosedLoop(trajectory, info, &report);
  AddComparison(info, &report);
  AddRobustness(info, &report);
  AddRecoveryFigures(model, trajectory, info, &report);
  AddPitchSection(model, trajectory, summary, info, &report);
  AddBankSection(trajectory, summary, info, &report);

  if (trajectory.samples.empty()) {
    report.AddNote("No trajectory sample was recorded: there is nothing to plot.");
  } else {
    AddTimePlots(model, trajectory, &report);
    AddCyclePlots(model, trajectory, &report);
  }

  report.AddSection("Settings in effect");
  report.AddPreformatted(info.settings.dump(2));
  return report;
}

}  // namespace primer::report
