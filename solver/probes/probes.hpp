#pragma once
// Probes read the particle state; they never change it.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "core/case.hpp"
#include "core/observer.hpp"
#include "core/particles.hpp"
#include "neighbours/cell_grid.hpp"
#include "physics/eos.hpp"

namespace slidewave {

// Free-surface elevation at x = xg: the top of the water in the column, seen
// from above. With the kernel-smoothed fractions c(z) = sum_j V_j W(|(xg, z) -
// r_j|) of the fluid and of the solids (wall and body particles), the column is
// scanned downwards in steps of dx/4 from above its highest fluid particle; the
// reading is where the fluid fraction first reaches 1/2 (refined by linear
// interpolation), unless that stretch of water is a sheet: thinner than the
// kernel's diameter (2 x support) with air beneath it (fluid and solid
// together below 1/2), such as the splash a fast slide throws over a gauge
// (docs/validation.md, "Impulse waves in a flume"); sheets are skipped and the
// scan goes on down. A column holding only sheets reads its lowest one. A lone
// droplet has c < 1/2 for h/dx >= 1.2 with either kernel. NaN where there is no
// water. Boundary particles' volumes V_j are m_j / rho_j as for the fluid.
// "Above", "x" and the elevation are in the frame of gravity: `up` is the
// unit vector against it, x the coordinate along (up_z, -up_x) and the
// elevation r . up; with gravity along -z (the default) they are x and z to
// the bit. (A tilted gravity lays a bank along the lattice: docs/validation.md,
// "A solitary wave on a sloping bank".)
template <class Kernel>
double gaugeElevation(const Kernel& kernel, const ParticleSet& ps, double xg, double dx,
                      std::vector<double>& zbuf, std::vector<double>& xbuf,
                      std::vector<double>& vbuf, const Vec& up = Vec::Unit(kVertical)) {
  const double s = kernel.support();
  zbuf.clear();
  xbuf.clear();
  vbuf.clear();
  double ztop = -std::numeric_limits<double>::infinity(), zbot = -ztop;
  for (std::size_t j = 0; j < ps.size(); ++j) {
    const double x = ps.r[0][j], zr = ps.r[kVertical][j];
    const double ddx = (x * up[kVertical] - zr * up[0]) - xg;
    if (std::abs(ddx) >= s) continue;
    const bool solid = isBoundaryKind(ps.kind[j]);
    const double z = x * up[0] + zr * up[kVertical];
    xbuf.push_back(ddx);
    zbuf.push_back(z);
    vbuf.push_back(solid ? -ps.m[j] / ps.rho[j] : ps.m[j] / ps.rho[j]);  // solids negative
    if (solid) continue;
    ztop = std::max(ztop, z);
    zbot = std::min(zbot, z);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!(ztop >= zbot)) return nan;  // no fluid here
  double fluid = 0.0, solid = 0.0;
  auto fractions = [&](double z) {
    fluid = solid = 0.0;
    for (std::size_t k = 0; k < zbuf.size(); ++k) {
      const double dz = z - zbuf[k];
      if (std::abs(dz) >= s) continue;
      const double w = vbuf[k] * kernel.W(std::sqrt(xbuf[k] * xbuf[k] + dz * dz));
      if (w >= 0.0)
        fluid += w;
      else
        solid -= w;
    }
  };
  const double step = 0.25 * dx, sheet = 2.0 * s;
  double z_prev = ztop + s, c_prev = 0.0, top = nan, sheet_top = nan;
  bool wet = false;
  for (double z = z_prev - step; z >= zbot - s; z -= step) {
    fractions(z);
    if (fluid >= 0.5) {
      if (!wet) top = z + (z_prev - z) * (fluid - 0.5) / (fluid - c_prev);  // into the water
      wet = true;
      if (top - z >= sheet) return top;  // too thick for a sheet
    } else if (wet) {                    // out of its bottom: a sheet when thin with air beneath
      if (fluid + solid >= 0.5) return top;  // standing on a solid
      sheet_top = top;
      wet = false;
    }
    z_prev = z;
    c_prev = fluid;
  }
  return wet ? top : sheet_top;
}

// Surge front: the largest x + dx/2 over fluid particles with at least
// `min_neighbours` fluid or image neighbours within the support, so that a
// lone splash particle ahead of the bulk is not counted. The dx/2 is the
// half-width of the particle's cell: the fluid extends that far beyond the
// last particle centre.
// With material >= 0 only that material counts (its neighbours may be any
// fluid); with negative the front is the smallest x - dx/2, reported as is.
// Only particles with ids in [ids[0], ids[1]) count (one region's,
// BuiltCase::region_ids; the default: every id).
double surgeFront(const ParticleSet& ps, const CellGrid& grid, double support, double dx,
                  int min_neighbours = 3, int material = -1, bool negative = false,
                  std::array<std::uint64_t, 2> ids = {0, UINT64_MAX});

// Run-up on a bank: the elevation, above the bank's still-water level, of
// the top (centre + dx/2, as for the front) of the highest fluid particle in
// contact with the bank (centre within one spacing dx of the bank line) that
// has at least `min_neighbours` fluid neighbours (images not counted) within the
// support, so that a droplet thrown up the bank is not taken for the run-up
// tongue. -infinity when no such particle touches the bank. The elevation is
// r . up, `up` the unit vector against gravity (z with the default gravity).
double runup(const ParticleSet& ps, const CellGrid& grid, double support, const RunupBank& bank,
             double dx, int min_neighbours = 2, const Vec& up = Vec::Unit(kVertical));

// The columns of the surface envelope (ResultFile's /envelope): `count`
// columns of width dx from x0, along the x of the frame of gravity (x, with
// the default gravity; see gaugeElevation).
struct SurfaceColumns {
  double x0 = 0.0, dx = 0.0;
  std::size_t count = 0;
  // Column k's centre (the envelope's x, ResultFile::envelope).
  double centre(std::size_t k) const { return x0 + (static_cast<double>(k) + 0.5) * dx; }
  // Those covering the corners of [lo, hi] in the frame of `up`.
  static SurfaceColumns covering(const Vec& lo, const Vec& hi, double dx, const Vec& up);
};

// The water's surface by columns: in each column of `cols`, the elevation
// r . up of the top (centre + dx/2, as for the run-up) of the highest fluid
// particle of `material` (-1: every fluid) that has at least `min_neighbours`
// fluid neighbours (images not counted) within the support, so that a
// droplet thrown clear is not read; a jet or a sheet of particles in a line
// is. The dry columns are left out of `out`. `scratch`: cols.count values,
// NaN on entry (sized on first use) and again on return.
void surfaceTops(const ParticleSet& ps, const CellGrid& grid, double support,
                 const SurfaceColumns& cols, int material, int min_neighbours, const Vec& up,
                 std::vector<double>& scratch, SurfaceSample& out);

// Fluid volume (m/rho, m2 per metre of width) beyond a crest, of the crest's
// material if it names one; the caller adds what has left the domain there
// (BoxCounters::removed_beyond).
double overtopping(const ParticleSet& ps, const Crest& crest);

// Kinetic, potential and internal energy of fluid particle i (J per metre
// of width); potential relative to the origin, -m accel.r; internal the
// elastic energy of the weakly compressible fluid, m Eos::internalEnergy(rho).
struct ParticleEnergy {
  double kinetic, potential, internal;
};
inline ParticleEnergy particleEnergy(const ParticleSet& ps, std::size_t i, const Vec& accel,
                                     const Eos& eos) {
  double v2 = 0.0, ar = 0.0;
  for (int d = 0; d < kDim; ++d) {
    v2 += ps.v[d][i] * ps.v[d][i];
    ar += accel[d] * ps.r[d][i];
  }
  return {0.5 * ps.m[i] * v2, -(ps.m[i] * ar), ps.m[i] * eos.internalEnergy(ps.rho[i])};
}

// particleEnergy summed per material over the fluid particles, with
// eos[material].
void energies(const ParticleSet& ps, const Vec& accel, const std::vector<Eos>& eos,
              std::vector<double>& kinetic, std::vector<double>& potential,
              std::vector<double>& internal);

}  // namespace slidewave
