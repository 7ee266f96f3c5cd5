#pragma once
// Writing PLUS sequence metafiles (.igs.mha) that PLUS and 3D Slicer read.

#include <cstdint>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"

namespace pivotal::io {

/// The frame field name a pose is written under: `AToB` gives `AToBTransform`;
/// a name without "To" before a capital (`Stylus`, `Tool`) gives
/// `<name>ToTrackerTransform`.
std::string plusTransformField(const std::string& pose_name);

/// Streams frames into a PLUS sequence metafile as they come. Like PLUS, the
/// header's DimSize is padded and rewritten on close(); a file cut short by a
/// crash has all frames flushed so far and is recovered by the reader.
/// Field names: a pose name `AToB` becomes `AToBTransform`; a name without
/// "To" becomes `<name>ToTrackerTransform`.
class PlusSequenceWriter {
 public:
  /// Opens `path` for writing (truncating). Throws InputError naming the path
  /// on failure.
  PlusSequenceWriter(std::string path, std::vector<std::string> pose_names);
  ~PlusSequenceWriter();  ///< closes if still open (errors swallowed: call close())
  PlusSequenceWriter(const PlusSequenceWriter&) = delete;
  PlusSequenceWriter& operator=(const PlusSequenceWriter&) = delete;

  /// Appends one frame; `frame.tools` follows the order of pose_names.
  /// Frame numbers in the file count from 0 in call order.
  void write(const Frame& frame);
  /// Pushes buffered frames to the OS, with DimSize rewritten to the frames
  /// so far (a file cut short after a flush declares what it holds).
  void flush();
  /// Rewrites DimSize with the true count, writes the closing line and closes.
  /// Throws InputError on a write failure.
  void close();

  [[nodiscard]] std::int64_t framesWritten() const { return frames_; }
  /// A write, flush or close failed (full disk): the file on disk is cut
  /// short and is never completed.
  [[nodiscard]] bool failed() const { return failed_; }

 private:
  std::string path_;
  std::vector<std::string> fields_;
  std::ofstream out_;
  std::string text_;  // one frame's lines, reused
  std::streamoff dimsize_offset_ = 0;
  std::int64_t frames_ = 0;
  bool open_ = false;
  bool failed_ = false;
  // The full-disk fault of the tests (atomic_file.h). Not an AtomicFileWriter:
  // a recording must outlive a crash as it is, with DimSize rewritten in place.
  long long fail_after_ = -1;
  std::int64_t appended_ = 0;  // bytes appended to the file

  void append(const std::string& bytes);
  void rewriteDimSize();
  void check(const char* what);
};

/// A whole recording written atomically: `write` fills a writer on a
/// temporary file beside outputTarget(path) (atomic_file.h), renamed over
/// the target once closed; on any failure the temporary file is removed and
/// the target is untouched. Throws InputError naming `path`.
void writeRecordingAtomic(const std::string& path, const std::vector<std::string>& pose_names,
                          const std::function<void(PlusSequenceWriter&)>& write);

}  // namespace pivotal::io
