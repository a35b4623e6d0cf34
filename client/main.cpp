// scanrig: the command-line client. Local commands (synth, template, run, fit, evaluate,
// animate) run in this process; service commands (submit, status, watch, ...) talk to a front
// end. fit and evaluate are linked in; the other groups are command modules opened when their
// command is named (client/command_module.h), all of them for --help or an unknown command.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "client/command_module.h"
#include "core/log.h"
#include "core/plugin.h"

namespace {

using namespace scanrig::cli;

struct CommandModule {
  const char* file;        // shared library, beside the executable or in ../lib
  const char* build_path;  // the build tree's copy
  std::vector<std::string> commands;
};

const std::vector<CommandModule>& command_modules() {
  static const std::vector<CommandModule> modules = {
      {"libscanrig_cli_pipeline.so",
       SCANRIG_CLI_PIPELINE_MODULE,
       {"synth", "template", "run", "animate"}},
      {"libscanrig_cli_service.so",
       SCANRIG_CLI_SERVICE_MODULE,
       {"submit", "status", "watch", "list", "cancel", "erase-tenant", "fetch"}},
  };
  return modules;
}

// The subcommand named on the command line: the first argument that is neither an option nor
// the value of --log-level (the only top-level option that takes one). Empty if none.
std::string named_command(int argc, char** argv) {
  for (int a = 1; a < argc; ++a) {
    const char* arg = argv[a];
    if (std::strcmp(arg, "--log-level") == 0) {
      ++a;
      continue;
    }
    if (arg[0] == '-') continue;
    return arg;
  }
  return "";
}

// Opens the modules that `command` needs (all of them when it is not a known module command)
// and registers their commands. A module that cannot be loaded is an error only when the
// command needs it; for --help the loadable ones are listed.
bool register_modules(const std::string& command, const std::vector<std::string>& app_args,
                      CLI::App& app, CommandResult& result) {
  const auto& modules = command_modules();
  const auto owner = std::find_if(modules.begin(), modules.end(), [&](const CommandModule& m) {
    return std::find(m.commands.begin(), m.commands.end(), command) != m.commands.end();
  });
  const bool linked_in = command == "fit" || command == "evaluate";
  if (linked_in) return true;
  if (command.empty() && std::any_of(app_args.begin(), app_args.end(),
                                     [](const std::string& a) { return a == "--version"; }))
    return true;
  for (auto it = modules.begin(); it != modules.end(); ++it) {
    if (owner != modules.end() && it != owner) continue;
    scanrig::StatusOr<void*> handle = scanrig::open_plugin(it->file, nullptr, it->build_path);
    auto fn = handle.ok() ? reinterpret_cast<RegisterCommandsFn>(
                                scanrig::plugin_symbol(*handle, kRegisterCommandsSymbol))
                          : nullptr;
    if (fn == nullptr) {
      const std::string why = handle.ok() ? std::string("missing ") + kRegisterCommandsSymbol
                                          : std::string(handle.status().message());
      if (owner != modules.end()) {
        std::fprintf(stderr, "scanrig: cannot load the %s command: %s\n", command.c_str(),
                     why.c_str());
        return false;
      }
      std::fprintf(stderr, "scanrig: warning: %s\n", why.c_str());
      continue;
    }
    fn(app, result);
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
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
  add_fit_command(app, result);
  add_evaluate_command(app, result);
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (!register_modules(named_command(argc, argv), args, app, result)) return kExitFailed;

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
