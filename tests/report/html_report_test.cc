#include "report/html_report.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/error.h"
#include "report/plot.h"

namespace primer::report {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// Inverse of HtmlEscape for the five entities it writes.
std::string Unescape(const std::string& text) {
  static const std::map<std::string, char> kEntities = {
      {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&#39;", '\''}};
  std::string out;
  for (std::size_t i = 0; i < text.size();) {
    bool matched = false;
    if (text[i] == '&') {
      for (const auto& [entity, c] : kEntities) {
        if (text.compare(i, entity.size(), entity) == 0) {
          out += c;
          i += entity.size();
          matched = true;
          break;
        }
      }
      EXPECT_TRUE(matched) << "bare '&' in HTML at " << text.substr(i, 20);
    }
    if (!matched) out += text[i++];
  }
  return out;
}

// The cells of the table whose caption is `caption` (first row: the header), read back from
// the HTML. A raw '<' inside a cell would end it early, so escaping errors show up here.
std::vector<std::vector<std::string>> ParseTable(const std::string& html,
                                                 const std::string& caption) {
  std::vector<std::vector<std::string>> rows;
  const auto at = html.find("<caption>" + caption + "</caption>");
  if (at == std::string::npos) return rows;
  const auto end = html.find("</table>", at);
  for (auto tr = html.find("<tr>", at); tr != std::string::npos && tr < end;
       tr = html.find("<tr>", tr + 1)) {
    const auto tr_end = html.find("</tr>", tr);
    std::vector<std::string> row;
    for (auto cell = html.find('<', tr + 4); cell < tr_end; cell = html.find('<', cell + 1)) {
      const bool th = html.compare(cell, 4, "<th>") == 0;
      const bool td = html.compare(cell, 4, "<td>") == 0;
      if (!th && !td) continue;
      const auto close = html.find(th ? "</th>" : "</td>", cell);
      const std::string raw = html.substr(cell + 4, close - cell - 4);
      EXPECT_EQ(raw.find('<'), std::string::npos) << raw;
      row.push_back(Unescape(raw));
      cell = close;
    }
    rows.push_back(row);
  }
  return rows;
}

class HtmlReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // mkdtemp: a private directory, so that two test runs at once never share one.
    std::string pattern =
        (fs::temp_directory_path() /
         ("primer_html_report_test_" +
          std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
          "_XXXXXX"))
            .string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::vector<std::string> Entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename());
    return names;
  }
  fs::path dir_;
};

Plot Wave(const std::string& title, int n = 40) {
  Plot plot;
  plot.title = title;
  plot.x_label = "time (s)";
  plot.y_label = "roll rate (rad/s)";
  Series s{"p", {}, {}};
  for (int i = 0; i < n; ++i) {
    s.x.push_back(0.001 * i);
    s.y.push_back(std::sin(0.3 * i));
  }
  plot.series = {s};
  return plot;
}

// A PATH without gnuplot for the lifetime of the object.
class NoGnuplotOnPath {
 public:
  explicit NoGnuplotOnPath(const fs::path& empty_dir) {
    const char* old = std::getenv("PATH");
    saved_ = old != nullptr ? old : "";
    ::setenv("PATH", empty_dir.c_str(), 1);
  }
  ~NoGnuplotOnPath() { ::setenv("PATH", saved_.c_str(), 1); }

 private:
  std::string saved_;
};

TEST(HtmlEscape, EscapesMarkupAmpersandAndQuotes) {
  EXPECT_EQ(HtmlEscape("<a href=\"x\">R&D's</a>"),
            "&lt;a href=&quot;x&quot;&gt;R&amp;D&#39;s&lt;/a&gt;");
  EXPECT_EQ(HtmlEscape("&amp;"), "&amp;amp;");  // escaping is not idempotent: no double meaning
  EXPECT_EQ(HtmlEscape("plain µ° text"), "plain µ° text");
}

