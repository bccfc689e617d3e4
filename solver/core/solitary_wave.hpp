#pragma once
// A solitary wave at t = 0 on still water of depth d over a flat bed: the
// first-order (Boussinesq) solution, as in most SPH wave tests,
//   eta(x) = H sech^2(k (x - x0)),   k = sqrt(3 H / (4 d^3)),   C = sqrt(g (d + H)),
//   u = s C eta / (d + eta)   (depth-uniform, s = +1 or -1 the direction of travel),
//   w = -(z - z_bed) du/dx    (continuity with a depth-uniform u),
// so that the surface moves with the wave: w(z_bed + d + eta) = -s C d eta' / (d + eta).
// It is not an exact solution of the full equations: a wave started this way
// sheds a small trailing tail and its height moves by a few per cent
// (docs/validation.md, "A solitary wave").
#include <cmath>

#include "core/dimension.hpp"

namespace slidewave {

struct SolitaryWave {
  double height = 0.0;   // H, m, > 0
  double depth = 0.0;    // d, still water, m
  double bed = 0.0;      // z of the flat bed, m
  double crest_x = 0.0;  // x0, m
  int direction = 1;     // +1: travels towards +x, -1: towards -x

  double k() const { return std::sqrt(3.0 * height / (4.0 * depth * depth * depth)); }
  double celerity(double g) const { return std::sqrt(g * (depth + height)); }
  double eta(double x) const {
    const double s = 1.0 / std::cosh(k() * (x - crest_x));
    return height * s * s;
  }
  double detadx(double x) const {
    const double a = k() * (x - crest_x);
    const double s = 1.0 / std::cosh(a);
    return -2.0 * k() * height * s * s * std::tanh(a);
  }
  // The velocity at (x, z) below the surface, gravity of magnitude g.
  Vec velocity(const Vec& p, double g) const {
    const double e = eta(p[0]), C = celerity(g), sd = direction >= 0 ? 1.0 : -1.0;
    const double dudx = sd * C * depth / ((depth + e) * (depth + e)) * detadx(p[0]);
    Vec v = Vec::Zero();
    v[0] = sd * C * e / (depth + e);
    v[kVertical] = -(p[kVertical] - bed) * dudx;
    return v;
  }
};

}  // namespace slidewave
