#include "boundaries/box.hpp"

#include <omp.h>

#include <array>

namespace slidewave {
namespace {

bool isMirror(WallKind k) { return k == WallKind::kFreeSlip || k == WallKind::kNoSlip; }

}  // namespace

void Box::configure(const Domain& domain, double support, const Vec& acceleration,
                    const std::vector<Crest>& crests) {
  crests_ = crests;
  domain_ = domain;
  support_ = support;
  accel_ = acceleration;
}

void Box::enforce(ParticleSet& ps, BoxCounters& counters) const {
  constexpr auto kDropped = static_cast<std::uint8_t>(Kind::kDropped);
  const std::size_t n = ps.size();
  // In parallel: drop last step's ghosts, put back what crossed a mirror
  // wall, wrap what crossed a periodic side, and mark what leaves. The
  // accounting of what left (per crest volumes, summed in slot order so that
  // the bits do not depend on the threads) runs after, and only if any did.
  leaving_.resize(n);
  std::uint8_t* __restrict leaving = leaving_.data();
  std::int64_t reflected = 0;
  bool any_leaving = false;
#pragma omp parallel for schedule(static) reduction(+ : reflected) reduction(|| : any_leaving)
  for (std::size_t i = 0; i < n; ++i) {
    leaving[i] = 0;
    if (isGhostKind(ps.kind[i])) {
      ps.kind[i] = kDropped;
      continue;
    }
    if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kFluid)) continue;
    bool keep = true;
    for (int d = 0; d < kDim && keep; ++d) {
      double& x = ps.r[d][i];
      const double lo = domain_.lo[d], hi = domain_.hi[d];
      // Crossing a side: wrap (periodic), reflect (mirror wall) or remove.
      auto cross = [&](WallKind w, double plane, double period) {
        if (w == WallKind::kPeriodic) {
          x += period;
        } else if (isMirror(w)) {
          x = 2.0 * plane - x;
          ps.v[d][i] = -ps.v[d][i];
          ++reflected;
        } else {
          return false;
        }
        return true;
      };
      if (x < lo) {
        keep = cross(domain_.walls[2 * d], lo, hi - lo);
      } else if (x >= hi) {
        keep = cross(domain_.walls[2 * d + 1], hi, lo - hi);
      }
      // A particle that jumped more than a box width is beyond repair.
      if (keep && !(x >= lo && x <= hi)) keep = false;
    }
    if (!keep) {
      leaving[i] = 1;
      any_leaving = true;
    }
  }
  counters.reflected += reflected;
  if (!any_leaving) return;
  counters.removed_beyond.resize(crests_.size(), 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!leaving[i]) continue;
    ++counters.removed;
    for (std::size_t c = 0; c < crests_.size(); ++c) {
      const Crest& cr = crests_[c];
      const double x = ps.r[0][i];
      if ((cr.material < 0 || cr.material == ps.material[i]) &&
          (cr.downstream_positive ? x > cr.x : x < cr.x))
        counters.removed_beyond[c] += ps.m[i] / ps.rho[i];
    }
    ps.kind[i] = kDropped;
  }
}

int Box::ghostChoices(const ParticleSet& ps, std::size_t i, GhostChoices& out) const {
  int total = 1;
  for (int d = 0; d < kDim; ++d) {
    const double x = ps.r[d][i];
    const double lo = domain_.lo[d], hi = domain_.hi[d];
    const WallKind wlo = domain_.walls[2 * d], whi = domain_.walls[2 * d + 1];
    int c = 0;
    out.axis[d][c++] = AxisCopy{};
    if (x - lo < support_) {
      if (isMirror(wlo)) {
        out.axis[d][c++] = {AxisCopy::kMirror, lo, wlo == WallKind::kNoSlip};
      } else if (wlo == WallKind::kPeriodic) {
        out.axis[d][c++] = {AxisCopy::kShift, hi - lo, false};
      }
    }
    if (hi - x < support_) {
      if (isMirror(whi)) {
        out.axis[d][c++] = {AxisCopy::kMirror, hi, whi == WallKind::kNoSlip};
      } else if (whi == WallKind::kPeriodic) {
        out.axis[d][c++] = {AxisCopy::kShift, lo - hi, false};
      }
    }
    out.count[d] = c;
    total *= c;
  }
  return total - 1;  // every combination but "itself on every axis"
}

