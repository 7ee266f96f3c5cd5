#pragma once
// Surface registration: a digitized sweep (ball-tip centres in the reference
// frame) to a mesh (model frame), by robust point-to-plane ICP on exact
// closest points (MeshIndex), coarse to fine, optionally joint with paired
// landmarks. Eigen only in this header.
//
// Residual of sweep point p_i under T = model_from_reference:
//     e_i = sd(T p_i) - tip_radius_mm
// with sd the signed distance to the mesh (mesh_index.h): the ball's centre
// lies one radius outside the surface it touches. Each Gauss-Newton step
// linearises e_i with the gradient of sd at the closest point (the face
// normal inside a face: point-to-plane), weights it robustly (Tukey's
// biweight or Huber, scale = 1.4826·median|e| with a floor), and trims the
// worst fraction, so lift-offs and points beyond the mesh do not pull it.

#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pivotal/cal/names.h"
#include "pivotal/cal/settings_check.h"
#include "pivotal/register/mesh_index.h"

namespace pivotal::pipeline {

/// The robust weight of the ICP's residuals.
enum class RobustKernel {
  kTukey,  ///< Tukey's biweight: no weight beyond c robust scales
  kHuber,  ///< Huber: weight c/|e| beyond c robust scales
};
/// The kernels' names, as `--kernel`, the config and registration.json spell them.
inline constexpr cal::EnumName<RobustKernel> kRobustKernelNames[] = {{RobustKernel::kTukey, "tukey"},
                                                                     {RobustKernel::kHuber, "huber"}};
const char* toString(RobustKernel kernel);
std::optional<RobustKernel> parseRobustKernel(std::string_view name);

struct SurfaceRegistrationSettings {
  int max_iterations = 40;                     ///< Gauss-Newton steps per level
  double min_rotation_change_deg = 1e-4;       ///< a level has converged when a step turns less than this [deg]
  double min_translation_change_mm = 1e-4;     ///< ... and moves the sweep's centroid less than this [mm]
  double tip_radius_mm = 0.0;                  ///< ball tip radius: points lie this far outside the surface [mm]
  RobustKernel kernel = RobustKernel::kTukey;  ///< robust weight
  double kernel_width = 4.685;                 ///< in robust scales (4.685 Tukey, 1.345 Huber: 95% efficiency)
  double min_scale_mm = 0.05;                  ///< floor of the robust residual scale [mm]
  /// Annealing: the kernel's scale is at least anneal_start_mm·factor^k at
  /// step k of each level (wide first, then the data's own scale); no
  /// trimming and no convergence until it has reached the data's scale.
  double anneal_start_mm = 3.0;
  double anneal_factor = 0.7;
  double trim_fraction = 0.1;   ///< the worst fraction gets no weight (never a residual within 3 robust scales)
  bool reject_boundary = true;  ///< drop points whose closest point is on an open boundary
  /// Coarse to fine: points per level, spread evenly over the sweep (0: all).
  std::vector<int> levels = {1000, 5000, 0};
  int threads = 0;                 ///< correspondence search threads (0: all cores)
  double landmark_sigma_mm = 1.0;  ///< expected landmark (fiducial) localisation error, per axis [mm]
  double landmark_weight = 1.0;    ///< multiplies the landmark term of a joint registration
  /// A direction is weak when its normalised information is below this
  /// fraction of the strongest direction's.
  double weak_ratio = 0.01;

