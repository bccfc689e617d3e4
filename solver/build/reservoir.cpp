#include "build/reservoir.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "build/case_builder.hpp"

namespace slidewave {
namespace {

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// x of the crossing of segment a-b with z = level.
Vec crossing(const Vec& a, const Vec& b, double level) {
  const double t = (level - a[kVertical]) / (b[kVertical] - a[kVertical]);
  return a + t * (b - a);
}

}  // namespace

std::vector<Vec> waterPolygon(const std::vector<Vec>& ground, double level, std::string& error) {
  const std::size_t n = ground.size();
  std::size_t deepest = 0;
  for (std::size_t i = 1; i < n; ++i)
    if (ground[i][kVertical] < ground[deepest][kVertical]) deepest = i;
  if (!(level > ground[deepest][kVertical])) {
    error = "is " + num(level) + " m, not above the valley floor at " +
            num(ground[deepest][kVertical]) + " m";
    return {};
  }
  // Walk out from the deepest point to where the ground rises through the level.
  std::size_t l = deepest;
  while (l > 0 && ground[l - 1][kVertical] < level) --l;
  std::size_t r = deepest;
  while (r + 1 < n && ground[r + 1][kVertical] < level) ++r;
  if (l == 0 && r + 1 == n) {  // both: say both, and the lower, which bounds the level
    const double zl = ground[0][kVertical], zr = ground[n - 1][kVertical];
    error = "is " + num(level) + " m, above both rims of the ground (left " + num(zl) +
            " m, right " + num(zr) + " m): it must be below the lower, " + num(std::min(zl, zr)) +
            " m";
    return {};
  }
  if (l == 0 || r + 1 == n) {
    const bool left = l == 0;
    error = "is " + num(level) + " m, above the " + std::string(left ? "left" : "right") +
            " rim of the ground at " + num(ground[left ? 0 : n - 1][kVertical]) + " m";
    return {};
  }
  std::vector<Vec> poly;
  poly.push_back(crossing(ground[l - 1], ground[l], level));
  for (std::size_t i = l; i <= r; ++i) poly.push_back(ground[i]);
  poly.push_back(crossing(ground[r], ground[r + 1], level));
  return poly;
}

std::vector<Vec> bankStretch(const std::vector<Vec>& ground, int first, int last, double z_bottom,
                             double z_top, std::string& error) {
  std::vector<Vec> bank(ground.begin() + first, ground.begin() + last + 1);
  const double z0 = bank.front()[kVertical], z1 = bank.back()[kVertical];
  if (z0 == z1) {
    error = "the bank's ends are both at " + num(z0) + " m: it is not a slope";
    return {};
  }
  const bool rising = z1 > z0;
  const double zlo = std::min(z0, z1), zhi = std::max(z0, z1);
  if (z_bottom < zlo || z_top > zhi) {
    error = "the bank spans z in [" + num(zlo) + ", " + num(zhi) + "] m; the layer needs [" +
            num(z_bottom) + ", " + num(z_top) + "]";
    return {};
  }
  // Only the part of the bank between the layer's elevations must be a slope
  // (rise or fall monotonically): a surveyed bank may have a bench, a road or
  // a bump below or above the slide (since 2026-12-23, third session; before,
  // the whole bank had to). Every segment that reaches into the open band
  // (z_bottom, z_top) must then go the bank's way; a bank that goes back into
  // the band (a dip or a bump within it) leaves the layer undefined.
  for (std::size_t i = 1; i < bank.size(); ++i) {
    const double za = bank[i - 1][kVertical], zb = bank[i][kVertical];
    if (std::max(za, zb) <= z_bottom || std::min(za, zb) >= z_top) continue;
    if (za == zb || (zb > za) != rising) {
      error = "between z_bottom (" + num(z_bottom) + " m) and z_top (" + num(z_top) +
              " m) the bank must rise or fall monotonically (a slope); it does not between "
              "points " +
              std::to_string(first + i - 1) + " and " + std::to_string(first + i) +
              " (draw the slide as a polygon instead)";
      return {};
    }
  }
  // Walk the bank from its low end, keep what lies between the elevations.
  if (!rising) std::reverse(bank.begin(), bank.end());
  std::vector<Vec> out;
  for (std::size_t i = 0; i + 1 < bank.size(); ++i) {
    const Vec a = bank[i], b = bank[i + 1];
    if (std::max(a[kVertical], b[kVertical]) <= z_bottom ||
        std::min(a[kVertical], b[kVertical]) >= z_top)
      continue;
    if (out.empty()) out.push_back(a[kVertical] < z_bottom ? crossing(a, b, z_bottom) : a);
    out.push_back(b[kVertical] > z_top ? crossing(a, b, z_top) : b);
  }
  if (!rising) std::reverse(out.begin(), out.end());
  return out;
}

std::vector<Vec> groundHeldByDam(const std::vector<Vec>& ground, double x, double top,
                                 bool downstream_positive) {
  const double sign = downstream_positive ? 1.0 : -1.0;  // upstream: sign * x below sign * x0
  const std::size_t n = ground.size();
  auto at = [&](std::size_t k) -> const Vec& {
    return ground[downstream_positive ? k : n - 1 - k];
  };
  if (n < 2 || !(sign * at(0)[0] < sign * x)) return ground;
  std::vector<Vec> held;
  bool reached = false;
  for (std::size_t k = 0; k < n && !reached; ++k) {
    if (sign * at(k)[0] < sign * x) {
      held.push_back(at(k));
      continue;
    }
    const Vec& a = at(k - 1);  // k > 0: at(0) is upstream of x
    const Vec& b = at(k);
    held.push_back(a + (x - a[0]) / (b[0] - a[0]) * (b - a));
    held.push_back(Vec(x, top));
    reached = true;
  }
  if (!reached) return ground;
  if (!downstream_positive) std::reverse(held.begin(), held.end());
  return held;
}

double elevationAt(const std::vector<Vec>& line, double x) {
  for (std::size_t i = 0; i + 1 < line.size(); ++i) {
    const Vec a = line[i], b = line[i + 1];
    if ((x - a[0]) * (x - b[0]) > 0.0) continue;
    if (a[0] == b[0]) return std::max(a[kVertical], b[kVertical]);
    return a[kVertical] + (x - a[0]) / (b[0] - a[0]) * (b[kVertical] - a[kVertical]);
  }
  return std::numeric_limits<double>::quiet_NaN();
}

double polylineLength(const std::vector<Vec>& line) {
  double len = 0.0;
  for (std::size_t i = 0; i + 1 < line.size(); ++i) len += (line[i + 1] - line[i]).norm();
  return len;
}

std::vector<Vec> layerPolygon(const std::vector<Vec>& stretch, double thickness) {
  const std::size_t n = stretch.size();
  auto normal = [&](std::size_t s) {  // left of segment s
    const Vec t = (stretch[s + 1] - stretch[s]).normalized();
    return Vec(-t[1], t[0]);
  };
  std::vector<Vec> poly(stretch.begin(), stretch.end());
  for (std::size_t k = n; k-- > 0;) {
    Vec nv;
    if (k == 0) {
      nv = normal(0);
    } else if (k == n - 1) {
      nv = normal(n - 2);
    } else {
      // Mitre: offset lines of both segments meet at distance thickness.
      const Vec a = normal(k - 1), b = normal(k);
      const Vec m = (a + b).normalized();
      nv = m / std::max(0.2, m.dot(a));
    }
    poly.push_back(stretch[k] + thickness * nv);
  }
  return poly;
}

LayerFit fitLayer(const Case& c, const std::vector<Vec>& stretch, double area) {
  const double dx = c.numerics.dx;
  const long target = std::max(1L, std::lround(area / (dx * dx)));
  auto count = [&](double t) {
    long n = 0;
    forLatticePointsIn(c, layerPolygon(stretch, t), [&](long, long) { ++n; });
    return n;
  };
  const double len = polylineLength(stretch);
  double lo = 0.0, hi = 2.0 * area / len + 4.0 * dx;
  while (count(hi) < target && hi < 1e3 * (area / len + dx)) hi *= 2.0;
  // The count is a non-decreasing step function of the thickness: bisect
  // to the step that reaches the target, to 1e-4 dx, and keep the first
  // count at or above it; unless that misses the target by more than 1 % and
  // the count just below is nearer. Where the layer's top runs along a
  // lattice direction several points enter at once (a layer of 1.05e7 m3 on
  // a 1000 m front at dx = 8 m, on a bank of slope 1.1, was refused with 166
  // points for a target of 164, +1.2 %, while 163, -0.6 %, was just below;
  // a filling-level sweep moves the lattice with the level, and one such
  // level stopped the whole sweep). Layers the first count fitted keep it,
  // and with it the particles of runs made before (2026-12-23, third session).
  while (hi - lo > 1e-4 * dx) {
    const double mid = 0.5 * (lo + hi);
    (count(mid) >= target ? hi : lo) = mid;
  }
  const long above = count(hi), below = lo > 0.0 ? count(lo) : 0;
  const bool take_below =
      static_cast<double>(above - target) > 0.01 * static_cast<double>(target) &&
      target - below < above - target;
  const double t = take_below ? lo : hi;
  LayerFit fit;
  fit.thickness = t;
  fit.polygon = layerPolygon(stretch, t);
  fit.particles = take_below ? below : above;
  fit.area = static_cast<double>(fit.particles) * dx * dx;
  return fit;
}

}  // namespace slidewave
