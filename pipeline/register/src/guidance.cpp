// Guidance while digitizing (guidance.h): surface patches, the sweep's
// information as it grows, the next-best patch, and the landmark prompts.
//
// The patches are pivotal's own k-means: no dependency clusters triangles by
// position and normal together, and the split only has to be good enough to
// point a hand at a region (a few dozen to a few hundred patches), so a
// subsample seeds and refines the centres and one pass assigns every triangle.
#include "pivotal/register/guidance.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pivotal/cal/numbers.h"

namespace pivotal::pipeline {
namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

Eigen::Matrix3d skewOf(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// J = [(y − c) × n; n]: how the residual along n changes with [ω; t].
Vec6 pointJacobian(const Eigen::Vector3d& y, const Eigen::Vector3d& n, const Eigen::Vector3d& c) {
  Vec6 j;
  j.head<3>() = (y - c).cross(n);
  j.tail<3>() = n;
  return j;
}

// A weak prior on [ω; t] (1 rad, 100 mm) keeps an information matrix with
// unconstrained directions invertible: the TRE it then predicts is large and
// finite (the weak directions name what is missing), and the patches still
// compare by how much of the missing information each brings.
Mat6 prior() {
  Vec6 d;
  d << 1.0, 1.0, 1.0, 1e-4, 1e-4, 1e-4;
  return d.asDiagonal();
}

double featureDistance(const Eigen::Vector3d& c, const Eigen::Vector3d& n, const Eigen::Vector3d& sc,
                       const Eigen::Vector3d& sn, double inv_w2) {
  // A normal turned by 90° costs as much as about two patch widths.
  constexpr double kNormalWeight = 2.0;
  return (c - sc).squaredNorm() * inv_w2 + kNormalWeight * (n - sn).squaredNorm();
}

}  // namespace

Targets meshTargets(const io::Mesh& mesh) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double area = 0.0;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(t[0])];
    const Eigen::Vector3d& b = mesh.vertices[static_cast<std::size_t>(t[1])];
    const Eigen::Vector3d& d = mesh.vertices[static_cast<std::size_t>(t[2])];
    const double w = 0.5 * (b - a).cross(d - a).norm();
    c += w * (a + b + d) / 3.0;
    area += w;
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Eigen::Vector3d& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  Targets out;
  out.emplace_back("mesh centroid", c / area);
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d p((k & 1) ? hi.x() : lo.x(), (k & 2) ? hi.y() : lo.y(), (k & 4) ? hi.z() : lo.z());
    out.emplace_back(
        std::string("bbox corner ") + ((k & 1) ? "x+" : "x-") + ((k & 2) ? "y+" : "y-") + ((k & 4) ? "z+" : "z-"), p);
  }
  return out;
}

