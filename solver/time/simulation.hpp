#pragma once
// The time loop: explicit staggered kick-drift-kick (velocity Verlet), the
// paper's "explicit staggered scheme", with one evaluation of the rates per
// step. Time step from eq. (10) plus Monaghan's force condition.
#include <algorithm>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "bodies/rigid_bodies.hpp"
#include "boundaries/box.hpp"
#include "boundaries/terrain_guard.hpp"
#include "boundaries/wall_particles.hpp"
#include "build/case_builder.hpp"
#include "core/case.hpp"
#include "core/observer.hpp"
#include "neighbours/cell_grid.hpp"
#include "physics/implicit_viscosity.hpp"
#include "physics/rates.hpp"
#include "probes/probes.hpp"

namespace slidewave {

enum class RunStatus { kCompleted, kCancelled, kFailed, kPaused };
const char* runStatusName(RunStatus s);

struct RunSummary {
  RunStatus status = RunStatus::kCompleted;
  std::string message;  // why a run failed or stopped
  std::int64_t steps = 0;
  double time = 0.0;
  double wall_seconds = 0.0;   // of this invocation of run()
  std::int64_t steps_run = 0;  // steps of this invocation (steps counts from the start)
  double dt_min = 0.0, dt_max = 0.0, dt_last = 0.0;
  // Steps whose dt was set by the viscous limit of eq. (10) rather than the
  // Courant or force condition: how much a stiff (e.g. resting viscoplastic)
  // material slows the run.
  std::int64_t viscous_limited_steps = 0;
  // numerics.implicit_viscosity: conjugate-gradient iterations of the viscous
  // solve in this invocation, in all and in the step that took the most.
  std::int64_t viscous_iterations = 0;
  int viscous_iterations_max = 0;
  std::int64_t implicit_steps = 0;  // steps of this invocation with the implicit update
  std::size_t fluid_particles = 0;  // at the end
  std::size_t wall_particles = 0;
  std::int64_t removed = 0;    // fluid particles that left the domain
  std::int64_t reflected = 0;  // crossings of mirror walls put back
  // Fluid particles found deeper than dx behind a terrain line and put back
  // (TerrainGuard): 0 in a flow the terrain walls hold by themselves.
  std::int64_t ground_returns = 0;
  std::int64_t ground_returned_particles = 0;  // the particles among them
  double h = 0.0, sound_speed = 0.0;
  int snapshots = 0;
  // Why the run ended before t_end with status kCompleted: a probe sample
  // read above a limit of ProbeSettings::stop (which, what and when); empty
  // when it ran to t_end (or max_steps).
  std::string stopped;
};

// What the time-step limits of eq. (10) need from the fluid particles
// (Simulation's own bookkeeping).
struct FluidMaxima {
  double v2 = 0.0, a2 = 0.0, nu = 0.0;                 // max |v|^2, |a|^2, mu / rho
  bool bad = false;                                    // a non-finite or non-positive value
  void include(const ParticleSet& ps, std::size_t i);  // fluid particle i
  void add(const FluidMaxima& o);
};

// Threads a run of `particles` (fluid, wall and body particles) gains from,
// out of `available`: below about kParticlesPerThread per thread a thread
// costs more in the fork, join and barriers of a step's parallel regions
// than it saves (dam break, 2 cores: 200 particles 1.59 s on 1 thread, 2.68 s
// on 2; 756: 1.80 / 1.89 s; 1,561: 7.74 / 5.35 s; docs/performance.md).
constexpr std::size_t kParticlesPerThread = 600;
inline int threadsWorthUsing(std::size_t particles, int available) {
  const std::size_t useful = std::max<std::size_t>(1, particles / kParticlesPerThread);
  return static_cast<int>(
      std::min<std::size_t>(useful, static_cast<std::size_t>(std::max(1, available))));
}

class Simulation {
 public:
  explicit Simulation(const Case& c);

  // Continue from a checkpoint instead of the initial state.
  void restore(const Checkpoint& ck);

