// A solitary wave travelling along a flat channel and running up a vertical
// wall (cases/solitary-wall.json): how far the model carries a wave without
// losing it, and the run-up probe against the classical wall run-up; and the
// same wave running up a plane beach as steep as the Pontesei case's opposite
// bank (cases/solitary-beach.json), against linear long-wave theory; and
// on a milder bank (cases/solitary-beach-mild.json) the run-up with the bank
// laid along the particle lattice against the run-up on its staircase; and a
// breaking wave on a 1:19.85 beach (cases/solitary-beach-1in20.json) against
// Synolakis' laboratory run-up, the ground kept impermeable. docs/validation.md,
// "A solitary wave: travel and run-up", "A solitary wave on a sloping bank" and
// "A breaking wave on a 1:19.85 beach", has the measurements behind the bounds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>

#include "build/case_builder.hpp"
#include "build/geometry.hpp"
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

// The highest run-up R / d of a solitary wave A sech^2(gamma t), gamma =
// sqrt(3 A / 4), arriving over depth d at the toe of a plane beach whose
// still shoreline is X0 = cot(beta) depths away, by linear long-wave theory
// (Synolakis 1987, JFM 185, the canonical problem): on the beach the wave is
// B J0(2 w sqrt(X0 x)), and matching level and flux at the toe gives the
// shoreline the transfer 2 / (J0(2 w X0) - i J1(2 w X0)) of each frequency w
// of the arriving wave (time in sqrt(d / g)). Synolakis showed that the
// nonlinear shallow-water equations give the same maximum; for large
// gamma X0 it tends to his run-up law 2.831 sqrt(cot beta) A^(5/4) (1.0 %
// apart at X0 = 100, A = 0.005, here). The solitary wave's spectrum is
// A pi w / (gamma^2 sinh(pi w / (2 gamma))); the integral over w by the
// trapezoidal rule to 40 gamma (where it is below 1e-25 of its peak), the
// maximum over t by a fine scan refined by golden sections. At X0 -> 0 it
// gives the wall's linear 2 A to 1e-6.
double linearBeachRunup(double A, double X0) {
  const double gamma = std::sqrt(0.75 * A);
  constexpr int kN = 6000;
  const double dw = 40.0 * gamma / kN;
  std::vector<double> w(kN + 1), f(kN + 1);
  std::vector<std::complex<double>> T(kN + 1);
  for (int k = 0; k <= kN; ++k) {
    w[k] = k * dw;
    const double x = M_PI * w[k] / (2.0 * gamma);
    f[k] = k == 0 ? 2.0 * A / gamma : A * M_PI * w[k] / (gamma * gamma * std::sinh(x));
    f[k] *= (k == 0 || k == kN) ? 0.5 * dw / M_PI : dw / M_PI;
    const double s = 2.0 * w[k] * X0;
    T[k] = 2.0 / std::complex<double>(std::cyl_bessel_j(0.0, s), -std::cyl_bessel_j(1.0, s));
  }
  const auto eta = [&](double t) {
    double sum = 0.0;
    for (int k = 0; k <= kN; ++k) sum += f[k] * (T[k] * std::polar(1.0, -w[k] * t)).real();
    return sum;
  };
  double best_t = 0.0, best = -1.0;
  const double t0 = -3.0 / gamma, t1 = 3.0 / gamma + 4.0 * X0, step = (t1 - t0) / 400.0;
  for (double t = t0; t <= t1; t += step)
    if (const double e = eta(t); e > best) best = e, best_t = t;
  double a = best_t - step, b = best_t + step;
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int it = 0; it < 40; ++it) {
    const double c = b - g * (b - a), e = a + g * (b - a);
    if (eta(c) > eta(e))
      b = e;
    else
      a = c;
  }
  return std::max(best, eta(0.5 * (a + b)));
}

