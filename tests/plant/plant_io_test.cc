// Plant files: built-ins load from any directory; bad files name file, line, column and key.

#include "plant/plant_io.h"

#include <algorithm>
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

// The 1-based line (as text) of the first line of the built-in aerobat file containing `what`.
std::string LineOf(const std::string& what) {
  const std::string text = AerobatWith("", "");
  const std::size_t at = text.find(what);
  EXPECT_NE(at, std::string::npos) << what;
  return std::to_string(1 + std::count(text.begin(), text.begin() + at, '\n'));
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
  EXPECT_DOUBLE_EQ(p.radius.inertia_kgm2[2], 7.267e-6);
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
  EXPECT_DOUBLE_EQ(cad.shoulder_offset_x_m, 0.0005);  // the CAD layout, not the -42 mm
  EXPECT_EQ(BuiltinPlantNames().size(), 3u);
  // Damping as data: joint damping 0, body damping 0 by default, the group's in aerobat_group.
  EXPECT_EQ(p.shoulder_damping_nms, 0.0);
  EXPECT_EQ(p.elbow_damping_nms, 0.0);
  EXPECT_EQ(p.body_damping_nms, Vector3d::Zero());
  EXPECT_EQ(p.aero.circulation_demand, aero::CirculationDemand::kQuasiSteadyLift);
  const PlantParameters group = LoadPlant("aerobat_group");
  EXPECT_EQ(group.body_damping_nms, Vector3d(0.01, 0.05, 0.01));
  EXPECT_DOUBLE_EQ(group.body.mass_kg, p.body.mass_kg);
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
  EXPECT_NE(e.find("bad.yaml:" + LineOf("time_constant_ms: 10") + ":"), std::string::npos) << e;
}

TEST(PlantIo, InertiaBreakingTheTriangleInequalityNamesFileLineAndPart) {
  // The radius's former 3-digit values: Ix + Iy = 7.26e-6 < Iz = 7.27e-6, 1.4e-3 over.
  const std::string e =
      ErrorOf(AerobatWith("[5.633e-6, 1.633e-6, 7.267e-6]", "[5.63e-6, 1.63e-6, 7.27e-6]"));
  EXPECT_NE(e.find("bad.yaml:" + LineOf("radius: {") + ":"), std::string::npos) << e;
  EXPECT_NE(e.find("field 'radius.inertia_kgm2'"), std::string::npos) << e;
  EXPECT_NE(e.find("PlantParameters: radius.inertia_kgm2 = (5.63e-06, 1.63e-06, 7.27e-06), "
                   "violates the triangle inequality Iz <= Ix + Iy"),
            std::string::npos)
      << e;
  // Every axis is checked, and the message names the one broken.
  EXPECT_NE(ErrorOf(AerobatWith("[4.17e-7, 8.17e-7, 1.23e-6]", "[4.17e-7, 1.9e-6, 1.23e-6]"))
                .find("humerus.inertia_kgm2 = (4.17e-07, 1.9e-06, 1.23e-06), violates the "
                      "triangle inequality Iy <= Ix + Iz"),
            std::string::npos);
  EXPECT_NE(ErrorOf(AerobatWith("[1.875e-5, 1.738e-5, 1.738e-5]", "[3.5e-5, 1.738e-5, 1.738e-5]"))
                .find("body.inertia_kgm2 = (3.5e-05, 1.738e-05, 1.738e-05), violates the "
                      "triangle inequality Ix <= Iy + Iz"),
            std::string::npos);
  // Rounding to 4 digits stays within the slack: the file's 5.633 + 1.633 < 7.267 (1.4e-4
  // over) loads, and so does the thin-plate limit Iz = Ix + Iy.
  EXPECT_EQ(ErrorOf(AerobatWith("", "")), "(no error)");
  EXPECT_EQ(ErrorOf(AerobatWith("[5.633e-6, 1.633e-6, 7.267e-6]", "[5.6e-6, 1.6e-6, 7.2e-6]")),
            "(no error)");
}

TEST(PlantIo, ValidateRejectsAnImpossibleInertiaBuiltInCode) {
  // The same rule for parameters built in code (PlantModel's constructor validates).
  PlantParameters p = LoadPlant("aerobat");
  p.radius.inertia_kgm2 = Vector3d(5.63e-6, 1.63e-6, 7.27e-6);
  try {
    p.Validate();
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "PlantParameters: radius.inertia_kgm2 = (5.63e-06, 1.63e-06, 7.27e-06), violates "
                 "the triangle inequality Iz <= Ix + Iy");
  }
  // Just inside the slack passes, just outside fails.
  p.radius.inertia_kgm2 = Vector3d(5.0e-6, 2.0e-6, 7.0e-6 * (1.0 + 0.9 * kInertiaTriangleSlack));
  EXPECT_NO_THROW(p.Validate());
  p.radius.inertia_kgm2 = Vector3d(5.0e-6, 2.0e-6, 7.0e-6 * (1.0 + 1.1 * kInertiaTriangleSlack));
  EXPECT_THROW(p.Validate(), Error);
  // Both built-in mass sets are physical.
  EXPECT_NO_THROW(LoadPlant("aerobat_cad").Validate());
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

namespace primer::plant {
namespace {

TEST(PlantIo, StandAndBodyDampingFieldsParseAndBadValuesNameTheField) {
  const std::string anchor = "gravity_mps2: 9.81";
  const PlantParameters tunnel = ParsePlant(
      AerobatWith(anchor, anchor + "\nstand: {type: wind_tunnel, freestream_mps: 3.5, "
                                   "free_rotations: [roll, yaw]}"),
      "t.yaml");
  EXPECT_EQ(tunnel.stand.kind, StandKind::kWindTunnel);
  EXPECT_EQ(tunnel.stand.freestream_speed_mps, 3.5);
  EXPECT_EQ(tunnel.stand.free_rotations, (std::array<bool, 3>{true, false, true}));
  const PlantParameters held = ParsePlant(
      AerobatWith(anchor, anchor + "\nstand: {type: wind_tunnel, freestream_mps: 2, "
                                   "free_rotations: []}"),
      "t.yaml");
  EXPECT_EQ(held.stand.free_rotations, (std::array<bool, 3>{false, false, false}));
  EXPECT_EQ(ParsePlant(AerobatWith(anchor, anchor + "\nstand: {type: free}"), "t.yaml").stand.kind,
            StandKind::kFree);
  EXPECT_NE(ErrorOf(AerobatWith(anchor, anchor + "\nstand: {type: wind_tunnel, freestream_mps: "
                                                 "2, free_rotations: [rol]}"))
                .find("stand.free_rotations"),
            std::string::npos);
  EXPECT_NE(ErrorOf(AerobatWith(anchor, anchor + "\nstand: {type: gimbal}")).find("stand.type"),
            std::string::npos);
  EXPECT_NE(ErrorOf(AerobatWith("pitch_nms_per_rad: 0", "pitch_nms_per_rad: -1"))
                .find("body_damping.pitch_nms_per_rad"),
            std::string::npos);
  EXPECT_NE(ErrorOf(AerobatWith("circulation_demand: quasi_steady_lift",
                                "circulation_demand: linear"))
                .find("normal_velocity"),
            std::string::npos);
}

}  // namespace
}  // namespace primer::plant