TEST(FormatNumber, ShortestWithinTheDigitsAndNamesNonFinite) {
  EXPECT_EQ(FormatNumber(0.1), "0.1");
  EXPECT_EQ(FormatNumber(1.0 / 3.0), "0.333333");
  EXPECT_EQ(FormatNumber(1.0 / 3.0, 3), "0.333");
  EXPECT_EQ(FormatNumber(-2.5e-7), "-2.5e-07");
  EXPECT_EQ(FormatNumber(12345678.0), "1.23457e+07");
  EXPECT_EQ(FormatNumber(std::nan("")), "NaN");
  EXPECT_EQ(FormatNumber(-INFINITY), "-inf");
}

TEST(HtmlReportSvgFigure, IsEmbeddedAsGivenWithItsCaptionAndMustBeOneSvgElement) {
  HtmlReport page("figures");
  page.AddSvgFigure("<svg xmlns=\"http://www.w3.org/2000/svg\"><line class=\"a\"/></svg>",
                    "one <line>");
  const std::string html = page.Render(HtmlReportOptions{}, nullptr);
  EXPECT_NE(html.find("<figure>\n<svg xmlns=\"http://www.w3.org/2000/svg\"><line class=\"a\"/></svg>"),
            std::string::npos);
  EXPECT_NE(html.find("<figcaption>one &lt;line&gt;</figcaption>"), std::string::npos);
  EXPECT_THROW(page.AddSvgFigure("<p>no</p>"), Error);
  EXPECT_THROW(page.AddSvgFigure("<svg>"), Error);
}

TEST_F(HtmlReportTest, TablesRoundTripThroughEscaping) {
  Table table;
  table.caption = "tricky <cells> & \"quotes\"";
  table.header = {"name", "value (N·m)", "<th>"};
  table.rows = {{"a & b", "1.5", "</td><td>"},
                {"\"double\" 'single'", "x < y > z", "&lt; stays text"},
                {"", "µ° ünïcode", "line\nbreak"}};
  HtmlReport report("Escaping & tables");
  report.AddTable(table);
  const std::string html = report.Render(HtmlReportOptions{}, nullptr);
  const auto rows = ParseTable(html, HtmlEscape(table.caption));
  ASSERT_EQ(rows.size(), table.rows.size() + 1) << html;
  EXPECT_EQ(rows[0], table.header);
  for (std::size_t r = 0; r < table.rows.size(); ++r) EXPECT_EQ(rows[r + 1], table.rows[r]);
  EXPECT_NE(html.find("<title>Escaping &amp; tables</title>"), std::string::npos);
}

TEST_F(HtmlReportTest, TextBlocksAreEscapedAndNoScriptCanGetIn) {
  HtmlReport report("<script>alert(1)</script>");
  report.AddMetadata("plant <file>", "a\"b'c");
  report.AddSection("Section & <i>more</i>");
  report.AddParagraph("Lift/weight L/W < 1 means \"sinking\"; <script>x()</script>");
  report.AddNote("note <img src=x onerror=alert(1)>");
  report.AddPreformatted("{\"key\": \"<value>\"}");
  const std::string html = report.Render(HtmlReportOptions{}, nullptr);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<img"), std::string::npos);
  EXPECT_EQ(html.find("<i>"), std::string::npos);
  EXPECT_NE(html.find("Lift/weight L/W &lt; 1 means &quot;sinking&quot;"), std::string::npos);
  EXPECT_NE(html.find("<p class=\"note\">note &lt;img"), std::string::npos);
  EXPECT_NE(html.find("<pre>{&quot;key&quot;: &quot;&lt;value&gt;&quot;}</pre>"),
            std::string::npos);
  const auto meta = ParseTable(html, "Run");
  ASSERT_EQ(meta.size(), 2u);
  EXPECT_EQ(meta[1], (std::vector<std::string>{"plant <file>", "a\"b'c"}));
}