  [[nodiscard]] cal::SettingProblems check() const;  ///< every setting out of range (empty when usable)
};

/// A digitized landmark and its model counterpart, for joint registration.
struct LandmarkPair {
  std::string label;
  Eigen::Vector3d reference_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d model_mm = Eigen::Vector3d::Zero();
  double weight = 1.0;  ///< relative weight (1: sigma = landmark_sigma_mm)
};

struct SurfaceRegistrationResult {
  Eigen::Matrix4d model_from_reference = Eigen::Matrix4d::Identity();
  bool converged = false;  ///< the finest level met the convergence criteria
  int iterations = 0;      ///< Gauss-Newton steps over all levels
  /// How far the finest level's last step moved the points along their
  /// surface normals (RMS, linearised) [mm]: small when the ICP did not
  /// converge only because the sweep slides along a weak direction.
  double last_step_mm = 0.0;
  std::size_t points_used = 0;   ///< inliers (non-zero weight) at the final transform, full sweep
  double inlier_fraction = 0.0;  ///< points_used / sweep points
  // Distance statistics over the inliers at the final transform, of the
  // residual e_i = signed distance of the ball centre - tip radius [mm].
  double rms_mm = 0.0;           ///< sqrt(mean e²)
  double mean_mm = 0.0;          ///< mean |e|
  double median_mm = 0.0;        ///< median |e|
  double p95_mm = 0.0;           ///< 95th percentile of |e|
  double max_mm = 0.0;           ///< max |e|
  double signed_mean_mm = 0.0;   ///< mean e (> 0: the sweep sits outside the surface)
  double robust_scale_mm = 0.0;  ///< 1.4826·median|e| over the candidates, the weighting scale
  /// Lag-1 autocorrelation ρ of the weighted residuals of consecutive sweep
  /// points (clamped to [0, 0.99]), and the effective number of independent
  /// points points_used·(1 − ρ)/(1 + ρ) the covariance is computed with.
  double residual_autocorrelation = 0.0;
  double effective_points = 0.0;
  /// Per sweep point (input order): e_i [mm] (NaN without a correspondence)
  /// and whether it was used.
  std::vector<double> signed_distance_mm;
  std::vector<char> inlier;
  /// Covariance of the small left perturbation (rotation vector [rad] about
  /// the model axes, then the change of model_from_reference's translation
  /// column [mm]); the same at the sweep's centroid (rotation about it, then
  /// the translation of the centroid), which is what the sweep measures.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 6> covariance_at_centroid = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Vector3d centroid_model_mm = Eigen::Vector3d::Zero();
  /// Eigenvalues of the normalised surface information matrix, ascending
  /// (rotations scaled by the sweep's RMS radius: mm² per point).
  Eigen::Matrix<double, 6, 1> information_eigenvalues = Eigen::Matrix<double, 6, 1>::Zero();
  std::vector<std::string> weak_directions;  ///< in words, model frame; empty: all six constrained
  std::vector<std::string> warnings;
  /// Why the result must not be used (empty: usable): the ICP did not
  /// converge, or its residuals lie far above what touching the surface
  /// gives (maxResidualScaleMm). `pivotal register` refuses such a result.
  std::string failure;
  std::string init;  ///< how it started: "given", "global"
  // Joint registration with landmarks (empty / 0 without).
  std::vector<double> landmark_residual_mm;  ///< |T p - m| per pair, at the final transform
  double landmark_rms_mm = 0.0;
  /// Share of the information on each rotation (about the model's x, y, z
  /// through the sweep's centroid) and each translation (along x, y, z) that
  /// comes from the landmarks, from the diagonal of the joint information
  /// matrix; the sweep has the rest.
  Eigen::Vector3d landmark_share_rotation = Eigen::Vector3d::Zero();
  Eigen::Vector3d landmark_share_translation = Eigen::Vector3d::Zero();
};

/// The largest robust residual scale (1.4826·median|e_i|) a sweep that
/// touched the surface can have: 2·(anneal_start_mm + tip_radius_mm).
/// anneal_start_mm is the widest scale the ICP is set to expect of a sweep's
/// residuals (tracker noise and mesh error, 3 mm by default) and a wrong tip
/// radius shifts every residual by up to the radius; twice their sum is far
/// above both. 6 mm with the defaults and a point tip; 20 000 points of noise
/// around a mesh give metres.
double maxResidualScaleMm(const SurfaceRegistrationSettings& settings);

/// ICP from `initial` (model_from_reference). `points_reference`: ball centres
/// in the reference frame [mm]. Throws std::invalid_argument for bad settings
/// or fewer than 6 points; an ICP that cannot proceed returns with
/// converged = false and a warning.
SurfaceRegistrationResult registerSurface(const MeshIndex& mesh, const std::vector<Eigen::Vector3d>& points_reference,
                                          const Eigen::Matrix4d& initial, const SurfaceRegistrationSettings& settings,
                                          const std::vector<LandmarkPair>& landmarks = {});

struct GlobalInitSettings {
  /// Candidates: the sweep's principal axes onto the mesh's, with their
  /// symmetric sign flips (4), or also every axis permutation (24).
  bool permutations = true;
  int candidate_iterations = 15;  ///< short ICP per candidate
  int candidate_points = 600;     ///< sweep points per candidate
  double score_fraction = 0.8;    ///< score: RMS of the best 80% of residuals
};

/// Global initialisation when no transform is known: PCA alignment of the
/// sweep with the mesh surface, every candidate refined by a short ICP, the
/// best (trimmed RMS) refined fully. `mesh` is the one `index` was built on.
SurfaceRegistrationResult registerSurfaceGlobal(const MeshIndex& index, const io::Mesh& mesh,
                                                const std::vector<Eigen::Vector3d>& points_reference,
                                                const SurfaceRegistrationSettings& settings,
                                                const GlobalInitSettings& global = {});

/// The weak directions of a 6x6 information matrix at `centroid`
/// (parameters: rotation [rad] about the centroid, translation [mm]),
/// normalised with `radius_mm` (the sweep's RMS distance from the centroid),
/// described in words. Also returns the normalised eigenvalues.
std::vector<std::string> describeWeakDirections(const Eigen::Matrix<double, 6, 6>& information,
                                                const Eigen::Vector3d& centroid, double radius_mm, double weak_ratio,
                                                Eigen::Matrix<double, 6, 1>* eigenvalues = nullptr);

}  // namespace pivotal::pipeline
