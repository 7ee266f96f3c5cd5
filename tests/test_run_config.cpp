// The run config: a table of bad configs (each names the JSON pointer at fault
// and says what was expected), defaults, path resolution and subject files.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "cli_test_util.h"
#include "pivotal/batch/run_config.h"
#include "pivotal/io/markups_io.h"
#include "test_util.h"

namespace pivotal {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string testdata(const std::string& name) { return std::string(PIVOTAL_SOURCE_DIR) + "/testdata/" + name; }

void writeText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// A valid study: calibration from the demo pivot recording, a landmarks
// session with model landmarks, a sweep initialised from it, a third sweep.
json baseConfig(const test::TempDir& dir) {
  io::MarkupSet model;
  for (int i = 1; i <= 6; ++i) model.points.push_back({"P" + std::to_string(i), Eigen::Vector3d(i, 2.0 * i, 0.5), ""});
  model.space = "LPS";
  io::writeMarkupsJson(dir.file("model.mrk.json"), model);
  return json::parse(R"({
    "study": "t",
    "tool": {"name": "Stylus", "calibration": {"source": ")" +
                     testdata("pivot_demo.igs.mha") + R"(", "tip_radius_mm": 1.5}},
    "reference": "Reference",
    "sessions": [
      {"name": "lm", "mode": "landmarks", "source": ")" +
                     testdata("landmarks_demo.igs.mha") + R"(",
       "landmarks": {"labels": ["P1","P2","P3","P4","P5","P6"]}, "model_landmarks": "model.mrk.json",
       "mesh": ")" + testdata("phantom.stl") +
                     R"("},
      {"name": "sw", "mode": "sweep", "source": {"path": ")" +
                     testdata("sweep_demo.igs.mha") + R"("},
       "mesh": ")" + testdata("phantom.stl") +
                     R"(", "initialise_from": "lm"},
      {"name": "sw2", "mode": "sweep", "source": ")" +
                     testdata("sweep_demo.igs.mha") + R"("}
    ]})");
}

struct BadCase {
  const char* name;
  std::function<void(json&)> edit;
  const char* pointer;  ///< expected JSON pointer of the first issue
  const char* message;  ///< expected substring of its message
};

