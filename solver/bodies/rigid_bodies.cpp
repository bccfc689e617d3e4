#include "bodies/rigid_bodies.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "build/geometry.hpp"

namespace slidewave {
namespace {

// 2D cross product and rotation.
double cross(const Vec& a, const Vec& b) { return a[0] * b[1] - a[1] * b[0]; }
Vec rotate(const Vec& v, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  Vec out;
  out << c * v[0] - s * v[1], s * v[0] + c * v[1];
  return out;
}
// omega x r for an angular velocity about the out-of-plane axis.
Vec perp(double omega, const Vec& r) {
  Vec out;
  out << -omega * r[1], omega * r[0];
  return out;
}

// The vertices of a rectangle or polygon, counter-clockwise.
std::vector<Vec> shapeVertices(const BodyShape& s) {
  std::vector<Vec> v;
  if (s.kind == ShapeKind::kRectangle) {
    const double hw = 0.5 * s.width, hh = 0.5 * s.height;
    for (const auto& [a, b] : {std::pair{-hw, -hh}, {hw, -hh}, {hw, hh}, {-hw, hh}}) {
      Vec p;
      p << a, b;
      v.push_back(s.center + rotate(p, s.angle));
    }
  } else {
    v = s.polygon;
    if (signedArea2(v) < 0.0) std::reverse(v.begin(), v.end());
  }
  return v;
}

// The bounding box of the first `count` shapes.
void shapeBounds(const std::vector<BodyShape>& shapes, std::size_t count, Vec& lo, Vec& hi) {
  lo = Vec::Constant(std::numeric_limits<double>::infinity());
  hi = -lo;
  for (std::size_t k = 0; k < count; ++k) {
    const BodyShape& s = shapes[k];
    if (s.kind == ShapeKind::kCircle) {
      lo = lo.cwiseMin(s.center - Vec::Constant(s.radius));
      hi = hi.cwiseMax(s.center + Vec::Constant(s.radius));
    } else {
      for (const Vec& q : shapeVertices(s)) {
        lo = lo.cwiseMin(q);
        hi = hi.cwiseMax(q);
      }
    }
  }
}

// Lattice points (cell centres lo + (i + 1/2, k + 1/2) dx) within `margin`
// cells of the bounding box of the first `count` shapes whose signed
// distance to their union is below `below`, row by row; with the outward
// normal of the nearest shape.
struct LatticePoint {
  Vec p, normal;
  double sd;
  long i, k;
};
std::vector<LatticePoint> latticePointsNear(const std::vector<BodyShape>& shapes, std::size_t count,
                                            const Vec& lattice_lo, double dx, long margin,
                                            double below) {
  Vec lo, hi;
  shapeBounds(shapes, count, lo, hi);
  const long i0 = static_cast<long>(std::floor((lo[0] - lattice_lo[0]) / dx)) - margin;
  const long i1 = static_cast<long>(std::ceil((hi[0] - lattice_lo[0]) / dx)) + margin;
  const long k0 = static_cast<long>(std::floor((lo[1] - lattice_lo[1]) / dx)) - margin;
  const long k1 = static_cast<long>(std::ceil((hi[1] - lattice_lo[1]) / dx)) + margin;
  std::vector<LatticePoint> out;
  for (long k = k0; k <= k1; ++k) {
    for (long i = i0; i <= i1; ++i) {
      Vec p;
      p << lattice_lo[0] + (i + 0.5) * dx, lattice_lo[1] + (k + 0.5) * dx;
      double best = std::numeric_limits<double>::infinity();
      Vec n = Vec::Unit(kVertical);
      for (std::size_t m = 0; m < count; ++m) {
        Vec ns;
        const double d = shapeSignedDistance(shapes[m], p, &ns);
        if (d < best) {
          best = d;
          n = ns;
        }
      }
      if (best < below) out.push_back({p, n, best, i, k});
    }
  }
  return out;
}

struct MassProps {
  double area = 0.0;
  Vec centroid = Vec::Zero();
  double second_moment = 0.0;  // of area about the centroid, m^4 per m
};

MassProps shapeMassProps(const BodyShape& s) {
  MassProps m;
  if (s.kind == ShapeKind::kCircle) {
    m.area = M_PI * s.radius * s.radius;
    m.centroid = s.center;
    m.second_moment = 0.5 * m.area * s.radius * s.radius;
    return m;
  }
  // Polygon formulas, with vertices relative to the first for precision.
  const std::vector<Vec> v = shapeVertices(s);
  const Vec o = v.front();
  double a2 = 0.0, jo = 0.0;
  Vec c = Vec::Zero();
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Vec p = v[i] - o, q = v[(i + 1) % v.size()] - o;
    const double w = cross(p, q);
    a2 += w;
    c += w * (p + q);
    jo += w * (p.squaredNorm() + p.dot(q) + q.squaredNorm());
  }
  m.area = 0.5 * a2;
  const Vec cr = c / (3.0 * a2);
  m.centroid = o + cr;
  m.second_moment = jo / 12.0 - m.area * cr.squaredNorm();
  return m;
}

// Boundary particles of strategy 1 for one shape: rows at (k + 1/2) dx
// inside the surface, about dx apart along it, each with the outward normal
// of its row.
void sampleBoundary(const BodyShape& s, double dx, int layers, std::vector<Vec>& pos,
                    std::vector<Vec>& normal) {
  if (s.kind == ShapeKind::kCircle) {
    for (int k = 0; k < layers; ++k) {
      const double r = s.radius - (k + 0.5) * dx;
      if (r <= 0.0) break;
      const int n = std::max(1, static_cast<int>(std::lround(2.0 * M_PI * r / dx)));
      for (int i = 0; i < n; ++i) {
        const double t = 2.0 * M_PI * i / n;
        Vec u;
        u << std::cos(t), std::sin(t);
        pos.push_back(s.center + r * u);
        normal.push_back(u);
      }
    }
    return;
  }
  const std::vector<Vec> v = shapeVertices(s);
  const std::size_t nv = v.size();
  // Outward edge normals (counter-clockwise vertices: the outside is on the right).
  std::vector<Vec> en(nv);
  for (std::size_t i = 0; i < nv; ++i) {
    const Vec t = (v[(i + 1) % nv] - v[i]).normalized();
    en[i] << t[1], -t[0];
  }
  for (int k = 0; k < layers; ++k) {
    const double d = (k + 0.5) * dx;
    // Inset polygon: each vertex moves along its bisector so that both
    // edges move inwards by d.
    std::vector<Vec> w(nv);
    for (std::size_t i = 0; i < nv; ++i) {
      const Vec& n1 = en[(i + nv - 1) % nv];
      const Vec& n2 = en[i];
      w[i] = v[i] - d * (n1 + n2) / (1.0 + n1.dot(n2));
    }
    if (signedArea2(w) <= 0.0) break;
    // An edge that turned round means the inset has collapsed there.
    bool collapsed = false;
    for (std::size_t i = 0; i < nv; ++i)
      collapsed = collapsed || (w[(i + 1) % nv] - w[i]).dot(v[(i + 1) % nv] - v[i]) <= 0.0;
    if (collapsed) break;
    for (std::size_t i = 0; i < nv; ++i) {
      const Vec a = w[i], b = w[(i + 1) % nv];
      const int n = std::max(1, static_cast<int>(std::lround((b - a).norm() / dx)));
      for (int m = 0; m < n; ++m) {
        pos.push_back(a + (b - a) * (static_cast<double>(m) / n));
        normal.push_back(m == 0 ? (en[(i + nv - 1) % nv] + en[i]).normalized() : en[i]);
      }
    }
  }
}

}  // namespace

