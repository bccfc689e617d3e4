#pragma once
// Prometheus metrics for operators (text format over HTTP, prometheus-cpp):
// jobs by state, queue wait, job duration, step time, particle-steps per second.
#include <prometheus/counter.h>
#include <prometheus/exposer.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "jobs/store.hpp"

namespace slidewave::server {

class Metrics {
 public:
  // Serves /metrics on `address` ("127.0.0.1:9464"; port 0 picks a free one).
  explicit Metrics(const std::string& address);
  int port() const;

  void jobStarted(double queue_wait_s);
  void jobEnded(double duration_s, double particle_steps, double wall_s);
  // Refreshes the per-state job gauges from the store, whether queued jobs
  // wait for room on the data directory (Scheduler::waitingForRoom) and how
  // many running jobs Slurm has not started (Scheduler::pendingInSlurm), and
  // observes each running job's wall time per step since the last refresh
  // (from its latest progress event). Called from one thread.
  void refresh(Store& store, bool waiting_for_room, int pending_in_slurm = 0);

 private:
  std::shared_ptr<prometheus::Registry> registry_;
  std::unique_ptr<prometheus::Exposer> exposer_;
  prometheus::Family<prometheus::Gauge>* jobs_ = nullptr;
  prometheus::Histogram* queue_wait_ = nullptr;
  prometheus::Histogram* duration_ = nullptr;
  prometheus::Counter* particle_steps_ = nullptr;
  prometheus::Gauge* rate_ = nullptr;
  prometheus::Gauge* room_ = nullptr;
  prometheus::Gauge* slurm_pending_ = nullptr;
  prometheus::Histogram* step_ = nullptr;
  // Each running job's step and wall time at the last refresh: the next
  // refresh observes the wall time per step between the two.
  std::map<std::string, std::pair<std::int64_t, double>> last_progress_;
};

}  // namespace slidewave::server
