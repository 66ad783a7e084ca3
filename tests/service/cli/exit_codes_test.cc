// One exit-code convention for every subcommand, as `goniobias --help` states it: 0 success, 1 a
// runtime or configuration error, 2 a usage error or malformed input (CLI11's own codes, 105 for
// an unknown option or 109 for a missing subcommand, used to leak through).
#include <gtest/gtest.h>

#include <string>

#include "service/cli/command_runner.h"

namespace goniobias::cli {
namespace {

using goniobias::testing::RunGoniobias;

TEST(ExitCodes, UsageErrorsOfEverySubcommandExit2) {
  for (const std::string cmd :
       {"", "--bogus", "estimate --bogus", "serve --bogus", "simulate --bogus", "monitor --bogus",
        "plan --bogus", "example --bogus", "serve --workers notanumber"}) {
    EXPECT_EQ(RunGoniobias(cmd).exit_code, 2) << "goniobias " << cmd;
  }
}

TEST(ExitCodes, HelpExits0AndStatesTheConvention) {
  const auto help = RunGoniobias("--help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("Exit status: 0 success; 1 runtime or configuration error; 2 usage"),
            std::string::npos)
      << help.out;
  EXPECT_EQ(RunGoniobias("serve --help").exit_code, 0);
}

}  // namespace
}  // namespace goniobias::cli
