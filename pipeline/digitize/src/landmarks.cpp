// Landmark mode: finding the dwells (or trigger presses, or given ranges) in
// a stream of tip points and turning each into a labelled landmark.

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "landmark_stats.h"
#include "pivotal/cal/numbers.h"
#include "pivotal/digitize/digitize.h"

namespace pivotal::pipeline {
namespace {

using detail::TipSample;
using Segment = std::pair<std::size_t, std::size_t>;  // [begin, end) into the samples

// Greedy dwell segmentation, one pass: a dwell grows while each new tip point
// lies within the tolerance of the dwell's running mean. Up to two
// consecutive points outside it (a glitch) are stepped over when the next one
// is back inside; a gap in time longer than max_gap_s ends the dwell.
std::vector<Segment> dwellSegments(const std::vector<TipSample>& s, const LandmarkSettings& set) {
  std::vector<Segment> out;
  std::size_t i = 0;
  while (i < s.size()) {
    Eigen::Vector3d mean = s[i].g;
    double k = 1.0;
    std::size_t j = i + 1;
    while (j < s.size()) {
      std::size_t next = j;
      while (next < s.size() && next < j + 3 && (s[next].g - mean).norm() > set.dwell_tolerance_mm) ++next;
      if (next == s.size() || next == j + 3 || s[next].t - s[j - 1].t > set.max_gap_s) break;
      k += 1.0;
      mean += (s[next].g - mean) / k;
      j = next + 1;
    }
    out.emplace_back(i, j);
    i = j;
  }
  return out;
}

std::vector<Segment> triggerSegments(const std::vector<TipSample>& s) {
  std::vector<Segment> out;
  for (std::size_t i = 0; i < s.size();) {
    std::size_t j = i + 1;
    while (j < s.size() && s[j].press == s[i].press) ++j;
    if (s[i].press >= 0) out.emplace_back(i, j);
    i = j;
  }
  return out;
}

std::vector<Segment> rangeSegments(const std::vector<TipSample>& s, const LandmarkSettings& set) {
  std::vector<Segment> out;
  const bool frames = set.trigger == LandmarkTrigger::kFrameRanges;
  for (const auto& range : set.ranges) {
    // Plain copies: lambdas may not capture structured bindings before C++20.
    const double lo = range.first;
    const double hi = range.second;
    const auto key = [&](const TipSample& x) { return frames ? static_cast<double>(x.index) : x.t; };
    const auto b = std::find_if(s.begin(), s.end(), [&](const TipSample& x) { return key(x) >= lo; });
    const auto e = std::find_if(b, s.end(), [&](const TipSample& x) { return key(x) > hi; });
    out.emplace_back(static_cast<std::size_t>(b - s.begin()), static_cast<std::size_t>(e - s.begin()));
  }
  return out;
}

// A ranking, not a probability: 1 for a steady, long, well-pivoted dwell.
double confidenceOf(const Landmark& l, const LandmarkSettings& set) {
  if (set.trigger != LandmarkTrigger::kDwell)
    return 1.0 - static_cast<double>(l.frames_rejected) / static_cast<double>(l.frame_count);
  const double steady = std::clamp(1.0 - l.spread_rms_mm / set.dwell_tolerance_mm, 0.0, 1.0);
  const double longer = std::min(1.0, (l.t_end_s - l.t_start_s) / (2.0 * set.min_dwell_s));
  const double pivot = set.min_pivot_deg > 0.0 ? std::min(1.0, l.pivot_deg / (2.0 * set.min_pivot_deg)) : 1.0;
  return steady * longer * pivot;
}

}  // namespace

cal::SettingProblems LandmarkSettings::check() const {
  cal::SettingProblems p;
  if (!(dwell_tolerance_mm > 0.0)) p.push_back({"dwell_tolerance_mm", "must be > 0 mm", "dwell tolerance"});
  if (!(min_dwell_s >= 0.0)) p.push_back({"min_dwell_s", "must be >= 0 s", "minimum dwell"});
  if (min_frames < 2) p.push_back({"min_frames", "must be >= 2", "minimum frames per landmark"});
  if (!(min_pivot_deg >= 0.0 && min_pivot_deg < 180.0))
    p.push_back({"min_pivot_deg", "must be in [0, 180) deg", "minimum pivot"});
  if (!(max_gap_s > 0.0)) p.push_back({"max_gap_s", "must be > 0 s", "maximum gap"});
  if (!(outlier_factor >= 1.0)) p.push_back({"outlier_factor", "must be >= 1", "outlier factor"});
  const bool ranged = trigger == LandmarkTrigger::kTimeRanges || trigger == LandmarkTrigger::kFrameRanges;
  if (ranged && ranges.empty()) p.push_back({"ranges", "must be given with a time_ranges or frame_ranges trigger"});
  for (const auto& [lo, hi] : ranges)
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo <= hi))
      p.push_back({"ranges", "is empty or not finite", "range " + fixed(lo, 3) + ":" + fixed(hi, 3)});
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (labels[i].empty()) p.push_back({"labels", "is empty", "label " + std::to_string(i + 1)});
    for (std::size_t j = 0; j < i; ++j)
      if (labels[j] == labels[i])
        p.push_back({"labels",
                     "is given twice (labels " + std::to_string(j + 1) + " and " + std::to_string(i + 1) +
                         "): landmarks are told apart by label",
                     "label '" + labels[i] + "'"});
  }
  return p;
}

