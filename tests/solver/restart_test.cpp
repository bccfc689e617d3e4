#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <numeric>
#include <optional>

#include "io/h5.hpp"
#include "io/result_file.hpp"
#include "solver/test_cases.hpp"

namespace slidewave {
namespace {

// Real particles ordered by id, so that two runs can be compared.
std::vector<std::size_t> byId(const ParticleSet& ps) {
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (!isGhostKind(ps.kind[i])) idx.push_back(i);
  std::sort(idx.begin(), idx.end(), [&](auto a, auto b) { return ps.id[a] < ps.id[b]; });
  return idx;
}

// A spinning box of 1500 kg/m3 thrown into the dam-break column.
RigidBody thrownBox() {
  RigidBody b;
  b.model = BodyModel::kParticles;
  b.density = 1500.0;
  BodyShape box;
  box.kind = ShapeKind::kRectangle;
  box.center = Vec(0.125, 0.22);  // just off the column's top right corner
  box.width = 0.04;
  box.height = 0.03;
  b.shapes = {box};
  b.velocity = Vec(-0.5, -0.5);
  b.spin = 3.0;
  return b;
}

// `touches`: a body of the case meets a wall, so that its contact work (kept
// in the checkpoint) is not zero.
void expectBitForBitRestart(const Case& c, const std::string& tag, std::int64_t n = 600,
                            bool touches = false) {
  Observer none;

  Simulation whole(c);
  ASSERT_EQ(whole.run(none, n).status, RunStatus::kPaused);

  // Half, checkpoint through the HDF5 file, a fresh process-like restart, half.
  const std::string path = testing::tempPath("restart.h5");
  {
    Simulation first(c);
    ResultFile file(path, first, std::map<std::string, std::string>{});
    ObserverList obs;
    obs.add(&file);
    const RunSummary s = first.run(obs, n / 2);
    ASSERT_EQ(s.status, RunStatus::kPaused);
    file.finish(s);
  }
  Simulation second(c);
  second.restore(ResultFile::readCheckpoint(path));
  EXPECT_EQ(second.steps(), n / 2);
  {
    ResultFile file(path, second, ResultFile::Resume{});
    ObserverList obs;
    obs.add(&file);
    const RunSummary s = second.run(obs, n / 2);
    ASSERT_EQ(s.status, RunStatus::kPaused);
    // Steps count from the start; the speed of a resumed run is its own steps'.
    EXPECT_EQ(s.steps, n);
    EXPECT_EQ(s.steps_run, n / 2);
  }
  ASSERT_EQ(second.steps(), whole.steps());
  EXPECT_EQ(second.time(), whole.time());
  EXPECT_EQ(second.dt(), whole.dt());

  const ParticleSet& a = whole.particles();
  const ParticleSet& b = second.particles();
  const auto ia = byId(a), ib = byId(b);
  ASSERT_EQ(ia.size(), ib.size()) << tag;
  std::size_t moved = 0;
  for (std::size_t k = 0; k < ia.size(); ++k) {
    const std::size_t i = ia[k], j = ib[k];
    ASSERT_EQ(a.id[i], b.id[j]);
    for (int d = 0; d < kDim; ++d) {
      ASSERT_EQ(a.r[d][i], b.r[d][j]) << "id " << a.id[i];
      ASSERT_EQ(a.v[d][i], b.v[d][j]) << "id " << a.id[i];
    }
    ASSERT_EQ(a.rho[i], b.rho[j]) << "id " << a.id[i];
    moved += a.v[0][i] != 0.0;
  }
  EXPECT_GT(moved, ia.size() / 2) << "the test must compare a moving state";
  ASSERT_EQ(whole.bodies().size(), second.bodies().size());
  for (std::size_t k = 0; k < whole.bodies().size(); ++k) {
    const BodyState &p = whole.bodies().states()[k], &q = second.bodies().states()[k];
    EXPECT_EQ(p.x, q.x) << tag;
    EXPECT_EQ(p.v, q.v) << tag;
    EXPECT_EQ(p.angle, q.angle) << tag;
    EXPECT_EQ(p.omega, q.omega) << tag;
    EXPECT_EQ(p.contact_work, q.contact_work) << tag;
    if (touches) {
      EXPECT_LT(p.contact_work, 0.0) << tag << ": the body must hit a wall";
    }
    EXPECT_NE(p.v, Vec::Zero()) << tag;
    EXPECT_GT(p.force.norm(), 0.0) << tag << ": the body must be in the water";
  }
  if (!c.bodies.empty()) {  // its contact work's series, across the restart
    h5::Handle f = h5::openFile(path, false);
    h5::Handle s = h5::openGroup(f.get(), "series");
    const auto work = h5::read<double>(s.get(), "body_contact_work");
    EXPECT_EQ(h5::shape(s.get(), "body_contact_work"),
              (std::vector<hsize_t>{h5::shape(s.get(), "time")[0], c.bodies.size()}));
    EXPECT_TRUE(std::all_of(work.begin(), work.end(), [](double w) { return std::isfinite(w); }));
  }
  std::remove(path.c_str());
  std::remove((path.substr(0, path.size() - 3) + ".xdmf").c_str());
}

TEST(Restart, ContinuesBitForBitFromACheckpoint) {
  // Long enough for the front to hit the far wall (mirror reflections), with
  // particles being re-sorted every step.
  expectBitForBitRestart(testing::damBreak(0.1, 0.2, 0.25, 0.005, 10.0), "dam break");
}

TEST(Restart, ContinuesBitForBitWithARigidBody) {
  // A spinning box thrown into the dam-break column: the body states go
  // through the checkpoint too.
  Case c = testing::damBreak(0.1, 0.2, 0.25, 0.005, 10.0);
  c.bodies = {thrownBox()};
  expectBitForBitRestart(c, "with a body");
}

// A box thrown down onto the floor at the column's foot: the impact's contact
// work (BodyState::contact_work) goes through the checkpoint too.
TEST(Restart, ContinuesBitForBitWithABodyHittingTheFloor) {
  Case c = testing::damBreak(0.1, 0.2, 0.25, 0.005, 10.0);
  RigidBody b = thrownBox();
  b.shapes[0].center = Vec(0.11, 0.0175);  // its lowest row 2 mm above contact
  b.velocity = Vec(0.0, -2.0);
  b.spin = 0.0;
  c.bodies = {b};
  expectBitForBitRestart(c, "a body hitting the floor", 600, true);
}

// Checkpoints go to two slots in turn, each marked complete only once it is
// flushed: a process killed while writing one (here: its mark set back to
// incomplete, as the write leaves it) resumes from the other, never from a
// half-written state; with neither complete there is nothing to resume.
TEST(Restart, ACheckpointCutShortFallsBackToTheOtherSlot) {
  Case c = testing::damBreak(0.1, 0.2, 0.25, 0.005, 10.0);
  c.output.checkpoint_interval = 0.004;  // several within the run below
  const std::string path = testing::tempPath("cut-short.h5");
  std::int64_t last = 0;
  {
    Simulation sim(c);
    ResultFile file(path, sim, std::map<std::string, std::string>{});
    ObserverList obs;
    obs.add(&file);
    const RunSummary s = sim.run(obs, 400);
    ASSERT_EQ(s.status, RunStatus::kPaused);
    last = sim.steps();
  }
  std::int64_t steps[2] = {-1, -1};
  {
    h5::Handle f = h5::openFile(path, false);
    for (int k = 0; k < 2; ++k) {
      h5::Handle g = h5::openGroup(f.get(), k == 0 ? "checkpoint" : "checkpoint_1");
      ASSERT_EQ(h5::attrInt(g.get(), "complete"), 1);
      steps[k] = h5::attrInt(g.get(), "step");
    }
  }
  const int newest = steps[1] > steps[0] ? 1 : 0;
  ASSERT_EQ(steps[newest], last);  // the pause's checkpoint
  ASSERT_LT(steps[1 - newest], last);
  ASSERT_GT(steps[1 - newest], 0);
  EXPECT_EQ(ResultFile::readCheckpoint(path).step, last);

  auto markIncomplete = [&](int k) {
    h5::Handle f = h5::openFile(path, true);
    h5::Handle g = h5::openGroup(f.get(), k == 0 ? "checkpoint" : "checkpoint_1");
    h5::setAttr(g.get(), "complete", std::int64_t{0});
  };
  markIncomplete(newest);
  ASSERT_TRUE(ResultFile::hasCheckpoint(path));
  const Checkpoint older = ResultFile::readCheckpoint(path);
  EXPECT_EQ(older.step, steps[1 - newest]);
  {
    // The resumed run continues from the older one and writes over the cut one.
    Simulation sim(c);
    sim.restore(older);
    ResultFile file(path, sim, ResultFile::Resume{});
    ObserverList obs;
    obs.add(&file);
    ASSERT_EQ(sim.run(obs, 20).status, RunStatus::kPaused);
  }
  EXPECT_EQ(ResultFile::readCheckpoint(path).step, steps[1 - newest] + 20);

  markIncomplete(0);
  markIncomplete(1);
  EXPECT_FALSE(ResultFile::hasCheckpoint(path));
  EXPECT_THROW(ResultFile::readCheckpoint(path), h5::Error);
  std::remove(path.c_str());
  std::remove((path.substr(0, path.size() - 3) + ".xdmf").c_str());
}

// A full disk, for this process: the result file may not grow past its size
// at its first checkpoint plus 600 KiB (a few snapshots). Then, after the
// limit is lifted, the file resumes from its last complete checkpoint to the
// same state as a run that never stopped. `room_check` false: the write is
// let fail inside HDF5 (the hook a race with another process stands for).
void expectAFullDiskStopsTheRunAndTheFileResumes(bool room_check) {
  Case c = testing::damBreak(0.1, 0.2, 0.25, 0.005, 10.0);
  c.output.checkpoint_interval = 0.004;
  c.output.snapshot_interval = 0.002;  // 55 KB every few steps: the file grows
  const std::int64_t n = 400;
  Observer none;
  Simulation whole(c);
  ASSERT_EQ(whole.run(none, n).status, RunStatus::kPaused);

  const std::string path = testing::tempPath("full-disk.h5");
  std::int64_t first = 0;
  {
    Simulation sim(c);
    ResultFile file(path, sim, std::map<std::string, std::string>{});
    ObserverList obs;
    obs.add(&file);
    ASSERT_EQ(sim.run(obs, 100).status, RunStatus::kPaused);
    first = sim.steps();
  }
  if (!room_check) setenv("SLIDEWAVE_FAILPOINT", "no-room-check", 1);
  const rlim_t limit = std::filesystem::file_size(path) + 600 * 1024;
  std::int64_t stopped_at = 0;
  std::string message;
  {
    std::optional<testing::FileSizeLimit> full;  // outlives the file: it closes under the limit
    Simulation sim(c);
    sim.restore(ResultFile::readCheckpoint(path));
    ResultFile file(path, sim, ResultFile::Resume{});
    ObserverList obs;
    obs.add(&file);
    full.emplace(limit);
    ASSERT_TRUE(full->active());
    try {
      sim.run(obs, n - first);
    } catch (const h5::NoSpace& e) {
      EXPECT_TRUE(room_check) << "met inside HDF5, yet reported as safe to resume: " << e.what();
      message = e.what();
    } catch (const h5::Error& e) {
      EXPECT_FALSE(room_check) << "the room check did not see it coming: " << e.what();
      message = e.what();
    }
    stopped_at = sim.steps();
  }  // closed (or let go) with the limit still on, as a stopped job's file is
  unsetenv("SLIDEWAVE_FAILPOINT");
  ASSERT_LT(stopped_at, n) << "the disk never filled: the test did not test";
  ASSERT_GT(stopped_at, first + 10) << "no snapshot fitted: the limit is too tight to test";
  EXPECT_NE(message.find(room_check ? "no room for" : "File too large"), std::string::npos)
      << message;

  const Checkpoint ck = ResultFile::readCheckpoint(path);
  EXPECT_GT(ck.step, first);  // one written under the limit
  EXPECT_LE(ck.step, stopped_at);
  Simulation sim(c);
  sim.restore(ck);
  {
    ResultFile file(path, sim, ResultFile::Resume{});
    ObserverList obs;
    obs.add(&file);
    const RunSummary s = sim.run(obs, n - ck.step);
    ASSERT_EQ(s.status, RunStatus::kPaused);
    file.finish(s);
  }
  ASSERT_EQ(sim.steps(), whole.steps());
  const ParticleSet &a = whole.particles(), &b = sim.particles();
  const auto ia = byId(a), ib = byId(b);
  ASSERT_EQ(ia.size(), ib.size());
  for (std::size_t k = 0; k < ia.size(); ++k)
    for (int d = 0; d < kDim; ++d) ASSERT_EQ(a.r[d][ia[k]], b.r[d][ib[k]]) << "id " << a.id[ia[k]];
  std::remove(path.c_str());
  std::remove((path.substr(0, path.size() - 3) + ".xdmf").c_str());
}

// Met by the room check before the write: NoSpace, the file closes cleanly.
TEST(Restart, AFullDiskStopsTheRunBeforeAWriteAndTheFileResumes) {
  expectAFullDiskStopsTheRunAndTheFileResumes(true);
}

// Met inside HDF5: the file is let go unclosed (closing it would crash, and
// so would HDF5's clean-up at exit: this test's process must end cleanly).
TEST(Restart, AFullDiskMetInsideHdf5StillLeavesAFileThatResumes) {
  expectAFullDiskStopsTheRunAndTheFileResumes(false);
}

// Output intervals too small to add up (1e-300 s, absorbed by rounding at
// any time above 1e-284 s) do not hang the run: each output falls due once
// a step (the scenario layer refuses such intervals; this is the solver's own
// guard). Before 2026-12-17 the run never got past its first checkpoint.
TEST(Restart, AnIntervalTooSmallToAddUpDoesNotHangTheRun) {
  Case c = testing::damBreak(0.1, 0.2, 0.25, 0.005, 10.0);
  c.output.checkpoint_interval = 1e-300;
  c.output.probe_interval = 1e-300;
  c.output.snapshot_interval = 1e-300;
  struct Counter : Observer {
    int checkpoints = 0, samples = 0, snapshots = 0;
    void onCheckpoint(const Checkpoint&) override { ++checkpoints; }
    void onSample(const ProbeSample&) override { ++samples; }
    void onSnapshot(const Snapshot&) override { ++snapshots; }
  } count;
  Simulation sim(c);
  ASSERT_EQ(sim.run(count, 50).status, RunStatus::kPaused);
  EXPECT_EQ(sim.steps(), 50);
  EXPECT_GE(count.checkpoints, 49);
  EXPECT_LE(count.checkpoints, 51);
  EXPECT_GE(count.samples, 50);
  EXPECT_GE(count.snapshots, 50);
}

// A viscous dam break (200 Pa s) with the implicit viscous update: 3,200
// particles, so that its sums run over several blocks, and stiff: the viscous
// limit 5 times below the Courant limit, 9 CG iterations a step. (With the
// 1 Pa s of its first version no pair was stiff and the solve did nothing:
// the tests below then checked nothing of it.)
Case viscousImplicitDamBreak() {
  Case c = testing::damBreak(0.1, 0.2, 0.25, 0.0025, 10.0);
  c.materials[0].viscosity = 200.0;
  c.numerics.viscous_update = ViscousUpdate::kImplicit;
  return c;
}

TEST(Restart, ContinuesBitForBitWithImplicitViscosity) {
  expectBitForBitRestart(viscousImplicitDamBreak(), "implicit viscosity");
}

// The automatic choice is part of the state: checkpointed at step 200 while
// implicit, the run leaves the implicit update near step 300 after the
// restart as without it (a restart that forgot the choice would take its
// first step explicit at a dt 1.6 times over the viscous limit).
TEST(Restart, ContinuesBitForBitWithTheAutomaticViscousUpdate) {
  expectBitForBitRestart(testing::viscousColumn(8.0, ViscousUpdate::kAuto), "automatic", 400);
}

TEST(Restart, ResultsDoNotDependOnTheThreadCount) {
  // With and without a rigid body (its reactions are summed per particle by
  // one thread each, then serially in slot order), and with the implicit
  // viscous update (its dot products by fixed blocks of slots).
  Case plain = testing::damBreak(0.1, 0.2, 0.25, 0.005, 10.0);
  Case with_body = plain;
  with_body.bodies = {thrownBox()};
  for (const Case& c : {plain, with_body, viscousImplicitDamBreak()}) {
    Observer none;
    const int saved = omp_get_max_threads();
    omp_set_num_threads(1);
    Simulation one(c);
    const RunSummary s = one.run(none, 300);
    if (c.numerics.implicitLaminar()) {
      EXPECT_GT(s.viscous_iterations, 300) << "nothing solved";
    }
    omp_set_num_threads(std::max(2, saved));
    Simulation two(c);
    two.run(none, 300);
    omp_set_num_threads(saved);
    const auto ia = byId(one.particles()), ib = byId(two.particles());
    ASSERT_EQ(ia.size(), ib.size());
    for (std::size_t k = 0; k < ia.size(); ++k) {
      ASSERT_EQ(one.particles().r[0][ia[k]], two.particles().r[0][ib[k]]);
      ASSERT_EQ(one.particles().rho[ia[k]], two.particles().rho[ib[k]]);
    }
    for (std::size_t b = 0; b < one.bodies().size(); ++b) {
      EXPECT_EQ(one.bodies().states()[b].x, two.bodies().states()[b].x);
      EXPECT_EQ(one.bodies().states()[b].omega, two.bodies().states()[b].omega);
    }
  }
}

}  // namespace
}  // namespace slidewave