std::vector<Vec> shapeOutline(const BodyShape& s, int circle_points) {
  if (s.kind != ShapeKind::kCircle) return shapeVertices(s);
  std::vector<Vec> out;
  for (int m = 0; m < circle_points; ++m) {
    const double t = 2.0 * M_PI * m / circle_points;
    out.push_back(s.center + s.radius * Vec(std::cos(t), std::sin(t)));
  }
  return out;
}

double shapeArea(const BodyShape& s) { return shapeMassProps(s).area; }

namespace {

// Signed distance from p to a circle or a polygon (negative inside) and the
// outward normal of the nearest surface point.
double circleSignedDistance(const Vec& centre, double radius, const Vec& p, Vec& normal) {
  const Vec d = p - centre;
  const double r = d.norm();
  normal = r > 0.0 ? Vec(d / r) : Vec(Vec::Unit(kVertical));
  return r - radius;
}

double polygonSignedDistance(const std::vector<Vec>& v, const Vec& p, Vec& normal) {
  double best = std::numeric_limits<double>::infinity();
  Vec nearest = v.front();
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Vec a = v[i], ab = v[(i + 1) % v.size()] - a;
    const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    const Vec q = a + t * ab;
    const double dd = (p - q).squaredNorm();
    if (dd < best) {
      best = dd;
      nearest = q;
    }
  }
  const bool inside = pointInPolygon(p, v);
  const double dist = std::sqrt(best);
  normal =
      dist > 0.0 ? Vec((inside ? nearest - p : p - nearest) / dist) : Vec(Vec::Unit(kVertical));
  return inside ? -dist : dist;
}

