// The batch runner: subjects in parallel (oneTBB), stages in order within a
// subject, provenance in run.json, skip-unchanged, and stops at safe points.
#include "pivotal/batch/batch_run.h"

#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <csignal>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "pivotal/batch/truth_compare.h"
#include "pivotal/cal/numbers.h"
#include "pivotal/calibrate/calibration.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/file_hash.h"
#include "pivotal/io/json_util.h"
#include "pivotal/io/library_versions.h"
#include "pivotal/io/version.h"
#include "pivotal/report/report_html.h"

namespace pivotal::pipeline {

BatchProgress BatchProgress::started(std::string subject, std::string step, int done, int total) {
  BatchProgress p;
  p.subject = std::move(subject);
  p.step = std::move(step);
  p.done = done;
  p.total = total;
  return p;
}

BatchProgress BatchProgress::stepDone(std::string subject, std::string step, int done, int total) {
  BatchProgress p = started(std::move(subject), std::move(step), done, total);
  p.step_done = true;
  return p;
}

BatchProgress BatchProgress::subjectDone(std::string subject, SubjectStatus status) {
  BatchProgress p;
  p.subject = std::move(subject);
  p.finished = true;
  p.status = status;
  return p;
}

namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

json librariesJson() {
  json libs;
  for (const auto& [name, v] : libraryVersions()) libs[name] = v;
  return libs;
}

struct Input {
  std::string role, path;
};

std::vector<Input> subjectInputs(const SubjectConfig& s) {
  std::vector<Input> in;
  if (s.tool.calibrates())
    in.push_back({"calibration recording", s.tool.calibration_source.path});
  else
    in.push_back({"tool file", s.tool.tool_file});
  if (!s.tool.calibration_truth.empty()) in.push_back({"calibration truth", s.tool.calibration_truth});
  for (const auto& sc : s.sessions) {
    in.push_back({sc.name + " recording", sc.source.path});
    if (!sc.truth.empty()) in.push_back({sc.name + " truth", sc.truth});
    if (!sc.mesh.empty()) in.push_back({sc.name + " mesh", sc.mesh});
    if (!sc.model_landmarks.empty()) in.push_back({sc.name + " model landmarks", sc.model_landmarks});
    if (!sc.registration.targets.empty()) in.push_back({sc.name + " TRE targets", sc.registration.targets});
  }
  return in;
}

json readJson(const fs::path& p) { return io::loadJsonOrNull(p); }

/// A run.json status a re-run may skip (never an interrupted run's).
bool completeOrFailed(const std::string& status) {
  const std::optional<SubjectStatus> s = parseSubjectStatus(status);
  return s == SubjectStatus::kComplete || s == SubjectStatus::kFailed;
}

/// Serializes callbacks from the worker threads.
class Reporter {
 public:
  explicit Reporter(const BatchOptions& o) : opt_(o) {}
  void progress(const BatchProgress& p) {
    if (!opt_.progress) return;
    std::lock_guard<std::mutex> lock(m_);
    opt_.progress(p);
  }
  void log(LogLevel level, const std::string& text) {
    if (!opt_.log) return;
    std::lock_guard<std::mutex> lock(m_);
    opt_.log(level, text);
  }
  void afterStep(const std::string& subject, const std::string& stage) {
    if (!opt_.after_step) return;
    std::lock_guard<std::mutex> lock(m_);
    opt_.after_step(subject, stage);
  }

 private:
  const BatchOptions& opt_;
  std::mutex m_;
};

class SubjectRunner {
 public:
  SubjectRunner(const StudyConfig& study, const SubjectConfig& subject, const fs::path& out, const BatchOptions& opt,
                Reporter& reporter)
      : study_(study), s_(subject), dir_(out / subject.name), opt_(opt), rep_(reporter) {}

  SubjectOutcome run();

 private:
  bool stopRequested() const { return opt_.stop != nullptr && opt_.stop->load() != 0; }
  void afterStep(const std::string& stage);
  void step(const std::string& name) { rep_.progress(BatchProgress::started(s_.name, name, done_, total_)); }
  void stageCalibration(StageOutcome& st, std::string& tool_file);
  void stageSession(const SessionConfig& sc, const std::string& tool_file, StageOutcome& st);
  void stageRegistration(const SessionConfig& sc, const std::string& tool_file, StageOutcome& st);
  /// The file a session wrote its points to, for registration.
  [[nodiscard]] std::string sessionPoints(const SessionConfig& sc) const;
  json manifest(SubjectStatus status, const json& inputs, const std::string& config_sha) const;

