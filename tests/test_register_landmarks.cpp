// Landmark registration against ground truth: exact recovery, the predicted
// TRE and FLE against Monte Carlo, the transform's covariance against the
// actual error over seeds, leave-one-out flags, refusals and label matching.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>

#include "pivotal/register/landmark_registration.h"
#include "register_test_util.h"
#include "test_util.h"

namespace pivotal {
namespace {

using pipeline::LabeledPoint;
using pipeline::LandmarkExclusion;
using pipeline::LandmarkRegistrationOptions;
using pipeline::OutlierExclusion;
using pipeline::registerLandmarks;
using pipeline::registerLandmarksExcludingOutliers;
using pipeline::RegistrationRefused;

Eigen::Matrix3d randomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const double w = n(rng), x = n(rng), y = n(rng), z = n(rng);
  return Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
}

Eigen::Vector3d gaussian(std::mt19937& rng, double sd) {
  std::normal_distribution<double> n(0.0, sd);
  const double x = n(rng), y = n(rng), z = n(rng);
  return {x, y, z};
}

Eigen::Matrix4d rigid(const Eigen::Matrix3d& r, const Eigen::Vector3d& t, double s = 1.0) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = s * r;
  m.block<3, 1>(0, 3) = t;
  return m;
}

double det3(const Eigen::Matrix4d& t) { return t.topLeftCorner<3, 3>().determinant(); }

Eigen::Vector3d apply(const Eigen::Matrix4d& t, const Eigen::Vector3d& x) {
  return t.topLeftCorner<3, 3>() * x + t.block<3, 1>(0, 3);
}

// A bone-sized landmark set (model space, mm), not symmetric.
std::vector<Eigen::Vector3d> modelPoints() {
  return {{0, 0, 0}, {80, 5, 3}, {10, 60, -4}, {-30, 25, 40}, {55, 45, 30}, {20, -35, 15}};
}

struct Pair {
  std::vector<LabeledPoint> digitized, model;
};

// digitized = inverse(model_from_reference) applied to the model points,
// plus isotropic noise of RMS 3D size fle (σ = fle/√3 per axis) on the model side.
Pair makePair(const std::vector<Eigen::Vector3d>& m, const Eigen::Matrix4d& model_from_reference, double fle,
              std::mt19937& rng) {
  const Eigen::Matrix4d inv = model_from_reference.inverse();
  Pair p;
  for (std::size_t i = 0; i < m.size(); ++i) {
    const std::string label = "L" + std::to_string(i + 1);
    p.digitized.push_back({label, apply(inv, m[i])});
    const Eigen::Vector3d noisy = m[i] + gaussian(rng, fle / std::sqrt(3.0));
    p.model.push_back({label, noisy});
  }
  return p;
}

Eigen::Matrix4d truth() {
  return rigid(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
               Eigen::Vector3d(120, -40, 900));
}

TEST(LandmarkRegistration, ExactRigidRecoveryWithoutNoise) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Matrix3d r = randomRotation(rng);
    const Eigen::Vector3d t = gaussian(rng, 500.0);
    const Eigen::Matrix4d mfr = rigid(r, t);
    const Pair p = makePair(modelPoints(), mfr, 0.0, rng);
    const auto res = registerLandmarks(p.digitized, p.model);
    EXPECT_LT((res.model_from_reference - mfr).cwiseAbs().maxCoeff(), 1e-9) << trial;
    EXPECT_LT(res.fre_rms_mm, 1e-9);
    EXPECT_EQ(res.scale, 1.0);
    EXPECT_EQ(res.count, 6u);
    EXPECT_TRUE(res.fle_estimated);
    EXPECT_LT(res.fle_mm, 1e-9);
    for (const auto& l : res.per_landmark) EXPECT_FALSE(l.flagged) << l.label;
  }
}

