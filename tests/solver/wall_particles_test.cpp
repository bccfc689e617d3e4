// The wall-particle update (boundaries/wall_particles.hpp): its second call at
// the same positions, which sums over the neighbours the first one found,
// gives what a search of its own gives, to the bit.
#include "boundaries/wall_particles.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "bodies/rigid_bodies.hpp"
#include "kernels/kernels.hpp"

namespace slidewave {
namespace {

// Three layers of wall particles under a jittered block of fluid.
struct WallScene {
  ParticleSet ps, scratch;
  WallTable walls;
  CellGrid grid;
  std::vector<Eos> eos{Eos{}};
  const double dx = 0.01, h = 0.015;
  WallScene() {
    Eos& e = eos[0];
    e.rho0 = 1000.0;
    e.c2 = 400.0;
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> jitter(-0.2 * dx, 0.2 * dx), u(-1.0, 1.0);
    for (int k = -3; k < 12; ++k)
      for (int i = 0; i < 40; ++i) {
        const std::size_t s = ps.size();
        ps.resize(s + 1);
        const bool wall = k < 0;
        ps.r[0][s] = (i + 0.5) * dx + (wall ? 0.0 : jitter(rng));
        ps.r[kVertical][s] = (k + 0.5) * dx + (wall ? 0.0 : jitter(rng));
        ps.kind[s] = static_cast<std::uint8_t>(wall ? Kind::kWall : Kind::kFluid);
        ps.material[s] = 0;
        ps.id[s] = s;
        ps.rho[s] = 1000.0 + 5.0 * u(rng);
        ps.p[s] = 2000.0 + 500.0 * u(rng);
        ps.m[s] = 1000.0 * dx * dx;
        for (int d = 0; d < kDim; ++d) ps.v[d][s] = u(rng);
        if (wall) {
          ps.aux[s] = static_cast<std::int32_t>(walls.size());
          walls.normal.push_back(Vec(0.0, 1.0));
          walls.no_slip.push_back(static_cast<std::uint8_t>(i % 2));
        }
      }
    walls.volume = dx * dx;
    grid.configure(Vec(0.0, -0.03), Vec(0.4, 0.12), 2.0 * h, 0.0);
    grid.sort(ps, scratch);
  }
  void update(ParticleSet& set, BoundaryNeighbours& list, BoundaryUpdate mode) const {
    updateBoundaryParticles(WendlandC2Kernel(h), set, grid, walls,
                            static_cast<const BodyParticleMotion*>(nullptr), eos, Vec(0.0, -9.81),
                            list, mode);
  }
};

void expectSameBoundaries(const ParticleSet& a, const ParticleSet& b) {
  int walls = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a.kind[i] != static_cast<std::uint8_t>(Kind::kWall)) continue;
    ++walls;
    ASSERT_EQ(a.p[i], b.p[i]) << "slot " << i;
    ASSERT_EQ(a.rho[i], b.rho[i]) << "slot " << i;
    ASSERT_EQ(a.m[i], b.m[i]) << "slot " << i;
    for (int d = 0; d < kDim; ++d) {
      ASSERT_EQ(a.v[d][i], b.v[d][i]) << "slot " << i;
      ASSERT_EQ(a.a[d][i], b.a[d][i]) << "slot " << i;
    }
  }
  EXPECT_EQ(walls, 120);
}

TEST(WallParticles, ASecondUpdateAtTheSamePositionsEqualsASearchToTheBit) {
  for (int stride : {51, 6}) {  // 6: most walls have more neighbours, and are searched again
    WallScene scene;
    BoundaryNeighbours list;
    list.stride = stride;
    scene.update(scene.ps, list, BoundaryUpdate::kSearch);
    // The density pass's new fluid pressures and densities.
    for (std::size_t i = 0; i < scene.ps.size(); ++i)
      if (scene.ps.kind[i] == static_cast<std::uint8_t>(Kind::kFluid)) {
        scene.ps.p[i] *= 1.01 + 1e-4 * static_cast<double>(i % 7);
        scene.ps.rho[i] += 0.3;
      }
    ParticleSet reused = scene.ps, searched = scene.ps;
    scene.update(reused, list, BoundaryUpdate::kReuse);
    BoundaryNeighbours fresh;
    fresh.stride = stride;
    scene.update(searched, fresh, BoundaryUpdate::kSearch);
    expectSameBoundaries(reused, searched);
    // And the update did change them (the test compares new values).
    int changed = 0;
    for (std::size_t i = 0; i < scene.ps.size(); ++i) changed += reused.p[i] != scene.ps.p[i];
    EXPECT_GE(changed, 80) << "stride " << stride;  // of 120: the deepest layer partly out of reach
  }
}

}  // namespace
}  // namespace slidewave