TEST(SolitaryWave, LinearBeachRunupMeetsItsLimits) {
  EXPECT_NEAR(linearBeachRunup(0.2, 1e-4), 0.4, 1e-6);  // the wall: 2 A
  // Synolakis' run-up law, the large gamma X0 limit.
  const double law = 2.831 * std::sqrt(400.0) * std::pow(0.002, 1.25);
  EXPECT_NEAR(linearBeachRunup(0.002, 400.0) / law, 1.0, 0.006);
  EXPECT_NEAR(linearBeachRunup(0.2, 220.0 / 150.0), 0.5192, 0.0005);
}

// What a beach run's record says: the incoming crest at each gauge at least
// 4 depths before the toe (nearer, the beach's reflection of the wave's front,
// 16 % of H 4 m ahead of the crest, is back over the gauge as the crest
// passes: 1.05 H read 2 m before the toe), read before the reflection from the
// beach can be back; and the highest run-up on the first bank, and when.
struct BankRecord {
  std::vector<Passage> gauges;
  double runup = -1.0, t_runup = 0.0;
};

// What a run of the beach case measured: its gauges at x = 16 and 18 m (2 and
// 4 m from the start, 6 and 4 m before the toe), its run-up (m above still water).
struct BeachRun : BankRecord {
  double linear = 0.0;  // linearBeachRunup for the wave as started, m
  double H = 0.0;
};

// The highest reading of the first run-up probe (m above still water) and
// its time, into (runup, t_runup); they stay as given if it never reads.
void highestRunup(const std::vector<ProbeSample>& samples, double& runup, double& t_runup) {
  for (const ProbeSample& s : samples)
    if (std::isfinite(s.runup[0]) && s.runup[0] > runup) runup = s.runup[0], t_runup = s.time;
}

BankRecord readBank(const Case& c, const SampleRecord& rec, double toe, double C) {
  const SolitaryWave& wave = c.regions[0].wave;
  const double d = wave.depth;
  BankRecord r;
  for (std::size_t k = 0; k < c.probes.gauge_x.size(); ++k) {
    const double x = c.probes.gauge_x[k];
    if (x <= wave.crest_x || x > toe - 4.0 * d) continue;
    r.gauges.push_back(
        incoming(rec.samples, k, d, wave.height, (toe - wave.crest_x + toe - x) / C));
  }
  highestRunup(rec.samples, r.runup, r.t_runup);
  return r;
}

BeachRun runBeach() {
  Case c = testing::loadCase("cases/solitary-beach.json");
  EXPECT_EQ(c.regions.size(), 1u);
  EXPECT_EQ(c.terrain.size(), 1u);
  const SolitaryWave wave = c.regions[0].wave;
  const double d = wave.depth, g = -c.numerics.gravity[kVertical];
  const std::vector<Vec>& line = c.terrain[0].points;  // wall, bed, toe, beach
  const double cot = (line[3][0] - line[2][0]) / (line[3][1] - line[2][1]);
  EXPECT_NEAR(cot, 220.0 / 150.0, 1e-4);  // the Pontesei bank's slope, as the case says
  BeachRun r;
  r.H = wave.height;
  r.linear = linearBeachRunup(wave.height / d, cot) * d;
  Simulation sim(c);
  SampleRecord rec;
  const RunSummary sum = sim.run(rec);
  EXPECT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  EXPECT_EQ(sum.removed, 0);
  static_cast<BankRecord&>(r) = readBank(c, rec, line[2][0], wave.celerity(g));
  for (const Passage& p : r.gauges)
    std::printf("solitary wave on the beach: crest %.4f m (%.3f H) passes at %.3f s\n", p.crest,
                p.crest / r.H, p.time);
  std::printf(
      "solitary wave on the beach: run-up %.4f m at %.2f s, linear theory %.4f m for H "
      "(%+.1f %%); %lld steps, %.1f s wall\n",
      r.runup, r.t_runup, r.linear, 100 * (r.runup / r.linear - 1),
      static_cast<long long>(sum.steps), sum.wall_seconds);
  return r;
}

