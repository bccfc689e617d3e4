// The job store on its own: events queued for the writer thread are
// committed in order, before flushEvents() returns and before a state change
// that follows them, and none is lost when the store closes.
#include "jobs/store.hpp"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include "jobs/job_events.hpp"
#include "solver/test_cases.hpp"

namespace slidewave::server {
namespace {

std::string freshDb(const std::string& name) {
  const std::filesystem::path dir = testing::tempPath("store-" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return (dir / "jobs.db").string();
}

std::string newJob(Store& store, const std::string& request) {
  JobRecord rec;
  rec.id = "job-" + request;
  rec.request_id = request;
  rec.principal = "p";
  rec.scenario.set_name(request);
  EXPECT_EQ(store.insertOrGet(rec), Store::Insert::kCreated);
  return rec.id;
}

v1::JobEvent sample(int k) {
  v1::JobEvent ev;
  ev.mutable_sample()->set_time(k);
  ev.mutable_sample()->set_step(k);
  return ev;
}

// Rows in the events table, read through a connection of its own: what is on disk.
int committedEvents(const std::string& db_path, const std::string& id) {
  sqlite3* db = nullptr;
  EXPECT_EQ(sqlite3_open(db_path.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "SELECT COUNT(*) FROM events WHERE job_id = ?1", -1, &st, nullptr);
  sqlite3_bind_text(st, 1, id.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_step(st);
  const int n = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  return n;
}

TEST(Store, QueuedEventsAreOnDiskInOrderWhenFlushReturns) {
  const std::string path = freshDb("flush");
  Store store(path);
  std::atomic<int> commits{0};
  store.setCommitListener([&] { ++commits; });
  const std::string id = newJob(store, "a");
  constexpr int kEvents = 5000;
  for (int k = 0; k < kEvents; ++k) store.enqueueEvent(id, sample(k));
  store.flushEvents();
  EXPECT_EQ(committedEvents(path, id), kEvents + 1);  // with the QUEUED event
  // Many events share a commit (one disk sync each), and each commit is announced.
  EXPECT_GE(commits.load(), 1);
  EXPECT_LT(commits.load(), kEvents);
  const auto evs = store.events(id, 1, kEvents + 10);
  ASSERT_EQ(evs.size(), static_cast<std::size_t>(kEvents + 1));
  for (int k = 0; k < kEvents; ++k) {
    ASSERT_EQ(evs[k + 1].seq(), k + 2);
    ASSERT_EQ(evs[k + 1].sample().step(), k);
  }
  EXPECT_EQ(store.get(id)->last_seq, kEvents + 1);
}

TEST(Store, AStateChangeComesAfterTheEventsQueuedBeforeIt) {
  const std::string path = freshDb("order");
  Store store(path);
  const std::string id = newJob(store, "b");
  for (int round = 0; round < 20; ++round) {
    for (int k = 0; k < 50; ++k) store.enqueueEvent(id, sample(k));
    store.transition(id, round % 2 ? v1::QUEUED : v1::RUNNING, "");
  }
  const auto evs = store.events(id, 1, 10000);
  ASSERT_EQ(evs.size(), 1u + 20 * 51);
  for (int round = 0; round < 20; ++round) {
    const auto& st = evs[1 + round * 51 + 50];
    ASSERT_TRUE(st.has_state()) << "round " << round;
    for (int k = 0; k < 50; ++k) ASSERT_EQ(evs[1 + round * 51 + k].sample().step(), k);
  }
  // A synchronous append waits for the queue too.
  for (int k = 0; k < 30; ++k) store.enqueueEvent(id, sample(k));
  v1::JobEvent last;
  last.mutable_summary()->set_steps(7);
  EXPECT_EQ(store.appendEvent(id, last), 1 + 20 * 51 + 30 + 1);
}

TEST(Store, ClosingTheStoreCommitsWhatIsQueued) {
  const std::string path = freshDb("close");
  std::string id;
  {
    Store store(path);
    id = newJob(store, "c");
    for (int k = 0; k < 3000; ++k) store.enqueueEvent(id, sample(k));
  }
  EXPECT_EQ(committedEvents(path, id), 3001);
  Store again(path);
  EXPECT_EQ(again.get(id)->last_seq, 3001);
}

// A commit that fails (here the database files may not grow: a full disk)
// is reported to the job whose events it held, once per failure, and to no
// other job; nothing of it is half-written, and the store works again when
// there is room.
TEST(Store, AFailedCommitIsReportedToItsJobOnce) {
  const std::string path = freshDb("full");
  Store store(path);
  const std::string a = newJob(store, "a"), b = newJob(store, "b");
  store.flushEvents();
  testing::FileSizeLimit full(64 * 1024);  // below what 3,000 events need
  ASSERT_TRUE(full.active());
  // Reported by a's next enqueue or flush after the failed commit.
  int reported = 0;
  for (int k = 0; k < 3000; ++k) {
    try {
      store.enqueueEvent(a, sample(k));
    } catch (const StoreError&) {
      ++reported;
    }
  }
  try {
    store.flushEvents(a);
  } catch (const StoreError& e) {
    ++reported;
    EXPECT_NE(std::string(e.what()).find("writing a queued event"), std::string::npos);
  }
  EXPECT_GE(reported, 1);
  EXPECT_NO_THROW(store.flushEvents(b));  // b had nothing in the failed commits
  EXPECT_NO_THROW(store.flushEvents(a));  // each failure reported once
  full.lift();
  // Room again: a's later events and b's go in, numbered on from what is on disk.
  store.enqueueEvent(a, sample(1));
  store.enqueueEvent(b, sample(2));
  store.flushEvents(a);
  const auto evs = store.events(a, 1, 10000);
  ASSERT_FALSE(evs.empty());
  for (std::size_t k = 0; k < evs.size(); ++k) ASSERT_EQ(evs[k].seq(), static_cast<int>(k) + 1);
  EXPECT_EQ(evs.back().sample().step(), 1);
  EXPECT_EQ(store.events(b, 1, 10).size(), 2u);
}

// A store written before continue_job (2026-12-22) has no `continues`
// column: it is added when the store opens, and the old jobs read back.
TEST(Store, AStoreFromBeforeContinueJobOpensAndKeepsItsJobs) {
  const std::string db = freshDb("old-schema");
  {
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
    const char* sql =
        "CREATE TABLE jobs (id TEXT PRIMARY KEY, request_id TEXT NOT NULL, principal TEXT NOT "
        "NULL, scenario BLOB NOT NULL, state INTEGER NOT NULL, priority INTEGER NOT NULL, labels "
        "BLOB NOT NULL, created REAL NOT NULL, started REAL NOT NULL DEFAULT 0, ended REAL NOT "
        "NULL DEFAULT 0, failure TEXT NOT NULL DEFAULT '', summary BLOB NOT NULL DEFAULT '', "
        "last_seq INTEGER NOT NULL DEFAULT 0, UNIQUE (principal, request_id));"
        "INSERT INTO jobs (id, request_id, principal, scenario, state, priority, labels, created)"
        " VALUES ('jold', 'r1', 'p', x'', 3, 0, x'', 1.0);";
    ASSERT_EQ(sqlite3_exec(h, sql, nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(h);
  }
  for (int open = 0; open < 2; ++open) {  // the second time the column is there
    Store store(db);
    const auto old = store.get("jold");
    ASSERT_TRUE(old.has_value());
    EXPECT_EQ(old->state, v1::SUCCEEDED);
    EXPECT_EQ(old->continues, "");
    JobRecord rec;
    rec.id = "jnew" + std::to_string(open);
    rec.request_id = "r2-" + std::to_string(open);
    rec.principal = "p";
    rec.continues = "jold";
    ASSERT_EQ(store.insertOrGet(rec), Store::Insert::kCreated);
    EXPECT_EQ(store.get(rec.id)->continues, "jold");
  }
}

// At rest since: the first sample after the last at or above 1 % of the
// peak; a dip below 1 % that comes back is not rest; NaN while it moves;
// samples repeated after a resume change nothing; a material that never
// moves rests from the first sample.
TEST(JobSummary, AMaterialIsAtRestFromTheSampleAfterItsLastAboveOnePercentOfThePeak) {
  RestTracker r;
  const double t[] = {0, 1, 2, 3, 4, 5, 6, 7};
  const double e[] = {0, 50, 100, 0.5, 2.0, 0.9, 0.2, 0.1};
  for (int i = 0; i < 3; ++i) r.add(t[i], e[i]);
  EXPECT_TRUE(std::isnan(r.since()));  // still moving
  r.add(t[3], e[3]);
  EXPECT_EQ(r.since(), 3.0);  // below 1 %, for now
  r.add(t[4], e[4]);
  EXPECT_TRUE(std::isnan(r.since()));  // it came back: 2 % of the peak
  for (int i = 5; i < 8; ++i) r.add(t[i], e[i]);
  EXPECT_EQ(r.since(), 5.0);
  EXPECT_EQ(r.peak(), 100.0);
  // A resumed job repeats the samples after its checkpoint (at 4 s).
  for (int i = 4; i < 8; ++i) r.add(t[i], e[i]);
  EXPECT_EQ(r.since(), 5.0);
  // A rise after a long rest: the peak grows, the old rest does not count.
  RestTracker late;
  late.add(0.0, 1.0);
  late.add(1.0, 0.001);
  late.add(2.0, 0.001);
  EXPECT_EQ(late.since(), 1.0);
  late.add(3.0, 500.0);
  late.add(4.0, 1.0);
  EXPECT_EQ(late.since(), 4.0);  // 0.2 % of the new peak
  RestTracker still;
  for (double s : {0.0, 0.5, 1.0}) still.add(s, 0.0);
  EXPECT_EQ(still.since(), 0.0);
  EXPECT_EQ(still.peak(), 0.0);
}

}  // namespace
}  // namespace slidewave::server

namespace slidewave::server {
namespace {

// The envelope in a job summary: the wet stretch of the result's columns,
// bit for bit, and a stretch wetter than kEnvelopeColumns merged into wider
// columns holding the highest of theirs and its time.
TEST(JobSummary, CarriesTheWetStretchOfTheEnvelopeMergedWhereItIsVeryWide) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  ResultFile::Envelope env;
  env.dx = 2.0;
  env.material = "water";
  for (int k = 0; k < 8; ++k) {
    env.x.push_back(10.0 + 2.0 * k + 1.0);
    env.time.push_back(0.5 * k);
  }
  env.elevation = {nan, nan, 801.0, nan, 803.5, 802.0, nan, nan};
  v1::JobSummary js;
  putEnvelope(env, js);
  ASSERT_TRUE(js.has_envelope());
  const v1::SurfaceEnvelope& e = js.envelope();
  EXPECT_EQ(e.dx(), 2.0);
  EXPECT_EQ(e.merged(), 1);
  EXPECT_EQ(e.x_first(), 15.0);  // the centre of the first wet column
  EXPECT_EQ(e.material(), "water");
  ASSERT_EQ(e.elevation_size(), 4);  // columns 2 to 5, the dry one between kept
  EXPECT_EQ(e.elevation(0), 801.0);
  EXPECT_TRUE(std::isnan(e.elevation(1)));
  EXPECT_EQ(e.elevation(2), 803.5);
  EXPECT_EQ(e.time(2), 2.0);
  EXPECT_EQ(e.elevation(3), 802.0);

  // 25,000 wet columns: merged by 3 into 8,334, each the highest of its three.
  ResultFile::Envelope wide;
  wide.dx = 0.5;
  for (int k = 0; k < 25000; ++k) {
    wide.x.push_back(-100.0 + 0.5 * k + 0.25);
    wide.elevation.push_back(700.0 + (k % 7));
    wide.time.push_back(0.001 * k);
  }
  putEnvelope(wide, js);
  const v1::SurfaceEnvelope& m = js.envelope();
  EXPECT_EQ(m.merged(), 3);
  EXPECT_EQ(m.dx(), 1.5);
  EXPECT_EQ(m.x_first(), -100.0 + 0.75);  // the middle of the first three
  ASSERT_EQ(m.elevation_size(), 8334);
  for (int b = 0; b < m.elevation_size(); ++b) {
    double top = -1.0, when = -1.0;
    for (int k = 3 * b; k < std::min(3 * b + 3, 25000); ++k)
      if (wide.elevation[k] > top) {
        top = wide.elevation[k];
        when = wide.time[k];
      }
    ASSERT_EQ(m.elevation(b), top) << b;
    ASSERT_EQ(m.time(b), when) << b;
  }

  // All dry, or none: no envelope (the one before is cleared).
  ResultFile::Envelope dry = env;
  dry.elevation.assign(8, nan);
  putEnvelope(dry, js);
  EXPECT_FALSE(js.has_envelope());
  putEnvelope(ResultFile::Envelope{}, js);
  EXPECT_FALSE(js.has_envelope());
}

// A run's counts reach the job summary (local runs through runFields, batch
// jobs through their summary line, both through addRunFields): the fluid
// removed and the fluid the terrain guard put back.
TEST(JobSummary, CarriesTheRunsRemovedAndGroundReturnedParticles) {
  RunSummary sum;
  sum.steps = 12;
  sum.removed = 3;
  sum.ground_returns = 7;
  const v1::JobSummary run = runFields(sum);
  EXPECT_EQ(run.removed_particles(), 3);
  EXPECT_EQ(run.ground_returns(), 7);
  v1::JobSummary job;
  addRunFields(run, job);
  EXPECT_EQ(job.steps(), 12);
  EXPECT_EQ(job.removed_particles(), 3);
  EXPECT_EQ(job.ground_returns(), 7);
}

// A running job's maxima so far (Job.so_far) come from its whole log: kept
// as samples are appended, and after a restart (a new Store on the same
// file) read back from the log when the job is first read, before it logs a
// sample again. None for a job with no sample, or one that has ended.
TEST(Store, ARunningJobsMaximaSoFarComeFromItsWholeLog) {
  const std::string path = freshDb("so-far");
  auto runup = [](int k, double r) {
    v1::JobEvent ev = sample(k);
    ev.mutable_sample()->add_runup(r);
    return ev;
  };
  auto state = [](v1::JobState st) {
    v1::JobEvent ev;
    ev.mutable_state()->set_state(st);
    return ev;
  };
  std::string id;
  {
    Store store(path);
    id = newJob(store, "so-far");
    store.appendEvent(id, state(v1::RUNNING));
    EXPECT_FALSE(store.get(id)->so_far.has_value());  // no sample yet
    store.appendEvent(id, runup(1, 0.5));
    store.appendEvent(id, runup(2, 2.5));
    store.appendEvent(id, runup(3, 1.0));
    const auto so = store.get(id)->so_far;
    ASSERT_TRUE(so.has_value());
    EXPECT_EQ(so->max_runup(0), 2.5);
    EXPECT_EQ(so->max_runup_time(0), 2.0);
  }
  {
    Store store(path);  // the server restarted: nothing in memory
    auto so = store.get(id)->so_far;
    ASSERT_TRUE(so.has_value()) << "not read back from the log";
    EXPECT_EQ(so->max_runup(0), 2.5);
    EXPECT_EQ(so->max_runup_time(0), 2.0);
    store.appendEvent(id, runup(4, 3.0));  // one higher, then one that repeats a sample
    store.appendEvent(id, runup(3, 1.0));
    so = store.get(id)->so_far;
    EXPECT_EQ(so->max_runup(0), 3.0);
    EXPECT_EQ(so->max_runup_time(0), 4.0);
    store.appendEvent(id, state(v1::SUCCEEDED));
    EXPECT_FALSE(store.get(id)->so_far.has_value());
  }
}

}  // namespace
}  // namespace slidewave::server
