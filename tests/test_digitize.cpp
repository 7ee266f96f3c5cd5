// The digitizing stage on synthetic sessions with ground truth: landmarks,
// rests, uncertainty, moving references, time offsets, triggers, sweeps.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "digitize_test_util.h"
#include "io_test_util.h"
#include "pivotal/digitize/digitize.h"
#include "pivotal/io/open_source.h"
#include "pivotal/io/table_reader.h"
#include "test_util.h"

namespace pivotal {
namespace {

using pipeline::LandmarkSettings;
using pipeline::PairingSettings;
using pipeline::TipStream;
using test::SessionBuilder;

io::ToolCalibration toolOf(const Eigen::Vector3d& p, const Eigen::Matrix3d& cov = Eigen::Matrix3d::Zero()) {
  io::ToolCalibration t;
  t.tip_offset_mm = p;
  t.tip_offset_covariance_mm2 = cov;
  t.has_covariance = true;
  return t;
}

const std::vector<Eigen::Vector3d> kTruth = {{10, 20, 5}, {60, -10, 0}, {-30, 40, 12}, {5, -45, -8}};

// Four landmarks touched in order with a rest (the pointer put down) between
// the second and the third.
SessionBuilder fourLandmarks(std::uint64_t seed, double noise_mm, double noise_deg, double dropouts) {
  SessionBuilder b;
  b.rng.seed(seed);
  b.position_noise_mm = noise_mm;
  b.orientation_noise_deg = noise_deg;
  b.dropout_fraction = dropouts;
  b.tracker_from_reference = [](double t) {  // the patient moves
    return test::rotationPose(Eigen::Vector3d(0.3, 1, 0.2), 0.4 + 0.05 * t, Eigen::Vector3d(100 + 3 * t, -50, -900));
  };
  b.tip = Eigen::Vector3d(0, 0, 50);
  for (std::size_t k = 0; k < kTruth.size(); ++k) {
    b.travel(kTruth[k], 1.0);
    b.pivot(kTruth[k], 2.5);
    if (k == 1) {
      b.travel(Eigen::Vector3d(80, 80, -20), 1.0);
      b.rest(Eigen::Vector3d(80, 80, -20), 3.0);
    }
  }
  b.travel(Eigen::Vector3d(0, 0, 80), 1.0);
  return b;
}

TEST(DigitizeLandmarks, FoundOnceEachInOrderRestIgnored) {
  SessionBuilder b = fourLandmarks(7, 0.1, 0.1, 0.03);
  TipStream stream(b.source(), "Stylus", "Reference", {});
  LandmarkSettings s;
  s.labels = {"A", "B", "C", "D"};
  const auto r = pipeline::digitizeLandmarks(stream, toolOf(b.p), s);
  ASSERT_EQ(r.landmarks.size(), 4u);
  EXPECT_FALSE(r.label_mismatch);
  for (std::size_t k = 0; k < 4; ++k) {
    const auto& l = r.landmarks[k];
    EXPECT_EQ(l.label, s.labels[k]);
    // noise 0.1 mm + 0.1° at 160 mm (0.28 mm) per frame over ~120 frames
    EXPECT_LT((l.position_mm - kTruth[k]).norm(), 0.15) << l.label;
    EXPECT_GT(l.pivot_deg, 10.0);
    EXPECT_GT(l.confidence, 0.3);
    EXPECT_LE(l.t_end_s - l.t_start_s, 2.6);
    EXPECT_GE(l.t_end_s - l.t_start_s, 1.8);
  }
  ASSERT_EQ(r.rejected.size(), 1u);  // the rest
  EXPECT_NE(r.rejected[0].reason.find("did not pivot"), std::string::npos);
  EXPECT_LT((r.rejected[0].position_mm - Eigen::Vector3d(80, 80, -20)).norm(), 2.0);
  EXPECT_EQ(r.counts.invalid, b.dropouts);
  EXPECT_GT(b.dropouts, 0);
  EXPECT_EQ(r.counts.frames, static_cast<std::int64_t>(b.frames.size()));
}

TEST(DigitizeLandmarks, LabelMismatchKeepsAllAndSays) {
  SessionBuilder b = fourLandmarks(3, 0.05, 0.05, 0.0);
  TipStream stream(b.source(), "Stylus", "Reference", {});
  LandmarkSettings s;
  s.labels = {"A", "B", "C"};
  const auto r = pipeline::digitizeLandmarks(stream, toolOf(b.p), s);
  ASSERT_EQ(r.landmarks.size(), 4u);
  EXPECT_TRUE(r.label_mismatch);
  EXPECT_EQ(r.landmarks[3].label, "L4");
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings[0].find("found 4 landmarks for 3 labels"), std::string::npos);
}

TEST(DigitizeLandmarks, NoPivotRuleOffTakesTheRest) {
  SessionBuilder b = fourLandmarks(4, 0.05, 0.05, 0.0);
  TipStream stream(b.source(), "Stylus", "Reference", {});
  LandmarkSettings s;
  s.min_pivot_deg = 0.0;
  const auto r = pipeline::digitizeLandmarks(stream, toolOf(b.p), s);
  EXPECT_EQ(r.landmarks.size(), 5u);
  EXPECT_TRUE(r.rejected.empty());
}

// The same surface points, digitized under two different reference motions
// (still, and moving and turning), come out equal in the reference frame.
TEST(DigitizeLandmarks, MovingReferenceGivesTheSamePoint) {
  const auto session = [](std::function<Pose(double)> motion) {
    SessionBuilder b;
    b.tracker_from_reference = std::move(motion);
    b.tip = Eigen::Vector3d(0, 0, 50);
    for (const Eigen::Vector3d& g : kTruth) {
      b.travel(g, 1.0);
      b.pivot(g, 2.5);
    }
    return b;
  };
  const SessionBuilder still = session([](double) { return Pose::Identity(); });
  const SessionBuilder moving = session([](double t) {
    return test::rotationPose(Eigen::Vector3d(1, 0, 0.5), 1.3 * std::sin(t), Eigen::Vector3d(-400 * t, 30, 200));
  });
  TipStream a(still.source(), "Stylus", "Reference", {});
  TipStream c(moving.source(), "Stylus", "Reference", {});
  const auto ra = pipeline::digitizeLandmarks(a, toolOf(still.p), {});
  const auto rc = pipeline::digitizeLandmarks(c, toolOf(moving.p), {});
  ASSERT_EQ(ra.landmarks.size(), 4u);
  ASSERT_EQ(rc.landmarks.size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_LT((ra.landmarks[k].position_mm - kTruth[k]).norm(), 1e-6);
    EXPECT_LT((rc.landmarks[k].position_mm - ra.landmarks[k].position_mm).norm(), 1e-6);
  }
  // In the tracker frame the moving reference's points are not the truth.
  TipStream tracker(moving.source(), "Stylus", "", {});
  const auto rt = pipeline::digitizeLandmarks(tracker, toolOf(moving.p), {});
  EXPECT_EQ(rt.landmarks.size(), 0u);  // the tip moves with the reference: no dwell in the tracker frame
}

// Uncertainty honesty over seeds: the digitizer is handed a tip offset off by
// δp ~ N(0, Σ_p) (as a calibration would be) and noisy poses; the landmark's
// normalized squared error eᵀ Σ⁻¹ e must average 3 (χ², 3 dof). Without the
// systematic term it does not.
struct Nees {
  double total = 0.0, random_only = 0.0;
  int found = 0;
};

// Mean normalized squared error of one pivoted landmark over `trials` seeds.
Nees landmarkNees(const Eigen::Matrix3d& cov_p, int trials) {
  const Eigen::Matrix3d chol = cov_p.llt().matrixL();
  std::mt19937_64 rng(2026);
  std::normal_distribution<double> n01;
  Nees out;
  for (int i = 0; i < trials; ++i) {
    SessionBuilder b;
    b.rng.seed(1000 + static_cast<std::uint64_t>(i));
    b.position_noise_mm = 0.3;
    b.orientation_noise_deg = 0.15;
    b.tip = Eigen::Vector3d(0, 0, 40);
    b.travel(kTruth[0], 0.5);
    b.pivot(kTruth[0], 1.5, 25.0);
    b.travel(Eigen::Vector3d(0, 0, 60), 0.5);
    const Eigen::Vector3d dp = chol * Eigen::Vector3d(n01(rng), n01(rng), n01(rng));
    TipStream stream(b.source(), "Stylus", "Reference", {});
    LandmarkSettings s;
    s.dwell_tolerance_mm = 3.0;  // the noise here is large on purpose (0.7 mm a frame)
    const auto r = pipeline::digitizeLandmarks(stream, toolOf(b.p + dp, cov_p), s);
    if (r.landmarks.size() != 1) continue;
    ++out.found;
    const auto& l = r.landmarks[0];
    const Eigen::Vector3d e = l.position_mm - kTruth[0];
    out.total += e.dot(l.covariance_mm2.ldlt().solve(e));
    const Eigen::Matrix3d random = l.covariance_mm2 - l.systematic_covariance_mm2;
    out.random_only += e.dot(random.ldlt().solve(e));
  }
  out.total /= trials;
  out.random_only /= trials;
  return out;
}

// Uncertainty honesty over seeds: the digitizer is handed a tip offset off by
// δp ~ N(0, Σ_p) (as a calibration would be) and noisy poses; the landmark's
// normalized squared error eᵀ Σ⁻¹ e must average 3 (χ², 3 dof). Without the
// systematic term it does not. With an exact tip offset, the random part
// (spread / √n_eff) alone must average 3.
TEST(DigitizeLandmarks, UncertaintyIsHonestOverSeeds) {
  const int trials = test::scaled(300, 60);
  const double band = 5.0 * std::sqrt(6.0 / trials) + 0.3;  // mean of χ²(3): sd sqrt(6/trials)
  Eigen::Matrix3d cov_p;
  cov_p << 0.04, 0.01, 0.0, 0.01, 0.09, -0.02, 0.0, -0.02, 0.25;  // mm², sd 0.2–0.5 mm
  const Nees with_p = landmarkNees(cov_p, trials);
  ASSERT_EQ(with_p.found, trials);
  std::cout << "landmark NEES over " << trials << " seeds: " << with_p.total
            << " (expected 3); random part only: " << with_p.random_only << "\n";
  EXPECT_NEAR(with_p.total, 3.0, band);
  EXPECT_GT(with_p.random_only, 6.0);
  const Nees exact_p = landmarkNees(Eigen::Matrix3d::Zero(), trials);
  ASSERT_EQ(exact_p.found, trials);
  std::cout << "landmark NEES with an exact tip offset: " << exact_p.total << " (expected 3)\n";
  EXPECT_NEAR(exact_p.total, 3.0, band);
}

// The reference's poses arrive 40 ms late while the reference moves at
// 100 mm/s: same-frame pairing is off by about 4 mm; with the offset the
// pairing interpolates and the error vanishes, and the skew is reported.
TEST(DigitizeLandmarks, ReferenceTimeOffsetRepairsLag) {
  const auto session = [](double lag) {
    SessionBuilder b;
    b.reference_lag_s = lag;
    b.tracker_from_reference = [](double t) {
      return test::rotationPose(Eigen::Vector3d::UnitZ(), 0.2, Eigen::Vector3d(100.0 * t, 0, -900));
    };
    b.tip = Eigen::Vector3d(0, 0, 40);
    b.travel(kTruth[0], 0.5);
    b.pivot(kTruth[0], 2.0);
    b.travel(Eigen::Vector3d(0, 0, 60), 0.5);
    return b;
  };
  const SessionBuilder b = session(0.04);
  {
    TipStream s(b.source(), "Stylus", "Reference", {});
    const auto r = pipeline::digitizeLandmarks(s, toolOf(b.p), {});
    ASSERT_EQ(r.landmarks.size(), 1u);
    EXPECT_NEAR((r.landmarks[0].position_mm - kTruth[0]).norm(), 4.0, 0.2);
  }
  PairingSettings ps;
  ps.reference_time_offset_s = -0.04;  // corrected time = recorded time - lag
  TipStream s(b.source(), "Stylus", "Reference", ps);
  EXPECT_TRUE(s.interpolating());
  const auto r = pipeline::digitizeLandmarks(s, toolOf(b.p), {});
  ASSERT_EQ(r.landmarks.size(), 1u);
  EXPECT_LT((r.landmarks[0].position_mm - kTruth[0]).norm(), 0.01);
  EXPECT_NEAR(r.counts.skew_max_s, 0.0, 1e-9);  // 40 ms is two frames at 50 Hz: exact samples
  PairingSettings half;
  half.reference_time_offset_s = -0.03;  // 1.5 frames: interpolated halfway, skew 10 ms
  TipStream h(b.source(), "Stylus", "Reference", half);
  const auto rh = pipeline::digitizeLandmarks(h, toolOf(b.p), {});
  EXPECT_NEAR(rh.counts.skew_max_s, 0.01, 1e-6);
  EXPECT_GT(rh.counts.unpaired, 0);  // the first frames have no reference before them
}

TEST(DigitizeLandmarks, TimeAndFrameRanges) {
  SessionBuilder b = fourLandmarks(9, 0.05, 0.05, 0.0);
  LandmarkSettings s;
  s.trigger = pipeline::LandmarkTrigger::kFrameRanges;
  s.ranges = {{60, 160}, {235, 335}};  // inside the first two pivots (frames 50-175, 225-350)
  TipStream a(b.source(), "Stylus", "Reference", {});
  const auto r = pipeline::digitizeLandmarks(a, toolOf(b.p), s);
  ASSERT_EQ(r.landmarks.size(), 2u);
  EXPECT_EQ(r.landmarks[0].frame_first, 60);
  EXPECT_EQ(r.landmarks[0].frame_last, 160);
  EXPECT_LT((r.landmarks[1].position_mm - kTruth[1]).norm(), 0.1);
  s.trigger = pipeline::LandmarkTrigger::kTimeRanges;
  s.ranges = {{1.2, 3.2}, {100.0, 200.0}};
  TipStream c(b.source(), "Stylus", "Reference", {});
  const auto rt = pipeline::digitizeLandmarks(c, toolOf(b.p), s);
  ASSERT_EQ(rt.landmarks.size(), 1u);
  EXPECT_LT((rt.landmarks[0].position_mm - kTruth[0]).norm(), 0.1);
  ASSERT_EQ(rt.rejected.size(), 1u);  // the range past the end
  EXPECT_EQ(rt.warnings.size(), 0u);
}

// A table with a trigger column: landmarks are the presses, no pivot needed.
TEST(DigitizeLandmarks, TriggerColumnOfATable) {
  test::TempDir dir;
  std::string text = "# time x y z qw qx qy qz trigger\n";
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 0.05);
  const Eigen::Vector3d p(0, 0, -100);
  for (int i = 0; i < 300; ++i) {
    const double t = i * 0.02;
    const bool pressed = (i >= 50 && i < 100) || (i >= 200 && i < 250);
    const Eigen::Vector3d tip = i < 150 ? Eigen::Vector3d(10, 0, 0) : Eigen::Vector3d(-20, 5, 3);
    const Eigen::Vector3d x = tip - p + Eigen::Vector3d(n(rng), n(rng), n(rng));  // R = I
    text += std::to_string(t) + " " + std::to_string(x.x()) + " " + std::to_string(x.y()) + " " +
            std::to_string(x.z()) + " 1 0 0 0 " + (pressed ? "1" : "0") + "\n";
  }
  const std::string path = dir.file("pedal.txt");
  test::writeFile(path, text);
  io::SourceSpec spec;
  spec.path = path;
  spec.format = io::SourceFormat::kTable;
  spec.columns = "time,x,y,z,qw,qx,qy,qz,trigger";
  TipStream s(io::openSource(spec), "", "", {});
  LandmarkSettings ls;
  ls.trigger = pipeline::LandmarkTrigger::kTriggerColumn;
  const auto r = pipeline::digitizeLandmarks(s, toolOf(p), ls);
  ASSERT_EQ(r.landmarks.size(), 2u);
  EXPECT_EQ(r.landmarks[0].frame_first, 50);
  EXPECT_EQ(r.landmarks[0].frame_last, 99);
  EXPECT_LT((r.landmarks[1].position_mm - Eigen::Vector3d(-20, 5, 3)).norm(), 0.05);
  // The dwell rule on the same table: no pivoting, so no landmark.
  TipStream d(io::openSource(spec), "", "", {});
  EXPECT_TRUE(pipeline::digitizeLandmarks(d, toolOf(p), {}).landmarks.empty());
  // A source without a trigger column cannot use the trigger rule.
  SessionBuilder b = fourLandmarks(1, 0, 0, 0);
  TipStream e(b.source(), "Stylus", "", {});
  EXPECT_THROW(pipeline::digitizeLandmarks(e, toolOf(b.p), ls), std::invalid_argument);
}

