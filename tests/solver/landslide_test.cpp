// Validations of the landslide physics (issue 3): viscoplastic rheology,
// several materials, terrain wall particles. Reference data and formulas:
// shared/validation/README.md.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <vector>

#include "build/geometry.hpp"
#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave {
namespace {

struct Last : Observer {
  Snapshot last;
  std::vector<ProbeSample> samples;
  void onSnapshot(const Snapshot& s) override { last = s; }
  void onSample(const ProbeSample& s) override { samples.push_back(s); }
};

Material bingham(double rho, double tau_c, double k, double cap_factor) {
  Material m;
  m.name = "mud";
  m.rho0 = rho;
  m.rheology.kind = RheologyKind::kHerschelBulkley;
  m.rheology.yield_stress = tau_c;
  m.rheology.consistency = k;
  m.rheology.max_viscosity = cap_factor * k;
  return m;
}

std::vector<Vec> rect(double x0, double z0, double x1, double z1) {
  return {Vec(x0, z0), Vec(x1, z0), Vec(x1, z1), Vec(x0, z1)};
}

// Steady Bingham plane Poiseuille flow: shear stress rho F |y| (y from the
// centreline), plug |y| < z0 = tau_c / (rho F), and outside it
//   u(y) = (1/K) [rho F / 2 ((L/2)^2 - y^2) - tau_c (L/2 - |y|)],
// so u_max = rho F (L/2 - z0)^2 / (2 K) and |du/dy| = (rho F |y| - tau_c) / K.
void binghamPoiseuille(bool implicit) {
  const double L = 0.1, rho = 1000.0, F = 1.0, K = 1.0;
  const double half = 0.5 * L, z0 = 0.4 * half, tau_c = rho * F * z0;
  const double umax = rho * F * (half - z0) * (half - z0) / (2.0 * K);  // 0.45 m/s
  const int across = 30;
  const double dx = L / across, len = 12 * dx;
  Case c;
  c.name = "bingham-poiseuille";
  c.domain.lo = Vec(0.0, 0.0);
  c.domain.hi = Vec(len, L);
  c.domain.walls = {WallKind::kPeriodic, WallKind::kPeriodic, WallKind::kNoSlip, WallKind::kNoSlip};
  // Cap 50 K: the plug is then a fluid 50 times more viscous than the
  // yielded layers, whose own shear lowers the centreline by
  // (K / cap) (z0 / (L/2 - z0))^2 = 0.9 % of u_max, well inside the tolerance.
  c.materials = {bingham(rho, tau_c, K, 50.0)};
  c.regions.push_back({rect(0, 0, len, L), 0, Vec::Zero()});
  c.numerics.dx = dx;
  c.numerics.gravity = Vec::Zero();
  c.numerics.body_force = Vec(F, 0.0);
  c.numerics.sound_speed = 10.0 * umax;
  // About 3 spin-up times rho (L/2 - z0)^2 / K = 0.9 s.
  c.numerics.t_end = 3.0;
  c.numerics.viscous_update = implicit ? ViscousUpdate::kImplicit : ViscousUpdate::kExplicit;
  Simulation sim(c);
  Last out;
  const RunSummary sum = sim.run(out);
  ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  std::printf(
      "Bingham Poiseuille (%s viscosity): %lld steps, %lld (%.0f %%) set by the viscous limit, "
      "%lld CG iterations (most %d in a step), %.2f s wall\n",
      implicit ? "implicit" : "explicit", static_cast<long long>(sum.steps),
      static_cast<long long>(sum.viscous_limited_steps),
      100.0 * sum.viscous_limited_steps / sum.steps, static_cast<long long>(sum.viscous_iterations),
      sum.viscous_iterations_max, sum.wall_seconds);

  // Profile by lattice row (rows stay rows in a parallel flow).
  std::map<long, std::pair<double, int>> rows;
  const Snapshot& s = out.last;
  for (std::size_t i = 0; i < s.count; ++i) {
    if (s.kind[i] != 0) continue;
    auto& r = rows[std::lround(s.position[2 * i + 1] / dx - 0.5)];
    r.first += s.velocity[2 * i];
    r.second += 1;
  }
  std::vector<double> y, u;
  for (auto& [k, r] : rows) {
    y.push_back((k + 0.5) * dx - half);
    u.push_back(r.first / r.second);
  }
  const double centre = *std::max_element(u.begin(), u.end());
  // Centreline within 5 % (the tolerance): the cap costs 0.9 %, the
  // wall images and the viscous operator about 1 % (start-up Poiseuille).
  EXPECT_NEAR(centre, umax, 0.05 * umax);

  // Plug edge: |du/dy| is linear in |y| in the yielded layers and vanishes at
  // z0. Fit it by least squares on |y| in [0.55, 0.85] (L/2), between plug
  // and wall, and take the zero of the fit: a Newtonian fluid gives 0, a
  // yield stress off by a factor 2 a plug off by 2.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (std::size_t k = 1; k + 1 < y.size(); ++k) {
    const double ay = std::abs(y[k]);
    if (ay < 0.55 * half || ay > 0.85 * half) continue;
    const double g = std::abs((u[k + 1] - u[k - 1]) / (y[k + 1] - y[k - 1]));
    sx += ay;
    sy += g;
    sxx += ay * ay;
    sxy += ay * g;
    ++n;
  }
  ASSERT_GE(n, 6);
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  const double icept = (sy - slope * sx) / n;
  const double plug = -icept / slope;
  std::printf(
      "Bingham Poiseuille: centreline %.4f m/s (analytic %.4f), plug half-width %.4f m "
      "(analytic %.4f), slope %.1f 1/s per m (analytic %.1f)\n",
      centre, umax, plug, z0, slope, rho * F / K);
  // 10 %: the tolerance; 0.1 z0 is 0.6 particle spacing here.
  EXPECT_NEAR(plug, z0, 0.1 * z0);
}