// The contact of negative gap deepest into the other side, or null.
template <class C>
const C* deepestOf(const std::vector<C>& contacts) {
  const C* deepest = nullptr;
  for (const C& ct : contacts)
    if (ct.gap < 0.0 && (!deepest || ct.gap < deepest->gap)) deepest = &ct;
  return deepest;
}

}  // namespace

double shapeSignedDistance(const BodyShape& s, const Vec& p, Vec* normal) {
  Vec n;
  const double d = s.kind == ShapeKind::kCircle ? circleSignedDistance(s.center, s.radius, p, n)
                                                : polygonSignedDistance(shapeVertices(s), p, n);
  if (normal) *normal = n;
  return d;
}

void RigidBodies::build(const Case& c, double h, ParticleSet& ps, std::uint64_t& next_id) {
  dx_ = c.numerics.dx;
  spec_ = c.bodies;
  lattice_lo_ = c.domain.lo;
  info_.clear();
  state_.clear();
  geom_.clear();
  outer_.clear();
  const double dx = dx_;
  const int auto_layers = static_cast<int>(std::ceil(2.0 * h / dx - 1e-9));
  for (const RigidBody& b : c.bodies) {
    if (b.shapes.empty()) throw std::invalid_argument("RigidBodies: body without a shape");
    BodyInfo inf;
    inf.name = b.name;
    inf.axis = b.axis.norm() > 0.0 ? Vec(b.axis.normalized()) : Vec(Vec::Zero());
    inf.fix_rotation = b.fix_rotation;
    inf.first = local_.size();
    std::vector<Vec> pos, nor;
    Vec com = Vec::Zero();
    if (b.model == BodyModel::kBoundary) {
      const BodyShape& s = b.shapes.front();
      sampleBoundary(s, dx, b.layers > 0 ? b.layers : auto_layers, pos, nor);
      const MassProps mp = shapeMassProps(s);
      inf.mass = b.density * mp.area;
      inf.inertia = b.density * mp.second_moment;
      com = mp.centroid;
    } else {
      // Lattice points of the case (cell centres, like the fluid's) inside
      // the union of the shapes.
      for (const LatticePoint& q :
           latticePointsNear(b.shapes, b.shapes.size(), c.domain.lo, dx, 1, 0.0)) {
        pos.push_back(q.p);
        nor.push_back(q.normal);
      }
      if (pos.empty()) throw std::invalid_argument("RigidBodies: body smaller than a particle");
      const double mp = b.density * dx * dx;
      for (const Vec& p : pos) com += p;
      com /= static_cast<double>(pos.size());
      inf.mass = mp * static_cast<double>(pos.size());
      double j = 0.0;
      for (const Vec& p : pos) j += mp * ((p - com).squaredNorm() + dx * dx / 6.0);
      inf.inertia = j;
    }
    if (pos.empty()) throw std::invalid_argument("RigidBodies: body too thin for one row");
    inf.count = pos.size();
    for (const Vec& p : pos) inf.reach = std::max(inf.reach, (p - com).norm() + 0.5 * dx);
    const std::size_t b_index = info_.size();
    for (std::size_t k = 0; k < pos.size(); ++k) {
      body_.push_back(static_cast<std::int32_t>(b_index));
      local_.push_back(pos[k] - com);
      local_normal_.push_back(nor[k]);
      const std::size_t g = ps.size();
      ps.resize(g + 1);
      for (int d = 0; d < kDim; ++d) {
        ps.r[d][g] = pos[k][d];
        ps.v[d][g] = 0.0;
        ps.a[d][g] = 0.0;
      }
      ps.rho[g] = c.materials.front().rho0;
      ps.p[g] = 0.0;
      ps.drho[g] = 0.0;
      ps.m[g] = ps.rho[g] * dx * dx;
      ps.mu[g] = 0.0;
      ps.offset[g] = 0.0;
      ps.flips[g] = b.no_slip;
      ps.kind[g] = static_cast<std::uint8_t>(Kind::kBody);
      ps.material[g] = 0;
      ps.aux[g] = static_cast<std::int32_t>(local_.size() - 1);
      ps.id[g] = next_id++;
      motion_.no_slip.push_back(b.no_slip);
    }
    // The shapes in the body frame (angle 0, about the centre of mass), for
    // body-body contacts.
    std::vector<ShapeGeom> geom;
    for (const BodyShape& sh : b.shapes) {
      ShapeGeom g;
      g.circle = sh.kind == ShapeKind::kCircle;
      g.center = sh.center - com;
      g.radius = sh.radius;
      if (!g.circle)
        for (const Vec& v : shapeVertices(sh)) g.vertices.push_back(v - com);
      geom.push_back(std::move(g));
    }
    geom_.push_back(std::move(geom));
    std::vector<std::size_t> outer;
    for (std::size_t k = 0; k < pos.size(); ++k) {
      double d = std::numeric_limits<double>::infinity();
      for (const BodyShape& sh : b.shapes) d = std::min(d, shapeSignedDistance(sh, pos[k]));
      if (d > -dx) outer.push_back(inf.first + k);
    }
    outer_.push_back(std::move(outer));
    BodyState st;
    st.x = com;
    st.v = b.velocity;
    st.omega = b.fix_rotation ? 0.0 : b.spin;
    info_.push_back(inf);
    state_.push_back(st);
  }
  const std::size_t n = local_.size();
  motion_.normal.assign(n, Vec::Zero());
  motion_.velocity.assign(n, Vec::Zero());
  motion_.accel.assign(n, Vec::Zero());
  for (std::size_t b = 0; b < info_.size(); ++b) state_[b].v = constrained(b, state_[b].v);
  updateRotations();
}

