#pragma once
// The sides of the computational box: straight walls with image (mirror)
// particles as in the paper, periodic pairs, and open sides.
//
// Image particles (paper, section 2): every fluid particle closer than 2h to a
// wall gets an image reflected through it, with the normal velocity reversed
// (free slip) or the whole velocity reversed (no slip). Beyond the paper, the
// image pressure carries the hydrostatic increment p' = p + rho g.(r' - r),
// the same extrapolation Adami, Hu & Adams (2012) use for wall particles;
// without it the layer next to a bottom wall is under-supported and sinks.
#include <array>
#include <cstdint>
#include <vector>

#include "core/case.hpp"
#include "core/particles.hpp"
#include "physics/eos.hpp"

namespace slidewave {

struct BoxCounters {
  std::int64_t removed = 0;    // left through an open side
  std::int64_t reflected = 0;  // crossed a mirror wall and were put back
  // Fluid found deeper than dx behind a terrain line and put back
  // (TerrainGuard, boundaries/terrain_guard.hpp).
  std::int64_t ground_returns = 0;
  // The particles among them (by id, ground_returned[id] != 0), and how many:
  // one particle held at the guard's plane for a thousand steps (a slide at
  // rest pressed into the wall band of a rough ground) counts a thousand
  // returns but one particle. Sized by Simulation to the largest id + 1.
  std::vector<std::uint8_t> ground_returned;
  std::int64_t ground_returned_particles = 0;
  // Per crest (Box::configure): volume m/rho of the removed particles that
  // left beyond it, so that overtopping counts water that left the domain.
  std::vector<double> removed_beyond;
};

class Box {
 public:
  void configure(const Domain& domain, double support, const Vec& acceleration,
                 const std::vector<Crest>& crests = {});

  // After the drift: marks last step's ghosts kDropped, wraps periodic
  // sides, reflects particles that crossed a mirror wall back inside and
  // marks those past an open side kDropped (counted as removed). The next
  // CellGrid::sort drops the marked slots, keeping the survivors' relative
  // order: one parallel permutation instead of a serial compaction.
  void enforce(ParticleSet& ps, BoxCounters& counters) const;
  // Per slot, 1 where the last enforce() removed the particle (left through
  // an open side), until the next sort; its size is the slot count then.
  const std::vector<std::uint8_t>& leaving() const { return leaving_; }

  // Appends this step's ghosts (images and periodic copies) of the fluid
  // particles, with density, pressure and kinematic velocity from their source.
  void addGhosts(ParticleSet& ps, const std::vector<Eos>& eos);

  // Copies density and pressure from the sources again (after the density
  // update of a step) and gives the ghosts their viscous velocity: the
  // continuity pass sees every wall as free slip (only the normal velocity
  // matters there), the viscous term sees no-slip walls as no slip
  // (Adami, Hu & Adams 2012 do the same for wall particles).
  void refreshGhosts(ParticleSet& ps, const std::vector<Eos>& eos) const;

  // Gives the boundary images their sources' values of the boundary update
  // just made (pressure extrapolated by the offset as for a ghost, volume,
  // no-slip flag, both velocities mirrored): without it they would keep
  // those of the last step's update for the whole step. Nothing to do unless
  // setBoundaryImages(true).
  void refreshBoundaryImages(ParticleSet& ps) const;

  // Copies the effective viscosity of non-Newtonian sources to their ghosts.
  void refreshGhostViscosity(ParticleSet& ps) const;

  const Domain& domain() const { return domain_; }
  // Also images of wall and body particles (kind kBoundaryImage), so that a
  // body touching an image wall, or terrain reaching one, has its mirror
  // image beyond it like the fluid has. Off by default.
  void setBoundaryImages(bool on) { boundary_images_ = on; }

 private:
  // One way a particle can be copied along one axis.
  struct AxisCopy {
    enum Op : std::uint8_t { kIdentity, kMirror, kShift } op = kIdentity;
    double plane_or_shift = 0.0;  // mirror plane position, or periodic shift
    bool no_slip = false;
  };
  // Up to three choices per axis: itself, a copy through the low side, a
  // copy through the high side (both only for boxes narrower than 4h).
  struct GhostChoices {
    std::array<std::array<AxisCopy, 3>, kDim> axis{};
    std::array<int, kDim> count{};
  };
  // Fills the per-axis choices of particle i; returns its number of ghosts.
  int ghostChoices(const ParticleSet& ps, std::size_t i, GhostChoices& out) const;

  Domain domain_;
  std::vector<Crest> crests_;
  double support_ = 0.0;
  Vec accel_ = Vec::Zero();
  std::vector<std::int32_t> first_ghost_;   // prefix sum of ghosts per particle
  std::vector<std::int32_t> chunk_ghosts_;  // per thread, during addGhosts()
  bool boundary_images_ = false;
  mutable std::vector<std::uint8_t> leaving_;  // enforce()'s per-slot marks, kept to not allocate
};

}  // namespace slidewave
