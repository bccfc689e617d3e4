#include "io/result_file.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include "core/build_info.hpp"
#include "kernels/kernels.hpp"

namespace slidewave {
namespace {

constexpr std::int64_t kFormatVersion = 1;

std::string baseName(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// Checkpoints are written to two slots in turn, each marked incomplete
// while it is rewritten and complete (with its step) once flushed, so that a
// process killed while writing one resumes from the other, never from a mix
// of two states. Files written before the slots had one complete group,
// "checkpoint", without the marks.
const char* const kCheckpointSlots[2] = {"checkpoint", "checkpoint_1"};

// The slot a run resumes from: the complete one of the larger step; -1 none.
int newestCheckpoint(hid_t root) {
  int best = -1;
  std::int64_t best_step = -1;
  for (int k = 0; k < 2; ++k) {
    const std::string name = kCheckpointSlots[k];
    if (!h5::exists(root, name + "/position")) continue;
    h5::Handle g = h5::openGroup(root, name);
    if (h5::hasAttr(g.get(), "complete") && h5::attrInt(g.get(), "complete") != 1) continue;
    if (!h5::hasAttr(g.get(), "step")) continue;
    const std::int64_t step = h5::attrInt(g.get(), "step");
    if (step > best_step) {
      best = k;
      best_step = step;
    }
  }
  return best;
}

// Test hook: SLIDEWAVE_FAILPOINT=checkpoint:N ends the process (exit status
// 86) halfway through writing its N-th checkpoint, as a kill -9 would.
bool failHalfwayThroughCheckpoint(int written_before) {
  static const int at = [] {
    const char* v = std::getenv("SLIDEWAVE_FAILPOINT");
    const std::string s = v ? v : "";
    return s.rfind("checkpoint:", 0) == 0 ? std::atoi(s.c_str() + 11) : 0;
  }();
  return at > 0 && written_before + 1 == at;
}

template <class T>
std::vector<T> take(const std::vector<T>& v, std::size_t n) {
  return std::vector<T>(v.begin(), v.begin() + std::min(n, v.size()));
}

// What the file may grow by beyond the data itself when it writes: HDF5's
// object headers, chunk indices and free-space bookkeeping for one snapshot
// or checkpoint (a few KiB measured), with room to spare.
constexpr std::uint64_t kRoomMargin = 256 * 1024;
// Bytes per particle of a snapshot and of a checkpoint (their datasets).
constexpr std::uint64_t kSnapshotBytes = (2 * kDim + 3) * 8 + 4 + 1 + 8;
constexpr std::uint64_t kCheckpointBytes = (3 * kDim + 5) * 8 + 1 + 4 + 8 + 8;

// Throws h5::NoSpace, before anything is written, when `path` (now `size`
// bytes) may not grow by `bytes` plus the margin: the file system lacks the
// room, or the process may not write a file that large (RLIMIT_FSIZE). A
// full disk must be met here, not inside HDF5: a file whose write failed is
// left in a state this HDF5 (1.10) cannot close (H5Fclose fails, and any
// later call on the file, the library's own clean-up at exit included,
// crashes), so the run could neither go on nor end cleanly.
void checkRoom(const std::string& path, std::uint64_t size, std::uint64_t bytes) {
  // Test hook: SLIDEWAVE_FAILPOINT=no-room-check lets a full disk be met
  // inside HDF5, as when another process takes the room after the check.
  if (const char* v = std::getenv("SLIDEWAVE_FAILPOINT"); v && std::string(v) == "no-room-check")
    return;
  const std::uint64_t need = bytes + kRoomMargin;
  rlimit lim{};
  if (getrlimit(RLIMIT_FSIZE, &lim) == 0 && lim.rlim_cur != RLIM_INFINITY &&
      size + need > lim.rlim_cur)
    throw h5::NoSpace(path + ": no room for " + std::to_string(need) +
                          " more bytes: the process may not write a file over " +
                          std::to_string(lim.rlim_cur) + " bytes",
                      need);
  std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (dir.empty()) dir = ".";
  const std::uint64_t free = h5::freeBytes(dir.string());
  if (free < need)
    throw h5::NoSpace(path + ": no room for " + std::to_string(need) +
                          " more bytes: " + std::to_string(free) + " free on its file system",
                      need);
}

void writeParticles(hid_t g, const ParticleSet& ps) {
  const hsize_t n = ps.size();
  std::vector<double> pos(n * kDim), vel(n * kDim), acc(n * kDim);
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < kDim; ++d) {
      pos[i * kDim + d] = ps.r[d][i];
      vel[i * kDim + d] = ps.v[d][i];
      acc[i * kDim + d] = ps.a[d][i];
    }
  h5::write(g, "position", pos, {n, kDim});
  h5::write(g, "velocity", vel, {n, kDim});
  h5::write(g, "acceleration", acc, {n, kDim});
  h5::write(g, "density", ps.rho);
  h5::write(g, "density_rate", ps.drho);
  h5::write(g, "pressure", ps.p);
  h5::write(g, "mass", ps.m);
  h5::write(g, "viscosity", ps.mu);
  h5::write(g, "kind", ps.kind);
  h5::write(g, "material", ps.material);
  h5::write(g, "aux", ps.aux);
  h5::write(g, "id", ps.id);
}

ParticleSet readParticles(hid_t g) {
  ParticleSet ps;
  const auto pos = h5::read<double>(g, "position");
  const auto vel = h5::read<double>(g, "velocity");
  const auto acc = h5::read<double>(g, "acceleration");
  const std::size_t n = pos.size() / kDim;
  ps.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < kDim; ++d) {
      ps.r[d][i] = pos[i * kDim + d];
      ps.v[d][i] = vel[i * kDim + d];
      ps.a[d][i] = acc[i * kDim + d];
    }
  ps.rho = h5::read<double>(g, "density");
  ps.drho = h5::read<double>(g, "density_rate");
  ps.p = h5::read<double>(g, "pressure");
  ps.m = h5::read<double>(g, "mass");
  ps.mu = h5::read<double>(g, "viscosity");
  ps.kind = h5::read<std::uint8_t>(g, "kind");
  ps.material = h5::read<std::uint8_t>(g, "material");
  ps.aux = h5::read<std::int32_t>(g, "aux");
  ps.id = h5::read<std::uint64_t>(g, "id");
  return ps;
}

// One row per body, for the checkpoint: every field of BodyState.
constexpr std::size_t kBodyRow = 15;
void bodyToRow(const BodyState& b, std::vector<double>& out) {
  const double row[kBodyRow] = {b.x[0],
                                b.x[1],
                                b.v[0],
                                b.v[1],
                                b.a[0],
                                b.a[1],
                                b.angle,
                                b.omega,
                                b.alpha,
                                b.force[0],
                                b.force[1],
                                b.torque,
                                b.contact_impulse[0],
                                b.contact_impulse[1],
                                b.contact_work};  // 0 in checkpoints before 2026-12-25
  out.insert(out.end(), row, row + kBodyRow);
}
BodyState rowToBody(const double* r) {
  BodyState b;
  b.x << r[0], r[1];
  b.v << r[2], r[3];
  b.a << r[4], r[5];
  b.angle = r[6];
  b.omega = r[7];
  b.alpha = r[8];
  b.force << r[9], r[10];
  b.torque = r[11];
  b.contact_impulse << r[12], r[13];
  b.contact_work = r[14];
  return b;
}
// The series columns of a body, see docs/output-format.md.
constexpr std::size_t kBodySeries = 9;

}  // namespace

