#include "time/simulation.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "kernels/kernels.hpp"
#include "probes/probes.hpp"

namespace slidewave {
namespace {
constexpr auto kFluidKind = static_cast<std::uint8_t>(Kind::kFluid);
// Outputs fall due at the first step that reaches their time, within this
// relative slack so that a time reached up to round-off still counts.
constexpr double kTimeSlack = 1e-9;

// Moves an output's next time past the present (`due` says whether a time
// has come) by whole intervals, one addition at a time as always; an
// interval so small that the additions would not end (1e-300 s: absorbed by
// rounding; or more than a million intervals behind) puts it one interval
// past the present instead, or just past it if even that does not move it
// (the output then falls due every step). Before
// 2026-12-17 such an interval hung the run in this loop (a case with
// output.checkpoint_interval 1e-300, from scripts/fuzz-cases).
template <class Due>
void advancePast(double& next, double interval, double now, Due&& due) {
  for (int k = 0; due(next); ++k) {
    const double was = next;
    next += interval;
    if (next == was || k >= 1000000) {
      next = now + interval;
      if (!(next > now)) next = std::nextafter(now, std::numeric_limits<double>::infinity());
      return;
    }
  }
}
}  // namespace

const char* runStatusName(RunStatus s) {
  switch (s) {
    case RunStatus::kCompleted:
      return "completed";
    case RunStatus::kCancelled:
      return "cancelled";
    case RunStatus::kFailed:
      return "failed";
    case RunStatus::kPaused:
      return "paused";
  }
  return "unknown";
}

const char* kernelName(KernelKind kind) {
  return kind == KernelKind::kCubicSpline ? "cubic_spline" : "wendland_c2";
}

Simulation::Simulation(const Case& c) : case_(c) {
  // The scenario layer rejects these with field names; here they are bugs.
  if (!(c.numerics.t_end > 0.0)) throw std::invalid_argument("Simulation: t_end must be > 0");
  BuiltCase built = buildCase(c);
  h_ = built.h;
  c_ = built.sound_speed;
  eos_ = std::move(built.eos);
  walls_ = std::move(built.walls);
  bodies_ = std::move(built.bodies);
  ps_ = std::move(built.particles);
  initial_fluid_ = built.fluid_count;
  if (c.probes.front_region >= 0 &&
      static_cast<std::size_t>(c.probes.front_region) < built.region_ids.size())
    front_ids_ = built.region_ids[static_cast<std::size_t>(c.probes.front_region)];
  if (c.probes.front_region == ProbeSettings::kNoFront) front_ids_ = {0, 0};  // none
  accel_ = c.numerics.gravity + c.numerics.body_force;
  up_ = upOf(c.numerics.gravity);
  surface_cols_ = SurfaceColumns::covering(c.domain.lo, c.domain.hi, c.numerics.dx, up_);
  // A stretch takes the columns that overlap it, as a job summary's envelope
  // is read (slidewave.types.Envelope.highest_between): centre + dx/2 > x1 and
  // centre - dx/2 <= x2, the centre as ResultFile::envelope writes it.
  for (const StopLimits::Stretch& w : c.probes.stop.water) {
    std::size_t first = surface_cols_.count, last = 0;
    for (std::size_t k = 0; k < surface_cols_.count; ++k) {
      const double xc = surface_cols_.centre(k);
      if (xc + 0.5 * surface_cols_.dx > w.x1 && xc - 0.5 * surface_cols_.dx <= w.x2) {
        first = std::min(first, k);
        last = k;
      }
    }
    stop_columns_.emplace_back(first, last);
  }

  const double support = 2.0 * h_;
  box_.configure(c.domain, support, accel_, c.probes.crests);
  terrain_guard_ = TerrainGuard(c);
  // A body can touch an image wall: it needs images as the fluid does.
  box_.setBoundaryImages(!c.bodies.empty());
  counters_.removed_beyond.assign(c.probes.crests.size(), 0.0);
  std::uint64_t max_id = 0;
  for (std::uint64_t id : ps_.id) max_id = std::max(max_id, id);
  counters_.ground_returned.assign(ps_.size() > 0 ? max_id + 1 : 0, 0);
  // The grid covers the box, the wall particles and the images beyond it.
  Vec lo = c.domain.lo, hi = c.domain.hi;
  for (std::size_t i = 0; i < ps_.size(); ++i) {
    for (int d = 0; d < kDim; ++d) {
      lo[d] = std::min(lo[d], ps_.r[d][i]);
      hi[d] = std::max(hi[d], ps_.r[d][i]);
    }
  }
  grid_.configure(lo, hi, support, support);

  prm_.h = h_;
  prm_.c = c_;
  prm_.diffusion = c.numerics.diffusion;
  prm_.delta = c.numerics.delta;
  prm_.artificial_viscosity = c.numerics.artificial_viscosity;
  // With the implicit update the acceleration pass leaves the laminar term
  // of the stiff pairs out and step() solves for it (prm_.implicit_nu).
  if (c.numerics.viscous_update != ViscousUpdate::kExplicit && !c.bodies.empty())
    throw std::invalid_argument("Simulation: implicit viscosity is not available with bodies");
  prm_.laminar = c.numerics.laminar_viscosity;
  prm_.accel = accel_;
  // A quarter of a full lattice kernel, pi (2h/dx)^2 / 4: 7 at h = 1.5 dx.
  const double quarter_kernel = std::floor(0.25 * M_PI * std::pow(2.0 * h_ / c.numerics.dx, 2));
  if (c.numerics.spray_at_ambient_pressure) spray_neighbours_ = quarter_kernel;
  if (c.numerics.stretch_below_pressure_floor) {
    bulk_neighbours_ = quarter_kernel;
    prm_.count_boundary = true;
  }
  reset_energy_.assign(c.materials.size(), 0.0);
  wall_work_.assign(c.materials.size(), 0.0);
  // Boundary images exist only with wall or body particles.
  count_wall_work_ = walls_.size() > 0 || !bodies_.empty();
  removed_energy_.assign(c.materials.size(), 0.0);
  removed_potential_.assign(c.materials.size(), 0.0);
  if (c.numerics.lone_particles_take_ambient_pressure && c.materials.size() > 1) {
    lone_neighbours_ = quarter_kernel;
    prm_.count_boundary = true;
    prm_.count_same = true;
  }
  for (const Eos& e : eos_) {
    prm_.rho0.push_back(e.rho0);
    rho_floor_.push_back(std::isfinite(e.p_min) ? e.density(e.p_min) : 0.0);
    rho_stretched_.push_back(c.numerics.stretch_below_pressure_floor
                                 ? std::min(rho_floor_.back(), Eos::kStretchedDensity * e.rho0)
                                 : rho_floor_.back());
  }
  for (const Material& m : c.materials) {
    prm_.terrain_no_slip.push_back(m.terrain == TerrainContact::kNoSlip           ? 1
                                   : m.terrain == TerrainContact::kFreeSlip       ? 0
                                   : m.terrain == TerrainContact::kControlledSlip ? 2
                                                                                  : -1);
    RateParams::WallLaw wl;
    if (m.terrain == TerrainContact::kControlledSlip) {
      if (!(m.wall_stress.layer_thickness > 0.0))
        throw std::invalid_argument("Simulation: controlled slip needs a layer thickness > 0");
      wl.inv_delta = 1.0 / m.wall_stress.layer_thickness;
      wl.law = resolved(m.wall_stress.law);
      prm_.controlled_slip = true;
    }
    prm_.wall_law.push_back(wl);
    // Defaults resolved once here, not per particle and step.
    prm_.rheology.push_back(resolved(m.rheology));
    if (m.rheology.kind != RheologyKind::kNewtonian) prm_.non_newtonian = true;
  }

  prm_.wall_share = walls_.share.data();  // walls_ does not change size after the build

  // Neighbours within 2h on a lattice of step dx, with room for compression.
  const double reach = 2.0 * c.numerics.h_over_dx;
  pairs_.stride = static_cast<int>(std::ceil(M_PI * reach * reach * 1.5)) + 8;
  wall_list_.stride = pairs_.stride;  // the whole disk; boundaries see about half of it
  // Room for images and periodic copies so that steps do not allocate.
  const std::size_t cap = 2 * ps_.size() + 1024;
  ps_.reserve(cap);
  scratch_.reserve(cap);
  wall_list_.ordinal.reserve(cap);
  if (count_wall_work_) {
    for (std::vector<double>* v : {&wall_cont_, &wall_ax_, &wall_az_, &wall_body_, &wall_slot_})
      v->reserve(cap);
    wall_blocks_.reserve((cap / kWallBlock + 1) * c.materials.size());
  }

  const OutputSettings& o = c.output;
  probe_interval_ = o.probe_interval > 0.0 ? o.probe_interval : c.numerics.t_end / 200.0;
}

ParticleSet& Simulation::initialParticles() {
  if (started_) throw std::logic_error("Simulation::initialParticles: the run has started");
  return ps_;
}

std::size_t Simulation::fluidCount() const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < ps_.size(); ++i) n += ps_.kind[i] == kFluidKind;
  return n;
}