SurfacePatches splitIntoPatches(const MeshIndex& mesh, int count) {
  if (count < 1) throw std::invalid_argument("surface patches: count must be >= 1");
  const std::size_t nt = mesh.triangleCount();
  std::vector<Eigen::Vector3d> centre(nt), normal(nt);
  std::vector<double> area(nt), cumulative(nt);
  SurfacePatches out;
  double total = 0.0;
  for (std::size_t t = 0; t < nt; ++t) {
    centre[t] = (mesh.vertex(t, 0) + mesh.vertex(t, 1) + mesh.vertex(t, 2)) / 3.0;
    normal[t] = mesh.faceNormal(t);
    area[t] = mesh.triangleArea(t);
    total += area[t];
    cumulative[t] = total;
    out.centre_mm += area[t] * centre[t];
  }
  if (!(total > 0.0)) throw std::invalid_argument("surface patches: the mesh has no area");
  out.centre_mm /= total;
  const double inv_w2 = static_cast<double>(count) / total;  // patch width w = sqrt(area / count)

  // An area-weighted systematic subsample seeds and refines the centres.
  const std::size_t samples = std::min<std::size_t>(nt, std::max<std::size_t>(20000, 50 * count));
  std::vector<std::size_t> sub(samples);
  for (std::size_t i = 0; i < samples; ++i) {
    const double at = (static_cast<double>(i) + 0.5) / static_cast<double>(samples) * total;
    sub[i] = std::min<std::size_t>(
        nt - 1,
        static_cast<std::size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), at) - cumulative.begin()));
  }
  const std::size_t k_count = std::min<std::size_t>(static_cast<std::size_t>(count), samples);
  std::vector<Eigen::Vector3d> sc, sn;
  // Farthest-point seeds, from the sample nearest the centroid.
  std::vector<double> nearest(samples, std::numeric_limits<double>::infinity());
  std::size_t pick = 0;
  for (std::size_t i = 1; i < samples; ++i)
    if ((centre[sub[i]] - out.centre_mm).squaredNorm() < (centre[sub[pick]] - out.centre_mm).squaredNorm()) pick = i;
  for (std::size_t k = 0; k < k_count; ++k) {
    sc.push_back(centre[sub[pick]]);
    sn.push_back(normal[sub[pick]]);
    std::size_t far = 0;
    for (std::size_t i = 0; i < samples; ++i) {
      nearest[i] = std::min(nearest[i], featureDistance(centre[sub[i]], normal[sub[i]], sc.back(), sn.back(), inv_w2));
      if (nearest[i] > nearest[far]) far = i;
    }
    pick = far;
  }
  const auto nearestSeed = [&](std::size_t t) {
    int best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < sc.size(); ++k) {
      const double d = featureDistance(centre[t], normal[t], sc[k], sn[k], inv_w2);
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(k);
      }
    }
    return best;
  };
  for (int iteration = 0; iteration < 8; ++iteration) {
    std::vector<Eigen::Vector3d> c_sum(sc.size(), Eigen::Vector3d::Zero()), n_sum(sc.size(), Eigen::Vector3d::Zero());
    std::vector<int> members(sc.size(), 0);
    for (const std::size_t t : sub) {
      const auto k = static_cast<std::size_t>(nearestSeed(t));
      c_sum[k] += centre[t];
      n_sum[k] += normal[t];
      ++members[k];
    }
    for (std::size_t k = 0; k < sc.size(); ++k) {
      if (members[k] == 0) continue;  // keeps its centre
      sc[k] = c_sum[k] / members[k];
      if (n_sum[k].norm() > 1e-12) sn[k] = n_sum[k].normalized();
    }
  }
  // Every triangle to its nearest centre; empty patches are dropped.
  std::vector<int> raw(nt);
  for (std::size_t t = 0; t < nt; ++t) raw[t] = nearestSeed(t);
  std::vector<SurfacePatch> acc(sc.size());
  std::vector<Eigen::Vector3d> n_acc(sc.size(), Eigen::Vector3d::Zero());
  for (std::size_t t = 0; t < nt; ++t) {
    SurfacePatch& p = acc[static_cast<std::size_t>(raw[t])];
    const Vec6 j = pointJacobian(centre[t], normal[t], out.centre_mm);
    p.information += area[t] * j * j.transpose();
    p.center_mm += area[t] * centre[t];
    n_acc[static_cast<std::size_t>(raw[t])] += area[t] * normal[t];
    p.area_mm2 += area[t];
    ++p.triangles;
  }
  std::vector<int> renumber(sc.size(), -1);
  for (std::size_t k = 0; k < acc.size(); ++k) {
    SurfacePatch& p = acc[k];
    if (p.triangles == 0 || !(p.area_mm2 > 0.0)) continue;
    p.information /= p.area_mm2;
    p.center_mm /= p.area_mm2;
    p.normal = n_acc[k].norm() > 1e-12 ? n_acc[k].normalized() : sn[k];
    renumber[k] = static_cast<int>(out.patches.size());
    out.patches.push_back(p);
  }
  out.patch_of_triangle.resize(nt);
  for (std::size_t t = 0; t < nt; ++t) out.patch_of_triangle[t] = renumber[static_cast<std::size_t>(raw[t])];
  return out;
}

cal::SettingProblems SweepGuidanceSettings::check() const {
  cal::SettingProblems p = registration.check();
  if (!(point_noise_mm > 0.0)) p.push_back({"point_noise_mm", "must be > 0"});
  if (visit_points < 1) p.push_back({"visit_points", "must be >= 1"});
  if (!(reregister_growth > 0.0)) p.push_back({"reregister_growth", "must be > 0"});
  if (min_new_points < 1) p.push_back({"min_new_points", "must be >= 1"});
  if (!(stop_tre_mm >= 0.0)) p.push_back({"stop_tre_mm", "must be >= 0 (0: never stop)"});
  if (!(gate_sigmas > 0.0)) p.push_back({"gate_sigmas", "must be > 0"});
  if (!(skip_after_visits >= 0.0)) p.push_back({"skip_after_visits", "must be >= 0 (0: never)"});
  return p;
}

