#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace slidewave {
namespace {

// Start-up plane Poiseuille flow, Morris, Fox & Zhu (1997): series solution
// of shared/validation/README.md.
double poiseuille(double z, double t, double L, double nu, double F) {
  double v = F / (2.0 * nu) * z * (L - z);
  for (int n = 0; n < 200; ++n) {
    const double k = 2 * n + 1;
    v -= 4.0 * F * L * L / (nu * std::pow(M_PI, 3) * k * k * k) * std::sin(k * M_PI * z / L) *
         std::exp(-k * k * M_PI * M_PI * nu * t / (L * L));
  }
  return v;
}

struct Snapshots : Observer {
  std::vector<Snapshot> list;
  void onSnapshot(const Snapshot& s) override { list.push_back(s); }
};

void poiseuilleStartUp(bool implicit) {
  // Morris et al.'s parameters: L = 1 mm, nu = 1e-6 m2/s, F = 2e-4 m/s2.
  const double L = 1e-3, nu = 1e-6, F = 2e-4, rho = 1000.0;
  const int across = 30;
  const double dx = L / across;
  Case c;
  c.name = "poiseuille";
  c.domain.lo = Vec(0.0, 0.0);
  c.domain.hi = Vec(20 * dx, L);
  c.domain.walls = {WallKind::kPeriodic, WallKind::kPeriodic, WallKind::kNoSlip, WallKind::kNoSlip};
  c.regions.push_back({{Vec(0, 0), Vec(20 * dx, 0), Vec(20 * dx, L), Vec(0, L)}, 0, Vec::Zero()});
  c.materials[0].rho0 = rho;
  c.materials[0].viscosity = nu * rho;
  c.numerics.dx = dx;
  c.numerics.gravity = Vec::Zero();
  c.numerics.body_force = Vec(F, 0.0);
  // Mach 0.01 at the steady peak velocity 2.5e-5 m/s.
  c.numerics.sound_speed = 2.5e-3;
  c.numerics.t_end = 0.225;
  c.output.snapshot_interval = 0.0225;
  c.numerics.viscous_update = implicit ? ViscousUpdate::kImplicit : ViscousUpdate::kExplicit;
  Simulation sim(c);
  Snapshots snaps;
  const RunSummary sum = sim.run(snaps);
  ASSERT_EQ(sum.status, RunStatus::kCompleted) << sum.message;
  std::printf("Poiseuille (%s viscosity): %lld steps, %lld CG iterations (most %d in a step)\n",
              implicit ? "implicit" : "explicit", static_cast<long long>(sum.steps),
              static_cast<long long>(sum.viscous_iterations), sum.viscous_iterations_max);

  int compared = 0;
  for (const Snapshot& s : snaps.list) {
    const double t = s.time;
    // Snapshots come at the first step past each interval (dt = 2.5e-4 s
    // explicit, 4e-3 s implicit), compared at their own time.
    const bool wanted = std::abs(t - 0.0225) < 5e-3 || std::abs(t - 0.045) < 5e-3 ||
                        std::abs(t - 0.1125) < 5e-3 || std::abs(t - 0.225) < 5e-3;
    if (!wanted) continue;
    double num = 0.0, den = 0.0, vmax = 0.0;
    for (std::size_t i = 0; i < s.count; ++i) {
      const double z = s.position[2 * i + 1];
      const double ref = poiseuille(z, t, L, nu, F);
      const double d = s.velocity[2 * i] - ref;
      num += d * d;
      den += ref * ref;
      vmax = std::max(vmax, s.velocity[2 * i]);
      // The flow stays parallel: vertical velocity is noise only.
      EXPECT_LT(std::abs(s.velocity[2 * i + 1]), 0.01 * 2.5e-5);
    }
    const double l2 = std::sqrt(num / den);
    // 3 %: the tolerance. With 30 particles across, the SPH viscous
    // operator and the wall images give under 1 %; a wrong viscosity
    // factor of 2 gives ~40 %, a free-slip wall ~100 %.
    EXPECT_LT(l2, 0.03) << "t = " << t << " s, centreline " << vmax;
    std::printf("Poiseuille t = %.4f s: relative L2 error %.4f, max velocity %.4e m/s\n", t, l2,
                vmax);
    ++compared;
  }
  EXPECT_EQ(compared, 4);
}

TEST(PoiseuilleStartUp, ProfileMatchesTheSeriesSolution) { poiseuilleStartUp(false); }
TEST(PoiseuilleStartUp, ProfileMatchesTheSeriesSolutionImplicitViscosity) {
  poiseuilleStartUp(true);
}

}  // namespace
}  // namespace slidewave
