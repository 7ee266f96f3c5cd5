// The batch runner: subjects in parallel (oneTBB), stages in order within a
// subject, each stage's result kept in memory for the truth comparison and
// the report, provenance in run.json, skip-unchanged, and stops at safe points.
#include "pivotal/batch/batch_run.h"

#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include "pivotal/cal/numbers.h"
#include "pivotal/calibrate/calibration.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/file_hash.h"
#include "pivotal/io/json_util.h"
#include "pivotal/io/library_versions.h"
#include "pivotal/io/version.h"
#include "pivotal/report/report_html.h"
#include "pivotal/report/truth_compare.h"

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

BuildInfo currentBuild() {
  BuildInfo b;
  b.pivotal_version = version();
  b.git_revision = gitRevision();
  b.libraries = libraryVersions();
  return b;
}

// ---- run.json, of a subject and of a study: written here and only here ----

void putBuild(json& j, const BuildInfo& b) {
  j["pivotal_version"] = b.pivotal_version;
  j["git_revision"] = b.git_revision;
  json libs;
  for (const auto& [name, v] : b.libraries) libs[name] = v;
  j["libraries"] = libs;
}

json stagesJson(const std::vector<StageOutcome>& stages) {
  json out = json::array();
  for (const StageOutcome& st : stages)
    out.push_back({{"name", st.name},
                   {"kind", toString(st.kind)},
                   {"status", toString(st.status)},
                   {"message", st.message},
                   {"figures", st.figures},
                   {"outputs", st.outputs}});
  return out;
}

json inputsJson(const std::vector<InputFile>& inputs) {
  json out = json::array();
  for (const InputFile& i : inputs)
    out.push_back({{"role", i.role}, {"path", i.path}, {"size_bytes", i.size_bytes}, {"sha256", i.sha256}});
  return out;
}

json headlineJson(const Headline& h);  // below, with the reading of run.json

std::string studyJson(const StudySummary& s) {
  json subjects = json::array();
  for (const StudySubject& row : s.subjects) {
    json r;
    r["subject"] = row.subject;
    r["status"] = row.statusText();
    r["finished_utc"] = row.finished_utc;
    r["stages"] = stagesJson(row.stages);
    if (row.headline) r["headline"] = headlineJson(*row.headline);
    subjects.push_back(r);
  }
  json j;
  j["study"] = s.study;
  j["config_file"] = s.config_file;
  j["config_sha256"] = s.config_sha256;
  putBuild(j, s.build);
  j["started_utc"] = s.started_utc;
  j["finished_utc"] = s.finished_utc;
  j["subjects"] = subjects;
  return io::dumpJson(j, 2) + "\n";
}

// ---- reading a subject's run.json back ----

/// What a later run needs of a subject's earlier run.json: the skip check
/// (config, inputs, revision, status) and the study index (status and stages
/// of the subjects this run did not write).
struct PreviousRun {
  std::string config_sha256, git_revision, finished_utc;
  std::optional<SubjectStatus> status;
  std::optional<std::vector<InputFile>> inputs;  ///< nullopt: missing, or not as run.json writes them
  std::vector<StageOutcome> stages;              ///< those it holds as run.json writes them
  std::optional<Headline> headline;
};

json headlineJson(const Headline& h) {
  return {{"tre_mm", io::finiteOrNull<json>(h.tre_mm)},
          {"tre95_mm", io::finiteOrNull<json>(h.tre95_mm)},
          {"tre_where", h.tre_where},
          {"true_tre_mm", io::finiteOrNull<json>(h.true_tre_mm)},
          {"tip_sd_mm", io::finiteOrNull<json>(h.tip_sd_mm)},
          {"calibration_rms_mm", io::finiteOrNull<json>(h.calibration_rms_mm)},
          {"verdict", h.verdict},
          {"reason", h.reason}};
}

