#pragma once
// The hot loop: accelerations, eq. (4), and density rates, eq. (8), of every
// fluid particle from its neighbours (fluid, images and wall particles).
//
//  pressure   -sum_j m_j (p_i + p_j) / (rho_i rho_j) grad_i W_ij          eq. (4)
//  viscous    sum_j m_j mu_ij r_ij.grad_i W_ij / (rho_i rho_j (r^2 + eta^2)) v_ij,
//             mu_ij = 4 mu_i mu_j / (mu_i + mu_j) (twice the harmonic mean, = mu_i + mu_j
//             for equal viscosities), with mu the effective viscosity of eq. (6) for
//             non-Newtonian materials (effectiveViscosity below); a wall particle takes
//             mu_j = mu_i. The harmonic mean keeps the shear stress continuous across a
//             viscosity jump (Cleary 1998): water next to a slide at its 1e6 Pa s cap sees
//             about twice its own viscosity, not the slide's, which with the arithmetic
//             mean broke the viscous time-step limit at the slide's surface (measured:
//             the Pontesei run blew up at t = 6.7 s).
//             the Morris, Fox & Zhu (1997) form of (1/rho) div T with T = 2 mu S, eq. (5):
//             for incompressible Newtonian flow div(2 mu S) = div(mu grad v), and this
//             first-derivative form avoids the odd-even decoupling of the nested
//             SPH second derivative of the paper's stress-tensor sum.
//  artificial -sum_j m_j Pi_ij grad_i W_ij, Pi_ij = -alpha c h v_ij.r_ij / (rho_ij (r^2 + eta^2))
//             for approaching pairs (Monaghan 1992), optional
//  continuity rho_i sum_j (m_j / rho_j) v_ij.grad_i W_ij: eq. (8) with the neighbour's
//             volume m_j/rho_j in place of m_j/rho_i, identical for one material and
//             correct across density jumps (Colagrossi & Landrini 2003)
//  diffusion  delta-SPH term -2 delta h c sum_j (rho_j - rho_i - rho^H_ji) F_ij V_j
//             (Molteni & Colagrossi 2009; with the hydrostatic part rho^H removed after
//             Fourtakas et al. 2019), between particles of the same material.
//
// The two halves are separate passes because the time integrator needs the
// density at the new positions before the pressure force (see
// time/simulation.cpp).
//
// Each pair is visited once (CellGrid's half stencil) and its term added to
// both particles with the signs and the partner's values that the full sum
// over j of each would use. Rows of cells are processed in two phases, the
// even rows, then the odd ones, an odd row only once the even rows below and
// above it are done: a row's pairs touch only that row and the one above, so
// no two threads write the same particle, with no atomics in the pair loops
// (a counter per row says how many of its pieces are done); a row is done in
// slot order, by one thread or in pieces one after the other, so every
// particle's sums are added in the same order whatever the thread count or
// the schedule (bit-identical results on 1 and 2 threads). Half the pair work of visiting every
// pair from both sides (measured in docs/performance.md).
#include <omp.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <thread>
#include <type_traits>
#include <vector>

#include "core/case.hpp"
#include "core/particles.hpp"
#include "neighbours/cell_grid.hpp"

namespace slidewave {

struct RateParams {
  double h = 0.0;
  double c = 0.0;  // speed of sound for diffusion and artificial viscosity
  DiffusionKind diffusion = DiffusionKind::kFourtakas;
  double delta = 0.1;
  double artificial_viscosity = 0.0;
  bool laminar = true;
  // The density pass also counts each fluid particle's boundary neighbours
  // (PairList::kBoundaryNeighbours; numerics.stretch_below_pressure_floor).
  bool count_boundary = false;
  // ... and its fluid neighbours of its own material (PairList::kSameMaterial;
  // numerics.lone_particles_take_ambient_pressure).
  bool count_same = false;
  // numerics.implicit_viscosity: the laminar term of the pairs with
  // implicitPair(...) is left to ImplicitViscosity (physics/implicit_viscosity.hpp);
  // alpha h^2 / (2 dt) of the step, infinite without the implicit update.
  double implicit_nu = std::numeric_limits<double>::infinity();
  Vec accel = Vec::Zero();   // gravity plus body force
  std::vector<double> rho0;  // per material
  // Per material: 1 when it sees terrain wall particles as no slip, 0 free
  // slip, -1 as the particle's terrain line says (its `flips` byte).
  std::vector<std::int8_t> terrain_no_slip;
  std::vector<Rheology> rheology;  // per material; max_viscosity, regularisation resolved
  bool non_newtonian = false;      // any material with a yield stress or n != 1
  // Controlled slip (terrain_no_slip == 2; see addWallFriction).
  struct WallLaw {
    double inv_delta = 0.0;  // 1 / layer thickness; 0: the material has no controlled slip
    Rheology law;            // resolved
  };
  std::vector<WallLaw> wall_law;       // per material
  bool controlled_slip = false;        // any material with it
  const double* wall_share = nullptr;  // WallTable::share, by wall table index (aux)
  double dt = 0.0;                     // the step being taken, for the friction limit
  // The boundaries' work (Simulation's wall_work_; docs/physics.md, "Energy"):
  // per slot, what the pressure terms between a fluid particle and boundary
  // particles (wall, body and boundary-image particles: their pressure is
  // extrapolated from the fluid, not a pair's reaction; mirror images of
  // the fluid are not boundaries and conserve energy in the pair sums) put
  // into it. Null: not counted (a case with no boundary particles).
  struct WallWork {
    // Density pass: sum over boundary partners j of V_j v_ij.grad_i W_ij, the
    // boundaries' share of eq. (8)'s rate / rho_i.
    double* cont = nullptr;
    // Acceleration pass: the pressure term of eq. (4) from boundary partners
    // (its acceleration), and over body partners j the body's side,
    // -m_i a_ij.v_j with v_j the velocity of the body's material point
    // (body_velocity, by the body particle's aux).
    double* ax = nullptr;
    double* az = nullptr;
    double* body = nullptr;
    const Vec* body_velocity = nullptr;
  } wall_work;
};

// The velocity a fluid particle of terrain mode `mode` (see
// RateParams::terrain_no_slip) sees at wall particle j in the viscous term:
// wall particles carry the mirrored (free-slip) velocity in v and the
// reversed (no-slip) velocity in a (see boundaries/wall_particles.hpp).
// The flag is bit 0 of the `flips` byte (a boundary image keeps its own
// flips above it, boundaries/box.cpp).
inline bool wallIsNoSlip(std::int8_t mode, std::uint8_t line_flag) {
  return mode == 1 || (mode < 0 && (line_flag & 1u) != 0);
}

// mu_ij of eq. (5)'s pair term: twice the harmonic mean (see the head
// comment). One function for every pass that needs it, so that the
// acceleration pass and the implicit update (implicitPair) agree to the bit.
inline double pairViscosity(double mu_i, double mu_j) {
  const double musum = mu_i + mu_j;
  return musum > 0.0 ? 4.0 * mu_i * mu_j / musum : 0.0;
}

// A pair whose viscous rate mu_ij / (2 min(rho_i, rho_j)) exceeds
// implicit_nu = alpha h^2 / (2 dt), i.e. whose explicit laminar term would
// break eq. (10)'s viscous limit at the step's dt: the implicit update takes
// it. Never true for an infinite implicit_nu.
inline bool implicitPair(double muij, double rho_i, double rho_j, double implicit_nu) {
  return muij > 2.0 * implicit_nu * std::min(rho_i, rho_j);
}

// How a pass over the rows of cells splits them among the threads. Equal
// slot counts per thread are not equal times: a slot's cost depends on its
// neighbours, and on this machine kind one core runs the pair loops 25-30 %
// slower than the other (the same binary pinned to each, docs/performance.md),
// so with equal shares the faster thread waited at the end of the pass for up
// to a fifth of it. Each call measures every thread's busy time and slots;
// the next call gives each thread a share of slots proportional to its
// measured rate (slots per second), averaged with the old share so that
// noise in one step does not swing the split. Which thread takes which
// cells does not change any result (forEachRowInTwoPhases keeps the order of
// one thread); it only changes how long the others wait.
//
// It also holds the pass's row counters (forEachRowInTwoPhases): how many
// of row r's pieces are done in the current call (its epoch).
class RowBalance {
 public:
  RowBalance() = default;
  // Copies start afresh (the row counters are atomics; the shares are re-learnt).
  RowBalance(const RowBalance&) {}
  RowBalance& operator=(const RowBalance&) { return *this; }