void Simulation::updatePressure() {
  const std::size_t n = ps_.size();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (ps_.kind[i] == kFluidKind) ps_.p[i] = eos_[ps_.material[i]].pressure(ps_.rho[i]);
  }
}

void Simulation::rebuildNeighbourhood() {
  terrain_guard_.enforce(ps_, counters_);  // before the box: it may move a particle
  const std::int64_t removed_before = counters_.removed;
  box_.enforce(ps_, counters_);
  if (counters_.removed != removed_before) countRemovedEnergy();
  box_.addGhosts(ps_, eos_);
  grid_.sort(ps_, scratch_);  // also drops what enforce() marked, remaps the ghosts' sources
  wall_list_valid_ = false;
}

void Simulation::updateWalls(bool same_positions) {
  if (walls_.size() == 0 && bodies_.empty()) return;
  const BoundaryUpdate mode =
      same_positions && wall_list_valid_ ? BoundaryUpdate::kReuse : BoundaryUpdate::kSearch;
  withKernel(case_.numerics.kernel, h_, [&](const auto& kernel) {
    // The first update of a step serves the continuity pass, the second
    // (same positions, after the density update) the forces.
    updateBoundaryParticles(
        kernel, ps_, grid_, walls_, bodies_.empty() ? nullptr : &bodies_.motion(), eos_, accel_,
        wall_list_, mode,
        same_positions ? BoundaryVelocity::kForces : BoundaryVelocity::kContinuity);
    return 0;
  });
  box_.refreshBoundaryImages(ps_);
  wall_list_valid_ = true;
}

void Simulation::computeForces() {
  prm_.dt = dt_;
  box_.refreshGhosts(ps_, eos_);
  updateWalls(/*same_positions=*/true);  // the positions of this step's first update
  if (prm_.non_newtonian) {
    effectiveViscosity(prm_, ps_, grid_, pairs_);
    box_.refreshGhostViscosity(ps_);
  }
  if (bodies_.empty()) {
    computeAccelerations(prm_, ps_, grid_, pairs_);
  } else {
    const auto [fx, fz] = bodies_.reactionBuffers(ps_.size());
    computeAccelerations(prm_, ps_, grid_, pairs_, fx, fz);
    bodies_.computeForces(ps_, accel_);
  }
}

void Simulation::findPairs() {
  withKernel(case_.numerics.kernel, h_, [&](const auto& kernel) {
    computeDensityRates(kernel, prm_, ps_, grid_, pairs_);
    return 0;
  });
}

void Simulation::prepare() {
  // The first opening kick: with the implicit update, no laminar term in a
  // (every viscous pair is left to the solve until dt is known): its
  // explicit half kick at a dt over the viscous limit would amplify the
  // steep modes of an initial velocity (a slide launched beside a no-slip
  // bank). kAuto computes a(0) explicitly, then again without the term if
  // its first step will be implicit.
  const Numerics& nu = case_.numerics;
  if (nu.implicitLaminar() && nu.viscous_update == ViscousUpdate::kImplicit) prm_.implicit_nu = 0.0;
  bodies_.place(ps_);
  rebuildNeighbourhood();
  updateWalls();
  prepareWallWork();
  findPairs();  // the density rates are not used: the state is the initial one
  updatePressure();
  computeForces();
  if (nu.implicitLaminar() && nu.viscous_update == ViscousUpdate::kAuto) {
    bool implicit = false;
    stepFor(fluidMaxima(), implicit, nullptr);
    if (implicit) {
      prm_.implicit_nu = 0.0;
      computeForces();
    }
  }
}

void FluidMaxima::add(const FluidMaxima& o) {
  v2 = std::max(v2, o.v2);
  a2 = std::max(a2, o.a2);
  nu = std::max(nu, o.nu);
  bad = bad || o.bad;
}

