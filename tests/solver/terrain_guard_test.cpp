// The terrain guard (boundaries/terrain_guard.hpp): a fluid particle more
// than dx behind a terrain line after the drift is mirrored back through the
// plane at -dx, its velocity into the ground reversed, and counted; nothing
// else moves.
#include "boundaries/terrain_guard.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <vector>

#include "build/geometry.hpp"
#include "io/result_file.hpp"
#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave {
namespace {

// A valley with a convex and a concave bend: the raster is not linear there.
const std::vector<Vec> kValley = {Vec(0.0, 1.5), Vec(0.8, 0.5), Vec(1.2, 0.5), Vec(2.0, 1.2)};

// A ridge: its top (1, 1.3) is a convex bend, behind which the nearest point
// of the line is always on one of the two segments.
const std::vector<Vec> kRidge = {Vec(0.0, 0.6), Vec(1.0, 1.3), Vec(2.0, 0.6)};

Case terrainCase(const std::vector<Vec>& line, double dx) {
  Case c;
  c.domain.lo = Vec(0.0, 0.0);
  c.domain.hi = Vec(2.0, 2.0);
  c.domain.walls = {WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kOpen};
  c.terrain.push_back({line, WallKind::kFreeSlip, 3});
  c.numerics.dx = dx;
  c.numerics.t_end = 1.0;
  return c;
}

Case valleyCase(double dx) { return terrainCase(kValley, dx); }

// Appends one particle at r with velocity v.
void addParticle(ParticleSet& ps, const Vec& r, const Vec& v, Kind kind) {
  const std::size_t s = ps.size();
  ps.resize(s + 1);
  for (int d = 0; d < kDim; ++d) {
    ps.r[d][s] = r[d];
    ps.v[d][s] = v[d];
  }
  ps.kind[s] = static_cast<std::uint8_t>(kind);
}

// The deepest fluid behind the valley's line in every snapshot.
struct DepthRecorder : Observer {
  double deepest = 0.0;
  int snapshots = 0;
  void onSnapshot(const Snapshot& s) override {
    ++snapshots;
    for (std::size_t i = 0; i < s.kind.size(); ++i) {
      if (s.kind[i] != static_cast<std::int32_t>(Kind::kFluid)) continue;
      const Vec p(s.position[kDim * i], s.position[kDim * i + kVertical]);
      const LineSide side = sideOfLine(p, kValley);
      if (side.within) deepest = std::min(deepest, side.signed_distance);
    }
  }
};

// The guard reads the line's signed distance off a raster of step dx/2 and
// asks the line itself only below -0.6 dx: that is safe if the raster is
// never more than 0.4 dx above the true distance. Its bound is 0.71 of a
// step (0.35 dx; the slope of a distance is at most 1); exact along a
// straight segment. Tiles whose nodes are all above -0.6 dx are not kept
// (read as 2 dx): every point deeper than 0.95 dx must still read below
// -0.6 dx, and where a tile is kept it must be within 0.36 dx.
TEST(TerrainGuard, TheRasterIsWithinAThirdOfASpacingOfTheLineNearIt) {
  const double dx = 0.02;
  const TerrainGuard guard(valleyCase(dx));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ux(0.0, 2.0), uz(0.0, 2.0);
  int near = 0, kept = 0, deep = 0, missed = 0;
  double worst = 0.0;
  for (int n = 0; n < 200000; ++n) {
    const Vec p(ux(rng), uz(rng));
    const LineSide s = sideOfLine(p, kValley);
    if (!s.within || s.signed_distance < -3.0 * dx || s.signed_distance > 1.5 * dx) continue;
    ++near;
    const double r = guard.rasterDistance(p[0], p[1]);
    if (s.signed_distance < -0.95 * dx) {
      ++deep;
      missed += r >= -0.6 * dx;
    }
    if (r == 2.0 * dx) continue;  // no tile here
    ++kept;
    worst = std::max(worst, std::abs(r - s.signed_distance));
  }
  EXPECT_GT(near, 5000);
  EXPECT_GT(deep, 1000);
  EXPECT_EQ(missed, 0);
  EXPECT_GT(kept, deep);
  EXPECT_LT(worst, 0.36 * dx);
  std::printf(
      "[          ] %d points from 3 dx behind the line to 1.5 dx before it, %d in kept tiles: "
      "raster off by %.3f dx at most; %d deeper than 0.95 dx, none read above -0.6 dx\n",
      near, kept, worst / dx, deep);
  // Far from the line, in the open or deep in the ground: not suspect.
  EXPECT_GT(guard.rasterDistance(1.0, 1.9), 0.0);
  EXPECT_GT(guard.rasterDistance(5.0, 5.0), 0.0);
}

TEST(TerrainGuard, OnlyFluidDeeperThanASpacingIsMirroredBackAndCounted) {
  const double dx = 0.02;
  const TerrainGuard guard(valleyCase(dx));
  ParticleSet ps;
  // Points on the flat bed (z = 0.5) at x = 1: depth below the line.
  const auto add = [&](double x, double z, Kind kind) {
    addParticle(ps, Vec(x, z), Vec(0.7, -2.0), kind);
  };
  add(1.0, 0.5 - 1.3 * dx, Kind::kFluid);  // through the first layer: put back
  add(1.0, 0.5 - 0.8 * dx, Kind::kFluid);  // in a notch of the staircase: left
  add(1.0, 0.5 + 2.0 * dx, Kind::kFluid);  // in the water: left
  add(1.0, 0.5 - 2.0 * dx, Kind::kWall);   // a wall particle: left
  add(0.9, 0.5 - 1.5 * dx, Kind::kBody);   // a body particle (the bodies' contacts): left
  // On the 1:0.8 slope of the left bank, 1.5 dx behind it, moving into it.
  const Vec t = (kValley[1] - kValley[0]).normalized(), nrm(-t[1], t[0]);
  const Vec on = kValley[0] + 0.5 * (kValley[1] - kValley[0]);
  const Vec deep = on - 1.5 * dx * nrm;
  add(deep[0], deep[1], Kind::kFluid);
  // Past the valley's right end (2, 1.2), below it: nearer the plane across
  // the end than the line (0.1 from the plane, 0.2 behind the line): it
  // came in through the band's end. Left alone.
  {
    const Vec t1 = (kValley[3] - kValley[2]).normalized(), n1(-t1[1], t1[0]);
    const Vec p = kValley[3] - 0.1 * t1 - 0.2 * n1;
    add(p[0], p[1], Kind::kFluid);
  }
  const ParticleSet before = ps;
  BoxCounters counters;
  counters.ground_returns = 4;  // added to
  EXPECT_EQ(guard.enforce(ps, counters), 2);
  EXPECT_EQ(counters.ground_returns, 6);
  // Mirrored through z = 0.5 - dx: 1.3 dx deep comes back at 0.7 dx.
  EXPECT_NEAR(ps.r[0][0], 1.0, 1e-15);
  EXPECT_NEAR(ps.r[kVertical][0], 0.5 - 0.7 * dx, 1e-12);
  EXPECT_EQ(ps.v[0][0], 0.7);  // tangential velocity kept
  EXPECT_EQ(ps.v[kVertical][0], 2.0);
  for (std::size_t s : {1, 2, 3, 4, 6}) {
    EXPECT_EQ(ps.r[0][s], before.r[0][s]) << s;
    EXPECT_EQ(ps.r[kVertical][s], before.r[kVertical][s]) << s;
    EXPECT_EQ(ps.v[kVertical][s], before.v[kVertical][s]) << s;
  }
  const Vec back(ps.r[0][5], ps.r[kVertical][5]);
  EXPECT_NEAR(sideOfLine(back, kValley).signed_distance, -0.5 * dx, 1e-12);
  const Vec v0(0.7, -2.0), v5(ps.v[0][5], ps.v[kVertical][5]);
  EXPECT_NEAR(v5.dot(nrm), -v0.dot(nrm), 1e-12);  // into the ground: reversed
  EXPECT_NEAR(v5.dot(t), v0.dot(t), 1e-12);
  // A second pass finds nothing: the guard is idempotent.
  EXPECT_EQ(guard.enforce(ps, counters), 0);
}

// Each particle put back is counted once among the particles however often
// it comes back (one held at the guard's plane for a thousand steps: a slide
// at rest pressed into the wall band of a rough ground, docs/physics.md);
// the returns count every time.
TEST(TerrainGuard, AParticlePutBackAgainAndAgainIsOneParticle) {
  const double dx = 0.02;
  const TerrainGuard guard(valleyCase(dx));
  ParticleSet ps;
  for (int k = 0; k < 3; ++k) {
    addParticle(ps, Vec(0.9 + 0.1 * k, 0.5 - 1.3 * dx), Vec(0.0, -1.0), Kind::kFluid);
    ps.id[static_cast<std::size_t>(k)] = static_cast<std::uint64_t>(10 + k);
  }
  BoxCounters counters;
  counters.ground_returned.assign(13, 0);
  EXPECT_EQ(guard.enforce(ps, counters), 3);
  for (int again = 0; again < 4; ++again) {  // the first pressed in again, four times
    ps.r[kVertical][0] = 0.5 - 1.3 * dx;
    EXPECT_EQ(guard.enforce(ps, counters), 1);
  }
  EXPECT_EQ(counters.ground_returns, 7);
  EXPECT_EQ(counters.ground_returned_particles, 3);
  EXPECT_EQ(counters.ground_returned,
            (std::vector<std::uint8_t>{0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1}));
}

// A dam: a solid 6 dx thick between two faces (the scenario layer's
// crests with an elevation), on a flat bed at z = 0.5. Fluid that has run
// down its downstream face stays downstream; fluid that got into the dam
// leaves through the nearer face. Until 2026-12-24 the guard took the
// deepest line: a particle 0.5 dx in front of the downstream face, 6.5 dx
// behind the upstream one, was thrown upstream of the dam.
TEST(TerrainGuard, FluidLeavesADamThroughItsNearerFaceAndStaysOnItsSide) {
  const double dx = 0.02, thick = 6.0 * dx, x0 = 1.0, x1 = x0 + thick, top = 1.0;
  Case c = terrainCase({Vec(0.0, 0.5), Vec(2.0, 0.5)}, dx);
  c.terrain.push_back({{Vec(x0, 0.5 - 3 * dx), Vec(x0, top)}, WallKind::kFreeSlip, 3, thick});
  c.terrain.push_back({{Vec(x1, top), Vec(x1, 0.5 - 3 * dx)}, WallKind::kFreeSlip, 3, thick});
  const TerrainGuard guard(c);
  ParticleSet ps;
  const auto add = [&](double x, double z) {
    addParticle(ps, Vec(x, z), Vec(0.0, -1.0), Kind::kFluid);
  };
  add(x1 + 0.5 * dx, 0.8);  // running down the downstream face: left
  add(x1 + 3.0 * dx, 0.6);  // downstream, 9 dx behind the upstream face: left
  add(x0 - 0.5 * dx, 0.8);  // upstream, against the face: left
  add(x1 - 1.5 * dx, 0.8);  // in the dam, nearer the downstream face: out downstream
  add(x0 + 1.5 * dx, 0.8);  // in the dam, nearer the upstream face: out upstream
  add(x1 - 0.5 * dx, 0.8);  // in a notch of the downstream face: left
  const ParticleSet before = ps;
  BoxCounters counters;
  EXPECT_EQ(guard.enforce(ps, counters), 2);
  for (std::size_t s : {0, 1, 2, 5}) {
    EXPECT_EQ(ps.r[0][s], before.r[0][s]) << s;
    EXPECT_EQ(ps.r[kVertical][s], before.r[kVertical][s]) << s;
  }
  // Mirrored through the plane dx behind the nearer face: 1.5 dx deep comes
  // back at 0.5 dx, on that face's side of the dam's middle.
  EXPECT_NEAR(ps.r[0][3], x1 - 0.5 * dx, 1e-12);
  EXPECT_NEAR(ps.r[0][4], x0 + 0.5 * dx, 1e-12);
  EXPECT_EQ(ps.r[kVertical][3], 0.8);
  EXPECT_EQ(guard.enforce(ps, counters), 0);  // idempotent
}

// Every fluid particle between 1.05 and 2 dx behind `line` within 0.04 m of
// the given bends is put back to no more than dx behind the line.
void expectBendsPutBack(const std::vector<Vec>& line, const std::vector<Vec>& bends) {
  const double dx = 0.02;
  const TerrainGuard guard(terrainCase(line, dx));
  ParticleSet ps;
  for (const Vec& bend : bends)
    for (int i = -40; i <= 40; ++i)
      for (int k = -40; k <= 40; ++k) {
        const Vec p = bend + 0.001 * Vec(i, k);
        const LineSide s = sideOfLine(p, line);
        if (!s.within || s.signed_distance > -1.05 * dx || s.signed_distance < -2.0 * dx) continue;
        const std::size_t n = ps.size();
        ps.resize(n + 1);
        ps.r[0][n] = p[0];
        ps.r[kVertical][n] = p[1];
        ps.kind[n] = static_cast<std::uint8_t>(Kind::kFluid);
      }
  ASSERT_GT(ps.size(), 250u * bends.size());  // the band behind a ridge is the narrowest
  BoxCounters counters;
  EXPECT_EQ(guard.enforce(ps, counters), static_cast<std::int64_t>(ps.size()));
  double deepest = 0.0;
  for (std::size_t n = 0; n < ps.size(); ++n)
    deepest =
        std::min(deepest, sideOfLine(Vec(ps.r[0][n], ps.r[kVertical][n]), line).signed_distance);
  EXPECT_GE(deepest, -dx * (1.0 + 1e-9));
  std::printf("[          ] %zu particles behind the bends put back; deepest after %.3f dx\n",
              ps.size(), -deepest / dx);
}

// At the valley's two bends - the concave foot of the left bank (0.8, 0.5),
// where the nearest point of the line is the vertex for a wedge of points
// behind it and the guard mirrors along the pseudo-normal, and the concave
// foot of the right bank (1.2, 0.5).
TEST(TerrainGuard, ParticlesBehindABendComeBackToWithinASpacing) {
  expectBendsPutBack(kValley, {kValley[1], kValley[2]});
}

// Under the top of a ridge (a convex bend, 110 degrees of ground): a particle
// is mirrored through the -dx plane of its nearer segment, which moves it
// towards the other segment's side too.
TEST(TerrainGuard, ParticlesUnderARidgeComeBackToWithinASpacing) {
  expectBendsPutBack(kRidge, {kRidge[1]});
}

// A sheet of water two particles thick thrown down onto the flat bed faster
// than sound (12 m/s, c = 10 m/s): the pressure of eq. (9) cannot stop it
// within the first layer of wall particles. (At 6 m/s, or 12 m/s with c =
// 20 m/s, the walls hold it by themselves, 1.2 dx and 0.2 dx above the line,
// measured; at 12 m/s and c = 10 m/s all 20 particles go deeper than dx.)
// With the guard no fluid is ever more than dx behind the line; the guard
// must have acted, or the scene would not test it.
Case fastDropCase(double dx) {
  Case c = valleyCase(dx);
  c.regions.push_back(
      {{Vec(0.8, 0.6), Vec(1.2, 0.6), Vec(1.2, 0.62), Vec(0.8, 0.62)}, 0, Vec(0.0, -12.0)});
  c.numerics.sound_speed = 10.0;
  c.numerics.t_end = 0.06;
  return c;
}

TEST(TerrainGuard, AFastDropOnTheBedStaysOutOfTheGround) {
  const double dx = 0.02;
  Case c = fastDropCase(dx);
  c.output.snapshot_interval = 1e-6;  // every step
  Simulation sim(c);
  DepthRecorder rec;
  const RunSummary sum = sim.run(rec);
  ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  EXPECT_GT(rec.snapshots, 100);
  EXPECT_GT(sum.ground_returns, 0);
  // The sheet is 20 particles: the particles put back are some of them.
  EXPECT_GT(sum.ground_returned_particles, 0);
  EXPECT_LE(sum.ground_returned_particles, std::min<std::int64_t>(20, sum.ground_returns));
  EXPECT_GE(rec.deepest, -dx * (1.0 + 1e-9));
  std::printf(
      "[          ] %lld put back (%lld particles); deepest fluid %.2f dx behind the line "
      "in %d steps\n",
      static_cast<long long>(sum.ground_returns),
      static_cast<long long>(sum.ground_returned_particles), -rec.deepest / dx, rec.snapshots);
}

// The particles put back are in the checkpoint: a run resumed halfway
// through the drop counts the same returns and the same particles as the
// run in one go (a particle put back before and after the checkpoint is
// one particle).
TEST(TerrainGuard, AResumedRunCountsTheParticlesPutBackBeforeItsCheckpoint) {
  const Case c = fastDropCase(0.02);
  Observer none;
  Simulation whole(c);
  const RunSummary all = whole.run(none);
  ASSERT_EQ(all.status, RunStatus::kCompleted) << all.message;
  const std::int64_t n = all.steps;
  // The checkpoint halfway through the returns.
  std::int64_t half = 0;
  for (half = 1; half < n; ++half) {
    Simulation s(c);
    if (s.run(none, half).ground_returns * 2 >= all.ground_returns) break;
  }
  // A directory: the result's XDMF beside it is removed with it.
  const std::string dir = testing::tempPath("guard-restart");
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/r.h5";
  RunSummary first_half;
  {
    Simulation first(c);
    ResultFile file(path, first, std::map<std::string, std::string>{});
    ObserverList obs;
    obs.add(&file);
    first_half = first.run(obs, half);
    ASSERT_EQ(first_half.status, RunStatus::kPaused);
    file.finish(first_half);
  }
  ASSERT_GT(first_half.ground_returned_particles, 0);
  ASSERT_LT(first_half.ground_returns, all.ground_returns);
  Simulation second(c);
  second.restore(ResultFile::readCheckpoint(path));
  const RunSummary rest = second.run(none);
  ASSERT_EQ(rest.status, RunStatus::kCompleted) << rest.message;
  EXPECT_EQ(rest.ground_returns, all.ground_returns);
  EXPECT_EQ(rest.ground_returned_particles, all.ground_returned_particles);
}

}  // namespace
}  // namespace slidewave
