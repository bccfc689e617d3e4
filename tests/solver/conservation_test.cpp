#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "kernels/kernels.hpp"
#include "physics/eos.hpp"
#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave {
namespace {

// Summed in id order, so that the re-sorting of particles by cell does not
// change the rounding of the sum.
double totalMass(const ParticleSet& ps) {
  std::vector<std::pair<std::uint64_t, double>> by_id;
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (ps.kind[i] == static_cast<std::uint8_t>(Kind::kFluid))
      by_id.emplace_back(ps.id[i], ps.m[i]);
  std::sort(by_id.begin(), by_id.end());
  double m = 0.0;
  for (const auto& [id, mass] : by_id) m += mass;
  return m;
}

TEST(Conservation, MassIsExactlyConservedInADamBreak) {
  Case c = testing::damBreak(0.1, 0.2, 0.4, 0.005, 0.3);
  Simulation sim(c);
  const double m0 = totalMass(sim.particles());
  const std::size_t n0 = sim.fluidCount();
  Observer none;
  const RunSummary s = sim.run(none);
  ASSERT_EQ(s.status, RunStatus::kCompleted) << s.message;
  EXPECT_GT(s.steps, 100);
  // Particle masses never change and no particle may leave a closed tank,
  // so the total is equal to the last bit.
  EXPECT_EQ(sim.fluidCount(), n0);
  EXPECT_EQ(s.removed, 0);
  EXPECT_EQ(totalMass(sim.particles()), m0);
}

// numerics.spray_at_ambient_pressure: a particle with fewer than a quarter of
// a full kernel's neighbours (7 at h = 1.5 dx) is spray and sits at rho0,
// p = 0. A droplet thrown clear of the fluid with 2 % of compression keeps it
// by (8) alone (no neighbours, no rate) and drops it with the option; the
// body of fluid itself, its free surface and its convex corners (8 neighbours)
// included, is not spray: the two runs agree to the bit but for the droplet.
// The internal energy the setting takes from the droplet, m e(1020), is
// counted in ProbeSample::reset_energy: the two runs' counts differ by it, to
// round-off (both count the column's own settings at its pressure floor).
TEST(Spray, ADropletInTheAirIsAtAmbientPressureAndTheBodyOfFluidIsNot) {
  struct LastSample : Observer {
    ProbeSample last;
    void onSample(const ProbeSample& s) override { last = s; }
  };
  double droplet_mass = 0.0, reset_on = 0.0, reset_off = 0.0, sound_speed = 0.0;
  auto run = [&](bool spray, double& droplet_rho, double& droplet_p) {
    Case c = testing::damBreak(0.1, 0.1, 0.4, 0.01, 1.0);
    c.domain.hi = Vec(0.4, 0.4);
    c.numerics.spray_at_ambient_pressure = spray;
    c.numerics.max_steps = 20;
    Simulation sim(c);
    ParticleSet& ps = sim.initialParticles();
    std::size_t top = 0;  // the column's top right particle becomes the droplet
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (ps.kind[i] == static_cast<std::uint8_t>(Kind::kFluid) &&
          ps.r[0][i] + ps.r[1][i] > ps.r[0][top] + ps.r[1][top])
        top = i;
    const std::uint64_t id = ps.id[top];
    ps.r[0][top] = 0.3;
    ps.r[1][top] = 0.3;
    ps.rho[top] = 1020.0;
    droplet_mass = ps.m[top];
    LastSample rec;
    const RunSummary s = sim.run(rec);
    EXPECT_EQ(s.steps, 20);
    EXPECT_EQ(rec.last.step, 20);
    (spray ? reset_on : reset_off) = rec.last.reset_energy.at(0);
    sound_speed = s.sound_speed;
    std::vector<std::pair<std::uint64_t, std::array<double, 3>>> state;
    const ParticleSet& out = sim.particles();
    for (std::size_t i = 0; i < out.size(); ++i) {
      if (out.kind[i] != static_cast<std::uint8_t>(Kind::kFluid)) continue;
      if (out.id[i] == id) {
        droplet_rho = out.rho[i];
        droplet_p = out.p[i];
        continue;
      }
      state.push_back({out.id[i], {out.r[0][i], out.r[1][i], out.rho[i]}});
    }
    std::sort(state.begin(), state.end());
    return state;
  };
  double rho_off = 0, p_off = 0, rho_on = 0, p_on = 0;
  const auto off = run(false, rho_off, p_off);
  const auto on = run(true, rho_on, p_on);
  EXPECT_EQ(rho_off, 1020.0);  // frozen: nothing to integrate (8) against
  EXPECT_GT(p_off, 0.0);
  EXPECT_EQ(rho_on, 1000.0);
  EXPECT_EQ(p_on, 0.0);
  ASSERT_EQ(on.size(), off.size());
  EXPECT_TRUE(on == off) << "a particle of the column was taken for spray";
  Eos water;  // eq. (9) at the run's sound speed
  water.rho0 = 1000.0;
  water.c2 = sound_speed * sound_speed;
  const double taken = droplet_mass * water.internalEnergy(1020.0);
  std::printf("reset energy: spray on %.12g J/m, off %.12g J/m; the droplet's m e(1020) %.12g\n",
              reset_on, reset_off, taken);
  EXPECT_GT(taken, 0.0);
  EXPECT_NEAR(reset_on - reset_off, -taken, 1e-12 * (std::abs(reset_off) + taken));
}

// numerics.lone_particles_take_ambient_pressure: one water particle of a still
// tank 0.2 m deep (dx = 0.01 m) is made a particle of 2000 kg/m3 and let go.
// Deep in the water it sinks either way. Within a spacing of the free surface,
// where the kernel is cut, eq. (8) compresses it as it sinks in until its own
// pressure holds it up (measured without the option: 535 Pa, at rest at
// 0.199 m after 1 s, placed one spacing above the top row; 426 Pa, 0.187 m,
// placed in the top row); with it, the particle takes the water's pressure
// about it and sinks. Returns its elevation after t_end.
double heavyParticleElevation(bool ambient, double start_above_top_row, double t_end) {
  const double dx = 0.01, depth = 0.2;
  Case c = testing::damBreak(0.4, depth, 0.4, dx, t_end);
  Material heavy;
  heavy.name = "heavy";
  heavy.rho0 = 2000.0;
  heavy.viscosity = 0.01;
  c.materials = {Material{}, heavy};
  c.numerics.lone_particles_take_ambient_pressure = ambient;
  Simulation sim(c);
  ParticleSet& ps = sim.initialParticles();
  std::size_t k = 0;
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (ps.kind[i] == static_cast<std::uint8_t>(Kind::kFluid) &&
        std::hypot(ps.r[0][i] - 0.1, ps.r[1][i] - (depth - 0.5 * dx)) <
            std::hypot(ps.r[0][k] - 0.1, ps.r[1][k] - (depth - 0.5 * dx)))
      k = i;
  const std::uint64_t id = ps.id[k];
  ps.r[1][k] += start_above_top_row * dx;
  ps.material[k] = 1;
  ps.m[k] = heavy.rho0 * dx * dx;
  ps.rho[k] = heavy.rho0;
  ps.p[k] = 0.0;
  Observer none;
  const RunSummary s = sim.run(none);
  EXPECT_EQ(s.status, RunStatus::kCompleted) << s.message;
  const ParticleSet& out = sim.particles();
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out.kind[i] != static_cast<std::uint8_t>(Kind::kFluid) || out.id[i] != id) continue;
    std::printf(
        "heavy particle, ambient pressure %s, started %.0f dx above the top row: "
        "z %.4f m after %.2f s (top row at 0.195 m), p %.1f Pa\n",
        ambient ? "on" : "off", start_above_top_row, out.r[1][i], t_end, out.p[i]);
    return out.r[1][i];
  }
  ADD_FAILURE() << "the heavy particle is gone";
  return 0.0;
}

