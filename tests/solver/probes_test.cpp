#include "probes/probes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "build/case_builder.hpp"
#include "kernels/kernels.hpp"
#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave {
namespace {

// Water 0.2 m deep at rest in a 0.4 m tank, run-up bank on the right wall.
Case tankAtRest() {
  Case c;
  c.domain.lo = Vec(0, 0);
  c.domain.hi = Vec(0.4, 0.3);
  c.domain.walls = {WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kOpen};
  c.regions.push_back({{Vec(0, 0), Vec(0.4, 0), Vec(0.4, 0.2), Vec(0, 0.2)}, 0, Vec::Zero()});
  c.numerics.dx = 0.01;
  c.numerics.t_end = 1.0;
  c.probes.runup.push_back({"right wall", {Vec(0.4, 0.0), Vec(0.4, 0.3)}, 0.2});
  c.probes.crests.push_back({0.3, true, -1, "weir"});
  return c;
}

// The front follows one region's particles when told (the first slide of a
// site: ProbeSettings::front_region), not every particle of its material: two
// blocks of one fluid, 0.1 m wide at x = 0-0.1 and 0.25-0.35 m, each region's
// ids one run (BuiltCase::region_ids). Until 2026-12-24 a second slide of the
// first one's material on the other bank was read as its front.
TEST(Front, FollowsTheParticlesOfItsRegionOnly) {
  Case c;
  c.domain.lo = Vec(0, 0);
  c.domain.hi = Vec(0.4, 0.3);
  c.domain.walls = {WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kOpen};
  c.regions.push_back({{Vec(0, 0), Vec(0.1, 0), Vec(0.1, 0.1), Vec(0, 0.1)}, 0, Vec::Zero()});
  c.regions.push_back(
      {{Vec(0.25, 0), Vec(0.35, 0), Vec(0.35, 0.1), Vec(0.25, 0.1)}, 0, Vec::Zero()});
  c.numerics.dx = 0.01;
  c.numerics.t_end = 1.0;
  const BuiltCase b = buildCase(c);
  ASSERT_EQ(b.region_ids.size(), 2u);
  EXPECT_EQ(b.region_ids[0][0], 0u);
  EXPECT_EQ(b.region_ids[0][1], 100u);  // 10 x 10 lattice cells
  EXPECT_EQ(b.region_ids[1][0], 100u);
  EXPECT_EQ(b.region_ids[1][1], 200u);
  auto front = [](Case k) {
    Simulation sim(k);
    Observer none;
    sim.run(none, 1);  // one step: the blocks have moved by less than 1e-4 m
    return sim.sample().front;
  };
  c.probes.front_material = 0;
  EXPECT_NEAR(front(c), 0.35, 1e-3);  // every particle of the material: the second block's
  c.probes.front_region = 0;
  EXPECT_NEAR(front(c), 0.10, 1e-3);  // the first block's own edge
  c.probes.front_negative = true;
  EXPECT_NEAR(front(c), 0.0, 1e-3);
  c.probes.front_region = 1;
  EXPECT_NEAR(front(c), 0.25, 1e-3);
}

TEST(Runup, IsZeroForWaterAtRest) {
  Simulation sim(tankAtRest());
  Observer none;
  sim.run(none, 1);
  const ProbeSample s = sim.sample();
  ASSERT_EQ(s.runup.size(), 1u);
  // The top particle's cell ends exactly at the still-water level.
  EXPECT_NEAR(s.runup[0], 0.0, 1e-6);
  // Overtopping past x = 0.3: the last 0.1 m of the tank, 0.1 x 0.2 m2 of
  // water (to the lattice volume, density from the hydrostatic start).
  EXPECT_NEAR(s.overtopping[0], 0.02, 0.02 * 1e-3);
}

TEST(Runup, IgnoresALoneParticleThrownUpTheBank) {
  Case c = tankAtRest();
  Simulation sim(c);
  ParticleSet& ps = sim.initialParticles();
  // Two droplets high on the wall: fewer than three contacts up there.
  for (double z : {0.28, 0.26}) {
    const std::size_t k = ps.size();
    ps.resize(k + 1);
    ps.copy(0, k);
    ps.r[0][k] = 0.395;
    ps.r[kVertical][k] = z;
    ps.id[k] = 100000 + k;
  }
  Observer none;
  sim.run(none, 1);
  EXPECT_NEAR(sim.sample().runup[0], 0.0, 1e-3);
}

TEST(Runup, IsMinusInfinityOnADryBank) {
  Case c = tankAtRest();
  c.probes.runup[0].line = {Vec(0.1, 0.25), Vec(0.3, 0.25)};  // above the water
  Simulation sim(c);
  Observer none;
  sim.run(none, 1);
  EXPECT_EQ(sim.sample().runup[0], -std::numeric_limits<double>::infinity());
}

// The surface by columns (the envelope's sample): water at rest reads its
// level in every column, to the lattice; a droplet above it is not read, nor
// a pair (one neighbour each), a tongue of three in a line is (its top has
// two within the support); a dry column is NaN.
TEST(SurfaceTops, ReadTheWaterLevelInEveryColumnAndSkipALoneDroplet) {
  Case c = tankAtRest();
  c.domain.hi = Vec(0.5, 0.3);  // 0.1 m dry beyond the water
  Simulation sim(c);
  ParticleSet& ps = sim.initialParticles();
  auto add = [&](double x, double z) {
    const std::size_t k = ps.size();
    ps.resize(k + 1);
    ps.copy(0, k);
    ps.r[0][k] = x;
    ps.r[kVertical][k] = z;
    ps.id[k] = 100000 + k;
  };
  add(0.105, 0.27);  // a droplet over column 10
  add(0.155, 0.26);  // a pair over column 15
  add(0.155, 0.25);
  add(0.255, 0.26);  // a tongue of three over column 25
  add(0.255, 0.25);
  add(0.255, 0.24);
  Observer none;
  sim.run(none, 1);
  const SurfaceColumns& cols = sim.surfaceColumns();
  ASSERT_EQ(cols.count, 50u);
  EXPECT_EQ(cols.x0, 0.0);
  EXPECT_EQ(cols.dx, 0.01);
  const SurfaceSample wet = sim.sample().surface;
  ASSERT_TRUE(std::is_sorted(wet.column.begin(), wet.column.end()));
  const std::vector<double> top = wet.dense(cols.count);
  ASSERT_EQ(top.size(), 50u);
  for (std::size_t k = 0; k < 40; ++k) {
    if (k == 25) continue;
    // The top particle's cell ends at the still-water level (one step: < 1e-4 m).
    EXPECT_NEAR(top[k], 0.2, 1e-4) << "column " << k;
  }
  // The tongue's top particle's top (centre + dx/2).
  EXPECT_NEAR(top[25], 0.265, 1e-4);
  for (std::size_t k = 40; k < 50; ++k) EXPECT_TRUE(std::isnan(top[k])) << "column " << k;
  // Only the material asked for: a slide's own top is not the water's.
  std::vector<double> scratch;
  SurfaceSample none_of_it;
  surfaceTops(sim.particles(), sim.grid(), 2.0 * sim.h(), cols, 1, 2, Vec::Unit(kVertical), scratch,
              none_of_it);
  EXPECT_TRUE(none_of_it.column.empty() && none_of_it.top.empty());
  // The scratch columns are NaN again after a sample, for the next one.
  surfaceTops(sim.particles(), sim.grid(), 2.0 * sim.h(), cols, 0, 2, Vec::Unit(kVertical), scratch,
              none_of_it);
  EXPECT_EQ(none_of_it.column.size(), 40u);  // the water's (the tongue stands over one)
  EXPECT_TRUE(std::all_of(scratch.begin(), scratch.end(), [](double v) { return std::isnan(v); }));
}

// A lattice of water 0.2 m deep over x in [0, 0.4] (dx = 0.01 m), on three
// rows of wall particles, for the free-surface gauge.
struct Column {
  static constexpr double dx = 0.01, depth = 0.2;
  ParticleSet ps;
  std::vector<double> zbuf, xbuf, vbuf;
  Column() {
    for (int i = 0; i < 40; ++i)
      for (int k = -3; k < 20; ++k)
        add((i + 0.5) * dx, (k + 0.5) * dx, k < 0 ? Kind::kWall : Kind::kFluid);
  }
  void add(double x, double z, Kind kind) {
    const std::size_t j = ps.size();
    ps.resize(j + 1);
    ps.r[0][j] = x;
    ps.r[kVertical][j] = z;
    ps.rho[j] = 1000.0;
    ps.m[j] = 1000.0 * dx * dx;
    ps.kind[j] = static_cast<std::uint8_t>(kind);
    ps.material[j] = 0;
  }
  double gauge(double x) {
    return gaugeElevation(WendlandC2Kernel(1.5 * dx), ps, x, dx, zbuf, xbuf, vbuf);
  }
};

TEST(Gauge, ReadsTheStillWaterLevel) {
  Column c;
  // The lattice's top cells end at 0.2 m; the smoothed fraction crosses 1/2
  // within a quarter spacing of it.
  EXPECT_NEAR(c.gauge(0.2), Column::depth, 0.25 * Column::dx);
  EXPECT_NEAR(c.gauge(0.05), Column::depth, 0.25 * Column::dx);
}

TEST(Gauge, DoesNotReadASheetOfWaterWithAirBeneathIt) {
  Column c;
  const double still = c.gauge(0.2);
  // A sheet three particles thick thrown 5 cm over the surface, as at a fast
  // slide's impact: before 2026-12-17 the gauge read its top (0.28 m) as the
  // surface.
  for (int i = 10; i < 30; ++i)
    for (int k = 0; k < 3; ++k)
      c.add((i + 0.5) * Column::dx, 0.25 + (k + 0.5) * Column::dx, Kind::kFluid);
  EXPECT_EQ(c.gauge(0.2), still);
}

TEST(Gauge, ReadsTheTopOfWaterOverACavityAndASheetOverDryGround) {
  Column c;
  const double still = c.gauge(0.2);
  // A cavity from 0.05 to 0.1 m under 0.1 m of water (behind a body that
  // entered the water, the model having no air): the water above is no sheet.
  Column cavity;
  ParticleSet kept;
  for (std::size_t j = 0; j < cavity.ps.size(); ++j) {
    const double z = cavity.ps.r[kVertical][j];
    if (cavity.ps.kind[j] == 0 && z > 0.05 && z < 0.1) continue;
    const std::size_t k = kept.size();
    kept.resize(k + 1);
    for (int d = 0; d < kDim; ++d) kept.r[d][k] = cavity.ps.r[d][j];
    kept.rho[k] = cavity.ps.rho[j];
    kept.m[k] = cavity.ps.m[j];
    kept.kind[k] = cavity.ps.kind[j];
  }
  cavity.ps = kept;
  EXPECT_EQ(cavity.gauge(0.2), still);
  // Only a sheet over dry ground (x = 0.6 m, beyond the water): it is read.
  for (int i = 55; i < 65; ++i)
    for (int k = 0; k < 3; ++k)
      c.add((i + 0.5) * Column::dx, 0.25 + (k + 0.5) * Column::dx, Kind::kFluid);
  EXPECT_NEAR(c.gauge(0.6), 0.28, 0.25 * Column::dx);
}

TEST(Gauge, ReadsTheSurfaceAboveASubmergedBody) {
  Column c;
  const double still = c.gauge(0.2);
  // A body (solid particles) from 0.05 to 0.12 m under the gauge: the water
  // above it is the same water, and the scan bridges the body.
  for (std::size_t j = 0; j < c.ps.size(); ++j) {
    const double x = c.ps.r[0][j], z = c.ps.r[kVertical][j];
    if (x > 0.14 && x < 0.26 && z > 0.05 && z < 0.12)
      c.ps.kind[j] = static_cast<std::uint8_t>(Kind::kBody);
  }
  EXPECT_EQ(c.gauge(0.2), still);
}

TEST(Gauge, IsNanWhereThereIsNoWater) {
  Column c;
  EXPECT_TRUE(std::isnan(c.gauge(0.6)));  // beyond the water
  // A lone droplet over dry ground: its smoothed fraction stays below 1/2.
  c.add(0.6, 0.3, Kind::kFluid);
  EXPECT_TRUE(std::isnan(c.gauge(0.6)));
}

TEST(Gauge, ReadsTheSameInAFrameTurnedWithGravity) {
  // upOf: exactly +z for the default gravity (the probes' readings then are
  // those of before to the bit) and for none; against gravity otherwise.
  EXPECT_EQ(upOf(Vec(0.0, -9.81)), Vec(0.0, 1.0));
  EXPECT_EQ(upOf(Vec::Zero()), Vec(0.0, 1.0));
  const double a = 0.4, cs = std::cos(a), sn = std::sin(a);
  const Vec up(-sn, cs);  // +z turned by a
  EXPECT_NEAR((upOf(-9.81 * up) - up).norm(), 0.0, 1e-15);
  // The column with a sheet over dry ground, turned by a about the origin:
  // in the frame of the turned gravity the gauges read what they read unturned.
  Column c;
  for (int i = 55; i < 65; ++i)
    for (int k = 0; k < 3; ++k)
      c.add((i + 0.5) * Column::dx, 0.25 + (k + 0.5) * Column::dx, Kind::kFluid);
  Column turned = c;
  for (std::size_t j = 0; j < turned.ps.size(); ++j) {
    const double x = c.ps.r[0][j], z = c.ps.r[kVertical][j];
    turned.ps.r[0][j] = cs * x - sn * z;
    turned.ps.r[kVertical][j] = sn * x + cs * z;
  }
  const WendlandC2Kernel kernel(1.5 * Column::dx);
  for (double x : {0.05, 0.2, 0.6}) {
    const double read = c.gauge(x);
    EXPECT_NEAR(
        gaugeElevation(kernel, turned.ps, x, Column::dx, turned.zbuf, turned.xbuf, turned.vbuf, up),
        read, 1e-12)
        << "x = " << x;
    // With the default up the turned column is another shape: not the same
    // (or no water at all, NaN, beyond the turned water's end).
    EXPECT_FALSE(std::abs(turned.gauge(x) - read) <= Column::dx) << "x = " << x;
  }
}

}  // namespace
}  // namespace slidewave
