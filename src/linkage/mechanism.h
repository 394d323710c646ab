#pragma once

/// @file
/// A planar one-degree-of-freedom mechanism as data: named parameters, ground points, links
/// with named local points, revolute joints and the input crank. This is what a mechanism
/// file describes (see mechanism_io.h for the file format); `Linkage` (linkage.h) compiles it
/// into a solver.
///
/// Frames: everything lives in the mechanism plane. A link's frame has its origin at the
/// link's local (0, 0) and its x axis at the link angle, measured from the plane's +x axis,
/// counter-clockwise positive. Values are SI inside (m, rad); files use mm and degrees.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/eigen_types.h"
#include "common/error.h"
#include "linkage/expression.h"

namespace primer::linkage {

/// A named scalar of the geometry: a length (m) or an angle (rad). Any parameter can be a
/// primer site or a design variable.
struct Parameter {
  std::string name;
  Dimension dimension = Dimension::kLength;  ///< kLength or kAngle.
  double value = 0.0;                        ///< SI: m or rad.
  /// The primer's stroke range, SI, if a primer is fitted to this parameter (min < max).
  std::optional<double> primer_min;
  std::optional<double> primer_max;
  std::string description;
  SourceLocation where;  ///< Where it was defined in its file.

  /// "mm" for lengths, "deg" for angles: the unit used in files and on the command line.
  std::string_view file_unit() const;
  /// SI value -> file unit (m -> mm, rad -> deg), and back.
  double ToFileUnit(double si) const;
  double FromFileUnit(double file_value) const;
  bool has_primer() const { return primer_min.has_value(); }
};

/// A named point: coordinates as expressions over the parameters (lengths). For a ground
/// point they are plane coordinates; for a link point, coordinates in the link frame.
struct PointDefinition {
  std::string name;
  Expression x;
  Expression y;
  SourceLocation where;
};

/// A rigid moving link.
struct LinkDefinition {
  std::string name;        ///< e.g. "humerus".
  std::string angle_name;  ///< name of its angle in outputs, e.g. "shoulder" (CSV: shoulder_deg).
  std::vector<PointDefinition> points;
  /// Approximate link angle (rad) at the reference crank angle: picks the assembly branch of
  /// the dyad the link belongs to, and seeds Newton for links outside dyads.
  std::optional<double> initial_angle;
  SourceLocation where;
};

/// Body index 0 is the ground; body i + 1 is links[i].
struct PointReference {
  int body = -1;
  int point = -1;
};

/// A revolute joint pinning two points of two different bodies together.
struct JointDefinition {
  PointReference a;
  PointReference b;
  SourceLocation where;
};

/// An output angle that is the difference of two link angles: angle(plus) - angle(minus),
/// e.g. elbow flexion = distal - shoulder.
struct RelativeAngle {
  std::string name;
  int plus_link = -1;   ///< index into links
  int minus_link = -1;  ///< index into links
  SourceLocation where;
};

/// The whole mechanism description (plain data, validated by the loader and by Linkage).
struct Mechanism {
  std::string name;
  std::string description;
  std::string file;  ///< The file it came from ("" if built in code), for messages.
  std::vector<Parameter> parameters;
  std::vector<PointDefinition> ground;
  std::vector<LinkDefinition> links;
  std::vector<JointDefinition> joints;
  std::vector<RelativeAngle> relative_angles;
  int input_link = -1;  ///< Index into links of the crank; its angle is the input.
  /// Crank angle (rad) at which the initial angles are given and assembly modes are chosen.
  double reference_crank_angle = -kHalfPi;

  static constexpr double kHalfPi = 1.57079632679489661923;

  /// Index of a parameter by name, or -1.
  int ParameterIndex(std::string_view name) const;
  /// Index of a link by its name or its angle name, or -1.
  int LinkIndex(std::string_view name) const;
  /// All parameter values, SI, in definition order.
  VectorX ParameterValues() const;
  /// A lookup for Expression::Parse over these parameters.
  ParameterLookup Lookup() const;
  /// "ground.P1" or "humerus.elbow".
  std::string PointName(const PointReference& ref) const;
  /// The name of body b (0 = "ground").
  std::string BodyName(int body) const;
};

}  // namespace primer::linkage
