#include "report/plot.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "common/error.h"

namespace primer::report {
namespace {

namespace fs = std::filesystem;

// Skips a test that needs the real gnuplot when it is not installed (CI installs
// gnuplot-nox, so there these tests run).
#define SKIP_WITHOUT_GNUPLOT()                                          \
  do {                                                                  \
    if (!FindProgram("gnuplot")) GTEST_SKIP() << "gnuplot not on PATH"; \
  } while (false)

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// A scratch directory per test, removed afterwards.
class PlotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // mkdtemp: a private directory, so that two test runs at once never share one.
    std::string pattern =
        (fs::temp_directory_path() /
         ("primer_plot_test_" +
          std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
          "_XXXXXX"))
            .string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // An executable shell script standing in for gnuplot.
  std::string FakeProgram(const std::string& name, const std::string& body) const {
    const fs::path path = dir_ / name;
    std::ofstream(path) << "#!/bin/sh\n" << body << "\n";
    ::chmod(path.c_str(), 0755);
    return path.string();
  }

  fs::path dir_;
};

Plot TwoSeries() {
  Plot plot;
  plot.title = "roll and pitch";
  plot.x_label = "time (s)";
  plot.y_label = "angle (deg)";
  Series roll{"roll", {}, {}}, pitch{"pitch", {}, {}, SeriesStyle::kLinesPoints};
  for (int i = 0; i <= 50; ++i) {
    const double t = 0.01 * i;
    roll.x.push_back(t);
    roll.y.push_back(std::sin(20 * t));
    pitch.x.push_back(t);
    pitch.y.push_back(0.5 * std::cos(20 * t));
  }
  plot.series = {roll, pitch};
  return plot;
}

// The numbers in the `d` attribute of the first path inside gnuplot's group for plot `k`.
std::vector<double> PathNumbers(const std::string& svg, int k) {
  const auto group = svg.find("<g id=\"gnuplot_plot_" + std::to_string(k) + "\"");
  if (group == std::string::npos) return {};
  const auto d = svg.find("d='", group);
  const auto end = svg.find('\'', d + 3);
  std::string path = svg.substr(d + 3, end - d - 3);
  std::replace_if(
      path.begin(), path.end(), [](char c) { return c == 'M' || c == 'L' || c == ','; }, ' ');
  std::istringstream in(path);
  std::vector<double> numbers;
  for (double v; in >> v;) numbers.push_back(v);
  return numbers;
}

TEST_F(PlotTest, DrawsEverySeriesWithTitleAndLegend) {
  SKIP_WITHOUT_GNUPLOT();
  const RenderedPlot r = RenderSvg(TwoSeries(), PlotOptions{});
  ASSERT_EQ(r.status, PlotStatus::kDrawn) << r.BriefReport();
  EXPECT_TRUE(r.reason.empty());
  EXPECT_NE(r.svg.find("<svg"), std::string::npos);
  EXPECT_NE(r.svg.find("</svg>"), std::string::npos);
  EXPECT_EQ(Count(r.svg, "<g id=\"gnuplot_plot_"), 2);  // one group per series
  for (const char* text :
       {">roll and pitch<", ">roll<", ">pitch<", ">time (s)<", ">angle (deg)<"}) {
    EXPECT_NE(r.svg.find(text), std::string::npos) << text;
  }
  EXPECT_EQ(r.svg.find("<script"), std::string::npos);  // static SVG only
  EXPECT_GE(r.wall_time_s, 0.0);
  // The first series is one polyline through all 51 points (after the legend sample).
  const auto group = r.svg.find("<g id=\"gnuplot_plot_1\"");
  const auto next = r.svg.find("<g id=\"gnuplot_plot_2\"");
  const std::string first = r.svg.substr(group, next - group);
  int vertices = 0;
  for (char c : first) vertices += (c == 'L');
  EXPECT_GE(vertices, 50 + 1);
}

TEST_F(PlotTest, LabelsAreDataNotCommands) {
  SKIP_WITHOUT_GNUPLOT();
  const std::string marker = (dir_ / "injected").string();
  Plot plot = TwoSeries();
  // A quote that would end a gnuplot string, then a command, then a newline.
  plot.title = "it's <b>&\"x\"";
  plot.series[0].name = "a'; system('touch " + marker + "'); print '\nnext";
  plot.x_label = "x' ; set output '/tmp/primer_should_not_exist.svg";
  const RenderedPlot r = RenderSvg(plot, PlotOptions{});
  ASSERT_EQ(r.status, PlotStatus::kDrawn) << r.BriefReport();
  EXPECT_FALSE(fs::exists(marker));
  EXPECT_FALSE(fs::exists("/tmp/primer_should_not_exist.svg"));
  EXPECT_NE(r.svg.find("it's &lt;b>&amp;\"x\""), std::string::npos);
  EXPECT_NE(r.svg.find("system('touch"), std::string::npos);  // drawn as text
}

TEST_F(PlotTest, LongLegendNamesAreShortenedNotDropped) {
  SKIP_WITHOUT_GNUPLOT();
  // gnuplot drops the whole key below the plot, silently, when one entry does not fit.
  Plot plot = TwoSeries();
  plot.width_px = 400;
  plot.series[0].name = std::string(60, 'W') + "µ" + std::string(40, 'Z');
  const RenderedPlot r = RenderSvg(plot, PlotOptions{});
  ASSERT_EQ(r.status, PlotStatus::kDrawn) << r.BriefReport();
  EXPECT_NE(r.svg.find(">" + std::string(37, 'W') + "...<"), std::string::npos);
  EXPECT_NE(r.svg.find(">pitch<"), std::string::npos);
}

TEST_F(PlotTest, EqualAxesDrawASquareAsASquare) {
  SKIP_WITHOUT_GNUPLOT();
  Plot plot;
  plot.series = {Series{"", {0, 1, 1, 0, 0}, {0, 0, 1, 1, 0}}};
  const auto extent = [&](bool equal) {
    plot.equal_axes = equal;
    const RenderedPlot r = RenderSvg(plot, PlotOptions{});
    EXPECT_EQ(r.status, PlotStatus::kDrawn) << r.BriefReport();
    const std::vector<double> n = PathNumbers(r.svg, 1);
    EXPECT_EQ(n.size(), 10u);
    double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
    for (std::size_t i = 0; i + 1 < n.size(); i += 2) {
      x0 = std::min(x0, n[i]);
      x1 = std::max(x1, n[i]);
      y0 = std::min(y0, n[i + 1]);
      y1 = std::max(y1, n[i + 1]);
    }
    return std::make_pair(x1 - x0, y1 - y0);
  };
  const auto [w_equal, h_equal] = extent(true);
  EXPECT_NEAR(w_equal, h_equal, 1.0);  // px
  const auto [w_free, h_free] = extent(false);
  EXPECT_GT(w_free, 1.3 * h_free);  // a 720 × 420 canvas stretches it
}

TEST_F(PlotTest, HeatMapUniformAsImageOtherwiseAsCells) {
  SKIP_WITHOUT_GNUPLOT();
  Plot plot;
  plot.title = "sensitivity map";
  plot.x_label = "crank phase (deg)";
  plot.y_label = "site";
  HeatMap map;
  for (int j = 0; j < 12; ++j) map.x.push_back(30.0 * j);
  map.y = {0, 1, 2};
  map.values.resize(3, 12);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 12; ++j) map.values(i, j) = (i + 1) * std::sin(0.5 * j);
  }
  map.value_label = "|J| (rad/mm)";
  map.y_tick_labels = {"L3a", "L5a", "L5b"};
  plot.heat_map = map;
  RenderedPlot r = RenderSvg(plot, PlotOptions{});
  ASSERT_EQ(r.status, PlotStatus::kDrawn) << r.BriefReport();
  EXPECT_NE(r.svg.find("<image"), std::string::npos);
  EXPECT_NE(r.svg.find("data:image/png;base64"), std::string::npos);  // embedded, no file
  for (const char* text : {">L3a<", ">L5b<", ">|J| (rad/mm)<"}) {
    EXPECT_NE(r.svg.find(text), std::string::npos) << text;
  }
  // Non-uniform cells cannot be an image: one filled box per cell instead.
  plot.heat_map->y = {0, 1, 5};
  r = RenderSvg(plot, PlotOptions{});
  ASSERT_EQ(r.status, PlotStatus::kDrawn) << r.BriefReport();
  EXPECT_EQ(r.svg.find("<image"), std::string::npos);
  EXPECT_GE(Count(r.svg, "fill = 'rgb(") + Count(r.svg, "fill=\"rgb(") + Count(r.svg, "fill='rgb("),
            36);
}