const std::vector<BadCase>& badCases() {
  static const std::vector<BadCase> cases = {
      {"TopLevelArray", [](json& j) { j = json::array(); }, "/", "expected an object"},
      {"UnknownTopKey",
       [](json& j) {
         j["sesions"] = j["sessions"];
         j.erase("sessions");
       },
       "/sesions", "did you mean 'sessions'"},
      {"NoSessions", [](json& j) { j.erase("sessions"); }, "/", "missing key 'subjects'"},
      {"MissingMode", [](json& j) { j["sessions"][0].erase("mode"); }, "/sessions/0", "missing key 'mode'"},
      {"BadMode", [](json& j) { j["sessions"][0]["mode"] = "sweeps"; }, "/sessions/0/mode",
       "expected one of landmarks, sweep"},
      {"SourceNotFound", [](json& j) { j["sessions"][0]["source"] = "nowhere.igs.mha"; }, "/sessions/0/source",
       "file not found"},
      {"SourceIsFolder",
       [](json& j) {
         j["sessions"][1]["source"] = {{"path", "."}, {"format", "plus"}};
       },
       "/sessions/1/source/path", "is a folder, expected a file"},
      {"MeshNotFound", [](json& j) { j["sessions"][2]["mesh"] = "missing.stl"; }, "/sessions/2/mesh", "file not found"},
      {"MeshIsFolder", [](json& j) { j["sessions"][2]["mesh"] = "."; }, "/sessions/2/mesh", "is a folder"},
      {"MeshUnknownType", [](json& j) { j["sessions"][2]["mesh"] = "model.mrk.json"; }, "/sessions/2/mesh",
       "unknown mesh type"},
      {"WrongUnitInKey", [](json& j) { j["sessions"][0]["landmarks"]["dwell_tolerance_cm"] = 0.2; },
       "/sessions/0/landmarks/dwell_tolerance_cm", "did you mean 'dwell_tolerance_mm'"},
      {"UnitInValue", [](json& j) { j["sessions"][0]["landmarks"]["dwell_tolerance_mm"] = "1.5 cm"; },
       "/sessions/0/landmarks/dwell_tolerance_mm", "expected a number in mm"},
      {"NegativeTolerance", [](json& j) { j["sessions"][0]["landmarks"]["dwell_tolerance_mm"] = -1; },
       "/sessions/0/landmarks", "dwell tolerance must be > 0"},
      {"FractionalInteger", [](json& j) { j["sessions"][0]["landmarks"]["min_frames"] = 2.5; },
       "/sessions/0/landmarks/min_frames", "expected an integer"},
      {"BadUnits", [](json& j) { j["sessions"][1]["source"]["units"] = "inch"; }, "/sessions/1/source/units",
       "mm, cm, m or in"},
      {"BadFormat", [](json& j) { j["sessions"][1]["source"]["format"] = "csv"; }, "/sessions/1/source/format",
       "expected one of auto, plus"},
      {"NoTool", [](json& j) { j["tool"].erase("calibration"); }, "/tool", "no tool"},
      {"ToolTwice", [](json& j) { j["tool"]["tool_file"] = "model.mrk.json"; }, "/tool", "not both"},
      {"BadMethod", [](json& j) { j["tool"]["calibration"]["method"] = "ransac"; }, "/tool/calibration/method",
       "expected one of robust, lsq, two-step, sphere"},
      {"RmsAsString", [](json& j) { j["tool"]["calibration"]["max_rms_mm"] = "2"; }, "/tool/calibration/max_rms_mm",
       "expected a number in mm"},
      {"ToolFileNotFound",
       [](json& j) {
         j["tool"] = {{"tool_file", "tool.json"}};
       },
       "/tool/tool_file", "file not found"},
      {"DuplicateSession", [](json& j) { j["sessions"][2]["name"] = "sw"; }, "/sessions/2/name",
       "a second session named"},
      {"ReservedSessionName", [](json& j) { j["sessions"][2]["name"] = "calibration"; }, "/sessions/2/name",
       "other than 'calibration'"},
      {"UnsafeSessionName", [](json& j) { j["sessions"][2]["name"] = "../up"; }, "/sessions/2/name",
       "must be a folder name"},
      {"InitialiseFromUnknown", [](json& j) { j["sessions"][1]["initialise_from"] = "lmk"; },
       "/sessions/1/initialise_from", "did you mean 'lm'"},
      {"InitialiseFromSweep", [](json& j) { j["sessions"][1]["initialise_from"] = "sw2"; },
       "/sessions/1/initialise_from", "must be a landmarks session"},
      {"InitialiseWithoutMesh", [](json& j) { j["sessions"][1].erase("mesh"); }, "/sessions/1/initialise_from",
       "give 'mesh'"},
      {"ToolNotInRecording", [](json& j) { j["tool"]["name"] = "Pointer"; }, "/tool/calibration/source",
       "no tool 'Pointer'"},
      {"ReferenceNotInRecording", [](json& j) { j["reference"] = "Patient"; }, "/sessions/0/source",
       "no tool 'Patient'"},
      {"LabelsNotArray", [](json& j) { j["sessions"][0]["landmarks"]["labels"] = "P1,P2"; },
       "/sessions/0/landmarks/labels", "expected an array of strings"},
      {"LabelNotInModel", [](json& j) { j["sessions"][0]["landmarks"]["labels"][5] = "Q9"; },
       "/sessions/0/landmarks/labels", "\"Q9\" is not among the model landmarks"},
      {"BadRange", [](json& j) { j["sessions"][0]["landmarks"]["ranges"] = json::array({json::array({1})}); },
       "/sessions/0/landmarks/ranges/0", "expected [from, to]"},
      {"LiveSource", [](json& j) { j["sessions"][2]["source"] = "igtl://localhost:18944"; }, "/sessions/2/source",
       "live sources are not supported"},
      {"ZeroPairingGap",
       [](json& j) {
         j["sessions"][0]["pairing"] = {{"max_pairing_gap_s", 0}};
       },
       "/sessions/0/pairing", "max pairing gap must be > 0"},
      {"ModelLandmarksOnSweep", [](json& j) { j["sessions"][2]["model_landmarks"] = "model.mrk.json"; },
       "/sessions/2/model_landmarks", "belong to a landmarks session"},
      {"BadMeshUnits", [](json& j) { j["sessions"][2]["mesh_units"] = "mm3"; }, "/sessions/2/mesh_units",
       "mm, cm, m or in"},
      {"BadOutputFormat",
       [](json& j) {
         j["outputs"] = {{"landmark_formats", {".xyz"}}};
       },
       "/outputs/landmark_formats/0", ".xyz"},
      {"UnknownOutputsKey",
       [](json& j) {
         j["outputs"] = {{"html_reports", false}};
       },
       "/outputs/html_reports", "did you mean 'html_report'"},
      {"SubjectsAndSessions", [](json& j) { j["subjects"] = json::array(); }, "/sessions", "not both"},
      {"SubjectsGlobMatchesNothing",
       [](json& j) {
         j.erase("sessions");
         j["subjects"] = {"subjects/*.json"};
       },
       "/subjects/0", "no subject file matches"},
      {"DuplicateSubject",
       [](json& j) {
         json s = {{"name", "a"}, {"sessions", j["sessions"]}};
         j.erase("sessions");
         j["subjects"] = {s, s};
       },
       "/subjects/1/name", "a second subject named \"a\""},
      {"DefaultsTypo",
       [](json& j) {
         j["defaults"] = {{"landmark", json::object()}};
       },
       "/defaults/landmark", "did you mean 'landmarks'"},
      {"BadSeed", [](json& j) { j["tool"]["calibration"]["seed"] = -3; }, "/tool/calibration/seed",
       "expected a non-negative integer"},
      {"FlagAsString", [](json& j) { j["tool"]["calibration"]["slip_gate"] = "yes"; }, "/tool/calibration/slip_gate",
       "expected true or false"},
      {"TimeOffsetWithoutReference", [](json& j) { j["tool"]["calibration"]["estimate_time_offset"] = true; },
       "/tool/calibration/estimate_time_offset", "needs calibration.reference"},
      {"ZeroTimeOffsetRange", [](json& j) { j["tool"]["calibration"]["time_offset_range_s"] = 0; },
       "/tool/calibration/time_offset_range_s", "must be in (0, 60] s"},
      // The registration's settings (RegisterSettings, and its surface ICP's).
      {"ZeroFle", [](json& j) { j["sessions"][1]["registration"]["fle_mm"] = 0; }, "/sessions/1/registration",
       "fle_mm must be positive"},
      {"NegativeTipRadiusForRegistration", [](json& j) { j["sessions"][1]["registration"]["tip_radius_mm"] = -1; },
       "/sessions/1/registration", "tip_radius_mm must be >= 0"},
      {"TrimOutOfRange", [](json& j) { j["sessions"][1]["registration"]["surface"]["trim_fraction"] = 0.95; },
       "/sessions/1/registration/surface", "trim_fraction must be in [0, 0.9)"},
      {"TooFewPointsInALevel",
       [](json& j) {
         j["sessions"][1]["registration"]["surface"]["levels"] = {3, 0};
       },
       "/sessions/1/registration/surface", "levels must be 0 (all points) or at least 6 points each"},
      {"LevelNotAnInteger",
       [](json& j) {
         j["sessions"][1]["registration"]["surface"]["levels"] = {500, 0.5};
       },
       "/sessions/1/registration/surface/levels/1", "expected an integer"},
      {"BadKernel", [](json& j) { j["sessions"][1]["registration"]["surface"]["kernel"] = "cauchy"; },
       "/sessions/1/registration/surface/kernel", "expected one of tukey, huber"},
      {"BadMeshIndex", [](json& j) { j["sessions"][1]["registration"]["mesh_index"] = "gpu"; },
       "/sessions/1/registration/mesh_index", "expected one of embree, vtk, or null"},
      {"SurfaceKeyTypo", [](json& j) { j["sessions"][1]["registration"]["surface"]["trim"] = 0.2; },
       "/sessions/1/registration/surface/trim", "unknown key"},
      {"WrongUnitInSurfaceKey",
       [](json& j) { j["sessions"][1]["registration"]["surface"]["min_translation_change_cm"] = 0.01; },
       "/sessions/1/registration/surface/min_translation_change_cm", "did you mean 'min_translation_change_mm'"},
      {"InitNotFound", [](json& j) { j["sessions"][1]["registration"]["init"] = "start.txt"; },
       "/sessions/1/registration/init", "file not found"},
  };
  return cases;
}

