// Generic pose table reader on arbitrary bytes. The first input line picks
// the options (so the fuzzer explores them too): `LAYOUT|TOOLS|SKIP|MISSING|RATE`,
// each part optional; the rest is the table.
#include <algorithm>
#include <cctype>
#include <string_view>

#include "fuzz_util.h"
#include "pivotal/io/table_reader.h"

namespace {

// The next '|'-separated part of `rest`.
std::string part(std::string_view& rest) {
  const std::size_t bar = rest.find('|');
  const std::string p(rest.substr(0, bar));
  rest = bar == std::string_view::npos ? std::string_view() : rest.substr(bar + 1);
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = pivotal::fuzz::scratchFile(".txt");
  const auto* nl = std::find(data, data + size, static_cast<std::uint8_t>('\n'));
  const std::string first(reinterpret_cast<const char*>(data), static_cast<std::size_t>(nl - data));
  const std::size_t skip = nl == data + size ? size : static_cast<std::size_t>(nl - data) + 1;
  pivotal::fuzz::writeScratch(path, data + skip, size - skip);
  try {
    std::string_view rest = first;
    pivotal::io::TableOptions options;
    options.columns = part(rest);
    options.tools = part(rest);
    const std::string skip_lines = part(rest);
    if (!skip_lines.empty() && skip_lines.size() < 4 && std::all_of(skip_lines.begin(), skip_lines.end(), ::isdigit))
      options.skip_lines = std::stoi(skip_lines);
    options.missing = part(rest);
    const std::string rate = part(rest);
    if (!rate.empty()) options.rate_hz = rate.size() < 4 ? static_cast<double>(rate.size()) * 10.0 : -1.0;
    if (options.columns.empty() && options.tools.empty()) options.columns = "x,y,z,qx,qy,qz,qw";
    pivotal::io::TableReader reader(path, options);
    pivotal::fuzz::drain(reader);
  } catch (const pivotal::io::InputError&) {
  }
  return 0;
}
