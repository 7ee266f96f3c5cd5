// Writers of the digitizing stage's outputs. Key names are part of the
// user-facing contract (docs/outputs.md, "Landmark JSON").

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "pivotal/digitize/digitize_run.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/json_util.h"
#include "pivotal/io/markups_io.h"
#include "pivotal/io/version.h"

namespace pivotal::pipeline {
namespace {

using json = nlohmann::ordered_json;

json landmarkObject(const Landmark& l, bool full) {
  json j;
  j["label"] = l.label;
  j["position_mm"] = io::vectorJson(l.position_mm);
  j["spread_rms_mm"] = l.spread_rms_mm;
  j["spread_max_mm"] = l.spread_max_mm;
  j["uncertainty_mm"] = l.uncertainty_mm;
  j["confidence"] = l.confidence;
  j["frame_first"] = l.frame_first;
  j["frame_last"] = l.frame_last;
  j["frame_count"] = l.frame_count;
  j["t_start_s"] = l.t_start_s;
  j["t_end_s"] = l.t_end_s;
  j["systematic_uncertainty_mm"] = l.systematic_uncertainty_mm;
  if (!full) return j;
  j["random_uncertainty_mm"] = l.random_uncertainty_mm;
  j["covariance_mm2"] = io::rowsJson(l.covariance_mm2);
  j["systematic_covariance_mm2"] = io::rowsJson(l.systematic_covariance_mm2);
  j["effective_samples"] = l.effective_samples;
  j["frames_rejected"] = l.frames_rejected;
  j["pivot_deg"] = l.pivot_deg;
  return j;
}

json header(const DigitizeRun& run) {
  json j;
  j["frame"] = run.frame;
  j["tool"] = run.tool.tool;
  j["tool_pose"] = run.tool_pose_name;
  j["tool_file"] = run.tool.path;
  j["tip_offset_mm"] = io::vectorJson(run.tool.tip_offset_mm);
  j["tip_radius_mm"] = run.tool.tip_radius_mm;
  j["source"] = run.source_description;
  return j;
}

json countsObject(const StreamCounts& c) {
  json j;
  j["frames"] = c.frames;
  j["frames_invalid"] = c.invalid;
  j["frames_unpaired"] = c.unpaired;
  j["pairing_skew_mean_s"] = c.skew_mean_s;
  j["pairing_skew_max_s"] = c.skew_max_s;
  return j;
}

io::MarkupSet markupsOf(const DigitizeRun& run) {
  // Slicer shows tracker-side numbers unchanged in its RAS scene, so the
  // numbers are written as they are, declared RAS: they land where a live
  // OpenIGTLink stream of the same data would.
  io::MarkupSet set;
  set.space = "RAS";
  for (const Landmark& l : run.landmarks.landmarks)
    set.points.push_back({l.label, l.position_mm,
                          "pivotal: frame " + run.frame + ", 1 sigma " + std::to_string(l.uncertainty_mm) + " mm"});
  return set;
}

io::CloudMetadata metaOf(const DigitizeRun& run) {
  io::CloudMetadata m;
  m.frame = run.frame;
  m.tip_radius_mm = run.tool.tip_radius_mm;
  m.tool = run.tool.tool.empty() ? run.tool_pose_name : run.tool.tool;
  m.source = run.source_description;
  return m;
}

}  // namespace

std::string landmarkJson(const DigitizeRun& run) {
  json j = header(run);
  j["landmarks"] = json::array();
  for (const Landmark& l : run.landmarks.landmarks) j["landmarks"].push_back(landmarkObject(l, false));
  j["pivotal_version"] = version();
  return io::dumpJson(j, 2) + "\n";
}

std::string digitizeReportJson(const DigitizeRun& run) {
  json j = header(run);
  j["mode"] = run.mode == DigitizeMode::kLandmarks ? "landmarks" : "sweep";
  j["succeeded"] = digitizeSucceeded(run);
  j["tool_kind"] = run.tool.kind;
  j["tip_offset_covariance_mm2"] = io::rowsJson(run.tool.tip_offset_covariance_mm2);
  j["tool_time_offset_s"] = run.pairing.tool_time_offset_s;
  j["reference_time_offset_s"] = run.pairing.reference_time_offset_s;
  j["reference_interpolated"] = run.interpolated;
  if (run.mode == DigitizeMode::kLandmarks) {
    const LandmarkResult& r = run.landmarks;
    j["counts"] = countsObject(r.counts);
    j["label_mismatch"] = r.label_mismatch;
    j["landmarks"] = json::array();
    for (const Landmark& l : r.landmarks) j["landmarks"].push_back(landmarkObject(l, true));
    j["not_landmarks"] = json::array();
    for (const RejectedDwell& d : r.rejected)
      j["not_landmarks"].push_back({{"frame_first", d.frame_first},
                                    {"frame_last", d.frame_last},
                                    {"t_start_s", d.t_start_s},
                                    {"t_end_s", d.t_end_s},
                                    {"position_mm", io::vectorJson(d.position_mm)},
                                    {"pivot_deg", d.pivot_deg},
                                    {"reason", d.reason}});
    // Landmarks closer than the duplicate distance: probably one divot twice.
    j["duplicates"] = json::array();
    for (const LandmarkDuplicate& d : r.duplicates)
      j["duplicates"].push_back({{"first", r.landmarks.at(d.first).label},
                                 {"second", r.landmarks.at(d.second).label},
                                 {"distance_mm", d.distance_mm}});
  } else {
    const SweepResult& w = run.sweep;
    j["counts"] = countsObject(w.counts);
    j["points"] = w.points.size();
    j["dropped_spacing"] = w.dropped_spacing;
    j["dropped_speed"] = w.dropped_speed;
    j["dropped_dwell"] = w.dropped_dwell;
    j["tip_speed_rms_mm_s"] = w.speed_rms_mm_s;
    j["pairing_skew_error_mm"] = w.skew_error_mm;
  }
  j["warnings"] = run.warnings;
  j["pivotal_version"] = version();
  j["git_revision"] = gitRevision();
  return io::dumpJson(j, 2) + "\n";
}

void checkDigitizeOutput(DigitizeMode mode, const std::string& path) {
  const std::string ext = io::outputExtension(path);
  const bool cloud = ext == ".pcd" || ext == ".ply";
  const bool marks = ext == ".mrk.json" || ext == ".fcsv" || ext == ".json";
  if (mode == DigitizeMode::kSweep && !cloud)
    throw std::invalid_argument("-o " + path + ": a sweep is written as .pcd or .ply, not '" + ext + "'");
  if (mode == DigitizeMode::kLandmarks && !cloud && !marks)
    throw std::invalid_argument("-o " + path + ": unknown output type '" + ext +
                                "' (landmarks: .mrk.json, .fcsv, .json, .pcd or .ply)");
}

void writeDigitizeOutput(const DigitizeRun& run, const std::string& path, io::CloudEncoding encoding) {
  checkDigitizeOutput(run.mode, path);
  const std::string ext = io::outputExtension(path);
  if (ext == ".mrk.json") return io::writeMarkupsJson(path, markupsOf(run));
  if (ext == ".fcsv") return io::writeFcsv(path, markupsOf(run));
  if (ext == ".json") return io::writeFileAtomic(path, landmarkJson(run));
  if (run.mode == DigitizeMode::kSweep) return io::writeCloud(path, run.sweep.points, metaOf(run), encoding);
  std::vector<io::CloudPoint> points;
  for (const Landmark& l : run.landmarks.landmarks) {
    io::CloudPoint p;
    p.position_mm = l.position_mm;
    p.timestamp_s = l.t_start_s;
    p.frame = l.frame_first;
    points.push_back(p);
  }
  io::writeCloud(path, points, metaOf(run), encoding);
}

}  // namespace pivotal::pipeline