void FluidMaxima::include(const ParticleSet& ps, std::size_t i) {
  double pv2 = 0.0, pa2 = 0.0;
  for (int d = 0; d < kDim; ++d) {
    pv2 += ps.v[d][i] * ps.v[d][i];
    pa2 += ps.a[d][i] * ps.a[d][i];
  }
  if (!std::isfinite(pv2) || !std::isfinite(pa2) || !std::isfinite(ps.rho[i]) || !(ps.rho[i] > 0.0))
    bad = true;
  v2 = std::max(v2, pv2);
  a2 = std::max(a2, pa2);
  nu = std::max(nu, ps.mu[i] / ps.rho[i]);
}

#pragma omp declare reduction(maxima:FluidMaxima : omp_out.add(omp_in))

FluidMaxima Simulation::fluidMaxima() const {
  const std::size_t n = ps_.size();
  FluidMaxima mx;
#pragma omp parallel for schedule(static) reduction(maxima : mx)
  for (std::size_t i = 0; i < n; ++i)
    if (ps_.kind[i] == kFluidKind) mx.include(ps_, i);
  return mx;
}

double Simulation::nextDt(bool& finite, bool* viscous_bound) {
  const FluidMaxima mx = have_step_maxima_ ? step_maxima_ : fluidMaxima();
  have_step_maxima_ = false;
  finite = !mx.bad;
  return stepFor(mx, implicit_now_, viscous_bound);
}

double Simulation::stepFor(const FluidMaxima& mx, bool& implicit, bool* viscous_bound) const {
  double v2max = mx.v2;
  const double a2max = mx.a2, numax = mx.nu;
  for (const Vec& v : bodies_.motion().velocity) v2max = std::max(v2max, v.squaredNorm());
  const Numerics& nu = case_.numerics;
  // eq. (10): Courant and viscous (Prandtl) limits with coefficient alpha.
  const double dt_courant = nu.alpha * h_ / (c_ + std::sqrt(v2max));
  double dt = dt_courant;
  // Force condition (Monaghan 1992): a particle must not move more than a
  // fraction of h under its acceleration alone.
  const double amax = std::sqrt(a2max);
  if (amax > 0.0) dt = std::min(dt, nu.force_coefficient * std::sqrt(h_ / amax));
  const double dt_visc =
      numax > 0.0 ? nu.alpha * h_ * h_ / (2.0 * numax) : std::numeric_limits<double>::infinity();
  // The implicit update takes the pairs that would break the viscous limit,
  // which then no longer bounds dt. kAuto takes it where that pays.
  if (!nu.implicitLaminar())
    implicit = false;
  else if (nu.viscous_update == ViscousUpdate::kImplicit)
    implicit = true;
  else
    implicit = dt_visc * (implicit ? Numerics::kAutoImplicitOff : Numerics::kAutoImplicitOn) < dt;
  const bool explicit_visc = !implicit;
  if (viscous_bound) *viscous_bound = explicit_visc && dt_visc < dt_courant;
  return explicit_visc ? std::min(dt, dt_visc) : dt;
}

// Velocity Verlet with the density as a coordinate (symplectic for the
// inviscid part, so the acoustic modes of the weakly compressible fluid are
// neutrally stable up to the Courant limit of eq. (10)):
//   v(n+1/2)   = v(n) + dt/2 a(n)
//   r(n+1)     = r(n) + dt v(n+1/2)
//   rho(n+1)   = rho(n) + dt Drho(r(n+1), v(n+1/2))          eq. (8)
//   a(n+1)     = a(r(n+1), rho(n+1), v(n+1/2))                eq. (4), p from eq. (9)
//   v(n+1)     = v(n+1/2) + dt/2 a(n+1)
// The simpler one-pass variants (density kicked with the velocity, or lagged
// one step) are unstable for the acoustic mode at any dt; see docs/physics.md.
void Simulation::step() {
  const std::size_t n = ps_.size();
  const double dt = dt_;
  const double half = 0.5 * dt;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (ps_.kind[i] != kFluidKind) continue;
    for (int d = 0; d < kDim; ++d) {
      ps_.v[d][i] += half * ps_.a[d][i];
      ps_.r[d][i] += dt * ps_.v[d][i];
    }
  }
  if (!bodies_.empty()) {
    bodies_.kick(half);
    // Contacts before the drift too, so that a body resting on a wall or a
    // slope does not drift into it with gravity's half kick and creep along
    // it when pushed back out (0.4 mm in 0.5 s on a 1:4 slope, measured).
    bodies_.resolveContacts(case_.domain, case_.terrain, accel_, -half);
    bodies_.drift(dt);
    bodies_.resolveContacts(case_.domain, case_.terrain, accel_, half);
    // A body particle outside the grid would corrupt the cell sort.
    if (!bodies_.insideBox(case_.domain, &step_failure_)) {
      step_failure_ += "; bodies may not leave through an open side";
      return;
    }
    bodies_.place(ps_);
  }
  rebuildNeighbourhood();
  updateWalls();
  prepareWallWork();
  findPairs();
  const std::size_t m = ps_.size();
  // A material with a pressure floor (a slide, no tensile strength) keeps
  // its density at or above the floor's: below it the density would only
  // record how far a particle has separated from its neighbours, and its
  // viscosity mu / rho would grow without bound (it set dt to 1/5 in the
  // Pontesei run).
  //
  // numerics.stretch_below_pressure_floor (else bulk_neighbours_ is 0 and
  // rho_stretched_ is rho_floor_): a particle with at least a quarter of a
  // full kernel of fluid neighbours goes on recording a stretch below the
  // floor's density, the pressure staying at the floor, down to
  // Eos::kStretchedDensity rho0, so that a flow stretched and compressed back
  // returns to the density its spacing gives (eq. 8 is path-independent while
  // it is not clipped). The clip forgets each stretch and keeps each
  // compression: at Pontesei the fluid came to fill 13 % more area than its
  // mass at its density by 40 s. A particle with fewer fluid neighbours (a
  // lone particle on a bank, spray; images and periodic copies count with the
  // boundary) keeps the clip: recording there let lone slide particles sink
  // into the terrain's wall band (47,000-69,000 put-backs by the terrain guard
  // a run instead of 3). docs/physics.md, "Volume: the density a stretch
  // leaves".
  //
  // Spray (numerics.spray_at_ambient_pressure; else spray_neighbours_ is 0
  // and nothing changes): a particle with fewer than spray_neighbours_ within its
  // support (a quarter of a full kernel; the free surface of a body of fluid
  // has about half) is a droplet or a single-file jet in the air, at ambient
  // pressure: rho0, p = 0, as MPS and ISPH set p = 0 where the particle
  // number density falls below a fraction of the full one. The continuity
  // equation (8) cannot say so: a sparse particle's density only records its
  // history, and particles thrown out of an impact kept their compression -
  // at Pontesei (60 s) 45 slide particles at 2-14 MPa, 1-3.5 % over rho0,
  // spread over the bank and floating on the lake as a sparse layer held up
  // by that pressure (docs/physics.md, "Spray").
  //
  // What a density set here rather than by eq. (8) changes in the particle's
  // internal energy, m (e(rho_set) - e(rho_8)), goes to reset_slot_ and from
  // there to reset_energy_ (ProbeSample::reset_energy): no pair term pays for
  // it, and the energy budget counts it apart (docs/physics.md, "Energy").
  const double* __restrict near = pairs_.sum[PairList::kNeighbours].data();
  const double* __restrict walls =
      prm_.count_boundary ? pairs_.sum[PairList::kBoundaryNeighbours].data() : near;
  if (reset_slot_.size() < m) reset_slot_.resize(m, 0.0);
  double* __restrict reset = reset_slot_.data();
  // The boundaries' share of eq. (8)'s change, dt rho wall_cont_, at the
  // slope of e(rho) halfway through it: the internal energy they gave.
  const double* __restrict wcont = prm_.wall_work.cont;
  double* __restrict wslot = wall_slot_.data();
  std::int64_t resets = 0;