  // Runs to t_end (or max_steps). With pause_after_steps > 0 it stops after
  // that many steps of this call with status kPaused, writing a checkpoint.
  RunSummary run(Observer& obs, std::int64_t pause_after_steps = 0);

  // One step; the caller checks finite() afterwards.
  void step();

  Checkpoint checkpoint() const;
  Snapshot snapshot(int index) const;
  ProbeSample sample();

  const ParticleSet& particles() const { return ps_; }
  // The initial particles, for initial conditions a Case cannot express
  // (e.g. a random velocity field); throws once the run has started.
  ParticleSet& initialParticles();
  const Case& spec() const { return case_; }
  double time() const { return time_; }
  double dt() const { return dt_; }
  std::int64_t steps() const { return step_; }
  double h() const { return h_; }
  double soundSpeed() const { return c_; }
  std::size_t fluidCount() const;
  std::size_t initialFluidCount() const { return initial_fluid_; }
  const BoxCounters& counters() const { return counters_; }
  const CellGrid& grid() const { return grid_; }
  const RigidBodies& bodies() const { return bodies_; }
  // The columns of ProbeSample::surface: the domain's width in dx.
  const SurfaceColumns& surfaceColumns() const { return surface_cols_; }

 private:
  void prepare();               // everything the first step needs from the initial state
  void rebuildNeighbourhood();  // box conditions, ghosts, cell sort
  // Wall-particle pressure and velocities from the fluid; same_positions:
  // nothing has moved since the last call (its neighbour list is reused).
  void updateWalls(bool same_positions = false);
  // Ghosts, walls, then accelerations, from the pressure of the density
  // just updated (updatePressure, or the step's density update).
  void computeForces();
  void findPairs();       // density rates and this step's pair list
  void updatePressure();  // eq. (9) for the fluid
  // Whether the step about to run takes the implicit viscous update
  // (numerics.viscous_update; kAuto: chosen by nextDt).
  bool implicitStep() const {
    return case_.numerics.implicitLaminar() &&
           (case_.numerics.viscous_update == ViscousUpdate::kImplicit || implicit_now_);
  }
  void closeWithImplicitViscosity(double half);  // step()'s end with implicit viscosity
  FluidMaxima fluidMaxima() const;
  // dt of the next step; *viscous_bound tells whether the viscous limit of
  // eq. (10) set it. Uses the maxima the last step gathered with its closing
  // kick, if it completed, else scans the fluid.
  double nextDt(bool& finite, bool* viscous_bound = nullptr);
  // nextDt's dt for the maxima mx, and whether that step takes the implicit
  // viscous update (`implicit`: in, the last step's choice, for kAuto's
  // hysteresis; out, this one's).
  double stepFor(const FluidMaxima& mx, bool& implicit, bool* viscous_bound) const;
  Progress progress(double wall_seconds, double eta_seconds) const;

