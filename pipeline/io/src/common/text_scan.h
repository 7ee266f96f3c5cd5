#pragma once
// Streaming line scanning and number parsing shared by the text readers.
// Files are read in large chunks into two reused buffers, so memory stays
// flat whatever the file size; lines are handed out as views into them.

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <system_error>

namespace pivotal::io::detail {

/// Yields the lines of a text file one at a time. A view stays valid until the
/// next call to next(), nextBlock() or open(). Lines come without their end of
/// line (LF or CRLF) and without trailing spaces and tabs; a UTF-8 byte order
/// mark at the start is skipped; a last line without a newline is still a line.
///
/// Two buffers take turns: while lines are taken from one, the next chunk of
/// the file is read into the other, by a background thread for large files,
/// so that the kernel's copy of the data overlaps the parsing. A line cut by
/// the chunk boundary is moved to the front of the next buffer, which keeps
/// room for one line of max_line bytes there.
class LineReader {
 public:
  static constexpr std::size_t kDefaultChunk = std::size_t{4} << 20;    ///< [bytes] per read
  static constexpr std::size_t kDefaultMaxLine = std::size_t{1} << 20;  ///< [bytes] longest line

  explicit LineReader(std::size_t chunk = kDefaultChunk, std::size_t max_line = kDefaultMaxLine);
  ~LineReader();
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;

  /// Opens `path` (closing any file open before, keeping the buffer). Throws
  /// InputError naming the path when it cannot be opened.
  void open(const std::string& path);
  void close();

  /// The next line, or false at the end of the file. Throws InputError naming
  /// file and line for a line longer than max_line, or one holding a NUL byte
  /// (a binary file given as text).
  bool next(std::string_view& line);

  /// Every complete line buffered now, as one view (reading first when the
  /// buffer holds no complete line), so that a caller can parse them in bulk;
  /// false at the end of the file. The view ends just after a
  /// '\n' or at the end of the file (then lastLineTerminated() is false), and
  /// stops before a line holding a NUL byte (the next call reports it). Line
  /// numbers do not advance: the caller reports the lines it used with
  /// countLines().
  bool nextBlock(std::string_view& block);
  void countLines(std::int64_t n) { line_number_ += n; }

  /// 1-based number of the line last returned (0 before the first).
  [[nodiscard]] std::int64_t lineNumber() const { return line_number_; }
  /// False when the line last returned was cut off by the end of the file
  /// (no newline after it): the sign of a recording that was interrupted.
  [[nodiscard]] bool lastLineTerminated() const { return terminated_; }
  [[nodiscard]] std::uint64_t fileSize() const { return file_size_; }
  /// The longest line next() takes for the open file, in bytes before its '\n'.
  [[nodiscard]] std::size_t maxLine() const { return max_line_; }
  [[nodiscard]] const std::string& path() const { return path_; }

  /// The line and the message of the last InputError this reader threw
  /// (after open), so that a caller reading ahead can report it later, at
  /// the line it would have had.
  struct Failure {
    std::int64_t line = 0;
    std::string what;
  };
  [[nodiscard]] const Failure& failure() const { return failure_; }

 private:
  struct Prefetch;

  bool refill();
  [[noreturn]] void fail(const std::string& what) const;
  [[noreturn]] void failLongLine();
  [[nodiscard]] char* buffer() const { return buffers_[current_].get(); }

