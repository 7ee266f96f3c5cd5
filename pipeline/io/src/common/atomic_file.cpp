#include "pivotal/io/atomic_file.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <random>

#include "pivotal/io/error.h"

namespace pivotal::io {
namespace {
std::atomic<long long> write_fault_after{-1};

namespace fs = std::filesystem;

// "a FIFO (named pipe)", ... for a file that exists and is not a regular file.
std::string kindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

// The first folder of `dir` (from the top) that exists and is not a folder.
std::string fileInTheWay(const fs::path& dir) {
  fs::path at;
  for (const fs::path& part : dir) {
    at /= part;
    struct stat st {};
    if (::stat(at.c_str(), &st) != 0) return {};
    if (!S_ISDIR(st.st_mode)) return at.string();
  }
  return {};
}

const std::string kTmpMark = ".tmp.";

// The chain of symbolic links from `p` followed by hand, so that a dangling
// link's target is still the file to write (fs::canonical needs it to
// exist); nullopt when the links loop.
std::optional<fs::path> followLinks(fs::path p) {
  for (int hops = 0; hops <= 40; ++hops) {
    struct stat st {};
    if (::lstat(p.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return p;
    std::error_code ec;
    const fs::path next = fs::read_symlink(p, ec);
    if (ec) return p;
    p = next.is_absolute() ? next : p.parent_path() / next;
  }
  return std::nullopt;
}

}  // namespace

std::string linkTarget(const std::string& path) { return followLinks(path).value_or(fs::path(path)).string(); }

std::string checkOutputPath(const std::string& path) {
  const std::optional<fs::path> final = followLinks(path);
  if (!final) throwInputError(path, 0, "cannot write: its symbolic links loop");
  const fs::path& p = *final;
  struct stat st {};
  if (::stat(p.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    const std::string where = p.string() == path ? std::string() : " (the target of the link, " + p.string() + ")";
    if (S_ISDIR(st.st_mode)) throwInputError(path, 0, "is a directory, expected a file to write" + where);
    throwInputError(path, 0, "is " + kindOf(st.st_mode) + where + ", not a regular file: not written");
  }
  if (const std::string file = fileInTheWay(p.parent_path()); !file.empty())
    throwInputError(path, 0,
                    "cannot create folder " + p.parent_path().string() + ": " + file + " is a file, not a folder");
  return p.string();
}

std::string outputTarget(const std::string& path) {
  const fs::path p = checkOutputPath(path);
  const fs::path parent = p.parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec) throwInputError(path, 0, "cannot create folder " + parent.string() + ": " + ec.message());
  return p.string();
}

std::optional<FileId> fileIdentity(const std::string& path) {
  struct stat st {};
  if (path.empty() || ::stat(path.c_str(), &st) != 0) return std::nullopt;
  return FileId{static_cast<unsigned long long>(st.st_dev), static_cast<unsigned long long>(st.st_ino)};
}

bool sameFile(const std::string& a, const std::string& b) {
  const std::optional<FileId> ia = fileIdentity(a);
  return ia && ia == fileIdentity(b);
}

namespace {
// `path` with the chain of its links followed (no folder is made), absolute and normalised.
std::string finalName(const std::string& path) {
  const fs::path p = linkTarget(path);
  std::error_code ec;
  const fs::path full = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return (ec ? p : full).lexically_normal().string();
}
}  // namespace

bool sameOutput(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty()) return false;
  return sameFile(a, b) || finalName(a) == finalName(b);
}

std::string temporaryPathFor(const std::string& target) {
  // A count of this process's names, then random digits: two names asked
  // for at once never meet (a binary PLY is written by PCL under one such
  // name and copied with its metadata under another; with random digits
  // alone, 1 write in 65 536 failed with "File exists"), and another process
  // of the same id (a reused pid) is unlikely to have left the same name.
  static std::atomic<std::uint64_t> count{0};
  const std::uint64_t n = (count.fetch_add(1) << 16) | (std::random_device{}() & 0xffffu);
  return target + kTmpMark + std::to_string(::getpid()) + "." + std::to_string(n);
}

int removeStaleTemporaries(const std::string& target) {
  const fs::path t(target);
  const std::string prefix = t.filename().string() + kTmpMark;
  const fs::path dir = t.has_parent_path() ? t.parent_path() : fs::path(".");
  int removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) continue;
    // <pid>.<n>, digits only: anything else is not ours.
    const std::string rest = name.substr(prefix.size());
    const std::size_t dot = rest.find('.');
    if (dot == 0 || dot == std::string::npos || dot + 1 == rest.size() || dot > 9) continue;
    if (rest.find_first_not_of("0123456789", 0) != dot ||
        rest.find_first_not_of("0123456789", dot + 1) != std::string::npos)
      continue;
    const long pid = std::stol(rest.substr(0, dot));
    if (pid <= 0 || pid == ::getpid()) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // alive (or not ours to ask)
    std::error_code rm;
    struct stat st {};
    if (::lstat(it->path().c_str(), &st) == 0 && S_ISREG(st.st_mode) && fs::remove(it->path(), rm)) ++removed;
  }
  return removed;
}

void setWriteFaultForTesting(long long after_bytes) { write_fault_after.store(after_bytes); }
long long writeFaultForTesting() { return write_fault_after.load(); }

AtomicFileWriter::AtomicFileWriter(const std::string& path) : path_(path), fail_after_(writeFaultForTesting()) {
  target_ = outputTarget(path);
  removeStaleTemporaries(target_);
  // A name taken already can only be a leftover of a dead process that had
  // this one's id: another name then.
  for (int attempt = 0; attempt < 4; ++attempt) {
    tmp_ = temporaryPathFor(target_);
    fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd_ >= 0 || errno != EEXIST) break;
  }
  if (fd_ < 0) throwInputError(path, 0, std::string("cannot write: ") + std::strerror(errno));
  // A file rewritten keeps its permissions (a link's target too).
  if (struct stat st{}; ::stat(target_.c_str(), &st) == 0) (void)::fchmod(fd_, st.st_mode & 07777);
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
  if (err == 0 && std::rename(tmp_.c_str(), target_.c_str()) != 0) err = errno;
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
