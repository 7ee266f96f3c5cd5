#pragma once
// The registration stage end to end: read the digitized and model landmarks
// (and, with the surface part, a sweep and a mesh), register, and write
// registration.json, the ITK transform for 3D Slicer and the registered
// landmarks. Settings carry the CLI's names and units.

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pivotal/pipeline/landmark_registration.h"

namespace pivotal::pipeline {

struct RegisterInput {
  std::string landmarks;        ///< --landmarks: digitized (.json from digitize, .mrk.json, .fcsv, .csv)
  std::string model_landmarks;  ///< --model-landmarks: model space (.mrk.json, .fcsv, .json, .csv)
  std::string sweep;            ///< --sweep: PCD or PLY (surface registration)
  std::string mesh;             ///< --mesh: STL, PLY, OBJ, VTK
  std::string mesh_units = "mm";  ///< --mesh-units
  std::string init;             ///< --init: 4×4 model_from_reference text (surface initialisation)
  std::string tool_file;        ///< --tool-file: tip offset covariance and tip radius
  std::string tool;             ///< --tool: picks the element of a PLUS XML tool file
  std::string targets;          ///< --targets: TRE targets, a landmark file in model space
  bool scale = false;           ///< --scale: similarity transform
  double fle_mm = std::numeric_limits<double>::quiet_NaN();  ///< --fle-mm (NaN: estimated)
  double collinearity_threshold = 0.05;                        ///< --collinearity-threshold
  double confidence_level = 0.95;                              ///< --confidence (FLE interval)
};

struct RegisterRun {
  RegisterInput input;
  bool solved = false;
  std::string refusal;  ///< why not, when !solved
  /// "landmarks" (rigid) or "landmarks-similarity".
  std::string method;
  Eigen::Matrix4d model_from_reference = Eigen::Matrix4d::Identity();
  /// Of the final transform: [ω; δt] [rad, mm], R_est = exp([ω]×) R, t_est = t + δt.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  std::optional<LandmarkRegistrationResult> landmarks;
  std::vector<LabeledPoint> digitized;  ///< every digitized landmark, reference frame
  std::string reference_frame;          ///< the digitized file's frame ("Reference", "tracker", or "")
  std::string model_space = "LPS";
  double tip_radius_mm = 0.0;
  std::optional<Eigen::Matrix4d> init;  ///< --init, read and checked
  std::vector<std::string> warnings;
};

/// Throws io::InputError (unreadable input) or std::invalid_argument (bad
/// settings); a registration that cannot be given comes back !solved with
/// its refusal.
RegisterRun runRegistration(const RegisterInput& input);

/// registration.json (README, "registration.json").
std::string registrationJson(const RegisterRun& run);
/// The human summary printed to stderr.
std::string registrationSummary(const RegisterRun& run);

/// Checks an output's extension before any work: .json, .tfm/.txt, .mrk.json.
/// Throws std::invalid_argument naming the path.
void checkRegisterOutput(const std::string& path);
/// Writes one output by extension: .json registration.json; .tfm/.txt the
/// ITK transform for Slicer; .mrk.json the digitized landmarks in the model
/// space (LPS). Only registration.json is written for an unsolved run.
void writeRegisterOutput(const RegisterRun& run, const std::string& path);

/// A 4×4 model_from_reference from text (4 rows of 4 numbers, last 0 0 0 1,
/// rigid within 1e-3): throws InputError naming file and line.
Eigen::Matrix4d readTransformMatrix(const std::string& path);

}  // namespace pivotal::pipeline
