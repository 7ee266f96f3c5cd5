// Guidance while digitizing (guidance.h): the surface patches, the sweep's
// next-best patch and stop rule in seeded simulation (a guided sweep against
// one that wanders at random, and the true error at the stop against what
// was predicted), and the landmark prompts.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "pivotal/register/guidance.h"
#include "pivotal/simulate/simulate_session.h"
#include "test_util.h"

namespace pivotal::pipeline {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

Eigen::Isometry3d randomPose(std::mt19937_64& rng, double max_angle_deg, double max_shift_mm) {
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d axis = Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(max_angle_deg * std::abs(u(rng)) * M_PI / 180.0, axis).toRotationMatrix();
  T.translation() = max_shift_mm * Eigen::Vector3d(u(rng), u(rng), u(rng));
  return T;
}

// Area-weighted points on one patch, the ball centre noisy by sigma in 3D.
class PatchSampler {
 public:
  PatchSampler(const MeshIndex& index, const SurfacePatches& patches) : index_(index) {
    members_.resize(patches.patches.size());
    cumulative_.resize(patches.patches.size());
    for (std::size_t t = 0; t < patches.patch_of_triangle.size(); ++t) {
      const auto k = static_cast<std::size_t>(patches.patch_of_triangle[t]);
      members_[k].push_back(t);
      cumulative_[k].push_back((cumulative_[k].empty() ? 0.0 : cumulative_[k].back()) + index.triangleArea(t));
    }
  }
  std::vector<Eigen::Vector3d> sample(std::size_t patch, int count, double sigma, std::mt19937_64& rng) const {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::normal_distribution<double> noise(0.0, sigma);
    std::vector<Eigen::Vector3d> out;
    const auto& cum = cumulative_[patch];
    for (int i = 0; i < count; ++i) {
      const auto at =
          static_cast<std::size_t>(std::lower_bound(cum.begin(), cum.end(), u(rng) * cum.back()) - cum.begin());
      const std::size_t t = members_[patch][std::min(at, cum.size() - 1)];
      double a = u(rng), b = u(rng);
      if (a + b > 1.0) {
        a = 1.0 - a;
        b = 1.0 - b;
      }
      const Eigen::Vector3d p = index_.vertex(t, 0) + a * (index_.vertex(t, 1) - index_.vertex(t, 0)) +
                                b * (index_.vertex(t, 2) - index_.vertex(t, 0));
      out.push_back(p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    }
    return out;
  }

 private:
  const MeshIndex& index_;
  std::vector<std::vector<std::size_t>> members_;
  std::vector<std::vector<double>> cumulative_;
};

struct Fixture {
  io::Mesh mesh = makePhantomMesh(40, 48);
  MeshIndex index{mesh};
  SurfacePatches patches = splitIntoPatches(index, 48);
  Targets targets = meshTargets(mesh);
  PatchSampler sampler{index, patches};
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

TEST(SurfacePatches, CoverTheMeshWithCoherentPatches) {
  const Fixture& f = fixture();
  ASSERT_EQ(f.patches.patch_of_triangle.size(), f.index.triangleCount());
  EXPECT_GE(f.patches.patches.size(), 40u);
  EXPECT_LE(f.patches.patches.size(), 48u);
  double total = 0.0, patch_total = 0.0;
  for (std::size_t t = 0; t < f.index.triangleCount(); ++t) total += f.index.triangleArea(t);
  for (const SurfacePatch& p : f.patches.patches) {
    patch_total += p.area_mm2;
    // Each patch's information is J Jᵀ per point: trace = |(y-c)×n|² + 1 >= 1.
    EXPECT_GE(p.information.trace(), 1.0 - 1e-9);
  }
  EXPECT_NEAR(patch_total, total, 1e-6 * total);
  // Members face the way their patch does, and patches are compact.
  double agree = 0.0;
  for (std::size_t t = 0; t < f.index.triangleCount(); ++t) {
    const SurfacePatch& p = f.patches.patches[static_cast<std::size_t>(f.patches.patch_of_triangle[t])];
    agree += f.index.triangleArea(t) * f.index.faceNormal(t).dot(p.normal);
  }
  EXPECT_GT(agree / total, 0.85);
  // Deterministic.
  const SurfacePatches again = splitIntoPatches(f.index, 48);
  EXPECT_EQ(again.patch_of_triangle, f.patches.patch_of_triangle);
  EXPECT_THROW(splitIntoPatches(f.index, 0), std::invalid_argument);
}

TEST(SweepGuide, OnePatchLeavesWeakDirectionsAndPointsElsewhere) {
  const Fixture& f = fixture();
  std::mt19937_64 rng(11);
  const Eigen::Isometry3d truth = randomPose(rng, 30.0, 50.0);
  SweepGuidanceSettings s;
  s.registration.threads = 1;
  SweepGuide guide(f.index, f.patches, f.targets, truth.matrix(), s);
  const SweepGuidance empty = guide.guidance();
  EXPECT_EQ(empty.points, 0u);
  EXPECT_FALSE(empty.weak_directions.empty());
  EXPECT_FALSE(empty.stop);
  // A nearly flat patch: translation along it and rotation about its normal are free.
  std::size_t flat = 0;
  for (std::size_t k = 0; k < f.patches.patches.size(); ++k)
    if (f.patches.patches[k].area_mm2 > f.patches.patches[flat].area_mm2) flat = k;
  std::vector<Eigen::Vector3d> pts = f.sampler.sample(flat, 300, 0.1, rng);
  for (Eigen::Vector3d& p : pts) p = truth.inverse() * p;
  guide.add(pts);
  const SweepGuidance g = guide.guidance();
  EXPECT_EQ(g.points, 300u);
  EXPECT_GT(g.informative, 250u);
  EXPECT_FALSE(g.weak_directions.empty());
  ASSERT_GE(g.next_patch, 0);
  EXPECT_NE(static_cast<std::size_t>(g.next_patch), flat);
  // The next patch faces another way than the one swept, and its visit helps.
  EXPECT_LT(g.next_normal.dot(f.patches.patches[flat].normal), 0.8);
  EXPECT_LT(g.next_max_tre_mm, g.max_tre_mm);
  EXPECT_NE(g.advice.find("sweep patch"), std::string::npos) << g.advice;
  EXPECT_TRUE(g.skipped_patches.empty());
  // The advice ignored for two visits' worth of points (the patch is out of
  // reach): it is skipped, and another is advised.
  for (int visit = 0; visit < 2; ++visit) {
    std::vector<Eigen::Vector3d> more = f.sampler.sample(flat, 200, 0.1, rng);
    for (Eigen::Vector3d& p : more) p = truth.inverse() * p;
    guide.add(more);
  }
  const SweepGuidance later = guide.guidance();
  ASSERT_EQ(later.skipped_patches.size(), 1u);
  EXPECT_EQ(later.skipped_patches[0], g.next_patch);
  EXPECT_NE(later.next_patch, g.next_patch);
  EXPECT_NE(later.advice.find("1 patches skipped as out of reach"), std::string::npos) << later.advice;
  EXPECT_GT(later.points_per_patch[flat], 600u);
}

struct GuidedRun {
  std::size_t points = 0;
  bool stopped = false;
  bool within_goal = false;      ///< the true error at every target below the goal
  double expected_within = 0.0;  ///< the same, predicted from the information
  double nees = 0.0;             ///< of the 6-vector [ω; t] at the patches' centre
};

// A sweep in visits of 100 points: guided visits the next-best patch, the
// other a random one. With `upper_only` the patches facing down (normal z
// below -0.2: the underside of a specimen on the table) cannot be reached:
// an advised one is passed over for a random reachable patch. Stops at the
// guide's word or at max_points.
GuidedRun simulateSweep(bool guided, bool upper_only, std::uint64_t seed, double goal_mm, std::size_t max_points) {
  const Fixture& f = fixture();
  std::mt19937_64 rng(seed);
  const Eigen::Isometry3d truth = randomPose(rng, 180.0, 100.0);
  const Eigen::Isometry3d start = randomPose(rng, 1.0, 1.0) * truth;
  SweepGuidanceSettings s;
  s.registration.threads = 1;
  s.point_noise_mm = 0.3;
  s.visit_points = 100;
  s.stop_tre_mm = goal_mm;
  SweepGuide guide(f.index, f.patches, f.targets, start.matrix(), s);
  std::vector<std::size_t> reachable;
  for (std::size_t k = 0; k < f.patches.patches.size(); ++k)
    if (!upper_only || f.patches.patches[k].normal.z() >= -0.2) reachable.push_back(k);
  std::uniform_int_distribution<std::size_t> any(0, reachable.size() - 1);
  const auto canReach = [&](int k) {
    return k >= 0 && std::find(reachable.begin(), reachable.end(), static_cast<std::size_t>(k)) != reachable.end();
  };
  GuidedRun run;
  SweepGuidance g = guide.guidance();
  std::size_t patch = reachable[any(rng)];
  while (guide.points().size() < max_points) {
    std::vector<Eigen::Vector3d> pts = f.sampler.sample(patch, 100, 0.3, rng);
    for (Eigen::Vector3d& p : pts) p = truth.inverse() * p;
    guide.add(pts);
    g = guide.guidance();
    if (g.stop) break;
    patch = guided && canReach(g.next_patch) ? static_cast<std::size_t>(g.next_patch) : reachable[any(rng)];
  }
  run.points = guide.points().size();
  run.stopped = g.stop;
  // The true error of the estimate, as [ω; t] about the patches' centre c.
  const Eigen::Isometry3d est(g.model_from_reference);
  const Eigen::Isometry3d delta = est * truth.inverse();
  const Eigen::AngleAxisd aa(delta.linear());
  const Eigen::Vector3d c = f.patches.centre_mm;
  Vec6 e;
  e.head<3>() = aa.angle() * aa.axis();
  e.tail<3>() = delta * c - c;
  run.nees = e.dot(guide.information() * e);
  run.within_goal = true;
  for (const auto& [name, r] : f.targets) run.within_goal = run.within_goal && (delta * r - r).norm() < goal_mm;
  // Predicted share: Monte Carlo from the covariance the guide stopped with.
  const Mat6 cov = guide.information().inverse();
  const Eigen::LLT<Mat6> llt(cov);
  std::normal_distribution<double> n01;
  int inside = 0;
  const int draws = 2000;
  for (int d = 0; d < draws; ++d) {
    Vec6 z;
    for (int k = 0; k < 6; ++k) z(k) = n01(rng);
    const Vec6 x = llt.matrixL() * z;
    bool ok = true;
    for (const auto& [name, r] : f.targets) ok = ok && (x.head<3>().cross(r - c) + x.tail<3>()).norm() < goal_mm;
    inside += ok ? 1 : 0;
  }
  run.expected_within = static_cast<double>(inside) / draws;
  return run;
}

// The guided-vs-random table: PIVOTAL_TEST_SCALE=3 gives 60 seeds each.
TEST(SweepGuide, GuidedSweepReachesTheGoalWithFewerPointsAndHonestError) {
  const int seeds = test::scaled(20, 10);
  const double goal = 0.10;
  const std::size_t max_points = 6000;
  struct Row {
    const char* name;
    bool guided, upper_only;
    std::vector<double> points;
    int stopped = 0;
  };
  std::vector<Row> rows = {{"guided", true, false, {}},
                           {"random", false, false, {}},
                           {"guided, upper side only", true, true, {}},
                           {"random, upper side only", false, true, {}}};
  int within = 0, stopped = 0;
  double expected = 0.0, nees = 0.0;
  for (Row& row : rows) {
    for (int i = 0; i < seeds; ++i) {
      const GuidedRun r =
          simulateSweep(row.guided, row.upper_only, 1000 + static_cast<std::uint64_t>(i), goal, max_points);
      row.points.push_back(static_cast<double>(r.points));
      if (!r.stopped) continue;
      ++row.stopped;
      ++stopped;
      within += r.within_goal ? 1 : 0;
      expected += r.expected_within;
      nees += r.nees;
    }
  }
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  std::printf("sweeps to a predicted TRE of %.2f mm at 9 targets, %d seeds (visits of 100 points):\n", goal, seeds);
  for (const Row& row : rows)
    std::printf("  %-24s stopped %d/%d, median %.0f points (min %.0f, max %.0f)\n", row.name, row.stopped, seeds,
                median(row.points), *std::min_element(row.points.begin(), row.points.end()),
                *std::max_element(row.points.begin(), row.points.end()));
  std::printf(
      "  at the %d stops: true error below the goal at every target in %d (predicted %.1f); mean NEES %.2f (6 "
      "expected)\n",
      stopped, within, expected, nees / stopped);
  EXPECT_EQ(rows[0].stopped, seeds);
  EXPECT_LT(median(rows[0].points), 0.8 * median(rows[1].points));
  // Out of reach: the guide learns which patches are skipped and still leads
  // (by the mean: with the fewest seeds, 10, the medians can tie).
  const auto mean = [](const std::vector<double>& v) {
    double sum = 0.0;
    for (const double x : v) sum += x;
    return sum / static_cast<double>(v.size());
  };
  EXPECT_GE(rows[2].stopped, seeds - seeds / 10);
  EXPECT_LT(mean(rows[2].points), mean(rows[3].points));
  ASSERT_GT(stopped, 0);
  // Binomial: the observed count within 3 SD (and 2 runs) of the predicted one.
  const double p = expected / stopped;
  EXPECT_NEAR(within, expected, 3.0 * std::sqrt(stopped * p * (1.0 - p)) + 2.0);
  // Mean NEES of a 6-vector: SD sqrt(12 / n) for Gaussian errors; 3 SD and a
  // 7% allowance (120 runs at PIVOTAL_TEST_SCALE=3 gave 6.39).
  EXPECT_NEAR(nees / stopped, 6.0, 3.0 * std::sqrt(12.0 / stopped) + 0.4);
}

TEST(LandmarkGuide, PromptsTheNextLabelAndNamesABadTouch) {
  std::mt19937_64 rng(5);
  const Eigen::Isometry3d truth = randomPose(rng, 60.0, 80.0);
  std::vector<LabeledPoint> model;
  const std::vector<Eigen::Vector3d> at = {{0, 0, 0}, {80, 0, 0}, {0, 60, 0}, {0, 0, 50}, {70, 50, 40}, {-40, 30, 20}};
  for (std::size_t i = 0; i < at.size(); ++i) model.push_back({"L" + std::to_string(i + 1), at[i]});
  std::normal_distribution<double> noise(0.0, 0.2);
  std::vector<LabeledPoint> digitized;
  const auto touch = [&](std::size_t i, const Eigen::Vector3d& off) {
    digitized.push_back({model[i].label, truth.inverse() * (model[i].position_mm + off) +
                                             Eigen::Vector3d(noise(rng), noise(rng), noise(rng))});
  };
  LandmarkGuidance g = guideLandmarks(digitized, model);
  EXPECT_EQ(g.next_label, "L1");
  EXPECT_EQ(g.next_model_mm, at[0]);
  EXPECT_FALSE(g.registered);
  touch(0, Eigen::Vector3d::Zero());
  touch(1, Eigen::Vector3d::Zero());
  g = guideLandmarks(digitized, model);
  EXPECT_EQ(g.captured, 2u);
  EXPECT_EQ(g.next_label, "L3");
  EXPECT_FALSE(g.registered);
  EXPECT_NE(g.messages.front().find("touch L3 next"), std::string::npos);
  touch(2, Eigen::Vector3d::Zero());
  g = guideLandmarks(digitized, model);
  EXPECT_TRUE(g.registered) << g.refusal;
  EXPECT_EQ(g.next_label, "L4");
  EXPECT_TRUE(std::isfinite(g.max_tre_mm));
  // L4 touched 4 mm off: named while the pointer is in hand.
  touch(3, Eigen::Vector3d(0.0, 4.0, 0.0));
  touch(4, Eigen::Vector3d::Zero());
  g = guideLandmarks(digitized, model);
  ASSERT_TRUE(g.registered);
  ASSERT_FALSE(g.retouch.empty());
  EXPECT_EQ(g.retouch.front(), "L4");
  EXPECT_NE(g.messages.front().find("touch L4 again: it is"), std::string::npos) << g.messages.front();
  // Touched again correctly (a later touch of the label replaces the bad one
  // in the caller): nothing flagged, and the last label is prompted.
  digitized[3] = {model[3].label, truth.inverse() * model[3].position_mm};
  g = guideLandmarks(digitized, model);
  EXPECT_TRUE(g.retouch.empty());
  EXPECT_EQ(g.next_label, "L6");
  touch(5, Eigen::Vector3d::Zero());
  g = guideLandmarks(digitized, model);
  EXPECT_TRUE(g.next_label.empty());
  EXPECT_NE(g.messages.front().find("every landmark is captured"), std::string::npos);
}

}  // namespace
}  // namespace pivotal::pipeline
