// 4x4 matrix text reader on arbitrary bytes.
#include "fuzz_util.h"
#include "pivotal/io/matrix_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = pivotal::fuzz::scratchFile(".txt");
  pivotal::fuzz::writeScratch(path, data, size);
  try {
    pivotal::io::MatrixReader reader(path);
    pivotal::fuzz::drain(reader);
  } catch (const pivotal::io::InputError&) {
  }
  return 0;
}
