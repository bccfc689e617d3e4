// The paper's third case (section 5): the Pontesei landslide on the
// synthetic cross-section of cases/pontesei.json, at the real filling (787 m)
// and at the maximum (800 m). docs/validation.md has the numbers and pictures.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave {
namespace {

using testing::SampleRecord;

struct Outcome {
  RunSummary sum;
  double runup_max = -1e9, runup_time = 0.0, slide_ke_peak = 0.0, slide_ke_end = 0.0;
  // The slide's mean kinetic energy over 20-40 s and over 40-60 s.
  double slide_ke_20_40 = 0.0, slide_ke_40_60 = 0.0;
  double overtopping = 0.0, front0 = 0.0, front1 = 0.0;
  double slide_mass0 = 0.0, slide_mass1 = 0.0;
  // At the end: the lake's surface over the valley (the median over 4 m
  // columns at x = 280-380 m of the highest water particle) and the slide
  // particles over the valley (x = 240-420 m) within a spacing of it or above.
  double lake_surface = 0.0;
  int slide_on_lake = 0;
};

// The lake's surface and the slide riding it at the end of a run (Outcome).
void measureTheLake(const ParticleSet& ps, double dx, Outcome& o) {
  const auto fluid = static_cast<std::uint8_t>(Kind::kFluid);
  std::vector<double> top(25, -1e9);  // 4 m columns over x = 280-380 m
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const double x = ps.r[0][i], z = ps.r[1][i];
    if (ps.kind[i] != fluid || ps.material[i] != 0 || x < 280.0 || x >= 380.0) continue;
    double& t = top[static_cast<std::size_t>((x - 280.0) / 4.0)];
    t = std::max(t, z);
  }
  std::sort(top.begin(), top.end());
  o.lake_surface = top[top.size() / 2];
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const double x = ps.r[0][i], z = ps.r[1][i];
    if (ps.kind[i] == fluid && ps.material[i] == 1 && x >= 240.0 && x <= 420.0 &&
        z >= o.lake_surface - dx)
      ++o.slide_on_lake;
  }
}

Outcome runCase(const char* file) {
  Case c = testing::loadCase(file);
  Simulation sim(c);
  Outcome o;
  o.slide_mass0 = testing::materialMass(sim.particles(), 1);
  SampleRecord rec;
  o.sum = sim.run(rec);
  o.slide_mass1 = testing::materialMass(sim.particles(), 1);
  measureTheLake(sim.particles(), c.numerics.dx, o);
  int n_20_40 = 0, n_40_60 = 0;
  for (const ProbeSample& s : rec.samples) {
    if (s.runup[0] > o.runup_max) {
      o.runup_max = s.runup[0];
      o.runup_time = s.time;
    }
    o.slide_ke_peak = std::max(o.slide_ke_peak, s.kinetic_energy[1]);
    if (s.time >= 20.0 && s.time < 40.0) {
      o.slide_ke_20_40 += s.kinetic_energy[1];
      ++n_20_40;
    } else if (s.time >= 40.0) {
      o.slide_ke_40_60 += s.kinetic_energy[1];
      ++n_40_60;
    }
  }
  o.slide_ke_20_40 /= std::max(n_20_40, 1);
  o.slide_ke_40_60 /= std::max(n_40_60, 1);
  o.slide_ke_end = rec.samples.back().kinetic_energy[1];
  o.overtopping = rec.samples.back().overtopping[0];
  o.front0 = rec.samples.front().front;
  o.front1 = rec.samples.back().front;
  std::printf(
      "%s: max run-up %.1f m at %.1f s; overtopping %.0f m2/m; slide front %.1f -> %.1f m; "
      "slide KE peak %.3g J/m, mean over 20-40 s %.1f %%, over 40-60 s %.1f %%, end %.1f %%; "
      "%lld steps (%lld viscous-limited), %.1f s wall, "
      "%lld removed; slide mass kept %.2f %%; lake at %.1f m, %d slide particles on it\n",
      file, o.runup_max, o.runup_time, o.overtopping, o.front0, o.front1, o.slide_ke_peak,
      100.0 * o.slide_ke_20_40 / o.slide_ke_peak, 100.0 * o.slide_ke_40_60 / o.slide_ke_peak,
      100.0 * o.slide_ke_end / o.slide_ke_peak, static_cast<long long>(o.sum.steps),
      static_cast<long long>(o.sum.viscous_limited_steps), o.sum.wall_seconds,
      static_cast<long long>(o.sum.removed), 100.0 * o.slide_mass1 / o.slide_mass0, o.lake_surface,
      o.slide_on_lake);
  return o;
}

