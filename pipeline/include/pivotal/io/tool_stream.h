#pragma once
// Picking one tool's poses out of a frame source, optionally relative to a
// reference tool (DESIGN.md, "Naming tools").

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"

namespace pivotal::io {

/// Resolves a user's tool name against a source's pose names:
/// an exact match wins; otherwise `NAME` finds `NAMEToTracker`, then
/// `NAMEToReference`. Throws InputError listing the names the source has.
std::size_t resolveTool(const std::vector<std::string>& available, const std::string& requested,
                        const std::string& source_description);

/// One pose of the selected tool, expressed in the tracker frame or, with a
/// reference, in the reference tool's frame.
struct TrackedPose {
  std::int64_t index = 0;
  double timestamp_s = 0.0;
  Pose pose = Pose::Identity();   ///< tracker_from_tool, or reference_from_tool
  PoseStatus status = PoseStatus::kMissing;
};

/// Wraps a source and yields the selected tool's poses. With a reference, the
/// pose is reference_from_tracker * tracker_from_tool, invalid when either is;
/// a source that already carries `TOOLToREFERENCE` is used directly.
class ToolStream {
 public:
  /// `tool` may be empty when the source holds exactly one tool.
  ToolStream(std::unique_ptr<FrameSource> source, const std::string& tool,
             const std::string& reference = {});

  bool next(TrackedPose& out);

  /// The pose the stream yields, e.g. "StylusToTracker", or "StylusToReference"
  /// (taken from the source or composed).
  [[nodiscard]] const std::string& toolPoseName() const { return tool_pose_name_; }
  /// "tracker" or the reference tool's name.
  [[nodiscard]] const std::string& frameName() const { return frame_name_; }
  [[nodiscard]] FrameSource& source() { return *source_; }

 private:
  std::unique_ptr<FrameSource> source_;
  Frame frame_;
  std::size_t tool_index_ = 0;
  std::size_t reference_index_ = 0;
  bool use_reference_ = false;
  std::string tool_pose_name_;
  std::string frame_name_ = "tracker";
};

}  // namespace pivotal::io
