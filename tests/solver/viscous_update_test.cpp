// numerics.viscous_update: explicit, implicit on every step, or automatic
// (the implicit update on the steps where the viscous limit of eq. (10) would
// hold dt kAutoImplicitOn times below the other limits, until the ratio falls
// below kAutoImplicitOff).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave {
namespace {

std::vector<std::size_t> fluidById(const ParticleSet& ps) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (ps.kind[i] == static_cast<std::uint8_t>(Kind::kFluid)) idx.push_back(i);
  std::sort(idx.begin(), idx.end(), [&](auto a, auto b) { return ps.id[a] < ps.id[b]; });
  return idx;
}

// Two runs' fluid particles, matched by id, in the same place at the same
// velocity to the bit.
void expectTheSameFluid(const Simulation& a, const Simulation& b) {
  const auto ia = fluidById(a.particles()), ib = fluidById(b.particles());
  ASSERT_EQ(ia.size(), ib.size());
  for (std::size_t k = 0; k < ia.size(); ++k)
    for (int d = 0; d < kDim; ++d) {
      ASSERT_EQ(a.particles().r[d][ia[k]], b.particles().r[d][ib[k]]);
      ASSERT_EQ(a.particles().v[d][ia[k]], b.particles().v[d][ib[k]]);
    }
}

// `c` run for `steps` automatically and in mode `other`: the same to the bit,
// with `implicit` implicit steps in the automatic run.
void expectAutomaticRunsAs(Case c, ViscousUpdate other, int steps, int implicit) {
  c.numerics.viscous_update = ViscousUpdate::kAuto;
  Case o = c;
  o.numerics.viscous_update = other;
  Observer none;
  Simulation sa(c), so(o);
  const RunSummary s = sa.run(none, steps);
  so.run(none, steps);
  EXPECT_EQ(s.implicit_steps, implicit);
  EXPECT_EQ(sa.dt(), so.dt());
  expectTheSameFluid(sa, so);
}

// The column of 8 Pa s: automatic starts implicit (the viscous limit 1.6
// times below the Courant limit), leaves it as the column speeds up, and the
// explicit steps after are held by the viscous limit for a while. Its state
// agrees with the explicit run's: the two differ by the splitting of the
// viscous term over a step (first order in dt), measured 0.11 dx at most
// over 3,200 particles at t = 0.12 s, in fewer steps (655 against 699). A run
// whose implicit steps dropped the stiff pairs' viscous term misses by more.
TEST(ViscousUpdate, AutomaticTakesTheImplicitUpdateWhereItPaysAndLeavesIt) {
  Observer none;
  {
    Case c = testing::viscousColumn(8.0, ViscousUpdate::kAuto);
    c.numerics.t_end = 0.3;
    Simulation sim(c);
    const RunSummary s = sim.run(none);
    ASSERT_EQ(s.status, RunStatus::kCompleted) << s.message;
    EXPECT_GT(s.implicit_steps, 50);
    EXPECT_LT(s.implicit_steps, s.steps - 500) << "it never left the implicit update";
    EXPECT_GT(s.viscous_limited_steps, 0) << "no explicit step held by the viscous limit";
    EXPECT_GT(s.viscous_iterations, s.implicit_steps);
  }
  Case a = testing::viscousColumn(8.0, ViscousUpdate::kAuto);
  Case e = testing::viscousColumn(8.0, ViscousUpdate::kExplicit);
  a.numerics.t_end = e.numerics.t_end = 0.12;
  Simulation sa(a), se(e);
  ASSERT_EQ(sa.run(none).status, RunStatus::kCompleted);
  ASSERT_EQ(se.run(none).status, RunStatus::kCompleted);
  EXPECT_LT(sa.steps(), se.steps());
  const ParticleSet &pa = sa.particles(), &pe = se.particles();
  const auto ia = fluidById(pa), ie = fluidById(pe);
  ASSERT_EQ(ia.size(), ie.size());
  double worst = 0.0;
  for (std::size_t k = 0; k < ia.size(); ++k)
    worst = std::max(worst, std::hypot(pa.r[0][ia[k]] - pe.r[0][ie[k]],
                                       pa.r[kVertical][ia[k]] - pe.r[kVertical][ie[k]]));
  EXPECT_LT(worst, 0.25 * a.numerics.dx);
}

