#include "study/design_study.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace primer::study
