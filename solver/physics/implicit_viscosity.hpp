#pragma once
// The laminar term of eq. (5) by backward Euler (numerics.implicit_viscosity),
// so that eq. (10)'s viscous limit dt <= alpha h^2 / (2 nu) no longer sets the
// step: a viscoplastic material at rest at its capped viscosity makes that
// limit far shorter than the Courant one at lab scale (the Bingham slump
// takes 3.3 times fewer steps with this update, start-up Poiseuille 16 times;
// docs/physics.md "The implicit viscous update").
//
// The pair term of accelerationsImpl (rates.hpp), in momentum form,
//   m_i a_i = -sum_j k_ij (v_i - v_j),   k_ij = -V_i V_j mu_ij F_ij r^2 / (r^2 + eta^2) >= 0,
// is linear in the velocities once the effective viscosities (eq. 6) are
// frozen for the step. The step takes the other forces explicitly, as
// always, and then solves
//   m_i v_i' + dt sum_j k_ij (v_i' - v_j') = m_i v_i                        (*)
// for the new fluid velocities v' (Lie splitting: first order in time for the
// viscous part, exact in its steady state: a steady flow has the explicit
// scheme's velocity field). The neighbours j are
//  - fluid particles: both ends unknown (a symmetric pair);
//  - ghosts (images through a box wall, periodic copies): unknown through
//    their source, v_g = S v_s with the viscous sign flips S of the box
//    wall; with the source's volume in k, so that the pair (i, ghost of s)
//    and the pair (s, ghost of i) give the same k and the matrix stays
//    symmetric (the ghost's own volume differs by its hydrostatic density
//    offset, about g 2h / c^2 = 1e-5 relative);
//  - wall particles: their no-slip (or free-slip) velocity of this step's
//    wall update, held fixed (on the right-hand side).
// Only the pairs that need it are solved for (an implicit-explicit split): a
// pair whose viscous rate mu_ij / (2 min(rho_i, rho_j)) exceeds
// RateParams::implicit_nu = alpha h^2 / (2 dt), i.e. would break eq. (10)'s
// limit at this step's dt, is left out of the acceleration pass and taken
// here (implicitPair, rates.hpp); every other pair keeps its explicit
// laminar term, which then satisfies the limit. Water next to a resting
// slide stays explicit; the slide's own pairs are solved. Particles without
// such a pair keep their velocity.
// (*) is symmetric positive definite (m_i > 0, k >= 0) and is solved by
// conjugate gradients with a Jacobi preconditioner, both components at once,
// from v as the first guess, to a relative residual of kTolerance in the
// norm sum r_i^2 / m_i (a velocity) over the particles with implicit pairs.
// Matrix products go over compact per-particle lists of the implicit pairs
// in forEachRowInTwoPhases (no atomics; every particle's sums in the same
// order whatever the threads), dot products over fixed blocks of slots added
// in order: the result does not depend on the thread count.
// Not for cases with rigid bodies (the scenario layer refuses that): their
// reaction would have to come from the solve.
#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "physics/rates.hpp"

namespace slidewave {

class ImplicitViscosity {
 public:
  // 1e-6 of the velocities: with 1e-8 the Bingham Poiseuille test read the
  // same to the digits it prints, the slump's surface RMS 7.8 instead of
  // 8.0 % (docs/physics.md), for 45 % more iterations.
  static constexpr double kTolerance = 1e-6;
  static constexpr int kMaxIterations = 1000;

  struct Result {
    int iterations = 0;
    double residual = 0.0;  // relative, at the end
    bool converged = false;
  };