TEST(LoneParticles, AHeavyParticleOnAFreeSurfaceSinksWhenItTakesTheWatersPressure) {
  for (double above : {0.0, 1.0}) {
    const double off = heavyParticleElevation(false, above, 0.5);
    const double on = heavyParticleElevation(true, above, 0.5);
    EXPECT_GT(off, 0.18) << "held at the surface without the option";
    EXPECT_LT(on, 0.15) << "sunk more than 4 dx with it";
  }
}

// numerics.lone_particles_take_ambient_pressure acts on a parcel denser than
// the fluid about it, not on a lighter one (Simulation::takeAmbientPressure).
// A still tank of 1800 kg/m3, 0.2 m deep (dx = 0.01 m); the particle nearest
// 0.1 m down is made a parcel of `rho0` at p = 0 and the run takes 2 steps.
// The fluid about it is at rho g d = 1766 Pa there (hydrostatic start); a
// denser parcel (3000 kg/m3) takes that pressure, extrapolated from its
// neighbours with their hydrostatic part: within 5 % (the extrapolation over
// a kernel of a field linear in z; the two steps' compression wave from the
// parcel is a few Pa). A lighter one (water) keeps the pressure eq. (8) gives
// it, about 0 after two steps: under 5 % of the fluid's. Raising a lighter
// parcel to the fluid's pressure is what made the pass a source of energy in
// the block case (docs/physics.md, "Heavy particles at a free surface").
double loneParcelPressure(double rho0, double& ambient) {
  const double dx = 0.01, depth = 0.2, d = 0.1;
  Case c = testing::damBreak(0.4, depth, 0.4, dx, 1.0);
  c.materials[0].rho0 = 1800.0;
  Material parcel;
  parcel.name = "parcel";
  parcel.rho0 = rho0;
  parcel.viscosity = 0.001;
  c.materials.push_back(parcel);
  c.numerics.lone_particles_take_ambient_pressure = true;
  c.numerics.max_steps = 2;
  Simulation sim(c);
  ParticleSet& ps = sim.initialParticles();
  std::size_t k = 0;
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (ps.kind[i] == static_cast<std::uint8_t>(Kind::kFluid) &&
        std::hypot(ps.r[0][i] - 0.2, ps.r[1][i] - (depth - d)) <
            std::hypot(ps.r[0][k] - 0.2, ps.r[1][k] - (depth - d)))
      k = i;
  const std::uint64_t id = ps.id[k];
  ambient = 1800.0 * 9.81 * (depth - ps.r[1][k]);
  ps.material[k] = 1;
  ps.m[k] = rho0 * dx * dx;
  ps.rho[k] = rho0;
  ps.p[k] = 0.0;
  Observer none;
  const RunSummary s = sim.run(none);
  EXPECT_EQ(s.steps, 2) << s.message;
  const ParticleSet& out = sim.particles();
  for (std::size_t i = 0; i < out.size(); ++i)
    if (out.kind[i] == static_cast<std::uint8_t>(Kind::kFluid) && out.id[i] == id) {
      std::printf("parcel of %.0f kg/m3 in 1800 kg/m3 at %.0f Pa: p %.1f Pa\n", rho0, ambient,
                  out.p[i]);
      return out.p[i];
    }
  ADD_FAILURE() << "the parcel is gone";
  return 0.0;
}

