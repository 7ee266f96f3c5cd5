// Sweep mode: the pointer stroked over a surface; tip points stream into a
// cloud through a speed filter, dwell suppression and a spacing filter.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "pivotal/digitize/digitize.h"
#include "pivotal/io/huge_pages.h"

namespace pivotal::pipeline {

namespace {

// Grows the cloud by doubling, into a fresh buffer advised for huge pages
// before anything touches it (std::vector's own growth leaves no moment
// between allocating the new buffer and touching it).
[[gnu::noinline]] void grow(std::vector<io::CloudPoint>& points) {
  std::vector<io::CloudPoint> bigger;
  bigger.reserve(std::max<std::size_t>(4096, 2 * points.capacity()));
  io::detail::adviseHugePages(bigger.data(), bigger.capacity() * sizeof(io::CloudPoint));
  bigger.insert(bigger.end(), points.begin(), points.end());
  points.swap(bigger);
}

}  // namespace

cal::SettingProblems SweepSettings::check() const {
  cal::SettingProblems p;
  if (!(min_spacing_mm >= 0.0)) p.push_back({"min_spacing_mm", "must be >= 0 mm", "minimum spacing"});
  if (!(max_speed_mm_s >= 0.0)) p.push_back({"max_speed_mm_s", "must be >= 0 mm/s (0: no limit)", "maximum speed"});
  if (!(dwell_radius_mm >= 0.0)) p.push_back({"dwell_radius_mm", "must be >= 0 mm", "dwell radius"});
  if (!(dwell_time_s >= 0.0)) p.push_back({"dwell_time_s", "must be >= 0 s (0: off)", "dwell time"});
  return p;
}

SweepDigitizer::SweepDigitizer(const io::ToolCalibration& tool, const SweepSettings& s)
    : s_(s), tip_mm_(tool.tip_offset_mm) {
  cal::requireValid(s.check());
  spacing2_ = s.min_spacing_mm * s.min_spacing_mm;
  radius2_ = s.dwell_radius_mm * s.dwell_radius_mm;
  max_speed2_ = s.max_speed_mm_s * s.max_speed_mm_s;
}

void SweepDigitizer::add(const PairedPose* poses, std::size_t n) {
  // The state lives in a local over the loop, so that the compiler keeps it
  // in registers: as members, each store to it might alias the poses'
  // doubles and would be reloaded.
  State st = st_;
  const bool speed_limit = s_.max_speed_mm_s > 0.0;
  const bool dwell_limit = s_.dwell_time_s > 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const PairedPose& p = poses[i];
    ++st.counts.frames;
    if (p.status != PoseStatus::kOk) {
      ++(p.status == PoseStatus::kStale ? st.counts.unpaired : st.counts.invalid);
      continue;
    }
    ++st.ok;
    st.skew_sum += p.skew_s;
    st.counts.skew_max_s = std::max(st.counts.skew_max_s, p.skew_s);
    const Eigen::Vector3d g = p.frame_from_tool * tip_mm_;  // Eq. 1
    // Speed against the previous usable frame, whether it was kept or not;
    // squared distances throughout (no square root per frame).
    const double dt = p.timestamp_s - st.t_prev;
    bool fast = false;
    if (st.has_prev && dt > 0.0) {
      const double d2 = (g - st.prev).squaredNorm();
      st.speed2_sum += d2 / (dt * dt);
      ++st.speeds;
      fast = speed_limit && d2 > max_speed2_ * dt * dt;
    }
    st.prev = g;
    st.t_prev = p.timestamp_s;
    st.has_prev = true;
    if (fast) {
      ++st.dropped_speed;
      continue;
    }
    if (!st.has_kept || (g - st.anchor).squaredNorm() > radius2_) {
      st.anchor = g;
      st.t_anchor = p.timestamp_s;
    } else if (dwell_limit && p.timestamp_s - st.t_anchor > s_.dwell_time_s) {
      ++st.dropped_dwell;
      continue;
    }
    if (st.has_kept && (g - st.kept).squaredNorm() < spacing2_) {
      ++st.dropped_spacing;
      continue;
    }
    if (points_.size() == points_.capacity()) grow(points_);
    io::CloudPoint& cp = points_.emplace_back();
    cp.position_mm = g;
    cp.timestamp_s = p.timestamp_s;
    cp.frame = p.index;
    st.kept = g;
    st.has_kept = true;
  }
  st_ = st;
}

void SweepDigitizer::finish(SweepResult& r) const {
  r.counts = st_.counts;
  r.dropped_spacing = st_.dropped_spacing;
  r.dropped_speed = st_.dropped_speed;
  r.dropped_dwell = st_.dropped_dwell;
  if (st_.ok > 0) r.counts.skew_mean_s = st_.skew_sum / static_cast<double>(st_.ok);
  if (st_.speeds > 0) r.speed_rms_mm_s = std::sqrt(st_.speed2_sum / static_cast<double>(st_.speeds));
  r.skew_error_mm = r.speed_rms_mm_s * r.counts.skew_mean_s;
  if (r.counts.frames > 0 && st_.ok == 0) r.warnings.push_back("no frame with a usable pose");
  if (r.skew_error_mm > 0.5)
    r.warnings.push_back("pairing skew may cost about " + std::to_string(r.skew_error_mm) + " mm at this tip speed");
}

SweepResult SweepDigitizer::result() const {
  SweepResult r;
  r.points = points_;
  finish(r);
  return r;
}

SweepResult SweepDigitizer::take() {
  SweepResult r;
  r.points = std::move(points_);
  finish(r);
  return r;
}

SweepResult digitizeSweep(TipStream& stream, const io::ToolCalibration& tool, const SweepSettings& s) {
  SweepDigitizer digitizer(tool, s);
  // Poses are read a batch at a time, then filtered. One at a time, each
  // frame's filters wait on the pose arithmetic of that frame's read; over a
  // batch the processor overlaps independent frames (BENCHMARK.md,
  // "Digitizing"). 64 poses are 11 KB, well inside the L1 cache.
  std::vector<PairedPose> batch(64);
  for (;;) {
    std::size_t n = 0;
    while (n < batch.size() && stream.next(batch[n])) ++n;
    digitizer.add(batch.data(), n);
    if (n < batch.size()) break;
  }
  return digitizer.take();
}

}  // namespace pivotal::pipeline
