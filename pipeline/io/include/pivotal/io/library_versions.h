#pragma once
#include <string>
#include <utility>
#include <vector>

namespace pivotal {
/// (library, version) of every library this build links, for run.json.
std::vector<std::pair<std::string, std::string>> libraryVersions();
}  // namespace pivotal
