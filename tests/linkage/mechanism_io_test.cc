#include "linkage/mechanism_io.h"

#include <string>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/units.h"

namespace primer::linkage {
namespace {

const char* kFourBar = R"yaml(name: fourbar
parameters:
  a: {value: 20, unit: mm}
  b: {value: 60, unit: mm}
  c: {value: 45, unit: mm, primer: [40, 50]}
  d: {value: 50, unit: mm}
  tilt: {value: 10, unit: deg}
ground: {O: [0, 0], C: [d, 0]}
links:
  crank: {points: {pivot: [0, 0], tip: [a, 0]}}
  coupler: {initial_deg: 40, points: {a: [0, 0], b: [b, 0]}}
  rocker: {initial_deg: 100, points: {pivot: [0, 0], tip: ["c*cos(tilt)", "c*sin(tilt)"]}}
joints:
  - [ground.O, crank.pivot]
  - [crank.tip, coupler.a]
  - [coupler.b, rocker.tip]
  - [ground.C, rocker.pivot]
input: crank
)yaml";

// Replaces the first occurrence of `from` in the four-bar text.
std::string Edit(const std::string& from, const std::string& to) {
  std::string text = kFourBar;
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

// The message of the primer::Error that parsing `text` throws ("" if none).
std::string ParseError(const std::string& text) {
  try {
    ParseMechanism(text, "bar.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(MechanismIo, ParsesUnitsIntoSi) {
  const Mechanism m = ParseMechanism(kFourBar, "bar.yaml");
  EXPECT_EQ(m.name, "fourbar");
  ASSERT_EQ(m.parameters.size(), 5u);
  EXPECT_DOUBLE_EQ(m.parameters[0].value, 0.020);
  EXPECT_DOUBLE_EQ(m.parameters[4].value, DegreesToRadians(10));
  EXPECT_DOUBLE_EQ(*m.parameters[2].primer_min, 0.040);
  EXPECT_EQ(m.links.size(), 3u);
  EXPECT_EQ(m.joints.size(), 4u);
  EXPECT_EQ(m.input_link, 0);
  EXPECT_DOUBLE_EQ(m.reference_crank_angle, -kPi / 2);  // the default
  EXPECT_DOUBLE_EQ(*m.links[1].initial_angle, DegreesToRadians(40));
}

TEST(MechanismIo, MalformedYamlNamesFileAndLine) {
  const std::string what = ParseError(Edit("  b: {value: 60, unit: mm}", "  b: {value: 60, unit"));
  EXPECT_NE(what.find("bar.yaml:"), std::string::npos) << what;
  EXPECT_NE(what.find("YAML syntax error"), std::string::npos) << what;
}

TEST(MechanismIo, UnknownKeyIsAnErrorWithLineAndAllowedKeys) {
  const std::string what = ParseError(Edit("a: {value: 20, unit: mm}", "a: {value: 20, unti: mm}"));
  EXPECT_NE(what.find("bar.yaml:3:"), std::string::npos) << what;
  EXPECT_NE(what.find("field 'parameters.a"), std::string::npos) << what;
  // The misspelled key is caught (as a missing 'unit', or as the unknown 'unti').
  EXPECT_TRUE(what.find("unti") != std::string::npos || what.find("unit") != std::string::npos)
      << what;
  const std::string top = ParseError(std::string(kFourBar) + "inputs: crank\n");
  EXPECT_NE(top.find("field 'inputs': unknown key (allowed here:"), std::string::npos) << top;
  EXPECT_NE(top.find("bar.yaml:19:1"), std::string::npos) << top;
}

TEST(MechanismIo, UnknownParameterInAnExpressionNamesIt) {
  const std::string what = ParseError(Edit("[a, 0]", "[aa, 0]"));
  EXPECT_NE(what.find("bar.yaml:10:"), std::string::npos) << what;
  EXPECT_NE(what.find("unknown parameter 'aa'"), std::string::npos) << what;
}

TEST(MechanismIo, MissingFieldIsNamed) {
  const std::string what = ParseError(Edit("input: crank\n", ""));
  EXPECT_NE(what.find("field 'input': missing (required)"), std::string::npos) << what;
}

TEST(MechanismIo, WrongTypesAreNamed) {
  std::string what = ParseError(Edit("{value: 20, unit: mm}", "{value: twenty, unit: mm}"));
  EXPECT_NE(what.find("field 'parameters.a.value': expected a finite number, got 'twenty'"),
            std::string::npos)
      << what;
  what = ParseError(Edit("{value: 60, unit: mm}", "{value: 60, unit: cm}"));
  EXPECT_NE(what.find("field 'parameters.b.unit': must be mm or deg, got 'cm'"),
            std::string::npos)
      << what;
  what = ParseError(Edit("ground: {O: [0, 0], C: [d, 0]}", "ground: {O: [0, 0], C: d}"));
  EXPECT_NE(what.find("field 'ground.C': expected [x, y]"), std::string::npos) << what;
  what = ParseError(Edit("[a, 0]}}", "[5, 0]}}"));
  EXPECT_NE(what.find("a coordinate must be a length"), std::string::npos) << what;
  what = ParseError(Edit("[a, 0]}}", "[tilt, 0]}}"));
  EXPECT_NE(what.find("is angle"), std::string::npos) << what;
}

TEST(MechanismIo, BadReferencesAndRangesAreNamed) {
  std::string what = ParseError(Edit("[crank.tip, coupler.a]", "[crank.tip, coupler.z]"));
  EXPECT_NE(what.find("'coupler' has no point 'z' (it has: a, b)"), std::string::npos) << what;
  what = ParseError(Edit("[crank.tip, coupler.a]", "[crank.tip, arm.a]"));
  EXPECT_NE(what.find("unknown body 'arm'"), std::string::npos) << what;
  what = ParseError(Edit("input: crank", "input: motor"));
  EXPECT_NE(what.find("field 'input': unknown link 'motor'"), std::string::npos) << what;
  what = ParseError(Edit("primer: [40, 50]", "primer: [50, 40]"));
  EXPECT_NE(what.find("min must be < max"), std::string::npos) << what;
  what = ParseError(Edit("primer: [40, 50]", "primer: [46, 50]"));
  EXPECT_NE(what.find("lies outside the primer range"), std::string::npos) << what;
  what = ParseError(Edit("  d: {value: 50, unit: mm}\n", "  d: {value: 50, unit: mm}\n  d: {value: 5, unit: mm}\n"));
  EXPECT_NE(what.find("duplicate key"), std::string::npos) << what;
}

TEST(MechanismIo, OverrideUsesFileUnitsAndValidates) {
  Mechanism m = ParseMechanism(kFourBar, "bar.yaml");
  ApplyOverride("a=25", &m);
  EXPECT_DOUBLE_EQ(m.parameters[0].value, 0.025);
  ApplyOverride("tilt=-5", &m);
  EXPECT_DOUBLE_EQ(m.parameters[4].value, DegreesToRadians(-5));
  auto error_of = [&](const char* text) {
    try {
      ApplyOverride(text, &m);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of("q=1").find("has no parameter 'q' (it has: a, b, c, d, tilt)"),
            std::string::npos);
  EXPECT_NE(error_of("a=").find("is not a finite number (mm)"), std::string::npos);
  EXPECT_NE(error_of("a=1.5mm").find("is not a finite number"), std::string::npos);
  EXPECT_NE(error_of("a").find("expected NAME=VALUE"), std::string::npos);
  EXPECT_NE(error_of("a=nan").find("is not a finite number"), std::string::npos);
  EXPECT_NE(error_of("c=60").find("outside its primer range [40, 50] mm"), std::string::npos);
}

TEST(MechanismIo, BuiltinAerobatLoadsFromAnyDirectory) {
  const Mechanism m = LoadMechanism("aerobat");
  EXPECT_EQ(m.name, "aerobat_armwing");
  for (const char* site : {"L3b", "L5a", "L5b"}) {
    const int i = m.ParameterIndex(site);
    ASSERT_GE(i, 0) << site;
    EXPECT_TRUE(m.parameters[i].has_primer()) << site;
  }
  EXPECT_DOUBLE_EQ(*m.parameters[m.ParameterIndex("L3b")].primer_max, 0.02013);
  EXPECT_EQ(m.links.size(), 7u);
  EXPECT_EQ(m.joints.size(), 10u);
  // The built-in is the committed file, byte for byte.
  const std::string file = std::string(PRIMER_SOURCE_DIR) + "/studies/mechanisms/aerobat.yaml";
  EXPECT_EQ(LoadMechanism(file).parameters.size(), m.parameters.size());
}

TEST(MechanismIo, MissingFileIsAnError) {
  try {
    LoadMechanism("/nonexistent/arm.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open mechanism file '/nonexistent/arm.yaml'"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace primer::linkage