// A run.json's `headline`, as headlineJson writes it (nullopt otherwise).
std::optional<Headline> headlineOf(const json& j) {
  if (!j.is_object()) return std::nullopt;
  Headline h;
  const auto num = [&j](const char* key, double& out) {
    const auto it = j.find(key);
    if (it != j.end() && it->is_number()) out = it->get<double>();
  };
  num("tre_mm", h.tre_mm);
  num("tre95_mm", h.tre95_mm);
  num("true_tre_mm", h.true_tre_mm);
  num("tip_sd_mm", h.tip_sd_mm);
  num("calibration_rms_mm", h.calibration_rms_mm);
  for (const char* key : {"tre_where", "verdict", "reason"}) {
    const auto it = j.find(key);
    if (it == j.end()) continue;
    if (!it->is_string()) return std::nullopt;
    (std::string(key) == "tre_where" ? h.tre_where
     : std::string(key) == "verdict" ? h.verdict
                                     : h.reason) = it->get<std::string>();
  }
  return h;
}

std::string textOf(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
}

std::optional<InputFile> inputOf(const json& j) {
  if (!j.is_object() || j.size() != 4 || !j.contains("role") || !j["role"].is_string() || !j.contains("path") ||
      !j["path"].is_string() || !j.contains("size_bytes") || !j["size_bytes"].is_number_integer() ||
      !j.contains("sha256") || !j["sha256"].is_string())
    return std::nullopt;
  InputFile f;
  f.role = j["role"].get<std::string>();
  f.path = j["path"].get<std::string>();
  f.size_bytes = j["size_bytes"].get<std::uint64_t>();
  f.sha256 = j["sha256"].get<std::string>();
  return f;
}

std::optional<StageOutcome> stageOf(const json& j) {
  if (!j.is_object()) return std::nullopt;
  const auto kind = parseStageKind(textOf(j, "kind"));
  const auto status = parseStageStatus(textOf(j, "status"));
  if (!kind || !status) return std::nullopt;
  StageOutcome st(textOf(j, "name"), *kind, *status, textOf(j, "message"));
  st.figures = textOf(j, "figures");
  const auto outputs = j.find("outputs");
  if (outputs != j.end() && outputs->is_array())
    for (const auto& o : *outputs)
      if (o.is_string()) st.outputs.push_back(o.get<std::string>());
  return st;
}

/// nullopt when the file is absent, not JSON, or not an object.
std::optional<PreviousRun> readRunJson(const fs::path& path) {
  const json m = io::loadJsonOrNull(path);
  if (!m.is_object()) return std::nullopt;
  PreviousRun p;
  p.config_sha256 = textOf(m, "config_sha256");
  p.git_revision = textOf(m, "git_revision");
  p.finished_utc = textOf(m, "finished_utc");
  p.status = parseSubjectStatus(textOf(m, "status"));
  const auto inputs = m.find("inputs");
  if (inputs != m.end() && inputs->is_array()) {
    p.inputs.emplace();
    for (const auto& i : *inputs) {
      const std::optional<InputFile> f = inputOf(i);
      if (!f) {
        p.inputs.reset();
        break;
      }
      p.inputs->push_back(*f);
    }
  }
  const auto stages = m.find("stages");
  if (stages != m.end() && stages->is_array())
    for (const auto& st : *stages)
      if (auto o = stageOf(st)) p.stages.push_back(*o);
  if (const auto h = m.find("headline"); h != m.end()) p.headline = headlineOf(*h);
  return p;
}

// ---- the runner ----

/// The input files of a subject, by role (their digests not yet taken).
std::vector<InputFile> subjectInputs(const SubjectConfig& s) {
  std::vector<InputFile> in;
  auto add = [&in](std::string role, const std::string& path) {
    InputFile f;
    f.role = std::move(role);
    f.path = path;
    in.push_back(f);
  };
  if (s.tool.calibrates())
    add("calibration recording", s.tool.calibration_source.path);
  else
    add("tool file", s.tool.tool_file);
  if (!s.tool.calibration_truth.empty()) add("calibration truth", s.tool.calibration_truth);
  for (const auto& sc : s.sessions) {
    add(sc.name + " recording", sc.source.path);
    if (!sc.truth.empty()) add(sc.name + " truth", sc.truth);
    if (!sc.mesh.empty()) add(sc.name + " mesh", sc.mesh);
    if (!sc.model_landmarks.empty()) add(sc.name + " model landmarks", sc.model_landmarks);
    if (!sc.registration.targets.empty()) add(sc.name + " TRE targets", sc.registration.targets);
  }
  return in;
}

