// Paired-point registration and its accuracy report. Equations cited from
// J. M. Fitzpatrick, J. B. West, C. R. Maurer, "Predicting error in rigid-body
// point-based registration", IEEE TMI 17(5), 1998 (FWM).

#include "pivotal/register/landmark_registration.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/fisher_f.hpp>
#include <cctype>
#include <cmath>
#include <map>
#include <sstream>

#include "pivotal/cal/numbers.h"

namespace pivotal::pipeline {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kMaxCoordinateMm = 1e7;  // beyond this, squares lose the precision the fit needs

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Vector3d centroidOf(const std::vector<Eigen::Vector3d>& p) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& x : p) c += x;
  return p.empty() ? c : Eigen::Vector3d(c / static_cast<double>(p.size()));
}

// Σ (|x|² I − x xᵀ) over the centred points: the rotational information (FWM's
// N f_k² on its diagonal in principal axes).
Eigen::Matrix3d rotationalMoment(const std::vector<Eigen::Vector3d>& p, const Eigen::Vector3d& c) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  for (const auto& x : p) {
    const Eigen::Vector3d d = x - c;
    m += d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose();
  }
  return m;
}

struct Fit {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();
  double scale = 1.0;
  double sum_sq = 0.0;  // Σ residual²
};

Fit solve(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst, bool scale) {
  const auto n = static_cast<Eigen::Index>(src.size());
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    a.col(i) = src[static_cast<std::size_t>(i)];
    b.col(i) = dst[static_cast<std::size_t>(i)];
  }
  Fit f;
  // Umeyama 1991: least squares with det(R) = +1 enforced (no reflection).
  f.transform = Eigen::umeyama(a, b, scale);
  f.scale = scale ? std::cbrt(f.transform.topLeftCorner<3, 3>().determinant()) : 1.0;
  for (Eigen::Index i = 0; i < n; ++i)
    f.sum_sq +=
        ((f.transform.topLeftCorner<3, 3>() * a.col(i) + f.transform.block<3, 1>(0, 3)) - b.col(i)).squaredNorm();
  return f;
}

Eigen::Vector3d apply(const Eigen::Matrix4d& t, const Eigen::Vector3d& x) {
  return t.topLeftCorner<3, 3>() * x + t.block<3, 1>(0, 3);
}

// FWM eq. 10: <FRE²> ≈ (1 − 2/N) FLE² for the rigid 3D case, i.e. the sum of
// squared residuals over σ² (σ² = FLE²/3 per axis) is χ² with 3N − 6 dof
// (3N − 7 with scale). Returns FLE².
double fleSquaredFromFre(double sum_sq, int dof) { return dof > 0 ? 3.0 * sum_sq / dof : kNaN; }

}  // namespace

