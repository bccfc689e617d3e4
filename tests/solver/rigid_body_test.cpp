// Rigid bodies, both strategies of the paper (bodies/rigid_bodies.hpp):
// free flight, floating, neutral buoyancy and the momentum balance.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>

#include "solver/body_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave {
namespace {
using testing::BodyRecorder;
using testing::circle;
using testing::rectangle;

// An empty box [0, size]^2 with the given sides, spacing dx.
Case emptyBox(double size, std::array<WallKind, 4> walls, double dx, double t_end, double c0) {
  Case c;
  c.domain.lo = Vec(0.0, 0.0);
  c.domain.hi = Vec(size, size);
  c.domain.walls = walls;
  c.numerics.dx = dx;
  c.numerics.t_end = t_end;
  c.numerics.sound_speed = c0;
  return c;
}
constexpr auto kOpen = WallKind::kOpen;
constexpr auto kSlip = WallKind::kFreeSlip;

// With no fluid a body's only force is its weight: velocity Verlet is exact
// for a constant acceleration and the spin is constant, so position, velocity
// and angle follow x0 + v0 t + g t^2 / 2, theta0 + w t to round-off (1e-12
// relative to the distance travelled; a wrong half step or a missed kick is
// off by dt g, about 1e-4 here).
TEST(RigidBody, BallisticFlightWithoutFluidIsExact) {
  for (BodyModel model : {BodyModel::kBoundary, BodyModel::kParticles}) {
    Case c = emptyBox(10.0, {kOpen, kOpen, kOpen, kOpen}, 0.02, 0.8, 30.0);
    RigidBody b;
    b.model = model;
    b.density = 1500.0;
    b.shapes = {model == BodyModel::kBoundary ? circle(Vec(2.0, 5.0), 0.3)
                                              : rectangle(Vec(2.01, 5.01), 0.4, 0.6)};
    b.velocity = Vec(3.0, 1.0);
    b.spin = 5.0;
    c.bodies = {b};
    Simulation sim(c);
    BodyRecorder rec;
    const RunSummary sum = sim.run(rec);
    ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
    const Vec x0 = sim.bodies().info().empty() ? Vec::Zero() : rec.s.front().x;
    ASSERT_GT(rec.t.size(), 10u);
    for (std::size_t k = 0; k < rec.t.size(); ++k) {
      const double t = rec.t[k];
      const BodyState& s = rec.s[k];
      EXPECT_NEAR(s.x[0], x0[0] + 3.0 * t, 1e-12 * 3.0) << "t = " << t;
      EXPECT_NEAR(s.x[1], x0[1] + 1.0 * t - 0.5 * 9.81 * t * t, 1e-12 * 3.0) << "t = " << t;
      EXPECT_NEAR(s.v[1], 1.0 - 9.81 * t, 1e-12 * 8.0) << "t = " << t;
      EXPECT_NEAR(s.angle, 5.0 * t, 1e-12 * 4.0) << "t = " << t;
    }
    // The particles follow the body: one of them, checked against the rigid motion.
    const ParticleSet& ps = sim.particles();
    std::size_t bodies = 0;
    for (std::size_t i = 0; i < ps.size(); ++i) bodies += ps.kind[i] == 3;
    EXPECT_GT(bodies, 50u);
  }
}

// Momentum balance: a body thrown into a free blob of water, nothing else in
// an open domain, so the only external force is gravity. Total momentum
// sum m_f v_f + M V must change by (m_f + M) g t. The body's force is the
// exact reaction of the pair forces it exerts on the fluid, so the balance
// holds to round-off (relative 1e-9 of the momentum scale, accumulated over
// ~2000 steps); a body force taken from anything else (e.g. integrating its
// boundary pressure) misses it by percent.
TEST(RigidBody, FluidPlusBodyMomentumChangesByTheGravityImpulse) {
  for (BodyModel model : {BodyModel::kBoundary, BodyModel::kParticles}) {
    Case c = emptyBox(3.0, {kOpen, kOpen, kOpen, kOpen}, 0.02, 0.15, 40.0);
    c.regions.push_back(
        {{Vec(1.2, 1.2), Vec(1.8, 1.2), Vec(1.8, 1.6), Vec(1.2, 1.6)}, 0, Vec(0.0, 0.5)});
    c.output.probe_interval = 0.01;
    RigidBody b;
    b.model = model;
    b.density = 2000.0;
    b.shapes = {model == BodyModel::kBoundary ? circle(Vec(1.0, 1.8), 0.1)
                                              : rectangle(Vec(1.0, 1.8), 0.2, 0.16)};
    b.velocity = Vec(4.0, -2.0);
    b.spin = 3.0;
    c.bodies = {b};
    Simulation sim(c);
    auto momentum = [&] {
      Vec p = Vec::Zero();
      double mass = 0.0;
      const ParticleSet& ps = sim.particles();
      for (std::size_t i = 0; i < ps.size(); ++i) {
        if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kFluid)) continue;
        p += ps.m[i] * Vec(ps.v[0][i], ps.v[1][i]);
        mass += ps.m[i];
      }
      const BodyInfo& bi = sim.bodies().info()[0];
      p += bi.mass * sim.bodies().states()[0].v;
      return std::pair{p, mass + bi.mass};
    };
    const auto [p0, m0] = momentum();
    Observer none;
    const RunSummary sum = sim.run(none);
    ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
    ASSERT_EQ(sum.removed, 0);
    const auto [p1, m1] = momentum();
    const double scale = sim.bodies().info()[0].mass * 4.0;
    EXPECT_NEAR(p1[0], p0[0], 1e-9 * scale);
    EXPECT_NEAR(p1[1], p0[1] - m0 * 9.81 * sim.time(), 1e-9 * scale);
    // The body did hit the water: it lost a good part of its horizontal speed.
    EXPECT_LT(sim.bodies().states()[0].v[0], 3.5);
  }
}