SweepGuide::SweepGuide(const MeshIndex& mesh, const SurfacePatches& patches, Targets targets,
                       const Eigen::Matrix4d& initial, SweepGuidanceSettings settings)
    : mesh_(mesh),
      patches_(patches),
      targets_(std::move(targets)),
      s_(std::move(settings)),
      T_(initial),
      sigma_mm_(s_.point_noise_mm),
      on_patch_(patches.patches.size(), 0),
      skipped_(patches.patches.size(), 0) {
  cal::requireValid(s_.check(), "sweep guidance settings");
  if (targets_.empty()) throw std::invalid_argument("sweep guidance: no targets");
  if (patches_.patch_of_triangle.size() != mesh_.triangleCount())
    throw std::invalid_argument("sweep guidance: the patches belong to another mesh");
}

void SweepGuide::accumulate(std::size_t first) {
  if (first >= points_.size()) return;
  std::vector<Eigen::Vector3d> queries;
  queries.reserve(points_.size() - first);
  for (std::size_t i = first; i < points_.size(); ++i) queries.push_back(T_ * points_[i]);
  std::vector<ClosestPoint> found;
  mesh_.closest(queries, {}, found, s_.registration.threads);
  const double gate = s_.gate_sigmas * sigma_mm_;
  for (const ClosestPoint& cp : found) {
    if (!cp.found() || (cp.on_boundary && s_.registration.reject_boundary)) continue;
    if (!(std::abs(cp.signed_distance - s_.registration.tip_radius_mm) <= gate)) continue;
    const Vec6 j = pointJacobian(cp.point, cp.gradient, patches_.centre_mm);
    sum_ += j * j.transpose();
    sum_new_ += j * j.transpose();
    ++informative_;
    const int patch = patches_.patch_of_triangle[static_cast<std::size_t>(cp.triangle)];
    if (patch >= 0) ++on_patch_[static_cast<std::size_t>(patch)];
  }
  // The registration's robust weights and trimming keep less than every
  // point's information: new points count with the same efficiency.
  info_ = info_registered_ + efficiency_ * independent_ * sum_new_ / (sigma_mm_ * sigma_mm_);
}

void SweepGuide::add(const std::vector<Eigen::Vector3d>& points_reference) {
  const std::size_t first = points_.size();
  points_.insert(points_.end(), points_reference.begin(), points_reference.end());
  accumulate(first);
}

void SweepGuide::reregister() {
  ++registrations_;
  registered_points_ = points_.size();
  if (points_.size() < 6) {
    registered_ = false;
    failure_ = "fewer than 6 sweep points";
    return;
  }
  const SurfaceRegistrationResult r = registerSurface(mesh_, points_, T_.matrix(), s_.registration);
  sum_.setZero();
  sum_new_.setZero();
  info_registered_.setZero();
  informative_ = 0;
  std::fill(on_patch_.begin(), on_patch_.end(), 0);
  efficiency_ = 1.0;
  if (r.failure.empty()) {
    T_ = Eigen::Isometry3d(r.model_from_reference);
    sigma_mm_ = std::max(r.robust_scale_mm, s_.registration.min_scale_mm);
    independent_ = r.points_used > 0 ? r.effective_points / static_cast<double>(r.points_used) : 1.0;
    registered_ = true;
    failure_.clear();
    accumulate(0);
    // The registration's information about its centroid c_r, moved to the
    // patches' centre c: t_r = t_c − [c_r − c]× ω.
    Mat6 a = Mat6::Identity();
    a.bottomLeftCorner<3, 3>() = -skewOf(r.centroid_model_mm - patches_.centre_mm);
    info_registered_ = a.transpose() * r.covariance_at_centroid.ldlt().solve(Mat6::Identity()) * a;
    const double unit = (independent_ * sum_ / (sigma_mm_ * sigma_mm_)).trace();
    efficiency_ = unit > 0.0 ? std::clamp(info_registered_.trace() / unit, 1e-3, 1.0) : 1.0;
    sum_new_.setZero();
    info_ = info_registered_;
  } else {
    registered_ = false;
    failure_ = r.failure;
    accumulate(0);
  }
}