TEST(DigitizeLandmarks, SettingsChecked) {
  LandmarkSettings s;
  s.dwell_tolerance_mm = 0;
  EXPECT_THROW(cal::requireValid(s.check()), std::invalid_argument);
  s = {};
  s.trigger = pipeline::LandmarkTrigger::kTimeRanges;
  EXPECT_THROW(cal::requireValid(s.check()), std::invalid_argument);
  s.ranges = {{2.0, 1.0}};
  EXPECT_THROW(cal::requireValid(s.check()), std::invalid_argument);
  pipeline::SweepSettings w;
  w.min_spacing_mm = -1;
  EXPECT_THROW(cal::requireValid(w.check()), std::invalid_argument);
  PairingSettings p;
  p.max_pairing_gap_s = 0;
  EXPECT_THROW(cal::requireValid(p.check()), std::invalid_argument);
}

// check() lists every problem, not the first one, each naming its field (the
// config key); the error lists them all.
TEST(DigitizeLandmarks, SettingsCheckListsEveryProblemByField) {
  EXPECT_TRUE(LandmarkSettings{}.check().empty());
  EXPECT_TRUE(pipeline::SweepSettings{}.check().empty());
  EXPECT_TRUE(PairingSettings{}.check().empty());
  LandmarkSettings s;
  s.dwell_tolerance_mm = 0;
  s.min_frames = 1;
  s.max_gap_s = -1;
  s.labels = {"A", "", "A"};
  const cal::SettingProblems problems = s.check();
  std::vector<std::string> fields;
  for (const auto& p : problems) fields.push_back(p.field);
  EXPECT_EQ(fields, (std::vector<std::string>{"dwell_tolerance_mm", "min_frames", "max_gap_s", "labels", "labels"}));
  try {
    cal::requireValid(problems, "landmarks");
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("landmarks: dwell tolerance must be > 0 mm; ", 0), 0u) << what;
    EXPECT_NE(what.find("minimum frames per landmark must be >= 2"), std::string::npos) << what;
    EXPECT_NE(what.find("maximum gap must be > 0 s"), std::string::npos) << what;
    EXPECT_NE(what.find("label 2 is empty"), std::string::npos) << what;
    EXPECT_NE(what.find("label 'A' is given twice (labels 1 and 3)"), std::string::npos) << what;
  }
  pipeline::SweepSettings w;
  w.min_spacing_mm = -1;
  w.dwell_time_s = -1;
  EXPECT_EQ(w.check().size(), 2u);
  PairingSettings p;
  p.tool_time_offset_s = std::nan("");
  p.max_pairing_gap_s = 0;
  ASSERT_EQ(p.check().size(), 2u);
  EXPECT_EQ(p.check()[1].field, "max_pairing_gap_s");
}