#pragma omp parallel for schedule(static) reduction(+ : resets)
  for (std::size_t i = 0; i < m; ++i) {
    if (ps_.kind[i] != kFluidKind) continue;
    const Eos& eos = eos_[ps_.material[i]];
    const double rho8 = ps_.rho[i] + dt * ps_.drho[i];
    if (wcont) {
      const double mid = ps_.rho[i] + 0.5 * dt * ps_.drho[i];
      wslot[i] = wcont[i] == 0.0
                     ? 0.0
                     : ps_.m[i] * eos.pressure(mid) / (mid * mid) * dt * ps_.rho[i] * wcont[i];
    }
    const double rho = near[i] < spray_neighbours_ ? eos.rho0 : rho8;
    const double floor = near[i] - walls[i] < bulk_neighbours_ ? rho_floor_[ps_.material[i]]
                                                               : rho_stretched_[ps_.material[i]];
    ps_.rho[i] = rho > floor ? rho : floor;
    ps_.p[i] = eos.pressure(ps_.rho[i]);  // eq. (9), as updatePressure()
    if (ps_.rho[i] != rho8) {             // a slide's clip at rho0 changes nothing: e = 0 below it
      const double de = ps_.m[i] * (eos.internalEnergy(ps_.rho[i]) - eos.internalEnergy(rho8));
      if (de != 0.0) {
        reset[i] += de;
        ++resets;
      }
    }
  }
  if (lone_neighbours_ > 0.0) resets += takeAmbientPressure();
  if (resets > 0) collectResetEnergy();
  if (implicitStep()) {
    // The pairs whose explicit laminar term would break eq. (10)'s viscous
    // limit at this dt go to the implicit update.
    prm_.implicit_nu = case_.numerics.alpha * h_ * h_ / (2.0 * dt);
    computeForces();
    closeWithImplicitViscosity(half);
    ++implicit_steps_;
    return;
  }
  // kAuto, an explicit step. If the last one was implicit, this step's
  // opening half kick used its a, without the stiff pairs' laminar term:
  // each switch from implicit to explicit loses that half kick's term once
  // (first order in dt, as the splitting itself; docs/physics.md).
  prm_.implicit_nu = std::numeric_limits<double>::infinity();
  computeForces();
  closeStep(half);
  bodies_.kick(half);
  time_ += dt;
  ++step_;
}

// RateParams::WallWork's buffers for this step's slots (only in a case that
// has boundary particles; the slots change with every sort).
void Simulation::prepareWallWork() {
  if (!count_wall_work_) return;
  const std::size_t m = ps_.size();
  for (std::vector<double>* v : {&wall_cont_, &wall_ax_, &wall_az_, &wall_body_, &wall_slot_})
    if (v->size() < m) v->resize(m, 0.0);
  RateParams::WallWork& ww = prm_.wall_work;
  ww.cont = wall_cont_.data();
  ww.ax = wall_ax_.data();
  ww.az = wall_az_.data();
  ww.body = wall_body_.data();
  ww.body_velocity = bodies_.motion().velocity.data();
}

// The work of the boundaries' pressure over the step, per fluid particle
// (docs/physics.md, "Energy"): the internal energy of their share of eq. (8)
// (wall_slot_, from the density update), m a_w.v(n+1) dt for their pressure
// acceleration a_w (velocity Verlet's kinetic energy changes by m a.v(n+1) dt
// over the closing and next opening half kicks of a(n+1)), and for a body
// the body's side, -m a_w.v_body dt: with it the body's own kinetic energy
// (in the total) is counted as the pair's other end. Fluid slot i's share,
// once its velocity is v(n+1).
double Simulation::wallWorkOf(std::size_t i, double dt) const {
  return wall_slot_[i] +
         dt * (ps_.m[i] * (wall_ax_[i] * ps_.v[0][i] + wall_az_[i] * ps_.v[kVertical][i]) +
               wall_body_[i]);
}

// The blocks' sums (wall_blocks_) into wall_work_, in block order.
void Simulation::addWallBlocks(std::size_t blocks) {
  const std::size_t nm = wall_work_.size();
  for (std::size_t b = 0; b < blocks; ++b)
    for (std::size_t k = 0; k < nm; ++k) wall_work_[k] += wall_blocks_[b * nm + k];
}

// The end of a step, one pass over the fluid: the closing half kick (none
// with half = 0: the implicit update has given the velocities), the maxima
// the next dt needs (step_maxima_), and with boundary particles the step's
// work of their pressure (wallWorkOf), summed per material in blocks of
// kWallBlock slots and then the blocks in order (addWallBlocks).
void Simulation::closeStep(double half) {
  const std::size_t m = ps_.size();
  const double dt = dt_;
  FluidMaxima mx;
  if (count_wall_work_) {
    const std::size_t nm = wall_work_.size(), blocks = (m + kWallBlock - 1) / kWallBlock;
    wall_blocks_.resize(blocks * nm);
    double* __restrict acc = wall_blocks_.data();
#pragma omp parallel for schedule(static) reduction(maxima : mx)
    for (std::size_t b = 0; b < blocks; ++b) {
      double* __restrict sum = acc + b * nm;
      for (std::size_t k = 0; k < nm; ++k) sum[k] = 0.0;
      for (std::size_t i = b * kWallBlock, e = std::min(m, i + kWallBlock); i < e; ++i) {
        if (ps_.kind[i] != kFluidKind) continue;
        if (half != 0.0)
          for (int d = 0; d < kDim; ++d) ps_.v[d][i] += half * ps_.a[d][i];
        mx.include(ps_, i);
        sum[ps_.material[i]] += wallWorkOf(i, dt);
      }
    }
    addWallBlocks(blocks);
  } else {
#pragma omp parallel for schedule(static) reduction(maxima : mx)
    for (std::size_t i = 0; i < m; ++i) {
      if (ps_.kind[i] != kFluidKind) continue;
      if (half != 0.0)
        for (int d = 0; d < kDim; ++d) ps_.v[d][i] += half * ps_.a[d][i];
      mx.include(ps_, i);
    }
  }
  step_maxima_ = mx;
  have_step_maxima_ = true;
}

