#pragma once
// The pointer's poses, paired with the reference's and shifted by each tool's
// time offset, one frame at a time: the input of both digitizing modes, and
// of calibration with an estimated time offset.

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>

#include "pivotal/cal/settings_check.h"
#include "pivotal/io/frame_source.h"

namespace pivotal::pipeline {

struct PairingSettings {
  /// Added to the pointer's timestamps, as PLUS's LocalTimeOffsetSec
  /// (corrected time = source time + offset) [s].
  double tool_time_offset_s = 0.0;
  /// The same for the reference tool [s].
  double reference_time_offset_s = 0.0;
  /// Largest gap between the two reference samples that bracket a pointer
  /// sample; a wider gap (dropout) leaves that pointer sample unpaired [s].
  double max_pairing_gap_s = 0.1;
  /// Every setting out of range (empty when usable).
  [[nodiscard]] cal::SettingProblems check() const;
};

/// One pointer pose in the output frame.
struct PairedPose {
  std::int64_t index = 0;                    ///< frame index of the pointer sample
  double timestamp_s = 0.0;                  ///< corrected time of the pointer sample
  Pose frame_from_tool = Pose::Identity();   ///< tracker_from_tool or reference_from_tool
  PoseStatus status = PoseStatus::kMissing;  ///< kStale: no reference pose near enough in time
  double skew_s = 0.0;                       ///< |time of the nearest reference sample used − wanted time|
  std::optional<double> trigger;             ///< the frame's trigger column, if the source has one
};

/// With equal offsets (the usual case) the pointer is paired with the
/// reference of the same frame, as the source recorded them (skew 0). With
/// different offsets the pointer sample at corrected time t is paired with the
/// reference pose at corrected time t, linearly interpolated (slerp for the
/// rotation) between the two reference samples that bracket it.
class TipStream {
 public:
  TipStream(std::unique_ptr<io::FrameSource> source, const std::string& tool, const std::string& reference,
            const PairingSettings& settings);
  bool next(PairedPose& out);

  [[nodiscard]] const std::string& toolPoseName() const { return tool_pose_name_; }
  [[nodiscard]] const std::string& frameName() const { return frame_name_; }
  [[nodiscard]] io::FrameSource& source() { return *source_; }
  [[nodiscard]] bool interpolating() const { return interpolate_; }

 private:
  struct RefSample {
    double t = 0.0;                ///< corrected time
    Pose pose = Pose::Identity();  ///< tracker_from_reference
    bool ok = false;
  };
  bool readFrame();
  void resolve(PairedPose& p) const;

  std::unique_ptr<io::FrameSource> source_;
  PairingSettings settings_;
  io::Frame frame_;
  std::size_t tool_index_ = 0;
  std::size_t reference_index_ = 0;
  bool use_reference_ = false;
  bool interpolate_ = false;
  bool eof_ = false;
  std::string tool_pose_name_;
  std::string frame_name_ = "tracker";
  std::deque<PairedPose> pending_;  ///< pointer samples (tracker_from_tool) waiting for a reference pose
  std::deque<RefSample> refs_;
};

}  // namespace pivotal::pipeline
