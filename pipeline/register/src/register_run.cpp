// The registration stage: inputs, landmark registration, and the seam where
// surface registration joins.

#include "pivotal/register/register_run.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "pivotal/cal/names.h"
#include "pivotal/io/error.h"
#include "pivotal/io/landmark_files.h"
#include "pivotal/io/matrix_reader.h"
#include "pivotal/io/mesh_io.h"
#include "pivotal/io/tool_file.h"
#include "pivotal/register/mesh_index.h"

namespace pivotal::pipeline {
namespace {

// TRE targets of a mesh: its surface (area-weighted) centroid and the 8
// corners of its bounding box, in the model space.
std::vector<std::pair<std::string, Eigen::Vector3d>> meshTargets(const io::Mesh& mesh) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double area = 0.0;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(t[0])];
    const Eigen::Vector3d& b = mesh.vertices[static_cast<std::size_t>(t[1])];
    const Eigen::Vector3d& d = mesh.vertices[static_cast<std::size_t>(t[2])];
    const double w = 0.5 * (b - a).cross(d - a).norm();
    c += w * (a + b + d) / 3.0;
    area += w;
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Eigen::Vector3d& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  std::vector<std::pair<std::string, Eigen::Vector3d>> out;
  out.emplace_back("mesh centroid", c / area);
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d p((k & 1) ? hi.x() : lo.x(), (k & 2) ? hi.y() : lo.y(), (k & 4) ? hi.z() : lo.z());
    out.emplace_back(
        std::string("bbox corner ") + ((k & 1) ? "x+" : "x-") + ((k & 2) ? "y+" : "y-") + ((k & 4) ? "z+" : "z-"), p);
  }
  return out;
}

// Surface registration of the sweep onto the mesh: started from the landmark
// registration when there is one (and joint with those landmarks), else from
// --init, else from a global start; replaces the transform and covariance.
void registerSweep(const RegisterInput& input, const io::Mesh& mesh, bool have_tool, RegisterRun& run) {
  if (input.scale) throw std::invalid_argument("--scale is for landmarks only: the surface registration is rigid");
  const std::vector<io::CloudPoint> cloud = io::readCloud(input.sweep, &run.sweep_meta);
  std::vector<Eigen::Vector3d> points;
  points.reserve(cloud.size());
  for (const auto& p : cloud)
    if (p.position_mm.allFinite()) points.push_back(p.position_mm);
  if (points.size() < 6)
    io::throwInputError(input.sweep, 0, std::to_string(points.size()) + " finite points (at least 6 needed)");
  if (points.size() < cloud.size())
    run.warnings.push_back(input.sweep + ": " + std::to_string(cloud.size() - points.size()) +
                           " points are not finite and were left out");
  if (!run.reference_frame.empty() && !run.sweep_meta.frame.empty() && run.reference_frame != run.sweep_meta.frame)
    run.warnings.push_back("the landmarks are in frame '" + run.reference_frame + "' but the sweep in '" +
                           run.sweep_meta.frame + "'");
  if (run.reference_frame.empty()) run.reference_frame = run.sweep_meta.frame;

  SurfaceRegistrationSettings settings = input.surface;
  if (!std::isnan(input.tip_radius_mm)) {
    run.tip_radius_mm = input.tip_radius_mm;
  } else if (!have_tool) {
    run.tip_radius_mm = run.sweep_meta.tip_radius_mm;
  } else if (run.sweep_meta.tip_radius_mm != run.tip_radius_mm) {
    run.warnings.push_back("the tool file's tip radius (" + std::to_string(run.tip_radius_mm) +
                           " mm) differs from the sweep's (" + std::to_string(run.sweep_meta.tip_radius_mm) +
                           " mm); the tool file's is used");
  }
  settings.tip_radius_mm = run.tip_radius_mm;
  cal::requireValid(settings.check(), "surface registration");

  std::vector<LandmarkPair> pairs;
  if (run.landmarks && input.joint) {
    for (const LandmarkResidual& r : run.landmarks->per_landmark)
      pairs.push_back({r.label, r.digitized_mm, r.model_mm, 1.0});
    // FLE is an RMS 3D error: per axis σ = FLE / √3.
    if (run.landmarks->fle_mm > 0.0) settings.landmark_sigma_mm = run.landmarks->fle_mm / std::sqrt(3.0);
  }
  const MeshIndex index(mesh, {input.mesh_index});
  SurfaceRegistrationResult res;
  if (!input.global_init && run.landmarks) {
    res = registerSurface(index, points, run.model_from_reference, settings, pairs);
    res.init = "landmarks";
  } else if (!input.global_init && run.init) {
    res = registerSurface(index, points, *run.init, settings, pairs);
    res.init = "given";
  } else {
    res = registerSurfaceGlobal(index, mesh, points, settings);
    if (!pairs.empty()) {  // then joint, from the global result
      res = registerSurface(index, points, res.model_from_reference, settings, pairs);
      res.init = "global";
    }
  }
  for (const auto& w : res.warnings) run.warnings.push_back("surface: " + w);
  if (res.points_used < 6) {
    run.solved = false;
    run.refusal = "surface registration failed: " + std::to_string(res.points_used) + " of " +
                  std::to_string(points.size()) + " sweep points fit the mesh";
    run.surface = res;
    return;
  }
  run.model_from_reference = res.model_from_reference;
  run.covariance = res.covariance;
  run.method = run.landmarks ? (pairs.empty() ? run.method + "+surface" : run.method + "+surface-joint") : "surface";
  run.solved = true;
  // The registered sweep, in the model space, with e_i per point.
  const Eigen::Isometry3d T(res.model_from_reference);
  std::size_t k = 0;
  for (const auto& p : cloud) {
    if (!p.position_mm.allFinite()) continue;
    io::CloudPoint q = p;
    q.position_mm = T * p.position_mm;
    q.distance_mm = static_cast<float>(res.signed_distance_mm[k++]);
    run.registered_sweep.push_back(q);
  }
  run.surface = std::move(res);
}

}  // namespace

