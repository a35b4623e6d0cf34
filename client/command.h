#pragma once
// Each command group registers itself on the CLI11 app from its own .cpp. Commands are thin:
// they parse options into a settings struct, call the library, and print one clear line on
// error. Exit codes (documented in README.md):
//   0 success; 1 the operation failed (input rejected, job FAILED, server error);
//   2 bad command line; 3 could not reach the server; 4 the job was cancelled.
namespace CLI {
class App;
}

namespace scanrig::cli {

enum ExitCode : int {
  kExitOk = 0,
  kExitFailed = 1,
  kExitUsage = 2,
  kExitUnavailable = 3,
  kExitCancelled = 4,
};

/// Filled by the command that ran.
struct CommandResult {
  int exit_code = kExitOk;
};

void add_synth_command(CLI::App& app, CommandResult& result);     // client/synth_command.cpp
void add_template_command(CLI::App& app, CommandResult& result);  // client/template_command.cpp
void add_run_command(CLI::App& app, CommandResult& result);       // client/run_command.cpp
void add_fit_command(CLI::App& app, CommandResult& result);       // client/fit_command.cpp
void add_evaluate_command(CLI::App& app, CommandResult& result);  // client/evaluate_command.cpp
void add_animate_command(CLI::App& app, CommandResult& result);   // client/animate_command.cpp
void add_service_commands(CLI::App& app, CommandResult& result);  // client/service_commands.cpp

}  // namespace scanrig::cli
