#pragma once
// The hot loop: accelerations, eq. (4), and density rates, eq. (8), of every
// fluid particle from its neighbours (fluid, images and wall particles).
//
//  pressure   -sum_j m_j (p_i + p_j) / (rho_i rho_j) grad_i W_ij          eq. (4)
//  viscous    sum_j m_j mu_ij r_ij.grad_i W_ij / (rho_i rho_j (r^2 + eta^2)) v_ij,
//             mu_ij = 4 mu_i mu_j / (mu_i + mu_j) (twice the harmonic mean, = mu_i + mu_j
//             for equal viscosities), with mu the effective viscosity of eq. (6) for
//             non-Newtonian materials (effectiveViscosity below); a wall particle takes
//             mu_j = mu_i. The harmonic mean keeps the shear stress continuous across a
//             viscosity jump (Cleary 1998): water next to a slide at its 1e6 Pa s cap sees
//             about twice its own viscosity, not the slide's, which with the arithmetic
//             mean broke the viscous time-step limit at the slide's surface (measured:
//             the Pontesei run blew up at t = 6.7 s).
//             the Morris, Fox & Zhu (1997) form of (1/rho) div T with T = 2 mu S, eq. (5):
//             for incompressible Newtonian flow div(2 mu S) = div(mu grad v), and this
//             first-derivative form avoids the odd-even decoupling of the nested
//             SPH second derivative of the paper's stress-tensor sum.
//  artificial -sum_j m_j Pi_ij grad_i W_ij, Pi_ij = -alpha c h v_ij.r_ij / (rho_ij (r^2 + eta^2))
//             for approaching pairs (Monaghan 1992), optional
//  continuity rho_i sum_j (m_j / rho_j) v_ij.grad_i W_ij: eq. (8) with the neighbour's
//             volume m_j/rho_j in place of m_j/rho_i, identical for one material and
//             correct across density jumps (Colagrossi & Landrini 2003)
//  diffusion  delta-SPH term -2 delta h c sum_j (rho_j - rho_i - rho^H_ji) F_ij V_j
//             (Molteni & Colagrossi 2009; with the hydrostatic part rho^H removed after
//             Fourtakas et al. 2019), between particles of the same material.
//
// The two halves are separate passes because the time integrator needs the
// density at the new positions before the pressure force (see
// time/simulation.cpp). Each particle's sums are computed by one thread in a
// fixed neighbour order: no atomics, and results do not depend on the thread
// count.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/case.hpp"
#include "core/particles.hpp"
#include "neighbours/cell_grid.hpp"

namespace slidewave {

struct RateParams {
  double h = 0.0;
  double c = 0.0;  // speed of sound for diffusion and artificial viscosity
  DiffusionKind diffusion = DiffusionKind::kFourtakas;
  double delta = 0.1;
  double artificial_viscosity = 0.0;
  bool laminar = true;
  Vec accel = Vec::Zero();   // gravity plus body force
  std::vector<double> rho0;  // per material
  // Per material: 1 when it sees terrain wall particles as no slip, 0 free
  // slip, -1 as the particle's terrain line says (its `flips` byte).
  std::vector<std::int8_t> terrain_no_slip;
  std::vector<Rheology> rheology;  // per material; max_viscosity, regularisation resolved
  bool non_newtonian = false;      // any material with a yield stress or n != 1
};

// The velocity a fluid particle of terrain mode `mode` (see
// RateParams::terrain_no_slip) sees at wall particle j in the viscous term:
// wall particles carry the mirrored (free-slip) velocity in v and the
// reversed (no-slip) velocity in a (see boundaries/wall_particles.hpp).
inline bool wallIsNoSlip(std::int8_t mode, std::uint8_t line_flag) {
  return mode > 0 || (mode < 0 && line_flag != 0);
}

// The neighbours of each fluid particle found by the density pass, with the
// kernel factor F(r_ij), reused by the acceleration pass of the same step
// (positions do not move in between): the second pass does no distance
// tests, square roots or kernel evaluations. Fixed stride per particle so
// that both passes stay parallel without atomics; sized once, grown only if
// a particle ever has more neighbours than the stride.
struct PairList {
  int stride = 0;
  std::vector<std::int32_t> count;  // per slot
  std::vector<std::int32_t> index;  // slot * stride + k
  std::vector<double> factor;       // F(r_ij) of the same pair
  std::vector<double> volume;       // m_j / rho_j of each slot, per pass
  void prepare(std::size_t n) {
    count.resize(n);
    index.resize(n * static_cast<std::size_t>(stride));
    factor.resize(n * static_cast<std::size_t>(stride));
  }
  // Particle volumes m/rho for the pass about to run: one division per
  // particle instead of one per pair.
  void computeVolumes(const ParticleSet& ps) {
    const std::size_t n = ps.size();
    volume.resize(n);
    double* __restrict vol = volume.data();
    const double* __restrict m = ps.m.data();
    const double* __restrict rho = ps.rho.data();
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) vol[i] = m[i] / rho[i];
  }
};

