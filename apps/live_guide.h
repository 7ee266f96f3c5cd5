#pragma once
// Guidance on a live `pivotal digitize` (docs/digitize.md, "Guidance while
// capturing"): the next landmark and a provisional registration, or the
// next-best patch of a sweep and its predicted TRE; lines on stderr, a
// guidance JSON at every checkpoint, and the stop rule.

#include <condition_variable>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "pivotal/digitize/digitize_run.h"
#include "pivotal/io/mesh_io.h"
#include "pivotal/register/guidance.h"

namespace pivotal::app {

struct GuideOptions {
  std::string mesh;              ///< --mesh: model surface (mm)
  std::string model_landmarks;   ///< --model-landmarks: labels to prompt, in touch order
  std::string targets;           ///< --targets: TRE targets (landmark file, model space)
  std::string init;              ///< --init: registration.json (model_from_reference) a sweep starts from
  std::string output;            ///< --guidance: guidance JSON, written at every checkpoint
  double stop_tre_mm = 0.0;      ///< --stop-tre-mm (0: never)
  int patches = 64;              ///< --patches
  double point_noise_mm = 0.25;  ///< --point-noise-mm: the sweep's σ until a registration measures it
  /// Whether these options ask for guidance in `mode` (a --mesh alone is
  /// only shown by --serve).
  [[nodiscard]] bool guides(pipeline::DigitizeMode mode) const {
    const bool asked = !targets.empty() || !output.empty() || stop_tre_mm > 0.0;
    return asked || (mode == pipeline::DigitizeMode::kSweep ? !init.empty() : !model_landmarks.empty());
  }
};

/// The guidance is computed on its own thread (a full re-registration of a
/// long sweep takes a while): the capture hands it the newest snapshot and
/// never waits; a snapshot not yet taken is replaced by a newer one.
class LiveGuide {
 public:
  /// Reads the files now (before the capture starts); throws UsageError for
  /// options the mode cannot use, io::InputError for unreadable files.
  LiveGuide(const GuideOptions& options, pipeline::DigitizeMode mode);
  ~LiveGuide();  ///< stops the thread (a computation under way finishes first)
  LiveGuide(const LiveGuide&) = delete;
  LiveGuide& operator=(const LiveGuide&) = delete;

  /// The model landmarks' labels in order (empty without --model-landmarks).
  [[nodiscard]] std::vector<std::string> modelLabels() const;
  /// Hands over the run so far and returns at once: the stop reason the
  /// guidance has reached so far ("goal met") or "".
  std::string update(const pipeline::DigitizeRun& run);
  /// The final run: waits for the thread, then computes on it here.
  void finish(const pipeline::DigitizeRun& run);
  /// The newest guidance as JSON (docs/digitize.md, "Guidance JSON").
  [[nodiscard]] nlohmann::json json() const;
  /// The mesh and its patches, when --mesh was given (nullptr otherwise).
  [[nodiscard]] const io::Mesh* mesh() const { return mesh_ ? mesh_.get() : nullptr; }
  [[nodiscard]] const pipeline::SurfacePatches* patches() const { return patches_ ? patches_.get() : nullptr; }

 private:
  /// What the guidance needs of a run.
  struct Snapshot {
    std::vector<io::LabeledPoint> landmarks;
    std::vector<Eigen::Vector3d> sweep;  ///< every kept point so far
    double tip_radius_mm = 0.0;
    Eigen::Matrix3d tip_offset_covariance_mm2 = Eigen::Matrix3d::Zero();
  };
  static Snapshot snapshotOf(const pipeline::DigitizeRun& run);
  void compute(const Snapshot& snap);  ///< on the thread (or in finish, once it is idle)
  void work();
  void say(const std::string& line);

  GuideOptions options_;
  pipeline::DigitizeMode mode_;
  std::unique_ptr<io::Mesh> mesh_;
  std::unique_ptr<pipeline::MeshIndex> index_;
  std::unique_ptr<pipeline::SurfacePatches> patches_;
  std::vector<io::LabeledPoint> model_;
  pipeline::Targets targets_;
  Eigen::Matrix4d init_ = Eigen::Matrix4d::Identity();
  // The computation's own state: touched by one computation at a time.
  std::unique_ptr<pipeline::SweepGuide> sweep_;
  std::size_t points_seen_ = 0;
  std::vector<std::string> said_;
  int last_patch_ = -2;
  double last_said_s_ = -1e9;
  // Shared with the thread, under mutex_.
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::unique_ptr<Snapshot> pending_;
  bool busy_ = false;
  bool quit_ = false;
  std::string stop_;
  nlohmann::json json_;
  std::thread thread_;
};

}  // namespace pivotal::app