TEST_F(PlotTest, MissingGnuplotIsAStatusWithTheReason) {
  PlotOptions options;
  options.gnuplot = (dir_ / "no" / "gnuplot").string();
  RenderedPlot r = RenderSvg(TwoSeries(), options);
  EXPECT_EQ(r.status, PlotStatus::kGnuplotMissing);
  EXPECT_FALSE(r.IsUsable());
  EXPECT_TRUE(r.svg.empty());
  EXPECT_NE(r.reason.find(options.gnuplot), std::string::npos) << r.reason;

  // The default looks gnuplot up on PATH: with a PATH that has no gnuplot it is missing.
  const char* old_path = std::getenv("PATH");
  const std::string saved = old_path != nullptr ? old_path : "";
  ::setenv("PATH", dir_.c_str(), 1);
  r = RenderSvg(TwoSeries(), PlotOptions{});
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_EQ(r.status, PlotStatus::kGnuplotMissing);
  EXPECT_NE(r.reason.find("not found on PATH (" + dir_.string() + ")"), std::string::npos)
      << r.reason;
  EXPECT_NE(r.BriefReport().find("gnuplot_missing: "), std::string::npos);
}

TEST_F(PlotTest, FailingGnuplotIsAStatusCarryingItsMessage) {
  PlotOptions options;
  options.gnuplot = FakeProgram("gnuplot", "echo 'line 3: x range is invalid' >&2\nexit 3");
  const RenderedPlot r = RenderSvg(TwoSeries(), options);
  EXPECT_EQ(r.status, PlotStatus::kGnuplotFailed);
  EXPECT_NE(r.reason.find("exited with status 3"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("x range is invalid"), std::string::npos) << r.reason;
  EXPECT_EQ(r.gnuplot_used, options.gnuplot);

  // Exiting normally without writing the SVG is a failure too.
  options.gnuplot = FakeProgram("quiet", "exit 0");
  EXPECT_EQ(RenderSvg(TwoSeries(), options).status, PlotStatus::kGnuplotFailed);
}

TEST_F(PlotTest, HangingGnuplotIsKilledAtTheTimeout) {
  PlotOptions options;
  // The shell waits for a child: both are in gnuplot's process group and both are killed.
  options.gnuplot = FakeProgram("gnuplot", "sleep 30\necho done");
  options.timeout_s = 0.3;
  const auto start = std::chrono::steady_clock::now();
  const RenderedPlot r = RenderSvg(TwoSeries(), options);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.status, PlotStatus::kTimedOut);
  EXPECT_NE(r.reason.find("did not finish within 0.3 s"), std::string::npos) << r.reason;
  EXPECT_LT(elapsed, 5.0);  // generous: the machine is shared; a hang would be 30 s
}

