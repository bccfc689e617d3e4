#include "scenario/scenario.hpp"

#include <google/protobuf/util/json_util.h>
#include <google/protobuf/util/message_differencer.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "bodies/rigid_bodies.hpp"
#include "build/case_builder.hpp"
#include "build/geometry.hpp"
#include "build/reservoir.hpp"

namespace slidewave::scenario {
namespace {

// Accepted ranges of a rheology law's parameters (eq. 6), shared by a
// material's own law and by the basal law of controlled slip.
constexpr double kMaxYieldStress = 1e7;  // Pa
constexpr double kMaxConsistency = 1e7;  // Pa s^n
constexpr double kMinFlowIndex = 0.1, kMaxFlowIndex = 2.0;
constexpr double kMaxViscosityCap = 1e12;  // Pa s

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string at(const std::string& base, std::size_t i) {
  return base + "[" + std::to_string(i) + "]";
}

class Checker {
 public:
  explicit Checker(std::vector<FieldError>& errors) : errors_(errors) {}
  void fail(const std::string& field, const std::string& message) {
    errors_.push_back({field, message, false});
  }
  void overLimit(const std::string& field, const std::string& message) {
    errors_.push_back({field, message, true});
  }
  // lo < v <= hi (open below) or lo <= v <= hi.
  bool range(const std::string& field, double v, double lo, double hi, bool open_lo = false) {
    const bool ok = std::isfinite(v) && (open_lo ? v > lo : v >= lo) && v <= hi;
    if (!ok) {
      fail(field, "is " + num(v) + ", must be in " + (open_lo ? "(" : "[") + num(lo) + ", " +
                      num(hi) + "]");
    }
    return ok;
  }
  bool finite(const std::string& field, double v) {
    if (std::isfinite(v)) return true;
    fail(field, "must be a finite number");
    return false;
  }

