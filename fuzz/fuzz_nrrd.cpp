// PLUS .seq.nrrd reader on arbitrary bytes (attached data; raw or gzip as the
// header says).
#include "fuzz_util.h"
#include "pivotal/io/nrrd_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = pivotal::fuzz::scratchFile(".seq.nrrd");
  pivotal::fuzz::writeScratch(path, data, size);
  try {
    pivotal::io::NrrdSequenceReader reader(path);
    pivotal::fuzz::drain(reader);
  } catch (const pivotal::io::InputError&) {
  }
  return 0;
}
