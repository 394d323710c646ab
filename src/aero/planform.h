#pragma once

/// @file
/// Wing planform of the Aerobat armwing and its blade-element strips
/// (reference/aerobat-model.md §4).
///
/// Frames. Each wing segment (humerus + proximal membrane, radius/handwing + distal membrane)
/// has its own segment frame S: x chordwise (positive toward the leading edge, i.e. the
/// direction of forward flight), y spanwise from the segment root outward, z = x × y (the
/// membrane normal). The planform lies in the plane z = 0. The body frame has its x offset by
/// `offset_x` (plant data, not here). The right wing uses the same segment-frame numbers; the
/// plant mirrors the segment frames.
///
/// Strips. Each membrane is cut into `num_strips` strips of equal spanwise width. A strip's
/// chord and quarter-chord point are evaluated at the strip's mid-span; its area is the exact
/// integral of the (piecewise linear) chord over the strip's width, so that the strip areas of
/// a membrane sum to the membrane area exactly.

#include <string>
#include <string_view>
#include <vector>

#include "common/eigen_types.h"

namespace primer::aero {

/// Which wing segment a membrane (and its strips) belongs to.
enum class Segment {
  kProximal,  ///< humerus (link 3) with the proximal membrane
  kDistal,    ///< radius / handwing (link 7) with the distal membrane
};

/// "proximal" or "distal".
std::string_view ToString(Segment segment);

/// Inverse of ToString. @throws primer::Error naming the text and the valid values.
Segment SegmentFromString(std::string_view text);

/// One membrane: leading- and trailing-edge polylines over spanwise stations, in the segment
/// frame. The chord c(y) = leading_edge_x(y) - trailing_edge_x(y) is linear between stations.
struct MembranePlanform {
  /// Spanwise stations y (m) from the segment root: size >= 2, first = 0, strictly
  /// increasing; the last one is the membrane span.
  std::vector<double> station_y_m;
  /// Leading-edge chordwise coordinate x (m) at each station; same size as station_y_m.
  std::vector<double> leading_edge_x_m;
  /// Trailing-edge chordwise coordinate x (m) at each station; same size as station_y_m;
  /// must not exceed the leading edge at any station (chord >= 0).
  std::vector<double> trailing_edge_x_m;
  /// Number of equal-width strips, >= 1. More strips resolve the spanwise loading better but
  /// each costs one lifting-line station (the Aerobat model has 16 over both wings).
  int num_strips = 1;

  /// The span (m): the last station. Precondition: station_y_m not empty.
  double span_m() const { return station_y_m.back(); }

  /// True if the membrane is usable; otherwise false and, if `why` is not null, a message
  /// naming the field (prefixed by `name`), its value and the rule broken.
  bool IsValid(std::string* why, std::string_view name = "membrane") const;
};

/// The Aerobat proximal membrane of §4: span 50 mm, leading edge x from 63.5 to 76.5 mm,
/// trailing edge x from -95.6 to -111 mm, linear in span; 2 strips.
MembranePlanform AerobatProximalMembrane();

/// The Aerobat distal membrane of §4: span 132 mm, leading edge x = (76.5, 80.7, 118, 101) mm
/// and trailing edge x = (-111, -115, 17.05, 101) mm at y = (0, 8.5, 84, 132) mm; 6 strips.
MembranePlanform AerobatDistalMembrane();

/// One wing: proximal and distal membranes plus the body radius (which, with the two spans,
/// sets the full span used by the lifting line). Defaults are the Aerobat numbers of §4; the
/// plant file loader overwrites them.
struct WingPlanform {
  /// The membrane on the humerus segment.
  MembranePlanform proximal = AerobatProximalMembrane();
  /// The membrane on the radius/handwing segment.
  MembranePlanform distal = AerobatDistalMembrane();
  /// Body radius (m), >= 0: the spanwise gap between the symmetry plane and each wing root.
  double body_radius_m = 0.025;

  /// Full tip-to-tip span (m) for lifting-line purposes: 2 (body radius + proximal span +
  /// distal span) = 414 mm for the Aerobat. Precondition: IsValid().
  double full_span_m() const;

  /// True if both membranes and the body radius are usable; otherwise false and, if `why` is
  /// not null, a message such as "WingPlanform: distal.num_strips = 0, must be >= 1".
  bool IsValid(std::string* why) const;
};

/// One blade-element strip of one wing, in its segment frame.
struct Strip {
  /// The segment (and so the segment frame) the strip belongs to.
  Segment segment = Segment::kProximal;
  /// Index of the strip within its membrane, 0 at the root.
  int index_in_membrane = 0;
  /// Mid-span coordinate y (m) from the segment root.
  double mid_span_y_m = 0.0;
  /// Spanwise width (m) of the strip.
  double width_m = 0.0;
  /// Chord (m) at mid-span.
  double chord_m = 0.0;
  /// Quarter-chord point at mid-span in the segment frame (m): (leading_edge_x - chord/4,
  /// mid_span_y, 0). Aerodynamic forces are applied here.
  Vector3d p_SQ_S = Vector3d::Zero();
  /// Membrane area (m²) of the strip: the integral of the chord over its width.
  double area_m2 = 0.0;
  /// Distance (m) of the strip mid-span from the symmetry plane of the robot when the wing is
  /// spread flat: body radius (+ proximal span for distal strips) + mid_span_y.
  double span_station_m = 0.0;
};

/// Area (m²) of a membrane between spanwise coordinates y0 <= y1 (m), by exact integration of
/// its piecewise linear chord. Precondition: membrane.IsValid(), 0 <= y0 <= y1 <= span.
double MembraneArea(const MembranePlanform& membrane, double y0_m, double y1_m);

/// Leading-edge x and chord (m) of a membrane at spanwise coordinate y (m) in [0, span], by
/// linear interpolation between stations. Precondition: membrane.IsValid().
void MembraneSection(const MembranePlanform& membrane, double y_m, double* leading_edge_x_m,
                     double* chord_m);

/// The strips of one wing: the proximal strips from root to tip, then the distal ones
/// (2 + 6 = 8 for the Aerobat).
/// @throws primer::Error with the IsValid message if the planform is invalid.
std::vector<Strip> MakeStrips(const WingPlanform& planform);

}  // namespace primer::aero
