// Landmark mode: finding the dwells (or trigger presses, or given ranges) in
// a stream of tip points and turning each into a labelled landmark.

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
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

// Distance from x to the segment [a, b].
double distanceToSegment(const Eigen::Vector3d& x, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double u = len2 > 0.0 ? std::clamp((x - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (x - (a + u * ab)).norm();
}

// The mean tip point of samples [b, e).
Eigen::Vector3d meanOf(const std::vector<TipSample>& s, std::size_t b, std::size_t e) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = b; i < e; ++i) sum += s[i].g;
  return sum / static_cast<double>(e - b);
}

// One landmark per divot visit. A tip pivoting in a divot wanders with the
// tip offset's error (|δp| sin θ at a tilt θ) and may slide a millimetre or
// two; the greedy segmentation above then cuts one visit into several
// pieces, and a slow pass of the tip over the surface can pass for one.
// A dwell is a segment of at least three points that does not drift: the
// mean of its last third moves away from the mean of its first third no
// faster than max_drift_mm_s (else it is motion, a slow pass of the tip,
// never a landmark). Consecutive dwells are one
// visit when the next dwell's centre lies within merge_distance_mm of the
// visit's centre (the mean of its dwells' points so far), the points between
// them lie within merge_distance_mm of the way from that centre to the next
// dwell's (the tip slid; it did not lift off or move on), but for glitches
// of at most two in a row, and no gap in time between them exceeds max_gap_s. The points between merged dwells belong
// to the visit; the robust mean of the landmark statistics leaves out the ones that stray. merge_distance_mm = 0 keeps
// the segments as they are (no drift test, no merging: the segmentation of earlier versions).
std::vector<Segment> mergeVisits(const std::vector<TipSample>& s, const std::vector<Segment>& raw,
                                 const LandmarkSettings& set) {
  if (!(set.merge_distance_mm > 0.0)) return raw;
  const double limit = set.merge_distance_mm;
  const auto isDwell = [&](const Segment& g) {
    const std::size_t n = g.second - g.first;
    if (n < 3) return false;
    const std::size_t third = n / 3;
    const double dt = 0.5 * (s[g.second - 1].t + s[g.second - third].t - s[g.first].t - s[g.first + third - 1].t);
    const double drift = (meanOf(s, g.second - third, g.second) - meanOf(s, g.first, g.first + third)).norm();
    return dt > 0.0 ? drift <= set.max_drift_mm_s * dt : drift <= set.dwell_tolerance_mm;
  };

  std::vector<Segment> out;
  std::size_t k = 0;
  while (k < raw.size()) {
    if (!isDwell(raw[k])) {
      ++k;  // motion
      continue;
    }
    Segment visit = raw[k];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (std::size_t i = visit.first; i < visit.second; ++i) sum += s[i].g;
    double count = static_cast<double>(visit.second - visit.first);
    std::size_t last = k;
    for (;;) {
      std::size_t q = last + 1;
      while (q < raw.size() && !isDwell(raw[q])) ++q;
      if (q == raw.size()) break;
      const Eigen::Vector3d centre = sum / count;
      Eigen::Vector3d next_sum = Eigen::Vector3d::Zero();
      for (std::size_t i = raw[q].first; i < raw[q].second; ++i) next_sum += s[i].g;
      const auto next_count = static_cast<double>(raw[q].second - raw[q].first);
      const Eigen::Vector3d next_centre = next_sum / next_count;
      bool same = (next_centre - centre).norm() <= limit;
      int far = 0;  // consecutive points off the way between: up to two are a glitch, three have left
      for (std::size_t i = visit.second; i < raw[q].first && same; ++i) {
        far = distanceToSegment(s[i].g, centre, next_centre) > limit ? far + 1 : 0;
        same = far < 3;
      }
      for (std::size_t i = visit.second; i <= raw[q].first && same; ++i) same = s[i].t - s[i - 1].t <= set.max_gap_s;
      if (!same) break;
      visit.second = raw[q].second;
      sum += next_sum;
      count += next_count;
      last = q;
    }
    out.push_back(visit);
    k = last + 1;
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

// Pairs of landmarks closer than `limit`, in order.
std::vector<LandmarkDuplicate> likelyDuplicates(const std::vector<Landmark>& l, double limit) {
  std::vector<LandmarkDuplicate> out;
  if (!(limit > 0.0)) return out;
  for (std::size_t i = 0; i < l.size(); ++i)
    for (std::size_t j = i + 1; j < l.size(); ++j) {
      const double d = (l[i].position_mm - l[j].position_mm).norm();
      if (d < limit) out.push_back({i, j, d});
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

namespace {

// Labels in touch order, recognising a label touched again (see
// LandmarkSettings::model_positions): each landmark from the fourth on is
// mapped onto the model by the rigid fit (Eigen::umeyama) of the landmarks
// labelled so far, which needs three not on one line.
void labelTouches(const LandmarkSettings& set, LandmarkResult& r) {
  const std::size_t labels = set.labels.size();
  std::vector<int> label_of(r.landmarks.size(), -1);
  std::vector<int> touch_of(labels, -1);  // the landmark holding each label
  std::vector<char> superseded(r.landmarks.size(), 0);
  for (std::size_t i = 0; i < r.landmarks.size(); ++i) {
    std::size_t next = 0;
    while (next < labels && touch_of[next] >= 0) ++next;
    int chosen = -1;
    std::vector<std::size_t> held;
    for (std::size_t k = 0; k < labels; ++k)
      if (touch_of[k] >= 0) held.push_back(k);
    if (held.size() >= 3) {
      Eigen::Matrix3Xd from(3, static_cast<Eigen::Index>(held.size())), to(3, static_cast<Eigen::Index>(held.size()));
      for (std::size_t j = 0; j < held.size(); ++j) {
        from.col(static_cast<Eigen::Index>(j)) = r.landmarks[static_cast<std::size_t>(touch_of[held[j]])].position_mm;
        to.col(static_cast<Eigen::Index>(j)) = set.model_positions[held[j]];
      }
      const Eigen::Matrix3Xd centred = to.colwise() - to.rowwise().mean();
      const Eigen::Vector3d spread = Eigen::JacobiSVD<Eigen::Matrix3Xd>(centred).singularValues();
      if (spread(1) > 0.05 * spread(0)) {  // not on one line
        const Eigen::Matrix4d fit = Eigen::umeyama(from, to, false);
        const Eigen::Vector3d at = fit.topLeftCorner<3, 3>() * r.landmarks[i].position_mm + fit.topRightCorner<3, 1>();
        std::size_t nearest = 0;
        for (std::size_t k = 1; k < labels; ++k)
          if ((set.model_positions[k] - at).norm() < (set.model_positions[nearest] - at).norm()) nearest = k;
        const double d = (set.model_positions[nearest] - at).norm();
        const double d_next =
            next < labels ? (set.model_positions[next] - at).norm() : std::numeric_limits<double>::infinity();
        if (touch_of[nearest] >= 0 && d < set.retouch_distance_mm && d < 0.5 * d_next) {
          superseded[static_cast<std::size_t>(touch_of[nearest])] = 1;
          chosen = static_cast<int>(nearest);
        }
      }
    }
    if (chosen < 0 && next < labels) chosen = static_cast<int>(next);
    label_of[i] = chosen;
    if (chosen >= 0) touch_of[static_cast<std::size_t>(chosen)] = static_cast<int>(i);
  }
  std::vector<Landmark> kept;
  for (std::size_t i = 0; i < r.landmarks.size(); ++i) {
    Landmark& l = r.landmarks[i];
    l.label = label_of[i] >= 0 ? set.labels[static_cast<std::size_t>(label_of[i])] : "L" + std::to_string(i + 1);
    if (!superseded[i]) {
      kept.push_back(l);
      continue;
    }
    const Landmark& later = r.landmarks[static_cast<std::size_t>(touch_of[static_cast<std::size_t>(label_of[i])])];
    RejectedDwell rej{l.frame_first, l.frame_last, l.t_start_s, l.t_end_s, l.position_mm, l.pivot_deg, {}};
    rej.reason = l.label + " touched again: the later touch (frames " + std::to_string(later.frame_first) + "-" +
                 std::to_string(later.frame_last) + ") replaces this one";
    r.rejected.push_back(rej);
  }
  r.landmarks = std::move(kept);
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
  if (!(merge_distance_mm >= 0.0 && std::isfinite(merge_distance_mm)))
    p.push_back({"merge_distance_mm", "must be finite and >= 0 mm", "merge distance"});
  if (!(max_drift_mm_s > 0.0)) p.push_back({"max_drift_mm_s", "must be > 0 mm/s", "maximum drift"});
  if (!(duplicate_distance_mm >= 0.0 && std::isfinite(duplicate_distance_mm)))
    p.push_back({"duplicate_distance_mm", "must be finite and >= 0 mm", "duplicate distance"});
  const bool ranged = trigger == LandmarkTrigger::kTimeRanges || trigger == LandmarkTrigger::kFrameRanges;
  if (ranged && ranges.empty()) p.push_back({"ranges", "must be given with a time_ranges or frame_ranges trigger"});
  for (const auto& [lo, hi] : ranges)
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo <= hi))
      p.push_back({"ranges", "is empty or not finite", "range " + fixed(lo, 3) + ":" + fixed(hi, 3)});
  if (!model_positions.empty() && model_positions.size() != labels.size())
    p.push_back({"model_positions", "must give one model position per label (" + std::to_string(labels.size()) +
                                        " labels, " + std::to_string(model_positions.size()) + " positions)"});
  if (!(retouch_distance_mm > 0.0 && std::isfinite(retouch_distance_mm)))
    p.push_back({"retouch_distance_mm", "must be finite and > 0 mm", "retouch distance"});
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

  const std::vector<Segment> segments = set.trigger == LandmarkTrigger::kDwell
                                            ? mergeVisits(samples, dwellSegments(samples, set), set)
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
  if (set.model_positions.empty()) {
    for (std::size_t i = 0; i < r.landmarks.size(); ++i)
      r.landmarks[i].label = i < set.labels.size() ? set.labels[i] : "L" + std::to_string(i + 1);
  } else {
    labelTouches(set, r);
  }
  r.duplicates = likelyDuplicates(r.landmarks, set.duplicate_distance_mm);
  for (const LandmarkDuplicate& dup : r.duplicates)
    r.warnings.push_back("landmarks " + r.landmarks[dup.first].label + " and " + r.landmarks[dup.second].label +
                         " lie " + fixed(dup.distance_mm, 2) + " mm apart: probably the same divot touched twice");
  r.label_mismatch = !set.labels.empty() && set.labels.size() != r.landmarks.size();
  if (r.label_mismatch) {
    std::string same;
    for (const LandmarkDuplicate& dup : r.duplicates)
      same += std::string(same.empty() ? "" : ", ") + "landmarks " + std::to_string(dup.first + 1) + " and " +
              std::to_string(dup.second + 1) + " (frames " + std::to_string(r.landmarks[dup.first].frame_first) + "-" +
              std::to_string(r.landmarks[dup.first].frame_last) + " and " +
              std::to_string(r.landmarks[dup.second].frame_first) + "-" +
              std::to_string(r.landmarks[dup.second].frame_last) + ")";
    r.warnings.push_back(
        "found " + std::to_string(r.landmarks.size()) + " landmarks for " + std::to_string(set.labels.size()) +
        " labels: check them in the report (" +
        (r.landmarks.size() > set.labels.size() ? "the extra ones are labelled L<n>" : "the last labels are unused") +
        ")" + (same.empty() ? std::string() : "; likely the same: " + same));
  }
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
