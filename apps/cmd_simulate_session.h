#pragma once
// `pivotal simulate landmarks|sweep|phantom`: digitizing sessions on a mesh,
// with truth, and the phantom mesh the demo data uses. Registered on the
// `pivotal simulate` app beside `pivot` (cmd_simulate.cpp).

#include <CLI/CLI.hpp>
#include <memory>

namespace pivotal::app {

struct SessionCommands;

/// Adds the subcommands and their options to `app`.
std::shared_ptr<SessionCommands> addSessionCommands(CLI::App& app);

/// Runs the chosen one after parsing; -1 when none of them was chosen.
int runSessionCommands(const SessionCommands& commands);

}  // namespace pivotal::app
