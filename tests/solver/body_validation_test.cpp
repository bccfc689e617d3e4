// Rigid bodies in still water (label "validation"): a floating box settles at
// the draft Archimedes gives, a neutrally buoyant body stays put.
#include <gtest/gtest.h>

#include <cmath>

#include "solver/body_cases.hpp"
#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave {
namespace {
using testing::BodyRecorder;
using testing::circle;
using testing::rectangle;
using testing::tank;

const char* modelName(BodyModel m) { return m == BodyModel::kBoundary ? "boundary" : "particles"; }

// A box 0.2 m wide, 0.1 m high, of 500 kg/m3, in a 1 m tank of 0.3 m of water
// (dx = 0.01, so the draft is 5 spacings), released with a draft of 0.4 of
// its height. Archimedes: the draft below the free surface is
// 500/1000 * height. Measured from the mean free surface of four gauges
// away from the box (the level rises as the box sinks, and the weakly
// compressible water is 0.5 % denser at depth: both matter at 2 %), averaged
// over the last second of 3 s. The water is made viscous (50 Pa s) so that
// the heave and the tank's sloshing die out within the run: at rest no
// viscous stress acts, so the equilibrium is that of the inviscid fluid
// (with water's 1e-3 Pa s the sloshing keeps +-8 % for tens of seconds).
// Tolerance: 2 % of the draft (the issue's); measured 1.0 % low (boundary)
// and 1.4 % low (particles), about 0.07 dx. The box must not drift (1 % of
// dx) or turn (1e-3 rad): it is stable (width 2 x height; a square box of
// half density is not, and rolls over, as it should).
TEST(FloatingBox, SettlesAtHalfItsHeightBothStrategies) {
  for (BodyModel model : {BodyModel::kBoundary, BodyModel::kParticles}) {
    const double dx = 0.01, H = 0.1, W = 0.2, depth = 0.3;
    Case c = tank(1.0, depth, 0.6, dx, 3.0);
    c.probes.gauge_x = {0.1, 0.2, 0.8, 0.9};
    c.materials[0].viscosity = 50.0;
    RigidBody b;
    b.model = model;
    b.density = 500.0;
    b.shapes = {rectangle(Vec(0.5, depth - 0.4 * H + 0.5 * H), W, H)};
    c.bodies = {b};
    Simulation sim(c);
    BodyRecorder rec;
    const RunSummary sum = sim.run(rec);
    ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
    double draft = 0.0, x_dev = 0.0, angle = 0.0;
    int n = 0;
    for (std::size_t k = 0; k < rec.t.size(); ++k) {
      x_dev = std::max(x_dev, std::abs(rec.s[k].x[0] - 0.5));
      angle = std::max(angle, std::abs(rec.s[k].angle));
      if (rec.t[k] < 2.0) continue;
      draft += rec.level[k] - (rec.s[k].x[1] - 0.5 * H);
      ++n;
    }
    draft /= n;
    RecordProperty(std::string(modelName(model)) + "_draft_over_height", std::to_string(draft / H));
    EXPECT_NEAR(draft, 0.5 * H, 0.02 * 0.5 * H) << modelName(model);
    EXPECT_LT(x_dev, 0.01 * dx) << modelName(model);
    EXPECT_LT(angle, 1e-3) << modelName(model);
  }
}

// A body of the water's density released at rest at mid-depth in still
// water (tank 1 m, 0.5 m deep, dx = 0.01, water's viscosity) must stay where
// it is: over 2 s its centre moves less than a quarter spacing and it turns
// less than 0.02 rad. Both strategies, a 0.16 x 0.1 m rectangle. "The
// water's density" is the density of the weakly compressible water at the
// body's depth, rho0 (1 + p / (rho0 c^2)), 0.5 % above rho0 here: a body of
// rho0 is lighter than the water it displaces and rises (1 cm in 2 s,
// measured), as it should. Measured: 0.12 spacing.
// A circle of 8 spacings radius (strategy 1) rises about one spacing in 2 s:
// its hole in the lattice fluid cannot have exactly its area
// (docs/physics.md, "Rigid bodies").
TEST(NeutralBody, StaysPutInStillWaterBothStrategies) {
  for (BodyModel model : {BodyModel::kBoundary, BodyModel::kParticles}) {
    const double dx = 0.01, depth = 0.5, zc = 0.25;
    Case c = tank(1.0, depth, 0.7, dx, 2.0);
    const double c0 = chooseSoundSpeed(c), p = 1000.0 * 9.81 * (depth - zc);
    RigidBody b;
    b.model = model;
    b.density = 1000.0 * (1.0 + p / (1000.0 * c0 * c0));
    b.shapes = {rectangle(Vec(0.5, zc), 0.16, 0.1)};
    c.bodies = {b};
    Simulation sim(c);
    BodyRecorder rec;
    const RunSummary sum = sim.run(rec);
    ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
    const Vec x0 = rec.s.front().x;
    double moved = 0.0, turned = 0.0;
    for (const BodyState& s : rec.s) {
      moved = std::max(moved, (s.x - x0).norm());
      turned = std::max(turned, std::abs(s.angle));
    }
    RecordProperty(std::string(modelName(model)) + "_moved_over_dx", std::to_string(moved / dx));
    EXPECT_LT(moved, 0.25 * dx) << modelName(model);
    EXPECT_LT(turned, 0.02) << modelName(model);
  }
}

}  // namespace
}  // namespace slidewave
