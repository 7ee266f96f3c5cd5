#include "pivotal/cal/simulate.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>

#include "pivotal/cal/numbers.h"

namespace pivotal::cal {
namespace {

// Draws in a fixed order: the order in which function arguments are evaluated
// is unspecified, so `Vector3d(g(), g(), g())` differs between compilers.
template <typename Dist, typename Rng>
Eigen::Vector3d draw3(Dist& dist, Rng& rng) {
  Eigen::Vector3d v;
  v.x() = dist(rng);
  v.y() = dist(rng);
  v.z() = dist(rng);
  return v;
}

constexpr double kDeg = kPi / 180.0;

// Sensor orientation with the shaft (the direction from the tip up to the
// sensor, −shaft_direction in the sensor frame) pointing up the tracker's −z
// axis, so the pointer stands in the divot with the sensor above it.
Eigen::Matrix3d uprightRotation(const Eigen::Vector3d& shaft_direction) {
  return Eigen::Quaterniond::FromTwoVectors(-shaft_direction, Eigen::Vector3d(0, 0, -1)).toRotationMatrix();
}

}  // namespace

SettingProblems PivotSimOptions::check() const {
  SettingProblems p;
  if (samples < 1) p.push_back({"samples", "must be >= 1"});
  if (!(rate_hz > 0.0)) p.push_back({"rate_hz", "must be > 0"});
  if (!(tip_offset_mm.norm() > 0.0)) p.push_back({"tip_offset_mm", "must not be zero"});
  if (!(cone_deg >= 0.0 && cone_deg < 90.0)) p.push_back({"cone_deg", "must be in [0, 90)"});
  if (!(spin_deg >= 0.0 && spin_deg <= 180.0)) p.push_back({"spin_deg", "must be in [0, 180]"});
  if (!(spin_range_deg >= 0.0 && spin_range_deg <= 720.0)) p.push_back({"spin_range_deg", "must be in [0, 720]"});
  if (spin_samples < 0) p.push_back({"spin_samples", "must be >= 0"});
  if (!(spin_lean_deg >= 0.0 && spin_lean_deg < 90.0)) p.push_back({"spin_lean_deg", "must be in [0, 90)"});
  if (!(spin_wobble_deg >= 0.0 && spin_wobble_deg < 45.0)) p.push_back({"spin_wobble_deg", "must be in [0, 45)"});
  if (!shaft_direction.allFinite()) p.push_back({"shaft_direction", "must be finite"});
  if (!(position_noise_mm >= 0.0)) p.push_back({"position_noise_mm", "must be >= 0"});
  if (!(orientation_noise_deg >= 0.0)) p.push_back({"orientation_noise_deg", "must be >= 0"});
  if (!(outlier_fraction >= 0.0 && outlier_fraction < 1.0)) p.push_back({"outlier_fraction", "must be in [0, 1)"});
  if (!(outlier_min_mm >= 0.0)) p.push_back({"outlier_min_mm", "must be >= 0"});
  if (!(outlier_max_mm >= outlier_min_mm)) p.push_back({"outlier_max_mm", "must be >= outlier_min_mm"});
  if (!(invalid_fraction >= 0.0 && invalid_fraction < 1.0)) p.push_back({"invalid_fraction", "must be in [0, 1)"});
  if (!(slip_at >= 0.0 && slip_at <= 1.0)) p.push_back({"slip_at", "must be in [0, 1]"});
  return p;
}

PivotSimulation simulatePivot(const PivotSimOptions& o) {
  requireValid(o.check(), "pivot simulation settings");
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);

  PivotSimulation sim;
  sim.tip_offset_mm = o.tip_offset_mm;
  sim.pivot_point_mm = o.pivot_point_mm;
  const auto n_pivot = static_cast<std::size_t>(o.samples);
  const std::size_t n = n_pivot + static_cast<std::size_t>(o.spin_samples);
  sim.shaft_direction = o.shaft_direction.squaredNorm() > 0.0 ? o.shaft_direction.normalized()
                                                              : Eigen::Vector3d(o.tip_offset_mm.normalized());
  sim.spin_first = o.motion == PivotMotion::kSpin ? 0 : o.spin_samples > 0 ? n_pivot : n;
  sim.samples.resize(n);
  sim.is_outlier.assign(n, 0);

  // Which samples are outliers and which are invalid: exact counts, random places.
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::shuffle(order.begin(), order.end(), rng);
  const auto n_out = static_cast<std::size_t>(std::llround(o.outlier_fraction * static_cast<double>(n)));
  const auto n_inv =
      std::min(n - n_out, static_cast<std::size_t>(std::llround(o.invalid_fraction * static_cast<double>(n))));
  for (std::size_t k = 0; k < n_out; ++k) sim.is_outlier[order[k]] = 1;