TEST_F(HtmlReportTest, PlotsAreInlineSvgWithUniqueIdsAndNothingExternal) {
  if (!FindProgram("gnuplot")) GTEST_SKIP() << "gnuplot not on PATH";
  HtmlReport report("two plots");
  report.AddParagraph("p: roll rate about the body x axis, rad/s.");
  report.AddPlot(Wave("roll rate"), "caption one");
  report.AddPlot(Wave("roll rate again"));
  HtmlReportSummary summary;
  const std::string html = report.Render(HtmlReportOptions{}, &summary);
  EXPECT_EQ(summary.plots_requested, 2);
  EXPECT_EQ(summary.plots_drawn, 2);
  EXPECT_TRUE(summary.AllPlotsDrawn());
  EXPECT_TRUE(summary.plot_problems.empty());
  EXPECT_EQ(summary.bytes, html.size());
  EXPECT_EQ(Count(html, "<svg"), 2);
  EXPECT_EQ(Count(html, "</svg>"), 2);
  EXPECT_EQ(html.find("<?xml"), std::string::npos);  // the declaration is not repeated
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("src="), std::string::npos);
  EXPECT_EQ(html.find("http://www.w3.org/1999/xhtml"), std::string::npos);
  EXPECT_EQ(html.find("Plot not drawn"), std::string::npos);
  EXPECT_NE(html.find(">roll rate again<"), std::string::npos);
  EXPECT_NE(html.find("<figcaption>caption one</figcaption>"), std::string::npos);
  // Every id in the page is unique, and every internal reference points at one of them.
  std::set<std::string> ids;
  for (const std::string quote : {"'", "\""}) {
    const std::string key = " id=" + quote;
    for (auto at = html.find(key); at != std::string::npos; at = html.find(key, at + 1)) {
      const auto close = html.find(quote, at + key.size());
      const std::string id = html.substr(at + key.size(), close - at - key.size());
      EXPECT_TRUE(ids.insert(id).second) << "duplicate id " << id;
    }
  }
  EXPECT_GT(ids.count("p1-gnuplot_canvas") + ids.count("p2-gnuplot_canvas"), 1u);
  for (auto at = html.find("href='#"); at != std::string::npos; at = html.find("href='#", at + 1)) {
    const auto close = html.find('\'', at + 7);
    EXPECT_EQ(ids.count(html.substr(at + 7, close - at - 7)), 1u) << html.substr(at, 40);
  }
  // The data stays with the plot, collapsed because the plot was drawn.
  EXPECT_EQ(Count(html, "<details><summary>Data: roll rate"), 2);
}

TEST_F(HtmlReportTest, WithoutGnuplotTheReportSaysWhyAndKeepsTheData) {
  const Plot wave = Wave("roll rate");
  HtmlReport report("no gnuplot");
  report.AddParagraph("before");
  report.AddPlot(wave);
  report.AddParagraph("after");
  HtmlReportSummary summary;
  {
    const NoGnuplotOnPath no_gnuplot(dir_);
    summary = report.Write((dir_ / "report.html").string(), HtmlReportOptions{});
  }
  const std::string html = Slurp(dir_ / "report.html");
  EXPECT_EQ(summary.plots_requested, 1);
  EXPECT_EQ(summary.plots_drawn, 0);
  EXPECT_FALSE(summary.AllPlotsDrawn());
  ASSERT_EQ(summary.plot_problems.size(), 1u);
  EXPECT_NE(summary.plot_problems[0].find("roll rate: gnuplot_missing"), std::string::npos);
  EXPECT_NE(summary.BriefReport().find("0 of 1 plots drawn"), std::string::npos);
  EXPECT_EQ(html.find("<svg"), std::string::npos);
  const auto line = html.find("<p class=\"plot-missing\">Plot not drawn: roll rate");
  ASSERT_NE(line, std::string::npos) << html;
  EXPECT_NE(html.find("not found on PATH", line), std::string::npos);
  EXPECT_NE(html.find("after"), std::string::npos);
  // The table is open and holds every point.
  ASSERT_NE(html.find("<details open><summary>Data: roll rate — all 40 points"), std::string::npos);
  const auto details = html.find("<details open>");
  std::string table = html.substr(details, html.find("</details>", details) - details);
  table.insert(table.find("<table>") + 7, "<caption>c</caption>");
  const auto rows = ParseTable(table, "c");
  ASSERT_EQ(rows.size(), 41u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"time (s)", "p [roll rate (rad/s)]"}));
  for (int i = 0; i < 40; ++i) {
    EXPECT_EQ(rows[i + 1][0], FormatNumber(wave.series[0].x[i]));
    EXPECT_EQ(rows[i + 1][1], FormatNumber(wave.series[0].y[i]));
  }

  // An injected gnuplot path that fails gives its own reason.
  HtmlReportOptions options;
  options.plot.gnuplot = "/bin/false";
  const std::string failed = report.Render(options, &summary);
  EXPECT_NE(failed.find("gnuplot_failed: gnuplot exited with status 1"), std::string::npos);
}