// numerics.lone_particles_take_ambient_pressure: a fluid particle with fewer
// than lone_neighbours_ fluid neighbours of its own material and at least as
// many of other materials is a parcel of one fluid alone in another (a slide
// particle thrown into the lake). Its pressure becomes theirs, extrapolated
// to it with their hydrostatic part as for a wall particle (Adami, Hu &
// Adams 2012): p_i = sum_j (p_j + rho_j a.(r_i - r_j)) W_ij / sum_j W_ij over
// the other materials' fluid neighbours j, and its density the one its EOS
// gives for that pressure. Eq. (8) alone leaves it the pressure its history
// gave it: within a spacing of a free surface, where the kernel is cut, that
// pressure pushes it out of the fluid and holds a particle twice the water's
// density at the surface for good (docs/physics.md, "Heavy particles at a
// free surface"). Read from this step's pressures and written after, so that
// two lone neighbours do not read each other's new value.
//
// Only a parcel denser than the fluid about it (its rho0 above the W-weighted
// rho0 of those neighbours) takes their pressure: that is the parcel the free
// surface holds up, and one on the ground among lighter fluid that its own
// pressure would not keep off the terrain. A lighter one (a water particle
// carried into a dense layer) is left to eq. (8): buoyancy lifts it whatever
// its own pressure. Setting a density is not a pair term of eqs. (4) and (8):
// it changes the particle's internal energy by m (e(rho_new) - e(rho)), and
// with one sound speed for all materials a parcel compressed with fluid about
// it has its own rho0's share of their pressure rise, so a lighter one taken
// down into a denser fluid is raised to theirs at every step, an energy source.
// Measured on cases/block-two-layer.json (4 s), with the lighter ones taken
// too: +1.54 kJ/m from the water particles (-0.09 from the dense ones), the
// total energy less the contact work rising at 66 samples after the block's
// touch by 2.0 kJ/m in all; denser ones only: 0.24 kJ/m, and the block at
// rest by 3 s (docs/physics.md, "Heavy particles at a free surface").
std::int64_t Simulation::takeAmbientPressure() {
  const std::size_t m = ps_.size();
  if (ambient_p_.size() < m) ambient_p_.resize(m);
  const double* near = pairs_.sum[PairList::kNeighbours].data();
  const double* walls = pairs_.sum[PairList::kBoundaryNeighbours].data();
  const double* same = pairs_.sum[PairList::kSameMaterial].data();
  const double lone = lone_neighbours_;
  const Vec a = accel_;
  withKernel(case_.numerics.kernel, h_, [&](const auto& kernel) {
    const double s2 = kernel.support() * kernel.support();
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < m; ++i) {
      ambient_p_[i] = std::numeric_limits<double>::quiet_NaN();
      if (ps_.kind[i] != kFluidKind || same[i] >= lone || near[i] - walls[i] - same[i] < lone)
        continue;
      const std::uint8_t mi = ps_.material[i];
      const double xi = ps_.r[0][i], zi = ps_.r[kVertical][i];
      double sw = 0.0, sp = 0.0, srho0 = 0.0;
      grid_.forNeighbourRuns(grid_.cellOfSlot(i), [&](std::int32_t b, std::int32_t e) {
        for (std::int32_t j = b; j < e; ++j) {
          if (ps_.kind[j] != kFluidKind || ps_.material[j] == mi) continue;
          const double dx = xi - ps_.r[0][j], dz = zi - ps_.r[kVertical][j];
          const double r2 = dx * dx + dz * dz;
          if (r2 >= s2) continue;
          const double w = kernel.W(std::sqrt(r2));
          sw += w;
          sp += (ps_.p[j] + ps_.rho[j] * (a[0] * dx + a[kVertical] * dz)) * w;
          srho0 += eos_[ps_.material[j]].rho0 * w;
        }
      });
      if (sw > 0.0 && eos_[mi].rho0 > srho0 / sw) ambient_p_[i] = sp / sw;
    }
  });
  double* __restrict reset = reset_slot_.data();
  std::int64_t set = 0;
#pragma omp parallel for schedule(static) reduction(+ : set)
  for (std::size_t i = 0; i < m; ++i) {
    if (std::isnan(ambient_p_[i])) continue;
    const Eos& eos = eos_[ps_.material[i]];
    const double rho = eos.density(std::max(ambient_p_[i], eos.p_min));
    reset[i] += ps_.m[i] * (eos.internalEnergy(rho) - eos.internalEnergy(ps_.rho[i]));
    ps_.rho[i] = rho;
    ps_.p[i] = eos.pressure(rho);
    ++set;
  }
  return set;
}

// What the particles Box::enforce has just removed (Box::leaving: out
// through an open side) take with them, per material: their kinetic and
// internal energy (removed_energy_), and their potential energy
// (removed_potential_), as energies() counts them (particleEnergy), at the
// position the drift took them to. Only on
// steps that remove any, in slot order.
void Simulation::countRemovedEnergy() {
  const std::vector<std::uint8_t>& leaving = box_.leaving();
  const std::size_t m = std::min(ps_.size(), leaving.size());
  for (std::size_t i = 0; i < m; ++i) {
    if (!leaving[i]) continue;
    const std::uint8_t k = ps_.material[i];
    const ParticleEnergy e = particleEnergy(ps_, i, accel_, eos_[k]);
    removed_energy_[k] += e.kinetic + e.internal;
    removed_potential_[k] += e.potential;
  }
}

// The step's reset_slot_ into reset_energy_, per material, in slot order
// (the same sums on any thread count), leaving reset_slot_ at 0. Only on
// steps that set a density outside eq. (8): the benchmark's never do.
void Simulation::collectResetEnergy() {
  const std::size_t m = ps_.size();
  for (std::size_t i = 0; i < m; ++i) {
    if (reset_slot_[i] == 0.0) continue;
    reset_energy_[ps_.material[i]] += reset_slot_[i];
    reset_slot_[i] = 0.0;
  }
}