// Shared set-up of both passes: raw pointers into the particle arrays.
struct PairView {
  const double* __restrict x;
  const double* __restrict z;
  const double* __restrict vx;
  const double* __restrict vz;
  const double* __restrict rho;
  const double* __restrict p;
  const double* __restrict m;
  const double* __restrict mu;
  const double* wvx;  // kWall, kBody: no-slip velocity (stored in a); aliases the output
  const double* wvz;
  const std::uint8_t* __restrict kind;
  const std::uint8_t* __restrict mat;
  const std::uint8_t* __restrict flips;
  explicit PairView(const ParticleSet& ps)
      : x(ps.r[0].data()),
        z(ps.r[kVertical].data()),
        vx(ps.v[0].data()),
        vz(ps.v[kVertical].data()),
        rho(ps.rho.data()),
        p(ps.p.data()),
        m(ps.m.data()),
        mu(ps.mu.data()),
        wvx(ps.a[0].data()),
        wvz(ps.a[kVertical].data()),
        kind(ps.kind.data()),
        mat(ps.material.data()),
        flips(ps.flips.data()) {}
};

inline constexpr std::uint8_t kFluidKindByte = static_cast<std::uint8_t>(Kind::kFluid);
inline constexpr std::uint8_t kBodyKindByte = static_cast<std::uint8_t>(Kind::kBody);

// Density rate: continuity (8) and, if enabled, delta-SPH diffusion.
template <class Kernel, bool kDiffusion, bool kHydrostatic>
bool densityRatesImpl(const Kernel& kernel, const RateParams& prm, ParticleSet& ps,
                      const CellGrid& grid, PairList& pairs) {
  const std::size_t n = ps.size();
  const double s2 = kernel.support() * kernel.support();
  const double diff_coeff = -2.0 * prm.delta * prm.h * prm.c;
  const double inv_c2 = 1.0 / (prm.c * prm.c);
  const double gx = prm.accel[0], gz = prm.accel[kVertical];
  const PairView q(ps);
  const double* __restrict rho0 = prm.rho0.data();
  double* __restrict drho = ps.drho.data();
  pairs.prepare(n);
  const int stride = pairs.stride;
  std::int32_t* __restrict count = pairs.count.data();
  bool overflow = false;
  pairs.computeVolumes(ps);
  const double* __restrict vol = pairs.volume.data();

#pragma omp parallel for schedule(static) reduction(|| : overflow)
  for (std::size_t i = 0; i < n; ++i) {
    if (q.kind[i] != kFluidKindByte) continue;
    std::int32_t* __restrict nb = pairs.index.data() + i * stride;
    double* __restrict fb = pairs.factor.data() + i * stride;
    const double xi = q.x[i], zi = q.z[i], vxi = q.vx[i], vzi = q.vz[i], rhoi = q.rho[i];
    const std::uint8_t mati = q.mat[i];
    const double hydro = kHydrostatic ? rho0[mati] * inv_c2 : 0.0;
    double cont = 0.0, diff = 0.0;
    int k = 0;
    grid.forNeighbourRuns(grid.cellOfSlot(i), [&](std::int32_t b, std::int32_t e) {
      for (std::int32_t j = b; j < e; ++j) {
        const double dx = xi - q.x[j], dz = zi - q.z[j];
        const double r2 = dx * dx + dz * dz;
        if (r2 >= s2 || r2 == 0.0) continue;
        const double f = kernel.F(std::sqrt(r2));  // grad_i W_ij = f (r_i - r_j)
        if (k < stride) {
          nb[k] = j;
          fb[k] = f;
        }
        ++k;
        const double vj = vol[j];
        cont += vj * f * ((vxi - q.vx[j]) * dx + (vzi - q.vz[j]) * dz);
        if constexpr (kDiffusion) {
          if (q.mat[j] == mati && !isBoundaryKind(q.kind[j])) {
            double drho_ji = q.rho[j] - rhoi;
            // minus (rho^H_j - rho^H_i) = rho0 accel.(r_i - r_j) / c^2 (linear EOS)
            if constexpr (kHydrostatic) drho_ji += hydro * (gx * dx + gz * dz);
            diff += drho_ji * f * vj;
          }
        }
      }
    });
    if (k > stride) overflow = true;
    count[i] = std::min(k, stride);
    drho[i] = rhoi * cont + diff_coeff * diff;
  }
  return !overflow;
}

