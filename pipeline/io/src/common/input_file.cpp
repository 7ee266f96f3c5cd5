#include "pivotal/io/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "pivotal/io/error.h"

namespace pivotal::io {

std::uint64_t requireRegularFile(const std::string& path, const std::string& what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int err = errno;
    struct stat link {};
    if (err == ELOOP) throwInputError(path, 0, "a loop of symbolic links, expected " + what);
    if (err == ENOENT && ::lstat(path.c_str(), &link) == 0 && S_ISLNK(link.st_mode))
      throwInputError(path, 0, "a symbolic link to a file that does not exist, expected " + what);
    if (err == ENOENT) throwInputError(path, 0, "no such file, expected " + what);
    throwInputError(path, 0, std::string("cannot read: ") + std::strerror(err));
  }
  if (S_ISREG(st.st_mode)) {
    if (::access(path.c_str(), R_OK) != 0)
      throwInputError(path, 0, std::string("cannot read: ") + std::strerror(errno));
    return static_cast<std::uint64_t>(st.st_size);
  }
  const char* kind = S_ISDIR(st.st_mode) ? "is a folder"
                     : S_ISFIFO(st.st_mode)
                         ? "is a FIFO (named pipe), which pivotal does not read: save the data to a file"
                     : S_ISCHR(st.st_mode)  ? "is a character device (a terminal, /dev/...), not a file"
                     : S_ISBLK(st.st_mode)  ? "is a block device, not a file"
                     : S_ISSOCK(st.st_mode) ? "is a socket, not a file"
                                            : "is not a regular file";
  throwInputError(path, 0, std::string(kind) + ", expected " + what);
}

std::string readSmallFile(const std::string& path, const std::string& what, std::size_t max_bytes) {
  const std::uint64_t size = requireRegularFile(path, what);
  const auto cap = [&] { return std::to_string(max_bytes >> 20) + " MiB"; };
  if (size > max_bytes) throwInputError(path, 0, "larger than " + cap() + ": not " + what);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throwInputError(path, 0, std::string("cannot open: ") + std::strerror(errno));
  // Read up to one byte past the cap: a file that grew since stat() is
  // still refused, and memory never follows what the file claims.
  std::string text;
  text.resize(static_cast<std::size_t>(size) + 1);
  std::size_t got = 0;
  for (;;) {
    if (got == text.size()) {
      if (text.size() > max_bytes) break;
      text.resize(std::min(max_bytes + 1, text.size() * 2));
    }
    const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      throwInputError(path, 0, std::string("cannot read: ") + std::strerror(err));
    }
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  if (got > max_bytes) throwInputError(path, 0, "larger than " + cap() + ": not " + what);
  text.resize(got);
  return text;
}

void requireTextLines(const std::string& path, const std::string& what, std::size_t max_line_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throwInputError(path, 0, std::string("cannot open: ") + std::strerror(errno));
  std::string chunk(std::size_t{1} << 20, '\0');
  std::int64_t line = 1;
  std::size_t line_bytes = 0;
  std::uint64_t offset = 0;
  for (;;) {
    const ssize_t n = ::read(fd, chunk.data(), chunk.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      throwInputError(path, line, std::string("cannot read: ") + std::strerror(err));
    }
    if (n == 0) break;
    for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
      const char c = chunk[i];
      if (c == '\n') {
        ++line;
        line_bytes = 0;
        continue;
      }
      if (c == '\0') {
        ::close(fd);
        throwInputError(path, line,
                        "binary bytes (a NUL at byte " + std::to_string(offset + i) + ") in " + what +
                            ": a text format; is the file complete, or of another format?");
      }
      if (++line_bytes > max_line_bytes) {
        ::close(fd);
        throwInputError(path, line, "a line longer than " + std::to_string(max_line_bytes >> 10) + " KiB: not " + what);
      }
    }
    offset += static_cast<std::uint64_t>(n);
  }
  ::close(fd);
}

}  // namespace pivotal::io
