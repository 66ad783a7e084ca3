// The DDS subcommands of the goniobias executable. Each registers itself on the CLI11 app;
// main.cc only parses and dispatches. `exit_code` receives the command's result.
#pragma once

#include <CLI/CLI.hpp>

namespace goniobias::service {

void RegisterServeCommand(CLI::App& app, int* exit_code);     // goniobias serve
void RegisterSimulateCommand(CLI::App& app, int* exit_code);  // goniobias simulate
void RegisterMonitorCommand(CLI::App& app, int* exit_code);   // goniobias monitor
void RegisterReplayCommand(CLI::App& app, int* exit_code);    // goniobias replay

}  // namespace goniobias::service