TEST(LoneParticles, ADenserParcelTakesThePressureAboutItALighterOneKeepsItsOwn) {
  double ambient = 0.0;
  const double denser = loneParcelPressure(3000.0, ambient);
  EXPECT_GT(ambient, 1500.0);
  EXPECT_NEAR(denser, ambient, 0.05 * ambient);
  const double lighter = loneParcelPressure(1000.0, ambient);
  EXPECT_LT(std::abs(lighter), 0.05 * ambient);
}

// The area a fluid fills agrees with its mass at its density: the Shepard sum
// sum_j (m_j / rho_j) W_ij over every fluid and wall particle within the
// support is 1 where the particles fill the space their volumes say (1.005
// on the starting lattice, the kernel's quadrature) and falls where they
// spread more. Pontesei at dx = 4 m for 10 s: the slide runs down its bank
// stretching and is compressed at the impact. With
// numerics.stretch_below_pressure_floor its density records the stretch and
// comes back with the spacing: the slide's median sum 0.990 (measured). With
// the default clip at the pressure floor's density (rho0 for a slide) every
// stretch is forgotten and every compression kept: 0.904 (0.81 by 30 s).
// Bounds: 0.97 with the option (a 3 % volume error), under 0.95 without it,
// so that the test fails if the option stops doing anything.
double slideShepardMedian(bool stretch) {
  Case c = testing::loadCase("cases/pontesei.json");
  c.numerics.dx = 4.0;
  c.numerics.t_end = 10.0;
  c.numerics.stretch_below_pressure_floor = stretch;
  Simulation sim(c);
  Observer none;
  const RunSummary s = sim.run(none);
  EXPECT_EQ(s.status, RunStatus::kCompleted) << s.message;
  const ParticleSet& ps = sim.particles();
  const double h = c.numerics.h_over_dx * c.numerics.dx;
  std::vector<double> shepard;
  withKernel(c.numerics.kernel, h, [&](const auto& kernel) {
    for (std::size_t i = 0; i < ps.size(); ++i) {
      if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kFluid) || ps.material[i] != 1) continue;
      double sum = 0.0;
      for (std::size_t j = 0; j < ps.size(); ++j) {
        if (ps.kind[j] != static_cast<std::uint8_t>(Kind::kFluid) &&
            ps.kind[j] != static_cast<std::uint8_t>(Kind::kWall))
          continue;
        const double r = std::hypot(ps.r[0][i] - ps.r[0][j], ps.r[1][i] - ps.r[1][j]);
        if (r < 2.0 * h) sum += ps.m[j] / ps.rho[j] * kernel.W(r);
      }
      shepard.push_back(sum);
    }
  });
  EXPECT_GT(shepard.size(), 300u);
  if (shepard.empty()) return 0.0;
  std::nth_element(shepard.begin(), shepard.begin() + shepard.size() / 2, shepard.end());
  const double median = shepard[shepard.size() / 2];
  std::printf(
      "stretch below the pressure floor %s: the slide's median Shepard sum at 10 s %.4f "
      "over %zu particles\n",
      stretch ? "on" : "off", median, shepard.size());
  return median;
}

