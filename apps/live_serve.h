#pragma once
// `--serve [ADDR:]PORT` on live captures: pivotal serves one page to a
// browser (docs/live-page.md): the tools, the mesh with the live tip, the
// landmarks and the sweep, the calibration's progress, and the guidance when
// there is one. The state JSON is built here (state schema in
// docs/live-page.md) and pushed by io::WebServer.

#include <chrono>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "pivotal/cal/pivot.h"
#include "pivotal/digitize/digitize_run.h"
#include "pivotal/io/mesh_io.h"
#include "pivotal/io/tool_stream.h"
#include "pivotal/io/web_server.h"

namespace pivotal::app {

/// At most this many sweep points go into one state: every k-th point of the
/// sweep (k the smallest that fits), with the total count beside them.
inline constexpr std::size_t kServedSweepPoints = 4000;

/// A mesh for the page, with optional patch ids (one per triangle, e.g. the
/// patches of a coverage plan) so that the page can highlight
/// `guidance.next_patch.id`.
struct ServedMesh {
  io::Mesh mesh;
  std::vector<int> patch_of_triangle;  ///< empty, or one id per triangle
};

/// The mesh as the page loads it (/mesh.json): `vertices` (x, y, z, ... in
/// mm), `triangles` (i, j, k, ...), the `space` the file declares and
/// `patch_of_triangle` when there are patch ids.
std::string meshJson(const ServedMesh& mesh);

/// A std::function calling `first` (may be empty), then `second`.
template <class Function, class Callback>
Function chained(Function first, Callback second) {
  if (!first) return Function(std::move(second));
  return [first = std::move(first), second = Function(std::move(second))](const auto&... a) {
    first(a...);
    second(a...);
  };
}

/// Feeds the page from a live capture. Every call returns without waiting
/// for a page; states are built at most `kStatesPerSecond` times a second
/// (the end of the capture always sends one).
class LiveServer {
 public:
  static constexpr double kStatesPerSecond = 30.0;

  /// Listens now on `address` ([ADDR:]PORT) and prints the page's address on
  /// stderr. `mesh` (may be null) is served as /mesh.json. `command`
  /// ("calibrate", "digitize") names the subcommand in its lines; `phase`
  /// ("calibration", "landmarks", "sweep") is the state's until start().
  LiveServer(const std::string& command, const std::string& phase, const std::string& address,
             const ServedMesh* mesh = nullptr);
  /// The same with the mesh read from `mesh_path` (none when empty).
  LiveServer(const std::string& command, const std::string& phase, const std::string& address,
             const std::string& mesh_path);
  ~LiveServer();
  LiveServer(const LiveServer&) = delete;
  LiveServer& operator=(const LiveServer&) = delete;

  /// Called at every state with nothing: its JSON object goes into the
  /// state as `guidance` (a null result leaves it out).
  void setGuidance(std::function<nlohmann::json()> guidance) { guidance_ = std::move(guidance); }

  // Live calibration (phase "calibration").
  void calibrationPose(const std::string& tool_pose_name, const io::TrackedPose& pose);
  void calibrationFit(const std::string& tool_pose_name, const cal::PivotResult& fit, double target_coverage_deg);

  // Live digitizing (phase "landmarks" or "sweep").
  void start(const pipeline::DigitizeRun& run);
  void pose(const pipeline::PairedPose& p);
  /// The landmarks or the sweep so far (a checkpoint, and the end).
  void update(const pipeline::DigitizeRun& run);

  /// Sends the last state (marked `"finished": true`), lets pages take it
  /// (at most 1 s), then closes.
  void finish();

  [[nodiscard]] int port() const { return server_->port(); }
  [[nodiscard]] std::string url() const { return server_->url(); }

 private:
  using Clock = std::chrono::steady_clock;
  void listen(const std::string& address, const ServedMesh* mesh);
  void pointer(const std::string& tool_pose_name, const Pose& frame_from_tool, PoseStatus status);
  void publish(bool force);

  std::string command_;
  std::unique_ptr<io::WebServer> server_;
  std::function<nlohmann::json()> guidance_;
  std::string phase_;
  Clock::time_point started_ = Clock::now();
  std::optional<Clock::time_point> last_state_;
  std::int64_t frames_ = 0;
  // The pointer.
  std::string tool_name_;
  std::string pose_name_;
  std::string frame_ = "tracker";
  bool tracked_ = false;
  bool reference_lost_ = false;
  std::string status_;
  std::optional<Clock::time_point> last_ok_;
  Eigen::Vector3d tip_offset_mm_ = Eigen::Vector3d::Zero();
  bool tip_known_ = false;
  std::optional<Eigen::Vector3d> tip_mm_;
  // What was captured.
  nlohmann::json calibration_;
  nlohmann::json landmarks_ = nlohmann::json::array();
  nlohmann::json sweep_;
  std::size_t sweep_count_ = static_cast<std::size_t>(-1);
  bool finished_ = false;
  bool has_mesh_ = false;
};

}  // namespace pivotal::app
