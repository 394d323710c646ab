#include "aero/planform.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "common/error.h"
#include "common/units.h"

namespace primer::aero {
namespace {

std::vector<double> Millimetres(std::initializer_list<double> mm) {
  std::vector<double> m;
  m.reserve(mm.size());
  for (double v : mm) m.push_back(MillimetresToMetres(v));
  return m;
}

// Writes the message into `why` (if given) and returns false, so that checks read as
// `if (bad) return Fail(why, ...)`.
template <typename... Parts>
bool Fail(std::string* why, Parts&&... parts) {
  if (why != nullptr) *why = ::primer::internal::Concatenate(std::forward<Parts>(parts)...);
  return false;
}

}  // namespace

std::string_view ToString(Segment segment) {
  switch (segment) {
    case Segment::kProximal:
      return "proximal";
    case Segment::kDistal:
      return "distal";
  }
  PRIMER_DEMAND(false);
  return {};
}

Segment SegmentFromString(std::string_view text) {
  if (text == "proximal") return Segment::kProximal;
  if (text == "distal") return Segment::kDistal;
  PRIMER_THROW("segment '", text, "' is not one of: proximal, distal");
}

MembranePlanform AerobatProximalMembrane() {
  MembranePlanform m;
  m.station_y_m = Millimetres({0.0, 50.0});
  m.leading_edge_x_m = Millimetres({63.5, 76.5});
  m.trailing_edge_x_m = Millimetres({-95.6, -111.0});
  m.num_strips = 2;
  return m;
}

MembranePlanform AerobatDistalMembrane() {
  MembranePlanform m;
  m.station_y_m = Millimetres({0.0, 8.5, 84.0, 132.0});
  m.leading_edge_x_m = Millimetres({76.5, 80.7, 118.0, 101.0});
  m.trailing_edge_x_m = Millimetres({-111.0, -115.0, 17.05, 101.0});
  m.num_strips = 6;
  return m;
}

bool MembranePlanform::IsValid(std::string* why, std::string_view name) const {
  const std::size_t n = station_y_m.size();
  if (n < 2) return Fail(why, name, ".station_y_m has ", n, " entries, must have >= 2");
  if (leading_edge_x_m.size() != n) {
    return Fail(why, name, ".leading_edge_x_m has ", leading_edge_x_m.size(),
                " entries, must have ", n, " (one per station_y_m)");
  }
  if (trailing_edge_x_m.size() != n) {
    return Fail(why, name, ".trailing_edge_x_m has ", trailing_edge_x_m.size(),
                " entries, must have ", n, " (one per station_y_m)");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(station_y_m[i])) {
      return Fail(why, name, ".station_y_m[", i, "] = ", station_y_m[i], ", must be finite");
    }
    if (!std::isfinite(leading_edge_x_m[i])) {
      return Fail(why, name, ".leading_edge_x_m[", i, "] = ", leading_edge_x_m[i],
                  ", must be finite");
    }
    if (!std::isfinite(trailing_edge_x_m[i])) {
      return Fail(why, name, ".trailing_edge_x_m[", i, "] = ", trailing_edge_x_m[i],
                  ", must be finite");
    }
  }
  if (station_y_m[0] != 0.0) {
    return Fail(why, name, ".station_y_m[0] = ", station_y_m[0],
                ", must be 0 (stations start at the segment root)");
  }
  for (std::size_t i = 1; i < n; ++i) {
    if (!(station_y_m[i] > station_y_m[i - 1])) {
      return Fail(why, name, ".station_y_m[", i, "] = ", station_y_m[i],
                  ", must be > station_y_m[", i - 1, "] = ", station_y_m[i - 1]);
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (trailing_edge_x_m[i] > leading_edge_x_m[i]) {
      return Fail(why, name, ".trailing_edge_x_m[", i, "] = ", trailing_edge_x_m[i],
                  ", must be <= leading_edge_x_m[", i, "] = ", leading_edge_x_m[i],
                  " (chord >= 0)");
    }
  }
  if (num_strips < 1) return Fail(why, name, ".num_strips = ", num_strips, ", must be >= 1");
  // Every strip must carry a chord at its mid-span, or its force and lifting-line station
  // would be degenerate.
  const double width = span_m() / num_strips;
  for (int k = 0; k < num_strips; ++k) {
    double le = 0.0, chord = 0.0;
    MembraneSection(*this, (k + 0.5) * width, &le, &chord);
    if (!(chord > 0.0)) {
      return Fail(why, name, ": chord at the mid-span of strip ", k, " (y = ", (k + 0.5) * width,
                  " m) = ", chord, ", must be > 0");
    }
  }
  return true;
}

double WingPlanform::full_span_m() const {
  return 2.0 * (body_radius_m + proximal.span_m() + distal.span_m());
}

bool WingPlanform::IsValid(std::string* why) const {
  std::string inner;
  if (!proximal.IsValid(&inner, "proximal")) return Fail(why, "WingPlanform: ", inner);
  if (!distal.IsValid(&inner, "distal")) return Fail(why, "WingPlanform: ", inner);
  if (!(std::isfinite(body_radius_m) && body_radius_m >= 0.0)) {
    return Fail(why, "WingPlanform: body_radius_m = ", body_radius_m,
                ", must be finite and >= 0");
  }
  return true;
}

void MembraneSection(const MembranePlanform& membrane, double y_m, double* leading_edge_x_m,
                     double* chord_m) {
  const auto& y = membrane.station_y_m;
  // Segment i spans [y[i], y[i+1]]; clamp so that y = span uses the last segment.
  std::size_t i = std::upper_bound(y.begin(), y.end(), y_m) - y.begin();
  i = std::clamp<std::size_t>(i, 1, y.size() - 1) - 1;
  const double t = (y_m - y[i]) / (y[i + 1] - y[i]);
  const double le = membrane.leading_edge_x_m[i] +
                    t * (membrane.leading_edge_x_m[i + 1] - membrane.leading_edge_x_m[i]);
  const double te = membrane.trailing_edge_x_m[i] +
                    t * (membrane.trailing_edge_x_m[i + 1] - membrane.trailing_edge_x_m[i]);
  *leading_edge_x_m = le;
  *chord_m = le - te;
}

double MembraneArea(const MembranePlanform& membrane, double y0_m, double y1_m) {
  // The chord is linear between stations, so the trapezoid rule over [y0, y1] split at every
  // station inside it is exact.
  const auto& y = membrane.station_y_m;
  double area = 0.0;
  double y_prev = y0_m;
  double le = 0.0, c_prev = 0.0;
  MembraneSection(membrane, y0_m, &le, &c_prev);
  auto add_to = [&](double y_next) {
    double c_next = 0.0;
    MembraneSection(membrane, y_next, &le, &c_next);
    area += 0.5 * (c_prev + c_next) * (y_next - y_prev);
    y_prev = y_next;
    c_prev = c_next;
  };
  for (double station : y) {
    if (station > y0_m && station < y1_m) add_to(station);
  }
  add_to(y1_m);
  return area;
}

std::vector<Strip> MakeStrips(const WingPlanform& planform) {
  std::string why;
  PRIMER_THROW_UNLESS(planform.IsValid(&why), why);
  std::vector<Strip> strips;
  strips.reserve(planform.proximal.num_strips + planform.distal.num_strips);
  for (const Segment segment : {Segment::kProximal, Segment::kDistal}) {
    const MembranePlanform& m =
        segment == Segment::kProximal ? planform.proximal : planform.distal;
    const double root = segment == Segment::kProximal
                            ? planform.body_radius_m
                            : planform.body_radius_m + planform.proximal.span_m();
    const double width = m.span_m() / m.num_strips;
    for (int k = 0; k < m.num_strips; ++k) {
      Strip s;
      s.segment = segment;
      s.index_in_membrane = k;
      s.width_m = width;
      s.mid_span_y_m = (k + 0.5) * width;
      double le = 0.0;
      MembraneSection(m, s.mid_span_y_m, &le, &s.chord_m);
      s.p_SQ_S = Vector3d(le - 0.25 * s.chord_m, s.mid_span_y_m, 0.0);
      s.area_m2 = MembraneArea(m, k * width, (k + 1) * width);
      s.span_station_m = root + s.mid_span_y_m;
      strips.push_back(s);
    }
  }
  return strips;
}

}  // namespace primer::aero