cal::SettingProblems RegisterSettings::check() const {
  cal::SettingProblems p;
  if (!std::isnan(fle_mm) && !(fle_mm > 0.0)) p.push_back({"fle_mm", "must be positive"});
  if (!(collinearity_threshold >= 0.0)) p.push_back({"collinearity_threshold", "must be >= 0"});
  if (!(confidence_level > 0.0 && confidence_level < 1.0))
    p.push_back({"confidence_level", "must lie between 0 and 1"});
  if (!std::isnan(tip_radius_mm) && !(tip_radius_mm >= 0.0)) p.push_back({"tip_radius_mm", "must be >= 0"});
  if (mesh_index && !meshIndexBackendAvailable(*mesh_index))
    p.push_back(
        {"mesh_index", std::string("is ") + meshIndexBackendName(*mesh_index) + ", which this build does not have"});
  if (io::millimetresPer(mesh_units) == 0.0)
    p.push_back({"mesh_units", "must be one of " + cal::joinNames(io::lengthUnitNames(), ", ", ", ")});
  cal::addNested(p, "surface", surface.check());
  return p;
}

Eigen::Matrix4d readTransformMatrix(const std::string& path) {
  io::MatrixReader reader(path, "Init");
  io::Frame frame;
  if (!reader.next(frame)) io::throwInputError(path, 0, "no 4x4 matrix in the file");
  const io::ToolSample& s = frame.tools.at(0);
  if (s.status != PoseStatus::kOk)
    io::throwInputError(path, frame.line, std::string("not a rigid transform (") + toString(s.status) + ")");
  io::Frame more;
  if (reader.next(more))
    io::throwInputError(path, more.line, "more than one matrix (expected one model_from_reference)");
  return s.tracker_from_tool.matrix();
}

