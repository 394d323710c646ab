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
                           "--sites", "L3b,L5a,L5b,L6", "--side", "both", "--out", Path("o")});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(Read(Path("o/sensitivity.json")));
  ASSERT_EQ(j["sites"].size(), 8u);
  std::vector<int> ranks;
  double previous_work = 0.0;
  for (const auto& s : j["sites"]) {
    for (const char* key :
         {"site", "side", "class", "authority_nm_per_mm", "stroke_needed_mm", "peak_force_n",
          "work_j", "stiffness_needed_npmm", "hold_power_w", "move_power_w", "linearity",
          "feasible", "rank", "verdict", "large_signal", "gait_rms_rad_per_mm",
          "roll_moment_per_mm", "load_rms_n", "paper_site"}) {
      EXPECT_TRUE(s.contains(key)) << key;
    }
    EXPECT_FALSE(s.contains("power_w")) << "the v_ref power is gone";
    if (!s["rank"].is_null()) {
      EXPECT_TRUE(s["feasible"].get<bool>());
      EXPECT_GE(s["work_j"].get<double>(), previous_work) << "ranked by work, lowest first";
      previous_work = s["work_j"].get<double>();
      ranks.push_back(s["rank"].get<int>());
    }
    EXPECT_EQ(s["large_signal"].size(), 11u);
  }
  // Ranked sites come first, numbered 1, 2, ...
  for (std::size_t i = 0; i < ranks.size(); ++i) EXPECT_EQ(ranks[i], static_cast<int>(i) + 1);
  EXPECT_DOUBLE_EQ(j["reference_condition"]["forward_speed_mps"].get<double>(), 2.08);
  EXPECT_EQ(j["reference_condition"]["label"], "wind tunnel, body held");
  EXPECT_GT(j["requirement"]["roll_moment_nm"].get<double>(), 0.0);
  EXPECT_EQ(j["actuator"]["name"], "micro_servo");
  EXPECT_TRUE(j["definitions"].contains("work_per_correction"));
  EXPECT_GE(j["robustness"].size(), 3u);
  // The plant's other two circulation demand laws are screened (not only stated), each with a
  // rank entry per site.
  int demand_laws = 0;
  for (const auto& v : j["robustness"]) {
    const std::string name = v["name"];
    if (name.rfind("demand ", 0) != 0) continue;
    ++demand_laws;
    EXPECT_NE(name, "demand quasi_steady_lift") << "the plant's own law is the run itself";
    EXPECT_EQ(v["sites"].size(), 8u) << name;
  }
  EXPECT_EQ(demand_laws, 2);
  // The report says where each paper site stands by W_k and what keeps it out of the ranking.
  const std::string page = Read(Path("o/report.html"));
  for (const char* site : {"L3b (left)", "L5a (left)", "L5b (right)"}) {
    EXPECT_NE(page.find(std::string("Paper site ") + site + ": "), std::string::npos) << site;
  }
  EXPECT_NE(page.find("joint length sites by W_k alone"), std::string::npos);
  EXPECT_NE(j["reference_condition"]["lift_law"].get<std::string>().find("quasi_steady_lift"),
            std::string::npos);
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
  EXPECT_EQ(header.rfind("site,side,unit,class,moves,feasible,rank,rank_angle,authority_nm_per_mm,",
                         0),
            0u)
      << header;
  int rows = 0;
  while (std::getline(lines, row)) ++rows;
  EXPECT_EQ(rows, 8);

  const std::string html = Read(Path("o/report.html"));
  for (const char* text : {"Work per correction W_k = s_k * F_hat_k", "What to build",
                           "class=\"linkage-drawing\"", "data-site=\"L5b\"", "Every site&#39;s verdict",
                           "Large signal", "Wingtip path, L5a (left)", "Robustness",
                           "class=\"site-phase-map\"", "wind tunnel, body held"}) {
    EXPECT_NE(html.find(text), std::string::npos) << text;
  }
  EXPECT_NE(r.out.find("paper site L5b"), std::string::npos) << r.out;
}

TEST_F(SensitivityCommand, ActuatorClassAndRequirementAreOptions) {
  const Result r = Primer({"sensitivity", "--sites", "L5b,L6", "--actuator", "voice_coil",
                           "--requirement", "0.002", "--no-robustness",
                           "--large-signal-points", "0", "--out", Path("o")});
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(Read(Path("o/sensitivity.json")));
  EXPECT_EQ(j["actuator"]["name"], "voice_coil");
  EXPECT_DOUBLE_EQ(j["requirement"]["roll_moment_nm"].get<double>(), 0.002);
  EXPECT_EQ(j["robustness"].size(), 0u);
  for (const auto& s : j["sites"]) {
    EXPECT_EQ(s["large_signal"].size(), 0u);
    // The voice coil's 5 N rated force is below both sites' peak force.
    EXPECT_FALSE(s["feasible"].get<bool>()) << s["site"];
  }
  const Result bad = Primer({"sensitivity", "--actuator", Path("missing.yaml"), "--out", Path("p")});
  EXPECT_EQ(bad.code, 2);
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
      {"sensitivity", "--requirement", "-1", "--out", Path("o")},
      {"sensitivity", "--large-signal-points", "1", "--out", Path("o")},
      {"sensitivity", "--roll-rate", "0", "--out", Path("o")},
      {"sensitivity", "--reference", "trimmed", "--out", Path("o")},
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
