#include "neighbours/cell_grid.hpp"

#include <omp.h>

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

  // Stable counting sort: equal cells keep their previous relative order, so
  // the summation order (and so the bits) depends only on the state. In
  // parallel: each thread counts the keys of its chunk of slots, one thread
  // turns the counts into each (cell, thread)'s first slot, and each thread
  // places its chunk: the order is the serial sort's whatever the threads.
  const std::size_t buckets = static_cast<std::size_t>(dropped) + 1;
  hist_.resize(static_cast<std::size_t>(omp_get_max_threads()) * buckets);
#pragma omp parallel
  {
    const std::size_t nt = static_cast<std::size_t>(omp_get_num_threads());
    const std::size_t t = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t b = n * t / nt, e = n * (t + 1) / nt;
    std::int32_t* h = hist_.data() + t * buckets;
    std::fill(h, h + buckets, 0);
    for (std::size_t i = b; i < e; ++i) {
      const int key = kind[i] == static_cast<std::uint8_t>(Kind::kDropped) ? dropped
                                                                          : cellIndex(x[i], z[i]);
      key_[i] = key;
      ++h[key];
    }
#pragma omp barrier
#pragma omp single
    {
      std::int32_t run = 0;
      for (std::size_t c = 0; c < buckets; ++c) {
        start_[c] = run;
        for (std::size_t u = 0; u < nt; ++u) {
          std::int32_t& slot = hist_[u * buckets + c];
          const std::int32_t count = slot;
          slot = run;
          run += count;
        }
      }
      start_[buckets] = run;
    }
    for (std::size_t i = b; i < e; ++i) order_[h[key_[i]]++] = static_cast<std::int32_t>(i);
  }
  const std::size_t kept = static_cast<std::size_t>(start_[dropped]);
  order_.resize(kept);
  cell_of_.resize(kept);
#pragma omp parallel for schedule(static)
  for (std::size_t k = 0; k < kept; ++k) cell_of_[k] = key_[order_[k]];
  ps.permute(order_, scratch);
}

}  // namespace slidewave