  // Before the parallel region: sizes the tables for nt threads and `rows`
  // rows of cells (allocates only when either changes), clears the last
  // measurements and starts a new epoch of the row counters.
  void begin(int nt, int rows = 0) {
    if (threads_ != nt) {
      threads_ = nt;
      share_.assign(nt, 1.0 / nt);
      edge_.resize(nt + 1);
      for (int t = 0; t <= nt; ++t) edge_[t] = static_cast<double>(t) / nt;
      rate_.assign(nt, 0.0);
    }
    std::fill(rate_.begin(), rate_.end(), 0.0);
    if (rows > rows_) {
      flags_.reset(new std::atomic<std::uint64_t>[rows]);
      for (int r = 0; r < rows; ++r) flags_[r].store(0, std::memory_order_relaxed);
      rows_ = rows;
    }
    ++epoch_;
  }
  // First slot (counted over all rows) of thread t's band.
  std::int64_t bound(int t, int nt, std::int64_t total) const {
    if (t >= nt) return total;
    if (nt != threads_) return total * t / nt;  // a team of another size: equal shares
    return static_cast<std::int64_t>(edge_[t] * static_cast<double>(total));
  }
  // Inside the region, each thread its own entry: slots taken, busy seconds.
  void record(int t, int nt, std::int64_t slots, double seconds) {
    if (nt == threads_ && slots > 0 && seconds > 0.0)
      rate_[t] = static_cast<double>(slots) / seconds;
  }
  // After the region: each measured thread's share moves halfway to its
  // rate's fraction of the measured threads' rates.
  void update() {
    if (threads_ < 2) return;
    double rates = 0.0, shares = 0.0;
    for (int t = 0; t < threads_; ++t)
      if (rate_[t] > 0.0) {
        rates += rate_[t];
        shares += share_[t];
      }
    if (rates <= 0.0) return;
    double sum = 0.0;
    for (int t = 0; t < threads_; ++t) {
      if (rate_[t] > 0.0) share_[t] = 0.5 * share_[t] + 0.5 * shares * rate_[t] / rates;
      share_[t] = std::max(share_[t], kMinShare / threads_);
      sum += share_[t];
    }
    edge_[0] = 0.0;
    for (int t = 0; t < threads_; ++t) {
      share_[t] /= sum;
      edge_[t + 1] = edge_[t] + share_[t];
    }
    edge_[threads_] = 1.0;
  }
  const std::vector<double>& shares() const { return share_; }

  // Row counters, inside the region: how many pieces of row r are done in
  // this call (release / acquire: a piece's writes are seen by the thread
  // that waited for it).
  void markPieces(int row, int done) {
    flags_[row].store(epoch_ << 20 | static_cast<std::uint64_t>(done), std::memory_order_release);
  }
  int piecesDone(int row) const {
    const std::uint64_t v = flags_[row].load(std::memory_order_acquire);
    return (v >> 20) == epoch_ ? static_cast<int>(v & 0xfffff) : 0;
  }