TEST(Volume, ASlideRecordingItsStretchFillsTheAreaItsDensitySays) {
  const double with = slideShepardMedian(true);
  EXPECT_GT(with, 0.97) << "the slide fills more area than its density says";
  EXPECT_LT(with, 1.03);
  EXPECT_LT(slideShepardMedian(false), 0.95) << "the option changed nothing";
}

// A fully periodic box 0.2 m square of water without gravity, dx = 0.005 m,
// c = 10 m/s.
Case periodicBox() {
  Case c;
  c.domain.lo = Vec(0.0, 0.0);
  c.domain.hi = Vec(0.2, 0.2);
  c.domain.walls = {WallKind::kPeriodic, WallKind::kPeriodic, WallKind::kPeriodic,
                    WallKind::kPeriodic};
  c.regions.push_back({{Vec(0, 0), Vec(0.2, 0), Vec(0.2, 0.2), Vec(0, 0.2)}, 0, Vec::Zero()});
  c.numerics.dx = 0.005;
  c.numerics.gravity = Vec::Zero();
  c.numerics.sound_speed = 10.0;
  return c;
}

// Fully periodic box without gravity and a random velocity field: pressure,
// laminar and artificial viscous forces are pairwise antisymmetric, so the
// total momentum is conserved to round-off.
TEST(Conservation, MomentumIsConservedInAPeriodicBox) {
  Case c = periodicBox();
  c.numerics.artificial_viscosity = 0.05;
  c.materials[0].viscosity = 0.05;
  c.numerics.t_end = 1.0;
  c.numerics.max_steps = 300;
  Simulation sim(c);
  ParticleSet& ps = sim.initialParticles();
  std::mt19937 rng(42);
  std::normal_distribution<double> n(0.0, 0.3);
  for (std::size_t i = 0; i < ps.size(); ++i)
    for (int d = 0; d < kDim; ++d) ps.v[d][i] = n(rng);

  auto momentum = [](const ParticleSet& p, double& scale) {
    Vec m = Vec::Zero();
    scale = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.kind[i] != static_cast<std::uint8_t>(Kind::kFluid)) continue;
      for (int d = 0; d < kDim; ++d) {
        m[d] += p.m[i] * p.v[d][i];
        scale += p.m[i] * std::abs(p.v[d][i]);
      }
    }
    return m;
  };
  double scale0 = 0.0, scale1 = 0.0;
  const Vec p0 = momentum(sim.particles(), scale0);
  Observer none;
  const RunSummary s = sim.run(none);
  ASSERT_EQ(s.status, RunStatus::kCompleted) << s.message;
  ASSERT_EQ(s.steps, 300);
  const Vec p1 = momentum(sim.particles(), scale1);
  // Round-off: ~1e-16 per operation, accumulated over 300 steps and ~30
  // neighbours; 1e-11 of the momentum magnitude is well above that and far
  // below any real imbalance (a one-sided force would give ~1e-2).
  EXPECT_GT(scale1, 0.1 * scale0) << "the velocity field must still be there";
  for (int d = 0; d < kDim; ++d) EXPECT_NEAR(p1[d], p0[d], 1e-11 * scale0) << "axis " << d;
}

// Kinetic, potential and internal energy of all materials at each probe sample.
struct EnergyRecorder : Observer {
  std::vector<double> kinetic, potential, internal, removed, walls;
  void onSample(const ProbeSample& p) override {
    double k = 0.0, v = 0.0, e = 0.0, r = 0.0, w = 0.0;
    for (std::size_t m = 0; m < p.kinetic_energy.size(); ++m) {
      k += p.kinetic_energy[m];
      v += p.potential_energy[m];
      e += p.internal_energy[m];
      r += p.removed_energy.at(m) + p.removed_potential_energy.at(m);
      w += p.wall_work.at(m);
    }
    kinetic.push_back(k);
    potential.push_back(v);
    internal.push_back(e);
    removed.push_back(r);
    walls.push_back(w);
  }
  double total(std::size_t k) const { return kinetic[k] + potential[k] + internal[k]; }
};