TEST(BinghamPoiseuille, PlugWidthAndCentrelineVelocity) { binghamPoiseuille(false); }
TEST(BinghamPoiseuille, PlugWidthAndCentrelineVelocityImplicitViscosity) {
  binghamPoiseuille(true);
}

// Slow Bingham slump against a back wall on a no-slip bed (Liu & Mei 1989):
// at rest h(x) = sqrt(2 tau_c (x_f - x) / (rho g)), area (2/3) sqrt(2 tau_c /
// (rho g)) x_f^(3/2). rho = 1000, tau_c = 100 Pa, A = 0.5 m2: x_f = 3.022 m.
void binghamSlump(bool implicit) {
  const double rho = 1000.0, tau_c = 100.0, g = 9.81, area = 0.5;
  const double a = std::sqrt(2.0 * tau_c / (rho * g));
  const double xf = std::pow(area / (2.0 / 3.0 * a), 2.0 / 3.0);
  const double dx = 0.02;
  Case c;
  c.name = "bingham-slump";
  c.domain.lo = Vec(0.0, 0.0);
  c.domain.hi = Vec(4.0, 0.8);
  c.domain.walls = {WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kNoSlip, WallKind::kOpen};
  // A low block 1.25 m x 0.4 m: the slump stays slow (lubrication limit).
  c.materials = {bingham(rho, tau_c, 30.0, 100.0 / 3.0)};
  c.regions.push_back({rect(0, 0, 1.25, 0.4), 0, Vec::Zero()});
  c.numerics.dx = dx;
  c.numerics.t_end = 8.0;
  c.numerics.viscous_update = implicit ? ViscousUpdate::kImplicit : ViscousUpdate::kExplicit;
  Simulation sim(c);
  Last out;
  const RunSummary sum = sim.run(out);
  ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  std::printf(
      "Bingham slump (%s viscosity): %lld steps, %lld set by the viscous limit, %lld CG "
      "iterations (most %d in a step), %.2f s wall on %d threads\n",
      implicit ? "implicit" : "explicit", static_cast<long long>(sum.steps),
      static_cast<long long>(sum.viscous_limited_steps),
      static_cast<long long>(sum.viscous_iterations), sum.viscous_iterations_max, sum.wall_seconds,
      omp_get_max_threads());
  const Snapshot& s = out.last;
  // Surface by column: top particle + dx/2; run-out: the last column + dx/2.
  std::map<long, double> top;
  double vmax = 0.0;
  for (std::size_t i = 0; i < s.count; ++i) {
    if (s.kind[i] != 0) continue;
    const long col = std::lround(s.position[2 * i] / dx - 0.5);
    const double z = s.position[2 * i + 1] + 0.5 * dx;
    top[col] = std::max(top.count(col) ? top[col] : 0.0, z);
    vmax = std::max(vmax, std::hypot(s.velocity[2 * i], s.velocity[2 * i + 1]));
  }
  const double run_out = (top.rbegin()->first + 1) * dx;
  double se = 0.0;
  int n = 0;
  for (auto& [col, z] : top) {
    const double x = (col + 0.5) * dx;
    const double ref = x < xf ? a * std::sqrt(xf - x) : 0.0;
    se += (z - ref) * (z - ref);
    ++n;
    if (col % 20 == 0) std::printf("  x %.2f  h %.3f  analytic %.3f\n", x, z, ref);
  }
  const double rms = std::sqrt(se / n), hmax = a * std::sqrt(xf);
  std::printf(
      "Bingham slump: run-out %.3f m (analytic %.3f), surface RMS error %.4f m "
      "(%.1f %% of h(0) = %.3f m), max speed at the end %.4f m/s, %lld steps\n",
      run_out, xf, rms, 100.0 * rms / hmax, hmax, vmax, static_cast<long long>(sum.steps));
  EXPECT_NEAR(run_out, xf, 0.1 * xf);  // the 10 %
  EXPECT_LT(rms, 0.1 * hmax);          // the 10 % of the maximum height
  EXPECT_LT(vmax, 0.05);               // at rest: the deposit has stopped
}

