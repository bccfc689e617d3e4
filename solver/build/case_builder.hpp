#pragma once
// Turns a Case into particles: fluid regions filled on a regular lattice of
// step dx, wall particles along terrain polylines, hydrostatic initial
// pressure and density, and the particles of the rigid bodies (the fluid
// fill leaves their shapes out).
#include <functional>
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
};

// Calls fn(i, k) for every lattice point (cell centre lo + (i + 1/2, k + 1/2) dx
// of the case's domain) inside `polygon` that is at least dx/2 from every
// terrain line: the points buildCase fills.
void forLatticePointsIn(const Case& c, const std::vector<Vec>& polygon,
                        const std::function<void(long, long)>& fn);

// Speed of sound of eq. (9): the case's value, or the automatic choice
// described in Numerics::sound_speed.
double chooseSoundSpeed(const Case& c);

// Throws std::invalid_argument for a case the builder cannot honour; the
// scenario layer validates first, so this is a programming error.
BuiltCase buildCase(const Case& c);

}  // namespace slidewave