// Eos::internalEnergy is the integral of p / rho^2 from rho0, with the
// pressure as Eos::pressure gives it (its floor included): against Simpson's
// rule on 20,000 intervals (error ~1e-16 of the result for these smooth
// integrands; the kink at the floor's density is an interval's end), to 1e-9.
TEST(Eos, InternalEnergyIsTheWorkOfCompressionFromRho0) {
  auto simpson = [](const Eos& e, double a, double b) {
    const int n = 20000;
    const double h = (b - a) / n;
    auto f = [&](double r) { return e.pressure(r) / (r * r); };
    double sum = f(a) + f(b);
    for (int k = 1; k < n; ++k) sum += (k % 2 ? 4.0 : 2.0) * f(a + k * h);
    return sum * h / 3.0;
  };
  for (EosKind kind : {EosKind::kLinear, EosKind::kTait}) {
    for (double p_min : {-std::numeric_limits<double>::infinity(), -5e4, 0.0}) {
      Eos e;
      e.kind = kind;
      e.rho0 = 1000.0;
      e.c2 = 100.0 * 100.0;
      e.p_min = p_min;
      EXPECT_EQ(e.internalEnergy(1000.0), 0.0);
      const double rf = e.floorDensity();
      if (std::isfinite(p_min)) {
        EXPECT_NEAR(e.pressure(rf), p_min, 1e-6 * e.c2);
      }
      for (double rho : {850.0, 990.0, 999.9, 1000.1, 1010.0, 1100.0}) {
        // Integrated in two parts where the floor's kink lies between.
        const bool kink = rho < rf && rf < 1000.0;
        const double ref = kink           ? -(simpson(e, rf, 1000.0) + simpson(e, rho, rf))
                           : rho < 1000.0 ? -simpson(e, rho, 1000.0)
                                          : simpson(e, 1000.0, rho);
        const double got = e.internalEnergy(rho);
        EXPECT_NEAR(got, ref, 1e-9 * std::abs(ref) + 1e-12)
            << (kind == EosKind::kLinear ? "linear" : "Tait") << ", p_min " << p_min << ", rho "
            << rho;
        EXPECT_GE(got, 0.0);
      }
    }
  }
}

// The same box with no viscosity of any kind and no density diffusion: the
// symmetric pressure term of (4) and the continuity equation (8) exchange
// kinetic and internal (elastic) energy exactly in the pairs (docs/physics.md,
// "Energy"), and velocity Verlet keeps their sum to O(dt^2) without drift. A
// velocity field of long compressive and shearing waves (0.02 m/s, c = 10 m/s)
// puts half its kinetic energy into compression and back every acoustic
// period (0.02 s). Both EOS, 1,200 steps (0.18 s, 9 periods). Measured: the sum
// within 6.4e-4 (linear) and 6.8e-4 (Tait) of the initial kinetic energy, the
// same in the run's first and last quarter; at half the step 1.6e-4: the
// integrator's O(dt^2), not a leak. Bound 1e-3. The pressure term of (4) 2 %
// too strong gives 7.5e-3 and the continuity rate 2 % too large 1.1e-2 (tried,
// 2026-12-25): both fail. (A random velocity per particle steepens into
// lattice-scale shocks that nothing here damps: 15 % in 400 steps.)
TEST(Conservation, KineticPlusInternalEnergyIsConservedWithoutViscosity) {
  for (EosKind eos : {EosKind::kLinear, EosKind::kTait}) {
    Case c = periodicBox();
    c.materials[0].eos = eos;
    c.materials[0].viscosity = 0.0;
    c.numerics.laminar_viscosity = false;
    c.numerics.artificial_viscosity = 0.0;
    c.numerics.diffusion = DiffusionKind::kNone;
    c.numerics.t_end = 1.0;
    c.numerics.max_steps = 1200;
    c.output.probe_interval = 1e-9;  // every step
    Simulation sim(c);
    ParticleSet& ps = sim.initialParticles();
    const double k2 = 2.0 * M_PI / 0.2;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      const double x = ps.r[0][i], z = ps.r[kVertical][i];
      ps.v[0][i] = 0.02 * std::sin(k2 * x) + 0.02 * std::sin(k2 * z);
      ps.v[kVertical][i] = 0.02 * std::cos(2.0 * k2 * z + 0.4) + 0.02 * std::sin(k2 * x);
    }
    EnergyRecorder rec;
    const RunSummary s = sim.run(rec);
    ASSERT_EQ(s.status, RunStatus::kCompleted) << s.message;
    ASSERT_EQ(s.steps, 1200);
    ASSERT_GT(rec.kinetic.size(), 300u);
    const double k0 = rec.kinetic[0], e0 = rec.total(0);
    double worst = 0.0, worst_first = 0.0, worst_last = 0.0, most_internal = 0.0;
    const std::size_t n_s = rec.kinetic.size();
    for (std::size_t k = 0; k < n_s; ++k) {
      const double err = std::abs(rec.total(k) - e0);
      worst = std::max(worst, err);
      if (k < n_s / 4) worst_first = std::max(worst_first, err);
      if (k >= 3 * n_s / 4) worst_last = std::max(worst_last, err);
      most_internal = std::max(most_internal, rec.internal[k]);
    }
    const char* name = eos == EosKind::kLinear ? "linear" : "Tait";
    RecordProperty(std::string("energy_error_") + name, std::to_string(worst / k0));
    EXPECT_GT(most_internal, 0.1 * k0) << name << ": the exchange must take place";
    EXPECT_LT(worst, 1e-3 * k0) << name;
    EXPECT_LT(worst_last, 2.0 * worst_first + 1e-6 * k0) << name << ": no drift";
  }
}

