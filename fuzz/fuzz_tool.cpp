// Tool-file readers on arbitrary bytes: tool.json and the PLUS XML
// calibration (the first byte picks which, and for XML whether a tool is named).
#include "fuzz_util.h"
#include "pivotal/io/tool_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    const pivotal::io::ToolCalibration t = data[0] % 3 == 0 ? pivotal::io::parseToolJson(text, "tool.json")
                                           : data[0] % 3 == 1
                                               ? pivotal::io::parsePlusToolXml(text, "plus.xml", "")
                                               : pivotal::io::parsePlusToolXml(text, "plus.xml", "Stylus");
    if (!t.tip_offset_mm.allFinite() || !t.tip_offset_covariance_mm2.allFinite()) __builtin_trap();
  } catch (const pivotal::io::InputError&) {
  }
  return 0;
}
