// A pivot recording against a moving reference, with a known time offset.
#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "pivotal/cal/numbers.h"
#include "pivotal/cal/simulate.h"

namespace pivotal::cal {

SettingProblems ReferencedPivotSimOptions::check() const {
  SettingProblems p;
  if (!(duration_s > 0.0)) p.push_back({"duration_s", "must be > 0 s"});
  if (!(rate_hz > 0.0)) p.push_back({"rate_hz", "must be > 0"});
  if (!(tip_offset_mm.norm() > 0.0)) p.push_back({"tip_offset_mm", "must not be zero"});
  if (!(cone_deg >= 0.0 && cone_deg < 90.0)) p.push_back({"cone_deg", "must be in [0, 90)"});
  if (!(circle_s > 0.0)) p.push_back({"circle_s", "must be > 0 s"});
  if (!(sway_deg >= 0.0 && sway_deg < 90.0)) p.push_back({"sway_deg", "must be in [0, 90)"});
  if (!(sway_mm >= 0.0)) p.push_back({"sway_mm", "must be >= 0"});
  if (!(sway_period_s >= 0.0)) p.push_back({"sway_period_s", "must be >= 0"});
  if (!std::isfinite(reference_time_offset_s)) p.push_back({"reference_time_offset_s", "must be finite"});
  if (!(position_noise_mm >= 0.0)) p.push_back({"position_noise_mm", "must be >= 0"});
  if (!(orientation_noise_deg >= 0.0)) p.push_back({"orientation_noise_deg", "must be >= 0"});
  if (!(invalid_fraction >= 0.0 && invalid_fraction < 1.0)) p.push_back({"invalid_fraction", "must be in [0, 1)"});
  return p;
}

namespace {

constexpr double kDeg = kPi / 180.0;

Eigen::Matrix3d rotationOf(const Eigen::Vector3d& v) {
  const double a = v.norm();
  return a > 0.0 ? Eigen::AngleAxisd(a, v / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

// Six smooth signals in [−1, 1]: sums of sines with random phases.
struct Sway {
  double period = 0.0;  // > 0: one sine
  double phase[6][3] = {};
  Eigen::Matrix<double, 6, 1> at(double t) const {
    static constexpr double kPeriods[3] = {2.3, 5.1, 9.7};
    Eigen::Matrix<double, 6, 1> s;
    for (int c = 0; c < 6; ++c) {
      if (period > 0.0) {
        s(c) = std::sin(2.0 * kPi * t / period + phase[c][0]);
        continue;
      }
      double v = 0.0;
      for (int k = 0; k < 3; ++k) v += std::sin(2.0 * kPi * t / (kPeriods[k] * (1.0 + 0.07 * c)) + phase[c][k]);
      s(c) = v / 3.0;
    }
    return s;
  }
};

}  // namespace

ReferencedPivotSimulation simulateReferencedPivot(const ReferencedPivotSimOptions& o) {
  requireValid(o.check(), "referenced pivot simulation settings");
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Sway sway;
  sway.period = o.sway_period_s;
  for (auto& c : sway.phase)
    for (double& ph : c) ph = 2.0 * kPi * unit(rng);
  const double circle_phase = 2.0 * kPi * unit(rng);
  const Eigen::Vector3d shaft = (-o.tip_offset_mm).normalized();
  // Upright: the shaft points along the reference's −z (the sensor above the divot).
  const Eigen::Matrix3d upright =
      Eigen::Quaterniond::FromTwoVectors(shaft, Eigen::Vector3d(0, 0, -1)).toRotationMatrix();

  const auto reference_at = [&](double t) {
    const Eigen::Matrix<double, 6, 1> s = sway.at(t);
    Pose f = Pose::Identity();
    f.linear() = rotationOf(s.head<3>() * (o.sway_deg * kDeg));
    f.translation() = o.reference_position_mm + s.tail<3>() * o.sway_mm;
    return f;
  };
  // reference_from_tool (or tracker_from_tool when the divot is on the tracker).
  const auto pointer_at = [&](double t) {
    const double azimuth = 2.0 * kPi * t / o.circle_s + circle_phase;
    const double angle = o.cone_deg * kDeg * (0.625 + 0.375 * std::sin(2.0 * kPi * t / (1.7 * o.circle_s)));
    const Eigen::Matrix3d tilt =
        Eigen::AngleAxisd(angle, Eigen::Vector3d(std::cos(azimuth), std::sin(azimuth), 0.0)).toRotationMatrix();
    const Eigen::Matrix3d spin = Eigen::AngleAxisd(0.35 * std::sin(2.0 * kPi * t / 5.3), shaft).toRotationMatrix();
    Pose m = Pose::Identity();
    m.linear() = tilt * upright * spin;
    m.translation() = o.divot_mm - m.linear() * o.tip_offset_mm;
    return m;
  };
  const auto noisy = [&](Pose pose) {
    Eigen::Vector3d w, dx;
    for (int k = 0; k < 3; ++k) w(k) = gauss(rng);
    for (int k = 0; k < 3; ++k) dx(k) = gauss(rng);
    pose.linear() = pose.linear() * rotationOf(w * (o.orientation_noise_deg * kDeg));
    pose.translation() += dx * o.position_noise_mm;
    return pose;
  };

  ReferencedPivotSimulation sim;
  const auto n = static_cast<std::size_t>(std::floor(o.duration_s * o.rate_hz)) + 1;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = o.start_time_s + static_cast<double>(i) / o.rate_hz;
    const double local = t - o.start_time_s;
    const Pose f_true = reference_at(local);
    const Pose tool_true = o.divot_on_reference
                               ? Pose(f_true * pointer_at(local))
                               : Pose(Eigen::Translation3d(o.reference_position_mm) * pointer_at(local));
    const Pose f_stamped = reference_at(local + o.reference_time_offset_s);
    TimedPose tp{t, noisy(tool_true), PoseStatus::kOk};
    TimedPose rp{t, noisy(f_stamped), PoseStatus::kOk};
    if (unit(rng) < o.invalid_fraction) tp.status = PoseStatus::kInvalid;
    if (unit(rng) < o.invalid_fraction) rp.status = PoseStatus::kInvalid;
    sim.tool.push_back(tp);
    sim.reference.push_back(rp);
  }
  return sim;
}

}  // namespace pivotal::cal
