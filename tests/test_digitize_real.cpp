// `pivotal digitize` as a user runs it, on the real PLUS recordings and on a
// simulated pivot calibration: outputs, exit codes, counts.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_test_util.h"
#include "io_test_util.h"
#include "pivotal/digitize/digitize_run.h"
#include "pivotal/io/cloud_io.h"
#include "pivotal/io/markups_io.h"
#include "pivotal/io/open_source.h"
#include "test_util.h"

namespace pivotal {
namespace {

using test::CliRun;
CliRun pivotalCli(const std::string& args) { return test::runPivotal(args); }

nlohmann::json readJson(const std::string& path) { return test::readJsonFile(path); }

// Frames of `file` where the stylus or the reference is not OK, counted from the source itself.
std::int64_t invalidFrames(const std::string& file) {
  io::SourceSpec spec;
  spec.path = file;
  auto src = io::openSource(spec);
  const auto frames = test::readAll(*src);
  std::size_t stylus = 0, ref = 0;
  for (std::size_t i = 0; i < src->tools().size(); ++i) {
    if (src->tools()[i] == "StylusToTracker") stylus = i;
    if (src->tools()[i] == "ReferenceToTracker") ref = i;
  }
  std::int64_t n = 0;
  for (const auto& f : frames)
    n += (f.tools[stylus].status != PoseStatus::kOk || f.tools[ref].status != PoseStatus::kOk) ? 1 : 0;
  return n;
}

class DigitizeCli : public ::testing::Test {
 protected:
  test::TempDir dir;
  std::string toolFile() {
    const std::string rec = dir.file("piv.igs.mha"), tool = dir.file("tool.json");
    EXPECT_EQ(pivotalCli("simulate pivot --samples 300 --seed 3 -o " + rec).code, 0);
    const CliRun c = pivotalCli("calibrate " + rec + " --tip-radius-mm 1.5 -o " + tool + " -q");
    EXPECT_EQ(c.code, 0) << c.output;
    return tool;
  }
};

struct RealCase {
  const char* file;
  std::int64_t frames;
};

TEST_F(DigitizeCli, RealPlusRecordingsWithReference) {
  for (const RealCase& rc : {RealCase{"plus/ReferenceToRASCalibration.igs.mha", 93},
                             RealCase{"plus/WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha", 801}}) {
    if (!std::filesystem::exists(test::sharedData() / rc.file)) GTEST_SKIP() << "real data not found: " << rc.file;
    const std::string file = (test::sharedData() / rc.file).string();
    pipeline::DigitizeInput in;
    in.source.path = file;
    in.tool = "Stylus";
    in.reference = "Reference";
    in.tool_file = toolFile();
    for (const auto mode : {pipeline::DigitizeMode::kSweep, pipeline::DigitizeMode::kLandmarks}) {
      in.mode = mode;
      in.sweep.dwell_time_s = 0.0;  // keep every usable frame
      in.sweep.min_spacing_mm = 0.0;
      in.sweep.max_speed_mm_s = 0.0;
      in.landmarks.min_pivot_deg = 0.0;
      const pipeline::DigitizeRun run = pipeline::runDigitize(in);
      const auto& c = mode == pipeline::DigitizeMode::kSweep ? run.sweep.counts : run.landmarks.counts;
      EXPECT_EQ(c.frames, rc.frames) << rc.file;
      EXPECT_EQ(c.invalid, invalidFrames(file)) << rc.file;
      EXPECT_EQ(run.frame, "Reference");
      EXPECT_EQ(run.tool_pose_name, "StylusToReference");
      for (const auto& p : run.sweep.points) ASSERT_TRUE(p.position_mm.allFinite()) << rc.file;
      for (const auto& l : run.landmarks.landmarks) {
        ASSERT_TRUE(l.position_mm.allFinite()) << rc.file;
        ASSERT_TRUE(std::isfinite(l.uncertainty_mm)) << rc.file;
      }
      if (mode == pipeline::DigitizeMode::kSweep) {
        EXPECT_EQ(static_cast<std::int64_t>(run.sweep.points.size()), c.frames - c.invalid) << rc.file;
      }
    }
  }
}

TEST_F(DigitizeCli, WritesEveryOutputAndExitCodes) {
  PIVOTAL_REQUIRE_SHARED("plus/WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha");
  const std::string rec =
      (test::sharedData() / "plus/WaterTankBottomTranslationTrackerBuffer-trimmed.igs.mha").string();
  const std::string tool = toolFile();
  const std::string common = rec + " --tool-file " + tool + " --tool Stylus --reference Reference ";
  // Landmarks from frame ranges, in every landmark format.
  CliRun r = pivotalCli("digitize " + common + "--mode landmarks --frame-ranges 0:99,400:499 --labels A,B -o " +
                        dir.file("l.mrk.json") + " -o " + dir.file("l.fcsv") + " -o " + dir.file("l.json") + " -o " +
                        dir.file("l.pcd") + " --report " + dir.file("r.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = readJson(dir.file("l.json"));
  EXPECT_EQ(j["frame"], "Reference");
  ASSERT_EQ(j["landmarks"].size(), 2u);
  for (const char* key : {"label", "position_mm", "spread_rms_mm", "spread_max_mm", "uncertainty_mm", "confidence",
                          "frame_first", "frame_last", "frame_count", "t_start_s", "t_end_s"})
    EXPECT_TRUE(j["landmarks"][0].contains(key)) << key;
  EXPECT_EQ(j["landmarks"][1]["frame_first"], 400);
  EXPECT_EQ(j["landmarks"][1]["frame_count"], 100);
  const auto report = readJson(dir.file("r.json"));
  EXPECT_TRUE(report["duplicates"].is_array()) << "the report names landmarks that may be one divot twice";
  // Slicer files hold the same numbers, declared RAS (DESIGN.md's policy).
  for (const char* f : {"l.mrk.json", "l.fcsv", "l.json"}) {
    const io::MarkupSet m = io::readMarkups(dir.file(f));
    ASSERT_EQ(m.points.size(), 2u) << f;
    EXPECT_EQ(m.points[1].label, "B");
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(m.points[1].position_mm[a],
                  j["landmarks"][1]["position_mm"][static_cast<std::size_t>(a)].get<double>(), 1e-6)
          << f;
    if (std::string(f) != "l.json") {
      EXPECT_EQ(m.space, "RAS") << f;
    }
  }
  io::CloudMetadata meta;
  const auto cloud = io::readCloud(dir.file("l.pcd"), &meta);
  EXPECT_EQ(cloud.size(), 2u);
  EXPECT_DOUBLE_EQ(meta.tip_radius_mm, 1.5);
  EXPECT_EQ(meta.frame, "Reference");
  EXPECT_TRUE(readJson(dir.file("r.json"))["succeeded"].get<bool>());

  // More labels than landmarks: written anyway, exit 1.
  r = pivotalCli("digitize " + common + "--mode landmarks --frame-ranges 0:99 --labels A,B -o " + dir.file("m.json"));
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_EQ(readJson(dir.file("m.json"))["landmarks"].size(), 1u);
  EXPECT_NE(r.output.find("found 1 landmarks for 2 labels"), std::string::npos) << r.output;

  // A sweep, PCD and PLY.
  r = pivotalCli("digitize " + common + "--mode sweep --dwell-time-s 0 -o " + dir.file("s.pcd") + " -o " +
                 dir.file("s.ply") + " --report " + dir.file("s.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const auto pcd = io::readCloud(dir.file("s.pcd"));
  const auto ply = io::readCloud(dir.file("s.ply"));
  EXPECT_EQ(pcd.size(), ply.size());
  EXPECT_EQ(static_cast<std::size_t>(readJson(dir.file("s.json"))["points"].get<std::int64_t>()), pcd.size());

  // Bad usage and bad input: exit 2, one line naming the fault.
  EXPECT_EQ(pivotalCli("digitize --help").code, 0);
  r = pivotalCli("digitize " + common + "--mode sweep -o " + dir.file("s.fcsv"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("s.fcsv"), std::string::npos);
  r = pivotalCli("digitize " + common + "--mode landmarks --ranges 1:x -o " + dir.file("x.json"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--ranges"), std::string::npos);
  test::writeFile(dir.file("bad.json"), R"({"tip_offset_mm": [1, 2]})");
  r = pivotalCli("digitize " + rec + " --tool-file " + dir.file("bad.json") + " --tool Stylus --mode sweep -o " +
                 dir.file("b.pcd"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("/tip_offset_mm"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir.file("b.pcd")));
  r = pivotalCli("digitize igtl://localhost:18944 --tool-file " + tool + " --mode sweep -o " + dir.file("b.pcd"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("a live source needs --tool"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace pivotal