std::string snapshotGroupName(int index) {
  std::ostringstream os;
  os << "snapshots/" << std::setw(6) << std::setfill('0') << index;
  return os.str();
}

void ResultFile::setupColumns(const Simulation& sim) {
  const Case& c = sim.spec();
  dx_ = c.numerics.dx;
  support_ = 2.0 * sim.h();
  x0_ = c.domain.lo[0];
  const std::size_t cols =
      static_cast<std::size_t>(std::ceil((c.domain.hi[0] - c.domain.lo[0]) / dx_ - 1e-9));
  material_names_.clear();
  for (const Material& m : c.materials) material_names_.push_back(m.name);
  deposit_.assign(c.materials.size(), std::vector<double>(cols, std::nan("")));
  env_cols_ = sim.surfaceColumns();
  env_top_.assign(env_cols_.count, std::nan(""));
  env_time_.assign(env_cols_.count, std::nan(""));
  const int em = c.probes.surface_material;
  env_material_ = em >= 0 && static_cast<std::size_t>(em) < c.materials.size()
                      ? c.materials[static_cast<std::size_t>(em)].name
                      : "";
  env_since_ = 0.0;
}

template <class F>
void ResultFile::writing(std::uint64_t bytes, F&& write) {
  if (!file_) throw h5::Error(path_ + ": not written to since a write to it failed");
  hsize_t size = 0;
  H5Fget_filesize(file_.get(), &size);
  checkRoom(path_, size, bytes);
  try {
    write();
  } catch (const h5::Error& e) {
    // Met inside HDF5 after all (another process took the room since the
    // check): the file cannot be closed safely, so it is let go without a
    // close (HDF5's clean-up at exit is off, h5.cpp). Its last checkpoint
    // marked complete was flushed before the mark and stays usable.
    file_.release();
    throw h5::Error(std::string(e.what()) +
                    " (the result file is left as it was; its last complete checkpoint can be "
                    "resumed from)");
  }
}

ResultFile::ResultFile(const std::string& path, const Simulation& sim,
                       const std::map<std::string, std::string>& metadata)
    : path_(path), file_((checkRoom(path, 0, 0), h5::createFile(path))) {
  writing(0, [&] { create(sim, metadata); });
}

void ResultFile::create(const Simulation& sim, const std::map<std::string, std::string>& metadata) {
  gauges_ = sim.spec().probes.gauge_x.size();
  materials_ = sim.spec().materials.size();
  banks_ = sim.spec().probes.runup.size();
  crests_ = sim.spec().probes.crests.size();
  bodies_ = sim.spec().bodies.size();
  setupColumns(sim);
  const hid_t root = file_.get();
  h5::setAttr(root, "format", std::string("slidewave-result"));
  h5::setAttr(root, "format_version", kFormatVersion);
  h5::setAttr(root, "dimension", static_cast<std::int64_t>(kDim));
  h5::setAttr(root, "slidewave_build", std::string(buildId()));
  for (const auto& [k, v] : metadata) h5::setAttr(root, k, v);
  writeParameters(sim);
  h5::openOrCreateGroup(root, "snapshots");
  flushSeries();
  h5::sync(root);
  h5::syncDirectory(std::filesystem::path(path_).parent_path().string());  // the new file's name
}

