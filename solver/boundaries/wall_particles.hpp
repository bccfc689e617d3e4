#pragma once
// Fixed boundary particles along terrain polylines, after Adami, Hu & Adams
// (2012, JCP 231:7057): several layers behind the wall line whose pressure is
// extrapolated from the fluid around them,
//   p_w = sum_f (p_f + rho_f (g - a_w).(r_w - r_f)) W_wf / sum_f W_wf,
// density from the inverse of the fluid's equation of state, and two
// velocities so that the pair (fluid, wall) sees the wall condition: in `v`
// the smoothed fluid velocity mirrored through the wall (free slip), in `a`
// the smoothed velocity reversed about the wall's (zero) velocity (no slip).
// The continuity pass uses neither but the boundary's own velocity, zero for
// terrain and the rigid motion for a body (BoundaryVelocity below). The
// viscous term picks one per
// pair from the fluid particle's material and the line's condition, which is
// kept in the wall particle's `flips` byte (1 = no slip); see
// physics/rates.hpp.
#include <cstdint>
#include <vector>

#include "core/dimension.hpp"
#include "core/particles.hpp"
#include "neighbours/cell_grid.hpp"
#include "physics/eos.hpp"

namespace slidewave {

struct WallTable {
  std::vector<Vec> normal;            // unit, pointing into the fluid
  std::vector<std::uint8_t> no_slip;  // 1 = no slip, 0 = free slip
  // Controlled slip: L_j / Z_j, the wall length dx a first-layer particle
  // stands for over its kernel sum at rest (build/case_builder.cpp,
  // computeWallShares, with controlled slip only; else 1 marks the first
  // layer); 0 for the deeper layers.
  std::vector<double> share;
  // Volume of one wall particle (dx^2, its lattice cell). The mass follows
  // the density so that the volume m/rho stays dx^2 whatever material is
  // next to the wall: with a fixed water mass, a slide of 2000 kg/m3 saw
  // walls of half their volume and sank through them (measured).
  double volume = 0.0;
  std::size_t size() const { return normal.size(); }
};

// Moving boundary particles (rigid bodies) use the same update with the
// wall's own velocity v_w and acceleration a_w (Adami et al. 2012, eq. 27):
//   p_w = sum_f (p_f + rho_f (g - a_w).(r_w - r_f)) W_wf / sum_f W_wf,
// the free-slip velocity mirrors the fluid's velocity relative to v_w, the
// no-slip one is 2 v_w - v_f. `bodies` (a BodyParticleMotion,
// bodies/rigid_bodies.hpp) may be null when there are none.
//
// A step updates the boundary particles twice at the same positions: for the
// density pass, and again with the fluid pressures of the new density for
// the acceleration pass. The first update (kSearch) keeps each boundary
// particle's fluid neighbours and kernel values in `list`; the second
// (kReuse) sums over them instead of searching the 3 x 3 cells again (no
// distance tests, square roots or kernel evaluations). The sums run over
// the same neighbours in the same order: the results are those of a search.

// The fluid neighbours of each boundary particle, by the ordinal of the
// boundary slot among the boundary slots.
struct BoundaryNeighbours {
  int stride = 0;                     // entries per boundary slot
  std::vector<std::int32_t> ordinal;  // per slot: its row in the tables, -1 not a boundary
  std::vector<std::int32_t> count;    // per row; -1: more than stride (searched again)
  std::vector<std::int32_t> index;    // row * stride + k
  std::vector<double> w;              // W of the same pair
};

enum class BoundaryUpdate { kSearch, kReuse };

// What velocities an update gives the boundary particles. kForces: the two
// of the viscous term above (v mirrored, a reversed). kContinuity: the
// boundary's own velocity in both, v_w (zero for terrain, the rigid motion at
// the particle for a body), for the continuity pass of eq. (8): the pair
// (fluid, boundary) then compresses wherever fluid runs into the boundary's
// particles, whatever its slope to the lattice (docs/physics.md, "Walls").
enum class BoundaryVelocity { kForces, kContinuity };

template <class Kernel, class BodyMotion>
void updateBoundaryParticles(const Kernel& kernel, ParticleSet& ps, const CellGrid& grid,
                             const WallTable& walls, const BodyMotion* bodies,
                             const std::vector<Eos>& eos, const Vec& accel,
                             BoundaryNeighbours& list, BoundaryUpdate mode,
                             BoundaryVelocity velocity = BoundaryVelocity::kForces) {
  const bool own_velocity = velocity == BoundaryVelocity::kContinuity;
  const double s2 = kernel.support() * kernel.support();
  const std::size_t n = ps.size();
  const double* x = ps.r[0].data();
  const double* z = ps.r[kVertical].data();
  const std::uint8_t wall_kind = static_cast<std::uint8_t>(Kind::kWall);
  const std::uint8_t body_kind = static_cast<std::uint8_t>(Kind::kBody);
  const bool reuse = mode == BoundaryUpdate::kReuse && list.ordinal.size() == n;
  if (!reuse) {
    // Rows for the boundary slots of this sort (a few microseconds at 10^4 slots).
    list.ordinal.resize(n);
    std::int32_t rows = 0;
    for (std::size_t i = 0; i < n; ++i)
      list.ordinal[i] = ps.kind[i] == wall_kind || ps.kind[i] == body_kind ? rows++ : -1;
    list.count.resize(rows);
    list.index.resize(static_cast<std::size_t>(rows) * list.stride);
    list.w.resize(static_cast<std::size_t>(rows) * list.stride);
  }
  const int stride = list.stride;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t ki = ps.kind[i];
    // Wall and body particles; their images (kBoundaryImage) copy them.
    if (ki != wall_kind && ki != body_kind) continue;
    const std::size_t t = static_cast<std::size_t>(ps.aux[i]);
    Vec normal, vw = Vec::Zero(), aw = Vec::Zero();
    if (ki == wall_kind) {
      normal = walls.normal[t];
      ps.flips[i] = walls.no_slip[t];
    } else {
      normal = bodies->normal[t];
      vw = bodies->velocity[t];
      aw = bodies->accel[t];
      ps.flips[i] = bodies->no_slip[t];
    }
    const Vec ga = accel - aw;
    double sw = 0.0, sp = 0.0, srho0 = 0.0;
    Vec sv = Vec::Zero();
    auto add = [&](std::int32_t j, double dx, double dz, double w) {
      sw += w;
      sp += (ps.p[j] + ps.rho[j] * (ga[0] * dx + ga[kVertical] * dz)) * w;
      srho0 += eos[ps.material[j]].rho0 * w;
      for (int d = 0; d < kDim; ++d) sv[d] += ps.v[d][j] * w;
    };
    const std::size_t row = static_cast<std::size_t>(list.ordinal[i]);
    std::int32_t* nb = list.index.data() + row * stride;
    double* wb = list.w.data() + row * stride;
    if (reuse && list.count[row] >= 0) {
      for (std::int32_t k = 0; k < list.count[row]; ++k) {
        const std::int32_t j = nb[k];
        add(j, x[i] - x[j], z[i] - z[j], wb[k]);
      }
    } else {
      int found = 0;
      grid.forNeighbourRuns(grid.cellOfSlot(i), [&](std::int32_t b, std::int32_t e) {
        for (std::int32_t j = b; j < e; ++j) {
          if (isBoundaryKind(ps.kind[j])) continue;
          const double dx = x[i] - x[j], dz = z[i] - z[j];
          const double r2 = dx * dx + dz * dz;
          if (r2 >= s2) continue;
          const double w = kernel.W(std::sqrt(r2));
          if (found < stride) {
            nb[found] = j;
            wb[found] = w;
          }
          ++found;
          add(j, dx, dz, w);
        }
      });
      if (!reuse) list.count[row] = found <= stride ? found : -1;
    }
    const Eos& e0 = eos[ps.material[i]];
    if (sw <= 0.0) {
      ps.p[i] = 0.0;
      ps.rho[i] = e0.rho0;
      ps.m[i] = e0.rho0 * walls.volume;
      for (int d = 0; d < kDim; ++d) ps.v[d][i] = ps.a[d][i] = vw[d];
      continue;
    }
    const double p = sp / sw;
    Eos e = e0;
    e.rho0 = srho0 / sw;
    // Keep wall pressure non-negative so that walls never attract fluid
    // (Adami et al. 2012, section 2.3).
    ps.p[i] = p > 0.0 ? p : 0.0;
    ps.rho[i] = e.density(ps.p[i]);
    ps.m[i] = ps.rho[i] * walls.volume;
    if (own_velocity) {
      for (int d = 0; d < kDim; ++d) ps.v[d][i] = ps.a[d][i] = vw[d];
      continue;
    }
    const Vec rel = sv / sw - vw;  // smoothed fluid velocity relative to the wall
    const Vec vm = vw + rel - 2.0 * rel.dot(normal) * normal;
    for (int d = 0; d < kDim; ++d) {
      ps.v[d][i] = vm[d];
      ps.a[d][i] = vw[d] - rel[d];
    }
  }
}

}  // namespace slidewave
