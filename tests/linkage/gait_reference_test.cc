// The gait's angles, rates, accelerations and parameter derivatives against a reference
// recorded with the engine before its speed work (commit c1fe4be, the row-by-row dyad kernels):
// the fast kernels must reproduce it to 1e-12 of each quantity's scale, at several parameter
// sets, for all parameters and for a subset of them (the primer sites, as a plant sets them).
//
// data/aerobat_gait_reference.txt holds, per parameter set, every 20th of 360 samples and every
// output angle: angle, rate, acceleration, two fixed projections of d_angle and of d_rate (in
// file units per parameter: rad per mm or per degree), and how many entries of each derivative
// row are significant (above 1e-8 of the row's largest; round-off residues of entries that are
// 0 analytically may come out as exactly 0 or 1e-15, so exact zeros are not compared here, but
// the columns no dyad reaches are checked to be exactly 0 below).
// To re-record (only for a deliberate change of the numbers, with the reason in the commit):
//   PRIMER_WRITE_GAIT_REFERENCE=tests/linkage/data/aerobat_gait_reference.txt linkage_gait_test

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/units.h"
#include "linkage/gait.h"
#include "linkage/linkage.h"
#include "linkage/mechanism_io.h"
#include "test_mechanisms.h"

namespace primer::linkage {
namespace {

constexpr int kSamples = 360;
constexpr int kEvery = 20;
constexpr int kColumns = 11;  // set sample angle | angle rate accel pa1 pa2 pr1 pr2 na nr

// The parameter sets: nominal, the primers moved, and a perturbed design.
std::vector<VectorX> ParameterSets(const Linkage& linkage) {
  const VectorX p0 = linkage.nominal_parameters();
  auto at = [&](const char* name) { return linkage.ParameterIndex(name); };
  VectorX primers = p0;
  primers[at("L3b")] += 1.0e-3;
  primers[at("L5a")] += 2.0e-3;
  primers[at("L5b")] -= 0.5e-3;
  VectorX design = p0;
  design[at("P8x")] += 0.5e-3;
  design[at("L4")] += 0.3e-3;
  design[at("alpha3")] += DegreesToRadians(2.0);
  design[at("L7b")] -= 1.0e-3;
  design[at("L2c")] += 0.2e-3;
  design[at("L3b")] += 3.0e-3;
  return {p0, primers, design};
}

// Fixed weights for the projections, per parameter, scaled from SI to file units.
void Weights(const Linkage& linkage, VectorX* w1, VectorX* w2) {
  const int np = linkage.num_parameters();
  w1->resize(np);
  w2->resize(np);
  for (int j = 0; j < np; ++j) {
    const double unit = 1.0 / linkage.mechanism().parameters[j].ToFileUnit(1.0);
    (*w1)[j] = unit / (1.0 + j);
    (*w2)[j] = unit * std::cos(1.7 * j + 0.3);
  }
}

// One line per (set, sample, angle); `columns` (size np) selects which derivative columns count
// (the others are replaced by 0 in the projections, for a subset workspace).
std::vector<std::vector<double>> Signature(const Linkage& linkage, LinkageWorkspace* ws,
                                           const std::vector<bool>& columns) {
  VectorX w1, w2;
  Weights(linkage, &w1, &w2);
  for (int j = 0; j < linkage.num_parameters(); ++j) {
    if (!columns[j]) w1[j] = w2[j] = 0.0;
  }
  std::vector<std::vector<double>> rows;
  GaitOptions options;
  options.num_samples = kSamples;
  Gait gait;
  const std::vector<VectorX> sets = ParameterSets(linkage);
  const int na = linkage.num_angles();
  for (std::size_t s = 0; s < sets.size(); ++s) {
    const GaitSummary summary = ComputeGait(linkage, sets[s], options, ws, &gait);
    EXPECT_TRUE(summary.IsUsable()) << summary.FullReport();
    for (int i = 0; i < kSamples; i += kEvery) {
      for (int a = 0; a < na; ++a) {
        const auto da = gait.d_angle.row(static_cast<Eigen::Index>(i) * na + a);
        const auto dr = gait.d_rate.row(static_cast<Eigen::Index>(i) * na + a);
        double za = 0, zr = 0;
        const double ma = da.lpNorm<Eigen::Infinity>(), mr = dr.lpNorm<Eigen::Infinity>();
        for (int j = 0; j < linkage.num_parameters(); ++j) {
          if (!columns[j]) continue;
          za += std::abs(da[j]) > 1e-8 * ma ? 1 : 0;
          zr += std::abs(dr[j]) > 1e-8 * mr ? 1 : 0;
        }
        rows.push_back({static_cast<double>(s), static_cast<double>(i), static_cast<double>(a),
                        gait.angle(i, a), gait.rate(i, a), gait.acceleration(i, a), da.dot(w1),
                        da.dot(w2), dr.dot(w1), dr.dot(w2), za, zr});
      }
    }
  }
  return rows;
}

std::vector<std::vector<double>> ReadReference(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::vector<double> row;
    double v;
    while (fields >> v) row.push_back(v);
    rows.push_back(row);
  }
  return rows;
}

// Compares a full-parameter signature with the reference file.
void ExpectMatchesReference(const std::vector<std::vector<double>>& rows) {
  const std::string path = testing::DataPath("aerobat_gait_reference.txt");
  const std::vector<std::vector<double>> ref = ReadReference(path);
  ASSERT_EQ(ref.size(), rows.size()) << path;
  // Scale of each quantity: its largest magnitude over the reference.
  std::vector<double> scale(kColumns + 1, 0.0);
  for (const auto& r : ref) {
    ASSERT_EQ(r.size(), static_cast<std::size_t>(kColumns + 1));
    for (int c = 3; c <= kColumns; ++c) scale[c] = std::max(scale[c], std::abs(r[c]));
  }
  for (std::size_t k = 0; k < ref.size(); ++k) {
    for (int c = 0; c < 3; ++c) ASSERT_EQ(rows[k][c], ref[k][c]);
    const std::string where = "set " + std::to_string(static_cast<int>(ref[k][0])) +
                              " sample " + std::to_string(static_cast<int>(ref[k][1])) +
                              " angle " + std::to_string(static_cast<int>(ref[k][2]));
    for (int c = 3; c < 10; ++c) {
      EXPECT_NEAR(rows[k][c], ref[k][c], 1e-12 * scale[c]) << where << " quantity " << c;
    }
    // The significant entries are the same ones.
    EXPECT_EQ(rows[k][10], ref[k][10]) << where;
    EXPECT_EQ(rows[k][11], ref[k][11]) << where;
  }
}

TEST(GaitReference, AllParameterDerivativesMatchTheRecordedReference) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage);
  const std::vector<bool> all(linkage.num_parameters(), true);
  const std::vector<std::vector<double>> rows = Signature(linkage, &ws, all);
  if (const char* out = std::getenv("PRIMER_WRITE_GAIT_REFERENCE")) {
    std::FILE* f = std::fopen(out, "w");
    ASSERT_NE(f, nullptr) << out;
    std::fprintf(f,
                 "# set sample angle | angle rate accel d_angle.w1 d_angle.w2 d_rate.w1 "
                 "d_rate.w2 significant(d_angle) significant(d_rate); see "
                 "gait_reference_test.cc\n");
    for (const auto& r : rows) {
      for (std::size_t c = 0; c < r.size(); ++c) {
        std::fprintf(f, c < 3 ? "%.0f " : "%.17g ", r[c]);
      }
      std::fprintf(f, "\n");
    }
    std::fclose(f);
    FAIL() << "wrote " << out << "; unset PRIMER_WRITE_GAIT_REFERENCE to compare";
  }
  ExpectMatchesReference(rows);
}

