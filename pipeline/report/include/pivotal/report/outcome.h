#pragma once
// What a subject's stages came to, as the runner records it and the report
// shows it: the status of a stage and of a subject, the kind of a stage, and
// one stage's outcome. The strings of toString are those of run.json, the
// summary table and the report (docs/outputs.md, "run.json").

#include <optional>
#include <string>
#include <vector>

namespace pivotal::pipeline {

enum class StageStatus {
  kOk,
  kFailed,      ///< a check failed (a quality gate, a refused registration, missing landmarks)
  kError,       ///< bad input (an exception)
  kNotRun,      ///< its input failed
  kInterrupted  ///< stopped by a signal
};

enum class SubjectStatus {
  kComplete,     ///< every stage ok
  kFailed,       ///< a stage failed its checks or did not run
  kError,        ///< a stage had bad input
  kInterrupted,  ///< stopped by a signal
  kSkipped       ///< unchanged since a complete (or failed) run
};

enum class StageKind { kCalibration, kLandmarks, kSweep, kRegistration, kReport, kInputs };

/// "ok", "failed", "error", "not_run", "interrupted".
std::string toString(StageStatus status);
/// "complete", "failed", "error", "interrupted", "skipped".
std::string toString(SubjectStatus status);
/// "calibration", "landmarks", "sweep", "registration", "report", "inputs".
std::string toString(StageKind kind);

/// The inverse of toString; nullopt for any other string.
std::optional<StageStatus> parseStageStatus(const std::string& text);
std::optional<SubjectStatus> parseSubjectStatus(const std::string& text);
std::optional<StageKind> parseStageKind(const std::string& text);

struct StageOutcome {
  StageOutcome() = default;
  StageOutcome(std::string name, StageKind kind, StageStatus status = StageStatus::kOk, std::string message = {});

  std::string name;  ///< "calibration", a session's name, "<session>:registration", "report", "inputs"
  StageKind kind = StageKind::kInputs;
  StageStatus status = StageStatus::kOk;
  std::string message;               ///< why not ok
  std::string figures;               ///< key figures for the summary ("rms 0.31 mm, 498/588 used")
  std::vector<std::string> outputs;  ///< files written, relative to the subject folder

  /// Sets the status and says why.
  void fail(StageStatus why, std::string text);
};

}  // namespace pivotal::pipeline
