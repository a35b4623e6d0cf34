// scanrig: the command-line client. Local commands (synth, template, run, animate) run the
// pipeline in this process; service commands (submit, status, watch, ...) talk to a front end.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include "client/command.h"
#include "core/log.h"

int main(int argc, char** argv) {
  using namespace scanrig::cli;
  CLI::App app{"scanrig: dense human scans to animatable layered avatars"};
  app.set_version_flag("--version", "scanrig 0.1.0");
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, critical or off")
      ->capture_default_str();
  app.require_subcommand(0, 1);
  // A subcommand's callback runs after its options are parsed; it must not throw: errors are
  // printed by the command as one line and returned through `result`.
  app.parse_complete_callback([&] {
    if (const scanrig::Status s = scanrig::set_log_level(log_level); !s.ok()) {
      throw CLI::ValidationError("--log-level", std::string(s.message()));
    }
  });

  CommandResult result;
  add_synth_command(app, result);
  add_template_command(app, result);
  add_run_command(app, result);
  add_fit_command(app, result);
  add_evaluate_command(app, result);
  add_animate_command(app, result);
  add_service_commands(app, result);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "scanrig: internal error: %s\n", e.what());
    return kExitFailed;
  }
  if (app.get_subcommands().empty()) {
    std::fputs(app.help().c_str(), stdout);
  }
  return result.exit_code;
}