// The closing kick of step() with numerics.implicit_viscosity: the explicit
// half kick (a without the laminar term of the implicit pairs), then the
// backward-Euler viscous update of those pairs
// over the whole step (physics/implicit_viscosity.hpp), then the next dt's
// maxima from the velocities it gives.
void Simulation::closeWithImplicitViscosity(double half) {
  const std::size_t m = ps_.size();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < m; ++i) {
    if (ps_.kind[i] != kFluidKind) continue;
    for (int d = 0; d < kDim; ++d) ps_.v[d][i] += half * ps_.a[d][i];
  }
  const ImplicitViscosity::Result res = implicit_.solve(prm_, ps_, grid_, pairs_, dt_);
  viscous_iterations_ += res.iterations;
  viscous_iterations_max_ = std::max(viscous_iterations_max_, res.iterations);
  if (!res.converged) {
    std::ostringstream os;
    os << "the implicit viscous update (numerics.implicit_viscosity) did not converge: relative "
          "residual "
       << res.residual << " after " << res.iterations
       << " conjugate-gradient iterations; try a smaller numerics.alpha";
    step_failure_ = os.str();
  }
  closeStep(0.0);  // the maxima and the walls' work, from the velocities the update gave
  time_ += dt_;
  ++step_;
}

void Simulation::restore(const Checkpoint& ck) {
  ps_ = ck.particles;
  const std::size_t cap = 2 * ps_.size() + 1024;
  ps_.reserve(cap);
  scratch_.reserve(cap);
  time_ = ck.time;
  dt_ = ck.dt;
  step_ = ck.step;
  counters_.removed = ck.removed;
  if (ck.removed_beyond.size() == counters_.removed_beyond.size())
    counters_.removed_beyond = ck.removed_beyond;
  counters_.reflected = ck.reflected;
  if (ck.reset_energy.size() == reset_energy_.size()) reset_energy_ = ck.reset_energy;
  if (ck.wall_work.size() == wall_work_.size()) wall_work_ = ck.wall_work;
  if (ck.removed_energy.size() == removed_energy_.size()) removed_energy_ = ck.removed_energy;
  if (ck.removed_potential_energy.size() == removed_potential_.size())
    removed_potential_ = ck.removed_potential_energy;
  counters_.ground_returns = ck.ground_returns;
  std::fill(counters_.ground_returned.begin(), counters_.ground_returned.end(), 0);
  counters_.ground_returned_particles = 0;
  for (std::int64_t id : ck.ground_returned_ids) {
    if (id < 0 || static_cast<std::size_t>(id) >= counters_.ground_returned.size()) continue;
    counters_.ground_returned[static_cast<std::size_t>(id)] = 1;
    ++counters_.ground_returned_particles;
  }
  next_snapshot_ = ck.next_snapshot;
  next_snapshot_time_ = ck.next_snapshot_time;
  next_probe_time_ = ck.next_probe_time;
  if (ck.probe_interval > 0.0) probe_interval_ = ck.probe_interval;
  next_checkpoint_time_ = ck.next_checkpoint_time;
  dt_min_ = ck.dt_min;
  viscous_limited_ = ck.viscous_limited_steps;
  dt_max_ = ck.dt_max;
  implicit_now_ = ck.implicit_step;
  last_sample_step_ = ck.last_sample_step;
  last_snapshot_step_ = ck.last_snapshot_step;
  // A run a stop limit ended stays stopped with the same limits (a resume);
  // with others, or none (a continuation that changes or drops
  // probes.stop_when), it runs on, checking its own from its next sample.
  stop_reason_ = ck.stop_limits == case_.probes.stop.key() ? ck.stopped : std::string();
  bodies_.restore(ck.bodies);
  have_step_maxima_ = false;
  // The stored rates and dt are those the interrupted run would have used
  // for its next step; ghosts and the grid are rebuilt inside that step.
  started_ = true;
}

Checkpoint Simulation::checkpoint() const {
  Checkpoint ck;
  ck.time = time_;
  ck.dt = dt_;
  ck.step = step_;
  ck.removed = counters_.removed;
  ck.removed_beyond = counters_.removed_beyond;
  ck.reflected = counters_.reflected;
  ck.reset_energy = reset_energy_;
  ck.wall_work = wall_work_;
  ck.removed_energy = removed_energy_;
  ck.removed_potential_energy = removed_potential_;
  ck.ground_returns = counters_.ground_returns;
  for (std::size_t id = 0; id < counters_.ground_returned.size(); ++id)
    if (counters_.ground_returned[id])
      ck.ground_returned_ids.push_back(static_cast<std::int64_t>(id));
  ck.next_snapshot = next_snapshot_;
  ck.next_snapshot_time = next_snapshot_time_;
  ck.next_probe_time = next_probe_time_;
  ck.probe_interval = probe_interval_;
  ck.next_checkpoint_time = next_checkpoint_time_;
  ck.dt_min = dt_min_;
  ck.viscous_limited_steps = viscous_limited_;
  ck.dt_max = dt_max_;
  ck.implicit_step = implicit_now_;
  ck.last_sample_step = last_sample_step_;
  ck.last_snapshot_step = last_snapshot_step_;
  ck.stopped = stop_reason_;
  if (!stop_reason_.empty()) ck.stop_limits = case_.probes.stop.key();
  ck.bodies = bodies_.states();
  ParticleSet& out = ck.particles;
  std::size_t n = 0;
  for (std::size_t i = 0; i < ps_.size(); ++i) n += !isGhostKind(ps_.kind[i]);
  out.resize(n);
  std::size_t k = 0;
  for (std::size_t i = 0; i < ps_.size(); ++i) {
    if (isGhostKind(ps_.kind[i])) continue;
    for (int d = 0; d < kDim; ++d) {
      out.r[d][k] = ps_.r[d][i];
      out.v[d][k] = ps_.v[d][i];
      out.a[d][k] = ps_.a[d][i];
    }
    out.rho[k] = ps_.rho[i];
    out.drho[k] = ps_.drho[i];
    out.p[k] = ps_.p[i];
    out.m[k] = ps_.m[i];
    out.mu[k] = ps_.mu[i];
    out.kind[k] = ps_.kind[i];
    out.material[k] = ps_.material[i];
    out.aux[k] = ps_.aux[i];
    out.id[k] = ps_.id[i];
    ++k;
  }
  return ck;
}

