#include "boundaries/terrain_guard.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "build/geometry.hpp"

namespace slidewave {
namespace {
constexpr auto kFluidKind = static_cast<std::uint8_t>(Kind::kFluid);
// The raster's step, in spacings. The signed distance has slope at most 1,
// so a bilinear read of nodes this far apart is within 0.71 of a step of
// the true value (the distance from a cell's middle to its corners; it is
// exact where one straight segment is nearest to the whole cell): a
// particle the raster puts above -dx + kSuspectMargin cannot be below -dx.
constexpr double kRasterStep = 0.5;
constexpr double kSuspectMargin = 0.4;  // spacings, > 0.71 * kRasterStep

// Whether p, `depth` behind the line, is nearer the plane across one of its
// ends (through the end point, normal to the end segment) than the line: it
// then came into the wall band through the band's end, not through the
// line - as water overtopping a rim where the profile ends falls down its
// undescribed far side - and mirroring it through the line would throw it
// back over the rim.
bool nearerAnEnd(const Vec& p, const std::vector<Vec>& line, const Vec& out_first,
                 const Vec& out_last, double depth) {
  return (line.front() - p).dot(out_first) < depth || (line.back() - p).dot(out_last) < depth;
}
}  // namespace

TerrainGuard::TerrainGuard(const Case& c) : dx_(c.numerics.dx) {
  if (c.terrain.empty() || !(dx_ > 0.0)) return;
  int layers = 1;
  Vec lo = Vec::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const TerrainLine& line : c.terrain) {
    if (line.points.size() < 2) continue;
    const std::vector<Vec>& q = line.points;
    const std::size_t n = q.size();
    lines_.push_back(
        {q, (q[0] - q[1]).normalized(), (q[n - 1] - q[n - 2]).normalized(), line.solid});
    layers = std::max(layers, line.layers);
    for (const Vec& p : line.points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  if (lines_.empty()) return;
  // Fluid reaches the guard's plane only near a line: beyond the wall band
  // and a margin no tile is stored (rasterDistance answers far_ there).
  const double margin = (layers + 2) * dx_;
  const double step = kRasterStep * dx_;
  x0_ = lo[0] - margin;
  z0_ = lo[kVertical] - margin;
  inv_ = 1.0 / step;
  cells_x_ = static_cast<long>(std::ceil((hi[0] - lo[0] + 2.0 * margin) * inv_));
  cells_z_ = static_cast<long>(std::ceil((hi[kVertical] - lo[kVertical] + 2.0 * margin) * inv_));
  tiles_x_ = (cells_x_ + kTile - 1) / kTile;
  tiles_z_ = (cells_z_ + kTile - 1) / kTile;
  far_ = 2.0 * dx_;
  suspect_ = -dx_ + kSuspectMargin * dx_;
  tile_.assign(static_cast<std::size_t>(tiles_x_ * tiles_z_), -1);
  const double side = static_cast<double>(kTile) * step;
  const double half_diagonal = 0.5 * std::sqrt(2.0) * side;
  std::vector<NearLine> near;
  for (const Line& line : lines_) near.emplace_back(line.points, margin);
  for (long tk = 0; tk < tiles_z_; ++tk) {
    for (long ti = 0; ti < tiles_x_; ++ti) {
      // A tile is needed if some line passes within margin of one of its
      // nodes: within margin + half its diagonal of its middle.
      const Vec mid(x0_ + (static_cast<double>(ti) + 0.5) * side,
                    z0_ + (static_cast<double>(tk) + 0.5) * side);
      bool needed = false;
      for (const NearLine& nl : near)
        needed = needed || std::abs(nl.sideAnywhere(mid).signed_distance) <= margin + half_diagonal;
      if (!needed) continue;
      const std::size_t first = sd_.size();
      tile_[static_cast<std::size_t>(tk * tiles_x_ + ti)] = static_cast<std::int32_t>(first);
      sd_.resize(first + kTileNodes, static_cast<float>(far_));
      for (long k = 0; k <= kTile; ++k) {
        for (long i = 0; i <= kTile; ++i) {
          const Vec p(x0_ + static_cast<double>(ti * kTile + i) * step,
                      z0_ + static_cast<double>(tk * kTile + k) * step);
          float& v = sd_[first + static_cast<std::size_t>(k * (kTile + 1) + i)];
          // Beyond a line's end too (the distance to its end point, signed
          // by the end segment's side): continuous there, where far_ would
          // jump; a node it puts behind only makes a particle suspect, and
          // the exact test knows the end.
          for (const NearLine& nl : near)
            v = std::min(v, static_cast<float>(std::min(nl.sideAnywhere(p).signed_distance, far_)));
        }
      }
      // A bilinear read is a weighted mean of one cell's corners: a tile
      // whose nodes are all at or above the suspect level can put no point
      // below it, and is dropped (read as far_); what stays is the tiles the
      // line and the ground near it pass through, so that most particles
      // cost one read of tile_.
      const float least =
          *std::min_element(sd_.begin() + static_cast<std::ptrdiff_t>(first), sd_.end());
      if (least >= static_cast<float>(suspect_)) {
        sd_.resize(first);
        tile_[static_cast<std::size_t>(tk * tiles_x_ + ti)] = -1;
      }
    }
  }
}

double TerrainGuard::rasterDistance(double x, double z) const {
  const double fx = (x - x0_) * inv_, fz = (z - z0_) * inv_;
  if (!(fx >= 0.0 && fz >= 0.0 && fx < static_cast<double>(cells_x_) &&
        fz < static_cast<double>(cells_z_)))
    return far_;
  const auto i = static_cast<std::size_t>(fx), k = static_cast<std::size_t>(fz);
  const std::size_t tile = (k / kTile) * static_cast<std::size_t>(tiles_x_) + i / kTile;
  const std::int32_t first = tile_[tile];
  if (first < 0) return far_;
  const double u = fx - static_cast<double>(i), w = fz - static_cast<double>(k);
  const float* c = sd_.data() + first + (k % kTile) * (kTile + 1) + i % kTile;
  const double a = c[0], b = c[1], e = c[kTile + 1], f = c[kTile + 2];
  return (1.0 - w) * ((1.0 - u) * a + u * b) + w * ((1.0 - u) * e + u * f);
}

std::int64_t TerrainGuard::enforce(ParticleSet& ps, BoxCounters& counters) const {
  if (lines_.empty()) return 0;
  const std::size_t n = ps.size();
  const double plane = -dx_;
  const double suspect = suspect_;
  std::int64_t returned = 0, first_time = 0;
  // Each particle (each id) is handled by one thread: the flags need no lock.
  std::uint8_t* flags = counters.ground_returned.data();
  const std::size_t flag_count = counters.ground_returned.size();
#pragma omp parallel for schedule(static) reduction(+ : returned, first_time)
  for (std::size_t i = 0; i < n; ++i) {
    if (ps.kind[i] != kFluidKind) continue;
    const double x = ps.r[0][i], z = ps.r[kVertical][i];
    if (rasterDistance(x, z) >= suspect) continue;
    const Vec p(x, z);
    // Its depth into the solid: behind the nearest face (header).
    LineSide nearest;
    double depth = std::numeric_limits<double>::infinity();
    for (const Line& line : lines_) {
      const LineSide s = sideOfLine(p, line.points);
      const double d = -s.signed_distance;
      if (s.within && d > 0.0 && d < line.solid && d < depth &&
          !nearerAnEnd(p, line.points, line.out_first, line.out_last, d)) {
        nearest = s;
        depth = d;
      }
    }
    if (!std::isfinite(depth) || !(depth > -plane)) continue;
    // Mirror through the plane at -dx along the line's normal, as
    // Box::enforce mirrors through a side of the box.
    const Vec& nrm = nearest.normal;
    const double excess = plane - nearest.signed_distance;
    Vec v(ps.v[0][i], ps.v[kVertical][i]);
    const double vn = v.dot(nrm);
    if (vn < 0.0) v -= 2.0 * vn * nrm;
    for (int d = 0; d < kDim; ++d) {
      ps.r[d][i] += 2.0 * excess * nrm[d];
      ps.v[d][i] = v[d];
    }
    ++returned;
    const std::uint64_t id = ps.id[i];
    if (id < flag_count && flags[id] == 0) {
      flags[id] = 1;
      ++first_time;
    }
  }
  counters.ground_returns += returned;
  counters.ground_returned_particles += first_time;
  return returned;
}

}  // namespace slidewave
