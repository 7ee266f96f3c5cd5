#pragma once
// Guidance while digitizing: where to touch next so that the registration
// becomes good enough at the targets, and when to stop.
//
// Sweeps. The registration's accuracy at a target r is its predicted TRE,
// sqrt(trace(J_r C J_rᵀ)) with C = H⁻¹ the covariance of the small motion
// [ω; t] (rotation about the mesh's centroid c, translation) and
// J_r = [−[r − c]×, I] how that motion moves r. H is the point-to-plane
// information of the sweep, f Σ J_iᵀ J_i / σ² with J_i = [((y_i − c) × n_i)ᵀ, n_iᵀ]
// for sweep point y_i (model frame) touching the surface where its normal
// is n_i, σ the residual scale and f the fraction of independent points,
// both from the last full registration (surface_registration.h). The mesh
// is split once into surface patches; each carries the mean information one
// point sampled on it adds, so "what would a visit to patch k give" is
// H + m·G_k/σ² for m points, without touching the mesh again. The next-best
// patch is the one whose visit lowers the largest predicted TRE over the
// targets most. Points are added incrementally (one closest-point query
// each); a full re-registration runs when the sweep has grown enough since
// the last, and always before the guide says stop.
//
// Landmarks. With the model's landmarks known, the next label to touch and
// where it lies on the model; from the third landmark on a provisional
// registration with FRE, leave-one-out errors and predicted TRE, so that a
// bad touch is named while the pointer is in hand.
//
// Eigen only in this header.

#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "pivotal/io/landmark_files.h"
#include "pivotal/io/mesh_io.h"
#include "pivotal/register/landmark_registration.h"
#include "pivotal/register/mesh_index.h"
#include "pivotal/register/surface_registration.h"

namespace pivotal::pipeline {

using Targets = std::vector<std::pair<std::string, Eigen::Vector3d>>;

/// TRE targets of a mesh: its surface (area-weighted) centroid and the 8
/// corners of its bounding box, in the model space.
Targets meshTargets(const io::Mesh& mesh);

struct SurfacePatch {
  Eigen::Vector3d center_mm = Eigen::Vector3d::Zero();  ///< area-weighted centroid of its triangles
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();    ///< area-weighted mean outward normal (unit)
  double area_mm2 = 0.0;
  std::size_t triangles = 0;
  /// Mean of J Jᵀ over the patch's surface (area-weighted), J = [(y − c) × n; n]
  /// about the patches' common centre c: the information one point adds, per σ².
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
};

struct SurfacePatches {
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();  ///< c: the mesh's area-weighted centroid
  std::vector<SurfacePatch> patches;
  std::vector<int> patch_of_triangle;  ///< per triangle of the mesh index
};

/// Splits the surface into about `count` patches by position and normal
/// (k-means on triangle centroids and normals, seeded by farthest points,
/// deterministic). Throws std::invalid_argument for count < 1.
SurfacePatches splitIntoPatches(const MeshIndex& mesh, int count = 64);

struct SweepGuidanceSettings {
  /// σ of a sweep point's distance from the surface [mm] until a full
  /// registration measures it (tracker noise, tip calibration, mesh error).
  double point_noise_mm = 0.25;
  /// Points a visit to a patch is planned to add (the next-best score).
  int visit_points = 200;
  /// A patch advised while this many times visit_points arrived elsewhere,
  /// none on it, is taken as out of reach (the underside of a bone on the
  /// table) and not advised again; 0: never.
  double skip_after_visits = 2.0;
  /// A full re-registration when the sweep has grown by this fraction
  /// since the last one (and by at least min_new_points).
  double reregister_growth = 0.3;
  int min_new_points = 50;
  /// Stop when the predicted TRE at every target is below this and no
  /// direction is weak [mm]; 0: never.
  double stop_tre_mm = 0.0;
  /// Points further than this many σ from the surface (after the tip
  /// radius) add no information until a registration includes them.
  double gate_sigmas = 4.0;
  SurfaceRegistrationSettings registration;  ///< the full re-registrations' (tip radius, weak ratio, ...)

