// Landmark matching by geometry: random layouts of 3-20 landmarks, shuffled,
// moved by a random rigid transform, with 0-2 extra and 0-2 missing points and
// FLE 0.25-1 mm, give the true assignment in at least 99% of a seeded set;
// symmetric layouts (a square, regular polygons, a rectangle) and collinear
// ones are refused or flagged, naming the alternatives; a layout with one
// landmark off the symmetry is told apart.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>

#include "pivotal/cal/numbers.h"
#include "pivotal/register/landmark_matching.h"
#include "pivotal/register/landmark_registration.h"
#include "test_util.h"

namespace pivotal::pipeline {
namespace {

struct Layout {
  std::vector<Eigen::Vector3d> model, digitized;
  std::map<std::size_t, std::size_t> truth;  // model index → digitized index
};

Eigen::Matrix3d randomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
}

// `count` model landmarks spread in a 160 x 120 x 90 mm box (an anatomical
// region), at least 10 mm apart; digitized: the model moved into the tracker
// (about 1 m away) with FLE noise, `missing` of them left out, `extra` points
// added anywhere in the region, shuffled.
Layout randomLayout(std::mt19937_64& rng, int count, int extra, int missing, double fle_mm) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d box(160.0, 120.0, 90.0);
  const auto inBox = [&] { return Eigen::Vector3d(u(rng) * box.x(), u(rng) * box.y(), u(rng) * box.z()); };
  Layout l;
  while (static_cast<int>(l.model.size()) < count) {
    const Eigen::Vector3d p = inBox();
    if (std::all_of(l.model.begin(), l.model.end(), [&](const Eigen::Vector3d& q) { return (p - q).norm() > 10.0; }))
      l.model.push_back(p);
  }
  const Eigen::Matrix3d r = randomRotation(rng);
  const Eigen::Vector3d t(400.0 * u(rng), -300.0 * u(rng), -1000.0);
  const double sigma = fle_mm / std::sqrt(3.0);
  std::vector<std::pair<Eigen::Vector3d, long>> pts;  // digitized point, model index or -1
  std::vector<std::size_t> order(l.model.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::shuffle(order.begin(), order.end(), rng);
  for (std::size_t k = static_cast<std::size_t>(missing); k < order.size(); ++k) {
    const Eigen::Vector3d e(n(rng), n(rng), n(rng));
    pts.emplace_back(r * l.model[order[k]] + t + sigma * e, static_cast<long>(order[k]));
  }
  for (int k = 0; k < extra; ++k) pts.emplace_back(r * inBox() + t, -1);
  std::shuffle(pts.begin(), pts.end(), rng);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    l.digitized.push_back(pts[i].first);
    if (pts[i].second >= 0) l.truth[static_cast<std::size_t>(pts[i].second)] = i;
  }
  return l;
}

bool isTruth(const LandmarkMatch& m, const Layout& l) {
  if (m.ambiguous || m.best.pairs.size() != l.truth.size()) return false;
  for (const auto& [d, mi] : m.best.pairs) {
    const auto it = l.truth.find(mi);
    if (it == l.truth.end() || it->second != d) return false;
  }
  return true;
}

int scaled(int n) {
  const char* env = std::getenv("PIVOTAL_TEST_SCALE");
  const double s = env != nullptr ? std::atof(env) : 1.0;
  return std::max(1, static_cast<int>(std::lround(n * (s > 0.0 ? s : 1.0))));
}

TEST(LandmarkMatching, RandomLayoutsGiveTheTrueAssignment) {
  std::mt19937_64 rng(2026);
  const int per_cell = scaled(6);
  int total = 0, right = 0;
  std::map<int, std::pair<int, int>> by_n;  // N → (right, total)
  std::map<double, std::pair<int, int>> by_fle;
  std::map<std::pair<int, int>, std::pair<int, int>> by_extra_missing;
  for (int n = 3; n <= 20; ++n)
    for (int extra = 0; extra <= 2; ++extra)
      for (int missing = 0; missing <= 2; ++missing) {
        if (n - missing < 3) continue;
        for (const double fle : {0.25, 0.5, 1.0})
          for (int k = 0; k < per_cell; ++k) {
            const Layout l = randomLayout(rng, n, extra, missing, fle);
            LandmarkMatchSettings s;
            s.fle_mm = 1.0;  // the default a user would leave: at least the FLE of the data
            bool ok = false;
            try {
              ok = isTruth(matchLandmarks(l.digitized, l.model, s), l);
            } catch (const RegistrationRefused&) {
              ok = false;
            }
            ++total;
            right += ok ? 1 : 0;
            by_n[n].first += ok ? 1 : 0;
            ++by_n[n].second;
            by_fle[fle].first += ok ? 1 : 0;
            ++by_fle[fle].second;
            by_extra_missing[{extra, missing}].first += ok ? 1 : 0;
            ++by_extra_missing[{extra, missing}].second;
          }
      }
  std::string rows;
  for (const auto& [n, c] : by_n)
    rows += " N=" + std::to_string(n) + ":" + std::to_string(c.first) + "/" + std::to_string(c.second);
  std::printf("[ matching ] true assignment %d/%d;%s\n", right, total, rows.c_str());
  for (const auto& [fle, c] : by_fle) std::printf("[ matching ] FLE %.2f mm: %d/%d\n", fle, c.first, c.second);
  for (const auto& [em, c] : by_extra_missing)
    std::printf("[ matching ] %d extra, %d missing: %d/%d\n", em.first, em.second, c.first, c.second);
  EXPECT_GE(static_cast<double>(right), 0.99 * total);
}