TEST(LandmarkRegistration, ExactSimilarityRecovery) {
  std::mt19937 rng(2);
  const Eigen::Matrix4d mfr = rigid(randomRotation(rng), Eigen::Vector3d(10, 20, 30), 1.7);
  const Pair p = makePair(modelPoints(), mfr, 0.0, rng);
  LandmarkRegistrationOptions o;
  o.allow_scale = true;
  const auto res = registerLandmarks(p.digitized, p.model, o);
  EXPECT_NEAR(res.scale, 1.7, 1e-12);
  EXPECT_LT((res.model_from_reference - mfr).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(res.fre_rms_mm, 1e-9);
  EXPECT_EQ(res.fle_dof, 3 * 6 - 7);
  // Rigid only: the scale shows up as FRE instead.
  const auto rig = registerLandmarks(p.digitized, p.model);
  EXPECT_EQ(rig.scale, 1.0);
  EXPECT_GT(rig.fre_rms_mm, 5.0);
  EXPECT_NEAR(det3(rig.model_from_reference), 1.0, 1e-12);
}

TEST(LandmarkRegistration, NeverReturnsAReflection) {
  // The mirror image of the landmarks: the best orthogonal map is a
  // reflection, which a plain SVD solution returns; Umeyama's fix must not.
  std::vector<LabeledPoint> dig, mod;
  const auto m = modelPoints();
  for (std::size_t i = 0; i < m.size(); ++i) {
    dig.push_back({"P" + std::to_string(i), Eigen::Vector3d(-m[i].x(), m[i].y(), m[i].z())});
    mod.push_back({"P" + std::to_string(i), m[i]});
  }
  const auto res = registerLandmarks(dig, mod);
  EXPECT_NEAR(det3(res.model_from_reference), 1.0, 1e-12);
  EXPECT_GT(res.fre_rms_mm, 1.0);  // it cannot fit a mirror image
  // Coplanar landmarks with noise: the reflection through the plane fits as
  // well as the rotation; the answer is still the rotation.
  std::mt19937 rng(3);
  const Eigen::Matrix4d mfr = truth();
  std::vector<Eigen::Vector3d> plane = {{0, 0, 0}, {50, 0, 0}, {0, 40, 0}, {45, 35, 0}, {20, 15, 0}};
  for (int trial = 0; trial < 50; ++trial) {
    const Pair p = makePair(plane, mfr, 0.3, rng);
    const auto r = registerLandmarks(p.digitized, p.model);
    ASSERT_NEAR(det3(r.model_from_reference), 1.0, 1e-9);
    EXPECT_LT(test::transformError(r.model_from_reference, mfr).head<3>().norm(), 0.05) << trial;
  }
}

TEST(LandmarkRegistration, PredictedTreMatchesMonteCarlo) {
  // FWM eq. 46 with the true FLE against the RMS TRE of >= 10^4 registrations.
  const auto m = modelPoints();
  const double fle = 0.5;
  const std::vector<Eigen::Vector3d> targets = {{25, 20, 15}, {150, 100, -60}, {-80, -90, 120}};
  LandmarkRegistrationOptions o;
  o.fle_mm = fle;
  for (std::size_t k = 0; k < targets.size(); ++k) o.targets.emplace_back("T" + std::to_string(k), targets[k]);
  std::mt19937 rng(4);
  const Eigen::Matrix4d mfr = truth();
  const int trials = test::scaled(10000, 2500);
  std::vector<double> sq(targets.size(), 0.0);
  std::vector<double> predicted;
  for (int i = 0; i < trials; ++i) {
    const Pair p = makePair(m, mfr, fle, rng);
    const auto r = registerLandmarks(p.digitized, p.model, o);
    if (predicted.empty())
      for (const auto& t : r.predicted_tre) predicted.push_back(t.tre_mm);
    // The target in the reference frame, mapped by the estimate, against its true model position.
    for (std::size_t k = 0; k < targets.size(); ++k) {
      const Eigen::Vector3d in_ref = apply(mfr.inverse(), targets[k]);
      sq[k] += (apply(r.model_from_reference, in_ref) - targets[k]).squaredNorm();
    }
  }
  for (std::size_t k = 0; k < targets.size(); ++k) {
    const double mc = std::sqrt(sq[k] / trials);
    EXPECT_NEAR(predicted[k] / mc, 1.0, 0.15) << "target " << k << ": predicted " << predicted[k] << " MC " << mc;
    // The formula sees the (noisy) model points; close to its value on the true ones.
    EXPECT_NEAR(predicted[k] / pipeline::predictedTre(m, targets[k], fle), 1.0, 0.02);
    RecordProperty("tre_ratio_" + std::to_string(k), std::to_string(predicted[k] / mc));
  }
  // At the centroid TRE is FLE/√N.
  EXPECT_NEAR(pipeline::predictedTre(m, Eigen::Vector3d(135.0 / 6, 100.0 / 6, 84.0 / 6), fle), fle / std::sqrt(6.0),
              1e-12);
}

TEST(LandmarkRegistration, SimilarityTreMatchesMonteCarlo) {
  const auto m = modelPoints();
  const double fle = 0.5;
  const Eigen::Vector3d target(150, 100, -60);
  LandmarkRegistrationOptions o;
  o.fle_mm = fle;
  o.allow_scale = true;
  o.targets.emplace_back("T", target);
  std::mt19937 rng(5);
  const Eigen::Matrix4d mfr = truth();
  const int trials = test::scaled(10000, 2500);
  double sq = 0.0, predicted = 0.0;
  for (int i = 0; i < trials; ++i) {
    const Pair p = makePair(m, mfr, fle, rng);
    const auto r = registerLandmarks(p.digitized, p.model, o);
    predicted = r.predicted_tre[0].tre_mm;
    sq += (apply(r.model_from_reference, apply(mfr.inverse(), target)) - target).squaredNorm();
  }
  EXPECT_NEAR(predicted / std::sqrt(sq / trials), 1.0, 0.15);
}

TEST(LandmarkRegistration, FleEstimateAndIntervalOverSeeds) {
  // FLE² ≈ FRE² N/(N−2) is unbiased in the square; the 95% χ² interval (3N−6
  // dof) covers the true FLE about 95% of the time.
  const double fle = 0.4;
  std::mt19937 rng(6);
  for (const std::size_t n : {4u, 6u}) {
    std::vector<Eigen::Vector3d> m = modelPoints();
    m.resize(n);
    const int trials = test::scaled(4000, 1000);
    double sum2 = 0.0;
    int covered = 0;
    for (int i = 0; i < trials; ++i) {
      const Pair p = makePair(m, truth(), fle, rng);
      const auto r = registerLandmarks(p.digitized, p.model);
      ASSERT_TRUE(r.fle_estimated);
      EXPECT_EQ(r.fle_dof, static_cast<int>(3 * n - 6));
      sum2 += r.fle_mm * r.fle_mm;
      if (r.fle_ci_low_mm <= fle && fle <= r.fle_ci_high_mm) ++covered;
    }
    RecordProperty("fle_ratio_n" + std::to_string(n), std::to_string(std::sqrt(sum2 / trials) / fle));
    RecordProperty("coverage_n" + std::to_string(n), std::to_string(static_cast<double>(covered) / trials));
    EXPECT_NEAR(std::sqrt(sum2 / trials) / fle, 1.0, 0.05) << n;
    EXPECT_NEAR(static_cast<double>(covered) / trials, 0.95, 0.025) << n;
  }
}

TEST(LandmarkRegistration, TransformSdConsistentWithActualError) {
  // Normalised errors z of the rotation (left perturbation, model axes) and of
  // the matrix's translation, per axis. FLE given: z is N(0, 1), so its RMS is
  // 1. FLE estimated: z is Student-t with ν = 3N − 6 = 12 dof, heavy-tailed,
  // so the robust check is its median |z|, the t quantile at 0.75.
  const auto m = modelPoints();
  const double fle = 0.6;
  const Eigen::Matrix4d mfr = truth();
  std::mt19937 rng(7);
  for (const bool given : {true, false}) {
    LandmarkRegistrationOptions o;
    if (given) o.fle_mm = fle;
    const int trials = test::scaled(4000, 1000);
    std::vector<std::vector<double>> z(6);
    for (int i = 0; i < trials; ++i) {
      const Pair p = makePair(m, mfr, fle, rng);
      const auto r = registerLandmarks(p.digitized, p.model, o);
      const Eigen::Matrix<double, 6, 1> e = test::transformError(r.model_from_reference, mfr);
      Eigen::Matrix<double, 6, 1> sd;
      sd << r.rotationSdRad(), r.translationSdMm();
      for (int k = 0; k < 6; ++k) z[static_cast<std::size_t>(k)].push_back(std::abs(e[k] / sd[k]));
    }
    const double median_expected = given ? 0.67449 : boost::math::quantile(boost::math::students_t(12.0), 0.75);
    for (std::size_t k = 0; k < 6; ++k) {
      double sq = 0.0;
      for (const double v : z[k]) sq += v * v;
      const double rms = std::sqrt(sq / trials);
      std::nth_element(z[k].begin(), z[k].begin() + trials / 2, z[k].end());
      const double median = z[k][static_cast<std::size_t>(trials / 2)];
      RecordProperty((given ? "z_rms_given_" : "z_rms_estimated_") + std::to_string(k), std::to_string(rms));
      RecordProperty((given ? "z_median_given_" : "z_median_estimated_") + std::to_string(k), std::to_string(median));
      // Tolerances 4.5 standard errors of each statistic at this trial count:
      // median ratio ≈ 1.17/√n, RMS of a normal ≈ 0.71/√n.
      EXPECT_NEAR(median / median_expected, 1.0, 4.5 * 1.17 / std::sqrt(trials))
          << (given ? "given " : "estimated ") << k;
      if (given) {
        EXPECT_NEAR(rms, 1.0, 4.5 * 0.71 / std::sqrt(trials)) << k;
      }
    }
  }
}

TEST(LandmarkRegistration, TransformCovarianceMahalanobis) {
  const auto m = modelPoints();
  const double fle = 0.6;
  const Eigen::Matrix4d mfr = truth();
  std::mt19937 rng(8);
  LandmarkRegistrationOptions o;
  o.fle_mm = fle;
  const int trials = test::scaled(4000, 1000);
  double d2 = 0.0;
  for (int i = 0; i < trials; ++i) {
    const Pair p = makePair(m, mfr, fle, rng);
    const auto r = registerLandmarks(p.digitized, p.model, o);
    const Eigen::Matrix<double, 6, 1> e = test::transformError(r.model_from_reference, mfr);
    d2 += e.dot(r.covariance.ldlt().solve(e));
  }
  RecordProperty("mahalanobis_mean", std::to_string(d2 / trials));
  EXPECT_NEAR(d2 / trials / 6.0, 1.0, 0.08);  // E[χ²₆] = 6
}

// Error of a registration at the digitized landmarks' centroid [mm].
double errorAtCentroid(const Eigen::Matrix4d& estimate, const std::vector<LabeledPoint>& digitized) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : digitized) c += p.position_mm;
  c /= static_cast<double>(digitized.size());
  const Eigen::Matrix4d t = truth();
  return ((estimate.topLeftCorner<3, 3>() - t.topLeftCorner<3, 3>()) * c + estimate.block<3, 1>(0, 3) -
          t.block<3, 1>(0, 3))
      .norm();
}

