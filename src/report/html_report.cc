#include "report/html_report.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <set>
#include <sstream>

#include "common/error.h"
#include "report/file_output.h"

namespace primer::report {
namespace {

// Styles only; the page has no scripts and loads nothing.
constexpr const char* kStyle = R"(
body { font-family: sans-serif; max-width: 1100px; margin: 1.5em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { font-size: 1.6em; border-bottom: 2px solid #ccc; padding-bottom: 0.2em; }
h2 { font-size: 1.25em; margin-top: 1.8em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.15em 0.5em; text-align: right; }
th { background: #f2f2f2; }
td:first-child, th:first-child { text-align: left; }
table.meta td, table.meta th { text-align: left; }
caption { caption-side: top; text-align: left; font-weight: bold; padding: 0.2em 0; }
figure { margin: 1em 0; }
figure svg { max-width: 100%; height: auto; }
figcaption { font-size: 0.9em; color: #444; }
p.note { background: #fff6d5; border-left: 4px solid #e0b000; padding: 0.4em 0.7em; }
p.plot-missing { background: #fde8e8; border-left: 4px solid #c62828; padding: 0.4em 0.7em; }
pre { background: #f6f6f6; padding: 0.6em; overflow-x: auto; font-size: 0.85em; }
details { margin: 0.3em 0 1em 0; }
summary { cursor: pointer; color: #333; font-size: 0.9em; }
)";

// Indices 0, k, 2k, ... and always the last one, about `max_count` of them.
std::vector<std::size_t> Decimate(std::size_t n, int max_count) {
  std::vector<std::size_t> picked;
  if (n == 0) return picked;
  const std::size_t limit = static_cast<std::size_t>(std::max(max_count, 2));
  const std::size_t stride = n <= limit ? 1 : (n + limit - 2) / (limit - 1);
  for (std::size_t i = 0; i < n; i += stride) picked.push_back(i);
  if (picked.back() != n - 1) picked.push_back(n - 1);
  return picked;
}

std::string ShownText(std::size_t shown, std::size_t total, const char* what) {
  std::ostringstream s;
  if (shown == total) {
    s << "all " << total << " " << what;
  } else {
    s << shown << " of " << total << " " << what << " (evenly spaced, including the last)";
  }
  return s.str();
}

void RenderTable(const Table& table, const char* css_class, std::ostream& html) {
  html << "<table";
  if (css_class != nullptr) html << " class=\"" << css_class << "\"";
  html << ">\n";
  if (!table.caption.empty()) html << "<caption>" << HtmlEscape(table.caption) << "</caption>\n";
  if (!table.header.empty()) {
    html << "<thead><tr>";
    for (const std::string& h : table.header) html << "<th>" << HtmlEscape(h) << "</th>";
    html << "</tr></thead>\n";
  }
  html << "<tbody>\n";
  for (const auto& row : table.rows) {
    html << "<tr>";
    for (const std::string& cell : row) html << "<td>" << HtmlEscape(cell) << "</td>";
    html << "</tr>\n";
  }
  html << "</tbody></table>\n";
}

bool SameX(const std::vector<Series>& series) {
  for (std::size_t k = 1; k < series.size(); ++k) {
    if (series[k].x.size() != series[0].x.size()) return false;
    for (std::size_t i = 0; i < series[k].x.size(); ++i) {
      // Bitwise-equal samples (NaN never equals NaN, so such series are listed long-form).
      if (!(series[k].x[i] == series[0].x[i])) return false;
    }
  }
  return true;
}

std::string ColumnName(const Series& s, const std::string& y_label, std::size_t k) {
  if (s.name.empty()) return y_label.empty() ? "series " + std::to_string(k + 1) : y_label;
  return y_label.empty() ? s.name : s.name + " [" + y_label + "]";
}

// The data behind a plot's series, as one table (wide when all series share x).
Table SeriesTable(const Plot& plot, int max_rows, std::string* shown) {
  Table table;
  const std::string x_name = plot.x_label.empty() ? "x" : plot.x_label;
  if (plot.series.empty()) return table;
  if (SameX(plot.series)) {
    table.header.push_back(x_name);
    for (std::size_t k = 0; k < plot.series.size(); ++k) {
      table.header.push_back(ColumnName(plot.series[k], plot.y_label, k));
    }
    const std::size_t n = plot.series[0].x.size();
    const std::vector<std::size_t> rows = Decimate(n, max_rows);
    for (std::size_t i : rows) {
      std::vector<std::string> row{FormatNumber(plot.series[0].x[i])};
      for (const Series& s : plot.series) row.push_back(FormatNumber(s.y[i]));
      table.rows.push_back(std::move(row));
    }
    *shown = ShownText(rows.size(), n, "points");
    return table;
  }
  table.header = {"series", x_name, plot.y_label.empty() ? "y" : plot.y_label};
  std::size_t total = 0, picked = 0;
  for (const Series& s : plot.series) total += s.x.size();
  // Share the row budget between series in proportion to their length (at least 2 each).
  for (std::size_t k = 0; k < plot.series.size(); ++k) {
    const Series& s = plot.series[k];
    const int budget = std::max(
        2, static_cast<int>(static_cast<double>(max_rows) * static_cast<double>(s.x.size()) /
                            static_cast<double>(std::max<std::size_t>(total, 1))));
    const std::vector<std::size_t> rows = Decimate(s.x.size(), budget);
    picked += rows.size();
    const std::string name = s.name.empty() ? "series " + std::to_string(k + 1) : s.name;
    for (std::size_t i : rows) {
      table.rows.push_back({name, FormatNumber(s.x[i]), FormatNumber(s.y[i])});
    }
  }
  *shown = ShownText(picked, total, "points");
  return table;
}

// A heat map's values as a matrix: one row per y, one column per (decimated) x.
Table HeatMapTable(const Plot& plot, int max_rows, int max_columns, std::string* shown) {
  const HeatMap& h = *plot.heat_map;
  Table table;
  const std::vector<std::size_t> columns = Decimate(h.x.size(), max_columns);
  const std::vector<std::size_t> rows = Decimate(h.y.size(), max_rows);
  table.caption = (h.value_label.empty() ? std::string("value") : h.value_label) + " by " +
                  (plot.y_label.empty() ? std::string("y") : plot.y_label) + " (rows) and " +
                  (plot.x_label.empty() ? std::string("x") : plot.x_label) + " (columns)";
  table.header.push_back(plot.y_label.empty() ? "y" : plot.y_label);
  for (std::size_t j : columns) table.header.push_back(FormatNumber(h.x[j]));
  for (std::size_t i : rows) {
    std::vector<std::string> row{h.y_tick_labels.empty() ? FormatNumber(h.y[i])
                                                         : h.y_tick_labels[i]};
    for (std::size_t j : columns) {
      row.push_back(
          FormatNumber(h.values(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j))));
    }
    table.rows.push_back(std::move(row));
  }
  *shown = ShownText(rows.size() * columns.size(), h.y.size() * h.x.size(), "cells");
  return table;
}

bool IdChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-' || c == '.' || c == ':';
}

// gnuplot's SVG as an element inside the page: without its XML declaration, and with every
// id (and every reference to one) prefixed, so that several plots in one page do not share
// ids such as "gnuplot_canvas" or "gpPt0". Only text inside tags is touched.
std::string EmbeddableSvg(const std::string& svg, const std::string& prefix) {
  const std::size_t begin = svg.find("<svg");
  const std::size_t end = svg.rfind("</svg>");
  if (begin == std::string::npos || end == std::string::npos || end < begin) return {};
  const std::string body = svg.substr(begin, end + 6 - begin);

  std::set<std::string> ids;
  bool in_tag = false;
  for (std::size_t i = 0; i < body.size(); ++i) {
    const char c = body[i];
    if (c == '<') in_tag = true;
    if (c == '>') in_tag = false;
    if (in_tag && body.compare(i, 3, "id=") == 0 && i > 0 && !IdChar(body[i - 1]) &&
        i + 3 < body.size() && (body[i + 3] == '\'' || body[i + 3] == '"')) {
      const char quote = body[i + 3];
      const std::size_t close = body.find(quote, i + 4);
      if (close != std::string::npos) ids.insert(body.substr(i + 4, close - i - 4));
    }
  }
  std::string out;
  out.reserve(body.size() + 64 * ids.size());
  in_tag = false;
  for (std::size_t i = 0; i < body.size();) {
    const char c = body[i];
    if (c == '<') in_tag = true;
    if (c == '>') in_tag = false;
    if (in_tag && body.compare(i, 3, "id=") == 0 && i > 0 && !IdChar(body[i - 1]) &&
        i + 3 < body.size() && (body[i + 3] == '\'' || body[i + 3] == '"')) {
      out.append(body, i, 4);
      out += prefix;
      i += 4;
      continue;
    }
    if (in_tag && c == '#') {
      std::size_t j = i + 1;
      while (j < body.size() && IdChar(body[j])) ++j;
      const std::string name = body.substr(i + 1, j - i - 1);
      if (j < body.size() && (body[j] == '\'' || body[j] == '"' || body[j] == ')') &&
          ids.count(name) > 0) {
        out += '#';
        out += prefix;
        out += name;
        i = j;
        continue;
      }
    }
    out += c;
    ++i;
  }
  return out;
}

}  // namespace

std::string HtmlEscape(std::string_view text) {
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string FormatNumber(double value, int significant) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  significant = std::clamp(significant, 1, 17);
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value,
                                    std::chars_format::general, significant);
  return std::string(buffer, result.ptr);
}

bool Table::IsValid(std::string* why) const {
  if (header.empty()) {
    if (why != nullptr) *why = "Table '" + caption + "': header is empty, needs >= 1 column";
    return false;
  }
  for (std::size_t r = 0; r < rows.size(); ++r) {
    if (rows[r].size() != header.size()) {
      if (why != nullptr) {
        *why = internal::Concatenate("Table '", caption, "': row ", r, " has ", rows[r].size(),
                                     " cells, the header has ", header.size());
      }
      return false;
    }
  }
  return true;
}

bool HtmlReportOptions::IsValid(std::string* why) const {
  std::string problem;
  if (!CheckFields(*this, &problem)) {
    if (why != nullptr) *why = "HtmlReportOptions: " + problem;
    return false;
  }
  return plot.IsValid(why);  // its cross-field rule (a program name)
}

std::string HtmlReportSummary::BriefReport() const {
  if (plots_requested < 0) return "report: not rendered";
  std::ostringstream s;
  s << "report: " << plots_drawn << " of " << plots_requested << " plots drawn";
  if (!plot_problems.empty()) s << " (" << plot_problems.front() << ")";
  return s.str();
}

HtmlReport::HtmlReport(std::string title) : title_(std::move(title)) {}

void HtmlReport::AddMetadata(std::string name, std::string value) {
  metadata_.emplace_back(std::move(name), std::move(value));
}

void HtmlReport::AddSection(std::string heading) {
  blocks_.emplace_back(Section{std::move(heading)});
}

void HtmlReport::AddParagraph(std::string text) {
  blocks_.emplace_back(Paragraph{std::move(text)});
}

void HtmlReport::AddNote(std::string text) { blocks_.emplace_back(Note{std::move(text)}); }

void HtmlReport::AddPreformatted(std::string text) {
  blocks_.emplace_back(Preformatted{std::move(text)});
}

void HtmlReport::AddTable(Table table) {
  std::string why;
  PRIMER_THROW_UNLESS(table.IsValid(&why), "HtmlReport::AddTable: ", why);
  blocks_.emplace_back(std::move(table));
}

void HtmlReport::AddPlot(Plot plot, std::string caption) {
  std::string why;
  PRIMER_THROW_UNLESS(plot.IsValid(&why), "HtmlReport::AddPlot: ", why);
  blocks_.emplace_back(PlotBlock{std::move(plot), std::move(caption)});
}

void HtmlReport::AddSvgFigure(std::string svg, std::string caption) {
  constexpr std::string_view kEnd = "</svg>";
  PRIMER_THROW_UNLESS(svg.rfind("<svg", 0) == 0 && svg.size() >= kEnd.size() &&
                          svg.compare(svg.size() - kEnd.size(), kEnd.size(), kEnd) == 0,
                      "HtmlReport::AddSvgFigure: the figure must be one <svg>...</svg> element");
  blocks_.emplace_back(SvgFigure{std::move(svg), std::move(caption)});
}

int HtmlReport::num_plots() const {
  return static_cast<int>(std::count_if(blocks_.begin(), blocks_.end(), [](const Block& b) {
    return std::holds_alternative<PlotBlock>(b);
  }));
}

std::string HtmlReport::Render(const HtmlReportOptions& options, HtmlReportSummary* summary) const {
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), "HtmlReport::Render: ", why);
  const auto start = std::chrono::steady_clock::now();
  HtmlReportSummary local;
  local.plots_requested = 0;
  local.plots_drawn = 0;

  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
       << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
       << "<title>" << HtmlEscape(title_) << "</title>\n<style>" << kStyle << "</style>\n"
       << "</head>\n<body>\n<h1>" << HtmlEscape(title_) << "</h1>\n";
  if (!metadata_.empty()) {
    Table meta;
    meta.caption = "Run";
    meta.header = {"item", "value"};
    for (const auto& [name, value] : metadata_) meta.rows.push_back({name, value});
    RenderTable(meta, "meta", html);
  }
  int section = 0;
  std::string timed_out_on;  // title of the plot gnuplot timed out on, if any
  for (const Block& block : blocks_) {
    if (const auto* s = std::get_if<Section>(&block)) {
      html << "<h2 id=\"s" << ++section << "\">" << HtmlEscape(s->heading) << "</h2>\n";
    } else if (const auto* p = std::get_if<Paragraph>(&block)) {
      html << "<p>" << HtmlEscape(p->text) << "</p>\n";
    } else if (const auto* n = std::get_if<Note>(&block)) {
      html << "<p class=\"note\">" << HtmlEscape(n->text) << "</p>\n";
    } else if (const auto* pre = std::get_if<Preformatted>(&block)) {
      html << "<pre>" << HtmlEscape(pre->text) << "</pre>\n";
    } else if (const auto* t = std::get_if<Table>(&block)) {
      RenderTable(*t, nullptr, html);
    } else if (const auto* f = std::get_if<SvgFigure>(&block)) {
      html << "<figure>\n" << f->svg << "\n";
      if (!f->caption.empty()) html << "<figcaption>" << HtmlEscape(f->caption) << "</figcaption>\n";
      html << "</figure>\n";
    } else if (const auto* pb = std::get_if<PlotBlock>(&block)) {
      const Plot& plot = pb->plot;
      const int index = ++local.plots_requested;
      const std::string name = plot.title.empty() ? "plot " + std::to_string(index) : plot.title;
      // After one timeout the others would most likely hang too: the report would take
      // (number of plots) × timeout. They are skipped, each saying so.
      RenderedPlot drawn;
      if (timed_out_on.empty()) {
        drawn = RenderSvg(plot, options.plot);
        if (drawn.status == PlotStatus::kTimedOut) timed_out_on = name;
      } else {
        drawn.status = PlotStatus::kTimedOut;
        drawn.reason =
            "not attempted: gnuplot timed out on an earlier plot ('" + timed_out_on + "')";
      }
      html << "<figure id=\"plot" << index << "\">\n";
      std::string svg;
      if (drawn.IsUsable()) svg = EmbeddableSvg(drawn.svg, "p" + std::to_string(index) + "-");
      if (!svg.empty()) {
        ++local.plots_drawn;
        html << svg << "\n";
      } else {
        const std::string reason =
            drawn.IsUsable() ? "gnuplot's output holds no <svg> element" : drawn.BriefReport();
        local.plot_problems.push_back(name + ": " + reason);
        html << "<p class=\"plot-missing\">Plot not drawn: " << HtmlEscape(name) << " — "
             << HtmlEscape(reason) << ". The data is in the table below.</p>\n";
      }
      if (!pb->caption.empty()) {
        html << "<figcaption>" << HtmlEscape(pb->caption) << "</figcaption>\n";
      }
      html << "</figure>\n";
      const bool open = svg.empty();
      if (!plot.series.empty()) {
        std::string shown;
        Table data = SeriesTable(plot, options.max_plot_table_rows, &shown);
        html << "<details" << (open ? " open" : "") << "><summary>Data: " << HtmlEscape(name)
             << " — " << HtmlEscape(shown) << "</summary>\n";
        RenderTable(data, nullptr, html);
        html << "</details>\n";
      }
      if (plot.heat_map) {
        std::string shown;
        Table data = HeatMapTable(plot, options.max_plot_table_rows,
                                  options.max_heat_map_table_columns, &shown);
        html << "<details" << (open ? " open" : "") << "><summary>Map data: " << HtmlEscape(name)
             << " — " << HtmlEscape(shown) << "</summary>\n";
        RenderTable(data, nullptr, html);
        html << "</details>\n";
      }
    }
  }
  html << "</body>\n</html>\n";
  std::string text = html.str();
  local.bytes = text.size();
  local.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (summary != nullptr) *summary = std::move(local);
  return text;
}

HtmlReportSummary HtmlReport::Write(const std::string& path,
                                    const HtmlReportOptions& options) const {
  HtmlReportSummary summary;
  const std::string text = Render(options, &summary);
  WriteFileAtomically(path, text);
  return summary;
}

}  // namespace primer::report
