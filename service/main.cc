// goniobias: one executable, one subcommand per job. Each subcommand lives in its own file and
// registers itself here; main only parses and dispatches, and turns an escaped exception into one
// clear line and a non-zero exit (exceptions belong at the edges, docs/style.md).
// Exit status, the same for every subcommand (printed by --help): 0 success; 1 a runtime or
// configuration error; 2 a usage error (unknown flag, bad value) or malformed input. CLI11's own
// codes (105, 109, ...) are folded into 2.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "app/commands.h"
#include "cli/estimate_command.h"
#include "cli/history_command.h"
#include "cli/plan_command.h"
#include "common/exit_code.h"

namespace {

int Run(int argc, char** argv) {
  CLI::App app{
      "goniobias - finds and removes the systematic elevation error S_beta of goniometric sensors\n"
      "from the plane-of-motion invariant (Bulychev & Lapsar 2009, extended to the Cramer-Rao "
      "bound)."};
  app.require_subcommand(1);
  app.footer(
      "Exit status: 0 success; 1 runtime or configuration error; 2 usage error or malformed "
      "input.");
  int exit_code = goniobias::kExitOk;
  goniobias::cli::RegisterEstimateCommand(app, &exit_code);
  goniobias::service::RegisterServeCommand(app, &exit_code);
  goniobias::service::RegisterSimulateCommand(app, &exit_code);
  goniobias::service::RegisterMonitorCommand(app, &exit_code);
  goniobias::service::RegisterReplayCommand(app, &exit_code);
  goniobias::cli::RegisterExampleCommand(app, &exit_code);
  goniobias::cli::RegisterPlanCommand(app, &exit_code);
  goniobias::cli::RegisterHistoryCommand(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version are "errors" that exit 0.
    return app.exit(e) == 0 ? goniobias::kExitOk : goniobias::kExitUsage;
  }
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "goniobias: error: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "goniobias: error: unknown exception\n");
  }
  return goniobias::kExitFailure;
}
