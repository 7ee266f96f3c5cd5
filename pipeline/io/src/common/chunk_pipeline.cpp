#include "chunk_pipeline.h"

#include <algorithm>
#include <atomic>
#include <cstring>

#include "pivotal/io/error.h"
#include "pivotal/io/frame_source.h"

namespace pivotal::io {

namespace {

// Files from 8 MiB on (where the reader also reads ahead) are parsed in
// pieces of 1 MiB: a few hundred microseconds of parsing each, so that the
// hand-overs cost nothing next to it and four pieces in flight stay small.
constexpr std::uint64_t kDefaultMinFile = std::uint64_t{8} << 20;
constexpr std::size_t kDefaultChunk = std::size_t{1} << 20;

std::atomic<std::size_t> test_chunk_bytes{0};
std::atomic<std::uint64_t> chunks_parsed{0};

}  // namespace

void setParallelReadForTesting(std::size_t chunk_bytes) { test_chunk_bytes.store(chunk_bytes); }

namespace detail {

ParallelReadConfig parallelReadConfig() {
  const std::size_t test = test_chunk_bytes.load();
  if (test == kReadOnOneThread) return {UINT64_MAX, kDefaultChunk};
  if (test > 0) return {0, test};
  return {kDefaultMinFile, kDefaultChunk};
}

std::uint64_t parallelChunksParsed() { return chunks_parsed.load(); }

ChunkPipeline::ChunkPipeline(LineReader& lines, std::vector<std::unique_ptr<TextChunk>> slots, std::size_t chunk_bytes)
    : lines_(lines),
      chunk_bytes_(std::max<std::size_t>(chunk_bytes, 1)),
      first_line_(lines.lineNumber()),
      slots_(std::move(slots)) {
  for (auto it = slots_.rbegin(); it != slots_.rend(); ++it) free_.push_back(it->get());
  for (int i = 0; i < 2; ++i) workers_.emplace_back([this] { work(); });
}

ChunkPipeline::~ChunkPipeline() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  work_ready_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void ChunkPipeline::work() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    work_ready_.wait(lock, [this] { return stop_ || !queue_.empty(); });
    if (stop_) return;
    TextChunk* chunk = queue_.front();
    queue_.pop_front();
    lock.unlock();
    chunk->exception_ = nullptr;
    try {
      chunk->parse();
    } catch (...) {
      chunk->exception_ = std::current_exception();
    }
    chunks_parsed.fetch_add(1, std::memory_order_relaxed);
    lock.lock();
    chunk->parsed_ = true;
    chunk_parsed_.notify_all();
  }
}

// Copies the next piece of the reader's block into `chunk`: about
// chunk_bytes_, ended after a '\n' (the block holds whole lines, but for
// a last line cut off by the end of the file).
bool ChunkPipeline::fill(TextChunk& chunk) {
  if (block_pos_ == block_.size()) {
    if (reading_done_) return false;
    try {
      if (!lines_.nextBlock(block_)) {
        reading_done_ = true;
        return false;
      }
    } catch (const InputError&) {
      // Reported once the pieces before it are handed out, at its line then.
      failure_ = lines_.failure();
      failed_ = reading_done_ = true;
      return false;
    }
    block_pos_ = 0;
    block_terminated_ = lines_.lastLineTerminated();
  }
  const std::size_t rest = block_.size() - block_pos_;
  std::size_t take = rest;
  if (rest > chunk_bytes_) {
    const char* from = block_.data() + block_pos_;
    const void* nl = ::memrchr(from, '\n', chunk_bytes_);
    if (nl == nullptr) nl = std::memchr(from + chunk_bytes_, '\n', rest - chunk_bytes_);
    if (nl != nullptr) take = static_cast<std::size_t>(static_cast<const char*>(nl) - from) + 1;
  }
  if (chunk.buffer_.size() < take) chunk.buffer_.resize(take);
  std::memcpy(chunk.buffer_.data(), block_.data() + block_pos_, take);
  chunk.size_ = take;
  block_pos_ += take;
  chunk.terminated_ = block_pos_ < block_.size() || block_terminated_;
  return true;
}

TextChunk* ChunkPipeline::next(std::int64_t lines_before) {
  if (handed_ != nullptr) {
    free_.push_back(handed_);
    handed_ = nullptr;
  }
  while (!free_.empty()) {
    TextChunk* chunk = free_.back();
    if (!fill(*chunk)) break;
    free_.pop_back();
    in_order_.push_back(chunk);
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      chunk->parsed_ = false;
      queue_.push_back(chunk);
    }
    work_ready_.notify_one();
  }
  if (in_order_.empty()) {
    if (failed_) throwInputError(lines_.path(), failure_.line - first_line_ + lines_before, failure_.what);
    return nullptr;
  }
  TextChunk* chunk = in_order_.front();
  {
    std::unique_lock<std::mutex> lock(mutex_);
    chunk_parsed_.wait(lock, [chunk] { return chunk->parsed_; });
  }
  in_order_.pop_front();
  handed_ = chunk;
  return chunk;
}

}  // namespace detail

}  // namespace pivotal::io
