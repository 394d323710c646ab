#include "study/study_file.h"

#include <gtest/gtest.h>

#include "common/error.h"

namespace primer::study {
namespace {

constexpr const char* kStudy = R"(name: tiny
description: a test study
plant: aerobat
seed: 7
design_space:
  geometry:
    - {name: L2a, lower: 34, upper: 36}
  candidate_sites: [L3b, L5a, L5b]
  sites_per_wing: 1
  mirrored: true
requirement: {roll_rate_to_stop_radps: 6}
screening: {actuator: micro_servo, num_samples: 32}
optimizer: {algorithm: LN_COBYLA, max_evaluations: 4, starts: 2}
validation:
  top_k: 1
  scenarios:
    - {name: gimbal, stand: roll_gimbal, cycles: 2}
)";

// "file:line:col: field 'key'": the message of a bad study file.
std::string ErrorOf(const std::string& text) {
  try {
    ParseStudy(text, "bad.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(StudyFile, ReadsEveryKey) {
  const StudyFile f = ParseStudy(kStudy, "dir/tiny.yaml");
  EXPECT_EQ(f.spec.name, "tiny");
  EXPECT_EQ(f.spec.seed, 7);
  ASSERT_EQ(f.spec.design_space.geometry.size(), 1u);
  EXPECT_EQ(f.spec.design_space.geometry[0].name, "L2a");
  EXPECT_EQ(f.spec.design_space.geometry[0].upper, 36.0);
  EXPECT_EQ(f.spec.design_space.candidate_sites.size(), 3u);
  EXPECT_EQ(f.spec.screening.num_samples, 32);
  EXPECT_EQ(f.spec.optimizer.starts, 2);
  ASSERT_EQ(f.spec.validation.scenarios.size(), 1u);
  EXPECT_EQ(f.spec.validation.scenarios[0].cycles, 2.0);
  EXPECT_EQ(f.spec.validation.scenarios[0].roll_kick_radps, 6.0);  // default kept
  EXPECT_EQ(f.plant_path, "aerobat");                              // a built-in name
  std::string why;
  EXPECT_TRUE(f.spec.IsValid(&why)) << why;
}

TEST(StudyFile, RoundTripsThroughJsonAndYaml) {
  const StudySpec spec = ParseStudy(kStudy, "tiny.yaml").spec;
  const nlohmann::json json = StudyToJson(spec);
  StudySpec back;
  FieldsFromJson(json, "round trip", &back);
  EXPECT_EQ(back, spec);
  // JSON is YAML: the written options read back through the study loader unchanged.
  const StudySpec again = ParseStudy(json.dump(2), "tiny.json").spec;
  EXPECT_EQ(again, spec);
  EXPECT_EQ(StudyToJson(again), json);
}

TEST(StudyFile, UnknownKeyNamesFileLineAndKey) {
  const std::string e = ErrorOf(std::string(kStudy) + "optimiser: {starts: 2}\n");
  EXPECT_NE(e.find("bad.yaml:18"), std::string::npos) << e;
  EXPECT_NE(e.find("optimiser"), std::string::npos) << e;
  const std::string nested = ErrorOf(
      "name: a\ndesign_space:\n  candidate_sites: [L3b]\n  site_per_wing: 1\n");
  EXPECT_NE(nested.find("bad.yaml:4"), std::string::npos) << nested;
  EXPECT_NE(nested.find("design_space.site_per_wing"), std::string::npos) << nested;
}

TEST(StudyFile, BadValuesNameFileLineAndKey) {
  struct Case {
    std::string text, where, field;
  };
  const std::vector<Case> cases = {
      {"name: a\ndesign_space: {candidate_sites: [L3b]}\noptimizer:\n  starts: 0\n",
       "bad.yaml:4", "optimizer.starts"},
      {"name: a\ndesign_space: {candidate_sites: [L3b]}\noptimizer:\n  algorithm: LN_FOO\n",
       "bad.yaml:4", "optimizer.algorithm"},
      {"name: a\ndesign_space:\n  candidate_sites: [L3b]\n  sites_per_wing: 2\n", "bad.yaml:4",
       "design_space.sites_per_wing"},
      {"name: a\ndesign_space:\n  candidate_sites: [L3b]\n  geometry:\n"
       "    - {name: L2a, lower: 36, upper: 34}\n",
       "bad.yaml:5", "design_space.geometry[0].upper"},
      {"name: 'a b'\ndesign_space: {candidate_sites: [L3b]}\n", "bad.yaml:1", "name"},
      {"design_space: {candidate_sites: [L3b]}\n", "bad.yaml:1", "name"},
      {"name: a\ndesign_space: {candidate_sites: [L3b, L3b]}\n", "bad.yaml:2",
       "design_space.candidate_sites[1]"},
      {"name: a\nseed: x\ndesign_space: {candidate_sites: [L3b]}\n", "bad.yaml:2", "seed"},
      {"name: a\ndesign_space: {candidate_sites: [L3b]}\nvalidation:\n  scenarios:\n"
       "    - {name: s, stand: roll_gimbal, trim: true}\n",
       "bad.yaml:5", "validation.scenarios[0].trim"},
      {"name: a\ndesign_space: {candidate_sites: [L3b]}\nscreening: {num_samples: 8}\n",
       "bad.yaml:3", "screening.num_samples"},
      // C(24, 12)^2 tasks: refused before anything enumerates them.
      {"name: a\ndesign_space:\n  candidate_sites: [a, b, c, d, e, f, g, h, i, j, k, l, m, n, "
       "o, p, q, r, s, t, u, v, w, x]\n  sites_per_wing: 12\n  mirrored: false\n",
       "bad.yaml:4", "design_space.sites_per_wing"},
  };
  for (const Case& c : cases) {
    const std::string e = ErrorOf(c.text);
    EXPECT_NE(e.find(c.where), std::string::npos) << c.text << "\n-> " << e;
    EXPECT_NE(e.find("'" + c.field + "'"), std::string::npos) << c.text << "\n-> " << e;
  }
}

TEST(StudyFile, IsValidChecksFieldAndCrossFieldRules) {
  StudySpec spec = ParseStudy(kStudy, "tiny.yaml").spec;
  std::string why;
  spec.optimizer.max_evaluations = 0;
  EXPECT_FALSE(spec.IsValid(&why));
  EXPECT_NE(why.find("optimizer.max_evaluations"), std::string::npos) << why;
  spec.optimizer.max_evaluations = 4;
  spec.design_space.sites_per_wing = 5;
  EXPECT_FALSE(spec.IsValid(&why));
  EXPECT_NE(why.find("design_space.sites_per_wing"), std::string::npos) << why;
}

TEST(StudyFile, SchemaListsEveryField) {
  const std::string schema = StudySchemaText();
  for (const char* key : {"name", "design_space.candidate_sites", "design_space.geometry[].lower",
                          "optimizer.algorithm", "validation.scenarios[].stand", "seed"}) {
    EXPECT_NE(schema.find(key), std::string::npos) << key << "\n" << schema;
  }
}

}  // namespace
}  // namespace primer::study
