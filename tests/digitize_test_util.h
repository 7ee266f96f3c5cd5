#pragma once
// Synthetic digitizing sessions built from ground truth: a reference sensor
// that moves, a pointer that touches known points while pivoting, rests,
// noise and dropouts; served through an in-memory FrameSource.

#include <cmath>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "pivotal/io/frame_source.h"

namespace pivotal::test {

/// A FrameSource over frames held in memory (tools: StylusToTracker, ReferenceToTracker).
class VectorSource final : public io::FrameSource {
 public:
  explicit VectorSource(std::vector<io::Frame> frames,
                        std::vector<std::string> tools = {"StylusToTracker", "ReferenceToTracker"})
      : frames_(std::move(frames)), tools_(std::move(tools)) {}
  [[nodiscard]] const std::vector<std::string>& tools() const override { return tools_; }
  bool next(io::Frame& f) override {
    if (at_ >= frames_.size()) return false;
    f = frames_[at_++];
    return true;
  }
  [[nodiscard]] std::string describe() const override { return "synthetic session"; }

 private:
  std::vector<io::Frame> frames_;
  std::vector<std::string> tools_;
  std::size_t at_ = 0;
};

inline Pose rotationPose(const Eigen::Vector3d& axis, double angle_rad, const Eigen::Vector3d& t) {
  Pose p = Pose::Identity();
  p.linear() = Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
  p.translation() = t;
  return p;
}

/// Builds a session at `rate_hz`. Every segment appends frames; the pointer's
/// truth is given in the reference frame, the reference's motion by a
/// function of time (tracker_from_reference).
struct SessionBuilder {
  Eigen::Vector3d p{-12.0, 3.0, -158.0};  ///< true tip offset [mm]
  double rate_hz = 50.0;
  double position_noise_mm = 0.0;      ///< per axis, on the pointer's position
  double orientation_noise_deg = 0.0;  ///< per axis, on the pointer's rotation
  double dropout_fraction = 0.0;       ///< pointer frames marked invalid
  double reference_lag_s = 0.0;        ///< the reference's pose in a frame is this old
  std::function<Pose(double)> tracker_from_reference = [](double) {
    return rotationPose(Eigen::Vector3d::UnitZ(), 0.3, Eigen::Vector3d(100, -50, -900));
  };
  std::mt19937_64 rng{1};
  std::vector<io::Frame> frames;
  std::int64_t dropouts = 0;
  double t = 0.0;
  Eigen::Vector3d tip{0, 0, 0};  ///< current tip (reference frame)
  Eigen::Matrix3d base = Eigen::AngleAxisd(2.5, Eigen::Vector3d(1, 0.2, 0).normalized()).toRotationMatrix();

  void emit(const Pose& reference_from_tool, std::optional<double> trigger = std::nullopt) {
    std::normal_distribution<double> n(0.0, 1.0);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Pose tool = tracker_from_reference(t) * reference_from_tool;
    const double s = orientation_noise_deg * M_PI / 180.0;
    if (s > 0) {
      const Eigen::Vector3d w(n(rng) * s, n(rng) * s, n(rng) * s);
      tool.linear() = tool.linear() * Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    }
    tool.translation() += position_noise_mm * Eigen::Vector3d(n(rng), n(rng), n(rng));
    io::Frame f;
    f.index = static_cast<std::int64_t>(frames.size());
    f.timestamp_s = t;
    f.trigger = trigger;
    f.tools.resize(2);
    f.tools[0].tracker_from_tool = tool;
    f.tools[0].status = PoseStatus::kOk;
    if (dropout_fraction > 0 && u(rng) < dropout_fraction) {
      f.tools[0].status = PoseStatus::kInvalid;
      ++dropouts;
    }
    f.tools[1].tracker_from_tool = tracker_from_reference(t - reference_lag_s);
    f.tools[1].status = PoseStatus::kOk;
    frames.push_back(f);
    t += 1.0 / rate_hz;
  }
  /// reference_from_tool with the tip at `g` and rotation R.
  [[nodiscard]] Pose toolAt(const Eigen::Vector3d& g, const Eigen::Matrix3d& r) const {
    Pose pose = Pose::Identity();
    pose.linear() = r;
    pose.translation() = g - r * p;
    return pose;
  }
  /// Moves the tip in a straight line, lifted by `lift_mm` halfway.
  void travel(const Eigen::Vector3d& to, double seconds, double lift_mm = 20.0) {
    const Eigen::Vector3d from = tip;
    const int n = static_cast<int>(seconds * rate_hz);
    for (int i = 0; i < n; ++i) {
      const double u = (i + 1.0) / n;
      tip = from + u * (to - from) + Eigen::Vector3d(0, 0, lift_mm * std::sin(M_PI * u));
      emit(toolAt(tip, base));
    }
    tip = to;
  }
  /// The tip held at `at` while the pointer circles a cone of `cone_deg`.
  void pivot(const Eigen::Vector3d& at, double seconds, double cone_deg = 20.0,
             std::optional<double> trigger = std::nullopt) {
    tip = at;
    const int n = static_cast<int>(seconds * rate_hz);
    for (int i = 0; i < n; ++i) {
      const double phase = 2.0 * M_PI * i / n;
      const double tilt = cone_deg * M_PI / 180.0 * std::min(1.0, 4.0 * i / n);
      const Eigen::Vector3d axis(std::cos(phase), std::sin(phase), 0.0);
      emit(toolAt(at, base * Eigen::AngleAxisd(tilt, axis).toRotationMatrix()), trigger);
    }
  }
  /// The pointer lying still (no pivoting) with its tip at `at`.
  void rest(const Eigen::Vector3d& at, double seconds) {
    tip = at;
    const int n = static_cast<int>(seconds * rate_hz);
    for (int i = 0; i < n; ++i) emit(toolAt(at, base));
  }

  std::unique_ptr<io::FrameSource> source() const { return std::make_unique<VectorSource>(frames); }
};

}  // namespace pivotal::test