TEST(LandmarkRegistration, ExcludingOutliersDropsThePlantedOneAndKeepsBothResults) {
  std::vector<Eigen::Vector3d> m = modelPoints();
  m.push_back({60, -20, -25});
  m.push_back({-20, 70, 10});
  m.push_back({35, 45, -40});
  const double fle = 0.3;
  std::mt19937 rng(19);
  const int seeds = 40;
  int exact = 0, both = 0, wrong_exclusions = 0, clean_exclusions = 0;
  for (int s = 0; s < seeds; ++s) {
    Pair p = makePair(m, truth(), fle, rng);
    clean_exclusions += static_cast<int>(registerLandmarksExcludingOutliers(p.digitized, p.model).excluded.size());
    const std::size_t bad = static_cast<std::size_t>(s) % m.size();
    Pair one = p;
    one.model[bad].position_mm += Eigen::Vector3d(4.0, -3.0, 3.0);  // 5.8 mm off
    const OutlierExclusion x = registerLandmarksExcludingOutliers(one.digitized, one.model);
    // The first result keeps every landmark, untouched.
    EXPECT_EQ(x.all.count, m.size());
    EXPECT_EQ(x.all.fre_rms_mm, registerLandmarks(one.digitized, one.model).fre_rms_mm);
    exact += x.excluded.size() == 1 && x.excluded[0].label == one.model[bad].label ? 1 : 0;
    EXPECT_EQ(x.kept.count, m.size() - x.excluded.size());
    if (!x.excluded.empty()) {
      // Without it the registration is closer to the truth, and the warnings say so.
      EXPECT_LT(errorAtCentroid(x.kept.model_from_reference, one.digitized),
                errorAtCentroid(x.all.model_from_reference, one.digitized))
          << "seed " << s;
      EXPECT_LT(x.kept.fre_rms_mm, x.all.fre_rms_mm);
    }
    for (const LandmarkExclusion& e : x.excluded) {
      bool named = false;
      for (const std::string& w : x.kept.warnings) named = named || w.find("landmark " + e.label + " excluded") == 0;
      EXPECT_TRUE(named) << e.label;
    }
    // Two bad landmarks: each may mask the other (it inflates the FLE the test
    // compares with), so both are not always found; a good one is never taken.
    Pair two = one;
    const std::size_t bad2 = (bad + 3) % m.size();
    two.model[bad2].position_mm += Eigen::Vector3d(-3.0, 3.5, 2.0);  // 5.0 mm off
    const OutlierExclusion y = registerLandmarksExcludingOutliers(two.digitized, two.model);
    std::set<std::string> dropped;
    for (const LandmarkExclusion& e : y.excluded) dropped.insert(e.label);
    both += dropped == std::set<std::string>{two.model[bad].label, two.model[bad2].label} ? 1 : 0;
    for (const std::string& label : dropped)
      wrong_exclusions += label != two.model[bad].label && label != two.model[bad2].label ? 1 : 0;
  }
  RecordProperty("both_found", std::to_string(both) + "/" + std::to_string(seeds));
  std::printf("[ exclude  ] one outlier: %d/%d exact; two outliers: both found in %d/%d, %d good landmarks taken\n",
              exact, seeds, both, seeds, wrong_exclusions);
  EXPECT_GE(exact, seeds * 95 / 100);
  EXPECT_GE(both, seeds / 2);
  EXPECT_LE(wrong_exclusions, 1);
  EXPECT_LE(clean_exclusions, 2);  // the flag's family-wise rate is 1% per registration
}

