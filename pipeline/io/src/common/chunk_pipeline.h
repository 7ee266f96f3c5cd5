#pragma once
// Parsing the rest of a large text file on two worker threads, in pieces cut
// at line ends and handed back in file order.
//
// Written here rather than taken from oneTBB: its parallel_pipeline pushes
// every piece through to the end stage at its own pace, while a FrameSource is
// pulled one frame at a time by its caller (who may stop early or throw), so
// the last stage would have to block a TBB worker until the caller asks for
// more. A pair of std::threads with one mutex is small, bounded and visible
// to ThreadSanitizer.

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "text_scan.h"

namespace pivotal::io::detail {

/// When the readers parse in parallel, and in what pieces.
struct ParallelReadConfig {
  std::uint64_t min_file_bytes = 0;  ///< smaller files are parsed by the calling thread alone
  std::size_t chunk_bytes = 0;       ///< [bytes] per piece (a piece always holds whole lines)
};
/// The defaults (files of 8 MiB and more, pieces of 1 MiB), or the test
/// setting of io::setParallelReadForTesting.
ParallelReadConfig parallelReadConfig();
/// Pieces parsed by worker threads since the program started (tests check
/// that the parallel path ran).
std::uint64_t parallelChunksParsed();

/// A piece of the file and what a worker made of it. A reader derives its own
/// piece: parse() runs on a worker thread, reads only text() and what the
/// reader fixed before the pipeline started, and keeps the input errors it
/// finds with their lines; anything it throws (no memory...) is kept in
/// exception(). The reader then takes the results on its own thread, in file
/// order. Line numbers inside a piece count from 1 at its first line.
class TextChunk {
 public:
  TextChunk() = default;
  TextChunk(const TextChunk&) = delete;
  TextChunk& operator=(const TextChunk&) = delete;
  virtual ~TextChunk() = default;

  virtual void parse() = 0;

  /// Whole lines, each ending in '\n', except that the last piece of a file
  /// whose last line has no newline ends without one (terminated() false).
  [[nodiscard]] std::string_view text() const { return {buffer_.data(), size_}; }
  [[nodiscard]] bool terminated() const { return terminated_; }
  /// What parse() threw, if anything.
  [[nodiscard]] const std::exception_ptr& exception() const { return exception_; }

 private:
  friend class ChunkPipeline;
  std::vector<char> buffer_;  // reused: it grows to the largest piece, which is bounded
  std::size_t size_ = 0;
  bool terminated_ = true;
  std::exception_ptr exception_;
  bool parsed_ = false;  // guarded by the pipeline's mutex
};

/// Pieces in flight: two being parsed, one handed out, one read ahead.
inline constexpr std::size_t kChunksInFlight = 4;

/// Reads the rest of `lines` (LineReader::nextBlock, so that its checks, NUL
/// bytes and overlong lines, stay the same) into at most `slots.size()`
/// pieces in flight, which two worker threads parse while the caller takes
/// the earliest one. Memory is bounded by the pieces and the reader's buffers.
/// One line of a piece: the line as LineReader::next gives it (without its
/// end and trailing blanks), its length before that ('\r' included), and
/// where the next one starts.
struct PieceLine {
  std::string_view line;
  std::size_t raw = 0;
  const char* next = nullptr;
};
inline PieceLine pieceLine(const char* p, const char* end) {
  const void* nl = std::memchr(p, '\n', static_cast<std::size_t>(end - p));
  const char* stop = nl != nullptr ? static_cast<const char*>(nl) : end;
  PieceLine l;
  l.next = nl != nullptr ? stop + 1 : end;
  l.raw = static_cast<std::size_t>(stop - p);
  while (stop > p && (stop[-1] == '\r' || isBlank(stop[-1]))) --stop;
  l.line = std::string_view(p, static_cast<std::size_t>(stop - p));
  return l;
}

/// The lines of a piece one at a time (pieceLine), counted from 1.
class PieceLines {
 public:
  explicit PieceLines(std::string_view text) : p_(text.data()), end_(text.data() + text.size()) {}
  bool next(PieceLine& line) {
    if (p_ == end_) return false;
    line = pieceLine(p_, end_);
    p_ = line.next;
    ++count_;
    return true;
  }
  /// The number of the line last given.
  [[nodiscard]] std::int64_t count() const { return count_; }
  /// Whether the line last given was the last of the piece.
  [[nodiscard]] bool atEnd() const { return p_ == end_; }

 private:
  const char* p_;
  const char* end_;
  std::int64_t count_ = 0;
};

class ChunkPipeline {
 public:
  ChunkPipeline(LineReader& lines, std::vector<std::unique_ptr<TextChunk>> slots, std::size_t chunk_bytes);
  ~ChunkPipeline();
  ChunkPipeline(const ChunkPipeline&) = delete;
  ChunkPipeline& operator=(const ChunkPipeline&) = delete;

  /// The next piece in file order, parsed; nullptr at the end of the file.
  /// The piece returned before goes back to be refilled. When reading failed
  /// (a NUL byte, an overlong line, a read error) after the pieces handed out
  /// so far, throws the InputError the reader would have thrown, its line
  /// counted after `lines_before`, the number of the last line of those
  /// pieces.
  TextChunk* next(std::int64_t lines_before);

 private:
  bool fill(TextChunk& chunk);
  void work();

  LineReader& lines_;
  std::size_t chunk_bytes_;
  std::int64_t first_line_;  // lines.lineNumber() when the pipeline started
  std::string_view block_;   // the reader's block being cut into pieces
  std::size_t block_pos_ = 0;
  bool block_terminated_ = true;
  bool reading_done_ = false;
  bool failed_ = false;
  LineReader::Failure failure_;

  std::vector<std::unique_ptr<TextChunk>> slots_;
  std::vector<TextChunk*> free_;  // main thread only
  TextChunk* handed_ = nullptr;   // main thread only

  std::mutex mutex_;
  std::condition_variable work_ready_, chunk_parsed_;
  std::deque<TextChunk*> queue_;     // to parse, in file order
  std::deque<TextChunk*> in_order_;  // every piece in flight, in file order
  bool stop_ = false;
  std::vector<std::thread> workers_;  // last: they start once the members above exist
};

/// The pipeline for the rest of `lines` when its file is large enough for
/// one (parallelReadConfig), else null; `make()` makes one empty piece.
template <class Make>
std::unique_ptr<ChunkPipeline> startChunkPipeline(LineReader& lines, Make&& make) {
  const ParallelReadConfig config = parallelReadConfig();
  if (lines.fileSize() < config.min_file_bytes) return nullptr;
  std::vector<std::unique_ptr<TextChunk>> slots;
  for (std::size_t i = 0; i < kChunksInFlight; ++i) slots.push_back(make());
  return std::make_unique<ChunkPipeline>(lines, std::move(slots), config.chunk_bytes);
}

}  // namespace pivotal::io::detail
