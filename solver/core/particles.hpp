#pragma once
// Structure-of-arrays particle state. Real particles (fluid and fixed wall
// particles) and the ghosts of one step (mirror images and periodic copies)
// share these arrays; ghosts are rebuilt every step.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/dimension.hpp"

namespace slidewave {

enum class Kind : std::uint8_t {
  kFluid = 0,
  kWall = 1,           // fixed boundary particle along a terrain polyline
  kGhost = 2,          // image or periodic copy of a fluid particle, this step only
  kBody = 3,           // particle of a rigid body, moving with it (bodies/rigid_bodies.hpp)
  kBoundaryImage = 4,  // image of a wall or body particle through a box wall, this step only
  kDropped = 5,        // a ghost of last step or a removed particle: dropped by the next sort
};

// Wall and body particles are boundaries: their pressure and velocities are
// set from the fluid around them, they are never integrated themselves.
// One shift and mask (this test sits in the pair loops).
inline bool isBoundaryKind(std::uint8_t k) {
  constexpr unsigned kMask = (1u << static_cast<unsigned>(Kind::kWall)) |
                             (1u << static_cast<unsigned>(Kind::kBody)) |
                             (1u << static_cast<unsigned>(Kind::kBoundaryImage));
  return (kMask >> k) & 1u;
}
// Ghosts (of fluid or boundary particles) exist for one step only: never
// stored in snapshots or checkpoints.
inline bool isGhostKind(std::uint8_t k) {
  return k == static_cast<std::uint8_t>(Kind::kGhost) ||
         k == static_cast<std::uint8_t>(Kind::kBoundaryImage);
}

struct ParticleSet {
  std::array<std::vector<double>, kDim> r;  // position, m
  std::array<std::vector<double>, kDim> v;  // velocity, m/s
  std::array<std::vector<double>, kDim> a;  // acceleration, m/s2
  std::vector<double> rho;                  // density, kg/m3
  std::vector<double> drho;                 // D rho / Dt, eq. (8) plus diffusion
  std::vector<double> p;                    // pressure, Pa, from eq. (9)
  std::vector<double> m;                    // mass, kg per metre of width in 2D
  std::vector<double> mu;                   // dynamic viscosity used by eq. (5), Pa s
  // kGhost, kBoundaryImage: accel.(r_ghost - r_source) over its mirror moves, so that its
  // pressure is p_source + rho_source * offset (hydrostatic extrapolation).
  std::vector<double> offset;
  // kGhost: per-axis sign flips taking the source velocity to the
  // ghost's; bits 0..kDim-1 for the kinematic velocity (continuity, a
  // free-slip mirror), bits kDim..2kDim-1 for the viscous one (no-slip walls
  // reverse the tangential part too). kWall, kBody: 1 = no slip.
  // kBoundaryImage: bit 0 its source's no-slip flag, the flips above it
  // (kinematic from bit 1, viscous from bit 1 + kDim).
  std::vector<std::uint8_t> flips;
  std::vector<std::uint8_t> kind;
  std::vector<std::uint8_t> material;
  // kWall: index into the wall table; kBody: into the body-particle table;
  // kGhost: its source; kFluid: unused.
  std::vector<std::int32_t> aux;
  std::vector<std::uint64_t> id;

  std::size_t size() const { return rho.size(); }
  void reserve(std::size_t n);
  void resize(std::size_t n);
  // Copies particle `from` onto slot `to` (all fields).
  void copy(std::size_t from, std::size_t to);
  // Reorders all fields so that new slot k holds old slot order[k] (slots
  // not in `order` are dropped) and points every ghost's aux at its
  // source's new slot (a ghost's source must be kept). `new_of_old` is
  // scratch for the inverse map. Uses `scratch`, which must have the same
  // capacity, to stay allocation-free.
  void permute(const std::vector<std::int32_t>& order, ParticleSet& scratch,
               std::vector<std::int32_t>& new_of_old);

  template <class Fn>
  void forEachArray(Fn&& fn) {
    for (auto& c : r) fn(c);
    for (auto& c : v) fn(c);
    for (auto& c : a) fn(c);
    fn(rho);
    fn(drho);
    fn(p);
    fn(m);
    fn(mu);
    fn(offset);
    fn(flips);
    fn(kind);
    fn(material);
    fn(aux);
    fn(id);
  }
};

}  // namespace slidewave