// Walls do no work: the Martin & Moyce column (20 particles across) collapsing
// without viscosity or density diffusion to T = 2.2 (the front at Z = 3), once
// in the box with mirror (image) walls and once on terrain wall particles
// along the back wall and the bed (Adami et al. 2012; an open box around
// them). What the column's potential energy releases (1.97 J/m) goes into
// kinetic and internal energy; the sum of the three may drift only by what
// the walls do. Measured, the largest |E - E(0)| over the 1 ms samples: 0.10 %
// (mirror walls) and 0.28 % (terrain walls: their pressure is extrapolated
// from the fluid, not a pair's reaction) of the release; bound 1 %. Tried
// (2026-12-25): terrain walls entering the continuity sum with the mirrored
// fluid velocity (the code before 2026-12-21, which let fluid creep into
// them) drift 1.4 % and fail; images whose normal velocity is not reversed
// fail by far. A wall pressure 20 % off, or its hydrostatic part reversed,
// drifts only 0.4-0.5 %: a free-slip wall's normal force does little work,
// and the hydrostatic tank test is the one for the wall pressure.
// The terrain walls' work is counted (ProbeSample::wall_work, since
// 2026-12-25, fourteenth session): with it taken out the sum drifts no more
// than with mirror walls, the integrator's O(dt^2). Measured: the walls' work
// reaches 0.26 % of the release (0.0051 J/m) and the sum less it drifts
// 0.097 % (0.10 % with mirror walls, whose images are no boundary particles:
// their work is 0, exactly); bound 0.2 %, under the 0.28 % not counted.
// The Martin & Moyce column (a = 0.05715 m, 20 particles across) without
// viscosity or density diffusion, sampled every 1 ms, to Martin & Moyce's T.
void withoutDissipation(Case& c, double a, double T) {
  c.materials[0].viscosity = 0.0;
  c.numerics.laminar_viscosity = false;
  c.numerics.artificial_viscosity = 0.0;
  c.numerics.diffusion = DiffusionKind::kNone;
  c.numerics.dx = a / 20.0;
  c.numerics.t_end = T / std::sqrt(2.0 * 9.81 / a);
  c.output.probe_interval = 0.001;
}

// The same column on terrain wall particles along the back wall and the bed
// (Adami et al. 2012), in an open box around them.
Case columnOnTerrainWalls() {
  v1::Scenario sc;
  std::string error;
  EXPECT_TRUE(scenario::parseJson(R"({
    "name": "column on terrain walls",
    "domain": {"lower": {"x": -0.02, "z": -0.02}, "upper": {"x": 0.9144, "z": 0.2286},
               "left": "WALL_OPEN", "right": "WALL_OPEN", "bottom": "WALL_OPEN", "top": "WALL_OPEN"},
    "materials": [{"name": "water", "density": 1000.0}],
    "fluids": [{"material": "water",
                "rectangle": {"lower": {"x": 0.0, "z": 0.0}, "upper": {"x": 0.05715, "z": 0.1143}}}],
    "terrain": [{"points": [{"x": 0.0, "z": 0.2}, {"x": 0.0, "z": 0.0}, {"x": 0.9, "z": 0.0}],
                 "condition": "WALL_FREE_SLIP"}],
    "numerics": {"dx": 0.0028575, "kernel": "KERNEL_WENDLAND_C2", "sound_speed_factor": 15,
                 "duration": 0.1}
  })",
                                  sc, error))
      << error;
  const scenario::Translation tr = scenario::translate(sc);
  EXPECT_TRUE(tr.ok()) << scenario::formatErrors(tr.errors);
  return tr.spec;
}