TEST(LandmarkRegistration, LeaveOneOutFlagsAPlantedOutlier) {
  std::vector<Eigen::Vector3d> m = modelPoints();
  m.push_back({60, -20, -25});
  m.push_back({-20, 70, 10});
  const double fle = 0.3;
  std::mt19937 rng(9);
  int false_flags = 0, clean_false_flags = 0;
  const int seeds = 40;
  for (int s = 0; s < seeds; ++s) {
    Pair p = makePair(m, truth(), fle, rng);
    const auto clean = registerLandmarks(p.digitized, p.model);
    for (const auto& l : clean.per_landmark) clean_false_flags += l.flagged ? 1 : 0;
    const std::size_t bad = static_cast<std::size_t>(s) % m.size();
    p.model[bad].position_mm += Eigen::Vector3d(3.0, -2.0, 2.0);  // 4.1 mm off
    const auto r = registerLandmarks(p.digitized, p.model);
    for (std::size_t i = 0; i < r.per_landmark.size(); ++i) {
      ASSERT_TRUE(std::isfinite(r.per_landmark[i].loo_error_mm));
      if (i == bad)
        EXPECT_TRUE(r.per_landmark[i].flagged) << "seed " << s << " loo " << r.per_landmark[i].loo_error_mm;
      else
        false_flags += r.per_landmark[i].flagged ? 1 : 0;
    }
    EXPECT_FALSE(r.warnings.empty());
  }
  // Family-wise rate 1% per registration.
  EXPECT_LE(false_flags, 2);
  EXPECT_LE(clean_false_flags, 3);
}

