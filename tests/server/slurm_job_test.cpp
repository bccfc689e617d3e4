// SlurmJob on its own, without a server process: how it reads a batch job's
// events file when it re-attaches (server/jobs/slurm.*), against the
// stand-in squeue of tests/server/fake-slurm.
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "jobs/slurm.hpp"
#include "jobs/store.hpp"

namespace slidewave::server {
namespace {

std::string jsonLine(const v1::JobEvent& ev) {
  std::string json;
  EXPECT_TRUE(google::protobuf::util::MessageToJsonString(ev, &json).ok());
  return json + "\n";
}

v1::JobEvent sample(int step) {
  v1::JobEvent ev;
  ev.mutable_sample()->set_step(step);
  ev.mutable_sample()->set_time(0.001 * step);
  ev.mutable_sample()->add_runup(1e-3 * step);
  return ev;
}

long long savedOffset(const std::string& dir) {
  std::ifstream in(dir + "/slurm.job");
  std::string batch;
  long long off = -1;
  in >> batch >> off;
  return off;
}

// A server that re-attaches to a running batch job reads its whole events
// file line by line (a last line still being written is left for later),
// keeps in slurm.job how far the log has it, and ends the job on the state
// line with every sample once and in order.
TEST(SlurmJob, AReattachReadsTheEventsFileToItsLastCompleteLineAndKeepsItsPlace) {
  const auto root =
      std::filesystem::temp_directory_path() / ("slidewave-slurmjob-" + std::to_string(getpid()));
  std::filesystem::remove_all(root);
  const std::string queue_dir = (root / "q").string(), dir = (root / "job").string();
  std::filesystem::create_directories(queue_dir);
  std::filesystem::create_directories(dir);
  // The stand-in squeue says batch job 777 runs while this process lives.
  std::ofstream(queue_dir + "/777.pid") << getpid() << "\n";
  setenv("FAKE_SLURM_DIR", queue_dir.c_str(), 1);

  Store store((root / "jobs.db").string());
  JobRecord rec;
  rec.id = "j1";
  rec.request_id = "r1";
  rec.principal = "p";
  ASSERT_EQ(store.insertOrGet(rec), Store::Insert::kCreated);

  // 3,000 samples from the batch job so far, the last line cut short.
  constexpr int kFirst = 3000;
  std::string text;
  for (int k = 1; k <= kFirst; ++k) text += jsonLine(sample(k));
  const long long complete = static_cast<long long>(text.size());
  const std::string next = jsonLine(sample(kFirst + 1));
  std::ofstream(dir + "/events.jsonl", std::ios::binary) << text << next.substr(0, 20);
  std::ofstream(dir + "/slurm.job") << "777 0\n";

  SlurmOptions opts;
  opts.enabled = true;
  opts.squeue = std::string(SLIDEWAVE_FAKE_SLURM) + "/squeue";
  opts.scancel = std::string(SLIDEWAVE_FAKE_SLURM) + "/scancel";
  opts.poll_seconds = 0.02;
  opts.offset_save_seconds = 0.0;
  SlurmQueue queue(opts.squeue);
  std::atomic<bool> cancel{false};
  SlurmOutcome out;
  std::thread follower([&] {
    SlurmJob job(opts, queue, store, dir, rec.id);
    out = job.run(v1::Scenario(), cancel, [] { return false; });
  });
  // It has every complete line, and says so in slurm.job.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (savedOffset(dir) != complete && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(savedOffset(dir), complete);
  EXPECT_EQ(store.events(rec.id, 1, 10 * kFirst).size(), static_cast<std::size_t>(1 + kFirst));

  // The runner finishes the line, writes more and ends.
  {
    std::ofstream f(dir + "/events.jsonl", std::ios::binary | std::ios::app);
    f << next.substr(20);
    for (int k = kFirst + 2; k <= kFirst + 10; ++k) f << jsonLine(sample(k));
    v1::JobEvent summary, state;
    summary.mutable_summary()->set_steps(kFirst + 10);
    state.mutable_state()->set_state(v1::SUCCEEDED);
    f << jsonLine(summary) << jsonLine(state);
  }
  follower.join();
  EXPECT_EQ(out.state, v1::SUCCEEDED);
  EXPECT_EQ(out.run.steps(), kFirst + 10);
  store.flushEvents(rec.id);
  const auto evs = store.events(rec.id, 1, 10 * kFirst);
  ASSERT_EQ(evs.size(), static_cast<std::size_t>(1 + kFirst + 10));  // the QUEUED event first
  for (int k = 1; k <= kFirst + 10; ++k) {
    ASSERT_TRUE(evs[k].has_sample()) << "event " << k;
    ASSERT_EQ(evs[k].sample().step(), k) << "event " << k;
  }
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace slidewave::server
