// pivotal: one binary, one subcommand per stage (COLMAP-style dispatch table).
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>

#include "cli_common.h"
#include "pivotal/batch/run_config.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/frame_source.h"
#include "pivotal/io/version.h"

namespace pivotal::app {
int RunCalibrate(int argc, char** argv);
int RunCheck(int argc, char** argv);
int RunDigitize(int argc, char** argv);
int RunRecord(int argc, char** argv);
int RunRegister(int argc, char** argv);
int RunSimulate(int argc, char** argv);
int RunRun(int argc, char** argv);
int RunValidate(int argc, char** argv);
}  // namespace pivotal::app

namespace {

struct Command {
  const char* name;
  int (*run)(int, char**);
  const char* help;
};

constexpr Command kCommands[] = {
    {"calibrate", pivotal::app::RunCalibrate, "pivot calibration of a tracked pointer from a recording"},
    {"check", pivotal::app::RunCheck, "check a calibrated pointer before use against a short pivot recording"},
    {"digitize", pivotal::app::RunDigitize, "tip points: labelled landmarks or surface sweeps"},
    {"record", pivotal::app::RunRecord, "record any source into a PLUS sequence metafile"},
    {"run", pivotal::app::RunRun, "the whole pipeline from a config, for every subject of a study"},
    {"validate", pivotal::app::RunValidate, "check run configs without running them"},
    {"register", pivotal::app::RunRegister, "landmarks and/or a sweep onto a model: transform and accuracy"},
    {"simulate", pivotal::app::RunSimulate, "synthetic recordings with known ground truth"},
};

void usage(std::ostream& out) {
  out << "pivotal " << pivotal::version() << " — a tracked pointer as a calibrated 3D digitizer\n\n"
      << "usage: pivotal <command> [options]   (pivotal <command> --help for its options)\n\ncommands:\n";
  for (const auto& c : kCommands) out << "  " << c.name << std::string(12 - std::strlen(c.name), ' ') << c.help << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  // Fault tests fill the disk of a child process: the test hook is set here,
  // at the program's edge, never read from the environment by the library.
  if (const char* v = std::getenv("PIVOTAL_TEST_FAIL_WRITES_AFTER"); v != nullptr && *v != '\0')
    pivotal::io::setWriteFaultForTesting(std::atoll(v));
  // Reader tests reach the parallel parse with small files.
  if (const char* v = std::getenv("PIVOTAL_TEST_READ_CHUNK"); v != nullptr && *v != '\0')
    pivotal::io::setParallelReadForTesting(static_cast<std::size_t>(std::max(0LL, std::atoll(v))));
  if (argc < 2) {
    usage(std::cerr);
    return pivotal::app::kExitBadInput;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    usage(std::cout);
    return pivotal::app::kExitOk;
  }
  if (name == "--version") {
    std::cout << "pivotal " << pivotal::version() << " (" << pivotal::gitRevision() << ")\n";
    return pivotal::app::kExitOk;
  }
  for (const auto& c : kCommands)
    if (name == c.name) return c.run(argc - 1, argv + 1);
  std::cerr << "pivotal: error: unknown command '" << name << "'";
  const Command* best = nullptr;
  std::size_t best_d = 3;
  for (const auto& c : kCommands) {
    const std::size_t d = pivotal::pipeline::editDistance(name, c.name);
    if (d < best_d) {
      best_d = d;
      best = &c;
    }
  }
  if (best != nullptr) std::cerr << "; did you mean '" << best->name << "'?";
  std::cerr << "\n";
  usage(std::cerr);
  return pivotal::app::kExitBadInput;
}
