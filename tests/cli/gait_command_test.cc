#include <cmath>
#include <filesystem>
#include <fstream>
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

class GaitCommand : public test_util::CommandTest {
 protected:
  static std::string FourBar() {
    return Read(std::string(PRIMER_SOURCE_DIR) + "/tests/linkage/data/fourbar.yaml");
  }
};

TEST_F(GaitCommand, AerobatWritesCsvAndSummaryAsSpecified) {
  const Result r = Primer({"gait", "--mechanism", "aerobat", "--out", Path("g.csv"),
                           "--summary", Path("s.json"), "--samples", "72"});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string csv = Read(Path("g.csv"));
  std::istringstream lines(csv);
  std::string header;
  std::getline(lines, header);
  EXPECT_EQ(header.rfind("crank_deg,coupler_deg,shoulder_deg,", 0), 0u) << header;
  for (const char* column : {",distal_deg", ",elbow_deg", ",shoulder_rate_deg_s"}) {
    EXPECT_NE(header.find(column), std::string::npos) << column;
  }
  // Samples start at -90 deg and step forward by 360/72 = 5 deg.
  std::string row;
  int count = 0;
  while (std::getline(lines, row)) {
    EXPECT_NEAR(std::stod(row.substr(0, row.find(','))), -90.0 + 5.0 * count, 1e-9);
    ++count;
  }
  EXPECT_EQ(count, 72);
  const auto s = nlohmann::json::parse(Read(Path("s.json")));
  for (const char* joint : {"shoulder", "distal", "elbow"}) {
    ASSERT_TRUE(s["joints"].contains(joint)) << joint;
    EXPECT_LT(s["joints"][joint]["min"].get<double>(), s["joints"][joint]["max"].get<double>());
  }
  EXPECT_LT(s["max_loop_residual_m"].get<double>(), 1e-12);
  EXPECT_GT(s["min_transmission_angle_deg"].get<double>(), 0.0);
  EXPECT_EQ(s["status"], "converged");
}

TEST_F(GaitCommand, SetChangesTheGait) {
  ASSERT_EQ(Primer({"gait", "--summary", Path("a.json")}).code, 0);
  ASSERT_EQ(Primer({"gait", "--set", "L3b=12", "--summary", Path("b.json")}).code, 0);
  const auto a = nlohmann::json::parse(Read(Path("a.json")));
  const auto b = nlohmann::json::parse(Read(Path("b.json")));
  EXPECT_GT(std::abs(a["joints"]["shoulder"]["max"].get<double>() -
                     b["joints"]["shoulder"]["max"].get<double>()),
            0.5);
  EXPECT_EQ(b["parameters"]["L3b"]["value"].get<double>(), 12.0);
}

TEST_F(GaitCommand, MechanismThatCannotCloseExits2NamingDyadAndAngle) {
  std::string text = FourBar();
  text.replace(text.find("a: {value: 20"), 13, "a: {value: 40");
  text.replace(text.find("c: {value: 45"), 13, "c: {value: 35");
  text.replace(text.find("reference_crank_deg: 0"), 22, "reference_crank_deg: 180");
  const Result r = Primer({"gait", "--mechanism", Write("m.yaml", text), "--out", Path("g.csv"),
                           "--summary", Path("s.json")});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("dyad coupler-rocker"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("cannot close at crank angle"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(Path("g.csv")));  // no half result
  const auto s = nlohmann::json::parse(Read(Path("s.json")));
  EXPECT_EQ(s["status"], "infeasible");
}

TEST_F(GaitCommand, BadInputsExit2WithFileLineAndKey) {
  struct Case {
    std::string edit_from, edit_to, expect;
  };
  const std::vector<Case> cases = {
      {"b: {value: 60, unit: mm", "b: {value: 60, unit: [mm", "m.yaml:"},                 // YAML
      {"  a: {value: 20, unit: mm, description: crank}",
       "  a: {value: 20, unit: mm, descripton: crank}", "field 'parameters.a.descripton'"},  // key
      {"tip: [a, 0]", "tip: [aa, 0]", "unknown parameter 'aa'"},                             // name
      {"d: {value: 50, unit: mm", "d: {value: fifty, unit: mm", "expected a finite number"},
  };
  for (const Case& c : cases) {
    std::string text = FourBar();
    const auto at = text.find(c.edit_from);
    ASSERT_NE(at, std::string::npos) << c.edit_from;
    text.replace(at, c.edit_from.size(), c.edit_to);
    const Result r = Primer({"gait", "--mechanism", Write("m.yaml", text)});
    EXPECT_EQ(r.code, 2) << c.expect;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("m.yaml:"), std::string::npos) << r.err;
  }
  // The line of the misspelled key is named.
  std::string text = FourBar();
  text.replace(text.find("  a: {value: 20, unit: mm, description: crank}"), 46,
               "  a: {value: 20, unit: mm, descripton: crank}");
  EXPECT_NE(Primer({"gait", "--mechanism", Write("m.yaml", text)}).err.find("m.yaml:4:"),
            std::string::npos);
}

TEST_F(GaitCommand, BadOptionsExit2) {
  Result r = Primer({"gait", "--set", "L9=3"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("has no parameter 'L9'"), std::string::npos) << r.err;
  r = Primer({"gait", "--samples-per-cycle", "3"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("samples-per-cycle"), std::string::npos) << r.err;
  r = Primer({"gait", "--samples", "1"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--samples = 1, must be in [2, 1000000]"), std::string::npos) << r.err;
  r = Primer({"gait", "--samples", "many"});
  EXPECT_EQ(r.code, 2);
  r = Primer({"gait", "--frequency", "-1"});
  EXPECT_EQ(r.code, 2);
  r = Primer({"gait", "--mechanism", "/nonexistent.yaml"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("cannot open mechanism file '/nonexistent.yaml'"), std::string::npos);
  r = Primer({"gait", "extra"});
  EXPECT_EQ(r.code, 2);
  r = Primer({"fly"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown command 'fly'"), std::string::npos);
}

TEST_F(GaitCommand, HelpExits0) {
  const Result r = Primer({"gait", "--help"});
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("--mechanism"), std::string::npos);
  EXPECT_EQ(Primer({"--help"}).code, 0);
}

}  // namespace
}  // namespace primer::cli