// Columns a link's angle cannot depend on are exactly 0: L7a and Ltip (read by no dyad) in
// every row, and for the links of the first dyad (coupler, humerus) every parameter of the
// later loops.
TEST(GaitReference, UnreachableColumnsAreExactlyZero) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace ws(linkage);
  GaitOptions options;
  options.num_samples = 72;
  Gait gait;
  const int na = linkage.num_angles();
  std::vector<int> never, later;
  for (const char* name : {"L7a", "Ltip"}) never.push_back(linkage.ParameterIndex(name));
  for (const char* name : {"P8x", "P8y", "L2b", "L2c", "L3a", "L4", "L5a", "L5b", "L5c", "L5d",
                           "L6", "L7b", "L7c"}) {
    later.push_back(linkage.ParameterIndex(name));
  }
  const int first_dyad[] = {linkage.AngleIndex("coupler"), linkage.AngleIndex("shoulder")};
  for (const VectorX& p : ParameterSets(linkage)) {
    ASSERT_TRUE(ComputeGait(linkage, p, options, &ws, &gait).IsUsable());
    for (int i = 0; i < options.num_samples; ++i) {
      for (int a = 0; a < na; ++a) {
        const Eigen::Index r = static_cast<Eigen::Index>(i) * na + a;
        for (int j : never) {
          ASSERT_EQ(gait.d_angle(r, j), 0.0);
          ASSERT_EQ(gait.d_rate(r, j), 0.0);
        }
      }
      for (int a : first_dyad) {
        const Eigen::Index r = static_cast<Eigen::Index>(i) * na + a;
        for (int j : later) {
          ASSERT_EQ(gait.d_angle(r, j), 0.0) << linkage.mechanism().parameters[j].name;
          ASSERT_EQ(gait.d_rate(r, j), 0.0) << linkage.mechanism().parameters[j].name;
        }
      }
    }
  }
}

