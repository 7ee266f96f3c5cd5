// pivotal.register (the files `pivotal register` reads, through the same
// pipeline::runRegistration), pivotal.register_landmarks (labelled points as
// arrays) and pivotal.register_surface (a sweep as an array onto a mesh from
// a file or from vertex and face arrays).
#include <pybind11/stl.h>

#include "pivotal/io/mesh_io.h"
#include "pivotal/register/mesh_index.h"
#include "pivotal/register/register_run.h"
#include "py_common.h"

namespace pivotal::python {

namespace {

/// Labelled points from a landmark file (a path), a dict {label: (x, y, z)}
/// or a list of (label, (x, y, z)).
std::vector<io::LabeledPoint> labelled(const py::handle& v, io::LandmarkSide side, const char* what) {
  if (py::isinstance<py::str>(v)) return io::readLandmarkFile(v.cast<std::string>(), side).points;
  std::vector<io::LabeledPoint> out;
  auto add = [&](const py::handle& label, const py::handle& xyz) {
    const std::vector<Eigen::Vector3d> p = points(Array::ensure(xyz).reshape({1, 3}), what);
    out.push_back({label.cast<std::string>(), p.front()});
  };
  if (py::isinstance<py::dict>(v)) {
    for (const auto& item : v.cast<py::dict>()) add(item.first, item.second);
  } else {
    for (const py::handle& item : v) {
      const py::tuple pair = py::reinterpret_borrow<py::object>(item).cast<py::tuple>();
      if (pair.size() != 2) throw py::value_error(std::string(what) + ": expected (label, (x, y, z)) pairs");
      add(pair[0], pair[1]);
    }
  }
  return out;
}

py::dict landmarkResult(const pipeline::LandmarkRegistrationResult& r) {
  py::dict d;
  d["model_from_reference"] = toArray(Eigen::MatrixXd(r.model_from_reference));
  d["scale"] = r.scale;
  d["count"] = r.count;
  d["fre_rms_mm"] = r.fre_rms_mm;
  d["fre_max_mm"] = r.fre_max_mm;
  d["fle_mm"] = r.fle_mm;
  d["fle_ci_mm"] = py::make_tuple(r.fle_ci_low_mm, r.fle_ci_high_mm);
  d["fle_estimated"] = r.fle_estimated;
  d["fle_dof"] = r.fle_dof;
  d["tip_offset_tre_mm"] = r.tip_offset_tre_mm;
  d["line_spread_ratio"] = r.line_spread_ratio;
  d["covariance"] = toArray(Eigen::MatrixXd(r.covariance));
  d["rotation_sd_rad"] = toArray(r.rotationSdRad());
  d["translation_sd_mm"] = toArray(r.translationSdMm());
  py::list per;
  for (const pipeline::LandmarkResidual& l : r.per_landmark) {
    py::dict e;
    e["label"] = l.label;
    e["digitized_mm"] = toArray(l.digitized_mm);
    e["model_mm"] = toArray(l.model_mm);
    e["registered_mm"] = toArray(l.registered_mm);
    e["residual_mm"] = l.residual_mm;
    e["loo_error_mm"] = l.loo_error_mm;
    e["loo_p_value"] = l.loo_p_value;
    e["flagged"] = l.flagged;
    per.append(e);
  }
  d["per_landmark"] = per;
  py::list tre;
  for (const pipeline::TargetTre& t : r.predicted_tre) {
    py::dict e;
    e["target"] = t.target;
    e["position_mm"] = toArray(t.position_mm);
    e["tre_mm"] = t.tre_mm;
    e["tre_with_tip_offset_mm"] = t.tre_with_tip_offset_mm;
    tre.append(e);
  }
  d["predicted_tre"] = tre;
  d["matched"] = r.matched;
  d["unmatched_digitized"] = r.unmatched_digitized;
  d["unmatched_model"] = r.unmatched_model;
  d["warnings"] = r.warnings;
  return d;
}

py::dict surfaceResult(const pipeline::SurfaceRegistrationResult& r) {
  py::dict d;
  d["model_from_reference"] = toArray(Eigen::MatrixXd(r.model_from_reference));
  d["converged"] = r.converged;
  d["iterations"] = r.iterations;
  d["points_used"] = r.points_used;
  d["inlier_fraction"] = r.inlier_fraction;
  d["rms_mm"] = r.rms_mm;
  d["mean_mm"] = r.mean_mm;
  d["median_mm"] = r.median_mm;
  d["p95_mm"] = r.p95_mm;
  d["max_mm"] = r.max_mm;
  d["signed_mean_mm"] = r.signed_mean_mm;
  d["robust_scale_mm"] = r.robust_scale_mm;
  d["effective_points"] = r.effective_points;
  d["signed_distance_mm"] = toArray(r.signed_distance_mm);
  d["inlier"] = toBoolArray(r.inlier);
  d["covariance"] = toArray(Eigen::MatrixXd(r.covariance));
  d["covariance_at_centroid"] = toArray(Eigen::MatrixXd(r.covariance_at_centroid));
  d["centroid_model_mm"] = toArray(r.centroid_model_mm);
  d["information_eigenvalues"] = toArray(Eigen::MatrixXd(r.information_eigenvalues));
  d["weak_directions"] = r.weak_directions;
  d["warnings"] = r.warnings;
  d["failure"] = r.failure;
  d["init"] = r.init;
  return d;
}

py::dict registerFiles(const py::kwargs& kwargs) {
  pipeline::RegisterInput in;
  Keywords kw(kwargs, "register");
  config::Reader& r = kw.reader();
  config::visit(r, static_cast<pipeline::RegisterSettings&>(in));
  r.lengthUnit("mesh_units", in.mesh_units);
  for (auto [key, field] : {std::pair<const char*, std::string*>{"landmarks", &in.landmarks},
                            {"model_landmarks", &in.model_landmarks},
                            {"sweep", &in.sweep},
                            {"mesh", &in.mesh},
                            {"init", &in.init},
                            {"tool_file", &in.tool_file},
                            {"tool", &in.tool},
                            {"targets", &in.targets}})
    r.text(key, *field);
  kw.check(in.check());
  kw.finish();
  pipeline::RegisterRun run;
  {
    py::gil_scoped_release unlocked;
    run = pipeline::runRegistration(in);
  }
  py::dict d;
  d["solved"] = run.solved;
  d["refusal"] = run.refusal;
  d["method"] = run.method;
  d["model_from_reference"] = toArray(Eigen::MatrixXd(run.model_from_reference));
  d["covariance"] = toArray(Eigen::MatrixXd(run.covariance));
  d["landmarks"] = run.landmarks ? py::object(landmarkResult(*run.landmarks)) : py::object(py::none());
  d["surface"] = run.surface ? py::object(surfaceResult(*run.surface)) : py::object(py::none());
  std::vector<Eigen::Vector3d> sweep;
  std::vector<double> distance;
  for (const io::CloudPoint& p : run.registered_sweep) {
    sweep.push_back(p.position_mm);
    distance.push_back(static_cast<double>(p.distance_mm));
  }
  d["registered_sweep_mm"] = toArray(sweep);
  d["registered_sweep_distance_mm"] = toArray(distance);
  d["warnings"] = run.warnings;
  // registration.json, as `pivotal register -o registration.json` writes it.
  d["registration_json"] = pipeline::registrationJson(run);
  return d;
}

py::dict registerLandmarks(const py::object& digitized, const py::object& model, const py::object& targets,
                           const py::object& tip_offset_covariance_mm2, const py::kwargs& kwargs) {
  pipeline::RegisterSettings s;
  Keywords kw(kwargs, "register_landmarks");
  config::Reader& r = kw.reader();
  r.flag("scale", s.scale);
  r.optionalNum("fle_mm", s.fle_mm, "mm");
  r.num("collinearity_threshold", s.collinearity_threshold, "");
  r.num("confidence_level", s.confidence_level, "");
  r.flag("exclude_outliers", s.exclude_outliers);
  kw.check(s.check());
  kw.finish();
  // The options as pipeline::runRegistration sets them from the same settings.
  pipeline::LandmarkRegistrationOptions opt;
  opt.allow_scale = s.scale;
  opt.fle_mm = s.fle_mm;
  opt.collinearity_threshold = s.collinearity_threshold;
  opt.collinearity_warning = std::max(opt.collinearity_warning, s.collinearity_threshold);
  opt.confidence_level = s.confidence_level;
  if (!tip_offset_covariance_mm2.is_none()) {
    const Array c = Array::ensure(tip_offset_covariance_mm2);
    if (!c || c.ndim() != 2 || c.shape(0) != 3 || c.shape(1) != 3)
      throw py::value_error("tip_offset_covariance_mm2: expected a 3x3 matrix");
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) opt.tip_offset_covariance_mm2(i, j) = c.at(i, j);
  }
  if (!targets.is_none())
    for (const io::LabeledPoint& p : labelled(targets, io::LandmarkSide::kModel, "targets"))
      opt.targets.emplace_back(p.label, p.position_mm);
  const auto d = labelled(digitized, io::LandmarkSide::kDigitized, "digitized");
  const auto m = labelled(model, io::LandmarkSide::kModel, "model");
  if (!s.exclude_outliers) return landmarkResult(pipeline::registerLandmarks(d, m, opt));
  const pipeline::OutlierExclusion e = pipeline::registerLandmarksExcludingOutliers(d, m, opt);
  py::dict out = landmarkResult(e.kept);
  out["all"] = landmarkResult(e.all);
  py::list excluded;
  for (const pipeline::LandmarkExclusion& x : e.excluded) excluded.append(x.label);
  out["excluded"] = excluded;
  return out;
}

io::Mesh meshFrom(const py::object& mesh, io::LengthUnit units) {
  if (py::isinstance<py::str>(mesh)) {
    io::MeshReadOptions options;
    options.units = units;
    return io::readMesh(mesh.cast<std::string>(), options);
  }
  const py::tuple vf = mesh.cast<py::tuple>();
  if (vf.size() != 2) throw py::value_error("mesh: a path, or a (vertices (V, 3), faces (F, 3)) pair");
  io::Mesh out;
  out.vertices = points(vf[0], "mesh vertices");
  const double scale = io::millimetresPer(units);
  for (Eigen::Vector3d& v : out.vertices) v *= scale;
  const auto f = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(vf[1]);
  if (!f || f.ndim() != 2 || f.shape(1) != 3) throw py::value_error("mesh faces: expected an (F, 3) array of indices");
  const auto n = static_cast<std::int64_t>(out.vertices.size());
  const auto r = f.unchecked<2>();
  for (py::ssize_t i = 0; i < f.shape(0); ++i) {
    for (int k = 0; k < 3; ++k)
      if (r(i, k) < 0 || r(i, k) >= n)
        throw py::value_error("mesh faces: row " + std::to_string(i) + " has an index out of range");
    out.triangles.emplace_back(static_cast<int>(r(i, 0)), static_cast<int>(r(i, 1)), static_cast<int>(r(i, 2)));
  }
  out.path = "(arrays)";
  return out;
}

py::dict registerSurface(const py::object& sweep, const py::object& mesh, const py::object& init,
                         const py::kwargs& kwargs) {
  pipeline::SurfaceRegistrationSettings s;
  io::LengthUnit units = io::LengthUnit::kMillimetre;
  std::optional<pipeline::MeshIndexBackend> backend;
  Keywords kw(kwargs, "register_surface");
  config::Reader& r = kw.reader();
  config::visit(r, s);
  r.num("tip_radius_mm", s.tip_radius_mm, "mm");
  r.lengthUnit("mesh_units", units);
  r.optionalChoice("mesh_index", backend, pipeline::kMeshIndexBackendNames);
  kw.check(s.check());
  kw.finish();
  const std::vector<Eigen::Vector3d> points_reference = points(sweep, "sweep");
  const io::Mesh m = meshFrom(mesh, units);
  pipeline::MeshIndexOptions mo;
  mo.backend = backend;
  std::optional<Eigen::Matrix4d> start;
  if (!init.is_none()) start = matrix4(init, "init");
  pipeline::SurfaceRegistrationResult result;
  {
    py::gil_scoped_release unlocked;
    const pipeline::MeshIndex index(m, mo);
    result = start ? pipeline::registerSurface(index, points_reference, *start, s)
                   : pipeline::registerSurfaceGlobal(index, m, points_reference, s);
  }
  return surfaceResult(result);
}

}  // namespace

void bindRegister(py::module_& m) {
  m.def("_register", &registerFiles);
  m.def("_register_landmarks", &registerLandmarks, py::arg("digitized"), py::arg("model"), py::kw_only(),
        py::arg("targets") = py::none(), py::arg("tip_offset_covariance_mm2") = py::none());
  m.def("_register_surface", &registerSurface, py::arg("sweep"), py::arg("mesh"), py::kw_only(),
        py::arg("init") = py::none());
}

}  // namespace pivotal::python
