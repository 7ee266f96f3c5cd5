#include "live_publish.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli_common.h"
#include "pivotal/io/error.h"
#include "pivotal/io/itk_transform.h"
#include "pivotal/io/tool_stream.h"

namespace pivotal::app {
namespace {

double wallClockS() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string checkedName(const std::string& name) {
  try {
    io::checkIgtlDeviceName(name);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--publish: ") + e.what() + " (name the tool more briefly)");
  }
  return name;
}

}  // namespace

PublishNames publishNames(const std::string& tool_pose_name) {
  const std::string tool = io::toolPart(tool_pose_name);
  return {checkedName(tool + "TipTo" + tool), checkedName(tool_pose_name), "Landmarks", "Sweep"};
}

Eigen::Matrix4d readRegistrationMatrix(const std::string& path) {
  std::ifstream in(path);
  if (!in) io::throwInputError(path, 0, "cannot open the registration");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const std::exception&) {
    io::throwInputError(path, 0, "not JSON (expected registration.json from pivotal register)");
  }
  const auto at = j.find("model_from_reference");
  if (at == j.end() || at->is_null())
    io::throwInputError(path, 0, "/model_from_reference: no registration (missing, or refused)");
  Eigen::Matrix4d m;
  if (!at->is_array() || at->size() != 4) io::throwInputError(path, 0, "/model_from_reference: expected 4 rows");
  for (int r = 0; r < 4; ++r) {
    const auto& row = (*at)[static_cast<std::size_t>(r)];
    if (!row.is_array() || row.size() != 4)
      io::throwInputError(path, 0, "/model_from_reference: expected 4 numbers a row");
    for (int c = 0; c < 4; ++c) {
      const auto& v = row[static_cast<std::size_t>(c)];
      if (!v.is_number()) io::throwInputError(path, 0, "/model_from_reference: not a number");
      m(r, c) = v.get<double>();
    }
  }
  const Eigen::Matrix3d rot = m.topLeftCorner<3, 3>();
  if (!m.allFinite() || (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9 ||
      (rot.transpose() * rot - Eigen::Matrix3d::Identity()).norm() > 1e-3 || rot.determinant() < 0)
    io::throwInputError(path, 0, "/model_from_reference: not a rigid transform");
  return m;
}

LivePublisher::LivePublisher(const std::string& command, const std::string& address, const std::string& registration)
    : registration_path_(registration) {
  io::PublisherOptions o;
  try {
    o.listen = io::parsePublishAddress(address);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--publish: ") + e.what());
  }
  if (!registration.empty()) registration_ = readRegistrationMatrix(registration);
  const std::string prefix = "pivotal " + command + ": publish: ";
  // The publisher logs from its own threads, so each line goes to stderr in
  // one locked stdio call, not through std::cerr: while the live source
  // connects, std::cerr's buffer is swapped for a sink that swallows
  // OpenIGTLink's retry messages (igtl_link.cpp), and a line written there
  // from another thread would race with them and be lost.
  o.log = [prefix](const std::string& line) { std::fputs((prefix + line + "\n").c_str(), stderr); };
  try {
    publisher_ = std::make_unique<io::IgtlPublisher>(o);
  } catch (const std::runtime_error& e) {
    throw UsageError(std::string("--publish: ") + e.what());
  }
  std::cerr << "pivotal " << command << ": publishing OpenIGTLink on " << publisher_->address() << ":"
            << publisher_->port() << "\n";
}

LivePublisher::~LivePublisher() = default;

void LivePublisher::name(const std::string& tool_pose_name) {
  if (names_.pointer != tool_pose_name) names_ = publishNames(tool_pose_name);
}

void LivePublisher::tip(const std::string& tool_pose_name, const Eigen::Vector3d& tip_offset_mm) {
  name(tool_pose_name);
  Eigen::Isometry3d tip = Eigen::Isometry3d::Identity();
  tip.translation() = tip_offset_mm;
  publisher_->publishTransform(names_.tip, tip, wallClockS());
}

void LivePublisher::pointer(const std::string& tool_pose_name, const Pose& pose, PoseStatus status,
                            double timestamp_s) {
  name(tool_pose_name);
  if (status == PoseStatus::kOk) publisher_->publishTransform(names_.pointer, pose, timestamp_s);
}

void LivePublisher::start(const pipeline::DigitizeRun& run) {
  tip(run.tool_pose_name, run.tool.tip_offset_mm);
  if (!registration_path_.empty()) {
    // The frame the points are in (the pointer's parent: `Reference` of
    // StylusToReference) to the model, as the ITK transform of pivotal
    // register holds it: the model's numbers are LPS, 3D Slicer's scene is
    // RAS (io::slicerNodeFromModelFromReference).
    Eigen::Isometry3d node(io::slicerNodeFromModelFromReference(registration_));
    publisher_->publishTransform(checkedName(io::parentPart(run.tool_pose_name) + "ToModel"), node, wallClockS());
  }
}

void LivePublisher::update(const pipeline::DigitizeRun& run) {
  if (names_.pointer.empty()) return;
  const double now = wallClockS();
  if (run.mode == pipeline::DigitizeMode::kLandmarks) {
    std::vector<io::PublishedPoint> points;
    for (const pipeline::Landmark& l : run.landmarks.landmarks)
      points.push_back({l.label, l.position_mm, l.uncertainty_mm});
    const bool same =
        sent_any_landmarks_ && points.size() == sent_landmarks_.size() &&
        std::equal(points.begin(), points.end(), sent_landmarks_.begin(),
                   [](const auto& a, const auto& b) { return a.label == b.label && a.position_mm == b.position_mm; });
    if (same || (points.empty() && !sent_any_landmarks_)) return;
    publisher_->publishPoints(names_.landmarks, points, now);
    sent_landmarks_ = std::move(points);
    sent_any_landmarks_ = true;
  } else {
    const std::vector<io::CloudPoint>& cloud = run.sweep.points;
    if (cloud.empty() || cloud.size() == sent_points_) return;
    std::vector<Eigen::Vector3f> points;
    points.reserve(cloud.size());
    for (const io::CloudPoint& c : cloud) points.push_back(c.position_mm.cast<float>());
    publisher_->publishPolyData(names_.sweep, points, now);
    sent_points_ = cloud.size();
  }
}

void LivePublisher::finish() { publisher_->close(1000); }

}  // namespace pivotal::app
