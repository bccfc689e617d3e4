// A solitary wave travelling along a flat channel and running up a vertical
// wall (cases/solitary-wall.json): how far the model carries a wave without
// losing it, and the run-up probe against the classical wall run-up.
// docs/validation.md, "A solitary wave: travel and run-up", has the
// measurements behind the bounds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave {
namespace {

using testing::SampleRecord;

// Su & Mirie (1980): the highest run-up of a solitary wave of amplitude
// A = H / d on a vertical wall, R / d = 2 A + A^2 / 2 + 3 A^3 / 4.
double suMirieRunup(double A) { return 2.0 * A + 0.5 * A * A + 0.75 * A * A * A; }

// One gauge's record of the incoming wave (before its reflection returns).
struct Passage {
  double crest = -1.0;  // eta at the crest, the mean of the 5 samples around the highest, m
  double time = 0.0;    // crest passage: the centroid in time of eta - H/2 where eta > H/2, s
};

Passage incoming(const std::vector<ProbeSample>& samples, std::size_t g, double d, double H,
                 double t_back) {
  Passage p;
  std::size_t top = 0;
  double highest = -1.0;
  for (std::size_t j = 0; j < samples.size() && samples[j].time < t_back; ++j)
    if (std::isfinite(samples[j].gauges[g]) && samples[j].gauges[g] - d > highest) {
      highest = samples[j].gauges[g] - d;
      top = j;
    }
  if (top < 2 || top + 2 >= samples.size()) return p;
  p.crest = 0.0;
  for (std::size_t j = top - 2; j <= top + 2; ++j) p.crest += (samples[j].gauges[g] - d) / 5.0;
  // The part of the wave above H/2 around the crest: a symmetric wave passes
  // its crest at the centroid, which no single noisy sample decides.
  std::size_t a = top, b = top;
  while (a > 0 && samples[a - 1].gauges[g] - d > 0.5 * H) --a;
  while (b + 1 < samples.size() && samples[b + 1].gauges[g] - d > 0.5 * H) ++b;
  double w = 0.0, wt = 0.0;
  for (std::size_t j = a; j <= b; ++j) {
    const double e = samples[j].gauges[g] - d - 0.5 * H;
    w += e;
    wt += e * samples[j].time;
  }
  p.time = wt / w;
  return p;
}

// What a run of the case measured.
struct WaveRun {
  std::vector<Passage> gauges;  // x = 13, 17, 21, 25 m: 4 to 16 depths of travel
  double celerity = 0.0;        // the least-squares slope of x against passage time, m/s
  double runup = 0.0;           // highest on the wall, m above still water
  double su_mirie = 0.0;        // Su & Mirie's run-up for the height arriving at 25 m, m
  double C = 0.0, H = 0.0, d = 0.0, dx = 0.0;
};

WaveRun runCase(double h_over_dx) {
  Case c = testing::loadCase("cases/solitary-wall.json");
  EXPECT_EQ(c.regions.size(), 1u);
  c.numerics.h_over_dx = h_over_dx;
  const SolitaryWave wave = c.regions[0].wave;
  WaveRun r;
  r.d = wave.depth;
  r.H = wave.height;
  r.C = wave.celerity(-c.numerics.gravity[kVertical]);
  r.dx = c.numerics.dx;
  EXPECT_EQ(r.H / r.d, 0.2);  // as the case file's description says

  Simulation sim(c);
  SampleRecord rec;
  const RunSummary sum = sim.run(rec);
  EXPECT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  EXPECT_EQ(sum.removed, 0);
  std::vector<double> xs, ts;
  for (std::size_t k = 0; k < c.probes.gauge_x.size(); ++k) {
    const double x = c.probes.gauge_x[k];
    if (x <= wave.crest_x) continue;
    // The reflection from the wall at x = 30 m returns over the gauge then.
    const double t_back = (2.0 * c.domain.hi[0] - wave.crest_x - x) / r.C - 2.0 * r.d / r.C;
    r.gauges.push_back(incoming(rec.samples, k, r.d, r.H, t_back));
    xs.push_back(x);
    ts.push_back(r.gauges.back().time);
  }
  double mx = 0.0, mt = 0.0;
  for (std::size_t k = 0; k < xs.size(); ++k) {
    mx += xs[k] / xs.size();
    mt += ts[k] / xs.size();
  }
  double sxt = 0.0, sxx = 0.0;
  for (std::size_t k = 0; k < xs.size(); ++k) {
    sxt += (xs[k] - mx) * (ts[k] - mt);
    sxx += (xs[k] - mx) * (xs[k] - mx);
  }
  r.celerity = sxx / sxt;
  for (const ProbeSample& s : rec.samples)
    if (std::isfinite(s.runup[0])) r.runup = std::max(r.runup, s.runup[0]);
  if (r.gauges.empty()) return r;  // expectTheWave fails on it
  r.su_mirie = suMirieRunup(r.gauges.back().crest / r.d) * r.d;
  for (std::size_t k = 0; k < r.gauges.size(); ++k)
    std::printf(
        "solitary wave, h = %.2f dx: x = %4.1f m, crest %.4f m (%.3f H), passes at %.3f s\n",
        h_over_dx, xs[k], r.gauges[k].crest, r.gauges[k].crest / r.H, r.gauges[k].time);
  std::printf(
      "solitary wave, h = %.2f dx: celerity %.3f m/s against sqrt(g (d + H)) = %.3f (%+.1f %%); "
      "run-up %.4f m, Su & Mirie %.4f m for the arriving %.4f m (%+.1f %%), %.4f m for H; "
      "%lld steps, %.1f s wall\n",
      h_over_dx, r.celerity, r.C, 100 * (r.celerity / r.C - 1), r.runup, r.su_mirie,
      r.gauges.back().crest, 100 * (r.runup / r.su_mirie - 1), suMirieRunup(r.H / r.d) * r.d,
      static_cast<long long>(sum.steps), sum.wall_seconds);
  return r;
}

// The bounds both tests share, with the crest's band [crest_lo, crest_hi] H
// their own.
//  Celerity: sqrt(g (d + H)) is the first-order speed; the full equations'
// wave of this height runs 0.1 % slower (Fenton 1972). The model's wave runs
// faster at d/20: +5.3 % with h = 1.5 dx (-0.5 % at d/40), +1.7 % with 2 dx
// (docs), a discretisation error that converges. The bound [-1 %, +8 %]
// holds that; a gravity 10 % too strong adds 5 % and fails.
//  Run-up on the wall, against Su & Mirie for the wave that arrives (its
// height 5 d before the wall), which separates the run-up from the travel:
// Su & Mirie agree with Maxworthy's (1976) experiments and Cooker et al.'s
// (1997) potential-flow computations to a few per cent for A <= 0.3; the
// probe reads the top of a particle (centre + dx/2), so the bound is half a
// spacing (6 % of R). Measured -2.9 % (1.5 dx) and -3.0 % (2 dx) at d/20,
// -1.4 % at d/40; without density diffusion (delta = 0) the run-up falls
// 10 % short and fails.
void expectTheWave(const WaveRun& r, double crest_lo, double crest_hi) {
  ASSERT_EQ(r.gauges.size(), 4u);
  for (const Passage& p : r.gauges) {
    EXPECT_GT(p.crest, crest_lo * r.H);
    EXPECT_LT(p.crest, crest_hi * r.H);
  }
  EXPECT_GT(r.celerity, 0.99 * r.C);
  EXPECT_LT(r.celerity, 1.08 * r.C);
  EXPECT_NEAR(r.runup, r.su_mirie, 0.5 * r.dx);
}

// The case as it is, with the default kernel and h = 1.5 dx. The wave keeps
// its height: a first-order start is not an exact solitary wave of the full
// equations, it sheds a small tail and its height moves by a few per cent
// (measured 0.937-0.974 H; over a longer channel this spacing loses about
// 0.6 % a depth beyond 16 d, docs). A model that lost 1 % of the height per
// depth travelled would read 0.84 H at 16 d; a start without the wave's
// velocities would split into two waves of about H/2.
TEST(SolitaryWave, TravelsSixteenDepthsAndRunsUpTheWallAsSuAndMirieSay) {
  expectTheWave(runCase(1.5), 0.90, 1.02);
}

// With h = 2 dx (what docs/cases.md recommends for waves that travel far)
// the Wendland kernel carries the wave without loss: measured 0.99-1.03 H
// here and over 44 depths (docs). The floor of 0.98 H fails at h = 1.5 dx
// (0.937 H at x = 17 m).
TEST(SolitaryWave, KeepsItsHeightWithTheWiderKernel) { expectTheWave(runCase(2.0), 0.98, 1.05); }

}  // namespace
}  // namespace slidewave
