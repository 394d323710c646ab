#pragma once

/// @file
/// A self-contained HTML report: one file with its styles and its plots (inline SVG drawn by
/// gnuplot, see plot.h) embedded; no scripts, no external files, no network.
///
/// Build it block by block in reading order — sections, paragraphs that define each quantity
/// and its unit in words, tables, plots — then `Write` it (atomically, through
/// WriteFileAtomically). Every plot carries its data: a table below the drawing (collapsed
/// when the plot was drawn, open when it was not), and when gnuplot could not draw it the page
/// says so and why, in a visible line. All text is escaped; callers pass plain text.

#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "report/plot.h"

namespace primer::report {

/// Escapes text for HTML content and attribute values: & < > " ' become entities.
std::string HtmlEscape(std::string_view text);

/// A number for a table cell: at most `significant` significant digits (1..17), shortest
/// form, independent of the locale; "NaN", "inf", "-inf" for non-finite values.
std::string FormatNumber(double value, int significant = 6);

/// A table of text cells. Cells are plain text (escaped when rendered).
struct Table {
  std::string caption;                         ///< shown above the table; may be empty
  std::vector<std::string> header;             ///< column names with units, e.g. "time (s)"; >= 1
  std::vector<std::vector<std::string>> rows;  ///< each of header.size() cells

  /// True if there is a header and every row has header.size() cells; otherwise false with
  /// the row, its size and the expected size in `*why`.
  bool IsValid(std::string* why) const;
};

/// How a report is rendered.
struct HtmlReportOptions {
  PlotOptions plot;  ///< how gnuplot is found and run (PATH lookup, timeout)
  /// Rows of the data table under each plot, >= 2. Longer data is decimated to about this
  /// many rows (every k-th point, always the last one); the table says which points are
  /// shown. Larger tables make the file bigger, not the plot better.
  int max_plot_table_rows = 200;
  /// Columns of a heat map's data table, >= 2; wider maps are decimated like the rows.
  int max_heat_map_table_columns = 24;

  /// True if usable; otherwise false with the field, value and rule in `*why`.
  bool IsValid(std::string* why) const;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("plot", &plot));
    a->Visit(Field("max_plot_table_rows", &max_plot_table_rows).AtLeast(2)
                 .Doc("rows of the data table under each plot"));
    a->Visit(Field("max_heat_map_table_columns", &max_heat_map_table_columns).AtLeast(2));
  }
};

/// What rendering a report did.
struct HtmlReportSummary {
  int plots_requested = -1;  ///< plots in the report; -1 until rendered
  int plots_drawn = -1;      ///< of which gnuplot drew; -1 until rendered
  /// One entry per plot not drawn: "<plot title>: <status>: <reason>".
  std::vector<std::string> plot_problems;
  std::size_t bytes = 0;    ///< size of the HTML text
  double wall_time_s = -1;  ///< rendering time including gnuplot, seconds

  /// True once rendered and every plot was drawn.
  bool AllPlotsDrawn() const { return plots_requested >= 0 && plots_drawn == plots_requested; }
  /// One line, e.g. "report: 5 of 6 plots drawn (gnuplot_missing: ...)".
  std::string BriefReport() const;
};

/// A report under construction. Copyable; holds its blocks by value.
class HtmlReport {
 public:
  /// @param title the page title and top heading (plain text).
  explicit HtmlReport(std::string title);

  /// One row of the run-metadata table at the top (e.g. "plant", "aerobat").
  void AddMetadata(std::string name, std::string value);
  /// A section heading (h2); later blocks belong to it.
  void AddSection(std::string heading);
  /// A paragraph of plain text (definitions, units in words). Line breaks are kept.
  void AddParagraph(std::string text);
  /// A highlighted notice the reader must see, e.g. "The plant exposes no circulation: the
  /// tip vorticity plot is not available."
  void AddNote(std::string text);
  /// Preformatted text in a monospace block, e.g. the options in effect as JSON.
  void AddPreformatted(std::string text);
  /// A table. @throws primer::Error if `table.IsValid()` fails, with that text.
  void AddTable(Table table);
  /// A plot, drawn when the report is rendered, with its data table and optional caption.
  /// @throws primer::Error if `plot.IsValid()` fails, with that text.
  void AddPlot(Plot plot, std::string caption = {});
  /// A figure drawn by the caller as one self-contained SVG element (e.g. a mechanism drawing
  /// with one arrow per primer site), embedded as given, with an optional caption. The caller
  /// escapes any text inside it.
  /// @throws primer::Error if `svg` does not start with "<svg" and end with "</svg>".
  void AddSvgFigure(std::string svg, std::string caption = {});

  /// The page title given at construction.
  const std::string& title() const { return title_; }
  /// Number of plots added so far.
  int num_plots() const;

  /// Renders the page, drawing every plot with gnuplot (a plot that cannot be drawn becomes a
  /// visible line with the reason, its data table left open). Once gnuplot times out, the
  /// remaining plots are not attempted (status kTimedOut, saying so), so that rendering takes
  /// at most about one PlotOptions::timeout_s longer than normal. `summary` may be null.
  /// @throws primer::Error if `options.IsValid()` fails.
  std::string Render(const HtmlReportOptions& options, HtmlReportSummary* summary) const;

  /// Renders and writes the page to `path` with WriteFileAtomically: a reader sees the old
  /// file or the whole new one, never part of it; on failure no temporary file remains.
  /// @throws primer::Error if the file cannot be written (naming the path and the reason),
  ///         or if `options.IsValid()` fails.
  HtmlReportSummary Write(const std::string& path, const HtmlReportOptions& options) const;

 private:
  struct Section {
    std::string heading;
  };
  struct Paragraph {
    std::string text;
  };
  struct Note {
    std::string text;
  };
  struct Preformatted {
    std::string text;
  };
  struct PlotBlock {
    Plot plot;
    std::string caption;
  };
  struct SvgFigure {
    std::string svg;
    std::string caption;
  };
  using Block = std::variant<Section, Paragraph, Note, Preformatted, Table, PlotBlock, SvgFigure>;

  std::string title_;
  std::vector<std::pair<std::string, std::string>> metadata_;
  std::vector<Block> blocks_;
};

}  // namespace primer::report
