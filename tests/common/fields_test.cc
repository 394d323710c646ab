#include "common/fields.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace primer {
namespace {

enum class Mode { kFast, kSafe };

struct Inner {
  double gain = 0.5;
  std::string label = "a";
  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("gain", &gain).InRange(0.0, 1.0).Doc("a gain").Unit("1"));
    a->Visit(Field("label", &label).OneOf({"a", "b"}));
  }
};

struct Outer {
  int count = 3;
  double limit = std::numeric_limits<double>::infinity();
  double step = 1e-3;
  bool verbose = false;
  Mode mode = Mode::kSafe;
  std::string name = "study";
  std::vector<double> weights{1.0, 2.0};
  std::vector<std::string> sites{"L5a"};
  Inner inner;
  std::vector<Inner> stages;
  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("count", &count).AtLeast(1));
    a->Visit(Field("limit", &limit).Positive().AllowInfinity().Unit("s"));
    a->Visit(Field("step", &step).Positive());
    a->Visit(Field("verbose", &verbose));
    a->Visit(Field("mode", &mode).Enum({{"fast", Mode::kFast}, {"safe", Mode::kSafe}}));
    a->Visit(Field("name", &name).Required());
    a->Visit(Field("weights", &weights).NonNegative());
    a->Visit(Field("sites", &sites));
    a->Visit(Field("inner", &inner));
    a->Visit(Field("stages", &stages));
  }
};

static_assert(Serializable<Outer>);
static_assert(!Serializable<double>);

Outer ReadYaml(const std::string& text) {
  Outer outer;
  ReadFields(ParseYaml(text, "s.yaml"), "s.yaml", "", &outer);
  return outer;
}

std::string YamlError(const std::string& text) {
  try {
    ReadYaml(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(FieldsTest, YamlReadsEveryTypeAndKeepsDefaults) {
  const Outer o = ReadYaml(
      "name: x\ncount: 7\nmode: fast\nweights: [0, 4.5]\ninner: {gain: 0.25}\n"
      "stages:\n  - {label: b}\n  - {gain: 1}\nlimit: .inf\nverbose: true\n");
  EXPECT_EQ(o.name, "x");
  EXPECT_EQ(o.count, 7);
  EXPECT_EQ(o.mode, Mode::kFast);
  EXPECT_EQ(o.weights, (std::vector<double>{0.0, 4.5}));
  EXPECT_EQ(o.inner.gain, 0.25);
  EXPECT_EQ(o.inner.label, "a");  // default kept
  ASSERT_EQ(o.stages.size(), 2u);
  EXPECT_EQ(o.stages[0].label, "b");
  EXPECT_EQ(o.stages[1].gain, 1.0);
  EXPECT_TRUE(std::isinf(o.limit));
  EXPECT_TRUE(o.verbose);
  EXPECT_EQ(o.step, 1e-3);                              // default kept
  EXPECT_EQ(o.sites, std::vector<std::string>{"L5a"});  // default kept
}

TEST(FieldsTest, YamlErrorsNameFileLineAndField) {
  EXPECT_EQ(YamlError("name: x\ncount: 0\n"),
            "s.yaml:2:8: field 'count': must be >= 1, got 0");
  EXPECT_NE(YamlError("name: x\ninner:\n  gian: 0.1\n").find("s.yaml:3:3: field 'inner.gian': "
                                                           "unknown key (allowed here: gain, "
                                                           "label)"),
            std::string::npos);
  EXPECT_NE(YamlError("name: x\nstages:\n  - {gain: 2}\n").find("field 'stages[0].gain': must be "
                                                              "<= 1, got 2"),
            std::string::npos);
  EXPECT_NE(YamlError("name: x\nmode: quick\n").find("field 'mode': must be one of fast, safe"),
            std::string::npos);
  EXPECT_NE(YamlError("count: 2\n").find("field 'name': is required but missing"),
            std::string::npos);
  EXPECT_NE(YamlError("name: x\ncount: 2.5\n").find("expected an integer"), std::string::npos);
  EXPECT_NE(YamlError("name: x\nstep: .inf\n").find("field 'step'"), std::string::npos);
  EXPECT_NE(YamlError("name: x\nweights: [1, -1]\n").find("field 'weights[1]': must be >= 0"),
            std::string::npos);
  EXPECT_NE(YamlError("name: x\nweights: 3\n").find("expected a list"), std::string::npos);
  EXPECT_NE(YamlError("name: x\nverbose: yes\n").find("expected true or false"),
            std::string::npos);
  EXPECT_NE(YamlError("name: x\ninner: {label: c}\n").find("must be one of a, b"),
            std::string::npos);
}

TEST(FieldsTest, JsonRoundTripIsExact) {
  Outer o;
  o.count = 11;
  o.step = 0.1 + 0.2;  // not a short decimal: the round trip must keep every bit
  o.mode = Mode::kFast;
  o.limit = std::numeric_limits<double>::infinity();
  o.stages.resize(2);
  o.stages[1].gain = 1.0 / 3.0;
  const nlohmann::json json = FieldsToJson(o);
  EXPECT_EQ(json["mode"], "fast");
  EXPECT_EQ(json["limit"], "inf");
  Outer back;
  FieldsFromJson(nlohmann::json::parse(json.dump()), "r.json", &back);
  EXPECT_EQ(FieldsToJson(back), json);
  EXPECT_EQ(back.step, o.step);
  EXPECT_EQ(back.stages[1].gain, 1.0 / 3.0);
}

TEST(FieldsTest, YamlOfTheJsonTextReadsBackTheSameStruct) {
  // JSON (without infinities) is YAML: the two readers agree on one text.
  Outer o;
  o.limit = 2.5;
  o.inner.label = "b";
  const std::string text = FieldsToJson(o).dump();
  EXPECT_EQ(FieldsToJson(ReadYaml(text)), FieldsToJson(o));
}

TEST(FieldsTest, JsonReaderIsStrict) {
  nlohmann::json json = FieldsToJson(Outer{});
  json["cuont"] = 3;
  Outer back;
  try {
    FieldsFromJson(json, "r.json:4", &back);
    FAIL() << "an unknown key was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("r.json:4: field 'cuont': unknown key"),
              std::string::npos)
        << e.what();
  }
  json = FieldsToJson(Outer{});
  json["count"] = "3";
  EXPECT_THROW(FieldsFromJson(json, "r", &back), Error);
  json = FieldsToJson(Outer{});
  json["inner"]["gain"] = 7;
  EXPECT_THROW(FieldsFromJson(json, "r", &back), Error);
}

TEST(FieldsTest, CheckFieldsFindsTheFirstViolation) {
  Outer o;
  std::string why;
  EXPECT_TRUE(CheckFields(o, &why));
  o.stages.resize(1);
  o.stages[0].gain = std::nan("");
  EXPECT_FALSE(CheckFields(o, &why));
  EXPECT_EQ(why, "field 'stages[0].gain': is not a number");
  o.stages[0].gain = 0.5;
  o.step = 0.0;
  EXPECT_FALSE(CheckFields(o, &why));
  EXPECT_EQ(why, "field 'step': must be > 0, got 0");
}

struct WithUnset {
  double speed = std::nan("");
  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("speed", &speed).Positive().AllowNan());
  }
};