// Water, whose viscous limit is far above the Courant limit: automatic never
// takes the implicit update, and the run is the explicit one to the bit.
TEST(ViscousUpdate, AutomaticIsTheExplicitRunWhereTheViscousLimitDoesNotBind) {
  expectAutomaticRunsAs(testing::damBreak(0.1, 0.2, 0.25, 0.005, 10.0), ViscousUpdate::kExplicit,
                        300, 0);
}

// A stiff column (200 Pa s, the viscous limit 5 times below the Courant
// limit) launched at 1 m/s: automatic takes every step implicit, the first
// one included, so its run is the run with the implicit update on every step
// to the bit: a(0) of its first opening kick, too, leaves the laminar term to
// the solve. (Computed with the explicit term, that half kick runs at 5 times
// the viscous limit.)
TEST(ViscousUpdate, AutomaticStartsAStiffRunAsTheImplicitOne) {
  Case c = testing::viscousColumn(200.0, ViscousUpdate::kAuto);
  c.numerics.sound_speed = 0.0;  // the default, Mach 0.07: stiff at rest and moving
  c.regions[0].velocity = Vec(1.0, 0.0);
  expectAutomaticRunsAs(c, ViscousUpdate::kImplicit, 50, 50);
}

// Stokes' first problem on a terrain floor: a layer of 1000 Pa s (nu = 1
// m2/s) moving at U = 1 cm/s over a no-slip terrain line (wall particles)
// from t = 0, against u(z, t) = U erf(z / (2 sqrt(nu t))) at t = 0.01 s (the
// layer's top 0.5 m, 2.5 diffusion lengths away, does not matter yet). The
// viscous limit is 13 times below the Courant limit: implicit and automatic
// take 34 steps, explicit 445. 2 % of U: each form is within 0.5 % of U on
// the rows of 0.005-0.275 m (measured; the lattice's discretisation). Before
// 2026-12-17 the implicit update left the wall pairs out of its operator and
// the bottom row ran at -1.9 m/s (blowing up).
TEST(ViscousUpdate, ImplicitUpdateHoldsAViscousLayerOnANoSlipTerrain) {
  const double U = 0.01, nu = 1.0, t_end = 0.01, floor = 0.1;
  for (ViscousUpdate mode :
       {ViscousUpdate::kExplicit, ViscousUpdate::kImplicit, ViscousUpdate::kAuto}) {
    Case c;
    c.name = "stokes-first-problem";
    c.domain.lo = Vec(0.0, 0.0);
    c.domain.hi = Vec(1.0, 0.8);
    c.domain.walls = {WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kFreeSlip,
                      WallKind::kOpen};
    Material m;
    m.name = "oil";
    m.rho0 = 1000.0;
    m.viscosity = nu * m.rho0;
    c.materials = {m};
    c.regions.push_back(
        {{Vec(0.1, floor), Vec(0.9, floor), Vec(0.9, floor + 0.5), Vec(0.1, floor + 0.5)},
         0,
         Vec(U, 0.0)});
    TerrainLine ground;
    ground.points = {Vec(0.05, floor), Vec(0.95, floor)};
    ground.slip = WallKind::kNoSlip;
    c.terrain.push_back(ground);
    c.numerics.dx = 0.01;
    c.numerics.gravity = Vec::Zero();
    c.numerics.sound_speed = 10.0;
    c.numerics.t_end = t_end;
    c.numerics.viscous_update = mode;
    Simulation sim(c);
    Observer none;
    const RunSummary s = sim.run(none);
    ASSERT_EQ(s.status, RunStatus::kCompleted) << s.message;
    if (mode == ViscousUpdate::kExplicit)
      EXPECT_GT(s.steps, 400);
    else
      EXPECT_LT(s.steps, 40);
    const ParticleSet& ps = sim.particles();
    for (int row = 0; row < 10; ++row) {
      const double z = 0.005 + 0.03 * row;  // a particle row's height above the floor
      double su = 0.0;
      int count = 0;
      for (std::size_t i = 0; i < ps.size(); ++i) {
        if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kFluid)) continue;
        if (std::abs(ps.r[0][i] - 0.5) > 0.2 || std::abs(ps.r[kVertical][i] - floor - z) > 0.0051)
          continue;
        su += ps.v[0][i];
        ++count;
      }
      ASSERT_GT(count, 30) << "z " << z;
      EXPECT_NEAR(su / count, U * std::erf(z / (2.0 * std::sqrt(nu * t_end))), 0.02 * U)
          << "mode " << static_cast<int>(mode) << ", z " << z;
    }
  }
}

}  // namespace
}  // namespace slidewave
