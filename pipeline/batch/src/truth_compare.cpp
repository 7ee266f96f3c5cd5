#include "pivotal/batch/truth_compare.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "pivotal/cal/numbers.h"
#include "pivotal/io/cloud_io.h"
#include "pivotal/io/json_util.h"

namespace pivotal::pipeline {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

json load(const fs::path& p) { return io::loadJsonOrNull(p); }

Eigen::Vector3d vec(const json& a) {
  if (!a.is_array() || a.size() != 3 || !a[0].is_number()) return Eigen::Vector3d::Constant(std::nan(""));
  return {a[0].get<double>(), a[1].get<double>(), a[2].get<double>()};
}

double rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / static_cast<double>(v.size()));
}

// A true error is consistent with its 1σ estimate (sqrt of the covariance's
// trace, the RMS 3D error) when it is within 3 of them, plus a floor for the
// simulator's own rounding.
constexpr double kSigmas = 3.0;
constexpr double kFloorMm = 0.05;

json calibrationTruth(const ToolConfig& tool, const fs::path& folder, bool& ok) {
  const json truth = load(tool.calibration_truth);
  const json rep = load(folder / "calibration" / "report.json");
  json j;
  j["truth_file"] = tool.calibration_truth;
  if (!truth.is_object() || !rep.is_object() || !rep.value("solved", false)) {
    j["available"] = false;
    ok = false;
    return j;
  }
  j["available"] = true;
  const Eigen::Vector3d p = vec(rep["tip_offset_mm"]), pt = vec(truth["tip_offset_mm"]);
  const Eigen::Vector3d q = vec(rep["pivot_point_mm"]), qt = vec(truth["pivot_point_mm"]);
  const Eigen::Vector3d psd = vec(rep["tip_offset_sd_mm"]), qsd = vec(rep["pivot_point_sd_mm"]);
  const double p_err = (p - pt).norm(), q_err = (q - qt).norm();
  j["tip_offset_error_mm"] = p_err;
  j["tip_offset_estimated_sd_mm"] = psd.norm();
  j["pivot_point_error_mm"] = q_err;
  j["pivot_point_estimated_sd_mm"] = qsd.norm();
  std::map<long long, bool> inlier;
  for (const auto& s : rep.value("samples", json::array())) inlier[s.value("index", -1LL)] = s.value("inlier", false);
  long long caught = 0, outliers = 0, false_rejections = 0;
  std::vector<long long> out_frames = truth.value("outlier_frames", std::vector<long long>{});
  std::vector<long long> bad_frames = truth.value("invalid_frames", std::vector<long long>{});
  for (long long f : out_frames) {
    ++outliers;
    if (inlier.count(f) != 0 && !inlier[f]) ++caught;
  }
  for (const auto& [index, in] : inlier) {
    const bool is_outlier = std::find(out_frames.begin(), out_frames.end(), index) != out_frames.end();
    const bool is_invalid = std::find(bad_frames.begin(), bad_frames.end(), index) != bad_frames.end();
    if (!in && !is_outlier && !is_invalid) ++false_rejections;
  }
  j["outliers_true"] = outliers;
  j["outliers_rejected"] = caught;
  j["inliers_rejected"] = false_rejections;
  const bool within = p_err <= kSigmas * psd.norm() + kFloorMm && q_err <= kSigmas * qsd.norm() + kFloorMm;
  j["within_tolerance"] = within;
  ok = ok && within;
  return j;
}

json landmarkTruth(const SessionConfig& sc, const json& truth, const fs::path& dir, bool& ok) {
  const json rep = load(dir / "report.json");
  json j;
  json rows = json::array();
  std::vector<double> errors, sds;
  bool within = rep.is_object();
  for (const auto& l : rep.value("landmarks", json::array())) {
    const std::string label = l.value("label", "");
    for (const auto& t : truth.value("landmarks", json::array())) {
      if (t.value("label", "") != label) continue;
      const double e = (vec(l["position_mm"]) - vec(t["tip_center_reference_mm"])).norm();
      const double sd = l.value("uncertainty_mm", 0.0);
      const bool w = e <= kSigmas * sd + kFloorMm;
      within = within && w;
      rows.push_back({{"label", label}, {"error_mm", e}, {"estimated_sd_mm", sd}, {"within_tolerance", w}});
      errors.push_back(e);
      sds.push_back(sd);
    }
  }
  const std::size_t expected = truth.value("landmarks", json::array()).size();
  if (errors.size() != expected) within = false;
  j["landmarks"] = rows;
  j["landmarks_matched"] = errors.size();
  j["landmarks_true"] = expected;
  j["rms_error_mm"] = rms(errors);
  j["rms_estimated_sd_mm"] = rms(sds);
  j["within_tolerance"] = within;
  (void)sc;
  ok = ok && within;
  return j;
}

json sweepTruth(const json& truth, const fs::path& dir) {
  json j;
  std::map<long long, Eigen::Vector3d> centre;
  const json contacts = truth.value("sweep_contacts", json::object());
  for (const auto& r : contacts.value("rows", json::array()))
    if (r.is_array() && r.size() >= 7)
      centre[r[0].get<long long>()] = {r[4].get<double>(), r[5].get<double>(), r[6].get<double>()};
  std::string cloud;
  for (const char* name : {"sweep.pcd", "sweep.ply"})
    if (fs::exists(dir / name)) {
      cloud = (dir / name).string();
      break;
    }
  std::vector<double> errors;
  if (!cloud.empty()) {
    for (const io::CloudPoint& p : io::readCloud(cloud)) {
      const auto it = centre.find(p.frame);
      if (it != centre.end()) errors.push_back((p.position_mm - it->second).norm());
    }
  }
  std::sort(errors.begin(), errors.end());
  j["points_compared"] = errors.size();
  j["rms_error_mm"] = rms(errors);
  j["p95_error_mm"] = errors.empty() ? 0.0 : errors[std::min(errors.size() - 1, errors.size() * 95 / 100)];
  j["max_error_mm"] = errors.empty() ? 0.0 : errors.back();
  return j;
}

