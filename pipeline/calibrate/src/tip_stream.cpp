#include "pivotal/calibrate/tip_stream.h"

#include <cmath>
#include <stdexcept>

#include "pivotal/io/error.h"
#include "pivotal/io/tool_stream.h"

namespace pivotal::pipeline {

cal::SettingProblems PairingSettings::check() const {
  cal::SettingProblems p;
  if (!std::isfinite(tool_time_offset_s)) p.push_back({"tool_time_offset_s", "must be finite", "tool time offset"});
  if (!std::isfinite(reference_time_offset_s))
    p.push_back({"reference_time_offset_s", "must be finite", "reference time offset"});
  if (!(max_pairing_gap_s > 0.0)) p.push_back({"max_pairing_gap_s", "must be > 0 s", "max pairing gap"});
  return p;
}

TipStream::TipStream(std::unique_ptr<io::FrameSource> source, const std::string& tool, const std::string& reference,
                     const PairingSettings& settings)
    : source_(std::move(source)), settings_(settings) {
  if (!source_) throw std::invalid_argument("TipStream: no source");
  cal::requireValid(settings_.check());
  const io::ToolSelection sel = io::selectTool(*source_, tool, reference);
  tool_index_ = sel.tool_index;
  reference_index_ = sel.reference_index;
  use_reference_ = sel.use_reference;
  tool_pose_name_ = sel.tool_pose_name;
  frame_name_ = sel.frame_name;
  // A source that pairs the tool with the reference itself: offsets only shift time.
  interpolate_ = use_reference_ && settings_.tool_time_offset_s != settings_.reference_time_offset_s;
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
    refs_.push_back(
        {frame_.timestamp_s + settings_.reference_time_offset_s, r.tracker_from_tool, r.status == PoseStatus::kOk});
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
    // Same frame, straight from the source (no queue: the hot path of a sweep).
    if (!source_->next(frame_)) return false;
    const io::ToolSample& tool = frame_.tools[tool_index_];
    out.index = frame_.index;
    out.timestamp_s = frame_.timestamp_s + settings_.tool_time_offset_s;
    out.status = tool.status;
    out.skew_s = 0.0;
    out.trigger = frame_.trigger;
    if (use_reference_ && out.status == PoseStatus::kOk) {
      // reference_from_tool = reference_from_tracker * tracker_from_tool.
      const io::ToolSample& r = frame_.tools[reference_index_];
      if (r.status != PoseStatus::kOk)
        out.status = PoseStatus::kInvalid;
      else
        out.frame_from_tool = Pose(r.tracker_from_tool.inverse(Eigen::Isometry) * tool.tracker_from_tool);
    } else if (out.status == PoseStatus::kOk) {
      out.frame_from_tool = tool.tracker_from_tool;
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