ResultFile::ResultFile(const std::string& path, const Simulation& sim, Resume,
                       const std::map<std::string, std::string>& metadata)
    : path_(path), file_(h5::openFile(path, true)) {
  resume(sim);  // reads, and drops what came after the checkpoint
  std::uint64_t bytes = seriesBytes();
  for (const auto& [key, value] : metadata) bytes += key.size() + value.size();
  const std::string build = buildId();
  writing(bytes + 2 * build.size(), [&] {
    const hid_t root = file_.get();
    for (const auto& [key, value] : metadata) h5::setAttr(root, key, value);
    // Each build other than the one that started the run (slidewave_build;
    // none in a result from before 2026-12-23) that continues it, once, in
    // the order they came.
    const std::string started =
        h5::hasAttr(root, "slidewave_build") ? h5::attrString(root, "slidewave_build") : "";
    if (started != build) {
      std::string others = h5::hasAttr(root, "continued_by_builds")
                               ? h5::attrString(root, "continued_by_builds")
                               : "";
      if (("," + others + ",").find("," + build + ",") == std::string::npos)
        h5::setAttr(root, "continued_by_builds", others.empty() ? build : others + "," + build);
    }
    if (h5::exists(file_.get(), "summary")) h5::remove(file_.get(), "summary");
    if (h5::exists(file_.get(), "parameters")) {  // the longer duration of an extension
      h5::Handle g = h5::openGroup(file_.get(), "parameters");
      h5::setAttr(g.get(), "t_end", sim.spec().numerics.t_end);
    }
    flushSeries();
    writeXdmf();
  });
}

void ResultFile::resume(const Simulation& sim) {
  gauges_ = sim.spec().probes.gauge_x.size();
  materials_ = sim.spec().materials.size();
  banks_ = sim.spec().probes.runup.size();
  crests_ = sim.spec().probes.crests.size();
  bodies_ = sim.spec().bodies.size();
  setupColumns(sim);
  const hid_t root = file_.get();
  ck_slot_ = newestCheckpoint(root);
  if (ck_slot_ < 0) throw h5::Error(path_ + ": no complete checkpoint to resume from");
  h5::Handle ckg = h5::openGroup(root, kCheckpointSlots[ck_slot_]);
  const int next_snapshot = static_cast<int>(h5::attrInt(ckg.get(), "next_snapshot"));
  const double t_ck = h5::attrDouble(ckg.get(), "time");
  // The envelope as of the checkpoint; a checkpoint from before 2026-12-24
  // (sixth session) has none, and the envelope then starts at it ("since").
  if (h5::exists(ckg.get(), "envelope_elevation") &&
      h5::shape(ckg.get(), "envelope_elevation") ==
          std::vector<hsize_t>{static_cast<hsize_t>(env_top_.size())}) {
    env_top_ = h5::read<double>(ckg.get(), "envelope_elevation");
    env_time_ = h5::read<double>(ckg.get(), "envelope_time");
    env_since_ = h5::attrDouble(ckg.get(), "envelope_since");
  } else {
    env_since_ = t_ck;
  }
  h5::Handle s = h5::openGroup(root, "series");
  t_ = h5::read<double>(s.get(), "time");
  dt_ = h5::read<double>(s.get(), "dt");
  front_ = h5::read<double>(s.get(), "front");
  gauge_ = h5::read<double>(s.get(), "gauges");
  ke_ = h5::read<double>(s.get(), "kinetic_energy");
  pe_ = h5::read<double>(s.get(), "potential_energy");
  // A per-material series a file written before it lacks: NaN up to the
  // checkpoint, the resumed run's values after it.
  auto perMaterialOrNaN = [&](const char* name) {
    return h5::exists(s.get(), name)
               ? h5::read<double>(s.get(), name)
               : std::vector<double>(t_.size() * materials_,
                                     std::numeric_limits<double>::quiet_NaN());
  };
  ie_ = perMaterialOrNaN("internal_energy");  // since 2026-12-25, eleventh session
  // Since its thirteenth session; the checkpoint has none of these either,
  // and the resumed run counts them from 0.
  reset_ = perMaterialOrNaN("reset_energy");
  removed_e_ = perMaterialOrNaN("removed_energy");
  removed_pe_ = perMaterialOrNaN("removed_potential_energy");
  wall_work_ = perMaterialOrNaN("wall_work");  // since its fourteenth session, as those
  runup_ = h5::read<double>(s.get(), "runup");
  over_ = h5::read<double>(s.get(), "overtopping");
  step_ = h5::read<std::int64_t>(s.get(), "step");
  removed_ = h5::read<std::int64_t>(s.get(), "removed");
  // Samples after the checkpoint are repeated by the resumed run.
  std::size_t keep = 0;
  while (keep < t_.size() && t_[keep] <= t_ck) ++keep;
  t_.resize(keep);
  dt_.resize(keep);
  front_.resize(keep);
  step_.resize(keep);
  removed_.resize(keep);
  gauge_.resize(keep * gauges_);
  ke_.resize(keep * materials_);
  pe_.resize(keep * materials_);
  ie_.resize(keep * materials_);
  reset_.resize(keep * materials_);
  wall_work_.resize(keep * materials_);
  removed_e_.resize(keep * materials_);
  removed_pe_.resize(keep * materials_);
  runup_.resize(keep * banks_);
  over_.resize(keep * crests_);
  if (bodies_ > 0) {
    body_ = h5::read<double>(s.get(), "bodies");
    body_ke_ = h5::read<double>(s.get(), "body_kinetic_energy");
    // Absent from files before 2026-12-25 (twelfth session): NaN up to the
    // checkpoint (whose contact work is 0: it counts on from there).
    body_work_ =
        h5::exists(s.get(), "body_contact_work")
            ? h5::read<double>(s.get(), "body_contact_work")
            : std::vector<double>(t_.size() * bodies_, std::numeric_limits<double>::quiet_NaN());
    body_.resize(keep * bodies_ * kBodySeries);
    body_ke_.resize(keep * bodies_);
    body_work_.resize(keep * bodies_);
  }
  for (int i = 0;; ++i) {
    const std::string name = snapshotGroupName(i);
    if (!h5::exists(root, name)) break;
    if (i >= next_snapshot) {
      h5::remove(root, name);
      continue;
    }
    h5::Handle g = h5::openGroup(root, name);
    snaps_.push_back({i, h5::attrDouble(g.get(), "time"),
                      static_cast<std::size_t>(h5::attrInt(g.get(), "count"))});
  }
}

