#include "pivotal/io/error.h"

namespace pivotal::io {

void throwInputError(const std::string& file, std::int64_t line, const std::string& what) {
  std::string message = file;
  if (line > 0) message += ":" + std::to_string(line);
  message += ": ";
  message += what;
  throw InputError(message);
}

}  // namespace pivotal::io