// The fluid particle i's own values the pair terms of (4) need.
struct PairSide {
  double x, z, vx, vz, rho, inv_rho, p, mu;
  std::int8_t mode;  // RateParams::terrain_no_slip of its material
  PairSide(const PairView& q, const RateParams& prm, std::size_t i)
      : x(q.x[i]),
        z(q.z[i]),
        vx(q.vx[i]),
        vz(q.vz[i]),
        rho(q.rho[i]),
        inv_rho(1.0 / q.rho[i]),
        p(q.p[i]),
        mu(q.mu[i]),
        mode(prm.terrain_no_slip[q.mat[i]]) {}
};

// The acceleration of fluid particle i (values `s`) due to neighbour j, with
// F(r_ij) = f: the summand of accelerationsImpl, added to (sax, saz). The
// rigid-body reactions (computeBodyReactions) use the same function, so that
// the force a body feels is exactly minus what it does to the fluid.
template <bool kLaminar, bool kArtificial>
inline void addPairAcceleration(const PairView& q, const double* __restrict vol, const PairSide& s,
                                std::int32_t j, double f, double av_coeff, double eta2,
                                double& sax, double& saz) {
  const double dx = s.x - q.x[j], dz = s.z - q.z[j];
  const double vj = vol[j];
  // eq. (4): m_j (p_i + p_j) / (rho_i rho_j) = V_j (p_i + p_j) / rho_i
  double scal = -vj * (s.p + q.p[j]) * s.inv_rho;
  double vxj = q.vx[j], vzj = q.vz[j], muj = q.mu[j];
  if (isBoundaryKind(q.kind[j])) {
    muj = s.mu;
    if (wallIsNoSlip(s.mode, q.flips[j])) {
      vxj = q.wvx[j];
      vzj = q.wvz[j];
    }
  }
  const double dvx = s.vx - vxj, dvz = s.vz - vzj;
  if constexpr (kArtificial || kLaminar) {
    const double r2 = dx * dx + dz * dz;
    if constexpr (kArtificial) {
      const double vr = dvx * dx + dvz * dz;
      if (vr < 0.0) scal += q.m[j] * av_coeff * vr / (r2 + eta2) * 2.0 / (s.rho + q.rho[j]);
    }
    if constexpr (kLaminar) {
      const double musum = s.mu + muj;
      const double muij = musum > 0.0 ? 4.0 * s.mu * muj / musum : 0.0;
      const double lam = vj * s.inv_rho * muij * f * r2 / (r2 + eta2);
      sax += lam * dvx;
      saz += lam * dvz;
    }
  }
  sax += scal * f * dx;
  saz += scal * f * dz;
}