// The run-up on a bank as steep as Pontesei's, against linear theory for the
// wave as started (A = 0.2, cot beta = 1.467: R = 0.519 m). Synolakis showed
// the nonlinear shallow-water maximum to be the linear one, and it matched
// his laboratory run-ups of non-breaking waves; this wave breaks on neither
// criterion (Synolakis': A < 0.818 cot^(-10/9) = 0.53; Grilli et al.'s slope
// parameter 1.521 tan(beta) / sqrt(A) = 2.3, above their 0.37 for no
// breaking). What the theory leaves out and the bound of 10 % holds:
// dispersion and the bank's steepness (at the vertical-wall limit the full
// equations run up 6.5 % above the linear 2 A, Su & Mirie), the probe's
// half-spacing (4.8 % of R), and the first-order start's few per cent over
// the 8 m to the toe. Measured +2.4 % (the case), +1.0 % at h = 2 dx, +0.7 %
// without density diffusion, +6.9 % with the cubic spline, -4.6 % at d/40
// (its wave loses 4 % before the toe, as on the flat); the same with a
// no-slip bank (water's boundary layer is far below dx). On a 1:3 beach the
// model runs 14-18 % below the theory at any dx (docs: not a test, the
// truth near breaking is open). The crests 2 and 4 m from the start: the
// start overshoots first (1.055 H at 2 m, 0.976 H at 4 m).
TEST(SolitaryWave, RunsUpAPonteseiSteepBankAsLongWaveTheorySays) {
  const BeachRun r = runBeach();
  ASSERT_EQ(r.gauges.size(), 2u);
  for (const Passage& p : r.gauges) {
    EXPECT_GT(p.crest, 0.92 * r.H);
    EXPECT_LT(p.crest, 1.08 * r.H);
  }
  EXPECT_GT(r.runup, 0.90 * r.linear);
  EXPECT_LT(r.runup, 1.10 * r.linear);
}

// cases/solitary-beach-mild.json (A = 0.2 up a 1:3 beach) in the frame turned
// by `angle` about the origin: terrain, water, run-up bank, the domain's
// bounding box and gravity turn; the probes measure in the frame of gravity
// (upOf), so the gauges' x and the still-water level stay as written, and
// the solitary wave is laid in that frame by the builder. The sound speed is
// the unturned case's (the default follows the water's z extent, which
// turning changes).
Case mildBeach(double angle) {
  Case c = testing::loadCase("cases/solitary-beach-mild.json");
  for (WallKind w : c.domain.walls) EXPECT_EQ(w, WallKind::kOpen);  // image walls do not turn
  c.numerics.sound_speed = chooseSoundSpeed(c);
  c.numerics.t_end = 5.0;  // the highest run-up comes at 4.2-4.4 s
  const double cs = std::cos(angle), sn = std::sin(angle);
  const auto turn = [&](const Vec& p) { return Vec(cs * p[0] - sn * p[1], sn * p[0] + cs * p[1]); };
  Vec lo = Vec::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (double x : {c.domain.lo[0], c.domain.hi[0]}) {
    for (double z : {c.domain.lo[kVertical], c.domain.hi[kVertical]}) {
      lo = lo.cwiseMin(turn(Vec(x, z)));
      hi = hi.cwiseMax(turn(Vec(x, z)));
    }
  }
  c.domain.lo = lo;
  c.domain.hi = hi;
  for (TerrainLine& t : c.terrain)
    for (Vec& p : t.points) p = turn(p);
  for (FluidRegion& r : c.regions)
    for (Vec& p : r.polygon) p = turn(p);
  for (RunupBank& b : c.probes.runup)
    for (Vec& p : b.line) p = turn(p);
  c.numerics.gravity = turn(c.numerics.gravity);
  return c;
}

struct MildRun : BankRecord {  // gauges at x = 16 and 18 m along the frame of gravity
  std::size_t fluid = 0;
};