 private:
  static constexpr double kMinShare = 0.2;  // of an equal share: a starved thread is not measured
  int threads_ = 0;
  std::vector<double> share_;  // fraction of the slots per thread, sums to 1
  std::vector<double> edge_;   // cumulative shares: edge[0] = 0, edge[nt] = 1
  std::vector<double> rate_;   // slots per busy second in the last call; 0: not measured
  std::unique_ptr<std::atomic<std::uint64_t>[]> flags_;
  int rows_ = 0;
  std::uint64_t epoch_ = 0;
};

// The pairs found by the density pass, each once (from the particle whose
// half stencil holds the other; at least one of the two is fluid), with the
// kernel factor F(r_ij), reused by the acceleration pass of the same step
// (positions do not move in between): the second pass does no distance
// tests, square roots or kernel evaluations. Fixed stride per slot so that
// both passes stay parallel without atomics; sized once, grown only if a
// particle ever has more pairs than the stride.
struct PairList {
  int stride = 0;
  std::vector<std::int32_t> count;  // per slot
  std::vector<std::int32_t> index;  // slot * stride + k
  std::vector<double> factor;       // F(r_ij) of the same pair
  std::vector<double> volume;       // m_j / rho_j of each slot, per pass
  std::vector<double> inv_rho;      // 1 / rho_j of each slot, acceleration pass
  // Per-slot sums the passes accumulate from both sides of a pair.
  std::array<std::vector<double>, 5> sum;
  // sum[kNeighbours] after the density pass: how many particles (fluid or
  // boundary) lie within the support of each fluid slot; valid until the
  // next pass clears the sums (the step's density update reads it).
  static constexpr int kNeighbours = 2;
  // sum[kBoundaryNeighbours]: how many of them are boundary particles (with
  // RateParams::count_boundary only).
  static constexpr int kBoundaryNeighbours = 3;
  // sum[kSameMaterial]: how many of them are fluid particles of its own
  // material (RateParams::count_same only; the density update reads it).
  static constexpr int kSameMaterial = 4;
  std::vector<std::uint8_t> flag;  // per slot, a pass's own use
  // How each pass splits the rows among the threads (kept from step to step).
  enum Pass { kDensityPass, kViscosityPass, kAccelerationPass, kViscousSolvePass, kPasses };
  std::array<RowBalance, kPasses> balance;
  void prepare(std::size_t n) {
    count.resize(n);
    index.resize(n * static_cast<std::size_t>(stride));
    factor.resize(n * static_cast<std::size_t>(stride));
  }
  // The pair list of one slot: partner slots and their F.
  std::int32_t* partners(std::size_t slot) { return index.data() + slot * stride; }
  double* factors(std::size_t slot) { return factor.data() + slot * stride; }
  const std::int32_t* partners(std::size_t slot) const { return index.data() + slot * stride; }
  const double* factors(std::size_t slot) const { return factor.data() + slot * stride; }
  // Zeroed sums 0..k-1 over n slots, and `also` (n values) if not null.
  void clearSums(std::size_t n, int k, double* also = nullptr) {
    for (int c = 0; c < k; ++c) sum[c].resize(n);
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (int c = 0; c < k; ++c) sum[c][i] = 0.0;
      if (also) also[i] = 0.0;
    }
  }
  // Particle volumes m/rho for the pass about to run: one division per
  // particle instead of one per pair.
  void computeVolumes(const ParticleSet& ps, bool with_inverse = false) {
    const std::size_t n = ps.size();
    volume.resize(n);
    if (with_inverse) inv_rho.resize(n);
    double* __restrict vol = volume.data();
    double* __restrict inv = inv_rho.data();
    const double* __restrict m = ps.m.data();
    const double* __restrict rho = ps.rho.data();
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      vol[i] = m[i] / rho[i];
      if (with_inverse) inv[i] = 1.0 / rho[i];
    }
  }
};

// Runs fn(begin, end) over the slots of every row of cells, each even row
// before the odd rows next to it (see the top of this file). `flag` is OR-ed
// over all calls' return values.
//
// Each thread takes a contiguous band of cells holding its share of the
// slots (a cell goes to the thread where its middle slot falls), so a band
// may begin and end inside a row: such a row is cut into pieces, done left
// to right (each piece waits for the one before it: their stencils overlap,
// and each particle's sums keep the order of one thread). The bands follow
// the cell table, so a thread works on nearly the same particles in the
// density, viscosity and acceleration passes of a step and from step to step:
// they stay in its own core's cache. Handing out single rows on demand
// (schedule(dynamic, 1)) balanced as well but moved each row's data between
// the cores pass after pass: 12-17 % slower on 2 threads (docs/
// performance.md); a plain static split of the rows, blind to how many
// particles each holds, was 40-70 % slower. Whole rows as the unit (before
// 2026-12-16) left each pass's end off by half a row on average: 3-7 % of a
// pass at the sizes of the benchmark and of Pontesei (measured).
//
// No barrier between the phases: an odd row writes its own row and the one
// above, as do the even rows below and above it, so it waits only for those
// two (a counter of done pieces per row, in `balance`); inside a band they
// are the thread's own, done in its first phase, so only a band's edges can
// wait. The order within a phase puts first what other threads need and
// last what needs them: the piece at the top of the band (the band above
// continues the row), then the lowest and the highest whole even rows (the
// neighbours' odd rows need them), the other rows, and the piece at the
// bottom of the band last; odd rows upwards, so that the one below the band
// above comes when that band's first phase has long ended. Every particle
// still gets the pair terms of the row below it and of its own row in the
// same order as on one thread: the results do not depend on the thread
// count or the shares.
//
// The shares come from `balance`, which measures each thread's busy time in
// the pass and moves slots from the slower to the faster (RowBalance above).
inline constexpr int kMaxThreads = 1024;  // slidewave-run --threads' limit