TEST_F(PlotTest, ConcurrentCallsDoNotShareFiles) {
  SKIP_WITHOUT_GNUPLOT();
  Plot a = TwoSeries(), b = TwoSeries();
  a.title = "first plot";
  b.title = "second plot";
  auto fa = std::async(std::launch::async, [&] { return RenderSvg(a, PlotOptions{}); });
  auto fb = std::async(std::launch::async, [&] { return RenderSvg(b, PlotOptions{}); });
  const RenderedPlot ra = fa.get(), rb = fb.get();
  ASSERT_TRUE(ra.IsUsable() && rb.IsUsable()) << ra.BriefReport() << " / " << rb.BriefReport();
  EXPECT_NE(ra.svg.find(">first plot<"), std::string::npos);
  EXPECT_NE(rb.svg.find(">second plot<"), std::string::npos);
}

TEST_F(PlotTest, NothingFiniteToDrawIsNoData) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Plot plot;
  plot.series = {Series{"diverged", {0, 1, 2}, {nan, nan, nan}}, Series{"empty", {}, {}}};
  PlotOptions options;
  options.gnuplot = (dir_ / "not_needed").string();  // never reached
  const RenderedPlot r = RenderSvg(plot, options);
  EXPECT_EQ(r.status, PlotStatus::kNoData);
  EXPECT_NE(r.reason.find("no finite data"), std::string::npos);
}