Snapshot Simulation::snapshot(int index) const {
  Snapshot s;
  s.index = index;
  s.time = time_;
  s.step = step_;
  std::size_t real = 0;
  for (std::size_t i = 0; i < ps_.size(); ++i) real += !isGhostKind(ps_.kind[i]);
  s.position.reserve(real * kDim);
  s.velocity.reserve(real * kDim);
  for (auto* v : {&s.density, &s.pressure, &s.mass}) v->reserve(real);
  s.material.reserve(real);
  s.kind.reserve(real);
  s.id.reserve(real);
  for (std::size_t i = 0; i < ps_.size(); ++i) {
    if (isGhostKind(ps_.kind[i])) continue;
    for (int d = 0; d < kDim; ++d) {
      s.position.push_back(ps_.r[d][i]);
      s.velocity.push_back(ps_.v[d][i]);
    }
    s.density.push_back(ps_.rho[i]);
    s.pressure.push_back(ps_.kind[i] == kFluidKind ? eos_[ps_.material[i]].pressure(ps_.rho[i])
                                                   : ps_.p[i]);
    s.mass.push_back(ps_.m[i]);
    s.material.push_back(ps_.material[i]);
    s.kind.push_back(ps_.kind[i]);
    s.id.push_back(static_cast<std::int64_t>(ps_.id[i]));
  }
  s.count = s.density.size();
  return s;
}

ProbeSample Simulation::sample() {
  ProbeSample s;
  s.time = time_;
  s.step = step_;
  s.dt = dt_;
  s.removed = counters_.removed;
  s.front = surgeFront(ps_, grid_, 2.0 * h_, case_.numerics.dx, 3, case_.probes.front_material,
                       case_.probes.front_negative, front_ids_);
  withKernel(case_.numerics.kernel, h_, [&](const auto& kernel) {
    for (double xg : case_.probes.gauge_x)
      s.gauges.push_back(
          gaugeElevation(kernel, ps_, xg, case_.numerics.dx, zbuf_, xbuf_, vbuf_, up_));
    return 0;
  });
  for (const RunupBank& b : case_.probes.runup)
    s.runup.push_back(runup(ps_, grid_, 2.0 * h_, b, case_.numerics.dx, 2, up_));
  surfaceTops(ps_, grid_, 2.0 * h_, surface_cols_, case_.probes.surface_material, 2, up_,
              surface_scratch_, s.surface);
  for (std::size_t k = 0; k < case_.probes.crests.size(); ++k)
    s.overtopping.push_back(overtopping(ps_, case_.probes.crests[k]) + counters_.removed_beyond[k]);
  s.kinetic_energy.assign(case_.materials.size(), 0.0);
  s.potential_energy.assign(case_.materials.size(), 0.0);
  s.internal_energy.assign(case_.materials.size(), 0.0);
  energies(ps_, accel_, eos_, s.kinetic_energy, s.potential_energy, s.internal_energy);
  s.reset_energy = reset_energy_;
  s.wall_work = wall_work_;
  s.removed_energy = removed_energy_;
  s.removed_potential_energy = removed_potential_;
  s.bodies = bodies_.states();
  for (std::size_t b = 0; b < bodies_.size(); ++b)
    s.body_kinetic_energy.push_back(bodies_.kineticEnergy(b));
  return s;
}

std::string Simulation::stopReason(const ProbeSample& s) const {
  const StopLimits& stop = case_.probes.stop;
  std::ostringstream os;
  os.precision(6);
  auto when = [&](double limit) {
    os << ", above probes.stop_when's " << limit << " m, at t = " << s.time << " s";
  };
  // Each reason starts with the limit's field, for a script to tell them apart.
  auto field = [&](const char* list, std::size_t i) {
    os << "probes.stop_when." << list << "[" << i << "]: ";
  };
  for (std::size_t i = 0; i < stop.runup.size(); ++i) {
    const StopLimits::Probe& p = stop.runup[i];
    const auto b = static_cast<std::size_t>(p.index);
    if (b >= s.runup.size() || b >= case_.probes.runup.size()) continue;
    const RunupBank& bank = case_.probes.runup[b];
    // The elevation a job summary gives: still water + run-up (safety.py's
    // reached_elevation), added in the same order.
    const double z = bank.still_water_level + s.runup[b];
    if (!(z > p.elevation)) continue;  // a dry bank reads -inf
    field("runup_above", i);
    os << "the wave reached " << z << " m on run-up probe '" << bank.name << "' (run-up "
       << s.runup[b] << " m)";
    when(p.elevation);
    return os.str();
  }
  for (std::size_t i = 0; i < stop.gauges.size(); ++i) {
    const StopLimits::Probe& p = stop.gauges[i];
    const auto g = static_cast<std::size_t>(p.index);
    if (g >= s.gauges.size()) continue;
    if (!(s.gauges[g] > p.elevation)) continue;  // a dry gauge reads NaN
    const std::string name = g < case_.probes.gauge_names.size() ? case_.probes.gauge_names[g]
                                                                 : "gauge" + std::to_string(g);
    field("gauge_above", i);
    os << "the water's surface reached " << s.gauges[g] << " m at gauge '" << name << "'";
    when(p.elevation);
    return os.str();
  }
  for (std::size_t w = 0; w < stop.water.size() && w < stop_columns_.size(); ++w) {
    const auto [first, last] = stop_columns_[w];
    const StopLimits::Stretch& lim = stop.water[w];
    for (std::size_t j = 0; j < s.surface.column.size(); ++j) {
      const auto k = static_cast<std::size_t>(s.surface.column[j]);
      if (k < first || k > last || !(s.surface.top[j] > lim.elevation)) continue;
      const double xc = surface_cols_.centre(k);
      field("water_above", w);
      os << "the water's surface reached " << s.surface.top[j] << " m at x = " << xc
         << " m (the column's centre; the stretch x = " << lim.x1 << " to " << lim.x2 << " m)";
      when(lim.elevation);
      return os.str();
    }
  }
  for (std::size_t i = 0; i < stop.overtopping.size(); ++i) {
    const StopLimits::Volume& v = stop.overtopping[i];
    const auto k = static_cast<std::size_t>(v.index);
    if (k >= s.overtopping.size() || !(s.overtopping[k] > v.volume)) continue;
    const std::string name = k < case_.probes.crests.size() && !case_.probes.crests[k].name.empty()
                                 ? case_.probes.crests[k].name
                                 : "crest" + std::to_string(k);
    field("overtopping_above", i);
    os << s.overtopping[k] << " m2/m of water had passed crest '" << name
       << "', above probes.stop_when's " << v.volume << " m2/m, at t = " << s.time << " s";
    return os.str();
  }
  return {};
}

