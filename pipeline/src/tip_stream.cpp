#include "pivotal/pipeline/tip_stream.h"

#include <cmath>
#include <stdexcept>

#include "pivotal/io/error.h"
#include "pivotal/io/tool_stream.h"

namespace pivotal::pipeline {
namespace {

// `Stylus` of `StylusToTracker`; names without "To" are themselves. (The
// same rule as io::ToolStream's naming, which it keeps private.)
std::string toolPart(const std::string& name) {
  for (std::size_t i = name.size() >= 3 ? name.size() - 3 : 0; i >= 1 && i + 2 < name.size(); --i)
    if (name[i] == 'T' && name[i + 1] == 'o' && name[i + 2] >= 'A' && name[i + 2] <= 'Z') return name.substr(0, i);
  return name;
}

}  // namespace

void PairingSettings::check() const {
  if (!std::isfinite(tool_time_offset_s)) throw std::invalid_argument("tool time offset must be finite");
  if (!std::isfinite(reference_time_offset_s)) throw std::invalid_argument("reference time offset must be finite");
  if (!(max_pairing_gap_s > 0.0)) throw std::invalid_argument("max pairing gap must be > 0 s");
}

TipStream::TipStream(std::unique_ptr<io::FrameSource> source, const std::string& tool, const std::string& reference,
                     const PairingSettings& settings)
    : source_(std::move(source)), settings_(settings) {
  if (!source_) throw std::invalid_argument("TipStream: no source");
  settings_.check();
  const std::vector<std::string>& names = source_->tools();
  const std::string where = source_->describe();
  if (tool.empty() && names.size() != 1)
    io::throwInputError(where, 0, "name the tool (--tool): the source has " + std::to_string(names.size()) + " tools");
  const std::string tool_name = tool.empty() ? names[0] : tool;
  tool_index_ = io::resolveTool(names, tool_name, where);
  tool_pose_name_ = names[tool_index_];
  if (reference.empty()) return;
  const std::string ref = toolPart(reference);
  frame_name_ = ref;
  const std::string direct = toolPart(tool_name) + "To" + ref;
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == direct) {  // already paired by the source: offsets only shift time
      tool_index_ = i;
      tool_pose_name_ = direct;
      return;
    }
  reference_index_ = io::resolveTool(names, reference, where);
  if (reference_index_ == tool_index_)
    io::throwInputError(where, 0, "tool and reference are the same pose (" + names[tool_index_] + ")");
  use_reference_ = true;
  interpolate_ = settings_.tool_time_offset_s != settings_.reference_time_offset_s;
  tool_pose_name_ = toolPart(names[tool_index_]) + "To" + ref;
}

bool TipStream::readFrame() {
  if (!source_->next(frame_)) {
    eof_ = true;
    return false;
  }
  const io::ToolSample& tool = frame_.tools[tool_index_];
  PairedPose p;
  p.index = frame_.index;
  p.timestamp_s = frame_.timestamp_s + settings_.tool_time_offset_s;
  p.frame_from_tool = tool.tracker_from_tool;
  p.status = tool.status;
  p.trigger = frame_.trigger;
  pending_.push_back(p);
  if (use_reference_) {
    const io::ToolSample& r = frame_.tools[reference_index_];
    refs_.push_back({frame_.timestamp_s + settings_.reference_time_offset_s, r.tracker_from_tool,
                     r.status == PoseStatus::kOk});
  }
  return true;
}

// Pairs a pointer sample with the reference pose interpolated at its time.
void TipStream::resolve(PairedPose& p) const {
  const RefSample* a = nullptr;
  const RefSample* b = nullptr;
  for (const RefSample& r : refs_) {
    if (r.t <= p.timestamp_s) a = &r;
    if (r.t >= p.timestamp_s) {
      b = &r;
      break;
    }
  }
  if (p.status != PoseStatus::kOk) return;
  if (a == nullptr || b == nullptr || b->t - a->t > settings_.max_pairing_gap_s) {
    p.status = PoseStatus::kStale;
    return;
  }
  if (!a->ok || !b->ok) {
    p.status = PoseStatus::kInvalid;
    return;
  }
  const double span = b->t - a->t;
  const double u = span > 0.0 ? (p.timestamp_s - a->t) / span : 0.0;
  const Eigen::Quaterniond qa(a->pose.linear());
  const Eigen::Quaterniond qb(b->pose.linear());
  Pose tracker_from_reference = Pose::Identity();
  tracker_from_reference.linear() = qa.slerp(u, qb).toRotationMatrix();
  tracker_from_reference.translation() = (1.0 - u) * a->pose.translation() + u * b->pose.translation();
  p.skew_s = std::min(p.timestamp_s - a->t, b->t - p.timestamp_s);
  p.frame_from_tool = Pose(tracker_from_reference.inverse(Eigen::Isometry) * p.frame_from_tool);
}

bool TipStream::next(PairedPose& out) {
  if (!interpolate_) {
    if (!readFrame()) return false;
    out = pending_.front();
    pending_.pop_front();
    if (use_reference_) {
      // Same frame: reference_from_tool = reference_from_tracker * tracker_from_tool.
      const RefSample& r = refs_.front();
      if (out.status == PoseStatus::kOk && !r.ok) out.status = PoseStatus::kInvalid;
      if (out.status == PoseStatus::kOk) out.frame_from_tool = Pose(r.pose.inverse(Eigen::Isometry) * out.frame_from_tool);
      refs_.pop_front();
    }
    if (out.status != PoseStatus::kOk) out.frame_from_tool = Pose::Identity();
    return true;
  }
  while (!eof_ && (pending_.empty() || refs_.empty() || refs_.back().t < pending_.front().timestamp_s)) readFrame();
  if (pending_.empty()) return false;
  out = pending_.front();
  pending_.pop_front();
  resolve(out);
  if (out.status != PoseStatus::kOk) out.frame_from_tool = Pose::Identity();
  // Keep the last reference sample at or before the next wanted time.
  const double next_t = pending_.empty() ? out.timestamp_s : pending_.front().timestamp_s;
  while (refs_.size() >= 2 && refs_[1].t <= next_t) refs_.pop_front();
  return true;
}

}  // namespace pivotal::pipeline
