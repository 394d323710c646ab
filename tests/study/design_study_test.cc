#include "study/design_study.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "common/error.h"
#include "plant/plant_io.h"
#include "plant/plant_model.h"
#include "study/study_file.h"

namespace primer::study {
namespace {
namespace fs = std::filesystem;

void Write(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  ASSERT_TRUE(out.good()) << path;
}

TEST(DesignStudy, BestPlantFileFliesWhatTheValidationFlew) {
  // best.yaml + best_plant.yaml, loaded back as a plant, give the primer a flight of the
  // validation's own plant (DesignProblem::BuildPlantParameters): the screened class's speed
  // (the voice coil's 500 mm/s, not the plant file's 100 mm/s) and its 6 mm of travel centred
  // on the rod's nominal length.
  const StudyFile file = ParseStudy(
      "name: vc\n"
      "plant: aerobat\n"
      "design_space:\n"
      "  geometry: [{name: L4, lower: 34, upper: 38}]\n"
      "  candidate_sites: [L5a, L6]\n"
      "screening: {actuator: voice_coil, num_samples: 32}\n"
      "optimizer: {max_evaluations: 1}\n"
      "validation: {top_k: 0}\n",
      "vc.yaml");
  const DesignStudy study(file);
  const design::Candidate candidate{{36.5}, {1}};
  const fs::path dir = fs::temp_directory_path() / ("design_study_test." + std::to_string(getpid()));
  fs::create_directories(dir);
  Write(dir / "best.yaml", study.MechanismFileText(candidate));
  Write(dir / "best_plant.yaml", study.PlantFileText(candidate, "best.yaml"));
  const plant::PlantParameters loaded = plant::LoadPlant((dir / "best_plant.yaml").string());
  const plant::PlantParameters flown = study.problem().BuildPlantParameters(candidate);
  EXPECT_DOUBLE_EQ(plant::LoadPlant("aerobat").primer_rate_limit_mps, 0.1);
  EXPECT_DOUBLE_EQ(flown.primer_rate_limit_mps, 0.5);
  EXPECT_NEAR(loaded.primer_rate_limit_mps, flown.primer_rate_limit_mps, 1e-12);
  EXPECT_EQ(loaded.primer_time_constant_s, flown.primer_time_constant_s);
  EXPECT_EQ(loaded.primer_sites, std::vector<std::string>{"L6"});
  const plant::PlantModel a(loaded), b(flown);
  ASSERT_EQ(a.num_sites(), 1);
  EXPECT_NEAR(a.site_min(0), b.site_min(0), 1e-12);
  EXPECT_NEAR(a.site_max(0), b.site_max(0), 1e-12);
  EXPECT_NEAR(b.site_max(0) - b.site_min(0), 6e-3, 1e-12);
  EXPECT_NEAR(0.5 * (b.site_max(0) + b.site_min(0)), b.site_nominal(0), 1e-12);
  fs::remove_all(dir);
}

// Every study shipped in studies/ loads and builds (site and variable names, the plant and
// mechanism files it names), so none can rot unnoticed; and the README's main job,
// studies/default.yaml, proves its finalists with the MPC on both stands, as it promises.
TEST(DesignStudy, EveryShippedStudyLoadsAndBuilds) {
  int count = 0;
  for (const fs::directory_entry& entry :
       fs::directory_iterator(fs::path(PRIMER_SOURCE_DIR) / "studies")) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    const StudyFile file = LoadStudy(entry.path().string());
    const DesignStudy study(file);
    EXPECT_FALSE(study.Tasks().empty());
    EXPECT_EQ(file.spec.name, entry.path().stem().string());  // writes reports/<file name>/
    ++count;
  }
  EXPECT_GE(count, 8);
  const StudySpec spec = LoadStudy(std::string(PRIMER_SOURCE_DIR) + "/studies/default.yaml").spec;
  EXPECT_EQ(spec.validation.controller, "mpc");
  EXPECT_TRUE(spec.validation.require_attitude_settle);
  EXPECT_GE(spec.validation.top_k, 1);
  bool gimbal = false, free_from_trim = false;
  for (const ScenarioSpec& s : spec.validation.scenarios) {
    gimbal = gimbal || s.stand == "roll_gimbal";
    free_from_trim = free_from_trim || (s.stand == "free" && s.trim);
  }
  EXPECT_TRUE(gimbal);
  EXPECT_TRUE(free_from_trim);
  EXPECT_TRUE(spec.compare_with_paper);
}

// A validation record's flight series survives the store exactly: written with the record
// (one line of evaluations.jsonl), read back by ReadLog (what `primer report` reads) and
// parsed into the same columns, bit for bit; non-finite values come back non-finite.
TEST(FlightSeriesJson, RoundTripsThroughTheStoreExactly) {
  design::FlightSeries s;
  s.site_names = {"L3b", "L6"};
  for (int k = 0; k < 257; ++k) {
    const double t = k / 3.0e3;
    s.time_s.push_back(t);
    s.roll_error_deg.push_back(std::sin(7.1 * t) * 17.0 / 3.0);
    s.pitch_error_deg.push_back(k == 5 ? -0.0 : 1e-310 * k);
    s.yaw_error_deg.push_back(1e300 / (k + 1));
    s.roll_rate_radps.push_back(6.0 * std::exp(-t / 0.0123));
  }
  s.left_length_m = {s.roll_rate_radps, s.time_s};
  s.right_length_m = {s.time_s, s.roll_error_deg};
  design::ValidationResult v;
  v.status = Termination::kConverged;
  v.controller = "pd";
  design::ScenarioResult sc;
  sc.name = "gimbal";
  sc.status = Termination::kConverged;
  sc.series = s;
  v.scenarios = {sc};

  const fs::path dir =
      fs::temp_directory_path() / ("flight_series_test." + std::to_string(getpid()));
  fs::remove_all(dir);
  {
    ResultsStore store(dir.string(), OpenMode::kFresh, {{"name", "series"}});
    EvaluationRecord r;
    r.kind = RecordKind::kValidation;
    r.task = 0;
    r.index = 0;
    r.status = "ok";
    r.result = ValidationToJson(v);
    store.Append(r);
  }
  const std::vector<EvaluationRecord> back = ReadLog(dir.string());
  ASSERT_EQ(back.size(), 1u);
  const nlohmann::json& scenario = back[0].result.at("scenarios").at(0);
  ASSERT_TRUE(scenario.contains("series"));
  const design::FlightSeries read = FlightSeriesFromJson(scenario["series"], "test");
  EXPECT_TRUE(read == s);
  EXPECT_TRUE(std::signbit(read.pitch_error_deg[5]));
  EXPECT_EQ(read.pitch_error_deg[3], 3e-310);

  // Non-finite samples (a diverging flight) are written as text and come back as such.
  design::FlightSeries bad = s;
  bad.roll_rate_radps[1] = std::numeric_limits<double>::quiet_NaN();
  bad.roll_rate_radps[2] = -std::numeric_limits<double>::infinity();
  const design::FlightSeries bad_back = FlightSeriesFromJson(
      nlohmann::json::parse(FlightSeriesToJson(bad).dump()), "test");
  EXPECT_TRUE(std::isnan(bad_back.roll_rate_radps[1]));
  EXPECT_EQ(bad_back.roll_rate_radps[2], -std::numeric_limits<double>::infinity());
  EXPECT_EQ(bad_back.roll_rate_radps[3], s.roll_rate_radps[3]);

  // Malformed series name the key.
  nlohmann::json j = FlightSeriesToJson(s);
  j["roll_rate_radps"].erase(0);
  try {
    FlightSeriesFromJson(j, "f:7");
    ADD_FAILURE() << "a short column was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'roll_rate_radps'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("f:7"), std::string::npos) << e.what();
  }
  j = FlightSeriesToJson(s);
  j.erase("time_s");
  EXPECT_THROW(FlightSeriesFromJson(j, "f:7"), Error);
  j = FlightSeriesToJson(s);
  j["left_length_m"].erase(1);
  EXPECT_THROW(FlightSeriesFromJson(j, "f:7"), Error);
  fs::remove_all(dir);
  fs::remove(dir.parent_path() / ("." + dir.filename().string() + ".primer-lock"));
}

}  // namespace
}  // namespace primer::study