std::vector<TargetPrediction> SweepGuide::predict(const Mat6& h) const {
  const Mat6 c = (h + prior()).ldlt().solve(Mat6::Identity());
  std::vector<TargetPrediction> out;
  for (const auto& [name, r] : targets_) {
    Eigen::Matrix<double, 3, 6> jr;
    jr.leftCols<3>() = -skewOf(r - patches_.centre_mm);
    jr.rightCols<3>() = Eigen::Matrix3d::Identity();
    out.push_back({name, r, std::sqrt(std::max(0.0, (jr * c * jr.transpose()).trace()))});
  }
  return out;
}

double SweepGuide::maxTre(const Mat6& h) const {
  double worst = 0.0;
  for (const TargetPrediction& t : predict(h)) worst = std::max(worst, t.tre_mm);
  return worst;
}

SweepGuidance SweepGuide::guidance() {
  const std::size_t n = points_.size();
  const bool due = registrations_ == 0 ? n >= static_cast<std::size_t>(std::max(6, s_.min_new_points))
                                       : n >= registered_points_ + static_cast<std::size_t>(s_.min_new_points) &&
                                             static_cast<double>(n) >=
                                                 (1.0 + s_.reregister_growth) * static_cast<double>(registered_points_);
  if (due) reregister();
  SweepGuidance g;
  const auto fill = [&] {
    g.points = n;
    g.informative = informative_;
    g.registrations = registrations_;
    g.registered = registered_;
    g.registration_failure = failure_;
    g.model_from_reference = T_.matrix();
    g.sigma_mm = sigma_mm_;
    g.independent_share = independent_;
    g.predicted_tre = predict(info_);
    g.max_tre_mm = 0.0;
    for (const TargetPrediction& t : g.predicted_tre) g.max_tre_mm = std::max(g.max_tre_mm, t.tre_mm);
    g.weak_directions.clear();
    if (informative_ >= 6) {
      // Normalised as the registration's own: per point, rotations scaled by
      // the RMS distance of the points from the centre.
      double r2 = 0.0;
      for (const Eigen::Vector3d& p : points_) r2 += (T_ * p - patches_.centre_mm).squaredNorm();
      const double radius = std::sqrt(r2 / static_cast<double>(std::max<std::size_t>(n, 1)));
      g.weak_directions = describeWeakDirections(sum_ / static_cast<double>(informative_), patches_.centre_mm, radius,
                                                 s_.registration.weak_ratio);
    } else {
      g.weak_directions = {"every direction (fewer than 6 points on the surface)"};
    }
  };
  fill();
  if (s_.stop_tre_mm > 0.0 && g.max_tre_mm < s_.stop_tre_mm && g.weak_directions.empty() && registered_points_ != n) {
    reregister();  // never stop on an incremental estimate alone
    fill();
  }
  g.stop = s_.stop_tre_mm > 0.0 && registered_ && registered_points_ == n && g.max_tre_mm < s_.stop_tre_mm &&
           g.weak_directions.empty();
  // A patch advised while skip_after_visits visits' worth of points went
  // elsewhere, none to it, is out of reach.
  if (advised_ >= 0 && s_.skip_after_visits > 0.0 && on_patch_[static_cast<std::size_t>(advised_)] <= advised_on_ &&
      static_cast<double>(n - advised_at_) >= s_.skip_after_visits * s_.visit_points)
    skipped_[static_cast<std::size_t>(advised_)] = 1;
  for (std::size_t k = 0; k < skipped_.size(); ++k)
    if (skipped_[k]) g.skipped_patches.push_back(static_cast<int>(k));
  g.points_per_patch = on_patch_;
  // The next-best patch: the visit that lowers the largest TRE most (the
  // mean breaks ties between patches that all leave one corner as it is).
  double best = std::numeric_limits<double>::infinity();
  const double per_point = independent_ / (sigma_mm_ * sigma_mm_) * s_.visit_points;
  for (std::size_t k = 0; k < patches_.patches.size(); ++k) {
    if (skipped_[k]) continue;
    const std::vector<TargetPrediction> after = predict(info_ + per_point * patches_.patches[k].information);
    double worst = 0.0, mean = 0.0;
    for (const TargetPrediction& t : after) {
      worst = std::max(worst, t.tre_mm);
      mean += t.tre_mm / static_cast<double>(after.size());
    }
    const double score = worst + 1e-3 * mean;
    if (score < best) {
      best = score;
      g.next_patch = static_cast<int>(k);
      g.next_max_tre_mm = worst;
    }
  }
  if (g.next_patch >= 0) {
    const SurfacePatch& p = patches_.patches[static_cast<std::size_t>(g.next_patch)];
    g.next_center_mm = p.center_mm;
    g.next_normal = p.normal;
  }
  if (g.next_patch != advised_) {
    advised_ = g.stop ? -1 : g.next_patch;
    advised_at_ = n;
    advised_on_ = advised_ >= 0 ? on_patch_[static_cast<std::size_t>(advised_)] : 0;
  }
  std::string worst_target;
  for (const TargetPrediction& t : g.predicted_tre)
    if (t.tre_mm >= g.max_tre_mm) worst_target = t.target;
  if (g.stop) {
    g.advice = "stop: predicted TRE below " + fixed(s_.stop_tre_mm, 2) + " mm at every target (largest " +
               fixed(g.max_tre_mm, 2) + " mm, " + worst_target + ") and no weak direction";
  } else if (g.next_patch >= 0) {
    g.advice = "sweep patch " + std::to_string(g.next_patch) + " next: around (" + fixed(g.next_center_mm, 1, ", ") +
               ") mm, facing (" + fixed(g.next_normal, 2, ", ") + "); predicted TRE " + fixed(g.max_tre_mm, 2) +
               " mm (" + worst_target + "), about " + fixed(g.next_max_tre_mm, 2) + " mm after " +
               std::to_string(s_.visit_points) + " points there";
    if (!g.skipped_patches.empty())
      g.advice += "; " + std::to_string(g.skipped_patches.size()) + " patches skipped as out of reach";
    if (!g.weak_directions.empty()) {
      g.advice += "; weak: ";
      for (std::size_t i = 0; i < g.weak_directions.size(); ++i) g.advice += (i > 0 ? "; " : "") + g.weak_directions[i];
    }
  }
  return g;
}

