// The run/validate config loader on arbitrary bytes: the JSON itself, its
// structure, the settings of every stage and the cross-checks (names, units,
// initialise_from). The input files it names are not opened (their readers
// have fuzz targets of their own), so a run does not depend on what the
// machine's disk holds; subject-file globs are still expanded, relative to an
// empty scratch folder.
#include <filesystem>

#include "fuzz_util.h"
#include "pivotal/batch/run_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string dir = [] {
    const std::string d = pivotal::fuzz::scratchFile("_config");
    std::filesystem::create_directories(d);
    return d;
  }();
  const std::string text(reinterpret_cast<const char*>(data), size);
  pivotal::pipeline::ConfigCheck check;
  check.inputs = false;
  try {
    const pivotal::pipeline::StudyConfig study = pivotal::pipeline::parseStudyConfig(text, dir + "/study.json", check);
    // A config that passes must spell out again as JSON, subject by subject.
    for (const auto& s : study.subjects)
      if (pivotal::pipeline::resolvedSubjectJson(s, study.outputs).empty()) __builtin_trap();
  } catch (const pivotal::pipeline::ConfigError& e) {
    if (e.issues().empty()) __builtin_trap();  // an error names at least one issue
  } catch (const pivotal::io::InputError&) {
  }
  return 0;
}
