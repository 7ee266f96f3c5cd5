#pragma once
// Errors for bad input: every message names the file and, where there is one,
// the line (or JSON pointer) at fault, so the CLI can print it as one line and
// exit 2.

#include <cstdint>
#include <stdexcept>
#include <string>

namespace pivotal::io {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

/// "FILE:LINE: WHAT" (LINE omitted when 0).
[[noreturn]] void throwInputError(const std::string& file, std::int64_t line, const std::string& what);

}  // namespace pivotal::io