Eigen::Matrix4d matrix4(const json& m) {
  Eigen::Matrix4d out = Eigen::Matrix4d::Constant(std::nan(""));
  if (!m.is_array() || m.size() != 4) return out;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      if (m[r].is_array() && m[r].size() == 4 && m[r][c].is_number()) out(r, c) = m[r][c].get<double>();
  return out;
}

// The registration against the true model_from_reference: rotation and
// translation errors, and the true target error at each true landmark.
json registrationTruth(const json& truth, const fs::path& dir) {
  const json reg = load(dir / "registration.json");
  if (!reg.is_object() || !reg.contains("model_from_reference")) return json();
  const Eigen::Matrix4d est = matrix4(reg["model_from_reference"]), tru = matrix4(truth["model_from_reference"]);
  const Eigen::Matrix3d dr = est.topLeftCorner<3, 3>() * tru.topLeftCorner<3, 3>().transpose();
  const double cos_angle = std::clamp((dr.trace() - 1.0) / 2.0, -1.0, 1.0);
  json j;
  j["rotation_error_deg"] = std::acos(cos_angle) * 180.0 / kPi;
  j["translation_error_mm"] = (est.topRightCorner<3, 1>() - tru.topRightCorner<3, 1>()).norm();
  json tre = json::array();
  std::vector<double> errs;
  for (const auto& t : truth.value("landmarks", json::array())) {
    const Eigen::Vector3d x = vec(t["reference_mm"]);
    const Eigen::Vector3d e = est.topLeftCorner<3, 3>() * x + est.topRightCorner<3, 1>();
    const Eigen::Vector3d g = tru.topLeftCorner<3, 3>() * x + tru.topRightCorner<3, 1>();
    tre.push_back({{"target", t.value("label", "")}, {"true_error_mm", (e - g).norm()}});
    errs.push_back((e - g).norm());
  }
  j["true_tre_mm"] = tre;
  if (!errs.empty()) j["true_tre_rms_mm"] = rms(errs);
  return j;
}

}  // namespace

std::string truthComparisonJson(const SubjectConfig& subject, const std::string& folder_path) {
  const fs::path folder(folder_path);
  json j;
  bool ok = true;
  bool any = false;
  if (!subject.tool.calibration_truth.empty() && subject.tool.calibrates()) {
    j["calibration"] = calibrationTruth(subject.tool, folder, ok);
    any = true;
  }
  json sessions = json::object();
  for (const SessionConfig& sc : subject.sessions) {
    if (sc.truth.empty()) continue;
    any = true;
    const json truth = load(sc.truth);
    const fs::path dir = folder / sc.name;
    json s;
    s["truth_file"] = sc.truth;
    if (!truth.is_object()) {
      s["available"] = false;
      ok = false;
    } else if (sc.mode == DigitizeMode::kLandmarks) {
      s = landmarkTruth(sc, truth, dir, ok);
      s["truth_file"] = sc.truth;
    } else {
      s = sweepTruth(truth, dir);
      s["truth_file"] = sc.truth;
    }
    if (truth.is_object()) {
      const json reg = registrationTruth(truth, dir);
      if (!reg.is_null()) s["registration"] = reg;
    }
    sessions[sc.name] = s;
  }
  if (!any) return {};
  j["sessions"] = sessions;
  j["tolerance"] = "true error <= 3 x estimated 1-sigma (RMS 3D) + 0.05 mm";
  j["all_within_tolerance"] = ok;
  return j.dump(2) + "\n";
}

std::string truthSummary(const std::string& comparison_json) {
  const json j = json::parse(comparison_json);
  std::string s;
  char buf[160];
  if (j.contains("calibration") && j["calibration"].value("available", false)) {
    std::snprintf(buf, sizeof buf, "true tip error %.3f mm (est. 1-sigma %.3f)",
                  j["calibration"].value("tip_offset_error_mm", 0.0),
                  j["calibration"].value("tip_offset_estimated_sd_mm", 0.0));
    s += buf;
  }
  const json sessions = j.value("sessions", json::object());
  for (const auto& [name, v] : sessions.items()) {
    if (v.contains("registration")) {
      const json& reg = v["registration"];
      if (reg.contains("true_tre_rms_mm"))
        std::snprintf(buf, sizeof buf, "; %s registration true TRE rms %.3f mm", name.c_str(),
                      reg.value("true_tre_rms_mm", 0.0));
      else
        std::snprintf(buf, sizeof buf, "; %s registration true error %.3f deg, %.3f mm", name.c_str(),
                      reg.value("rotation_error_deg", 0.0), reg.value("translation_error_mm", 0.0));
      s += buf;
    }
    if (v.contains("landmarks_matched")) {
      std::snprintf(buf, sizeof buf, "; %s true rms %.3f mm (est. %.3f)", name.c_str(), v.value("rms_error_mm", 0.0),
                    v.value("rms_estimated_sd_mm", 0.0));
      s += buf;
    } else if (v.contains("points_compared")) {
      std::snprintf(buf, sizeof buf, "; %s points true rms %.3f mm", name.c_str(), v.value("rms_error_mm", 0.0));
      s += buf;
    }
  }
  s += j.value("all_within_tolerance", false) ? "; within tolerance" : "; OUTSIDE tolerance";
  return s;
}

}  // namespace pivotal::pipeline
