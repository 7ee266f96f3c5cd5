#pragma once
// `pivotal run`: every subject of one or more study configs through the
// stages (calibration, digitizing, registration), in parallel (oneTBB), each
// writing OUT/<subject>/<stage>/..., a run.json manifest and a report.html
// made from the stages' results in memory. A failing subject does not stop
// the others.

#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "pivotal/batch/run_config.h"
#include "pivotal/report/outcome.h"

namespace pivotal::pipeline {

struct BatchProgress {
  std::string subject;
  std::string step;                                 ///< the stage being run or just finished
  int done = 0, total = 0;                          ///< steps of this subject
  bool step_done = false;                           ///< `step` just finished (else it just started)
  bool finished = false;                            ///< the subject is done (any status)
  SubjectStatus status = SubjectStatus::kComplete;  ///< when finished

  /// `step` of `subject` starts; `done` of `total` steps are done.
  static BatchProgress started(std::string subject, std::string step, int done, int total);
  /// `step` of `subject` just finished, the `done`-th of `total`.
  static BatchProgress stepDone(std::string subject, std::string step, int done, int total);
  /// `subject` is done.
  static BatchProgress subjectDone(std::string subject, SubjectStatus status);
};

enum class LogLevel { kError, kWarn, kInfo, kDebug };

struct BatchOptions {
  std::string out;      ///< overrides each study's `output` when not empty
  int jobs = 1;         ///< subjects in parallel
  int shard_index = 1;  ///< --shard I/N: run subjects I, I+N, I+2N, ... (1-based)
  int shard_count = 1;
  bool force = false;  ///< re-run subjects whose inputs and config are unchanged
  /// Set to the signal number (SIGINT, SIGTERM) by the caller's handler: the
  /// run stops at the next safe point (between stages).
  const std::atomic<int>* stop = nullptr;
  /// Called (serialized) as subjects progress.
  std::function<void(const BatchProgress&)> progress;
  /// Called (serialized) with warnings and notes.
  std::function<void(LogLevel, const std::string&)> log;
  /// Called (serialized) after each stage of a subject completes, with the
  /// subject's and the stage's names (the CLI's test hook raises a signal
  /// from here).
  std::function<void(const std::string& subject, const std::string& stage)> after_step;
  /// Called after each writing of a study's run.json and index.html, with the
  /// study's output folder and the pass (0, then 1, ... while another shard's
  /// subjects changed meanwhile, when they are written again). A test hook:
  /// another shard ending just then.
  std::function<void(const std::string& out, int pass)> after_study_files;
};

struct SubjectOutcome {
  std::string study, subject, folder;
  SubjectStatus status = SubjectStatus::kComplete;
  std::vector<StageOutcome> stages;
  std::optional<Headline> headline;  ///< the report stage's headline figures (run.json `headline`)
  /// When this run wrote the subject's run.json; empty when it wrote none
  /// (skipped, not started, bad input, or the write failed).
  std::string finished_utc;
};

struct BatchResult {
  std::vector<SubjectOutcome> subjects;  ///< in config order (this shard only)
  int signal = 0;                        ///< the signal that stopped the run, or 0
  /// 0 all complete/skipped; 130/143 interrupted; 2 a subject had bad input;
  /// 1 a subject failed a check.
  [[nodiscard]] int exitCode() const;
};

/// Runs the subjects of `studies` (this shard's share). Subjects of the same
/// output folder must have distinct names (throws std::invalid_argument).
BatchResult runBatch(const std::vector<StudyConfig>& studies, const BatchOptions& options);

/// The summary table printed at the end (subject, stage, status, key figures).
std::string summaryTable(const BatchResult& result);

}  // namespace pivotal::pipeline
