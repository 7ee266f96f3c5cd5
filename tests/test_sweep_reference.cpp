// The sweep digitizer (state in registers over a batch, cloud grown into
// huge-page-advised buffers, poses read a batch at a time) against a
// straightforward one-pose-at-a-time reference written from the definition,
// on seeded simulated sweeps with dropouts, a rest, lift-offs, noise and a
// fast jump. Both evaluate the same double expressions in the same order
// (no float anywhere), so points, counts and statistics must agree bit for
// bit, not within a tolerance.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <ostream>
#include <string>
#include <vector>

#include "digitize_test_util.h"
#include "pivotal/digitize/digitize.h"
#include "pivotal/simulate/simulate_session.h"

namespace pivotal::pipeline {
namespace {

// The reference: the sweep filters as documented in digitize.h, one pose at a
// time, each point pushed onto a plain vector.
SweepResult referenceSweep(TipStream& stream, const Eigen::Vector3d& tip, const SweepSettings& s) {
  SweepResult r;
  Eigen::Vector3d prev = Eigen::Vector3d::Zero(), kept = prev, anchor = prev;
  double t_prev = 0.0, t_anchor = 0.0, skew_sum = 0.0, speed2_sum = 0.0;
  std::int64_t ok = 0, speeds = 0;
  bool has_prev = false;
  PairedPose p;
  while (stream.next(p)) {
    ++r.counts.frames;
    if (p.status == PoseStatus::kStale) ++r.counts.unpaired;
    if (p.status != PoseStatus::kOk && p.status != PoseStatus::kStale) ++r.counts.invalid;
    if (p.status != PoseStatus::kOk) continue;
    ++ok;
    skew_sum += p.skew_s;
    r.counts.skew_max_s = std::max(r.counts.skew_max_s, p.skew_s);
    const Eigen::Vector3d g = p.frame_from_tool * tip;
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
    if (r.points.empty() || (g - anchor).squaredNorm() > s.dwell_radius_mm * s.dwell_radius_mm) {
      anchor = g;
      t_anchor = p.timestamp_s;
    } else if (s.dwell_time_s > 0.0 && p.timestamp_s - t_anchor > s.dwell_time_s) {
      ++r.dropped_dwell;
      continue;
    }
    if (!r.points.empty() && (g - kept).squaredNorm() < s.min_spacing_mm * s.min_spacing_mm) {
      ++r.dropped_spacing;
      continue;
    }
    io::CloudPoint q;
    q.position_mm = g;
    q.timestamp_s = p.timestamp_s;
    q.frame = p.index;
    r.points.push_back(q);
    kept = g;
  }
  if (ok > 0) r.counts.skew_mean_s = skew_sum / static_cast<double>(ok);
  if (speeds > 0) r.speed_rms_mm_s = std::sqrt(speed2_sum / static_cast<double>(speeds));
  r.skew_error_mm = r.speed_rms_mm_s * r.counts.skew_mean_s;
  return r;
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expectIdentical(const SweepResult& a, const SweepResult& b, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.counts.frames, b.counts.frames);
  EXPECT_EQ(a.counts.invalid, b.counts.invalid);
  EXPECT_EQ(a.counts.unpaired, b.counts.unpaired);
  EXPECT_TRUE(sameBits(a.counts.skew_max_s, b.counts.skew_max_s));
  EXPECT_TRUE(sameBits(a.counts.skew_mean_s, b.counts.skew_mean_s));
  EXPECT_EQ(a.dropped_spacing, b.dropped_spacing);
  EXPECT_EQ(a.dropped_speed, b.dropped_speed);
  EXPECT_EQ(a.dropped_dwell, b.dropped_dwell);
  EXPECT_TRUE(sameBits(a.speed_rms_mm_s, b.speed_rms_mm_s)) << a.speed_rms_mm_s << " " << b.speed_rms_mm_s;
  EXPECT_TRUE(sameBits(a.skew_error_mm, b.skew_error_mm));
  ASSERT_EQ(a.points.size(), b.points.size());
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const io::CloudPoint& p = a.points[i];
    const io::CloudPoint& q = b.points[i];
    ASSERT_TRUE(sameBits(p.position_mm.x(), q.position_mm.x()) && sameBits(p.position_mm.y(), q.position_mm.y()) &&
                sameBits(p.position_mm.z(), q.position_mm.z()))
        << "point " << i;
    ASSERT_TRUE(sameBits(p.timestamp_s, q.timestamp_s)) << "point " << i;
    ASSERT_EQ(p.frame, q.frame) << "point " << i;
    ASSERT_TRUE(std::isnan(p.distance_mm)) << "point " << i;
  }
}

const io::Mesh& phantom() {
  static const io::Mesh mesh = makePhantomMesh(40, 48);
  return mesh;
}

// A simulated sweep session as frames, with the pointer jumping 8 mm away for
// one frame in the middle (too fast for the speed filter at any setting used
// here, yet small enough that it does not swamp the speed RMS: the RMS must
// carry every frame's rounding for the bit comparison to mean something).
std::vector<io::Frame> sessionFrames(std::uint64_t seed) {
  SessionSimOptions o;
  o.seed = seed;
  o.rate_hz = 120.0;
  o.strokes = 12;
  o.dropout_fraction = 0.05;
  o.position_noise_mm = 0.05;
  o.orientation_noise_deg = 0.05;
  const SessionSimulation sim = simulateSweepSession(phantom(), o);
  std::vector<io::Frame> frames;
  for (const SessionFrame& s : sim.frames) {
    io::Frame f;
    f.index = static_cast<std::int64_t>(frames.size());
    f.timestamp_s = s.timestamp_s;
    f.tools = {{s.tracker_from_stylus, s.stylus_status}, {s.tracker_from_reference, s.reference_status}};
    if (frames.size() == sim.frames.size() / 2) f.tools[0].tracker_from_tool.translation() += Eigen::Vector3d(8, 0, 0);
    frames.push_back(f);
  }
  return frames;
}

TipStream streamOf(const std::vector<io::Frame>& frames, double tool_offset_s) {
  PairingSettings pairing;
  pairing.tool_time_offset_s = tool_offset_s;  // ≠ 0: interpolated pairing, skew and unpaired frames
  pairing.max_pairing_gap_s = 0.02;
  return TipStream(std::make_unique<test::VectorSource>(frames), "Stylus", "Reference", pairing);
}

struct Case {
  const char* name;
  std::uint64_t seed;
  double tool_offset_s;
  SweepSettings settings;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

SweepSettings settings(double spacing, double speed, double radius, double dwell) {
  SweepSettings s;
  s.min_spacing_mm = spacing;
  s.max_speed_mm_s = speed;
  s.dwell_radius_mm = radius;
  s.dwell_time_s = dwell;
  return s;
}

class SweepAgainstReference : public ::testing::TestWithParam<Case> {};

TEST_P(SweepAgainstReference, BitIdentical) {
  const Case& c = GetParam();
  const std::vector<io::Frame> frames = sessionFrames(c.seed);
  const Eigen::Vector3d tip = SessionSimOptions{}.tip_offset_mm;
  io::ToolCalibration tool;
  tool.tip_offset_mm = tip;

  TipStream ref_stream = streamOf(frames, c.tool_offset_s);
  const SweepResult want = referenceSweep(ref_stream, tip, c.settings);
  // The session must exercise what it claims to.
  ASSERT_GT(want.points.size(), 100u);
  EXPECT_GT(want.counts.invalid, 0);
  EXPECT_GT(want.dropped_speed, 0);
  if (c.settings.min_spacing_mm > 0.0) {
    EXPECT_GT(want.dropped_spacing, 0);
  }
  if (c.settings.dwell_time_s > 0.0) {
    EXPECT_GT(want.dropped_dwell, 0);
  }
  if (c.tool_offset_s != 0.0) {
    EXPECT_GT(want.counts.unpaired, 0);
    EXPECT_GT(want.counts.skew_max_s, 0.0);
  }

  TipStream batch_stream = streamOf(frames, c.tool_offset_s);
  expectIdentical(digitizeSweep(batch_stream, tool, c.settings), want, "digitizeSweep");

  // One pose at a time, a copy of the result half way, then batches of odd
  // sizes: the state carried between calls must be the same as in one loop.
  TipStream one_stream = streamOf(frames, c.tool_offset_s);
  SweepDigitizer d(tool, c.settings);
  std::vector<PairedPose> poses;
  PairedPose p;
  while (one_stream.next(p)) poses.push_back(p);
  const std::size_t half = poses.size() / 2;
  for (std::size_t i = 0; i < half; ++i) d.add(poses[i]);
  const SweepResult so_far = d.result();
  EXPECT_EQ(so_far.counts.frames, static_cast<std::int64_t>(half));
  for (std::size_t i = half, k = 1; i < poses.size(); i += k, k = k % 97 + 13)
    d.add(poses.data() + i, std::min(k, poses.size() - i));
  expectIdentical(d.result(), want, "result()");
  expectIdentical(d.take(), want, "take()");
}

INSTANTIATE_TEST_SUITE_P(Sessions, SweepAgainstReference,
                         ::testing::Values(Case{"Defaults", 3, 0.0, SweepSettings{}},
                                           Case{"Interpolated", 4, 0.004, SweepSettings{}},
                                           Case{"SlowLimitNoDwell", 5, 0.0, settings(0.3, 30.0, 1.0, 0.0)},
                                           Case{"NoSpacingTightDwell", 6, 0.0, settings(0.0, 300.0, 1.0, 0.2)},
                                           Case{"InterpolatedWide", 7, -0.006, settings(2.0, 150.0, 3.0, 1.0)}),
                         [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

}  // namespace
}  // namespace pivotal::pipeline