class BadConfig : public ::testing::TestWithParam<std::size_t> {};

TEST_P(BadConfig, NamesPointerAndExpectation) {
  test::TempDir dir;
  const BadCase& c = badCases()[GetParam()];
  json j = baseConfig(dir);
  c.edit(j);
  const std::string path = dir.file("study.json");
  try {
    pipeline::parseStudyConfig(j.dump(2), path);
    FAIL() << c.name << ": accepted";
  } catch (const pipeline::ConfigError& e) {
    ASSERT_FALSE(e.issues().empty());
    bool found = false;
    std::string all;
    for (const auto& issue : e.issues()) {
      all += issue.text() + "\n";
      if (issue.pointer == c.pointer && issue.message.find(c.message) != std::string::npos) found = true;
    }
    EXPECT_TRUE(found) << c.name << ": expected " << c.pointer << ": ..." << c.message << "...\ngot:\n" << all;
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << "the message names the file";
  }
}

INSTANTIATE_TEST_SUITE_P(Table, BadConfig, ::testing::Range<std::size_t>(0, badCases().size()),
                         [](const ::testing::TestParamInfo<std::size_t>& param_info) {
                           return std::string(badCases()[param_info.param].name);
                         });

TEST(RunConfig, TableHasAtLeastTwentyCases) { EXPECT_GE(badCases().size(), 20u); }

TEST(RunConfig, BaseConfigIsValidAndResolvesPathsAgainstItsFolder) {
  test::TempDir dir;
  const json j = baseConfig(dir);
  const pipeline::StudyConfig s = pipeline::parseStudyConfig(j.dump(), dir.file("study.json"));
  ASSERT_EQ(s.subjects.size(), 1u);
  EXPECT_EQ(s.subjects[0].name, "t");
  EXPECT_EQ(s.output, (dir.path() / "out").string());
  ASSERT_EQ(s.subjects[0].sessions.size(), 3u);
  EXPECT_EQ(s.subjects[0].sessions[0].model_landmarks, dir.file("model.mrk.json"));
  EXPECT_EQ(s.subjects[0].sessions[0].landmarks.labels.size(), 6u);
  EXPECT_EQ(s.subjects[0].sessions[1].mode, pipeline::DigitizeMode::kSweep);
  EXPECT_DOUBLE_EQ(s.subjects[0].tool.tip_radius_mm, 1.5);
}

TEST(RunConfig, JsonSyntaxErrorNamesLine) {
  test::TempDir dir;
  try {
    pipeline::parseStudyConfig("{\n  \"study\": \"x\",\n  oops\n}", dir.file("s.json"));
    FAIL();
  } catch (const pipeline::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("line 3"), std::string::npos) << e.what();
  }
}

