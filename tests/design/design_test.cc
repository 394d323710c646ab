#include "design/design.h"

#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "plant/plant_io.h"

namespace primer::design {
namespace {

DesignSpace PaperSpace() {
  DesignSpace s;
  s.geometry = {{"L2a", 33.0, 37.0}, {"L4", 34.0, 38.0}};
  s.candidate_sites = {"L3b", "L5a", "L5b"};
  s.sites_per_wing = 1;
  return s;
}

const DesignProblem& Problem() {
  static const DesignProblem problem(plant::LoadPlant("aerobat"), PaperSpace(), DesignOptions{});
  return problem;
}

TEST(DesignProblem, Explore) {
  const DesignProblem& p = Problem();
  for (int s = 0; s < 3; ++s) {
    const Evaluation e = p.Baseline({s});
    std::printf("site %d status %s W %g feasible %d time %g reason %s\n", s,
                std::string(ToString(e.status)).c_str(), e.objective, e.feasible, e.time_s, e.reason.c_str());
    for (size_t j = 0; j < e.constraints.size(); ++j)
      std::printf("  %s = %g\n", ConstraintNames()[j].c_str(), e.constraints[j]);
    std::printf("  margin %g theta %g lift %g thrust %g stroke %g fold %g torque %g A %g F %g dev %g\n",
                e.closure_margin, e.min_transmission_deg, e.lift_n, e.thrust_n, e.shoulder_stroke_deg,
                e.fold_deg, e.peak_crank_torque_nm, e.figures.authority_nm_per_mm, e.figures.peak_force_n,
                e.figures.gait_deviation_deg);
    std::printf("  site %s W %g s %g avail %g F %g lin %g feas %d %s\n", e.sites[0].name.c_str(), e.sites[0].work_j,
                e.sites[0].stroke_needed_mm, e.sites[0].stroke_available_mm, e.sites[0].peak_force_n,
                e.sites[0].linearity, e.sites[0].feasible, e.sites[0].verdict.c_str());
  }
  for (double l4 : {34.0, 36.5, 38.0, 20.0}) {
    const Evaluation e = p.Evaluate({{35.0, l4}, {0}});
    std::printf("L4 %g: %s W %g feas %d closure %g reason %s\n", l4, std::string(ToString(e.status)).c_str(),
                e.objective, e.feasible, e.constraints[0], e.reason.c_str());
  }
}

}  // namespace
}  // namespace primer::design
