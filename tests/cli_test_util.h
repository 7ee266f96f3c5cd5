#pragma once
// Running the `pivotal` binary from a test as a user would: exit code and
// everything it printed.

#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

namespace pivotal::test {

struct CliRun {
  int code = -1;       ///< exit code, -1 when killed by a signal
  int signal = 0;      ///< the signal that ended it, if any
  std::string output;  ///< stdout and stderr together
};

/// Runs `pivotal ARGS` with optional `ENV=value ...` assignments in front.
inline CliRun runPivotal(const std::string& args, const std::string& env = {}) {
  const std::string cmd = env + (env.empty() ? "" : " ") + PIVOTAL_BINARY + " " + args + " 2>&1";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = pclose(p);
  if (WIFEXITED(status)) r.code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  return r;
}

inline nlohmann::json readJsonFile(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

}  // namespace pivotal::test
