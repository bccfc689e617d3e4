#pragma once
// Rigid masses in the fluid: the paper's two strategies (section 2) on one
// mechanism.
//
//  strategy 1, BodyModel::kBoundary: an analytic shape (circle, rectangle,
//    convex polygon) whose surface is a moving boundary made of `layers` rows
//    of boundary particles that follow the surface at dx/2, 3dx/2, ... inside
//    it; mass and moment of inertia of the exact shape.
//  strategy 2, BodyModel::kParticles: any union of shapes filled with
//    particles on the fluid's lattice (no gap, no overlap at the start);
//    mass and inertia are the particles' sums.
//
// In both, the body's particles are boundary particles in the SPH sums: the
// fluid sees them with a pressure extrapolated from itself and a velocity
// that imposes free slip (the paper) or no slip relative to the moving
// surface (Adami, Hu & Adams 2012, moving walls; boundaries/wall_particles.hpp).
// The body moves by Newton-Euler for
//   M dV/dt = F + M g,   I dw/dt = T,
//   F = - sum_{j in body} sum_{i fluid} m_i a_ij,   T = sum_j (r_j - X) x F_j,
// a_ij the pair acceleration of eq. (4) that body particle j gives fluid
// particle i (physics/rates.hpp): the paper's "pressure and tangential
// stresses integrated over the border" in the form that balances momentum
// exactly. Rigidity is exact (rigid-body integration), not the paper's
// internal forces (docs/physics.md says why). Constraints: no rotation, and
// translation along one axis only. Contact with the box's mirror walls and
// terrain lines is a non-penetration projection with inelastic normal
// impulses that only push, and Coulomb friction: no penetration, no sticking.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "build/geometry.hpp"
#include "core/case.hpp"
#include "core/observer.hpp"
#include "core/particles.hpp"

namespace slidewave {

// World-frame kinematics of each body particle this step, indexed by its
// table entry (ParticleSet::aux of a kBody particle), for the boundary update.
struct BodyParticleMotion {
  std::vector<Vec> normal;    // unit, out of the body
  std::vector<Vec> velocity;  // of the body's material point
  std::vector<Vec> accel;     // of the body's material point
  std::vector<std::uint8_t> no_slip;
  std::size_t size() const { return normal.size(); }
};

// Mass properties and the particles of one body.
struct BodyInfo {
  std::string name;
  double mass = 0.0;     // kg per metre of width
  double inertia = 0.0;  // about the centre of mass, kg m2 per m
  Vec axis = Vec::Zero();
  bool fix_rotation = false;
  std::size_t first = 0, count = 0;  // its entries in the body-particle table
  double reach = 0.0;                // radius of its bounding circle about the centre of mass, m
};

class RigidBodies {
 public:
  // Appends the particles of every body of `c` to `ps` (ids from next_id)
  // and sets the initial states. dx and h are the case's.
  void build(const Case& c, double h, ParticleSet& ps, std::uint64_t& next_id);

  bool empty() const { return info_.empty(); }
  std::size_t size() const { return info_.size(); }
  const std::vector<BodyInfo>& info() const { return info_; }
  const std::vector<BodyState>& states() const { return state_; }
  void restore(const std::vector<BodyState>& s);
  const BodyParticleMotion& motion() const { return motion_; }

  // The lattice points (cell centres lo + (i + 1/2, k + 1/2) dx of the
  // case's domain, as key k * stride + i) the bodies cover at the start: the
  // case builder leaves them out of the fluid. A particle body covers its own
  // particles' points. A boundary body covers the round(area / dx^2) points
  // nearest inside its surface, so that the hole in the fluid has the
  // body's exact area: the points merely inside a circle of 8 spacings
  // radius are 3.4 % more, and that circle, of the water's density, rose at
  // 3 cm/s.
  std::vector<long long> initialFootprint(long long stride) const;