struct LandmarkDigitizer::State {
  io::ToolCalibration tool;
  LandmarkSettings set;
  std::vector<TipSample> samples;
  StreamCounts counts;
  std::int64_t press = -1, presses = 0;
  bool any_trigger = false;
  double skew_sum = 0.0;
};

LandmarkDigitizer::LandmarkDigitizer(const io::ToolCalibration& tool, const LandmarkSettings& set)
    : d_(std::make_unique<State>()) {
  cal::requireValid(set.check());
  d_->tool = tool;
  d_->set = set;
}

LandmarkDigitizer::~LandmarkDigitizer() = default;

void LandmarkDigitizer::add(const PairedPose& p) {
  State& d = *d_;
  ++d.counts.frames;
  d.any_trigger = d.any_trigger || p.trigger.has_value();
  const bool pressed = p.trigger.has_value() && *p.trigger != 0.0;
  d.press = pressed ? (d.press >= 0 ? d.press : d.presses++) : -1;
  if (p.status != PoseStatus::kOk) {
    ++(p.status == PoseStatus::kStale ? d.counts.unpaired : d.counts.invalid);
    return;
  }
  d.counts.skew_max_s = std::max(d.counts.skew_max_s, p.skew_s);
  d.skew_sum += p.skew_s;
  d.samples.push_back(
      {p.index, p.timestamp_s, p.frame_from_tool * d.tool.tip_offset_mm, p.frame_from_tool.linear(), d.press});
}

LandmarkResult LandmarkDigitizer::result() const {
  const State& d = *d_;
  const LandmarkSettings& set = d.set;
  const std::vector<TipSample>& samples = d.samples;
  LandmarkResult r;
  r.counts = d.counts;
  if (!samples.empty()) r.counts.skew_mean_s = d.skew_sum / static_cast<double>(samples.size());
  if (set.trigger == LandmarkTrigger::kTriggerColumn && !d.any_trigger)
    throw std::invalid_argument("trigger mode: the source records no trigger (give a table a 'trigger' column)");

  const std::vector<Segment> segments = set.trigger == LandmarkTrigger::kDwell           ? dwellSegments(samples, set)
                                        : set.trigger == LandmarkTrigger::kTriggerColumn ? triggerSegments(samples)
                                                                                         : rangeSegments(samples, set);
  for (const auto& [b, e] : segments) {
    const std::size_t n = e - b;
    RejectedDwell rej;
    if (n > 0) {
      rej = {samples[b].index, samples[e - 1].index, samples[b].t, samples[e - 1].t, samples[b].g, 0.0, {}};
    }
    const double duration = n > 0 ? samples[e - 1].t - samples[b].t : 0.0;
    if (set.trigger == LandmarkTrigger::kDwell) {
      if (duration < set.min_dwell_s || n < static_cast<std::size_t>(set.min_frames)) continue;  // motion, not a dwell
      rej.pivot_deg = detail::pivotRangeDeg(samples, b, e);
      if (rej.pivot_deg < set.min_pivot_deg) {
        rej.reason = "the pointer did not pivot (" + fixed(rej.pivot_deg, 1) + " deg < " + fixed(set.min_pivot_deg, 1) +
                     " deg): a pointer at rest, not a landmark";
        r.rejected.push_back(rej);
        continue;
      }
    } else if (n < static_cast<std::size_t>(set.min_frames)) {
      rej.reason = std::to_string(n) + " usable frames, fewer than " + std::to_string(set.min_frames);
      r.rejected.push_back(rej);
      continue;
    }
    Landmark l;
    detail::landmarkStatistics(samples, b, e, d.tool.tip_offset_covariance_mm2, set.outlier_factor, l);
    l.confidence = confidenceOf(l, set);
    r.landmarks.push_back(l);
  }
  for (std::size_t i = 0; i < r.landmarks.size(); ++i)
    r.landmarks[i].label = i < set.labels.size() ? set.labels[i] : "L" + std::to_string(i + 1);
  r.label_mismatch = !set.labels.empty() && set.labels.size() != r.landmarks.size();
  if (r.label_mismatch)
    r.warnings.push_back(
        "found " + std::to_string(r.landmarks.size()) + " landmarks for " + std::to_string(set.labels.size()) +
        " labels: check them in the report (" +
        (r.landmarks.size() > set.labels.size() ? "the extra ones are labelled L<n>" : "the last labels are unused") +
        ")");
  if (r.landmarks.empty()) r.warnings.push_back("no landmark found");
  return r;
}

LandmarkResult digitizeLandmarks(TipStream& stream, const io::ToolCalibration& tool, const LandmarkSettings& set) {
  LandmarkDigitizer digitizer(tool, set);
  PairedPose p;
  while (stream.next(p)) digitizer.add(p);
  return digitizer.result();
}

}  // namespace pivotal::pipeline