// Acceleration: pressure and viscous terms of (4), artificial viscosity, body forces.
template <bool kLaminar, bool kArtificial>
void accelerationsImpl(const RateParams& prm, ParticleSet& ps, PairList& pairs) {
  const std::size_t n = ps.size();
  const double eta2 = 0.01 * prm.h * prm.h;
  const double av_coeff = prm.artificial_viscosity * prm.c * prm.h;
  const double gx = prm.accel[0], gz = prm.accel[kVertical];
  const PairView q(ps);
  // Not __restrict: the wall particles' `a` rows hold their no-slip velocity,
  // read (q.wvx) while the fluid rows are written.
  double* ax = ps.a[0].data();
  double* az = ps.a[kVertical].data();
  const int stride = pairs.stride;
  pairs.computeVolumes(ps);  // densities changed since the density pass
  const double* __restrict vol = pairs.volume.data();

#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (q.kind[i] != kFluidKindByte) continue;
    const std::int32_t* __restrict nb = pairs.index.data() + i * stride;
    const double* __restrict fb = pairs.factor.data() + i * stride;
    const int cnt = pairs.count[i];
    const PairSide side(q, prm, i);
    double sax = 0.0, saz = 0.0;
    for (int k = 0; k < cnt; ++k)
      addPairAcceleration<kLaminar, kArtificial>(q, vol, side, nb[k], fb[k], av_coeff, eta2, sax,
                                                 saz);
    ax[i] = sax + gx;
    az[i] = saz + gz;
  }
}

// The force on every body particle (kind kBody) from the fluid: minus the sum
// over its fluid neighbours i of m_i times the pair acceleration it gives i,
// evaluated by the same function and with the same kernel factor as the
// fluid's own pass, so that fluid plus bodies conserve momentum to round-off.
// Written to fx, fz (per slot; other slots untouched). One body particle per
// thread, no atomics.
template <class Kernel, bool kLaminar, bool kArtificial>
void bodyReactionsImpl(const Kernel& kernel, const RateParams& prm, const ParticleSet& ps,
                       const CellGrid& grid, const PairList& pairs, double* fx, double* fz) {
  const std::size_t n = ps.size();
  const double s2 = kernel.support() * kernel.support();
  const double eta2 = 0.01 * prm.h * prm.h;
  const double av_coeff = prm.artificial_viscosity * prm.c * prm.h;
  const PairView q(ps);
  const double* __restrict vol = pairs.volume.data();
#pragma omp parallel for schedule(dynamic, 64)
  for (std::size_t jj = 0; jj < n; ++jj) {
    if (q.kind[jj] != kBodyKindByte) continue;
    const auto j = static_cast<std::int32_t>(jj);
    double sfx = 0.0, sfz = 0.0;
    grid.forNeighbourRuns(grid.cellOfSlot(jj), [&](std::int32_t b, std::int32_t e) {
      for (std::int32_t i = b; i < e; ++i) {
        if (q.kind[i] != kFluidKindByte) continue;
        // The same operands, in the same order, as the density pass: the same F.
        const double dx = q.x[i] - q.x[j], dz = q.z[i] - q.z[j];
        const double r2 = dx * dx + dz * dz;
        if (r2 >= s2 || r2 == 0.0) continue;
        const PairSide side(q, prm, static_cast<std::size_t>(i));
        double ax = 0.0, az = 0.0;
        addPairAcceleration<kLaminar, kArtificial>(q, vol, side, j, kernel.F(std::sqrt(r2)),
                                                   av_coeff, eta2, ax, az);
        sfx -= q.m[i] * ax;
        sfz -= q.m[i] * az;
      }
    });
    fx[jj] = sfx;
    fz[jj] = sfz;
  }
}

template <class Kernel>
void computeBodyReactions(const Kernel& kernel, const RateParams& prm, const ParticleSet& ps,
                          const CellGrid& grid, const PairList& pairs, double* fx, double* fz) {
  const bool av = prm.artificial_viscosity > 0.0;
  if (prm.laminar) {
    av ? bodyReactionsImpl<Kernel, true, true>(kernel, prm, ps, grid, pairs, fx, fz)
       : bodyReactionsImpl<Kernel, true, false>(kernel, prm, ps, grid, pairs, fx, fz);
  } else {
    av ? bodyReactionsImpl<Kernel, false, true>(kernel, prm, ps, grid, pairs, fx, fz)
       : bodyReactionsImpl<Kernel, false, false>(kernel, prm, ps, grid, pairs, fx, fz);
  }
}

