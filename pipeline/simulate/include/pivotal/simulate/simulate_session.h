#pragma once
// Simulated digitizing sessions with known ground truth, for the tests, the
// demo data and `pivotal simulate landmarks|sweep|phantom`. A reference sensor
// fixed to the phantom drifts and turns slowly in the tracker's frame; the
// pointer lies still on the table, then touches the surface: it dwells on
// landmarks while pivoting about its tip, or strokes the surface with lift-offs
// between strokes. Eigen only.

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "pivotal/cal/pose.h"
#include "pivotal/cal/settings_check.h"
#include "pivotal/io/mesh_io.h"

namespace pivotal::pipeline {

/// The fixed non-trivial model_from_reference the simulators use by default.
Pose defaultModelFromReference();

struct SessionSimOptions {
  Pose model_from_reference = defaultModelFromReference();  ///< true transform
  Eigen::Vector3d tip_offset_mm{-12.5, 3.0, -158.0};        ///< p, stylus sensor frame [mm]
  double tip_radius_mm = 0.0;   ///< ball tip: its centre sits one radius off the surface [mm]
  double rate_hz = 40.0;        ///< frame rate [Hz]
  double start_time_s = 100.0;  ///< first timestamp [s]
  Eigen::Vector3d reference_position_mm{40.0, -20.0, -950.0};  ///< reference sensor at t = 0, tracker frame
  double reference_drift_mm_per_s = 0.8;                       ///< slow translation of the reference [mm/s]
  double reference_turn_deg_per_s = 0.6;                       ///< slow rotation of the reference [deg/s]
  double position_noise_mm = 0.0;                              ///< per-axis σ on both tools' positions [mm]
  double orientation_noise_deg = 0.0;                          ///< per-axis σ on both tools' orientations [deg]
  double dropout_fraction = 0.0;                               ///< frames where one tool is reported invalid
  double rest_s = 2.0;                                         ///< pointer lying still on the table first [s]
  // Landmark sessions
  double dwell_s = 1.5;          ///< time on each landmark [s]
  double pivot_deg = 20.0;       ///< pivoting amplitude about the tip while dwelling [deg]
  double travel_s = 1.2;         ///< time between landmarks [s]
  double travel_lift_mm = 30.0;  ///< how high the tip lifts while travelling between landmarks [mm]
  /// A tip not held firmly in its divot: in the middle third of each dwell
  /// the tip slides this far along the surface (a random tangent direction
  /// per landmark) and stays there [mm]. The landmark's truth stays the divot.
  double slide_mm = 0.0;
  // Sweep sessions
  int strokes = 8;                      ///< strokes over the surface
  double stroke_length_mm = 40.0;       ///< length of each stroke [mm]
  double stroke_speed_mm_per_s = 25.0;  ///< tip speed along a stroke [mm/s]
  double lift_s = 0.8;                  ///< lift-off between strokes [s]
  double lift_mm = 15.0;                ///< how high the tip lifts off [mm]
  std::uint64_t seed = 1;

  [[nodiscard]] cal::SettingProblems check() const;  ///< every setting out of range (empty when usable)
};

/// What the pointer is doing in a frame.
enum class SessionPhase : std::uint8_t { kRest, kTravel, kDwell, kContact, kLift };
const char* toString(SessionPhase phase);

struct SessionFrame {
  double timestamp_s = 0.0;
  Pose tracker_from_stylus = Pose::Identity();     ///< as reported (noisy)
  Pose tracker_from_reference = Pose::Identity();  ///< as reported (noisy)
  PoseStatus stylus_status = PoseStatus::kOk;
  PoseStatus reference_status = PoseStatus::kOk;
  SessionPhase phase = SessionPhase::kRest;
  int landmark = -1;  ///< index into landmarks while dwelling on one
  /// Noise-free truth in the reference frame: the tip (ball) centre, and the
  /// surface contact point (meaningful in kDwell and kContact).
  Eigen::Vector3d tip_center_reference_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d contact_reference_mm = Eigen::Vector3d::Zero();
};

struct SimulatedLandmark {
  std::string label;
  Eigen::Vector3d model_mm = Eigen::Vector3d::Zero();                 ///< on the surface, model frame
  Eigen::Vector3d reference_mm = Eigen::Vector3d::Zero();             ///< same point, reference frame
  Eigen::Vector3d tip_center_reference_mm = Eigen::Vector3d::Zero();  ///< ball centre while touching it
  Eigen::Vector3d normal_model = Eigen::Vector3d::Zero();             ///< outward surface normal
  std::size_t frame_first = 0, frame_last = 0;                        ///< the dwell
};

struct SessionSimulation {
  std::vector<SessionFrame> frames;
  std::vector<SimulatedLandmark> landmarks;  ///< landmark sessions only
};

/// `landmarks_model` empty: `count` well-spread mesh vertices are picked.
/// Labels default to L1, L2, ... Throws std::invalid_argument on bad options.
SessionSimulation simulateLandmarkSession(const io::Mesh& mesh, std::vector<Eigen::Vector3d> landmarks_model,
                                          std::vector<std::string> labels, const SessionSimOptions& options,
                                          int count = 6);
SessionSimulation simulateSweepSession(const io::Mesh& mesh, const SessionSimOptions& options);

/// `count` mesh vertices spread by farthest-point sampling (deterministic).
std::vector<Eigen::Vector3d> pickSpreadVertices(const io::Mesh& mesh, int count);

/// A procedurally generated, non-symmetric phantom (a lumpy ellipsoid about
/// 120 x 84 x 60 mm with a nose), outward-wound, 2·rings·segments triangles.
io::Mesh makePhantomMesh(int rings = 100, int segments = 120);

/// Names written into the recording and the truth.
struct SessionNames {
  std::string tool = "Stylus";          ///< pose <tool>ToTracker
  std::string reference = "Reference";  ///< pose <reference>ToTracker
  std::string kind;                     ///< "landmarks" or "sweep"
  std::string mesh;                     ///< mesh path, for provenance
  std::string recording;                ///< recording path, for provenance
};

/// Writes the session as a PLUS .igs.mha (StylusToTracker and
/// ReferenceToTracker with statuses), atomically. Throws InputError.
void writeSessionRecording(const std::string& path, const SessionSimulation& sim, const SessionNames& names);

/// The truth as JSON text: landmarks (model and reference frames, ball
/// centres, dwell frames), sweep contact points and ball centres (reference
/// and model frames) per contact frame, rest/lift/invalid frames, the true
/// model_from_reference (row-major 4x4), tip offset and radius, the settings.
std::string sessionTruthJson(const SessionSimulation& sim, const SessionSimOptions& options, const SessionNames& names);

}  // namespace pivotal::pipeline
