// NDI Track CSV reader on arbitrary bytes.
#include "fuzz_util.h"
#include "pivotal/io/ndi_csv_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = pivotal::fuzz::scratchFile(".csv");
  pivotal::fuzz::writeScratch(path, data, size);
  try {
    pivotal::io::NdiCsvReader reader(path);
    for (std::size_t i = 0; i < reader.tools().size(); ++i) (void)reader.toolAliases(i);
    pivotal::fuzz::drain(reader);
  } catch (const pivotal::io::InputError&) {
  }
  return 0;
}
