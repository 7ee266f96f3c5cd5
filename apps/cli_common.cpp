#include "cli_common.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "pivotal/batch/run_config.h"
#include "pivotal/cal/names.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"

namespace pivotal::app {

int guarded(const std::string& command, const std::function<int()>& body) {
  try {
    return body();
  } catch (const UsageError& e) {
    std::cerr << "pivotal " << command << ": error: " << e.what() << "; see 'pivotal " << command << " --help'\n";
  } catch (const io::InputError& e) {
    std::cerr << "pivotal " << command << ": error: " << e.what() << "\n";
  } catch (const std::invalid_argument& e) {
    std::cerr << "pivotal " << command << ": error: " << e.what() << "\n";
  } catch (const std::bad_alloc&) {
    std::cerr << "pivotal " << command << ": error: out of memory\n";
  } catch (const std::exception& e) {
    std::cerr << "pivotal " << command << ": error: " << e.what() << "\n";
  }
  return kExitBadInput;
}

namespace {

// "The following argument was not expected: --thresold-mm" gains the
// closest option the command has.
std::string suggestion(const CLI::App& app, const std::string& message) {
  const std::string marker = "not expected: ";
  const auto at = message.find(marker);
  if (at == std::string::npos) return {};
  std::vector<std::string> names;
  for (const CLI::Option* o : app.get_options())
    for (const std::string& n : o->get_lnames()) names.push_back("--" + n);
  std::istringstream words(message.substr(at + marker.size()));
  for (std::string word; words >> word;) {
    word = word.substr(0, word.find('='));
    if (word.rfind("--", 0) != 0) continue;
    const std::string near = pipeline::closestMatch(word, names);
    if (!near.empty()) return "; did you mean '" + near + "' for '" + word + "'?";
  }
  return {};
}

}  // namespace

void requireValidOptions(const CLI::App& app, const cal::SettingProblems& problems,
                         const std::map<std::string, std::string>& flags) {
  std::string all;
  for (const cal::SettingProblem& p : problems) {
    const std::string key = p.key();
    std::string flag;
    if (const auto it = flags.find(key); it != flags.end()) {
      flag = it->second;
    } else {
      std::string dashed = "--" + key;
      std::replace(dashed.begin(), dashed.end(), '_', '-');
      if (app.get_option_no_throw(dashed) != nullptr) flag = dashed;
    }
    // "--fle-mm must be positive"; "--labels: label 'A' is given twice ..."
    const std::string said = flag.empty() ? p.text() : p.label.empty() ? flag + " " + p.rule : flag + ": " + p.text();
    all += (all.empty() ? "" : "; ") + said;
  }
  if (!all.empty()) throw UsageError(all);
}

namespace {
std::string named(const FileArgument& f) { return f.option + " " + f.path; }
}  // namespace

void refuseOutputsOverInputs(const std::vector<FileArgument>& inputs, const std::vector<FileArgument>& outputs) {
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const FileArgument& out = outputs[i];
    if (out.path.empty()) continue;
    (void)io::checkOutputPath(out.path);  // a FIFO, a device, a folder, a folder under a file
    for (const FileArgument& in : inputs)
      if (io::sameFile(out.path, in.path))
        throw UsageError(named(out) + " is the same file as " + named(in) +
                         ": writing it would destroy the input; give another output name");
    for (std::size_t j = 0; j < i; ++j)
      if (io::sameOutput(out.path, outputs[j].path))
        throw UsageError(named(out) + " is the same file as " + named(outputs[j]) +
                         ": one output would overwrite the other; give each its own name");
  }
}

std::vector<FileArgument> eachFile(const std::string& option, const std::vector<std::string>& paths) {
  std::vector<FileArgument> out;
  for (const std::string& p : paths) out.push_back({option, p});
  return out;
}

io::LengthUnit lengthUnitOption(const std::string& option, const std::string& name) {
  if (const auto unit = io::parseLengthUnit(std::string_view(name))) return *unit;
  throw UsageError(option + ": units '" + name + "' is not one of " +
                   cal::joinNames(io::lengthUnitNames(), ", ", ", "));
}

CLI::Validator nonNegativeNumber() {
  return CLI::Validator(
      [](const std::string& value) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(value, v)) return "'" + value + "' is not a number";
        return v >= 0.0 ? std::string() : "must be >= 0, got " + value;
      },
      "NUMBER>=0", "NonNegative");
}

std::optional<int> parseCommandLine(CLI::App& app, const std::string& command, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return std::nullopt;
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) {
      app.exit(e);  // --help (and --help-all): the help text, exit 0
      return kExitOk;
    }
    // The subcommand that failed (pivotal simulate pivot ...) names the help to read.
    std::string path = command;
    const CLI::App* deepest = &app;
    for (std::vector<CLI::App*> subs = app.get_subcommands(); !subs.empty(); subs = subs.front()->get_subcommands()) {
      deepest = subs.front();
      path += " " + deepest->get_name();
    }
    std::cerr << "pivotal " << command << ": error: " << e.what() << suggestion(*deepest, e.what()) << "; see 'pivotal "
              << path << " --help'\n";
    return kExitBadInput;
  }
}

}  // namespace pivotal::app