std::vector<Eigen::Vector3d> moved(const std::vector<Eigen::Vector3d>& pts, std::mt19937_64& rng, double fle_mm) {
  const Eigen::Matrix3d r = randomRotation(rng);
  std::normal_distribution<double> n(0.0, fle_mm / std::sqrt(3.0));
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : pts)
    out.push_back(r * p + Eigen::Vector3d(50, 60, -900) + Eigen::Vector3d(n(rng), n(rng), n(rng)));
  return out;
}

std::vector<Eigen::Vector3d> regularPolygon(int n, double radius_mm) {
  std::vector<Eigen::Vector3d> out;
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * kPi * k / n;
    out.emplace_back(radius_mm * std::cos(a), radius_mm * std::sin(a), 0.0);
  }
  return out;
}

TEST(LandmarkMatching, SymmetricLayoutsAreAmbiguousAndNameTheAlternatives) {
  std::mt19937_64 rng(5);
  const std::vector<std::string> names{"A", "B", "C", "D", "E", "F"};
  for (const int n : {3, 4, 5, 6}) {
    const auto model = regularPolygon(n, 50.0);
    const LandmarkMatch m = matchLandmarks(moved(model, rng, 0.5), model, {}, {}, names);
    EXPECT_TRUE(m.ambiguous) << n << "-gon";
    ASSERT_TRUE(m.second.has_value());
    EXPECT_NE(m.ambiguity.find("too symmetric"), std::string::npos) << m.ambiguity;
    EXPECT_NE(m.ambiguity.find("' is digitized landmark"), std::string::npos) << m.ambiguity;
    EXPECT_LT(m.gap_mm, 1.0);
  }
  // A rectangle (two mirror symmetries) and an isosceles triangle.
  const std::vector<Eigen::Vector3d> rectangle{{0, 0, 0}, {80, 0, 0}, {80, 50, 0}, {0, 50, 0}};
  EXPECT_TRUE(matchLandmarks(moved(rectangle, rng, 0.5), rectangle).ambiguous);
  const std::vector<Eigen::Vector3d> isosceles{{0, 0, 0}, {100, 0, 0}, {50, 70, 10}};
  EXPECT_TRUE(matchLandmarks(moved(isosceles, rng, 0.5), isosceles).ambiguous);
}

TEST(LandmarkMatching, OneLandmarkOffTheSymmetryTellsThemApart) {
  std::mt19937_64 rng(8);
  auto model = regularPolygon(4, 50.0);
  model.emplace_back(20.0, 5.0, 30.0);  // off the square's axes
  const auto digitized = moved(model, rng, 0.5);
  const LandmarkMatch m = matchLandmarks(digitized, model);
  EXPECT_FALSE(m.ambiguous) << m.ambiguity;
  ASSERT_EQ(m.best.pairs.size(), 5u);
  for (const auto& [d, mi] : m.best.pairs) EXPECT_EQ(d, mi);
  // The square's turns still fit its four corners, but leave the fifth unpaired.
  ASSERT_TRUE(m.second.has_value());
  EXPECT_EQ(m.second->pairs.size(), 4u);
}

TEST(LandmarkMatching, CollinearAndTooFewAreRefused) {
  std::mt19937_64 rng(9);
  const std::vector<Eigen::Vector3d> line{{0, 0, 0}, {30, 0, 0}, {70, 0, 0}, {120, 0, 0}};
  try {
    (void)matchLandmarks(moved(line, rng, 0.2), line);
    FAIL() << "collinear accepted";
  } catch (const RegistrationRefused& e) {
    EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos) << e.what();
  }
  const std::vector<Eigen::Vector3d> two{{0, 0, 0}, {30, 0, 0}};
  EXPECT_THROW((void)matchLandmarks(two, two), RegistrationRefused);
  // Nothing alike: a model in metres read as millimetres.
  const std::vector<Eigen::Vector3d> tri{{0, 0, 0}, {100, 0, 0}, {30, 80, 10}, {60, 20, 70}};
  std::vector<Eigen::Vector3d> tiny;
  for (const auto& p : tri) tiny.push_back(p / 1000.0);
  try {
    (void)matchLandmarks(moved(tri, rng, 0.2), tiny);
    FAIL() << "no shape in common accepted";
  } catch (const RegistrationRefused& e) {
    EXPECT_NE(std::string(e.what()).find("units"), std::string::npos) << e.what();
  }
  LandmarkMatchSettings bad;
  bad.fle_mm = 0.0;
  EXPECT_THROW((void)matchLandmarks(tri, tri, bad), std::invalid_argument);
}

}  // namespace
}  // namespace pivotal::pipeline
