// Runs a command line through the shell and captures stdout, stderr and the exit status: the
// process-level contract tests of the goniobias executable share it.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace goniobias::testing {

struct CommandResult {
  int exit_code;  // -1 when the process did not exit normally
  std::string out;
  std::string err;
};

inline CommandResult RunCommand(const std::string& cmd) {
  static int counter = 0;
  const std::string err_path =
      std::filesystem::temp_directory_path() /
      ("goniobias_test_err_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  FILE* p = ::popen((cmd + " 2>" + err_path).c_str(), "r");
  std::string out;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = ::pclose(p);
  std::ifstream ef(err_path);
  std::stringstream es;
  es << ef.rdbuf();
  std::filesystem::remove(err_path);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out, es.str()};
}

// The goniobias executable under test followed by `args`.
inline CommandResult RunGoniobias(const std::string& args) {
  return RunCommand(std::string(GONIOBIAS_EXE) + " " + args);
}

// A path in the temp folder unique to this test process.
inline std::string TempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("goniobias_" + std::to_string(::getpid()) + "_" + name);
}

}  // namespace goniobias::testing
