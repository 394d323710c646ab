// Plant files: built-ins load from any directory; bad files name file, line, column and key.

#include "plant/plant_io.h"

#include <string>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/units.h"
#include "common/yaml_reader.h"

namespace primer::plant {
namespace {


// The built-in aerobat text with one line replaced.
std::string AerobatWith(const std::string& from, const std::string& to) {
  const std::string path = std::string(PRIMER_SOURCE_DIR) + "/studies/plants/aerobat.yaml";
  std::string text = ReadTextFile(path, "plant file");
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string ErrorOf(const std::string& text) {
  try {
    ParsePlant(text, "bad.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(PlantIo, BuiltinsLoadWithTheirMassSets) {
  const PlantParameters p = LoadPlant("aerobat");
  EXPECT_EQ(p.name, "aerobat");
  EXPECT_DOUBLE_EQ(p.body.mass_kg, 0.060);
  EXPECT_DOUBLE_EQ(p.radius.inertia_kgm2[2], 7.27e-6);
  EXPECT_DOUBLE_EQ(p.shoulder_offset_x_m, -0.042);
  EXPECT_DOUBLE_EQ(p.primer_time_constant_s, 0.01);
  EXPECT_DOUBLE_EQ(p.primer_rate_limit_mps, 0.1);
  EXPECT_DOUBLE_EQ(p.initial.forward_speed_mps, 2.08);
  EXPECT_DOUBLE_EQ(p.initial.pitch_deg, 16.0);
  EXPECT_DOUBLE_EQ(p.initial.crank_deg, -90.0);
  ASSERT_EQ(p.primer_sites.size(), 3u);
  const PlantParameters cad = LoadPlant("aerobat_cad");
  EXPECT_DOUBLE_EQ(cad.body.mass_kg, 0.0313);
  EXPECT_DOUBLE_EQ(cad.humerus.mass_kg, 0.001705);
  EXPECT_EQ(BuiltinPlantNames().size(), 2u);
  // The file on disk and the built-in agree.
  const PlantParameters from_file =
      LoadPlant(std::string(PRIMER_SOURCE_DIR) + "/studies/plants/aerobat.yaml");
  EXPECT_DOUBLE_EQ(from_file.body.inertia_kgm2[0], p.body.inertia_kgm2[0]);
}

TEST(PlantIo, UnknownKeyNamesFileLineAndKey) {
  const std::string e = ErrorOf(AerobatWith("gravity_mps2: 9.81", "gravity_mps2: 9.81\ngravitty: 1"));
  EXPECT_NE(e.find("bad.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("gravitty"), std::string::npos) << e;
}

TEST(PlantIo, WrongTypeNamesTheField) {
  const std::string e = ErrorOf(AerobatWith("mass_g: 60", "mass_g: heavy"));
  EXPECT_NE(e.find("bad.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("body.mass_g"), std::string::npos) << e;
}

TEST(PlantIo, OutOfRangeNamesLineAndField) {
  const std::string e = ErrorOf(AerobatWith("time_constant_ms: 10", "time_constant_ms: -1"));
  EXPECT_NE(e.find("primer_actuator.time_constant_ms"), std::string::npos) << e;
  EXPECT_NE(e.find("must be > 0"), std::string::npos) << e;
  // The line of the offending value (1-based) is in the message.
  EXPECT_NE(e.find("bad.yaml:35:"), std::string::npos) << e;
}

TEST(PlantIo, MissingFieldAndBadInertiaAndUnknownSite) {
  EXPECT_NE(ErrorOf(AerobatWith("gravity_mps2: 9.81\n", "")).find("gravity_mps2"),
            std::string::npos);
  EXPECT_NE(ErrorOf(AerobatWith("[4.17e-7, 8.17e-7, 1.23e-6]", "[4.17e-7, 0, 1.23e-6]"))
                .find("humerus.inertia_kgm2[1]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(AerobatWith("[L3b, L5a, L5b]", "[L3b, L9]")).find("primer_sites[1]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(AerobatWith("dickinson1999", "dickens")).find("aero.quasi_steady_model"),
            std::string::npos);
}

TEST(PlantIo, MissingFileIsAnError) {
  EXPECT_THROW(LoadPlant("/nonexistent/plant.yaml"), Error);
}

}  // namespace
}  // namespace primer::plant