template <class Fn>
bool forEachRowInTwoPhases(const CellGrid& grid, RowBalance& balance, Fn&& fn) {
  const int rows = grid.cellsZ();
  const std::int64_t nx = grid.cellsX();
  const std::int64_t cells = grid.cellCount();
  const std::int64_t base = grid.cellBegin(0);
  const std::int64_t total = grid.cellBegin(cells) - base;
  bool flag = false;
  balance.begin(omp_get_max_threads(), rows);
#pragma omp parallel reduction(|| : flag)
  {
    const int nt = omp_get_num_threads(), t = omp_get_thread_num();
    const double start = omp_get_wtime();
    double waited = 0.0;
    // Where each band begins: the first cell whose middle slot lies at or
    // past the band's first slot (middle slots never decrease with the cell).
    // Every thread finds all of them, into its own table on the stack.
    std::array<std::int64_t, kMaxThreads + 1> cuts;
    const int bands = std::min(nt, kMaxThreads);
    for (int u = 0; u <= bands; ++u) {
      if (u == 0 || u == bands) {
        cuts[u] = u == 0 ? 0 : cells;
        continue;
      }
      const std::int64_t b = balance.bound(u, bands, total);
      std::int64_t lo = 0, hi = cells;
      while (lo < hi) {
        const std::int64_t c = (lo + hi) / 2;
        const std::int64_t mid =
            grid.cellBegin(c) - base + (grid.cellBegin(c + 1) - grid.cellBegin(c)) / 2;
        if (mid < b)
          lo = c + 1;
        else
          hi = c;
      }
      cuts[u] = lo;
    }
    // The cuts inside (a, b]: where a row's pieces begin (a band may be empty).
    auto cutsIn = [&](std::int64_t a, std::int64_t b) {
      int n = 0;
      for (int u = 1; u < bands; ++u)
        if (cuts[u] > a && cuts[u] <= b && cuts[u] != cuts[u - 1]) ++n;
      return n;
    };
    auto pieces = [&](int r) { return 1 + cutsIn(r * nx, (r + 1) * nx - 1); };
    // Threads past kMaxThreads (more than any machine here) take no band.
    const std::int64_t A = t < bands ? cuts[t] : cells, B = t < bands ? cuts[t + 1] : cells;
    // Row r's piece [c0, c1) of this band: waits for the pieces of the row
    // before it and, in an odd row, for the even rows beside it.
    auto run = [&](int r, std::int64_t c0, std::int64_t c1) {
      const int k = c0 > r * nx ? cutsIn(r * nx, c0) : 0;
      auto ready = [&] {
        if (balance.piecesDone(r) < k) return false;
        if (r % 2 == 0) return true;
        return balance.piecesDone(r - 1) >= pieces(r - 1) &&
               (r + 1 >= rows || balance.piecesDone(r + 1) >= pieces(r + 1));
      };
      if (!ready()) {
        const double w0 = omp_get_wtime();
        for (int spins = 0; !ready(); ++spins)
          if (spins > 1000) std::this_thread::yield();
        waited += omp_get_wtime() - w0;
      }
      const std::int32_t b = grid.cellBegin(c0), e = grid.cellBegin(c1);
      if (e > b && fn(b, e)) flag = true;
      balance.markPieces(r, k + 1);
    };
    if (A < B) {
      const int ra = static_cast<int>(A / nx), rb = static_cast<int>((B - 1) / nx);
      const bool bottom_piece = A > ra * nx;      // the band begins inside row ra
      const bool top_piece = B < (rb + 1) * nx;   // and ends inside row rb
      const int wa = bottom_piece ? ra + 1 : ra;  // its whole rows: [wa, wb]
      const int wb = top_piece ? rb - 1 : rb;
      auto piece = [&](int r) {  // the band's part of row r
        run(r, std::max<std::int64_t>(A, r * nx), std::min<std::int64_t>(B, (r + 1) * nx));
      };
      const bool single = ra == rb && (bottom_piece || top_piece);  // one piece, one row
      for (int parity = 0; parity < 2; ++parity) {
        if (single) {
          if (ra % 2 == parity) piece(ra);
          continue;
        }
        if (top_piece && rb % 2 == parity) piece(rb);
        const int first = wa + ((wa & 1) != parity), last = wb - ((wb & 1) != parity);
        if (first <= last) {
          if (parity == 0) {
            piece(first);
            if (last > first) piece(last);
            for (int r = first + 2; r < last; r += 2) piece(r);
          } else {
            for (int r = first; r <= last; r += 2) piece(r);
          }
        }
        if (bottom_piece && ra % 2 == parity) piece(ra);
      }
    }
    if (t < bands)
      balance.record(t, bands, grid.cellBegin(B) - grid.cellBegin(A),
                     omp_get_wtime() - start - waited);
  }
  balance.update();
  return flag;
}

// Shared set-up of both passes: raw pointers into the particle arrays.
struct PairView {
  const double* __restrict x;
  const double* __restrict z;
  const double* __restrict vx;
  const double* __restrict vz;
  const double* __restrict rho;
  const double* __restrict p;
  const double* __restrict m;
  const double* __restrict mu;
  const double* wvx;  // kWall, kBody: no-slip velocity (stored in a); aliases the output
  const double* wvz;
  const std::uint8_t* __restrict kind;
  const std::uint8_t* __restrict mat;
  const std::uint8_t* __restrict flips;
  const std::int32_t* __restrict aux;
  explicit PairView(const ParticleSet& ps)
      : x(ps.r[0].data()),
        z(ps.r[kVertical].data()),
        vx(ps.v[0].data()),
        vz(ps.v[kVertical].data()),
        rho(ps.rho.data()),
        p(ps.p.data()),
        m(ps.m.data()),
        mu(ps.mu.data()),
        wvx(ps.a[0].data()),
        wvz(ps.a[kVertical].data()),
        kind(ps.kind.data()),
        mat(ps.material.data()),
        flips(ps.flips.data()),
        aux(ps.aux.data()) {}
};

inline constexpr std::uint8_t kFluidKindByte = static_cast<std::uint8_t>(Kind::kFluid);
inline constexpr std::uint8_t kBodyKindByte = static_cast<std::uint8_t>(Kind::kBody);
inline constexpr std::uint8_t kWallKindByte = static_cast<std::uint8_t>(Kind::kWall);
inline constexpr std::uint8_t kGhostKindByte = static_cast<std::uint8_t>(Kind::kGhost);