  // Solves (*) for the fluid velocities of `ps` in place. Needs this step's
  // pair list, volumes (the acceleration pass's), viscosities, ghost
  // velocities (refreshGhosts) and wall update, and the implicit_nu the
  // acceleration pass used.
  Result solve(const RateParams& prm, ParticleSet& ps, const CellGrid& grid, PairList& pairs,
               double dt) {
    const std::size_t n = ps.size();
    Result res;
    if (!std::isfinite(prm.implicit_nu)) {
      res.converged = true;
      return res;
    }
    setUp(prm, ps, grid, pairs, dt);  // also q = dt K v (the pair part of A v)
    const std::size_t blocks = (n + kBlock - 1) / kBlock;
    for (auto& p : partial_) p.resize(blocks);
    const std::uint8_t* __restrict kind = ps.kind.data();
    const std::uint8_t* __restrict inv = involved_.data();
    const double* __restrict m = ps.m.data();
    const double* __restrict dg = diag_.data();
    double* __restrict im = inv_m_.data();
    double* __restrict xx = x_[0].data(), * __restrict xz = x_[kVertical].data();
    double* __restrict rx = r_[0].data(), * __restrict rz = r_[kVertical].data();
    double* __restrict px = p_[0].data(), * __restrict pz = p_[kVertical].data();
    double* __restrict qx = q_[0].data(), * __restrict qz = q_[kVertical].data();
    const double* __restrict bx = b_[0].data(), * __restrict bz = b_[kVertical].data();
    const double* __restrict vx = ps.v[0].data(), * __restrict vz = ps.v[kVertical].data();
    double* __restrict s0 = partial_[0].data(), * __restrict s1 = partial_[1].data();
    double* __restrict s2 = partial_[2].data();
    // Every loop below runs over fixed blocks of slots and leaves its partial
    // sums per block, added in block order (sum()): the same bits on any
    // number of threads. x = v, r = b - A x, p = D^-1 r, q = 0.
#pragma omp parallel for schedule(static)
    for (std::size_t blk = 0; blk < blocks; ++blk) {
      double bb = 0.0, rr = 0.0, rp = 0.0;
      for (std::size_t i = blk * kBlock, e = std::min(n, i + kBlock); i < e; ++i) {
        const bool f = kind[i] == kFluidKindByte && inv[i];
        im[i] = f ? 1.0 / m[i] : 0.0;
        xx[i] = f ? vx[i] : 0.0;
        xz[i] = f ? vz[i] : 0.0;
        rx[i] = f ? bx[i] - (m[i] * xx[i] + qx[i]) : 0.0;
        rz[i] = f ? bz[i] - (m[i] * xz[i] + qz[i]) : 0.0;
        px[i] = rx[i] / dg[i];
        pz[i] = rz[i] / dg[i];
        qx[i] = qz[i] = 0.0;
        bb += (bx[i] * bx[i] + bz[i] * bz[i]) * im[i];
        rr += (rx[i] * rx[i] + rz[i] * rz[i]) * im[i];
        rp += rx[i] * px[i] + rz[i] * pz[i];
      }
      s0[blk] = bb;
      s1[blk] = rr;
      s2[blk] = rp;
    }
    const double bnorm = std::sqrt(sum(blocks, s0));
    double rnorm = std::sqrt(sum(blocks, s1));
    double rho = sum(blocks, s2);
    if (!(bnorm > 0.0)) {
      res.converged = true;
      return res;  // no implicit pair, or at rest: v stays
    }
    int it = 0;
    while (rnorm > kTolerance * bnorm && it < kMaxIterations) {
      apply(ps, grid, pairs, p_, q_);  // q = A p
#pragma omp parallel for schedule(static)
      for (std::size_t blk = 0; blk < blocks; ++blk) {
        double a = 0.0;
        for (std::size_t i = blk * kBlock, e = std::min(n, i + kBlock); i < e; ++i)
          a += px[i] * qx[i] + pz[i] * qz[i];
        s0[blk] = a;
      }
      const double pq = sum(blocks, s0);
      if (!(pq > 0.0)) break;  // not positive definite: a bug or a non-finite state
      const double alpha = rho / pq;
      // x += alpha p, r -= alpha q; with z = D^-1 r: r.z and r.r/m
#pragma omp parallel for schedule(static)
      for (std::size_t blk = 0; blk < blocks; ++blk) {
        double a = 0.0, c = 0.0;
        for (std::size_t i = blk * kBlock, e = std::min(n, i + kBlock); i < e; ++i) {
          xx[i] += alpha * px[i];
          xz[i] += alpha * pz[i];
          rx[i] -= alpha * qx[i];
          rz[i] -= alpha * qz[i];
          a += (rx[i] * rx[i] + rz[i] * rz[i]) / dg[i];
          c += (rx[i] * rx[i] + rz[i] * rz[i]) * im[i];
        }
        s0[blk] = a;
        s1[blk] = c;
      }
      const double rho_new = sum(blocks, s0);
      rnorm = std::sqrt(sum(blocks, s1));
      ++it;
      if (rnorm <= kTolerance * bnorm) break;
      const double beta = rho_new / rho;
      rho = rho_new;
      // p = D^-1 r + beta p, q = 0
#pragma omp parallel for schedule(static)
      for (std::size_t blk = 0; blk < blocks; ++blk) {
        for (std::size_t i = blk * kBlock, e = std::min(n, i + kBlock); i < e; ++i) {
          px[i] = rx[i] / dg[i] + beta * px[i];
          pz[i] = rz[i] / dg[i] + beta * pz[i];
          qx[i] = qz[i] = 0.0;
        }
      }
    }
    res.iterations = it;
    res.residual = rnorm / bnorm;
    res.converged = rnorm <= kTolerance * bnorm;
    // The new velocities of the particles with implicit pairs.
    for (int d = 0; d < kDim; ++d) {
      double* __restrict v = ps.v[d].data();
      const double* __restrict x = x_[d].data();
#pragma omp parallel for schedule(static)
      for (std::size_t i = 0; i < n; ++i)
        if (kind[i] == kFluidKindByte && inv[i]) v[i] = x[i];
    }
    return res;
  }

