#include "pivotal/io/atomic_file.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>

#include <fcntl.h>
#include <unistd.h>

#include "pivotal/io/error.h"

namespace pivotal::io {
long long testFailWritesAfter() {
  const char* v = std::getenv("PIVOTAL_TEST_FAIL_WRITES_AFTER");
  return v != nullptr && *v != '\0' ? std::atoll(v) : -1;
}

void writeFileAtomic(const std::string& path, const std::string& content) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  std::error_code ec;
  if (target.has_parent_path()) fs::create_directories(target.parent_path(), ec);
  if (fs::is_directory(target, ec)) throwInputError(path, 0, "is a directory, expected a file to write");
  const std::string tmp =
      path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(std::random_device{}() & 0xffffu);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throwInputError(path, 0, std::string("cannot write: ") + std::strerror(errno));
  const char* p = content.data();
  std::size_t left = content.size();
  int err = 0;
  const long long fail_after = testFailWritesAfter();
  while (left > 0) {
    std::size_t chunk = left;
    if (fail_after >= 0) {
      const auto written = static_cast<long long>(content.size() - left);
      if (written >= fail_after) {
        err = ENOSPC;
        break;
      }
      chunk = std::min(left, static_cast<std::size_t>(fail_after - written));
    }
    const ssize_t n = ::write(fd, p, chunk);
    if (n < 0) {
      if (errno == EINTR) continue;
      err = errno;
      break;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (err == 0 && ::fsync(fd) != 0) err = errno;
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err == 0 && std::rename(tmp.c_str(), path.c_str()) != 0) err = errno;
  if (err != 0) {
    std::remove(tmp.c_str());
    throwInputError(path, 0, std::string("cannot write: ") + std::strerror(err));
  }
}

std::string outputExtension(const std::string& path) {
  std::string name = std::filesystem::path(path).filename().string();
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* compound : {".igs.mha", ".seq.mha", ".seq.nrrd", ".mrk.json"}) {
    const std::string c(compound);
    if (name.size() > c.size() && name.compare(name.size() - c.size(), c.size(), c) == 0) return c;
  }
  const auto dot = name.rfind('.');
  return dot == std::string::npos ? std::string() : name.substr(dot);
}

}  // namespace pivotal::io