// Density rate: continuity (8) and, if enabled, delta-SPH diffusion.
template <class Kernel, bool kDiffusion, bool kHydrostatic, bool kCountBoundary, bool kCountSame>
bool densityRatesImpl(const Kernel& kernel, const RateParams& prm, ParticleSet& ps,
                      const CellGrid& grid, PairList& pairs) {
  const std::size_t n = ps.size();
  const double s2 = kernel.support() * kernel.support();
  const double diff_coeff = -2.0 * prm.delta * prm.h * prm.c;
  const double inv_c2 = 1.0 / (prm.c * prm.c);
  const double gx = prm.accel[0], gz = prm.accel[kVertical];
  const PairView q(ps);
  const double* __restrict rho0 = prm.rho0.data();
  double* __restrict drho = ps.drho.data();
  // RateParams::WallWork::cont, cleared with the sums for every slot.
  double* __restrict wcont = prm.wall_work.cont;
  pairs.prepare(n);
  pairs.clearSums(n, kCountSame ? 5 : kCountBoundary ? 4 : 3, wcont);
  const int stride = pairs.stride;
  std::int32_t* __restrict count = pairs.count.data();
  pairs.computeVolumes(ps);
  const double* __restrict vol = pairs.volume.data();
  double* __restrict cont = pairs.sum[0].data();
  double* __restrict diff = pairs.sum[1].data();
  double* __restrict walls =
      kCountBoundary ? pairs.sum[PairList::kBoundaryNeighbours].data() : nullptr;
  // Partners of each slot within the support, from both sides of a pair:
  // PairList::kNeighbours (the density update reads it for spray).
  double* __restrict near = pairs.sum[PairList::kNeighbours].data();
  [[maybe_unused]] double* __restrict same =
      kCountSame ? pairs.sum[PairList::kSameMaterial].data() : nullptr;

  RowBalance& split = pairs.balance[PairList::kDensityPass];
  const bool overflow = forEachRowInTwoPhases(grid, split, [&](std::int32_t b, std::int32_t e) {
    bool over = false;
    for (std::int32_t i = b; i < e; ++i) {
      std::int32_t* __restrict nb = pairs.partners(i);
      double* __restrict fb = pairs.factors(i);
      const bool fi = q.kind[i] == kFluidKindByte;
      const bool bi = isBoundaryKind(q.kind[i]);
      // Boundary particles enter the continuity sum with their own velocity
      // (zero for terrain, the rigid motion for a body: the first boundary
      // update of a step, BoundaryVelocity::kContinuity), not the mirrored
      // one they carry for the viscous term: mirrored through the line's
      // normal, the velocity of a particle in a riser of the staircase of
      // wall particles (walls sit on the fluid's lattice) follows the fluid
      // along the line, so fluid moving along a mild bank was not compressed
      // against the riser ahead of it and crept into the wall band where the
      // pressure is low (a breaking wave on a 1:19.85 beach: 110 particles
      // more than 1.6 dx behind the line, 54 fell through the ground and out
      // of the domain; none at zero). docs/physics.md.
      const double xi = q.x[i], zi = q.z[i], rhoi = q.rho[i];
      const double vxi = q.vx[i], vzi = q.vz[i];
      const double voli = vol[i];
      const std::uint8_t mati = q.mat[i];
      const double hydro = kHydrostatic ? rho0[mati] * inv_c2 : 0.0;
      double ci = 0.0, di = 0.0, wi = 0.0;
      [[maybe_unused]] double si = 0.0;
      int k = 0;
      const auto pair = [&](std::int32_t j, double dx, double dz, double r2) {
        const bool fj = q.kind[j] == kFluidKindByte;
        if (!fi && !fj) return;
        const double f = kernel.F(std::sqrt(r2));  // grad_i W_ij = f (r_i - r_j)
        if (k < stride) {
          nb[k] = j;
          fb[k] = f;
        }
        ++k;
        near[j] += 1.0;
        if constexpr (kCountSame) {
          if (fi && fj && q.mat[j] == mati) {
            si += 1.0;
            same[j] += 1.0;
          }
        }
        // v_ij . grad_i W_ij, the same seen from j
        const double fvr = f * ((vxi - q.vx[j]) * dx + (vzi - q.vz[j]) * dz);
        if (fi) ci += vol[j] * fvr;
        if (fj) cont[j] += voli * fvr;
        if (!fi || !fj) {  // one of the two is not fluid (most pairs are fluid-fluid)
          if constexpr (kCountBoundary) {
            if (!fj) walls[i] += 1.0;
            if (!fi) walls[j] += 1.0;
          }
          if (wcont) {
            if (!fj) {
              if (isBoundaryKind(q.kind[j])) wi += vol[j] * fvr;
            } else if (bi) {
              wcont[j] += voli * fvr;
            }
          }
        }
        if constexpr (kDiffusion) {
          if (q.mat[j] == mati && !bi && !isBoundaryKind(q.kind[j])) {
            double drho_ji = q.rho[j] - rhoi;
            // minus (rho^H_j - rho^H_i) = rho0 accel.(r_i - r_j) / c^2 (linear EOS)
            if constexpr (kHydrostatic) drho_ji += hydro * (gx * dx + gz * dz);
            if (fi) di += drho_ji * f * vol[j];
            if (fj) diff[j] -= drho_ji * f * voli;  // drho_ji is odd in the pair
          }
        }
      };
      grid.forHalfNeighbourRuns(i, [&](std::int32_t jb, std::int32_t je) {
        forSlotsWithin(q.x, q.z, xi, zi, s2, jb, je, pair);
      });
      if (k > stride) over = true;
      count[i] = std::min(k, stride);
      near[i] += k;
      if (fi) {
        cont[i] += ci;
        diff[i] += di;
        if constexpr (kCountSame) same[i] += si;
        if (wcont) wcont[i] += wi;
      }
    }
    return over;
  });

#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (q.kind[i] == kFluidKindByte) drho[i] = q.rho[i] * cont[i] + diff_coeff * diff[i];
  }
  return !overflow;
}

// The fluid particle i's own values the pair terms of (4) need.
struct PairSide {
  double x, z, vx, vz, rho, inv_rho, p, mu;
  std::int8_t mode;  // RateParams::terrain_no_slip of its material
  PairSide(const PairView& q, const RateParams& prm, std::size_t i)
      : x(q.x[i]),
        z(q.z[i]),
        vx(q.vx[i]),
        vz(q.vz[i]),
        rho(q.rho[i]),
        inv_rho(1.0 / q.rho[i]),
        p(q.p[i]),
        mu(q.mu[i]),
        mode(prm.terrain_no_slip[q.mat[i]]) {}
};

// The acceleration of fluid particle i (values `s`) due to neighbour j, with
// F(r_ij) = f: the summand of accelerationsImpl for a partner that is not
// fluid, added to (sax, saz). For a body particle j the same pass gives j
// minus m_i times this term, so that the force a body feels is exactly minus
// what it does to the fluid. With kPressure its pressure term alone is also
// added to (pax, paz) (RateParams::WallWork).
template <bool kLaminar, bool kArtificial, bool kPressure = false>
inline void addPairAcceleration(const PairView& q, const double* __restrict vol, const PairSide& s,
                                std::int32_t j, double f, double av_coeff, double eta2,
                                double implicit_nu, double& sax, double& saz,
                                [[maybe_unused]] double* pax = nullptr,
                                [[maybe_unused]] double* paz = nullptr) {
  const double dx = s.x - q.x[j], dz = s.z - q.z[j];
  const double vj = vol[j];
  // eq. (4): m_j (p_i + p_j) / (rho_i rho_j) = V_j (p_i + p_j) / rho_i
  const double scal_p = -vj * (s.p + q.p[j]) * s.inv_rho;
  double scal = scal_p;
  double vxj = q.vx[j], vzj = q.vz[j], muj = q.mu[j];
  if (isBoundaryKind(q.kind[j])) {
    muj = s.mu;
    if (wallIsNoSlip(s.mode, q.flips[j])) {
      vxj = q.wvx[j];
      vzj = q.wvz[j];
    }
  }
  const double dvx = s.vx - vxj, dvz = s.vz - vzj;
  if constexpr (kArtificial || kLaminar) {
    const double r2 = dx * dx + dz * dz;
    if constexpr (kArtificial) {
      const double vr = dvx * dx + dvz * dz;
      if (vr < 0.0) scal += q.m[j] * av_coeff * vr / (r2 + eta2) * 2.0 / (s.rho + q.rho[j]);
    }
    if constexpr (kLaminar) {
      const double muij = pairViscosity(s.mu, muj);
      if (!implicitPair(muij, s.rho, q.rho[j], implicit_nu)) {
        const double lam = vj * s.inv_rho * muij * f * r2 / (r2 + eta2);
        sax += lam * dvx;
        saz += lam * dvz;
      }
    }
  }
  sax += scal * f * dx;
  saz += scal * f * dz;
  if constexpr (kPressure) {
    *pax += scal_p * f * dx;
    *paz += scal_p * f * dz;
  }
}

