// The exit status of every subcommand, one named set (goniobias --help prints it, docs/style.md
// "Errors"; tests/service/cli/exit_codes_test.cc checks it): a script tells a refused input from
// a failed run by the number alone.
#pragma once

namespace goniobias {

enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,  // a runtime or configuration error (the run could not be done)
  kExitUsage = 2,    // a usage error or malformed input (nothing was run on it)
};

}  // namespace goniobias
