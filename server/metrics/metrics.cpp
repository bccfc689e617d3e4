#include "metrics/metrics.hpp"

namespace slidewave::server {

Metrics::Metrics(const std::string& address)
    : registry_(std::make_shared<prometheus::Registry>()),
      exposer_(std::make_unique<prometheus::Exposer>(address)) {
  jobs_ =
      &prometheus::BuildGauge().Name("slidewave_jobs").Help("Jobs by state").Register(*registry_);
  const prometheus::Histogram::BucketBoundaries wait = {0.01, 0.1, 1, 10, 60, 600, 3600, 36000};
  queue_wait_ = &prometheus::BuildHistogram()
                     .Name("slidewave_queue_wait_seconds")
                     .Help("Time from submission to start")
                     .Register(*registry_)
                     .Add({}, wait);
  duration_ = &prometheus::BuildHistogram()
                   .Name("slidewave_job_duration_seconds")
                   .Help("Wall time of a job run (one run per start)")
                   .Register(*registry_)
                   .Add({}, wait);
  particle_steps_ = &prometheus::BuildCounter()
                         .Name("slidewave_particle_steps_total")
                         .Help("Fluid particles times steps computed")
                         .Register(*registry_)
                         .Add({});
  rate_ = &prometheus::BuildGauge()
               .Name("slidewave_particle_steps_per_second")
               .Help("Particle-steps per second of the last finished run")
               .Register(*registry_)
               .Add({});
  room_ = &prometheus::BuildGauge()
               .Name("slidewave_waiting_for_room")
               .Help(
                   "1 while queued jobs wait for free space on the data directory, after a "
                   "full disk stopped a job")
               .Register(*registry_)
               .Add({});
  slurm_pending_ = &prometheus::BuildGauge()
                        .Name("slidewave_slurm_pending_jobs")
                        .Help(
                            "RUNNING jobs whose Slurm batch job Slurm has not started yet "
                            "(--executor slurm; Job.waiting says why)")
                        .Register(*registry_)
                        .Add({});
  // Wall time per step of the running jobs, one observation per job and
  // refresh (about a second of their run): where a machine's load or a job
  // crawling on a stiff step shows.
  step_ = &prometheus::BuildHistogram()
               .Name("slidewave_step_seconds")
               .Help("Wall time per time step of running jobs (mean over each second)")
               .Register(*registry_)
               .Add({}, prometheus::Histogram::BucketBoundaries{1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3,
                                                                1e-2, 3e-2, 0.1, 0.3, 1});
  exposer_->RegisterCollectable(registry_);
}

int Metrics::port() const {
  const auto ports = exposer_->GetListeningPorts();
  return ports.empty() ? 0 : ports.front();
}

void Metrics::jobStarted(double queue_wait_s) { queue_wait_->Observe(queue_wait_s); }

void Metrics::jobEnded(double duration_s, double particle_steps, double wall_s) {
  duration_->Observe(duration_s);
  particle_steps_->Increment(particle_steps);
  if (wall_s > 0) rate_->Set(particle_steps / wall_s);
}

void Metrics::refresh(Store& store, bool waiting_for_room, int pending_in_slurm) {
  room_->Set(waiting_for_room ? 1 : 0);
  slurm_pending_->Set(pending_in_slurm);
  std::map<std::string, std::pair<std::int64_t, double>> now;
  for (const auto& [id, p] : store.latestProgress()) {
    const auto before = last_progress_.find(id);
    // A job resumed from its checkpoint reports a step behind the last: no
    // observation until it has moved on from there.
    if (before != last_progress_.end() && p.step() > before->second.first &&
        p.wall_seconds() > before->second.second)
      step_->Observe((p.wall_seconds() - before->second.second) /
                     static_cast<double>(p.step() - before->second.first));
    now[id] = {p.step(), p.wall_seconds()};
  }
  last_progress_ = std::move(now);
  for (v1::JobState s : {v1::QUEUED, v1::RUNNING, v1::SUCCEEDED, v1::FAILED, v1::CANCELLED})
    jobs_->Add({{"state", v1::JobState_Name(s)}})
        .Set(static_cast<double>(store.jobsInState(s).size()));
}

}  // namespace slidewave::server
