#pragma once
// The options that name a recording and how to read it, as every subcommand
// that reads one takes them.

#include <CLI/CLI.hpp>

#include "pivotal/cal/pivot.h"
#include "pivotal/io/open_source.h"

namespace pivotal::app {

/// Adds SOURCE (positional, required), --format (the names of the format
/// table, io::sourceFormats()), --columns, --units and the table options.
void addSourceOptions(CLI::App& app, io::SourceSpec& spec, const std::string& positional_help);

/// Adds --units: the unit of a table's positions, any of the unit table's
/// names (io::kLengthUnits) in any case.
CLI::Option* addUnitsOption(CLI::App& app, io::SourceSpec& spec);

/// Adds the table options: --tools, --skip-lines, --rate and --missing.
void addTableOptions(CLI::App& app, io::SourceSpec& spec);

/// Adds the pivot solver's options of every command that calibrates:
/// --method (its name into `method`, parsed after the command line),
/// --max-rms-mm, --min-coverage-deg (`gates` says whose gates) and --seed.
/// `extra_methods` are further --method names the command accepts (spin).
void addPivotOptions(CLI::App& app, cal::PivotOptions& options, std::string& method, const std::string& gates,
                     const std::vector<std::string>& extra_methods = {});

}  // namespace pivotal::app
