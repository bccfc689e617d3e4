#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "io/result_file.hpp"
#include "solver/test_cases.hpp"

namespace slidewave {
namespace {

// Keeps the last snapshot and counts samples to compare with the file.
struct Recorder : Observer {
  Snapshot last;
  int snapshots = 0;
  std::vector<ProbeSample> samples;
  void onSnapshot(const Snapshot& s) override {
    last = s;
    ++snapshots;
  }
  void onSample(const ProbeSample& s) override { samples.push_back(s); }
};

TEST(ResultFile, IsReadBackWithTheSameContent) {
  Case c = testing::damBreak(0.1, 0.2, 0.4, 0.01, 0.1);
  c.output.snapshot_interval = 0.05;
  c.output.probe_interval = 0.01;
  // Checkpoints write the series as they go: the file gets them in pieces.
  c.output.checkpoint_interval = 0.03;
  c.probes.gauge_x = {0.05, 0.3};
  const std::string path = testing::tempPath("roundtrip.h5");
  Simulation sim(c);
  ResultFile file(path, sim, {{"scenario_json", "{}"}});
  Recorder rec;
  ObserverList obs;
  obs.add(&file);
  obs.add(&rec);
  const RunSummary sum = sim.run(obs);
  ASSERT_EQ(sum.status, RunStatus::kCompleted);
  file.finish(sum);

  h5::Handle f = h5::openFile(path, false);
  EXPECT_EQ(h5::attrString(f.get(), "format"), "slidewave-result");
  EXPECT_EQ(h5::attrString(f.get(), "scenario_json"), "{}");
  // Series: one row per sample, gauges as columns.
  h5::Handle s = h5::openGroup(f.get(), "series");
  const auto t = h5::read<double>(s.get(), "time");
  ASSERT_EQ(t.size(), rec.samples.size());
  EXPECT_EQ(h5::shape(s.get(), "gauges"), (std::vector<hsize_t>{t.size(), 2}));
  const auto gauges = h5::read<double>(s.get(), "gauges");
  const auto front = h5::read<double>(s.get(), "front");
  EXPECT_EQ(h5::shape(s.get(), "internal_energy"), (std::vector<hsize_t>{t.size(), 1}));
  const auto internal = h5::read<double>(s.get(), "internal_energy");
  for (std::size_t k = 0; k < t.size(); ++k) {
    EXPECT_EQ(t[k], rec.samples[k].time);
    EXPECT_EQ(front[k], rec.samples[k].front);
    EXPECT_EQ(internal[k], rec.samples[k].internal_energy.at(0));
    for (int g = 0; g < 2; ++g) {
      const double a = gauges[2 * k + g], b = rec.samples[k].gauges[g];
      EXPECT_TRUE(a == b || (std::isnan(a) && std::isnan(b))) << k << ": " << a << " vs " << b;
    }
  }
  // Snapshots: the last one bit for bit.
  const std::string last = snapshotGroupName(rec.last.index);
  h5::Handle g = h5::openGroup(f.get(), last);
  EXPECT_EQ(h5::attrDouble(g.get(), "time"), rec.last.time);
  EXPECT_EQ(h5::read<double>(g.get(), "position"), rec.last.position);
  EXPECT_EQ(h5::read<double>(g.get(), "velocity"), rec.last.velocity);
  EXPECT_EQ(h5::read<double>(g.get(), "pressure"), rec.last.pressure);
  EXPECT_EQ(h5::read<std::int64_t>(g.get(), "id"), rec.last.id);
  EXPECT_EQ(h5::shape(g.get(), "position"), (std::vector<hsize_t>{rec.last.count, 2}));
  EXPECT_FALSE(h5::exists(f.get(), snapshotGroupName(rec.snapshots)));
  h5::Handle sm = h5::openGroup(f.get(), "summary");
  EXPECT_EQ(h5::attrString(sm.get(), "status"), "completed");
  EXPECT_EQ(h5::attrInt(sm.get(), "steps"), sum.steps);

  // The XDMF index lists every snapshot for ParaView.
  std::ifstream x(file.xdmfPath());
  ASSERT_TRUE(x.good());
  std::string text((std::istreambuf_iterator<char>(x)), std::istreambuf_iterator<char>());
  std::size_t grids = 0;
  for (std::size_t p = text.find("<Time Value"); p != std::string::npos;
       p = text.find("<Time Value", p + 1))
    ++grids;
  EXPECT_EQ(grids, static_cast<std::size_t>(rec.snapshots));
  EXPECT_NE(text.find("Polyvertex"), std::string::npos);
  std::remove(path.c_str());
  std::remove(file.xdmfPath().c_str());
}

// /deposit: per column of width dx, the top (centre + dx/2) of each
// material's fluid particles that have at least 3 fluid particles of their
// material within 2h. A snapshot made by hand on the 0.01 m lattice of the
// dam break's tank (h = 0.015 m, 2h = 3 dx): a block of 4 x 4 particles with a
// lone particle 5 dx above it (not its top), a pair far off (one neighbour
// each: no deposit in their columns), a line of 5 at 1.1 dx (its ends have 2
// neighbours, the others 3 or 4: the middle three count), and a wall particle
// above the block (not fluid).
// What a resumed run or the server relies on is on the disk, not only handed
// to the operating system: the file when it is made (and its name in its
// directory), each checkpoint's slot marked incomplete before it is
// overwritten, its data before its mark of completion, the mark, and the end
// of the run before the server records it SUCCEEDED. A power cut then leaves
// one complete checkpoint. Before 2026-12-24 these were HDF5 flushes alone,
// which a crash of the process survives but a crash of the machine need not.
TEST(ResultFile, SyncsTheFileToTheDiskAtEachCheckpointAndAtTheEnd) {
  struct Checkpoints : Observer {
    int n = 0;
    void onCheckpoint(const Checkpoint&) override { ++n; }
  } cps;
  Case c = testing::damBreak(0.1, 0.2, 0.4, 0.01, 0.1);
  c.output.snapshot_interval = 0.05;
  c.output.checkpoint_interval = 0.03;
  const std::string path = testing::tempPath("synced.h5");
  testing::tempPath("synced.xdmf");  // written beside it: removed with it
  Simulation sim(c);
  const std::uint64_t before = h5::syncCount();
  ResultFile file(path, sim, {{"scenario_json", "{}"}});
  EXPECT_EQ(h5::syncCount() - before, 1u);
  ObserverList obs;
  obs.add(&file);
  obs.add(&cps);
  const RunSummary sum = sim.run(obs);
  ASSERT_EQ(sum.status, RunStatus::kCompleted);
  ASSERT_GE(cps.n, 3);  // 0.03, 0.06, 0.09 s (and the end's)
  EXPECT_EQ(h5::syncCount() - before, 1u + 3u * cps.n);
  file.finish(sum);
  EXPECT_EQ(h5::syncCount() - before, 2u + 3u * cps.n);
  EXPECT_TRUE(ResultFile::hasCheckpoint(path));
}

TEST(ResultFile, TheDepositLeavesOutParticlesWithFewerThanThreeOfTheirOwnNearby) {
  Case c = testing::damBreak(0.1, 0.2, 0.4, 0.01, 0.1);
  const std::string path = testing::tempPath("deposit.h5");
  Simulation sim(c);
  std::string xdmf;
  {
    ResultFile file(path, sim, {{"scenario_json", "{}"}});
    xdmf = file.xdmfPath();
    Snapshot s;
    auto add = [&](double x, double z, int kind) {
      s.position.push_back(x);
      s.position.push_back(z);
      s.velocity.insert(s.velocity.end(), {0.0, 0.0});
      s.density.push_back(1000.0);
      s.pressure.push_back(0.0);
      s.mass.push_back(0.1);
      s.material.push_back(0);
      s.kind.push_back(kind);
      s.id.push_back(static_cast<std::int64_t>(s.id.size()));
      ++s.count;
    };
    const int fluid = static_cast<int>(Kind::kFluid), wall = static_cast<int>(Kind::kWall);
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 4; ++k) add(0.005 + 0.01 * i, 0.005 + 0.01 * k, fluid);  // columns 0-3
    add(0.015, 0.085, fluid);                                                      // lone, column 1
    add(0.025, 0.105, wall);                                                       // column 2
    add(0.205, 0.005, fluid);                                                      // the pair,
    add(0.215, 0.005, fluid);                                                      // columns 20-21
    // 0.011 m apart, so that no pair sits at the support's edge (3 dx).
    for (int i = 0; i < 5; ++i) add(0.305 + 0.011 * i, 0.005, fluid);  // columns 30-34
    file.onSnapshot(s);
    RunSummary sum;
    sum.status = RunStatus::kCompleted;
    file.finish(sum);
  }
  h5::Handle f = h5::openFile(path, false);
  h5::Handle d = h5::openGroup(f.get(), "deposit");
  const auto x = h5::read<double>(d.get(), "x");
  const auto top = h5::read<double>(d.get(), c.materials[0].name);
  ASSERT_EQ(top.size(), x.size());
  ASSERT_EQ(top.size(), 40u);
  for (std::size_t k = 0; k < top.size(); ++k) {
    const bool block = k < 4, line = k >= 31 && k <= 33;
    if (block) {
      EXPECT_DOUBLE_EQ(top[k], 0.035 + 0.005) << k;  // the block's top row, not the lone one
    } else if (line) {
      EXPECT_DOUBLE_EQ(top[k], 0.005 + 0.005) << k;
    } else {
      EXPECT_TRUE(std::isnan(top[k])) << k << ": " << top[k];
    }
  }
  std::remove(path.c_str());
  std::remove(xdmf.c_str());
}

// A scenario's JSON with a ground profile of thousands of points is over
// 64 KiB: the original HDF5 format refused such an attribute, and with it
// the run (slidewave-run stores the case file's text in the result).
TEST(ResultFile, KeepsAScenarioTextOverSixtyFourKiB) {
  Case c = testing::damBreak(0.1, 0.2, 0.4, 0.01, 0.01);
  const std::string path = testing::tempPath("bigattr.h5");
  std::string json = "{\"terrain\": [";
  for (int k = 0; k < 8000; ++k) json += (k ? ", " : "") + std::to_string(k) + ".125";
  json += "]}";
  ASSERT_GT(json.size(), 64u * 1024u);
  Simulation sim(c);
  {
    ResultFile file(path, sim, {{"scenario_json", json}});
    Observer none;
    file.finish(sim.run(none));
    std::remove(file.xdmfPath().c_str());
  }
  h5::Handle f = h5::openFile(path, false);
  EXPECT_EQ(h5::attrString(f.get(), "scenario_json"), json);
  f.reset();
  std::remove(path.c_str());
}

// Creating a file that another program holds open (HDF5's flock: a run
// writing it, a reader) must leave it as it is: H5Fcreate truncated it first
// and failed on the lock after, so a second slidewave-run with the same
// --out emptied the result of the run still writing it.
TEST(H5, CreatingAFileAnotherProgramHoldsLeavesItAlone) {
  const std::string path = testing::tempPath("held.h5");
  { h5::Handle f = h5::createFile(path); }
  const auto size = std::filesystem::file_size(path);
  ASSERT_GT(size, 0u);
  EXPECT_FALSE(h5::lockedByAnother(path));
  // Another open file description holding a lock stands for the other program.
  const int fd = ::open(path.c_str(), O_RDONLY);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_SH | LOCK_NB), 0);  // as a reader does
  EXPECT_TRUE(h5::lockedByAnother(path));
  EXPECT_THROW(h5::createFile(path), h5::Error);
  EXPECT_EQ(std::filesystem::file_size(path), size);
  ::close(fd);
  EXPECT_FALSE(h5::lockedByAnother(path));
  { h5::Handle f = h5::createFile(path); }  // free again: created anew
  EXPECT_FALSE(h5::lockedByAnother(testing::tempPath("no-such-file.h5")));
  std::remove(path.c_str());
}

