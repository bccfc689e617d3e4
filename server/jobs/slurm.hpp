#pragma once
// The Slurm executor (DESIGN.md's scale-out): a job runs as `slidewave-run
// scenario.json --out result.h5 --events events.jsonl` in a Slurm batch job,
// submitted with sbatch; the server follows the events file (a shared file
// system between the server and the nodes is assumed, as on most clusters)
// and puts its lines into the job's event log.
//
// Durable like the in-process executor: the Slurm job id is kept in the
// job's directory (slurm.job), so a server that restarts re-attaches to a
// batch job that is still running instead of starting another; a batch job
// that ended without its final state line (node failure, time limit, kill)
// is submitted again and resumes from its checkpoint (up to max_attempts).
// Events are told apart by their step (samples, progress) and index
// (snapshots): lines already in the log are not added twice. slurm.job also
// keeps, every 30 s, how far the events file is in the log, so a server that
// re-attaches reads on from there rather than from the batch job's start.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "jobs/store.hpp"

namespace slidewave::server {

struct SlurmOptions {
  bool enabled = false;
  std::string sbatch = "sbatch", squeue = "squeue", scancel = "scancel";
  std::string runner;      // slidewave-run, as the nodes see it
  std::string partition;   // empty: the cluster's default
  int cpus_per_task = 0;   // 0: Slurm's default, the runner uses every core it sees
  std::string time_limit;  // sbatch --time; empty: the partition's default
  double poll_seconds = 1.0;
  int max_attempts = 3;  // batch jobs per server job that end without a state
  // How often the position of the last line in the log is kept in slurm.job,
  // where a re-attaching server starts reading.
  double offset_save_seconds = 30.0;
};

struct SlurmOutcome {
  bool detached = false;  // the server is stopping: the batch job runs on
  // QUEUED: the batch job stopped for a full disk before a write (the
  // runner's QUEUED state line); the job goes back to the queue and its next
  // batch job resumes from the result file's checkpoint.
  v1::JobState state = v1::FAILED;
  std::string reason;
  // With QUEUED: the batch job ended without its last lines while the data
  // directory had under 1 MiB free (the runner could not say why): taken for
  // a full disk rather than for a lost node (no attempt counted).
  bool died_on_a_full_disk = false;
  // The last runner's summary line (steps, times, particles), with
  // wall_seconds the sum over every batch job of the job that wrote one.
  v1::JobSummary run;
};

// Records in a job's directory that its cancel was asked for (read by the
// SlurmJob following it, also in a later server).
void markCancelRequested(const std::string& dir);

// Runs argv (argv[0] looked up on PATH), no shell; returns the exit status
// (-1: could not start) with stdout and stderr in `out`.
int runCommand(const std::vector<std::string>& argv, std::string& out);

// The states of the batch jobs a server follows, from one `squeue -j
// ID,ID,...` for all of them: a caller gets the answer of a call that began
// at most `max_age` seconds ago, or runs one for every batch job asked about
// in the last minute (and waits while another thread's call runs). So the
// controller sees one squeue per poll interval however many jobs the server
// follows, where each job's own call made it one per job.
//
// The same call gives each batch job's Slurm state and reason (`%T %r`), so
// that a server job whose batch job Slurm has not started yet can say why
// (Job.waiting): `follow` names the batch job of a server job, `waiting` is
// the reason from the last answer, with no call of its own.
class SlurmQueue {
 public:
  enum class Alive { kYes, kNo, kUnknown };
  explicit SlurmQueue(std::string squeue, double max_age = 1.5);
  Alive state(const std::string& batch);
  // Server job `job` is followed as batch job `batch` (again on each new
  // batch job); `forget` when its follower returns.
  void follow(const std::string& job, const std::string& batch);
  void forget(const std::string& job);
  // Why server job `job`'s batch job has not started, as of the last squeue
  // answer ("" unless Slurm lists it PENDING): its id, how long it has been
  // pending, Slurm's reason code and what the code means.
  std::string waiting(const std::string& job);
  // The same job's Slurm reason as squeue gave it ("" unless PENDING).
  std::string pendingReason(const std::string& job);
  // The server jobs whose batch job Slurm lists PENDING.
  int pending();

 private:
  using Clock = std::chrono::steady_clock;
  struct Answer {
    Alive alive = Alive::kNo;  // not listed: left the queue
    std::string state, reason;
  };
  const std::string squeue_;
  const Clock::duration max_age_;
  std::mutex mu_;
  std::condition_variable done_;
  bool running_ = false;
  std::map<std::string, Clock::time_point> asked_;  // batch id: last asked
  std::map<std::string, Answer> answer_;            // of the last call, for the ids it asked
  Clock::time_point answered_{};                    // when the last call began
  std::map<std::string, std::string> follows_;      // server job: its batch job
  std::map<std::string, Clock::time_point> pending_since_;  // batch job: first seen PENDING
};

// What a Slurm reason for a pending job (its code, maybe with details after
// it) means, in a few words ("" for a code not known here); from Slurm's "Job
// Reason Codes".
std::string slurmReasonText(const std::string& reason);
// Whether that reason does not clear by itself (PartitionTimeLimit,
// BadConstraints, a partition down, ...): the server logs it, since only an
// administrator (or new --slurm-* options) helps.
bool slurmReasonNeedsAnAdmin(const std::string& reason);

class SlurmJob {
 public:
  SlurmJob(const SlurmOptions& opts, SlurmQueue& queue, Store& store, std::string dir,
           std::string id);
  // Submits the job, or re-attaches to the batch job of an earlier server,
  // and follows it to its end. `cancel` set: scancel, then follow to the
  // end. `detach()` true: return at once, leaving the batch job running.
  SlurmOutcome run(const v1::Scenario& scenario, const std::atomic<bool>& cancel,
                   const std::function<bool()>& detach);

 private:
  using Alive = SlurmQueue::Alive;
  bool submit(const v1::Scenario& scenario, std::string& why);
  Alive alive();
  // Reads the complete lines added since offset_; true once the state line came.
  bool readEvents(SlurmOutcome& out);
  // Commits the events read so far and records offset_ in slurm.job.
  void saveReadOffset();
  void lastKeys();  // the newest step / index already in the log
  std::string tail(const std::string& file) const;
  // out.run's wall_seconds: the sum over every summary line of events.jsonl
  // (the batch jobs a resubmission or an earlier server followed, too).
  void sumWallSeconds(SlurmOutcome& out) const;

  const SlurmOptions& opts_;
  SlurmQueue& queue_;
  Store& store_;
  std::string dir_, id_;
  std::string batch_;            // Slurm job id
  long long offset_ = 0;         // of the next line to read in events.jsonl
  long long saved_offset_ = -1;  // the offset in slurm.job
  int attempts_ = 0;
  long long last_progress_ = -1, last_sample_ = -1, last_snapshot_ = -1;
  std::string stuck_said_;  // the batch job whose reason that needs an admin was logged
};

}  // namespace slidewave::server
