#include "pivotal/io/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>

#include "pivotal/io/error.h"

namespace pivotal::io {
namespace {
std::atomic<long long> write_fault_after{-1};
}  // namespace

void setWriteFaultForTesting(long long after_bytes) { write_fault_after.store(after_bytes); }
long long writeFaultForTesting() { return write_fault_after.load(); }

AtomicFileWriter::AtomicFileWriter(const std::string& path) : path_(path), fail_after_(writeFaultForTesting()) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  std::error_code ec;
  if (target.has_parent_path()) fs::create_directories(target.parent_path(), ec);
  if (fs::is_directory(target, ec)) throwInputError(path, 0, "is a directory, expected a file to write");
  tmp_ = path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(std::random_device{}() & 0xffffu);
  fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throwInputError(path, 0, std::string("cannot write: ") + std::strerror(errno));
}

AtomicFileWriter::~AtomicFileWriter() {
  if (fd_ >= 0) {
    ::close(fd_);
    std::remove(tmp_.c_str());
  }
}

void AtomicFileWriter::fail(int err) {
  ::close(fd_);
  fd_ = -1;
  std::remove(tmp_.c_str());
  throwInputError(path_, 0, std::string("cannot write: ") + std::strerror(err));
}

void AtomicFileWriter::append(const char* p, std::size_t left) {
  if (fd_ < 0) throwInputError(path_, 0, "cannot write: the file is already closed");
  while (left > 0) {
    std::size_t chunk = left;
    if (fail_after_ >= 0) {
      if (written_ >= fail_after_) fail(ENOSPC);
      chunk = std::min(left, static_cast<std::size_t>(fail_after_ - written_));
    }
    const ssize_t n = ::write(fd_, p, chunk);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail(errno);
    }
    p += n;
    left -= static_cast<std::size_t>(n);
    written_ += n;
  }
}

void AtomicFileWriter::commit() {
  if (fd_ < 0) throwInputError(path_, 0, "cannot write: the file is already closed");
  if (::fsync(fd_) != 0) fail(errno);
  const int fd = fd_;
  fd_ = -1;
  int err = ::close(fd) != 0 ? errno : 0;
  if (err == 0 && std::rename(tmp_.c_str(), path_.c_str()) != 0) err = errno;
  if (err != 0) {
    std::remove(tmp_.c_str());
    throwInputError(path_, 0, std::string("cannot write: ") + std::strerror(err));
  }
}

void writeFileAtomic(const std::string& path, const std::string& content) {
  AtomicFileWriter out(path);
  out.append(content.data(), content.size());
  out.commit();
}

std::string outputExtension(const std::string& path) {
  std::string name = std::filesystem::path(path).filename().string();
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* compound : {".igs.mha", ".seq.mha", ".seq.nrrd", ".mrk.json"}) {
    const std::string c(compound);
    if (name.size() > c.size() && name.compare(name.size() - c.size(), c.size(), c) == 0) return c;
  }
  const auto dot = name.rfind('.');
  return dot == std::string::npos ? std::string() : name.substr(dot);
}

}  // namespace pivotal::io
