#include "report/study_report.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace primer::report {
namespace {

using nlohmann::json;

json Entry(int task, int index, const char* site, double w, double authority, double force,
           double deviation) {
  return {{"task", task},
          {"index", index},
          {"site_names", json::array({site})},
          {"objective", w},
          {"authority_nm_per_mm", authority},
          {"peak_force_n", force},
          {"gait_deviation_deg", deviation}};
}

// The default study's front began with four L7b evaluations from two optimizer tasks that agree
// to 5 digits: one design point, listed once with the others as its repeats.
TEST(FoldParetoRepeats, FoldsOneOptimumReachedFromSeveralStarts) {
  const json pareto = json::array({
      Entry(13, 35, "L7b", 0.06496091, 8.517811e-4, 8.806952, 3.083264),
      Entry(13, 37, "L7b", 0.06496094, 8.517810e-4, 8.806960, 3.083260),
      Entry(12, 37, "L7b", 0.06496129, 8.517800e-4, 8.807100, 3.083250),
      Entry(10, 38, "L6", 0.07084071, 6.681e-4, 7.5335, 3.8016),
      Entry(10, 29, "L6", 0.07107578, 6.702e-4, 7.5815, 3.6601),  // a different trade-off
  });
  const std::vector<ParetoRow> rows = FoldParetoRepeats(pareto);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].entry["index"], 35);
  ASSERT_EQ(rows[0].repeats.size(), 2u);
  EXPECT_EQ(rows[0].repeats[0]["index"], 37);
  EXPECT_EQ(rows[0].repeats[1]["task"], 12);
  EXPECT_EQ(rows[1].entry["index"], 38);
  EXPECT_TRUE(rows[1].repeats.empty());
  EXPECT_EQ(rows[2].entry["index"], 29);
}

// Agreement in three figures is not enough, nor are equal figures at other sites; a zero
// figure compares with an absolute floor.
TEST(FoldParetoRepeats, KeepsEntriesThatDifferInAnyFigureOrSite) {
  const json pareto = json::array({
      Entry(0, 0, "L6", 0.0774, 7.354e-4, 9.0627, 0.0),
      Entry(0, 1, "L6", 0.0774, 7.354e-4, 9.0627, 0.01),   // gait deviation differs
      Entry(1, 0, "L5d", 0.0774, 7.354e-4, 9.0627, 0.0),   // other site
      Entry(2, 0, "L6", 0.0774, 7.354e-4, 9.0627, 0.0),    // the first one again
      Entry(3, 0, "L6", 0.0775, 7.354e-4, 9.0627, 0.0),    // W 1.3e-3 relative away
  });
  const std::vector<ParetoRow> rows = FoldParetoRepeats(pareto);
  ASSERT_EQ(rows.size(), 4u);
  ASSERT_EQ(rows[0].repeats.size(), 1u);
  EXPECT_EQ(rows[0].repeats[0]["task"], 2);
  EXPECT_EQ(rows[1].entry["index"], 1);
  EXPECT_EQ(rows[2].entry["task"], 1);
  EXPECT_EQ(rows[3].entry["task"], 3);
  EXPECT_TRUE(FoldParetoRepeats(json::array()).empty());
}

}  // namespace
}  // namespace primer::report
