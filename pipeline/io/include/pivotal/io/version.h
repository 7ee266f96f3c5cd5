#pragma once
#include <string>

namespace pivotal {
/// "0.1.0"
std::string version();
/// Short git revision the program was built from, or "unknown".
std::string gitRevision();
/// Current UTC time as ISO 8601 ("2026-12-13T19:20:57Z").
std::string utcTimestamp();
}  // namespace pivotal
