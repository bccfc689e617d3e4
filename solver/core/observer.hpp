#pragma once
// How a run talks to the outside world without knowing it: the terminal
// runner, the result-file writer and the server's event log are observers.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/dimension.hpp"
#include "core/particles.hpp"

namespace slidewave {

struct Progress {
  std::int64_t step = 0;
  double time = 0.0;
  double t_end = 0.0;
  double dt = 0.0;
  double wall_seconds = 0.0;
  double eta_seconds = 0.0;  // estimated wall time to t_end
  std::size_t fluid_particles = 0;
  int threads = 0;  // OpenMP threads the run uses now
};

// The state of one rigid body: centre of mass, orientation and their rates.
// `force` and `torque` are what the fluid exerts (pressure and viscous
// stress integrated over the body by the SPH pair forces), without the
// weight or contact forces; `contact_impulse` sums the contact impulses from
// walls and terrain since the start; `contact_work` is the work the contacts
// (walls, terrain, other bodies) have done on it since the start, J/m: the
// change of its kinetic and potential energy their impulses and position
// corrections made (negative: inelastic impacts and friction take energy).
// With it a run's energy budget closes with bodies (docs/physics.md, "Energy").
struct BodyState {
  Vec x = Vec::Zero(), v = Vec::Zero(), a = Vec::Zero();
  double angle = 0.0, omega = 0.0, alpha = 0.0;  // rad, rad/s, rad/s2, counter-clockwise
  Vec force = Vec::Zero();
  double torque = 0.0;
  Vec contact_impulse = Vec::Zero();
  double contact_work = 0.0;
};

// The wet columns of one sample of the water's surface (surfaceTops,
// probes/probes.hpp): their indices in ascending order and their tops.
// Sparse, so that a sample costs what the particles do, not the columns (a
// domain kilometres wide at a fine dx).
struct SurfaceSample {
  std::vector<std::int32_t> column;
  std::vector<double> top;
  // All `count` columns, NaN where dry.
  std::vector<double> dense(std::size_t count) const {
    std::vector<double> out(count, std::numeric_limits<double>::quiet_NaN());
    for (std::size_t k = 0; k < column.size(); ++k)
      if (static_cast<std::size_t>(column[k]) < count)
        out[static_cast<std::size_t>(column[k])] = top[k];
    return out;
  }
};

// One sample of every probe.
struct ProbeSample {
  double time = 0.0;
  std::int64_t step = 0;
  double dt = 0.0;
  double front = 0.0;                    // surge front: max x of the bulk fluid, m
  std::vector<double> gauges;            // free-surface elevation at each gauge, m (NaN: dry)
  std::vector<double> runup;             // per bank, m above its still-water level (-inf: dry)
  std::vector<double> overtopping;       // per crest, fluid volume beyond it, m2 per m
  std::vector<double> kinetic_energy;    // per material, J per metre of width
  std::vector<double> potential_energy;  // per material, relative to z = 0
  std::vector<double> internal_energy;   // per material, elastic (Eos::internalEnergy)
  // Per material, J/m, from the start: the internal energy that densities set
  // outside eq. (8) put in (+) or took out (-): the pressure floor's clip,
  // spray and lone particles at the ambient pressure (Simulation::step).
  std::vector<double> reset_energy;
  // Per material, J/m, from the start: the work of the boundaries' pressure on
  // the fluid (wall, body and boundary-image particles: their pressure is
  // extrapolated from the fluid, so the pressure terms of eqs. (4) and (8)
  // between them and the fluid are not an exchange that conserves energy),
  // with a body's side of it (Simulation::collectWallWork). 0 in a case with
  // none: mirror images of the fluid conserve it in the pair sums.
  std::vector<double> wall_work;
  // Per material, J/m, from the start: the kinetic and internal energy that
  // the fluid particles removed so far (out through an open side) took with
  // them, and their potential energy (-m a.r, as potential_energy) where they
  // left, each counted as it left (Simulation::countRemovedEnergy): with the
  // second the potential energy of every particle, removed ones included, is
  // potential_energy + removed_potential_energy, whatever the datum.
  std::vector<double> removed_energy, removed_potential_energy;
  std::int64_t removed = 0;  // fluid particles removed so far
  // The water's surface by columns (surfaceTops, Simulation::surfaceColumns),
  // its wet columns: the ResultFile's envelope; not streamed by the server.
  SurfaceSample surface;
  std::vector<BodyState> bodies;            // per rigid body
  std::vector<double> body_kinetic_energy;  // per body, translation + rotation, J/m
};

// The real particles (fluid and wall) at one instant, ghosts left out.
struct Snapshot {
  int index = 0;
  double time = 0.0;
  std::int64_t step = 0;
  std::size_t count = 0;
  std::vector<double> position;  // count x kDim, row-major
  std::vector<double> velocity;  // count x kDim
  std::vector<double> density, pressure, mass;
  std::vector<std::int32_t> material, kind;
  std::vector<std::int64_t> id;
};

// Everything needed to continue a run exactly where it stopped.
struct Checkpoint {
  double time = 0.0;
  double dt = 0.0;
  std::int64_t step = 0;
  std::int64_t removed = 0;
  std::int64_t reflected = 0;
  std::int64_t ground_returns = 0;  // TerrainGuard
  // The ids of the particles it has put back (BoxCounters::ground_returned);
  // absent from checkpoints before 2026-12-24: counted from the restart.
  std::vector<std::int64_t> ground_returned_ids;
  int next_snapshot = 0;
  double next_snapshot_time = 0.0;
  double next_probe_time = 0.0;
  // The spacing of the samples (by default the duration / 200): kept, so that
  // a run extended to a longer duration samples on at its first spacing.
  // 0: not recorded (files before 2026-12-22), the case's.
  double probe_interval = 0.0;
  double next_checkpoint_time = 0.0;
  double dt_min = 0.0, dt_max = 0.0;
  std::int64_t viscous_limited_steps = 0;
  // ViscousUpdate::kAuto's choice for the step after the checkpoint (the
  // one dt is for): a resumed run must make the same.
  bool implicit_step = false;
  std::vector<double> removed_beyond;  // per crest, see BoxCounters
  // ProbeSample::reset_energy so far (empty in checkpoints before 2026-12-25,
  // thirteenth session: counted from the restart).
  std::vector<double> reset_energy;
  // ProbeSample's so far; empty before then, as reset_energy.
  std::vector<double> removed_energy, removed_potential_energy;
  // ProbeSample::wall_work so far (empty before 2026-12-25, fourteenth
  // session: counted from the restart).
  std::vector<double> wall_work;
  std::int64_t last_sample_step = -1, last_snapshot_step = -1;
  // The run had met a stop limit (RunSummary::stopped; empty: it had not,
  // and in checkpoints before 2026-12-24, eighth session).
  std::string stopped;
  std::string stop_limits;  // the limits that stopped it (StopLimits::key)
  std::vector<BodyState> bodies;
  ParticleSet particles;  // real particles only, in storage order
};

class Observer {
 public:
  virtual ~Observer() = default;
  virtual void onProgress(const Progress&) {}
  virtual void onSample(const ProbeSample&) {}
  virtual void onSnapshot(const Snapshot&) {}
  virtual void onCheckpoint(const Checkpoint&) {}
  // Polled every few steps; true stops the run cleanly (status kCancelled).
  virtual bool cancelRequested() { return false; }
  // Polled with cancelRequested: the OpenMP threads the run should use from
  // the next step on (0: leave them). The results do not depend on it.
  virtual int threadsWanted() { return 0; }
};

// Fans one run out to several observers.
class ObserverList : public Observer {
 public:
  void add(Observer* o) { list_.push_back(o); }
  void onProgress(const Progress& p) override {
    for (auto* o : list_) o->onProgress(p);
  }
  void onSample(const ProbeSample& s) override {
    for (auto* o : list_) o->onSample(s);
  }
  void onSnapshot(const Snapshot& s) override {
    for (auto* o : list_) o->onSnapshot(s);
  }
  void onCheckpoint(const Checkpoint& c) override {
    for (auto* o : list_) o->onCheckpoint(c);
  }
  bool cancelRequested() override {
    for (auto* o : list_)
      if (o->cancelRequested()) return true;
    return false;
  }
  int threadsWanted() override {
    for (auto* o : list_)
      if (const int t = o->threadsWanted(); t > 0) return t;
    return 0;
  }

 private:
  std::vector<Observer*> list_;
};

}  // namespace slidewave