TEST(Conservation, WallsDoNoWorkOnACollapsingColumnWithoutDissipation) {
  const double a = 0.05715;
  auto check = [&](Case c, const char* walls) {
    withoutDissipation(c, a, 2.2);
    Simulation sim(c);
    EnergyRecorder rec;
    const RunSummary s = sim.run(rec);
    ASSERT_EQ(s.status, RunStatus::kCompleted) << walls << ": " << s.message;
    ASSERT_EQ(s.removed, 0) << walls;
    const std::size_t n = rec.kinetic.size();
    ASSERT_GT(n, 100u) << walls;
    const double released = rec.potential[0] - rec.potential[n - 1];
    EXPECT_GT(released, 1.9) << walls << ": the column must collapse";
    double worst = 0.0, worst_counted = 0.0, most_work = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      worst = std::max(worst, std::abs(rec.total(k) - rec.total(0)));
      worst_counted = std::max(worst_counted, std::abs(rec.total(k) - rec.walls[k] - rec.total(0)));
      most_work = std::max(most_work, std::abs(rec.walls[k]));
    }
    RecordProperty(std::string("energy_drift_") + walls, std::to_string(worst / released));
    RecordProperty(std::string("energy_drift_less_walls_work_") + walls,
                   std::to_string(worst_counted / released));
    EXPECT_LT(worst, 0.01 * released) << walls;
    EXPECT_LT(worst_counted, 0.002 * released) << walls;
    if (std::string(walls) == "mirror") {
      EXPECT_EQ(most_work, 0.0) << "mirror images are no boundary particles";
    } else {
      EXPECT_GT(most_work, 0.001 * released) << "the terrain walls' work must be counted";
    }
  };
  check(testing::loadCase("cases/dambreak.json"), "mirror");
  check(columnOnTerrainWalls(), "terrain");
}

// The walls' work with the implicit viscous update, whose step ends in its own
// pass (Simulation::closeWithImplicitViscosity): the column on terrain walls
// with a viscosity of 8 Pa s at c = 3 m/s (testing::viscousColumn's numbers),
// 0.3 s, once explicit and once implicit. The two runs differ by the update's
// splitting, not in what the walls do: measured -0.0269 and -0.0272 J/m (1 %
// apart); bound 5 % of each other, and not nil.
TEST(Conservation, TheImplicitViscousUpdateCountsTheWallsWorkAsTheExplicitStep) {
  double work[2] = {0.0, 0.0};
  for (int implicit = 0; implicit < 2; ++implicit) {
    Case c = columnOnTerrainWalls();
    c.materials[0].viscosity = 8.0;
    c.numerics.sound_speed = 3.0;
    c.numerics.t_end = 0.3;
    c.numerics.viscous_update = implicit ? ViscousUpdate::kImplicit : ViscousUpdate::kExplicit;
    c.output.probe_interval = 0.01;
    Simulation sim(c);
    EnergyRecorder rec;
    const RunSummary s = sim.run(rec);
    ASSERT_EQ(s.status, RunStatus::kCompleted) << s.message;
    if (implicit) {
      EXPECT_EQ(s.implicit_steps, s.steps);
    }
    std::printf("%s: %lld steps, %.1f s, c %.2f, h %.5f\n", implicit ? "implicit" : "explicit",
                static_cast<long long>(s.steps), s.wall_seconds, s.sound_speed, s.h);
    work[implicit] = rec.walls.back();
  }
  RecordProperty("walls_work_explicit", std::to_string(work[0]));
  RecordProperty("walls_work_implicit", std::to_string(work[1]));
  EXPECT_GT(std::abs(work[0]), 0.01);
  EXPECT_NEAR(work[1], work[0], 0.05 * std::abs(work[0]));
}