 private:
  std::vector<FieldError>& errors_;
};

Vec toVec(const v1::Point& p) { return Vec(p.x(), p.z()); }

// probes.stop_when: each limit names a probe of the scenario (by the name a
// job summary gives it) and a finite elevation; a stretch lies in the domain.
void translateStopWhen(const v1::StopWhen& sw, const ProbeInfo& names, Case& c, bool domain_ok,
                       Checker& chk) {
  auto probeIndex = [&](const std::string& f, const std::string& probe,
                        const std::vector<std::string>& known, const char* what) {
    for (std::size_t k = 0; k < known.size(); ++k)
      if (known[k] == probe) return static_cast<int>(k);
    std::string list;
    for (const std::string& n : known) list += (list.empty() ? "" : ", ") + ("'" + n + "'");
    chk.fail(f + ".probe", "'" + probe + "' is not the name of a " + what + " of probes (" +
                               (list.empty() ? std::string("it has none") : list) + ")");
    return -1;
  };
  for (int i = 0; i < sw.runup_above_size(); ++i) {
    const std::string f = at("probes.stop_when.runup_above", i);
    const int k = probeIndex(f, sw.runup_above(i).probe(), names.runup, "run-up probe");
    if (chk.finite(f + ".elevation", sw.runup_above(i).elevation()) && k >= 0)
      c.probes.stop.runup.push_back({k, sw.runup_above(i).elevation()});
  }
  for (int i = 0; i < sw.gauge_above_size(); ++i) {
    const std::string f = at("probes.stop_when.gauge_above", i);
    const int k = probeIndex(f, sw.gauge_above(i).probe(), names.gauges, "gauge");
    if (chk.finite(f + ".elevation", sw.gauge_above(i).elevation()) && k >= 0)
      c.probes.stop.gauges.push_back({k, sw.gauge_above(i).elevation()});
  }
  // The envelope's columns run along the x of the frame of gravity: with the
  // default gravity the domain's x.
  const bool along_x = c.numerics.gravity[0] == 0.0;
  for (int i = 0; i < sw.water_above_size(); ++i) {
    const std::string f = at("probes.stop_when.water_above", i);
    const v1::StretchLimit& w = sw.water_above(i);
    bool ok = chk.finite(f + ".elevation", w.elevation());
    if (domain_ok && along_x) {
      ok = chk.range(f + ".x1", w.x1(), c.domain.lo[0], c.domain.hi[0]) && ok;
      ok = chk.range(f + ".x2", w.x2(), c.domain.lo[0], c.domain.hi[0]) && ok;
    } else {
      ok = chk.finite(f + ".x1", w.x1()) && ok;
      ok = chk.finite(f + ".x2", w.x2()) && ok;
    }
    if (ok && w.x2() < w.x1()) {
      chk.fail(f + ".x2", "is " + num(w.x2()) + ", must be >= x1 (" + num(w.x1()) + ")");
      ok = false;
    }
    if (ok) c.probes.stop.water.push_back({w.x1(), w.x2(), w.elevation()});
  }
  for (int i = 0; i < sw.overtopping_above_size(); ++i) {
    const std::string f = at("probes.stop_when.overtopping_above", i);
    const v1::VolumeLimit& v = sw.overtopping_above(i);
    const int k = probeIndex(f, v.probe(), names.crests, "crest");
    const bool ok = std::isfinite(v.volume()) && v.volume() >= 0.0;
    if (!ok)
      chk.fail(f + ".volume", "is " + num(v.volume()) + ", must be a finite volume >= 0 (m2/m)");
    if (ok && k >= 0) c.probes.stop.overtopping.push_back({k, v.volume()});
  }
}

// The x of the valley floor of a ground profile: the middle of its lowest
// stretch (the points at its lowest elevation and the segments between them,
// from the first to the last such point).
double valleyFloorX(const std::vector<Vec>& ground) {
  double zmin = std::numeric_limits<double>::infinity();
  for (const Vec& p : ground) zmin = std::min(zmin, p[kVertical]);
  double first = std::numeric_limits<double>::quiet_NaN(), last = first;
  for (const Vec& p : ground)
    if (p[kVertical] == zmin) {
      if (std::isnan(first)) first = p[0];
      last = p[0];
    }
  return 0.5 * (first + last);
}

// A side of the domain. WALL_CONTROLLED_SLIP (a terrain condition) and
// values this build does not know (a newer client's, sent in binary) are
// refused, naming the side, not taken for the default.
WallKind toWall(v1::Wall w, WallKind dflt, const std::string& field, Checker& chk) {
  switch (w) {
    case v1::WALL_UNSPECIFIED:
      return dflt;
    case v1::WALL_OPEN:
      return WallKind::kOpen;
    case v1::WALL_FREE_SLIP:
      return WallKind::kFreeSlip;
    case v1::WALL_NO_SLIP:
      return WallKind::kNoSlip;
    case v1::WALL_PERIODIC:
      return WallKind::kPeriodic;
    default:
      chk.fail(field, "must be WALL_OPEN, WALL_FREE_SLIP, WALL_NO_SLIP or WALL_PERIODIC (" +
                          std::to_string(static_cast<int>(w)) + " given)");
      return dflt;
  }
}

// Whether p lies in the domain (within slack). A NaN coordinate is not
// inside: the test is for inclusion, as NaN compares false either way
// (before 2026-12-25 it tested for exclusion, and a terrain point whose z was
// "NaN" in a case file passed, to fail the run's set-up with "cannot create
// std::vector larger than max_size()").
bool inside(const Vec& p, const Domain& d, double slack = 0.0) {
  for (int k = 0; k < kDim; ++k)
    if (!(p[k] >= d.lo[k] - slack && p[k] <= d.hi[k] + slack)) return false;
  return true;
}

// What is wrong with a point of a case that must lie in the domain (not
// checked when `d` is null): "must be finite", "lies outside the domain", or
// nothing ("").
std::string pointFault(const Vec& p, const Domain* d, double slack = 0.0) {
  for (int k = 0; k < kDim; ++k)
    if (!std::isfinite(p[k])) return "must be finite";
  if (d && !inside(p, *d, slack)) return "lies outside the domain";
  return "";
}

// Material.wall_stress: the basal layer of controlled slip, its unset
// fields taken from the material's rheology (`out.rheology`, already read).
void translateWallStress(const v1::Material& m, Material& out, const std::string& f, Checker& chk) {
  const std::string fw = f + ".wall_stress";
  const bool controlled = out.terrain == TerrainContact::kControlledSlip;
  if (!controlled) {
    if (m.has_wall_stress())
      chk.fail(fw, "is used only with terrain_condition WALL_CONTROLLED_SLIP");
    return;
  }
  if (!m.has_wall_stress()) {
    chk.fail(fw + ".layer_thickness", "is required with terrain_condition WALL_CONTROLLED_SLIP");
    return;
  }
  const v1::WallStress& w = m.wall_stress();
  WallStress& o = out.wall_stress;
  if (chk.range(fw + ".layer_thickness", w.layer_thickness(), 0.0, 1e3, true))
    o.layer_thickness = w.layer_thickness();
  const Rheology& mat = out.rheology;
  const bool newtonian = mat.kind == RheologyKind::kNewtonian;
  Rheology& law = o.law;
  // Papanastasiou only if the material is; the layer's law is otherwise
  // Herschel-Bulkley (a Newtonian layer is one with no yield stress).
  law.kind = mat.kind == RheologyKind::kPapanastasiou ? RheologyKind::kPapanastasiou
                                                      : RheologyKind::kHerschelBulkley;
  law.yield_stress = newtonian ? 0.0 : mat.yield_stress;
  law.consistency = newtonian ? out.viscosity : mat.consistency;
  law.flow_index = newtonian ? 1.0 : mat.flow_index;
  if (w.has_yield_stress() &&
      chk.range(fw + ".yield_stress", w.yield_stress(), 0.0, kMaxYieldStress))
    law.yield_stress = w.yield_stress();
  if (w.has_consistency() &&
      chk.range(fw + ".consistency", w.consistency(), 0.0, kMaxConsistency, true))
    law.consistency = w.consistency();
  if (!(law.consistency > 0.0))
    chk.fail(fw + ".consistency", "must be set (> 0) for a material of zero viscosity");
  if (w.has_flow_index() &&
      chk.range(fw + ".flow_index", w.flow_index(), kMinFlowIndex, kMaxFlowIndex))
    law.flow_index = w.flow_index();
  law.max_viscosity = newtonian || w.has_consistency() ? 0.0 : mat.max_viscosity;
  if (w.has_max_viscosity() &&
      chk.range(fw + ".max_viscosity", w.max_viscosity(), law.consistency, kMaxViscosityCap))
    law.max_viscosity = w.max_viscosity();
  law.regularisation = w.has_yield_stress() ? 0.0 : mat.regularisation;
}

// WALL_FREE_SLIP (the default) or WALL_NO_SLIP of a terrain line.
WallKind lineSlip(v1::Wall w, const std::string& field, Checker& chk) {
  switch (w) {
    case v1::WALL_UNSPECIFIED:
    case v1::WALL_FREE_SLIP:
      return WallKind::kFreeSlip;
    case v1::WALL_NO_SLIP:
      return WallKind::kNoSlip;
    default:
      chk.fail(field, "must be WALL_FREE_SLIP or WALL_NO_SLIP");
      return WallKind::kFreeSlip;
  }
}

Vec checkedVelocity(const v1::Point& v, const std::string& field, Checker& chk) {
  if (chk.finite(field + ".x", v.x()) && chk.finite(field + ".z", v.z())) return toVec(v);
  return Vec::Zero();
}

// A FluidBody's solitary wave (`f` names the body): checks its fields and
// gives the region the wave and a polygon whose top is the wave's surface,
// sampled every dx / 4.
void solitaryWave(const v1::FluidBody& b, const std::string& f, const Numerics& nu,
                  const Domain& domain, bool domain_ok, Checker& chk, FluidRegion& reg) {
  const v1::SolitaryWave& w = b.solitary_wave();
  const std::string fw = f + ".solitary_wave";
  if (!b.has_rectangle()) {
    chk.fail(fw, "needs a rectangle body (its top is the still water, its bottom the bed)");
    return;
  }
  if (reg.velocity != Vec::Zero())
    chk.fail(f + ".velocity", "must be zero with a solitary_wave (the wave sets the velocities)");
  if (nu.gravity[0] != 0.0 || !(nu.gravity[kVertical] < 0.0))
    chk.fail(fw, "needs gravity along -z (numerics.gravity is (" + num(nu.gravity[0]) + ", " +
                     num(nu.gravity[kVertical]) + "))");
  const Vec lo = toVec(b.rectangle().lower()), hi = toVec(b.rectangle().upper());
  const double depth = hi[kVertical] - lo[kVertical];
  if (!(depth > 0.0) || !(hi[0] > lo[0]) || !(nu.dx > 0.0)) return;  // reported elsewhere
  if ((hi[0] - lo[0]) / nu.dx > 4e6) {
    chk.fail(fw, "the rectangle is more than 4e6 spacings (numerics.dx) long");
    return;
  }
  bool ok = std::isfinite(w.height()) && w.height() > 0.0 && w.height() <= 0.6 * depth;
  if (!ok)
    chk.fail(fw + ".height", "is " + num(w.height()) + ", must be in (0, " + num(0.6 * depth) +
                                 "] (0.6 x the rectangle's height, the still-water depth)");
  ok = chk.range(fw + ".crest_x", w.crest_x(), lo[0], hi[0]) && ok;
  if (!ok) return;
  if (domain_ok && hi[kVertical] + w.height() > domain.hi[kVertical])
    chk.fail(fw + ".height", "the crest at " + num(hi[kVertical] + w.height()) +
                                 " m rises above the domain's top (" + num(domain.hi[kVertical]) +
                                 " m)");
  SolitaryWave& sw = reg.wave;
  sw.height = w.height();
  sw.depth = depth;
  sw.bed = lo[kVertical];
  sw.crest_x = w.crest_x();
  sw.direction = w.towards_negative() ? -1 : 1;
  reg.polygon = {lo, Vec(hi[0], lo[kVertical])};
  const double step = nu.dx / 4.0;
  const long n = std::max(1L, static_cast<long>(std::ceil((hi[0] - lo[0]) / step)));
  for (long i = n; i >= 0; --i) {
    const double x = lo[0] + (hi[0] - lo[0]) * static_cast<double>(i) / static_cast<double>(n);
    reg.polygon.push_back(Vec(x, hi[kVertical] + sw.eta(x)));
  }
}

// The vertices of a body's polygon (`field` names it), each inside the
// domain (unless domain is null), the polygon simple and with area. Returns
// false, with the errors reported, when it is not.
bool checkedPolygon(const v1::Polygon& poly, const std::string& field, const Domain* domain,
                    Checker& chk, std::vector<Vec>& out) {
  const auto& vs = poly.vertices();
  out.clear();
  if (vs.size() < 3) {
    chk.fail(field, "needs at least 3 vertices, has " + std::to_string(vs.size()));
    return false;
  }
  bool ok = true;
  for (int k = 0; k < vs.size(); ++k) {
    out.push_back(toVec(vs[k]));
    const std::string fault = pointFault(out.back(), domain);
    if (!fault.empty()) {
      chk.fail(at(field, k), fault);
      ok = false;
    }
  }
  if (!ok) return false;  // (the tests below need finite points)
  if (selfIntersects(out, true)) {
    chk.fail(field, "the polygon intersects itself");
    return false;
  }
  if (std::abs(signedArea2(out)) == 0.0) {
    chk.fail(field, "the polygon has no area");
    return false;
  }
  return ok;
}

std::vector<Vec> groundOf(const v1::Site& site) {
  std::vector<Vec> g;
  for (const v1::Point& p : site.ground()) g.push_back(toVec(p));
  return g;
}

// Rows of wall particles a terrain line gets unless it says: ceil(2 h / dx),
// at least 3 (3 at the default h = 1.5 dx, 4 at 2, 6 at 3). A fluid particle
// dx/2 from the line reaches row k at k dx, so ceil(2h/dx) - 1 rows cover its
// support and the last is a row of margin for fluid pressed closer, as the
// old fixed 3 had at 1.5 dx; with 3 at h = 3 dx water leaked through the
// ground (Scenario.WaterStaysInATerrainContainerWithAWideKernel).
int defaultWallLayers(double h_over_dx) {
  const double rows = std::ceil(2.0 * h_over_dx - 1e-9);
  return std::max(3, std::min(8, static_cast<int>(rows)));
}

// The derived domain of a site: the bounding box of the ground and of the
// slides (layers at a generous thickness estimate), with room below and at
// the sides for the wall layers, and above for the wave.
void deriveSiteDomain(const v1::Scenario& s, double dx, double h_over_dx, Domain& dom) {
  const std::vector<Vec> ground = groundOf(s.site());
  if (ground.empty()) return;
  Vec lo = ground.front(), hi = lo;
  auto grow = [&](const Vec& p) {
    if (!std::isfinite(p[0]) || !std::isfinite(p[1])) return;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (const Vec& p : ground) grow(p);
  for (const v1::Landslide& ls : s.landslides()) {
    if (ls.has_polygon()) {
      for (const v1::Point& p : ls.polygon().vertices()) grow(toVec(p));
    } else if (ls.has_layer()) {
      const v1::SlopeLayer& l = ls.layer();
      for (const v1::Bank& b : s.site().banks()) {
        if (b.name() != l.bank() || b.first_point() < 0 || b.last_point() <= b.first_point() ||
            b.last_point() >= static_cast<int>(ground.size()) || !(l.width() > 0.0))
          continue;
        std::string err;
        const auto stretch =
            bankStretch(ground, b.first_point(), b.last_point(), l.z_bottom(), l.z_top(), err);
        if (stretch.points.size() < 2) continue;
        const double t = 1.5 * l.volume() / l.width() / stretch.length() + 2.0 * dx;
        if (std::isfinite(t))
          for (const Vec& p : layerPolygon(stretch, t)) grow(p);
      }
    }
  }
  const int layers =
      s.site().ground_layers() > 0 ? s.site().ground_layers() : defaultWallLayers(h_over_dx);
  const double side = (layers + 4) * dx;
  const double relief = hi[1] - lo[1];
  dom.lo = lo - Vec(side, side);
  dom.hi = hi + Vec(side, std::max(0.25 * relief, 10.0 * dx));
  // Align the lattice so that the still-water level is a cell boundary:
  // the water then fills exactly up to it.
  const double level = s.site().water_level();
  if (std::isfinite(level) && level > dom.lo[1])
    dom.lo[1] = level - std::ceil((level - dom.lo[1]) / dx) * dx;
}

// Fills the case from the site; returns the area of water and slides.
// lattice_ok false: the domain's lattice is over the limit (the scenario is
// refused already) and is not walked to fit slide layers.
double translateSite(const v1::Scenario& s, const std::map<std::string, int>& materials,
                     bool lattice_ok, Checker& chk, Case& c,
                     std::map<std::string, std::vector<Vec>>& bank_lines) {
  const v1::Site& site = s.site();
  const std::vector<Vec> ground = groundOf(site);
  const double dx = c.numerics.dx;
  bool ok = true;
  if (ground.size() < 3) {
    chk.fail("site.ground", "needs at least 3 points, has " + std::to_string(ground.size()));
    return 0.0;
  }
  for (std::size_t k = 0; k < ground.size(); ++k) {
    const std::string f = at("site.ground", k);
    if (!std::isfinite(ground[k][0]) || !std::isfinite(ground[k][1])) {
      chk.fail(f, "must be finite");
      ok = false;
    } else if (!inside(ground[k], c.domain)) {
      chk.fail(f, "lies outside the domain");
      ok = false;
    } else if (k > 0 && (ground[k] - ground[k - 1]).norm() == 0.0) {
      chk.fail(f, "repeats the previous point");
      ok = false;
    }
  }
  if (ok && selfIntersects(ground, false)) {
    chk.fail("site.ground", "the profile intersects itself");
    ok = false;
  }
  if (ok && !(ground.back()[0] > ground.front()[0])) {
    // Fluid is on the left of travel: a profile drawn right to left would
    // put the wall particles on the water's side.
    chk.fail("site.ground", "must run left to right (x of the last point " + num(ground.back()[0]) +
                                " is not greater than the first's " + num(ground.front()[0]) + ")");
    ok = false;
  }
  if (!ok) return 0.0;

  TerrainLine line;
  line.points = ground;
  line.slip = lineSlip(site.ground_condition(), "site.ground_condition", chk);
  line.layers = defaultWallLayers(c.numerics.h_over_dx);
  if (site.ground_layers() != 0 && chk.range("site.ground_layers", site.ground_layers(), 1, 8))
    line.layers = site.ground_layers();
  c.terrain.push_back(line);

  for (int b = 0; b < site.banks_size(); ++b) {
    const v1::Bank& bk = site.banks(b);
    const std::string f = at("site.banks", b);
    if (bk.name().empty()) chk.fail(f + ".name", "must not be empty");
    if (bank_lines.count(bk.name())) chk.fail(f + ".name", "'" + bk.name() + "' is used twice");
    const int n = static_cast<int>(ground.size());
    if (bk.first_point() < 0 || bk.first_point() >= n - 1) {
      chk.fail(f + ".first_point", "is " + std::to_string(bk.first_point()) + ", must be in [0, " +
                                       std::to_string(n - 2) + "]");
    } else if (bk.last_point() <= bk.first_point() || bk.last_point() >= n) {
      chk.fail(f + ".last_point", "is " + std::to_string(bk.last_point()) + ", must be in [" +
                                      std::to_string(bk.first_point() + 1) + ", " +
                                      std::to_string(n - 1) + "]");
    } else {
      bank_lines[bk.name()] =
          std::vector<Vec>(ground.begin() + bk.first_point(), ground.begin() + bk.last_point() + 1);
    }
  }

  double area = 0.0;
  double gx0 = ground.front()[0], gx1 = gx0;  // the ground's x range
  for (const Vec& p : ground) {
    gx0 = std::min(gx0, p[0]);
    gx1 = std::max(gx1, p[0]);
  }
  // Slides first: the water fills around them.
  for (int i = 0; i < s.landslides_size(); ++i) {
    const v1::Landslide& ls = s.landslides(i);
    const std::string f = at("landslides", i);
    FluidRegion reg;
    if (auto it = materials.find(ls.material()); it != materials.end()) {
      reg.material = it->second;
    } else {
      chk.fail(f + ".material", "'" + ls.material() + "' is not the name of a material");
    }
    reg.velocity = checkedVelocity(ls.velocity(), f + ".velocity", chk);
    if (ls.has_polygon()) {
      if (!checkedPolygon(ls.polygon(), f + ".polygon.vertices", &c.domain, chk, reg.polygon))
        continue;
      // Over the ground: the derived domain grows to hold the slide, so a
      // vertex typed 1000 times too far (scripts/fuzz-cases: x = 3141 m on a
      // 25 m flume) would otherwise make a slide kilometres long hanging over
      // nothing, half a million particles that fall out of the domain.
      bool over = true;
      for (std::size_t k = 0; k < reg.polygon.size(); ++k) {
        const double x = reg.polygon[k][0];
        if (x >= gx0 && x <= gx1) continue;
        chk.fail(at(f + ".polygon.vertices", k),
                 "is at x = " + num(x) + " m, beyond the ground's x range [" + num(gx0) + ", " +
                     num(gx1) + "] m (site.ground): a slide must lie over the ground");
        over = false;
      }
      if (!over) continue;
      area += 0.5 * std::abs(signedArea2(reg.polygon));
      if (c.probes.front_material < 0) {
        // The front of the first slide (as for a layer, below; before
        // 2026-12-23, third session, a polygon slide's front followed every
        // fluid towards +x: the water's, not the slide's). Its way is that of
        // its initial velocity, or without one towards the valley floor (the
        // middle of the lowest stretch of ground) from its centroid.
        c.probes.front_material = reg.material;
        c.probes.front_region = static_cast<int>(c.regions.size());  // pushed below
        double cx = 0.0;
        for (const Vec& p : reg.polygon) cx += p[0];
        cx /= static_cast<double>(reg.polygon.size());
        c.probes.front_negative =
            reg.velocity[0] != 0.0 ? reg.velocity[0] < 0.0 : cx > valleyFloorX(ground);
      }
    } else if (ls.has_layer()) {
      const v1::SlopeLayer& l = ls.layer();
      const std::string fl = f + ".layer";
      auto it = bank_lines.find(l.bank());
      int bank_index = -1;
      for (int b = 0; b < site.banks_size(); ++b)
        if (site.banks(b).name() == l.bank()) bank_index = b;
      if (it == bank_lines.end() || bank_index < 0) {
        chk.fail(fl + ".bank", "'" + l.bank() + "' is not the name of a site bank");
        continue;
      }
      const bool v_ok = chk.range(fl + ".volume", l.volume(), 0.0, 1e12, true);
      const bool w_ok = chk.range(fl + ".width", l.width(), 0.0, 1e6, true);
      if (!(l.z_top() > l.z_bottom())) {
        chk.fail(fl + ".z_top", "must be above z_bottom (" + num(l.z_bottom()) + ")");
        continue;
      }
      if (!v_ok || !w_ok) continue;
      std::string err;
      const v1::Bank& bk = site.banks(bank_index);
      const BankStretch stretch =
          bankStretch(ground, bk.first_point(), bk.last_point(), l.z_bottom(), l.z_top(), err);
      if (stretch.points.size() < 2) {
        chk.fail(fl, err);
        continue;
      }
      const double want = l.volume() / l.width();
      const double len = stretch.length();
      if (want < 100.0 * dx * dx) {
        chk.fail(fl + ".volume", "gives a cross-section of " + num(want) +
                                     " m2, fewer than 100 particles at numerics.dx = " + num(dx) +
                                     "; needs at least " + num(100.0 * dx * dx * l.width()) +
                                     " m3");
        continue;
      }
      if (want / len > 0.5 * len) {
        chk.fail(fl + ".volume", "does not fit on the bank: a layer " + num(want / len) +
                                     " m thick on a stretch " + num(len) +
                                     " m long; at most half the length (" +
                                     num(0.5 * len * len * l.width()) + " m3)");
        continue;
      }
      if (!lattice_ok) {
        area += want;
        continue;
      }
      const LayerFit fit = fitLayer(c, stretch, want);
      bool inside_all = true;
      for (const Vec& p : fit.polygon) inside_all = inside_all && inside(p, c.domain);
      if (!inside_all) {
        chk.fail(fl, "the layer (" + num(fit.thickness) + " m thick) reaches outside the domain");
        continue;
      }
      if (std::abs(fit.area - want) > 0.01 * want) {
        chk.fail(fl + ".volume", "cannot be matched within 1 % at numerics.dx = " + num(dx));
        continue;
      }
      reg.polygon = fit.polygon;
      area += fit.area;
      if (c.probes.front_material < 0) {
        // The front of the first slide, downhill along its bank.
        c.probes.front_material = reg.material;
        c.probes.front_region = static_cast<int>(c.regions.size());  // pushed below
        const Vec& a = stretch.points.front();
        const Vec& z = stretch.points.back();
        c.probes.front_negative = z[0] > a[0] ? z[1] > a[1] : z[1] < a[1];
      }
    } else {
      chk.fail(f, "needs a shape: polygon or layer");
      continue;
    }
    c.regions.push_back(reg);
  }

  // The water.
  FluidRegion water;
  if (site.water_material().empty()) {
    water.material = 0;
  } else if (auto it = materials.find(site.water_material()); it != materials.end()) {
    water.material = it->second;
  } else {
    chk.fail("site.water_material",
             "'" + site.water_material() + "' is not the name of a material");
  }
  // The surface envelope reads the water, not a slide's own top.
  c.probes.surface_material = water.material;
  // Dams: crests with an elevation, each a solid 2 x layers spacings thick
  // downstream of its x, bounded by two faces with a band of wall particles
  // each (the bands meet in the middle), so that the fluid on either side
  // sees its own face's wall particles only and water that overtops the dam
  // runs down its downstream face. Until 2026-12-24 a dam was one line with
  // one band: the guard put water that had run down the far face back
  // upstream (TerrainGuard).
  struct Dam {
    const v1::Crest* crest;
    double zg, xb, zb;  // the ground at x; the downstream face's x and ground
  };
  std::vector<Dam> dams;
  const double thick = 2.0 * line.layers * dx;
  for (int i = 0; i < s.probes().crests_size(); ++i) {
    const v1::Crest& cr = s.probes().crests(i);
    if (!cr.has_elevation()) continue;
    const std::string f = at("probes.crests", i);
    const double zg = elevationAt(ground, cr.x());
    if (!std::isfinite(zg)) {
      chk.fail(f + ".x", "is " + num(cr.x()) + ", outside the ground's x range");
      continue;
    }
    if (!(cr.elevation() > site.water_level()) || !(cr.elevation() > zg + 2.0 * dx)) {
      chk.fail(f + ".elevation", "is " + num(cr.elevation()) +
                                     " m, must be above site.water_level (" +
                                     num(site.water_level()) +
                                     " m) and 2 numerics.dx above the "
                                     "ground there (" +
                                     num(zg) + " m)");
      continue;
    }
    if (!inside(Vec(cr.x(), cr.elevation()), c.domain)) {
      chk.fail(f + ".elevation", "reaches outside the domain");
      continue;
    }
    const double xb = cr.x() + (cr.downstream_negative() ? -thick : thick);
    const double zb = elevationAt(ground, xb);
    if (!std::isfinite(zb) || !inside(Vec(xb, cr.elevation()), c.domain)) {
      chk.fail(f + ".x", "is " + num(cr.x()) + ": the dam, " + num(thick) +
                             " m thick (2 x site.ground_layers x numerics.dx) downstream of it, "
                             "reaches beyond the ground's x range or the domain");
      continue;
    }
    dams.push_back({&cr, zg, xb, zb});
  }
  // The water is held by the ground and by the dams: beyond a dam the ground
  // need not rise above the level (an along-valley section, the valley
  // falling away below the dam; refused as "above the right rim" until
  // 2026-12-24), and it fills only the upstream side.
  std::vector<Vec> held = ground;
  for (const Dam& d : dams)
    held =
        groundHeldByDam(held, d.crest->x(), d.crest->elevation(), !d.crest->downstream_negative());
  std::string err;
  water.polygon = waterPolygon(held, site.water_level(), err);
  if (water.polygon.empty() && !dams.empty()) {
    std::string unheld;
    if (!waterPolygon(ground, site.water_level(), unheld).empty())
      err = "leaves no water upstream of the dam";
  }
  for (const Dam& d : dams) {
    // Each face has its fluid on the left of travel: the upstream face goes
    // up when downstream is +x, the downstream face down.
    TerrainLine face;
    face.layers = line.layers;
    face.slip = line.slip;
    face.solid = thick;
    const double x = d.crest->x(), top = d.crest->elevation();
    const Vec foot(x, d.zg - line.layers * dx), crest(x, top);
    const Vec back_foot(d.xb, d.zb - line.layers * dx), back_crest(d.xb, top);
    const bool up = !d.crest->downstream_negative();
    face.points = up ? std::vector<Vec>{foot, crest} : std::vector<Vec>{crest, foot};
    c.terrain.push_back(face);
    face.points =
        up ? std::vector<Vec>{back_crest, back_foot} : std::vector<Vec>{back_foot, back_crest};
    c.terrain.push_back(face);
  }
  if (!std::isfinite(site.water_level())) {
    chk.fail("site.water_level", "must be a finite number");
  } else if (water.polygon.size() < 3) {
    chk.fail("site.water_level", err);
  } else {
    area += 0.5 * std::abs(signedArea2(water.polygon));
    // After the slides: the water fills around them.
    c.regions.push_back(water);
  }
  // Without a slide nothing has a front: the water's farthest particle is the
  // lake's edge (a rock falling into the lake was reported "front farthest at
  // x = 422 m at t = 0 s" until 2026-12-24).
  if (s.landslides_size() == 0) c.probes.front_region = ProbeSettings::kNoFront;
  return area;
}

// Wall particles have no images: a terrain line must not come within the
// support of a mirror (image) wall, where the fluid would see a hole.
void checkTerrainClearance(const Case& c, Checker& chk, std::size_t user_lines) {
  const double reach = 2.0 * c.numerics.h_over_dx * c.numerics.dx;
  const char* side[] = {"left", "right", "bottom", "top"};
  for (std::size_t t = 0; t < c.terrain.size(); ++t) {
    for (std::size_t k = 0; k < c.terrain[t].points.size(); ++k) {
      const Vec& p = c.terrain[t].points[k];
      for (int w = 0; w < 2 * kDim; ++w) {
        const WallKind kind = c.domain.walls[w];
        if (kind != WallKind::kFreeSlip && kind != WallKind::kNoSlip) continue;
        const int axis = w / 2;
        const double plane = (w % 2) ? c.domain.hi[axis] : c.domain.lo[axis];
        if (std::abs(p[axis] - plane) < reach) {
          chk.fail(t < user_lines
                       ? "terrain[" + std::to_string(t) + "].points[" + std::to_string(k) + "]"
                       : at("site.ground", k),
                   "is within 2h (" + num(reach) + " m) of the domain's " + side[w] +
                       " mirror wall; terrain wall particles have no images, so end the "
                       "terrain at an open side or keep it 2h away");
          return;
        }
      }
    }
  }
}

// The material a probe counts: the named one, else the site's water, else
// every fluid (-1).
int probeMaterial(const v1::Scenario& s, const std::string& name,
                  const std::map<std::string, int>& materials, Checker& chk,
                  const std::string& field) {
  const std::string& want = name.empty() && s.has_site() ? s.site().water_material() : name;
  if (want.empty()) return s.has_site() ? 0 : -1;
  auto it = materials.find(want);
  if (it != materials.end()) return it->second;
  if (!name.empty()) chk.fail(field, "'" + name + "' is not the name of a material");
  return -1;
}

// One shape of a rigid body; false (errors reported) if it is not usable.
bool translateShape(const v1::BodyShape& in, const std::string& f, double dx, bool convex,
                    const Domain* domain, Checker& chk, BodyShape& out) {
  const double min_size = 2.0 * dx;
  auto inDomain = [&](const Vec& lo, const Vec& hi, const std::string& field) {
    if (domain && (!inside(lo, *domain) || !inside(hi, *domain))) {
      chk.fail(field, "must lie inside the domain");
      return false;
    }
    return true;
  };
  if (in.has_circle()) {
    out.kind = ShapeKind::kCircle;
    out.center = toVec(in.circle().center());
    if (!chk.finite(f + ".circle.center.x", out.center[0]) ||
        !chk.finite(f + ".circle.center.z", out.center[1]))
      return false;
    out.radius = in.circle().radius();
    if (!chk.range(f + ".circle.radius", out.radius, min_size, 1e6)) return false;
    const Vec r = Vec::Constant(out.radius);
    return inDomain(out.center - r, out.center + r, f + ".circle");
  }
  if (in.has_box()) {
    const v1::BoxShape& b = in.box();
    out.kind = ShapeKind::kRectangle;
    out.center = toVec(b.center());
    out.width = b.width();
    out.height = b.height();
    out.angle = b.angle();
    bool ok = chk.finite(f + ".box.center.x", out.center[0]) &&
              chk.finite(f + ".box.center.z", out.center[1]);
    ok = chk.range(f + ".box.width", out.width, min_size, 1e6) && ok;
    ok = chk.range(f + ".box.height", out.height, min_size, 1e6) && ok;
    ok = chk.finite(f + ".box.angle", out.angle) && ok;
    if (!ok) return false;
    const double c = std::abs(std::cos(out.angle)), sn = std::abs(std::sin(out.angle));
    const Vec half(0.5 * (c * out.width + sn * out.height),
                   0.5 * (sn * out.width + c * out.height));
    return inDomain(out.center - half, out.center + half, f + ".box");
  }
  if (in.has_polygon()) {
    out.kind = ShapeKind::kPolygon;
    if (!checkedPolygon(in.polygon(), f + ".polygon.vertices", domain, chk, out.polygon))
      return false;
    if (convex) {
      const std::size_t n = out.polygon.size();
      int sign = 0;
      for (std::size_t k = 0; k < n; ++k) {
        const Vec a = out.polygon[(k + 1) % n] - out.polygon[k];
        const Vec b = out.polygon[(k + 2) % n] - out.polygon[(k + 1) % n];
        const double cr = a[0] * b[1] - a[1] * b[0];
        const int sg = cr > 0.0 ? 1 : (cr < 0.0 ? -1 : 0);
        if (sg != 0 && sign != 0 && sg != sign) {
          chk.fail(f + ".polygon.vertices",
                   "must be convex for a BODY_BOUNDARY body (it is not at vertex " +
                       std::to_string((k + 1) % n) + "); use BODY_PARTICLES");
          return false;
        }
        if (sg != 0) sign = sg;
      }
    }
    Vec lo = out.polygon.front(), hi = lo;
    for (const Vec& p : out.polygon) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    if ((hi - lo).minCoeff() < min_size) {
      chk.fail(f + ".polygon.vertices", "spans less than 2 numerics.dx in x or z");
      return false;
    }
    return true;
  }
  chk.fail(f, "needs a shape: circle, box or polygon");
  return false;
}

void translateBodies(const v1::Scenario& s, const Domain* domain, double dx, Checker& chk,
                     Case& c) {
  std::set<std::string> names;
  for (int i = 0; i < s.bodies_size(); ++i) {
    const v1::RigidBody& in = s.bodies(i);
    const std::string f = at("bodies", i);
    RigidBody b;
    b.name = in.name().empty() ? "body" + std::to_string(i) : in.name();
    if (!names.insert(b.name).second) chk.fail(f + ".name", "'" + b.name + "' is used twice");
    switch (in.model()) {
      case v1::BODY_MODEL_UNSPECIFIED:
      case v1::BODY_BOUNDARY:
        b.model = BodyModel::kBoundary;
        break;
      case v1::BODY_PARTICLES:
        b.model = BodyModel::kParticles;
        break;
      default:
        chk.fail(f + ".model", "must be BODY_BOUNDARY or BODY_PARTICLES");
    }
    const bool boundary = b.model == BodyModel::kBoundary;
    if (in.shapes_size() == 0) chk.fail(f + ".shapes", "needs a shape");
    if (boundary && in.shapes_size() > 1)
      chk.fail(f + ".shapes",
               "has " + std::to_string(in.shapes_size()) +
                   "; a BODY_BOUNDARY body has exactly one (use BODY_PARTICLES for a union)");
    for (int k = 0; k < in.shapes_size(); ++k) {
      BodyShape shape;
      if (translateShape(in.shapes(k), at(f + ".shapes", k), dx, boundary, domain, chk, shape))
        b.shapes.push_back(shape);
    }
    chk.range(f + ".density", in.density(), 0.0, 1e5, true);
    b.density = in.density();
    b.velocity = checkedVelocity(in.velocity(), f + ".velocity", chk);
    if (chk.finite(f + ".spin", in.spin())) b.spin = in.spin();
    b.fix_rotation = in.fix_rotation();
    if (b.fix_rotation && b.spin != 0.0) chk.fail(f + ".spin", "must be 0 with fix_rotation");
    b.axis = checkedVelocity(in.axis(), f + ".axis", chk);
    // A direction: only its ratio counts. Scaled so that its largest
    // component is 1 (exact for an axis along x or z), since the solver's
    // normalisation squares it: {"x": -1e308, "z": 1} overflowed to a zero
    // axis and {"z": 1e-200} underflowed to none (2026-12-25).
    if (const double big = b.axis.cwiseAbs().maxCoeff(); big > 0.0) b.axis /= big;
    if (b.axis.norm() > 0.0) {
      const Vec a = b.axis.normalized();
      if ((b.velocity - a * a.dot(b.velocity)).norm() > 1e-12 * std::max(1.0, b.velocity.norm()))
        chk.fail(f + ".velocity", "must be along `axis` (the body moves along it only)");
    }
    const WallKind w = lineSlip(in.surface(), f + ".surface", chk);
    b.no_slip = w == WallKind::kNoSlip;
    // Not starting in the ground: its outline (polygon or box corners, a
    // circle's 16 points) must be on the open side of every terrain line. A
    // body set down on a bank touches it: up to 1e-3 dx behind a line (the
    // rounding of its coordinates) counts as on it, and the first step's
    // contact puts it on the line.
    const double touching = 1e-3 * dx;
    for (std::size_t k = 0; k < b.shapes.size(); ++k) {
      const std::vector<Vec> outline = shapeOutline(b.shapes[k]);
      bool buried = false;
      for (const TerrainLine& line : c.terrain)
        for (const Vec& q : outline) {
          const LineSide side = sideOfLine(q, line.points);
          buried = buried || (side.within && side.signed_distance < -touching &&
                              -side.signed_distance < line.solid);  // beyond a dam: not in it
        }
      if (buried)
        chk.fail(at(f + ".shapes", k),
                 "lies partly in the ground (behind a terrain line by more than 1e-3 numerics.dx)");
    }
    if (in.layers() != 0 && chk.range(f + ".layers", in.layers(), 1, 8)) b.layers = in.layers();
    if (in.has_friction() && chk.range(f + ".friction", in.friction(), 0.0, 2.0))
      b.friction = in.friction();
    c.bodies.push_back(b);
  }
}

// A body at or above the sound speed is outside the weakly compressible
// model (eq. (9) wants the flow well below c: docs/physics.md) and holds the
// time step at alpha h / (c + its speed): a spin of 1e18 rad/s (found by
// scripts/fuzz-cases) queued a run whose steps were 1.5e-21 s. Its speed is
// bounded below without building it: some point of a body is at least half
// its diameter from its centre of mass (two points the diameter apart cannot
// both be nearer), and the diameter is at least the larger side of the
// bounding box of any of its points.
void checkBodySpeeds(const Case& c, Checker& chk) {
  if (c.bodies.empty()) return;
  const double sound = chooseSoundSpeed(c);
  for (std::size_t i = 0; i < c.bodies.size(); ++i) {
    const RigidBody& b = c.bodies[i];
    const std::string f = at("bodies", i);
    // Points of the body: its shapes' vertices, a circle's four extremes.
    Vec lo = Vec::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (const BodyShape& sh : b.shapes) {
      for (const Vec& p : shapeOutline(sh, 4)) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
    }
    const double half = b.shapes.empty() ? 0.0 : 0.5 * (hi - lo).maxCoeff();
    const double speed = b.velocity.norm(), rim = std::abs(b.spin) * half;
    const std::string sound_is = "the sound speed, " + num(sound) +
                                 " m/s (numerics.sound_speed; the model needs the flow well "
                                 "below it, a tenth for accuracy)";
    if (speed >= sound)
      chk.fail(f + ".velocity", "is " + num(speed) + " m/s, at or above " + sound_is);
    if (rim >= sound)
      chk.fail(f + ".spin", "is " + num(b.spin) + " rad/s: a point of the body at least " +
                                num(half) + " m from its centre of mass then moves at " + num(rim) +
                                " m/s or more, at or above " + sound_is);
  }
}

// A scenario whose time step eq. (10) holds so small that the run could not
// end in a lifetime (a viscosity given in mPa s as Pa s, a density in g/cm3
// under a viscosity in Pa s) is refused here, naming the field that sets the
// step, instead of occupying a job slot for years.
void checkStepCount(const Case& c, const Limits& limits, Checker& chk) {
  const Numerics& nu = c.numerics;
  if (nu.max_steps > 0 && static_cast<double>(nu.max_steps) <= limits.max_steps) return;
  const StepBound b = stepBound(c);
  // With the implicit update chosen automatically, a viscosity whose explicit
  // term would need more steps than the limit is still refused: it is more
  // often a unit slip (mPa s as Pa s) than meant, and a user who means it
  // says so with implicit_viscosity true.
  const bool guard = b.implicit_at_rest && nu.viscous_update == ViscousUpdate::kAuto;
  const double steps = guard ? b.explicitSteps(nu.t_end) : b.steps(nu.t_end);
  if (!(steps > limits.max_steps)) return;
  const std::string limit =
      " steps; the limit is " + num(limits.max_steps) + " steps (or set numerics.max_steps" +
      (guard ? ", or numerics.implicit_viscosity true if the viscosity is meant: the viscous "
               "term is then solved for and the limit does not apply)"
             : ")");
  if (b.viscous() || guard) {
    const std::size_t k = static_cast<std::size_t>(b.viscous_material);
    const Material& m = c.materials[k];
    const bool newtonian = m.rheology.kind == RheologyKind::kNewtonian;
    const double mu = newtonian ? m.viscosity : m.rheology.consistency;
    chk.overLimit(at("materials", k) + (newtonian ? ".viscosity" : ".rheology.consistency"),
                  "is " + num(mu) + " Pa s: over the density " + num(m.rho0) +
                      " kg/m3 the viscous limit of eq. (10), alpha h^2 / (2 nu), holds dt at " +
                      num(b.dt_viscous) + " s, and numerics.duration " + num(nu.t_end) +
                      " s needs at least " + num(steps) + limit);
  } else {
    chk.overLimit("numerics.duration", "is " + num(nu.t_end) +
                                           " s: the Courant limit of eq. (10), alpha h / c, holds "
                                           "dt at " +
                                           num(b.dt_courant) + " s at most (c " +
                                           num(b.sound_speed) + " m/s): at least " + num(steps) +
                                           limit);
  }
}

}  // namespace

bool parseJson(const std::string& text, v1::Scenario& out, std::string& error) {
  google::protobuf::util::JsonParseOptions opts;
  opts.ignore_unknown_fields = false;
  const auto status = google::protobuf::util::JsonStringToMessage(text, &out, opts);
  if (status.ok()) return true;
  error = std::string(status.message());
  return false;
}

namespace {

// The differing fields of two scenarios, one per line, `description` aside.
// What the options a scenario leaves out mean is this build's: compared
// pinned, a stored scenario that recorded them (pinDefaults) differs from the
// case file that leaves them out only where the file sets one otherwise.
std::string differences(const v1::Scenario& stored_given, const v1::Scenario& now_given) {
  v1::Scenario stored = stored_given;
  pinDefaults(stored);
  const v1::Scenario now = continuationOf(stored_given, now_given);
  google::protobuf::util::MessageDifferencer diff;
  diff.IgnoreField(v1::Scenario::descriptor()->FindFieldByName("description"));
  // The stop limits change no step of a run, only where it ends: a stopped
  // run is run on (continue_job, --resume, --extend) with them changed or
  // dropped.
  diff.IgnoreField(v1::Probes::descriptor()->FindFieldByName("stop_when"));
  std::string report;
  diff.ReportDifferencesToString(&report);
  if (diff.Compare(stored, now)) return "";
  std::string out, line;
  std::istringstream lines(report);
  while (std::getline(lines, line))
    if (line.rfind("ignored:", 0) != 0) out += line + "\n";  // the description
  return out;
}

}  // namespace

void pinDefaults(v1::Scenario& s) {
  const Numerics d;  // the solver's defaults: one source of them
  v1::Numerics& n = *s.mutable_numerics();
  if (!n.has_h_over_dx()) n.set_h_over_dx(d.h_over_dx);
  if (n.kernel() == v1::KERNEL_UNSPECIFIED)
    n.set_kernel(d.kernel == KernelKind::kCubicSpline ? v1::KERNEL_CUBIC_SPLINE
                                                      : v1::KERNEL_WENDLAND_C2);
  if (!n.has_sound_speed_factor()) n.set_sound_speed_factor(d.sound_speed_factor);
  if (!n.has_alpha()) n.set_alpha(d.alpha);
  if (!n.has_force_coefficient()) n.set_force_coefficient(d.force_coefficient);
  if (n.density_diffusion() == v1::DIFFUSION_UNSPECIFIED)
    n.set_density_diffusion(d.diffusion == DiffusionKind::kNone ? v1::DIFFUSION_NONE
                            : d.diffusion == DiffusionKind::kMolteniColagrossi
                                ? v1::DIFFUSION_MOLTENI_COLAGROSSI
                                : v1::DIFFUSION_FOURTAKAS);
  if (!n.has_delta()) n.set_delta(d.delta);
  if (!n.has_laminar_viscosity()) n.set_laminar_viscosity(d.laminar_viscosity);
  if (!n.has_gravity()) {
    // + 0.0: the default's -0 horizontal (-9.81 times a unit vector) as 0,
    // so that the record and a case file writing 0 are the same.
    n.mutable_gravity()->set_x(d.gravity[0] + 0.0);
    n.mutable_gravity()->set_z(d.gravity[kVertical] + 0.0);
  }
  if (!n.has_max_lost_fraction()) n.set_max_lost_fraction(d.max_lost_fraction);
  if (!n.has_stretch_below_pressure_floor())
    n.set_stretch_below_pressure_floor(d.stretch_below_pressure_floor);
  if (!n.has_lone_particles_take_ambient_pressure())
    n.set_lone_particles_take_ambient_pressure(d.lone_particles_take_ambient_pressure);
}

v1::Scenario continuationOf(const v1::Scenario& stored, const v1::Scenario& now) {
  v1::Scenario out = now;
  // Every option of Numerics that a scenario may leave out (a field declared
  // `optional`, or an enum left UNSPECIFIED), by reflection: one added later
  // is carried over without a change here. (A message field without the
  // keyword, body_force, means zero when left out: not an option.)
  const auto* desc = v1::Numerics::descriptor();
  const auto* refl = v1::Numerics::GetReflection();
  const v1::Numerics& from = stored.numerics();
  v1::Numerics* to = out.mutable_numerics();
  for (int k = 0; k < desc->field_count(); ++k) {
    const auto* f = desc->field(k);
    if (f->is_repeated()) continue;
    const bool enum_unset = f->type() == google::protobuf::FieldDescriptor::TYPE_ENUM &&
                            refl->GetEnumValue(*to, f) == 0;
    if (f->has_optional_keyword() ? refl->HasField(*to, f) || !refl->HasField(from, f)
                                  : !enum_unset || refl->GetEnumValue(from, f) == 0)
      continue;
    if (f->type() == google::protobuf::FieldDescriptor::TYPE_MESSAGE)
      refl->MutableMessage(to, f)->CopyFrom(refl->GetMessage(from, f));
    else if (f->type() == google::protobuf::FieldDescriptor::TYPE_ENUM)
      refl->SetEnumValue(to, f, refl->GetEnumValue(from, f));
    else if (f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE)
      refl->SetDouble(to, f, refl->GetDouble(from, f));
    else if (f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_BOOL)
      refl->SetBool(to, f, refl->GetBool(from, f));
    else if (f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_INT64)
      refl->SetInt64(to, f, refl->GetInt64(from, f));
  }
  pinDefaults(out);
  return out;
}

std::string toJson(const v1::Scenario& s) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  if (!google::protobuf::util::MessageToJsonString(s, &out, options).ok()) out.clear();
  return out;
}

std::string scenarioDifference(const std::string& stored_json, const std::string& json) {
  v1::Scenario stored, now;
  std::string error;
  if (stored_json.empty() || !parseJson(stored_json, stored, error)) return "";
  if (stored.ByteSizeLong() == 0) return "";  // "{}": no case was recorded
  if (!parseJson(json, now, error)) return "the case file does not parse: " + error;
  return differences(stored, now);
}

std::string extensionDifference(const std::string& stored_json, const std::string& json) {
  v1::Scenario stored, now;
  std::string error;
  if (stored_json.empty() || !parseJson(stored_json, stored, error) || stored.ByteSizeLong() == 0)
    return "the result does not record the case it was started with, so there is nothing to "
           "compare the longer case with\n";
  if (!parseJson(json, now, error)) return "the case file does not parse: " + error + "\n";
  return extensionDifference(stored, now);
}

std::string extensionDifference(const v1::Scenario& stored, const v1::Scenario& now,
                                bool unfinished) {
  const double was = stored.numerics().duration(), is = now.numerics().duration();
  if (unfinished && !(is >= was))
    return "numerics.duration: is " + num(is) + " s, must be at least the run's " + num(was) +
           " s to finish it\n";
  if (!unfinished && !(is > was))
    return "numerics.duration: is " + num(is) + " s, must be longer than the run's " + num(was) +
           " s to extend it\n";
  v1::Scenario longer = stored;
  longer.mutable_numerics()->set_duration(now.numerics().duration());
  return differences(longer, now);
}

Translation translate(const v1::Scenario& s, const Limits& limits) {
  Translation t;
  Case& c = t.spec;
  Checker chk(t.errors);
  c.name = s.name().empty() ? "scenario" : s.name();

  // Size limits first: the geometric checks below are quadratic in the
  // number of vertices, and a request must not hold a server thread for long.
  constexpr int kMaxVertices = 10000, kMaxItems = 1000;
  auto tooMany = [&](const std::string& field, int n, int limit) {
    if (n > limit)
      chk.fail(field, "has " + std::to_string(n) + " entries, at most " + std::to_string(limit));
  };
  tooMany("materials", s.materials_size(), 255);
  tooMany("fluids", s.fluids_size(), kMaxItems);
  tooMany("terrain", s.terrain_size(), kMaxItems);
  tooMany("landslides", s.landslides_size(), kMaxItems);
  tooMany("bodies", s.bodies_size(), kMaxItems);
  for (int i = 0; i < s.bodies_size(); ++i) {
    tooMany(at("bodies", i) + ".shapes", s.bodies(i).shapes_size(), kMaxItems);
    for (int k = 0; k < s.bodies(i).shapes_size(); ++k)
      tooMany(at(at("bodies", i) + ".shapes", k) + ".polygon.vertices",
              s.bodies(i).shapes(k).polygon().vertices_size(), kMaxVertices);
  }
  tooMany("site.banks", s.site().banks_size(), kMaxItems);
  tooMany("site.ground", s.site().ground_size(), kMaxVertices);
  tooMany("probes.gauges", s.probes().gauges_size(), kMaxItems);
  tooMany("probes.runup", s.probes().runup_size(), kMaxItems);
  tooMany("probes.crests", s.probes().crests_size(), kMaxItems);
  tooMany("probes.stop_when.runup_above", s.probes().stop_when().runup_above_size(), kMaxItems);
  tooMany("probes.stop_when.gauge_above", s.probes().stop_when().gauge_above_size(), kMaxItems);
  tooMany("probes.stop_when.water_above", s.probes().stop_when().water_above_size(), kMaxItems);
  tooMany("probes.stop_when.overtopping_above", s.probes().stop_when().overtopping_above_size(),
          kMaxItems);
  for (int i = 0; i < s.fluids_size(); ++i)
    tooMany(at("fluids", i) + ".polygon.vertices", s.fluids(i).polygon().vertices_size(),
            kMaxVertices);
  for (int i = 0; i < s.terrain_size(); ++i)
    tooMany(at("terrain", i) + ".points", s.terrain(i).points_size(), kMaxVertices);
  for (int i = 0; i < s.landslides_size(); ++i)
    tooMany(at("landslides", i) + ".polygon.vertices", s.landslides(i).polygon().vertices_size(),
            kMaxVertices);
  for (int i = 0; i < s.probes().runup_size(); ++i)
    tooMany(at("probes.runup", i) + ".line", s.probes().runup(i).line_size(), kMaxVertices);

  // Texts. The names of materials, banks, probes and bodies go into the
  // result's comma-separated lists (docs/output-format.md): no comma there,
  // and none of them, nor the scenario's name, may hold control characters
  // (a newline broke the command line's tables).
  auto text = [&](const std::string& field, const std::string& v, std::size_t max, bool listed) {
    if (v.size() > max) {
      chk.fail(field,
               "has " + std::to_string(v.size()) + " characters, at most " + std::to_string(max));
      return;
    }
    for (const char ch : v) {
      const auto u = static_cast<unsigned char>(ch);
      if (u < 0x20 || u == 0x7f) {
        chk.fail(field, "must not hold control characters (newline, tab, ...)");
        return;
      }
      if (listed && ch == ',') {
        chk.fail(field, "'" + v + "' must not hold a comma (the result lists names with commas)");
        return;
      }
    }
  };
  constexpr std::size_t kMaxName = 64;
  text("name", s.name(), 256, false);
  if (s.description().size() > 100000)
    chk.fail("description",
             "has " + std::to_string(s.description().size()) + " characters, at most 100000");
  for (int i = 0; i < s.materials_size(); ++i)
    text(at("materials", i) + ".name", s.materials(i).name(), kMaxName, true);
  for (int i = 0; i < s.site().banks_size(); ++i)
    text(at("site.banks", i) + ".name", s.site().banks(i).name(), kMaxName, true);
  for (int i = 0; i < s.bodies_size(); ++i)
    text(at("bodies", i) + ".name", s.bodies(i).name(), kMaxName, true);
  for (int i = 0; i < s.probes().runup_size(); ++i)
    text(at("probes.runup", i) + ".name", s.probes().runup(i).name(), kMaxName, true);
  for (int i = 0; i < s.probes().gauges_size(); ++i)
    text(at("probes.gauges", i) + ".name", s.probes().gauges(i).name(), kMaxName, true);
  for (int i = 0; i < s.probes().crests_size(); ++i)
    text(at("probes.crests", i) + ".name", s.probes().crests(i).name(), kMaxName, true);
  if (!t.errors.empty()) return t;

  // Numerics first: dx sets the scale of several geometric checks.
  const v1::Numerics& n = s.numerics();
  Numerics& nu = c.numerics;
  const bool dx_ok = chk.range("numerics.dx", n.dx(), 0.0, 1e3, true);
  nu.dx = n.dx();
  if (n.has_h_over_dx() && chk.range("numerics.h_over_dx", n.h_over_dx(), 1.0, 3.0))
    nu.h_over_dx = n.h_over_dx();
  nu.kernel =
      n.kernel() == v1::KERNEL_CUBIC_SPLINE ? KernelKind::kCubicSpline : KernelKind::kWendlandC2;
  if (!v1::Kernel_IsValid(n.kernel()))
    chk.fail("numerics.kernel", "must be KERNEL_WENDLAND_C2 or KERNEL_CUBIC_SPLINE (" +
                                    std::to_string(n.kernel()) + " given)");
  if (chk.range("numerics.sound_speed", n.sound_speed(), 0.0, 1e5))
    nu.sound_speed = n.sound_speed();
  if (n.has_sound_speed_factor() &&
      chk.range("numerics.sound_speed_factor", n.sound_speed_factor(), 1.0, 100.0))
    nu.sound_speed_factor = n.sound_speed_factor();
  if (n.has_alpha() && chk.range("numerics.alpha", n.alpha(), 0.0, 1.0, true)) nu.alpha = n.alpha();
  if (n.has_force_coefficient() &&
      chk.range("numerics.force_coefficient", n.force_coefficient(), 0.0, 1.0, true))
    nu.force_coefficient = n.force_coefficient();
  switch (n.density_diffusion()) {
    case v1::DIFFUSION_NONE:
      nu.diffusion = DiffusionKind::kNone;
      break;
    case v1::DIFFUSION_MOLTENI_COLAGROSSI:
      nu.diffusion = DiffusionKind::kMolteniColagrossi;
      break;
    case v1::DIFFUSION_UNSPECIFIED:
    case v1::DIFFUSION_FOURTAKAS:
      nu.diffusion = DiffusionKind::kFourtakas;
      break;
    default:
      chk.fail("numerics.density_diffusion",
               "must be DIFFUSION_FOURTAKAS, DIFFUSION_MOLTENI_COLAGROSSI or DIFFUSION_NONE (" +
                   std::to_string(n.density_diffusion()) + " given)");
      break;
  }
  if (n.has_delta() && chk.range("numerics.delta", n.delta(), 0.0, 1.0)) nu.delta = n.delta();
  if (chk.range("numerics.artificial_viscosity", n.artificial_viscosity(), 0.0, 1.0))
    nu.artificial_viscosity = n.artificial_viscosity();
  if (n.has_laminar_viscosity()) nu.laminar_viscosity = n.laminar_viscosity();
  nu.spray_at_ambient_pressure = n.spray_at_ambient_pressure();
  nu.stretch_below_pressure_floor =
      n.has_stretch_below_pressure_floor() ? n.stretch_below_pressure_floor() : true;
  nu.lone_particles_take_ambient_pressure = n.has_lone_particles_take_ambient_pressure()
                                                ? n.lone_particles_take_ambient_pressure()
                                                : true;
  // Unset: the implicit update on the steps where it pays (kAuto), in every
  // case it can run in; true: on every step; false: never.
  if (!n.has_implicit_viscosity()) {
    nu.viscous_update = nu.laminar_viscosity && s.bodies_size() == 0 ? ViscousUpdate::kAuto
                                                                     : ViscousUpdate::kExplicit;
  } else if (n.implicit_viscosity()) {
    if (!nu.laminar_viscosity)
      chk.fail("numerics.implicit_viscosity",
               "needs numerics.laminar_viscosity (there is no viscous term to solve)");
    else if (s.bodies_size() > 0)
      chk.fail("numerics.implicit_viscosity",
               "is not available with bodies (their reaction would have to come from the "
               "solve); leave it out");
    else
      nu.viscous_update = ViscousUpdate::kImplicit;
  } else {
    nu.viscous_update = ViscousUpdate::kExplicit;
  }
  if (n.duration() > limits.max_duration_s && std::isfinite(n.duration())) {
    chk.overLimit("numerics.duration", "is " + num(n.duration()) + " s, the server's limit is " +
                                           num(limits.max_duration_s) + " s");
  } else if (chk.range("numerics.duration", n.duration(), 0.0, limits.max_duration_s, true)) {
    nu.t_end = n.duration();
  }
  if (n.max_steps() < 0) chk.fail("numerics.max_steps", "must be >= 0 (0: no limit)");
  nu.max_steps = n.max_steps();
  if (n.has_gravity()) {
    if (chk.finite("numerics.gravity.x", n.gravity().x()) &&
        chk.finite("numerics.gravity.z", n.gravity().z()))
      nu.gravity = toVec(n.gravity());
  }
  if (chk.finite("numerics.body_force.x", n.body_force().x()) &&
      chk.finite("numerics.body_force.z", n.body_force().z()))
    nu.body_force = toVec(n.body_force());
  if (n.has_max_lost_fraction() &&
      chk.range("numerics.max_lost_fraction", n.max_lost_fraction(), 0.0, 1.0))
    nu.max_lost_fraction = n.max_lost_fraction();

  // Domain: given, or with a site the ground's bounding box with margins.
  const v1::Domain& d = s.domain();
  c.domain.lo = toVec(d.lower());
  c.domain.hi = toVec(d.upper());
  const bool derived_domain = s.has_site() && !s.has_domain();
  if (derived_domain && dx_ok) deriveSiteDomain(s, nu.dx, nu.h_over_dx, c.domain);
  // A derived domain follows from dx: with dx rejected there is none to check, and
  // complaining about it would only bury the one error the user made.
  const bool domain_known = !(derived_domain && !dx_ok);
  bool domain_ok = domain_known;
  const char* axis[] = {"x", "z"};
  for (int k = 0; k < kDim && domain_known; ++k) {
    if (!(c.domain.hi[k] > c.domain.lo[k]) || !std::isfinite(c.domain.hi[k] - c.domain.lo[k])) {
      chk.fail(std::string("domain.upper.") + axis[k], "must be greater than domain.lower." +
                                                           std::string(axis[k]) + " (" +
                                                           num(c.domain.lo[k]) + ")");
      domain_ok = false;
    } else if (dx_ok && c.domain.hi[k] - c.domain.lo[k] < 4.0 * nu.dx) {
      chk.fail(std::string("domain.upper.") + axis[k],
               "the domain must span at least 4 numerics.dx along " + std::string(axis[k]));
      domain_ok = false;
    }
  }
  c.domain.walls = {toWall(d.left(), WallKind::kFreeSlip, "domain.left", chk),
                    toWall(d.right(), WallKind::kFreeSlip, "domain.right", chk),
                    toWall(d.bottom(), WallKind::kFreeSlip, "domain.bottom", chk),
                    toWall(d.top(), WallKind::kOpen, "domain.top", chk)};
  if (derived_domain)
    c.domain.walls = {WallKind::kOpen, WallKind::kOpen, WallKind::kOpen, WallKind::kOpen};
  const char* side[] = {"domain.left", "domain.right", "domain.bottom", "domain.top"};
  {
    const v1::Wall sides[] = {d.left(), d.right(), d.bottom(), d.top()};
    for (int k = 0; k < 4; ++k)
      if (sides[k] == v1::WALL_CONTROLLED_SLIP)
        chk.fail(side[k],
                 "WALL_CONTROLLED_SLIP applies to terrain only (materials[].terrain_condition)");
  }
  for (int k = 0; k < kDim; ++k) {
    const bool p0 = c.domain.walls[2 * k] == WallKind::kPeriodic;
    const bool p1 = c.domain.walls[2 * k + 1] == WallKind::kPeriodic;
    if (p0 != p1)
      chk.fail(side[p0 ? 2 * k + 1 : 2 * k], "must be WALL_PERIODIC because " +
                                                 std::string(side[p0 ? 2 * k : 2 * k + 1]) + " is");
  }
  // Beyond this the lattice is not walked (a slide layer is fitted on it):
  // a ground point typed 1e7 instead of 300 must be refused, not hang.
  bool lattice_ok = true;
  if (domain_ok && dx_ok) {
    const double cells =
        (c.domain.hi[0] - c.domain.lo[0]) / nu.dx * ((c.domain.hi[1] - c.domain.lo[1]) / nu.dx);
    lattice_ok = cells <= 50.0 * limits.max_particles;
    const std::string over = " lattice cells at dx = " + num(nu.dx) +
                             ", more than 50 x the particle limit " + num(limits.max_particles);
    if (!lattice_ok && derived_domain)
      chk.overLimit("site.ground", "with its slide layers and margins the site spans " +
                                       num(c.domain.hi[0] - c.domain.lo[0]) + " x " +
                                       num(c.domain.hi[1] - c.domain.lo[1]) + " m: " + num(cells) +
                                       over);
    else if (!lattice_ok)
      chk.overLimit("numerics.dx", "is " + num(nu.dx) + ": the domain holds " + num(cells) + over);
  }

  // Materials.
  std::map<std::string, int> material_index;
  if (s.materials_size() == 0) chk.fail("materials", "at least one material is required");
  c.materials.clear();
  for (int i = 0; i < s.materials_size(); ++i) {
    const v1::Material& m = s.materials(i);
    const std::string f = at("materials", i);
    Material out;
    out.name = m.name().empty() ? "material" + std::to_string(i) : m.name();
    if (material_index.count(out.name)) chk.fail(f + ".name", "'" + out.name + "' is used twice");
    material_index[out.name] = i;
    if (chk.range(f + ".density", m.density(), 0.0, 2e4, true)) out.rho0 = m.density();
    if (m.has_viscosity() && chk.range(f + ".viscosity", m.viscosity(), 0.0, 1e9))
      out.viscosity = m.viscosity();
    out.eos = m.eos() == v1::EOS_TAIT ? EosKind::kTait : EosKind::kLinear;
    if (!v1::EquationOfState_IsValid(m.eos()))
      chk.fail(f + ".eos",
               "must be EOS_LINEAR or EOS_TAIT (" + std::to_string(m.eos()) + " given)");
    if (m.has_tait_gamma() && chk.range(f + ".tait_gamma", m.tait_gamma(), 1.0, 10.0))
      out.tait_gamma = m.tait_gamma();
    if (m.has_rheology()) {
      const v1::Rheology& r = m.rheology();
      const std::string fr = f + ".rheology";
      Rheology& o = out.rheology;
      switch (r.model()) {
        case v1::RHEOLOGY_NEWTONIAN:
          o.kind = RheologyKind::kNewtonian;
          break;
        case v1::RHEOLOGY_HERSCHEL_BULKLEY:
          o.kind = RheologyKind::kHerschelBulkley;
          break;
        case v1::RHEOLOGY_PAPANASTASIOU:
          o.kind = RheologyKind::kPapanastasiou;
          break;
        default:
          chk.fail(fr + ".model", "is not a known rheology model");
      }
      if (o.kind != RheologyKind::kNewtonian) {
        if (chk.range(fr + ".yield_stress", r.yield_stress(), 0.0, kMaxYieldStress))
          o.yield_stress = r.yield_stress();
        if (chk.range(fr + ".consistency", r.consistency(), 0.0, kMaxConsistency, true))
          o.consistency = r.consistency();
        if (r.has_flow_index() &&
            chk.range(fr + ".flow_index", r.flow_index(), kMinFlowIndex, kMaxFlowIndex))
          o.flow_index = r.flow_index();
        if (r.has_max_viscosity() &&
            chk.range(fr + ".max_viscosity", r.max_viscosity(), o.consistency, kMaxViscosityCap))
          o.max_viscosity = r.max_viscosity();
        if (r.has_regularisation() &&
            chk.range(fr + ".regularisation", r.regularisation(), 0.0, 1e9, true))
          o.regularisation = r.regularisation();
        if (o.kind == RheologyKind::kPapanastasiou && !r.has_regularisation() &&
            o.yield_stress == 0.0)
          chk.fail(fr + ".regularisation", "is needed when yield_stress is 0");
      }
    }
    if (m.has_min_pressure() && chk.range(f + ".min_pressure", m.min_pressure(), -1e9, 0.0))
      out.min_pressure = m.min_pressure();
    switch (m.terrain_condition()) {
      case v1::WALL_UNSPECIFIED:
        out.terrain = TerrainContact::kAsTerrain;
        break;
      case v1::WALL_FREE_SLIP:
        out.terrain = TerrainContact::kFreeSlip;
        break;
      case v1::WALL_NO_SLIP:
        out.terrain = TerrainContact::kNoSlip;
        break;
      case v1::WALL_CONTROLLED_SLIP:
        out.terrain = TerrainContact::kControlledSlip;
        break;
      default:
        chk.fail(f + ".terrain_condition",
                 "must be WALL_FREE_SLIP, WALL_NO_SLIP or WALL_CONTROLLED_SLIP (or unset)");
    }
    translateWallStress(m, out, f, chk);
    c.materials.push_back(out);
  }

  // Fluid bodies.
  if (s.fluids_size() == 0 && !s.has_site())
    chk.fail("fluids", "at least one fluid body is required (or a site)");
  double fluid_area = 0.0;
  for (int i = 0; i < s.fluids_size(); ++i) {
    const v1::FluidBody& b = s.fluids(i);
    const std::string f = at("fluids", i);
    FluidRegion reg;
    if (b.material().empty()) {
      if (s.materials_size() == 1) {
        reg.material = 0;
      } else {
        chk.fail(f + ".material", "must name one of the materials (there are several)");
      }
    } else if (auto it = material_index.find(b.material()); it != material_index.end()) {
      reg.material = it->second;
    } else {
      chk.fail(f + ".material", "'" + b.material() + "' is not the name of a material");
    }
    if (b.has_rectangle()) {
      const Vec lo = toVec(b.rectangle().lower()), hi = toVec(b.rectangle().upper());
      bool ok = true;
      for (int k = 0; k < kDim; ++k) {
        if (!(hi[k] > lo[k])) {
          chk.fail(f + ".rectangle.upper." + axis[k],
                   "must be greater than rectangle.lower." + std::string(axis[k]));
          ok = false;
        }
      }
      if (ok && domain_ok && (!inside(lo, c.domain) || !inside(hi, c.domain))) {
        chk.fail(f + ".rectangle", "must lie inside the domain");
      }
      reg.polygon = {lo, Vec(hi[0], lo[1]), hi, Vec(lo[0], hi[1])};
    } else if (b.has_polygon()) {
      checkedPolygon(b.polygon(), f + ".polygon.vertices", domain_ok ? &c.domain : nullptr, chk,
                     reg.polygon);
    } else {
      chk.fail(f, "needs a shape: rectangle or polygon");
    }
    reg.velocity = checkedVelocity(b.velocity(), f + ".velocity", chk);
    if (b.has_solitary_wave()) solitaryWave(b, f, nu, c.domain, domain_ok, chk, reg);
    if (!reg.polygon.empty()) fluid_area += 0.5 * std::abs(signedArea2(reg.polygon));
    c.regions.push_back(reg);
  }
  if (dx_ok && fluid_area / (nu.dx * nu.dx) > limits.max_particles)
    chk.overLimit("numerics.dx", "is " + num(nu.dx) + ": the fluid needs about " +
                                     num(fluid_area / (nu.dx * nu.dx)) +
                                     " particles, the limit is " + num(limits.max_particles));

  // Terrain.
  for (int i = 0; i < s.terrain_size(); ++i) {
    const v1::Terrain& tr = s.terrain(i);
    const std::string f = at("terrain", i);
    TerrainLine line;
    if (tr.points_size() < 2) chk.fail(f + ".points", "needs at least 2 points");
    for (int k = 0; k < tr.points_size(); ++k) {
      line.points.push_back(toVec(tr.points(k)));
      const std::string fault = pointFault(line.points.back(), domain_ok ? &c.domain : nullptr);
      if (!fault.empty()) chk.fail(at(f + ".points", k), fault);
      if (k > 0 && (line.points[k] - line.points[k - 1]).norm() == 0.0)
        chk.fail(at(f + ".points", k), "repeats the previous point");
    }
    if (line.points.size() >= 4 && selfIntersects(line.points, false))
      chk.fail(f + ".points", "the polyline intersects itself");
    line.slip = lineSlip(tr.condition(), f + ".condition", chk);
    line.layers = defaultWallLayers(nu.h_over_dx);
    if (tr.layers() != 0 && chk.range(f + ".layers", tr.layers(), 1, 8)) line.layers = tr.layers();
    c.terrain.push_back(line);
  }

  // Site and landslides: ground as terrain, slides first, then the water.
  std::map<std::string, std::vector<Vec>> bank_lines;
  if (s.has_site() && domain_ok && dx_ok)
    fluid_area += translateSite(s, material_index, lattice_ok, chk, c, bank_lines);
  else if (s.landslides_size() > 0 && !s.has_site())
    chk.fail("landslides", "need a site (the ground they lie on and the water level)");
  if (s.has_site() && dx_ok && fluid_area / (nu.dx * nu.dx) > limits.max_particles)
    chk.overLimit("numerics.dx", "is " + num(nu.dx) + ": the site needs about " +
                                     num(fluid_area / (nu.dx * nu.dx)) +
                                     " particles, the limit is " + num(limits.max_particles));
  // Terrain lines carry about length / dx wall particles per layer: a long
  // zigzag of many points in a small domain could need more than the fluid.
  bool walls_ok = true;
  if (dx_ok) {
    for (std::size_t k = 0; k < c.terrain.size(); ++k) {
      const TerrainLine& line = c.terrain[k];
      const double len = polylineLength(line.points);
      const double n = len / nu.dx * line.layers;
      if (n > limits.max_particles) {
        walls_ok = false;
        chk.overLimit(k < static_cast<std::size_t>(s.terrain_size()) ? at("terrain", k) + ".points"
                                                                     : std::string("site.ground"),
                      "is " + num(len) + " m long: about " + num(n) + " wall particles at dx = " +
                          num(nu.dx) + " in " + std::to_string(line.layers) +
                          " layers, the limit is " + num(limits.max_particles));
      }
    }
  }
  if (walls_ok) checkTerrainClearance(c, chk, static_cast<std::size_t>(s.terrain_size()));
  if (dx_ok) {
    translateBodies(s, domain_ok ? &c.domain : nullptr, nu.dx, chk, c);
    // Particle bodies are filled like fluid: they count towards the limit.
    double body_area = 0.0;
    for (const RigidBody& b : c.bodies) {
      if (b.model != BodyModel::kParticles) continue;
      for (const BodyShape& sh : b.shapes) body_area += shapeArea(sh);
    }
    if (body_area > 0.0 && (fluid_area + body_area) / (nu.dx * nu.dx) > limits.max_particles)
      chk.overLimit("numerics.dx", "is " + num(nu.dx) +
                                       ": the fluid and the particle bodies need about " +
                                       num((fluid_area + body_area) / (nu.dx * nu.dx)) +
                                       " particles, the limit is " + num(limits.max_particles));
  }

  // Output and probes.
  const v1::Output& o = s.output();
  if (chk.range("output.snapshot_interval", o.snapshot_interval(), 0.0, 1e9))
    c.output.snapshot_interval = o.snapshot_interval();
  if (chk.range("output.probe_interval", o.probe_interval(), 0.0, 1e9))
    c.output.probe_interval = o.probe_interval();
  if (chk.range("output.checkpoint_interval", o.checkpoint_interval(), 0.0, 1e9))
    c.output.checkpoint_interval = o.checkpoint_interval();
  if (domain_ok && nu.t_end > 0.0) {
    if (c.output.snapshot_interval > 0.0 && nu.t_end / c.output.snapshot_interval > 1e4)
      chk.fail("output.snapshot_interval",
               "gives more than 10000 snapshots; must be >= " + num(nu.t_end / 1e4));
    if (c.output.probe_interval > 0.0 && nu.t_end / c.output.probe_interval > 1e6)
      chk.fail("output.probe_interval",
               "gives more than 1e6 samples; must be >= " + num(nu.t_end / 1e6));
    // Each checkpoint writes the whole state (a 1e-300 s interval once hung
    // the run: Simulation's advancePast).
    if (c.output.checkpoint_interval > 0.0 && nu.t_end / c.output.checkpoint_interval > 1e4)
      chk.fail("output.checkpoint_interval",
               "gives more than 10000 checkpoints; must be >= " + num(nu.t_end / 1e4));
  }
  const ProbeInfo names = probeInfo(s);
  c.probes.gauge_names = names.gauges;
  for (int i = 0; i < s.probes().gauges_size(); ++i) {
    const double x = s.probes().gauges(i).x();
    if (domain_ok) chk.range(at("probes.gauges", i) + ".x", x, c.domain.lo[0], c.domain.hi[0]);
    c.probes.gauge_x.push_back(x);
  }
  for (int i = 0; i < s.probes().runup_size(); ++i) {
    const v1::RunupBank& b = s.probes().runup(i);
    const std::string f = at("probes.runup", i);
    RunupBank bank;
    bank.name = names.runup[i];
    if (!b.bank().empty()) {
      if (b.line_size() > 0) chk.fail(f + ".line", "must be empty when `bank` names a site bank");
      auto it = bank_lines.find(b.bank());
      bool named = false;  // a bank of a site with errors of its own is not taken
      for (const v1::Bank& sb : s.site().banks()) named = named || sb.name() == b.bank();
      if (it != bank_lines.end())
        bank.line = it->second;
      else if (!named)
        chk.fail(f + ".bank", "'" + b.bank() + "' is not the name of a site bank");
    } else if (b.line_size() < 2) {
      chk.fail(f + ".line", "needs at least 2 points (or name a site bank in `bank`)");
    }
    for (int k = 0; k < b.line_size(); ++k) {
      bank.line.push_back(toVec(b.line(k)));
      const std::string fault = pointFault(bank.line.back(), domain_ok ? &c.domain : nullptr, 1e-9);
      if (!fault.empty()) chk.fail(at(f + ".line", k), fault);
    }
    // A level in the domain: between the lowest and the highest elevation
    // (against the gravity, as the probe reads it) of its corners. A level
    // far outside it (-1e308, say) was accepted until 2026-12-25 and read a
    // run-up of 1e308.
    const std::string fs = f + ".still_water_level";
    bool level_ok = !b.has_still_water_level();
    if (!level_ok && domain_ok) {
      const Vec up = upOf(c.numerics.gravity);
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const Vec& corner : {c.domain.lo, c.domain.hi, Vec(c.domain.lo[0], c.domain.hi[1]),
                                Vec(c.domain.hi[0], c.domain.lo[1])}) {
        lo = std::min(lo, up.dot(corner));
        hi = std::max(hi, up.dot(corner));
      }
      level_ok = chk.range(fs, b.still_water_level(), lo, hi);
    } else if (!level_ok) {
      level_ok = chk.finite(fs, b.still_water_level());
    }
    if (level_ok) bank.still_water_level = names.runup_still_water[i];
    bank.material = probeMaterial(s, b.material(), material_index, chk, f + ".material");
    c.probes.runup.push_back(bank);
  }
  for (int i = 0; i < s.probes().crests_size(); ++i) {
    const v1::Crest& cr = s.probes().crests(i);
    if (domain_ok) chk.range(at("probes.crests", i) + ".x", cr.x(), c.domain.lo[0], c.domain.hi[0]);
    c.probes.crests.push_back(
        {cr.x(), !cr.downstream_negative(),
         probeMaterial(s, cr.material(), material_index, chk, at("probes.crests", i) + ".material"),
         names.crests[i]});
  }
  translateStopWhen(s.probes().stop_when(), names, c, domain_ok, chk);
  // Controlled slip acts only through terrain wall particles: without any
  // terrain it would silently do nothing.
  if (c.terrain.empty()) {
    for (std::size_t i = 0; i < c.materials.size(); ++i)
      if (c.materials[i].terrain == TerrainContact::kControlledSlip)
        chk.fail(at("materials", i) + ".terrain_condition",
                 "WALL_CONTROLLED_SLIP acts on terrain, and the case has none (terrain or "
                 "site.ground)");
  }
  if (t.ok()) checkBodySpeeds(c, chk);
  if (t.ok()) checkStepCount(c, limits, chk);
  return t;
}

