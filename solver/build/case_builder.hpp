#pragma once
// Turns a Case into particles: fluid regions filled on a regular lattice of
// step dx, wall particles along terrain polylines, hydrostatic initial
// pressure and density, and the particles of the rigid bodies (the fluid
// fill leaves their shapes out).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include "bodies/rigid_bodies.hpp"
#include "boundaries/wall_particles.hpp"
#include "core/case.hpp"
#include "core/particles.hpp"
#include "physics/eos.hpp"

namespace slidewave {

struct BuiltCase {
  ParticleSet particles;
  WallTable walls;
  RigidBodies bodies;
  std::vector<Eos> eos;  // per material
  double h = 0.0;
  double sound_speed = 0.0;
  std::size_t fluid_count = 0;
  // The particle ids of each of Case::regions, [begin, end): a region's
  // particles are numbered one after another ({0, 0}: it has none, every
  // lattice point taken by a region before it). The ids survive the sort and
  // checkpoints, so a probe can follow one region's particles
  // (ProbeSettings::front_region).
  std::vector<std::array<std::uint64_t, 2>> region_ids;
};

// Calls fn(i, k) for every lattice point (cell centre lo + (i + 1/2, k + 1/2) dx
// of the case's domain) inside `polygon` and on the open side of every
// terrain line, at any distance: the points buildCase fills.
void forLatticePointsIn(const Case& c, const std::vector<Vec>& polygon,
                        const std::function<void(long, long)>& fn);

// Speed of sound of eq. (9): the case's value, or the automatic choice
// described in Numerics::sound_speed.
double chooseSoundSpeed(const Case& c);

// The largest time step eq. (10) can give this case: its Courant limit with
// the fluid at rest, alpha h / c, and its viscous limit alpha h^2 / (2 nu)
// with the smallest kinematic viscosity the run is sure to meet in each
// material filled into the domain (a Newtonian material's mu / rho0; a
// Bingham-type material's consistency K / rho0, below which its effective
// viscosity of eq. (6) never falls; none for flow index n != 1, whose
// viscosity has no floor). The run's dt is never larger, so t_end / dt() is
// a lower bound of its step count: what the scenario layer checks against
// the server's step limit before a typo (a viscosity in mPa s given as Pa s)
// queues a job that would crawl for years.
struct StepBound {
  double sound_speed = 0.0;  // c of the Courant limit (chooseSoundSpeed)
  double dt_courant = 0.0;
  double dt_viscous = std::numeric_limits<double>::infinity();
  int viscous_material = -1;  // the material that sets dt_viscous; -1 none
  // ViscousUpdate::kAuto takes the implicit update at rest (dt_viscous, the
  // explicit limit, kAutoImplicitOn times below dt_courant or more): dt is
  // then the Courant limit's.
  bool implicit_at_rest = false;
  double dt() const { return implicit_at_rest ? dt_courant : std::min(dt_courant, dt_viscous); }
  bool viscous() const { return !implicit_at_rest && dt_viscous < dt_courant; }
  // The steps the explicit viscous term would need (kAuto's guard against a
  // viscosity off by orders of magnitude, scenario::translate).
  double explicitSteps(double duration) const {
    return std::ceil(duration / std::min(dt_courant, dt_viscous));
  }
  // At least this many steps reach `duration` (numerics.max_steps aside).
  double steps(double duration) const { return std::ceil(duration / dt()); }
};
StepBound stepBound(const Case& c);

// Throws std::invalid_argument for a case the builder cannot honour; the
// scenario layer validates first, so this is a programming error.
BuiltCase buildCase(const Case& c);

}  // namespace slidewave
