// The study config of `pivotal run` / `pivotal validate`: structure, path
// resolution, cross-checks and the checks of the inputs themselves.
#include "pivotal/batch/run_config.h"

#include <glob.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "config_fields.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/input_file.h"
#include "pivotal/io/json_util.h"
#include "pivotal/io/markups_io.h"
#include "pivotal/io/mesh_io.h"
#include "pivotal/io/tool_file.h"
#include "pivotal/io/tool_stream.h"

namespace pivotal::pipeline {
namespace {

namespace fs = std::filesystem;
using config::Issues;
using config::json;
using config::Reader;

std::string absolutePath(const std::string& p, const fs::path& base) {
  if (p.empty() || p.rfind("igtl://", 0) == 0) return p;
  fs::path q(p);
  if (q.is_relative()) q = base / q;
  return q.lexically_normal().string();
}

void absolutizeKey(json& obj, const char* key, const fs::path& base) {
  if (!obj.is_object()) return;
  auto it = obj.find(key);
  if (it != obj.end() && it->is_string()) *it = absolutePath(it->get<std::string>(), base);
}

void absolutizeSource(json& obj, const char* key, const fs::path& base) {
  if (!obj.is_object()) return;
  auto it = obj.find(key);
  if (it == obj.end()) return;
  if (it->is_string())
    *it = absolutePath(it->get<std::string>(), base);
  else
    absolutizeKey(*it, "path", base);
}

// Every path a tool object names, made absolute against the file it is written in.
json absolutizeTool(json tool, const fs::path& base) {
  absolutizeKey(tool, "tool_file", base);
  if (tool.is_object() && tool.contains("calibration")) {
    json& c = tool["calibration"];
    absolutizeSource(c, "source", base);
    absolutizeKey(c, "truth", base);
  }
  return tool;
}

json absolutizeSession(json s, const fs::path& base) {
  absolutizeSource(s, "source", base);
  for (const char* k : {"truth", "mesh", "model_landmarks"}) absolutizeKey(s, k, base);
  if (s.is_object() && s.contains("registration"))
    for (const char* k : {"targets", "init"}) absolutizeKey(s["registration"], k, base);
  return s;
}

// Byte offset → "line L, column C" for a JSON syntax error.
std::string lineColumn(const std::string& text, std::size_t byte) {
  std::size_t line = 1, col = 1;
  for (std::size_t i = 0; i + 1 < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(col);
}

// A config is a few kilobytes; a file far beyond that is not one, and a
// device or pipe named as a subject file (/dev/zero) would never end.
constexpr std::uintmax_t kMaxConfigBytes = std::uintmax_t{16} << 20;
// Configs nest about six levels deep. Copying and merging JSON recurses, so a
// hostile file of a million '[' must be refused before it reaches them.
constexpr int kMaxConfigDepth = 64;

std::string readText(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) io::throwInputError(path, 0, "is a folder, expected a config file");
  if (fs::exists(path, ec) || fs::is_symlink(fs::symlink_status(path, ec)))
    io::requireRegularFile(path, "a config file");
  const std::uintmax_t bytes = fs::file_size(path, ec);
  if (!ec && bytes > kMaxConfigBytes)
    io::throwInputError(path, 0, "is " + std::to_string(bytes) + " bytes, more than a config file can be (16 MiB)");
  std::ifstream in(path, std::ios::binary);
  if (!in) io::throwInputError(path, 0, "cannot open the config file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct TooDeep {};

bool parseJson(const std::string& text, const std::string& file, json& out, Issues& issues) {
  try {
    out = json::parse(text, [](int depth, json::parse_event_t, json&) {
      if (depth > kMaxConfigDepth) throw TooDeep{};
      return true;
    });
    return true;
  } catch (const json::parse_error& e) {
    issues.list.push_back({file, "", "not valid JSON at " + lineColumn(text, e.byte) + " (" + e.what() + ")"});
  } catch (const TooDeep&) {
    issues.list.push_back(
        {file, "", "nested deeper than " + std::to_string(kMaxConfigDepth) + " levels: not a pivotal config"});
  }
  out = json();
  return false;
}

void readSource(const json& v, const std::string& pointer, Issues& issues, io::SourceSpec& spec) {
  if (v.is_string()) {
    spec.path = v.get<std::string>();
  } else {
    Reader r(v, pointer, issues);
    config::visit(r, spec);
    r.finish();
  }
  if (spec.path.empty()) issues.add(pointer, "the recording's path is empty");
  if (spec.path.rfind("igtl://", 0) == 0)
    issues.add(pointer, "live sources are not supported by pivotal run: record the session first (pivotal record)");
}

// Every problem of a section's settings, at the section's pointer (a nested
// struct's at its own), each naming its key.
void addProblems(const cal::SettingProblems& problems, const std::string& pointer, Issues& issues) {
  for (const cal::SettingProblem& p : problems) {
    const std::string at = p.section().empty() ? pointer : pointer + "/" + p.section();
    issues.add(at, p.label.empty() ? p.text() : p.text() + " (" + p.key() + ")");
  }
}

ToolConfig readTool(const json& j, const std::string& pointer, Issues& issues) {
  ToolConfig t;
  Reader r(j, pointer, issues);
  r.text("name", t.name);
  r.text("tool_file", t.tool_file);
  if (const json* c = r.child("calibration")) {
    Reader rc(*c, r.at("calibration"), issues);
    if (const json* s = rc.child("source")) readSource(*s, rc.at("source"), issues, t.calibration_source);
    rc.text("reference", t.calibration_reference);
    rc.num("tip_radius_mm", t.tip_radius_mm, "mm");
    rc.text("truth", t.calibration_truth);
    rc.flag("spin", t.spin);
    if (const json* g = rc.child("spin_gates")) {
      Reader rg(*g, rc.at("spin_gates"), issues);
      config::visit(rg, t.spin_options);
      rg.finish();
      if (rg.ok()) addProblems(t.spin_options.check(), rg.pointer(), issues);
    }
    rc.flag("estimate_time_offset", t.estimate_time_offset);
    rc.num("time_offset_range_s", t.time_offset_range_s, "s");
    config::visit(rc, t.calibration);
    rc.finish();
    if (rc.ok()) {
      addProblems(t.calibration.check(), rc.pointer(), issues);
      if (!(t.tip_radius_mm >= 0.0)) issues.add(rc.at("tip_radius_mm"), "must be >= 0 mm");
      if (!(t.time_offset_range_s > 0.0 && t.time_offset_range_s <= 60.0))
        issues.add(rc.at("time_offset_range_s"), "must be in (0, 60] s");
      if (t.estimate_time_offset && t.calibration_reference.empty())
        issues.add(rc.at("estimate_time_offset"), "needs calibration.reference (the offset is the reference's)");
    }
  }
  r.finish();
  if (r.ok() && t.tool_file.empty() && t.calibration_source.path.empty())
    issues.add(pointer, "no tool: give tool_file (a tool.json or PLUS XML), or calibration.source (a pivot recording)");
  if (!t.tool_file.empty() && !t.calibration_source.path.empty())
    issues.add(pointer, "give tool_file or calibration.source, not both");
  return t;
}

bool safeName(const std::string& n) {
  if (n.empty() || n == "." || n == "..") return false;
  return std::all_of(n.begin(), n.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '-' || c == '_' || c == '.';
  });
}

SessionConfig readSession(const json& j, const std::string& pointer, Issues& issues) {
  SessionConfig s;
  Reader r(j, pointer, issues);
  r.text("name", s.name);
  if (r.ok() && r.child("mode") == nullptr) issues.add(pointer, "missing key 'mode' (landmarks or sweep)");
  r.choice("mode", s.mode, config::kModes);
  if (const json* src = r.child("source"))
    readSource(*src, r.at("source"), issues, s.source);
  else if (r.ok())
    issues.add(pointer, "missing key 'source' (the session's recording)");
  r.section("pairing", s.pairing);
  r.section("landmarks", s.landmarks);
  r.section("sweep", s.sweep);
  r.section("registration", s.registration);
  r.text("truth", s.truth);
  r.text("mesh", s.mesh);
  r.lengthUnit("mesh_units", s.mesh_units);
  r.text("model_landmarks", s.model_landmarks);
  r.text("initialise_from", s.initialise_from);
  r.finish();
  if (!r.ok()) return s;
  addProblems(s.pairing.check(), r.at("pairing"), issues);
  if (s.mode == DigitizeMode::kLandmarks)
    addProblems(s.landmarks.check(), r.at("landmarks"), issues);
  else
    addProblems(s.sweep.check(), r.at("sweep"), issues);
  if (s.mode == DigitizeMode::kSweep && !s.model_landmarks.empty())
    issues.add(r.at("model_landmarks"), "model landmarks belong to a landmarks session, not a sweep");
  addProblems(s.registration.check(), r.at("registration"), issues);
  if (!s.initialise_from.empty() && s.mesh.empty())
    issues.add(r.at("initialise_from"), "a session initialised from another is registered to a mesh: give 'mesh'");
  return s;
}

// Merges the study's defaults (pairing, landmarks, sweep) under a session's own sections.
json withDefaults(json session, const json& defaults) {
  if (!session.is_object() || !defaults.is_object()) return session;
  for (const char* sec : {"pairing", "landmarks", "sweep"}) {
    if (!defaults.contains(sec)) continue;
    json merged = defaults[sec];
    if (session.contains(sec)) merged.merge_patch(session[sec]);
    session[sec] = merged;
  }
  return session;
}

struct StudyContext {
  json tool;  ///< study tool, paths absolute
  bool has_tool = false;
  std::string reference;
  json defaults = json::object();
};

SubjectConfig readSubject(const json& j, const std::string& file, const std::string& pointer, const fs::path& base,
                          const std::string& default_name, const StudyContext& study, Issues& issues) {
  SubjectConfig s;
  s.config_file = file;
  s.pointer = pointer;
  s.name = default_name;
  s.reference = study.reference;
  Reader r(j, pointer, issues);
  r.text("name", s.name);
  r.text("reference", s.reference);
  json tool = study.tool;
  std::string tool_pointer = "/tool";
  bool tool_given = study.has_tool;
  if (const json* t = r.child("tool")) {
    if (tool.is_object() && t->is_object())
      tool.merge_patch(absolutizeTool(*t, base));
    else
      tool = absolutizeTool(*t, base);
    tool_pointer = r.at("tool");
    tool_given = true;
  }
  if (tool_given) {
    if (tool_pointer == "/tool" && !pointer.empty()) {
      // Issues of the study's own tool are reported once, by the caller.
      Issues quiet{file, {}};
      s.tool = readTool(tool, tool_pointer, quiet);
    } else {
      s.tool = readTool(tool, tool_pointer, issues);
    }
  } else if (r.ok()) {
    issues.add(pointer.empty() ? "/" : pointer, "no tool: give 'tool' here or in the study config");
  }
  const json* sessions = r.child("sessions");
  if (sessions == nullptr && r.ok()) issues.add(pointer.empty() ? "/" : pointer, "missing key 'sessions'");
  if (sessions != nullptr && !sessions->is_array())
    issues.add(r.at("sessions"), "expected an array of sessions, got " + config::describeValue(*sessions));
  if (sessions != nullptr && sessions->is_array()) {
    for (std::size_t i = 0; i < sessions->size(); ++i) {
      const std::string p = config::childPointer(r.at("sessions"), i);
      SessionConfig sc = readSession(withDefaults(absolutizeSession((*sessions)[i], base), study.defaults), p, issues);
      s.sessions.push_back(sc);
    }
  }
  r.finish();
  if (!r.ok()) return s;
  if (!safeName(s.name))
    issues.add(r.at("name"), "subject name \"" + s.name + "\" must be a folder name: letters, digits, '-', '_', '.'");
  std::set<std::string> names;
  for (std::size_t i = 0; i < s.sessions.size(); ++i) {
    const std::string p = config::childPointer(r.at("sessions"), i);
    const SessionConfig& sc = s.sessions[i];
    if (!safeName(sc.name) || sc.name == "calibration")
      issues.add(config::childPointer(p, "name"), "session name \"" + sc.name +
                                                      "\" must be a folder name (letters, digits, '-', '_', '.') other "
                                                      "than 'calibration'");
    else if (!names.insert(sc.name).second)
      issues.add(config::childPointer(p, "name"), "a second session named \"" + sc.name + "\"");
  }
  for (std::size_t i = 0; i < s.sessions.size(); ++i) {
    const SessionConfig& sc = s.sessions[i];
    if (sc.initialise_from.empty()) continue;
    const std::string p = config::childPointer(config::childPointer(r.at("sessions"), i), "initialise_from");
    const auto it = std::find_if(s.sessions.begin(), s.sessions.end(),
                                 [&](const SessionConfig& o) { return o.name == sc.initialise_from; });
    if (it == s.sessions.end()) {
      std::vector<std::string> all(names.begin(), names.end());
      const std::string near = closestMatch(sc.initialise_from, all);
      issues.add(p, "no session named \"" + sc.initialise_from + "\"" +
                        (near.empty() ? std::string() : "; did you mean '" + near + "'?"));
    } else if (it->mode != DigitizeMode::kLandmarks || it->model_landmarks.empty()) {
      issues.add(p, "session \"" + sc.initialise_from +
                        "\" cannot initialise a registration: it must be a landmarks "
                        "session with model_landmarks");
    } else if (&*it == &sc) {
      issues.add(p, "a session cannot initialise itself");
    }
  }
  return s;
}

void checkFile(const std::string& path, const std::string& pointer, Issues& issues, bool folder_ok = false) {
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    issues.add(pointer, "file not found: " + path);
  } else if (fs::is_directory(path, ec) && !folder_ok) {
    issues.add(pointer, "is a folder, expected a file: " + path);
  }
}

std::string sourcePointer(const json& raw_session, const std::string& pointer) {
  return raw_session.is_object() && raw_session.contains("source") && raw_session["source"].is_object()
             ? config::childPointer(config::childPointer(pointer, "source"), "path")
             : config::childPointer(pointer, "source");
}

void checkSource(const io::SourceSpec& spec, const std::string& pointer, const std::string& tool,
                 const std::string& reference, Issues& issues) {
  if (spec.path.empty() || spec.path.rfind("igtl://", 0) == 0) return;
  std::error_code ec;
  const bool folder_ok = io::readsFolders(spec.format);
  const std::size_t before = issues.list.size();
  checkFile(spec.path, pointer, issues, folder_ok);
  if (issues.list.size() != before) return;
  try {
    auto src = io::openSource(spec);
    io::resolveTool(src->tools(), tool, src->describe());
    if (!reference.empty()) io::resolveTool(src->tools(), reference, src->describe());
  } catch (const std::exception& e) {
    issues.add(pointer, e.what());
  }
}

void checkInputs(SubjectConfig& s, const json& raw_sessions, Issues& issues) {
  const ToolConfig& t = s.tool;
  const std::string tp = s.pointer + "/tool";
  if (!t.tool_file.empty()) {
    const std::size_t before = issues.list.size();
    checkFile(t.tool_file, tp + "/tool_file", issues);
    if (issues.list.size() == before) {
      try {
        io::readToolFile(t.tool_file, t.name);
      } catch (const std::exception& e) {
        issues.add(tp + "/tool_file", e.what());
      }
    }
  } else {
    checkSource(t.calibration_source, tp + "/calibration/source", t.name, t.calibration_reference, issues);
  }
  if (!t.calibration_truth.empty()) checkFile(t.calibration_truth, tp + "/calibration/truth", issues);
  for (std::size_t i = 0; i < s.sessions.size(); ++i) {
    const SessionConfig& sc = s.sessions[i];
    const std::string p = config::childPointer(s.pointer + "/sessions", i);
    const json raw = raw_sessions.is_array() && i < raw_sessions.size() ? raw_sessions[i] : json();
    checkSource(sc.source, sourcePointer(raw, p), t.name, s.reference, issues);
    if (!sc.truth.empty()) checkFile(sc.truth, p + "/truth", issues);
    if (!sc.registration.targets.empty()) checkFile(sc.registration.targets, p + "/registration/targets", issues);
    if (!sc.registration.init.empty()) {
      const std::size_t before = issues.list.size();
      checkFile(sc.registration.init, p + "/registration/init", issues);
      if (issues.list.size() == before) {
        try {
          readTransformMatrix(sc.registration.init);
        } catch (const std::exception& e) {
          issues.add(p + "/registration/init", e.what());
        }
      }
    }
    if (!sc.mesh.empty()) {
      const std::size_t before = issues.list.size();
      checkFile(sc.mesh, p + "/mesh", issues);
      std::string ext = fs::path(sc.mesh).extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
      if (issues.list.size() == before && ext != ".stl" && ext != ".ply" && ext != ".obj" && ext != ".vtk")
        issues.add(p + "/mesh", "unknown mesh type '" + ext + "' (use .stl, .ply, .obj or .vtk)");
      // A sweep cannot register onto a mesh in metres read as millimetres
      // (the runner refuses it): say so before the run.
      if (issues.list.size() == before && sc.mode == DigitizeMode::kSweep) {
        try {
          io::MeshReadOptions mo;
          mo.units = sc.mesh_units;
          if (io::probablyWrongUnits(io::readMesh(sc.mesh, mo)))
            issues.add(p + "/mesh", std::string("less than 1 mm across in ") + io::toString(sc.mesh_units) +
                                        ": probably in metres (set \"mesh_units\": \"m\"): " + sc.mesh);
        } catch (const std::exception& e) {
          issues.add(p + "/mesh", e.what());
        }
      }
    }
    if (!sc.model_landmarks.empty()) {
      const std::size_t before = issues.list.size();
      checkFile(sc.model_landmarks, p + "/model_landmarks", issues);
      if (issues.list.size() != before) continue;
      try {
        const io::MarkupSet model = io::readMarkups(sc.model_landmarks);
        for (const std::string& label : sc.landmarks.labels) {
          const bool found = std::any_of(model.points.begin(), model.points.end(),
                                         [&](const io::MarkupPoint& m) { return m.label == label; });
          if (!found)
            issues.add(p + "/landmarks/labels",
                       "label \"" + label + "\" is not among the model landmarks in " + sc.model_landmarks);
        }
      } catch (const std::exception& e) {
        issues.add(p + "/model_landmarks", e.what());
      }
    }
  }
}

// A subject as read, with the raw JSON of its sessions (whose shape decides
// the pointer of an input's issue).
using ParsedSubject = std::pair<SubjectConfig, json>;

json rawSessions(const json& subject) {
  return subject.is_object() && subject.contains("sessions") ? subject["sessions"] : json();
}

// The study-wide keys: its name and output folder, the outputs, the
// reference, the tool and the defaults every session starts from.
StudyContext readStudyKeys(Reader& r, const fs::path& base, StudyConfig& study, Issues& issues) {
  r.text("study", study.study);
  std::string output = "out";
  r.text("output", output);
  study.output = absolutePath(output, base);
  r.section("outputs", study.outputs);
  r.section("goals", study.goals);
  for (const double g : {study.goals.tre_mm, study.goals.tip_sd_mm, study.goals.calibration_rms_mm})
    if (!(g >= 0.0)) issues.add(r.at("goals"), "every goal must be >= 0 mm (0: none)");
  StudyContext ctx;
  r.text("reference", ctx.reference);
  if (const json* t = r.child("tool")) {
    ctx.tool = absolutizeTool(*t, base);
    ctx.has_tool = true;
  }
  if (const json* d = r.child("defaults")) {
    // Checked here as sections of their own; merged under each session later.
    Reader rd(*d, "/defaults", issues);
    PairingSettings p;
    LandmarkSettings l;
    SweepSettings s;
    rd.section("pairing", p);
    rd.section("landmarks", l);
    rd.section("sweep", s);
    rd.finish();
    if (rd.ok()) ctx.defaults = *d;
  }
  return ctx;
}

// The subject files a path or glob names (in name order), each a subject
// named by its stem, its paths relative to its own folder.
void readSubjectFiles(const std::string& pattern, const std::string& pointer, const StudyContext& ctx, Issues& issues,
                      std::vector<ParsedSubject>& parsed) {
  glob_t g{};
  const int rc = glob(pattern.c_str(), 0, nullptr, &g);
  std::vector<std::string> files;
  if (rc == 0)
    for (std::size_t k = 0; k < g.gl_pathc; ++k) files.emplace_back(g.gl_pathv[k]);
  globfree(&g);
  if (files.empty()) issues.add(pointer, "no subject file matches " + pattern);
  std::sort(files.begin(), files.end());
  for (const std::string& f : files) {
    Issues sub{f, {}};
    json sj;
    std::string sub_text;
    try {
      sub_text = readText(f);
    } catch (const io::InputError& err) {
      issues.add(pointer, err.what());
      continue;
    }
    if (parseJson(sub_text, f, sj, sub)) {
      const fs::path sub_base = fs::absolute(fs::path(f)).parent_path();
      parsed.emplace_back(readSubject(sj, f, "", sub_base, fs::path(f).stem().string(), ctx, sub), rawSessions(sj));
    }
    issues.list.insert(issues.list.end(), sub.list.begin(), sub.list.end());
  }
}

// `subjects`: subject objects, or paths/globs of subject files.
void readSubjects(const json& subjects, const std::string& path, const fs::path& base, const StudyContext& ctx,
                  Issues& issues, std::vector<ParsedSubject>& parsed) {
  if (!subjects.is_array()) {
    issues.add("/subjects", "expected an array of subjects (objects, or paths/globs of subject files), got " +
                                config::describeValue(subjects));
    return;
  }
  for (std::size_t i = 0; i < subjects.size(); ++i) {
    const std::string p = config::childPointer("/subjects", i);
    const json& e = subjects[i];
    if (e.is_string())
      readSubjectFiles(absolutePath(e.get<std::string>(), base), p, ctx, issues, parsed);
    else
      parsed.emplace_back(readSubject(e, path, p, base, "subject" + std::to_string(i + 1), ctx, issues),
                          rawSessions(e));
  }
}

// `sessions` at the top: the config is one subject, named by `subject` (else the study).
ParsedSubject readOneSubject(const json& top, const json& sessions, const std::string& path, const fs::path& base,
                             const std::string& study_name, const StudyContext& ctx, Issues& issues) {
  std::string name = study_name;
  if (const auto it = top.find("subject"); it != top.end()) {
    if (it->is_string())
      name = it->get<std::string>();
    else
      issues.add("/subject", "expected a string, got " + config::describeValue(*it));
  }
  json one = json::object();
  one["name"] = name;
  one["sessions"] = sessions;
  return {readSubject(one, path, "", base, name, ctx, issues), sessions};
}

// The subjects of a config: a study's `subjects`, or one subject's `sessions`.
std::vector<ParsedSubject> readAllSubjects(Reader& r, const json& top, const std::string& path, const fs::path& base,
                                           const std::string& study_name, const StudyContext& ctx, Issues& issues) {
  const json* subjects = r.child("subjects");
  const json* sessions = r.child("sessions");
  r.known("subject");
  if (subjects != nullptr && sessions != nullptr)
    issues.add("/sessions", "give 'subjects' (a study) or 'sessions' (one subject), not both");
  // The study's own tool, checked once (subjects report only their overrides).
  if (ctx.has_tool && (subjects != nullptr)) readTool(ctx.tool, "/tool", issues);
  std::vector<ParsedSubject> parsed;
  if (subjects != nullptr)
    readSubjects(*subjects, path, base, ctx, issues, parsed);
  else if (sessions != nullptr)
    parsed.push_back(readOneSubject(top, *sessions, path, base, study_name, ctx, issues));
  else
    issues.add("/", "missing key 'subjects' (a study) or 'sessions' (one subject)");
  return parsed;
}

// The outputs' formats are ones the digitizer writes.
void checkOutputFormats(const OutputConfig& outputs, Issues& issues) {
  const auto check = [&](DigitizeMode mode, const std::vector<std::string>& formats, const char* pointer) {
    for (std::size_t k = 0; k < formats.size(); ++k) {
      try {
        checkDigitizeOutput(mode, "x" + formats[k]);
      } catch (const std::invalid_argument& e) {
        issues.add(config::childPointer(pointer, k), e.what());
      }
    }
  };
  check(DigitizeMode::kLandmarks, outputs.landmark_formats, "/outputs/landmark_formats");
  check(DigitizeMode::kSweep, outputs.sweep_formats, "/outputs/sweep_formats");
  if (outputs.sweep_formats.empty())
    issues.add("/outputs/sweep_formats", "give at least one cloud format (.pcd or .ply)");
}

// Subject names are unique; with check.inputs, every subject's input files.
void checkSubjects(std::vector<ParsedSubject>& parsed, const ConfigCheck& check, Issues& issues) {
  std::map<std::string, std::string> seen;
  for (auto& [subject, raw] : parsed) {
    const std::string where = subject.pointer.empty() ? subject.config_file : subject.pointer;
    if (!seen.emplace(subject.name, where).second)
      issues.add(subject.pointer + "/name",
                 "a second subject named \"" + subject.name + "\" (first at " + seen[subject.name] + ")");
    if (check.inputs) {
      Issues sub{subject.config_file, {}};
      checkInputs(subject, raw, sub);
      issues.list.insert(issues.list.end(), sub.list.begin(), sub.list.end());
    }
  }
}

// Every issue, the same problem reached through several subjects once.
[[noreturn]] void throwIssues(const std::vector<ConfigIssue>& issues) {
  std::vector<ConfigIssue> unique;
  std::set<std::string> texts;
  for (const auto& i : issues)
    if (texts.insert(i.text()).second) unique.push_back(i);
  throw ConfigError(unique);
}

}  // namespace

StudyConfig parseStudyConfig(const std::string& text, const std::string& path, const ConfigCheck& check) {
  Issues issues{path, {}};
  json top;
  if (!parseJson(text, path, top, issues)) throw ConfigError(issues.list);
  Reader r(top, "", issues);
  if (!r.ok()) throw ConfigError(issues.list);
  StudyConfig study;
  study.path = path;
  study.study = fs::path(path).stem().string();
  const fs::path base = fs::absolute(fs::path(path)).parent_path();
  const StudyContext ctx = readStudyKeys(r, base, study, issues);
  std::vector<ParsedSubject> parsed = readAllSubjects(r, top, path, base, study.study, ctx, issues);
  r.finish();
  checkOutputFormats(study.outputs, issues);
  if (std::error_code ec;
      check.inputs && check.output && fs::exists(study.output, ec) && !fs::is_directory(study.output, ec))
    issues.add("/output", "is a file, not a folder: " + study.output);
  checkSubjects(parsed, check, issues);
  if (!issues.list.empty()) throwIssues(issues.list);
  for (auto& subject : parsed) study.subjects.push_back(std::move(subject.first));
  return study;
}

StudyConfig readStudyConfig(const std::string& path, const ConfigCheck& check) {
  return parseStudyConfig(readText(path), path, check);
}

namespace {

json toolJson(const ToolConfig& tool) {
  ToolConfig t = tool;
  json j;
  j["name"] = t.name;
  j["tool_file"] = t.tool_file;
  config::Writer src;
  config::visit(src, t.calibration_source);
  config::Writer cal;
  cal.out["source"] = src.out;
  cal.out["reference"] = t.calibration_reference;
  cal.out["tip_radius_mm"] = t.tip_radius_mm;
  cal.out["truth"] = t.calibration_truth;
  cal.out["spin"] = t.spin;
  config::Writer gates;
  config::visit(gates, t.spin_options);
  cal.out["spin_gates"] = gates.out;
  cal.out["estimate_time_offset"] = t.estimate_time_offset;
  cal.out["time_offset_range_s"] = t.time_offset_range_s;
  config::visit(cal, t.calibration);
  j["calibration"] = cal.out;
  return j;
}

template <typename S>
json sectionJson(S s) {
  config::Writer w;
  config::visit(w, s);
  return w.out;
}

json sessionJson(const SessionConfig& session, bool with_settings) {
  SessionConfig s = session;
  json j;
  j["name"] = s.name;
  config::Writer mode;
  mode.choice("mode", s.mode, config::kModes);
  j["mode"] = mode.out["mode"];
  j["source"] = sectionJson(s.source);
  if (with_settings) {
    j["pairing"] = sectionJson(s.pairing);
    if (s.mode == DigitizeMode::kLandmarks)
      j["landmarks"] = sectionJson(s.landmarks);
    else
      j["sweep"] = sectionJson(s.sweep);
  }
  j["truth"] = s.truth;
  j["mesh"] = s.mesh;
  j["mesh_units"] = io::toString(s.mesh_units);
  j["model_landmarks"] = s.model_landmarks;
  j["initialise_from"] = s.initialise_from;
  j["registration"] = sectionJson(s.registration);
  return j;
}

}  // namespace

std::string resolvedSubjectJson(const SubjectConfig& subject, const OutputConfig& outputs) {
  json j;
  j["name"] = subject.name;
  j["tool"] = toolJson(subject.tool);
  j["reference"] = subject.reference;
  json sessions = json::array();
  for (const auto& s : subject.sessions) sessions.push_back(sessionJson(s, true));
  j["sessions"] = sessions;
  j["outputs"] = sectionJson(outputs);
  return io::dumpJson(j, 2);
}

std::string defaultConfigJson() {
  json j;
  j["study"] = "study";
  j["output"] = "out";
  j["tool"] = toolJson(ToolConfig{});
  j["reference"] = "";
  json defaults;
  defaults["pairing"] = sectionJson(PairingSettings{});
  defaults["landmarks"] = sectionJson(LandmarkSettings{});
  defaults["sweep"] = sectionJson(SweepSettings{});
  j["defaults"] = defaults;
  j["outputs"] = sectionJson(OutputConfig{});
  j["goals"] = sectionJson(StudyGoals{});
  SessionConfig lm;
  lm.name = "landmarks";
  SessionConfig sw;
  sw.name = "sweep";
  sw.mode = DigitizeMode::kSweep;
  json subject;
  subject["name"] = "subject01";
  subject["sessions"] = json::array({sessionJson(lm, false), sessionJson(sw, false)});
  j["subjects"] = json::array({subject});
  return io::dumpJson(j, 2) + "\n";
}

}  // namespace pivotal::pipeline