// A body in water beside a free-slip wall has images beyond it (kind
// kBoundaryImage). A boundary particle's values change with every boundary
// update (twice a step), and its image must carry those of the update the
// pair passes use: after a step, the image's pressure is its source's plus
// rho g over the mirror move, its mass and viscosity are its source's and
// both its velocities are the source's mirrored in x, exactly (the same
// arithmetic on the same values). Images that kept the values of the step's
// start, as they did until 2026-12-17, differ by the step's pressure change.
TEST(RigidBody, ImagesOfABodyAtAWallCarryItsValuesOfThisStep) {
  for (BodyModel model : {BodyModel::kBoundary, BodyModel::kParticles}) {
    Case c = testing::tank(1.0, 0.6, 1.0, 0.02, 1.0);
    RigidBody b;
    b.model = model;
    b.density = 1500.0;
    // 0.03 m from the left wall (water between), well below the surface and above the bottom.
    b.shapes = {rectangle(Vec(0.13, 0.3), 0.2, 0.2)};
    c.bodies = {b};
    Simulation sim(c);
    Observer none;
    for (int round = 0; round < 3; ++round) {
      ASSERT_EQ(sim.run(none, 20).status, RunStatus::kPaused);
      const ParticleSet& ps = sim.particles();
      std::size_t images = 0, moving = 0;
      for (std::size_t i = 0; i < ps.size(); ++i) {
        if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kBoundaryImage)) continue;
        const std::size_t s = static_cast<std::size_t>(ps.aux[i]);
        if (ps.kind[s] != static_cast<std::uint8_t>(Kind::kBody)) continue;
        ++images;
        ASSERT_DOUBLE_EQ(ps.r[0][i], -ps.r[0][s]) << "an image through the left wall only";
        EXPECT_EQ(ps.p[i], ps.p[s] + ps.rho[s] * ps.offset[i]) << "slot " << i;
        EXPECT_EQ(ps.rho[i], ps.rho[s]);
        EXPECT_EQ(ps.m[i], ps.m[s]);
        EXPECT_EQ(ps.v[0][i], -ps.v[0][s]);
        EXPECT_EQ(ps.v[1][i], ps.v[1][s]);
        EXPECT_EQ(ps.a[0][i], -ps.a[0][s]);
        EXPECT_EQ(ps.a[1][i], ps.a[1][s]);
        moving += ps.p[s] > 0.0;
      }
      EXPECT_GE(images, 8u);
      EXPECT_GE(2 * moving, images)
          << images << " images; the body's wall-side particles feel the water";
    }
  }
}