  const StudyConfig& study_;
  const SubjectConfig& s_;
  fs::path dir_;
  const BatchOptions& opt_;
  Reporter& rep_;
  SubjectOutcome out_;
  int done_ = 0, total_ = 0;
  std::string started_;
  std::string config_;
};

void SubjectRunner::afterStep(const std::string& stage) {
  ++done_;
  rep_.progress(BatchProgress::stepDone(s_.name, stage, done_, total_));
  rep_.afterStep(s_.name, stage);
}

void SubjectRunner::stageCalibration(StageOutcome& st, std::string& tool_file) {
  CalibrationInput in;
  in.source = s_.tool.calibration_source;
  in.tool = s_.tool.name;
  in.reference = s_.tool.calibration_reference;
  in.tip_radius_mm = s_.tool.tip_radius_mm;
  const CalibrationRun run = runCalibration(in, s_.tool.calibration);
  const fs::path d = dir_ / "calibration";
  io::writeFileAtomic((d / "report.json").string(), reportJson(run));
  st.outputs.push_back("calibration/report.json");
  if (!run.result.solved) {
    st.fail(StageStatus::kFailed, "calibration refused: " + run.result.refusal);
    return;
  }
  writeCalibrationOutput(run, (d / "tool.json").string());
  st.outputs.push_back("calibration/tool.json");
  if (study_.outputs.plus_xml) {
    writeCalibrationOutput(run, (d / "stylus.xml").string());
    st.outputs.push_back("calibration/stylus.xml");
  }
  tool_file = (d / "tool.json").string();
  const cal::PivotResult& r = run.result;
  st.figures = "rms " + fixed(r.rms_error_mm, 3) + " mm, " + std::to_string(r.samples_used) + "/" +
               std::to_string(r.samples_total) + " used, min coverage " + fixed(r.coverage_deg.minCoeff(), 0) + " deg";
  if (!r.passed()) {
    std::string g;
    for (const auto& f : r.gate_failures) g += (g.empty() ? "" : "; ") + f;
    st.fail(StageStatus::kFailed, "quality gate failed: " + g);
  }
}

void SubjectRunner::stageSession(const SessionConfig& sc, const std::string& tool_file, StageOutcome& st) {
  DigitizeInput in;
  in.source = sc.source;
  in.tool = s_.tool.name;
  in.reference = s_.reference;
  in.tool_file = tool_file;
  in.mode = sc.mode;
  in.pairing = sc.pairing;
  in.landmarks = sc.landmarks;
  in.sweep = sc.sweep;
  const DigitizeRun run = runDigitize(in);
  const fs::path d = dir_ / sc.name;
  const bool landmarks = sc.mode == DigitizeMode::kLandmarks;
  const io::CloudEncoding enc = study_.outputs.ascii ? io::CloudEncoding::kAscii : io::CloudEncoding::kBinaryCompressed;
  std::vector<std::string> formats = landmarks ? study_.outputs.landmark_formats : study_.outputs.sweep_formats;
  // Registration reads landmarks.json (the digitized landmarks with their uncertainties).
  if (landmarks && sc.registers() && std::find(formats.begin(), formats.end(), ".json") == formats.end())
    formats.push_back(".json");
  for (const std::string& ext : formats) {
    const std::string name = (landmarks ? "landmarks" : "sweep") + ext;
    writeDigitizeOutput(run, (d / name).string(), enc);
    st.outputs.push_back(sc.name + "/" + name);
  }
  io::writeFileAtomic((d / "report.json").string(), digitizeReportJson(run));
  st.outputs.push_back(sc.name + "/report.json");
  if (landmarks) {
    const auto& lm = run.landmarks.landmarks;
    st.figures = std::to_string(lm.size()) + " landmarks";
    if (!sc.landmarks.labels.empty()) st.figures += " of " + std::to_string(sc.landmarks.labels.size()) + " labels";
    double worst = 0.0;
    for (const auto& l : lm) worst = std::max(worst, l.uncertainty_mm);
    if (!lm.empty()) st.figures += ", worst 1-sigma " + fixed(worst, 2) + " mm";
  } else {
    st.figures = std::to_string(run.sweep.points.size()) + " points";
  }
  if (!digitizeSucceeded(run))
    st.fail(StageStatus::kFailed,
            landmarks ? (run.landmarks.landmarks.empty() ? "no landmark found"
                                                         : "a different number of landmarks than labels")
                      : "empty sweep");
}

std::string SubjectRunner::sessionPoints(const SessionConfig& sc) const {
  const fs::path d = dir_ / sc.name;
  if (sc.mode == DigitizeMode::kLandmarks) return (d / "landmarks.json").string();
  return (d / ("sweep" + study_.outputs.sweep_formats.front())).string();
}

// One registration per registered session: a landmarks session onto its model
// landmarks; a sweep onto its mesh, started from the landmarks (and their
// model landmarks) of the session it is initialised from. Writes
// registration.json, model.tfm (ITK, for 3D Slicer) and, for landmarks,
// landmarks_model.mrk.json into the session's folder.
void SubjectRunner::stageRegistration(const SessionConfig& sc, const std::string& tool_file, StageOutcome& st) {
  RegisterInput in = sc.registration;
  in.tool_file = tool_file;
  in.tool = s_.tool.name;
  in.mesh = sc.mesh;
  in.mesh_units = sc.mesh_units;
  if (sc.mode == DigitizeMode::kLandmarks) {
    in.landmarks = sessionPoints(sc);
    in.model_landmarks = sc.model_landmarks;
  } else {
    in.sweep = sessionPoints(sc);
    for (const SessionConfig& o : s_.sessions)
      if (o.name == sc.initialise_from) {
        in.landmarks = sessionPoints(o);
        in.model_landmarks = o.model_landmarks;
      }
  }
  const RegisterRun run = runRegistration(in);
  const fs::path d = dir_ / sc.name;
  std::vector<std::string> names{"registration.json"};
  if (run.solved) {
    names.push_back("model.tfm");
    if (sc.mode == DigitizeMode::kLandmarks)
      names.push_back("landmarks_model.mrk.json");
    else
      names.push_back("registered.pcd");  // the sweep in the model frame, with signed distances
  }
  for (const std::string& n : names) {
    writeRegisterOutput(run, (d / n).string());
    st.outputs.push_back(sc.name + "/" + n);
  }
  if (!run.solved) {
    st.fail(StageStatus::kFailed, "registration refused: " + run.refusal);
    return;
  }
  const json reg = json::parse(registrationJson(run));
  const json lm = reg.value("landmarks", json());
  if (lm.is_object()) {
    double worst = 0.0;
    for (const auto& t : lm.value("predicted_tre_mm", json::array()))
      worst = std::max(worst, t.value("tre_with_tip_offset_mm", t.value("tre_mm", 0.0)));
    st.figures = "FRE " + fixed(lm.value("fre_rms_mm", 0.0), 3) + " mm, predicted TRE up to " + fixed(worst, 2) + " mm";
  }
  const json surf = reg.value("surface", json());
  if (surf.is_object())
    st.figures +=
        (st.figures.empty() ? "" : "; ") + std::string("surface rms ") + fixed(surf.value("rms_mm", 0.0), 3) + " mm";
}

json SubjectRunner::manifest(SubjectStatus status, const json& inputs, const std::string& config_sha) const {
  json m;
  m["subject"] = s_.name;
  m["study"] = study_.study;
  m["status"] = toString(status);
  m["config_file"] = s_.config_file;
  m["config_pointer"] = s_.pointer;
  m["config_sha256"] = config_sha;
  m["config"] = json::parse(config_);
  m["inputs"] = inputs;
  m["pivotal_version"] = version();
  m["git_revision"] = gitRevision();
  m["libraries"] = librariesJson();
  m["started_utc"] = started_;
  m["finished_utc"] = utcTimestamp();
  json stages = json::array();
  for (const auto& st : out_.stages)
    stages.push_back({{"name", st.name},
                      {"kind", toString(st.kind)},
                      {"status", toString(st.status)},
                      {"message", st.message},
                      {"figures", st.figures},
                      {"outputs", st.outputs}});
  m["stages"] = stages;
  return m;
}

SubjectOutcome SubjectRunner::run() {
  out_.study = study_.study;
  out_.subject = s_.name;
  out_.folder = dir_.string();
  started_ = utcTimestamp();
  config_ = resolvedSubjectJson(s_, study_.outputs);
  const std::string config_sha = io::sha256Hex(config_);
  total_ = static_cast<int>(s_.sessions.size()) + (s_.tool.calibrates() ? 1 : 0) + 1;
  for (const SessionConfig& sc : s_.sessions) total_ += sc.registers() ? 1 : 0;
  step("inputs");
  // Provenance first: the inputs' hashes decide whether this subject may be skipped.
  json inputs = json::array();
  try {
    for (const Input& i : subjectInputs(s_)) {
      const io::FileDigest d = io::digestFile(i.path);
      inputs.push_back({{"role", i.role}, {"path", i.path}, {"size_bytes", d.size_bytes}, {"sha256", d.sha256}});
    }
  } catch (const std::exception& e) {
    out_.status = SubjectStatus::kError;
    out_.stages.emplace_back("inputs", StageKind::kInputs, StageStatus::kError, e.what());
    rep_.log(LogLevel::kError, s_.name + ": " + e.what());
    return out_;
  }
  const json previous = readJson(dir_ / "run.json");
  if (!opt_.force && previous.is_object() && previous.value("config_sha256", "") == config_sha &&
      previous.value("git_revision", "") == gitRevision() && previous.contains("inputs") &&
      previous["inputs"] == inputs && completeOrFailed(previous.value("status", ""))) {
    out_.status = SubjectStatus::kSkipped;
    for (const auto& st : previous.value("stages", json::array())) {
      const auto kind = parseStageKind(st.value("kind", ""));
      const auto status = parseStageStatus(st.value("status", ""));
      if (!kind || !status) continue;
      StageOutcome o(st.value("name", ""), *kind, *status, st.value("message", ""));
      o.figures = st.value("figures", "");
      out_.stages.push_back(o);
    }
    rep_.log(LogLevel::kInfo, s_.name + ": unchanged since its last run (" + previous.value("finished_utc", "") +
                                  "), skipped; --force runs it again");
    return out_;
  }
  // A run that dies without a trace (power cut, SIGKILL) must not leave the
  // previous run.json claiming the outputs now half rewritten are complete.
  std::error_code ec;
  fs::remove(dir_ / "run.json", ec);
  bool interrupted = false;
  auto finishStage = [&](const StageOutcome& st) {
    out_.stages.push_back(st);
    if (st.status != StageStatus::kOk)
      rep_.log(st.status == StageStatus::kError ? LogLevel::kError : LogLevel::kWarn,
               s_.name + "/" + st.name + ": " + toString(st.status) + ": " + st.message);
    afterStep(st.name);
    if (stopRequested()) interrupted = true;
  };
  std::string tool_file = s_.tool.tool_file;
  bool tool_ok = true;
  if (s_.tool.calibrates()) {
    step("calibration");
    StageOutcome st("calibration", StageKind::kCalibration);
    try {
      stageCalibration(st, tool_file);
    } catch (const std::exception& e) {
      st.fail(StageStatus::kError, e.what());
    }
    tool_ok = !tool_file.empty();
    finishStage(st);
  }
  for (const SessionConfig& sc : s_.sessions) {
    StageOutcome st(sc.name, sc.mode == DigitizeMode::kLandmarks ? StageKind::kLandmarks : StageKind::kSweep);
    if (interrupted) break;
    if (!tool_ok) {
      st.fail(StageStatus::kNotRun, "no tool calibration");
      out_.stages.push_back(st);
      continue;
    }
    step(sc.name);
    try {
      stageSession(sc, tool_file, st);
    } catch (const std::exception& e) {
      st.fail(StageStatus::kError, e.what());
    }
    finishStage(st);
  }
  // Registrations, once every session is digitized (a sweep starts from a landmarks session's result).
  for (const SessionConfig& sc : s_.sessions) {
    if (interrupted || !sc.registers()) continue;
    StageOutcome st(sc.name + ":registration", StageKind::kRegistration);
    const auto digitized = std::find_if(out_.stages.begin(), out_.stages.end(), [&](const StageOutcome& o) {
      return o.name == sc.name || o.name == sc.initialise_from;
    });
    bool inputs_ok = digitized != out_.stages.end();
    for (const StageOutcome& o : out_.stages)
      if ((o.name == sc.name || o.name == sc.initialise_from) && o.status != StageStatus::kOk) inputs_ok = false;
    if (!inputs_ok) {
      st.fail(StageStatus::kNotRun, "its digitized points are missing or failed");
      out_.stages.push_back(st);
      continue;
    }
    step(st.name);
    try {
      stageRegistration(sc, tool_file, st);
    } catch (const std::exception& e) {
      st.fail(StageStatus::kError, e.what());
    }
    finishStage(st);
  }
  SubjectStatus status = SubjectStatus::kComplete;
  for (const auto& st : out_.stages) {
    if (st.status == StageStatus::kError)
      status = SubjectStatus::kError;
    else if ((st.status == StageStatus::kFailed || st.status == StageStatus::kNotRun) &&
             status == SubjectStatus::kComplete)
      status = SubjectStatus::kFailed;
  }
  if (interrupted) status = SubjectStatus::kInterrupted;
  if (!interrupted) {
    step("report");
    StageOutcome st("report", StageKind::kReport);
    try {
      const std::string cmp = truthComparisonJson(s_, dir_.string());
      if (!cmp.empty()) {
        io::writeFileAtomic((dir_ / "truth.json").string(), cmp);
        st.outputs.push_back("truth.json");
        st.figures = truthSummary(cmp);
      }
      if (study_.outputs.html_report) {
        io::writeFileAtomic((dir_ / "report.html").string(),
                            subjectReportHtml(manifest(status, inputs, config_sha).dump(), dir_.string()));
        st.outputs.push_back("report.html");
      }
    } catch (const std::exception& e) {
      st.fail(StageStatus::kError, e.what());
      status = SubjectStatus::kError;
    }
    finishStage(st);
    if (interrupted) status = SubjectStatus::kInterrupted;
  }
  out_.status = status;
  // run.json last: a complete one means every output above it is complete.
  try {
    io::writeFileAtomic((dir_ / "run.json").string(), manifest(status, inputs, config_sha).dump(2) + "\n");
  } catch (const std::exception& e) {
    rep_.log(LogLevel::kError, s_.name + ": " + e.what());
    out_.status = SubjectStatus::kError;
  }
  return out_;
}

/// The study's run.json and index.html, from every subject's run.json in the
/// output folder (so the last shard to finish writes the complete index).
void writeStudyFiles(const StudyConfig& study, const fs::path& out, const std::string& started, Reporter& rep) {
  json subjects = json::array();
  for (const SubjectConfig& s : study.subjects) {
    const json m = readJson(out / s.name / "run.json");
    json row;
    row["subject"] = s.name;
    row["status"] = m.is_object() ? m.value("status", "unknown") : "not run";
    row["finished_utc"] = m.is_object() ? m.value("finished_utc", "") : "";
    row["stages"] = m.is_object() ? m.value("stages", json::array()) : json::array();
    subjects.push_back(row);
  }
  json j;
  j["study"] = study.study;
  j["config_file"] = study.path;
  try {
    j["config_sha256"] = io::digestFile(study.path).sha256;
  } catch (const std::exception&) {
    j["config_sha256"] = "";
  }
  j["pivotal_version"] = version();
  j["git_revision"] = gitRevision();
  j["libraries"] = librariesJson();
  j["started_utc"] = started;
  j["finished_utc"] = utcTimestamp();
  j["subjects"] = subjects;
  try {
    io::writeFileAtomic((out / "run.json").string(), j.dump(2) + "\n");
    if (study.outputs.html_report) io::writeFileAtomic((out / "index.html").string(), studyIndexHtml(j.dump()));
  } catch (const std::exception& e) {
    rep.log(LogLevel::kError, study.study + ": " + e.what());
  }
}

}  // namespace

