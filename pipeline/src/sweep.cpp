// Sweep mode: the pointer stroked over a surface; tip points stream into a
// cloud through a speed filter, dwell suppression and a spacing filter.

#include <cmath>
#include <stdexcept>

#include "pivotal/pipeline/digitize.h"

namespace pivotal::pipeline {

void SweepSettings::check() const {
  if (!(min_spacing_mm >= 0.0)) throw std::invalid_argument("minimum spacing must be >= 0 mm");
  if (!(max_speed_mm_s >= 0.0)) throw std::invalid_argument("maximum speed must be >= 0 mm/s (0: no limit)");
  if (!(dwell_radius_mm >= 0.0)) throw std::invalid_argument("dwell radius must be >= 0 mm");
  if (!(dwell_time_s >= 0.0)) throw std::invalid_argument("dwell time must be >= 0 s (0: off)");
}

SweepDigitizer::SweepDigitizer(const io::ToolCalibration& tool, const SweepSettings& s)
    : s_(s), tip_mm_(tool.tip_offset_mm) {
  s.check();
  spacing2_ = s.min_spacing_mm * s.min_spacing_mm;
  radius2_ = s.dwell_radius_mm * s.dwell_radius_mm;
  max_speed2_ = s.max_speed_mm_s * s.max_speed_mm_s;
}

void SweepDigitizer::add(const PairedPose& p) {
  ++r_.counts.frames;
  if (p.status != PoseStatus::kOk) {
    ++(p.status == PoseStatus::kStale ? r_.counts.unpaired : r_.counts.invalid);
    return;
  }
  ++ok_;
  skew_sum_ += p.skew_s;
  r_.counts.skew_max_s = std::max(r_.counts.skew_max_s, p.skew_s);
  const Eigen::Vector3d g = p.frame_from_tool * tip_mm_;  // Eq. 1
  // Speed against the previous usable frame, whether it was kept or not;
  // squared distances throughout (no square root per frame).
  const double dt = p.timestamp_s - t_prev_;
  bool fast = false;
  if (has_prev_ && dt > 0.0) {
    const double d2 = (g - prev_).squaredNorm();
    speed2_sum_ += d2 / (dt * dt);
    ++speeds_;
    fast = s_.max_speed_mm_s > 0.0 && d2 > max_speed2_ * dt * dt;
  }
  prev_ = g;
  t_prev_ = p.timestamp_s;
  has_prev_ = true;
  if (fast) {
    ++r_.dropped_speed;
    return;
  }
  if ((g - anchor_).squaredNorm() > radius2_ || r_.points.empty()) {
    anchor_ = g;
    t_anchor_ = p.timestamp_s;
  } else if (s_.dwell_time_s > 0.0 && p.timestamp_s - t_anchor_ > s_.dwell_time_s) {
    ++r_.dropped_dwell;
    return;
  }
  if (has_kept_ && (g - kept_).squaredNorm() < spacing2_) {
    ++r_.dropped_spacing;
    return;
  }
  io::CloudPoint& cp = r_.points.emplace_back();
  cp.position_mm = g;
  cp.timestamp_s = p.timestamp_s;
  cp.frame = p.index;
  kept_ = g;
  has_kept_ = true;
}

void SweepDigitizer::finish(SweepResult& r) const {
  if (ok_ > 0) r.counts.skew_mean_s = skew_sum_ / static_cast<double>(ok_);
  if (speeds_ > 0) r.speed_rms_mm_s = std::sqrt(speed2_sum_ / static_cast<double>(speeds_));
  r.skew_error_mm = r.speed_rms_mm_s * r.counts.skew_mean_s;
  if (r.counts.frames > 0 && ok_ == 0) r.warnings.push_back("no frame with a usable pose");
  if (r.skew_error_mm > 0.5)
    r.warnings.push_back("pairing skew may cost about " + std::to_string(r.skew_error_mm) + " mm at this tip speed");
}

SweepResult SweepDigitizer::result() const {
  SweepResult r = r_;
  finish(r);
  return r;
}

SweepResult SweepDigitizer::take() {
  SweepResult r = std::move(r_);
  finish(r);
  return r;
}

SweepResult digitizeSweep(TipStream& stream, const io::ToolCalibration& tool, const SweepSettings& s) {
  SweepDigitizer digitizer(tool, s);
  PairedPose p;
  while (stream.next(p)) digitizer.add(p);
  return digitizer.take();
}

}  // namespace pivotal::pipeline
