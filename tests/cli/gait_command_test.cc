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

TEST_F(GaitCommand, InfeasibleRunRemovesAnEarlierGaitTableBesideItsSummary) {
  ASSERT_EQ(Primer({"gait", "--out", Path("g.csv")}).code, 0);
  ASSERT_TRUE(fs::exists(Path("g.csv")));
  std::string text = FourBar();
  text.replace(text.find("a: {value: 20"), 13, "a: {value: 40");
  text.replace(text.find("c: {value: 45"), 13, "c: {value: 35");
  text.replace(text.find("reference_crank_deg: 0"), 22, "reference_crank_deg: 180");
  const Result r = Primer({"gait", "--mechanism", Write("m.yaml", text), "--out", Path("g.csv"),
                           "--summary", Path("s.json")});
  EXPECT_EQ(r.code, 2);
  EXPECT_FALSE(fs::exists(Path("g.csv"))) << "the previous run's table sits beside 'infeasible'";
  EXPECT_NE(r.err.find("removed the earlier gait table"), std::string::npos) << r.err;
}

TEST_F(GaitCommand, HelpRangesAreTrue) {
  const std::string help = Primer({"gait", "--help"}).out;
  EXPECT_NE(help.find("samples per cycle, in [2, 1000000]"), std::string::npos) << help;
  EXPECT_NE(help.find("in (0, 1000]"), std::string::npos) << help;
  // Each bound passes validation (the run then stops at the unknown parameter, after it)...
  for (const std::vector<std::string>& ok :
       {std::vector<std::string>{"--samples", "2"}, {"--samples", "1000000"},
        {"--frequency", "1000"}, {"--frequency", "1e-300"}}) {
    std::vector<std::string> args = {"gait", "--set", "L9=1"};
    args.insert(args.end(), ok.begin(), ok.end());
    const Result r = Primer(args);
    EXPECT_NE(r.err.find("has no parameter 'L9'"), std::string::npos) << ok[1] << ": " << r.err;
  }
  // ...and just past it is rejected, naming the option.
  for (const std::vector<std::string>& bad :
       {std::vector<std::string>{"--samples", "1"}, {"--samples", "1000001"},
        {"--frequency", "1000.001"}, {"--frequency", "0"}, {"--frequency", "1e160"}}) {
    std::vector<std::string> args = {"gait"};
    args.insert(args.end(), bad.begin(), bad.end());
    const Result r = Primer(args);
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find(bad[0] + " = "), std::string::npos) << bad[1] << ": " << r.err;
  }
}

TEST_F(GaitCommand, SetUsesTheOneNumberGrammarAndRejectsDuplicates) {
  Result r = Primer({"gait", "--set", "L3b=0x10"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("'0x10' is not a finite number"), std::string::npos) << r.err;
  r = Primer({"gait", "--set", "L3b=12", "--set", "L3b=13"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--set sets 'L3b' twice"), std::string::npos) << r.err;
}

TEST_F(GaitCommand, InputMessagesNameDirectoriesAndDoNotEchoWholeFiles) {
  fs::create_directories(Path("d"));
  Result r = Primer({"gait", "--mechanism", Path("d")});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("is a directory, not a file"), std::string::npos) << r.err;
  std::string csv = "crank_deg,a,b,c\n";
  for (int i = 0; i < 20000; ++i) csv += "1,2,3,4\n";
  r = Primer({"gait", "--mechanism", Write("g.csv", csv)});
  EXPECT_EQ(r.code, 2);
  EXPECT_LT(r.err.size(), 600u) << r.err.substr(0, 600);
  EXPECT_NE(r.err.find("...' (160015 characters)"), std::string::npos) << r.err.substr(0, 600);
  EXPECT_NE(r.err.find("got 'crank_deg,a,b,c 1,2,3,4"), std::string::npos) << r.err.substr(0, 600);
  r = Primer({"gait", "--mechanism", "/dev/zero"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("larger than 16 MiB"), std::string::npos) << r.err;
}

TEST_F(GaitCommand, ANonFiniteExpressionIsBlamedOnItsLineAndColumn) {
  std::string text = Read(std::string(PRIMER_SOURCE_DIR) + "/studies/mechanisms/aerobat.yaml");
  const std::string from = "lever_pin: [L2a, 0]";
  ASSERT_NE(text.find(from), std::string::npos);
  for (const std::string expression : {"L2a * sqrt(0 - 1)", "L2a * (L1 / (L1 - L1))"}) {
    std::string edited = text;
    edited.replace(edited.find(from), from.size(), "lever_pin: [L2a, \"" + expression + "\"]");
    const Result r = Primer({"gait", "--mechanism", Write("m.yaml", edited)});
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("m.yaml:64:50: field 'links.coupler.points.lever_pin[1]': expression '" +
                         expression + "' is not finite"),
              std::string::npos)
        << r.err;
    EXPECT_EQ(r.err.find("dyad"), std::string::npos) << r.err;
  }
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