void Box::addGhosts(ParticleSet& ps, const std::vector<Eos>& eos) {
  const std::size_t n = ps.size();
  // Two passes in one parallel region: count each particle's ghosts (and
  // their prefix sum, per thread chunk, then shifted by the chunks before),
  // then write them at those offsets.
  first_ghost_.resize(n + 1);
  first_ghost_[0] = 0;
  chunk_ghosts_.resize(static_cast<std::size_t>(omp_get_max_threads()));
  std::int32_t* __restrict first = first_ghost_.data();
#pragma omp parallel
  {
    const std::size_t nt = static_cast<std::size_t>(omp_get_num_threads());
    const std::size_t t = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t b = n * t / nt, e = n * (t + 1) / nt;
    std::int32_t run = 0;
    for (std::size_t i = b; i < e; ++i) {
      GhostChoices ch;
      // Fluid particles, and the wall and body particles (boundary images)
      // when the case asks for them.
      const std::uint8_t k = ps.kind[i];
      const bool source = k == static_cast<std::uint8_t>(Kind::kFluid) ||
                          (boundary_images_ && (k == static_cast<std::uint8_t>(Kind::kWall) ||
                                                k == static_cast<std::uint8_t>(Kind::kBody)));
      run += source ? ghostChoices(ps, i, ch) : 0;
      first[i + 1] = run;
    }
    chunk_ghosts_[t] = run;
#pragma omp barrier
    std::int32_t before = 0;
    for (std::size_t u = 0; u < t; ++u) before += chunk_ghosts_[u];
    if (before != 0)
      for (std::size_t i = b; i < e; ++i) first[i + 1] += before;
#pragma omp barrier
#pragma omp single
    ps.resize(n + static_cast<std::size_t>(first[n]));  // (then a barrier)

#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      if (first[i + 1] == first[i]) continue;
      GhostChoices ch;
      ghostChoices(ps, i, ch);
      std::size_t g = n + static_cast<std::size_t>(first[i]);
      std::array<int, kDim> pick{};
      while (true) {
        int d = 0;
        while (d < kDim && ++pick[d] == ch.count[d]) pick[d++] = 0;
        if (d == kDim) break;
        Vec r;
        for (int k = 0; k < kDim; ++k) r[k] = ps.r[k][i];
        double offset = 0.0;         // accel.(r' - r) over the mirror moves
        unsigned kin = 0, visc = 0;  // sign flips, bit k = axis k
        for (int k = 0; k < kDim; ++k) {
          const AxisCopy& c = ch.axis[k][pick[k]];
          if (c.op == AxisCopy::kMirror) {
            const double moved = 2.0 * c.plane_or_shift - 2.0 * r[k];
            r[k] += moved;
            offset += accel_[k] * moved;
            // Odd normal velocity for both; a no-slip wall makes the viscous
            // velocity odd in every component (zero on the wall).
            kin ^= 1u << k;
            visc ^= c.no_slip ? (1u << kDim) - 1u : 1u << k;
          } else if (c.op == AxisCopy::kShift) {
            r[k] += c.plane_or_shift;
          }
        }
        for (int k = 0; k < kDim; ++k) {
          ps.r[k][g] = r[k];
          ps.v[k][g] = (kin >> k) & 1u ? -ps.v[k][i] : ps.v[k][i];
          ps.a[k][g] = 0.0;
        }
        const double p = ps.p[i] + ps.rho[i] * offset;
        ps.p[g] = p;
        ps.offset[g] = offset;
        ps.drho[g] = 0.0;
        ps.m[g] = ps.m[i];
        ps.mu[g] = ps.mu[i];
        ps.material[g] = ps.material[i];
        if (ps.kind[i] == static_cast<std::uint8_t>(Kind::kFluid)) {
          ps.flips[g] = static_cast<std::uint8_t>(kin | (visc << kDim));
          ps.rho[g] = offset == 0.0 ? ps.rho[i] : eos[ps.material[i]].density(p);
          ps.kind[g] = static_cast<std::uint8_t>(Kind::kGhost);
        } else {
          // An image of a boundary particle: the free-slip velocity (v)
          // mirrored like a fluid velocity, the no-slip one (a) like a viscous
          // one; the source's volume (rho, m) and no-slip flag (bit 0), its
          // flips above it. These are the source's values of last step's
          // boundary update; refreshBoundaryImages() copies this step's.
          for (int k = 0; k < kDim; ++k) ps.a[k][g] = (visc >> k) & 1u ? -ps.a[k][i] : ps.a[k][i];
          ps.flips[g] = static_cast<std::uint8_t>((ps.flips[i] & 1u) | kin << 1 |
                                                  visc << (1 + kDim));
          ps.rho[g] = ps.rho[i];
          ps.kind[g] = static_cast<std::uint8_t>(Kind::kBoundaryImage);
        }
        ps.aux[g] = static_cast<std::int32_t>(i);
        ps.id[g] = ps.id[i];
        ++g;
      }
    }
  }
}

void Box::refreshGhosts(ParticleSet& ps, const std::vector<Eos>& eos) const {
  const std::size_t n = ps.size();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kGhost)) continue;
    const std::size_t s = static_cast<std::size_t>(ps.aux[i]);
    const double off = ps.offset[i];
    ps.p[i] = ps.p[s] + ps.rho[s] * off;
    ps.rho[i] = off == 0.0 ? ps.rho[s] : eos[ps.material[s]].density(ps.p[i]);
    const unsigned visc = ps.flips[i] >> kDim;
    for (int k = 0; k < kDim; ++k) ps.v[k][i] = (visc >> k) & 1u ? -ps.v[k][s] : ps.v[k][s];
  }
}

void Box::refreshBoundaryImages(ParticleSet& ps) const {
  if (!boundary_images_) return;
  const std::size_t n = ps.size();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (ps.kind[i] != static_cast<std::uint8_t>(Kind::kBoundaryImage)) continue;
    const std::size_t s = static_cast<std::size_t>(ps.aux[i]);
    const unsigned kin = (ps.flips[i] >> 1) & ((1u << kDim) - 1u);
    const unsigned visc = ps.flips[i] >> (1 + kDim);
    ps.p[i] = ps.p[s] + ps.rho[s] * ps.offset[i];
    ps.rho[i] = ps.rho[s];
    ps.m[i] = ps.m[s];
    ps.mu[i] = ps.mu[s];
    ps.flips[i] = static_cast<std::uint8_t>((ps.flips[i] & ~1u) | (ps.flips[s] & 1u));
    for (int k = 0; k < kDim; ++k) {
      ps.v[k][i] = (kin >> k) & 1u ? -ps.v[k][s] : ps.v[k][s];
      ps.a[k][i] = (visc >> k) & 1u ? -ps.a[k][s] : ps.a[k][s];
    }
  }
}

void Box::refreshGhostViscosity(ParticleSet& ps) const {
  const std::size_t n = ps.size();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (ps.kind[i] == static_cast<std::uint8_t>(Kind::kGhost))
      ps.mu[i] = ps.mu[static_cast<std::size_t>(ps.aux[i])];
  }
}

}  // namespace slidewave