TEST(RunConfig, DefaultsMergeUnderSessionsAndSubjectsOverrideTheTool) {
  test::TempDir dir;
  json j = baseConfig(dir);
  j["defaults"] = {{"landmarks", {{"dwell_tolerance_mm", 2.5}, {"min_frames", 7}}},
                   {"sweep", {{"min_spacing_mm", 1.25}}}};
  j["sessions"][0]["landmarks"]["min_frames"] = 9;
  json subject = {{"name", "s1"}, {"sessions", j["sessions"]}, {"tool", {{"calibration", {{"max_rms_mm", 2.0}}}}}};
  j.erase("sessions");
  j["subjects"] = json::array({subject});  // not {subject}: one braced json may copy, not wrap
  const pipeline::StudyConfig s = pipeline::parseStudyConfig(j.dump(), dir.file("study.json"));
  const auto& lm = s.subjects[0].sessions[0].landmarks;
  EXPECT_DOUBLE_EQ(lm.dwell_tolerance_mm, 2.5);  // from the defaults
  EXPECT_EQ(lm.min_frames, 9);                   // the session's own
  EXPECT_DOUBLE_EQ(s.subjects[0].sessions[1].sweep.min_spacing_mm, 1.25);
  EXPECT_DOUBLE_EQ(s.subjects[0].tool.calibration.max_rms_mm, 2.0);
  EXPECT_DOUBLE_EQ(s.subjects[0].tool.tip_radius_mm, 1.5);  // the study's, under the override
}

TEST(RunConfig, SubjectFilesByGlobResolveTheirOwnPaths) {
  test::TempDir dir;
  json base = baseConfig(dir);
  fs::create_directories(dir.path() / "subjects/models");
  fs::copy_file(dir.file("model.mrk.json"), dir.file("subjects/models/model.mrk.json"));
  for (const char* name : {"b", "a"}) {
    json sub = {{"sessions", base["sessions"]}};
    sub["sessions"][0]["model_landmarks"] = "models/model.mrk.json";
    writeText(dir.file(std::string("subjects/") + name + ".json"), sub.dump());
  }
  json study = base;
  study.erase("sessions");
  study["subjects"] = {"subjects/*.json"};
  writeText(dir.file("study.json"), study.dump());
  const pipeline::StudyConfig s = pipeline::readStudyConfig(dir.file("study.json"));
  ASSERT_EQ(s.subjects.size(), 2u);
  EXPECT_EQ(s.subjects[0].name, "a");  // file stem, name order
  EXPECT_EQ(s.subjects[1].name, "b");
  EXPECT_EQ(s.subjects[0].sessions[0].model_landmarks, dir.file("subjects/models/model.mrk.json"));
  EXPECT_EQ(s.subjects[0].config_file, dir.file("subjects/a.json"));
}

TEST(RunConfig, DefaultConfigListsEveryKeyAndValidatesOnceInputsAreNamed) {
  json j = json::parse(pipeline::defaultConfigJson());
  EXPECT_TRUE(j["defaults"]["landmarks"].contains("dwell_tolerance_mm"));
  EXPECT_TRUE(j["tool"]["calibration"].contains("threshold_sigmas"));
  EXPECT_TRUE(j["outputs"].contains("html_report"));
  test::TempDir dir;
  j["tool"]["calibration"]["source"]["path"] = testdata("pivot_demo.igs.mha");
  j["reference"] = "Reference";
  j["subjects"][0]["sessions"][0]["source"]["path"] = testdata("landmarks_demo.igs.mha");
  j["subjects"][0]["sessions"][1]["source"]["path"] = testdata("sweep_demo.igs.mha");
  const pipeline::StudyConfig s = pipeline::parseStudyConfig(j.dump(), dir.file("default.json"));
  ASSERT_EQ(s.subjects.size(), 1u);
  // The resolved config round-trips: it is itself a valid subject.
  const json resolved = json::parse(pipeline::resolvedSubjectJson(s.subjects[0], s.outputs));
  EXPECT_EQ(resolved["sessions"][0]["landmarks"]["min_frames"], 5);
}

// A section's check() lists every problem: each becomes an issue at the
// section's pointer that names its key.
TEST(RunConfig, EverySettingOutOfRangeIsAnIssueNamingItsKey) {
  test::TempDir dir;
  json j = baseConfig(dir);
  j["sessions"][0]["landmarks"]["dwell_tolerance_mm"] = -1;
  j["sessions"][0]["landmarks"]["min_frames"] = 1;
  j["tool"]["calibration"]["hypotheses"] = 0;
  j["tool"]["calibration"]["max_rms_mm"] = 0;
  try {
    pipeline::parseStudyConfig(j.dump(), dir.file("study.json"));
    FAIL() << "accepted";
  } catch (const pipeline::ConfigError& e) {
    std::vector<std::string> texts;
    for (const auto& issue : e.issues()) texts.push_back(issue.pointer + ": " + issue.message);
    const auto has = [&](const std::string& t) { return std::find(texts.begin(), texts.end(), t) != texts.end(); };
    EXPECT_TRUE(has("/sessions/0/landmarks: dwell tolerance must be > 0 mm (dwell_tolerance_mm)")) << e.what();
    EXPECT_TRUE(has("/sessions/0/landmarks: minimum frames per landmark must be >= 2 (min_frames)")) << e.what();
    EXPECT_TRUE(has("/tool/calibration: hypotheses must be >= 1")) << e.what();
    EXPECT_TRUE(has("/tool/calibration: max_rms_mm must be > 0")) << e.what();
  }
}

