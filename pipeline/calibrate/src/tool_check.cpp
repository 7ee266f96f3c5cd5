#include "pivotal/calibrate/tool_check.h"

#include <Eigen/Dense>
#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pivotal/cal/numbers.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/json_util.h"
#include "pivotal/io/version.h"

namespace pivotal::pipeline {

namespace {

using json = nlohmann::ordered_json;

std::string joined(const std::vector<std::string>& items) {
  std::string s;
  for (const std::string& i : items) s += (s.empty() ? "" : "; ") + i;
  return s;
}

}  // namespace

cal::SettingProblems ToolCheckSettings::check() const {
  cal::SettingProblems p;
  if (!(gate_mm > 0.0)) p.push_back({"gate_mm", "must be > 0"});
  if (!(confidence > 0.0 && confidence < 1.0)) p.push_back({"confidence", "must be in (0, 1)"});
  return p;
}

const char* toString(CheckVerdict verdict) {
  switch (verdict) {
    case CheckVerdict::kPassed:
      return "passed";
    case CheckVerdict::kFailed:
      return "failed";
    case CheckVerdict::kInconclusive:
      return "inconclusive";
  }
  return "inconclusive";
}

ToolCheck checkTool(const io::ToolCalibration& stored, const CalibrationRun& recheck,
                    const ToolCheckSettings& settings) {
  ToolCheck c;
  const cal::PivotResult& r = recheck.result;
  c.stored_tip_mm = stored.tip_offset_mm;
  c.stored_covariance = stored.has_covariance;
  c.mahalanobis_limit = std::sqrt(boost::math::quantile(boost::math::chi_squared(3.0), settings.confidence));
  c.check_samples_used = r.samples_used;
  if (!r.solved) {
    c.reason = "the check recording could not be calibrated: " + r.refusal;
    c.suggestion = "record 10-20 s of pivoting in the divot, tilting about 30 degrees each way, and check again";
    return c;
  }
  c.compared = true;
  c.check_tip_mm = r.tip_offset_mm;
  c.check_rms_mm = r.rms_error_mm;
  c.change_mm = c.check_tip_mm - c.stored_tip_mm;
  c.change_norm_mm = c.change_mm.norm();
  const double length = c.stored_tip_mm.norm();
  const Eigen::Vector3d axis = length > 0.0 ? Eigen::Vector3d(c.stored_tip_mm / length) : Eigen::Vector3d::UnitZ();
  c.change_along_mm = c.change_mm.dot(axis);
  c.change_across_mm = (c.change_mm - c.change_along_mm * axis).norm();
  const Eigen::Matrix3d check_cov = r.covariance.bottomRightCorner<3, 3>();
  const Eigen::Matrix3d sum =
      check_cov + (stored.has_covariance ? stored.tip_offset_covariance_mm2 : Eigen::Matrix3d::Zero());
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(sum);
  const double d2 = ldlt.info() == Eigen::Success && sum.allFinite() ? c.change_mm.dot(ldlt.solve(c.change_mm))
                                                                     : std::numeric_limits<double>::infinity();
  c.mahalanobis = std::sqrt(std::max(d2, 0.0));
  c.significant = !(c.mahalanobis <= c.mahalanobis_limit);
  if (!r.passed()) {
    c.reason = "the check recording fails its own quality gates: " + joined(r.gate_failures);
    c.suggestion = "record the check again (a steady divot, 10-20 s, tilting about 30 degrees each way)";
    return c;
  }
  const bool failed = c.significant && c.change_norm_mm > settings.gate_mm;
  c.verdict = failed ? CheckVerdict::kFailed : CheckVerdict::kPassed;
  if (!failed) {
    c.suggestion = c.significant ? "use the tool; the tip moved by " + fixed(c.change_norm_mm, 2) +
                                       " mm, within the gate: recalibrate if that matters for the study"
                                 : "use the tool: no change beyond the uncertainties";
  } else if (c.change_across_mm >= std::abs(c.change_along_mm)) {
    c.suggestion = "the tip moved " + fixed(c.change_across_mm, 2) +
                   " mm across the shaft: the tool is probably bent; inspect it and recalibrate";
  } else {
    c.suggestion = "the tip's distance from the sensor changed by " + fixed(c.change_along_mm, 2) +
                   " mm (another tip, a tip not fully seated, or a sensor that moved in its mount): recalibrate";
  }
  return c;
}

std::string checkJson(const ToolCheck& c, const ToolCheckSettings& settings, const std::string& recording,
                      const std::string& recording_sha256) {
  json j;
  j["date_utc"] = utcTimestamp();
  j["recording"] = recording;
  j["recording_sha256"] = recording_sha256;
  j["verdict"] = toString(c.verdict);
  j["passed"] = c.verdict == CheckVerdict::kPassed;
  if (!c.reason.empty()) j["reason"] = c.reason;
  // Without a calibration of the check recording there is nothing to compare.
  const auto number = [&](double v) { return c.compared ? io::finiteOrNull(v) : json(nullptr); };
  j["tip_offset_mm"] = c.compared ? io::vectorJson(c.check_tip_mm) : json(nullptr);
  j["change_mm"] = c.compared ? io::vectorJson(c.change_mm) : json(nullptr);
  j["change_norm_mm"] = number(c.change_norm_mm);
  j["change_along_mm"] = number(c.change_along_mm);
  j["change_across_mm"] = number(c.change_across_mm);
  j["mahalanobis"] = number(c.mahalanobis);
  j["mahalanobis_limit"] = c.mahalanobis_limit;
  j["significant"] = c.compared ? json(c.significant) : json(nullptr);
  j["stored_covariance"] = c.stored_covariance;
  j["gate_mm"] = settings.gate_mm;
  j["confidence"] = settings.confidence;
  j["rms_error_mm"] = number(c.check_rms_mm);
  j["samples_used"] = c.check_samples_used;
  j["suggestion"] = c.suggestion;
  j["pivotal_version"] = version();
  return io::dumpJson(j);
}

void appendCheckHistory(const std::string& path, const std::string& entry) {
  const std::string text = io::readToolFileText(path);
  json root = json::parse(text, nullptr, false);
  if (root.is_discarded() || !root.is_object() || !root.contains("tip_offset_mm"))
    io::throwInputError(path, 0, "not a tool.json: the check history is kept in pivotal's tool file only");
  if (root.contains("checks") && !root["checks"].is_array())
    io::throwInputError(path, 0, "/checks: expected a list of earlier checks");
  root["checks"].push_back(json::parse(entry));
  io::writeFileAtomic(path, io::dumpJson(root, 2) + "\n");
}

std::string checkSummary(const ToolCheck& c, const ToolCheckSettings& settings) {
  std::ostringstream s;
  s << "  stored tip offset p: " << fixed(c.stored_tip_mm, 3, " ") << " mm\n";
  if (!c.compared) {
    s << "  INCONCLUSIVE: " << c.reason << "\n  " << c.suggestion << "\n";
    return s.str();
  }
  s << "  check tip offset p:  " << fixed(c.check_tip_mm, 3, " ") << " mm   (RMS " << fixed(c.check_rms_mm, 3)
    << " mm, " << c.check_samples_used << " poses)\n"
    << "  change: " << fixed(c.change_norm_mm, 3) << " mm (" << fixed(c.change_along_mm, 3) << " along p, "
    << fixed(c.change_across_mm, 3) << " across)   Mahalanobis " << fixed(c.mahalanobis, 2) << " (limit "
    << fixed(c.mahalanobis_limit, 2) << " at " << fixed(100.0 * settings.confidence, 1) << "%"
    << (c.stored_covariance ? "" : "; the stored file has no covariance: the check's alone") << ")\n"
    << "  rule: fails when the change is larger than " << fixed(settings.gate_mm, 2) << " mm and significant\n";
  if (c.verdict == CheckVerdict::kInconclusive)
    s << "  INCONCLUSIVE: " << c.reason << "\n";
  else
    s << "  " << (c.verdict == CheckVerdict::kPassed ? "PASSED" : "FAILED") << "\n";
  s << "  " << c.suggestion << "\n";
  return s.str();
}

}  // namespace pivotal::pipeline
