// The comparison with the simulator's truth: the stages' results in memory
// against the truth files (JSON inputs the simulator wrote), and truth.json.
#include "pivotal/report/truth_compare.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pivotal/cal/numbers.h"
#include "pivotal/io/json_util.h"

namespace pivotal::pipeline {
namespace {

using json = nlohmann::ordered_json;

// Readers of the truth files' values (the simulator's keys). A truth file is
// an input: whatever its shape (a key missing, null, of another type), they
// give NaN or nothing, never an exception.
json field(const json& j, const char* key) {
  if (!j.is_object()) return nullptr;
  const auto it = j.find(key);
  return it == j.end() ? json() : *it;
}

json arrayField(const json& j, const char* key) {
  json a = field(j, key);
  return a.is_array() ? a : json::array();
}

std::string textField(const json& j, const char* key) {
  const json t = field(j, key);
  return t.is_string() ? t.get<std::string>() : std::string();
}

double number(const json& n) { return n.is_number() ? n.get<double>() : std::nan(""); }

std::vector<long long> frames(const json& j, const char* key) {
  std::vector<long long> out;
  for (const json& f : arrayField(j, key))
    if (f.is_number_integer()) out.push_back(f.get<long long>());
  return out;
}

Eigen::Vector3d vec(const json& a) {
  if (!a.is_array() || a.size() != 3) return Eigen::Vector3d::Constant(std::nan(""));
  return {number(a[0]), number(a[1]), number(a[2])};
}

Eigen::Matrix4d matrix4(const json& m) {
  Eigen::Matrix4d out = Eigen::Matrix4d::Constant(std::nan(""));
  if (!m.is_array() || m.size() != 4) return out;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      if (m[r].is_array() && m[r].size() == 4) out(r, c) = number(m[r][c]);
  return out;
}

double rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / static_cast<double>(v.size()));
}

// A true error is consistent with its 1σ estimate (sqrt of the covariance's
// trace, the RMS 3D error) when it is within 3 of them, plus a floor for the
// simulator's own rounding (kTruthTolerance says it in words).
constexpr double kSigmas = 3.0;
constexpr double kFloorMm = 0.05;

CalibrationTruth calibrationTruth(const std::string& truth_file, const CalibrationRun* run, bool& ok) {
  const json truth = io::loadJsonOrNull(truth_file);
  CalibrationTruth c;
  c.truth_file = truth_file;
  if (!truth.is_object() || run == nullptr || !run->result.solved) {
    ok = false;
    return c;
  }
  c.available = true;
  const cal::PivotResult& r = run->result;
  const Eigen::Vector3d pt = vec(field(truth, "tip_offset_mm")), qt = vec(field(truth, "pivot_point_mm"));
  c.tip_offset_error_mm = (r.tip_offset_mm - pt).norm();
  c.tip_offset_estimated_sd_mm = r.tip_offset_sd_mm.norm();
  c.pivot_point_error_mm = (r.pivot_point_mm - qt).norm();
  c.pivot_point_estimated_sd_mm = r.pivot_point_sd_mm.norm();
  std::map<long long, bool> inlier;  // by frame index
  for (std::size_t i = 0; i < run->samples.size(); ++i)
    inlier[run->samples[i].index] = i < r.inlier.size() && r.inlier[i] != 0;
  const std::vector<long long> out_frames = frames(truth, "outlier_frames");
  const std::vector<long long> bad_frames = frames(truth, "invalid_frames");
  for (long long f : out_frames) {
    ++c.outliers_true;
    if (inlier.count(f) != 0 && !inlier[f]) ++c.outliers_rejected;
  }
  for (const auto& [index, in] : inlier) {
    const bool is_outlier = std::find(out_frames.begin(), out_frames.end(), index) != out_frames.end();
    const bool is_invalid = std::find(bad_frames.begin(), bad_frames.end(), index) != bad_frames.end();
    if (!in && !is_outlier && !is_invalid) ++c.inliers_rejected;
  }
  c.within_tolerance = c.tip_offset_error_mm <= kSigmas * c.tip_offset_estimated_sd_mm + kFloorMm &&
                       c.pivot_point_error_mm <= kSigmas * c.pivot_point_estimated_sd_mm + kFloorMm;
  ok = ok && c.within_tolerance;
  return c;
}

// Each digitized landmark against the true ball centre of its label.
LandmarksTruth landmarkTruth(const json& truth, const DigitizeRun* run, bool& ok) {
  LandmarksTruth t;
  const json true_landmarks = arrayField(truth, "landmarks");
  std::vector<double> errors, sds;
  bool within = run != nullptr;
  if (run != nullptr) {
    for (const Landmark& l : run->landmarks.landmarks) {
      for (const auto& tl : true_landmarks) {
        if (textField(tl, "label") != l.label) continue;
        const double e = (l.position_mm - vec(field(tl, "tip_center_reference_mm"))).norm();
        const double sd = l.uncertainty_mm;
        const bool w = e <= kSigmas * sd + kFloorMm;
        within = within && w;
        t.landmarks.push_back({l.label, e, sd, w});
        errors.push_back(e);
        sds.push_back(sd);
      }
    }
  }
  t.expected = true_landmarks.size();
  t.matched = errors.size();
  if (t.matched != t.expected) within = false;
  t.rms_error_mm = rms(errors);
  t.rms_estimated_sd_mm = rms(sds);
  t.within_tolerance = within;
  ok = ok && within;
  return t;
}

