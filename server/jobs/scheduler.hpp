#pragma once
// Runs queued jobs in-process (or as Slurm batch jobs): a fixed number of slots, FIFO within
// priority, one solver per slot with its own OpenMP thread count (by default
// the cores divided among the running jobs, adjusted between steps). Every
// event of a job goes to the store first and then wakes the watchers.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/case.hpp"
#include "jobs/slurm.hpp"
#include "jobs/store.hpp"
#include "metrics/metrics.hpp"

namespace slidewave::server {

// Wakes watchers when any job has a new event; they re-read the store.
class EventHub {
 public:
  void notify();
  // Waits until an event newer than `seen` arrives or the timeout passes;
  // returns the current generation.
  std::uint64_t wait(std::uint64_t seen, int timeout_ms);
  std::uint64_t generation();

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::uint64_t gen_ = 0;
};

struct SchedulerOptions {
  std::string jobs_dir;  // results: jobs_dir/<job id>/result.h5
  int slots = 1;         // jobs running at once
  // OpenMP threads per job; 0: the cores shared among the jobs running now,
  // re-divided as jobs start and end (a lone job gets every core).
  int threads_per_job = 0;
  Metrics* metrics = nullptr;  // optional
  // enabled: jobs run as Slurm batch jobs (jobs/slurm.hpp), `slots` of them
  // at once; else in this process.
  SlurmOptions slurm;
};

class Scheduler {
 public:
  Scheduler(Store& store, EventHub& hub, SchedulerOptions opts);
  ~Scheduler();

  // Re-queues jobs left RUNNING by a previous process (they resume from
  // their checkpoint) and starts the workers.
  void start();
  void wake();
  // QUEUED: cancelled at once. RUNNING: asked to stop (within a second),
  // partial results kept. Returns the job's state after the call.
  v1::JobState cancel(const std::string& id);
  // Stops every running job with a checkpoint, re-queues it, stops workers.
  void drain();

  std::string resultPath(const std::string& id) const;
  // Why a job is held back, for Job.waiting: a QUEUED job while the data
  // directory lacks the room a job stopped by a full disk needs, or while the
  // back-off after such a stop runs; a RUNNING job whose end the store cannot
  // record yet, or (--executor slurm) whose batch job Slurm lists PENDING,
  // with Slurm's reason. Empty otherwise.
  std::string waiting(const JobRecord& rec);
  // Whether queued jobs wait for room on the data directory now (a metric).
  bool waitingForRoom();
  // RUNNING jobs whose batch job Slurm has not started (a metric; 0 without Slurm).
  int pendingInSlurm();
  // Why queued jobs are held back now (Job.waiting of a QUEUED job; "" when nothing holds them).
  std::string queueWaiting();
  // What the server runs jobs with (GetServerInfo).
  int slots() const { return opts_.slots; }
  bool onSlurm() const { return opts_.slurm.enabled; }
  int cores() const { return cores_; }
  // The threads the jobs share: the cores, or OMP_NUM_THREADS where it is set lower.
  int threads() const { return threads_; }
  const std::string& jobsDir() const { return opts_.jobs_dir; }
  // The threads a running job should use now (SchedulerOptions::threads_per_job).
  int threadsPerJob() const;

 private:
  void stopWorkers();  // asks running jobs to stop, joins the workers
  void worker(int slot);
  void runJob(const JobRecord& rec);
  // A job that continues another (continue_job): that job's samples and
  // snapshot notices into its log and a copy of its result as its own, each
  // once (a server stopped halfway finds what it did).
  void startFromTheJobItContinues(const JobRecord& rec);
  // spec: the job's translated scenario (its duration, the front's way).
  void runOnSlurm(const JobRecord& rec, const Case& spec, const std::atomic<bool>& cancel);
  // The envelope a batch job wrote into the job's result file, into `js`.
  void envelopeOfBatchJob(const std::string& id, v1::JobSummary& js);
  void recordEnd(const std::string& id, v1::JobState state, const std::string& reason,
                 const v1::JobSummary* summary = nullptr);
  static void storeTrouble(const std::string& what);  // logs a failed store write
  // A job stopped because the store or its result file could not be written
  // (`which`; a full disk) goes back to the queue, and no worker takes a job
  // before the back-off has passed: `delay` (5 s; 30 s for a batch job),
  // doubled for each such stop in a row up to 5 min, and until the data
  // directory has the `need` bytes the failed write asked for (where known)
  // plus 1 MiB for the store. A job that ends otherwise resets the back-off.
  void requeueAfterDiskTrouble(const std::string& id, const std::string& which,
                               const std::string& what, std::chrono::seconds delay,
                               std::uint64_t need = 0);
  // With mu_ held: whether a worker may take a job now as far as room on the
  // data directory goes (checks it, logs when the answer changes).
  bool roomToStartLocked();
  // A job ran to its end (not stopped by a full disk): the back-off restarts.
  void diskWorked();
  // Called in a catch block: a full job store or result file requeues the job
  // (requeueAfterDiskTrouble) and gives true; with `copy_failed`, so does a
  // full disk met copying a file (said as `copy_failed`). Else false and
  // `what` is the error's message, for the job's failure.
  bool requeuedForRoom(const std::string& id, std::string& what, const char* copy_failed = nullptr);

  Store& store_;
  EventHub& hub_;
  SchedulerOptions opts_;
  SlurmQueue slurm_queue_;  // one squeue for all the batch jobs followed
  std::mutex mu_;
  std::condition_variable cv_;
  std::atomic<bool> stopping_{false};  // set under mu_; the Slurm follower reads it without
  std::atomic<bool> draining_{false};
  std::chrono::steady_clock::time_point store_retry_at_{};  // under mu_
  // Under mu_: after a full disk stopped a job, the free bytes the data
  // directory needs before a job starts (0: none asked), whether the last
  // check found less (and how much), the stops in a row and the last one's
  // words; the jobs whose end the store could not record yet, with its error.
  std::uint64_t room_wanted_ = 0;
  bool room_short_ = false;
  std::uint64_t room_free_ = 0;
  int disk_stops_ = 0;
  std::string disk_stop_;
  std::map<std::string, std::string> unrecorded_;
  std::map<std::string, std::shared_ptr<std::atomic<bool>>> running_;
  std::atomic<int> running_count_{0};  // running_.size(), read without the lock
  int cores_ = 1;
  int threads_ = 1;
  std::vector<std::thread> workers_;
};

}  // namespace slidewave::server
