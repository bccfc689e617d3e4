#include "probes/probes.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "build/geometry.hpp"

namespace slidewave {

double surgeFront(const ParticleSet& ps, const CellGrid& grid, double support, double dx,
                  int min_neighbours, int material, bool negative,
                  std::array<std::uint64_t, 2> ids) {
  const double sign = negative ? -1.0 : 1.0;  // the front is the largest sign * x
  const double s2 = support * support;
  const std::size_t n = ps.size();
  double front = -std::numeric_limits<double>::infinity();
  constexpr auto kFluid = static_cast<std::uint8_t>(Kind::kFluid);
#pragma omp parallel for reduction(max : front) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (ps.kind[i] != kFluid) continue;
    if (material >= 0 && ps.material[i] != material) continue;
    if (ps.id[i] < ids[0] || ps.id[i] >= ids[1]) continue;
    const double xi = ps.r[0][i], zi = ps.r[kVertical][i];
    if (sign * xi + 0.5 * dx <= front) continue;
    int count = 0;
    grid.forNeighbourRuns(grid.cellOfSlot(i), [&](std::int32_t b, std::int32_t e) {
      for (std::int32_t j = b; j < e && count < min_neighbours; ++j) {
        if (static_cast<std::size_t>(j) == i || isBoundaryKind(ps.kind[j])) continue;
        const double ddx = xi - ps.r[0][j], ddz = zi - ps.r[kVertical][j];
        if (ddx * ddx + ddz * ddz < s2) ++count;
      }
    });
    if (count >= min_neighbours) front = std::max(front, sign * xi + 0.5 * dx);
  }
  return sign * front;
}

namespace {
int neighbourCount(const ParticleSet& ps, const CellGrid& grid, std::size_t i, double s2, int cap) {
  int count = 0;
  const double xi = ps.r[0][i], zi = ps.r[kVertical][i];
  grid.forNeighbourRuns(grid.cellOfSlot(i), [&](std::int32_t b, std::int32_t e) {
    for (std::int32_t j = b; j < e && count < cap; ++j) {
      // Fluid only: a particle's own wall image must not count.
      if (static_cast<std::size_t>(j) == i || ps.kind[j] != static_cast<std::uint8_t>(Kind::kFluid))
        continue;
      const double dx = xi - ps.r[0][j], dz = zi - ps.r[kVertical][j];
      if (dx * dx + dz * dz < s2) ++count;
    }
  });
  return count;
}
}  // namespace

double runup(const ParticleSet& ps, const CellGrid& grid, double support, const RunupBank& bank,
             double dx, int min_neighbours, const Vec& up) {
  std::vector<std::pair<double, std::size_t>> contact;  // (z, slot)
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kFluid)) continue;
    if (bank.material >= 0 && ps.material[i] != bank.material) continue;
    const Vec p(ps.r[0][i], ps.r[kVertical][i]);
    for (std::size_t s = 0; s + 1 < bank.line.size(); ++s) {
      if (distanceToSegment(p, bank.line[s], bank.line[s + 1]) <= dx) {
        contact.emplace_back(p[0] * up[0] + p[kVertical] * up[kVertical], i);
        break;
      }
    }
  }
  std::sort(contact.begin(), contact.end(), std::greater<>());
  for (const auto& [z, i] : contact)
    if (neighbourCount(ps, grid, i, support * support, min_neighbours) >= min_neighbours)
      return z + 0.5 * dx - bank.still_water_level;
  return -std::numeric_limits<double>::infinity();
}

SurfaceColumns SurfaceColumns::covering(const Vec& lo, const Vec& hi, double dx, const Vec& up) {
  double a = std::numeric_limits<double>::infinity(), b = -a;
  for (const double x : {lo[0], hi[0]})
    for (const double z : {lo[kVertical], hi[kVertical]}) {
      const double xf = x * up[kVertical] - z * up[0];
      a = std::min(a, xf);
      b = std::max(b, xf);
    }
  SurfaceColumns c;
  c.x0 = a;
  c.dx = dx;
  c.count = dx > 0.0 && b > a ? static_cast<std::size_t>(std::ceil((b - a) / dx - 1e-9)) : 0;
  return c;
}

void surfaceTops(const ParticleSet& ps, const CellGrid& grid, double support,
                 const SurfaceColumns& cols, int material, int min_neighbours, const Vec& up,
                 std::vector<double>& scratch, SurfaceSample& out) {
  out.column.clear();
  out.top.clear();
  if (cols.count == 0) return;
  if (scratch.size() != cols.count)
    scratch.assign(cols.count, std::numeric_limits<double>::quiet_NaN());
  const double s2 = support * support;
  const long last = static_cast<long>(cols.count) - 1;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kFluid)) continue;
    if (material >= 0 && ps.material[i] != material) continue;
    const double x = ps.r[0][i], z = ps.r[kVertical][i];
    const double xf = x * up[kVertical] - z * up[0], e = x * up[0] + z * up[kVertical];
    const long k = std::clamp(static_cast<long>(std::floor((xf - cols.x0) / cols.dx)), 0L, last);
    double& t = scratch[static_cast<std::size_t>(k)];
    const double v = e + 0.5 * cols.dx;
    // Only a particle that would raise its column's top is checked for
    // neighbours (nearly always the first one tried in the column).
    const bool dry = std::isnan(t);
    if (!dry && !(v > t)) continue;
    if (neighbourCount(ps, grid, i, s2, min_neighbours) < min_neighbours) continue;
    if (dry) out.column.push_back(static_cast<std::int32_t>(k));
    t = v;
  }
  std::sort(out.column.begin(), out.column.end());
  out.top.reserve(out.column.size());
  for (const std::int32_t k : out.column) {
    out.top.push_back(scratch[static_cast<std::size_t>(k)]);
    scratch[static_cast<std::size_t>(k)] = std::numeric_limits<double>::quiet_NaN();
  }
}

double overtopping(const ParticleSet& ps, const Crest& crest) {
  double v = 0.0;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kFluid)) continue;
    if (crest.material >= 0 && ps.material[i] != crest.material) continue;
    const double x = ps.r[0][i];
    if (crest.downstream_positive ? x > crest.x : x < crest.x) v += ps.m[i] / ps.rho[i];
  }
  return v;
}

void energies(const ParticleSet& ps, const Vec& accel, const std::vector<Eos>& eos,
              std::vector<double>& kinetic, std::vector<double>& potential,
              std::vector<double>& internal) {
  std::fill(kinetic.begin(), kinetic.end(), 0.0);
  std::fill(potential.begin(), potential.end(), 0.0);
  std::fill(internal.begin(), internal.end(), 0.0);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kFluid)) continue;
    const ParticleEnergy e = particleEnergy(ps, i, accel, eos[ps.material[i]]);
    kinetic[ps.material[i]] += e.kinetic;
    potential[ps.material[i]] += e.potential;
    internal[ps.material[i]] += e.internal;
  }
}

}  // namespace slidewave
