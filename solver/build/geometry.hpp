#pragma once
#include <vector>

#include "core/dimension.hpp"

namespace slidewave {

// Even-odd rule; points on an edge count as inside on one side only.
bool pointInPolygon(const Vec& p, const std::vector<Vec>& poly);
double distanceToSegment(const Vec& p, const Vec& a, const Vec& b);
// Twice the signed area; positive for counter-clockwise vertices.
double signedArea2(const std::vector<Vec>& poly);
// True if two non-adjacent edges of the polyline (closed if `closed`) cross.
bool selfIntersects(const std::vector<Vec>& pts, bool closed);

// Where a point lies relative to a polyline whose left side (seen along it)
// is the fluid: the distance to the nearest point, signed positive on the
// left, using the pseudo-normal (mean of the two segment normals) when the
// nearest point is a vertex, and that normal. `within` is false when the
// nearest point is an end of the polyline approached from beyond it.
struct LineSide {
  double signed_distance = 0.0;
  Vec normal = Vec::Zero();
  bool within = false;
};
LineSide sideOfLine(const Vec& p, const std::vector<Vec>& line);

}  // namespace slidewave