// Each sweep point against the simulated ball centre of its frame.
SweepTruth sweepTruth(const json& truth, const DigitizeRun* run) {
  std::map<long long, Eigen::Vector3d> centre;
  for (const auto& r : arrayField(field(truth, "sweep_contacts"), "rows"))
    if (r.is_array() && r.size() >= 7 && r[0].is_number_integer())
      centre[r[0].get<long long>()] = {number(r[4]), number(r[5]), number(r[6])};
  std::vector<double> errors;
  if (run != nullptr) {
    for (const io::CloudPoint& p : run->sweep.points) {
      const auto it = centre.find(p.frame);
      if (it != centre.end()) errors.push_back((storedPosition(p) - it->second).norm());
    }
  }
  std::sort(errors.begin(), errors.end());
  SweepTruth s;
  s.points_compared = errors.size();
  s.rms_error_mm = rms(errors);
  s.p95_error_mm = errors.empty() ? 0.0 : errors[std::min(errors.size() - 1, errors.size() * 95 / 100)];
  s.max_error_mm = errors.empty() ? 0.0 : errors.back();
  return s;
}

// The registration against the true model_from_reference: rotation and
// translation errors, and the true target error at each true landmark. A
// refused registration has no transform: its errors are NaN.
RegistrationTruth registrationTruth(const json& truth, const RegisterRun& run) {
  const Eigen::Matrix4d est = run.solved ? run.model_from_reference : Eigen::Matrix4d::Constant(std::nan(""));
  const Eigen::Matrix4d tru = matrix4(field(truth, "model_from_reference"));
  const Eigen::Matrix3d dr = est.topLeftCorner<3, 3>() * tru.topLeftCorner<3, 3>().transpose();
  const double cos_angle = std::clamp((dr.trace() - 1.0) / 2.0, -1.0, 1.0);
  RegistrationTruth g;
  g.rotation_error_deg = std::acos(cos_angle) * 180.0 / kPi;
  g.translation_error_mm = (est.topRightCorner<3, 1>() - tru.topRightCorner<3, 1>()).norm();
  std::vector<double> errs;
  for (const auto& t : arrayField(truth, "landmarks")) {
    const Eigen::Vector3d x = vec(field(t, "reference_mm"));
    const Eigen::Vector3d e = est.topLeftCorner<3, 3>() * x + est.topRightCorner<3, 1>();
    const Eigen::Vector3d y = tru.topLeftCorner<3, 3>() * x + tru.topRightCorner<3, 1>();
    g.true_tre.push_back({textField(t, "label"), (e - y).norm()});
    errs.push_back((e - y).norm());
  }
  if (!errs.empty()) g.true_tre_rms_mm = rms(errs);
  return g;
}

json calibrationJson(const CalibrationTruth& c) {
  json j;
  j["truth_file"] = c.truth_file;
  j["available"] = c.available;
  if (!c.available) return j;
  j["tip_offset_error_mm"] = c.tip_offset_error_mm;
  j["tip_offset_estimated_sd_mm"] = c.tip_offset_estimated_sd_mm;
  j["pivot_point_error_mm"] = c.pivot_point_error_mm;
  j["pivot_point_estimated_sd_mm"] = c.pivot_point_estimated_sd_mm;
  j["outliers_true"] = c.outliers_true;
  j["outliers_rejected"] = c.outliers_rejected;
  j["inliers_rejected"] = c.inliers_rejected;
  j["within_tolerance"] = c.within_tolerance;
  return j;
}

