#include "pivotal/io/version.h"

#include <ctime>

namespace pivotal {

std::string version() { return PIVOTAL_VERSION; }
std::string gitRevision() { return PIVOTAL_GIT_REVISION; }

std::string utcTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace pivotal
