#pragma once
// What every subcommand shares: exit codes (DESIGN.md, "User-facing contract")
// and the one place that turns exceptions into a one-line error.

#include <functional>
#include <string>

namespace pivotal::app {

enum ExitCode : int {
  kExitOk = 0,
  kExitFailed = 1,    ///< a computation failed its checks (e.g. a quality gate)
  kExitBadInput = 2,  ///< bad usage or bad input
};

/// Runs `body`, mapping io::InputError / std::invalid_argument / CLI errors to
/// "pivotal CMD: error: ..." on stderr and exit 2.
int guarded(const std::string& command, const std::function<int()>& body);

}  // namespace pivotal::app
