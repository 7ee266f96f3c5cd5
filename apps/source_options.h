#pragma once
// The options that name a recording and how to read it, as every subcommand
// that reads one takes them.

#include <CLI/CLI.hpp>

#include "pivotal/io/open_source.h"

namespace pivotal::app {

/// Adds SOURCE (positional, required), --format, --columns and --units.
void addSourceOptions(CLI::App& app, io::SourceSpec& spec, const std::string& positional_help);

}  // namespace pivotal::app