// Strain-rate magnitude and effective viscosity, eq. (6), of every fluid
// particle of a non-Newtonian material, from this step's pair list and the
// viscous velocities of images and walls (so that a no-slip wall shears the
// material next to it):
//   L = grad v  ~  sum_j V_j (v_j - v_i) (x) grad_i W_ij,   D = (L + L^T) / 2,
//   gamma = sqrt(2 D:D) = sqrt(2 Lxx^2 + 2 Lzz^2 + (Lxz + Lzx)^2),
// which is |du/dz| in simple shear u(z).
inline void effectiveViscosity(const RateParams& prm, ParticleSet& ps, PairList& pairs) {
  const std::size_t n = ps.size();
  const PairView q(ps);
  const int stride = pairs.stride;
  const double* __restrict vol = pairs.volume.data();
  const std::int8_t* __restrict slipmode = prm.terrain_no_slip.data();
  const Rheology* rh = prm.rheology.data();
  double* __restrict mu = ps.mu.data();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (q.kind[i] != kFluidKindByte) continue;
    const Rheology& r = rh[q.mat[i]];
    if (r.kind == RheologyKind::kNewtonian) continue;
    const std::int32_t* __restrict nb = pairs.index.data() + i * stride;
    const double* __restrict fb = pairs.factor.data() + i * stride;
    const int cnt = pairs.count[i];
    const double xi = q.x[i], zi = q.z[i], vxi = q.vx[i], vzi = q.vz[i];
    const std::int8_t mode = slipmode[q.mat[i]];
    double lxx = 0.0, lxz = 0.0, lzx = 0.0, lzz = 0.0;
    for (int k = 0; k < cnt; ++k) {
      const std::int32_t j = nb[k];
      double vxj = q.vx[j], vzj = q.vz[j];
      if (isBoundaryKind(q.kind[j]) && wallIsNoSlip(mode, q.flips[j])) {
        vxj = q.wvx[j];
        vzj = q.wvz[j];
      }
      // grad_i W_ij = F (r_i - r_j)
      const double w = vol[j] * fb[k];
      const double dx = xi - q.x[j], dz = zi - q.z[j];
      const double ux = vxj - vxi, uz = vzj - vzi;
      lxx += w * ux * dx;
      lxz += w * ux * dz;
      lzx += w * uz * dx;
      lzz += w * uz * dz;
    }
    const double shear = lxz + lzx;
    const double gamma = std::sqrt(2.0 * lxx * lxx + 2.0 * lzz * lzz + shear * shear);
    // max_viscosity and regularisation come resolved (defaults applied) from
    // Simulation's set-up, not per particle and step.
    const double cap = r.max_viscosity;
    double m = cap;
    if (gamma > 0.0) {
      double yield = r.yield_stress / gamma;
      if (r.kind == RheologyKind::kPapanastasiou) yield *= -std::expm1(-r.regularisation * gamma);
      const double visc =
          r.flow_index == 1.0 ? r.consistency : r.consistency * std::pow(gamma, r.flow_index - 1.0);
      m = std::min(cap, yield + visc);
    }
    mu[i] = m;
  }
}

// Fills `pairs` (growing its stride if needed) and the density rates.
template <class Kernel>
void computeDensityRates(const Kernel& kernel, const RateParams& prm, ParticleSet& ps,
                         const CellGrid& grid, PairList& pairs) {
  const bool diffusion = prm.diffusion != DiffusionKind::kNone && prm.delta > 0.0;
  while (true) {
    bool ok;
    if (!diffusion) {
      ok = densityRatesImpl<Kernel, false, false>(kernel, prm, ps, grid, pairs);
    } else if (prm.diffusion == DiffusionKind::kFourtakas) {
      ok = densityRatesImpl<Kernel, true, true>(kernel, prm, ps, grid, pairs);
    } else {
      ok = densityRatesImpl<Kernel, true, false>(kernel, prm, ps, grid, pairs);
    }
    if (ok) return;
    pairs.stride += pairs.stride / 2 + 1;  // rare: extreme compression
  }
}

// Needs the pair list of this step's computeDensityRates.
inline void computeAccelerations(const RateParams& prm, ParticleSet& ps, PairList& pairs) {
  const bool av = prm.artificial_viscosity > 0.0;
  if (prm.laminar) {
    av ? accelerationsImpl<true, true>(prm, ps, pairs)
       : accelerationsImpl<true, false>(prm, ps, pairs);
  } else {
    av ? accelerationsImpl<false, true>(prm, ps, pairs)
       : accelerationsImpl<false, false>(prm, ps, pairs);
  }
}

}  // namespace slidewave
