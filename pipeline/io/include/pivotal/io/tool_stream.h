#pragma once
// Picking one tool's poses out of a frame source, optionally relative to a
// reference tool (DESIGN.md, "Naming tools").

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"

namespace pivotal::io {

/// The tool part of a pose name: `Stylus` of `StylusToTracker` (the last
/// `To` followed by a capital); a name without one is itself.
std::string toolPart(const std::string& pose_name);

/// The frame a pose is expressed in: `Tracker` of `StylusToTracker`; names
/// without `To` (old PLUS fields) are tracker poses.
std::string parentPart(const std::string& pose_name);

/// Resolves a user's tool name against a source's pose names:
/// an exact match wins; otherwise `NAME` finds `NAMEToTracker`, then
/// `NAMEToReference`. Throws InputError listing the names the source has.
std::size_t resolveTool(const std::vector<std::string>& available, const std::string& requested,
                        const std::string& source_description);

/// The same against a source, which may also know other names for its tools
/// (FrameSource::toolAliases, e.g. an NDI port): those are tried only when no
/// pose name matches.
std::size_t resolveTool(const FrameSource& source, const std::string& requested);

/// Which poses of a source give the tool, optionally relative to a reference.
struct ToolSelection {
  std::size_t tool_index = 0;       ///< index into FrameSource::tools()
  std::size_t reference_index = 0;  ///< meaningful when use_reference
  /// Compose reference_from_tracker * tracker_from_tool per frame; false when
  /// there is no reference or the source carries `TOOLToREFERENCE` itself.
  bool use_reference = false;
  std::string tool_pose_name;          ///< "StylusToTracker", or "StylusToReference" (taken or composed)
  std::string frame_name = "tracker";  ///< "tracker" or the reference tool's name
};

/// The one tool resolver of calibration, recording and digitizing (DESIGN.md,
/// "Naming tools"). `tool` may be empty when the source holds exactly one
/// tool. Throws InputError naming the source when a name matches nothing,
/// tool and reference are one pose, or the two are poses in different frames.
ToolSelection selectTool(const FrameSource& source, const std::string& tool, const std::string& reference);

/// One pose of the selected tool, expressed in the tracker frame or, with a
/// reference, in the reference tool's frame.
struct TrackedPose {
  std::int64_t index = 0;
  double timestamp_s = 0.0;
  Pose pose = Pose::Identity();  ///< tracker_from_tool, or reference_from_tool
  PoseStatus status = PoseStatus::kMissing;
};

/// Wraps a source and yields the selected tool's poses. With a reference, the
/// pose is reference_from_tracker * tracker_from_tool, invalid when either is;
/// a source that already carries `TOOLToREFERENCE` is used directly.
class ToolStream {
 public:
  /// `tool` may be empty when the source holds exactly one tool.
  ToolStream(std::unique_ptr<FrameSource> source, const std::string& tool, const std::string& reference = {});

  bool next(TrackedPose& out);

  /// The pose the stream yields, e.g. "StylusToTracker", or "StylusToReference"
  /// (taken from the source or composed).
  [[nodiscard]] const std::string& toolPoseName() const { return selection_.tool_pose_name; }
  /// "tracker" or the reference tool's name.
  [[nodiscard]] const std::string& frameName() const { return selection_.frame_name; }
  [[nodiscard]] FrameSource& source() { return *source_; }

 private:
  std::unique_ptr<FrameSource> source_;
  Frame frame_;
  ToolSelection selection_;
};

}  // namespace pivotal::io