TEST_F(HtmlReportTest, AfterOneTimeoutTheOtherPlotsAreNotAttempted) {
  const fs::path program = dir_ / "gnuplot";
  std::ofstream(program) << "#!/bin/sh\nsleep 30\n";
  fs::permissions(program, fs::perms::owner_all);
  HtmlReportOptions options;
  options.plot.gnuplot = program.string();
  options.plot.timeout_s = 0.3;
  HtmlReport report("hanging gnuplot");
  for (const char* title : {"first", "second", "third"}) report.AddPlot(Wave(title));
  const auto start = std::chrono::steady_clock::now();
  HtmlReportSummary summary;
  const std::string html = report.Render(options, &summary);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(elapsed, 0.3 + 2.0);  // one timeout, not three (generous: shared machine)
  EXPECT_EQ(summary.plots_drawn, 0);
  ASSERT_EQ(summary.plot_problems.size(), 3u);
  EXPECT_NE(summary.plot_problems[0].find("first: timed_out: gnuplot did not finish"),
            std::string::npos)
      << summary.plot_problems[0];
  EXPECT_NE(summary.plot_problems[2].find("not attempted: gnuplot timed out on an earlier "
                                          "plot ('first')"),
            std::string::npos)
      << summary.plot_problems[2];
  EXPECT_EQ(Count(html, "<p class=\"plot-missing\">"), 3);
}

TEST_F(HtmlReportTest, LongDataIsDecimatedAndSaysSo) {
  HtmlReportOptions options;
  options.plot.gnuplot = (dir_ / "missing").string();
  options.max_plot_table_rows = 50;
  HtmlReport report("long");
  Plot plot = Wave("long wave", 1000);
  Series other = plot.series[0];
  other.name = "q";
  other.x.resize(10);  // a different x: long-form table
  other.y.resize(10);
  report.AddPlot(plot);
  plot.title = "mixed";
  plot.series.push_back(other);
  report.AddPlot(plot);
  const std::string html = report.Render(options, nullptr);
  auto at = html.find("<summary>Data: long wave — ");
  ASSERT_NE(at, std::string::npos);
  EXPECT_NE(html.find("<summary>Data: long wave — 49 of 1000 points", at), std::string::npos);
  std::string table = html.substr(at, html.find("</details>", at) - at);
  table.insert(table.find("<table>") + 7, "<caption>c</caption>");
  auto rows = ParseTable(table, "c");
  ASSERT_EQ(rows.size(), 50u);  // header + 49 rows: every 21st point and the last
  EXPECT_EQ(rows.back()[0], FormatNumber(0.001 * 999));  // the last point is always there
  at = html.find("<summary>Data: mixed — ");
  ASSERT_NE(at, std::string::npos);
  table = html.substr(at, html.find("</details>", at) - at);
  table.insert(table.find("<table>") + 7, "<caption>c</caption>");
  rows = ParseTable(table, "c");
  ASSERT_GE(rows.size(), 3u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"series", "time (s)", "roll rate (rad/s)"}));
  EXPECT_EQ(rows.back()[0], "q");
}

