#pragma once
// `--publish [ADDR:]PORT` on live captures: pivotal serves OpenIGTLink to 3D
// Slicer's OpenIGTLinkIF (docs/digitize.md, "Publishing to 3D Slicer").

#include <memory>
#include <string>

#include "pivotal/digitize/digitize_run.h"
#include "pivotal/io/igtl_publisher.h"

namespace pivotal::app {

/// What a live digitize publishes, by OpenIGTLink device name.
struct PublishNames {
  std::string tip;        ///< TRANSFORM StylusTipToStylus: the tip offset
  std::string pointer;    ///< TRANSFORM StylusToReference (or StylusToTracker): the live pointer
  std::string landmarks;  ///< POINT Landmarks
  std::string sweep;      ///< POLYDATA Sweep
};

/// The names for a run whose pointer pose is `tool_pose_name`. Throws
/// UsageError when one is longer than an OpenIGTLink device name.
PublishNames publishNames(const std::string& tool_pose_name);

/// model_from_reference of a registration.json (pivotal register's output).
/// Throws io::InputError naming the file.
Eigen::Matrix4d readRegistrationMatrix(const std::string& path);

/// Feeds a publisher from a live capture. Digitize: the tip calibration at
/// the start, the pointer every frame, the landmarks or the sweep at every
/// checkpoint and at the end. Calibrate: the pointer every frame, the tip
/// offset of every solved fit. Every call returns without waiting for a client.
class LivePublisher {
 public:
  /// Listens now on `address` ([ADDR:]PORT); `registration` (a
  /// registration.json, may be empty) is sent as ReferenceToModel. `command`
  /// names the subcommand in the lines on stderr.
  LivePublisher(const std::string& command, const std::string& address, const std::string& registration);
  ~LivePublisher();
  LivePublisher(const LivePublisher&) = delete;
  LivePublisher& operator=(const LivePublisher&) = delete;

  /// The tip offset p as StylusTipToStylus, for the pointer `tool_pose_name`.
  void tip(const std::string& tool_pose_name, const Eigen::Vector3d& tip_offset_mm);
  /// The pointer's pose (sent when usable).
  void pointer(const std::string& tool_pose_name, const Pose& pose, PoseStatus status, double timestamp_s);

  void start(const pipeline::DigitizeRun& run);
  void pose(const pipeline::PairedPose& p) { pointer(names_.pointer, p.frame_from_tool, p.status, p.timestamp_s); }
  /// The landmarks or the sweep so far (sent only when they changed).
  void update(const pipeline::DigitizeRun& run);
  /// Lets clients take what waits (at most 1 s), then closes.
  void finish();
  [[nodiscard]] int port() const { return publisher_->port(); }

 private:
  void name(const std::string& tool_pose_name);
  std::unique_ptr<io::IgtlPublisher> publisher_;
  PublishNames names_;
  std::string registration_path_;
  Eigen::Matrix4d registration_ = Eigen::Matrix4d::Identity();
  std::size_t sent_points_ = static_cast<std::size_t>(-1);
  std::vector<io::PublishedPoint> sent_landmarks_;
  bool sent_any_landmarks_ = false;
};

}  // namespace pivotal::app
