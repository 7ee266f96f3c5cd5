#pragma once
// The registration stage end to end: read the digitized and model landmarks
// (and, with the surface part, a sweep and a mesh), register, and write
// registration.json, the ITK transform for 3D Slicer and the registered
// landmarks. Settings carry the CLI's names and units.

#include <Eigen/Core>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "pivotal/io/cloud_io.h"
#include "pivotal/io/units.h"
#include "pivotal/register/landmark_matching.h"
#include "pivotal/register/landmark_registration.h"
#include "pivotal/register/surface_registration.h"

namespace pivotal::pipeline {

/// The files a registration reads (the runner of `pivotal run` names most of
/// them itself: the session's points, the mesh, the tool file).
struct RegisterFiles {
  std::string landmarks;        ///< --landmarks: digitized (.json from digitize, .mrk.json, .fcsv, .csv)
  std::string model_landmarks;  ///< --model-landmarks: model space (.mrk.json, .fcsv, .json, .csv)
  std::string sweep;            ///< --sweep: PCD or PLY (surface registration)
  std::string mesh;             ///< --mesh: STL, PLY, OBJ, VTK
  std::string init;             ///< --init: 4×4 model_from_reference text (surface initialisation)
  std::string tool_file;        ///< --tool-file: tip offset covariance and tip radius
  std::string tool;             ///< --tool: picks the element of a PLUS XML tool file
  std::string targets;          ///< --targets: TRE targets, a landmark file in model space
};

/// The numerical settings of a registration; check() holds every range check
/// of them, for the CLI and the config alike.
struct RegisterSettings {
  bool scale = false;                                        ///< --scale: similarity transform
  double fle_mm = std::numeric_limits<double>::quiet_NaN();  ///< --fle-mm (NaN: estimated)
  double collinearity_threshold = 0.05;                      ///< --collinearity-threshold
  double confidence_level = 0.95;                            ///< --confidence (FLE interval)
  /// --tip-radius-mm: overrides the tool file and the cloud (NaN: not given).
  double tip_radius_mm = std::numeric_limits<double>::quiet_NaN();
  bool global_init = false;  ///< --global: a global start even when landmarks or --init are given
  bool joint = true;         ///< with landmarks and a sweep: register both together (false: landmarks only init)
  /// --mesh-index: the closest-point backend (nullopt: Embree when built in, else VTK).
  std::optional<MeshIndexBackend> mesh_index;
  io::LengthUnit mesh_units = io::LengthUnit::kMillimetre;  ///< --mesh-units
  /// --match: landmarks paired by label, or by geometry alone (auto).
  LandmarkMatchMode match = LandmarkMatchMode::kLabels;
  /// --exclude-outliers: drop the landmarks leave-one-out flags, one at a
  /// time, and register again; both results are reported.
  bool exclude_outliers = false;
  /// --duplicate-distance-mm: digitized landmarks closer than this are named
  /// as probably the same divot touched twice (NaN: half the model
  /// landmarks' smallest spacing, else 3 mm).
  double duplicate_distance_mm = std::numeric_limits<double>::quiet_NaN();
  /// Surface registration settings (--max-iterations, --kernel, --trim, ...);
  /// its tip_radius_mm is replaced by the tool file's, else the cloud's, and
  /// its landmark_sigma_mm by the landmarks' FLE.
  SurfaceRegistrationSettings surface;

  /// Every setting out of range (the surface's under "surface/"; empty when usable).
  [[nodiscard]] cal::SettingProblems check() const;
};

/// What runRegistration reads: the files and the settings.
struct RegisterInput : RegisterFiles, RegisterSettings {};

struct RegisterRun {
  RegisterInput input;
  bool solved = false;
  std::string refusal;  ///< why not, when !solved
  /// "landmarks" (rigid) or "landmarks-similarity".
  std::string method;
  /// A 4×4 matrix, not a Pose (Isometry3d): with --scale the landmark fit is
  /// a similarity (s R, t), which an isometry cannot hold.
  Eigen::Matrix4d model_from_reference = Eigen::Matrix4d::Identity();
  /// Of the final transform: [ω; δt] [rad, mm], R_est = exp([ω]×) R, t_est = t + δt.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  std::optional<LandmarkRegistrationResult> landmarks;
  /// With --exclude-outliers and an exclusion: the registration with every
  /// landmark, reported beside `landmarks` (the one without the excluded).
  std::optional<LandmarkRegistrationResult> landmarks_all;
  std::vector<LandmarkExclusion> excluded;  ///< in the order they were dropped
  /// How the landmarks were paired: "labels" or "geometry".
  std::string assignment = "labels";
  /// The geometric match: with --match auto, and the cross-check of labels
  /// (whether they agree with the geometry) when it could be made.
  std::optional<LandmarkMatch> match;
  /// Whether the labels agree with the geometry (nullopt: not checked).
  std::optional<bool> labels_agree;
  /// Digitized landmarks closer than the duplicate distance (indices into `digitized`).
  struct Duplicate {
    std::string first, second;  ///< their labels
    double distance_mm = 0.0;
  };
  std::vector<Duplicate> duplicates;
  double duplicate_distance_mm = 0.0;     ///< the threshold used
  std::vector<LabeledPoint> digitized;    ///< every digitized landmark, reference frame, with its own label
  std::vector<std::string> model_labels;  ///< the model landmarks' labels, in the file's order
  /// Per digitized landmark, the label it was registered under: its own with
  /// --match labels, its model partner's (or "(unpaired) ...") with auto.
  std::vector<std::string> paired_as;
  std::string reference_frame;  ///< the digitized file's frame ("Reference", "tracker", or "")
  std::string model_space = "LPS";
  double tip_radius_mm = 0.0;
  /// With a mesh and a ball tip: the radius the model landmarks were moved
  /// out by along the mesh's outward normal (0: not compensated).
  double tip_radius_compensated_mm = 0.0;
  std::optional<Eigen::Matrix4d> init;  ///< --init, read and checked
  /// The surface registration, when a sweep was given.
  std::optional<SurfaceRegistrationResult> surface;
  /// The sweep in the model space with its signed distance (distance_mm).
  std::vector<io::CloudPoint> registered_sweep;
  io::CloudMetadata sweep_meta;
  std::vector<std::string> warnings;
};

/// Throws io::InputError (unreadable input) or std::invalid_argument (bad
/// settings: every problem of RegisterSettings::check, or files that do not
/// go together); a registration that cannot be given comes back !solved with
/// its refusal.
RegisterRun runRegistration(const RegisterInput& input);

/// registration.json (docs/outputs.md, "registration.json").
std::string registrationJson(const RegisterRun& run);
/// The human summary printed to stderr.
std::string registrationSummary(const RegisterRun& run);

/// Checks an output's extension before any work: .json, .tfm/.txt, .mrk.json,
/// and with a sweep .pcd/.ply.
/// Throws std::invalid_argument naming the path.
void checkRegisterOutput(const std::string& path);
/// Writes one output by extension: .json registration.json; .tfm/.txt the
/// ITK transform for Slicer; .mrk.json the digitized landmarks in the model
/// space (LPS); .pcd/.ply the registered sweep in the model space, with its
/// signed distance per point. Only registration.json is written for an
/// unsolved run.
void writeRegisterOutput(const RegisterRun& run, const std::string& path);

/// A 4×4 model_from_reference from text (4 rows of 4 numbers, last 0 0 0 1,
/// rigid within 1e-3): throws InputError naming file and line.
Eigen::Matrix4d readTransformMatrix(const std::string& path);

}  // namespace pivotal::pipeline
