// Markups readers on arbitrary bytes: the first byte picks the format
// (.mrk.json, .fcsv or pivotal's landmark .json), the rest is the file.
#include <cmath>

#include "fuzz_util.h"
#include "pivotal/io/markups_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* const kExtensions[] = {".mrk.json", ".fcsv", ".json"};
  if (size == 0) return 0;
  const std::string path = pivotal::fuzz::scratchFile(kExtensions[data[0] % 3]);
  pivotal::fuzz::writeScratch(path, data + 1, size - 1);
  try {
    const pivotal::io::MarkupSet set = pivotal::io::readMarkups(path);
    for (const auto& p : set.points)
      if (!p.position_mm.allFinite()) __builtin_trap();  // a point read must be a number
    (void)pivotal::io::inSpace(set, "LPS");
  } catch (const pivotal::io::InputError&) {
  }
  return 0;
}