TEST(LandmarkRegistration, LeaveOneOutWithGivenFle) {
  // With FLE given the score is χ²₃/3: p-values are uniform for ordinary
  // landmarks (mean 1/2), and a 2 mm slip of one landmark is flagged.
  const double fle = 0.3;
  std::mt19937 rng(14);
  LandmarkRegistrationOptions o;
  o.fle_mm = fle;
  double p_sum = 0.0;
  int p_count = 0, flagged_bad = 0;
  const int seeds = test::scaled(400, 100);
  for (int s = 0; s < seeds; ++s) {
    Pair p = makePair(modelPoints(), truth(), fle, rng);
    for (const auto& l : registerLandmarks(p.digitized, p.model, o).per_landmark) {
      p_sum += l.loo_p_value;
      ++p_count;
    }
    p.model[1].position_mm += Eigen::Vector3d(0.0, 2.0, 0.0);
    flagged_bad += registerLandmarks(p.digitized, p.model, o).per_landmark[1].flagged ? 1 : 0;
  }
  EXPECT_NEAR(p_sum / p_count, 0.5, 4.5 * 0.289 / std::sqrt(p_count));  // uniform: SD 1/√12
  EXPECT_GE(flagged_bad, seeds * 95 / 100);
}

TEST(LandmarkRegistration, LeaveOneOutNeedsFourLandmarks) {
  std::mt19937 rng(10);
  std::vector<Eigen::Vector3d> m = modelPoints();
  m.resize(3);
  const Pair p = makePair(m, truth(), 0.3, rng);
  const auto r = registerLandmarks(p.digitized, p.model);
  EXPECT_EQ(r.fle_dof, 3);
  for (const auto& l : r.per_landmark) {
    EXPECT_TRUE(std::isnan(l.loo_error_mm));
    EXPECT_FALSE(l.flagged);
  }
}

