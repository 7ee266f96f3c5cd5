// Session simulators. Truth is built noise-free in the reference frame (the
// phantom is rigidly fixed to the reference sensor): the tip (ball) centre c
// and the pointer's orientation Q relative to the reference. With the
// reference at tracker_from_reference(t) = (S, s), the stylus pose follows
// from Eq. 1: R = S Q, x = S c + s − R p. Noise and dropouts come last.
#include "pivotal/simulate/simulate_session.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "pivotal/cal/numbers.h"
#include "simulate_mesh.h"

namespace pivotal::pipeline {

namespace {

constexpr double kDeg = kPi / 180.0;

struct Builder {
  const SessionSimOptions& o;
  SessionSimulation sim;
  double t = 0.0;  // seconds since the start

  Pose reference(double time) const {
    Pose pose = Pose::Identity();
    const Eigen::Vector3d drift = Eigen::Vector3d(0.8, -0.5, 0.33).normalized() * o.reference_drift_mm_per_s * time;
    pose.linear() =
        (Eigen::AngleAxisd(o.reference_turn_deg_per_s * kDeg * time, Eigen::Vector3d(0.2, 0.3, 1.0).normalized()) *
         Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    pose.translation() = o.reference_position_mm + drift + Eigen::Vector3d(2.0 * std::sin(0.3 * time), 0.0, 0.0);
    return pose;
  }

  // One frame with the tip centre c and orientation q given in the reference frame.
  void add(SessionPhase phase, const Eigen::Vector3d& c, const Eigen::Matrix3d& q, const Eigen::Vector3d& contact,
           int landmark = -1) {
    SessionFrame f;
    f.timestamp_s = o.start_time_s + t;
    f.tracker_from_reference = reference(t);
    f.tracker_from_stylus.linear() = f.tracker_from_reference.linear() * q;
    f.tracker_from_stylus.translation() =
        f.tracker_from_reference * c - f.tracker_from_stylus.linear() * o.tip_offset_mm;
    f.phase = phase;
    f.landmark = landmark;
    f.tip_center_reference_mm = c;
    f.contact_reference_mm = contact;
    sim.frames.push_back(f);
    t += 1.0 / o.rate_hz;
  }

  int framesFor(double seconds) const { return std::max(1, static_cast<int>(std::lround(seconds * o.rate_hz))); }

  // Shaft along the outward normal: the sensor (at −p from the tip) above the surface.
  Eigen::Matrix3d upright(const Eigen::Vector3d& normal) const {
    return Eigen::Quaterniond::FromTwoVectors(-o.tip_offset_mm.normalized(), normal).toRotationMatrix();
  }

  // The pointer lying on the table beside the phantom: still, not touching.
  void rest() {
    const Eigen::Vector3d at_tracker = o.reference_position_mm + Eigen::Vector3d(180.0, 60.0, 40.0);
    const Eigen::Matrix3d lying = Eigen::AngleAxisd(1.4, Eigen::Vector3d::UnitY()).toRotationMatrix();
    for (int i = 0, n = framesFor(o.rest_s); i < n; ++i) {
      // Fixed in the tracker frame, so expressed in the (moving) reference frame.
      const Pose ref = reference(t).inverse();
      add(SessionPhase::kRest, ref * at_tracker, ref.linear() * lying, ref * at_tracker);
    }
  }

  // Smooth move of the tip from a to b, lifted along `up`, orientation slerped.
  void travel(SessionPhase phase, const Eigen::Vector3d& a, const Eigen::Matrix3d& qa, const Eigen::Vector3d& b,
              const Eigen::Matrix3d& qb, const Eigen::Vector3d& up, double seconds, double lift) {
    const Eigen::Quaterniond qa_(qa), qb_(qb);
    for (int i = 1, n = framesFor(seconds); i <= n; ++i) {
      const double s = static_cast<double>(i) / (n + 1);
      const double w = s * s * (3.0 - 2.0 * s);
      const Eigen::Vector3d c = (1.0 - w) * a + w * b + lift * std::sin(kPi * s) * up;
      add(phase, c, qa_.slerp(w, qb_).toRotationMatrix(), c);
    }
  }
};

void addNoise(SessionSimulation& sim, const SessionSimOptions& o) {
  std::mt19937_64 rng(o.seed ^ 0x9e3779b97f4a7c15ULL);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto jitter = [&](Pose& pose) {
    const Eigen::Vector3d w(n(rng), n(rng), n(rng));
    const Eigen::Vector3d dp(n(rng), n(rng), n(rng));
    const Eigen::Vector3d omega = w * o.orientation_noise_deg * kDeg;
    if (omega.norm() > 0.0)
      pose.linear() = pose.linear() * Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix();
    pose.translation() += dp * o.position_noise_mm;
  };
  for (SessionFrame& f : sim.frames) {
    jitter(f.tracker_from_stylus);
    jitter(f.tracker_from_reference);
    if (u(rng) < o.dropout_fraction) (u(rng) < 0.5 ? f.stylus_status : f.reference_status) = PoseStatus::kInvalid;
  }
}

}  // namespace

Pose defaultModelFromReference() {
  Pose pose = Pose::Identity();
  pose.linear() = (Eigen::AngleAxisd(25.0 * kDeg, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(-15.0 * kDeg, Eigen::Vector3d::UnitY()) *
                   Eigen::AngleAxisd(10.0 * kDeg, Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  pose.translation() = Eigen::Vector3d(12.0, -35.0, 80.0);
  return pose;
}

cal::SettingProblems SessionSimOptions::check() const {
  cal::SettingProblems p;
  if (!(rate_hz > 0.0 && rate_hz <= 2000.0)) p.push_back({"rate_hz", "must be in (0, 2000]"});
  if (!(tip_radius_mm >= 0.0 && tip_radius_mm < 20.0)) p.push_back({"tip_radius_mm", "must be in [0, 20)"});
  if (!(tip_offset_mm.norm() > 1.0)) p.push_back({"tip_offset_mm", "must be longer than 1 mm"});
  if (!(position_noise_mm >= 0.0)) p.push_back({"position_noise_mm", "must be >= 0"});
  if (!(orientation_noise_deg >= 0.0)) p.push_back({"orientation_noise_deg", "must be >= 0"});
  if (!(dropout_fraction >= 0.0 && dropout_fraction < 1.0)) p.push_back({"dropout_fraction", "must be in [0, 1)"});
  if (!(rest_s >= 0.0)) p.push_back({"rest_s", "must be >= 0"});
  if (!(dwell_s > 0.0)) p.push_back({"dwell_s", "must be > 0"});
  if (!(travel_s > 0.0)) p.push_back({"travel_s", "must be > 0"});
  if (!(lift_s > 0.0)) p.push_back({"lift_s", "must be > 0"});
  if (!(pivot_deg >= 0.0 && pivot_deg <= 60.0)) p.push_back({"pivot_deg", "must be in [0, 60]"});
  if (!(travel_lift_mm >= 0.0 && travel_lift_mm <= 200.0)) p.push_back({"travel_lift_mm", "must be in [0, 200]"});
  if (!(slide_mm >= 0.0 && slide_mm <= 20.0)) p.push_back({"slide_mm", "must be in [0, 20]"});
  if (strokes < 1) p.push_back({"strokes", "must be at least 1"});
  if (!(stroke_length_mm > 0.0)) p.push_back({"stroke_length_mm", "must be > 0"});
  if (!(stroke_speed_mm_per_s > 0.0)) p.push_back({"stroke_speed_mm_per_s", "must be > 0"});
  return p;
}

const char* toString(SessionPhase phase) {
  switch (phase) {
    case SessionPhase::kRest:
      return "rest";
    case SessionPhase::kTravel:
      return "travel";
    case SessionPhase::kDwell:
      return "dwell";
    case SessionPhase::kContact:
      return "contact";
    case SessionPhase::kLift:
      return "lift";
  }
  return "?";
}

SessionSimulation simulateLandmarkSession(const io::Mesh& mesh, std::vector<Eigen::Vector3d> landmarks_model,
                                          std::vector<std::string> labels, const SessionSimOptions& o, int count) {
  cal::requireValid(o.check(), "simulate landmarks");
  if (landmarks_model.empty()) landmarks_model = pickSpreadVertices(mesh, count);
  if (landmarks_model.empty()) throw std::invalid_argument("simulate landmarks: no landmarks");
  if (!labels.empty() && labels.size() != landmarks_model.size())
    throw std::invalid_argument("simulate landmarks: " + std::to_string(labels.size()) + " labels for " +
                                std::to_string(landmarks_model.size()) + " landmarks");
  const detail::MeshGeometry geometry(mesh);
  Builder b{o, {}, 0.0};
  const Pose reference_from_model = o.model_from_reference.inverse();
  // Only drawn from when the tip slides, so sessions without a slide are as before.
  std::mt19937_64 slide_rng(o.seed + 0x51d3ULL);
  std::uniform_real_distribution<double> slide_angle(0.0, 2.0 * kPi);
  b.rest();
  for (std::size_t k = 0; k < landmarks_model.size(); ++k) {
    SimulatedLandmark lm;
    lm.label = labels.empty() ? "L" + std::to_string(k + 1) : labels[k];
    lm.model_mm = landmarks_model[k];
    lm.normal_model = geometry.normalNear(lm.model_mm);
    lm.reference_mm = reference_from_model * lm.model_mm;
    const Eigen::Vector3d n = reference_from_model.linear() * lm.normal_model;
    lm.tip_center_reference_mm = lm.reference_mm + o.tip_radius_mm * n;
    const Eigen::Matrix3d q0 = b.upright(n);
    // Copies: travel() appends frames, which may move the vector's storage.
    const SessionFrame last = b.sim.frames.back();
    const Eigen::Matrix3d q_last = last.tracker_from_reference.linear().transpose() * last.tracker_from_stylus.linear();
    b.travel(SessionPhase::kTravel, last.tip_center_reference_mm, q_last, lm.tip_center_reference_mm, q0, n, o.travel_s,
             o.travel_lift_mm);
    // Dwell: pivot about the tip as a person does, tilting up to ±pivot_deg
    // with the tilt axis turning about the normal.
    const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
    Eigen::Vector3d slide = Eigen::Vector3d::Zero();
    if (o.slide_mm > 0.0) {
      const double a = slide_angle(slide_rng);
      slide = o.slide_mm * (std::cos(a) * u + std::sin(a) * v);
    }
    lm.frame_first = b.sim.frames.size();
    const int frames = b.framesFor(o.dwell_s);
    for (int i = 0; i < frames; ++i) {
      const double s = static_cast<double>(i) / frames;
      const double tilt = o.pivot_deg * kDeg * std::sin(kPi * 2.0 * s);
      const double turn = 2.0 * kPi * 0.75 * s + 0.5 * static_cast<double>(k);
      const Eigen::Vector3d axis = std::cos(turn) * u + std::sin(turn) * v;
      // The slide: none in the first third, all of it from the last third on.
      const double x = std::clamp(3.0 * s - 1.0, 0.0, 1.0);
      const Eigen::Vector3d moved = x * x * (3.0 - 2.0 * x) * slide;
      b.add(SessionPhase::kDwell, lm.tip_center_reference_mm + moved,
            Eigen::AngleAxisd(tilt, axis).toRotationMatrix() * q0, lm.reference_mm + moved, static_cast<int>(k));
    }
    lm.frame_last = b.sim.frames.size() - 1;
    b.sim.landmarks.push_back(lm);
  }
  addNoise(b.sim, o);
  return b.sim;
}

SessionSimulation simulateSweepSession(const io::Mesh& mesh, const SessionSimOptions& o) {
  cal::requireValid(o.check(), "simulate sweep");
  const detail::MeshGeometry geometry(mesh);
  std::mt19937_64 rng(o.seed);
  Builder b{o, {}, 0.0};
  const Pose reference_from_model = o.model_from_reference.inverse();
  const Eigen::Matrix3d rm = reference_from_model.linear();
  b.rest();
  const double h = o.lift_mm + 5.0;  // rays start this far above the surface
  for (int k = 0; k < o.strokes; ++k) {
    const detail::SurfacePoint start = geometry.sample(rng);
    std::uniform_real_distribution<double> angle(0.0, 2.0 * kPi);
    const Eigen::Vector3d u = start.normal.unitOrthogonal(), v = start.normal.cross(u);
    const double a = angle(rng);
    const Eigen::Vector3d dir = std::cos(a) * u + std::sin(a) * v;
    const Eigen::Vector3d far = start.point + o.stroke_length_mm * dir;
    const Eigen::Vector3d margin = Eigen::Vector3d::Constant(h + 1.0);
    const auto candidates =
        geometry.trianglesIn(start.point.cwiseMin(far) - margin, start.point.cwiseMax(far) + margin);
    // Held at 15° from the stroke's normal, fixed through the stroke.
    const Eigen::Vector3d n_ref = rm * start.normal;
    const Eigen::Matrix3d q = Eigen::AngleAxisd(15.0 * kDeg, rm * v).toRotationMatrix() * b.upright(n_ref);
    const int frames = std::max(2, static_cast<int>(o.stroke_length_mm / o.stroke_speed_mm_per_s * o.rate_hz));
    bool first = true;
    for (int i = 0; i < frames; ++i) {
      const Eigen::Vector3d above = start.point + (o.stroke_length_mm * i / (frames - 1)) * dir + h * start.normal;
      const auto hit = geometry.cast(above, -start.normal, 2.0 * h, candidates);
      if (!hit) break;  // stroke ran off the surface: it ends here
      const Eigen::Vector3d contact = reference_from_model * hit->point;
      const Eigen::Vector3d centre = contact + o.tip_radius_mm * (rm * hit->normal);
      if (first) {
        const SessionFrame last = b.sim.frames.back();  // a copy: travel() appends frames
        const Eigen::Matrix3d q_last =
            last.tracker_from_reference.linear().transpose() * last.tracker_from_stylus.linear();
        b.travel(SessionPhase::kLift, last.tip_center_reference_mm, q_last, centre, q, n_ref, o.lift_s, o.lift_mm);
        first = false;
      }
      b.add(SessionPhase::kContact, centre, q, contact);
    }
  }
  addNoise(b.sim, o);
  return b.sim;
}

}  // namespace pivotal::pipeline