// A sweep stroked over the plane z = 0 (reference frame) in lanes at 40 mm/s,
// with a pause, a too-fast jump and dropouts.
TEST(DigitizeSweep, PointsOnThePlaneSpacingObeyedPauseSuppressed) {
  SessionBuilder b;
  b.rng.seed(11);
  b.position_noise_mm = 0.05;
  b.dropout_fraction = 0.02;
  b.rate_hz = 100.0;
  b.tracker_from_reference = [](double t) {
    return test::rotationPose(Eigen::Vector3d(0, 1, 1), 0.1 * t, Eigen::Vector3d(20 * t, 0, -800));
  };
  b.tip = Eigen::Vector3d(0, 0, 0);
  for (int lane = 0; lane < 4; ++lane) {
    const double y = 5.0 * lane;
    b.travel(Eigen::Vector3d(lane % 2 == 0 ? 40.0 : 0.0, y, 0.0), 1.0, 0.0);  // 40 mm/s
    b.travel(Eigen::Vector3d(lane % 2 == 0 ? 40.0 : 0.0, y + 5.0, 0.0), 0.125, 0.0);
    if (lane == 1) b.rest(b.tip, 3.0);  // pause: must not pile up points
  }
  b.travel(Eigen::Vector3d(200, 200, 0), 0.2, 0.0);  // 1400 mm/s: blur
  pipeline::SweepSettings s;
  s.min_spacing_mm = 1.0;
  TipStream stream(b.source(), "Stylus", "Reference", {});
  const auto r = pipeline::digitizeSweep(stream, toolOf(b.p), s);
  // 180 mm of path in steps of 0.4 mm: a point every third frame (1.2 mm)
  ASSERT_GT(r.points.size(), 130u);
  EXPECT_LT(r.points.size(), 170u);
  EXPECT_EQ(r.counts.invalid, b.dropouts);
  EXPECT_GT(r.dropped_speed, 10);
  EXPECT_GT(r.dropped_dwell, 200);
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    const auto& q = r.points[i];
    ASSERT_TRUE(q.position_mm.allFinite());
    EXPECT_LT(std::abs(q.position_mm.z()), 5 * 0.05) << i;  // on the plane within noise
    EXPECT_LT(q.position_mm.x(), 45.0);                     // nothing from the fast jump
    if (i > 0) {
      EXPECT_GE((q.position_mm - r.points[i - 1].position_mm).norm(), s.min_spacing_mm);
      EXPECT_GT(q.frame, r.points[i - 1].frame);
    }
  }
  // Points kept within 2 mm of the pause position: a handful, not 300.
  const Eigen::Vector3d pause(0.0, 10.0, 0.0);
  int near = 0;
  for (const auto& q : r.points) near += (q.position_mm - pause).norm() < 2.0 ? 1 : 0;
  EXPECT_LE(near, 6);
}

}  // namespace
}  // namespace pivotal