// The CLI says every problem of its settings as the options that set them (exit 2).
TEST(SettingsCli, EveryOptionOutOfRangeIsNamed) {
  test::TempDir dir;
  const test::CliRun d =
      test::runPivotal("digitize " + testdata("landmarks_demo.igs.mha") + " --tool-file " + dir.file("none.json") +
                       " --mode landmarks --dwell-tolerance-mm 0 --min-frames 1 "
                       "--max-pairing-gap-s 0 -o " +
                       dir.file("l.json"));
  EXPECT_EQ(d.code, 2) << d.output;
  EXPECT_NE(d.output.find("--max-pairing-gap-s: max pairing gap must be > 0 s; --dwell-tolerance-mm: dwell "
                          "tolerance must be > 0 mm; --min-frames: minimum frames per landmark must be >= 2; see "
                          "'pivotal digitize --help'"),
            std::string::npos)
      << d.output;
  const test::CliRun c = test::runPivotal("calibrate " + testdata("pivot_demo.igs.mha") +
                                          " --tool Stylus --max-rms-mm 0 --threshold-mm -1 -o " + dir.file("t.json"));
  EXPECT_EQ(c.code, 2) << c.output;
  EXPECT_NE(c.output.find("--threshold-mm must be >= 0 (0: derived from the data); --max-rms-mm must be > 0"),
            std::string::npos)
      << c.output;
  const test::CliRun s = test::runPivotal("simulate pivot -o " + dir.file("p.igs.mha") + " --samples 0 --cone-deg 95");
  EXPECT_EQ(s.code, 2) << s.output;
  EXPECT_NE(s.output.find("--samples must be >= 1; --cone-deg must be in [0, 90)"), std::string::npos) << s.output;
}

