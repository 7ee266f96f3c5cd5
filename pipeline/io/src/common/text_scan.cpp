#include "text_scan.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <system_error>
#include <thread>

#include "pivotal/io/error.h"
#include "pivotal/io/input_file.h"

namespace pivotal::io::detail {

namespace {

// Files at least this large are read ahead by a background thread.
constexpr std::uint64_t kPrefetchFrom = std::uint64_t{8} << 20;

struct ChunkRead {
  std::size_t bytes = 0;
  std::size_t nul = SIZE_MAX;  // offset of the first NUL byte, if any
  bool error = false;
};

ChunkRead readChunk(std::FILE* file, char* into, std::size_t size) {
  ChunkRead r;
  r.bytes = std::fread(into, 1, size, file);
  r.error = r.bytes < size && std::ferror(file) != 0;
  const void* zero = std::memchr(into, 0, r.bytes);
  if (zero != nullptr) r.nul = static_cast<std::size_t>(static_cast<const char*>(zero) - into);
  return r;
}

}  // namespace

// One reading thread: it fills the buffer it is asked to fill and says when it
// is done; only it touches the FILE while it runs.
struct LineReader::Prefetch {
  std::mutex mutex;
  std::condition_variable changed;
  std::FILE* file;
  char* target = nullptr;
  std::size_t size = 0;
  bool requested = false, ready = false, stop = false;
  ChunkRead result;
  std::thread thread;  // last: starts once the members above exist

  explicit Prefetch(std::FILE* f) : file(f), thread([this] { run(); }) {}
  ~Prefetch() {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      stop = true;
    }
    changed.notify_all();
    thread.join();
  }
  Prefetch(const Prefetch&) = delete;
  Prefetch& operator=(const Prefetch&) = delete;

  void run() {
    std::unique_lock<std::mutex> lock(mutex);
    for (;;) {
      changed.wait(lock, [this] { return requested || stop; });
      if (stop) return;
      requested = false;
      char* const into = target;
      const std::size_t n = size;
      lock.unlock();
      const ChunkRead r = readChunk(file, into, n);
      lock.lock();
      result = r;
      ready = true;
      changed.notify_all();
    }
  }
  void request(char* into, std::size_t n) {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      target = into;
      size = n;
      requested = true;
      ready = false;
    }
    changed.notify_all();
  }
  ChunkRead wait() {
    std::unique_lock<std::mutex> lock(mutex);
    changed.wait(lock, [this] { return ready; });
    ready = false;
    return result;
  }
};

LineReader::LineReader(std::size_t chunk, std::size_t max_line)
    : chunk_limit_(std::max<std::size_t>(chunk, 4096)), max_line_limit_(max_line) {}

LineReader::~LineReader() { close(); }

void LineReader::close() {
  prefetch_.reset();  // joins the thread before the FILE goes
  if (file_ != nullptr) std::fclose(file_);
  file_ = nullptr;
}

void LineReader::open(const std::string& path) {
  close();
  path_ = path;
  current_ = 0;
  begin_ = end_ = max_line_;
  scanned_ = 0;
  nul_ = SIZE_MAX;
  line_number_ = 0;
  eof_ = false;
  at_start_ = true;
  terminated_ = true;
  std::error_code ec;
  requireRegularFile(path, "a file");
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) throwInputError(path, 0, std::string("cannot open: ") + std::strerror(errno));
  // Reads are large and go straight into our buffers; stdio's own buffer
  // would only add a copy.
  std::setvbuf(file_, nullptr, _IONBF, 0);
  file_size_ = std::filesystem::file_size(path, ec);
  if (ec) file_size_ = 0;
  // Buffers sized to the file: a small file (a config, a fuzz input) does not
  // pay for megabytes it cannot fill. A line cannot be longer than the file.
  const std::size_t need = file_size_ > 0 ? static_cast<std::size_t>(file_size_) + 1 : SIZE_MAX;
  const std::size_t chunk = std::min(chunk_limit_, std::max<std::size_t>(need, 4096));
  const std::size_t max_line = std::min(max_line_limit_, std::max<std::size_t>(need, 4096));
  if (chunk != chunk_ || max_line != max_line_ || !buffers_[0]) {
    chunk_ = chunk;
    max_line_ = max_line;
    for (auto& b : buffers_) b.reset(new char[max_line_ + chunk_]);
  }
  begin_ = end_ = max_line_;
  if (file_size_ >= kPrefetchFrom) {
    prefetch_ = std::make_unique<Prefetch>(file_);
    prefetch_->request(buffers_[1].get() + max_line_, chunk_);
  }
}

void LineReader::fail(const std::string& what) const {
  failure_ = {line_number_, what};
  throwInputError(path_, line_number_, what);
}

// Lines are bounded so that memory is: a file without newlines is not text.
void LineReader::failLongLine() {
  ++line_number_;
  fail(longLineMessage(max_line_limit_));
}

