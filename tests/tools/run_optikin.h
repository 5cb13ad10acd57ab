// The `optikin` command run as a user runs it, for the command-line tests: its exit code and
// what it printed (stdout and stderr together).
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace optikin_cli_testing {

struct Result {
  int code;
  std::string out;  // stdout and stderr together
};

// A shell command's exit code and output (stdout and stderr together).
inline Result RunShell(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

inline Result RunOptikin(const std::string& args) {
  return RunShell(std::string(OPTIKIN_BINARY) + " " + args);
}

}  // namespace optikin_cli_testing