bool ResultFile::hasCheckpoint(const std::string& path) {
  // Not even an open attempt on a missing file: a failed H5Fopen leaves
  // error-stack entries behind that HDF5 cannot free at exit when the caller
  // was another thread ("HDF5: infinite loop closing library", measured in
  // the server).
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return false;
  try {
    h5::Handle f = h5::openFile(path, false);
    return newestCheckpoint(f.get()) >= 0;
  } catch (const h5::Error&) {
    return false;
  }
}

std::string ResultFile::readRootAttribute(const std::string& path, const std::string& name) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return "";  // see hasCheckpoint
  try {
    h5::Handle f = h5::openFile(path, false);
    return h5::hasAttr(f.get(), name) ? h5::attrString(f.get(), name) : "";
  } catch (const h5::Error&) {
    return "";
  }
}

Checkpoint ResultFile::readCheckpoint(const std::string& path) {
  h5::Handle f = h5::openFile(path, false);
  const int slot = newestCheckpoint(f.get());
  if (slot < 0) throw h5::Error(path + ": no complete checkpoint");
  h5::Handle g = h5::openGroup(f.get(), kCheckpointSlots[slot]);
  Checkpoint ck;
  ck.time = h5::attrDouble(g.get(), "time");
  ck.dt = h5::attrDouble(g.get(), "dt");
  ck.step = h5::attrInt(g.get(), "step");
  ck.removed = h5::attrInt(g.get(), "removed");
  ck.reflected = h5::attrInt(g.get(), "reflected");
  // Absent from checkpoints written before 2026-12-21 (no guard then).
  ck.ground_returns =
      h5::hasAttr(g.get(), "ground_returns") ? h5::attrInt(g.get(), "ground_returns") : 0;
  if (h5::exists(g.get(), "ground_returned_ids"))  // since 2026-12-24
    ck.ground_returned_ids = h5::read<std::int64_t>(g.get(), "ground_returned_ids");
  ck.next_snapshot = static_cast<int>(h5::attrInt(g.get(), "next_snapshot"));
  ck.next_snapshot_time = h5::attrDouble(g.get(), "next_snapshot_time");
  ck.next_probe_time = h5::attrDouble(g.get(), "next_probe_time");
  if (h5::hasAttr(g.get(), "probe_interval"))  // files before 2026-12-22: the case's
    ck.probe_interval = h5::attrDouble(g.get(), "probe_interval");
  ck.next_checkpoint_time = h5::attrDouble(g.get(), "next_checkpoint_time");
  ck.dt_min = h5::attrDouble(g.get(), "dt_min");
  ck.dt_max = h5::attrDouble(g.get(), "dt_max");
  if (h5::hasAttr(g.get(), "removed_beyond"))
    ck.removed_beyond = h5::attrDoubles(g.get(), "removed_beyond");
  if (h5::hasAttr(g.get(), "reset_energy"))  // since 2026-12-25, thirteenth session
    ck.reset_energy = h5::attrDoubles(g.get(), "reset_energy");
  if (h5::hasAttr(g.get(), "wall_work"))  // since its fourteenth session
    ck.wall_work = h5::attrDoubles(g.get(), "wall_work");
  if (h5::hasAttr(g.get(), "removed_energy"))  // the same
    ck.removed_energy = h5::attrDoubles(g.get(), "removed_energy");
  if (h5::hasAttr(g.get(), "removed_potential_energy"))
    ck.removed_potential_energy = h5::attrDoubles(g.get(), "removed_potential_energy");
  if (h5::hasAttr(g.get(), "viscous_limited_steps"))
    ck.viscous_limited_steps = h5::attrInt(g.get(), "viscous_limited_steps");
  if (h5::hasAttr(g.get(), "implicit_step"))  // files before 2026-12-17: an explicit step
    ck.implicit_step = h5::attrInt(g.get(), "implicit_step") != 0;
  ck.last_sample_step = h5::attrInt(g.get(), "last_sample_step");
  ck.last_snapshot_step = h5::attrInt(g.get(), "last_snapshot_step");
  if (h5::hasAttr(g.get(), "stopped")) ck.stopped = h5::attrString(g.get(), "stopped");
  if (h5::hasAttr(g.get(), "stop_limits")) ck.stop_limits = h5::attrString(g.get(), "stop_limits");
  if (h5::exists(g.get(), "bodies")) {
    const auto rows = h5::read<double>(g.get(), "bodies");
    for (std::size_t k = 0; k + kBodyRow <= rows.size(); k += kBodyRow)
      ck.bodies.push_back(rowToBody(rows.data() + k));
  }
  ck.particles = readParticles(g.get());
  return ck;
}

std::string ResultFile::xdmfPath() const {
  const auto dot = path_.find_last_of('.');
  const auto slash = path_.find_last_of('/');
  const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash);
  return (has_ext ? path_.substr(0, dot) : path_) + ".xdmf";
}

