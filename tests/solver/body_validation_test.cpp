// Rigid bodies in still water (label "validation"): a floating box settles at
// the draft Archimedes gives, a neutrally buoyant body stays put.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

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
// measured), as it should. Measured: 0.066 and 0.067 spacing (0.14 and 0.13
// before bodies entered the continuity sum at their own velocity, 2026-12-21).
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

namespace slidewave {
namespace {

// Lowest body particle, highest centre-line gauge and the energies over a run.
struct CaseRecorder : testing::BodyRecorder {
  double lowest = 1e9;
  std::vector<std::vector<double>> gauges;
  // Every material's kinetic, potential and internal energy; body 0's KE and
  // the work its contacts have done on it; what the boundaries' pressure and
  // the densities set outside eq. (8) put in (ProbeSample::wall_work,
  // reset_energy), summed.
  std::vector<double> fluid_energy, body_kinetic, body_work, put_in;
  void onSample(const ProbeSample& p) override {
    BodyRecorder::onSample(p);
    gauges.push_back(p.gauges);
    double e = 0.0, w = 0.0;
    for (std::size_t m = 0; m < p.kinetic_energy.size(); ++m) {
      e += p.kinetic_energy[m] + p.potential_energy[m] + p.internal_energy[m];
      w += p.wall_work.at(m) + p.reset_energy.at(m);
    }
    fluid_energy.push_back(e);
    put_in.push_back(w);
    if (!p.bodies.empty()) {
      body_kinetic.push_back(p.body_kinetic_energy[0]);
      body_work.push_back(p.bodies[0].contact_work);
    }
  }
  // The total at sample k: the fluids' energy, body 0's kinetic energy and
  // its potential energy M g z (gravity -9.81 along z, as in both cases).
  double totalEnergy(std::size_t k, double body_mass) const {
    return fluid_energy[k] + body_kinetic[k] + body_mass * 9.81 * s[k].x[1];
  }
  void onSnapshot(const Snapshot& s) override {
    for (std::size_t i = 0; i < s.count; ++i)
      if (s.kind[i] == static_cast<std::int32_t>(Kind::kBody))
        lowest = std::min(lowest, s.position[i * kDim + kVertical]);
  }
};

// cases/cylinder-tank.json, the paper's section 3, to 0.45 s. No reference
// series exists (the paper shows video frames), so the test checks what
// physics bounds: the cylinder keeps x and its angle exactly (the pins);
// it reaches the bottom no sooner than the buoyancy-only free fall
// (g (1 - 1000/2700), no drag, no added mass: 0.256 s for the 0.2025 m its
// centre falls to touch) and within 0.45 s (measured 0.30 s); its surface
// never goes below the bottom by more than 1 % of dx; after it passes,
// the two lateral streams meet above it and raise the centre-line surface
// above the still water (the paper's central wave; measured 0.43 m).
//
// The energy of fluid and cylinder together, on the way down (the samples
// before it touches): the potential energy the cylinder releases goes into
// the water's kinetic, potential and internal (elastic) energy and its own
// kinetic energy, less what the viscous and diffusive terms dissipate. No
// step may create energy: E - E(0) <= 0.1 % of what the fall releases
// (measured: never above E(0), -5e-8 of it at the first sample); and the loss
// stays under 3 % of it (measured 1.4 %: 2.0 J of 139.9 J). A body that
// feels 5 % less than the force it exerts on the water gains energy and
// fails the first; 5 % more fails the second. From one 2 ms sample to the
// next the total rises at times, by up to 0.03 J/m: the work of the body's
// boundary particles, whose pressure is extrapolated (ProbeSample::wall_work,
// since the fourteenth session of 2026-12-25). Less that work it falls at
// every sample (measured: its largest change -6e-7 J/m); bound a rise of
// 1e-4 of the release (0.014 J/m), which the total with the work in fails.
TEST(CylinderTank, SinksToTheBottomOnItsAxisAndRaisesTheCentralWave) {
  Case c = testing::loadCase("cases/cylinder-tank.json");
  c.numerics.t_end = 0.45;
  const double dx = c.numerics.dx, R = 0.0775;
  Simulation sim(c);
  CaseRecorder rec;
  const RunSummary sum = sim.run(rec);
  ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  double t_bottom = -1.0, centre_peak = 0.0;
  for (std::size_t k = 0; k < rec.t.size(); ++k) {
    const BodyState& s = rec.s[k];
    EXPECT_EQ(s.x[0], 0.25);
    EXPECT_EQ(s.angle, 0.0);
    EXPECT_GE(s.x[1] - R, -0.01 * dx) << "t = " << rec.t[k];
    if (t_bottom < 0.0 && s.x[1] - R < 0.05 * dx) t_bottom = rec.t[k];
    if (t_bottom > 0.0 && std::isfinite(rec.gauges[k][0]))
      centre_peak = std::max(centre_peak, rec.gauges[k][0]);
  }
  RecordProperty("t_bottom", std::to_string(t_bottom));
  RecordProperty("centre_wave", std::to_string(centre_peak));
  const double M = sim.bodies().info()[0].mass, g = 9.81;
  auto energy = [&](std::size_t k) { return rec.totalEnergy(k, M); };
  ASSERT_EQ(rec.fluid_energy.size(), rec.t.size());
  ASSERT_EQ(rec.body_kinetic.size(), rec.t.size());
  std::size_t k_bottom = 0;
  while (k_bottom < rec.t.size() && rec.t[k_bottom] < t_bottom) ++k_bottom;
  ASSERT_GT(k_bottom, 100u);  // samples every 2 ms over 0.3 s
  const double released = M * g * (rec.s[0].x[1] - rec.s[k_bottom].x[1]);
  EXPECT_GT(released, 130.0);  // M g 0.2025 m
  double gained = -1e300, lost = 0.0, rise = -1e300;
  for (std::size_t k = 1; k < k_bottom; ++k) {
    gained = std::max(gained, energy(k) - energy(0));
    lost = std::max(lost, energy(0) - energy(k));
    rise = std::max(rise, (energy(k) - rec.put_in[k]) - (energy(k - 1) - rec.put_in[k - 1]));
  }
  RecordProperty("energy_lost_fraction", std::to_string(lost / released));
  RecordProperty("largest_rise_less_walls_work", std::to_string(rise));
  EXPECT_LT(gained, 1e-3 * released);
  EXPECT_LT(rise, 1e-4 * released);
  EXPECT_LT(lost, 0.03 * released);
  EXPECT_GT(t_bottom, 0.256);
  EXPECT_LT(t_bottom, 0.45);
  EXPECT_GT(centre_peak, 0.28 + 0.03);
  EXPECT_GE(rec.lowest, 0.5 * dx - 0.01 * dx);
}

// cases/block-two-layer.json, the paper's section 4, 4 s. The block must
// cross the water and reach the bottom through the dense layer: its lowest
// particle comes within 1.5 spacings of the bottom and never below half a
// spacing (its surface on the wall: no penetration). It then stays down, lying
// in the dense layer: centre below 0.45 m after 1.5 s. Flat, its centre is at
// 0.25 m; on a corner at phi from flat, 0.5 sin(phi) + 0.25 cos(phi), 0.45 m
// at phi = 27 degrees; standing on its short side, 0.5 m or more: the bound
// tells lying (flat or sloping) from standing. Measured 0.434 m (2026-12-23,
// at 1.5 s: the block, rebounding from its first touch at 1.0 s, is 0.14 m off
// the bottom, back on it by 1.9 s; 0.364-0.388 m in builds that left it flat). Its motion dies
// down: over the last second its kinetic energy averages under 5 % of the initial 4727 J/m
// (measured 0.9 % when it rocked on a corner; since the lone particles' pass leaves lighter
// parcels alone, 2026-12-25, it lies flat at rest on the bottom by 3 s). With the spin or
// alpha nudged by 1 % it floats flat, carried by the sloshing; builds before rocked it on
// its corner (docs/validation.md): which end a run reaches is chaotic, so the test asks
// none of them.
// The surface waves on either side differ (asymmetric impact): the highest surface at
// x = 1 m and x = 4 m in the first 1.5 s differ by more than a spacing.
// Energy: until the block's surface comes within a spacing of the bottom
// (0.83 s), the total of the fluids' kinetic, potential and internal energy
// and the block's kinetic and potential energy falls from each sample (every
// 10 ms) to the next: measured, it never rises (2.9 kJ/m are gone by 0.85 s,
// to the splash, the breaking and the viscous dense layer); the test allows a rise of 1e-4 of the
// block's initial kinetic energy. Counted without the internal energy, the total rose by 512 J/m in
// 0.40-0.45 s as the impact's compression was given back. At the touch (0.86 s) the total rises
// once by 36 J/m (0.8 %: the dense fluid squeezed out of the closing gap under the
// block, docs/validation.md), which the check leaves out (96 J/m since the
// thirteenth session of 2026-12-25). From 50 ms after the touch on, the total less the block's
// contact work (friction, impacts) rises at some samples as the block rocks
// and lies on the bottom with a film of dense fluid under it: the sum of those
// rises is held under 10 % of the initial kinetic energy. Measured: 235 J/m
// (5.0 %), 31 J/m at most at one sample; 2,029 J/m (43 %) when the lone
// particles' pass also raised lighter parcels (water carried into the dense
// layer) to the pressure about them at each step (a source of energy,
// Simulation::takeAmbientPressure), 108 J/m without the pass.
// Those rises, and the one at the touch, are the work of the boundaries'
// pressure (the block's particles and the tank's are boundaries whose
// pressure is extrapolated from the fluid; ProbeSample::wall_work, since the
// fourteenth session of 2026-12-25): the total less the contact work, less
// that work and what densities set outside eq. (8) put in, falls at every
// sample of the run, touch included (measured: its largest change between
// samples -0.0098 J/m; the walls' work -209 J/m at the touch, +659 J/m by
// 4 s); bound a rise of 1e-4 of the initial kinetic energy, as before the
// touch.
TEST(BlockTwoLayer, CrossesTheWaterReachesTheBottomAndSettlesInTheDenseLayer) {
  Case c = testing::loadCase("cases/block-two-layer.json");
  const double dx = c.numerics.dx;
  Simulation sim(c);
  CaseRecorder rec;
  const RunSummary sum = sim.run(rec);
  ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  EXPECT_LT(rec.lowest, 1.5 * dx);
  EXPECT_GE(rec.lowest, 0.5 * dx - 0.01 * dx);
  const BodyInfo& info = sim.bodies().info()[0];
  const double ke0 = info.mass * 0.5 * (9.0 + 1.0) + 0.5 * info.inertia * 25.0;
  double late_ke = 0.0, left = 0.0, right = 0.0, highest_late = 0.0;
  int late = 0;
  for (std::size_t k = 0; k < rec.t.size(); ++k) {
    const BodyState& s = rec.s[k];
    if (rec.t[k] >= 1.5) highest_late = std::max(highest_late, s.x[1]);
    if (rec.t[k] >= 3.0) {
      late_ke += 0.5 * info.mass * s.v.squaredNorm() + 0.5 * info.inertia * s.omega * s.omega;
      ++late;
    }
    if (rec.t[k] < 1.5) {
      if (std::isfinite(rec.gauges[k][0])) left = std::max(left, rec.gauges[k][0]);
      if (std::isfinite(rec.gauges[k][2])) right = std::max(right, rec.gauges[k][2]);
    }
  }
  late_ke /= late;
  // The block's lowest surface point: its centre less the half-width and
  // half-height (0.25, 0.5 m, upright at the start) turned by its angle.
  auto energy = [&](std::size_t j) { return rec.totalEnergy(j, info.mass); };
  double rise = -std::numeric_limits<double>::infinity();
  std::size_t before_touch = 1;
  for (; before_touch < rec.t.size(); ++before_touch) {
    const BodyState& s = rec.s[before_touch];
    const double low =
        s.x[1] - (0.25 * std::abs(std::sin(s.angle)) + 0.5 * std::abs(std::cos(s.angle)));
    if (low < dx) break;
    rise = std::max(rise, energy(before_touch) - energy(before_touch - 1));
  }
  RecordProperty("largest_energy_rise_before_touch", std::to_string(rise));
  EXPECT_GT(before_touch, 50u) << "the block must fall for half a second before it touches";
  EXPECT_LT(rise, 1e-4 * ke0);
  // After the touch, the total less the block's contact work: the rises from
  // one sample to the next, summed from 50 ms after the block first comes
  // within a spacing of the bottom.
  double rises_after = 0.0;
  for (std::size_t k = before_touch + 5; k < rec.t.size(); ++k)
    rises_after +=
        std::max(0.0, (energy(k) - rec.body_work[k]) - (energy(k - 1) - rec.body_work[k - 1]));
  RecordProperty("energy_rises_after_touch", std::to_string(rises_after));
  EXPECT_LT(rises_after, 0.1 * ke0);
  double rise_counted = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 1; k < rec.t.size(); ++k) {
    auto counted = [&](std::size_t j) { return energy(j) - rec.body_work[j] - rec.put_in[j]; };
    rise_counted = std::max(rise_counted, counted(k) - counted(k - 1));
  }
  RecordProperty("largest_rise_less_walls_work", std::to_string(rise_counted));
  EXPECT_LT(rise_counted, 1e-4 * ke0);
  RecordProperty("late_kinetic_energy_fraction", std::to_string(late_ke / ke0));
  RecordProperty("highest_centre_after_1_5s", std::to_string(highest_late));
  RecordProperty("final_angle_deg", std::to_string(rec.s.back().angle * 180.0 / M_PI));
  EXPECT_LT(late_ke, 0.05 * ke0);
  EXPECT_LT(highest_late, 0.45);
  EXPECT_GT(std::abs(left - right), dx);
  EXPECT_GT(rec.s.back().x[0], 0.0);
  EXPECT_LT(rec.s.back().x[0], 5.0);
}

// cases/pontesei-rockslab.json, to 40 s: a rock slab (40 x 20 m, 2600 kg/m3,
// Coulomb friction 0.4) released at rest with its face on the Pontesei slide
// bank (theta = atan(170 / 300) = 29.5 deg), a moving-boundary body on
// terrain wall particles, the lake at 787 m. No reference series exists for
// such a slab; the test checks what mechanics bound:
// - Until a water particle comes within the kernel's reach of it (the fluid's
//   force on it is exactly zero until then), it slides as Coulomb friction
//   says, s = g (sin theta - mu cos theta) t^2 / 2 along the bank, to round-off
//   (bound 1e-9 relative, as RigidBody.SlidesDownAnIncline..., plus 1e-8 m: the
//   case file's corners lie on the bank to 1e-8 m, and the slab, 5e-10 rad off
//   it, moves 5e-10 m/s faster, 3e-10 m in the first 0.6 s), neither turning
//   nor leaving the bank (1e-9 rad, 1e-6 m). Its lower front
//   corner starts 143.3 m along the bank from the shore (x = 199.4 m) and the
//   kernel reaches 2h = 6 m, so that stretch ends at 130-150 m (measured
//   141.4 m at 14.2 s, at 20.1 m/s).
// - It never goes into the ground: no corner more than 1 % of dx behind the
//   bank (the contact holds its surface on the line; measured 1e-8 m).
// - It comes to rest on the bank under water (measured at x = 275.2 m, from
//   22.1 s): over the last 10 s its centre moves less than 1 cm, and its top
//   is below the lake. (It stops on the 29.5 deg bank with mu = 0.4 < tan
//   theta because no water gets under it: the lake presses its top face onto
//   the bank, with no uplift under its base; docs/validation.md.)
// - Energy: the water's kinetic, potential and internal energy and the slab's
//   kinetic and potential energy, less the work of the slab's contacts with
//   the bank (BodyState::contact_work: the friction, 73 % of the 2.46 GJ/m the
//   slab releases), is what the water's viscous and diffusive terms alone may
//   take: it never rises above its start by more than 1e-4 of the release
//   (measured 3e-6, the lake settling before the slab arrives; 13 % of the
//   release gone by 40 s). A slab feeling 5 % less than the force it exerts on
//   the water rises 5e-3 above and fails (tried). From one 0.1 s sample to the
//   next it rises at times, by up to 3e-4 of the release while the slab
//   pushes the water (0.8 MJ/m against the 10 MJ/m a sample it gives the
//   water) and once by 1e-3 after it stops (22.2 s: water thrown against its
//   back face comes within a tenth of a spacing of it and is thrown off at
//   50 m/s; docs/validation.md): the moving boundary's pressure is
//   extrapolated from the fluid, not a conservative pair force, so the check
//   is on the budget, not on each sample.
// - A wave runs up the opposite bank, 140 m away: more than 20 m above the
//   lake (measured 47.0 m at 29.3 s).
TEST(RockSlab, SlidesAsCoulombSaysUntilTheLakeThenStopsOnTheBankAndRaisesAWave) {
  Case c = testing::loadCase("cases/pontesei-rockslab.json");
  c.numerics.t_end = 40.0;
  const double dx = c.numerics.dx, g = 9.81, mu = 0.4, W = 40.0, H = 20.0;
  struct Recorder : CaseRecorder {
    std::vector<double> runup;
    void onSample(const ProbeSample& p) override {
      CaseRecorder::onSample(p);
      runup.push_back(p.runup[0]);
    }
  };
  Simulation sim(c);
  Recorder rec;
  const RunSummary sum = sim.run(rec);
  ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  ASSERT_GT(rec.t.size(), 300u);
  const double theta = std::atan2(170.0, 300.0), angle0 = -theta;
  const Vec down(std::cos(theta), -std::sin(theta)), n(std::sin(theta), std::cos(theta));
  const Vec bank0(0.0, 900.0);  // the slide bank's top; n points out of the ground
  const double a = g * (std::sin(theta) - mu * std::cos(theta));
  std::size_t dry = 1;
  for (; dry < rec.t.size() && rec.s[dry].force.norm() == 0.0; ++dry) {
    const double t = rec.t[dry], expected = 0.5 * a * t * t;
    const Vec d = rec.s[dry].x - rec.s[0].x;
    EXPECT_NEAR(d.dot(down), expected, 1e-9 * expected + 1e-8) << "t = " << t;
    EXPECT_NEAR(d.dot(n), 0.0, 1e-6) << "t = " << t;
    EXPECT_NEAR(rec.s[dry].angle, 0.0, 1e-9) << "t = " << t;
  }
  ASSERT_LT(dry, rec.t.size()) << "the slab never met the water";
  const double s_dry = (rec.s[dry - 1].x - rec.s[0].x).dot(down);
  RecordProperty("slid_before_the_water_m", std::to_string(s_dry));
  EXPECT_GT(s_dry, 130.0);
  EXPECT_LT(s_dry, 150.0);
  // Its corners against the bank, at every sample.
  double deepest = 1e9;
  for (const BodyState& s : rec.s) {
    const double phi = angle0 + s.angle;
    const Vec u(std::cos(phi), std::sin(phi)), v(-std::sin(phi), std::cos(phi));
    for (double i : {-0.5, 0.5})
      for (double j : {-0.5, 0.5})
        deepest = std::min(deepest, (s.x + i * W * u + j * H * v - bank0).dot(n));
  }
  RecordProperty("deepest_corner_m", std::to_string(deepest));
  EXPECT_GT(deepest, -0.01 * dx);
  // At rest on the bank, under the lake.
  std::size_t k30 = 0;
  while (rec.t[k30] < 30.0) ++k30;
  double moved = 0.0;
  for (std::size_t k = k30; k < rec.t.size(); ++k)
    moved = std::max(moved, (rec.s[k].x - rec.s[k30].x).norm());
  const BodyState& end = rec.s.back();
  RecordProperty("rest_x_m", std::to_string(end.x[0]));
  EXPECT_LT(moved, 0.01);
  EXPECT_LT(end.x[0] + 0.5 * W * std::cos(theta), 300.0) << "on the bank, not the bed";
  EXPECT_LT((end.x + 0.5 * H * n)[1] + 0.5 * W * std::sin(theta), 787.0) << "under water";
  // Energy.
  const double M = sim.bodies().info()[0].mass;
  EXPECT_NEAR(M, 2600.0 * W * H, 1e-9 * M);
  const double released = M * g * (rec.s[0].x[1] - end.x[1]);
  // Less the contacts' work (friction on the bank): what is left is the
  // energy of water and slab that the water's viscous and diffusive terms
  // alone may take.
  auto energy = [&](std::size_t j) { return rec.totalEnergy(j, M) - rec.body_work[j]; };
  std::size_t stop = 1;
  while (stop < rec.t.size() && (rec.t[stop] < 1.0 || rec.s[stop].v.norm() > 0.05)) ++stop;
  double above = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 1; k < rec.t.size(); ++k) above = std::max(above, energy(k) - energy(0));
  RecordProperty("stopped_at_s", std::to_string(rec.t[stop]));
  RecordProperty("most_above_the_start_fraction", std::to_string(above / released));
  RecordProperty("contact_work_fraction", std::to_string(rec.body_work.back() / released));
  RecordProperty("water_energy_gone_fraction",
                 std::to_string((energy(0) - energy(rec.t.size() - 1)) / released));
  EXPECT_GT(rec.t[stop], 15.0);
  EXPECT_LT(rec.t[stop], 30.0);
  EXPECT_GT(released, 2.0e9);
  EXPECT_LT(above, 1e-4 * released);
  EXPECT_LT(rec.body_work.back(), -0.5 * released);  // friction takes most of it
  const double runup = *std::max_element(rec.runup.begin(), rec.runup.end());
  RecordProperty("runup_m", std::to_string(runup));
  EXPECT_GT(runup, 20.0);
}

}  // namespace
}  // namespace slidewave
