#pragma once
// The self-contained HTML accuracy report: one report.html per subject, built
// from the subject's results in memory (the stages' result structs, the
// comparison with the truth, the stages' outcomes and the provenance), and an
// index.html per study. Inline SVG, CSS and script only: nothing is fetched,
// so it opens offline.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pivotal/report/headline.h"
#include "pivotal/report/outcome.h"
#include "pivotal/report/subject_results.h"
#include "pivotal/report/truth_compare.h"

namespace pivotal::pipeline {

/// One input file of a subject, as run.json records it.
struct InputFile {
  std::string role;  ///< "calibration recording", "<session> mesh", ...
  std::string path;
  std::uint64_t size_bytes = 0;
  std::string sha256;
  bool operator==(const InputFile& o) const {
    return role == o.role && path == o.path && size_bytes == o.size_bytes && sha256 == o.sha256;
  }
};

/// Which pivotal made an output.
struct BuildInfo {
  std::string pivotal_version, git_revision;
  std::vector<std::pair<std::string, std::string>> libraries;  ///< (library, version)
};

struct Provenance {
  std::vector<InputFile> inputs;
  BuildInfo build;
  std::string started_utc;
};

/// What report.html shows of a subject.
struct SubjectReport {
  std::string subject, study;
  SubjectStatus status = SubjectStatus::kComplete;  ///< over the stages before the report
  std::vector<StageOutcome> stages;
  Provenance provenance;
  SubjectResults results;
  const TruthComparison* truth = nullptr;  ///< simulated data with truth files; null otherwise
  StudyGoals goals;                        ///< the study's goals, for the headline's verdict
};

/// A subject in the study index.
struct StudySubject {
  std::string subject;
  bool ran = false;                     ///< has a run.json
  std::optional<SubjectStatus> status;  ///< its status; nullopt when ran but it names none known
  std::string finished_utc;
  std::vector<StageOutcome> stages;
  std::optional<Headline> headline;  ///< from its run.json (nullopt: none there)
  /// "not run", "unknown" or the status, as the study's run.json and index.html write it.
  [[nodiscard]] std::string statusText() const;
};

/// What the study's index.html (and its run.json) shows.
struct StudySummary {
  std::string study, config_file, config_sha256;
  BuildInfo build;
  std::string started_utc, finished_utc;
  std::vector<StudySubject> subjects;  ///< every subject of the study, in config order
};

std::string subjectReportHtml(const SubjectReport& report);

std::string studyIndexHtml(const StudySummary& study);

}  // namespace pivotal::pipeline