void RigidBodies::restore(const std::vector<BodyState>& s) {
  if (s.size() != state_.size())
    throw std::invalid_argument("RigidBodies::restore: the checkpoint has another body count");
  state_ = s;
  updateRotations();
}

std::vector<long long> RigidBodies::initialFootprint(long long stride) const {
  std::vector<long long> keys;
  const double dx = dx_;
  for (const RigidBody& b : spec_) {
    const bool boundary = b.model == BodyModel::kBoundary;
    const std::size_t use = boundary ? 1 : b.shapes.size();
    using Point = LatticePoint;
    std::vector<Point> pts = latticePointsNear(b.shapes, use, lattice_lo_, dx, 2, dx);
    std::size_t take = 0;
    if (boundary) {
      // Nearest inside first. Points at the same distance (a circle centred
      // on the lattice has them in rings of 4 to 16) are ordered so that
      // mirror images about the vertical through the centroid come in
      // pairs, and a ring only partly taken is taken in whole pairs: the hole
      // stays mirror-symmetric and exerts no torque (an asymmetric pick spun
      // a free circle up to 2 rad/s in 2 s).
      const MassProps mp = shapeMassProps(b.shapes.front());
      const double cx = mp.centroid[0];
      auto tie = [&](double sd) { return std::lround(sd / dx * 1e6); };
      auto xoff = [&](const Point& p) { return lattice_lo_[0] + (p.i + 0.5) * dx - cx; };
      std::sort(pts.begin(), pts.end(), [&](const Point& a, const Point& c) {
        if (tie(a.sd) != tie(c.sd)) return a.sd < c.sd;
        const long ma = std::lround(std::abs(xoff(a)) / dx * 1e6),
                   mc = std::lround(std::abs(xoff(c)) / dx * 1e6);
        if (ma != mc) return ma < mc;
        if (a.k != c.k) return a.k < c.k;
        return a.i < c.i;
      });
      const std::size_t target = std::min(
          pts.size(), static_cast<std::size_t>(std::max(0L, std::lround(mp.area / (dx * dx)))));
      while (take < target) {
        std::size_t end = take;
        while (end < pts.size() && tie(pts[end].sd) == tie(pts[take].sd)) ++end;
        if (end <= target) {
          take = end;
          continue;
        }
        // Partly: whole mirror pairs (adjacent after the sort), or a point on the axis.
        std::size_t n = take;
        while (n < end) {
          const bool on_axis = std::abs(xoff(pts[n])) < 1e-9 * dx;
          const std::size_t step = on_axis ? 1 : 2;
          if (n + step > target) break;
          n += step;
        }
        take = n;
        break;
      }
    } else {
      for (const Point& p : pts) take += p.sd < 0.0;
      std::stable_partition(pts.begin(), pts.end(), [](const Point& p) { return p.sd < 0.0; });
    }
    for (std::size_t n = 0; n < take; ++n) keys.push_back(pts[n].k * stride + pts[n].i);
  }
  return keys;
}

