#include "aero/planform.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"

namespace primer::aero {
namespace {

// Strip areas are exact integrals of a piecewise linear chord, so they sum to the membrane area
// up to round-off in a few dozen operations.
constexpr double kAreaRoundOff = 1e-12;
// §4 gives one wing's area as 0.0239 m², three significant figures: half a unit in the last
// place.
constexpr double kPublishedAreaTolerance = 0.00005;

// Trapezoid integration of (leading - trailing) over a polyline given in millimetres,
// written independently of the library (which interpolates and splits at strip boundaries).
double PolylineAreaM2(const std::vector<double>& y_mm, const std::vector<double>& le_mm,
                      const std::vector<double>& te_mm) {
  double area_mm2 = 0.0;
  for (std::size_t i = 0; i + 1 < y_mm.size(); ++i) {
    const double c0 = le_mm[i] - te_mm[i];
    const double c1 = le_mm[i + 1] - te_mm[i + 1];
    area_mm2 += 0.5 * (c0 + c1) * (y_mm[i + 1] - y_mm[i]);
  }
  return area_mm2 * 1e-6;
}

double ProximalAreaM2() { return PolylineAreaM2({0, 50}, {63.5, 76.5}, {-95.6, -111}); }
double DistalAreaM2() {
  return PolylineAreaM2({0, 8.5, 84, 132}, {76.5, 80.7, 118, 101}, {-111, -115, 17.05, 101});
}

TEST(MakeStrips, AreasSumToTheMembraneAreas) {
  const std::vector<Strip> strips = MakeStrips(WingPlanform{});
  double proximal = 0.0, distal = 0.0;
  for (const Strip& s : strips) (s.segment == Segment::kProximal ? proximal : distal) += s.area_m2;
  EXPECT_NEAR(proximal, ProximalAreaM2(), kAreaRoundOff);
  EXPECT_NEAR(distal, DistalAreaM2(), kAreaRoundOff);
}

TEST(MakeStrips, OneWingIsAbout0p0239SquareMetres) {
  double total = 0.0;
  for (const Strip& s : MakeStrips(WingPlanform{})) total += s.area_m2;
  EXPECT_NEAR(total, 0.0239, kPublishedAreaTolerance);
}

TEST(MakeStrips, TwoProximalAndSixDistalStripsOfEqualWidth) {
  const std::vector<Strip> strips = MakeStrips(WingPlanform{});
  ASSERT_EQ(strips.size(), 8u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(strips[k].segment, Segment::kProximal);
    EXPECT_EQ(strips[k].index_in_membrane, k);
    EXPECT_NEAR(strips[k].width_m, 0.025, 1e-15);
    EXPECT_NEAR(strips[k].mid_span_y_m, 0.0125 + 0.025 * k, 1e-15);
    EXPECT_NEAR(strips[k].span_station_m, 0.025 + 0.0125 + 0.025 * k, 1e-15);
  }
  for (int k = 0; k < 6; ++k) {
    const Strip& s = strips[2 + k];
    EXPECT_EQ(s.segment, Segment::kDistal);
    EXPECT_EQ(s.index_in_membrane, k);
    EXPECT_NEAR(s.width_m, 0.022, 1e-15);
    EXPECT_NEAR(s.mid_span_y_m, 0.011 + 0.022 * k, 1e-15);
    EXPECT_NEAR(s.span_station_m, 0.075 + 0.011 + 0.022 * k, 1e-15);
  }
}

TEST(MakeStrips, ChordAndQuarterChordAtMidSpan) {
  const std::vector<Strip> strips = MakeStrips(WingPlanform{});
  // Proximal strip 0 at y = 12.5 mm, a quarter of the way along the linear edges.
  {
    const double le = 63.5 + 0.25 * (76.5 - 63.5), te = -95.6 + 0.25 * (-111 + 95.6);
    const double chord = le - te;  // 166.2 mm
    EXPECT_NEAR(strips[0].chord_m, chord * 1e-3, 1e-12);
    EXPECT_NEAR(strips[0].p_SQ_S.x(), (le - chord / 4) * 1e-3, 1e-12);
    EXPECT_NEAR(strips[0].p_SQ_S.y(), 12.5e-3, 1e-15);
    EXPECT_EQ(strips[0].p_SQ_S.z(), 0.0);
  }
  // Distal strip 5 at y = 121 mm, between the stations at 84 and 132 mm.
  {
    const double t = (121.0 - 84.0) / (132.0 - 84.0);
    const double le = 118 + t * (101 - 118), te = 17.05 + t * (101 - 17.05);
    const double chord = le - te;
    EXPECT_NEAR(strips[7].chord_m, chord * 1e-3, 1e-12);
    EXPECT_NEAR(strips[7].p_SQ_S.x(), (le - chord / 4) * 1e-3, 1e-12);
    EXPECT_NEAR(strips[7].p_SQ_S.y(), 121e-3, 1e-15);
  }
}

TEST(WingPlanform, FullSpanIs414Millimetres) {
  EXPECT_NEAR(WingPlanform{}.full_span_m(), 0.414, 1e-15);
}

TEST(WingPlanform, DefaultsAreValid) {
  std::string why;
  EXPECT_TRUE(WingPlanform{}.IsValid(&why)) << why;
}

// Each bad planform must be rejected with a message naming the field, its value and the rule.
struct BadPlanformCase {
  std::string name;
  void (*spoil)(WingPlanform*);
  std::string expected_message_part;
};

class WingPlanformBad : public ::testing::TestWithParam<BadPlanformCase> {};

TEST_P(WingPlanformBad, IsValidNamesTheField) {
  WingPlanform p;
  GetParam().spoil(&p);
  std::string why;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_NE(why.find(GetParam().expected_message_part), std::string::npos) << why;
  try {
    MakeStrips(p);
    ADD_FAILURE() << "MakeStrips accepted a bad planform";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(GetParam().expected_message_part), std::string::npos)
        << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, WingPlanformBad,
    ::testing::Values(
        BadPlanformCase{"zero_strips", [](WingPlanform* p) { p->distal.num_strips = 0; },
                        "distal.num_strips = 0, must be >= 1"},
        BadPlanformCase{"negative_body_radius", [](WingPlanform* p) { p->body_radius_m = -0.01; },
                        "body_radius_m = -0.01"},
        BadPlanformCase{"trailing_ahead_of_leading",
                        [](WingPlanform* p) { p->proximal.trailing_edge_x_m[1] = 0.1; },
                        "proximal.trailing_edge_x_m[1] = 0.1, must be <= leading_edge_x_m[1]"},
        BadPlanformCase{"stations_not_increasing",
                        [](WingPlanform* p) { p->distal.station_y_m[2] = 0.005; },
                        "distal.station_y_m[2] = 0.005, must be > station_y_m[1]"},
        BadPlanformCase{"size_mismatch",
                        [](WingPlanform* p) { p->distal.leading_edge_x_m.pop_back(); },
                        "distal.leading_edge_x_m has 3 entries, must have 4"},
        BadPlanformCase{"not_from_root", [](WingPlanform* p) { p->proximal.station_y_m[0] = 0.001; },
                        "proximal.station_y_m[0] = 0.001, must be 0"},
        BadPlanformCase{"not_finite",
                        [](WingPlanform* p) { p->distal.leading_edge_x_m[0] = std::nan(""); },
                        "distal.leading_edge_x_m[0] = nan, must be finite"},
        BadPlanformCase{"zero_chord_strip",
                        [](WingPlanform* p) {
                          p->distal.leading_edge_x_m = p->distal.trailing_edge_x_m;
                        },
                        "distal: chord at the mid-span of strip 0"}),
    [](const ::testing::TestParamInfo<BadPlanformCase>& info) { return info.param.name; });

TEST(Segment, StringsRoundTripAndBadTextThrows) {
  for (const Segment s : {Segment::kProximal, Segment::kDistal}) {
    EXPECT_EQ(SegmentFromString(ToString(s)), s);
  }
  try {
    SegmentFromString("elbow");
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'elbow' is not one of: proximal, distal"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace primer::aero
