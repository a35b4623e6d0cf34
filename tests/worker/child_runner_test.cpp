// ChildProcess: exit codes, stdin from a file, the event pipe, resource limits, termination of
// the group.
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "worker/daemon/child_runner.h"
#include "worker/daemon/scan_precheck.h"

namespace scanrig::worker {
namespace {

// Live (non-zombie) processes of process group `pgid`, from /proc.
int live_in_group(pid_t pgid) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    std::ifstream in(e.path() / "stat");
    std::string line;
    if (!std::getline(in, line)) continue;
    const auto close = line.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(line.substr(close + 2));
    char state = 0;
    long ppid = 0, pgrp = 0;
    rest >> state >> ppid >> pgrp;
    if (pgrp == pgid && state != 'Z') ++n;
  }
  return n;
}

std::string log_path() {
  return (std::filesystem::temp_directory_path() / "scanrig-child-test.log").string();
}

TEST(ChildRunner, ReadsStdinFromAFileAndReportsExitCodeAndEvents) {
  const std::string request =
      (std::filesystem::temp_directory_path() / "scanrig-child-in").string();
  std::ofstream(request, std::ios::binary) << "request bytes";
  auto child = ChildProcess::start({"/bin/sh", "-c", "cat >&3; exit 3"}, {}, log_path(), request);
  ASSERT_TRUE(child.ok()) << child.status();
  ASSERT_TRUE((*child)->wait_for_exit(std::chrono::seconds(10))) << "the child exits";
  EXPECT_EQ((*child)->read_events(), "request bytes") << "stdin's file came back on fd 3 intact";
  EXPECT_TRUE((*child)->exit_status().exited) << "normal exit";
  EXPECT_EQ((*child)->exit_status().code, 3) << "exit code passes through";
}

TEST(ChildRunner, MissingStdinFileIsAnError) {
  EXPECT_FALSE(ChildProcess::start({"/bin/true"}, {}, log_path(), "/nonexistent/request").ok());
}

TEST(ChildRunner, CpuLimitKillsASpinningChild) {
  ChildLimits limits;
  limits.cpu_seconds = 1;
  auto child = ChildProcess::start({"/bin/sh", "-c", "while :; do :; done"}, limits, log_path());
  ASSERT_TRUE(child.ok());
  ASSERT_TRUE((*child)->wait_for_exit(std::chrono::seconds(30))) << "RLIMIT_CPU ends the spin";
  EXPECT_TRUE((*child)->exit_status().signaled) << (*child)->exit_status().describe();
  EXPECT_TRUE((*child)->exit_status().signal == SIGXCPU ||
              (*child)->exit_status().signal == SIGKILL)
      << (*child)->exit_status().describe();
}

TEST(ChildRunner, AddressSpaceLimitStopsAHugeAllocation) {
  if (!address_space_limit_applies()) GTEST_SKIP() << "a sanitizer build sets no RLIMIT_AS";
  ChildLimits limits;
  limits.address_space_bytes = 64ll << 20;
  // awk builds a 200 MB string: with 64 MiB of address space it cannot.
  auto child = ChildProcess::start(
      {"/usr/bin/awk", "BEGIN { s = sprintf(\"%200000000s\", \"x\"); print length(s) }"}, limits,
      log_path());
  ASSERT_TRUE(child.ok());
  ASSERT_TRUE((*child)->wait_for_exit(std::chrono::seconds(30)));
  const ChildExit& how = (*child)->exit_status();
  EXPECT_FALSE(how.exited && how.code == 0) << "the allocation must fail: " << how.describe();
}

TEST(ChildRunner, TerminateStopsTheWholeGroup) {
  auto child = ChildProcess::start({"/bin/sh", "-c", "trap '' TERM; sleep 60 & sleep 60; wait"}, {},
                                   log_path());
  ASSERT_TRUE(child.ok());
  const pid_t pid = (*child)->pid();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  (*child)->terminate(std::chrono::milliseconds(300));
  EXPECT_TRUE((*child)->poll_exit()) << "terminate reaps the child";
  EXPECT_EQ(live_in_group(pid), 0) << "no live process of the group is left";
}

TEST(ChildRunner, MissingProgramExits127) {
  auto child = ChildProcess::start({"/nonexistent/scanrig"}, {}, log_path());
  ASSERT_TRUE(child.ok());
  ASSERT_TRUE((*child)->wait_for_exit(std::chrono::seconds(10)));
  EXPECT_EQ((*child)->exit_status().code, 127) << "exec failure is exit 127";
}

TEST(ScanPrecheck, RejectsNonDracoAndOversize) {
  EXPECT_EQ(precheck_draco("ply\nformat ascii").code(), absl::StatusCode::kInvalidArgument)
      << "not Draco";
  std::string header = "DRACO";
  header += std::string("\x02\x02\x01\x01\x00\x00", 6);
  EXPECT_EQ(precheck_draco(header).code(), absl::StatusCode::kInvalidArgument)
      << "a header with no geometry";
  EXPECT_TRUE(precheck_draco(header + "payload").ok()) << "a plausible mesh header passes";
  PrecheckLimits small;
  small.max_scan_bytes = 4;
  EXPECT_EQ(precheck_draco(header + "payload", small).code(), absl::StatusCode::kResourceExhausted)
      << "over the size cap";
  std::string bad_type = header;
  bad_type[7] = 9;
  EXPECT_EQ(precheck_draco(bad_type + "x").code(), absl::StatusCode::kInvalidArgument)
      << "unknown encoder type";
}

}  // namespace
}  // namespace scanrig::worker