json sessionJson(const SessionTruth& s) {
  json j;
  if (!s.available) {
    j["truth_file"] = s.truth_file;
    j["available"] = false;
    return j;
  }
  if (s.landmarks) {
    const LandmarksTruth& t = *s.landmarks;
    json rows = json::array();
    for (const LandmarkTruth& l : t.landmarks)
      rows.push_back({{"label", l.label},
                      {"error_mm", l.error_mm},
                      {"estimated_sd_mm", l.estimated_sd_mm},
                      {"within_tolerance", l.within_tolerance}});
    j["landmarks"] = rows;
    j["landmarks_matched"] = t.matched;
    j["landmarks_true"] = t.expected;
    j["rms_error_mm"] = t.rms_error_mm;
    j["rms_estimated_sd_mm"] = t.rms_estimated_sd_mm;
    j["within_tolerance"] = t.within_tolerance;
  }
  if (s.sweep) {
    j["points_compared"] = s.sweep->points_compared;
    j["rms_error_mm"] = s.sweep->rms_error_mm;
    j["p95_error_mm"] = s.sweep->p95_error_mm;
    j["max_error_mm"] = s.sweep->max_error_mm;
  }
  j["truth_file"] = s.truth_file;
  if (s.registration) {
    const RegistrationTruth& g = *s.registration;
    json reg;
    reg["rotation_error_deg"] = g.rotation_error_deg;
    reg["translation_error_mm"] = g.translation_error_mm;
    json tre = json::array();
    for (const TargetTruth& t : g.true_tre) tre.push_back({{"target", t.target}, {"true_error_mm", t.true_error_mm}});
    reg["true_tre_mm"] = tre;
    if (g.true_tre_rms_mm) reg["true_tre_rms_mm"] = *g.true_tre_rms_mm;
    j["registration"] = reg;
  }
  return j;
}

}  // namespace

const SessionTruth* TruthComparison::session(const std::string& name) const {
  for (const SessionTruth& s : sessions)
    if (s.name == name) return &s;
  return nullptr;
}

std::optional<TruthComparison> compareWithTruth(const SubjectResults& results) {
  TruthComparison cmp;
  bool ok = true;
  bool any = false;
  if (!results.calibration_truth.empty()) {
    cmp.calibration = calibrationTruth(results.calibration_truth, results.calibration, ok);
    any = true;
  }
  for (const SessionResults& s : results.sessions) {
    if (s.truth.empty()) continue;
    any = true;
    const json truth = io::loadJsonOrNull(s.truth);
    SessionTruth st;
    st.name = s.name;
    st.truth_file = s.truth;
    // A session that did not run (its calibration was refused, ...) has
    // nothing to compare: not "0 mm from the truth".
    st.available = truth.is_object() && s.digitized != nullptr;
    if (!st.available) {
      ok = false;
    } else {
      if (s.mode == DigitizeMode::kLandmarks)
        st.landmarks = landmarkTruth(truth, s.digitized, ok);
      else
        st.sweep = sweepTruth(truth, s.digitized);
      if (s.registration != nullptr) st.registration = registrationTruth(truth, *s.registration);
    }
    cmp.sessions.push_back(st);
  }
  if (!any) return std::nullopt;
  cmp.all_within_tolerance = ok;
  return cmp;
}

std::string truthJson(const TruthComparison& cmp) {
  json j;
  if (cmp.calibration) j["calibration"] = calibrationJson(*cmp.calibration);
  json sessions = json::object();
  for (const SessionTruth& s : cmp.sessions) sessions[s.name] = sessionJson(s);
  j["sessions"] = sessions;
  j["tolerance"] = kTruthTolerance;
  j["all_within_tolerance"] = cmp.all_within_tolerance;
  return io::dumpJson(j, 2) + "\n";
}

std::string truthSummary(const TruthComparison& cmp) {
  std::vector<std::string> parts;
  std::string missing;  // truth files with nothing to compare against
  char buf[160];
  if (cmp.calibration && cmp.calibration->available) {
    std::snprintf(buf, sizeof buf, "true tip error %.3f mm (est. 1-sigma %.3f)", cmp.calibration->tip_offset_error_mm,
                  cmp.calibration->tip_offset_estimated_sd_mm);
    parts.emplace_back(buf);
  } else if (cmp.calibration) {
    missing = "calibration";
  }
  for (const SessionTruth& v : cmp.sessions) {
    const char* name = v.name.c_str();
    if (!v.available) missing += (missing.empty() ? "" : ", ") + v.name;
    if (v.registration) {
      const RegistrationTruth& reg = *v.registration;
      if (reg.true_tre_rms_mm)
        std::snprintf(buf, sizeof buf, "%s registration true TRE rms %.3f mm", name, *reg.true_tre_rms_mm);
      else
        std::snprintf(buf, sizeof buf, "%s registration true error %.3f deg, %.3f mm", name, reg.rotation_error_deg,
                      reg.translation_error_mm);
      parts.emplace_back(buf);
    }
    if (v.landmarks) {
      std::snprintf(buf, sizeof buf, "%s true rms %.3f mm (est. %.3f)", name, v.landmarks->rms_error_mm,
                    v.landmarks->rms_estimated_sd_mm);
      parts.emplace_back(buf);
    } else if (v.sweep) {
      std::snprintf(buf, sizeof buf, "%s points true rms %.3f mm", name, v.sweep->rms_error_mm);
      parts.emplace_back(buf);
    }
  }
  if (!missing.empty()) parts.push_back("no result to compare with the truth: " + missing);
  parts.emplace_back(cmp.all_within_tolerance ? "within tolerance" : "OUTSIDE tolerance");
  std::string s;
  for (const std::string& p : parts) s += (s.empty() ? "" : "; ") + p;
  return s;
}

}  // namespace pivotal::pipeline
