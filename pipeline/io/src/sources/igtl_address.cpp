// Parsing igtl://HOST[:PORT] source addresses (FORMATS.md: default port 18944).
#include <string>

#include "pivotal/io/error.h"
#include "pivotal/io/igtl_source.h"

namespace pivotal::io {

bool isIgtlAddress(const std::string& path) { return path.rfind("igtl://", 0) == 0; }

void parseIgtlAddress(const std::string& address, IgtlOptions& options) {
  if (!isIgtlAddress(address)) throwInputError(address, 0, "not an igtl://HOST:PORT address");
  const std::string rest = address.substr(7);
  const std::size_t colon = rest.rfind(':');
  const std::string host = rest.substr(0, colon);
  if (host.empty() || host.find_first_of("/[]@ ") != std::string::npos)
    throwInputError(address, 0, "expected igtl://HOST:PORT (e.g. igtl://127.0.0.1:18944)");
  int port = 18944;
  if (colon != std::string::npos) {
    const std::string digits = rest.substr(colon + 1);
    if (digits.empty() || digits.size() > 5 || digits.find_first_not_of("0123456789") != std::string::npos ||
        (port = std::stoi(digits)) < 1 || port > 65535)
      throwInputError(address, 0, "port '" + digits + "' is not a number from 1 to 65535");
  }
  options.host = host;
  options.port = port;
}

}  // namespace pivotal::io
