#include "pivotal/io/record.h"

#include <sys/stat.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <mutex>
#include <thread>

#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/igtl_source.h"
#include "pivotal/io/plus_writer.h"
#include "pivotal/io/tool_stream.h"

namespace pivotal::io {

namespace {

using Clock = std::chrono::steady_clock;

// The writer behind a mutex, flushed by a thread of its own on the wall
// clock: a live source may block for a long time inside next(), and the
// frames before such a silence must reach the disk all the same.
class FlushedWriter {
 public:
  FlushedWriter(const std::string& path, const std::vector<std::string>& poses, double interval_s)
      : writer_(path, poses), interval_(std::chrono::duration<double>(interval_s > 0.0 ? interval_s : 1.0)) {
    thread_ = std::thread([this] { run(); });
  }
  ~FlushedWriter() { stop(); }
  FlushedWriter(const FlushedWriter&) = delete;
  FlushedWriter& operator=(const FlushedWriter&) = delete;

  void write(const io::Frame& frame) {
    const std::lock_guard<std::mutex> lock(mutex_);
    writer_.write(frame);
    dirty_ = true;
  }
  void close() {
    stop();
    writer_.close();
  }
  [[nodiscard]] std::int64_t frames() const { return writer_.framesWritten(); }
  [[nodiscard]] bool failed() const { return writer_.failed(); }

 private:
  void run() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!done_) {
      wake_.wait_for(lock, interval_, [this] { return done_; });
      if (done_ || !dirty_) continue;
      try {
        writer_.flush();
      } catch (const io::InputError&) {
        // A failed flush (full disk) shows again in write() or close(), which
        // report it; the flushing thread must not end the program.
      }
      dirty_ = false;
    }
  }
  void stop() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  io::PlusSequenceWriter writer_;
  std::chrono::duration<double> interval_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool dirty_ = false;
  bool done_ = false;
  std::thread thread_;  // last: starts once the members above exist
};

// Frames of the source, either whole or reduced to one (relative) pose.
class Feed {
 public:
  Feed(std::unique_ptr<io::FrameSource> source, const RecordOptions& o) {
    if (o.tool.empty()) {
      if (!o.reference.empty()) io::throwInputError(source->describe(), 0, "--reference needs --tool");
      source_ = std::move(source);
      poses_ = source_->tools();
    } else {
      stream_ = std::make_unique<io::ToolStream>(std::move(source), o.tool, o.reference);
      poses_ = {stream_->toolPoseName()};
    }
  }
  bool next(io::Frame& out) {
    if (source_) return source_->next(out);
    io::TrackedPose p;
    if (!stream_->next(p)) return false;
    out.index = p.index;
    out.timestamp_s = p.timestamp_s;
    out.tools.resize(1);
    out.tools[0].status = p.status;
    out.tools[0].tracker_from_tool = p.pose;
    return true;
  }
  io::FrameSource& source() { return source_ ? *source_ : stream_->source(); }
  [[nodiscard]] const std::vector<std::string>& poses() const { return poses_; }

 private:
  std::unique_ptr<io::FrameSource> source_;
  std::unique_ptr<io::ToolStream> stream_;
  std::vector<std::string> poses_;
};

