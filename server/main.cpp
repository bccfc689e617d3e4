// slidewave-server: the simulation service (gRPC), with a durable job queue.
#include <fcntl.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <omp.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <thread>

#include "api/service.hpp"
#include "core/build_info.hpp"
#include "jobs/slurm.hpp"

namespace {

std::atomic<bool> g_stop{false};
void onSignal(int) { g_stop = true; }
std::atomic<bool> g_reload{false};
void onHangup(int) { g_reload = true; }

const char* kUsage =
    "usage: slidewave-server [options]\n"
    "\n"
    "Runs the slidewave simulation service (gRPC slidewave.v1.SimulationService, with\n"
    "grpc.health.v1.Health and server reflection). Jobs and their events are kept in\n"
    "DATA/jobs.db (SQLite, WAL) and results in DATA/jobs/<id>/result.h5; after a crash or\n"
    "restart queued jobs stay queued and running jobs resume from their last checkpoint\n"
    "(under --executor slurm, the server follows their batch jobs again).\n"
    "SIGTERM or SIGINT drains: health NOT_SERVING, running jobs checkpoint and are\n"
    "re-queued (batch jobs of --executor slurm run on, for the next server), then the\n"
    "server exits. SIGHUP reads the --tokens file again (a file that does not load\n"
    "leaves the tokens as they were); jobs go on.\n"
    "\n"
    "  --listen ADDR            address to listen on (default 127.0.0.1:50051; port 0 picks\n"
    "                           a free port, printed on startup)\n"
    "  --data DIR               data directory (default ./slidewave-data); one server per\n"
    "                           directory (DIR/server.lock)\n"
    "  --slots N                jobs running at once (default 1)\n"
    "  --threads-per-job N      OpenMP threads per job (default: the cores, or\n"
    "                           OMP_NUM_THREADS where set, divided among the jobs running\n"
    "                           now, re-divided as jobs start and end)\n"
    "  --tokens FILE            bearer tokens, one 'TOKEN PRINCIPAL' per line; without it\n"
    "                           the server accepts loopback addresses only; SIGHUP\n"
    "                           reads it again\n"
    "  --metrics ADDR           Prometheus metrics at http://ADDR/metrics (default\n"
    "                           127.0.0.1:9464; port 0 picks a free port; 'off' disables)\n"
    "  --tls-cert FILE          PEM certificate chain: serve TLS (with --tls-key)\n"
    "  --tls-key FILE           PEM private key of --tls-cert\n"
    "  --max-particles N        largest job, in particles (default 5000000)\n"
    "  --max-duration S         longest simulated duration, s (default 100000)\n"
    "  --max-steps N            most time steps a job may need at least (eq. (10) with\n"
    "                           the fluid at rest; default 100000000)\n"
    "  --max-result-mb N        largest estimated result file, MB (default 10000)\n"
    "  --max-queued N           queued jobs per client (default 100)\n"
    "  --executor KIND          where jobs run: 'local' (default, in this process) or\n"
    "                           'slurm' (each job a Slurm batch job running slidewave-run;\n"
    "                           --slots batch jobs at once; DATA must be on a file system\n"
    "                           the nodes share; see docs/service.md)\n"
    "  --slurm-runner PATH      slidewave-run as the nodes see it (default: the one beside\n"
    "                           this slidewave-server)\n"
    "  --slurm-partition P      sbatch --partition (default: the cluster's default)\n"
    "  --slurm-cpus N           sbatch --cpus-per-task and the runner's threads (default:\n"
    "                           Slurm's default; the runner uses the cores it sees)\n"
    "  --slurm-time T           sbatch --time, e.g. 2:00:00 (default: the partition's)\n"
    "  --slurm-commands DIR     take sbatch, squeue and scancel from DIR (default: PATH)\n"
    "  --version                print the build (version, git commit) and exit\n"
    "  -h, --help               this text\n";

// An exclusive flock on DATA/server.lock for the life of the server; the
// file holds the pid of the holder, for the message a second server prints.
class DataLock {
 public:
  explicit DataLock(const std::string& data) {
    const std::string path = data + "/server.lock";
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw std::runtime_error("cannot open " + path + ": " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      char buf[32] = {};
      const ssize_t got = ::pread(fd_, buf, sizeof buf - 1, 0);
      const std::string pid = got > 0 ? std::string(buf, static_cast<std::size_t>(got)) : "?";
      ::close(fd_);
      throw std::runtime_error(data + " is in use by another slidewave-server (pid " +
                               pid.substr(0, pid.find('\n')) + "); one server per --data");
    }
    // The pid is only for that message; the lock is what counts.
    const std::string pid = std::to_string(::getpid()) + "\n";
    const bool noted = ::ftruncate(fd_, 0) == 0 &&
                       ::pwrite(fd_, pid.data(), pid.size(), 0) == static_cast<ssize_t>(pid.size());
    (void)noted;
  }
  ~DataLock() { ::close(fd_); }
  DataLock(const DataLock&) = delete;
  DataLock& operator=(const DataLock&) = delete;