  std::size_t chunk_limit_;     // configured chunk size
  std::size_t max_line_limit_;  // configured longest line
  std::size_t chunk_ = 0;       // in use for the open file (at most the limit)
  std::size_t max_line_ = 0;
  std::unique_ptr<char[]> buffers_[2];  // each: max_line_ bytes of room for a cut line, then a chunk
  std::size_t current_ = 0;             // the buffer lines are taken from
  std::unique_ptr<Prefetch> prefetch_;  // the reading thread, for large files
  std::FILE* file_ = nullptr;
  std::string path_;
  std::size_t begin_ = 0;       // first unread byte in buffer()
  std::size_t end_ = 0;         // one past the last valid byte in buffer()
  std::size_t scanned_ = 0;     // bytes from begin_ already searched for '\n'
  std::size_t nul_ = SIZE_MAX;  // position of the first NUL byte in buffer(), if any
  std::uint64_t file_size_ = 0;
  std::int64_t line_number_ = 0;
  bool eof_ = false;
  bool at_start_ = true;
  bool terminated_ = true;
  mutable Failure failure_;
};

/// What LineReader says of a line longer than `max_line` bytes.
std::string longLineMessage(std::size_t max_line = LineReader::kDefaultMaxLine);

inline bool isBlank(char c) { return c == ' ' || c == '\t'; }

/// strtod for what from_chars calls out of range (1e400 → inf, 1e-400 → 0).
double parseOutOfRange(const char* p, const char* end);

/// Appends the run of decimal digits at `q` (before `end`) to `digits`
/// (digits·10ⁿ + run) and returns the position after it, or nullptr once the
/// run is longer than `room` digits (`digits` is then meaningless). Eight
/// bytes at a time where eight can be read: the first byte that is not a
/// digit is found by a borrow-free test on all eight (digits are 0x30–0x39:
/// neither b − 0x30 nor b + 0x46 sets the high bit), and the run is converted
/// by three multiplications.
inline const char* appendDigits(const char* q, const char* end, std::uint64_t& digits, int room) {
  static constexpr std::uint64_t kPow10[9] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000};
  while (end - q >= 8) {
    std::uint64_t w = 0;
    std::memcpy(&w, q, 8);
    std::uint64_t d = w - 0x3030303030303030ULL;
    const std::uint64_t flags = (d | (w + 0x4646464646464646ULL)) & 0x8080808080808080ULL;
    const int n = flags != 0 ? __builtin_ctzll(flags) >> 3 : 8;  // little-endian: the first byte is the lowest
    if (n == 0) return q;
    if (n > room) return nullptr;
    room -= n;
    d <<= 8 * (8 - n);  // the run as the last n of eight digits, zeros before
    d = d * 10 + (d >> 8);
    d = (((d & 0x000000FF000000FFULL) * (100 + (1000000ULL << 32))) +
         (((d >> 16) & 0x000000FF000000FFULL) * (1 + (10000ULL << 32)))) >>
        32;
    digits = digits * kPow10[n] + (d & 0xFFFFFFFFULL);
    q += n;
    if (n < 8) return q;
  }
  for (; q < end && static_cast<unsigned>(*q - '0') < 10; ++q) {
    if (room-- == 0) return nullptr;
    digits = digits * 10 + static_cast<unsigned>(*q - '0');
  }
  return q;
}