void ResultFile::writeParameters(const Simulation& sim) {
  h5::Handle g = h5::openOrCreateGroup(file_.get(), "parameters");
  const Case& c = sim.spec();
  h5::setAttr(g.get(), "case_name", c.name);
  h5::setAttr(g.get(), "dx", c.numerics.dx);
  h5::setAttr(g.get(), "h", sim.h());
  h5::setAttr(g.get(), "sound_speed", sim.soundSpeed());
  h5::setAttr(g.get(), "kernel", std::string(kernelName(c.numerics.kernel)));
  h5::setAttr(g.get(), "alpha", c.numerics.alpha);
  h5::setAttr(g.get(), "t_end", c.numerics.t_end);
  h5::setAttr(g.get(), "domain_lo",
              std::vector<double>(c.domain.lo.data(), c.domain.lo.data() + kDim));
  h5::setAttr(g.get(), "domain_hi",
              std::vector<double>(c.domain.hi.data(), c.domain.hi.data() + kDim));
  h5::setAttr(g.get(), "gauge_x", c.probes.gauge_x);
  std::string banks;
  std::vector<double> swl, crest_x;
  for (const RunupBank& b : c.probes.runup) {
    banks += (banks.empty() ? "" : ",") + b.name;
    swl.push_back(b.still_water_level);
  }
  std::string crest_names, gauge_names;
  for (const Crest& cr : c.probes.crests) {
    crest_x.push_back(cr.x);
    crest_names += (crest_names.empty() ? "" : ",") + cr.name;
  }
  for (const std::string& n : c.probes.gauge_names)
    gauge_names += (gauge_names.empty() ? "" : ",") + n;
  h5::setAttr(g.get(), "runup_banks", banks);
  h5::setAttr(g.get(), "gauge_names", gauge_names);
  h5::setAttr(g.get(), "crest_names", crest_names);
  h5::setAttr(g.get(), "still_water_level", swl);
  h5::setAttr(g.get(), "crest_x", crest_x);
  // 1 where the front probe follows a slide running towards -x (its series is
  // then the slide's smallest x, and its farthest is the series' minimum).
  h5::setAttr(g.get(), "front_towards_negative",
              static_cast<std::int64_t>(c.probes.front_negative ? 1 : 0));
  std::string names;
  for (const Material& m : c.materials) names += (names.empty() ? "" : ",") + m.name;
  h5::setAttr(g.get(), "materials", names);
  h5::setAttr(g.get(), "initial_fluid_particles",
              static_cast<std::int64_t>(sim.initialFluidCount()));
  std::string body_names;
  std::vector<double> body_mass, body_inertia;
  for (const BodyInfo& b : sim.bodies().info()) {
    body_names += (body_names.empty() ? "" : ",") + b.name;
    body_mass.push_back(b.mass);
    body_inertia.push_back(b.inertia);
  }
  h5::setAttr(g.get(), "bodies", body_names);
  h5::setAttr(g.get(), "body_mass", body_mass);
  h5::setAttr(g.get(), "body_inertia", body_inertia);
}

void ResultFile::onSample(const ProbeSample& s) {
  t_.push_back(s.time);
  dt_.push_back(s.dt);
  step_.push_back(s.step);
  removed_.push_back(s.removed);
  front_.push_back(s.front);
  gauge_.insert(gauge_.end(), s.gauges.begin(), s.gauges.end());
  ke_.insert(ke_.end(), s.kinetic_energy.begin(), s.kinetic_energy.end());
  pe_.insert(pe_.end(), s.potential_energy.begin(), s.potential_energy.end());
  ie_.insert(ie_.end(), s.internal_energy.begin(), s.internal_energy.end());
  reset_.insert(reset_.end(), s.reset_energy.begin(), s.reset_energy.end());
  wall_work_.insert(wall_work_.end(), s.wall_work.begin(), s.wall_work.end());
  removed_e_.insert(removed_e_.end(), s.removed_energy.begin(), s.removed_energy.end());
  removed_pe_.insert(removed_pe_.end(), s.removed_potential_energy.begin(),
                     s.removed_potential_energy.end());
  runup_.insert(runup_.end(), s.runup.begin(), s.runup.end());
  over_.insert(over_.end(), s.overtopping.begin(), s.overtopping.end());
  for (const BodyState& b : s.bodies) {
    const double row[kBodySeries] = {b.x[0],  b.x[1],     b.angle,    b.v[0],  b.v[1],
                                     b.omega, b.force[0], b.force[1], b.torque};
    body_.insert(body_.end(), row, row + kBodySeries);
  }
  body_ke_.insert(body_ke_.end(), s.body_kinetic_energy.begin(), s.body_kinetic_energy.end());
  for (const BodyState& b : s.bodies) body_work_.push_back(b.contact_work);
  for (std::size_t j = 0; j < s.surface.column.size(); ++j) {
    const auto k = static_cast<std::size_t>(s.surface.column[j]);
    if (k >= env_top_.size()) continue;
    const double v = s.surface.top[j], top = env_top_[k];
    if (v > top || std::isnan(top)) {  // higher, or the first time the column is wet
      env_top_[k] = v;
      env_time_[k] = s.time;
    }
  }
}

std::uint64_t ResultFile::seriesBytes() const {
  const std::uint64_t columns =
      6 + gauges_ + 6 * materials_ + banks_ + crests_ + bodies_ * (kBodySeries + 2);
  return 8 * columns * (t_.size() - std::min<std::size_t>(series_rows_, t_.size())) +
         3 * 8 * env_top_.size();  // the envelope, rewritten whole
}

