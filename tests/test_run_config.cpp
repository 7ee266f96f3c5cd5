// The run config: a table of bad configs (each names the JSON pointer at fault
// and says what was expected), defaults, path resolution and subject files.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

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