  // Velocity Verlet halves of the body motion; constraints applied.
  void kick(double half_dt);
  void drift(double dt);
  // After the drift: pushes each body out of the box's mirror walls and the
  // terrain lines and removes its approaching normal velocity at the contacts;
  // then the same between bodies that touch (resolveBodyContacts).
  // `accel` is gravity plus body force; `kick_offset` how far in time the
  // whole step's velocity is from the one resolved: -dt/2 before the drift
  // (the opening kick led to it), +dt/2 after it (the closing kick follows),
  // for the contact work (BodyState::contact_work).
  void resolveContacts(const Domain& domain, const std::vector<TerrainLine>& terrain,
                       const Vec& accel, double kick_offset);
  // Puts the body particles at their bodies' positions and fills motion().
  void place(ParticleSet& ps);
  // Per-slot buffers for the fluid's force on each body particle, for n
  // slots: the acceleration pass fills them (computeAccelerations).
  std::pair<double*, double*> reactionBuffers(std::size_t n) {
    fx_.resize(n);
    fz_.resize(n);
    return {fx_.data(), fz_.data()};
  }
  // The fluid's force and torque on each body from those buffers, then the
  // accelerations (with `accel`, gravity plus body force).
  void computeForces(const ParticleSet& ps, const Vec& accel);
  // False (and which body in *why) if a body particle left the box: a body
  // may not leave through an open side.
  bool insideBox(const Domain& domain, std::string* why) const;
  // Kinetic energy of body b (translation and rotation), J per metre.
  double kineticEnergy(std::size_t b) const;

 private:
  Vec constrained(std::size_t b, const Vec& v) const;
  Vec worldOffset(std::size_t b, std::size_t t) const;  // R(angle) local_[t]
  Vec turn(std::size_t b, const Vec& v) const;          // R(angle of body b) v
  void updateRotations();                               // after every change of an angle

  double dx_ = 0.0;
  std::vector<BodyInfo> info_;
  std::vector<BodyState> state_;
  std::vector<std::pair<double, double>> rotation_;  // cos, sin of each body's angle
  std::vector<RigidBody> spec_;                      // the bodies as given, for initialFootprint
  Vec lattice_lo_ = Vec::Zero();
  // Body-particle table: body, offset from the centre of mass and outward
  // normal in the body frame (angle 0).
  std::vector<std::int32_t> body_;
  std::vector<Vec> local_, local_normal_;
  BodyParticleMotion motion_;
  std::vector<double> fx_, fz_;  // per slot, this step's reaction on body particles
  struct Contact {
    Vec r;  // from the centre of mass
    Vec n;  // into the fluid side
    double gap;
  };
  // Body-body contacts: each particle of one body against the exact shapes
  // of the other (and the other way round), with the same projection and
  // sequential impulses as at walls, the impulses equal and opposite.
  void resolveBodyContacts();
  // Contact impulse dl along dir at r (from the centre of mass) on body b,
  // constraints applied, and the inverse effective mass it meets there.
  double contactInverseMass(std::size_t b, const Vec& r, const Vec& dir) const;
  void applyContactImpulse(std::size_t b, const Vec& r, const Vec& dir, double dl);
  // Signed distance (negative inside) from world point p to body b's
  // surface, and its outward normal (world frame) there. The surface of a
  // boundary body is its exact shape; that of a particle body the extent of
  // its particles (each dx/2 around its centre), as at the walls.
  double distanceToBody(std::size_t b, const Vec& p, Vec& normal) const;
  struct ShapeGeom {
    bool circle = false;
    Vec center = Vec::Zero();  // circle, about the body's initial centre of mass
    double radius = 0.0;
    std::vector<Vec> vertices;  // polygon, counter-clockwise or clockwise, same frame
  };
  std::vector<std::vector<ShapeGeom>> geom_;  // per body, in the body frame
  // Per body, its particles within dx of its surface (table indices): the
  // only ones that can touch another body.
  std::vector<std::vector<std::size_t>> outer_;
  bool particleSurface(std::size_t b) const { return spec_[b].model == BodyModel::kParticles; }
  struct PairContact {
    Vec ra, rb;  // from each centre of mass
    Vec n;       // from body b towards body a
    double gap;
  };
  std::vector<PairContact> pair_contacts_;
  std::vector<Contact> contacts_;
  std::vector<double> lambda_, tangent_;  // accumulated normal and friction impulses per contact
  // Each body's state before this contact resolution, for its contact work.
  struct Before {
    double kinetic = 0.0, omega = 0.0;
    Vec v = Vec::Zero(), x = Vec::Zero();
  };
  std::vector<Before> before_;
  std::vector<std::size_t> near_lines_;  // terrain lines a body can touch this step
  // The terrain lines indexed for the points within contact reach (built at
  // the first contact resolution: the terrain does not change in a run).
  std::vector<NearLine> terrain_index_;
};

// Signed distance from p to a shape (negative inside) and the outward
// normal of its nearest surface point.
double shapeSignedDistance(const BodyShape& s, const Vec& p, Vec* normal = nullptr);
// A shape's outline: its vertices counter-clockwise, or `circle_points`
// points on a circle; and its area.
std::vector<Vec> shapeOutline(const BodyShape& s, int circle_points = 16);
double shapeArea(const BodyShape& s);

}  // namespace slidewave