void ResultFile::flushSeries() {
  h5::Handle g = h5::openOrCreateGroup(file_.get(), "series");
  const hsize_t n = t_.size();
  const hsize_t from = series_rows_;  // 0 after a resume: the file may hold more rows
  h5::write(g.get(), "time", t_, {n}, from);
  h5::write(g.get(), "dt", dt_, {n}, from);
  h5::write(g.get(), "step", step_, {n}, from);
  h5::write(g.get(), "removed", removed_, {n}, from);
  h5::write(g.get(), "front", front_, {n}, from);
  h5::write(g.get(), "gauges", gauge_, {n, static_cast<hsize_t>(gauges_)}, from);
  h5::write(g.get(), "kinetic_energy", ke_, {n, static_cast<hsize_t>(materials_)}, from);
  h5::write(g.get(), "potential_energy", pe_, {n, static_cast<hsize_t>(materials_)}, from);
  h5::write(g.get(), "internal_energy", ie_, {n, static_cast<hsize_t>(materials_)}, from);
  h5::write(g.get(), "reset_energy", reset_, {n, static_cast<hsize_t>(materials_)}, from);
  h5::write(g.get(), "wall_work", wall_work_, {n, static_cast<hsize_t>(materials_)}, from);
  h5::write(g.get(), "removed_energy", removed_e_, {n, static_cast<hsize_t>(materials_)}, from);
  h5::write(g.get(), "removed_potential_energy", removed_pe_, {n, static_cast<hsize_t>(materials_)},
            from);
  h5::write(g.get(), "runup", runup_, {n, static_cast<hsize_t>(banks_)}, from);
  h5::write(g.get(), "overtopping", over_, {n, static_cast<hsize_t>(crests_)}, from);
  if (bodies_ > 0) {
    h5::write(g.get(), "bodies", body_, {n, static_cast<hsize_t>(bodies_), kBodySeries}, from);
    h5::write(g.get(), "body_kinetic_energy", body_ke_, {n, static_cast<hsize_t>(bodies_)}, from);
    h5::write(g.get(), "body_contact_work", body_work_, {n, static_cast<hsize_t>(bodies_)}, from);
  }
  series_rows_ = n;
  if (env_cols_.count > 0) {
    const Envelope env = envelope();
    h5::Handle e = h5::openOrCreateGroup(file_.get(), "envelope");
    h5::write(e.get(), "x", env.x);
    h5::write(e.get(), "elevation", env.elevation);
    h5::write(e.get(), "time", env.time);
    h5::setAttr(e.get(), "dx", env.dx);
    h5::setAttr(e.get(), "material", env.material);
    h5::setAttr(e.get(), "since", env.since);
  }
}

ResultFile::Envelope ResultFile::envelope() const {
  Envelope env;
  if (env_cols_.count == 0) return env;
  env.x.resize(env_cols_.count);
  for (std::size_t k = 0; k < env.x.size(); ++k) env.x[k] = env_cols_.centre(k);
  env.elevation = env_top_;
  env.time = env_time_;
  env.dx = env_cols_.dx;
  env.since = env_since_;
  env.material = env_material_;
  return env;
}

ResultFile::Envelope ResultFile::readEnvelope(const std::string& path) {
  Envelope env;
  h5::Handle f = h5::openFile(path, false);
  if (!h5::exists(f.get(), "envelope")) return env;
  h5::Handle e = h5::openGroup(f.get(), "envelope");
  env.x = h5::read<double>(e.get(), "x");
  env.elevation = h5::read<double>(e.get(), "elevation");
  env.time = h5::read<double>(e.get(), "time");
  env.dx = h5::attrDouble(e.get(), "dx");
  env.since = h5::attrDouble(e.get(), "since");
  env.material = h5::attrString(e.get(), "material");
  if (env.elevation.size() != env.x.size() || env.time.size() != env.x.size())
    throw h5::Error(path + ": /envelope's x, elevation and time differ in length");
  return env;
}

void ResultFile::onSnapshot(const Snapshot& s) {
  writing(s.count * kSnapshotBytes, [&] { writeSnapshot(s); });
}

namespace {
// A deposit's top counts a particle with at least this many fluid particles of
// its own material within 2h. Slide particles thrown clear of an impact hover
// in the water alone or in twos (Pontesei, 60 s: 68 of 1,487 with under 3),
// and without the rule they made the top of the deposit: adjacent columns
// differed by 15 m in the median, up to 48 m, and the slide's "deposit"
// reached from x = 28 m, where single particles lie stranded on the upper
// bank. With it: 1.3 m (less than dx), from x = 144 m. A tongue one particle
// thick still counts (2-4 neighbours in a line within 2h = 3 dx).
constexpr int kDepositNeighbours = 3;

// Per particle of the snapshot, the fluid particles of its material within
// `support` (itself left out); 0 for the others. Cells of the support's size.
std::vector<int> sameMaterialNeighbours(const Snapshot& s, double support) {
  const std::size_t n = s.count;
  std::vector<int> near(n, 0);
  std::vector<std::size_t> fluid;
  for (std::size_t i = 0; i < n; ++i)
    if (s.kind[i] == static_cast<std::uint8_t>(Kind::kFluid)) fluid.push_back(i);
  if (fluid.empty() || !(support > 0.0)) return near;
  double lo[kDim];
  for (int d = 0; d < kDim; ++d) {
    lo[d] = s.position[fluid[0] * kDim + d];
    for (std::size_t i : fluid) lo[d] = std::min(lo[d], s.position[i * kDim + d]);
  }
  auto cellOf = [&](std::size_t i, int d) {
    return static_cast<long>(std::floor((s.position[i * kDim + d] - lo[d]) / support));
  };
  std::vector<std::pair<std::pair<long, long>, std::size_t>> keyed;
  keyed.reserve(fluid.size());
  for (std::size_t i : fluid) keyed.push_back({{cellOf(i, 0), cellOf(i, kVertical)}, i});
  std::sort(keyed.begin(), keyed.end());
  const double s2 = support * support;
  for (const auto& [cell, i] : keyed) {
    for (long a = cell.first - 1; a <= cell.first + 1; ++a) {
      for (long b = cell.second - 1; b <= cell.second + 1; ++b) {
        auto it = std::lower_bound(keyed.begin(), keyed.end(),
                                   std::make_pair(std::make_pair(a, b), std::size_t{0}));
        for (; it != keyed.end() && it->first == std::make_pair(a, b); ++it) {
          const std::size_t j = it->second;
          if (j == i || s.material[j] != s.material[i]) continue;
          const double dx = s.position[i * kDim] - s.position[j * kDim];
          const double dz = s.position[i * kDim + kVertical] - s.position[j * kDim + kVertical];
          if (dx * dx + dz * dz < s2) ++near[i];
        }
      }
    }
  }
  return near;
}
}  // namespace