  [[nodiscard]] cal::SettingProblems check() const;  ///< every setting out of range (empty when usable)
};

struct TargetPrediction {
  std::string target;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  ///< model space
  double tre_mm = std::numeric_limits<double>::infinity();
};

struct SweepGuidance {
  std::size_t points = 0;       ///< sweep points so far
  std::size_t informative = 0;  ///< of them, those in the information (touching the surface)
  int registrations = 0;        ///< full registrations so far
  bool registered = false;      ///< the last full registration is usable
  std::string registration_failure;
  Eigen::Matrix4d model_from_reference = Eigen::Matrix4d::Identity();
  double sigma_mm = 0.0;           ///< residual scale in use
  double independent_share = 1.0;  ///< f
  std::vector<TargetPrediction> predicted_tre;
  double max_tre_mm = std::numeric_limits<double>::infinity();
  std::vector<std::string> weak_directions;
  int next_patch = -1;                        ///< -1 when no patch helps (or none exist)
  std::vector<int> skipped_patches;           ///< advised but never swept: out of reach, not advised again
  std::vector<std::size_t> points_per_patch;  ///< informative points on each patch
  Eigen::Vector3d next_center_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d next_normal = Eigen::Vector3d::Zero();
  double next_max_tre_mm = std::numeric_limits<double>::infinity();  ///< the largest TRE after that visit
  bool stop = false;  ///< stop_tre_mm met at every target, no weak direction, registered
  /// One line for a person: where to go next, or why to stop.
  std::string advice;
};

/// Follows a sweep as it grows. The mesh index and patches must outlive it.
class SweepGuide {
 public:
  /// `initial`: model_from_reference the sweep starts from (a landmark
  /// registration, a registration.json). Throws std::invalid_argument for
  /// bad settings, no targets or patches from another mesh.
  SweepGuide(const MeshIndex& mesh, const SurfacePatches& patches, Targets targets, const Eigen::Matrix4d& initial,
             SweepGuidanceSettings settings);

  /// New sweep points (reference frame, ball centres), appended in order.
  void add(const std::vector<Eigen::Vector3d>& points_reference);
  void add(const Eigen::Vector3d& point_reference) { add(std::vector<Eigen::Vector3d>{point_reference}); }
  /// Re-registers when due, then predicts. Cheap between registrations
  /// (one 6x6 solve per patch and target).
  SweepGuidance guidance();
  /// Registers now with every point (the guide is then up to date).
  void reregister();

  [[nodiscard]] const std::vector<Eigen::Vector3d>& points() const { return points_; }
  /// The information about the patches' centre [ω; t] (per mm² of noise: includes 1/σ² and f).
  [[nodiscard]] const Eigen::Matrix<double, 6, 6>& information() const { return info_; }
  /// Predicted TRE at each target for the information `h`.
  [[nodiscard]] std::vector<TargetPrediction> predict(const Eigen::Matrix<double, 6, 6>& h) const;

 private:
  void accumulate(std::size_t first);
  [[nodiscard]] double maxTre(const Eigen::Matrix<double, 6, 6>& h) const;

  const MeshIndex& mesh_;
  const SurfacePatches& patches_;
  Targets targets_;
  SweepGuidanceSettings s_;
  Eigen::Isometry3d T_;
  std::vector<Eigen::Vector3d> points_;
  Eigen::Matrix<double, 6, 6> sum_ = Eigen::Matrix<double, 6, 6>::Zero();  ///< Σ J Jᵀ over informative points
  /// Of them, over the points added since the last usable registration.
  Eigen::Matrix<double, 6, 6> sum_new_ = Eigen::Matrix<double, 6, 6>::Zero();
  /// The last usable registration's own information (its covariance's
  /// inverse, about the patches' centre); zero before one.
  Eigen::Matrix<double, 6, 6> info_registered_ = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 6> info_ = Eigen::Matrix<double, 6, 6>::Zero();
  double efficiency_ = 1.0;  ///< the registration's information over the unit-weight one of the same points
  std::size_t informative_ = 0;
  std::size_t registered_points_ = 0;
  int registrations_ = 0;
  bool registered_ = false;
  std::string failure_;
  double sigma_mm_;
  double independent_ = 1.0;
  std::vector<std::size_t> on_patch_;  ///< informative points per patch
  std::vector<char> skipped_;
  int advised_ = -1;            ///< the patch the last guidance advised
  std::size_t advised_at_ = 0;  ///< points when it was first advised
  std::size_t advised_on_ = 0;  ///< its points then
};

struct LandmarkGuidance {
  std::size_t captured = 0;  ///< digitized landmarks whose label is a model label
  std::string next_label;    ///< empty when every label is captured
  Eigen::Vector3d next_model_mm = Eigen::Vector3d::Zero();
  bool registered = false;  ///< a provisional registration exists (3+ landmarks, not refused)
  std::string refusal;      ///< why not, from the third landmark on
  LandmarkRegistrationResult fit;
  double max_tre_mm = std::numeric_limits<double>::infinity();
  /// The labels to touch again: flagged by leave-one-out, worst first.
  std::vector<std::string> retouch;
  /// For a person: the next label and where, every landmark to touch again and why.
  std::vector<std::string> messages;
};

/// Guidance for landmark capture: `model` in the order to touch (labels
/// matched as registerLandmarks matches them), `digitized` so far (reference
/// frame). Never throws for too few or unusable landmarks: that is `refusal`.
LandmarkGuidance guideLandmarks(const std::vector<LabeledPoint>& digitized, const std::vector<LabeledPoint>& model,
                                const LandmarkRegistrationOptions& options = {});

}  // namespace pivotal::pipeline