RegisterRun runRegistration(const RegisterInput& input) {
  RegisterRun run;
  run.input = input;
  const bool with_landmarks = !input.landmarks.empty() || !input.model_landmarks.empty();
  const bool with_surface = !input.sweep.empty();
  if (!input.landmarks.empty() != !input.model_landmarks.empty())
    throw std::invalid_argument("--landmarks and --model-landmarks go together");
  if (with_surface && input.mesh.empty()) throw std::invalid_argument("--sweep needs --mesh");
  if (!with_landmarks && !with_surface)
    throw std::invalid_argument("nothing to register: give --landmarks with --model-landmarks, or --sweep with --mesh");
  cal::requireValid(input.check(), "registration settings");

  if (!input.init.empty()) run.init = readTransformMatrix(input.init);
  std::optional<io::ToolCalibration> tool;
  if (!input.tool_file.empty()) {
    tool = io::readToolFile(input.tool_file, input.tool);
    run.tip_radius_mm = tool->tip_radius_mm;
    for (const auto& w : tool->warnings) run.warnings.push_back(input.tool_file + ": " + w);
  }
  std::optional<io::Mesh> mesh;
  if (!input.mesh.empty()) {
    io::MeshReadOptions mo;
    mo.units = input.mesh_units;
    mesh = io::readMesh(input.mesh, mo);
    // One model space: LPS, as Slicer reads a mesh without a SPACE tag.
    if (mesh->declared_space == "RAS")
      for (Eigen::Vector3d& v : mesh->vertices) v = Eigen::Vector3d(-v.x(), -v.y(), v.z());
    if (io::probablyWrongUnits(*mesh)) {
      // A sweep in mm against a mesh in metres cannot register: refuse then.
      if (with_surface)
        io::throwInputError(input.mesh, 0,
                            "the mesh is less than 1 mm across: it is probably in metres (--mesh-units m)");
      run.warnings.push_back(input.mesh + ": less than 1 mm across; is it in metres? (--mesh-units m)");
    }
  }

  if (with_landmarks) {
    const io::LandmarkFile dig = io::readLandmarkFile(input.landmarks, io::LandmarkSide::kDigitized);
    const io::LandmarkFile mod = io::readLandmarkFile(input.model_landmarks, io::LandmarkSide::kModel);
    run.digitized = dig.points;
    run.reference_frame = dig.frame;
    LandmarkRegistrationOptions opt;
    opt.allow_scale = input.scale;
    opt.fle_mm = input.fle_mm;
    opt.collinearity_threshold = input.collinearity_threshold;
    opt.collinearity_warning = std::max(opt.collinearity_warning, input.collinearity_threshold);
    opt.confidence_level = input.confidence_level;
    if (tool && tool->has_covariance) opt.tip_offset_covariance_mm2 = tool->tip_offset_covariance_mm2;
    if (!input.targets.empty()) {
      for (const LabeledPoint& p : io::readLandmarkFile(input.targets, io::LandmarkSide::kModel).points)
        opt.targets.emplace_back(p.label, p.position_mm);
      if (opt.targets.empty()) io::throwInputError(input.targets, 0, "no targets in the file");
    } else if (mesh) {
      opt.targets = meshTargets(*mesh);
    }
    io::LandmarkFile model = mod;
    if (run.tip_radius_mm > 0.0 && mesh) {
      // Digitized landmarks are ball centres, one radius outside the surface
      // the model landmarks lie on: move each model landmark out by the
      // radius along the mesh's outward normal at its closest point.
      const MeshIndex index(*mesh, {input.mesh_index});
      for (LabeledPoint& p : model.points) {
        const ClosestPoint c = index.closest(p.position_mm);
        if (c.found()) p.position_mm = c.point + run.tip_radius_mm * c.gradient;
      }
      run.tip_radius_compensated_mm = run.tip_radius_mm;
    } else if (run.tip_radius_mm > 0.0) {
      run.warnings.push_back(
          "tip radius " + std::to_string(run.tip_radius_mm) +
          " mm: digitized landmarks are ball centres; model landmarks on the surface (not in divots) "
          "sit one radius away along the normal, which adds to FRE");
    }
    try {
      run.landmarks = registerLandmarks(dig.points, model.points, opt);
    } catch (const RegistrationRefused& e) {
      run.refusal = e.what();
      run.method = input.scale ? "landmarks-similarity" : "landmarks";
      return run;
    }
    run.model_from_reference = run.landmarks->model_from_reference;
    run.covariance = run.landmarks->covariance;
    run.method = input.scale ? "landmarks-similarity" : "landmarks";
    for (const auto& w : run.landmarks->warnings) run.warnings.push_back(w);
    run.solved = true;
  }
  if (with_surface) registerSweep(input, *mesh, tool.has_value(), run);
  if (run.init && with_landmarks && !with_surface)
    run.warnings.push_back(
        "--init is the starting point of surface registration; the landmark registration needs none");
  return run;
}

}  // namespace pivotal::pipeline