 private:
  using Field = std::array<std::vector<double>, kDim>;
  static constexpr std::size_t kBlock = 2048;  // slots per partial sum of a dot product

  // The implicit pairs of every row, compact (partner, dt k), the diagonal
  // of (*), its right-hand side, q = dt K v and which particles take part.
  void setUp(const RateParams& prm, ParticleSet& ps, const CellGrid& grid, PairList& pairs,
             double dt) {
    const std::size_t n = ps.size();
    for (Field* f : {&b_, &x_, &r_, &p_, &q_})
      for (auto& c : *f) c.resize(n);
    diag_.resize(n);
    wall_.resize(n);
    inv_m_.resize(n);
    involved_.resize(n);
    rows_.resize(n);
    k_.resize(pairs.factor.size());
    kj_.resize(pairs.index.size());
    const PairView q(ps);
    const double eta2 = 0.01 * prm.h * prm.h;
    const double nu = prm.implicit_nu;
    const double* __restrict vol = pairs.volume.data();
    const std::int8_t* __restrict slipmode = prm.terrain_no_slip.data();
    const int stride = pairs.stride;
    // Per slot, accumulated from both ends of its pairs: the sum of k
    // (diagonal), sum of k v_wall (right-hand side), dt K v (q).
    double* __restrict dg = diag_.data();
    double* __restrict wd = wall_.data();
    double* __restrict bx = b_[0].data();
    double* __restrict bz = b_[kVertical].data();
    double* __restrict qx = q_[0].data();
    double* __restrict qz = q_[kVertical].data();
    std::uint8_t* __restrict inv = involved_.data();
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      dg[i] = wd[i] = bx[i] = bz[i] = qx[i] = qz[i] = 0.0;
      inv[i] = 0;
    }
    // The volume a ghost stands for: its source's (see the head comment).
    auto volumeOf = [&](std::int32_t j) {
      return q.kind[j] == kGhostKindByte ? vol[q.aux[j]] : vol[j];
    };
    RowBalance& split = pairs.balance[PairList::kViscousSolvePass];
    forEachRowInTwoPhases(grid, split, [&](std::int32_t b, std::int32_t e) {
      for (std::int32_t i = b; i < e; ++i) {
        const std::int32_t* __restrict nb = pairs.partners(i);
        const double* __restrict fb = pairs.factors(i);
        double* __restrict kb = k_.data() + static_cast<std::size_t>(i) * stride;
        std::int32_t* __restrict jb = kj_.data() + static_cast<std::size_t>(i) * stride;
        const int cnt = pairs.count[i];
        const bool fi = q.kind[i] == kFluidKindByte;
        int t = 0;
        for (int k = 0; k < cnt; ++k) {
          const std::int32_t j = nb[k];
          const bool fj = q.kind[j] == kFluidKindByte;
          if (!fi && !fj) continue;
          // f: the fluid end, o: the other.
          const std::int32_t f = fi ? i : j, o = fi ? j : i;
          const bool wall = isBoundaryKind(q.kind[o]);
          // A wall particle takes mu_j = mu_i, as in addPairAcceleration.
          const double muf = q.mu[f];
          const double muij = pairViscosity(muf, wall ? muf : q.mu[o]);
          if (!implicitPair(muij, q.rho[f], q.rho[o], nu)) continue;
          const double dx = q.x[i] - q.x[j], dz = q.z[i] - q.z[j];
          const double r2 = dx * dx + dz * dz;
          const double c = -vol[f] * volumeOf(o) * muij * fb[k] * r2 / (r2 + eta2);
          inv[f] = 1;
          inv[o] = 1;  // a ghost: see below; a wall: unused
          dg[f] += c;
          if (wall) {
            // Held at the wall's velocity: diagonal and right-hand side only.
            const bool ns = wallIsNoSlip(slipmode[q.mat[f]], q.flips[o]);
            const double wx = ns ? q.wvx[o] : q.vx[o], wz = ns ? q.wvz[o] : q.vz[o];
            bx[f] += c * wx;
            bz[f] += c * wz;
            qx[f] += dt * c * q.vx[f];
            qz[f] += dt * c * q.vz[f];
            wd[f] += dt * c;  // the operator's diagonal (apply)
            continue;
          }
          const double cdt = dt * c;
          jb[t] = j;
          kb[t] = cdt;
          ++t;
          if (fi && fj) {
            inv[j] = 1;
            dg[j] += c;
            const double tx = cdt * (q.vx[i] - q.vx[j]), tz = cdt * (q.vz[i] - q.vz[j]);
            qx[i] += tx;
            qz[i] += tz;
            qx[j] -= tx;
            qz[j] -= tz;
          } else {
            double ux, uz;
            ghostVelocity(q, o, q.vx, q.vz, ux, uz);
            qx[f] += cdt * (q.vx[f] - ux);
            qz[f] += cdt * (q.vz[f] - uz);
          }
        }
        rows_[i] = t;
      }
      return false;
    });
    // A ghost in an implicit pair stands for its source's unknowns: the
    // source is solved for too (one thread: sources lie anywhere).
    for (std::size_t g = 0; g < n; ++g)
      if (inv[g] && q.kind[g] == kGhostKindByte) inv[q.aux[g]] = 1;
    const double* __restrict m = ps.m.data();
    const std::uint8_t* __restrict kind = ps.kind.data();
    const double* __restrict vx = ps.v[0].data();
    const double* __restrict vz = ps.v[kVertical].data();
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      if (kind[i] == kFluidKindByte && inv[i]) {
        dg[i] = m[i] + dt * dg[i];
        bx[i] = m[i] * vx[i] + dt * bx[i];
        bz[i] = m[i] * vz[i] + dt * bz[i];
      } else {
        dg[i] = 1.0;  // rows of the other slots: x = v (or 0), never changed
        bx[i] = bz[i] = 0.0;
      }
    }
  }

  // The viscous velocity of ghost g from its source's values in (ux_s, uz_s).
  static void ghostVelocity(const PairView& q, std::int32_t g, const double* sx, const double* sz,
                            double& ux, double& uz) {
    const std::int32_t s = q.aux[g];
    const unsigned visc = q.flips[g] >> kDim;
    ux = visc & 1u ? -sx[s] : sx[s];
    uz = (visc >> kVertical) & 1u ? -sz[s] : sz[s];
  }

  // y += A x over the fluid slots (y must be 0 on entry; 0 elsewhere), over
  // the compact lists of setUp (which hold dt k) and the wall pairs' part of
  // the diagonal (wall_). Before 2026-12-17 that part was left out: the
  // residual was the true system's but every iteration solved one without
  // the wall pairs, which then acted as an explicit term at dt k / m far
  // over 2, and a viscous fluid on a no-slip terrain blew up (test
  // ViscousUpdate.ImplicitUpdateHoldsAViscousLayerOnANoSlipTerrain).
  void apply(const ParticleSet& ps, const CellGrid& grid, PairList& pairs, const Field& x,
             Field& y) {
    const PairView q(ps);
    const std::uint8_t* __restrict kind = ps.kind.data();
    const std::uint8_t* __restrict inv = involved_.data();
    const double* __restrict m = ps.m.data();
    const double* __restrict wd = wall_.data();
    const double* __restrict xx = x[0].data();
    const double* __restrict xz = x[kVertical].data();
    double* __restrict yx = y[0].data();
    double* __restrict yz = y[kVertical].data();
    const int stride = pairs.stride;
    RowBalance& split = pairs.balance[PairList::kViscousSolvePass];
    forEachRowInTwoPhases(grid, split, [&](std::int32_t b, std::int32_t e) {
      for (std::int32_t i = b; i < e; ++i) {
        const int cnt = rows_[i];
        const std::int32_t* __restrict jb = kj_.data() + static_cast<std::size_t>(i) * stride;
        const double* __restrict kb = k_.data() + static_cast<std::size_t>(i) * stride;
        if (kind[i] == kFluidKindByte) {
          if (!inv[i]) continue;
          double sx = 0.0, sz = 0.0;
          for (int k = 0; k < cnt; ++k) {
            const double c = kb[k];
            const std::int32_t j = jb[k];
            if (kind[j] == kFluidKindByte) {
              const double tx = c * (xx[i] - xx[j]), tz = c * (xz[i] - xz[j]);
              sx += tx;
              sz += tz;
              yx[j] -= tx;
              yz[j] -= tz;
            } else {
              double ux, uz;
              ghostVelocity(q, j, xx, xz, ux, uz);
              sx += c * (xx[i] - ux);
              sz += c * (xz[i] - uz);
            }
          }
          yx[i] += (m[i] + wd[i]) * xx[i] + sx;
          yz[i] += (m[i] + wd[i]) * xz[i] + sz;
        } else if (cnt > 0) {
          // A ghost: its fluid partners see its source's unknowns.
          double ux, uz;
          ghostVelocity(q, i, xx, xz, ux, uz);
          for (int k = 0; k < cnt; ++k) {
            const std::int32_t j = jb[k];
            yx[j] += kb[k] * (xx[j] - ux);
            yz[j] += kb[k] * (xz[j] - uz);
          }
        }
      }
      return false;
    });
  }

  static double sum(std::size_t blocks, const double* part) {
    double s = 0.0;
    for (std::size_t blk = 0; blk < blocks; ++blk) s += part[blk];
    return s;
  }

  std::vector<double> k_;               // per pair slot of a row: dt k of its implicit pairs
  std::vector<std::int32_t> kj_;        // and their partners, compact from the row's start
  std::vector<int> rows_;               // per slot: how many
  std::vector<std::uint8_t> involved_;  // per slot: a fluid particle with implicit pairs
  std::vector<double> diag_;            // per slot
  std::vector<double> wall_;            // per slot: dt sum of k over its wall pairs
  std::vector<double> inv_m_;           // per slot: 1 / m of the particles solved for, 0 elsewhere
  Field b_, x_, r_, p_, q_;
  std::array<std::vector<double>, 3> partial_;  // per block, up to three sums at a time
};

}  // namespace slidewave