MildRun runMild(double angle) {
  const Case c = mildBeach(angle);
  const SolitaryWave& wave = c.regions[0].wave;
  Simulation sim(c);
  SampleRecord rec;
  const RunSummary sum = sim.run(rec);
  EXPECT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  EXPECT_EQ(sum.removed, 0);
  MildRun r;
  r.fluid = sim.initialFluidCount();
  // The toe at x = 22 m, as the case's description says.
  static_cast<BankRecord&>(r) = readBank(c, rec, 22.0, wave.celerity(c.numerics.gravity.norm()));
  for (const Passage& p : r.gauges)
    std::printf("1:3 beach turned %+.4f rad: crest %.4f m passes at %.3f s\n", angle, p.crest,
                p.time);
  std::printf(
      "1:3 beach turned %+.4f rad: %zu fluid particles, run-up %.4f m at %.2f s; %lld "
      "steps, %.1f s wall\n",
      angle, r.fluid, r.runup, r.t_runup, static_cast<long long>(sum.steps), sum.wall_seconds);
  return r;
}

// Terrain wall particles sit on the fluid's lattice (docs/physics.md), so a
// sloping bank is a staircase of steps dx high. On a 1:3 beach the model runs
// up 16-21 % below linear long-wave theory, its tongue one particle thick on
// the staircase: is it the staircase? Turned by -beta the beach lies along
// the lattice, one straight row of wall particles, and the flat bed and back
// wall become the staircases the wave crosses first. The run-ups of the two
// frames must agree within 8 %: small changes to the numerics move this
// case's run-up by up to 3 % either way (5 % shorter steps 1.2 %, h = 2 dx
// 1.1 %; docs/validation.md), twice that for two runs, and a staircase
// costing the run-up's whole shortfall (15-20 %) fails. Measured: 0.5455 m
// on the staircase, 0.5787 m along the lattice (+6.1 %, of which the higher
// arriving wave, below, explains 5 % by the run-up law's A^(5/4)): the
// staircase is not the shortfall. (Until 2026-12-21, with the mirrored wall
// velocity in the continuity sum that let fluid into the staircase's
// risers, 0.592 and 0.565 m.) The crests 4 m from the start, before the toe:
// the turned one not worn down by its bed's staircase, at least 0.96 of the
// lattice's, and at most 1.06 of it: the two starts differ by 4-5 % either
// way, as the lattice lies along or across the wave (2 m from the start the
// lattice's overshoots to 1.055 H, 0.2110 against 0.2025 m; 4 m from it
// 0.1950 against 0.2031 m, 1.042; before 2026-12-21 1.031). Not the start's
// pressure: the lattice frame started hydrostatic below the wave's surface,
// as the turned one is, reads the same 1.211 m at 2 m on the steep beach as
// from the columns' tops.
TEST(SolitaryWave, RunsUpAMildBankAsHighWithTheBankAlongTheLattice) {
  const double beta = std::atan2(2.0, 6.0);  // the beach rises 2 m over 6 m
  const MildRun stairs = runMild(0.0), along = runMild(-beta);
  ASSERT_EQ(stairs.gauges.size(), 2u);
  ASSERT_EQ(along.gauges.size(), 2u);
  EXPECT_GT(along.gauges[1].crest / stairs.gauges[1].crest, 0.96);
  EXPECT_LT(along.gauges[1].crest / stairs.gauges[1].crest, 1.06);
  EXPECT_NEAR(along.runup / stairs.runup, 1.0, 0.08);
  // The same water, to a few lattice points along the turned boundaries.
  EXPECT_NEAR(static_cast<double>(along.fluid) / stairs.fluid, 1.0, 0.02);
}

// The record of a run and, at every snapshot, how far the deepest fluid
// particle lies behind the terrain line (signed distance, negative behind).
struct GroundRecord : SampleRecord {
  explicit GroundRecord(std::vector<Vec> line) : line_(std::move(line)) {}
  void onSnapshot(const Snapshot& s) override {
    double deepest = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < s.count; ++i) {
      if (s.kind[i] != 0) continue;
      const Vec p(s.position[kDim * i], s.position[kDim * i + kVertical]);
      deepest = std::min(deepest, sideOfLine(p, line_).signed_distance);
    }
    behind.push_back(deepest);
    times.push_back(s.time);
  }
  std::vector<double> behind, times;

 private:
  std::vector<Vec> line_;
};

