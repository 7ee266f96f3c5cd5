// The registration stage: inputs, landmark registration, and the seam where
// surface registration joins.

#include "pivotal/register/register_run.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "pivotal/cal/names.h"
#include "pivotal/cal/numbers.h"
#include "pivotal/io/error.h"
#include "pivotal/io/landmark_files.h"
#include "pivotal/io/matrix_reader.h"
#include "pivotal/io/mesh_io.h"
#include "pivotal/io/tool_file.h"
#include "pivotal/register/guidance.h"
#include "pivotal/register/mesh_index.h"

namespace pivotal::pipeline {
namespace {

double extentOf(const std::vector<Eigen::Vector3d>& points) {
  if (points.empty()) return 0.0;
  Eigen::Vector3d lo = points.front(), hi = points.front();
  for (const Eigen::Vector3d& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).norm();
}

// Sweeps no registration can use, said before any work is spent on them:
// fewer than six distinct positions (500 copies of one point constrain no
// rotation: the ICP reported a 1σ of 10^19 degrees), or a sweep far wider
// than the whole mesh, which cannot lie on it (a mesh in cm or m read as mm).
std::string hopelessSweep(const std::vector<Eigen::Vector3d>& points, const io::Mesh& mesh, const std::string& path) {
  std::vector<Eigen::Vector3d> sorted = points;
  const auto less = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  };
  std::sort(sorted.begin(), sorted.end(), less);
  const auto distinct = static_cast<std::size_t>(std::unique(sorted.begin(), sorted.end()) - sorted.begin());
  if (distinct < 6)
    return path + ": " + std::to_string(points.size()) + " points at only " + std::to_string(distinct) +
           " distinct positions; a surface registration needs at least 6 (did the tip move?)";
  const double sweep = extentOf(points);
  const double model = extentOf(mesh.vertices);
  if (sweep > 3.0 * model)
    return path + ": the sweep spans " + fixed(sweep, 1) + " mm and the whole mesh only " + fixed(model, 1) +
           " mm: it cannot lie on it; is the mesh in cm or m (--mesh-units cm or m)?";
  return {};
}

// A sweep dwarfed by the mesh (a mesh in mm read as inches is 25x too large,
// read as m 1000x): "; " and the hint when the mesh is more than `ratio`
// times wider. A legitimate sweep of a small region of a big mesh can be
// 10-50x smaller, so this only adds to a refusal, or warns at 1000x.
std::string unitsHint(const std::vector<Eigen::Vector3d>& points, const io::Mesh& mesh, const RegisterInput& input,
                      double ratio = 10.0) {
  const double sweep = extentOf(points);
  const double model = extentOf(mesh.vertices);
  if (!(model > ratio * sweep)) return {};
  return "; the mesh spans " + fixed(model, 1) + " mm and the sweep only " + fixed(sweep, 1) +
         " mm: is the mesh in the unit --mesh-units says (" + io::toString(input.mesh_units) +
         ")? A mesh in mm read as m is 1000x too large";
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
  if (const std::string why = hopelessSweep(points, mesh, input.sweep); !why.empty()) {
    run.solved = false;
    run.refusal = why;
    return;
  }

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
  if (!res.failure.empty()) {
    // Confident nonsense is worse than no answer: refused (exit 1) with the reason.
    run.solved = false;
    run.refusal = "surface registration refused: " + res.failure + unitsHint(points, mesh, input);
    run.surface = res;
    return;
  }
  if (const std::string hint = unitsHint(points, mesh, input, 1000.0); !hint.empty())
    run.warnings.push_back(hint.substr(2));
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
  if (!std::isnan(duplicate_distance_mm) && !(duplicate_distance_mm >= 0.0 && std::isfinite(duplicate_distance_mm)))
    p.push_back({"duplicate_distance_mm", "must be finite and >= 0, or null for half the model's smallest spacing"});
  if (cal::nameIn(kLandmarkMatchModeNames, match)[0] == '\0') p.push_back({"match", "must be labels or auto"});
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

namespace {

// Digitized landmarks closer than the duplicate distance: by default half the
// model landmarks' smallest spacing (two touches of one divot lie far closer
// than two divots), else 3 mm.
void findDuplicates(const std::vector<LabeledPoint>& digitized, const std::vector<LabeledPoint>& model, double setting,
                    RegisterRun& run) {
  double limit = setting;
  std::string why;
  if (std::isnan(limit)) {
    double spacing = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < model.size(); ++i)
      for (std::size_t j = i + 1; j < model.size(); ++j)
        spacing = std::min(spacing, (model[i].position_mm - model[j].position_mm).norm());
    limit = std::isfinite(spacing) ? 0.5 * spacing : 3.0;
    why = std::isfinite(spacing) ? " (half the model landmarks' smallest spacing, " + fixed(spacing, 1) + " mm)" : "";
  }
  run.duplicate_distance_mm = limit;
  for (std::size_t i = 0; i < digitized.size(); ++i)
    for (std::size_t j = i + 1; j < digitized.size(); ++j) {
      const double d = (digitized[i].position_mm - digitized[j].position_mm).norm();
      if (!(d < limit)) continue;
      run.duplicates.push_back({digitized[i].label, digitized[j].label, d});
      run.warnings.push_back("digitized landmarks '" + digitized[i].label + "' and '" + digitized[j].label + "' lie " +
                             fixed(d, 2) + " mm apart, closer than " + fixed(limit, 2) + " mm" + why +
                             ": probably the same divot touched twice");
    }
}

std::vector<Eigen::Vector3d> positionsOf(const std::vector<LabeledPoint>& points) {
  std::vector<Eigen::Vector3d> out;
  for (const LabeledPoint& p : points) out.push_back(p.position_mm);
  return out;
}

std::vector<std::string> labelsOf(const std::vector<LabeledPoint>& points) {
  std::vector<std::string> out;
  for (const LabeledPoint& p : points) out.push_back(p.label);
  return out;
}

// The geometric pairs that disagree with the labels: "'P3' is model 'P5'".
std::vector<std::string> disagreements(const LandmarkMatch& m, const std::vector<LabeledPoint>& digitized,
                                       const std::vector<LabeledPoint>& model) {
  std::vector<std::string> out;
  for (const auto& [d, mi] : m.best.pairs)
    if (normalizedLabel(digitized[d].label) != normalizedLabel(model[mi].label))
      out.push_back("'" + digitized[d].label + "' is model '" + model[mi].label + "'");
  return out;
}

// How many digitized labels name a model landmark.
std::size_t labelsInModel(const std::vector<LabeledPoint>& digitized, const std::vector<LabeledPoint>& model) {
  std::size_t n = 0;
  for (const LabeledPoint& d : digitized)
    for (const LabeledPoint& m : model)
      if (normalizedLabel(d.label) == normalizedLabel(m.label)) {
        ++n;
        break;
      }
  return n;
}

// The digitized landmarks as the registration pairs them. --match auto: by
// geometry (refused when ambiguous), relabelled with their model labels, the
// unpaired ones marked so that no label pairs them. --match labels: as they
// are, with the geometry as a cross-check of the labels where it can be made.
std::vector<LabeledPoint> pairLandmarks(const RegisterInput& input, const std::vector<LabeledPoint>& digitized,
                                        const std::vector<LabeledPoint>& model, RegisterRun& run) {
  LandmarkMatchSettings ms;
  if (input.fle_mm > 0.0 && std::isfinite(input.fle_mm)) ms.fle_mm = input.fle_mm;
  const std::size_t labelled = labelsInModel(digitized, model);
  if (input.match == LandmarkMatchMode::kLabels) {
    run.assignment = "labels";
    // The cross-check's cost grows steeply with the count (bench_match):
    // beyond kCrossCheckMax landmarks the labels are taken as they are.
    constexpr std::size_t kCrossCheckMax = 20;
    if (labelled < 3 || digitized.size() < 3 || digitized.size() > kCrossCheckMax || model.size() > kCrossCheckMax)
      return digitized;
    try {
      LandmarkMatch m =
          matchLandmarks(positionsOf(digitized), positionsOf(model), ms, labelsOf(digitized), labelsOf(model));
      if (m.ambiguous) return digitized;  // the geometry cannot tell: nothing to say of the labels
      const std::vector<std::string> differ = disagreements(m, digitized, model);
      run.labels_agree = differ.empty();
      if (!differ.empty()) {
        std::string w = "the labels disagree with the geometry: ";
        for (std::size_t i = 0; i < differ.size(); ++i) w += (i ? ", " : "") + differ[i];
        run.warnings.push_back(w + " (RMS " + fixed(m.best.rms_mm, 2) +
                               " mm by geometry); check the labels, or pair by geometry with --match auto");
      }
      run.match = std::move(m);
    } catch (const RegistrationRefused&) {
      // Collinear or too few to match by geometry: the labels alone decide.
    }
    return digitized;
  }
  run.assignment = "geometry";
  LandmarkMatch m =
      matchLandmarks(positionsOf(digitized), positionsOf(model), ms, labelsOf(digitized), labelsOf(model));
  if (m.ambiguous) throw RegistrationRefused(m.ambiguity);
  std::vector<LabeledPoint> out = digitized;
  if (labelled > 0) {
    const std::vector<std::string> differ = disagreements(m, digitized, model);
    run.labels_agree = differ.empty();
    if (!differ.empty()) {
      std::string w = "the geometry pairs the landmarks differently from their labels: ";
      for (std::size_t i = 0; i < differ.size(); ++i) w += (i ? ", " : "") + differ[i];
      run.warnings.push_back(w + "; the geometry's pairing is used (--match auto)");
    }
  }
  std::vector<char> paired(out.size(), 0);
  for (const auto& [d, mi] : m.best.pairs) {
    out[d].label = model[mi].label;
    paired[d] = 1;
  }
  for (std::size_t i = 0; i < out.size(); ++i)
    if (paired[i] == 0) out[i].label = "(unpaired) " + digitized[i].label;
  run.match = std::move(m);
  return out;
}

}  // namespace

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
    findDuplicates(dig.points, model.points, input.duplicate_distance_mm, run);
    run.model_labels.clear();
    for (const LabeledPoint& p : model.points) run.model_labels.push_back(p.label);
    try {
      const std::vector<LabeledPoint> digitized = pairLandmarks(input, dig.points, model.points, run);
      run.paired_as = labelsOf(digitized);
      if (input.exclude_outliers) {
        const OutlierExclusion x = registerLandmarksExcludingOutliers(digitized, model.points, opt);
        run.landmarks = x.kept;
        if (!x.excluded.empty()) {
          run.landmarks_all = x.all;
          run.excluded = x.excluded;
        }
      } else {
        run.landmarks = registerLandmarks(digitized, model.points, opt);
      }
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
