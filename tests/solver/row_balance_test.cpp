// How the pair passes split the rows of cells among the threads
// (RowBalance, forEachRowInTwoPhases in physics/rates.hpp).
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <random>
#include <thread>
#include <vector>

#include "physics/rates.hpp"

namespace slidewave {
namespace {

// Feeds `balance` calls in which thread t processes slots at rate[t] per
// second and returns the shares after `calls` calls.
std::vector<double> sharesAfter(RowBalance& balance, const std::vector<double>& rate, int calls) {
  const int nt = static_cast<int>(rate.size());
  for (int c = 0; c < calls; ++c) {
    balance.begin(nt);
    const std::int64_t total = 10000;
    for (int t = 0; t < nt; ++t) {
      const std::int64_t slots = balance.bound(t + 1, nt, total) - balance.bound(t, nt, total);
      balance.record(t, nt, slots, static_cast<double>(slots) / rate[t]);
    }
    balance.update();
  }
  return balance.shares();
}

TEST(RowBalance, GivesEachThreadSlotsInProportionToItsSpeed) {
  // One core 30 % slower than the other (as measured on this machine kind):
  // equal times need shares 1 / 1.7 and 0.7 / 1.7.
  RowBalance balance;
  const std::vector<double> s = sharesAfter(balance, {1.0e6, 0.7e6}, 30);
  EXPECT_NEAR(s[0], 1.0 / 1.7, 1e-3);
  EXPECT_NEAR(s[1], 0.7 / 1.7, 1e-3);
  // Equal speeds: equal shares again (the split follows a change of speed).
  const std::vector<double> e = sharesAfter(balance, {1.0e6, 1.0e6}, 30);
  EXPECT_NEAR(e[0], 0.5, 1e-3);
}

TEST(RowBalance, StartsEvenAndNeverStarvesAThread) {
  RowBalance balance;
  balance.begin(4);
  for (int t = 0; t < 4; ++t) EXPECT_DOUBLE_EQ(balance.shares()[t], 0.25);
  EXPECT_EQ(balance.bound(0, 4, 1000), 0);
  EXPECT_EQ(balance.bound(4, 4, 1000), 1000);
  // A thread 1000 times slower keeps a fifth of an equal share, so that it
  // is measured again and can win its slots back (about: the shares are
  // renormalised after the floor).
  const std::vector<double> s = sharesAfter(balance, {1e6, 1e6, 1e6, 1e3}, 50);
  EXPECT_NEAR(s[3], 0.2 / 4, 0.005);
  double sum = 0.0;
  for (double x : s) sum += x;
  EXPECT_NEAR(sum, 1.0, 1e-12);
  // A team of another size than the tables: equal shares, no reads past them.
  EXPECT_EQ(balance.bound(1, 2, 1000), 500);
}

// 5,000 particles in a 1 x 0.6 m box, denser near the bottom, sorted into
// cells of 0.04 m (15 rows).
void randomGrid(ParticleSet& ps, CellGrid& grid) {
  ParticleSet scratch;
  const std::size_t n = 5000;
  ps.resize(n);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(0.0, 1.0), uz(0.0, 0.6);
  for (std::size_t i = 0; i < n; ++i) {
    ps.r[0][i] = ux(rng);
    ps.r[kVertical][i] = uz(rng) * uz(rng) / 0.6;  // denser near the bottom
    ps.id[i] = i;
  }
  grid.configure(Vec(0.0, 0.0), Vec(1.0, 0.6), 0.04, 0.0);
  grid.sort(ps, scratch);
}

TEST(RowBalance, EverySlotIsVisitedOnceWhateverTheShares) {
  ParticleSet ps;
  CellGrid grid;
  randomGrid(ps, grid);
  const std::size_t n = ps.size();
  const int saved = omp_get_max_threads();
  omp_set_num_threads(std::max(2, saved));
  RowBalance balance;
  // Skew the shares far from even, as a slow core would.
  std::vector<double> rate(omp_get_max_threads(), 1e6);
  rate[0] = 0.25e6;
  sharesAfter(balance, rate, 20);
  ASSERT_LT(balance.shares()[0], 0.5 / omp_get_max_threads());
  std::vector<int> visits(n, 0);
  forEachRowInTwoPhases(grid, balance, [&](std::int32_t b, std::int32_t e) {
    for (std::int32_t i = b; i < e; ++i) ++visits[i];  // a row is one thread's
    return false;
  });
  omp_set_num_threads(saved);
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(visits[i], 1) << "slot " << i;
}

// The pair passes rely on this order: an odd row's pairs write its row and
// the one above, as do the even rows below and above it, so it must start
// only after both have ended; and the pieces of a row cut between two
// bands run left to right, one after the other. Four threads (more band
// edges than two) with uneven shares, the even rows slowed, and with them
// any piece that did not wait would start too early.
TEST(RowBalance, AnOddRowStartsOnlyAfterTheEvenRowsBesideItHaveEnded) {
  ParticleSet ps;
  CellGrid grid;
  randomGrid(ps, grid);
  const int rows = grid.cellsZ();
  const int saved = omp_get_max_threads();
  omp_set_num_threads(4);
  RowBalance balance;
  sharesAfter(balance, {1.0e6, 0.6e6, 1.3e6, 0.9e6}, 20);
  struct Piece {
    int row;
    std::int32_t begin, end;
    int started, ended;
  };
  std::atomic<int> clock{0}, count{0};
  std::vector<Piece> log(4 * rows + 8);
  auto rowOf = [&](std::int32_t slot) { return grid.cellOfSlot(slot) / grid.cellsX(); };
  int cut_rows = 0;
  for (int call = 0; call < 3; ++call) {
    count = 0;
    std::vector<int> visits(ps.size(), 0);
    forEachRowInTwoPhases(grid, balance, [&](std::int32_t b, std::int32_t e) {
      Piece p{rowOf(b), b, e, clock++, 0};
      for (std::int32_t i = b; i < e; ++i) ++visits[i];
      if (p.row % 2 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
      p.ended = clock++;
      log[count++] = p;
      return false;
    });
    for (std::size_t i = 0; i < ps.size(); ++i) ASSERT_EQ(visits[i], 1) << "slot " << i;
    const int n = count.load();
    for (int a = 0; a < n; ++a) {
      const Piece& p = log[a];
      for (int b = 0; b < n; ++b) {
        const Piece& q = log[b];
        if (p.row % 2 == 1 && (q.row == p.row - 1 || q.row == p.row + 1)) {
          EXPECT_GT(p.started, q.ended)
              << "odd row " << p.row << " before row " << q.row << ", call " << call;
        }
        if (q.row == p.row && q.begin < p.begin) {
          EXPECT_GT(p.started, q.ended) << "row " << p.row << ": a piece before the one on its "
                                        << "left ended, call " << call;
        }
      }
      for (int b = 0; b < n; ++b)
        cut_rows += a != b && log[b].row == p.row && log[b].begin < p.begin;
    }
  }
  omp_set_num_threads(saved);
  EXPECT_GT(cut_rows, 0) << "no row was cut between two bands: the test saw no pieces";
}

}  // namespace
}  // namespace slidewave