Vec RigidBodies::constrained(std::size_t b, const Vec& v) const {
  const Vec& ax = info_[b].axis;
  return ax.squaredNorm() > 0.0 ? Vec(ax * ax.dot(v)) : v;
}

void RigidBodies::updateRotations() {
  rotation_.resize(state_.size());
  for (std::size_t b = 0; b < state_.size(); ++b)
    rotation_[b] = {std::cos(state_[b].angle), std::sin(state_[b].angle)};
}

Vec RigidBodies::turn(std::size_t b, const Vec& v) const {
  const auto [c, s] = rotation_[b];
  Vec out;
  out << c * v[0] - s * v[1], s * v[0] + c * v[1];
  return out;
}

Vec RigidBodies::worldOffset(std::size_t b, std::size_t t) const { return turn(b, local_[t]); }

void RigidBodies::kick(double half_dt) {
  for (std::size_t b = 0; b < state_.size(); ++b) {
    BodyState& s = state_[b];
    s.v += half_dt * s.a;
    if (!info_[b].fix_rotation) s.omega += half_dt * s.alpha;
  }
}

void RigidBodies::drift(double dt) {
  for (BodyState& s : state_) {
    s.x += dt * s.v;
    s.angle += dt * s.omega;
  }
  updateRotations();
}

