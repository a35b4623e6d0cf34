#pragma once
// Runs one program in a child process with resource limits, so that a hostile scan that makes
// the decoder allocate without bound or spin cannot take the worker down (docs/job_protocol.md).
// The child gets its own process group (every process it starts is stopped with it),
// RLIMIT_AS and RLIMIT_CPU set between fork and exec, stdin from a file (the request),
// stdout and stderr into a log file, and the write end of an event pipe as file descriptor 3.
//
//   ChildLimits limits{.address_space_bytes = 4ll << 30, .cpu_seconds = 600};
//   StatusOr<std::unique_ptr<ChildProcess>> child = ChildProcess::start(
//       {"/usr/bin/scanrig-runner"}, limits, "job/child.log", "job/request.frame");
//   while (!(*child)->poll_exit()) {
//     handle((*child)->read_events());
//     if (cancelled) (*child)->terminate(std::chrono::seconds(5));  // SIGTERM, then SIGKILL
//   }
//   ChildExit how = (*child)->exit_status();
//
// Not thread-safe: one owner thread.
#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"

namespace scanrig::worker {

/// False in builds with AddressSanitizer or ThreadSanitizer (SCANRIG_SANITIZE, SCANRIG_TSAN):
/// their runtime reserves terabytes of address space for shadow memory, so a runner built with
/// them cannot start under any useful RLIMIT_AS, and those builds (tests only) set none.
bool address_space_limit_applies();

struct ChildLimits {
  /// RLIMIT_AS in bytes (0 = none; see address_space_limit_applies()). Must leave room for the
  /// shared libraries and thread stacks of the pipeline (OpenImageIO alone maps ~130 MB); 4 GiB
  /// fits a 20-million-triangle scan.
  int64_t address_space_bytes = 4ll << 30;
  /// RLIMIT_CPU in seconds (0 = none): SIGXCPU at the soft limit, SIGKILL one second later.
  int64_t cpu_seconds = 900;
};

struct ChildExit {
  bool exited = false;  ///< normal exit with `code`
  int code = 0;
  bool signaled = false;  ///< killed by `signal` (a limit, a crash, or terminate())
  int signal = 0;
  /// "exit status 1", "killed by SIGKILL", ...
  std::string describe() const;
};

/// The event pipe's descriptor number in the child.
inline constexpr int kChildEventFd = 3;

class ChildProcess {
 public:
  /// Forks and execs argv[0] (a path) with `argv`, its stdin read from `stdin_path`. The
  /// exec failing is reported as exit code 127 of the child, like a shell.
  static StatusOr<std::unique_ptr<ChildProcess>> start(const std::vector<std::string>& argv,
                                                       const ChildLimits& limits,
                                                       const std::string& log_path,
                                                       const std::string& stdin_path = "/dev/null");
  ~ChildProcess();  // kills the group if still running
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  /// The bytes written to the event pipe since the last call (never blocks).
  std::string read_events();
  /// True once the child has exited (reaps it); never blocks.
  bool poll_exit();
  /// Waits up to `timeout` for the exit; true when it happened.
  bool wait_for_exit(std::chrono::milliseconds timeout);
  /// SIGTERM to the process group; SIGKILL after `grace` if it is still alive; reaps it.
  void terminate(std::chrono::milliseconds grace);
  /// Valid once poll_exit() returned true.
  const ChildExit& exit_status() const { return exit_; }

 private:
  ChildProcess(pid_t pid, int event_fd) : pid_(pid), event_fd_(event_fd) {}
  pid_t pid_;
  int event_fd_;
  bool reaped_ = false;
  ChildExit exit_;
};

}  // namespace scanrig::worker
