#pragma once
// Reading 4x4 matrix text: one file of consecutive matrices, or a folder with
// one matrix per file (FORMATS.md, "4×4 matrix text").

#include <memory>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"

namespace pivotal::io {

/// Streams 4x4 matrices (4 lines of 4 numbers, whitespace or comma separated;
/// blank and `#` lines between them allowed; last row 0 0 0 1) as the poses of
/// one tool `<tool_name>ToTracker`. A folder is read file by file in natural
/// name order; when every file is named by a number of 16 or more digits (as
/// scikit-surgery names them by nanosecond timestamps) the name gives the time,
/// otherwise frames are timed by index [s].
class MatrixReader final : public FrameSource {
 public:
  MatrixReader(const std::string& path, const std::string& tool_name = "Tool");
  ~MatrixReader() override;

  [[nodiscard]] const std::vector<std::string>& tools() const override;
  bool next(Frame& frame) override;
  [[nodiscard]] std::string describe() const override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Natural order: runs of digits compare by value ("2" < "10"), the rest by
/// character; equal values fall back to plain comparison.
bool naturalLess(const std::string& a, const std::string& b);

}  // namespace pivotal::io
