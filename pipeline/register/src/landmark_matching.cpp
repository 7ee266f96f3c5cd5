// Landmark matching by geometry (landmark_matching.h). No library here does
// this for small, partial point sets with an answer about ambiguity: PCL's
// correspondence estimators and RANSAC want features or an initial pose, and
// give no second-best; so the search over congruent triangles is written
// here, on Eigen::umeyama for each fit.

#include "pivotal/register/landmark_matching.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <limits>
#include <map>
#include <tuple>

#include "pivotal/cal/numbers.h"
#include "pivotal/register/landmark_registration.h"

namespace pivotal::pipeline {
namespace {

using Pair = std::pair<std::size_t, std::size_t>;  // (digitized, model)
using Points = std::vector<Eigen::Vector3d>;

constexpr double kCollinear = 0.05;  // line_spread_ratio below which a set is collinear (as registration refuses)

Eigen::Matrix4d fitPairs(const Points& d, const Points& m, const std::vector<Pair>& pairs) {
  const auto n = static_cast<Eigen::Index>(pairs.size());
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    a.col(k) = d[pairs[static_cast<std::size_t>(k)].first];
    b.col(k) = m[pairs[static_cast<std::size_t>(k)].second];
  }
  return Eigen::umeyama(a, b, false);
}

Eigen::Vector3d apply(const Eigen::Matrix4d& t, const Eigen::Vector3d& x) {
  return t.topLeftCorner<3, 3>() * x + t.block<3, 1>(0, 3);
}

double sumSquares(const Eigen::Matrix4d& t, const Points& d, const Points& m, const std::vector<Pair>& pairs) {
  double s = 0.0;
  for (const Pair& p : pairs) s += (apply(t, d[p.first]) - m[p.second]).squaredNorm();
  return s;
}

// One-to-one pairs under t: every model landmark with a digitized one within
// `radius`, closest pairs first; in model order.
std::vector<Pair> assign(const Eigen::Matrix4d& t, const Points& d, const Points& m, double radius) {
  std::vector<std::tuple<double, std::size_t, std::size_t>> near;
  const double r2 = radius * radius;
  for (std::size_t i = 0; i < d.size(); ++i) {
    const Eigen::Vector3d x = apply(t, d[i]);
    for (std::size_t a = 0; a < m.size(); ++a) {
      const double e2 = (x - m[a]).squaredNorm();
      if (e2 < r2) near.emplace_back(e2, i, a);
    }
  }
  std::sort(near.begin(), near.end());
  std::vector<char> used_d(d.size(), 0), used_m(m.size(), 0);
  std::vector<Pair> out;
  for (const auto& [e2, i, a] : near) {
    if (used_d[i] != 0 || used_m[a] != 0) continue;
    used_d[i] = used_m[a] = 1;
    out.emplace_back(i, a);
  }
  std::sort(out.begin(), out.end(), [](const Pair& x, const Pair& y) { return x.second < y.second; });
  return out;
}

// Ranking: more pairs first, then the smaller sum of squares.
bool better(const LandmarkAssignment& x, const LandmarkAssignment& y) {
  if (x.pairs.size() != y.pairs.size()) return x.pairs.size() > y.pairs.size();
  return x.sum_sq_mm2 < y.sum_sq_mm2;
}

// y pairs some landmark differently from x (not just fewer of them).
bool conflicts(const LandmarkAssignment& x, const LandmarkAssignment& y) {
  std::map<std::size_t, std::size_t> by_model, by_digitized;
  for (const Pair& p : x.pairs) {
    by_model[p.second] = p.first;
    by_digitized[p.first] = p.second;
  }
  for (const Pair& p : y.pairs) {
    const auto a = by_model.find(p.second);
    const auto b = by_digitized.find(p.first);
    if ((a != by_model.end() && a->second != p.first) || (b != by_digitized.end() && b->second != p.second))
      return true;
  }
  return false;
}

// Twice the area over the longest side: the smallest height of the triangle.
double smallestHeight(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
  return longest > 0.0 ? (b - a).cross(c - a).norm() / longest : 0.0;
}

std::string nameOf(const std::vector<std::string>& names, std::size_t i, const char* side) {
  if (i < names.size() && !names[i].empty()) return "'" + names[i] + "'";
  return std::string(side) + " " + std::to_string(i + 1);
}

}  // namespace