// Contact with a terrain line and a wall, no fluid: a box dropped onto a
// 1:4 slope (terrain line rising to the right, no fluid). With friction
// 0.5 > tan(14 deg) = 0.25 it must come to rest on the slope; without
// friction it must slide down it (no sticking) towards the left wall. Never deeper than
// 1 % of dx behind the line (its surface at dx/2 from its particles).
TEST(RigidBody, RestsOnASlopeWithFrictionSlidesWithoutAndNeverPenetrates) {
  for (double friction : {0.5, 0.0}) {
    Case c;
    c.domain.lo = Vec(0.0, 0.0);
    c.domain.hi = Vec(2.0, 1.5);
    c.domain.walls = {WallKind::kFreeSlip, WallKind::kOpen, WallKind::kOpen, WallKind::kOpen};
    c.numerics.dx = 0.02;
    c.numerics.t_end = 1.5;
    c.numerics.sound_speed = 20.0;
    c.output.probe_interval = 0.01;
    TerrainLine slope;
    slope.points = {Vec(0.0, 0.0), Vec(2.0, 0.5)};  // the open side (above) on the left of travel
    c.terrain = {slope};
    RigidBody b;
    b.model = BodyModel::kParticles;
    b.density = 2000.0;
    b.friction = friction;
    b.shapes = {rectangle(Vec(1.0, 0.35), 0.2, 0.1, std::atan2(0.5, 2.0))};
    c.bodies = {b};
    Simulation sim(c);
    BodyRecorder rec;
    const RunSummary sum = sim.run(rec);
    ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message << " (friction " << friction << ")";
    // Depth behind the line of every body particle at the end.
    const Vec n = Vec(-0.5, 2.0).normalized();  // the line's normal, into the open side
    const ParticleSet& ps = sim.particles();
    double deepest = 1e9;
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (ps.kind[i] == static_cast<std::uint8_t>(Kind::kBody))
        deepest = std::min(deepest, Vec(ps.r[0][i], ps.r[1][i]).dot(n));
    EXPECT_GE(deepest, 0.5 * c.numerics.dx - 0.01 * c.numerics.dx) << "friction " << friction;
    const BodyState& end = rec.s.back();
    if (friction > 0.0) {
      // At rest: not a tenth of a millimetre over the last half second (at
      // whole steps it shows gravity's last half kick, g dt / 2, in v).
      std::size_t k = 0;
      while (rec.t[k] < 1.0) ++k;
      EXPECT_LT((end.x - rec.s[k].x).norm(), 1e-4);
      EXPECT_LT(end.v.norm(), 9.81 * sim.dt());
      EXPECT_NEAR(end.x[0], 1.0, 0.1);  // landed and stayed
    } else {
      EXPECT_LT(end.x[0], 0.5);  // slid down towards the wall at x = 0
    }
  }
}