/// The files a subject's run may write into its folder `dir`.
std::vector<fs::path> plannedOutputs(const StudyConfig& study, const SubjectConfig& s, const fs::path& dir) {
  std::vector<fs::path> out = {dir / "run.json", dir / "report.html", dir / "truth.json"};
  if (s.tool.calibrates())
    for (const char* n : {"report.json", "tool.json", "stylus.xml"}) out.push_back(dir / "calibration" / n);
  for (const SessionConfig& sc : s.sessions) {
    const fs::path d = dir / sc.name;
    const bool landmarks = sc.mode == DigitizeMode::kLandmarks;
    for (const std::string& ext : landmarks ? study.outputs.landmark_formats : study.outputs.sweep_formats)
      out.push_back(d / ((landmarks ? "landmarks" : "sweep") + ext));
    out.push_back(d / "report.json");
    if (!sc.registers()) continue;
    if (landmarks) out.push_back(d / "landmarks.json");
    for (const char* n : {"registration.json", "model.tfm", landmarks ? "landmarks_model.mrk.json" : "registered.pcd"})
      out.push_back(d / n);
  }
  return out;
}

/// A study's output folder, made before any subject runs: one that is a file,
/// sits under a file or cannot be made or written to is bad usage, said with
/// its cause, never left to each output to fail on.
void prepareOutputFolder(const fs::path& out) {
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_directory(out, ec))
    throw std::invalid_argument("output folder " + out.string() + ": is a file, not a folder");
  fs::create_directories(out, ec);
  if (ec) {
    std::string cause = ec.message();
    for (fs::path up = out.parent_path(); !up.empty() && up != up.parent_path(); up = up.parent_path())
      if (std::error_code e; fs::exists(up, e) && !fs::is_directory(up, e))
        cause = up.string() + " is a file, not a folder";
    throw std::invalid_argument("cannot create the output folder " + out.string() + ": " + cause);
  }
  if (::access(out.c_str(), W_OK | X_OK) != 0)
    throw std::invalid_argument("cannot write in the output folder " + out.string() + ": " + std::strerror(errno));
}