namespace slidewave {
namespace {

// Runs `sim` with its result written to `path` (a new file, or with `resume`
// the file it was restored from) for at most `steps` steps (0: to the end).
RunStatus runWritingResult(Simulation& sim, const std::string& path, bool resume,
                           std::int64_t steps = 0) {
  std::optional<ResultFile> file;
  if (resume)
    file.emplace(path, sim, ResultFile::Resume{});
  else
    file.emplace(path, sim, std::map<std::string, std::string>{});
  ObserverList obs;
  obs.add(&*file);
  const RunSummary s = sim.run(obs, steps);
  file->finish(s);
  return s.status;
}

// /series/internal_energy across a restart: a dam break run whole and as two
// halves gives the same series to the bit; and a file written before the
// series existed (the dataset removed after the first half) resumes with NaN
// up to the checkpoint and the run's values after it.
TEST(Restart, TheInternalEnergySeriesGoesOnFromTheCheckpoint) {
  Case c = testing::damBreak(0.1, 0.2, 0.6, 0.005, 0.1);
  c.output.probe_interval = 0.005;
  c.output.checkpoint_interval = 0.03;
  auto read = [](const std::string& path) {
    h5::Handle f = h5::openFile(path, false);
    h5::Handle s = h5::openGroup(f.get(), "series");
    EXPECT_EQ(h5::shape(s.get(), "internal_energy"),
              (std::vector<hsize_t>{h5::shape(s.get(), "time")[0], 1}));
    return std::make_pair(h5::read<double>(s.get(), "time"),
                          h5::read<double>(s.get(), "internal_energy"));
  };
  const std::string whole_path = testing::tempPath("internal-whole.h5");
  {
    Simulation sim(c);
    ASSERT_EQ(runWritingResult(sim, whole_path, false), RunStatus::kCompleted);
  }
  const auto [t, whole] = read(whole_path);
  ASSERT_GT(t.size(), 15u);
  EXPECT_GT(whole[0], 0.0);  // the hydrostatic column's compression
  for (bool old_file : {false, true}) {
    const std::string path = testing::tempPath("internal-split.h5");
    double t_ck = 0.0;
    {
      Simulation first(c);
      ASSERT_EQ(runWritingResult(first, path, false, 700), RunStatus::kPaused);
      Simulation second(c);
      const Checkpoint ck = ResultFile::readCheckpoint(path);
      t_ck = ck.time;
      second.restore(ck);
      ASSERT_GT(t_ck, 0.02);
      if (old_file) {
        h5::Handle f = h5::openFile(path, true);
        h5::Handle s = h5::openGroup(f.get(), "series");
        h5::remove(s.get(), "internal_energy");
      }
      ASSERT_EQ(runWritingResult(second, path, true), RunStatus::kCompleted);
    }
    const auto [t2, split] = read(path);
    ASSERT_EQ(t2, t);
    int nans = 0;
    for (std::size_t k = 0; k < t.size(); ++k) {
      if (old_file && t[k] <= t_ck) {
        EXPECT_TRUE(std::isnan(split[k])) << "t = " << t[k];
        ++nans;
      } else {
        EXPECT_EQ(split[k], whole[k]) << "t = " << t[k] << (old_file ? " (old file)" : "");
      }
    }
    if (old_file) {
      EXPECT_GT(nans, 3);
    }
    std::remove(path.c_str());
  }
  std::remove(whole_path.c_str());
}

// A per-material series counted from the start (/series/<series>, with the
// checkpoints' attribute of that name) across a restart: the case run whole
// and as two halves, the first paused after `pause_steps`, gives the same
// series to the bit; the checkpoint carries the count (a resumed run that
// started it from 0 again would be off by its value there). A file written
// before the series existed (the dataset and the checkpoints' attribute
// removed after the first half) resumes with NaN up to the checkpoint and the
// count from 0 after it: the whole run's less its value there, to `tol` of
// the values. Returns the whole run's series and the checkpoint's count, for
// the caller's checks.
struct CountedSeries {
  std::vector<double> whole, at_checkpoint;
};
CountedSeries countedSeriesAcrossARestart(const Case& c, const char* series,
                                          std::int64_t pause_steps,
                                          const std::function<void(Simulation&)>& setup,
                                          std::vector<double> Checkpoint::*count, double tol) {
  CountedSeries out;
  auto read = [&](const std::string& path, const char* name) {
    h5::Handle f = h5::openFile(path, false);
    h5::Handle s = h5::openGroup(f.get(), "series");
    return h5::read<double>(s.get(), name);
  };
  const std::string whole_path = testing::tempPath(std::string(series) + "-whole.h5");
  {
    Simulation sim(c);
    setup(sim);
    EXPECT_EQ(runWritingResult(sim, whole_path, false), RunStatus::kCompleted);
  }
  out.whole = read(whole_path, series);
  const std::vector<double> t = read(whole_path, "time");
  EXPECT_EQ(t.size() * c.materials.size(), out.whole.size());
  const std::size_t nm = c.materials.size();
  for (bool old_file : {false, true}) {
    const std::string path = testing::tempPath(std::string(series) + "-split.h5");
    double t_ck = 0.0;
    {
      Simulation first(c);
      setup(first);
      EXPECT_EQ(runWritingResult(first, path, false, pause_steps), RunStatus::kPaused);
      if (old_file) {
        h5::Handle f = h5::openFile(path, true);
        h5::Handle s = h5::openGroup(f.get(), "series");
        h5::remove(s.get(), series);
        for (const char* slot : {"checkpoint", "checkpoint_1"})
          if (h5::exists(f.get(), slot)) {
            h5::Handle g = h5::openGroup(f.get(), slot);
            h5::removeAttr(g.get(), series);
          }
      }
      Simulation second(c);
      const Checkpoint ck = ResultFile::readCheckpoint(path);
      t_ck = ck.time;
      EXPECT_EQ((ck.*count).size(), old_file ? 0u : nm) << series;
      if (!old_file) out.at_checkpoint = ck.*count;
      second.restore(ck);
      EXPECT_EQ(runWritingResult(second, path, true), RunStatus::kCompleted);
    }
    const std::vector<double> split = read(path, series);
    if (!old_file) {
      EXPECT_EQ(split, out.whole) << series;
    } else if (split.size() == out.whole.size() && out.at_checkpoint.size() == nm) {
      // From 0 at the checkpoint instead of its count: the same increments,
      // rounded against another sum (bound `tol` of the values).
      for (std::size_t k = 0; k < t.size(); ++k) {
        for (std::size_t j = 0; j < nm; ++j) {
          const double w = out.whole[k * nm + j], at = out.at_checkpoint[j];
          if (t[k] <= t_ck) {
            EXPECT_TRUE(std::isnan(split[k * nm + j])) << series << ", t = " << t[k];
          } else {
            EXPECT_NEAR(split[k * nm + j], w - at, tol * (std::abs(w) + std::abs(at)))
                << series << ", t = " << t[k];
          }
        }
      }
    } else {
      ADD_FAILURE() << series << ": " << split.size() << " values, the whole run "
                    << out.whole.size();
    }
    std::remove(path.c_str());
  }
  std::remove(whole_path.c_str());
  return out;
}

// /series/reset_energy across a restart (countedSeriesAcrossARestart): a dam
// break with numerics.spray_at_ambient_pressure and a droplet of 1020 kg/m3
// put in the air at the start, whose density the first step sets to rho0 (a
// count of -m e(1020) from then on).
TEST(Restart, TheResetEnergySeriesGoesOnFromTheCheckpoint) {
  Case c = testing::damBreak(0.1, 0.2, 0.6, 0.005, 0.1);
  c.domain.hi = Vec(0.6, 0.6);
  c.numerics.spray_at_ambient_pressure = true;
  c.output.probe_interval = 0.005;
  c.output.checkpoint_interval = 0.03;
  auto withDroplet = [](Simulation& sim) {
    ParticleSet& ps = sim.initialParticles();
    std::size_t top = 0;
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (ps.kind[i] == static_cast<std::uint8_t>(Kind::kFluid) &&
          ps.r[0][i] + ps.r[1][i] > ps.r[0][top] + ps.r[1][top])
        top = i;
    ps.r[0][top] = 0.5;
    ps.r[1][top] = 0.5;
    ps.rho[top] = 1020.0;
  };
  const CountedSeries r = countedSeriesAcrossARestart(c, "reset_energy", 700, withDroplet,
                                                      &Checkpoint::reset_energy, 1e-12);
  ASSERT_GT(r.whole.size(), 15u);
  EXPECT_EQ(r.whole[0], 0.0);
  EXPECT_LT(r.whole[1], 0.0);  // the droplet's, from the first step on
  ASSERT_EQ(r.at_checkpoint.size(), 1u);
  EXPECT_LT(r.at_checkpoint[0], 0.0);
}

// /series/wall_work across a restart (countedSeriesAcrossARestart): the
// Pontesei case at dx = 8 m for 6 s (terrain wall particles under both
// materials), paused at about half way.
TEST(Restart, TheWallWorkSeriesGoesOnFromTheCheckpoint) {
  Case c = testing::loadCase("cases/pontesei.json");
  c.numerics.dx = 8.0;
  c.numerics.t_end = 6.0;
  c.output.probe_interval = 0.1;
  c.output.checkpoint_interval = 2.0;
  c.output.snapshot_interval = 3.0;
  const CountedSeries r = countedSeriesAcrossARestart(
      c, "wall_work", 500, [](Simulation&) {}, &Checkpoint::wall_work,
      1e-9);  // a sum of every step's
  ASSERT_GT(r.whole.size(), 100u);
  EXPECT_EQ(r.whole[0], 0.0);
  EXPECT_EQ(r.whole[1], 0.0);
  ASSERT_EQ(r.at_checkpoint.size(), 2u);
  EXPECT_NE(r.at_checkpoint[0], 0.0) << "the walls must have worked on the water";
  EXPECT_NE(r.at_checkpoint[1], 0.0) << "and on the slide";
}

// /series/removed_energy and removed_potential_energy across a restart
// (countedSeriesAcrossARestart, each): a dam-break column in a tank with an
// open right side just past it, the water pouring out from the start; the
// checkpoint holds what had left by then.
TEST(Restart, TheRemovedEnergySeriesGoesOnFromTheCheckpoint) {
  Case c = testing::damBreak(0.1, 0.2, 0.15, 0.005, 0.15);
  c.domain.walls[1] = WallKind::kOpen;
  c.output.probe_interval = 0.005;
  c.output.checkpoint_interval = 0.05;
  const CountedSeries e = countedSeriesAcrossARestart(
      c, "removed_energy", 1500, [](Simulation&) {}, &Checkpoint::removed_energy, 1e-12);
  const CountedSeries pe = countedSeriesAcrossARestart(
      c, "removed_potential_energy", 1500, [](Simulation&) {},
      &Checkpoint::removed_potential_energy, 1e-12);
  ASSERT_GT(e.whole.size(), 10u);
  ASSERT_EQ(pe.whole.size(), e.whole.size());
  EXPECT_EQ(e.whole.front(), 0.0);
  EXPECT_EQ(pe.whole.front(), 0.0);
  EXPECT_GT(e.whole.back(), 0.0);
  ASSERT_EQ(e.at_checkpoint.size(), 1u);
  ASSERT_EQ(pe.at_checkpoint.size(), 1u);
  EXPECT_GT(e.at_checkpoint[0], 0.0) << "water must have left before the checkpoint";
  EXPECT_NE(pe.at_checkpoint[0], 0.0);
}

// The surface envelope (/envelope) of a dam break, run whole and as two
// halves with a restart between: the same to the bit (the resumed run goes
// on from the checkpoint's envelope, not from nothing). And what it must be:
// over the column at the start the column's height (its first sample), at
// least the final surface everywhere, and wet as far as the front went.
TEST(Restart, TheSurfaceEnvelopeGoesOnFromTheCheckpoint) {
  Case c = testing::damBreak(0.1, 0.2, 0.6, 0.005, 0.2);
  c.output.probe_interval = 0.005;
  c.output.checkpoint_interval = 0.05;
  struct Envelope {
    std::vector<double> x, top, time, front;
  };
  auto read = [](const std::string& path) {
    h5::Handle f = h5::openFile(path, false);
    h5::Handle e = h5::openGroup(f.get(), "envelope");
    h5::Handle s = h5::openGroup(f.get(), "series");
    return Envelope{h5::read<double>(e.get(), "x"), h5::read<double>(e.get(), "elevation"),
                    h5::read<double>(e.get(), "time"), h5::read<double>(s.get(), "front")};
  };
  const std::string whole_path = testing::tempPath("envelope-whole.h5");
  std::vector<double> final_surface;
  {
    Simulation sim(c);
    ASSERT_EQ(runWritingResult(sim, whole_path, false), RunStatus::kCompleted);
    final_surface = sim.sample().surface.dense(sim.surfaceColumns().count);
  }
  const std::string split_path = testing::tempPath("envelope-split.h5");
  {
    Simulation first(c);
    ASSERT_EQ(runWritingResult(first, split_path, false, 1500), RunStatus::kPaused);
    Simulation second(c);
    second.restore(ResultFile::readCheckpoint(split_path));
    ASSERT_GT(second.time(), 0.05);
    ASSERT_EQ(runWritingResult(second, split_path, true), RunStatus::kCompleted);
  }
  const Envelope a = read(whole_path), b = read(split_path);
  ASSERT_EQ(a.x.size(), 120u);  // 0.6 m in columns of 0.005 m
  EXPECT_DOUBLE_EQ(a.x[0], 0.0025);
  ASSERT_EQ(a.top.size(), b.top.size());
  for (std::size_t k = 0; k < a.top.size(); ++k) {
    if (std::isnan(a.top[k])) {
      EXPECT_TRUE(std::isnan(b.top[k])) << "column " << k;
      continue;
    }
    EXPECT_EQ(a.top[k], b.top[k]) << "column " << k;
    EXPECT_EQ(a.time[k], b.time[k]) << "column " << k;
  }
  // Over the column: its height 0.2 m, reached at the first sample.
  for (std::size_t k = 0; k < 20; ++k) {
    EXPECT_NEAR(a.top[k], 0.2, 1e-9) << "column " << k;
    EXPECT_EQ(a.time[k], 0.0) << "column " << k;
  }
  // Nowhere below the surface at the end.
  ASSERT_EQ(final_surface.size(), a.top.size());
  for (std::size_t k = 0; k < a.top.size(); ++k) {
    if (!std::isnan(final_surface[k])) {
      EXPECT_GE(a.top[k], final_surface[k]) << "column " << k;
    }
  }
  // Wet as far as the front went (the front: 3 neighbours, the envelope 2),
  // and dry beyond it by no more than a column.
  const double farthest = *std::max_element(a.front.begin(), a.front.end());
  ASSERT_GT(farthest, 0.3);   // the surge ran 0.2 m and more
  ASSERT_LT(farthest, 0.55);  // short of the far wall
  std::size_t last_wet = 0;
  for (std::size_t k = 0; k < a.top.size(); ++k)
    if (!std::isnan(a.top[k])) last_wet = k;
  EXPECT_GE(a.x[last_wet] + 0.0025, farthest - 1e-9);

  // A result whose checkpoints carry no envelope (written before it existed):
  // the resumed run's envelope starts at the checkpoint and says so (since).
  const std::string old_path = testing::tempPath("envelope-old.h5");
  double resumed_at = 0.0;
  {
    Simulation first(c);
    ASSERT_EQ(runWritingResult(first, old_path, false, 1500), RunStatus::kPaused);
  }
  {
    h5::Handle f = h5::openFile(old_path, true);
    for (const char* slot : {"checkpoint", "checkpoint_1"}) {
      if (!h5::exists(f.get(), slot)) continue;
      h5::Handle g = h5::openGroup(f.get(), slot);
      h5::remove(g.get(), "envelope_elevation");
      h5::remove(g.get(), "envelope_time");
    }
  }
  {
    Simulation second(c);
    second.restore(ResultFile::readCheckpoint(old_path));
    resumed_at = second.time();
    ASSERT_EQ(runWritingResult(second, old_path, true), RunStatus::kCompleted);
  }
  {
    h5::Handle f = h5::openFile(old_path, false);
    h5::Handle e = h5::openGroup(f.get(), "envelope");
    EXPECT_EQ(h5::attrDouble(e.get(), "since"), resumed_at);
    const std::vector<double> top = h5::read<double>(e.get(), "elevation");
    const std::vector<double> when = h5::read<double>(e.get(), "time");
    // The column had collapsed by then: its first columns read lower than its
    // 0.2 m, and nothing is dated before the resumption.
    EXPECT_LT(top[0], 0.2 - 0.01);
    for (std::size_t k = 0; k < when.size(); ++k) {
      if (!std::isnan(when[k])) {
        EXPECT_GE(when[k], resumed_at) << "column " << k;
      }
    }
  }
  for (const std::string& p : {whole_path, split_path, old_path}) {
    std::remove(p.c_str());
    std::remove((p.substr(0, p.size() - 3) + ".xdmf").c_str());
  }
}

}  // namespace
}  // namespace slidewave