// RateParams::WallWork: the body's side of the work of the pressure
// acceleration (pax, paz) that body particle j gives a fluid particle of mass
// mi, -m_i a.v_j, v_j its material point's velocity.
inline double bodySideWork(const PairView& q, const RateParams::WallWork& ww, std::int32_t j,
                           double mi, double pax, double paz) {
  const Vec& vb = ww.body_velocity[q.aux[j]];
  return -mi * (pax * vb[0] + paz * vb[kVertical]);
}

// Controlled slip (the paper's section 2: "assigning the value of local
// tangential stress, computed via the boundary-layer approximation"): the
// terrain wall particle j of the first layer stands for dx of wall and its
// slip velocity u_s, the fluid velocity smoothed around it and projected on
// the wall, (v_j - a_j) / 2 from its mirrored and reversed velocities
// (boundaries/wall_particles.hpp). The wall's stress on fluid particle i of a
// material with controlled slip is that of a basal layer of thickness delta,
//   tau = mu_w(gamma) gamma,  gamma = |u_s| / delta        (law: core/case.hpp),
// passed in proportion to V_i (-F_ij) (WallTable::share):
//   a_i += F_ij share_j tau u_s / (rho_i |u_s|)            (F < 0: against u_s).
// Added to (fx[i], fz[i]), which accelerationsImpl limits and adds to a_i.
inline void addWallFriction(const PairView& q, const RateParams& prm, std::int32_t i,
                            std::int32_t j, double f, double* fx, double* fz) {
  if (q.kind[j] != kWallKindByte) return;
  const RateParams::WallLaw& wl = prm.wall_law[q.mat[i]];
  if (wl.inv_delta == 0.0) return;
  const double share = prm.wall_share[q.aux[j]];
  if (share == 0.0) return;
  const double ux = 0.5 * (q.vx[j] - q.wvx[j]), uz = 0.5 * (q.vz[j] - q.wvz[j]);
  const double speed = std::sqrt(ux * ux + uz * uz);
  if (speed == 0.0) return;
  const double gamma = speed * wl.inv_delta;
  const double tau = viscosityAt(wl.law, gamma) * gamma;
  const double c = f * share * tau / (q.rho[i] * speed);
  fx[i] += c * ux;
  fz[i] += c * uz;
}

// The pair term of (4) between two fluid particles i and j, with F(r_ij) = f,
// added to both: to i as addPairAcceleration would with j as the neighbour
// (into sax, saz), and to j as it would with i as the neighbour (into
// ax[j], az[j]).
template <bool kLaminar, bool kArtificial>
inline void addFluidPair(const PairView& q, const double* __restrict vol,
                         const double* __restrict inv_rho, const PairSide& s, double voli,
                         double mi, std::int32_t j, double f, double av_coeff, double eta2,
                         double implicit_nu, double& sax, double& saz, double* ax, double* az) {
  const double dx = s.x - q.x[j], dz = s.z - q.z[j];
  const double volj = vol[j], inv_rhoj = inv_rho[j];
  // eq. (4): m_j (p_i + p_j) / (rho_i rho_j) = V_j (p_i + p_j) / rho_i
  const double psum = s.p + q.p[j];
  double scal_i = -volj * psum * s.inv_rho;
  double scal_j = -voli * psum * inv_rhoj;
  const double dvx = s.vx - q.vx[j], dvz = s.vz - q.vz[j];
  double lx_i = 0.0, lz_i = 0.0, lx_j = 0.0, lz_j = 0.0;
  if constexpr (kArtificial || kLaminar) {
    const double r2 = dx * dx + dz * dz;
    if constexpr (kArtificial) {
      const double vr = dvx * dx + dvz * dz;  // the same seen from j
      if (vr < 0.0) {
        const double pi = av_coeff * vr / (r2 + eta2) * 2.0 / (s.rho + q.rho[j]);
        scal_i += q.m[j] * pi;
        scal_j += mi * pi;
      }
    }
    if constexpr (kLaminar) {
      const double muij = pairViscosity(s.mu, q.mu[j]);
      const double g =
          implicitPair(muij, s.rho, q.rho[j], implicit_nu) ? 0.0 : muij * f * r2 / (r2 + eta2);
      const double lam_i = volj * s.inv_rho * g, lam_j = voli * inv_rhoj * g;
      lx_i = lam_i * dvx;
      lz_i = lam_i * dvz;
      lx_j = -lam_j * dvx;  // v_ji = -v_ij
      lz_j = -lam_j * dvz;
    }
  }
  sax += scal_i * f * dx + lx_i;
  saz += scal_i * f * dz + lz_i;
  ax[j] += lx_j - scal_j * f * dx;  // r_ji = -r_ij
  az[j] += lz_j - scal_j * f * dz;
}