// The registration's settings in the config: every field of RegisterSettings
// (mesh_units is the session's key) and of its surface ICP's, read, and
// written back the same into the resolved config.
TEST(RunConfig, RegistrationSettingsAreReadAndRoundTrip) {
  test::TempDir dir;
  json j = baseConfig(dir);
  writeText(dir.file("start.txt"), "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  j["sessions"][1]["registration"] = json::parse(R"({
    "fle_mm": 0.4, "tip_radius_mm": 1.25, "global_init": true, "joint": false, "mesh_index": "vtk",
    "init": "start.txt",
    "surface": {"max_iterations": 30, "min_rotation_change_deg": 0.001, "min_translation_change_mm": 0.002,
                "kernel": "huber", "kernel_width": 1.345, "min_scale_mm": 0.1, "anneal_start_mm": 2.0,
                "anneal_factor": 0.5, "trim_fraction": 0.2, "reject_boundary": false, "levels": [500, 0],
                "threads": 2, "landmark_sigma_mm": 0.5, "landmark_weight": 2.0, "weak_ratio": 0.02}})");
  const pipeline::StudyConfig s = pipeline::parseStudyConfig(j.dump(), dir.file("study.json"));
  const pipeline::RegisterInput& r = s.subjects[0].sessions[1].registration;
  EXPECT_DOUBLE_EQ(r.fle_mm, 0.4);
  EXPECT_DOUBLE_EQ(r.tip_radius_mm, 1.25);
  EXPECT_TRUE(r.global_init);
  EXPECT_FALSE(r.joint);
  EXPECT_EQ(r.mesh_index, pipeline::MeshIndexBackend::kVtk);
  EXPECT_EQ(r.init, dir.file("start.txt"));
  const pipeline::SurfaceRegistrationSettings& f = r.surface;
  EXPECT_EQ(f.max_iterations, 30);
  EXPECT_DOUBLE_EQ(f.min_rotation_change_deg, 0.001);
  EXPECT_DOUBLE_EQ(f.min_translation_change_mm, 0.002);
  EXPECT_EQ(f.kernel, pipeline::RobustKernel::kHuber);
  EXPECT_DOUBLE_EQ(f.kernel_width, 1.345);
  EXPECT_DOUBLE_EQ(f.min_scale_mm, 0.1);
  EXPECT_DOUBLE_EQ(f.anneal_start_mm, 2.0);
  EXPECT_DOUBLE_EQ(f.anneal_factor, 0.5);
  EXPECT_DOUBLE_EQ(f.trim_fraction, 0.2);
  EXPECT_FALSE(f.reject_boundary);
  EXPECT_EQ(f.levels, (std::vector<int>{500, 0}));
  EXPECT_EQ(f.threads, 2);
  EXPECT_DOUBLE_EQ(f.landmark_sigma_mm, 0.5);
  EXPECT_DOUBLE_EQ(f.landmark_weight, 2.0);
  EXPECT_DOUBLE_EQ(f.weak_ratio, 0.02);
  // The resolved subject is a config of its own that reads back the same.
  const json resolved = json::parse(pipeline::resolvedSubjectJson(s.subjects[0], s.outputs));
  const json& reg = resolved["sessions"][1]["registration"];
  EXPECT_EQ(reg["surface"]["kernel"], "huber");
  EXPECT_EQ(reg["surface"]["levels"], json::array({500, 0}));
  EXPECT_EQ(reg["mesh_index"], "vtk");
  EXPECT_EQ(resolved["sessions"][0]["registration"]["mesh_index"], nullptr);
  json subject = resolved;
  json again = {{"outputs", subject["outputs"]}};
  subject.erase("outputs");
  again["subjects"] = json::array({subject});
  const pipeline::StudyConfig s2 = pipeline::parseStudyConfig(again.dump(), dir.file("again.json"));
  EXPECT_EQ(pipeline::resolvedSubjectJson(s2.subjects[0], s2.outputs),
            pipeline::resolvedSubjectJson(s.subjects[0], s.outputs));
  // The default config names every key, and its values are the structs' defaults.
  const json d = json::parse(pipeline::defaultConfigJson());
  const json& dreg = d["subjects"][0]["sessions"][1]["registration"];
  for (const char* key : {"scale", "fle_mm", "collinearity_threshold", "confidence_level", "tip_radius_mm",
                          "global_init", "joint", "mesh_index", "targets", "init"})
    EXPECT_TRUE(dreg.contains(key)) << key;
  EXPECT_EQ(dreg["surface"]["kernel"], "tukey");
  EXPECT_EQ(dreg["surface"]["trim_fraction"], 0.1);
  EXPECT_EQ(dreg["surface"]["levels"], json::array({1000, 5000, 0}));
  EXPECT_EQ(dreg["surface"].size(), 15u);  // every field but tip_radius_mm (the registration's own)
}

// `pivotal run` with a non-default ICP (kernel, width, trim, levels, steps)
// registers the sweep exactly as `pivotal register` with the same flags on the
// files the run digitized.
TEST(RunConfig, RegistrationSettingsGiveTheRegistrationOfTheSameFlags) {
  test::TempDir dir;
  json j = json::parse(R"({"study": "icp", "reference": "Reference",
    "tool": {"name": "Stylus", "calibration": {"tip_radius_mm": 1.5}}, "sessions": []})");
  j["tool"]["calibration"]["source"] = testdata("pivot_demo.igs.mha");
  j["sessions"].push_back({{"name", "lm"},
                           {"mode", "landmarks"},
                           {"source", testdata("landmarks_demo.igs.mha")},
                           {"landmarks", {{"labels", {"P1", "P2", "P3", "P4", "P5", "P6"}}}},
                           {"model_landmarks", testdata("phantom_landmarks.mrk.json")}});
  j["sessions"].push_back({{"name", "sw"},
                           {"mode", "sweep"},
                           {"source", testdata("sweep_demo.igs.mha")},
                           {"mesh", testdata("phantom.stl")},
                           {"initialise_from", "lm"},
                           {"registration",
                            {{"surface",
                              {{"kernel", "huber"},
                               {"kernel_width", 1.345},
                               {"trim_fraction", 0.2},
                               {"levels", {500, 0}},
                               {"max_iterations", 25}}}}}});
  writeText(dir.file("icp.json"), j.dump(2));
  const test::CliRun run = test::runPivotal("run " + dir.file("icp.json") + " --out " + dir.file("out") + " --quiet");
  ASSERT_EQ(run.code, 0) << run.output;
  const std::string subject = dir.file("out/icp");
  const test::CliRun reg =
      test::runPivotal("register --landmarks " + subject + "/lm/landmarks.json --model-landmarks " +
                       testdata("phantom_landmarks.mrk.json") + " --sweep " + subject + "/sw/sweep.pcd --mesh " +
                       testdata("phantom.stl") + " --tool-file " + subject + "/calibration/tool.json --tool Stylus" +
                       " --kernel huber --kernel-width 1.345 --trim 0.2 --levels 500,0 --max-iterations 25 -q -o " +
                       dir.file("cli.json"));
  ASSERT_EQ(reg.code, 0) << reg.output;
  const json by_run = test::readJsonFile(subject + "/sw/registration.json");
  const json by_cli = test::readJsonFile(dir.file("cli.json"));
  EXPECT_EQ(by_run["surface"]["kernel"], "huber");
  EXPECT_EQ(by_run["surface"]["trim_fraction"], 0.2);
  EXPECT_EQ(by_run["model_from_reference"], by_cli["model_from_reference"]);
  EXPECT_EQ(by_run["transform_sd"], by_cli["transform_sd"]);
  EXPECT_EQ(by_run["surface"], by_cli["surface"]);
  // ... and not as the defaults would.
  const test::CliRun defaults =
      test::runPivotal("register --landmarks " + subject + "/lm/landmarks.json --model-landmarks " +
                       testdata("phantom_landmarks.mrk.json") + " --sweep " + subject + "/sw/sweep.pcd --mesh " +
                       testdata("phantom.stl") + " --tool-file " + subject +
                       "/calibration/tool.json --tool Stylus -q -o " + dir.file("default.json"));
  ASSERT_EQ(defaults.code, 0) << defaults.output;
  EXPECT_NE(test::readJsonFile(dir.file("default.json"))["surface"], by_run["surface"]);
}