TEST_F(PlotTest, NonFiniteValuesAreGapsNotFailures) {
  SKIP_WITHOUT_GNUPLOT();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Plot plot;
  plot.series = {Series{"gappy", {0, 1, 2, 3, 4, 5}, {0, 1, nan, 2, inf, 1}},
                 Series{"all nan", {0, 1}, {nan, nan}}};
  const RenderedPlot r = RenderSvg(plot, PlotOptions{});
  EXPECT_EQ(r.status, PlotStatus::kDrawn) << r.BriefReport();
}

TEST(Plot, InconsistentDescriptionThrowsNamingTheField) {
  Plot plot;
  plot.series = {Series{"lift", {0, 1, 2}, {0, 1}}};
  std::string why;
  EXPECT_FALSE(plot.IsValid(&why));
  EXPECT_EQ(why, "Plot: series[0] 'lift': x has 3 values, y has 2; must match");
  try {
    RenderSvg(plot, PlotOptions{});
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "RenderSvg: " + why);
  }
  plot.series[0].y.push_back(3);
  EXPECT_TRUE(plot.IsValid(&why));
  plot.x_range = std::make_pair(1.0, 1.0);
  EXPECT_FALSE(plot.IsValid(&why));
  EXPECT_NE(why.find("x_range = [1, 1]"), std::string::npos) << why;
  plot.x_range.reset();
  plot.heat_map = HeatMap{{0, 1}, {0}, MatrixX::Zero(2, 2), "", {}};
  EXPECT_FALSE(plot.IsValid(&why));
  EXPECT_NE(why.find("must be ny × nx = 1 × 2"), std::string::npos) << why;
  plot.heat_map = HeatMap{{0, 0}, {0}, MatrixX::Zero(1, 2), "", {}};
  EXPECT_FALSE(plot.IsValid(&why));
  EXPECT_NE(why.find("strictly increasing"), std::string::npos) << why;
  plot.heat_map.reset();
  plot.width_px = 10;
  EXPECT_FALSE(plot.IsValid(&why));
  EXPECT_EQ(why, "Plot: width_px = 10, must be in [100, 4000]");

  PlotOptions options;
  options.timeout_s = 0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_EQ(why, "PlotOptions: field 'timeout_s': must be > 0, got 0");
}

TEST(Plot, StyleNamesRoundTrip) {
  for (SeriesStyle s : {SeriesStyle::kLines, SeriesStyle::kPoints, SeriesStyle::kLinesPoints}) {
    EXPECT_EQ(SeriesStyleFromString(ToString(s)), s);
  }
  try {
    SeriesStyleFromString("dots");
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "series style 'dots' is not one of: lines, points, linespoints");
  }
  EXPECT_EQ(ToString(PlotStatus::kGnuplotMissing), "gnuplot_missing");
}

TEST(Plot, GnuplotQuoteKeepsTextInsideOneLiteral) {
  EXPECT_EQ(GnuplotQuote("it's"), "'it''s'");
  EXPECT_EQ(GnuplotQuote("a\nb\tc"), "'a b c'");
  EXPECT_EQ(GnuplotQuote("\\n \"x\""), "'\\n \"x\"'");  // no escapes inside '...'
}

TEST(Plot, FindProgramChecksPathsAndPath) {
  EXPECT_EQ(FindProgram("/bin/sh"), std::optional<std::string>("/bin/sh"));
  EXPECT_FALSE(FindProgram("/nonexistent/program"));
  EXPECT_FALSE(FindProgram("/etc"));  // a directory is not a program
  EXPECT_TRUE(FindProgram("sh"));
  EXPECT_FALSE(FindProgram("primer-no-such-program"));
}

}  // namespace
}  // namespace primer::report