/// Refuses a run that would write over one of its own inputs (a config, a
/// recording, a mesh, ... of any subject, by device and inode), or whose
/// output is a FIFO, a device or a folder (io::checkOutputPath): before any
/// subject runs, naming the output, the input and the subject.
template <typename Jobs>
void refuseOutputsOverInputs(const std::vector<StudyConfig>& studies, const Jobs& jobs) {
  std::map<io::FileId, std::string> inputs;  // identity → what it is
  for (const StudyConfig& st : studies) {
    if (const auto id = io::fileIdentity(st.path)) inputs.emplace(*id, "the config " + st.path);
    for (const SubjectConfig& s : st.subjects) {
      if (const auto id = io::fileIdentity(s.config_file)) inputs.emplace(*id, "the config " + s.config_file);
      for (const InputFile& f : subjectInputs(s))
        if (const auto id = io::fileIdentity(f.path))
          inputs.emplace(*id, "subject " + s.name + "'s input (" + f.role + ") " + f.path);
    }
  }
  const auto check = [&](const fs::path& output, const std::string& whose) {
    (void)io::checkOutputPath(output.string());  // a FIFO, a device, a folder, a folder under a file
    const auto id = io::fileIdentity(output.string());
    if (!id) return;
    const auto it = inputs.find(*id);
    if (it != inputs.end())
      throw std::invalid_argument(output.string() + " (" + whose + ") is the same file as " + it->second +
                                  ": running would overwrite an input; choose another output folder (--out)");
  };
  for (const auto& job : jobs) {
    for (const fs::path& o : plannedOutputs(*job.study, *job.subject, job.out / job.subject->name))
      check(o, "an output of subject " + job.subject->name);
    check(job.out / "run.json", "the study's run.json");
    check(job.out / "index.html", "the study's index.html");
  }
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

/// The key figures of a registration for the summary.
std::string registrationFigures(const RegisterRun& run) {
  std::string figures;
  if (run.landmarks) {
    double worst = 0.0;
    for (const TargetTre& t : run.landmarks->predicted_tre) worst = std::max(worst, t.tre_with_tip_offset_mm);
    figures = "FRE " + fixed(run.landmarks->fre_rms_mm, 3) + " mm, predicted TRE up to " + fixed(worst, 2) + " mm";
  }
  if (run.surface)
    figures += (figures.empty() ? "" : "; ") + std::string("surface rms ") + fixed(run.surface->rms_mm, 3) + " mm";
  return figures;
}

/// One subject through its stages. Each stage's result stays in memory until
/// the report is made from them.
class SubjectRunner {
 public:
  SubjectRunner(const StudyConfig& study, const SubjectConfig& subject, const fs::path& out, const BatchOptions& opt,
                Reporter& reporter)
      : study_(study),
        s_(subject),
        dir_(out / subject.name),
        opt_(opt),
        rep_(reporter),
        tool_file_(s_.tool.tool_file) {}

  SubjectOutcome run();

 private:
  // The parts of run(), in order.
  bool hashInputs();
  bool unchangedSinceLastRun();
  void calibrate();
  void digitizeSessions();
  void registerSessions();
  [[nodiscard]] SubjectStatus statusOfStages() const;
  SubjectStatus report(SubjectStatus status);
  void writeManifest(SubjectStatus status);

  /// Runs one stage: progress, its work (an exception makes it `error`),
  /// then finishStage. Returns the stage's status.
  template <typename Work>
  StageStatus runStage(StageOutcome st, Work&& work);
  /// Records the stage, logs why it is not ok, calls the after-step hook and
  /// notes a requested stop.
  void finishStage(StageOutcome st);
  bool stopRequested() const { return opt_.stop != nullptr && opt_.stop->load() != 0; }
  void step(const std::string& name) { rep_.progress(BatchProgress::started(s_.name, name, done_, total_)); }

  // The stages' work.
  void stageCalibration(StageOutcome& st);
  void stageSession(const SessionConfig& sc, StageOutcome& st);
  void stageRegistration(const SessionConfig& sc, StageOutcome& st);
  void stageReport(SubjectStatus status, StageOutcome& st);
  /// Why the calibration left no tool file, as " (the calibration was refused)".
  [[nodiscard]] std::string calibrationProblem() const;
  /// The session (and the one it is initialised from) was digitized and is ok.
  [[nodiscard]] bool digitizedOk(const SessionConfig& sc) const;
  /// The file a session wrote its points to, for registration.
  [[nodiscard]] std::string sessionPoints(const SessionConfig& sc) const;
  /// The results so far, for the truth comparison and the report.
  [[nodiscard]] SubjectResults results() const;
  /// run.json.
  [[nodiscard]] std::string manifestJson(SubjectStatus status, const std::string& finished_utc) const;

  const StudyConfig& study_;
  const SubjectConfig& s_;
  fs::path dir_;
  const BatchOptions& opt_;
  Reporter& rep_;
  SubjectOutcome out_;
  int done_ = 0, total_ = 0;
  bool interrupted_ = false;
  Provenance provenance_;
  std::string config_, config_sha_;  ///< resolvedSubjectJson and its SHA-256
  std::string tool_file_;            ///< the tool file, given or calibrated ("": none)
  // Each stage's result as soon as it is computed (what the report shows,
  // also when writing its files failed afterwards).
  std::optional<CalibrationRun> calibration_;
  std::map<std::string, DigitizeRun> digitized_;   ///< by session name
  std::map<std::string, RegisterRun> registered_;  ///< by session name
};

template <typename Work>
StageStatus SubjectRunner::runStage(StageOutcome st, Work&& work) {
  step(st.name);
  try {
    work(st);
  } catch (const std::exception& e) {
    st.fail(StageStatus::kError, e.what());
  }
  const StageStatus status = st.status;
  finishStage(std::move(st));
  return status;
}

void SubjectRunner::finishStage(StageOutcome st) {
  if (st.status != StageStatus::kOk)
    rep_.log(st.status == StageStatus::kError ? LogLevel::kError : LogLevel::kWarn,
             s_.name + "/" + st.name + ": " + toString(st.status) + ": " + st.message);
  const std::string name = st.name;
  out_.stages.push_back(std::move(st));
  ++done_;
  rep_.progress(BatchProgress::stepDone(s_.name, name, done_, total_));
  rep_.afterStep(s_.name, name);
  if (stopRequested()) interrupted_ = true;
}

void SubjectRunner::stageCalibration(StageOutcome& st) {
  CalibrationInput in;
  in.source = s_.tool.calibration_source;
  in.tool = s_.tool.name;
  in.reference = s_.tool.calibration_reference;
  in.tip_radius_mm = s_.tool.tip_radius_mm;
  in.spin = s_.tool.spin;
  in.spin_options = s_.tool.spin_options;
  in.estimate_time_offset = s_.tool.estimate_time_offset;
  in.time_offset.range_s = s_.tool.time_offset_range_s;
  const CalibrationRun& run = calibration_.emplace(runCalibration(in, s_.tool.calibration));
  const fs::path d = dir_ / "calibration";
  writeReportJson(run, (d / "report.json").string());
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
  tool_file_ = (d / "tool.json").string();
  const cal::PivotResult& r = run.result;
  st.figures = "rms " + fixed(r.rms_error_mm, 3) + " mm, " + std::to_string(r.samples_used) + "/" +
               std::to_string(r.samples_total) + " used, min coverage " + fixed(r.coverage_deg.minCoeff(), 0) + " deg";
  if (run.spin.requested && run.spin.result.solved)
    st.figures += ", shaft 1σ " + fixed(run.spin.result.axis_sd_deg, 3) + " deg";
  if (!r.passed()) {
    std::string g;
    for (const auto& f : r.gate_failures) g += (g.empty() ? "" : "; ") + f;
    st.fail(StageStatus::kFailed, "quality gate failed: " + g);
  } else if (run.spin.requested && !run.spin.result.passed()) {
    // The tip offset stands (digitizing goes on); the shaft did not.
    std::string g = run.spin.result.refusal;
    for (const auto& f : run.spin.result.gate_failures) g += (g.empty() ? "" : "; ") + f;
    st.fail(StageStatus::kFailed, "spin calibration: " + g);
  }
}

void SubjectRunner::stageSession(const SessionConfig& sc, StageOutcome& st) {
  DigitizeInput in;
  in.source = sc.source;
  in.tool = s_.tool.name;
  in.reference = s_.reference;
  in.tool_file = tool_file_;
  in.mode = sc.mode;
  in.pairing = sc.pairing;
  in.landmarks = sc.landmarks;
  in.sweep = sc.sweep;
  const DigitizeRun& run = digitized_.emplace(sc.name, runDigitize(in)).first->second;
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
void SubjectRunner::stageRegistration(const SessionConfig& sc, StageOutcome& st) {
  RegisterInput in = sc.registration;
  in.tool_file = tool_file_;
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
  const RegisterRun& run = registered_.emplace(sc.name, runRegistration(in)).first->second;
  const fs::path d = dir_ / sc.name;
  writeRegisterOutput(run, (d / "registration.json").string());
  st.outputs.push_back(sc.name + "/registration.json");
  if (!run.solved) {
    st.fail(StageStatus::kFailed, "registration refused: " + run.refusal);
    return;
  }
  // The transform for Slicer, and the landmarks or the sweep (with its signed
  // distances: registered.pcd) in the model frame.
  for (const char* n :
       {"model.tfm", sc.mode == DigitizeMode::kLandmarks ? "landmarks_model.mrk.json" : "registered.pcd"}) {
    writeRegisterOutput(run, (d / n).string());
    st.outputs.push_back(sc.name + "/" + n);
  }
  st.figures = registrationFigures(run);
}

// Each part on its own: a truth file that cannot be compared, or a truth.json
// that cannot be written, still leaves report.html (and says why in the
// stage's message); the report shows whatever the stages before left.
void SubjectRunner::stageReport(SubjectStatus status, StageOutcome& st) {
  const SubjectResults res = results();
  std::string problems;
  const auto attempt = [&problems](const std::string& what, const auto& work) {
    try {
      work();
    } catch (const std::exception& e) {
      problems += (problems.empty() ? "" : "; ") + what + ": " + e.what();
    }
  };
  std::optional<TruthComparison> truth;
  attempt("the comparison with the truth", [&] { truth = compareWithTruth(res); });
  if (truth) {
    st.figures = truthSummary(*truth);
    attempt("truth.json", [&] {
      io::writeFileAtomic((dir_ / "truth.json").string(), truthJson(*truth));
      st.outputs.push_back("truth.json");
    });
  }
  attempt("the headline figures",
          [&] { out_.headline = pipeline::headlineOf(res, truth ? &*truth : nullptr, study_.goals); });
  if (study_.outputs.html_report)
    attempt("report.html", [&] {
      SubjectReport r;
      r.subject = s_.name;
      r.study = study_.study;
      r.status = status;
      r.stages = out_.stages;
      r.provenance = provenance_;
      r.results = res;
      r.truth = truth ? &*truth : nullptr;
      r.goals = study_.goals;
      io::writeFileAtomic((dir_ / "report.html").string(), subjectReportHtml(r));
      st.outputs.push_back("report.html");
    });
  if (!problems.empty()) st.fail(StageStatus::kError, problems);
}

SubjectResults SubjectRunner::results() const {
  SubjectResults r;
  r.calibration = calibration_ ? &*calibration_ : nullptr;
  if (s_.tool.calibrates()) r.calibration_truth = s_.tool.calibration_truth;
  for (const SessionConfig& sc : s_.sessions) {
    SessionResults s;
    s.name = sc.name;
    s.mode = sc.mode;
    s.truth = sc.truth;
    s.mesh = sc.mesh;
    s.mesh_units = sc.mesh_units;
    const auto d = digitized_.find(sc.name);
    s.digitized = d != digitized_.end() ? &d->second : nullptr;
    const auto g = registered_.find(sc.name);
    s.registration = g != registered_.end() ? &g->second : nullptr;
    r.sessions.push_back(s);
  }
  return r;
}

std::string SubjectRunner::manifestJson(SubjectStatus status, const std::string& finished_utc) const {
  json m;
  m["subject"] = s_.name;
  m["study"] = study_.study;
  m["status"] = toString(status);
  m["config_file"] = s_.config_file;
  m["config_pointer"] = s_.pointer;
  m["config_sha256"] = config_sha_;
  m["config"] = json::parse(config_);
  m["inputs"] = inputsJson(provenance_.inputs);
  putBuild(m, provenance_.build);
  m["started_utc"] = provenance_.started_utc;
  m["finished_utc"] = finished_utc;
  m["stages"] = stagesJson(out_.stages);
  if (out_.headline) m["headline"] = headlineJson(*out_.headline);
  return io::dumpJson(m, 2) + "\n";
}

// Provenance first: the inputs' hashes decide whether this subject may be
// skipped. False (the subject is in error) when an input cannot be read.
bool SubjectRunner::hashInputs() {
  try {
    for (InputFile& f : subjectInputs(s_)) {
      const io::FileDigest d = io::digestFile(f.path);
      f.size_bytes = d.size_bytes;
      f.sha256 = d.sha256;
      provenance_.inputs.push_back(f);
    }
  } catch (const std::exception& e) {
    out_.status = SubjectStatus::kError;
    out_.stages.emplace_back("inputs", StageKind::kInputs, StageStatus::kError, e.what());
    rep_.log(LogLevel::kError, s_.name + ": " + e.what());
    return false;
  }
  return true;
}

// The same config, inputs and revision as a complete (or failed) run: the
// subject is skipped with the stages of that run. Its run.json is all there
// is of the previous run, so it is read back here.
bool SubjectRunner::unchangedSinceLastRun() {
  if (opt_.force) return false;
  const std::optional<PreviousRun> previous = readRunJson(dir_ / "run.json");
  if (!previous || previous->config_sha256 != config_sha_ || previous->git_revision != gitRevision() ||
      previous->inputs != provenance_.inputs ||
      (previous->status != SubjectStatus::kComplete && previous->status != SubjectStatus::kFailed))
    return false;
  out_.status = SubjectStatus::kSkipped;
  out_.stages = previous->stages;
  rep_.log(LogLevel::kInfo,
           s_.name + ": unchanged since its last run (" + previous->finished_utc + "), skipped; --force runs it again");
  return true;
}

void SubjectRunner::calibrate() {
  runStage(StageOutcome("calibration", StageKind::kCalibration), [&](StageOutcome& st) { stageCalibration(st); });
}

void SubjectRunner::digitizeSessions() {
  for (const SessionConfig& sc : s_.sessions) {
    if (interrupted_) break;
    StageOutcome st(sc.name, sc.mode == DigitizeMode::kLandmarks ? StageKind::kLandmarks : StageKind::kSweep);
    if (tool_file_.empty()) {
      st.fail(StageStatus::kNotRun, "no tool calibration" + calibrationProblem());
      out_.stages.push_back(st);
      continue;
    }
    runStage(st, [&](StageOutcome& o) { stageSession(sc, o); });
  }
}

std::string SubjectRunner::calibrationProblem() const {
  for (const StageOutcome& o : out_.stages) {
    if (o.kind != StageKind::kCalibration) continue;
    if (calibration_ && !calibration_->result.solved) return " (the calibration was refused)";
    if (o.status == StageStatus::kError) return " (the calibration stage ended in error)";
    return " (the calibration stage is " + toString(o.status) + ")";
  }
  return {};
}

bool SubjectRunner::digitizedOk(const SessionConfig& sc) const {
  bool found = false;
  for (const StageOutcome& o : out_.stages) {
    if (o.name != sc.name && o.name != sc.initialise_from) continue;
    found = true;
    if (o.status != StageStatus::kOk) return false;
  }
  return found;
}

// Once every session is digitized: a sweep starts from a landmarks session's result.
void SubjectRunner::registerSessions() {
  for (const SessionConfig& sc : s_.sessions) {
    if (interrupted_ || !sc.registers()) continue;
    StageOutcome st(sc.name + ":registration", StageKind::kRegistration);
    if (!digitizedOk(sc)) {
      st.fail(StageStatus::kNotRun, "its digitized points are missing or failed");
      out_.stages.push_back(st);
      continue;
    }
    runStage(st, [&](StageOutcome& o) { stageRegistration(sc, o); });
  }
}

// error when a stage had bad input, else failed when one failed or did not run.
SubjectStatus SubjectRunner::statusOfStages() const {
  SubjectStatus status = SubjectStatus::kComplete;
  for (const StageOutcome& st : out_.stages) {
    if (st.status == StageStatus::kError)
      status = SubjectStatus::kError;
    else if ((st.status == StageStatus::kFailed || st.status == StageStatus::kNotRun) &&
             status == SubjectStatus::kComplete)
      status = SubjectStatus::kFailed;
  }
  return status;
}

// truth.json and report.html, from the results in memory; `status` is the
// subject's over the stages before it, and comes back updated.
SubjectStatus SubjectRunner::report(SubjectStatus status) {
  const StageStatus done =
      runStage(StageOutcome("report", StageKind::kReport), [&](StageOutcome& st) { stageReport(status, st); });
  if (done == StageStatus::kError) status = SubjectStatus::kError;
  if (interrupted_) status = SubjectStatus::kInterrupted;
  return status;
}

// run.json last: a complete one means every output above it is complete.
void SubjectRunner::writeManifest(SubjectStatus status) {
  out_.status = status;
  try {
    const std::string finished = utcTimestamp();
    io::writeFileAtomic((dir_ / "run.json").string(), manifestJson(status, finished));
    out_.finished_utc = finished;
  } catch (const std::exception& e) {
    rep_.log(LogLevel::kError, s_.name + ": " + e.what());
    out_.status = SubjectStatus::kError;
  }
}

SubjectOutcome SubjectRunner::run() {
  out_.study = study_.study;
  out_.subject = s_.name;
  out_.folder = dir_.string();
  provenance_.started_utc = utcTimestamp();
  provenance_.build = currentBuild();
  config_ = resolvedSubjectJson(s_, study_.outputs);
  config_sha_ = io::sha256Hex(config_);
  total_ = static_cast<int>(s_.sessions.size()) + (s_.tool.calibrates() ? 1 : 0) + 1;
  for (const SessionConfig& sc : s_.sessions) total_ += sc.registers() ? 1 : 0;
  step("inputs");
  if (!hashInputs() || unchangedSinceLastRun()) return out_;
  // A run that dies without a trace (power cut, SIGKILL) must not leave the
  // previous run.json claiming the outputs now half rewritten are complete.
  std::error_code ec;
  fs::remove(dir_ / "run.json", ec);
  if (s_.tool.calibrates()) calibrate();
  digitizeSessions();
  registerSessions();
  SubjectStatus status = statusOfStages();
  if (interrupted_)
    status = SubjectStatus::kInterrupted;
  else
    status = report(status);
  writeManifest(status);
  return out_;
}

/// The study's run.json and index.html, over every subject of the study: of
/// those whose run.json this run wrote, from `written` (by folder); of the
/// others (another shard's, skipped or not started), from their run.json in
/// the output folder, the only trace of them there is.
void writeStudyFilesOnce(const StudyConfig& study, const fs::path& out, const std::string& started,
                         const std::map<std::string, const SubjectOutcome*>& written, Reporter& rep) {
  StudySummary sum;
  for (const SubjectConfig& s : study.subjects) {
    StudySubject row;
    row.subject = s.name;
    const auto it = written.find((out / s.name).string());
    if (it != written.end()) {
      row.ran = true;
      row.status = it->second->status;
      row.finished_utc = it->second->finished_utc;
      row.stages = it->second->stages;
      row.headline = it->second->headline;
    } else if (const std::optional<PreviousRun> m = readRunJson(out / s.name / "run.json")) {
      row.ran = true;
      row.status = m->status;
      row.finished_utc = m->finished_utc;
      row.stages = m->stages;
      row.headline = m->headline;
    }
    sum.subjects.push_back(row);
  }
  sum.study = study.study;
  sum.config_file = study.path;
  try {
    sum.config_sha256 = io::digestFile(study.path).sha256;
  } catch (const std::exception&) {
    sum.config_sha256 = "";
  }
  sum.build = currentBuild();
  sum.started_utc = started;
  sum.finished_utc = utcTimestamp();
  try {
    io::writeFileAtomic((out / "run.json").string(), studyJson(sum));
    if (study.outputs.html_report) io::writeFileAtomic((out / "index.html").string(), studyIndexHtml(sum));
  } catch (const std::exception& e) {
    rep.log(LogLevel::kError, study.study + ": " + e.what());
  }
}

/// The run.json of each subject this run did not write, as it is now ("null"
/// when there is none).
std::vector<std::string> othersRunJson(const StudyConfig& study, const fs::path& out,
                                       const std::map<std::string, const SubjectOutcome*>& written) {
  std::vector<std::string> now;
  for (const SubjectConfig& s : study.subjects)
    if (written.count((out / s.name).string()) == 0)
      now.push_back(io::loadJsonOrNull(out / s.name / "run.json").dump());
  return now;
}

/// writeStudyFilesOnce, again while another shard's subject's run.json
/// changed in the meantime. Two shards that end together could otherwise
/// leave the index of the one that read the folder first but renamed its
/// files last. With the second look, the files renamed last list every
/// subject whose run.json was there at that look, and a run.json written
/// after it is followed by its own shard's study files: so once every shard
/// has ended, the study files list every subject a shard finished.
void writeStudyFiles(const StudyConfig& study, const fs::path& out, const std::string& started,
                     const std::map<std::string, const SubjectOutcome*>& written, const BatchOptions& options,
                     Reporter& rep) {
  for (int pass = 0; pass < 100; ++pass) {
    const std::vector<std::string> before = othersRunJson(study, out, written);
    writeStudyFilesOnce(study, out, started, written, rep);
    if (options.after_study_files) options.after_study_files(out.string(), pass);
    if (othersRunJson(study, out, written) == before) return;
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
    Job(const StudyConfig& st, const SubjectConfig& s, fs::path o) : study(&st), subject(&s), out(std::move(o)) {}
    const StudyConfig* study;
    const SubjectConfig* subject;
    fs::path out;  ///< the study's output folder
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
      all.emplace_back(st, s, out);
    }
  }
  std::vector<Job> jobs;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (static_cast<int>(i % static_cast<std::size_t>(options.shard_count)) == options.shard_index - 1)
      jobs.push_back(all[i]);
  // Before any subject runs: outputs that can be written, none over an input.
  for (const StudyConfig& st : studies)
    prepareOutputFolder(options.out.empty() ? fs::path(st.output) : fs::absolute(options.out));
  refuseOutputsOverInputs(studies, jobs);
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
  std::map<std::string, const SubjectOutcome*> manifests;  // subject folder → its outcome, when run.json was written
  for (const SubjectOutcome& o : result.subjects)
    if (!o.finished_utc.empty()) manifests.emplace(o.folder, &o);
  std::set<std::string> written;
  for (const StudyConfig& st : studies) {
    const fs::path out = options.out.empty() ? fs::path(st.output) : fs::absolute(options.out);
    if (written.insert(out.string()).second || studies.size() == 1)
      writeStudyFiles(st, out, started, manifests, options, rep);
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
