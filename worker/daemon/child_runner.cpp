#include "worker/daemon/child_runner.h"

#include <fcntl.h>
#include <signal.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <thread>

namespace scanrig::worker {

bool address_space_limit_applies() {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  return false;
#else
  return true;
#endif
}

std::string ChildExit::describe() const {
  if (exited) return "exit status " + std::to_string(code);
  if (signaled) {
    const char* name = sigabbrev_np(signal);
    return std::string("killed by SIG") + (name ? name : std::to_string(signal).c_str());
  }
  return "still running";
}

StatusOr<std::unique_ptr<ChildProcess>> ChildProcess::start(const std::vector<std::string>& argv,
                                                            const ChildLimits& limits,
                                                            const std::string& log_path,
                                                            const std::string& stdin_path) {
  if (argv.empty()) return absl::InvalidArgumentError("empty command line");
  // Everything the child needs is prepared before fork: only async-signal-safe calls after it.
  std::vector<std::string> args = argv;
  std::vector<char*> cargs;
  for (auto& a : args) cargs.push_back(a.data());
  cargs.push_back(nullptr);
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC) != 0) {
    return absl::InternalError(std::string("pipe: ") + strerror(errno));
  }
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (log_fd < 0) {
    close(pipe_fds[0]);
    close(pipe_fds[1]);
    return absl::InternalError("cannot create " + log_path + ": " + strerror(errno));
  }
  const int in_fd = ::open(stdin_path.c_str(), O_RDONLY | O_CLOEXEC);
  if (in_fd < 0) {
    close(pipe_fds[0]);
    close(pipe_fds[1]);
    close(log_fd);
    return absl::InternalError("cannot open " + stdin_path + ": " + strerror(errno));
  }
  const pid_t pid = fork();
  if (pid < 0) {
    const int e = errno;
    close(pipe_fds[0]);
    close(pipe_fds[1]);
    close(log_fd);
    close(in_fd);
    return absl::ResourceExhaustedError(std::string("fork: ") + strerror(e));
  }
  if (pid == 0) {
    setpgid(0, 0);
    // A worker killed with SIGKILL takes its pipeline with it (no orphan keeps computing).
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    // Signals the worker blocked (it sigwaits for SIGTERM) must not stay blocked in the child.
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    if (limits.address_space_bytes > 0 && address_space_limit_applies()) {
      const rlimit as{static_cast<rlim_t>(limits.address_space_bytes),
                      static_cast<rlim_t>(limits.address_space_bytes)};
      setrlimit(RLIMIT_AS, &as);
    }
    if (limits.cpu_seconds > 0) {
      const rlimit cpu{static_cast<rlim_t>(limits.cpu_seconds),
                       static_cast<rlim_t>(limits.cpu_seconds + 1)};
      setrlimit(RLIMIT_CPU, &cpu);
    }
    dup2(in_fd, 0);
    dup2(log_fd, 1);
    dup2(log_fd, 2);
    dup2(pipe_fds[1], kChildEventFd);  // dup2 clears O_CLOEXEC on the copy
    syscall(SYS_close_range, kChildEventFd + 1, ~0U, 0);
    execv(cargs[0], cargs.data());
    _exit(127);
  }
  setpgid(pid, pid);  // also from the parent, so a kill right after start hits the group
  close(pipe_fds[1]);
  close(log_fd);
  close(in_fd);
  fcntl(pipe_fds[0], F_SETFL, O_NONBLOCK);
  return std::unique_ptr<ChildProcess>(new ChildProcess(pid, pipe_fds[0]));
}

ChildProcess::~ChildProcess() {
  if (!reaped_) terminate(std::chrono::milliseconds(0));
  close(event_fd_);
}

std::string ChildProcess::read_events() {
  std::string bytes;
  char buffer[4096];
  while (true) {
    const ssize_t n = ::read(event_fd_, buffer, sizeof buffer);
    if (n > 0) {
      bytes.append(buffer, static_cast<size_t>(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    break;  // EAGAIN (nothing more) or EOF
  }
  return bytes;
}

bool ChildProcess::poll_exit() {
  if (reaped_) return true;
  int status = 0;
  const pid_t r = waitpid(pid_, &status, WNOHANG);
  if (r != pid_) return false;
  reaped_ = true;
  exit_.exited = WIFEXITED(status);
  exit_.code = exit_.exited ? WEXITSTATUS(status) : 0;
  exit_.signaled = WIFSIGNALED(status);
  exit_.signal = exit_.signaled ? WTERMSIG(status) : 0;
  // Whatever the child started in its group goes with it.
  kill(-pid_, SIGKILL);
  return true;
}

bool ChildProcess::wait_for_exit(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!poll_exit()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

void ChildProcess::terminate(std::chrono::milliseconds grace) {
  if (reaped_) return;
  kill(-pid_, SIGTERM);
  if (grace.count() > 0 && wait_for_exit(grace)) return;
  kill(-pid_, SIGKILL);
  wait_for_exit(std::chrono::seconds(30));
}

}  // namespace scanrig::worker