// Moves on to the other buffer: its chunk is read (or waited for), the
// unfinished line at the end of this one goes in front of it, and this one is
// handed to the reading thread for the chunk after.
bool LineReader::refill() {
  if (eof_) return false;
  const std::size_t tail = end_ - begin_;  // at most max_line_: callers check first
  const std::size_t other = 1 - current_;
  char* const into = buffers_[other].get();
  const ChunkRead r = prefetch_ ? prefetch_->wait() : readChunk(file_, into + max_line_, chunk_);
  if (r.error) fail("read error");
  std::memcpy(into + max_line_ - tail, buffer() + begin_, tail);
  if (nul_ != SIZE_MAX) {
    nul_ = nul_ - begin_ + max_line_ - tail;  // a NUL in the unfinished line, not yet reported
  } else if (r.nul != SIZE_MAX) {
    nul_ = max_line_ + r.nul;
  }
  current_ = other;
  begin_ = max_line_ - tail;
  end_ = max_line_ + r.bytes;
  if (r.bytes == 0) {
    eof_ = true;
    return false;
  }
  if (prefetch_) prefetch_->request(buffers_[1 - current_].get() + max_line_, chunk_);
  if (at_start_) {
    at_start_ = false;
    if (end_ - begin_ >= 3 && std::memcmp(buffer() + begin_, "\xEF\xBB\xBF", 3) == 0) begin_ += 3;
  }
  return true;
}

bool LineReader::next(std::string_view& line) {
  if (file_ == nullptr) return false;
  for (;;) {
    const std::size_t avail = end_ - begin_;
    std::size_t stop = SIZE_MAX;
    if (scanned_ < avail) {
      const char* from = buffer() + begin_ + scanned_;
      const void* nl = std::memchr(from, '\n', avail - scanned_);
      if (nl != nullptr) {
        stop = static_cast<std::size_t>(static_cast<const char*>(nl) - buffer());
      } else {
        scanned_ = avail;
      }
    }
    const bool found = stop != SIZE_MAX;
    if (!found && avail > max_line_) failLongLine();
    if (!found && !eof_) {
      refill();
      continue;
    }
    if (!found && avail == 0) return false;
    const std::size_t start = begin_;
    if (!found) stop = end_;
    begin_ = found ? stop + 1 : end_;
    scanned_ = 0;
    terminated_ = found;
    ++line_number_;
    if (nul_ != SIZE_MAX && nul_ >= start && nul_ < stop) fail("holds a NUL byte: binary data, not a text file");
    if (stop - start > max_line_) {
      --line_number_;
      failLongLine();
    }
    const char* s = buffer() + start;
    std::size_t len = stop - start;
    while (len > 0 && (s[len - 1] == '\r' || isBlank(s[len - 1]))) --len;
    line = std::string_view(s, len);
    return true;
  }
}

bool LineReader::nextBlock(std::string_view& block) {
  if (file_ == nullptr) return false;
  for (;;) {
    if (end_ > begin_) {
      const bool has_nul = nul_ != SIZE_MAX;
      const std::size_t limit = has_nul ? nul_ : end_;  // never hand out a NUL byte
      const void* last = limit > begin_ ? ::memrchr(buffer() + begin_, '\n', limit - begin_) : nullptr;
      if (last != nullptr) {
        const std::size_t stop = static_cast<std::size_t>(static_cast<const char*>(last) - buffer()) + 1;
        block = std::string_view(buffer() + begin_, stop - begin_);
        begin_ = stop;
        scanned_ = 0;
        terminated_ = true;
        return true;
      }
      if (has_nul) {
        ++line_number_;
        fail("holds a NUL byte: binary data, not a text file");
      }
      if (eof_) {
        block = std::string_view(buffer() + begin_, end_ - begin_);
        begin_ = end_;
        terminated_ = false;
        return true;
      }
      if (end_ - begin_ > max_line_) failLongLine();
    } else if (eof_) {
      return false;
    }
    refill();
  }
}

std::string longLineMessage(std::size_t max_line) {
  return "line longer than " + std::to_string(max_line >> 20) + " MiB: not a text recording?";
}

double parseOutOfRange(const char* p, const char* end) {
  const std::string token(p, end);
  return std::strtod(token.c_str(), nullptr);
}

std::string toLower(std::string_view text) {
  std::string out(text);
  for (char& c : out)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return out;
}

std::string_view formatDouble(double value, char (&buffer)[32]) {
  // Shortest text that reads back exactly; plain notation where it stays short
  // (timestamps such as 1700000000.02 rather than 1.70000000002e+09).
  const double magnitude = std::abs(value);
  const bool plain = magnitude == 0.0 || (magnitude >= 1e-5 && magnitude < 1e15);
  const auto result = plain ? std::to_chars(buffer, buffer + sizeof(buffer), value, std::chars_format::fixed)
                            : std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string_view(buffer, static_cast<std::size_t>(result.ptr - buffer));
}

}  // namespace pivotal::io::detail