// A workspace restricted to a subset of the parameters, in any order (the primer sites, as a
// plant sets them; the later loops' parameters first; the earlier loops' first; all of them
// backwards: the kernels' column widths differ in each) gives, in those columns, what the full workspace gives, and zeros
// elsewhere.
class GaitSubset : public ::testing::TestWithParam<std::vector<std::string>> {};

TEST_P(GaitSubset, ColumnsEqualTheFullOnes) {
  const Linkage linkage(LoadMechanism("aerobat"));
  LinkageWorkspace full(linkage), sites(linkage);
  std::vector<int> primer;
  for (const std::string& name : GetParam()) primer.push_back(linkage.ParameterIndex(name));
  if (primer.empty()) {
    for (int j = linkage.num_parameters() - 1; j >= 0; --j) primer.push_back(j);
  }
  sites.SetDerivativeParameters(primer);
  GaitOptions options;
  options.num_samples = 90;
  Gait gf, gs;
  for (const VectorX& p : ParameterSets(linkage)) {
    ASSERT_TRUE(ComputeGait(linkage, p, options, &full, &gf).IsUsable());
    ASSERT_TRUE(ComputeGait(linkage, p, options, &sites, &gs).IsUsable());
    EXPECT_EQ(gf.angle, gs.angle);
    for (Eigen::Index r = 0; r < gf.d_angle.rows(); ++r) {
      for (int j = 0; j < linkage.num_parameters(); ++j) {
        const bool site = std::find(primer.begin(), primer.end(), j) != primer.end();
        if (site) {
          EXPECT_NEAR(gs.d_angle(r, j), gf.d_angle(r, j), 1e-12 * (1 + std::abs(gf.d_angle(r, j))));
          EXPECT_NEAR(gs.d_rate(r, j), gf.d_rate(r, j), 1e-12 * (1 + std::abs(gf.d_rate(r, j))));
        } else {
          ASSERT_EQ(gs.d_angle(r, j), 0.0);
          ASSERT_EQ(gs.d_rate(r, j), 0.0);
        }
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Subsets, GaitSubset,
    ::testing::Values(std::vector<std::string>{"L3b", "L5a", "L5b"},
                      std::vector<std::string>{"L5c", "L7b", "L6", "L5d", "L3b", "P1x"},
                      // the first two dyads' parameters in the first 4 columns, the rocker's
                      // pin for rod 6 (a point the second dyad passes on) after them
                      std::vector<std::string>{"L3b", "L5a", "L5b", "L2b", "L5c", "L5d", "L6"},
                      std::vector<std::string>{}));  // empty: all, in reverse order

}  // namespace
}  // namespace primer::linkage