RunSummary Simulation::run(Observer& obs, std::int64_t pause_after_steps) {
  using Clock = std::chrono::steady_clock;
  const auto wall0 = Clock::now();
  auto wallSeconds = [&] { return std::chrono::duration<double>(Clock::now() - wall0).count(); };
  const Numerics& nu = case_.numerics;
  const OutputSettings& out = case_.output;
  RunSummary sum;
  sum.h = h_;
  sum.sound_speed = c_;
  viscous_iterations_ = 0;
  viscous_iterations_max_ = 0;
  implicit_steps_ = 0;

  bool finite = true;
  if (!started_) {
    prepare();
    dt_ = nextDt(finite);
    dt_min_ = dt_max_ = dt_;
    next_probe_time_ = 0.0;
    next_snapshot_time_ = 0.0;
    next_checkpoint_time_ = out.checkpoint_interval > 0.0 ? out.checkpoint_interval
                                                          : std::numeric_limits<double>::infinity();
    started_ = true;
  }
  const double t_end = nu.t_end;
  auto due = [&](double t) { return time_ >= t - kTimeSlack * std::max(1.0, t_end); };
  auto emitOutputs = [&](bool final) {
    // The final outputs are skipped when the last step already wrote them.
    if (due(next_probe_time_) || (final && last_sample_step_ != step_)) {
      const ProbeSample smp = sample();
      obs.onSample(smp);
      // A limit passed at t_end stops nothing: the run has gone its duration.
      if (stop_reason_.empty() && !case_.probes.stop.empty() && time_ < t_end * (1.0 - kTimeSlack))
        stop_reason_ = stopReason(smp);
      last_sample_step_ = step_;
      advancePast(next_probe_time_, probe_interval_, time_, due);
    }
    const bool snap_due = out.snapshot_interval > 0.0 ? due(next_snapshot_time_)
                                                      : (step_ == 0 && next_snapshot_ == 0);
    if (snap_due || (final && last_snapshot_step_ != step_)) {
      obs.onSnapshot(snapshot(next_snapshot_++));
      last_snapshot_step_ = step_;
      if (out.snapshot_interval > 0.0)
        advancePast(next_snapshot_time_, out.snapshot_interval, time_, due);
    }
  };
  if (step_ == 0 && next_snapshot_ == 0) emitOutputs(false);

  std::int64_t steps_this_call = 0;
  double next_progress = 0.0;
  const std::size_t fluid0 = initial_fluid_;
  auto fail = [&](const std::string& why) {
    sum.status = RunStatus::kFailed;
    sum.message = why;
  };
  while (true) {
    // A stop limit met (at the last sample, or before the checkpoint this
    // run was resumed from) ends it as a completed run.
    if (!stop_reason_.empty()) break;
    if (time_ >= t_end * (1.0 - kTimeSlack)) break;
    if (nu.max_steps > 0 && step_ >= nu.max_steps) break;
    if (pause_after_steps > 0 && steps_this_call >= pause_after_steps) {
      sum.status = RunStatus::kPaused;
      break;
    }
    if ((steps_this_call & 15) == 0) {
      if (obs.cancelRequested()) {
        sum.status = RunStatus::kCancelled;
        sum.message = "cancel requested";
        break;
      }
      // Between steps, so that no parallel region sees the change.
      if (const int t = obs.threadsWanted(); t > 0 && t != omp_get_max_threads())
        omp_set_num_threads(t);
    }
    // The last step lands on t_end.
    if (time_ + dt_ > t_end) dt_ = t_end - time_;
    step();
    ++steps_this_call;
    if (!step_failure_.empty()) {
      fail(step_failure_ + " (step " + std::to_string(step_) + ", t = " + std::to_string(time_) +
           " s)");
      break;
    }
    bool viscous_bound = false;
    dt_ = nextDt(finite, &viscous_bound);
    viscous_limited_ += viscous_bound;
    if (!finite) {
      std::ostringstream os;
      os << "the state became non-finite at step " << step_ << ", t = " << time_
         << " s (a velocity, acceleration or density is NaN, infinite or not positive);"
            " try a smaller numerics.alpha or a larger sound speed";
      fail(os.str());
      break;
    }
    dt_min_ = std::min(dt_min_, dt_);
    dt_max_ = std::max(dt_max_, dt_);
    if (counters_.removed > nu.max_lost_fraction * static_cast<double>(fluid0)) {
      std::ostringstream os;
      os << counters_.removed << " of " << fluid0
         << " fluid particles left the domain, more than numerics.max_lost_fraction = "
         << nu.max_lost_fraction;
      fail(os.str());
      break;
    }
    emitOutputs(false);
    if (due(next_checkpoint_time_)) {
      obs.onCheckpoint(checkpoint());
      advancePast(next_checkpoint_time_, out.checkpoint_interval, time_, due);
    }
    if ((steps_this_call & 15) == 0) {
      const double w = wallSeconds();
      if (w >= next_progress) {
        obs.onProgress(progress(w, w / steps_this_call * (t_end - time_) / dt_));
        next_progress = w + out.progress_interval_s;
      }
    }
  }
  // A failed state is not worth resuming from; every other stop is.
  if (sum.status != RunStatus::kFailed) {
    if (sum.status == RunStatus::kCompleted) emitOutputs(true);
    obs.onCheckpoint(checkpoint());
  }
  sum.steps = step_;
  sum.steps_run = steps_this_call;
  sum.time = time_;
  sum.wall_seconds = wallSeconds();
  sum.dt_min = dt_min_;
  sum.dt_max = dt_max_;
  sum.dt_last = dt_;
  sum.viscous_limited_steps = viscous_limited_;
  sum.viscous_iterations = viscous_iterations_;
  sum.viscous_iterations_max = viscous_iterations_max_;
  sum.implicit_steps = implicit_steps_;
  sum.fluid_particles = fluidCount();
  sum.wall_particles = walls_.size();
  sum.removed = counters_.removed;
  sum.reflected = counters_.reflected;
  sum.ground_returns = counters_.ground_returns;
  sum.ground_returned_particles = counters_.ground_returned_particles;
  sum.snapshots = next_snapshot_;
  if (sum.status == RunStatus::kCompleted) sum.stopped = stop_reason_;
  obs.onProgress(progress(sum.wall_seconds, 0.0));
  return sum;
}

Progress Simulation::progress(double wall_seconds, double eta_seconds) const {
  Progress pr;
  pr.step = step_;
  pr.time = time_;
  pr.t_end = case_.numerics.t_end;
  pr.dt = dt_;
  pr.wall_seconds = wall_seconds;
  pr.eta_seconds = eta_seconds;
  pr.fluid_particles = fluidCount();
  pr.threads = omp_get_max_threads();
  return pr;
}

}  // namespace slidewave
