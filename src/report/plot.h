#pragma once

/// @file
/// Plots as data, drawn by gnuplot into SVG.
///
/// A `Plot` describes what to draw (title, axis labels with units, named x/y series, an
/// optional heat map); `RenderSvg` writes the data and a generated gnuplot script into a
/// private temporary directory, runs `gnuplot -d <script>` directly (no shell: nothing in
/// the description is ever interpolated into a command line), waits at most
/// `PlotOptions::timeout_s`, and returns the SVG text. Every outcome other than a drawn plot
/// (gnuplot not found, gnuplot failing, a timeout, nothing finite to draw) comes back as a
/// `PlotStatus` with the reason in words; only an inconsistent description throws.

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/eigen_types.h"
#include "common/fields.h"

namespace primer::report {

/// How one series is drawn.
enum class SeriesStyle {
  kLines,        ///< a polyline through the points in order (NaN breaks the line)
  kPoints,       ///< one marker per point
  kLinesPoints,  ///< both
};

/// "lines", "points", "linespoints".
std::string_view ToString(SeriesStyle style);

/// Inverse of ToString. @throws primer::Error naming the text and the valid values.
SeriesStyle SeriesStyleFromString(std::string_view text);

/// One named curve: points (x[i], y[i]) in the units of the plot's axis labels. Non-finite
/// values are allowed; gnuplot leaves such points out (and breaks lines there).
struct Series {
  std::string name;       ///< legend text; may be empty (no legend entry)
  std::vector<double> x;  ///< size n
  std::vector<double> y;  ///< size n
  SeriesStyle style = SeriesStyle::kLines;
  double line_width = 1.5;  ///< in gnuplot line-width units (about 1 px); > 0
};

/// A colour map over a regular grid, e.g. sensitivity over primer site × crank phase.
/// `values(i, j)` is the value at (x[j], y[i]): one row per y, one column per x.
struct HeatMap {
  std::vector<double> x;    ///< cell centres along x, size nx >= 1, strictly increasing
  std::vector<double> y;    ///< cell centres along y, size ny >= 1, strictly increasing
  MatrixX values;           ///< ny × nx
  std::string value_label;  ///< colour-bar label, with its unit, e.g. "|J| (rad/mm)"
  /// Optional names shown instead of numbers on the y axis, one per y (e.g. site names);
  /// empty or size ny.
  std::vector<std::string> y_tick_labels;
};

/// A complete plot description. Labels name the quantity and its unit: "time (s)".
struct Plot {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<Series> series;  ///< drawn in order, on top of the heat map if any
  /// Same length per unit on both axes (gnuplot `set size ratio -1`), e.g. a front view of
  /// the wings in metres.
  bool equal_axes = false;
  std::optional<HeatMap> heat_map;
  std::optional<std::pair<double, double>> x_range;  ///< fixed [min, max]; else automatic
  std::optional<std::pair<double, double>> y_range;  ///< fixed [min, max]; else automatic
  int width_px = 720;                                ///< SVG width, 100..4000
  int height_px = 420;                               ///< SVG height, 100..4000

  /// True if the description is consistent (matching sizes, valid style values, ranges with
  /// min < max). Otherwise false, with the field, its value and the rule in `*why`.
  bool IsValid(std::string* why) const;
};

/// How gnuplot is found and run.
struct PlotOptions {
  /// The gnuplot program: a bare name is looked up on PATH (at the time of the call); a name
  /// containing '/' is used as given. Tests point it at a missing or failing program.
  std::string gnuplot = "gnuplot";
  /// Wall-clock limit for one gnuplot run, seconds, > 0. gnuplot (and anything it started)
  /// is killed when it is reached. Large plots take well under a second.
  double timeout_s = 30.0;
  /// Where gnuplot's private working directories are made: empty for the system's temporary
  /// directory. Commands point it into their run directory's staging area (common/output.h),
  /// so that a run killed while plotting leaves nothing in /tmp.
  std::string work_directory;

  /// True if the options are usable; otherwise false with the reason in `*why`.
  bool IsValid(std::string* why) const;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("gnuplot", &gnuplot).Doc("the gnuplot program (PATH lookup for a bare name)"));
    a->Visit(Field("timeout_s", &timeout_s).Positive().Unit("s").Doc("limit for one gnuplot run"));
    a->Visit(Field("work_directory", &work_directory)
                 .Doc("where gnuplot's scratch directories are made; empty: the system's"));
  }
};

/// The outcome of drawing one plot.
enum class PlotStatus {
  kNotRun,          ///< nothing attempted yet (sentinel)
  kDrawn,           ///< `svg` holds the plot
  kNoData,          ///< no series or heat map holds a single finite point
  kGnuplotMissing,  ///< the gnuplot program was not found or is not executable
  kGnuplotFailed,   ///< gnuplot could not be started, exited with an error or wrote no SVG
  kTimedOut,        ///< gnuplot did not finish within the timeout and was killed
};

/// "not_run", "drawn", "no_data", "gnuplot_missing", "gnuplot_failed", "timed_out".
std::string_view ToString(PlotStatus status);

/// A drawn plot, or why there is none.
struct RenderedPlot {
  PlotStatus status = PlotStatus::kNotRun;
  /// The SVG document as gnuplot wrote it (starting at its XML declaration); empty unless
  /// status is kDrawn.
  std::string svg;
  /// Why there is no plot, in words ("gnuplot not found on PATH (...)"); empty when drawn.
  std::string reason;
  /// What gnuplot wrote to stderr (warnings even when drawn), truncated to a few kB.
  std::string gnuplot_messages;
  std::string gnuplot_used;  ///< the program actually run (resolved path), if found
  double wall_time_s = -1;   ///< time spent, seconds; -1 if not run

  /// True if status is kDrawn.
  bool IsUsable() const { return status == PlotStatus::kDrawn; }
  /// One line: "drawn in 0.05 s" or "gnuplot_missing: gnuplot not found on PATH (...)".
  std::string BriefReport() const;
};

/// Draws `plot` with gnuplot's `svg` terminal.
/// Never hangs (see PlotOptions::timeout_s) and never throws for gnuplot problems: those are
/// a status with a reason. Thread-safe (each call uses its own temporary directory).
/// @throws primer::Error if `plot.IsValid()` or `options.IsValid()` fails, with that text.
RenderedPlot RenderSvg(const Plot& plot, const PlotOptions& options);

/// Looks up a program the way RenderSvg does: a name with '/' is checked as a path; a bare
/// name is searched on PATH. Returns the path of an executable regular file, or nullopt.
std::optional<std::string> FindProgram(const std::string& name);

/// Quotes `text` as a gnuplot single-quoted string literal ('' stands for ', no other
/// escapes; control characters become spaces so that a label cannot end the script line).
std::string GnuplotQuote(std::string_view text);

}  // namespace primer::report
