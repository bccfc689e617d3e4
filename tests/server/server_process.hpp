#pragma once
// A real slidewave-server on 127.0.0.1 for the integration tests: started
// with a free port (--listen 127.0.0.1:0) and a temporary data directory.
#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "slidewave/v1/service.grpc.pb.h"

namespace slidewave::testing {

class ServerProcess {
 public:
  explicit ServerProcess(std::string data_dir, std::vector<std::string> extra = {},
                         std::shared_ptr<grpc::ChannelCredentials> creds = nullptr,
                         std::vector<std::string> env = {})
      : data_(std::move(data_dir)),
        extra_(std::move(extra)),
        creds_(std::move(creds)),
        env_(std::move(env)) {
    start();
  }
  ~ServerProcess() { stop(SIGKILL); }

  void start() {
    int fds[2];
    if (pipe(fds) != 0) throw std::runtime_error("pipe");
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fds[1], STDOUT_FILENO);
      close(fds[0]);
      for (std::string& e : env_) putenv(e.data());  // NAME=VALUE
      if (file_size_limit_ > 0) {
        // A full disk, for one process: writes past the limit fail (EFBIG)
        // instead of raising SIGXFSZ, which would end the process.
        // The hard limit stays, so that the test may raise the soft one later.
        rlimit lim{};
        getrlimit(RLIMIT_FSIZE, &lim);
        lim.rlim_cur = file_size_limit_;
        setrlimit(RLIMIT_FSIZE, &lim);
        ::signal(SIGXFSZ, SIG_IGN);
      }
      std::vector<std::string> args = {SLIDEWAVE_SERVER_BIN, "--listen", "127.0.0.1:0", "--metrics",
                                       "127.0.0.1:0",        "--data",   data_};
      args.insert(args.end(), extra_.begin(), extra_.end());
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(fds[1]);
    // First line: "slidewave-server: listening on 127.0.0.1:PORT, ..."
    std::string line;
    char c;
    while (read(fds[0], &c, 1) == 1 && c != '\n') line += c;
    out_fd_ = fds[0];
    const auto colon = line.find("127.0.0.1:");
    if (colon == std::string::npos) throw std::runtime_error("server did not start: " + line);
    port_ = std::stoi(line.substr(colon + 10));
    const auto m = line.find("metrics on port ");
    metrics_port_ = m == std::string::npos ? 0 : std::stoi(line.substr(m + 16));
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(port_),
                                   creds_ ? creds_ : grpc::InsecureChannelCredentials());
    stub_ = v1::SimulationService::NewStub(channel_);
  }

  // SIGKILL: a crash; SIGTERM: a drain. Returns the exit status.
  int stop(int sig) {
    if (pid_ <= 0) return 0;
    kill(pid_, sig);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    if (out_fd_ >= 0) close(out_fd_);
    out_fd_ = -1;
    return status;
  }
  void restart() {
    stop(SIGKILL);
    start();
  }
  // Waits up to `seconds` for the server to end by itself; its wait status,
  // or -1 if it is still running.
  int waitExit(double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (pid_ > 0) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        if (out_fd_ >= 0) close(out_fd_);
        out_fd_ = -1;
        return status;
      }
      if (std::chrono::steady_clock::now() > end) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return 0;
  }
  // Environment entries (NAME=VALUE) of the next start().
  void setEnv(std::vector<std::string> env) { env_ = std::move(env); }
  // The largest file the next start()'s process may write (0: no limit).
  void setFileSizeLimit(rlim_t bytes) { file_size_limit_ = bytes; }
  // Lifts the running process's file size limit: the disk has room again.
  void liftFileSizeLimit() {
    rlimit lim{};
    if (prlimit(pid_, RLIMIT_FSIZE, nullptr, &lim) != 0) throw std::runtime_error("prlimit");
    lim.rlim_cur = lim.rlim_max;
    if (prlimit(pid_, RLIMIT_FSIZE, &lim, nullptr) != 0) throw std::runtime_error("prlimit");
  }
  // Whether the process is still running (not reaped).
  // Sends `sig` and leaves the server to it (SIGHUP: re-read the tokens).
  void signal(int sig) {
    if (pid_ > 0) kill(pid_, sig);
  }
  bool alive() {
    if (pid_ <= 0) return false;
    int status = 0;
    return waitpid(pid_, &status, WNOHANG) == 0;
  }

  v1::SimulationService::Stub& stub() { return *stub_; }
  // Channel credentials for the next start() (TLS tests).
  void setCredentials(std::shared_ptr<grpc::ChannelCredentials> c) { creds_ = std::move(c); }
  int port() const { return port_; }
  int metricsPort() const { return metrics_port_; }

 private:
  std::string data_;
  std::vector<std::string> extra_;
  std::shared_ptr<grpc::ChannelCredentials> creds_;
  std::vector<std::string> env_;
  rlim_t file_size_limit_ = 0;
  pid_t pid_ = -1;
  int out_fd_ = -1;
  int port_ = 0;
  int metrics_port_ = 0;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::SimulationService::Stub> stub_;
};

// Runs slidewave-server on `data_dir` with the options in `args` (one
// string, as a shell reads it) to its end, as a server that refuses to start
// ends: its stdout and stderr in `out`; returns its exit status (-1: it did
// not run or was ended by a signal).
inline int runServerToExit(const std::string& data_dir, const std::string& args, std::string& out) {
  const std::string cmd = std::string(SLIDEWAVE_SERVER_BIN) + " --data " + data_dir +
                          " --listen 127.0.0.1:0 --metrics off " + args + " 2>&1";
  out.clear();
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace slidewave::testing
