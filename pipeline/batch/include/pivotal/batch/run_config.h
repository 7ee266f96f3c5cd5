#pragma once
// The JSON config of `pivotal run` and `pivotal validate`: a study of subjects,
// each with a tool (a tool file, or a calibration recording with its
// settings), a reference tool and digitizing sessions. Each section maps field
// for field onto the settings struct of its stage (cal::PivotOptions,
// PairingSettings, LandmarkSettings, SweepSettings, RegisterSettings and its
// SurfaceRegistrationSettings), with the same names and units, so
// `pivotal run --print-default-config` documents every key.

#include <string>
#include <vector>

#include "pivotal/cal/pivot.h"
#include "pivotal/cal/spin.h"
#include "pivotal/digitize/digitize_run.h"
#include "pivotal/io/error.h"
#include "pivotal/io/open_source.h"
#include "pivotal/register/register_run.h"
#include "pivotal/report/headline.h"

namespace pivotal::pipeline {

/// The pointer: a tool file, or a calibration recording calibrated per subject.
struct ToolConfig {
  std::string name = "Stylus";        ///< the pointer's tool name (`--tool`)
  std::string tool_file;              ///< tool.json or PLUS XML; empty: calibrate
  io::SourceSpec calibration_source;  ///< `calibration.source`
  std::string calibration_reference;  ///< `calibration.reference` (empty: tracker frame)
  double tip_radius_mm = 0.0;         ///< `calibration.tip_radius_mm` [mm]
  cal::PivotOptions calibration;      ///< `calibration.*` settings
  std::string calibration_truth;      ///< `calibration.truth`: simulator truth JSON, for the report
  bool spin = false;                  ///< `calibration.spin`: find a spin about the shaft and calibrate it
  cal::SpinOptions spin_options;      ///< `calibration.spin_gates.*`
  /// `calibration.estimate_time_offset`: estimate the reference's time offset
  /// first (`--estimate-time-offset`; needs `calibration.reference`).
  bool estimate_time_offset = false;
  double time_offset_range_s = 0.5;  ///< `calibration.time_offset_range_s` [s]
  [[nodiscard]] bool calibrates() const { return tool_file.empty(); }
};

/// One digitizing session of a subject.
struct SessionConfig {
  std::string name;  ///< folder name under OUT/<subject>/
  DigitizeMode mode = DigitizeMode::kLandmarks;
  io::SourceSpec source;
  PairingSettings pairing;
  LandmarkSettings landmarks;  ///< landmark mode (labels, trigger, ranges, dwell rules)
  SweepSettings sweep;         ///< sweep mode
  std::string truth;           ///< simulator truth JSON, for the report (optional)
  // Registration of this session's points to the model.
  std::string mesh;  ///< reference mesh (model frame)
  io::LengthUnit mesh_units = io::LengthUnit::kMillimetre;
  std::string model_landmarks;  ///< model-side landmarks (.mrk.json, .fcsv, landmark .json)
  std::string initialise_from;  ///< a landmarks session whose registration starts this one's
  /// `registration`: its RegisterSettings (mesh_units is the session's own
  /// key, above) and the files the config names (targets); the other files
  /// (landmarks, sweep, mesh, tool_file, ...) are filled in by the runner.
  RegisterInput registration;
  /// This session is registered: a landmarks session with model_landmarks,
  /// or a sweep with a mesh.
  [[nodiscard]] bool registers() const {
    return mode == DigitizeMode::kLandmarks ? !model_landmarks.empty() : !mesh.empty();
  }
};

/// What each subject writes.
struct OutputConfig {
  std::vector<std::string> landmark_formats{".json", ".mrk.json", ".fcsv"};
  std::vector<std::string> sweep_formats{".pcd"};
  bool ascii = false;       ///< ASCII PCD/PLY instead of binary_compressed/binary
  bool plus_xml = true;     ///< calibration also writes the PLUS XML (stylus.xml)
  bool html_report = true;  ///< report.html per subject, index.html per study
};

struct SubjectConfig {
  std::string name;
  ToolConfig tool;
  std::string reference;  ///< reference tool (empty: tracker frame)
  std::vector<SessionConfig> sessions;
  std::string config_file;  ///< the file the subject was read from
  std::string pointer;      ///< its JSON pointer there ("/subjects/3", "" for a whole file)
};

struct StudyConfig {
  std::string path;    ///< the config file
  std::string study;   ///< study name (default: the file's stem)
  std::string output;  ///< output folder, resolved against the config's folder
  OutputConfig outputs;
  StudyGoals goals;  ///< `goals`: the accuracy the study asks for (the report's verdict)
  std::vector<SubjectConfig> subjects;
};

/// One problem found in a config: "/sessions/2/mesh: file not found: ...".
struct ConfigIssue {
  std::string file;
  std::string pointer;
  std::string message;
  [[nodiscard]] std::string text() const;  ///< "FILE: POINTER: MESSAGE"
};

/// Thrown by readStudyConfig with every issue found; what() is the first one.
class ConfigError : public io::InputError {
 public:
  explicit ConfigError(std::vector<ConfigIssue> issues);
  [[nodiscard]] const std::vector<ConfigIssue>& issues() const { return issues_; }

 private:
  std::vector<ConfigIssue> issues_;
};

struct ConfigCheck {
  /// Also check that every input file exists (and is a file, not a folder,
  /// where a file is meant), and open each recording to check that it holds
  /// the tool and reference named.
  bool inputs = true;
  /// With `inputs`: also check that `output` is not an existing file (off
  /// when `pivotal run --out` overrides it).
  bool output = true;
};

/// Parses and checks a config. Paths resolve relative to the file they are
/// written in. Throws ConfigError listing every issue (unknown keys with the
/// closest known key, wrong types and units, missing files, bad settings).
StudyConfig readStudyConfig(const std::string& path, const ConfigCheck& check = {});

/// The same from text in memory (`path` names it and anchors relative paths).
StudyConfig parseStudyConfig(const std::string& text, const std::string& path, const ConfigCheck& check = {});

/// A complete config with every default (`pivotal run --print-default-config`).
std::string defaultConfigJson();

/// The subject as the runner will run it, every setting spelled out and every
/// path absolute (goes into run.json and decides whether a re-run may skip it).
std::string resolvedSubjectJson(const SubjectConfig& subject, const OutputConfig& outputs);

/// Edit distance (insertions, deletions, substitutions), for "did you mean".
std::size_t editDistance(const std::string& a, const std::string& b);
/// The candidate closest to `word`, or "" when none is close (distance > 3,
/// or more than half the word's length).
std::string closestMatch(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace pivotal::pipeline