// A solitary wave of A = 0.3 breaking on a 1:19.85 beach, the case of
// Synolakis' (1987) laboratory run-ups (NTHMP benchmark problem 4): his
// highest run-up for this wave is R/d = 0.55, against 2.8 by the
// non-breaking run-up law, so the run-up is the breaking bore's.
//  The ground holds the water: at every snapshot no fluid particle lies more
// than dx behind the line (the staircase of wall particles puts a notch's
// floor, the top wall particle's top, up to dx/2 behind it, and a fluid
// particle rests dx/2 above that; measured at most 0.67 dx), and none
// leaves the domain. Until 2026-12-21 terrain wall particles entered the
// continuity sum with the fluid's velocity mirrored through the line's
// normal: fluid running along the beach was not compressed against the
// staircase's risers, crept into the wall band and fell through the ground
// (2.5 s in, a particle 1 dx behind; 26 dx at 12 s; 54 particles out of the
// domain by 16 s). The terrain guard (since 2026-12-21) puts back what gets
// deeper than dx, which would hide a leak from the depth check: the walls
// must hold this wave by themselves, no particle put back (measured none).
//  The run-up, within 20 % of the laboratory's: the thin tongue of a bore on
// a mild beach is one to three particles thick over metres of beach, and the
// probe's reading (a particle with two neighbours) jumps by 0.1-0.2 d as
// pieces of it climb and drain (docs/validation.md); the laboratory's
// breaking run-ups scatter by about 10 % around a fit. Measured 0.639 d
// (+16 %) at 13.5 s, the continuous tongue's 0.48-0.52 d before it; with
// the mirrored wall velocity the reading rose to 0.84 d on stray particles.
TEST(SolitaryWave, ABreakingWaveOnAMildBeachRunsUpAsInTheLaboratoryAndStaysOutOfTheGround) {
  const Case c = testing::loadCase("cases/solitary-beach-1in20.json");
  ASSERT_EQ(c.terrain.size(), 1u);
  const std::vector<Vec>& line = c.terrain[0].points;  // wall, bed, toe, beach
  EXPECT_NEAR((line[3][0] - line[2][0]) / (line[3][1] - line[2][1]), 19.85, 1e-9);
  const SolitaryWave& wave = c.regions[0].wave;
  EXPECT_EQ(wave.height / wave.depth, 0.3);
  const double dx = c.numerics.dx;
  Simulation sim(c);
  GroundRecord rec(line);
  const RunSummary sum = sim.run(rec);
  ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  EXPECT_EQ(sum.removed, 0);
  EXPECT_EQ(sum.ground_returns, 0);
  ASSERT_GE(rec.behind.size(), 28u);  // every 0.5 s for 14 s
  double deepest = 0.0;
  for (std::size_t k = 0; k < rec.behind.size(); ++k) {
    EXPECT_GT(rec.behind[k], -dx) << "a fluid particle in the ground at t = " << rec.times[k];
    deepest = std::min(deepest, rec.behind[k]);
  }
  double runup = -1.0, t_runup = 0.0;
  highestRunup(rec.samples, runup, t_runup);
  const double lab = 0.55 * wave.depth;
  std::printf(
      "breaking wave on the 1:19.85 beach: run-up %.4f m at %.2f s, laboratory %.4f m "
      "(%+.1f %%); deepest fluid %.2f dx behind the ground; %lld removed, %lld put back; %lld "
      "steps, %.1f s wall\n",
      runup, t_runup, lab, 100 * (runup / lab - 1), -deepest / dx,
      static_cast<long long>(sum.removed), static_cast<long long>(sum.ground_returns),
      static_cast<long long>(sum.steps), sum.wall_seconds);
  EXPECT_NEAR(runup / lab, 1.0, 0.20);
}

}  // namespace
}  // namespace slidewave