TEST(BinghamSlump, DepositMatchesTheYieldProfile) { binghamSlump(false); }
TEST(BinghamSlump, DepositMatchesTheYieldProfileImplicitViscosity) { binghamSlump(true); }

// Water over a dense layer at rest in an image-wall tank: the interface must
// stay flat within dx/2 and spurious velocities below 1 % of sqrt(g H).
void twoLayersAtRest(double heavy_density) {
  const double dx = 0.02, width = 1.0, layer = 0.3, water = 0.5, H = layer + water;
  Case c;
  c.name = "two-layers";
  c.domain.lo = Vec(0.0, 0.0);
  c.domain.hi = Vec(width, 1.2);
  c.domain.walls = {WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kOpen};
  Material heavy;
  heavy.name = "heavy";
  heavy.rho0 = heavy_density;
  heavy.viscosity = 0.01;
  c.materials = {Material{}, heavy};
  c.regions.push_back({rect(0, 0, width, layer), 1, Vec::Zero()});
  c.regions.push_back({rect(0, layer, width, H), 0, Vec::Zero()});
  c.numerics.dx = dx;
  c.numerics.t_end = 2.0;
  c.output.snapshot_interval = 0.25;
  struct Watch : Observer {
    double dx, layer, worst_interface = 0.0, worst_speed = 0.0;
    void onSnapshot(const Snapshot& s) override {
      std::map<long, double> top;
      for (std::size_t i = 0; i < s.count; ++i) {
        if (s.kind[i] != 0) continue;
        worst_speed = std::max(worst_speed, std::hypot(s.velocity[2 * i], s.velocity[2 * i + 1]));
        if (s.material[i] != 1) continue;
        const long col = std::lround(s.position[2 * i] / dx - 0.5);
        const double z = s.position[2 * i + 1] + 0.5 * dx;
        top[col] = std::max(top.count(col) ? top[col] : 0.0, z);
      }
      for (auto& [col, z] : top) worst_interface = std::max(worst_interface, std::abs(z - layer));
    }
  } watch;
  watch.dx = dx;
  watch.layer = layer;
  Simulation sim(c);
  const RunSummary sum = sim.run(watch);
  ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  const double ref = std::sqrt(9.81 * H);
  std::printf(
      "two layers, %.0f kg/m3 under water: interface within %.4f m (dx/2 = %.3f), "
      "max speed %.5f m/s (%.3f %% of sqrt(gH))\n",
      heavy_density, watch.worst_interface, 0.5 * dx, watch.worst_speed,
      100.0 * watch.worst_speed / ref);
  EXPECT_LE(watch.worst_interface, 0.5 * dx);
  EXPECT_LT(watch.worst_speed, 0.01 * ref);
  EXPECT_EQ(sum.removed, 0);
}

TEST(TwoLayersAtRest, WaterOver1800StaysFlat) { twoLayersAtRest(1800.0); }
TEST(TwoLayersAtRest, WaterOver2500StaysFlat) { twoLayersAtRest(2500.0); }
// Beyond the ratio of 2.5 (since 2026-12-25, fourteenth session): a
// slide of iron ore or dense debris. No density ratio is refused; at rest 4
// (and 8, tried) hold the same bounds.
TEST(TwoLayersAtRest, WaterOver4000StaysFlat) { twoLayersAtRest(4000.0); }