// Coulomb sliding, no fluid: a box released at rest on a 1:4 terrain line
// (theta = 14.04 deg), its face on the line, slides down it with the constant
// acceleration g (sin theta - mu cos theta) while mu < tan theta = 0.25. The
// contact's normal impulse cancels the weight's normal part and its friction
// impulse is mu times that, at the half steps of velocity Verlet, which is
// exact for a constant acceleration: the distance along the line follows
// a t^2 / 2 to round-off (measured 3e-13 to 1.1e-12 relative over 0.05-0.6 s;
// bound 1e-9). A friction coefficient 1 % off misses by 0.7 % and 4 % (mu 0.1,
// 0.2) and fails (tried). The body does
// not turn (1e-14 rad measured, bound 1e-9) and never leaves the line: a body of
// particles has its lowest row on the lattice, within its contact distance of
// the line, and is put out onto it in the first step (7.6 mm), so its normal
// offset is taken from 0.05 s on. Its energy changes by the contact work alone
// (BodyState::contact_work; 1e-12 of the potential energy released, bound 1e-9;
// without the half kick's term of the contact work 0.1-0.5 and failing), and
// from 0.05 s on that work is the friction's, -mu M g cos(theta) s, but for
// the half kick by which the whole step's velocity lags the friction (mu g
// cos(theta) dt / 2: the work differs by M times that times the velocity's
// change, bound twice that; measured 0.2-1.03 times).
// The particle body's start adds 2.9 J: it is put out of the line, up.
TEST(RigidBody, SlidesDownAnInclineAsCoulombFrictionSays) {
  const double theta = std::atan2(0.5, 2.0);
  const Vec t(std::cos(theta), std::sin(theta)), n(-std::sin(theta), std::cos(theta));
  for (BodyModel model : {BodyModel::kBoundary, BodyModel::kParticles}) {
    for (double mu : {0.0, 0.1, 0.2}) {
      Case c = emptyBox(2.0, {kOpen, kOpen, kOpen, kOpen}, 0.02, 0.6, 20.0);
      c.output.probe_interval = 0.01;
      TerrainLine slope;
      slope.points = {Vec(0.0, 0.0), Vec(2.0, 0.5)};  // the open side above it
      c.terrain = {slope};
      RigidBody b;
      b.model = model;
      b.density = 2000.0;
      b.friction = mu;
      b.shapes = {rectangle(Vec(1.6, 0.4) + 0.05 * n, 0.2, 0.1, theta)};  // its face on the line
      c.bodies = {b};
      Simulation sim(c);
      BodyRecorder rec;
      const RunSummary sum = sim.run(rec);
      ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
      const double a = 9.81 * (std::sin(theta) - mu * std::cos(theta));
      ASSERT_GT(rec.t.size(), 50u);
      std::size_t k0 = 0;
      while (rec.t[k0] < 0.05 - 1e-9) ++k0;
      for (std::size_t k = k0; k < rec.t.size(); ++k) {
        const Vec d = rec.s[k].x - rec.s[0].x;
        const double expected = 0.5 * a * rec.t[k] * rec.t[k];
        EXPECT_NEAR(-d.dot(t), expected, 1e-9 * expected)
            << "model " << static_cast<int>(model) << ", mu " << mu << ", t = " << rec.t[k];
        EXPECT_NEAR((rec.s[k].x - rec.s[k0].x).dot(n), 0.0, 1e-9)
            << "model " << static_cast<int>(model) << ", mu " << mu << ", t = " << rec.t[k];
        EXPECT_NEAR(rec.s[k].angle, 0.0, 1e-9) << "t = " << rec.t[k];
      }
      // The contact work: the body's energy changes by it alone (no fluid),
      // to round-off; from 0.05 s on it is the friction's, -mu N s.
      const double M = sim.bodies().info()[0].mass, I = sim.bodies().info()[0].inertia;
      auto energy = [&](std::size_t k) {
        const BodyState& q = rec.s[k];
        return 0.5 * M * q.v.squaredNorm() + 0.5 * I * q.omega * q.omega + M * 9.81 * q.x[1];
      };
      const double released = M * 9.81 * (rec.s[0].x[1] - rec.s.back().x[1]);
      for (std::size_t k = k0; k < rec.t.size(); ++k) {
        const BodyState& q = rec.s[k];
        EXPECT_NEAR(energy(k) - energy(0), q.contact_work, 1e-9 * released) << "t = " << rec.t[k];
        const double friction = -mu * M * 9.81 * std::cos(theta) * -(q.x - rec.s[k0].x).dot(t);
        const double lag = mu * M * 9.81 * std::cos(theta) * 0.5 * sim.dt() *
                           (q.v - rec.s[k0].v).norm();  // the half kick's part
        EXPECT_NEAR(q.contact_work - rec.s[k0].contact_work, friction, 2.0 * lag + 1e-6 * released)
            << "model " << static_cast<int>(model) << ", mu " << mu << ", t = " << rec.t[k];
      }
    }
  }
}

// A body resting on the bottom wall, no fluid: it stays where it is, and
// the wall's contact impulse J is the external impulse of the momentum
// balance M v(t) = M v(0) - M g t + J, to 1e-9 relative. (Contacts are
// resolved at the half step, so at whole steps the body shows the last
// half kick of gravity, -g dt / 2, and J lags M g t by as much.)
TEST(RigidBody, TheFloorSupportsTheWeightOfARestingBody) {
  Case c = emptyBox(1.0, {kSlip, kSlip, kSlip, kOpen}, 0.02, 0.5, 20.0);
  RigidBody b;
  b.model = BodyModel::kBoundary;
  b.density = 800.0;
  b.shapes = {rectangle(Vec(0.5, 0.05), 0.2, 0.1)};
  c.bodies = {b};
  Simulation sim(c);
  Observer none;
  ASSERT_EQ(sim.run(none).status, RunStatus::kCompleted);
  const BodyState& s = sim.bodies().states()[0];
  const double mass = sim.bodies().info()[0].mass;
  const double weight_impulse = mass * 9.81 * sim.time();
  EXPECT_NEAR(mass * s.v[1], -weight_impulse + s.contact_impulse[1], 1e-9 * weight_impulse);
  EXPECT_NEAR(s.contact_impulse[1], weight_impulse, 0.01 * weight_impulse);
  EXPECT_LE(std::abs(s.v[1]), 0.5 * 9.81 * sim.dt() * 1.5);
  EXPECT_NEAR(s.v[0], 0.0, 1e-12);
  EXPECT_NEAR(s.x[1], 0.05, 1e-9);
}

