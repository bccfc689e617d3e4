#pragma once
// Rigid-body cases for the tests.
#include <vector>

#include "core/case.hpp"
#include "core/observer.hpp"

namespace slidewave::testing {

struct BodyRecorder : Observer {
  std::vector<double> t, level;  // level: mean of the gauges
  std::vector<BodyState> s;      // body 0
  void onSample(const ProbeSample& p) override {
    if (p.bodies.empty()) return;
    t.push_back(p.time);
    s.push_back(p.bodies[0]);
    double l = 0.0;
    for (double g : p.gauges) l += g / static_cast<double>(p.gauges.size());
    level.push_back(l);
  }
};

inline BodyShape rectangle(Vec centre, double w, double h, double angle = 0.0) {
  BodyShape s;
  s.kind = ShapeKind::kRectangle;
  s.center = centre;
  s.width = w;
  s.height = h;
  s.angle = angle;
  return s;
}

inline BodyShape circle(Vec centre, double r) {
  BodyShape s;
  s.kind = ShapeKind::kCircle;
  s.center = centre;
  s.radius = r;
  return s;
}

// A tank of water, free-slip walls, open top.
inline Case tank(double length, double depth, double height, double dx, double t_end) {
  Case c;
  c.name = "body-tank";
  c.domain.lo = Vec(0.0, 0.0);
  c.domain.hi = Vec(length, height);
  c.domain.walls = {WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kOpen};
  c.regions.push_back(
      {{Vec(0, 0), Vec(length, 0), Vec(length, depth), Vec(0, depth)}, 0, Vec::Zero()});
  c.numerics.dx = dx;
  c.numerics.t_end = t_end;
  c.output.probe_interval = 0.01;
  return c;
}

}  // namespace slidewave::testing