// Acceleration: pressure and viscous terms of (4), artificial viscosity, body forces.
// With body_fx, body_fz (per slot, else null) it also gives every body particle
// (kind kBody) the fluid's force on it: minus the sum over its fluid partners i
// of m_i times the very pair acceleration it gives i, so that fluid plus bodies
// conserve momentum to round-off. kWallWork: prm.wall_work's buffers are set.
template <bool kLaminar, bool kArtificial, bool kWallWork>
void accelerationsImpl(const RateParams& prm, ParticleSet& ps, const CellGrid& grid,
                       PairList& pairs, double* body_fx, double* body_fz) {
  const std::size_t n = ps.size();
  const double eta2 = 0.01 * prm.h * prm.h;
  const double av_coeff = prm.artificial_viscosity * prm.c * prm.h;
  const double imp_nu = prm.implicit_nu;
  const double gx = prm.accel[0], gz = prm.accel[kVertical];
  const PairView q(ps);
  // Not __restrict: the wall particles' `a` rows hold their no-slip velocity,
  // read (q.wvx) while the fluid rows are written.
  double* ax = ps.a[0].data();
  double* az = ps.a[kVertical].data();
  pairs.computeVolumes(ps, true);  // densities changed since the density pass
  const double* __restrict vol = pairs.volume.data();
  const double* __restrict inv_rho = pairs.inv_rho.data();
  // Controlled slip: the wall stress's accelerations, apart (see the end).
  const bool slip = prm.controlled_slip;
  if (slip) pairs.clearSums(n, 2);
  double* fric_x = pairs.sum[0].data();
  double* fric_z = pairs.sum[1].data();

  const RateParams::WallWork& ww = prm.wall_work;
  [[maybe_unused]] double* wax = ww.ax;
  [[maybe_unused]] double* waz = ww.az;
  [[maybe_unused]] double* wbody = ww.body;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (q.kind[i] == kFluidKindByte) {
      ax[i] = az[i] = 0.0;
      if constexpr (kWallWork) wax[i] = waz[i] = wbody[i] = 0.0;
    }
    if (body_fx && q.kind[i] == kBodyKindByte) body_fx[i] = body_fz[i] = 0.0;
  }
  RowBalance& split = pairs.balance[PairList::kAccelerationPass];
  forEachRowInTwoPhases(grid, split, [&](std::int32_t b, std::int32_t e) {
    for (std::int32_t i = b; i < e; ++i) {
      const std::int32_t* __restrict nb = pairs.partners(i);
      const double* __restrict fb = pairs.factors(i);
      const int cnt = pairs.count[i];
      if (cnt == 0) continue;
      if (q.kind[i] == kFluidKindByte) {
        const PairSide side(q, prm, static_cast<std::size_t>(i));
        const double voli = vol[i], mi = q.m[i];
        double sax = 0.0, saz = 0.0, swx = 0.0, swz = 0.0, swb = 0.0;
        for (int k = 0; k < cnt; ++k) {
          const std::int32_t j = nb[k];
          if (q.kind[j] == kFluidKindByte) {
            addFluidPair<kLaminar, kArtificial>(q, vol, inv_rho, side, voli, mi, j, fb[k], av_coeff,
                                                eta2, imp_nu, sax, saz, ax, az);
          } else if (body_fx && q.kind[j] == kBodyKindByte) {
            double tx = 0.0, tz = 0.0, px = 0.0, pz = 0.0;
            addPairAcceleration<kLaminar, kArtificial, kWallWork>(q, vol, side, j, fb[k], av_coeff,
                                                                  eta2, imp_nu, tx, tz, &px, &pz);
            sax += tx;
            saz += tz;
            body_fx[j] -= mi * tx;
            body_fz[j] -= mi * tz;
            if constexpr (kWallWork) {
              swx += px;
              swz += pz;
              swb += bodySideWork(q, ww, j, mi, px, pz);
            }
          } else if (kWallWork && isBoundaryKind(q.kind[j])) {
            addPairAcceleration<kLaminar, kArtificial, kWallWork>(
                q, vol, side, j, fb[k], av_coeff, eta2, imp_nu, sax, saz, &swx, &swz);
            if (slip) addWallFriction(q, prm, i, j, fb[k], fric_x, fric_z);
          } else {
            addPairAcceleration<kLaminar, kArtificial>(q, vol, side, j, fb[k], av_coeff, eta2,
                                                       imp_nu, sax, saz);
            if (slip) addWallFriction(q, prm, i, j, fb[k], fric_x, fric_z);
          }
        }
        ax[i] += sax;
        az[i] += saz;
        if constexpr (kWallWork) {
          wax[i] += swx;
          waz[i] += swz;
          wbody[i] += swb;
        }
      } else {
        // A boundary particle or image: only its fluid partners move (and a
        // body particle takes the reaction).
        const bool body = body_fx && q.kind[i] == kBodyKindByte;
        const bool wall = kWallWork && isBoundaryKind(q.kind[i]);
        for (int k = 0; k < cnt; ++k) {
          const std::int32_t j = nb[k];
          const PairSide side(q, prm, static_cast<std::size_t>(j));
          double sax = 0.0, saz = 0.0, px = 0.0, pz = 0.0;
          if (wall)
            addPairAcceleration<kLaminar, kArtificial, kWallWork>(q, vol, side, i, fb[k], av_coeff,
                                                                  eta2, imp_nu, sax, saz, &px, &pz);
          else
            addPairAcceleration<kLaminar, kArtificial>(q, vol, side, i, fb[k], av_coeff, eta2,
                                                       imp_nu, sax, saz);
          ax[j] += sax;
          az[j] += saz;
          if (slip) addWallFriction(q, prm, j, i, fb[k], fric_x, fric_z);
          if (body) {
            body_fx[i] -= q.m[j] * sax;
            body_fz[i] -= q.m[j] * saz;
          }
          if constexpr (kWallWork) {
            if (wall) {
              wax[j] += px;
              waz[j] += pz;
              if (body) wbody[j] += bodySideWork(q, ww, i, q.m[j], px, pz);
            }
          }
        }
      }
    }
    return false;
  });
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (q.kind[i] == kFluidKindByte) {
      ax[i] += gx;
      az[i] += gz;
    }
  }
  if (!slip) return;
  // The wall stress may stop a particle within a step but not reverse it:
  // over the step dt its acceleration changes the velocity by at most |v_i|.
  // A stiff law (a thin layer, a yield stress at its cap) then holds the
  // material in place instead of limiting dt.
  const double dt = prm.dt;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (q.kind[i] != kFluidKindByte) continue;
    double fx = fric_x[i], fz = fric_z[i];
    if (fx == 0.0 && fz == 0.0) continue;
    if (dt > 0.0) {
      const double fa = std::sqrt(fx * fx + fz * fz) * dt;
      const double v = std::sqrt(q.vx[i] * q.vx[i] + q.vz[i] * q.vz[i]);
      if (fa > v) {
        fx *= v / fa;
        fz *= v / fa;
      }
    }
    ax[i] += fx;
    az[i] += fz;
  }
}