LandmarkGuidance guideLandmarks(const std::vector<LabeledPoint>& digitized, const std::vector<LabeledPoint>& model,
                                const LandmarkRegistrationOptions& options) {
  LandmarkGuidance g;
  std::vector<std::string> have;
  for (const LabeledPoint& d : digitized) have.push_back(normalizedLabel(d.label));
  for (const LabeledPoint& m : model) {
    if (std::find(have.begin(), have.end(), normalizedLabel(m.label)) != have.end()) {
      ++g.captured;
    } else if (g.next_label.empty()) {
      g.next_label = m.label;
      g.next_model_mm = m.position_mm;
    }
  }
  if (g.captured >= 3) {
    try {
      g.fit = registerLandmarks(digitized, model, options);
      g.registered = true;
    } catch (const RegistrationRefused& e) {
      g.refusal = e.what();
    }
  } else {
    g.refusal = std::to_string(g.captured) + " of the 3 landmarks a registration needs";
  }
  if (g.registered) {
    g.max_tre_mm = 0.0;
    for (const TargetTre& t : g.fit.predicted_tre) g.max_tre_mm = std::max(g.max_tre_mm, t.tre_with_tip_offset_mm);
    std::vector<const LandmarkResidual*> flagged;
    for (const LandmarkResidual& r : g.fit.per_landmark)
      if (r.flagged) flagged.push_back(&r);
    std::sort(flagged.begin(), flagged.end(),
              [](const LandmarkResidual* a, const LandmarkResidual* b) { return a->loo_p_value < b->loo_p_value; });
    for (const LandmarkResidual* r : flagged) {
      g.retouch.push_back(r->label);
      g.messages.push_back("touch " + r->label + " again: it is " + fixed(r->loo_error_mm, 1) +
                           " mm off the others (leave-one-out, p = " + fixed(r->loo_p_value, 4) + ")");
    }
  }
  if (!g.next_label.empty())
    g.messages.push_back("touch " + g.next_label + " next: at (" + fixed(g.next_model_mm, 1, ", ") +
                         ") mm on the model");
  else if (!model.empty())
    g.messages.emplace_back("every landmark is captured");
  if (g.registered)
    g.messages.push_back("provisional registration of " + std::to_string(g.fit.count) + " landmarks: FRE " +
                         fixed(g.fit.fre_rms_mm, 2) + " mm RMS, predicted TRE up to " + fixed(g.max_tre_mm, 2) + " mm");
  return g;
}

}  // namespace pivotal::pipeline
