#pragma once
// Command groups that live in plug-ins (core/plugin.h): the pipeline commands (synth, template,
// run, animate: Ceres, tinyglTF, the whole pipeline) and the service commands (gRPC, protobuf,
// OpenSSL). `scanrig` itself links only what fit and evaluate need and opens a module when its
// command is asked for, so a local command does not pay ~35 ms of dynamic linking for
// libraries it never calls. Each module exports one registration function of this type.
#include "client/command.h"

namespace scanrig::cli {

using RegisterCommandsFn = void (*)(CLI::App& app, CommandResult& result);

/// The symbol every command module exports (extern "C").
inline constexpr const char* kRegisterCommandsSymbol = "scanrig_register_commands";

}  // namespace scanrig::cli
