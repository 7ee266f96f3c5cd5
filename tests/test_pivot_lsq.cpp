// The streamed one-step least squares against a dense solve of the stacked
// system, including trackers far from the origin.
#include <gtest/gtest.h>

#include <random>

#include "pivot_test_util.h"
#include "pivotal/cal/pivot_lsq.h"
#include "pivotal/cal/simulate.h"

namespace pc = pivotal::cal;
using pivotal::test::vectorNear;

namespace {

pc::PivotSimulation sim(int n, double pos_noise, double ori_noise, std::uint64_t seed,
                        Eigen::Vector3d q = {140, -60, -1040}) {
  pc::PivotSimOptions o;
  o.samples = n;
  o.position_noise_mm = pos_noise;
  o.orientation_noise_deg = ori_noise;
  o.seed = seed;
  o.pivot_point_mm = q;
  return pc::simulatePivot(o);
}

pc::PivotAccumulator sums(const std::vector<pc::PivotSample>& s) {
  pc::PivotAccumulator acc;
  for (const auto& x : s) acc.add(x.rotation, x.position);
  return acc;
}

TEST(PivotLsq, MinimalThreePosesRecoverExactly) {
  // Three poses tilted about three different axes: 9 equations, 6 unknowns.
  const Eigen::Vector3d p(-10, 4, -150), q(100, -50, -900);
  std::vector<pc::PivotSample> s(3);
  const Eigen::Vector3d axes[3] = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                   Eigen::Vector3d(1, 1, 0).normalized()};
  for (int i = 0; i < 3; ++i) {
    s[static_cast<std::size_t>(i)].rotation = Eigen::AngleAxisd(0.3 * (i + 1), axes[i]).toRotationMatrix();
    s[static_cast<std::size_t>(i)].position = q - s[static_cast<std::size_t>(i)].rotation * p;
  }
  const auto sol = pc::solve(sums(s));
  ASSERT_TRUE(sol);
  EXPECT_TRUE(vectorNear(sol->tip_offset, p, 1e-9));
  EXPECT_TRUE(vectorNear(sol->pivot_point, q, 1e-9));
}

TEST(PivotLsq, ThreePosesSharingOneAxisAreRefused) {
  // The simulator's 3-frame motion tilts about one axis only (same azimuth at
  // u = 0, ½, 1): the tip offset along that axis is unobservable.
  const auto s = sim(3, 0.0, 0.0, 7);
  EXPECT_FALSE(pc::solve(sums(s.samples)));
}

TEST(PivotLsq, TwoPosesAreRefused) {
  const auto s = sim(2, 0.0, 0.0, 7);
  EXPECT_FALSE(pc::solve(sums(s.samples)));
}

TEST(PivotLsq, MatchesDenseQrOnNoisyData) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const auto s = sim(300, 0.3, 0.2, seed);
    const auto sol = pc::solve(sums(s.samples));
    ASSERT_TRUE(sol);
    const auto dense = pivotal::test::denseLsq(s.samples);
    EXPECT_TRUE(vectorNear(sol->pivot_point, dense.head<3>(), 1e-9));
    EXPECT_TRUE(vectorNear(sol->tip_offset, dense.tail<3>(), 1e-9));
  }
}

TEST(PivotLsq, FarFromTheOriginStaysExact) {
  // 10⁴ mm from the origin: raw sums would lose ~8 digits here.
  const auto s = sim(2000, 0.0, 0.0, 3, Eigen::Vector3d(1.2e4, -9.5e3, 1.1e4));
  const auto sol = pc::solve(sums(s.samples));
  ASSERT_TRUE(sol);
  EXPECT_TRUE(vectorNear(sol->tip_offset, s.tip_offset_mm, 1e-7));
  EXPECT_TRUE(vectorNear(sol->pivot_point, s.pivot_point_mm, 1e-7));
}

TEST(PivotLsq, MergeEqualsSequentialAndParallelEqualsSerial) {
  const auto s = sim(200000, 0.2, 0.1, 11);
  std::vector<Eigen::Matrix3d> r;
  std::vector<Eigen::Vector3d> x;
  for (const auto& p : s.samples) {
    r.push_back(p.rotation);
    x.push_back(p.position);
  }
  const auto serial = sums(s.samples);
  const auto parallel = pc::accumulate(r.data(), x.data(), r.size());
  ASSERT_EQ(parallel.count(), serial.count());
  EXPECT_LT((parallel.coverageMatrix() - serial.coverageMatrix()).norm(), 1e-8 * serial.coverageMatrix().norm());
  EXPECT_LT((parallel.crossMoment() - serial.crossMoment()).norm(), 1e-8 * serial.crossMoment().norm());
  EXPECT_TRUE(vectorNear(parallel.meanPosition(), serial.meanPosition(), 1e-9));
  // Deterministic: the same input gives the same bits twice.
  const auto again = pc::accumulate(r.data(), x.data(), r.size());
  EXPECT_EQ(again.crossMoment(), parallel.crossMoment());
  EXPECT_EQ(again.coverageMatrix(), parallel.coverageMatrix());
}

TEST(PivotLsq, MaskSelectsSamples) {
  const auto s = sim(100, 0.1, 0.1, 5);
  std::vector<Eigen::Matrix3d> r;
  std::vector<Eigen::Vector3d> x;
  std::vector<char> mask;
  pc::PivotAccumulator expect;
  for (std::size_t i = 0; i < s.samples.size(); ++i) {
    r.push_back(s.samples[i].rotation);
    x.push_back(s.samples[i].position);
    mask.push_back(i % 3 == 0 ? 1 : 0);
    if (i % 3 == 0) expect.add(r.back(), x.back());
  }
  const auto got = pc::accumulate(r.data(), x.data(), r.size(), mask.data());
  EXPECT_EQ(got.count(), expect.count());
  EXPECT_TRUE(got.crossMoment().isApprox(expect.crossMoment(), 1e-12));
}

}  // namespace
