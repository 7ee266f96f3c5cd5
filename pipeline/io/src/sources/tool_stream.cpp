#include "pivotal/io/tool_stream.h"

#include <algorithm>
#include <optional>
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

std::optional<std::size_t> findPose(const std::vector<std::string>& names, const std::string& pose) {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == pose) return i;
  return std::nullopt;
}

}  // namespace

std::string toolPart(const std::string& pose_name) {
  const std::size_t at = lastTo(pose_name);
  return at == std::string::npos ? pose_name : pose_name.substr(0, at);
}

std::string parentPart(const std::string& pose_name) {
  const std::size_t at = lastTo(pose_name);
  return at == std::string::npos ? "Tracker" : pose_name.substr(at + 2);
}

std::size_t resolveTool(const std::vector<std::string>& available, const std::string& requested,
                        const std::string& source_description) {
  for (const std::string& candidate : {requested, requested + "ToTracker", requested + "ToReference"})
    if (const auto i = findPose(available, candidate)) return *i;
  throwInputError(source_description, 0, "no tool '" + requested + "' (the source has: " + listNames(available) + ")");
}

std::size_t resolveTool(const FrameSource& source, const std::string& requested) {
  const std::vector<std::string>& names = source.tools();
  for (const std::string& candidate : {requested, requested + "ToTracker", requested + "ToReference"})
    if (const auto i = findPose(names, candidate)) return *i;
  for (std::size_t i = 0; i < names.size(); ++i)
    for (const std::string& alias : source.toolAliases(i))
      if (alias == requested) return i;
  return resolveTool(names, requested, source.describe());  // throws, listing the names
}

ToolSelection selectTool(const FrameSource& source, const std::string& tool, const std::string& reference) {
  const std::vector<std::string>& names = source.tools();
  const std::string where = source.describe();
  if (tool.empty() && names.size() != 1)
    throwInputError(where, 0, "name the tool (--tool): the source has " + listNames(names));
  ToolSelection sel;
  sel.tool_index = resolveTool(source, tool.empty() ? names[0] : tool);
  sel.tool_pose_name = names[sel.tool_index];
  if (reference.empty()) return sel;

  // A source that carries TOOLToREFERENCE itself (PLUS does) is used directly.
  const std::string tool_part = toolPart(sel.tool_pose_name);
  const auto direct = [&](const std::string& ref) {
    const auto i = findPose(names, tool_part + "To" + ref);
    if (i) {
      sel.tool_index = *i;
      sel.tool_pose_name = names[*i];
      sel.frame_name = ref;
    }
    return i.has_value();
  };
  if (direct(toolPart(reference))) return sel;
  sel.reference_index = resolveTool(source, reference);
  const std::string ref = toolPart(names[sel.reference_index]);
  if (direct(ref)) return sel;
  const std::string& tool_pose = names[sel.tool_index];
  const std::string& ref_pose = names[sel.reference_index];
  if (sel.reference_index == sel.tool_index)
    throwInputError(where, 0, "tool and reference are the same pose (" + tool_pose + ")");
  if (parentPart(tool_pose) != parentPart(ref_pose))
    throwInputError(
        where, 0, "cannot express " + tool_pose + " relative to " + ref_pose + ": they are poses in different frames");
  sel.use_reference = true;
  sel.frame_name = ref;
  sel.tool_pose_name = tool_part + "To" + ref;
  return sel;
}

ToolStream::ToolStream(std::unique_ptr<FrameSource> source, const std::string& tool, const std::string& reference)
    : source_(std::move(source)) {
  if (!source_) throw std::invalid_argument("ToolStream: no source");
  selection_ = selectTool(*source_, tool, reference);
}

bool ToolStream::next(TrackedPose& out) {
  if (!source_->next(frame_)) return false;
  out.index = frame_.index;
  out.timestamp_s = frame_.timestamp_s;
  const ToolSample& tool = frame_.tools[selection_.tool_index];
  if (!selection_.use_reference) {
    out.pose = tool.tracker_from_tool;
    out.status = tool.status;
    return true;
  }
  // reference_from_tool = reference_from_tracker * tracker_from_tool; when
  // either pose is unusable the result carries that pose's reason (the tool's first).
  const ToolSample& ref = frame_.tools[selection_.reference_index];
  out.status = tool.status != PoseStatus::kOk ? tool.status : ref.status;
  out.pose = out.status == PoseStatus::kOk
                 ? Pose(ref.tracker_from_tool.inverse(Eigen::Isometry) * tool.tracker_from_tool)
                 : Pose::Identity();
  return true;
}

}  // namespace pivotal::io