int BatchResult::exitCode() const {
  if (signal == SIGINT) return 130;
  if (signal == SIGTERM) return 143;
  if (signal != 0) return 128 + signal;
  int code = 0;
  for (const auto& s : subjects) {
    if (s.status == SubjectStatus::kError)
      code = 2;
    else if ((s.status == SubjectStatus::kFailed || s.status == SubjectStatus::kInterrupted) && code == 0)
      code = 1;
  }
  return code;
}

BatchResult runBatch(const std::vector<StudyConfig>& studies, const BatchOptions& options) {
  if (options.jobs < 1) throw std::invalid_argument("--jobs must be >= 1");
  if (options.shard_count < 1 || options.shard_index < 1 || options.shard_index > options.shard_count)
    throw std::invalid_argument("--shard I/N needs 1 <= I <= N");
  struct Job {
    const StudyConfig* study;
    const SubjectConfig* subject;
    fs::path out;
  };
  std::vector<Job> all;
  std::map<std::string, std::string> where;  // out/subject → config, to refuse collisions
  for (const StudyConfig& st : studies) {
    const fs::path out = options.out.empty() ? fs::path(st.output) : fs::absolute(options.out);
    for (const SubjectConfig& s : st.subjects) {
      const std::string key = (out / s.name).lexically_normal().string();
      const std::string from = s.config_file + (s.pointer.empty() ? "" : " " + s.pointer);
      if (!where.emplace(key, from).second)
        throw std::invalid_argument("two subjects write to " + key + ": " + where[key] + " and " + from);
      all.push_back({&st, &s, out});
    }
  }
  std::vector<Job> jobs;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (static_cast<int>(i % static_cast<std::size_t>(options.shard_count)) == options.shard_index - 1)
      jobs.push_back(all[i]);
  BatchResult result;
  result.subjects.resize(jobs.size());
  Reporter rep(options);
  const std::string started = utcTimestamp();
  // Set with release by the worker as the last thing it does for a job, read
  // with acquire below: the hand-over does not lean only on TBB's join, which
  // ThreadSanitizer cannot see inside the uninstrumented libtbb.
  std::vector<std::atomic<char>> ran(jobs.size());
  for (std::atomic<char>& r : ran) r.store(0, std::memory_order_relaxed);
  tbb::task_arena arena(options.jobs);
  arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, jobs.size(), 1),
        [&](const tbb::blocked_range<std::size_t>& r) {
          for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Job& job = jobs[i];
            if (options.stop != nullptr && options.stop->load() != 0) continue;  // not started: left for a re-run
            SubjectRunner runner(*job.study, *job.subject, job.out, options, rep);
            result.subjects[i] = runner.run();
            rep.progress(BatchProgress::subjectDone(job.subject->name, result.subjects[i].status));
            ran[i].store(1, std::memory_order_release);  // the job's last access
          }
        },
        tbb::simple_partitioner());
  });
  std::vector<SubjectOutcome> kept;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (ran[i].load(std::memory_order_acquire) != 0) {
      kept.push_back(result.subjects[i]);
    } else {
      SubjectOutcome o;
      o.study = jobs[i].study->study;
      o.subject = jobs[i].subject->name;
      o.status = SubjectStatus::kInterrupted;
      // A row for the summary table only (never written): its kind is not shown.
      o.stages.emplace_back("-", StageKind::kInputs, StageStatus::kNotRun, "stopped before it started");
      kept.push_back(o);
    }
  }
  result.subjects = kept;
  if (options.stop != nullptr) result.signal = options.stop->load();
  std::set<std::string> written;
  for (const StudyConfig& st : studies) {
    const fs::path out = options.out.empty() ? fs::path(st.output) : fs::absolute(options.out);
    if (written.insert(out.string()).second || studies.size() == 1) writeStudyFiles(st, out, started, rep);
  }
  return result;
}

std::string summaryTable(const BatchResult& result) {
  std::vector<std::vector<std::string>> rows{{"subject", "stage", "status", "figures"}};
  for (const auto& s : result.subjects) {
    bool first = true;
    for (const auto& st : s.stages) {
      std::string status = toString(st.status);
      if (s.status == SubjectStatus::kSkipped) status += " (skipped, unchanged)";
      std::string fig = st.figures;
      if (!st.message.empty() && st.status != StageStatus::kOk) fig += (fig.empty() ? "" : "; ") + st.message;
      rows.push_back({first ? s.subject : "", st.name, status, fig});
      first = false;
    }
  }
  std::vector<std::size_t> width(4, 0);
  for (const auto& r : rows)
    for (std::size_t c = 0; c < 3; ++c) width[c] = std::max(width[c], r[c].size());
  std::ostringstream out;
  for (const auto& r : rows) {
    for (std::size_t c = 0; c < 3; ++c) out << r[c] << std::string(width[c] - r[c].size() + 2, ' ');
    out << r[3] << "\n";
  }
  return out.str();
}

}  // namespace pivotal::pipeline