  const Eigen::Matrix3d upright = uprightRotation(sim.shaft_direction);
  const Eigen::Vector3d shaft_sensor = -sim.shaft_direction;
  const double phase = 2.0 * kPi * unit(rng);
  const Eigen::Vector3d fixed_axis(std::cos(phase), std::sin(phase), 0.0);
  // A slip happens while pivoting, or anywhere in a spin-only recording.
  const std::size_t slip_span = o.motion == PivotMotion::kSpin ? n : n_pivot;
  const auto slip_index = static_cast<std::size_t>(o.slip_at * static_cast<double>(slip_span));
  for (std::size_t i = 0; i < n; ++i) {
    const double u = n_pivot > 1 ? static_cast<double>(i) / static_cast<double>(n_pivot - 1) : 0.0;
    // A smooth pivoting motion as a person makes it: circling the divot three
    // times while the tilt breathes between a quarter and all of the cone.
    Eigen::Matrix3d tilt = Eigen::Matrix3d::Identity();
    if (o.motion == PivotMotion::kCone) {
      const double azimuth = 2.0 * kPi * 3.0 * u + phase;
      const double angle = o.cone_deg * kDeg * (0.625 + 0.375 * std::sin(2.0 * kPi * 5.0 * u));
      tilt = Eigen::AngleAxisd(angle, Eigen::Vector3d(std::cos(azimuth), std::sin(azimuth), 0.0)).toRotationMatrix();
    } else if (o.motion == PivotMotion::kOneAxis) {
      const double angle = o.cone_deg * kDeg * std::sin(2.0 * kPi * 3.0 * u);
      tilt = Eigen::AngleAxisd(angle, fixed_axis).toRotationMatrix();
    }
    double spin = o.motion == PivotMotion::kCone ? o.spin_deg * kDeg * std::sin(2.0 * kPi * 2.0 * u + 1.0) : 0.0;
    if (i >= sim.spin_first) {
      // Spinning: the shaft leans a little (and may circle about its lean)
      // while the spin angle sweeps its range there and back, once.
      const std::size_t k = i - sim.spin_first;
      const std::size_t m = n - sim.spin_first;
      const double v = m > 1 ? static_cast<double>(k) / static_cast<double>(m - 1) : 0.0;
      const Eigen::Vector3d lean_axis(std::cos(phase), std::sin(phase), 0.0);
      tilt = Eigen::AngleAxisd(o.spin_lean_deg * kDeg, lean_axis).toRotationMatrix();
      if (o.spin_wobble_deg > 0.0) {
        const double az = 2.0 * kPi * 4.0 * v;
        tilt = Eigen::AngleAxisd(o.spin_wobble_deg * kDeg, Eigen::Vector3d(std::cos(az), std::sin(az), 0.0)) * tilt;
      }
      spin = 0.5 * o.spin_range_deg * kDeg * std::sin(2.0 * kPi * v);
    }
    const Eigen::Matrix3d r_true = tilt * upright * Eigen::AngleAxisd(spin, shaft_sensor).toRotationMatrix();
    Eigen::Vector3d q = o.pivot_point_mm;
    if (o.slip_mm > 0.0 && i >= slip_index && i < slip_span) q += Eigen::Vector3d(o.slip_mm, 0.0, 0.0);
    Eigen::Vector3d x = q - r_true * o.tip_offset_mm;

    // Tracker noise: orientation as a small rotation in the sensor frame, then
    // position; both isotropic per axis.
    const Eigen::Vector3d w = draw3(gauss, rng);
    const Eigen::Vector3d dx = draw3(gauss, rng);
    Eigen::Matrix3d r_meas = r_true;
    if (o.orientation_noise_deg > 0.0) {
      const Eigen::Vector3d omega = w * (o.orientation_noise_deg * kDeg);
      r_meas = r_true * Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix();
    }
    x += dx * o.position_noise_mm;
    if (sim.is_outlier[i] != 0) {
      Eigen::Vector3d dir = draw3(gauss, rng);
      dir.normalize();
      x += dir * (o.outlier_min_mm + (o.outlier_max_mm - o.outlier_min_mm) * unit(rng));
    }
    PivotSample& s = sim.samples[i];
    s.rotation = r_meas;
    s.position = x;
    s.index = static_cast<std::int64_t>(i);
    s.timestamp_s = o.start_time_s + static_cast<double>(i) / o.rate_hz;
  }
  for (std::size_t k = n_out; k < n_out + n_inv; ++k) sim.samples[order[k]].status = PoseStatus::kInvalid;
  return sim;
}

}  // namespace pivotal::cal
