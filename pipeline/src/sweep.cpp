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

SweepResult digitizeSweep(TipStream& stream, const io::ToolCalibration& tool, const SweepSettings& s) {
  s.check();
  SweepResult r;
  PairedPose p;
  Eigen::Vector3d prev = Eigen::Vector3d::Zero(), kept = Eigen::Vector3d::Zero(), anchor = Eigen::Vector3d::Zero();
  double t_prev = 0.0, t_anchor = 0.0, skew_sum = 0.0, speed2_sum = 0.0;
  bool has_prev = false, has_kept = false;
  std::int64_t ok = 0, speeds = 0;
  const double spacing2 = s.min_spacing_mm * s.min_spacing_mm;
  const double radius2 = s.dwell_radius_mm * s.dwell_radius_mm;
  while (stream.next(p)) {
    ++r.counts.frames;
    if (p.status != PoseStatus::kOk) {
      ++(p.status == PoseStatus::kStale ? r.counts.unpaired : r.counts.invalid);
      continue;
    }
    ++ok;
    skew_sum += p.skew_s;
    r.counts.skew_max_s = std::max(r.counts.skew_max_s, p.skew_s);
    const Eigen::Vector3d g = p.frame_from_tool * tool.tip_offset_mm;  // Eq. 1
    // Speed against the previous usable frame, whether it was kept or not;
    // squared distances throughout (no square root per frame).
    const double dt = p.timestamp_s - t_prev;
    bool fast = false;
    if (has_prev && dt > 0.0) {
      const double d2 = (g - prev).squaredNorm();
      speed2_sum += d2 / (dt * dt);
      ++speeds;
      fast = s.max_speed_mm_s > 0.0 && d2 > s.max_speed_mm_s * s.max_speed_mm_s * dt * dt;
    }
    prev = g;
    t_prev = p.timestamp_s;
    has_prev = true;
    if (fast) {
      ++r.dropped_speed;
      continue;
    }
    if ((g - anchor).squaredNorm() > radius2 || r.points.empty()) {
      anchor = g;
      t_anchor = p.timestamp_s;
    } else if (s.dwell_time_s > 0.0 && p.timestamp_s - t_anchor > s.dwell_time_s) {
      ++r.dropped_dwell;
      continue;
    }
    if (has_kept && (g - kept).squaredNorm() < spacing2) {
      ++r.dropped_spacing;
      continue;
    }
    io::CloudPoint cp;
    cp.position_mm = g;
    cp.timestamp_s = p.timestamp_s;
    cp.frame = p.index;
    r.points.push_back(cp);
    kept = g;
    has_kept = true;
  }
  if (ok > 0) r.counts.skew_mean_s = skew_sum / static_cast<double>(ok);
  if (speeds > 0) r.speed_rms_mm_s = std::sqrt(speed2_sum / static_cast<double>(speeds));
  r.skew_error_mm = r.speed_rms_mm_s * r.counts.skew_mean_s;
  if (r.counts.frames > 0 && ok == 0) r.warnings.push_back("no frame with a usable pose");
  if (r.skew_error_mm > 0.5)
    r.warnings.push_back("pairing skew may cost about " + std::to_string(r.skew_error_mm) + " mm at this tip speed");
  return r;
}

}  // namespace pivotal::pipeline
