#include "build/reservoir.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "build/geometry.hpp"

namespace slidewave {
namespace {

// Uniform in [-a, a], the same on every machine (a survey's noise).
struct Noise {
  std::uint64_t state = 88172645463325252ull;
  double operator()(double a) {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return a * (2.0 * static_cast<double>(state >> 11) / 9007199254740992.0 - 1.0);
  }
};

double distanceToLine(const Vec& p, const std::vector<Vec>& line) {
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k + 1 < line.size(); ++k)
    d = std::min(d, distanceToSegment(p, line[k], line[k + 1]));
  return d;
}

void expectPoints(const std::vector<Vec>& got, const std::vector<Vec>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t k = 0; k < got.size(); ++k) {
    EXPECT_NEAR(got[k][0], want[k][0], 1e-9) << "point " << k;
    EXPECT_NEAR(got[k][1], want[k][1], 1e-9) << "point " << k;
  }
}

// Walking up the bank, the stretch starts where it last leaves z_bottom and
// ends where it first reaches z_top; what it does below and above (here it
// crosses 790 m twice and 890 m twice) is not the layer's. Until 2026-12-24
// every segment reaching into the band had to go the bank's way, and this
// bank was refused ("between points 1 and 2").
TEST(BankStretch, RunsFromWhereTheBankLastLeavesZBottomToWhereItFirstReachesZTop) {
  const std::vector<Vec> rising = {{0, 700},  {10, 795}, {20, 785}, {30, 800}, {40, 850},
                                   {50, 880}, {60, 895}, {70, 885}, {80, 900}};
  std::string error;
  const BankStretch s = bankStretch(rising, 0, 8, 790, 890, error);
  ASSERT_TRUE(error.empty()) << error;
  expectPoints(s.points,
               {{20 + 10.0 / 3.0, 790}, {30, 800}, {40, 850}, {50, 880}, {50 + 20.0 / 3.0, 890}});
  EXPECT_FALSE(s.rough);  // it rises all the way between the two
  // The same bank drawn falling to the right (a left bank): the same stretch,
  // in the ground's order.
  std::vector<Vec> falling;
  for (auto p = rising.rbegin(); p != rising.rend(); ++p)
    falling.push_back(Vec(80 - (*p)[0], (*p)[1]));
  const BankStretch f = bankStretch(falling, 0, 8, 790, 890, error);
  ASSERT_TRUE(error.empty()) << error;
  expectPoints(f.points,
               {{30 - 20.0 / 3.0, 890}, {30, 880}, {40, 850}, {50, 800}, {60 - 10.0 / 3.0, 790}});
  EXPECT_FALSE(f.rough);
}

TEST(BankStretch, ABankThatDipsWithinTheBandIsRough) {
  const std::vector<Vec> bank = {{0, 700}, {10, 800}, {20, 795}, {30, 850}, {40, 900}};
  std::string error;
  const BankStretch s = bankStretch(bank, 0, 4, 790, 890, error);
  ASSERT_TRUE(error.empty()) << error;
  expectPoints(s.points, {{9, 790}, {10, 800}, {20, 795}, {30, 850}, {38, 890}});
  EXPECT_TRUE(s.rough);
  EXPECT_NEAR(s.length(), std::hypot(29.0, 100.0), 1e-12);  // along the chord
}

// A rough stretch that folds back behind its lower end (an overhang of
// the profile) has no layer with ends square to its chord: refused, naming
// the point; so is a layer whose elevations are upside down.
TEST(BankStretch, ARoughStretchThatFoldsBackBehindItsEndIsRefused) {
  const std::vector<Vec> bank = {{-50, 700}, {0, 790},   {-20, 800}, {50, 850},
                                 {60, 845},  {100, 890}, {120, 900}};
  ASSERT_FALSE(selfIntersects(bank, false));
  std::string error;
  EXPECT_TRUE(bankStretch(bank, 0, 6, 790, 890, error).points.empty());
  EXPECT_NE(error.find("folds back beyond the lower end of the layer at point 2"),
            std::string::npos)
      << error;
  error.clear();
  EXPECT_TRUE(bankStretch(bank, 0, 6, 890, 790, error).points.empty());
  EXPECT_NE(error.find("must be above z_bottom"), std::string::npos) << error;
}

// A rough layer is the set of points within its thickness of the stretch:
// on a straight stretch the rectangle, to round-off.
TEST(LayerPolygon, ARoughStraightStretchGivesItsRectangle) {
  BankStretch s;
  s.points = {{0, 0}, {10, 5}, {20, 10}};
  s.rough = true;
  const std::vector<Vec> poly = layerPolygon(s, 3.0);
  EXPECT_FALSE(selfIntersects(poly, true));
  EXPECT_NEAR(0.5 * signedArea2(poly), 3.0 * std::hypot(20.0, 10.0), 1e-9);
}

// On a noisy survey (401 points 0.5 m apart, +-0.4 m, with one step that
// goes back along the slope) the layer's top is the envelope of the discs
// about the stretch: every point of it exactly one thickness from the
// stretch (a missing disc or a segment offset to the wrong side puts some
// nearer or farther), the polygon simple, its area the thickness times the
// chord to within the noise.
TEST(LayerPolygon, ARoughLayersTopIsOneThicknessFromTheBankEverywhere) {
  Noise noise;
  BankStretch s;
  for (int k = 0; k <= 400; ++k) {
    const double x = 0.5 * k;
    s.points.push_back(Vec(x, 900.0 - 0.567 * x + (k == 0 || k == 400 ? 0.0 : noise(0.4))));
  }
  s.points[200] = s.points[199] + Vec(-0.3, 1.2);  // a step back up the slope
  s.rough = true;
  const double t = 10.0;
  const std::vector<Vec> poly = layerPolygon(s, t);
  ASSERT_GT(poly.size(), s.points.size());
  EXPECT_FALSE(selfIntersects(poly, true));
  for (std::size_t k = s.points.size(); k < poly.size(); ++k)
    EXPECT_NEAR(distanceToLine(poly[k], s.points), t, 1e-9 * t) << "top sample " << k;
  const double chord = (s.points.back() - s.points.front()).norm();
  EXPECT_NEAR(0.5 * signedArea2(poly), t * chord, 0.4 * chord);
}

// A thin layer on a long rough bank (3 km, 1 m thick): its top is sampled
// at most half a thickness apart, so the chords between samples stay above
// the bank. With 1024 samples (until a fix of 2026-12-24, the same session
// that brought rough layers in) they were 2.9 m apart and sagged into it.
TEST(LayerPolygon, AThinLayerOnALongRoughBankStaysAboveIt) {
  Noise noise;
  BankStretch s;
  for (int k = 0; k <= 3000; ++k)
    s.points.push_back(Vec(k, 1000.0 - 0.3 * k + (k == 0 || k == 3000 ? 0.0 : noise(0.2))));
  s.rough = true;
  const std::vector<Vec> poly = layerPolygon(s, 1.0);
  EXPECT_FALSE(selfIntersects(poly, true));
  EXPECT_GE(poly.size(), s.points.size() + 6000);
}

}  // namespace
}  // namespace slidewave