void ResultFile::writeSnapshot(const Snapshot& s) {
  if (dx_ > 0.0) {
    for (auto& col : deposit_) std::fill(col.begin(), col.end(), std::nan(""));
    const std::vector<int> near = sameMaterialNeighbours(s, support_);
    for (std::size_t i = 0; i < s.count; ++i) {
      if (s.kind[i] != static_cast<std::uint8_t>(Kind::kFluid)) continue;
      if (near[i] < kDepositNeighbours) continue;
      auto& col = deposit_[s.material[i]];
      const long k = std::lround(std::floor((s.position[i * kDim] - x0_) / dx_));
      if (k < 0 || k >= static_cast<long>(col.size())) continue;
      const double top = s.position[i * kDim + kVertical] + 0.5 * dx_;
      if (!(col[k] >= top)) col[k] = top;  // NaN compares false
    }
  }
  h5::Handle g = h5::openOrCreateGroup(file_.get(), snapshotGroupName(s.index));
  const hsize_t n = s.count;
  h5::setAttr(g.get(), "time", s.time);
  h5::setAttr(g.get(), "step", static_cast<std::int64_t>(s.step));
  h5::setAttr(g.get(), "count", static_cast<std::int64_t>(s.count));
  h5::write(g.get(), "position", s.position, {n, kDim});
  h5::write(g.get(), "velocity", s.velocity, {n, kDim});
  h5::write(g.get(), "density", s.density);
  h5::write(g.get(), "pressure", s.pressure);
  h5::write(g.get(), "mass", s.mass);
  h5::write(g.get(), "material", s.material);
  h5::write(g.get(), "kind", s.kind);
  h5::write(g.get(), "id", s.id);
  snaps_.push_back({s.index, s.time, s.count});
  h5::flush(file_.get());
  writeXdmf();
}

void ResultFile::onCheckpoint(const Checkpoint& ck) {
  writing(ck.particles.size() * kCheckpointBytes + seriesBytes(), [&] { writeCheckpoint(ck); });
}

void ResultFile::writeCheckpoint(const Checkpoint& ck) {
  // The series first: once the checkpoint is complete, everything before it
  // is on disk (a resumed run repeats only what came after).
  flushSeries();
  const int slot = ck_slot_ < 0 ? 0 : 1 - ck_slot_;  // the other one
  h5::Handle g = h5::openOrCreateGroup(file_.get(), kCheckpointSlots[slot]);
  h5::setAttr(g.get(), "complete", std::int64_t{0});
  h5::sync(file_.get());  // the slot is marked incomplete before it is overwritten
  writeParticles(g.get(), ck.particles);
  if (failHalfwayThroughCheckpoint(checkpoints_written_)) {
    h5::flush(file_.get());
    std::_Exit(86);
  }
  if (!ck.bodies.empty()) {
    std::vector<double> rows;
    for (const BodyState& b : ck.bodies) bodyToRow(b, rows);
    h5::write(g.get(), "bodies", rows, {ck.bodies.size(), kBodyRow});
  }
  h5::setAttr(g.get(), "time", ck.time);
  h5::setAttr(g.get(), "dt", ck.dt);
  h5::setAttr(g.get(), "step", static_cast<std::int64_t>(ck.step));
  h5::setAttr(g.get(), "removed", static_cast<std::int64_t>(ck.removed));
  h5::setAttr(g.get(), "reflected", static_cast<std::int64_t>(ck.reflected));
  h5::setAttr(g.get(), "ground_returns", static_cast<std::int64_t>(ck.ground_returns));
  if (!ck.ground_returned_ids.empty())
    h5::write(g.get(), "ground_returned_ids", ck.ground_returned_ids);
  else if (h5::exists(g.get(), "ground_returned_ids"))  // this slot's older checkpoint's
    h5::remove(g.get(), "ground_returned_ids");
  h5::setAttr(g.get(), "next_snapshot", static_cast<std::int64_t>(ck.next_snapshot));
  h5::setAttr(g.get(), "next_snapshot_time", ck.next_snapshot_time);
  h5::setAttr(g.get(), "next_probe_time", ck.next_probe_time);
  h5::setAttr(g.get(), "probe_interval", ck.probe_interval);
  h5::setAttr(g.get(), "next_checkpoint_time", ck.next_checkpoint_time);
  h5::setAttr(g.get(), "dt_min", ck.dt_min);
  h5::setAttr(g.get(), "dt_max", ck.dt_max);
  h5::setAttr(g.get(), "viscous_limited_steps", ck.viscous_limited_steps);
  h5::setAttr(g.get(), "implicit_step", static_cast<std::int64_t>(ck.implicit_step));
  h5::setAttr(g.get(), "removed_beyond", ck.removed_beyond);
  h5::setAttr(g.get(), "reset_energy", ck.reset_energy);
  h5::setAttr(g.get(), "wall_work", ck.wall_work);
  h5::setAttr(g.get(), "removed_energy", ck.removed_energy);
  h5::setAttr(g.get(), "removed_potential_energy", ck.removed_potential_energy);
  h5::setAttr(g.get(), "last_sample_step", ck.last_sample_step);
  h5::setAttr(g.get(), "last_snapshot_step", ck.last_snapshot_step);
  h5::setAttr(g.get(), "stopped", ck.stopped);  // also "": the slot may hold an older one's
  h5::setAttr(g.get(), "stop_limits", ck.stop_limits);
  if (!env_top_.empty()) {  // the envelope of the samples up to this checkpoint
    h5::write(g.get(), "envelope_elevation", env_top_);
    h5::write(g.get(), "envelope_time", env_time_);
    h5::setAttr(g.get(), "envelope_since", env_since_);
  }
  h5::sync(file_.get());  // the data on the disk before the mark: a power cut leaves
  h5::setAttr(g.get(), "complete", std::int64_t{1});  // either slot whole
  h5::sync(file_.get());
  ck_slot_ = slot;
  ++checkpoints_written_;
}

