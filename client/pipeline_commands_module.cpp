// The pipeline command module (client/command_module.h): synth, template, run, animate.
#include "client/command_module.h"

extern "C" __attribute__((visibility("default"))) void scanrig_register_commands(
    CLI::App& app, scanrig::cli::CommandResult& result) {
  using namespace scanrig::cli;
  add_synth_command(app, result);
  add_template_command(app, result);
  add_run_command(app, result);
  add_animate_command(app, result);
}