// Everything the CLI can set, `pivotal run` can set too: every option of
// `pivotal calibrate`, `digitize` and `register` (as --help lists them) has
// its key in the default config, or is named here with why it has none.
TEST(RunConfig, EveryCliSettingHasAConfigKey) {
  const json config = json::parse(test::runPivotal("run --print-default-config").output);
  const std::string source = "/tool/calibration/source/";
  const std::string session = "/subjects/0/sessions/0/";
  const std::string sweep = "/subjects/0/sessions/1/";
  const std::string surface = sweep + "registration/surface/";
  // "" : not a setting of the config (outputs the runner names, or live sources,
  // which pivotal run refuses: record them first).
  const std::map<std::string, std::map<std::string, std::string>> keys = {
      {"calibrate",
       {{"--help", ""},
        {"--format", source + "format"},
        {"--columns", source + "columns"},
        {"--units", source + "units"},
        {"--tools", source + "tools"},
        {"--skip-lines", source + "skip_lines"},
        {"--rate", source + "rate_hz"},
        {"--missing", source + "missing"},
        {"--tool", "/tool/name"},
        {"--reference", "/tool/calibration/reference"},
        {"--method", "/tool/calibration/method"},
        {"--threshold-mm", "/tool/calibration/threshold_mm"},
        {"--tip-radius-mm", "/tool/calibration/tip_radius_mm"},
        {"--max-rms-mm", "/tool/calibration/max_rms_mm"},
        {"--min-coverage-deg", "/tool/calibration/min_coverage_deg"},
        {"--slip-gate", "/tool/calibration/slip_gate"},
        {"--estimate-time-offset", "/tool/calibration/estimate_time_offset"},
        {"--time-offset-range-s", "/tool/calibration/time_offset_range_s"},
        {"--seed", "/tool/calibration/seed"},
        {"--spin", "/tool/calibration/spin"},
        {"--min-spin-deg", "/tool/calibration/spin_gates/min_spin_deg"},
        {"--max-wobble-deg", "/tool/calibration/spin_gates/max_tilt_rms_deg"},
        // --method spin completes an existing tool file: not a stage of a run.
        {"--tool-file", ""},
        {"--output", "/outputs/plus_xml"},
        {"--report", ""},
        {"--quiet", ""},
        {"--record", ""},
        {"--target-samples", ""},
        {"--target-coverage-deg", ""},
        {"--target-rms-mm", ""},
        {"--time-limit", ""},
        {"--min-pose-change-deg", ""},
        {"--min-pose-change-mm", ""},
        {"--max-skew-ms", ""},
        {"--idle-timeout", ""},
        {"--connect-timeout", ""},
        {"--publish", ""},
        {"--serve", ""}}},
      {"digitize",
       {{"--help", ""},
        {"--format", session + "source/format"},
        {"--columns", session + "source/columns"},
        {"--units", session + "source/units"},
        {"--tools", session + "source/tools"},
        {"--skip-lines", session + "source/skip_lines"},
        {"--rate", session + "source/rate_hz"},
        {"--missing", session + "source/missing"},
        {"--tool-file", "/tool/tool_file"},
        {"--tool", "/tool/name"},
        {"--reference", "/reference"},
        {"--mode", session + "mode"},
        {"--labels", "/defaults/landmarks/labels"},
        {"--output", "/outputs/landmark_formats"},
        {"--report", ""},
        {"--ascii", "/outputs/ascii"},
        {"--quiet", ""},
        {"--trigger", "/defaults/landmarks/trigger"},
        {"--ranges", "/defaults/landmarks/ranges"},
        {"--frame-ranges", "/defaults/landmarks/ranges"},
        {"--dwell-tolerance-mm", "/defaults/landmarks/dwell_tolerance_mm"},
        {"--min-dwell-s", "/defaults/landmarks/min_dwell_s"},
        {"--min-frames", "/defaults/landmarks/min_frames"},
        {"--min-pivot-deg", "/defaults/landmarks/min_pivot_deg"},
        {"--max-gap-s", "/defaults/landmarks/max_gap_s"},
        {"--merge-distance-mm", "/defaults/landmarks/merge_distance_mm"},
        {"--max-drift-mm-s", "/defaults/landmarks/max_drift_mm_s"},
        {"--duplicate-distance-mm", "/defaults/landmarks/duplicate_distance_mm"},
        {"--min-spacing-mm", "/defaults/sweep/min_spacing_mm"},
        {"--max-speed-mm-s", "/defaults/sweep/max_speed_mm_s"},
        {"--dwell-radius-mm", "/defaults/sweep/dwell_radius_mm"},
        {"--dwell-time-s", "/defaults/sweep/dwell_time_s"},
        {"--tool-time-offset-s", "/defaults/pairing/tool_time_offset_s"},
        {"--reference-time-offset-s", "/defaults/pairing/reference_time_offset_s"},
        {"--max-pairing-gap-s", "/defaults/pairing/max_pairing_gap_s"},
        {"--max-frames", ""},
        {"--duration", ""},
        {"--max-skew-ms", ""},
        {"--idle-timeout", ""},
        {"--connect-timeout", ""},
        {"--reconnect-timeout", ""},
        {"--publish", ""},
        {"--publish-registration", ""},
        // Live guidance: a run config's sessions are recordings, registered afterwards.
        {"--mesh", ""},
        {"--model-landmarks", ""},
        {"--targets", ""},
        {"--init", ""},
        {"--guidance", ""},
        {"--stop-tre-mm", ""},
        {"--patches", ""},
        {"--point-noise-mm", ""},
        {"--serve", ""}}},
      {"register",
       {{"--help", ""},
        {"--landmarks", ""},  // the landmarks session's digitized landmarks
        {"--model-landmarks", session + "model_landmarks"},
        {"--sweep", ""},  // the sweep session's cloud
        {"--mesh", sweep + "mesh"},
        {"--mesh-units", sweep + "mesh_units"},
        {"--init", sweep + "registration/init"},
        {"--tool-file", "/tool/tool_file"},
        {"--tool", "/tool/name"},
        {"--targets", session + "registration/targets"},
        {"--scale", session + "registration/scale"},
        {"--fle-mm", session + "registration/fle_mm"},
        {"--collinearity-threshold", session + "registration/collinearity_threshold"},
        {"--confidence", session + "registration/confidence_level"},
        {"--match", session + "registration/match"},
        {"--exclude-outliers", session + "registration/exclude_outliers"},
        {"--duplicate-distance-mm", session + "registration/duplicate_distance_mm"},
        {"--tip-radius-mm", sweep + "registration/tip_radius_mm"},
        {"--max-iterations", surface + "max_iterations"},
        {"--min-rotation-deg", surface + "min_rotation_change_deg"},
        {"--min-translation-mm", surface + "min_translation_change_mm"},
        {"--kernel", surface + "kernel"},
        {"--kernel-width", surface + "kernel_width"},
        {"--trim", surface + "trim_fraction"},
        {"--levels", surface + "levels"},
        {"--landmark-weight", surface + "landmark_weight"},
        {"--landmarks-init-only", sweep + "registration/joint"},
        {"--global", sweep + "registration/global_init"},
        {"--threads", surface + "threads"},
        {"--mesh-index", sweep + "registration/mesh_index"},
        {"--output", ""},
        {"--quiet", ""}}},
  };
  for (const auto& [command, flags] : keys) {
    const std::string help = test::runPivotal(command + " --help").output;
    std::istringstream lines(help);
    std::set<std::string> listed;
    for (std::string line; std::getline(lines, line);) {
      // "  --name ..." or "  -o,--output ...": the long name.
      const std::size_t at = line.find("--");
      if (line.rfind("  -", 0) != 0 || at == std::string::npos) continue;
      const std::size_t end = line.find_first_of(" =", at);
      listed.insert(line.substr(at, end - at));
    }
    EXPECT_GT(listed.size(), 10u) << command;
    for (const std::string& flag : listed) {
      const auto it = flags.find(flag);
      ASSERT_NE(it, flags.end()) << "pivotal " << command << " " << flag << ": no config key named for it";
      if (!it->second.empty()) {
        EXPECT_TRUE(config.contains(json::json_pointer(it->second)))
            << "pivotal " << command << " " << flag << ": " << it->second << " is not in --print-default-config";
      }
    }
    for (const auto& [flag, key] : flags) EXPECT_EQ(listed.count(flag), 1u) << command << " " << flag;
  }
}

