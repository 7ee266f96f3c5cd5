// Versions of the libraries this build links, for run.json provenance.
#include "pivotal/io/library_versions.h"

#include <oneapi/tbb/version.h>
#include <openssl/crypto.h>
#include <pcl/pcl_config.h>

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <pugixml.hpp>

namespace pivotal {

std::vector<std::pair<std::string, std::string>> libraryVersions() {
  auto dotted = [](int a, int b, int c) {
    return std::to_string(a) + "." + std::to_string(b) + "." + std::to_string(c);
  };
  return {
      {"eigen", dotted(EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION)},
      {"pcl", PCL_VERSION_PRETTY},
      {"nlohmann_json", dotted(NLOHMANN_JSON_VERSION_MAJOR, NLOHMANN_JSON_VERSION_MINOR, NLOHMANN_JSON_VERSION_PATCH)},
      {"openigtlink", PIVOTAL_OPENIGTLINK_VERSION},
      {"pugixml", std::to_string(PUGIXML_VERSION / 1000) + "." + std::to_string(PUGIXML_VERSION % 1000 / 10)},
      {"onetbb", TBB_VERSION_STRING},
      {"openssl", OpenSSL_version(OPENSSL_VERSION)},
  };
}

}  // namespace pivotal
