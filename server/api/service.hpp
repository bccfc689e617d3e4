#pragma once
// The gRPC face of the job store and scheduler (slidewave.v1.SimulationService).
// Handlers validate everything they are given and answer with a status code;
// nothing a client sends can stop the server.
#include <atomic>
#include <chrono>
#include <string>
#include <vector>

#include "auth/tokens.hpp"
#include "jobs/scheduler.hpp"
#include "jobs/store.hpp"
#include "scenario/scenario.hpp"
#include "slidewave/v1/service.grpc.pb.h"

namespace slidewave::server {

struct ServiceLimits {
  scenario::Limits scenario;
  int max_queued_per_principal = 100;
  int max_snapshots = 2000;
  double max_result_bytes = 1e10;  // estimated HDF5 result size
};

class SimulationServiceImpl final : public v1::SimulationService::Service {
 public:
  SimulationServiceImpl(Store& store, Scheduler& scheduler, EventHub& hub, const Tokens& tokens,
                        ServiceLimits limits);
  void beginShutdown() { shutting_down_ = true; }

  grpc::Status SubmitJob(grpc::ServerContext*, const v1::SubmitJobRequest*, v1::Job*) override;
  grpc::Status ValidateScenario(grpc::ServerContext*, const v1::ValidateScenarioRequest*,
                                v1::ValidateScenarioResponse*) override;
  grpc::Status GetJob(grpc::ServerContext*, const v1::GetJobRequest*, v1::Job*) override;
  grpc::Status ListJobs(grpc::ServerContext*, const v1::ListJobsRequest*,
                        v1::ListJobsResponse*) override;
  grpc::Status CancelJob(grpc::ServerContext*, const v1::CancelJobRequest*, v1::Job*) override;
  grpc::Status DeleteJob(grpc::ServerContext*, const v1::DeleteJobRequest*,
                         v1::DeleteJobResponse*) override;
  grpc::Status WatchJob(grpc::ServerContext*, const v1::WatchJobRequest*,
                        grpc::ServerWriter<v1::JobEvent>*) override;
  grpc::Status DownloadResult(grpc::ServerContext*, const v1::DownloadResultRequest*,
                              grpc::ServerWriter<v1::DataChunk>*) override;
  grpc::Status GetSnapshot(grpc::ServerContext*, const v1::GetSnapshotRequest*,
                           grpc::ServerWriter<v1::SnapshotChunk>*) override;
  grpc::Status GetServerInfo(grpc::ServerContext*, const v1::GetServerInfoRequest*,
                             v1::ServerInfo*) override;

 private:
  grpc::Status authenticate(grpc::ServerContext* ctx, std::string& principal) const;
  // The caller's job, or NOT_FOUND (also for another principal's job, so
  // that ids of others' jobs are not even confirmed).
  grpc::Status ownJob(grpc::ServerContext* ctx, const std::string& id, JobRecord& rec) const;
  // The record as the API gives it, with what the scheduler knows of why it waits.
  // `queue`: Store::queueOrder(), when the caller has it (ListJobs).
  v1::Job jobProto(const JobRecord& rec, const std::vector<std::string>* queue = nullptr);

  Store& store_;
  Scheduler& scheduler_;
  EventHub& hub_;
  const Tokens& tokens_;
  ServiceLimits limits_;
  std::atomic<bool> shutting_down_{false};
  const std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
};

}  // namespace slidewave::server
