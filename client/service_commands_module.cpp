// The service command module (client/command_module.h): submit, status, watch, list, cancel,
// fetch.
#include "client/command_module.h"

extern "C" __attribute__((visibility("default"))) void scanrig_register_commands(
    CLI::App& app, scanrig::cli::CommandResult& result) {
  scanrig::cli::add_service_commands(app, result);
}
