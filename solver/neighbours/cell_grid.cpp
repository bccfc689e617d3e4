#include "neighbours/cell_grid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace slidewave {

void CellGrid::configure(const Vec& lo, const Vec& hi, double cell_size, double pad) {
  if (!(cell_size > 0.0)) throw std::invalid_argument("CellGrid: cell size must be positive");
  cell_ = cell_size;
  inv_cell_ = 1.0 / cell_size;
  const double margin = pad + cell_size;
  for (int d = 0; d < kDim; ++d) {
    origin_[d] = lo[d] - margin;
    const double extent = hi[d] - lo[d] + 2.0 * margin;
    n_[d] = static_cast<int>(std::ceil(extent * inv_cell_)) + 1;
  }
  const std::int64_t cells = static_cast<std::int64_t>(n_[0]) * n_[1];
  if (cells > (std::int64_t{1} << 30)) {
    throw std::invalid_argument("CellGrid: domain too large for the particle spacing");
  }
  start_.assign(static_cast<std::size_t>(cells) + 2, 0);
}

bool CellGrid::covers(double x, double z) const {
  const double fx = (x - origin_[0]) * inv_cell_;
  const double fz = (z - origin_[1]) * inv_cell_;
  return fx >= 1.0 && fz >= 1.0 && fx < n_[0] - 1 && fz < n_[1] - 1;
}

void CellGrid::sort(ParticleSet& ps, ParticleSet& scratch) {
  const std::size_t n = ps.size();
  key_.resize(n);
  order_.resize(n);
  cell_of_.resize(n);
  const double* x = ps.r[0].data();
  const double* z = ps.r[kVertical].data();
  const std::uint8_t* kind = ps.kind.data();
  const int dropped = static_cast<int>(cellCount());  // the extra last bucket
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i)
    key_[i] = kind[i] == static_cast<std::uint8_t>(Kind::kDropped) ? dropped : cellIndex(x[i], z[i]);

  // Stable counting sort: equal cells keep their previous relative order, so
  // the summation order (and so the bits) depends only on the state.
  std::fill(start_.begin(), start_.end(), 0);
  for (std::size_t i = 0; i < n; ++i) ++start_[key_[i] + 1];
  for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
  // start_[c] is now the first slot of cell c; use it as a moving cursor.
  for (std::size_t i = 0; i < n; ++i) {
    const int c = key_[i];
    order_[start_[c]++] = static_cast<std::int32_t>(i);
  }
  // The cursors now sit at the end of each cell, i.e. at the next cell's
  // start: shift back by one cell.
  for (std::size_t c = start_.size() - 1; c > 0; --c) start_[c] = start_[c - 1];
  start_[0] = 0;
  const std::size_t kept = static_cast<std::size_t>(start_[dropped]);
  order_.resize(kept);
  cell_of_.resize(kept);
  for (std::size_t k = 0; k < kept; ++k) cell_of_[k] = key_[order_[k]];
  ps.permute(order_, scratch);
}

}  // namespace slidewave