// ProbeSample::removed_energy: the column of the test above, without
// viscosity or diffusion, on mirror walls but in a tank only 2a long whose
// right side is open, to T = 3: the front passes the edge at about T = 1.5
// and the water pours out. The fluid's energy falls by what the particles
// that leave take with them (their kinetic, potential and internal energy as
// they go); with that counted back the sum drifts no more than in the closed
// tank (bound 1 % of the release, as there). Measured: 233 particles leave
// with 1.91 J/m, 71 % of the 2.68 J/m of potential energy gone from the tank
// (theirs included); the sum with them counted drifts by at most 0.09 % of
// that (0.10 % in the closed tank), 71 % without. Counted without their
// potential energy (-m a.r at the edge), 6.7 %: fails.
TEST(Conservation, TheParticlesThatLeaveTakeTheirEnergyWithThem) {
  const double a = 0.05715;
  Case c = testing::loadCase("cases/dambreak.json");
  c.domain.hi = Vec(2.0 * a, c.domain.hi[1]);
  c.domain.walls[1] = WallKind::kOpen;
  withoutDissipation(c, a, 3.0);
  Simulation sim(c);
  EnergyRecorder rec;
  const RunSummary s = sim.run(rec);
  ASSERT_EQ(s.status, RunStatus::kCompleted) << s.message;
  const std::size_t n = rec.kinetic.size();
  ASSERT_GT(n, 100u);
  const double released = rec.potential[0] - rec.potential[n - 1];
  double worst = 0.0, worst_without = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    worst = std::max(worst, std::abs(rec.total(k) + rec.removed[k] - rec.total(0)));
    worst_without = std::max(worst_without, std::abs(rec.total(k) - rec.total(0)));
  }
  std::printf(
      "open side: %lld removed, released %.4g J/m, removed energy %.4g J/m; drift %.3g "
      "with it, %.3g without (of the release)\n",
      static_cast<long long>(s.removed), released, rec.removed[n - 1], worst / released,
      worst_without / released);
  EXPECT_GT(s.removed, 100);
  EXPECT_GT(rec.removed[n - 1], 0.05 * released);
  EXPECT_LT(worst, 0.01 * released);
}

}  // namespace
}  // namespace slidewave

namespace slidewave {
namespace {

// The strain-rate magnitude is |du/dz| in simple shear and the effective
// viscosity follows eq. (6): a lattice in simple shear u = g0 z, no gravity,
// one step; interior particles (2h from the open top and bottom) must carry
// mu = tau_c / g0 + K g0^(n-1) (capped) to the accuracy of the SPH gradient of
// a linear field on a regular lattice (exact up to round-off in the bulk).
double shearViscosity(const Rheology& rh, double g0) {
  Case c;
  c.domain.lo = Vec(0.0, 0.0);
  c.domain.hi = Vec(0.4, 0.4);
  c.domain.walls = {WallKind::kPeriodic, WallKind::kPeriodic, WallKind::kOpen, WallKind::kOpen};
  Material m;
  m.rheology = rh;
  c.materials = {m};
  c.regions.push_back({{Vec(0, 0), Vec(0.4, 0), Vec(0.4, 0.4), Vec(0, 0.4)}, 0, Vec::Zero()});
  c.numerics.dx = 0.01;
  c.numerics.gravity = Vec::Zero();
  c.numerics.sound_speed = 10.0;
  c.numerics.t_end = 1.0;
  c.numerics.max_steps = 1;
  Simulation sim(c);
  ParticleSet& ps = sim.initialParticles();
  for (std::size_t i = 0; i < ps.size(); ++i) ps.v[0][i] = g0 * ps.r[kVertical][i];
  Observer quiet;
  sim.run(quiet);
  const ParticleSet& out = sim.particles();
  double sum = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double z = out.r[kVertical][i];
    if (out.kind[i] != 0 || z < 0.1 || z > 0.3) continue;
    sum += out.mu[i];
    ++n;
  }
  return sum / n;
}

TEST(Rheology, EffectiveViscosityInSimpleShear) {
  const double g0 = 2.0;  // 1/s
  Rheology bingham;
  bingham.kind = RheologyKind::kHerschelBulkley;
  bingham.yield_stress = 10.0;
  bingham.consistency = 3.0;
  // 1 %: the velocity gradient of a linear field on a full lattice is exact
  // up to the kernel's discrete normalisation (measured 0.0 %); using
  // sqrt(D:D) instead of sqrt(2 D:D) would be 41 % off.
  EXPECT_NEAR(shearViscosity(bingham, g0), 10.0 / g0 + 3.0, 0.01 * (10.0 / g0 + 3.0));
  Rheology hb = bingham;
  hb.flow_index = 0.5;
  const double hb_mu = 10.0 / g0 + 3.0 * std::pow(g0, -0.5);
  EXPECT_NEAR(shearViscosity(hb, g0), hb_mu, 0.01 * hb_mu);
  Rheology pap = bingham;
  pap.kind = RheologyKind::kPapanastasiou;
  pap.regularisation = 0.5;  // s: 1 - exp(-1) of the yield term
  const double pap_mu = 10.0 * (1.0 - std::exp(-0.5 * g0)) / g0 + 3.0;
  EXPECT_NEAR(shearViscosity(pap, g0), pap_mu, 0.01 * pap_mu);
  Rheology capped = bingham;
  capped.max_viscosity = 4.0;  // below tau_c / g0 + K = 8
  EXPECT_NEAR(shearViscosity(capped, g0), 4.0, 1e-12);
}

}  // namespace
}  // namespace slidewave
