#pragma once
// Recording any frame source into a PLUS sequence metafile as it streams
// (`pivotal record`).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"

namespace pivotal::io {

struct RecordOptions {
  std::string output;             ///< the .igs.mha to write
  std::string tool;               ///< empty: every tool of the source; else only this pose
  std::string reference;          ///< with `tool`: express it in this tool's frame
  std::int64_t max_frames = 0;    ///< stop after this many frames (0: no limit)
  double duration_s = 0.0;        ///< [s] stop once this much source time or wall time has passed (0: no limit)
  double flush_interval_s = 1.0;  ///< [s] wall clock between flushes of the file
};

/// What the caller asks for between frames: keep going, finish cleanly (a
/// first Ctrl-C), or stop at once keeping what was written (a second Ctrl-C
/// or SIGTERM). `frames_written` lets a test raise a signal at a set point.
enum class StopRequest { kNone, kFinish, kAbort };
using StopPoll = std::function<StopRequest(std::int64_t frames_written)>;

struct RecordResult {
  std::int64_t frames = 0;
  std::int64_t frames_invalid = 0;  ///< frames where some written pose is not OK
  std::vector<std::string> poses;   ///< pose names written (`StylusToTracker`, ...)
  /// "end of source", "--max-frames", "--duration", "interrupt", "abort", or a
  /// live source's end reason ("idle timeout", "server lost", "server too slow", ...)
  std::string stopped_by;
  bool aborted = false;               ///< stopped by StopRequest::kAbort
  std::vector<std::string> warnings;  ///< the source's warnings
  /// A live source that ended through a fault of its server (IgtlSource::failure):
  /// the frames before it are in the file; not a success.
  std::string failure;
};

/// Where a recording of `output` is kept until it is closed: `<target>.partial`,
/// beside the target of `output` (a symbolic link is followed).
std::string recordPartialPath(const std::string& output);

/// Throws InputError when recordPartialPath(output) exists: what a capture
/// that did not finish left (its frames, recoverable), which a new recording
/// of the same output would replace. The message says how to recover it.
void checkNoPartialRecording(const std::string& output);

/// Streams `source` into options.output. Frames are written as they arrive;
/// a background thread flushes the file (DimSize rewritten to the frames so
/// far) every flush_interval_s, so a crash keeps all but the last interval in
/// `<output>.partial`, which the PLUS reader recovers. On any stop (end,
/// limits, interrupt, abort) the file is closed with its true frame count and
/// renamed to options.output (to its target, when it is a symbolic link).
/// Throws io::InputError for bad input (the partial file this call made is
/// then removed) and, before reading a frame, when a `.partial` of an earlier
/// capture is there (checkNoPartialRecording: it is never replaced).
RecordResult recordSource(std::unique_ptr<FrameSource> source, const RecordOptions& options, const StopPoll& poll);

}  // namespace pivotal::io
