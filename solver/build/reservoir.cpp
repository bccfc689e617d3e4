#include "build/reservoir.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "build/case_builder.hpp"
#include "build/geometry.hpp"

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

// The first point of a stretch, other than its ends, that is not strictly
// between the lines square to its chord at its ends; 0 when there is none.
std::size_t foldBehindAnEnd(const std::vector<Vec>& points) {
  const Vec from = points.front(), chord = points.back() - from;
  const double u_end = chord.squaredNorm();  // u scaled by the chord's length
  for (std::size_t k = 1; k + 1 < points.size(); ++k) {
    const double u = (points[k] - from).dot(chord);
    if (!(u > 0.0 && u < u_end)) return k;
  }
  return 0;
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

BankStretch bankStretch(const std::vector<Vec>& ground, int first, int last, double z_bottom,
                        double z_top, std::string& error) {
  if (!(z_top > z_bottom)) {
    error = "z_top (" + num(z_top) + " m) must be above z_bottom (" + num(z_bottom) + " m)";
    return {};
  }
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
  // Walk up the bank from its low end (bank[0] at zlo <= z_bottom, its last
  // point at zhi >= z_top): the stretch ends where the bank first reaches
  // z_top (segment j) and starts where it last left z_bottom before that
  // (segment i). In between it stays within the band; a surveyed bank may do
  // anything below and above it (a road, a bench, the crest's rocks), and may
  // cross z_bottom or z_top back and forth with its noise. Until 2026-12-24
  // every segment reaching into the band had to go the bank's way (a dip or a
  // bump within the band was refused: a survey with 5 cm of noise on 25 cm
  // spacing was).
  if (!rising) std::reverse(bank.begin(), bank.end());
  auto index = [&](std::size_t k) {
    return rising ? first + static_cast<int>(k) : last - static_cast<int>(k);
  };
  std::size_t j = 0;
  while (bank[j + 1][kVertical] < z_top) ++j;
  std::size_t i = j;
  while (bank[i][kVertical] > z_bottom) --i;
  BankStretch s;
  s.points.push_back(bank[i][kVertical] < z_bottom ? crossing(bank[i], bank[i + 1], z_bottom)
                                                   : bank[i]);
  for (std::size_t k = i + 1; k <= j; ++k) s.points.push_back(bank[k]);
  s.points.push_back(bank[j + 1][kVertical] > z_top ? crossing(bank[j], bank[j + 1], z_top)
                                                    : bank[j + 1]);
  for (std::size_t k = 0; k + 1 < s.points.size(); ++k)
    s.rough = s.rough || !(s.points[k + 1][kVertical] > s.points[k][kVertical]);
  if (s.rough) {
    // The rough layer ends square to the chord at the stretch's ends
    // (layerPolygon): the stretch may fold back along the chord (a steep step
    // of a noisy survey) but not back past its ends, or the layer's polygon
    // would cross itself there.
    const std::size_t k = foldBehindAnEnd(s.points);
    if (k > 0) {
      const bool lower =
          (s.points[k] - s.points.front()).dot(s.points.back() - s.points.front()) <= 0.0;
      error = "between z_bottom (" + num(z_bottom) + " m) and z_top (" + num(z_top) +
              " m) the bank folds back beyond the " + (lower ? "lower" : "upper") +
              " end of the layer at point " + std::to_string(index(i + k)) +
              " (a layer's ends are square to the slope: draw the slide as a polygon instead, or "
              "move z_" +
              (lower ? "bottom" : "top") + ")";
      return {};
    }
  }
  if (!rising) std::reverse(s.points.begin(), s.points.end());
  return s;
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

namespace {

std::vector<Vec> mitredLayer(const std::vector<Vec>& stretch, double thickness) {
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

// The points within `thickness` of a rough stretch, on its open side and
// between the normals to its chord at its ends: the stretch, then the upper
// envelope, sampled, of the discs of radius `thickness` about its points.
// In the chord's frame (u along it, w to its left) the envelope at u is the
// highest of the segments' offset lines where they reach u and of the discs
// about the vertices within `thickness` of u (a capsule's top). It lies at
// least `thickness` above every point of the stretch, which may fold back
// along the chord but stays between its ends (bankStretch checks it), so the
// polygon is simple.
std::vector<Vec> dilatedLayer(const std::vector<Vec>& stretch, double thickness) {
  const std::size_t n = stretch.size();
  const Vec o = stretch.front();
  const Vec eu = (stretch.back() - o).normalized(), ew(-eu[1], eu[0]);
  std::vector<double> u(n), w(n);
  for (std::size_t k = 0; k < n; ++k) {
    u[k] = (stretch[k] - o).dot(eu);
    w[k] = (stretch[k] - o).dot(ew);
  }
  // The vertices by u (a fold puts them out of order), and the longest
  // segment's extent along the chord: a segment whose capsule reaches u = x
  // has an end within thickness + that extent of x.
  std::vector<std::size_t> by_u(n);
  for (std::size_t k = 0; k < n; ++k) by_u[k] = k;
  std::sort(by_u.begin(), by_u.end(), [&](std::size_t a, std::size_t b) { return u[a] < u[b]; });
  std::vector<double> sorted_u(n);
  for (std::size_t k = 0; k < n; ++k) sorted_u[k] = u[by_u[k]];
  double reach = 0.0;
  for (std::size_t k = 0; k + 1 < n; ++k) reach = std::max(reach, std::abs(u[k + 1] - u[k]));
  const double t = thickness, t2 = t * t;
  auto segmentTop = [&](std::size_t k, double x, double& best) {
    const double du = u[k + 1] - u[k], dw = w[k + 1] - w[k], len = std::hypot(du, dw);
    if (du == 0.0) return;  // its capsule's top is its ends' discs
    // The offset line on the capsule's upper side (its normal's w positive).
    const double sgn = du > 0.0 ? 1.0 : -1.0;
    const double su = -sgn * t * dw / len, sw = sgn * t * du / len;
    const double a = std::min(u[k], u[k + 1]) + su, b = std::max(u[k], u[k + 1]) + su;
    if (x < a || x > b) return;
    best = std::max(best, w[k] + sw + (x - u[k] - su) * dw / du);
  };
  auto top = [&](double x) {
    const std::size_t lo =
        std::lower_bound(sorted_u.begin(), sorted_u.end(), x - t - reach) - sorted_u.begin();
    const std::size_t hi =
        std::upper_bound(sorted_u.begin(), sorted_u.end(), x + t + reach) - sorted_u.begin();
    double best = -std::numeric_limits<double>::infinity();
    for (std::size_t m = lo; m < hi; ++m) {
      const std::size_t k = by_u[m];
      const double d = x - u[k];
      if (d * d <= t2) best = std::max(best, w[k] + std::sqrt(t2 - d * d));
      if (k + 1 < n) segmentTop(k, x, best);
      if (k > 0) segmentTop(k - 1, x, best);
    }
    return best;
  };
  // Samples at most half a thickness apart (at least 1024, at most 65536):
  // between two the chord of the envelope sags by under a 32nd of it, so the
  // sampled top stays above the stretch.
  const double want = std::ceil(2.0 * u[n - 1] / t);  // +inf for t = 0
  const long samples = want < 1024.0 ? 1024L : want < 65536.0 ? static_cast<long>(want) : 65536L;
  std::vector<Vec> poly(stretch.begin(), stretch.end());
  for (long m = samples; m >= 0; --m) {
    const double x = u[n - 1] * static_cast<double>(m) / static_cast<double>(samples);
    poly.push_back(o + x * eu + top(x) * ew);
  }
  return poly;
}

}  // namespace

std::vector<Vec> layerPolygon(const BankStretch& stretch, double thickness) {
  return stretch.rough ? dilatedLayer(stretch.points, thickness)
                       : mitredLayer(stretch.points, thickness);
}

double BankStretch::length() const {
  return rough ? (points.back() - points.front()).norm() : polylineLength(points);
}

LayerFit fitLayer(const Case& c, const BankStretch& stretch, double area) {
  const double dx = c.numerics.dx;
  const long target = std::max(1L, std::lround(area / (dx * dx)));
  auto count = [&](double t) {
    long n = 0;
    forLatticePointsIn(c, layerPolygon(stretch, t), [&](long, long) { ++n; });
    return n;
  };
  const double len = stretch.length();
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
  // A stretch monotonic in z but jagged (a survey whose noise stays below
  // slope x spacing) gets a mitred offset that zigzags and crosses itself
  // where the thickness exceeds its segments: the fill then leaves holes
  // under the crossings. Such a layer is the dilation too (the mitre stays
  // where it is simple, as for every layer before 2026-12-24).
  if (!stretch.rough && stretch.points.size() > 2 && foldBehindAnEnd(stretch.points) == 0 &&
      selfIntersects(fit.polygon, true)) {
    BankStretch rough = stretch;
    rough.rough = true;
    return fitLayer(c, rough, area);
  }
  return fit;
}

}  // namespace slidewave
