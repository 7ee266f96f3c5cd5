#include "pivotal/io/tool_stream.h"

#include <algorithm>
#include <stdexcept>

#include "pivotal/io/error.h"

namespace pivotal::io {

namespace {

std::string listNames(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "no tools" : out;
}

// Position of the last "To" followed by a capital (`StylusToTracker`: 6), or npos.
std::size_t lastTo(const std::string& name) {
  for (std::size_t i = name.size() >= 3 ? name.size() - 3 : 0; i >= 1 && i + 2 < name.size(); --i)
    if (name[i] == 'T' && name[i + 1] == 'o' && name[i + 2] >= 'A' && name[i + 2] <= 'Z') return i;
  return std::string::npos;
}

// The tool part of a pose name: `Stylus` of `StylusToTracker` (or the name).
std::string toolPart(const std::string& name) {
  const std::size_t at = lastTo(name);
  return at == std::string::npos ? name : name.substr(0, at);
}

// The frame a pose is expressed in: `Tracker` of `StylusToTracker`; names
// without "To" (old PLUS fields) are tracker poses.
std::string parentPart(const std::string& name) {
  const std::size_t at = lastTo(name);
  return at == std::string::npos ? "Tracker" : name.substr(at + 2);
}

}  // namespace

std::size_t resolveTool(const std::vector<std::string>& available, const std::string& requested,
                        const std::string& source_description) {
  for (const std::string& candidate : {requested, requested + "ToTracker", requested + "ToReference"})
    for (std::size_t i = 0; i < available.size(); ++i)
      if (available[i] == candidate) return i;
  throwInputError(source_description, 0, "no tool '" + requested + "' (the source has: " + listNames(available) + ")");
}

ToolStream::ToolStream(std::unique_ptr<FrameSource> source, const std::string& tool, const std::string& reference)
    : source_(std::move(source)) {
  if (!source_) throw std::invalid_argument("ToolStream: no source");
  const std::vector<std::string>& names = source_->tools();
  const std::string where = source_->describe();
  if (tool.empty() && names.size() != 1)
    throwInputError(where, 0, "name the tool (--tool): the source has " + listNames(names));
  const std::string tool_name = tool.empty() ? names[0] : tool;
  tool_index_ = names.size();
  // Aliases (an NDI port) only when no pose name matches.
  const bool named = std::find(names.begin(), names.end(), tool_name) != names.end() ||
                     std::find(names.begin(), names.end(), tool_name + "ToTracker") != names.end() ||
                     std::find(names.begin(), names.end(), tool_name + "ToReference") != names.end();
  if (!named)
    for (std::size_t i = 0; i < names.size() && tool_index_ == names.size(); ++i)
      for (const std::string& alias : source_->toolAliases(i))
        if (alias == tool_name) tool_index_ = i;
  if (tool_index_ == names.size()) tool_index_ = resolveTool(names, tool_name, where);
  tool_pose_name_ = names[tool_index_];
  if (reference.empty()) return;

  const std::string ref = toolPart(reference);
  frame_name_ = ref;
  const std::string direct = toolPart(tool_name) + "To" + ref;
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == direct) {
      tool_index_ = i;
      tool_pose_name_ = direct;
      return;
    }
  reference_index_ = resolveTool(names, reference, where);
  const std::string& tool_pose = names[tool_index_];
  const std::string& ref_pose = names[reference_index_];
  if (reference_index_ == tool_index_)
    throwInputError(where, 0, "tool and reference are the same pose (" + tool_pose + ")");
  if (parentPart(tool_pose) != parentPart(ref_pose))
    throwInputError(where, 0, "cannot express " + tool_pose + " relative to " + ref_pose +
                                  ": they are poses in different frames");
  use_reference_ = true;
  tool_pose_name_ = toolPart(tool_pose) + "To" + ref;
}

bool ToolStream::next(TrackedPose& out) {
  if (!source_->next(frame_)) return false;
  out.index = frame_.index;
  out.timestamp_s = frame_.timestamp_s;
  const ToolSample& tool = frame_.tools[tool_index_];
  if (!use_reference_) {
    out.pose = tool.tracker_from_tool;
    out.status = tool.status;
    return true;
  }
  // reference_from_tool = reference_from_tracker * tracker_from_tool; when
  // either pose is unusable the result carries that pose's reason (the tool's first).
  const ToolSample& ref = frame_.tools[reference_index_];
  out.status = tool.status != PoseStatus::kOk ? tool.status : ref.status;
  out.pose = out.status == PoseStatus::kOk
                 ? Pose(ref.tracker_from_tool.inverse(Eigen::Isometry) * tool.tracker_from_tool)
                 : Pose::Identity();
  return true;
}

}  // namespace pivotal::io