TEST(FieldsTest, AllowNanMeansNotSetAndKeepsTheOtherRules) {
  WithUnset w;
  std::string why;
  EXPECT_TRUE(CheckFields(w, &why));
  EXPECT_TRUE(FieldsToJson(w)["speed"].is_null());
  w.speed = 3.0;
  FieldsFromJson(nlohmann::json::parse(R"({"speed": null})"), "j", &w);
  EXPECT_TRUE(std::isnan(w.speed));
  ReadFields(ParseYaml("speed: ~\n", "w.yaml"), "w.yaml", "", &w);
  EXPECT_TRUE(std::isnan(w.speed));
  w.speed = -1.0;
  EXPECT_FALSE(CheckFields(w, &why));
  EXPECT_EQ(why, "field 'speed': must be > 0, got -1");
  EXPECT_THROW(ReadFields(ParseYaml("speed: 0\n", "w.yaml"), "w.yaml", "", &w), Error);
  // Without AllowNan a NaN is never accepted.
  Outer o;
  o.step = std::nan("");
  EXPECT_FALSE(CheckFields(o, &why));
}

TEST(FieldsTest, ListFieldsDescribesTheSchema) {
  const std::vector<FieldInfo> fields = ListFields<Outer>();
  std::vector<std::string> paths;
  for (const FieldInfo& f : fields) paths.push_back(f.path);
  EXPECT_EQ(paths, (std::vector<std::string>{"count", "limit", "step", "verbose", "mode", "name",
                                             "weights", "sites", "inner", "inner.gain",
                                             "inner.label", "stages", "stages[].gain",
                                             "stages[].label"}));
  EXPECT_EQ(fields[0].rule, ">= 1");
  EXPECT_EQ(fields[1].default_text, "inf");
  EXPECT_EQ(fields[1].unit, "s");
  EXPECT_EQ(fields[2].default_text, "0.001");
  EXPECT_EQ(fields[4].type, "one of fast, safe");
  EXPECT_TRUE(fields[5].required);
  EXPECT_EQ(fields[6].default_text, "[1, 2]");
  EXPECT_EQ(fields[9].rule, "in [0, 1]");
  const std::string text = FormatFieldList(fields);
  EXPECT_NE(text.find("inner.gain"), std::string::npos);
  EXPECT_NE(text.find("a gain"), std::string::npos);
}

}  // namespace
}  // namespace primer