void RigidBodies::resolveContacts(const Domain& domain, const std::vector<TerrainLine>& terrain,
                                  const Vec& accel, double kick_offset) {
  const double radius = 0.5 * dx_;  // a body particle's half spacing: its surface
  const double tol = 0.05 * dx_;
  before_.resize(info_.size());  // no allocation once sized
  for (std::size_t b = 0; b < info_.size(); ++b)
    before_[b] = {kineticEnergy(b), state_[b].omega, state_[b].v, state_[b].x};
  if (terrain_index_.size() != terrain.size()) {
    terrain_index_.clear();
    // A contact needs signed distance in (-(layers + 1) dx, radius + tol).
    for (const TerrainLine& line : terrain)
      terrain_index_.emplace_back(line.points, std::max(radius + tol, (line.layers + 1) * dx_));
  }
  for (std::size_t b = 0; b < info_.size(); ++b) {
    BodyInfo& inf = info_[b];
    BodyState& s = state_[b];
    // Terrain lines whose bounding box the body's bounding circle reaches.
    near_lines_.clear();
    for (std::size_t l = 0; l < terrain.size(); ++l) {
      Vec lo = terrain[l].points.front(), hi = lo;
      for (const Vec& q : terrain[l].points) {
        lo = lo.cwiseMin(q);
        hi = hi.cwiseMax(q);
      }
      const Vec gap = (lo - s.x).cwiseMax(s.x - hi).cwiseMax(Vec::Zero());
      if (gap.norm() < inf.reach + (terrain[l].layers + 2) * dx_) near_lines_.push_back(l);
    }
    auto gather = [&] {
      contacts_.clear();
      for (std::size_t t = inf.first; t < inf.first + inf.count; ++t) {
        const Vec r = worldOffset(b, t);
        const Vec p = s.x + r;
        for (int d = 0; d < kDim; ++d) {
          const WallKind lo = domain.walls[2 * d], hi = domain.walls[2 * d + 1];
          if (lo == WallKind::kFreeSlip || lo == WallKind::kNoSlip) {
            const double gap = p[d] - domain.lo[d] - radius;
            if (gap < tol) contacts_.push_back({r, Vec::Unit(d), gap});
          }
          if (hi == WallKind::kFreeSlip || hi == WallKind::kNoSlip) {
            const double gap = domain.hi[d] - p[d] - radius;
            if (gap < tol) contacts_.push_back({r, -Vec::Unit(d), gap});
          }
        }
        for (std::size_t l : near_lines_) {
          const TerrainLine& line = terrain[l];
          const LineSide side = terrain_index_[l].side(p);  // sideOfLine within reach
          // Within the wall particles' rows only: further behind is the ground's inside.
          if (!side.within || side.signed_distance >= radius + tol ||
              side.signed_distance < -(line.layers + 1) * dx_)
            continue;
          contacts_.push_back({r, side.normal, side.signed_distance - radius});
        }
      }
    };
    // Positions: push out along the deepest contact's normal, a few passes
    // for corners.
    for (int pass = 0; pass < 4; ++pass) {
      gather();
      const Contact* deepest = deepestOf(contacts_);
      if (!deepest) break;
      Vec shift = -deepest->gap * deepest->n;
      if (inf.axis.squaredNorm() > 0.0) {
        const double an = inf.axis.dot(deepest->n);
        if (std::abs(an) < 1e-9) break;  // the constraint holds it against this wall
        shift = inf.axis * (-deepest->gap / an);
      }
      s.x += shift;
    }
    if (contacts_.empty()) continue;
    // Velocities: inelastic normal impulses that only push (no sticking) and
    // Coulomb friction |J_t| <= mu J_n, accumulated over the contacts and
    // iterated (sequential impulses).
    const double mu = spec_[b].friction;
    std::vector<double>& lambda = lambda_;
    std::vector<double>& tangent = tangent_;
    lambda.assign(contacts_.size(), 0.0);  // no allocation once grown
    tangent.assign(contacts_.size(), 0.0);
    for (int it = 0; it < 30; ++it) {
      double change = 0.0;
      for (std::size_t k = 0; k < contacts_.size(); ++k) {
        const Contact& ct = contacts_[k];
        const double kn = contactInverseMass(b, ct.r, ct.n);
        if (kn <= 0.0) continue;
        const double un = (s.v + perp(s.omega, ct.r)).dot(ct.n);
        const double next = std::max(0.0, lambda[k] - un / kn);
        const double dl = next - lambda[k];
        lambda[k] = next;
        if (dl != 0.0) applyContactImpulse(b, ct.r, ct.n, dl);
        change = std::max(change, std::abs(dl));
        if (mu <= 0.0) continue;
        Vec t;
        t << -ct.n[1], ct.n[0];
        const double kt = contactInverseMass(b, ct.r, t);
        if (kt <= 0.0) continue;
        const double ut = (s.v + perp(s.omega, ct.r)).dot(t);
        const double bound = mu * lambda[k];
        const double nt = std::clamp(tangent[k] - ut / kt, -bound, bound);
        const double dt = nt - tangent[k];
        tangent[k] = nt;
        if (dt != 0.0) applyContactImpulse(b, ct.r, t, dt);
        change = std::max(change, std::abs(dt));
      }
      if (change <= 1e-14 * inf.mass) break;
    }
  }
  if (info_.size() > 1) resolveBodyContacts();
  // The contact work: what the impulses and position corrections change of
  // the energy at whole steps, where it is counted (ProbeSample). An impulse
  // J at the half step changes the half-step kinetic energy by J (v + J / 2M);
  // the whole step's, half a kick of acceleration a away, by J (v -+ a dt/2 +
  // J / 2M): minus before the drift (the kick led to v), plus after it (the
  // closing kick follows; this step's a stands for the next one's, a second
  // order difference): `kick_offset`. Without that term a body resting on the
  // floor, its gravity's half kick stopped at every step, loses M g^2 dt^2 / 2
  // a step.
  for (std::size_t b = 0; b < info_.size(); ++b) {
    BodyState& s = state_[b];
    const BodyInfo& in = info_[b];
    const double kick = in.mass * (s.v - before_[b].v).dot(s.a) +
                        in.inertia * (s.omega - before_[b].omega) * s.alpha;
    // The potential energy's change from the moves alone (not M g z before
    // and after, whose rounding would be that of the body's height).
    const double lift = -in.mass * accel.dot(s.x - before_[b].x);
    s.contact_work += (kineticEnergy(b) - before_[b].kinetic) + lift + kick_offset * kick;
  }
}

double RigidBodies::contactInverseMass(std::size_t b, const Vec& r, const Vec& dir) const {
  const BodyInfo& in = info_[b];
  const double rn = cross(r, dir);
  return constrained(b, dir).dot(dir) / in.mass + (in.fix_rotation ? 0.0 : rn * rn / in.inertia);
}

void RigidBodies::applyContactImpulse(std::size_t b, const Vec& r, const Vec& dir, double dl) {
  BodyState& st = state_[b];
  const BodyInfo& in = info_[b];
  const Vec pj = constrained(b, dir) * dl;
  st.v += pj / in.mass;
  st.contact_impulse += pj;
  if (!in.fix_rotation) st.omega += cross(r, dir) * dl / in.inertia;
}