std::string refusalOf(const std::vector<LabeledPoint>& d, const std::vector<LabeledPoint>& m,
                      const LandmarkRegistrationOptions& o = {}) {
  try {
    registerLandmarks(d, m, o);
  } catch (const RegistrationRefused& e) {
    return e.what();
  }
  return {};
}

TEST(LandmarkRegistration, Refusals) {
  std::mt19937 rng(11);
  Pair p = makePair(modelPoints(), truth(), 0.0, rng);
  // Two landmarks.
  std::vector<LabeledPoint> d2(p.digitized.begin(), p.digitized.begin() + 2), m2(p.model.begin(), p.model.begin() + 2);
  EXPECT_NE(refusalOf(d2, m2).find("2 landmark labels matched"), std::string::npos) << refusalOf(d2, m2);
  // Only two labels in common out of six.
  std::vector<LabeledPoint> other = p.model;
  for (std::size_t i = 2; i < other.size(); ++i) other[i].label = "X" + std::to_string(i);
  EXPECT_NE(refusalOf(p.digitized, other).find("check the labels"), std::string::npos);
  // Collinear, exactly and nearly (threshold named).
  std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {30, 0, 0}, {60, 0, 0}, {100, 0, 0}};
  Pair l = makePair(line, truth(), 0.0, rng);
  const std::string exact = refusalOf(l.digitized, l.model);
  EXPECT_NE(exact.find("collinear"), std::string::npos) << exact;
  EXPECT_EQ(exact.find("nearly"), std::string::npos) << exact;
  line[2].y() = 1.0;  // line_spread_ratio ≈ 0.012
  l = makePair(line, truth(), 0.0, rng);
  const std::string near = refusalOf(l.digitized, l.model);
  EXPECT_NE(near.find("nearly collinear"), std::string::npos) << near;
  EXPECT_NE(near.find("collinearity_threshold 0.05"), std::string::npos) << near;
  LandmarkRegistrationOptions loose;
  loose.collinearity_threshold = 0.001;
  EXPECT_EQ(refusalOf(l.digitized, l.model, loose), "");
  const auto weak = registerLandmarks(l.digitized, l.model, loose);
  EXPECT_NE(weak.warnings.at(0).find("nearly collinear"), std::string::npos);
  EXPECT_NEAR(weak.line_spread_ratio, pipeline::lineSpreadRatio(line), 1e-9);
  // Duplicate labels, compared without case and spaces; empty labels.
  std::vector<LabeledPoint> dup = p.model;
  dup[3].label = " l1 ";
  EXPECT_NE(refusalOf(p.digitized, dup).find("duplicate model label ' l1 '"), std::string::npos);
  std::vector<LabeledPoint> dupd = p.digitized;
  dupd[1].label = "L1";
  EXPECT_NE(refusalOf(dupd, p.model).find("duplicate digitized label"), std::string::npos);
  std::vector<LabeledPoint> empty = p.model;
  empty[0].label = "  ";
  EXPECT_NE(refusalOf(p.digitized, empty).find("has no label"), std::string::npos);
  // Numbers no tracker gives (metres read as micrometres, sentinels).
  std::vector<LabeledPoint> far = p.model;
  far[2].position_mm.x() = 3.7e28;
  EXPECT_NE(refusalOf(p.digitized, far).find("more than 10 km"), std::string::npos);
  far[2].position_mm.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(refusalOf(p.digitized, far).find("no finite position"), std::string::npos);
  // Bad options are a usage error, not a refusal.
  LandmarkRegistrationOptions bad;
  bad.fle_mm = -1.0;
  EXPECT_THROW(registerLandmarks(p.digitized, p.model, bad), std::invalid_argument);
}