std::string normalizedLabel(const std::string& label) {
  std::size_t a = 0, b = label.size();
  while (a < b && std::isspace(static_cast<unsigned char>(label[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(label[b - 1]))) --b;
  std::string out = label.substr(a, b - a);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

double lineSpreadRatio(const std::vector<Eigen::Vector3d>& points) {
  const Eigen::Vector3d c = centroidOf(points);
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (const auto& x : points) s += (x - c) * (x - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(s);
  const Eigen::Vector3d l = eig.eigenvalues().cwiseMax(0.0);  // ascending
  if (!(l[2] > 0.0)) return 0.0;
  return std::sqrt((l[0] + l[1]) / l[2]);
}

double predictedTre(const std::vector<Eigen::Vector3d>& model_points, const Eigen::Vector3d& target, double fle_mm,
                    bool with_scale) {
  const auto n = static_cast<double>(model_points.size());
  const Eigen::Vector3d c = centroidOf(model_points);
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (const auto& x : model_points) s += (x - c) * (x - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(s);
  const Eigen::Vector3d r = target - c;
  double sum = 0.0;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d u = eig.eigenvectors().col(k);
    double f2 = 0.0;  // mean squared distance of the landmarks from axis k
    for (const auto& x : model_points) f2 += (x - c).squaredNorm() - std::pow((x - c).dot(u), 2);
    f2 /= n;
    const double d2 = r.squaredNorm() - std::pow(r.dot(u), 2);
    if (d2 > 0.0) sum += f2 > 0.0 ? d2 / f2 : std::numeric_limits<double>::infinity();
  }
  double tre2 = fle_mm * fle_mm / n * (1.0 + sum / 3.0);  // FWM eq. 46
  if (with_scale) {
    double spread = 0.0;
    for (const auto& x : model_points) spread += (x - c).squaredNorm();
    tre2 += fle_mm * fle_mm / 3.0 * r.squaredNorm() / spread;
  }
  return std::sqrt(tre2);
}

Eigen::Vector3d LandmarkRegistrationResult::rotationSdRad() const {
  return covariance.topLeftCorner<3, 3>().diagonal().cwiseMax(0.0).cwiseSqrt();
}
Eigen::Vector3d LandmarkRegistrationResult::translationSdMm() const {
  return covariance.bottomRightCorner<3, 3>().diagonal().cwiseMax(0.0).cwiseSqrt();
}

namespace {

// Label → index, refusing empty, duplicate (after normalizedLabel) or
// non-finite landmarks on one side.
std::map<std::string, std::size_t> labelIndex(const std::vector<LabeledPoint>& pts, const char* side) {
  std::map<std::string, std::size_t> map;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::string key = normalizedLabel(pts[i].label);
    if (key.empty())
      throw RegistrationRefused(std::string(side) + " landmark " + std::to_string(i + 1) +
                                " has no label (landmarks are matched by label)");
    if (!pts[i].position_mm.allFinite())
      throw RegistrationRefused(std::string(side) + " landmark '" + pts[i].label + "' has no finite position");
    if (pts[i].position_mm.cwiseAbs().maxCoeff() > kMaxCoordinateMm)
      throw RegistrationRefused(std::string(side) + " landmark '" + pts[i].label +
                                "' lies more than 10 km from the origin: check the units");
    if (!map.emplace(key, i).second)
      throw RegistrationRefused(std::string("duplicate ") + side + " label '" + pts[i].label +
                                "' (labels are compared without case and surrounding spaces)");
  }
  return map;
}

// The landmarks matched by label, in the model file's order.
struct Matches {
  std::vector<Eigen::Vector3d> src, dst;  // digitized (reference frame), model
  std::vector<double> uncertainty_mm;     // the digitized landmarks' own, where known
  std::vector<double> systematic_mm;      // their tip-offset part, where known
};

// Pairs the landmarks by label; fills r's per_landmark, matched and unmatched lists.
Matches matchByLabel(const std::vector<LabeledPoint>& digitized, const std::vector<LabeledPoint>& model,
                     LandmarkRegistrationResult& r) {
  const auto dig_index = labelIndex(digitized, "digitized");
  labelIndex(model, "model");
  Matches m;
  for (const LabeledPoint& mp : model) {
    const auto it = dig_index.find(normalizedLabel(mp.label));
    if (it == dig_index.end()) {
      r.unmatched_model.push_back(mp.label);
      continue;
    }
    const LabeledPoint& d = digitized[it->second];
    m.src.push_back(d.position_mm);
    m.dst.push_back(mp.position_mm);
    r.matched.push_back(mp.label);
    r.per_landmark.push_back({mp.label, d.position_mm, mp.position_mm});
    if (std::isfinite(d.uncertainty_mm)) m.uncertainty_mm.push_back(d.uncertainty_mm);
    if (std::isfinite(d.systematic_uncertainty_mm)) m.systematic_mm.push_back(d.systematic_uncertainty_mm);
  }
  std::map<std::string, bool> in_model;
  for (const LabeledPoint& mp : model) in_model[normalizedLabel(mp.label)] = true;
  for (const LabeledPoint& d : digitized)
    if (in_model.count(normalizedLabel(d.label)) == 0) r.unmatched_digitized.push_back(d.label);
  r.count = m.src.size();
  return m;
}

// Refuses fewer than three matches and (nearly) collinear sets; warns when nearly so.
void requireWellPosed(const Matches& m, const LandmarkRegistrationOptions& options, LandmarkRegistrationResult& r) {
  const std::size_t n = m.src.size();
  if (n < 3)
    throw RegistrationRefused(std::to_string(n) + " landmark label" + (n == 1 ? "" : "s") +
                              " matched between the digitized and the model landmarks; at least 3 are needed" +
                              (r.unmatched_model.empty() && r.unmatched_digitized.empty()
                                   ? std::string()
                                   : " (check the labels: " + std::to_string(r.unmatched_digitized.size()) +
                                         " digitized and " + std::to_string(r.unmatched_model.size()) +
                                         " model labels have no partner)"));
  const double spread_model = lineSpreadRatio(m.dst), spread_dig = lineSpreadRatio(m.src);
  r.line_spread_ratio = std::min(spread_model, spread_dig);
  if (r.line_spread_ratio < options.collinearity_threshold)
    throw RegistrationRefused("the " + std::string(spread_model <= spread_dig ? "model" : "digitized") +
                              " landmarks are " + (r.line_spread_ratio < 1e-9 ? "collinear" : "nearly collinear") +
                              ": line_spread_ratio " + significant(r.line_spread_ratio, 3) +
                              " is below collinearity_threshold " + significant(options.collinearity_threshold, 3) +
                              " (RMS distance from their best-fit line over RMS spread along it); the rotation about "
                              "that line is not determined: add a landmark away from the line");
  if (r.line_spread_ratio < options.collinearity_warning)
    r.warnings.push_back("landmarks nearly collinear (line_spread_ratio " + significant(r.line_spread_ratio, 3) +
                         " < " + significant(options.collinearity_warning, 3) +
                         "): the rotation about their line is weak; see transform_sd");
}

// The transform, each landmark's registered position and residual, FRE.
Fit fitAndResiduals(const Matches& m, bool scale, LandmarkRegistrationResult& r) {
  const std::size_t n = m.src.size();
  const Fit fit = solve(m.src, m.dst, scale);
  r.model_from_reference = fit.transform;
  r.scale = fit.scale;
  double max_res = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    LandmarkResidual& l = r.per_landmark[i];
    l.registered_mm = apply(fit.transform, m.src[i]);
    l.residual_mm = (l.registered_mm - m.dst[i]).norm();
    max_res = std::max(max_res, l.residual_mm);
  }
  r.fre_rms_mm = std::sqrt(fit.sum_sq / static_cast<double>(n));
  r.fre_max_mm = max_res;
  return fit;
}

// FLE: given, or from FRE (FWM eq. 10) with a χ² interval on 3N − 6 dof.
void estimateFle(const Fit& fit, std::size_t n, bool scale, const LandmarkRegistrationOptions& options,
                 LandmarkRegistrationResult& r) {
  r.fle_dof = static_cast<int>(3 * n) - (scale ? 7 : 6);
  r.fle_estimated = std::isnan(options.fle_mm);
  if (r.fle_estimated) {
    r.fle_mm = std::sqrt(fleSquaredFromFre(fit.sum_sq, r.fle_dof));
    const boost::math::chi_squared chi(r.fle_dof);
    const double lo_q = boost::math::quantile(chi, (1.0 - options.confidence_level) / 2.0);
    const double hi_q = boost::math::quantile(chi, (1.0 + options.confidence_level) / 2.0);
    r.fle_ci_low_mm = std::sqrt(3.0 * fit.sum_sq / hi_q);
    r.fle_ci_high_mm = std::sqrt(3.0 * fit.sum_sq / lo_q);
    if (n < 6)
      r.warnings.push_back("FLE estimated from only " + std::to_string(n) + " landmarks (" + std::to_string(r.fle_dof) +
                           " degrees of freedom): its " + significant(100 * options.confidence_level, 2) +
                           "% interval is " + significant(r.fle_ci_low_mm, 3) + " to " +
                           significant(r.fle_ci_high_mm, 3) + " mm");
  } else {
    r.fle_mm = options.fle_mm;
    r.fle_ci_low_mm = r.fle_ci_high_mm = kNaN;
  }
}

// Linearised paired-point problem about the model centroid c, with
// x_i = m_i − c and σ² = FLE²/3 per axis: δ(x) = ω × x + δt_c (+ δs x).
// ω, δt_c and δs decorrelate for centred points: Cov(ω) = σ² (Σ|x|²I − xxᵀ)⁻¹,
// Cov(δt_c) = σ²/N I, Var(δs) = σ²/Σ|x|². The matrix's own translation is
// δt = δt_c + ω × (t − c) + δs (t − c).
void transformCovariance(const std::vector<Eigen::Vector3d>& dst, const Fit& fit, bool scale,
                         LandmarkRegistrationResult& r) {
  const std::size_t n = dst.size();
  const double sigma2 = r.fle_mm * r.fle_mm / 3.0;
  const Eigen::Vector3d c = centroidOf(dst);
  r.centroid_mm = c;
  const Eigen::Matrix3d moment = rotationalMoment(dst, c);
  double spread = 0.0;
  for (const auto& x : dst) spread += (x - c).squaredNorm();
  Eigen::Matrix<double, 7, 7> cov_c = Eigen::Matrix<double, 7, 7>::Zero();
  cov_c.topLeftCorner<3, 3>() = sigma2 * moment.inverse();
  cov_c.block<3, 3>(3, 3) = sigma2 / static_cast<double>(n) * Eigen::Matrix3d::Identity();
  cov_c(6, 6) = scale ? sigma2 / spread : 0.0;
  const Eigen::Vector3d lever = fit.transform.block<3, 1>(0, 3) - c;
  Eigen::Matrix<double, 6, 7> a = Eigen::Matrix<double, 6, 7>::Zero();
  a.topLeftCorner<3, 3>().setIdentity();
  a.block<3, 3>(3, 0) = -skew(lever);  // ω × lever = −lever × ω
  a.block<3, 3>(3, 3).setIdentity();
  a.block<3, 1>(3, 6) = lever;
  r.covariance = a * cov_c * a.transpose();
  r.translation_sd_at_centroid_mm = cov_c.block<3, 3>(3, 3).diagonal().cwiseSqrt();
  r.scale_sd = std::sqrt(cov_c(6, 6)) * r.scale;
}

// Tip offset: an error δp of the calibrated tip moves every landmark by
// R_i δp, the same vector when the pointer is held alike; a common shift
// passes whole into the registration's translation, so every target moves
// by it. Its RMS size sqrt(trace Σ_p) is reported apart from FWM's random part.
// Also the RMS of the digitized landmarks' own uncertainty.
void tipOffsetError(const Matches& m, const LandmarkRegistrationOptions& options, LandmarkRegistrationResult& r) {
  if (options.tip_offset_covariance_mm2.trace() > 0.0)
    r.tip_offset_tre_mm = std::sqrt(options.tip_offset_covariance_mm2.trace());
  else if (options.tip_offset_sd_mm > 0.0)
    r.tip_offset_tre_mm = options.tip_offset_sd_mm;
  else if (!m.systematic_mm.empty()) {
    double s2 = 0.0;
    for (const double v : m.systematic_mm) s2 += v * v;
    r.tip_offset_tre_mm = std::sqrt(s2 / static_cast<double>(m.systematic_mm.size()));
  }
  if (!m.uncertainty_mm.empty()) {
    double s2 = 0.0;
    for (const double v : m.uncertainty_mm) s2 += v * v;
    r.digitized_uncertainty_rms_mm = std::sqrt(s2 / static_cast<double>(m.uncertainty_mm.size()));
  }
}

// Predicted TRE (FWM eq. 46) at the targets (default: the landmarks' centroid).
void predictAtTargets(const std::vector<Eigen::Vector3d>& dst, bool scale, const LandmarkRegistrationOptions& options,
                      LandmarkRegistrationResult& r) {
  std::vector<std::pair<std::string, Eigen::Vector3d>> targets = options.targets;
  if (targets.empty()) targets.emplace_back("landmark centroid", r.centroid_mm);
  for (const auto& t : targets) {
    TargetTre tt{t.first, t.second, predictedTre(dst, t.second, r.fle_mm, scale), 0.0};
    tt.tre_with_tip_offset_mm = std::hypot(tt.tre_mm, r.tip_offset_tre_mm);
    r.predicted_tre.push_back(tt);
  }
}

// Leave-one-out: register without landmark k, measure it. Under the model
// its error e_k has E|e_k|² = FLE² + TRE₋ₖ²(m_k) and is independent of the
// other landmarks' residuals, so score = |e_k|² / (FLE₋ₖ² + TRE₋ₖ²) is
// F(3, dof₋ₖ) (FLE estimated without k), or χ²₃/3 (FLE given). Returns the
// flagged landmarks, described.
std::vector<std::string> leaveOneOut(const Matches& m, bool scale, const LandmarkRegistrationOptions& options,
                                     LandmarkRegistrationResult& r) {
  const std::size_t n = m.src.size();
  std::vector<std::string> flagged;
  if (n < 4) return flagged;
  const double alpha = options.loo_alpha / static_cast<double>(n);
  for (std::size_t k = 0; k < n; ++k) {
    std::vector<Eigen::Vector3d> s2, d2;
    for (std::size_t i = 0; i < n; ++i)
      if (i != k) {
        s2.push_back(m.src[i]);
        d2.push_back(m.dst[i]);
      }
    if (std::min(lineSpreadRatio(s2), lineSpreadRatio(d2)) < options.collinearity_threshold) continue;
    const Fit f = solve(s2, d2, scale);
    LandmarkResidual& l = r.per_landmark[k];
    l.loo_error_mm = (apply(f.transform, m.src[k]) - m.dst[k]).norm();
    const int dof = static_cast<int>(3 * (n - 1)) - (scale ? 7 : 6);
    const double fle2 = r.fle_estimated ? fleSquaredFromFre(f.sum_sq, dof) : r.fle_mm * r.fle_mm;
    const double tre = predictedTre(d2, m.dst[k], std::sqrt(fle2), scale);
    const double denom = fle2 + tre * tre;
    // Exact data (no noise at all) has no scale to compare with.
    if (!(denom > 1e-18) && l.loo_error_mm < 1e-6) continue;
    l.loo_score = l.loo_error_mm * l.loo_error_mm / std::max(denom, 1e-300);
    if (!std::isfinite(l.loo_score)) continue;
    if (r.fle_estimated)
      l.loo_p_value = boost::math::cdf(boost::math::complement(boost::math::fisher_f(3, dof), l.loo_score));
    else
      l.loo_p_value = boost::math::cdf(boost::math::complement(boost::math::chi_squared(3), 3.0 * l.loo_score));
    l.flagged = l.loo_p_value < alpha && l.loo_error_mm > 1e-6;
    if (l.flagged) flagged.push_back(l.label + " (leave-one-out error " + significant(l.loo_error_mm, 3) + " mm)");
  }
  return flagged;
}

// The warnings that need the whole result: outlying landmarks, an FLE above
// the landmarks' own noise, a scale far from 1, unmatched labels.
void finalWarnings(const std::vector<std::string>& flagged, bool scale, LandmarkRegistrationResult& r) {
  if (!flagged.empty()) {
    std::string w = "landmark" + std::string(flagged.size() > 1 ? "s" : "") + " standing out in leave-one-out: ";
    for (std::size_t i = 0; i < flagged.size(); ++i) w += (i ? ", " : "") + flagged[i];
    r.warnings.push_back(w + "; check its label and placement (FRE, FLE and TRE include it)");
  }
  if (r.fle_estimated && std::isfinite(r.digitized_uncertainty_rms_mm) && r.digitized_uncertainty_rms_mm > 0.0 &&
      r.fle_ci_low_mm > 3.0 * r.digitized_uncertainty_rms_mm)
    r.warnings.push_back(
        "FLE " + significant(r.fle_mm, 3) + " mm is well above the digitized landmarks' own uncertainty (" +
        significant(r.digitized_uncertainty_rms_mm, 3) +
        " mm RMS): the model landmarks, or where they were touched, disagree beyond the tracker's noise");
  if (scale && std::abs(r.scale - 1.0) > 0.02)
    r.warnings.push_back("scale " + significant(r.scale, 5) +
                         " differs from 1 by more than 2%: check the units of both files");
  if (!r.unmatched_digitized.empty())
    r.warnings.push_back(std::to_string(r.unmatched_digitized.size()) + " digitized landmark(s) without a model label");
  if (!r.unmatched_model.empty())
    r.warnings.push_back(std::to_string(r.unmatched_model.size()) + " model landmark(s) not digitized");
}

}  // namespace

LandmarkRegistrationResult registerLandmarks(const std::vector<LabeledPoint>& digitized_in_reference,
                                             const std::vector<LabeledPoint>& model,
                                             const LandmarkRegistrationOptions& options) {
  if (!(options.collinearity_threshold >= 0.0)) throw std::invalid_argument("collinearity_threshold must be >= 0");
  if (!std::isnan(options.fle_mm) && !(options.fle_mm > 0.0 && std::isfinite(options.fle_mm)))
    throw std::invalid_argument("fle_mm must be a positive number (or left out to estimate it)");
  if (!(options.confidence_level > 0.0 && options.confidence_level < 1.0))
    throw std::invalid_argument("confidence_level must lie in (0, 1)");

  LandmarkRegistrationResult r;
  const Matches m = matchByLabel(digitized_in_reference, model, r);
  requireWellPosed(m, options, r);
  const bool scale = options.allow_scale;
  const Fit fit = fitAndResiduals(m, scale, r);
  estimateFle(fit, m.src.size(), scale, options, r);
  transformCovariance(m.dst, fit, scale, r);
  tipOffsetError(m, options, r);
  predictAtTargets(m.dst, scale, options, r);
  finalWarnings(leaveOneOut(m, scale, options, r), scale, r);
  return r;
}

OutlierExclusion registerLandmarksExcludingOutliers(const std::vector<LabeledPoint>& digitized_in_reference,
                                                    const std::vector<LabeledPoint>& model,
                                                    const LandmarkRegistrationOptions& options) {
  OutlierExclusion out;
  out.all = registerLandmarks(digitized_in_reference, model, options);
  out.kept = out.all;
  std::vector<LabeledPoint> digitized = digitized_in_reference;
  while (out.kept.count > 3) {
    const LandmarkResidual* worst = nullptr;
    for (const LandmarkResidual& l : out.kept.per_landmark)
      if (l.flagged && (worst == nullptr || l.loo_p_value < worst->loo_p_value)) worst = &l;
    if (worst == nullptr) break;
    out.excluded.push_back({worst->label, worst->loo_error_mm, worst->loo_p_value});
    const std::string key = normalizedLabel(worst->label);
    digitized.erase(std::remove_if(digitized.begin(), digitized.end(),
                                   [&](const LabeledPoint& p) { return normalizedLabel(p.label) == key; }),
                    digitized.end());
    out.kept = registerLandmarks(digitized, model, options);
  }
  for (const LandmarkExclusion& e : out.excluded)
    out.kept.warnings.push_back("landmark " + e.label + " excluded as an outlier (leave-one-out error " +
                                significant(e.loo_error_mm, 3) + " mm, p = " + significant(e.loo_p_value, 2) +
                                "); the registration with it is reported beside this one");
  if (!out.excluded.empty() && out.kept.count == 3)
    out.kept.warnings.push_back("only 3 landmarks are left after the exclusions: no leave-one-out check remains");
  return out;
}

}  // namespace pivotal::pipeline