double RigidBodies::distanceToBody(std::size_t b, const Vec& p, Vec& normal) const {
  if (particleSurface(b)) {
    double best = std::numeric_limits<double>::infinity();
    Vec e_best = Vec::Unit(kVertical);
    for (std::size_t t : outer_[b]) {
      const Vec e = p - (state_[b].x + worldOffset(b, t));
      const double d2 = e.squaredNorm();
      if (d2 < best) {
        best = d2;
        e_best = e;
      }
    }
    const double d = std::sqrt(best);
    normal = d > 0.0 ? Vec(e_best / d) : Vec(Vec::Unit(kVertical));
    return d - 0.5 * dx_;
  }
  // Into the body frame: q = R(-angle) (p - x).
  const auto [c, sn] = rotation_[b];
  const Vec d = p - state_[b].x;
  const Vec q(c * d[0] + sn * d[1], -sn * d[0] + c * d[1]);
  double best = std::numeric_limits<double>::infinity();
  Vec best_n = Vec::Unit(kVertical);
  for (const ShapeGeom& g : geom_[b]) {
    Vec n;
    const double dist = g.circle ? circleSignedDistance(g.center, g.radius, q, n)
                                 : polygonSignedDistance(g.vertices, q, n);
    if (dist < best) {
      best = dist;
      best_n = n;
    }
  }
  normal = turn(b, best_n);
  return best;
}

void RigidBodies::resolveBodyContacts() {
  const double radius = 0.5 * dx_;  // a body particle's half spacing: its surface
  const double tol = 0.05 * dx_;
  for (std::size_t a = 0; a < info_.size(); ++a) {
    for (std::size_t b = a + 1; b < info_.size(); ++b) {
      const BodyInfo &ia = info_[a], &ib = info_[b];
      BodyState &sa = state_[a], &sb = state_[b];
      if ((sa.x - sb.x).norm() > ia.reach + ib.reach + dx_) continue;  // bounding circles apart
      auto gather = [&] {
        pair_contacts_.clear();
        Vec n;
        for (std::size_t t : outer_[a]) {
          const Vec p = sa.x + worldOffset(a, t);
          const double d = distanceToBody(b, p, n) - radius;
          if (d < tol) pair_contacts_.push_back({p - sa.x, p - sb.x, n, d});
        }
        // The other way round only against a boundary body's exact shape:
        // between two particle surfaces the pairs above are all the pairs.
        if (!particleSurface(a) || !particleSurface(b)) {
          for (std::size_t t : outer_[b]) {
            const Vec p = sb.x + worldOffset(b, t);
            const double d = distanceToBody(a, p, n) - radius;
            if (d < tol) pair_contacts_.push_back({p - sa.x, p - sb.x, -n, d});
          }
        }
      };
      // Positions: push apart along the deepest contact's normal, each body
      // by the other's share of the mass.
      const double wa = ib.mass / (ia.mass + ib.mass), wb = ia.mass / (ia.mass + ib.mass);
      for (int pass = 0; pass < 4; ++pass) {
        gather();
        const PairContact* deepest = deepestOf(pair_contacts_);
        if (!deepest) break;
        const Vec shift = -deepest->gap * deepest->n;
        sa.x += constrained(a, shift * wa);
        sb.x -= constrained(b, shift * wb);
      }
      gather();  // lever arms from the positions the impulses act at
      if (pair_contacts_.empty()) continue;
      // Velocities: inelastic normal impulses that only push apart, Coulomb
      // friction with the smaller of the two coefficients, equal and opposite
      // on the two bodies (sequential impulses).
      const double mu = std::min(spec_[a].friction, spec_[b].friction);
      lambda_.assign(pair_contacts_.size(), 0.0);
      tangent_.assign(pair_contacts_.size(), 0.0);
      auto relative = [&](const PairContact& ct) {
        return Vec(sa.v + perp(sa.omega, ct.ra) - sb.v - perp(sb.omega, ct.rb));
      };
      // The sweeps alternate in direction: a face against a face has many
      // impulse distributions that stop the approach, and one-way sweeps
      // settle on a lopsided one that spins two boxes meeting head on.
      const std::size_t nc = pair_contacts_.size();
      for (int it = 0; it < 30; ++it) {
        double change = 0.0;
        for (std::size_t m = 0; m < nc; ++m) {
          const std::size_t k = it % 2 == 0 ? m : nc - 1 - m;
          const PairContact& ct = pair_contacts_[k];
          const double kn = contactInverseMass(a, ct.ra, ct.n) + contactInverseMass(b, ct.rb, ct.n);
          if (kn <= 0.0) continue;
          const double next = std::max(0.0, lambda_[k] - relative(ct).dot(ct.n) / kn);
          const double dl = next - lambda_[k];
          lambda_[k] = next;
          if (dl != 0.0) {
            applyContactImpulse(a, ct.ra, ct.n, dl);
            applyContactImpulse(b, ct.rb, ct.n, -dl);
          }
          change = std::max(change, std::abs(dl));
          if (mu <= 0.0) continue;
          Vec t;
          t << -ct.n[1], ct.n[0];
          const double kt = contactInverseMass(a, ct.ra, t) + contactInverseMass(b, ct.rb, t);
          if (kt <= 0.0) continue;
          const double bound = mu * lambda_[k];
          const double nt = std::clamp(tangent_[k] - relative(ct).dot(t) / kt, -bound, bound);
          const double dt = nt - tangent_[k];
          tangent_[k] = nt;
          if (dt != 0.0) {
            applyContactImpulse(a, ct.ra, t, dt);
            applyContactImpulse(b, ct.rb, t, -dt);
          }
          change = std::max(change, std::abs(dt));
        }
        if (change <= 1e-14 * std::min(ia.mass, ib.mass)) break;
      }
    }
  }
}