TEST(LandmarkRegistration, SubsetAndCaseInsensitiveLabels) {
  std::mt19937 rng(12);
  const Pair p = makePair(modelPoints(), truth(), 0.0, rng);
  std::vector<LabeledPoint> dig = p.digitized, mod = p.model;
  dig[0].label = "  l1";
  dig[1].label = "L2 ";
  dig[5].label = "extra";       // no model partner
  mod[4].label = "notTouched";  // not digitized
  const auto r = registerLandmarks(dig, mod);
  EXPECT_EQ(r.count, 4u);
  EXPECT_EQ(r.matched, (std::vector<std::string>{"L1", "L2", "L3", "L4"}));
  EXPECT_EQ(r.unmatched_digitized, (std::vector<std::string>{"L5", "extra"}));
  EXPECT_EQ(r.unmatched_model, (std::vector<std::string>{"notTouched", "L6"}));
  EXPECT_LT((r.model_from_reference - truth()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(pipeline::normalizedLabel("  AsIs-L \t"), "asis-l");
}

TEST(LandmarkRegistration, TipOffsetContributionReportedApart) {
  std::mt19937 rng(13);
  const Pair p = makePair(modelPoints(), truth(), 0.2, rng);
  LandmarkRegistrationOptions o;
  o.tip_offset_covariance_mm2 = Eigen::Vector3d(0.09, 0.04, 0.0).asDiagonal();
  const auto r = registerLandmarks(p.digitized, p.model, o);
  EXPECT_NEAR(r.tip_offset_tre_mm, std::sqrt(0.13), 1e-12);
  ASSERT_EQ(r.predicted_tre.size(), 1u);
  EXPECT_EQ(r.predicted_tre[0].target, "landmark centroid");
  EXPECT_NEAR(r.predicted_tre[0].tre_with_tip_offset_mm, std::hypot(r.predicted_tre[0].tre_mm, std::sqrt(0.13)), 1e-12);
  // A common shift of every digitized landmark (what a wrong tip offset does
  // when the pointer is held alike) passes whole into the targets, FRE unchanged.
  Pair shifted = p;
  for (auto& d : shifted.digitized) d.position_mm += Eigen::Vector3d(0.3, 0.2, 0.0);
  const auto s = registerLandmarks(shifted.digitized, shifted.model, o);
  EXPECT_NEAR(s.fre_rms_mm, r.fre_rms_mm, 1e-9);
  const Eigen::Vector3d c(10, 10, 10);
  EXPECT_NEAR((apply(s.model_from_reference, apply(truth().inverse(), c)) -
               apply(r.model_from_reference, apply(truth().inverse(), c)))
                  .norm(),
              std::hypot(0.3, 0.2), 1e-9);
  // From the digitized file when no tool file is given.
  Pair withsys = p;
  for (auto& d : withsys.digitized) d.systematic_uncertainty_mm = 0.25;
  EXPECT_NEAR(registerLandmarks(withsys.digitized, withsys.model).tip_offset_tre_mm, 0.25, 1e-12);
}

}  // namespace
}  // namespace pivotal