// Strain-rate magnitude and effective viscosity, eq. (6), of every fluid
// particle of a non-Newtonian material, from this step's pair list and the
// viscous velocities of images and walls (so that a no-slip wall shears the
// material next to it):
//   L = grad v  ~  sum_j V_j (v_j - v_i) (x) grad_i W_ij,   D = (L + L^T) / 2,
//   gamma = sqrt(2 D:D) = sqrt(2 Lxx^2 + 2 Lzz^2 + (Lxz + Lzx)^2),
// which is |du/dz| in simple shear u(z).
inline void effectiveViscosity(const RateParams& prm, ParticleSet& ps, const CellGrid& grid,
                               PairList& pairs) {
  const std::size_t n = ps.size();
  const PairView q(ps);
  const double* __restrict vol = pairs.volume.data();
  const std::int8_t* __restrict slipmode = prm.terrain_no_slip.data();
  const Rheology* rh = prm.rheology.data();
  double* __restrict mu = ps.mu.data();
  // The velocity gradient L of every fluid particle, summed from both sides
  // of each pair: L_i += V_j (v_j - v_i) (x) F (r_i - r_j), and for j the
  // same tensor with V_i.
  pairs.clearSums(n, 4);
  double* __restrict lxx = pairs.sum[0].data();
  double* __restrict lxz = pairs.sum[1].data();
  double* __restrict lzx = pairs.sum[2].data();
  double* __restrict lzz = pairs.sum[3].data();
  // Only the fluid particles of non-Newtonian materials need L: the pairs
  // between others (water with water, water with walls) are skipped.
  pairs.flag.resize(n);
  std::uint8_t* __restrict need = pairs.flag.data();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i)
    need[i] = q.kind[i] == kFluidKindByte && rh[q.mat[i]].kind != RheologyKind::kNewtonian;
  // The velocity fluid particle `f` sees at neighbour `o` (a boundary's
  // no-slip velocity where f's material and o's line say so).
  auto seen = [&](std::int32_t f, std::int32_t o, double& ux, double& uz) {
    ux = q.vx[o];
    uz = q.vz[o];
    if (isBoundaryKind(q.kind[o]) && wallIsNoSlip(slipmode[q.mat[f]], q.flips[o])) {
      ux = q.wvx[o];
      uz = q.wvz[o];
    }
  };
  RowBalance& split = pairs.balance[PairList::kViscosityPass];
  forEachRowInTwoPhases(grid, split, [&](std::int32_t b, std::int32_t e) {
    for (std::int32_t i = b; i < e; ++i) {
      const std::int32_t* __restrict nb = pairs.partners(i);
      const double* __restrict fb = pairs.factors(i);
      const int cnt = pairs.count[i];
      const bool fi = need[i] != 0;
      const double xi = q.x[i], zi = q.z[i];
      double sxx = 0.0, sxz = 0.0, szx = 0.0, szz = 0.0;
      for (int k = 0; k < cnt; ++k) {
        const std::int32_t j = nb[k];
        const bool fj = need[j] != 0;
        if (!fi && !fj) continue;
        // grad_i W_ij = F (r_i - r_j)
        const double dx = xi - q.x[j], dz = zi - q.z[j];
        if (fi) {
          double vxj, vzj;
          seen(i, j, vxj, vzj);
          const double w = vol[j] * fb[k];
          const double ux = vxj - q.vx[i], uz = vzj - q.vz[i];
          sxx += w * ux * dx;
          sxz += w * ux * dz;
          szx += w * uz * dx;
          szz += w * uz * dz;
        }
        if (fj) {
          double vxi, vzi;
          seen(j, i, vxi, vzi);
          // (v_i - v_j) (x) F (r_j - r_i) = (v_j - v_i) (x) F (r_i - r_j)
          const double w = vol[i] * fb[k];
          const double ux = q.vx[j] - vxi, uz = q.vz[j] - vzi;
          lxx[j] += w * ux * dx;
          lxz[j] += w * ux * dz;
          lzx[j] += w * uz * dx;
          lzz[j] += w * uz * dz;
        }
      }
      if (fi) {
        lxx[i] += sxx;
        lxz[i] += sxz;
        lzx[i] += szx;
        lzz[i] += szz;
      }
    }
    return false;
  });
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (q.kind[i] != kFluidKindByte) continue;
    const Rheology& r = rh[q.mat[i]];
    if (r.kind == RheologyKind::kNewtonian) continue;
    const double shear = lxz[i] + lzx[i];
    const double gamma = std::sqrt(2.0 * lxx[i] * lxx[i] + 2.0 * lzz[i] * lzz[i] + shear * shear);
    // max_viscosity and regularisation come resolved (defaults applied) from
    // Simulation's set-up, not per particle and step.
    mu[i] = gamma > 0.0 ? viscosityAt(r, gamma) : r.max_viscosity;
  }
}

// Fills `pairs` (growing its stride if needed) and the density rates.
template <class Kernel, bool kCountBoundary, bool kCountSame>
bool densityRatesFor(const Kernel& kernel, const RateParams& prm, ParticleSet& ps,
                     const CellGrid& grid, PairList& pairs) {
  if (prm.diffusion == DiffusionKind::kNone || !(prm.delta > 0.0))
    return densityRatesImpl<Kernel, false, false, kCountBoundary, kCountSame>(kernel, prm, ps, grid,
                                                                              pairs);
  if (prm.diffusion == DiffusionKind::kFourtakas)
    return densityRatesImpl<Kernel, true, true, kCountBoundary, kCountSame>(kernel, prm, ps, grid,
                                                                            pairs);
  return densityRatesImpl<Kernel, true, false, kCountBoundary, kCountSame>(kernel, prm, ps, grid,
                                                                           pairs);
}

template <class Kernel>
void computeDensityRates(const Kernel& kernel, const RateParams& prm, ParticleSet& ps,
                         const CellGrid& grid, PairList& pairs) {
  while (true) {
    // count_same needs count_boundary (Simulation sets both).
    const bool ok =
        prm.count_same       ? densityRatesFor<Kernel, true, true>(kernel, prm, ps, grid, pairs)
        : prm.count_boundary ? densityRatesFor<Kernel, true, false>(kernel, prm, ps, grid, pairs)
                             : densityRatesFor<Kernel, false, false>(kernel, prm, ps, grid, pairs);
    if (ok) return;
    pairs.stride += pairs.stride / 2 + 1;  // rare: extreme compression
  }
}

// Needs the pair list of this step's computeDensityRates. body_fx, body_fz:
// see accelerationsImpl (null in a case without bodies).
inline void computeAccelerations(const RateParams& prm, ParticleSet& ps, const CellGrid& grid,
                                 PairList& pairs, double* body_fx = nullptr,
                                 double* body_fz = nullptr) {
  const bool av = prm.artificial_viscosity > 0.0;
  auto run = [&](auto laminar, auto artificial) {
    if (prm.wall_work.ax)
      accelerationsImpl<decltype(laminar)::value, decltype(artificial)::value, true>(
          prm, ps, grid, pairs, body_fx, body_fz);
    else
      accelerationsImpl<decltype(laminar)::value, decltype(artificial)::value, false>(
          prm, ps, grid, pairs, body_fx, body_fz);
  };
  using Yes = std::true_type;
  using No = std::false_type;
  if (prm.laminar) {
    av ? run(Yes{}, Yes{}) : run(Yes{}, No{});
  } else {
    av ? run(No{}, Yes{}) : run(No{}, No{});
  }
}

}  // namespace slidewave
