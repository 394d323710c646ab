#include "report/sensitivity_report.h"

#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "plant/plant_io.h"

namespace primer::report {
namespace {

using sensitivity::ParseSites;
using sensitivity::SensitivityModel;
using sensitivity::SensitivityOptions;
using sensitivity::SensitivityResult;
using sensitivity::Side;

const SensitivityModel& Model() {
  static const plant::PlantModel plant(plant::LoadPlant("aerobat"));
  static const SensitivityModel model(plant);
  return model;
}

const SensitivityResult& AllSites() {
  static const SensitivityResult r = [] {
    SensitivityResult out;
    SensitivityOptions o;
    o.large_signal_points = 3;
    EXPECT_TRUE(ScreenSites(Model(), ParseSites(Model().linkage(), "all", {Side::kLeft}), o, &out)
                    .IsUsable());
    return out;
  }();
  return r;
}

// Every <line ...> element of class site-arrow, as its attribute map.
std::vector<std::map<std::string, std::string>> SiteArrows(const std::string& svg) {
  std::vector<std::map<std::string, std::string>> out;
  const std::regex line("<line ([^>]*)>");
  const std::regex attr("([a-z0-9-]+)=\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), line); it != std::sregex_iterator();
       ++it) {
    const std::string attrs = (*it)[1];
    std::map<std::string, std::string> m;
    for (auto a = std::sregex_iterator(attrs.begin(), attrs.end(), attr);
         a != std::sregex_iterator(); ++a) {
      m[(*a)[1]] = (*a)[2];
    }
    if (m["class"].rfind("site-arrow", 0) == 0) out.push_back(std::move(m));
  }
  return out;
}

TEST(LinkageSvg, OneArrowPerSiteThatMovesAJointWithThePaperSitesMarked) {
  const SensitivityResult& r = AllSites();
  const std::string svg = LinkageSvg(r);
  ASSERT_EQ(svg.rfind("<svg", 0), 0u);
  const auto arrows = SiteArrows(svg);
  // Every parameter except the two in no joint point (L7a: plant only; Ltip: the drawn tip).
  std::set<std::string> expected;
  for (const auto& s : r.sites) {
    if (s.name != "L7a" && s.name != "Ltip") expected.insert(s.name);
  }
  std::set<std::string> drawn, paper;
  for (const auto& a : arrows) {
    EXPECT_TRUE(drawn.insert(a.at("data-site")).second) << "two arrows for " << a.at("data-site");
    EXPECT_EQ(a.at("data-side"), "left");
    if (a.at("class") == "site-arrow paper") paper.insert(a.at("data-site"));
    // An arrow has length and a colour.
    EXPECT_TRUE(a.at("x1") != a.at("x2") || a.at("y1") != a.at("y2")) << a.at("data-site");
    EXPECT_EQ(a.at("stroke").size(), 7u) << a.at("stroke");
  }
  EXPECT_EQ(drawn, expected);
  EXPECT_EQ(paper, (std::set<std::string>{"L3b", "L5a", "L5b"}));
}

TEST(LinkageSvg, ArrowsPointAlongPlusP) {
  // L4 lengthens rod 4: its arrow at the rocker pin points from the coupler pin away.
  const SensitivityResult& r = AllSites();
  for (const auto& a : r.drawing.arrows) {
    const auto& s = r.sites[a.site];
    if (s.name != "L4") continue;
    const Vector2d rod = r.drawing.links[3][1] - r.drawing.links[3][0];  // rod4: coupler -> rocker
    EXPECT_GT(a.direction.dot(rod), 0.99 * a.direction.norm() * rod.norm());
    EXPECT_NEAR(a.direction.norm(), 1e-3, 1e-9) << "1 mm of +p moves the pin 1 mm";
    return;
  }
  FAIL() << "no arrow for L4";
}

TEST(SensitivityHtmlReport, HasTheDrawingVerdictsNamedBarsAndADiscreteMap) {
  const SensitivityResult& r = AllSites();
  sensitivity::SensitivitySummary summary;
  summary.termination = Termination::kConverged;
  const HtmlReport page = SensitivityHtmlReport(Model(), r, summary, SensitivityOptions{}, {});
  HtmlReportOptions o;
  o.plot.gnuplot = "/nonexistent/gnuplot";  // the hand-drawn SVGs do not need it
  const std::string html = page.Render(o, nullptr);
  EXPECT_NE(html.find("class=\"linkage-drawing\""), std::string::npos);
  EXPECT_EQ(SiteArrows(html).size(), r.sites.size() - 2);
  // Bars: one label per site, in both charts.
  int labels = 0;
  for (auto at = html.find("class=\"bar-label\""); at != std::string::npos;
       at = html.find("class=\"bar-label\"", at + 1)) {
    ++labels;
  }
  EXPECT_EQ(labels, 2 * static_cast<int>(r.sites.size()));
  EXPECT_NE(html.find("class=\"site-phase-map\""), std::string::npos);
  EXPECT_NE(html.find("shape-rendering=\"crispEdges\""), std::string::npos);
  for (const auto& s : r.sites) {
    EXPECT_NE(html.find(HtmlEscape(s.verdict)), std::string::npos) << s.name;
  }
  EXPECT_NE(html.find("M_req = I_xx * w0 * f"), std::string::npos);
}

}  // namespace
}  // namespace primer::report
