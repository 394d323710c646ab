#include "common/yaml_reader.h"

#include <functional>
#include <string>

#include <gtest/gtest.h>

namespace primer {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(MapReader, UnknownKeyNamesItsLineAndTheAllowedKeys) {
  const YAML::Node root = ParseYaml("mass: 1\nmas: 2\n", "p.yaml");
  MapReader reader(root, "p.yaml", "body");
  EXPECT_EQ(reader.Number("mass"), 1.0);
  EXPECT_EQ(ErrorOf([&] { reader.Finish(); }),
            "p.yaml:2:1: field 'body.mas': unknown key (allowed here: mass)");
}

TEST(MapReader, MissingRequiredKeyPointsAtTheMisspelling) {
  const YAML::Node root = ParseYaml("name: x\nshoulder_ofset_x_mm: -42\n", "p.yaml");
  MapReader reader(root, "p.yaml", "");
  const std::string what = ErrorOf([&] { reader.Number("shoulder_offset_x_mm"); });
  EXPECT_NE(what.find("field 'shoulder_offset_x_mm': missing (required); found "
                      "'shoulder_ofset_x_mm' at p.yaml:2:1 instead (misspelled?)"),
            std::string::npos)
      << what;
  // No hint when nothing is close.
  const std::string plain = ErrorOf([&] { reader.Number("gravity_mps2"); });
  EXPECT_EQ(plain.find("misspelled"), std::string::npos) << plain;
}

TEST(MapReader, DuplicateKeysAndWrongTypesAreErrors) {
  EXPECT_NE(ErrorOf([] { MapReader(ParseYaml("a: 1\na: 2\n", "d.yaml"), "d.yaml", ""); })
                .find("d.yaml:2:1: field 'a': duplicate key"),
            std::string::npos);
  const YAML::Node root = ParseYaml("a: [1, 2]\nb: 1e400\nc: 0x10\nd: true\n", "t.yaml");
  MapReader reader(root, "t.yaml", "");
  EXPECT_NE(ErrorOf([&] { reader.Number("a"); }).find("expected a value, got a list"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { reader.Number("b"); }).find("expected a finite number, got '1e400'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { reader.Number("c"); }).find("got '0x10'"), std::string::npos);
  EXPECT_TRUE(reader.Bool("d", false));
}

TEST(ParseYaml, SyntaxErrorNamesFileLineAndColumn) {
  const std::string what = ErrorOf([] { ParseYaml("a: [1, 2\nb: 3\n", "s.yaml"); });
  EXPECT_EQ(what.rfind("s.yaml:", 0), 0u) << what;
  EXPECT_NE(what.find("YAML syntax error"), std::string::npos) << what;
  EXPECT_NE(ErrorOf([] { ParseYaml("", "e.yaml"); }).find("e.yaml: the file is empty"),
            std::string::npos);
}

}  // namespace
}  // namespace primer
