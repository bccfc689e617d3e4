#include "build/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace slidewave {

bool pointInPolygon(const Vec& p, const std::vector<Vec>& poly) {
  bool inside = false;
  const std::size_t n = poly.size();
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec& a = poly[i];
    const Vec& b = poly[j];
    if ((a[1] > p[1]) != (b[1] > p[1])) {
      const double x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
      if (p[0] < x) inside = !inside;
    }
  }
  return inside;
}

double distanceToSegment(const Vec& p, const Vec& a, const Vec& b) {
  const Vec ab = b - a;
  const double l2 = ab.squaredNorm();
  double t = l2 > 0.0 ? (p - a).dot(ab) / l2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

double signedArea2(const std::vector<Vec>& poly) {
  double s = 0.0;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    s += poly[j][0] * poly[i][1] - poly[i][0] * poly[j][1];
  }
  return s;
}

namespace {
double cross(const Vec& o, const Vec& a, const Vec& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}
bool segmentsCross(const Vec& a, const Vec& b, const Vec& c, const Vec& d) {
  const double d1 = cross(c, d, a), d2 = cross(c, d, b);
  const double d3 = cross(a, b, c), d4 = cross(a, b, d);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0)) && d1 != 0 && d2 != 0 && d3 != 0 &&
         d4 != 0;
}
}  // namespace

bool selfIntersects(const std::vector<Vec>& pts, bool closed) {
  const std::size_t n = pts.size();
  const std::size_t edges = closed ? n : n - 1;
  for (std::size_t i = 0; i < edges; ++i) {
    for (std::size_t j = i + 2; j < edges; ++j) {
      if (closed && i == 0 && j == edges - 1) continue;  // adjacent through the closure
      if (segmentsCross(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n])) return true;
    }
  }
  return false;
}

LineSide sideOfLine(const Vec& p, const std::vector<Vec>& line) {
  LineSide out;
  double best = std::numeric_limits<double>::infinity();
  std::size_t seg = 0;
  double tbest = 0.0;
  for (std::size_t s = 0; s + 1 < line.size(); ++s) {
    const Vec ab = line[s + 1] - line[s];
    const double l2 = ab.squaredNorm();
    const double t = l2 > 0.0 ? std::clamp((p - line[s]).dot(ab) / l2, 0.0, 1.0) : 0.0;
    const double d = (p - (line[s] + t * ab)).squaredNorm();
    if (d < best - 1e-12 * l2) {
      best = d;
      seg = s;
      tbest = t;
    }
  }
  auto normal = [&](std::size_t s) {
    const Vec t = (line[s + 1] - line[s]).normalized();
    return Vec(-t[1], t[0]);
  };
  const std::size_t nseg = line.size() - 1;
  Vec n = normal(seg);
  Vec q = line[seg] + tbest * (line[seg + 1] - line[seg]);
  out.within = true;
  if (tbest <= 0.0) {
    if (seg == 0) {
      out.within = (p - line[0]).dot(line[1] - line[0]) >= 0.0;
    } else {
      n = (n + normal(seg - 1)).normalized();
    }
  } else if (tbest >= 1.0) {
    if (seg + 1 == nseg) {
      out.within = (p - line[nseg]).dot(line[nseg - 1] - line[nseg]) >= 0.0;
    } else {
      n = (n + normal(seg + 1)).normalized();
    }
  }
  out.normal = n;
  const double d = std::sqrt(best);
  out.signed_distance = (p - q).dot(n) >= 0.0 ? d : -d;
  return out;
}

}  // namespace slidewave
