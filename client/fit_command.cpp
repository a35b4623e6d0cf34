#include <CLI/CLI.hpp>

#include "client/command.h"

namespace scanrig::cli {

void add_fit_command(CLI::App& app, CommandResult& result) {
  (void)app;
  (void)result;
}

}  // namespace scanrig::cli