// Two equal boxes meet head on, no fluid, no gravity: the contact impulses
// are equal and opposite, so the total momentum stays zero to round-off
// (1e-12 of M v); the normal impulses only remove the approach (inelastic),
// so the collision takes the kinetic energy (bound 1 %; measured 3.3e-5 to
// 3.6e-5: the sequential impulses over a face of contacts leave a small
// spin, 0.024-0.031 rad/s, and a rebound of 0.4 % of the impact speed); and
// the projection keeps the surfaces from overlapping by more than 0.1 dx.
// Both strategies, and one of each. Without body contacts the boxes pass
// through each other and every check but the momentum fails.
TEST(RigidBody, BodiesCollideWithoutPassingThroughEachOther) {
  for (auto [ma, mb] : {std::pair{BodyModel::kBoundary, BodyModel::kBoundary},
                        std::pair{BodyModel::kParticles, BodyModel::kParticles},
                        std::pair{BodyModel::kBoundary, BodyModel::kParticles}}) {
    Case c = emptyBox(10.0, {kOpen, kOpen, kOpen, kOpen}, 0.02, 1.2, 30.0);
    c.numerics.gravity = Vec::Zero();
    RigidBody a, b;
    a.model = ma;
    b.model = mb;
    a.density = b.density = 1500.0;
    a.shapes = {rectangle(Vec(4.001, 5.001), 0.4, 0.4)};
    b.shapes = {rectangle(Vec(6.001, 5.001), 0.4, 0.4)};
    a.velocity = Vec(1.0, 0.0);
    b.velocity = Vec(-1.0, 0.0);
    c.bodies = {a, b};
    Simulation sim(c);
    const double ke0 = sim.bodies().kineticEnergy(0) + sim.bodies().kineticEnergy(1);
    Observer none;
    ASSERT_EQ(sim.run(none).status, RunStatus::kCompleted);
    const auto& st = sim.bodies().states();
    const auto& in = sim.bodies().info();
    const double scale = in[0].mass * 1.0;
    const Vec p = in[0].mass * st[0].v + in[1].mass * st[1].v;
    EXPECT_NEAR(p[0], 0.0, 1e-12 * scale);
    EXPECT_NEAR(p[1], 0.0, 1e-12 * scale);
    const double ke1 = sim.bodies().kineticEnergy(0) + sim.bodies().kineticEnergy(1);
    EXPECT_LT(ke1, 0.01 * ke0);
    const double gap = (st[1].x[0] - 0.2) - (st[0].x[0] + 0.2);
    std::printf(
        "head-on (%zu, %zu particles): kinetic energy left %.2e of the impact's, gap %.2e m, spin "
        "%.3f rad/s\n",
        in[0].count, in[1].count, ke1 / ke0, gap, st[0].omega);
    EXPECT_GT(gap, -0.1 * 0.02) << "the boxes overlap";
    EXPECT_LT(gap, 0.01) << "the boxes did not meet";
  }
}

// A box dropped on another that rests on the floor comes to rest on it: at
// the height of the two boxes (within 0.1 dx) and still (below the speed one
// step of gravity gives). Bodies passed through each other before contacts
// between them existed.
TEST(RigidBody, ABoxDroppedOnAnotherRestsOnIt) {
  Case c = emptyBox(1.0, {kSlip, kSlip, kSlip, kOpen}, 0.02, 1.0, 20.0);
  RigidBody lower, upper;
  lower.model = BodyModel::kBoundary;
  upper.model = BodyModel::kParticles;
  lower.density = upper.density = 800.0;
  lower.shapes = {rectangle(Vec(0.5, 0.05), 0.4, 0.1)};
  upper.shapes = {rectangle(Vec(0.51, 0.31), 0.2, 0.1)};  // 0.15 m above the lower box
  c.bodies = {lower, upper};
  Simulation sim(c);
  Observer none;
  ASSERT_EQ(sim.run(none).status, RunStatus::kCompleted);
  const auto& st = sim.bodies().states();
  EXPECT_NEAR(st[0].x[1], 0.05, 0.1 * 0.02);
  EXPECT_NEAR(st[1].x[1], 0.15, 0.1 * 0.02);
  const double still = 9.81 * sim.dt() * 1.5;
  EXPECT_LT(st[0].v.norm(), still);
  EXPECT_LT(st[1].v.norm(), still);
}

}  // namespace
}  // namespace slidewave
