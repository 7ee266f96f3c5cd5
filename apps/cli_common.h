#pragma once
// What every subcommand shares: exit codes (DESIGN.md, "User-facing contract")
// and the one place that turns exceptions into a one-line error.

#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pivotal/cal/settings_check.h"
#include "pivotal/io/units.h"

namespace CLI {
class App;
class Validator;
}  // namespace CLI

namespace pivotal::app {

enum ExitCode : int {
  kExitOk = 0,
  kExitFailed = 1,    ///< a computation failed its checks (e.g. a quality gate)
  kExitBadInput = 2,  ///< bad usage or bad input
};

/// Bad usage found after parsing (a value out of range, options that
/// exclude each other): guarded() adds "see 'pivotal CMD --help'".
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Throws UsageError listing every problem of a settings check, each said as
/// its option: "--fle-mm must be positive; --labels: label 'A' is given twice ...".
/// A problem's key names the option `flags` maps it to, else the option
/// "--" + key with '-' for '_' when `app` has one; a setting without an
/// option keeps its own words.
void requireValidOptions(const CLI::App& app, const cal::SettingProblems& problems,
                         const std::map<std::string, std::string>& flags = {});

/// The unit of length named exactly `name` (the unit table's names) for
/// `option`, else a usage error: "--mesh-units: units 'x' is not one of mm, cm, m, in".
io::LengthUnit lengthUnitOption(const std::string& option, const std::string& name);

/// A file a command reads or writes, as its command line names it.
struct FileArgument {
  std::string option;  ///< how the user named it: "-o", "--tool-file", "SOURCE"
  std::string path;    ///< empty: not given
};

/// Refuses, before any work, a command whose output is one of its inputs
/// (the same device and inode: through symbolic and hard links too) or whose
/// two outputs are one file: a UsageError (exit 2) naming both options, e.g.
/// "-o a.json is the same file as --tool-file a.json: writing it would
/// destroy the input". Also refuses (InputError, exit 2) an output that
/// io::checkOutputPath refuses: a FIFO, a device, a folder, a folder under a
/// file, links that loop. Every subcommand calls it with all its files;
/// paths not given, and inputs that are live addresses, are left out.
void refuseOutputsOverInputs(const std::vector<FileArgument>& inputs, const std::vector<FileArgument>& outputs);

/// `option` once per path: the outputs of an option given several times.
std::vector<FileArgument> eachFile(const std::string& option, const std::vector<std::string>& paths);

/// Runs `body`, mapping io::InputError / std::invalid_argument / CLI errors to
/// "pivotal CMD: error: ..." on stderr and exit 2.
int guarded(const std::string& command, const std::function<int()>& body);

/// A check for options that take a number >= 0, whose message says so
/// (CLI::NonNegativeNumber prints the largest double in full).
CLI::Validator nonNegativeNumber();

/// Parses the command line with CLI11. Returns nothing when the command is to
/// run, else its exit code: 0 after --help, 2 after a usage error, printed as
/// "pivotal CMD: error: <what, naming the option>; see 'pivotal CMD --help'"
/// (with the closest option for an unknown one).
std::optional<int> parseCommandLine(CLI::App& app, const std::string& command, int argc, char** argv);

}  // namespace pivotal::app
