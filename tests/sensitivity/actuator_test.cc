#include "sensitivity/actuator.h"

#include <string>

#include <gtest/gtest.h>

#include "common/error.h"

namespace primer::sensitivity {
namespace {

constexpr const char* kGood = R"(name: test_screw
stroke_mm: 10
rated_force_n: 20
peak_force_n: 40
max_speed_mmps: 12
stiffness_npmm: 150
efficiency: 0.25
holding_power_w: 0
self_locking: true
mass_g: 9
)";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  text.replace(text.find(from), from.size(), to);
  return text;
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseActuator(text, "a.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ParseActuator, ReadsEveryFieldInSI) {
  const ActuatorClass a = ParseActuator(kGood, "a.yaml");
  EXPECT_EQ(a.name, "test_screw");
  EXPECT_DOUBLE_EQ(a.stroke_m, 0.010);
  EXPECT_DOUBLE_EQ(a.rated_force_n, 20.0);
  EXPECT_DOUBLE_EQ(a.peak_force_n, 40.0);
  EXPECT_DOUBLE_EQ(a.max_speed_mps, 0.012);
  EXPECT_DOUBLE_EQ(a.stiffness_npm, 150e3);
  EXPECT_DOUBLE_EQ(a.efficiency, 0.25);
  EXPECT_TRUE(a.self_locking);
  EXPECT_DOUBLE_EQ(a.mass_kg, 0.009);
  EXPECT_EQ(a.HoldingPower(15.0), 0.0);
  EXPECT_DOUBLE_EQ(a.MovingPower(10.0), 10.0 * 0.012 / 0.25);
}

TEST(ParseActuator, BadFieldsNameTheFieldAndTheRule) {
  EXPECT_NE(ErrorOf(Replace(kGood, "rated_force_n: 20", "rated_force_n: -1"))
                .find("field 'rated_force_n': must be > 0"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kGood, "peak_force_n: 40", "peak_force_n: 10"))
                .find("field 'peak_force_n': must be >= rated_force_n"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kGood, "efficiency: 0.25", "efficiency: 1.5")).find("(0, 1]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kGood, "holding_power_w: 0", "holding_power_w: 2"))
                .find("must be 0 for a self-locking actuator"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Replace(kGood, "self_locking: true", "self_locking: maybe"))
                .find("expected true or false"),
            std::string::npos);
  const std::string unknown = ErrorOf(std::string(kGood) + "colour: red\n");
  EXPECT_NE(unknown.find("colour"), std::string::npos) << unknown;
  const std::string missing = ErrorOf(Replace(kGood, "mass_g: 9\n", ""));
  EXPECT_NE(missing.find("mass_g"), std::string::npos) << missing;
  EXPECT_NE(ErrorOf(Replace(kGood, "stroke_mm: 10", "stroke_mm: ten")).find("a.yaml:2"),
            std::string::npos);
}

TEST(LoadActuator, TheBuiltInClassesLoadAndDiffer) {
  const std::vector<std::string> names = BuiltinActuatorNames();
  ASSERT_EQ(names, (std::vector<std::string>{"micro_servo", "voice_coil"}));
  const ActuatorClass servo = LoadActuator("micro_servo");
  const ActuatorClass coil = LoadActuator("voice_coil");
  EXPECT_TRUE(servo.self_locking);
  EXPECT_EQ(servo.holding_power_w, 0.0);
  EXPECT_FALSE(coil.self_locking);
  EXPECT_GT(coil.max_speed_mps, 10 * servo.max_speed_mps);
  EXPECT_LT(coil.rated_force_n, servo.rated_force_n);
  // A voice coil's holding power grows with the square of the force.
  EXPECT_DOUBLE_EQ(coil.HoldingPower(2 * coil.rated_force_n), 4 * coil.holding_power_w);
  EXPECT_THROW(LoadActuator("no_such_class.yaml"), Error);
}

}  // namespace
}  // namespace primer::sensitivity
