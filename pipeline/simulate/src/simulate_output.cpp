// Writing a simulated session: the PLUS recording and its truth JSON.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "pivotal/io/error.h"
#include "pivotal/io/json_util.h"
#include "pivotal/io/plus_writer.h"
#include "pivotal/io/version.h"
#include "pivotal/simulate/simulate_session.h"

namespace pivotal::pipeline {

namespace {}  // namespace

void writeSessionRecording(const std::string& path, const SessionSimulation& sim, const SessionNames& names) {
  io::writeRecordingAtomic(path, {names.tool + "ToTracker", names.reference + "ToTracker"},
                           [&](io::PlusSequenceWriter& writer) {
                             io::Frame frame;
                             frame.tools.resize(2);
                             for (std::size_t i = 0; i < sim.frames.size(); ++i) {
                               const SessionFrame& f = sim.frames[i];
                               frame.index = static_cast<std::int64_t>(i);
                               frame.timestamp_s = f.timestamp_s;
                               frame.tools[0] = {f.tracker_from_stylus, f.stylus_status};
                               frame.tools[1] = {f.tracker_from_reference, f.reference_status};
                               writer.write(frame);
                             }
                           });
}

std::string sessionTruthJson(const SessionSimulation& sim, const SessionSimOptions& o, const SessionNames& names) {
  nlohmann::json t;
  t["kind"] = names.kind;
  t["tool"] = names.tool;
  t["reference"] = names.reference;
  t["frame"] = names.reference;
  t["mesh"] = names.mesh;
  t["recording"] = names.recording;
  t["model_from_reference"] = io::rowsJson<nlohmann::json>(o.model_from_reference.matrix());
  t["tip_offset_mm"] = io::vectorJson<nlohmann::json>(o.tip_offset_mm);
  t["tip_radius_mm"] = o.tip_radius_mm;
  nlohmann::json landmarks = nlohmann::json::array();
  for (const auto& lm : sim.landmarks)
    landmarks.push_back({{"label", lm.label},
                         {"model_mm", io::vectorJson<nlohmann::json>(lm.model_mm)},
                         {"reference_mm", io::vectorJson<nlohmann::json>(lm.reference_mm)},
                         {"tip_center_reference_mm", io::vectorJson<nlohmann::json>(lm.tip_center_reference_mm)},
                         {"normal_model", io::vectorJson<nlohmann::json>(lm.normal_model)},
                         {"frame_first", lm.frame_first},
                         {"frame_last", lm.frame_last},
                         {"t_start_s", sim.frames[lm.frame_first].timestamp_s},
                         {"t_end_s", sim.frames[lm.frame_last].timestamp_s}});
  t["landmarks"] = landmarks;
  // Sweep contact: [frame, contact x y z, ball centre x y z] in the reference frame.
  nlohmann::json contact = nlohmann::json::array();
  nlohmann::json rest = nlohmann::json::array(), lift = nlohmann::json::array(), invalid = nlohmann::json::array();
  for (std::size_t i = 0; i < sim.frames.size(); ++i) {
    const SessionFrame& f = sim.frames[i];
    if (f.phase == SessionPhase::kContact) {
      const auto& c = f.contact_reference_mm;
      const auto& b = f.tip_center_reference_mm;
      contact.push_back({i, c.x(), c.y(), c.z(), b.x(), b.y(), b.z()});
    }
    if (f.phase == SessionPhase::kRest) rest.push_back(i);
    if (f.phase == SessionPhase::kLift) lift.push_back(i);
    if (f.stylus_status != PoseStatus::kOk || f.reference_status != PoseStatus::kOk) invalid.push_back(i);
  }
  t["sweep_contacts"] = {
      {"columns",
       {"frame", "contact_x_mm", "contact_y_mm", "contact_z_mm", "center_x_mm", "center_y_mm", "center_z_mm"}},
      {"frame", names.reference},
      {"rows", contact}};
  t["rest_frames"] = rest;
  t["lift_frames"] = lift;
  t["invalid_frames"] = invalid;
  t["frames"] = sim.frames.size();
  t["settings"] = {{"rate_hz", o.rate_hz},
                   {"position_noise_mm", o.position_noise_mm},
                   {"orientation_noise_deg", o.orientation_noise_deg},
                   {"dropout_fraction", o.dropout_fraction},
                   {"rest_s", o.rest_s},
                   {"dwell_s", o.dwell_s},
                   {"pivot_deg", o.pivot_deg},
                   {"travel_s", o.travel_s},
                   {"travel_lift_mm", o.travel_lift_mm},
                   {"slide_mm", o.slide_mm},
                   {"strokes", o.strokes},
                   {"stroke_length_mm", o.stroke_length_mm},
                   {"stroke_speed_mm_per_s", o.stroke_speed_mm_per_s},
                   {"lift_s", o.lift_s},
                   {"lift_mm", o.lift_mm},
                   {"reference_drift_mm_per_s", o.reference_drift_mm_per_s},
                   {"reference_turn_deg_per_s", o.reference_turn_deg_per_s},
                   {"seed", o.seed}};
  t["pivotal_version"] = version();
  return io::dumpJson(t, 1) + "\n";
}

}  // namespace pivotal::pipeline
