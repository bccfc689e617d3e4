#include "build/case_builder.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <stdexcept>
#include <unordered_set>

#include "build/geometry.hpp"
#include "kernels/kernels.hpp"

namespace slidewave {
namespace {

// Lattice points of the box, cell-centred: lo + (k + 1/2) dx.
struct Lattice {
  Vec lo;
  double dx;
  Vec point(long i, long k) const {
    Vec p;
    p[0] = lo[0] + (static_cast<double>(i) + 0.5) * dx;
    p[kVertical] = lo[kVertical] + (static_cast<double>(k) + 0.5) * dx;
    return p;
  }
};

// Behind a terrain line (on its ground side, at any depth, by the nearest
// point of the line): lattice points there are wall particles within
// `layers` spacings of the line (addWallParticles) and ground beyond; fluid
// fills the others. A fluid body drawn across a terrain line (a rectangle of
// water over a sloping beach) is so clipped to the open side; before, only
// the wall band was cleared and the body's part deeper in the ground stayed
// as water under the wall particles.
// The terrain lines of c, indexed (behindTerrain asks sideAnywhere, which
// searches the line's boxes at any distance; the cells' reach, (layers + 1)
// dx, serves NearLine::side only).
std::vector<NearLine> nearTerrain(const Case& c) {
  std::vector<NearLine> out;
  for (const TerrainLine& line : c.terrain)
    out.emplace_back(line.points, (line.layers + 1) * c.numerics.dx);
  return out;
}

bool behindTerrain(const Case& c, const std::vector<NearLine>& near, const Vec& p) {
  for (std::size_t k = 0; k < c.terrain.size(); ++k) {
    const LineSide side = near[k].sideAnywhere(p);
    // Behind a dam's face by more than the dam's thickness is beyond it.
    if (side.within && side.signed_distance <= 0.0 && -side.signed_distance < c.terrain[k].solid)
      return true;
  }
  return false;
}

// Controlled slip (WallTable::share): a wall particle of the first layer
// (less than dx behind its line) stands for dx of wall surface; it passes
// the stress on that length to the fluid around it in proportion to
// V_i (-F_ij), normalised by the sum Z_j of dx^2 (-F) over the lattice points
// fluid fills around it at rest, so that a fully covered wall passes all of
// tau dx and a wall particle at the edge of the fluid only the covered part.
template <class Kernel>
void computeWallShares(const Kernel& kernel, const Case& c, const ParticleSet& ps,
                       WallTable& walls) {
  const double dx = c.numerics.dx;
  const double support = kernel.support();
  const long reach = static_cast<long>(std::ceil(support / dx));
  const std::vector<NearLine> near = nearTerrain(c);
  for (std::size_t g = 0; g < ps.size(); ++g) {
    if (ps.kind[g] != static_cast<std::uint8_t>(Kind::kWall)) continue;
    const std::size_t t = static_cast<std::size_t>(ps.aux[g]);
    if (walls.share[t] == 0.0) continue;  // not the first layer
    const Vec w(ps.r[0][g], ps.r[kVertical][g]);
    double z = 0.0;
    for (long dk = -reach; dk <= reach; ++dk) {
      for (long di = -reach; di <= reach; ++di) {
        const Vec off(static_cast<double>(di) * dx, static_cast<double>(dk) * dx);
        const double r = off.norm();
        if (r >= support || r == 0.0) continue;
        const Vec p = w + off;
        bool in_box = true;
        for (int d = 0; d < kDim; ++d)
          in_box = in_box && p[d] > c.domain.lo[d] && p[d] < c.domain.hi[d];
        if (!in_box || behindTerrain(c, near, p)) continue;
        z -= dx * dx * kernel.F(r);
      }
    }
    walls.share[t] = z > 0.0 ? dx / z : 0.0;
  }
}

// Wall particles on the fluid's lattice: every lattice point behind a
// terrain line (on its right, seen along the line) and within `layers`
// spacings of it. Fluid and wall particles then form one regular lattice
// with no gap and no overlap, the wall surface being the staircase between
// them: particle sums such as sum_j V_j grad W_ij vanish at rest as in the
// bulk. Wall particles placed along a sloping line instead meet the fluid
// lattice with gaps of up to a spacing, and the pressure term's error there
// (p_i sum_j V_j grad W_ij, large at depth) drove a circulation of 1 m/s in a
// resting reservoir (docs/physics.md). Each wall particle keeps the normal of
// the nearest point of its line for the free-slip mirror.
void addWallParticles(const Case& c, const Eos& eos0, ParticleSet& ps, WallTable& walls,
                      std::uint64_t& next_id) {
  const double dx = c.numerics.dx;
  const Lattice lat{c.domain.lo, dx};
  std::unordered_set<long long> taken;
  const long stride = 1L << 31;
  walls.volume = dx * dx;
  for (const TerrainLine& line : c.terrain) {
    const bool no_slip = line.slip == WallKind::kNoSlip;
    const double reach = line.layers * dx;
    const NearLine near(line.points, reach);
    Vec lo = line.points.front(), hi = lo;
    for (const Vec& p : line.points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const long i0 = static_cast<long>(std::floor((lo[0] - reach - c.domain.lo[0]) / dx)) - 1;
    const long i1 = static_cast<long>(std::ceil((hi[0] + reach - c.domain.lo[0]) / dx)) + 1;
    const long k0 = static_cast<long>(std::floor((lo[1] - reach - c.domain.lo[1]) / dx)) - 1;
    const long k1 = static_cast<long>(std::ceil((hi[1] + reach - c.domain.lo[1]) / dx)) + 1;
    for (long k = k0; k <= k1; ++k) {
      for (long i = i0; i <= i1; ++i) {
        const Vec p = lat.point(i, k);
        const LineSide side = near.side(p);
        if (!side.within || side.signed_distance > 0.0 || -side.signed_distance >= reach) continue;
        if (!taken.insert(k * stride + i).second) continue;
        const std::size_t g = ps.size();
        ps.resize(g + 1);
        for (int d = 0; d < kDim; ++d) {
          ps.r[d][g] = p[d];
          ps.v[d][g] = 0.0;
          ps.a[d][g] = 0.0;
        }
        ps.rho[g] = eos0.rho0;
        ps.p[g] = 0.0;
        ps.drho[g] = 0.0;
        ps.m[g] = eos0.rho0 * dx * dx;
        ps.mu[g] = 0.0;
        ps.kind[g] = static_cast<std::uint8_t>(Kind::kWall);
        ps.material[g] = 0;
        ps.aux[g] = static_cast<std::int32_t>(walls.size());
        ps.id[g] = next_id++;
        walls.normal.push_back(side.normal);
        walls.no_slip.push_back(no_slip);
        walls.share.push_back(-side.signed_distance < dx ? 1.0 : 0.0);  // see computeWallShares
      }
    }
  }
}

}  // namespace

void forLatticePointsIn(const Case& c, const std::vector<Vec>& polygon,
                        const std::function<void(long, long)>& fn) {
  const double dx = c.numerics.dx;
  const Lattice lat{c.domain.lo, dx};
  const long nx = static_cast<long>(std::floor((c.domain.hi[0] - c.domain.lo[0]) / dx + 1e-9));
  const long nz =
      static_cast<long>(std::floor((c.domain.hi[kVertical] - c.domain.lo[kVertical]) / dx + 1e-9));
  Vec lo = polygon.front(), hi = lo;
  for (const Vec& p : polygon) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const long i0 = std::max(0L, static_cast<long>(std::floor((lo[0] - c.domain.lo[0]) / dx)));
  const long i1 = std::min(nx - 1, static_cast<long>(std::ceil((hi[0] - c.domain.lo[0]) / dx)));
  const long k0 =
      std::max(0L, static_cast<long>(std::floor((lo[kVertical] - c.domain.lo[kVertical]) / dx)));
  const long k1 =
      std::min(nz - 1, static_cast<long>(std::ceil((hi[kVertical] - c.domain.lo[kVertical]) / dx)));
  const std::vector<NearLine> near = nearTerrain(c);
  PolygonRows rows(polygon);
  for (long k = k0; k <= k1; ++k) {
    rows.row(lat.point(i0, k)[kVertical]);
    for (long i = i0; i <= i1; ++i) {
      const Vec p = lat.point(i, k);
      if (!rows.inside(p[0])) continue;  // pointInPolygon(p, polygon), row by row
      if (!behindTerrain(c, near, p)) fn(i, k);
    }
  }
}

double chooseSoundSpeed(const Case& c) {
  if (c.numerics.sound_speed > 0.0) return c.numerics.sound_speed;
  double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin, v0 = 0.0;
  for (const FluidRegion& r : c.regions) {
    for (const Vec& p : r.polygon) {
      zmin = std::min(zmin, p[kVertical]);
      zmax = std::max(zmax, p[kVertical]);
    }
    v0 = std::max(v0, r.velocity.norm());
  }
  const double g = (c.numerics.gravity + c.numerics.body_force).norm();
  // The highest fluid over [xl, xr] (-inf where there is none): the top of
  // the fluid regions' edges clipped to that range.
  auto fluidTopOver = [&](double xl, double xr) {
    double top = -std::numeric_limits<double>::infinity();
    for (const FluidRegion& r : c.regions) {
      const std::size_t n = r.polygon.size();
      for (std::size_t k = 0; k < n; ++k) {
        const Vec& a = r.polygon[k];
        const Vec& b = r.polygon[(k + 1) % n];
        const double lo = std::max(xl, std::min(a[0], b[0])),
                     hi = std::min(xr, std::max(a[0], b[0]));
        if (lo > hi) continue;
        auto zAt = [&](double x) {
          return a[0] == b[0]
                     ? std::max(a[kVertical], b[kVertical])
                     : a[kVertical] + (x - a[0]) / (b[0] - a[0]) * (b[kVertical] - a[kVertical]);
        };
        top = std::max({top, zAt(lo), zAt(hi)});
      }
    }
    return top;
  };
  for (const RigidBody& b : c.bodies) {
    // A body above the fluid gains speed falling onto it: the speed it has
    // when its lowest point reaches the fluid under it (the highest fluid
    // over its width; where there is none, the highest anywhere: it meets a
    // fluid at its top, sliding down a bank into a lake), in free fall. A rock with its base 63 m
    // above a lake, thrown at 18 m/s, meets it at 39.5 m/s; until 2026-12-24 its initial speed
    // alone counted, and that run had c = 236 m/s, Mach 0.17.
    double lowest = std::numeric_limits<double>::infinity(), xl = lowest, xr = -lowest;
    for (const BodyShape& sh : b.shapes) {
      for (const Vec& p : shapeOutline(sh, 16)) {
        lowest = std::min(lowest, p[kVertical]);
        xl = std::min(xl, p[0]);
        xr = std::max(xr, p[0]);
      }
    }
    double under = xl <= xr ? fluidTopOver(xl, xr) : -std::numeric_limits<double>::infinity();
    if (!std::isfinite(under)) under = zmax;
    const double fall = std::isfinite(under) && std::isfinite(lowest) ? lowest - under : 0.0;
    v0 = std::max(v0, std::sqrt(b.velocity.squaredNorm() + 2.0 * g * std::max(fall, 0.0)));
  }
  const double height = zmax > zmin ? zmax - zmin : c.numerics.dx;
  const double vref = std::max(std::sqrt(g * height), v0);
  return c.numerics.sound_speed_factor * std::max(vref, 1e-12);
}

StepBound stepBound(const Case& c) {
  StepBound b;
  const Numerics& nu = c.numerics;
  const double h = nu.h_over_dx * nu.dx;
  b.sound_speed = chooseSoundSpeed(c);
  b.dt_courant = nu.alpha * h / b.sound_speed;
  // The implicit viscous update lifts the viscous limit (Simulation::nextDt).
  if (nu.implicitLaminar() && nu.viscous_update == ViscousUpdate::kImplicit) return b;
  for (const FluidRegion& r : c.regions) {
    const Material& m = c.materials[static_cast<std::size_t>(r.material)];
    double mu = 0.0;
    if (m.rheology.kind == RheologyKind::kNewtonian)
      mu = m.viscosity;
    else if (m.rheology.flow_index == 1.0)
      mu = std::min(m.rheology.consistency, m.rheology.cap());
    if (!(mu > 0.0)) continue;
    const double dt = nu.alpha * h * h / (2.0 * mu / m.rho0);  // as Simulation::nextDt
    if (dt < b.dt_viscous) {
      b.dt_viscous = dt;
      b.viscous_material = r.material;
    }
  }
  // kAuto: at rest it takes the implicit update if the viscous limit would
  // hold dt below the Courant limit by kAutoImplicitOn.
  b.implicit_at_rest =
      nu.implicitLaminar() && b.dt_viscous * Numerics::kAutoImplicitOn < b.dt_courant;
  return b;
}

BuiltCase buildCase(const Case& c) {
  if (c.materials.empty()) throw std::invalid_argument("buildCase: no material");
  BuiltCase out;
  const double dx = c.numerics.dx;
  out.h = c.numerics.h_over_dx * dx;
  out.sound_speed = chooseSoundSpeed(c);
  for (const Material& m : c.materials) {
    Eos e;
    e.kind = m.eos;
    e.rho0 = m.rho0;
    e.c2 = out.sound_speed * out.sound_speed;
    e.gamma = m.tait_gamma;
    e.p_min = m.pressureFloor();
    out.eos.push_back(e);
  }

  ParticleSet& ps = out.particles;
  const Lattice lat{c.domain.lo, dx};
  const long nx = static_cast<long>(std::floor((c.domain.hi[0] - c.domain.lo[0]) / dx + 1e-9));

  // Fill: later regions do not overwrite earlier ones.
  std::unordered_set<long long> taken;
  struct Seed {
    long i, k;
    int material;
    Vec v;
    const FluidRegion* region;
  };
  std::vector<Seed> seeds;
  // The bodies first: the fluid leaves out the lattice points they cover
  // (RigidBodies::initialFootprint), so that a body filled on the lattice
  // (strategy 2) and the fluid tile it with no gap and no overlap, and the
  // hole left for a boundary body (strategy 1) has the body's area.
  // Lattice points inside a body are "phantom" seeds: no particle, but they
  // count in the hydrostatic column below, so that the fluid under a
  // submerged or floating body starts with the pressure of the surrounding
  // fluid's free surface.
  ParticleSet body_particles;
  std::uint64_t body_ids = 0;  // renumbered after the fluid and the walls
  out.bodies.build(c, out.h, body_particles, body_ids);
  std::unordered_set<long long> covered;
  for (long long key : out.bodies.initialFootprint(nx + 1)) covered.insert(key);
  std::vector<char> phantom;
  const Vec accel = c.numerics.gravity + c.numerics.body_force;
  const double g = -accel[kVertical];
  // A solitary wave lies in the frame of gravity: its x along (up_z, -up_x),
  // its elevations along up. With gravity along -z that is the lattice's
  // frame (and the code path of before); a tilted gravity lays a sloping bank
  // along the lattice (tests/solver/solitary_wave_test.cpp).
  const Vec up = upOf(c.numerics.gravity), along(up[kVertical], -up[0]);
  const bool tilted = up != Vec::Unit(kVertical);
  const double g_frame = -accel.dot(up);
  auto inGravityFrame = [&](const Vec& p) { return Vec(p.dot(along), p.dot(up)); };
  auto waveVelocity = [&](const SolitaryWave& w, const Vec& p) -> Vec {
    if (!tilted) return w.velocity(p, g);
    const Vec v = w.velocity(inGravityFrame(p), g_frame);
    return v[0] * along + v[kVertical] * up;
  };
  for (const FluidRegion& reg : c.regions) {
    if (reg.material < 0 || reg.material >= static_cast<int>(c.materials.size()))
      throw std::invalid_argument("buildCase: region material out of range");
    forLatticePointsIn(c, reg.polygon, [&](long i, long k) {
      if (taken.insert(k * (nx + 1) + i).second) {
        const Vec v =
            reg.wave.height > 0.0 ? waveVelocity(reg.wave, lat.point(i, k)) : reg.velocity;
        seeds.push_back({i, k, reg.material, v, &reg});
        phantom.push_back(covered.count(k * (nx + 1) + i) > 0);
      }
    });
  }

  // Hydrostatic start: integrate rho0 g down each lattice column from the
  // top particle (whose cell top is the free surface) so that layered
  // materials get the right pressure at every depth.
  std::map<long, std::vector<std::size_t>> columns;
  for (std::size_t s = 0; s < seeds.size(); ++s) columns[seeds[s].i].push_back(s);
  std::vector<double> pressure(seeds.size(), 0.0);
  for (auto& [i, list] : columns) {
    std::sort(list.begin(), list.end(),
              [&](std::size_t a, std::size_t b) { return seeds[a].k > seeds[b].k; });
    double p = 0.0;
    long k_prev = 0;
    double rho_prev = 0.0;
    for (std::size_t n = 0; n < list.size(); ++n) {
      const Seed& s = seeds[list[n]];
      const double rho0 = c.materials[s.material].rho0;
      if (n == 0 || k_prev - s.k > 1) {
        p = rho0 * g * 0.5 * dx;  // top of a column (or below a gap): half a cell of fluid
      } else {
        p += 0.5 * (rho_prev + rho0) * g * dx;
      }
      pressure[list[n]] = std::max(p, 0.0);
      k_prev = s.k;
      rho_prev = rho0;
    }
  }
  // Under a tilted gravity the lattice's columns are not along it: a wave's
  // water starts hydrostatic below its surface, in the frame of gravity.
  if (tilted) {
    for (std::size_t s = 0; s < seeds.size(); ++s) {
      const SolitaryWave& w = seeds[s].region->wave;
      if (!(w.height > 0.0)) continue;
      const Vec q = inGravityFrame(lat.point(seeds[s].i, seeds[s].k));
      const double depth = w.bed + w.depth + w.eta(q[0]) - q[kVertical];
      pressure[s] = std::max(c.materials[seeds[s].material].rho0 * g_frame * depth, 0.0);
    }
  }

  std::uint64_t next_id = 0;
  ps.resize(0);
  out.region_ids.assign(c.regions.size(), {0, 0});
  for (std::size_t s = 0; s < seeds.size(); ++s) {
    if (phantom[s]) continue;
    const Seed& sd = seeds[s];
    // The seeds come region by region: each region's ids are one run.
    std::array<std::uint64_t, 2>& run =
        out.region_ids[static_cast<std::size_t>(sd.region - c.regions.data())];
    if (run[0] == run[1]) run = {next_id, next_id};
    run[1] = next_id + 1;
    const std::size_t k = ps.size();
    ps.resize(k + 1);
    const Vec p = lat.point(sd.i, sd.k);
    const Eos& e = out.eos[sd.material];
    for (int d = 0; d < kDim; ++d) {
      ps.r[d][k] = p[d];
      ps.v[d][k] = sd.v[d];
      ps.a[d][k] = 0.0;
    }
    ps.p[k] = pressure[s];
    ps.rho[k] = e.density(pressure[s]);
    ps.drho[k] = 0.0;
    ps.m[k] = ps.rho[k] * dx * dx;  // the lattice cell's volume at its initial density
    const Material& mat = c.materials[sd.material];
    // A non-Newtonian material starts at rest: at its viscosity cap.
    ps.mu[k] = mat.rheology.kind == RheologyKind::kNewtonian ? mat.viscosity : mat.rheology.cap();
    ps.kind[k] = static_cast<std::uint8_t>(Kind::kFluid);
    ps.material[k] = static_cast<std::uint8_t>(sd.material);
    ps.aux[k] = -1;
    ps.id[k] = next_id++;
  }
  out.fluid_count = ps.size();
  addWallParticles(c, out.eos[0], ps, out.walls, next_id);
  // The shares only matter to controlled slip; their lattice scan is skipped
  // otherwise (walls.share then only marks the first layer).
  const bool controlled =
      std::any_of(c.materials.begin(), c.materials.end(),
                  [](const Material& m) { return m.terrain == TerrainContact::kControlledSlip; });
  if (controlled) {
    withKernel(c.numerics.kernel, out.h, [&](const auto& kernel) {
      computeWallShares(kernel, c, ps, out.walls);
      return 0;
    });
  }
  // Body particles last.
  for (std::size_t b = 0; b < body_particles.size(); ++b) {
    const std::size_t k = ps.size();
    ps.resize(k + 1);
    for (int d = 0; d < kDim; ++d) {
      ps.r[d][k] = body_particles.r[d][b];
      ps.v[d][k] = body_particles.v[d][b];
      ps.a[d][k] = body_particles.a[d][b];
    }
    ps.rho[k] = body_particles.rho[b];
    ps.drho[k] = 0.0;
    ps.p[k] = 0.0;
    ps.m[k] = body_particles.m[b];
    ps.mu[k] = 0.0;
    ps.offset[k] = 0.0;
    ps.flips[k] = body_particles.flips[b];
    ps.kind[k] = body_particles.kind[b];
    ps.material[k] = body_particles.material[b];
    ps.aux[k] = body_particles.aux[b];
    ps.id[k] = next_id++;
  }
  return out;
}

}  // namespace slidewave