 private:
  int fd_ = -1;
};

// The port after the address's last ':' is an integer in [0, 65535] (0: any
// free port). gRPC would take 99999 as 99999 mod 65536 = 34463 and listen
// there without a word.
bool hasValidPort(const std::string& addr) {
  const std::size_t colon = addr.rfind(':');
  if (colon == std::string::npos || colon + 1 == addr.size() || addr.size() - colon > 6)
    return false;
  long port = 0;
  for (std::size_t i = colon + 1; i < addr.size(); ++i) {
    if (addr[i] < '0' || addr[i] > '9') return false;
    port = port * 10 + (addr[i] - '0');
  }
  return port <= 65535;
}

bool isLoopback(const std::string& addr) {
  return addr.rfind("127.", 0) == 0 || addr.rfind("localhost:", 0) == 0 ||
         addr.rfind("[::1]:", 0) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string listen = "127.0.0.1:50051", data = "slidewave-data", tokens_path, tls_cert, tls_key;
  std::string metrics_addr = "127.0.0.1:9464";
  slidewave::server::ServiceLimits limits;
  slidewave::server::SchedulerOptions sched;
  std::string slurm_commands;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (a == "--version") {
      std::printf("slidewave-server %s\n", slidewave::buildId());
      return 0;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "slidewave-server: %s needs a value\n%s", a.c_str(), kUsage);
      return 2;
    }
    const std::string v = argv[++i];
    auto number = [&](double lo, double hi) {
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (*end != '\0' || !(x >= lo && x <= hi)) {
        std::fprintf(stderr, "slidewave-server: %s is '%s', must be a number in [%g, %g]\n",
                     a.c_str(), v.c_str(), lo, hi);
        std::exit(2);
      }
      return x;
    };
    if (a == "--listen") {
      listen = v;
    } else if (a == "--data") {
      data = v;
    } else if (a == "--slots") {
      sched.slots = static_cast<int>(number(1, 256));
    } else if (a == "--threads-per-job") {
      sched.threads_per_job = static_cast<int>(number(1, 1024));
    } else if (a == "--tokens") {
      tokens_path = v;
    } else if (a == "--metrics") {
      metrics_addr = v;
    } else if (a == "--tls-cert") {
      tls_cert = v;
    } else if (a == "--tls-key") {
      tls_key = v;
    } else if (a == "--max-particles") {
      limits.scenario.max_particles = number(1, 1e9);
    } else if (a == "--max-duration") {
      limits.scenario.max_duration_s = number(1e-6, 1e9);
    } else if (a == "--max-steps") {
      limits.scenario.max_steps = number(1, 1e15);
    } else if (a == "--max-result-mb") {
      limits.max_result_bytes = number(1, 1e9) * 1e6;
    } else if (a == "--max-queued") {
      limits.max_queued_per_principal = static_cast<int>(number(1, 1e6));
    } else if (a == "--executor") {
      if (v != "local" && v != "slurm") {
        std::fprintf(stderr, "slidewave-server: --executor is '%s', must be local or slurm\n",
                     v.c_str());
        return 2;
      }
      sched.slurm.enabled = v == "slurm";
    } else if (a == "--slurm-runner") {
      sched.slurm.runner = v;
    } else if (a == "--slurm-partition") {
      sched.slurm.partition = v;
    } else if (a == "--slurm-cpus") {
      sched.slurm.cpus_per_task = static_cast<int>(number(1, 1024));
    } else if (a == "--slurm-time") {
      sched.slurm.time_limit = v;
    } else if (a == "--slurm-commands") {
      slurm_commands = v;
    } else {
      std::fprintf(stderr, "slidewave-server: unknown option %s\n%s", a.c_str(), kUsage);
      return 2;
    }
  }
  for (const auto& [flag, addr] : {std::pair<const char*, const std::string&>{"--listen", listen},
                                   {"--metrics", metrics_addr}}) {
    if (std::string(flag) == "--metrics" && addr == "off") continue;
    if (!hasValidPort(addr)) {
      std::fprintf(stderr,
                   "slidewave-server: %s is '%s', must be HOST:PORT with PORT an integer in "
                   "[0, 65535] (0: any free port)\n",
                   flag, addr.c_str());
      return 2;
    }
  }
  try {
    slidewave::server::Tokens tokens;
    if (!tokens_path.empty()) tokens = slidewave::server::Tokens::load(tokens_path);
    if (!tokens.enabled() && !isLoopback(listen)) {
      std::fprintf(stderr,
                   "slidewave-server: without --tokens the server listens on loopback only; "
                   "'%s' is not a loopback address\n",
                   listen.c_str());
      return 2;
    }
    if (sched.slurm.enabled) {
      auto& sl = sched.slurm;
      if (!slurm_commands.empty()) {
        sl.sbatch = slurm_commands + "/sbatch";
        sl.squeue = slurm_commands + "/squeue";
        sl.scancel = slurm_commands + "/scancel";
      }
      if (sl.runner.empty())
        sl.runner =
            (std::filesystem::read_symlink("/proc/self/exe").parent_path() / "slidewave-run")
                .string();
      if (::access(sl.runner.c_str(), X_OK) != 0) {
        std::fprintf(stderr, "slidewave-server: --slurm-runner: %s is not an executable file\n",
                     sl.runner.c_str());
        return 2;
      }
      std::string out;
      if (slidewave::server::runCommand({sl.sbatch, "--version"}, out) != 0) {
        std::fprintf(stderr, "slidewave-server: --executor slurm: '%s --version' failed: %s\n",
                     sl.sbatch.c_str(), out.c_str());
        return 2;
      }
      // The nodes see the same paths: the job directories must be absolute.
      data = std::filesystem::absolute(data).lexically_normal().string();
    }
    std::filesystem::create_directories(data + "/jobs");
    // One server per data directory: a second one would run the same queued
    // jobs into the same result files. The lock goes with the process, also
    // on kill -9.
    const DataLock lock(data);
    slidewave::server::Store store(data + "/jobs.db");
    slidewave::server::EventHub hub;
    sched.jobs_dir = data + "/jobs";
    std::unique_ptr<slidewave::server::Metrics> metrics;
    if (metrics_addr != "off") {
      metrics = std::make_unique<slidewave::server::Metrics>(metrics_addr);
      sched.metrics = metrics.get();
    }
    // A job left running on Slurm by an earlier server must not run here too
    // (two runs into one result file): its batch job may still be running.
    if (!sched.slurm.enabled) {
      for (const auto state : {slidewave::v1::RUNNING, slidewave::v1::QUEUED})
        for (const std::string& id : store.jobsInState(state))
          if (std::filesystem::exists(sched.jobs_dir + "/" + id + "/slurm.job")) {
            std::fprintf(stderr,
                         "slidewave-server: job %s of %s was started on Slurm (%s/%s/slurm.job) "
                         "and has not ended; start the server with --executor slurm\n",
                         id.c_str(), data.c_str(), sched.jobs_dir.c_str(), id.c_str());
            return 2;
          }
    }
    slidewave::server::Scheduler scheduler(store, hub, sched);
    slidewave::server::SimulationServiceImpl service(store, scheduler, hub, tokens, limits);

    grpc::EnableDefaultHealthCheckService(true);
    grpc::reflection::InitProtoReflectionServerBuilderPlugin();
    grpc::ServerBuilder builder;
    int port = 0;
    std::shared_ptr<grpc::ServerCredentials> creds = grpc::InsecureServerCredentials();
    if (tls_cert.empty() != tls_key.empty()) {
      std::fprintf(stderr, "slidewave-server: --tls-cert and --tls-key go together\n");
      return 2;
    }
    if (!tls_cert.empty()) {
      auto slurp = [](const std::string& path) {
        std::ifstream in(path);
        if (!in) throw std::runtime_error("cannot read " + path);
        return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      };
      grpc::SslServerCredentialsOptions opts;
      opts.pem_key_cert_pairs.push_back({slurp(tls_key), slurp(tls_cert)});
      creds = grpc::SslServerCredentials(opts);
    }
    builder.AddListeningPort(listen, creds, &port);
    builder.RegisterService(&service);
    builder.SetMaxReceiveMessageSize(16 << 20);
    // Keepalive: a watch of a job that says nothing for long (queued, pending
    // in Slurm) must not hang on a connection a NAT or firewall dropped
    // silently. The server pings a silent client every minute (a dead one
    // frees its stream's thread), and takes the client's pings (slidewave's
    // client pings every minute too; see client.py) as often as every 20 s.
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS, 60 * 1000);
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS, 20 * 1000);
    builder.AddChannelArgument(GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS, 20 * 1000);
    builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
    std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
    if (!server || port == 0) {
      std::fprintf(stderr, "slidewave-server: cannot listen on %s\n", listen.c_str());
      return 1;
    }
    server->GetHealthCheckService()->SetServingStatus(true);
    scheduler.start();
    std::signal(SIGTERM, onSignal);
    std::signal(SIGINT, onSignal);
    std::signal(SIGHUP, onHangup);  // re-read --tokens (before 2026-12-24 it ended the server)
    const std::string host = listen.substr(0, listen.rfind(':'));
    std::printf("slidewave-server: listening on %s:%d%s, metrics %s, data in %s\n", host.c_str(),
                port, tls_cert.empty() ? "" : " (TLS)",
                metrics ? ("on port " + std::to_string(metrics->port())).c_str() : "off",
                data.c_str());
    std::fflush(stdout);
    // What the log's reader needs to know of this server (GetServerInfo tells clients).
    const std::string limited =
        scheduler.threads() < scheduler.cores()
            ? " (jobs share " + std::to_string(scheduler.threads()) + ": OMP_NUM_THREADS)"
            : "";
    std::fprintf(stderr, "slidewave-server: build %s, jobs %s, %d at a time, %d cores%s%s\n",
                 slidewave::buildId(),
                 scheduler.onSlurm() ? "as Slurm batch jobs" : "in this process", scheduler.slots(),
                 scheduler.cores(), limited.c_str(), tokens.enabled() ? ", tokens required" : "");
    for (int tick = 0; !g_stop; ++tick) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (metrics && tick % 10 == 0)
        metrics->refresh(store, scheduler.waitingForRoom(), scheduler.pendingInSlurm());
      if (g_reload.exchange(false)) {
        // New tokens without a restart (running jobs go on); a file that does
        // not load changes nothing, and says why.
        if (tokens_path.empty()) {
          std::fprintf(stderr, "slidewave-server: SIGHUP: no --tokens file to read again\n");
        } else {
          try {
            slidewave::server::Tokens fresh = slidewave::server::Tokens::load(tokens_path);
            const std::size_t n = fresh.size();
            tokens.replaceWith(std::move(fresh));
            std::fprintf(stderr, "slidewave-server: SIGHUP: %zu token%s read again from %s\n", n,
                         n == 1 ? "" : "s", tokens_path.c_str());
          } catch (const std::exception& e) {
            std::fprintf(stderr,
                         "slidewave-server: SIGHUP: the tokens stay as they were (%zu): %s\n",
                         tokens.size(), e.what());
          }
        }
      }
    }

    std::printf("slidewave-server: draining\n");
    std::fflush(stdout);
    server->GetHealthCheckService()->SetServingStatus(false);
    service.beginShutdown();
    scheduler.drain();
    server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(5));
    std::printf("slidewave-server: stopped\n");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "slidewave-server: %s\n", e.what());
    return 1;
  }
}
