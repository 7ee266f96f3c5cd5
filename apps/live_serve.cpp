#include "live_serve.h"

#include <cmath>
#include <cstdio>
#include <iostream>

#include "cli_common.h"
#include "pivotal/io/mesh_io.h"
#include "web_assets.h"

namespace pivotal::app {
namespace {

using nlohmann::json;

/// 0.001 mm is far below any tracker's noise and keeps states short.
double rounded(double v, double unit = 1e-3) { return std::round(v / unit) * unit; }

json vec(const Eigen::Vector3d& v, double unit = 1e-3) {
  return json::array({rounded(v.x(), unit), rounded(v.y(), unit), rounded(v.z(), unit)});
}

}  // namespace

std::string meshJson(const ServedMesh& served) {
  const io::Mesh& mesh = served.mesh;
  json vertices = json::array();
  for (const Eigen::Vector3d& v : mesh.vertices)
    for (int k = 0; k < 3; ++k) vertices.push_back(rounded(v[k]));
  json triangles = json::array();
  for (const Eigen::Vector3i& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) triangles.push_back(t[k]);
  json out{{"vertices", std::move(vertices)}, {"triangles", std::move(triangles)}, {"space", mesh.declared_space}};
  if (!served.patch_of_triangle.empty()) {
    if (served.patch_of_triangle.size() != mesh.triangles.size())
      throw std::invalid_argument("patch ids: " + std::to_string(served.patch_of_triangle.size()) + " for " +
                                  std::to_string(mesh.triangles.size()) + " triangles");
    out["patch_of_triangle"] = served.patch_of_triangle;
  }
  return out.dump();
}

LiveServer::LiveServer(const std::string& command, const std::string& phase, const std::string& address,
                       const std::string& mesh_path)
    : command_(command), phase_(phase) {
  if (mesh_path.empty()) {
    listen(address, nullptr);
  } else {
    const ServedMesh mesh{io::readMesh(mesh_path), {}};
    listen(address, &mesh);
  }
}

LiveServer::LiveServer(const std::string& command, const std::string& phase, const std::string& address,
                       const ServedMesh* mesh)
    : command_(command), phase_(phase) {
  listen(address, mesh);
}

void LiveServer::listen(const std::string& address, const ServedMesh* mesh) {
  const std::string& command = command_;
  io::WebServerOptions o;
  try {
    o.listen = io::parsePublishAddress(address);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--serve: ") + e.what());
  }
  o.assets = webAssets();
  has_mesh_ = mesh != nullptr;
  if (has_mesh_) o.assets.push_back({"/mesh.json", "application/json", meshJson(*mesh)});
  o.max_rate_hz = kStatesPerSecond;
  const std::string prefix = "pivotal " + command + ": serve: ";
  // One locked stdio call per line from the server's thread (see live_publish.cpp).
  o.log = [prefix](const std::string& line) { std::fputs((prefix + line + "\n").c_str(), stderr); };
  try {
    server_ = std::make_unique<io::WebServer>(std::move(o));
  } catch (const std::runtime_error& e) {
    throw UsageError(std::string("--serve: ") + e.what());
  }
  std::cerr << "pivotal " << command << ": page at " << server_->url() << "\n";
  if (!server_->token().empty())
    std::cerr << "pivotal " << command << ": serving beyond this machine: the address above carries the page's token\n";
  publish(true);
}

LiveServer::~LiveServer() = default;

void LiveServer::pointer(const std::string& tool_pose_name, const Pose& frame_from_tool, PoseStatus status) {
  ++frames_;
  tool_name_ = io::toolPart(tool_pose_name);
  tracked_ = status == PoseStatus::kOk;
  reference_lost_ = status == PoseStatus::kStale;
  status_ = toString(status);
  if (tracked_) last_ok_ = Clock::now();
  if (tracked_ && tip_known_) tip_mm_ = frame_from_tool * tip_offset_mm_;
  publish(false);
}

void LiveServer::calibrationPose(const std::string& tool_pose_name, const io::TrackedPose& pose) {
  phase_ = "calibration";
  pointer(tool_pose_name, pose.pose, pose.status);
}

void LiveServer::calibrationFit(const std::string& tool_pose_name, const cal::PivotResult& fit,
                                double target_coverage_deg) {
  tool_name_ = io::toolPart(tool_pose_name);
  tip_offset_mm_ = fit.tip_offset_mm;
  tip_known_ = fit.solved;
  calibration_ = json{{"samples", fit.samples_total},
                      {"samples_used", fit.samples_used},
                      {"solved", fit.solved},
                      {"rms_mm", rounded(fit.rms_error_mm)},
                      {"tip_offset_mm", vec(fit.tip_offset_mm)},
                      {"pivot_point_mm", vec(fit.pivot_point_mm)},
                      {"coverage_deg", vec(fit.coverage_deg, 0.1)},
                      {"target_coverage_deg", target_coverage_deg}};
  publish(false);
}

void LiveServer::start(const pipeline::DigitizeRun& run) {
  phase_ = run.mode == pipeline::DigitizeMode::kLandmarks ? "landmarks" : "sweep";
  frame_ = run.frame;
  tool_name_ = io::toolPart(run.tool_pose_name);
  pose_name_ = run.tool_pose_name;
  tip_offset_mm_ = run.tool.tip_offset_mm;
  tip_known_ = true;
  calibration_ = json{{"tip_offset_mm", vec(run.tool.tip_offset_mm)}};
  publish(true);
}

void LiveServer::pose(const pipeline::PairedPose& p) { pointer(pose_name_, p.frame_from_tool, p.status); }

void LiveServer::update(const pipeline::DigitizeRun& run) {
  if (run.mode == pipeline::DigitizeMode::kLandmarks) {
    json landmarks = json::array();
    for (const pipeline::Landmark& l : run.landmarks.landmarks)
      landmarks.push_back(
          {{"label", l.label}, {"position_mm", vec(l.position_mm)}, {"uncertainty_mm", rounded(l.uncertainty_mm)}});
    landmarks_ = std::move(landmarks);
  } else {
    const std::vector<io::CloudPoint>& cloud = run.sweep.points;
    if (cloud.size() != sweep_count_) {
      // A capped, evenly decimated set (every k-th point), so that a state
      // stays under about 100 kB however long the sweep runs.
      const std::size_t stride = std::max<std::size_t>(1, (cloud.size() + kServedSweepPoints - 1) / kServedSweepPoints);
      json points = json::array();
      for (std::size_t i = 0; i < cloud.size(); i += stride) points.push_back(vec(cloud[i].position_mm, 0.01));
      sweep_ = json{{"count", cloud.size()}, {"stride", stride}, {"points", std::move(points)}};
      sweep_count_ = cloud.size();
    }
  }
  publish(true);
}

void LiveServer::publish(bool force) {
  const Clock::time_point now = Clock::now();
  if (!force && last_state_ && now - *last_state_ < std::chrono::duration<double>(1.0 / kStatesPerSecond)) return;
  last_state_ = now;
  json state{{"phase", phase_},
             {"command", command_},
             {"time_s", rounded(std::chrono::duration<double>(now - started_).count())},
             {"frames", frames_},
             {"frame", frame_},
             {"finished", finished_}};
  if (has_mesh_) state["mesh"] = "/mesh.json";
  json tools = json::object();
  if (!tool_name_.empty()) {
    json t{{"tracked", tracked_}, {"status", status_}};
    t["age_s"] = last_ok_ ? json(rounded(std::chrono::duration<double>(now - *last_ok_).count())) : json(nullptr);
    tools[tool_name_] = std::move(t);
    if (frame_ != "tracker")
      tools[frame_] = json{{"tracked", !reference_lost_}, {"status", reference_lost_ ? "stale" : "ok"}};
  }
  state["tools"] = std::move(tools);
  state["tip_mm"] = tip_mm_ ? vec(*tip_mm_) : json(nullptr);
  if (!calibration_.is_null()) state["calibration"] = calibration_;
  if (phase_ == "landmarks") state["landmarks"] = landmarks_;
  if (phase_ == "sweep")
    state["sweep"] = sweep_.is_null() ? json{{"count", 0}, {"stride", 1}, {"points", json::array()}} : sweep_;
  if (guidance_) {
    json g = guidance_();
    if (!g.is_null()) state["guidance"] = std::move(g);
  }
  server_->publishState(state.dump());
}

void LiveServer::finish() {
  finished_ = true;
  publish(true);
  server_->finish(1000);
}

}  // namespace pivotal::app
