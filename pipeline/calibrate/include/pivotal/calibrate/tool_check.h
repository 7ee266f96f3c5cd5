#pragma once
// Checking a calibrated pointer before use: pivot it once more (a short
// recording) and compare the new tip offset with the stored one, against
// both uncertainties (docs/check.md).

#include <Eigen/Core>
#include <string>

#include "pivotal/cal/settings_check.h"
#include "pivotal/calibrate/calibration.h"
#include "pivotal/io/tool_file.h"

namespace pivotal::pipeline {

struct ToolCheckSettings {
  /// [mm] a change of the tip offset larger than this fails the check when it
  /// is also significant; smaller changes pass whatever their significance.
  double gate_mm = 0.5;
  /// Level of the significance test: D² = Δpᵀ(Σ_stored + Σ_check)⁻¹Δp against
  /// the χ²(3) quantile at this level.
  double confidence = 0.999;

  [[nodiscard]] cal::SettingProblems check() const;
};

enum class CheckVerdict {
  kPassed,        ///< unchanged, or changed by less than the gate
  kFailed,        ///< changed by more than the gate, and significantly
  kInconclusive,  ///< the check recording could not be calibrated, or failed its own gates
};

const char* toString(CheckVerdict verdict);

struct ToolCheck {
  CheckVerdict verdict = CheckVerdict::kInconclusive;
  std::string reason;     ///< why inconclusive (the refusal or the failed gates)
  bool compared = false;  ///< the check recording was calibrated (the numbers below are set)
  Eigen::Vector3d stored_tip_mm = Eigen::Vector3d::Zero();  ///< p of the tool file
  Eigen::Vector3d check_tip_mm = Eigen::Vector3d::Zero();   ///< p of the check recording
  Eigen::Vector3d change_mm = Eigen::Vector3d::Zero();      ///< check − stored
  double change_norm_mm = 0.0;
  double change_along_mm = 0.0;    ///< along the stored p (the tip's distance from the sensor)
  double change_across_mm = 0.0;   ///< across it (a bend)
  double mahalanobis = 0.0;        ///< √D², with both covariances (or the check's alone)
  double mahalanobis_limit = 0.0;  ///< √ of the χ²(3) quantile at the confidence
  bool significant = false;        ///< mahalanobis > limit
  bool stored_covariance = false;  ///< the tool file has a covariance (a PLUS XML has none)
  double check_rms_mm = 0.0;
  std::size_t check_samples_used = 0;
  std::string suggestion;  ///< what to do
};

/// Compares `recheck` (a calibration of the check recording) with `stored`.
ToolCheck checkTool(const io::ToolCalibration& stored, const CalibrationRun& recheck,
                    const ToolCheckSettings& settings);

/// The check as one JSON object (an entry of tool.json's `checks`): date, the
/// recording and its SHA-256, the numbers above and the verdict.
std::string checkJson(const ToolCheck& check, const ToolCheckSettings& settings, const std::string& recording,
                      const std::string& recording_sha256);

/// Appends `entry` (checkJson's object) to the `checks` list of the tool.json
/// at `path`, leaving every other key as it is; written atomically. Throws
/// io::InputError when the file is not a tool.json object or `checks` is not a list.
void appendCheckHistory(const std::string& path, const std::string& entry);

/// The human summary printed to stderr.
std::string checkSummary(const ToolCheck& check, const ToolCheckSettings& settings);

}  // namespace pivotal::pipeline
