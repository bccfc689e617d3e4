#include "jobs/job_events.hpp"

#include <google/protobuf/util/json_util.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "core/build_info.hpp"
#include "scenario/scenario.hpp"

namespace slidewave::server {
namespace {

double now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

v1::JobEvent progressEvent(const Progress& p, double duration) {
  v1::JobEvent ev;
  auto* pe = ev.mutable_progress();
  pe->set_step(p.step);
  pe->set_simulated_time(p.time);
  pe->set_duration(duration);
  pe->set_dt(p.dt);
  pe->set_wall_seconds(p.wall_seconds);
  pe->set_eta_seconds(p.eta_seconds);
  pe->set_threads(p.threads);
  return ev;
}

v1::JobEvent sampleEvent(const ProbeSample& s) {
  v1::JobEvent ev;
  auto* se = ev.mutable_sample();
  se->set_time(s.time);
  se->set_step(s.step);
  se->set_front(s.front);
  for (double g : s.gauges) se->add_gauges(g);
  for (double k : s.kinetic_energy) se->add_kinetic_energy(k);
  for (double e : s.potential_energy) se->add_potential_energy(e);
  for (double e : s.internal_energy) se->add_internal_energy(e);
  for (double e : s.reset_energy) se->add_reset_energy(e);
  for (double e : s.wall_work) se->add_wall_work(e);
  for (double e : s.removed_energy) se->add_removed_energy(e);
  for (double e : s.removed_potential_energy) se->add_removed_potential_energy(e);
  for (double r : s.runup) se->add_runup(r);
  for (double o : s.overtopping) se->add_overtopping(o);
  for (std::size_t b = 0; b < s.bodies.size(); ++b) {
    const BodyState& st = s.bodies[b];
    v1::BodySample* bs = se->add_bodies();
    bs->set_x(st.x[0]);
    bs->set_z(st.x[kVertical]);
    bs->set_angle(st.angle);
    bs->set_vx(st.v[0]);
    bs->set_vz(st.v[kVertical]);
    bs->set_omega(st.omega);
    bs->set_force_x(st.force[0]);
    bs->set_force_z(st.force[kVertical]);
    bs->set_torque(st.torque);
    if (b < s.body_kinetic_energy.size()) bs->set_kinetic_energy(s.body_kinetic_energy[b]);
    bs->set_contact_work(st.contact_work);
  }
  return ev;
}

v1::JobEvent snapshotEvent(const Snapshot& s) {
  v1::JobEvent ev;
  ev.mutable_snapshot()->set_index(s.index);
  ev.mutable_snapshot()->set_time(s.time);
  ev.mutable_snapshot()->set_particles(static_cast<std::int64_t>(s.count));
  return ev;
}

v1::JobSummary runFields(const RunSummary& sum) {
  v1::JobSummary js;
  js.set_steps(sum.steps);
  js.set_simulated_time(sum.time);
  js.set_wall_seconds(sum.wall_seconds);
  js.set_fluid_particles(static_cast<std::int64_t>(sum.fluid_particles));
  js.set_removed_particles(sum.removed);
  js.set_ground_returns(sum.ground_returns);
  js.set_ground_returned_particles(sum.ground_returned_particles);
  js.set_stopped(sum.stopped);
  js.set_snapshots(sum.snapshots);
  js.set_build(buildId());
  js.set_particle_steps_per_second(sum.wall_seconds > 0
                                       ? static_cast<double>(sum.fluid_particles) *
                                             static_cast<double>(sum.steps_run) / sum.wall_seconds
                                       : 0.0);
  return js;
}

void startMaxima(v1::JobSummary& js, const bool* front_negative) {
  js.clear_max_gauge();
  js.clear_max_runup();
  js.clear_max_runup_time();
  js.clear_overtopping();
  js.clear_max_overtopping();
  js.clear_max_overtopping_time();
  js.clear_max_front();
  js.clear_max_front_time();
  js.clear_front_towards_negative();
  if (front_negative) {
    js.set_front_towards_negative(*front_negative);
    js.set_max_front((*front_negative ? 1.0 : -1.0) * std::numeric_limits<double>::infinity());
  }
}

void foldSample(const v1::SampleEvent& s, const bool* front_negative, v1::JobSummary& js) {
  if (front_negative &&
      (*front_negative ? s.front() < js.max_front() : s.front() > js.max_front())) {
    js.set_max_front(s.front());
    js.set_max_front_time(s.time());
  }
  while (js.max_gauge_size() < s.gauges_size())
    js.add_max_gauge(std::numeric_limits<double>::quiet_NaN());
  for (int g = 0; g < s.gauges_size(); ++g) {
    const double cur = js.max_gauge(g), v = s.gauges(g);
    if (std::isfinite(v) && (!std::isfinite(cur) || v > cur)) js.set_max_gauge(g, v);
  }
  while (js.max_runup_size() < s.runup_size()) {
    js.add_max_runup(-std::numeric_limits<double>::infinity());
    js.add_max_runup_time(0.0);
  }
  for (int b = 0; b < s.runup_size(); ++b) {
    if (s.runup(b) > js.max_runup(b)) {
      js.set_max_runup(b, s.runup(b));
      js.set_max_runup_time(b, s.time());
    }
  }
  js.clear_overtopping();
  for (double o : s.overtopping()) js.add_overtopping(o);
  while (js.max_overtopping_size() < s.overtopping_size()) {
    js.add_max_overtopping(0.0);
    js.add_max_overtopping_time(0.0);
  }
  for (int k = 0; k < s.overtopping_size(); ++k) {
    if (s.overtopping(k) > js.max_overtopping(k)) {
      js.set_max_overtopping(k, s.overtopping(k));
      js.set_max_overtopping_time(k, s.time());
    }
  }
}

void nameProbes(const v1::Scenario& sc, v1::JobSummary& js) {
  const scenario::ProbeInfo names = scenario::probeInfo(sc);
  js.clear_runup_names();
  js.clear_runup_still_water_level();
  js.clear_gauge_names();
  js.clear_crest_names();
  if (static_cast<int>(names.runup.size()) == js.max_runup_size())
    for (std::size_t b = 0; b < names.runup.size(); ++b) {
      js.add_runup_names(names.runup[b]);
      js.add_runup_still_water_level(names.runup_still_water[b]);
    }
  if (static_cast<int>(names.gauges.size()) == js.max_gauge_size())
    for (const std::string& n : names.gauges) js.add_gauge_names(n);
  if (static_cast<int>(names.crests.size()) == js.overtopping_size())
    for (const std::string& n : names.crests) js.add_crest_names(n);
}

void addRunFields(const v1::JobSummary& run, v1::JobSummary& js) {
  js.set_steps(run.steps());
  js.set_simulated_time(run.simulated_time());
  js.set_wall_seconds(js.wall_seconds() + run.wall_seconds());
  js.set_fluid_particles(run.fluid_particles());
  js.set_removed_particles(run.removed_particles());
  js.set_ground_returns(run.ground_returns());
  js.set_ground_returned_particles(run.ground_returned_particles());
  js.set_stopped(run.stopped());
  js.set_snapshots(run.snapshots());
  js.set_particle_steps_per_second(run.particle_steps_per_second());
  js.set_build(run.build());
}

void putEnvelope(const ResultFile::Envelope& env, v1::JobSummary& js) {
  js.clear_envelope();
  const std::size_t n = env.elevation.size();
  std::size_t first = n, last = 0;
  for (std::size_t k = 0; k < n; ++k)
    if (std::isfinite(env.elevation[k])) {
      first = std::min(first, k);
      last = k;
    }
  if (first == n || env.x.size() != n || env.time.size() != n) return;
  const std::size_t wet = last - first + 1;
  const std::size_t merged = (wet + kEnvelopeColumns - 1) / kEnvelopeColumns;
  v1::SurfaceEnvelope* out = js.mutable_envelope();
  out->set_dx(env.dx * static_cast<double>(merged));
  // The centre of a merged column: the middle of the run's columns it holds.
  out->set_x_first(env.x[first] + 0.5 * env.dx * static_cast<double>(merged - 1));
  out->set_material(env.material);
  out->set_since(env.since);
  out->set_merged(static_cast<std::int32_t>(merged));
  for (std::size_t b = first; b <= last; b += merged) {
    double top = std::numeric_limits<double>::quiet_NaN(), when = top;
    for (std::size_t k = b; k < std::min(b + merged, last + 1); ++k)
      if (std::isfinite(env.elevation[k]) && !(env.elevation[k] <= top)) {
        top = env.elevation[k];
        when = env.time[k];
      }
    out->add_elevation(top);
    out->add_time(when);
  }
}

EventFileWriter::EventFileWriter(const std::string& path, double duration)
    : envelope_path_(envelopeSoFarPath(path)), duration_(duration) {
  f_ = std::fopen(path.c_str(), "ae");
  if (!f_) throw std::runtime_error("cannot open " + path + ": " + std::strerror(errno));
}

EventFileWriter::~EventFileWriter() {
  if (f_) std::fclose(f_);
}

void EventFileWriter::write(const v1::JobEvent& in) {
  v1::JobEvent ev = in;
  if (ev.time() == 0.0) ev.set_time(now());
  std::string line;
  if (!google::protobuf::util::MessageToJsonString(ev, &line).ok()) return;
  line += '\n';
  // A failed write (a full disk) loses the line, not the run: the result
  // file holds every sample too, and a run whose state line is missing is
  // taken by the server as one that ended abnormally (resumed from its
  // checkpoint, jobs/slurm.cpp).
  if (std::fwrite(line.data(), 1, line.size(), f_) == line.size()) std::fflush(f_);
}

void EventFileWriter::onProgress(const Progress& p) {
  write(progressEvent(p, duration_));
  if (envelope_of_) writeEnvelope();
}

void EventFileWriter::writeEnvelope() {
  v1::JobSummary js;
  putEnvelope(envelope_of_(), js);
  std::string text;
  if (!js.has_envelope() || !google::protobuf::util::MessageToJsonString(js.envelope(), &text).ok())
    return;
  if (text == envelope_written_) return;  // unchanged: the wave has passed, or not yet come
  // A full disk: no envelope so far this time.
  if (writeFile(envelope_path_, text)) envelope_written_ = std::move(text);
}

bool writeFile(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << text;
    out.flush();
    if (!out) {
      out.close();
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      return false;
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  return !ec;
}

bool readEnvelopeSoFar(const std::string& path, v1::SurfaceEnvelope& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  out.Clear();
  return google::protobuf::util::JsonStringToMessage(text, &out).ok();
}

void EventFileWriter::sync() {
  std::fflush(f_);
  ::fsync(::fileno(f_));
}

void EventFileWriter::end(v1::JobState state, const std::string& reason) {
  v1::JobEvent ev;
  ev.mutable_state()->set_state(state);
  ev.mutable_state()->set_reason(reason);
  write(ev);
  sync();
}

void EventFileWriter::finish(const RunSummary& sum) {
  if (envelope_of_) std::remove(envelope_path_.c_str());
  envelope_of_ = nullptr;  // the result file closes before this
  v1::JobEvent ev;
  *ev.mutable_summary() = runFields(sum);
  write(ev);
  switch (sum.status) {
    case RunStatus::kCompleted:
      end(v1::SUCCEEDED, "");
      break;
    case RunStatus::kFailed:
      end(v1::FAILED, sum.message);
      break;
    default:
      end(v1::CANCELLED, "cancelled; partial results kept");
  }
}

void EventFileWriter::fail(const std::string& reason) { end(v1::FAILED, reason); }

void EventFileWriter::stoppedForRoom(const std::string& reason) { end(v1::QUEUED, reason); }

bool parseEventLine(const std::string& line, v1::JobEvent& ev, std::string* why) {
  ev.Clear();
  const auto st = google::protobuf::util::JsonStringToMessage(line, &ev);
  if (!st.ok()) {
    if (why) *why = std::string(st.message());
    return false;
  }
  return true;
}

void RestTracker::add(double time, double value) {
  peak_ = std::max(peak_, value);
  if (value > 0.0 && value >= share_ * peak_)
    since_ = std::numeric_limits<double>::quiet_NaN();
  else if (std::isnan(since_))
    since_ = time;
}

}  // namespace slidewave::server