void RigidBodies::place(ParticleSet& ps) {
  for (std::size_t t = 0; t < local_.size(); ++t) {
    const std::size_t b = static_cast<std::size_t>(body_[t]);
    const BodyState& s = state_[b];
    const Vec r = worldOffset(b, t);
    motion_.normal[t] = turn(b, local_normal_[t]);
    motion_.velocity[t] = s.v + perp(s.omega, r);
    motion_.accel[t] = s.a + perp(s.alpha, r) - s.omega * s.omega * r;
  }
  const std::size_t n = ps.size();
  const std::uint8_t body_kind = static_cast<std::uint8_t>(Kind::kBody);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (ps.kind[i] != body_kind) continue;
    const std::size_t t = static_cast<std::size_t>(ps.aux[i]);
    const std::size_t b = static_cast<std::size_t>(body_[t]);
    const Vec r = state_[b].x + worldOffset(b, t);
    for (int d = 0; d < kDim; ++d) ps.r[d][i] = r[d];
  }
}

void RigidBodies::computeForces(const ParticleSet& ps, const Vec& accel) {
  for (BodyState& s : state_) {
    s.force.setZero();
    s.torque = 0.0;
  }
  // Serial and in slot order: the sums do not depend on the thread count.
  const std::uint8_t body_kind = static_cast<std::uint8_t>(Kind::kBody);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps.kind[i] != body_kind) continue;
    const std::size_t b = static_cast<std::size_t>(body_[static_cast<std::size_t>(ps.aux[i])]);
    BodyState& s = state_[b];
    Vec f, r;
    f << fx_[i], fz_[i];
    r << ps.r[0][i] - s.x[0], ps.r[kVertical][i] - s.x[kVertical];
    s.force += f;
    s.torque += cross(r, f);
  }
  for (std::size_t b = 0; b < state_.size(); ++b) {
    BodyState& s = state_[b];
    s.a = constrained(b, Vec(s.force / info_[b].mass + accel));
    s.alpha = info_[b].fix_rotation ? 0.0 : s.torque / info_[b].inertia;
  }
}

bool RigidBodies::insideBox(const Domain& domain, std::string* why) const {
  for (std::size_t b = 0; b < info_.size(); ++b) {
    for (std::size_t t = info_[b].first; t < info_[b].first + info_[b].count; ++t) {
      const Vec p = state_[b].x + worldOffset(b, t);
      for (int d = 0; d < kDim; ++d) {
        if (p[d] < domain.lo[d] || p[d] > domain.hi[d] || !std::isfinite(p[d])) {
          if (why) {
            std::ostringstream os;
            os << "body '" << info_[b].name << "' left the domain at (" << state_[b].x[0] << ", "
               << state_[b].x[kVertical] << ")";
            *why = os.str();
          }
          return false;
        }
      }
    }
  }
  return true;
}

double RigidBodies::kineticEnergy(std::size_t b) const {
  const BodyState& s = state_[b];
  return 0.5 * info_[b].mass * s.v.squaredNorm() + 0.5 * info_[b].inertia * s.omega * s.omega;
}

}  // namespace slidewave