const char* toString(LandmarkMatchMode mode) { return cal::nameIn(kLandmarkMatchModeNames, mode); }

std::string LandmarkMatchSettings::check() const {
  if (!(fle_mm > 0.0 && std::isfinite(fle_mm))) return "fle_mm must be finite and > 0";
  if (!(ambiguity_confidence > 0.5 && ambiguity_confidence < 1.0)) return "ambiguity_confidence must lie in (0.5, 1)";
  return {};
}

LandmarkMatch matchLandmarks(const Points& digitized, const Points& model, const LandmarkMatchSettings& settings,
                             const std::vector<std::string>& names_digitized,
                             const std::vector<std::string>& names_model) {
  if (const std::string why = settings.check(); !why.empty()) throw std::invalid_argument("landmark matching: " + why);
  if (digitized.size() < 3 || model.size() < 3)
    throw RegistrationRefused("matching by geometry needs at least 3 landmarks on each side (" +
                              std::to_string(digitized.size()) + " digitized, " + std::to_string(model.size()) +
                              " model)");
  for (const Points* set : {&model, &digitized})
    if (lineSpreadRatio(*set) < kCollinear)
      throw RegistrationRefused(std::string("the ") + (set == &model ? "model" : "digitized") +
                                " landmarks are collinear: they cannot be matched by geometry (a line reads the same "
                                "both ways, and the rotation about it is not determined)");
  const double tolerance = 4.0 * std::sqrt(2.0 / 3.0) * settings.fle_mm;  // on a distance between two landmarks
  const double radius = 4.0 * settings.fle_mm;                            // of a landmark about its partner
  // Ordered model pairs by distance, to find the ones as long as a digitized pair.
  std::vector<std::tuple<double, std::size_t, std::size_t>> model_pairs;
  for (std::size_t a = 0; a < model.size(); ++a)
    for (std::size_t b = 0; b < model.size(); ++b)
      if (a != b) model_pairs.emplace_back((model[a] - model[b]).norm(), a, b);
  std::sort(model_pairs.begin(), model_pairs.end());
  const auto dm = [&](std::size_t a, std::size_t b) { return (model[a] - model[b]).norm(); };
  const auto dd = [&](std::size_t i, std::size_t j) { return (digitized[i] - digitized[j]).norm(); };

  LandmarkMatch out;
  std::map<std::vector<Pair>, LandmarkAssignment> found;
  // model index → digitized index, per found assignment (kNone: unpaired).
  constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
  std::vector<std::vector<std::size_t>> partners;
  // One found assignment already pairs all three: this triangle leads to it again.
  const auto explained = [&](const Pair& x, const Pair& y, const Pair& z) {
    for (const auto& p : partners)
      if (p[x.second] == x.first && p[y.second] == y.first && p[z.second] == z.first) return true;
    return false;
  };
  for (std::size_t i = 0; i < digitized.size(); ++i)
    for (std::size_t j = i + 1; j < digitized.size(); ++j) {
      const double dij = dd(i, j);
      const auto lo = std::lower_bound(model_pairs.begin(), model_pairs.end(),
                                       std::make_tuple(dij - tolerance, std::size_t{0}, std::size_t{0}));
      for (std::size_t k = j + 1; k < digitized.size(); ++k) {
        if (smallestHeight(digitized[i], digitized[j], digitized[k]) < tolerance) continue;  // too thin to orient
        const double dik = dd(i, k), djk = dd(j, k);
        for (auto it = lo; it != model_pairs.end() && std::get<0>(*it) <= dij + tolerance; ++it) {
          const std::size_t a = std::get<1>(*it), b = std::get<2>(*it);
          for (std::size_t c = 0; c < model.size(); ++c) {
            if (c == a || c == b || std::abs(dm(a, c) - dik) > tolerance || std::abs(dm(b, c) - djk) > tolerance)
              continue;
            if (explained({i, a}, {j, b}, {k, c})) continue;
            ++out.hypotheses;
            // The triangle's transform, then pairs and fit refined together.
            std::vector<Pair> pairs{{i, a}, {j, b}, {k, c}};
            Eigen::Matrix4d t = fitPairs(digitized, model, pairs);
            for (int round = 0; round < 4; ++round) {
              std::vector<Pair> next = assign(t, digitized, model, radius);
              if (next.size() < 3) {
                pairs.clear();
                break;
              }
              const bool same = next == pairs;
              pairs = std::move(next);
              t = fitPairs(digitized, model, pairs);
              if (same) break;
            }
            if (pairs.size() < 3 || found.count(pairs) != 0) continue;
            LandmarkAssignment candidate;
            candidate.pairs = pairs;
            candidate.model_from_reference = t;
            candidate.sum_sq_mm2 = sumSquares(t, digitized, model, pairs);
            candidate.rms_mm = std::sqrt(candidate.sum_sq_mm2 / static_cast<double>(pairs.size()));
            if (pairs.size() > 3) {  // a bare triangle explains no other one
              std::vector<std::size_t> partner(model.size(), kNone);
              for (const Pair& p : pairs) partner[p.second] = p.first;
              partners.push_back(std::move(partner));
            }
            found.emplace(pairs, candidate);
          }
        }
      }
    }
  if (found.empty())
    throw RegistrationRefused(
        "no three digitized landmarks have the shape of three model landmarks (distances within " +
        fixed(tolerance, 1) + " mm): check the units of both files, or give the landmarks their model labels");
  std::vector<const LandmarkAssignment*> ranked;
  for (const auto& [key, a] : found) ranked.push_back(&a);
  std::sort(ranked.begin(), ranked.end(),
            [](const LandmarkAssignment* x, const LandmarkAssignment* y) { return better(*x, *y); });
  out.best = *ranked.front();
  for (std::size_t r = 1; r < ranked.size(); ++r)
    if (conflicts(out.best, *ranked[r])) {
      out.second = *ranked[r];
      break;
    }
  out.gap_mm = out.second ? out.second->rms_mm - out.best.rms_mm : std::numeric_limits<double>::infinity();
  // Ambiguous: the runner-up pairs as many landmarks and fits within the noise.
  if (out.second && out.second->pairs.size() == out.best.pairs.size()) {
    const double dof = 3.0 * static_cast<double>(out.best.pairs.size()) - 6.0;
    const double sigma2 = std::max(settings.fle_mm * settings.fle_mm / 3.0, out.best.sum_sq_mm2 / dof);  // per axis
    const double limit = boost::math::quantile(boost::math::chi_squared(dof), settings.ambiguity_confidence);
    if (out.second->sum_sq_mm2 / sigma2 < limit) {
      out.ambiguous = true;
      std::map<std::size_t, std::size_t> second_of;
      for (const Pair& p : out.second->pairs) second_of[p.second] = p.first;
      std::string differ;
      for (const Pair& p : out.best.pairs) {
        const auto it = second_of.find(p.second);
        if (it == second_of.end() || it->second == p.first) continue;
        differ += std::string(differ.empty() ? "" : ", ") + nameOf(names_model, p.second, "model landmark") + " is " +
                  nameOf(names_digitized, p.first, "digitized landmark") + " or " +
                  nameOf(names_digitized, it->second, "digitized landmark");
      }
      out.ambiguity = "the layout is too symmetric to tell which landmark is which: two assignments fit alike (RMS " +
                      fixed(out.best.rms_mm, 2) + " and " + fixed(out.second->rms_mm, 2) + " mm): " + differ +
                      "; give the landmarks their labels";
    }
  }
  std::vector<char> used_d(digitized.size(), 0), used_m(model.size(), 0);
  for (const Pair& p : out.best.pairs) used_d[p.first] = used_m[p.second] = 1;
  for (std::size_t i = 0; i < digitized.size(); ++i)
    if (used_d[i] == 0) out.unmatched_digitized.push_back(i);
  for (std::size_t a = 0; a < model.size(); ++a)
    if (used_m[a] == 0) out.unmatched_model.push_back(a);
  return out;
}

}  // namespace pivotal::pipeline