/// The common short decimal number (at most 15 significant digits, a decimal
/// exponent of at most 22 either way after the point is taken into account,
/// e.g. "-0.123456", "7415.680000", "1e-05"), parsed directly: both the digits
/// and the power of ten are exact doubles, so one multiplication or division
/// rounds correctly and the value is the one std::from_chars gives (Clinger's
/// fast path). Returns nullptr when the text is anything else (more digits, a
/// larger exponent, nan, inf, a lone '.', an exponent without digits...), for
/// the caller to hand to from_chars.
inline const char* parseShortDouble(const char* p, const char* end, double& value) {
  static constexpr double kPow10[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                        1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  const char* q = p;
  const bool negative = q < end && *q == '-';
  if (negative) ++q;
  // 15 digits of any value stay below 2^53 (leading zeros count too).
  constexpr int kMaxDigits = 15;
  std::uint64_t digits = 0;
  const char* const first = q;
  q = appendDigits(q, end, digits, kMaxDigits);
  if (q == nullptr) return nullptr;
  int count = static_cast<int>(q - first);
  int exponent = 0;
  if (q < end && *q == '.') {
    ++q;
    const char* const frac = q;
    q = appendDigits(q, end, digits, kMaxDigits - count);
    if (q == nullptr) return nullptr;
    exponent = -static_cast<int>(q - frac);
    count += static_cast<int>(q - frac);
  }
  if (count == 0) return nullptr;
  if (q < end && (*q == 'e' || *q == 'E')) {
    const char* r = q + 1;
    const bool minus = r < end && *r == '-';
    if (r < end && (*r == '-' || *r == '+')) ++r;
    if (r == end || static_cast<unsigned>(*r - '0') >= 10) return nullptr;
    int e = 0;
    while (r < end && static_cast<unsigned>(*r - '0') < 10 && e < 1000) {
      e = e * 10 + (*r - '0');
      ++r;
    }
    if (r < end && static_cast<unsigned>(*r - '0') < 10) return nullptr;
    exponent += minus ? -e : e;
    q = r;
  }
  if (exponent < -22 || exponent > 22) return nullptr;
  const double m = static_cast<double>(digits);
  const double v = exponent < 0 ? m / kPow10[-exponent] : m * kPow10[exponent];
  value = negative ? -v : v;
  return q;
}

/// Parses one number starting exactly at `p` (std::from_chars: accepts -0,
/// exponents such as 2.8e-005, nan and inf; also a leading '+'). Returns the
/// position after it, or nullptr when `p` does not start a number.
/// `try_short` says whether to try parseShortDouble first; it is cleared when
/// that fails, so that the caller's next numbers, written alike (a 4x4 of
/// round-trip doubles), go to from_chars at once.
inline const char* parseDouble(const char* p, const char* end, double& value, bool& try_short) {
  // from_chars refuses a leading '+', which some writers emit.
  if (p < end && *p == '+' && end - p > 1 && p[1] != '-' && p[1] != '+') ++p;
  if (try_short && p < end && *p != '+') {
    const char* const q = parseShortDouble(p, end, value);
    if (q != nullptr) return q;
    try_short = false;
  }
  const std::from_chars_result r = std::from_chars(p, end, value);
  if (r.ec == std::errc()) return r.ptr;
  if (r.ec == std::errc::result_out_of_range) {
    value = parseOutOfRange(p, r.ptr);
    return r.ptr;
  }
  return nullptr;
}

inline const char* parseDouble(const char* p, const char* end, double& value) {
  bool try_short = true;
  return parseDouble(p, end, value, try_short);
}

/// Result of reading a list of numbers from a text field.
struct NumberList {
  int count = 0;         ///< numbers read (at most max + 1, to detect too many)
  std::string_view bad;  ///< the first token that is not a number, if any
};

/// Reads the numbers of `text` into `out` (room for `max`; one more is counted
/// but not stored so that "too many" can be told). Numbers are separated by
/// spaces/tabs and, when `commas` is set, by one comma. Inline: it runs for
/// every line of a recording.
inline NumberList parseNumbers(std::string_view text, double* out, int max, bool commas) {
  NumberList result;
  const char* p = text.data();
  const char* const end = p + text.size();
  const auto separator = [commas](char c) { return isBlank(c) || (commas && c == ','); };
  bool try_short = true;  // the numbers of one field are written alike
  while (p < end && isBlank(*p)) ++p;
  while (p < end) {
    double v = 0.0;
    const char* q = nullptr;
    // The "0 0 0 1" of every 4x4 (and "-0") are a quarter of a recording's
    // numbers and cost from_chars as much as long ones.
    if (static_cast<unsigned>(*p - '0') < 10 && (p + 1 == end || separator(p[1]))) {
      v = *p - '0';
      q = p + 1;
    } else if (*p == '-' && end - p >= 2 && p[1] == '0' && (p + 2 == end || separator(p[2]))) {
      v = -0.0;
      q = p + 2;
    } else {
      q = parseDouble(p, end, v, try_short);
    }
    if (q == nullptr || (q < end && !separator(*q))) {
      const char* stop = p;
      while (stop < end && !separator(*stop)) ++stop;
      if (stop == p) ++stop;
      result.bad = std::string_view(p, static_cast<std::size_t>(stop - p));
      return result;
    }
    if (result.count < max) out[result.count] = v;
    if (++result.count > max) return result;
    p = q;
    while (p < end && isBlank(*p)) ++p;
    if (commas && p < end && *p == ',') {
      ++p;
      while (p < end && isBlank(*p)) ++p;
    }
  }
  return result;
}

/// `text` without leading and trailing spaces/tabs (and a trailing CR).
inline std::string_view trim(std::string_view text) {
  std::size_t b = 0, e = text.size();
  while (b < e && isBlank(text[b])) ++b;
  while (e > b && (isBlank(text[e - 1]) || text[e - 1] == '\r')) --e;
  return text.substr(b, e - b);
}

/// Lower-case copy (ASCII), for extensions and keywords.
std::string toLower(std::string_view text);

/// Shortest text that reads back as exactly `value` (std::to_chars), in plain
/// notation for 1e-5 <= |value| < 1e15.
std::string_view formatDouble(double value, char (&buffer)[32]);

}  // namespace pivotal::io::detail
