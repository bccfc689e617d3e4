#pragma once
// Reservoir scenarios: a site (ground profile across the valley and a filling
// level) and landslides turned into the regions and terrain of a Case. Pure
// geometry; the scenario layer validates the message and names the fields.
#include <string>
#include <vector>

#include "core/case.hpp"

namespace slidewave {

// The water body of a valley: the part of the region above `ground` and below
// `level` that holds the ground's deepest point, as a polygon closed along
// the water line. Empty, with `error` set, when the level is not above the
// floor or not below the rim on both sides.
std::vector<Vec> waterPolygon(const std::vector<Vec>& ground, double level, std::string& error);

// The ground as the water behind a dam sees it: the profile from its
// upstream end (the front for downstream_positive, else the back) to where it
// first reaches x, then up the dam's face to (x, top); in the ground's order.
// So a reservoir held by a dam needs no ground above the filling level beyond
// the dam (an along-valley section whose valley falls away downstream):
// waterPolygon on it ends the water at the face. The ground unchanged when
// the upstream end is not short of x (nothing to hold).
std::vector<Vec> groundHeldByDam(const std::vector<Vec>& ground, double x, double top,
                                 bool downstream_positive);

// The stretch of a bank a slope layer lies on, in the ground's order (the
// fluid side on the left of its direction): walking up the bank from its low
// end, from where it last leaves z_bottom to where it first reaches z_top.
// Between the two it may dip or bump (a survey's noise, a bench): it is then
// rough, and the layer's top is the stretch dilated by the thickness
// (layerPolygon).
struct BankStretch {
  std::vector<Vec> points;
  bool rough = false;  // not strictly monotonic in z
  // The length a thickness is estimated from: along the stretch when smooth,
  // along its chord when rough (a noisy survey's zigzag is longer than the
  // slope it describes).
  double length() const;
};

// The stretch of ground[first..last] between z_bottom and z_top. Empty, with
// `error` set, when the bank's ends do not span both elevations, or when a
// rough stretch folds back along its chord (no layer of one thickness on it).
BankStretch bankStretch(const std::vector<Vec>& ground, int first, int last, double z_bottom,
                        double z_top, std::string& error);

// A layer of `thickness` on the stretch. Smooth: the stretch and its offset
// along the vertex normals (mitred). Rough: the stretch and the upper
// envelope of the points within `thickness` of it, sampled along its chord,
// the ends square to the chord (a mitre on a zigzag would spike and cross
// itself).
std::vector<Vec> layerPolygon(const BankStretch& stretch, double thickness);

double polylineLength(const std::vector<Vec>& line);

// z of the polyline where it first reaches x (linear between vertices); NaN
// when x is outside its x range.
double elevationAt(const std::vector<Vec>& line, double x);

struct LayerFit {
  std::vector<Vec> polygon;
  double thickness = 0.0;
  long particles = 0;    // lattice points filled
  double area = 0.0;     // particles x dx^2
  bool dilated = false;  // the rough layer's polygon (layerPolygon), not the mitre
};

// Chooses the layer thickness so that the particles the builder puts into it
// (forLatticePointsIn on `c`, whose domain, dx and terrain must be final)
// cover `area` to the nearest particle: the smallest thickness whose
// particle count reaches round(area / dx^2). A smooth stretch whose mitred
// layer would cross itself (a jagged survey) gets the rough layer.
LayerFit fitLayer(const Case& c, const BankStretch& stretch, double area);

}  // namespace slidewave
