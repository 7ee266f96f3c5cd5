#pragma once
// Helpers shared by the test suites: where the real data is, scratch folders,
// and the scale setting for heavy statistical tests.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

namespace pivotal::test {

/// ../shared/data beside the project (or $PIVOTAL_SHARED_DATA).
inline std::filesystem::path sharedData() {
  if (const char* env = std::getenv("PIVOTAL_SHARED_DATA")) return env;
  return PIVOTAL_SHARED_DATA;
}

/// Skips the current test, with the reason, when a real-data file is absent.
#define PIVOTAL_REQUIRE_SHARED(relpath)                                                      \
  do {                                                                                       \
    if (!std::filesystem::exists(::pivotal::test::sharedData() / (relpath)))                 \
      GTEST_SKIP() << "real data not found: " << (::pivotal::test::sharedData() / (relpath)) \
                   << " (set PIVOTAL_SHARED_DATA)";                                          \
  } while (0)

/// A fresh scratch folder per test, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info ? info->test_suite_name() : "t") + "_" + (info ? info->name() : "x");
    for (auto& c : name)
      if (c == '/') c = '_';
    path_ = std::filesystem::temp_directory_path() / ("pivotal_" + name + "_" + std::to_string(std::random_device{}()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  [[nodiscard]] std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

/// Multiplier for trial counts of heavy statistical tests ($PIVOTAL_TEST_SCALE,
/// default 1). Sanitizer builds set it below 1; assertions stay the same.
inline double testScale() {
  if (const char* env = std::getenv("PIVOTAL_TEST_SCALE")) {
    const double s = std::atof(env);
    if (s > 0.0) return s;
  }
  return 1.0;
}
inline int scaled(int trials, int minimum = 20) {
  const int n = static_cast<int>(trials * testScale());
  return n < minimum ? minimum : n;
}

}  // namespace pivotal::test
