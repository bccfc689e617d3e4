#pragma once
// Small cases built in code for the tests.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "core/case.hpp"
#include "core/observer.hpp"
#include "core/particles.hpp"
#include "io/h5.hpp"
#include "scenario/scenario.hpp"

namespace slidewave::testing {

inline std::string sourcePath(const std::string& rel) {
  return std::string(SLIDEWAVE_SOURCE_DIR) + "/" + rel;
}

// A case file of the repository, translated; fails the test if invalid.
inline Case loadCase(const std::string& rel) {
  auto tr = scenario::loadCaseFile(sourcePath(rel));
  if (!tr.ok()) throw std::runtime_error(scenario::formatErrors(tr.errors));
  return tr.spec;
}

// A water column width x height at the left of a tank, free-slip walls, open top.
inline Case damBreak(double width, double height, double tank, double dx, double t_end) {
  Case c;
  c.name = "dambreak-test";
  c.domain.lo = Vec(0.0, 0.0);
  c.domain.hi = Vec(tank, 2.0 * height);
  c.domain.walls = {WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kFreeSlip, WallKind::kOpen};
  c.regions.push_back(
      {{Vec(0, 0), Vec(width, 0), Vec(width, height), Vec(0, height)}, 0, Vec::Zero()});
  c.numerics.dx = dx;
  c.numerics.t_end = t_end;
  c.numerics.sound_speed_factor = 15.0;
  return c;
}

// A dam-break column of a fluid of viscosity mu (Pa s) at sound speed 3 m/s,
// so that dt's Courant limit alpha h / (c + |v|max) falls by a third as the
// column collapses (|v| to ~1.5 m/s) while the viscous limit alpha h^2 /
// (2 nu) stays: with 8 Pa s their ratio starts near 1.6 and ends below 1, and
// ViscousUpdate::kAuto takes the implicit update first and leaves it later
// (measured: 302 implicit steps of 1,832 in 0.3 s).
inline Case viscousColumn(double mu, ViscousUpdate mode) {
  Case c = damBreak(0.1, 0.2, 0.25, 0.0025, 10.0);
  c.materials[0].viscosity = mu;
  c.numerics.sound_speed = 3.0;
  c.numerics.viscous_update = mode;
  return c;
}

// A full disk for this process: writes past `bytes` fail with EFBIG
// (SIGXFSZ ignored instead of ending the process) until lift() or the end
// of the guard's scope, which put the limit and the signal back, also when
// an ASSERT leaves the test early.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    if (getrlimit(RLIMIT_FSIZE, &old_) != 0) return;
    previous_ = signal(SIGXFSZ, SIG_IGN);
    rlimit full = old_;
    full.rlim_cur = bytes;
    active_ = setrlimit(RLIMIT_FSIZE, &full) == 0;
    if (!active_) signal(SIGXFSZ, previous_);
  }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;
  ~FileSizeLimit() { lift(); }
  bool active() const { return active_; }
  void lift() {
    if (!active_) return;
    setrlimit(RLIMIT_FSIZE, &old_);
    signal(SIGXFSZ, previous_);
    active_ = false;
  }

 private:
  rlimit old_{};
  sighandler_t previous_ = SIG_DFL;
  bool active_ = false;
};

// Keeps every probe sample of a run.
struct SampleRecord : Observer {
  std::vector<ProbeSample> samples;
  void onSample(const ProbeSample& s) override { samples.push_back(s); }
};

// The mass of one material's fluid particles, summed in ascending order so
// that the particles' order (they are re-sorted by cell) does not change the
// last bit: a run that keeps every particle gives the same sum exactly.
inline double materialMass(const ParticleSet& ps, int material) {
  std::vector<double> m;
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (ps.kind[i] == 0 && ps.material[i] == material) m.push_back(ps.m[i]);
  std::sort(m.begin(), m.end());
  double s = 0.0;
  for (double v : m) s += v;
  return s;
}

// The scratch files and directories this test process asked for (tempPath),
// removed when the process's tests end and all of them passed; kept for a
// look when one failed. Before 2026-12-17 nothing removed them: every run of
// the server and Slurm tests left about 150 directories in /tmp (a full-disk
// test's 116 MB each), 12 GB on the project's machine after two days.
inline std::vector<std::string>& scratchPaths() {
  static std::vector<std::string> paths;
  return paths;
}

class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    if (!::testing::UnitTest::GetInstance()->Passed()) return;
    for (const std::string& p : scratchPaths()) {
      std::error_code ec;  // a path never created, or already removed: nothing to do
      std::filesystem::remove_all(p, ec);
    }
  }
};

// One registration per test program (an inline variable).
inline const bool kScratchCleanupRegistered =
    (::testing::AddGlobalTestEnvironment(new ScratchCleanup), true);

// A scratch path for this test process, unique to it (its pid) and removed
// at its end if every test passed (above).
inline std::string tempPath(const std::string& name) {
  const char* dir = std::getenv("TMPDIR");
  std::string path = std::string(dir ? dir : "/tmp") + "/slidewave-test-" +
                     std::to_string(::getpid()) + "-" + name;
  scratchPaths().push_back(path);
  return path;
}

}  // namespace slidewave::testing
