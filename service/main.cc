// goniobias: one executable, one subcommand per job. Each subcommand lives in its own file and
// registers itself here; main only parses and dispatches, and turns an escaped exception into one
// clear line and a non-zero exit (exceptions belong at the edges, docs/style.md).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "app/commands.h"
#include "cli/estimate_command.h"
#include "cli/plan_command.h"

int main(int argc, char** argv) {
  CLI::App app{
      "goniobias - finds and removes the systematic elevation error S_beta of goniometric sensors\n"
      "from the plane-of-motion invariant (Bulychev & Lapsar 2009, extended to the Cramer-Rao "
      "bound)."};
  app.require_subcommand(1);
  int exit_code = 0;
  goniobias::cli::RegisterEstimateCommand(app, &exit_code);
  goniobias::service::RegisterServeCommand(app, &exit_code);
  goniobias::service::RegisterSimulateCommand(app, &exit_code);
  goniobias::service::RegisterMonitorCommand(app, &exit_code);
  goniobias::cli::RegisterExampleCommand(app, &exit_code);
  goniobias::cli::RegisterPlanCommand(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "goniobias: error: %s\n", e.what());
    return 1;
  }
  return exit_code;
}