TEST(Pontesei, BothFillingsOvertopTheRimTheHigherOneMoreAndTheSlideStopsRunning) {
  const Outcome low = runCase("cases/pontesei.json");
  const Outcome high = runCase("cases/pontesei-800.json");
  const double rim = 880.0, dx = 2.0;
  const double level[] = {787.0, 800.0};
  int k = 0;
  for (const Outcome* o : {&low, &high}) {
    ASSERT_EQ(o->sum.status, RunStatus::kCompleted) << o->sum.message;
    // Some slide material is thrown over the opposite rim with the wave and
    // leaves the domain (measured: 0.9 % at both fillings; 1.8 and 1.1 % until
    // terrain walls entered the continuity sum at rest, 2026-12-21); the bulk
    // stays in the valley.
    EXPECT_GT(o->slide_mass1, 0.95 * o->slide_mass0);
    // It crosses the valley: its front ends beyond the valley floor (x = 340 m).
    EXPECT_GT(o->front1, 340.0);
    // The wave reaches the opposite rim (880 m): the run-up probe then reads
    // the rim height above the lake, to a spacing, and no more, since the
    // bank ends there.
    EXPECT_GT(o->runup_max, rim - level[k] - dx);
    EXPECT_LT(o->runup_max, rim - level[k] + 2 * dx);
    // Its maximum between the impact and the first return (the paper: 22.9 s).
    EXPECT_GT(o->runup_time, 8.0);
    EXPECT_LT(o->runup_time, 40.0);
    // The slide has stopped running by 40 s: what moves it then is the lake's
    // seiche, which carries the whole deposit to and fro (a 30 m deposit with
    // tau_c = 1500 Pa holds a surface slope of 0.5 % under water; +-33 m,
    // +-7 m/s, a period of about 28 s), dying away. Means over 20 s, most of
    // a period, so that the test does not hang on the sloshing's phase (a
    // 10 s window's maximum did: 9.5 % in 50-60 s against 8.8 % in 30-40 s at
    // 800 m). The slide's mean kinetic energy over 40-60 s is under 10 % of
    // its peak and under 3/4 of its mean over 20-40 s, which holds its run up
    // the opposite bank and back (measured 3.8 % and 11.8 % of the peak at
    // 787 m, ratio 0.32; 3.9 % and 10.0 %, 0.39, at 800 m; 2026-12-23). It is
    // not at rest at 60 s (the paper: at rest at 47.6 s): runs extended to
    // 150 s stay below 1 % of the peak only from 109 and 88 s
    // (docs/validation.md).
    EXPECT_LT(o->slide_ke_40_60, 0.10 * o->slide_ke_peak);
    EXPECT_LT(o->slide_ke_40_60, 0.75 * o->slide_ke_20_40);
    // A resting deposit must not make the run crawl: the viscous limit of
    // eq. (10) sets dt in under 5 % of the steps (docs/physics.md).
    EXPECT_LT(o->sum.viscous_limited_steps, 0.05 * o->sum.steps);
    // The slide sinks: at 60 s no slide particle rides the lake's surface
    // over the valley. Twice as dense as the water, a slide particle thrown
    // onto the surface is held there by its own pressure against the cut
    // kernel unless it takes the water's (numerics.lone_particles_take_
    // ambient_pressure, the default; docs/physics.md "Heavy particles at a
    // free surface"): measured 0 at both fillings, 47 and 34 without it.
    // Fewer than 5 leaves room for a particle or two of splash.
    EXPECT_LT(o->slide_on_lake, 5);
    ++k;
  }
  // The paper's Fig. 9 trend, higher filling, bigger wave: on this section
  // both fillings overtop the 880 m rim, so the maximum run-up is capped by
  // the rim in both and the trend shows in the volume that overtops it
  // (measured 740 and 792 m2/m, +7 %, 2026-12-23; 832 and 884 with the
  // density clip, 768 and 880 before 2026-12-21; the margin is not converged
  // in dx, docs/validation.md).
  EXPECT_GT(high.overtopping, 1.05 * low.overtopping);
}

}  // namespace
}  // namespace slidewave
