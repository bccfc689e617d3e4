// The hot loop allocates nothing per step: every array a step needs is
// sized by the slot count (real particles, wall particles and images) and
// reused from step to step. This executable replaces the global operator new
// with one that counts, and compares a call of Simulation::run of 420 steps
// with one of 20 (what a call allocates once, its pause checkpoint and
// progress report, is in both), on cases that take each code path: box walls
// and their images, terrain wall particles with two materials, a Bingham
// slide and the lone-particle pass (Pontesei, coarse), the implicit viscous
// update, and both kinds of rigid body. One allocation a step would add 400.
// What the difference may hold is growth: a per-slot array is reallocated
// (to twice its size, std::vector's growth) when the slot count passes the
// largest it has had, as images come and go - a few times an array and a
// run, not a step (measured: 0 in three of the cases; 9 in the dam break and
// 26 in the implicit one, whose collapsing columns' images passed the start's
// slot count once, so that the per-slot arrays of the pair list, and of the
// implicit solver, doubled). A vector made and freed in every step gave 800.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "solver/test_cases.hpp"
#include "time/simulation.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

// These are the replacements of the global allocation functions: each
// delete frees what its new took from malloc, which GCC's
// -Wmismatched-new-delete cannot tell from a mismatch in some builds.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void* operator new(std::size_t n, std::align_val_t a) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace slidewave {
namespace {

// Allocations made by sim.run(obs, steps), and the steps it ran.
long allocationsIn(Simulation& sim, std::int64_t steps) {
  Observer quiet;
  const long before = g_allocations.load();
  const RunSummary s = sim.run(quiet, steps);
  const long made = g_allocations.load() - before;
  EXPECT_EQ(s.status, RunStatus::kPaused) << s.message;
  EXPECT_EQ(s.steps_run, steps);
  return made;
}

// No probe samples, snapshots or checkpoints between the calls' ends, and one
// progress report a call: what is left is the steps'.
void quietOutputs(Case& c) {
  c.numerics.t_end = 1e4;
  c.output.probe_interval = 1e9;
  c.output.snapshot_interval = 1e9;
  c.output.checkpoint_interval = 0.0;
  c.output.progress_interval_s = 1e9;
}

void expectNoAllocationPerStep(Case c, const char* what) {
  quietOutputs(c);
  Simulation sim(c);
  allocationsIn(sim, 40);  // the start: prepare(), the first snapshot and sample
  const long few = allocationsIn(sim, 20);
  const long many = allocationsIn(sim, 420);
  ::testing::Test::RecordProperty(what, std::to_string(many - few));
  EXPECT_LT(many - few, 100) << what << ": " << (many - few) << " allocations in 400 more steps";
}

TEST(Allocation, AStepAllocatesNothing) {
  {
    Case c = testing::damBreak(0.1, 0.2, 0.4, 0.005, 1.0);  // box walls, images, a free surface
    expectNoAllocationPerStep(c, "dam break");
  }
  {
    Case c = testing::loadCase("cases/pontesei.json");  // terrain, two materials, Bingham
    c.numerics.dx = 8.0;
    expectNoAllocationPerStep(c, "Pontesei at dx = 8 m");
  }
  {
    Case c = testing::viscousColumn(8.0, ViscousUpdate::kImplicit);
    expectNoAllocationPerStep(c, "implicit viscous update");
  }
  {
    Case c = testing::loadCase("cases/cylinder-tank.json");  // a moving-boundary body
    c.numerics.dx *= 3.0;
    expectNoAllocationPerStep(c, "sinking cylinder");
  }
  {
    Case c = testing::loadCase("cases/block-two-layer.json");  // a body of particles
    c.numerics.dx *= 2.0;
    expectNoAllocationPerStep(c, "spinning block");
  }
}

}  // namespace
}  // namespace slidewave