// Appending rows writes the new ones only; the rows already written stay, a
// rewrite from row 0 may shorten the dataset, and a dataset created empty
// (a series before its first sample) gets chunks of many rows, not one: with
// one-row chunks every rewrite of a series of N samples touched N chunks.
TEST(H5, AppendsRowsToAnExtendibleDataset) {
  const std::string path = testing::tempPath("append.h5");
  {
    h5::Handle f = h5::createFile(path);
    std::vector<double> v;
    h5::write(f.get(), "series", v, {0, 2});
    hsize_t written = 0;
    for (int k = 0; k < 3000; ++k) {
      v.push_back(k);
      v.push_back(-k);
      if (k % 7 != 0 && k != 2999) continue;
      // Stale values in the rows already written: they must not reach the file.
      std::vector<double> w = v;
      std::fill(w.begin(), w.begin() + 2 * written, 1e300);
      const hsize_t rows = static_cast<hsize_t>(k) + 1;
      h5::write(f.get(), "series", w, {rows, 2}, written);
      written = rows;
    }
  }
  h5::Handle f = h5::openFile(path, false);
  EXPECT_EQ(h5::shape(f.get(), "series"), (std::vector<hsize_t>{3000, 2}));
  const auto got = h5::read<double>(f.get(), "series");
  ASSERT_EQ(got.size(), 6000u);
  for (int k = 0; k < 3000; ++k) {
    ASSERT_EQ(got[2 * k], k) << k;
    ASSERT_EQ(got[2 * k + 1], -k) << k;
  }
  h5::Handle ds(H5Dopen2(f.get(), "series", H5P_DEFAULT));
  h5::Handle dcpl(H5Dget_create_plist(ds.get()));
  hsize_t chunk[2] = {0, 0};
  ASSERT_EQ(H5Pget_chunk(dcpl.get(), 2, chunk), 2);
  EXPECT_GE(chunk[0], 1024u);
  dcpl.reset();
  ds.reset();
  f.reset();
  {
    h5::Handle w = h5::openFile(path, true);
    const std::vector<double> shorter = {1, 2, 3, 4};
    h5::write(w.get(), "series", shorter, {2, 2});
  }
  h5::Handle r = h5::openFile(path, false);
  EXPECT_EQ(h5::read<double>(r.get(), "series"), (std::vector<double>{1, 2, 3, 4}));
  std::remove(path.c_str());
}

}  // namespace
}  // namespace slidewave