RecordResult record(Feed& feed, FlushedWriter& writer, const RecordOptions& o, const StopPoll& poll) {
  RecordResult r;
  r.poses = feed.poses();
  r.stopped_by = "end of source";
  const Clock::time_point start = Clock::now();
  io::Frame frame;
  double first_time = 0.0;
  for (;;) {
    const StopRequest request = poll ? poll(writer.frames()) : StopRequest::kNone;
    if (request != StopRequest::kNone) {
      r.aborted = request == StopRequest::kAbort;
      r.stopped_by = r.aborted ? "abort" : "interrupt";
      break;
    }
    if (o.max_frames > 0 && writer.frames() >= o.max_frames) {
      r.stopped_by = "--max-frames";
      break;
    }
    if (o.duration_s > 0.0 && std::chrono::duration<double>(Clock::now() - start).count() >= o.duration_s) {
      r.stopped_by = "--duration";
      break;
    }
    if (!feed.next(frame)) {
      // A live source ends its stream when a signal sets its stop flag: the
      // request says which it was (a SIGTERM aborts, exit 143).
      const StopRequest last = poll ? poll(writer.frames()) : StopRequest::kNone;
      if (last != StopRequest::kNone) {
        r.aborted = last == StopRequest::kAbort;
        r.stopped_by = r.aborted ? "abort" : "interrupt";
      }
      if (const auto* live = dynamic_cast<const IgtlSource*>(&feed.source())) {
        r.failure = live->failure();
        if (r.stopped_by == "end of source" && !live->endReason().empty()) r.stopped_by = live->endReason();
      }
      break;
    }
    if (writer.frames() == 0) first_time = frame.timestamp_s;
    if (o.duration_s > 0.0 && frame.timestamp_s - first_time >= o.duration_s) {
      r.stopped_by = "--duration";
      break;
    }
    writer.write(frame);
    for (const io::ToolSample& s : frame.tools)
      if (s.status != PoseStatus::kOk) {
        ++r.frames_invalid;
        break;
      }
  }
  r.frames = writer.frames();
  r.warnings = feed.source().warnings();
  return r;
}

}  // namespace

std::string recordPartialPath(const std::string& output) { return linkTarget(output) + ".partial"; }

void checkNoPartialRecording(const std::string& output) {
  const std::string partial = recordPartialPath(output);
  struct stat st {};
  if (::lstat(partial.c_str(), &st) != 0) return;
  io::throwInputError(output, 0,
                      "not recorded: " + partial +
                          " is there, left by a capture that did not finish (pivotal reads it back, recovering its "
                          "complete frames: pivotal record " +
                          partial +
                          " -o NEW.igs.mha), and recording again would replace it; move it aside (or delete it), "
                          "then record again");
}

RecordResult recordSource(std::unique_ptr<io::FrameSource> source, const RecordOptions& o, const StopPoll& poll) {
  if (!source) throw std::invalid_argument("recordSource: no source");
  if (o.output.empty()) throw std::invalid_argument("recordSource: no output path");
  Feed feed(std::move(source), o);
  // The final name appears only once the file is closed; until then a crash
  // leaves `<output>.partial` (beside the target of a symbolic link), readable
  // as a PLUS file cut short. One that is already there is what an earlier
  // capture left: never replaced.
  checkNoPartialRecording(o.output);
  const std::string target = outputTarget(o.output);
  const std::string partial = target + ".partial";
  std::error_code ec;
  RecordResult r;
  std::unique_ptr<FlushedWriter> writer;
  try {
    writer = std::make_unique<FlushedWriter>(partial, feed.poses(), o.flush_interval_s);
    r = record(feed, *writer, o, poll);
    writer->close();
  } catch (const io::InputError& e) {
    // A write that failed (full disk) after frames were captured: those
    // frames are the user's data, so the file cut short stays, under its
    // .partial name (never the output name: it is not complete).
    const bool keep = writer && writer->failed() && writer->frames() > 0;
    writer.reset();
    if (!keep) {
      std::filesystem::remove(partial, ec);
      throw;
    }
    io::throwInputError(o.output, 0,
                        std::string("not written: ") + e.what() +
                            "; the frames that reached the disk "
                            "are kept in " +
                            partial +
                            " (cut short; pivotal reads it back, recovering "
                            "its complete frames)");
  } catch (...) {
    writer.reset();
    std::filesystem::remove(partial, ec);
    throw;
  }
  std::filesystem::rename(partial, target, ec);
  if (ec) io::throwInputError(o.output, 0, "cannot rename " + partial + " to it: " + ec.message());
  return r;
}

}  // namespace pivotal::io