// Two-fluid dam break: a column of dense fluid collapses into water in a
// closed tank. Each material's mass is conserved exactly (particles keep
// their material and mass; none may leave), and the dense fluid ends on the
// bottom (its centre of mass falls).
TEST(TwoFluidDamBreak, ConservesEachMaterialsMassExactly) {
  const double dx = 0.01;
  Case c;
  c.name = "two-fluid-dambreak";
  c.domain.lo = Vec(0.0, 0.0);
  c.domain.hi = Vec(1.0, 0.6);
  c.domain.walls = {WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kFreeSlip,
                    WallKind::kFreeSlip};
  Material heavy;
  heavy.name = "heavy";
  heavy.rho0 = 1800.0;
  heavy.viscosity = 0.01;
  c.materials = {Material{}, heavy};
  c.regions.push_back({rect(0, 0, 0.2, 0.4), 1, Vec::Zero()});
  c.regions.push_back({rect(0.2, 0, 1.0, 0.2), 0, Vec::Zero()});
  c.numerics.dx = dx;
  c.numerics.t_end = 1.0;
  Simulation sim(c);
  // Masses summed in ascending order: the particles are re-sorted by cell
  // every step, and the sum must not depend on their storage order.
  auto totals = [&](const ParticleSet& ps, std::vector<double>& mass, std::vector<long>& count,
                    double& zc) {
    std::vector<std::vector<double>> by(2);
    double mz = 0.0, m1 = 0.0;
    for (std::size_t i = 0; i < ps.size(); ++i) {
      if (ps.kind[i] != 0) continue;
      by[ps.material[i]].push_back(ps.m[i]);
      if (ps.material[i] == 1) {
        mz += ps.m[i] * ps.r[kVertical][i];
        m1 += ps.m[i];
      }
    }
    mass.assign(2, 0.0);
    count.assign(2, 0);
    for (int k = 0; k < 2; ++k) {
      std::sort(by[k].begin(), by[k].end());
      for (double m : by[k]) mass[k] += m;
      count[k] = static_cast<long>(by[k].size());
    }
    zc = mz / m1;
  };
  std::vector<double> m0, m1;
  std::vector<long> n0, n1;
  double z0, z1;
  totals(sim.particles(), m0, n0, z0);
  Last out;
  const RunSummary sum = sim.run(out);
  ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  totals(sim.particles(), m1, n1, z1);
  EXPECT_EQ(sum.removed, 0);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(n1[k], n0[k]) << "material " << k;
    // Exact: the same particles summed in the same order.
    EXPECT_EQ(m1[k], m0[k]) << "material " << k;
  }
  std::printf("two-fluid dam break: dense fluid's centre of mass %.4f -> %.4f m\n", z0, z1);
  EXPECT_LT(z1, 0.75 * z0);  // the column has collapsed (0.2 m -> about 0.1 m)
}

// Water at rest in a valley bounded by terrain wall particles only (the
// Pontesei cross-section without the slide, scaled down 100 times): the
// water must stay at rest and inside the ground.
TEST(TerrainValleyAtRest, StaysAtRestInsideTheGround) {
  Case c = testing::loadCase("cases/pontesei.json");
  // Water only: drop the slide.
  std::vector<FluidRegion> water;
  for (const FluidRegion& r : c.regions)
    if (r.material == 0) water.push_back(r);
  c.regions = water;
  c.numerics.t_end = 20.0;
  c.output.snapshot_interval = 5.0;
  c.probes.crests.clear();
  Simulation sim(c);
  Last out;
  const RunSummary sum = sim.run(out);
  ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  const std::vector<Vec>& ground = c.terrain.front().points;
  double vmax = 0.0, deepest = 0.0;
  for (std::size_t i = 0; i < out.last.count; ++i) {
    if (out.last.kind[i] != 0) continue;
    const Vec p(out.last.position[2 * i], out.last.position[2 * i + 1]);
    vmax = std::max(vmax, std::hypot(out.last.velocity[2 * i], out.last.velocity[2 * i + 1]));
    deepest = std::min(deepest, sideOfLine(p, ground).signed_distance);
  }
  double runup_max = 0.0;
  for (const ProbeSample& s : out.samples) runup_max = std::max(runup_max, std::abs(s.runup[0]));
  const double ref = std::sqrt(9.81 * 57.0), dx = c.numerics.dx;
  std::printf(
      "valley at rest, 20 s: max speed %.3f m/s (%.2f %% of sqrt(gH)), deepest particle "
      "%.3f m behind the ground line, |run-up| <= %.3f m\n",
      vmax, 100 * vmax / ref, -deepest, runup_max);
  EXPECT_EQ(sum.removed, 0);
  // 2 % of sqrt(gH): the noise of a resting WCSPH lattice against a staircase
  // wall; the wall particles along the line used before reached 25 %.
  EXPECT_LT(vmax, 0.02 * ref);
  // No particle behind the wall surface (dx/2 behind the line is the middle
  // of the first wall row).
  EXPECT_GT(deepest, -0.5 * dx);
  EXPECT_EQ(sum.ground_returns, 0);  // the walls hold it by themselves (TerrainGuard)
  EXPECT_LT(runup_max, 0.25 * dx);
}

}  // namespace
}  // namespace slidewave