void ResultFile::finish(const RunSummary& sum) {
  std::uint64_t deposit = 0;
  for (const auto& col : deposit_) deposit += 8 * col.size();
  writing(seriesBytes() + 2 * deposit, [&] { writeEnd(sum); });
}

void ResultFile::writeEnd(const RunSummary& sum) {
  flushSeries();
  if (dx_ > 0.0 && !deposit_.empty()) {
    h5::Handle d = h5::openOrCreateGroup(file_.get(), "deposit");
    std::vector<double> x(deposit_.front().size());
    for (std::size_t k = 0; k < x.size(); ++k) x[k] = x0_ + (k + 0.5) * dx_;
    h5::write(d.get(), "x", x);
    for (std::size_t m = 0; m < deposit_.size(); ++m)
      h5::write(d.get(), material_names_[m], deposit_[m]);
  }
  h5::Handle g = h5::openOrCreateGroup(file_.get(), "summary");
  h5::setAttr(g.get(), "status", std::string(runStatusName(sum.status)));
  h5::setAttr(g.get(), "message", sum.message);
  h5::setAttr(g.get(), "steps", static_cast<std::int64_t>(sum.steps));
  h5::setAttr(g.get(), "time", sum.time);
  h5::setAttr(g.get(), "wall_seconds", sum.wall_seconds);
  h5::setAttr(g.get(), "dt_min", sum.dt_min);
  h5::setAttr(g.get(), "dt_max", sum.dt_max);
  h5::setAttr(g.get(), "viscous_limited_steps",
              static_cast<std::int64_t>(sum.viscous_limited_steps));
  h5::setAttr(g.get(), "viscous_iterations", static_cast<std::int64_t>(sum.viscous_iterations));
  h5::setAttr(g.get(), "implicit_steps", static_cast<std::int64_t>(sum.implicit_steps));
  h5::setAttr(g.get(), "fluid_particles", static_cast<std::int64_t>(sum.fluid_particles));
  h5::setAttr(g.get(), "wall_particles", static_cast<std::int64_t>(sum.wall_particles));
  h5::setAttr(g.get(), "removed", static_cast<std::int64_t>(sum.removed));
  h5::setAttr(g.get(), "reflected", static_cast<std::int64_t>(sum.reflected));
  h5::setAttr(g.get(), "ground_returns", static_cast<std::int64_t>(sum.ground_returns));
  h5::setAttr(g.get(), "ground_returned_particles",
              static_cast<std::int64_t>(sum.ground_returned_particles));
  h5::setAttr(g.get(), "stopped", sum.stopped);
  h5::sync(file_.get());  // on the disk before the job is recorded SUCCEEDED
}

void ResultFile::writeXdmf() const {
  const std::string h5name = baseName(path_);
  const std::string tmp = xdmfPath() + ".tmp";
  {
    std::ofstream x(tmp);
    x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
      << "  <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    x << std::setprecision(17);
    for (const SnapInfo& s : snaps_) {
      const std::string grp = h5name + ":/" + snapshotGroupName(s.index);
      auto item = [&](const char* name, const char* type, int prec, int comps) {
        x << "      <DataItem Dimensions=\"" << s.count;
        if (comps > 1) x << " " << comps;
        x << "\" NumberType=\"" << type << "\" Precision=\"" << prec << "\" Format=\"HDF\">" << grp
          << "/" << name << "</DataItem>\n";
      };
      x << "   <Grid Name=\"step" << s.index << "\" GridType=\"Uniform\">\n"
        << "    <Time Value=\"" << s.time << "\"/>\n"
        << "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << s.count
        << "\" NodesPerElement=\"1\"/>\n"
        << "    <Geometry GeometryType=\"XY\">\n";
      item("position", "Float", 8, kDim);
      x << "    </Geometry>\n";
      auto attr = [&](const char* name, const char* type, int prec, int comps) {
        x << "    <Attribute Name=\"" << name << "\" AttributeType=\""
          << (comps > 1 ? "Vector" : "Scalar") << "\" Center=\"Node\">\n";
        item(name, type, prec, comps);
        x << "    </Attribute>\n";
      };
      attr("velocity", "Float", 8, kDim);
      attr("density", "Float", 8, 1);
      attr("pressure", "Float", 8, 1);
      attr("mass", "Float", 8, 1);
      attr("material", "Int", 4, 1);
      attr("kind", "Int", 4, 1);
      attr("id", "Int", 8, 1);
      x << "   </Grid>\n";
    }
    x << "  </Grid>\n </Domain>\n</Xdmf>\n";
    x.close();
    // A full disk leaves the previous, complete XDMF file in place.
    if (!x) h5::throwSystemError("writing " + tmp, errno);
  }
  std::rename(tmp.c_str(), xdmfPath().c_str());
}

}  // namespace slidewave