TEST_F(HtmlReportTest, HeatMapDataIsAMatrixNamedBySite) {
  HtmlReportOptions options;
  options.plot.gnuplot = (dir_ / "missing").string();
  Plot plot;
  plot.title = "map";
  plot.x_label = "crank phase (deg)";
  plot.y_label = "site";
  HeatMap map{{0, 90, 180, 270}, {0, 1}, MatrixX(2, 4), "|J| (rad/mm)", {"L3a", "L5b"}};
  map.values << 1, 2, 3, 4, 5, 6, 7, 8;
  plot.heat_map = map;
  HtmlReport report("heat");
  report.AddPlot(plot);
  const std::string html = report.Render(options, nullptr);
  const std::string caption =
      HtmlEscape("|J| (rad/mm) by site (rows) and crank phase (deg) (columns)");
  const auto rows = ParseTable(html, caption);
  ASSERT_EQ(rows.size(), 3u) << html;
  EXPECT_EQ(rows[0], (std::vector<std::string>{"site", "0", "90", "180", "270"}));
  EXPECT_EQ(rows[2], (std::vector<std::string>{"L5b", "5", "6", "7", "8"}));
}

TEST_F(HtmlReportTest, AFailingWriteLeavesTheOldFileAndNoPartialOne) {
  const fs::path path = dir_ / "report.html";
  std::ofstream(path) << "old report";
  HtmlReport report("big");
  Table table;
  table.header = {"i", "text"};
  for (int i = 0; i < 2000; ++i) table.rows.push_back({std::to_string(i), std::string(40, 'x')});
  report.AddTable(table);
  HtmlReportOptions options;
  options.plot.gnuplot = (dir_ / "missing").string();

  // A file-size limit makes the write fail part-way, as a full disk would. SIGXFSZ is
  // ignored so that write() fails with EFBIG instead of killing the test.
  struct rlimit saved;
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  struct rlimit small = saved;
  small.rlim_cur = 4096;
  auto* old_handler = ::signal(SIGXFSZ, SIG_IGN);
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string message;
  try {
    report.Write(path.string(), options);
  } catch (const Error& e) {
    message = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &saved);
  ::signal(SIGXFSZ, old_handler);
  EXPECT_NE(message.find("cannot write '" + path.string() + "'"), std::string::npos) << message;
  EXPECT_EQ(Slurp(path), "old report");
  EXPECT_EQ(Entries(), std::vector<std::string>{"report.html"});  // no temporary left

  // Without the limit the whole new report replaces the old one.
  const HtmlReportSummary summary = report.Write(path.string(), options);
  const std::string html = Slurp(path);
  EXPECT_EQ(html.size(), summary.bytes);
  EXPECT_EQ(html.rfind("</html>\n"), html.size() - 8);
  EXPECT_EQ(Entries(), std::vector<std::string>{"report.html"});
}

TEST_F(HtmlReportTest, BadBlocksAndOptionsThrowNamingTheField) {
  HtmlReport report("bad");
  Table table{"t", {"a", "b"}, {{"1", "2"}, {"3"}}};
  try {
    report.AddTable(table);
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "HtmlReport::AddTable: Table 't': row 1 has 1 cells, the header has 2");
  }
  Plot plot = Wave("w");
  plot.series[0].y.pop_back();
  EXPECT_THROW(report.AddPlot(plot), Error);
  EXPECT_EQ(report.num_plots(), 0);
  HtmlReportOptions options;
  options.max_plot_table_rows = 1;
  try {
    report.Render(options, nullptr);
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "HtmlReport::Render: HtmlReportOptions: field 'max_plot_table_rows': must be >= 2, got 1");
  }
}

}  // namespace
}  // namespace primer::report
