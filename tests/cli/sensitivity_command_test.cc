#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "cli_test_util.h"

namespace primer::cli {
namespace {

namespace fs = std::filesystem;

using test_util::Primer;
using test_util::Read;
using test_util::Result;

class SensitivityCommand : public test_util::CommandTest {
 protected:
};

TEST_F(SensitivityCommand, WritesJsonCsvAndReportForThePaperSitesOnBothSides) {
  const Result r = Primer({"sensitivity", "--mechanism", "aerobat", "--plant", "aerobat",
                           "--sites", "L3b,L5a,L5b", "--side", "both", "--out", Path("o")});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(Read(Path("o/sensitivity.json")));
  ASSERT_EQ(j["sites"].size(), 6u);
  std::set<int> ranks;
  for (const auto& s : j["sites"]) {
    for (const char* key :
         {"site", "side", "gait_rms_rad_per_mm", "tip_path_rms_mm_per_mm", "lift_per_mm",
          "thrust_per_mm", "roll_moment_per_mm", "pitch_moment_per_mm", "yaw_moment_per_mm",
          "load_rms_n", "power_w", "score_roll_per_w", "score_gait_per_w", "linear_range_mm",
          "rank"}) {
      EXPECT_TRUE(s.contains(key)) << key;
    }
    ranks.insert(s["rank"].get<int>());
    EXPECT_GT(s["power_w"].get<double>(), 0.0);
    EXPECT_TRUE(s["paper_site"].get<bool>());
  }
  EXPECT_EQ(ranks, (std::set<int>{1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(j["sites"][0]["rank"], 1);
  EXPECT_DOUBLE_EQ(j["reference_condition"]["forward_speed_mps"].get<double>(), 2.08);
  EXPECT_NEAR(j["reference_condition"]["pitch_deg"].get<double>(), 16.0, 1e-12);
  EXPECT_TRUE(j.contains("units"));
  EXPECT_TRUE(j["definitions"].contains("primer_load"));
  // Mirror: a site's left and right roll sensitivities have opposite signs.
  double roll_left = 0, roll_right = 0;
  for (const auto& s : j["sites"]) {
    if (s["site"] != "L3b") continue;
    (s["side"] == "left" ? roll_left : roll_right) = s["roll_moment_per_mm"].get<double>();
  }
  EXPECT_NE(roll_left, 0.0);
  EXPECT_NEAR(roll_right, -roll_left, 1e-12 * std::abs(roll_left));

  const std::string csv = Read(Path("o/sensitivity.csv"));
  std::istringstream lines(csv);
  std::string header, row;
  std::getline(lines, header);
  EXPECT_EQ(header.rfind("site,side,unit,gait_rms_rad_per_mm,tip_path_rms_mm_per_mm,", 0), 0u)
      << header;
  int rows = 0;
  while (std::getline(lines, row)) ++rows;
  EXPECT_EQ(rows, 6);

  const std::string html = Read(Path("o/report.html"));
  for (const char* text : {"Primer load F_k(phi) = -J_k(phi)^T Q(phi)", "Ranking",
                           "Where the paper&#39;s sites stand", "Sensitivity map",
                           "Wingtip path", "L5a (left) ranks"}) {
    EXPECT_NE(html.find(text), std::string::npos) << text;
  }
}

TEST_F(SensitivityCommand, BadSiteNamesExit2NamingThemAndTheValidOnes) {
  const Result r =
      Primer({"sensitivity", "--sites", "L3b,Lfoo,L99", "--out", Path("o")});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("'Lfoo'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'L99'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("valid sites"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("L5b"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(Path("o/sensitivity.json")));
}

TEST_F(SensitivityCommand, BadOptionsExit2) {
  const std::vector<std::vector<std::string>> cases = {
      {"sensitivity", "--side", "up", "--out", Path("o")},
      {"sensitivity", "--samples", "4", "--out", Path("o")},
      {"sensitivity", "--control-period", "0", "--out", Path("o")},
      {"sensitivity", "--bogus", "--out", Path("o")},
      {"sensitivity", "positional", "--out", Path("o")},
      {"sensitivity", "--sites", "L3b"},
      {"sensitivity", "--plant", Path("missing.yaml"), "--out", Path("o")},
      {"sensitivity", "--mechanism", Path("missing.yaml"), "--out", Path("o")},
  };
  for (const auto& args : cases) {
    const Result r = Primer(args);
    EXPECT_EQ(r.code, 2) << args[1] << ": " << r.err;
    EXPECT_NE(r.err.find("error:"), std::string::npos) << args[1];
  }
  const Result side = Primer(cases[0]);
  EXPECT_NE(side.err.find("--side = 'up'"), std::string::npos) << side.err;
}

TEST_F(SensitivityCommand, HelpRangesAreTrue) {
  const std::string help = Primer({"sensitivity", "--help"}).out;
  EXPECT_NE(help.find("samples per crank cycle, in [16, 100000]"), std::string::npos) << help;
  // Each bound passes validation (the run then stops at the unknown site, after it)...
  for (const char* ok : {"16", "100000"}) {
    const Result r =
        Primer({"sensitivity", "--samples", ok, "--sites", "L99", "--out", Path("o")});
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("L99"), std::string::npos) << ok << ": " << r.err;
    EXPECT_EQ(r.err.find("--samples"), std::string::npos) << ok << ": " << r.err;
  }
  // ...and just past it is rejected.
  for (const char* bad : {"15", "100001", "10000000"}) {
    const Result r = Primer({"sensitivity", "--samples", bad, "--out", Path("o")});
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(std::string("--samples = ") + bad + ", must be in [16, 100000]"),
              std::string::npos)
        << r.err;
  }
  EXPECT_FALSE(fs::exists(Path("o")));
}

TEST_F(SensitivityCommand, AbsurdPlantValuesAreRejectedAsInSimulate) {
  const std::string original =
      Read(std::string(PRIMER_SOURCE_DIR) + "/studies/plants/aerobat.yaml");
  struct Case {
    std::string from, to, expect;
  };
  for (const Case& c : {Case{"forward_speed_mps: 2.08", "forward_speed_mps: 1e300",
                             "initial.forward_speed_mps': must be within +-100"},
                        Case{"gravity_mps2: 9.81", "gravity_mps2: 0",
                             "gravity_mps2': must be > 0"}}) {
    std::string text = original;
    ASSERT_NE(text.find(c.from), std::string::npos) << c.from;
    text.replace(text.find(c.from), c.from.size(), c.to);
    const std::string plant = Write("p.yaml", text);
    for (const std::string command : {"sensitivity", "simulate"}) {
      const Result r = Primer({command, "--plant", plant, "--out", Path("o")});
      EXPECT_EQ(r.code, 2) << command << ": " << r.err;
      EXPECT_NE(r.err.find(c.expect), std::string::npos) << command << ": " << r.err;
    }
  }
  EXPECT_FALSE(fs::exists(Path("o")));
}

TEST_F(SensitivityCommand, HelpExits0) {
  const Result r = Primer({"sensitivity", "--help"});
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("--sites"), std::string::npos);
  EXPECT_NE(r.out.find("--side"), std::string::npos);
}

}  // namespace
}  // namespace primer::cli
