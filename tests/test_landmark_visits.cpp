// One landmark per divot visit. Sessions shaped like a real one (15 Hz, the
// tip sliding 1-2 mm in its divot in the middle of the pivot, a tip offset
// 0.5 mm off, pivots of 20-50 degrees, short lifts between landmarks, tracker
// noise of optical and electromagnetic trackers) give exactly one landmark per visit over many seeds, each near its
// divot; two divots 5 mm apart still give two landmarks; a divot touched
// twice gives two landmarks and a duplicate warning naming both.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "digitize_test_util.h"
#include "pivotal/digitize/digitize.h"
#include "pivotal/simulate/simulate_session.h"
#include "test_util.h"

namespace pivotal::pipeline {
namespace {

const io::Mesh& phantom() {
  static const io::Mesh mesh = makePhantomMesh(60, 72);
  return mesh;
}

int scaled(int n) {
  const char* env = std::getenv("PIVOTAL_TEST_SCALE");
  const double s = env != nullptr ? std::atof(env) : 1.0;
  return std::max(8, static_cast<int>(std::lround(n * (s > 0.0 ? s : 1.0))));
}

// The landmarks of a simulated session, digitized with a tip offset that is
// `offset_error_mm` off the true one (a random direction per seed).
LandmarkResult digitize(const SessionSimulation& sim, const SessionSimOptions& o, double offset_error_mm,
                        std::mt19937_64& rng, const LandmarkSettings& settings) {
  std::vector<io::Frame> frames;
  for (const SessionFrame& s : sim.frames) {
    io::Frame f;
    f.index = static_cast<std::int64_t>(frames.size());
    f.timestamp_s = s.timestamp_s;
    f.tools = {{s.tracker_from_stylus, s.stylus_status}, {s.tracker_from_reference, s.reference_status}};
    frames.push_back(f);
  }
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d dir = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  io::ToolCalibration tool;
  tool.tip_offset_mm = o.tip_offset_mm + offset_error_mm * dir;
  TipStream stream(std::make_unique<test::VectorSource>(frames), "Stylus", "Reference", {});
  return digitizeLandmarks(stream, tool, settings);
}

// A session like the real one, its parameters drawn from the seed.
SessionSimOptions realLike(std::uint64_t seed, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  SessionSimOptions o;
  o.seed = seed;
  o.rate_hz = 15.0;
  o.pivot_deg = 20.0 + 30.0 * u(rng);
  o.slide_mm = 1.0 + u(rng);
  o.dwell_s = 3.0 + 2.0 * u(rng);
  o.travel_s = 0.8 + 0.7 * u(rng);
  o.travel_lift_mm = 3.0 + 7.0 * u(rng);
  o.rest_s = 3.0;
  // Odd seeds: an optical tracker's noise; even seeds: an electromagnetic one's.
  const bool em = seed % 2 == 0;
  o.position_noise_mm = em ? 0.3 : 0.1;
  o.orientation_noise_deg = em ? 0.2 : 0.1;
  return o;
}

struct Tally {
  int right = 0, seeds = 0;
  double worst_error_mm = 0.0;
};

Tally tally(int seeds, double merge_distance_mm) {
  Tally t;
  const std::vector<Eigen::Vector3d> divots = pickSpreadVertices(phantom(), 8);
  for (int k = 0; k < seeds; ++k) {
    const auto seed = static_cast<std::uint64_t>(1000 + k);
    std::mt19937_64 rng(seed);
    const SessionSimOptions o = realLike(seed, rng);
    const SessionSimulation sim = simulateLandmarkSession(phantom(), divots, {}, o);
    LandmarkSettings s;
    s.merge_distance_mm = merge_distance_mm;
    const LandmarkResult r = digitize(sim, o, 0.5, rng, s);
    ++t.seeds;
    if (r.landmarks.size() != sim.landmarks.size()) {
      if (std::getenv("PIVOTAL_TEST_VERBOSE") != nullptr) {
        std::string found, truth;
        for (const Landmark& l : r.landmarks)
          found += " [" + std::to_string(l.frame_first) + "-" + std::to_string(l.frame_last) + "]";
        for (const SimulatedLandmark& l : sim.landmarks)
          truth += " [" + std::to_string(l.frame_first) + "-" + std::to_string(l.frame_last) + "]";
        std::printf("seed %llu merge %.1f: found%s; visits%s\n", static_cast<unsigned long long>(seed),
                    merge_distance_mm, found.c_str(), truth.c_str());
      }
      continue;
    }
    ++t.right;
    for (std::size_t i = 0; i < r.landmarks.size(); ++i)
      t.worst_error_mm =
          std::max(t.worst_error_mm, (r.landmarks[i].position_mm - sim.landmarks[i].tip_center_reference_mm).norm());
  }
  return t;
}

TEST(LandmarkVisits, SlidingInTheDivotGivesOneLandmarkPerVisit) {
  const int seeds = scaled(100);
  const Tally before = tally(seeds, 0.0);
  const Tally after = tally(seeds, LandmarkSettings{}.merge_distance_mm);
  std::printf("[ visits   ] right number of landmarks: %d/%d seeds without merging, %d/%d with (worst error %.2f mm)\n",
              before.right, before.seeds, after.right, after.seeds, after.worst_error_mm);
  EXPECT_EQ(after.right, after.seeds);
  // The simulated failure is the real one: without the rule the visits split.
  EXPECT_LT(before.right, before.seeds / 2);
  // Each landmark is its own divot: within the slide and the offset's error of it.
  EXPECT_LT(after.worst_error_mm, 2.5);
}

// The point of the mesh nearest to `from + distance_mm` along a tangent.
Eigen::Vector3d vertexAway(const Eigen::Vector3d& from, double distance_mm) {
  const io::Mesh& m = phantom();
  Eigen::Vector3d best = from;
  double best_err = 1e300;
  for (const Eigen::Vector3d& v : m.vertices) {
    const double err = std::abs((v - from).norm() - distance_mm);
    if (err < best_err) {
      best_err = err;
      best = v;
    }
  }
  return best;
}

TEST(LandmarkVisits, TwoDivotsFiveMillimetresApartStayTwo) {
  const std::vector<Eigen::Vector3d> spread = pickSpreadVertices(phantom(), 3);
  for (int k = 0; k < scaled(40); ++k) {
    const auto seed = static_cast<std::uint64_t>(5000 + k);
    std::mt19937_64 rng(seed);
    SessionSimOptions o = realLike(seed, rng);
    // Half of the seeds slide across without lifting at all.
    if (k % 2 == 1) o.travel_lift_mm = 0.0;
    const Eigen::Vector3d second = vertexAway(spread[0], 5.0);
    ASSERT_NEAR((second - spread[0]).norm(), 5.0, 0.5);
    const SessionSimulation sim = simulateLandmarkSession(phantom(), {spread[1], spread[0], second, spread[2]}, {}, o);
    const LandmarkResult r = digitize(sim, o, 0.5, rng, {});
    std::string found;
    for (const Landmark& l : r.landmarks)
      found += " [" + std::to_string(l.frame_first) + "-" + std::to_string(l.frame_last) + "]";
    std::string truth;
    for (const SimulatedLandmark& l : sim.landmarks)
      truth += " [" + std::to_string(l.frame_first) + "-" + std::to_string(l.frame_last) + "]";
    ASSERT_EQ(r.landmarks.size(), 4u) << "seed " << seed << ": found" << found << ", visits" << truth;
    // Each of the two lies nearer its own divot than the other's.
    const Eigen::Vector3d d1 = sim.landmarks[1].tip_center_reference_mm, d2 = sim.landmarks[2].tip_center_reference_mm;
    EXPECT_LT((r.landmarks[1].position_mm - d1).norm(), (r.landmarks[1].position_mm - d2).norm()) << "seed " << seed;
    EXPECT_LT((r.landmarks[2].position_mm - d2).norm(), (r.landmarks[2].position_mm - d1).norm()) << "seed " << seed;
  }
}

TEST(LandmarkVisits, ADivotTouchedTwiceIsNamedAsADuplicate) {
  const std::vector<Eigen::Vector3d> spread = pickSpreadVertices(phantom(), 4);
  std::mt19937_64 rng(77);
  SessionSimOptions o = realLike(77, rng);
  o.travel_lift_mm = 20.0;  // it really left between the two touches
  const SessionSimulation sim =
      simulateLandmarkSession(phantom(), {spread[0], spread[1], spread[2], spread[1], spread[3]}, {}, o);
  LandmarkSettings s;
  s.labels = {"A", "B", "C", "D"};
  const LandmarkResult r = digitize(sim, o, 0.5, rng, s);
  ASSERT_EQ(r.landmarks.size(), 5u);
  ASSERT_EQ(r.duplicates.size(), 1u);
  EXPECT_EQ(r.duplicates[0].first, 1u);
  EXPECT_EQ(r.duplicates[0].second, 3u);
  bool named = false, counted = false;
  for (const std::string& w : r.warnings) {
    named = named || w.find("landmarks B and D lie") != std::string::npos;
    counted = counted || (w.find("found 5 landmarks for 4 labels") != std::string::npos &&
                          w.find("likely the same: landmarks 2 and 4") != std::string::npos);
  }
  EXPECT_TRUE(named);
  EXPECT_TRUE(counted);
}

// With the model's positions, a label touched again (the first touch 4 mm
// off) is recognised: the later touch replaces the earlier one.
TEST(LandmarkVisits, ALabelTouchedAgainReplacesTheFirstTouch) {
  const std::vector<Eigen::Vector3d> spread = pickSpreadVertices(phantom(), 5);
  std::mt19937_64 rng(78);
  SessionSimOptions o = realLike(78, rng);
  o.travel_lift_mm = 20.0;
  const Eigen::Vector3d off = spread[3] + Eigen::Vector3d(0.0, 4.0, 0.0);
  const SessionSimulation sim =
      simulateLandmarkSession(phantom(), {spread[0], spread[1], spread[2], off, spread[4], spread[3]}, {}, o);
  LandmarkSettings s;
  s.labels = {"A", "B", "C", "D", "E"};
  s.model_positions = {spread[0], spread[1], spread[2], spread[3], spread[4]};
  // (Model space: the digitized landmarks are in the reference frame, another.)
  const LandmarkResult r = digitize(sim, o, 0.0, rng, s);
  ASSERT_EQ(r.landmarks.size(), 5u);
  EXPECT_FALSE(r.label_mismatch);
  const std::vector<std::string> want = {"A", "B", "C", "E", "D"};
  for (std::size_t i = 0; i < 5; ++i) EXPECT_EQ(r.landmarks[i].label, want[i]);
  // D is the second touch, at its divot (the simulated ball centre; the
  // real-like session slides in the divot), not the first, 4 mm off.
  EXPECT_LT((r.landmarks[4].position_mm - sim.landmarks[5].tip_center_reference_mm).norm(), 1.5);
  EXPECT_GT((r.landmarks[4].position_mm - sim.landmarks[3].tip_center_reference_mm).norm(), 2.5);
  bool replaced = false;
  for (const RejectedDwell& d : r.rejected)
    replaced = replaced || d.reason.find("D touched again: the later touch") != std::string::npos;
  EXPECT_TRUE(replaced);
  // Without the positions, the same session is six touches for five labels.
  s.model_positions.clear();
  EXPECT_EQ(digitize(sim, o, 0.0, rng, s).landmarks.size(), 6u);
  s.model_positions = {spread[0]};
  EXPECT_FALSE(s.check().empty());
}

TEST(LandmarkVisits, SettingsAreChecked) {
  LandmarkSettings s;
  s.merge_distance_mm = -1.0;
  s.max_drift_mm_s = 0.0;
  s.duplicate_distance_mm = std::nan("");
  const cal::SettingProblems p = s.check();
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[0].field, "merge_distance_mm");
  EXPECT_EQ(p[1].field, "max_drift_mm_s");
  EXPECT_EQ(p[2].field, "duplicate_distance_mm");
  EXPECT_THROW(cal::requireValid(p, "landmarks"), std::invalid_argument);
}

}  // namespace
}  // namespace pivotal::pipeline