ProbeInfo probeInfo(const v1::Scenario& s) {
  ProbeInfo n;
  const v1::Probes& p = s.probes();
  for (int i = 0; i < p.runup_size(); ++i) {
    const v1::RunupBank& b = p.runup(i);
    n.runup_still_water.push_back(b.has_still_water_level() ? b.still_water_level()
                                  : s.has_site()            ? s.site().water_level()
                                                            : 0.0);
    n.runup.push_back(!b.name().empty()   ? b.name()
                      : !b.bank().empty() ? b.bank()
                                          : "bank" + std::to_string(i));
  }
  for (int i = 0; i < p.gauges_size(); ++i)
    n.gauges.push_back(p.gauges(i).name().empty() ? "gauge" + std::to_string(i)
                                                  : p.gauges(i).name());
  for (int i = 0; i < p.crests_size(); ++i)
    n.crests.push_back(p.crests(i).name().empty() ? "crest" + std::to_string(i)
                                                  : p.crests(i).name());
  return n;
}

std::int64_t estimatedSteps(const Case& c) {
  const double steps = std::min(stepBound(c).steps(c.numerics.t_end), 9e18);
  const auto n = static_cast<std::int64_t>(steps);
  return c.numerics.max_steps > 0 ? std::min(n, c.numerics.max_steps) : n;
}

std::string formatErrors(const std::vector<FieldError>& errors) {
  std::string out;
  for (const FieldError& e : errors) out += e.field + ": " + e.message + "\n";
  return out;
}

std::vector<FieldError> readCaseFile(const std::string& path, v1::Scenario& out,
                                     std::string* json_text) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    return {{"file", "'" + path + "' is a directory, not a case file"}};
  std::ifstream in(path);
  if (!in) return {{"file", "cannot read '" + path + "'"}};
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  if (json_text) *json_text = text;
  std::string error;
  if (!parseJson(text, out, error))
    return {{"file", "'" + path + "' is not a valid Scenario in JSON form: " + error}};
  return {};
}

Translation loadCaseFile(const std::string& path, std::string* json_text, const Limits& limits) {
  v1::Scenario msg;
  Translation t;
  t.errors = readCaseFile(path, msg, json_text);
  return t.ok() ? translate(msg, limits) : t;
}

}  // namespace slidewave::scenario