TEST(RunConfig, ClosestMatch) {
  EXPECT_EQ(pipeline::closestMatch("dwell_tolerance_cm", {"dwell_tolerance_mm", "min_dwell_s"}), "dwell_tolerance_mm");
  EXPECT_EQ(pipeline::closestMatch("xyz", {"sessions", "subjects"}), "");
  EXPECT_EQ(pipeline::editDistance("kitten", "sitting"), 3u);
}

TEST(ValidateCli, ReportsEveryIssueAndExitsTwo) {
  test::TempDir dir;
  json j = baseConfig(dir);
  j["sessions"][0]["mode"] = "sweeps";
  j["sessions"][2]["mesh"] = "missing.stl";
  writeText(dir.file("bad.json"), j.dump());
  const test::CliRun r = test::runPivotal("validate " + dir.file("bad.json"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("/sessions/0/mode: expected one of landmarks, sweep"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("/sessions/2/mesh: file not found"), std::string::npos) << r.output;
  const test::CliRun ok = test::runPivotal("validate " + std::string(PIVOTAL_SOURCE_DIR) + "/configs/demo.json");
  EXPECT_EQ(ok.code, 0) << ok.output;
  const test::CliRun d = test::runPivotal("run --print-default-config");
  EXPECT_EQ(d.code, 0);
  EXPECT_NO_THROW({
    const json printed = json::parse(d.output);
    EXPECT_TRUE(printed.contains("subjects"));
  });
}

}  // namespace
}  // namespace pivotal