  Case case_;
  double h_ = 0.0, c_ = 0.0;
  std::vector<Eos> eos_;
  std::vector<double> rho_floor_;  // per material: density at its pressure floor, or 0
  // per material: the lowest density of a particle in the bulk (below
  // rho_floor_ with numerics.stretch_below_pressure_floor)
  std::vector<double> rho_stretched_;
  // Fewer particles than this within a fluid particle's support make it spray
  // (a quarter of a full lattice kernel, pi (2h/dx)^2 / 4: 7 at h = 1.5 dx);
  // 0 unless numerics.spray_at_ambient_pressure.
  double spray_neighbours_ = 0.0;
  // At least this many fluid particles within its support put a particle in
  // the bulk (a quarter of a full kernel); 0 unless
  // numerics.stretch_below_pressure_floor.
  double bulk_neighbours_ = 0.0;
  // A particle with fewer fluid neighbours of its own material than this and
  // at least this many of others takes their pressure (a quarter of a full
  // kernel); 0 unless numerics.lone_particles_take_ambient_pressure.
  double lone_neighbours_ = 0.0;
  std::vector<double> ambient_p_;  // step()'s scratch for them (NaN: not lone)
  // ProbeSample::reset_energy, per material, and step()'s scratch for it: per
  // slot, the internal energy its density settings changed in this step (0
  // between steps), summed in slot order so that the total does not depend
  // on the thread count.
  std::vector<double> reset_energy_, reset_slot_;
  void collectResetEnergy();
  std::vector<double> removed_energy_, removed_potential_;  // ProbeSample::removed_*
  // ProbeSample::wall_work, per material, and step()'s scratch for it (a
  // case with wall, body or boundary-image particles only): per slot, the
  // pair sums of RateParams::WallWork and the internal energy the
  // boundaries' share of eq. (8) gave it (wall_slot_); summed per material in
  // blocks of kWallBlock slots, then the blocks in order, so that the total
  // does not depend on the thread count.
  bool count_wall_work_ = false;
  std::vector<double> wall_work_;
  std::vector<double> wall_cont_, wall_ax_, wall_az_, wall_body_, wall_slot_, wall_blocks_;
  static constexpr std::size_t kWallBlock = 256;
  void prepareWallWork();  // sizes the scratch for this step, sets prm_.wall_work
  // The end of a step: closing half kick, next dt's maxima, the walls' work.
  void closeStep(double half);
  double wallWorkOf(std::size_t i, double dt) const;  // fluid slot i's, at v(n+1)
  void addWallBlocks(std::size_t blocks);             // wall_blocks_ into wall_work_
  void countRemovedEnergy();
  std::int64_t takeAmbientPressure();  // step(), after the density update; particles set
  WallTable walls_;
  RigidBodies bodies_;
  std::string step_failure_;  // set by step() when it cannot go on (a body left the box)
  ParticleSet ps_, scratch_;
  CellGrid grid_;
  Box box_;
  TerrainGuard terrain_guard_;
  RateParams prm_;
  PairList pairs_;
  ImplicitViscosity implicit_;  // numerics.implicit_viscosity
  std::int64_t viscous_iterations_ = 0;
  int viscous_iterations_max_ = 0;
  std::int64_t implicit_steps_ = 0;
  bool implicit_now_ = false;     // ViscousUpdate::kAuto's choice for the next step (nextDt)
  BoundaryNeighbours wall_list_;  // the boundary particles' neighbours, from updateWalls
  bool wall_list_valid_ = false;  // no sort since wall_list_ was filled
  Vec accel_ = Vec::Zero();
  Vec up_ = Vec::Unit(kVertical);  // upOf(gravity): the probes' elevations
  SurfaceColumns surface_cols_;
  // ProbeSettings::stop's water stretches as column ranges of surface_cols_
  // [first, last] (first > last: no column there), and the reason the run
  // stopped (kept in checkpoints: a resumed stopped run stays stopped).
  std::vector<std::pair<std::size_t, std::size_t>> stop_columns_;
  std::string stop_reason_;
  std::string stopReason(const ProbeSample& s) const;
  std::vector<double> surface_scratch_;  // surfaceTops' columns, NaN between samples
  std::size_t initial_fluid_ = 0;
  // The ids the front probe follows (ProbeSettings::front_region).
  std::array<std::uint64_t, 2> front_ids_{0, UINT64_MAX};

  double time_ = 0.0, dt_ = 0.0;
  std::int64_t step_ = 0;
  BoxCounters counters_;
  double dt_min_ = 0.0, dt_max_ = 0.0;
  std::int64_t viscous_limited_ = 0;  // steps whose dt the viscous limit set
  bool started_ = false;              // initial outputs written (fresh run) or restored
  int next_snapshot_ = 0;
  double next_snapshot_time_ = 0.0, next_probe_time_ = 0.0, next_checkpoint_time_ = 0.0;
  double probe_interval_ = 0.0;
  std::int64_t last_sample_step_ = -1, last_snapshot_step_ = -1;
  std::vector<double> zbuf_, xbuf_, vbuf_;
  FluidMaxima step_maxima_;  // gathered by step()'s closing kick
  bool have_step_maxima_ = false;
};

}  // namespace slidewave
