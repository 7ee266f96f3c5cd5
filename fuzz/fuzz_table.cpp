// Generic pose table reader on arbitrary bytes. The first input line picks
// the column layout (so the fuzzer explores layouts too); the rest is the table.
#include <algorithm>

#include "fuzz_util.h"
#include "pivotal/io/table_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = pivotal::fuzz::scratchFile(".txt");
  const auto* nl = std::find(data, data + size, static_cast<std::uint8_t>('\n'));
  const std::string layout(reinterpret_cast<const char*>(data), static_cast<std::size_t>(nl - data));
  const std::size_t skip = nl == data + size ? size : static_cast<std::size_t>(nl - data) + 1;
  pivotal::fuzz::writeScratch(path, data + skip, size - skip);
  try {
    pivotal::io::TableOptions options;
    options.columns = layout.empty() ? "x,y,z,qx,qy,qz,qw" : layout;
    pivotal::io::TableReader reader(path, options);
    pivotal::fuzz::drain(reader);
  } catch (const pivotal::io::InputError&) {
  }
  return 0;
}
