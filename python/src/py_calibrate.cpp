// pivotal.calibrate (poses as arrays), pivotal.calibrate_spin and
// pivotal.calibrate_recording (a recording, as `pivotal calibrate` reads it):
// cal::calibratePivot, cal::calibrateSpin and pipeline::runCalibration, with
// the settings of the run config's `calibration` section as keywords.
#include <cmath>

#include "pivotal/cal/spin.h"
#include "pivotal/calibrate/calibration.h"
#include "py_common.h"

namespace pivotal::python {

namespace {

/// Pose samples from (N, 4, 4) poses, or (N, 3) positions with (N, 4)
/// quaternions (w, x, y, z: scalar first, as PLUS and NDI write them);
/// optional timestamps [s] and a valid flag per pose.
std::vector<cal::PivotSample> samplesFrom(const py::object& poses, const py::object& positions,
                                          const py::object& quaternions, const py::object& timestamps,
                                          const py::object& valid) {
  std::vector<cal::PivotSample> samples;
  if (!poses.is_none()) {
    if (!positions.is_none() || !quaternions.is_none())
      throw py::value_error("give poses, or positions with quaternions, not both");
    for (const Eigen::Matrix4d& m : matrices(poses, "poses")) {
      cal::PivotSample s;
      s.rotation = m.topLeftCorner<3, 3>();
      s.position = m.topRightCorner<3, 1>();
      const bool homogeneous = m(3, 0) == 0.0 && m(3, 1) == 0.0 && m(3, 2) == 0.0 && m(3, 3) == 1.0;
      if (!homogeneous) throw py::value_error("poses: the last row of every pose must be 0 0 0 1");
      samples.push_back(s);
    }
  } else {
    if (positions.is_none() || quaternions.is_none())
      throw py::value_error("give poses as an (N, 4, 4) array, or positions (N, 3) with quaternions (N, 4)");
    const std::vector<Eigen::Vector3d> x = points(positions, "positions");
    const Array q = Array::ensure(quaternions);
    if (!q || q.ndim() != 2 || q.shape(1) != 4 || static_cast<std::size_t>(q.shape(0)) != x.size())
      throw py::value_error("quaternions: expected an (N, 4) array (w, x, y, z), one row per position");
    const auto r = q.unchecked<2>();
    for (std::size_t i = 0; i < x.size(); ++i) {
      cal::PivotSample s;
      s.position = x[i];
      const auto k = static_cast<py::ssize_t>(i);
      s.status = rotationFromQuaternion(r(k, 0), r(k, 1), r(k, 2), r(k, 3), s.rotation);
      samples.push_back(s);
    }
  }
  for (std::size_t i = 0; i < samples.size(); ++i) samples[i].index = static_cast<std::int64_t>(i);
  if (!timestamps.is_none()) {
    const Array t = Array::ensure(timestamps);
    if (!t || t.ndim() != 1 || static_cast<std::size_t>(t.shape(0)) != samples.size())
      throw py::value_error("timestamps: expected one number per pose");
    for (std::size_t i = 0; i < samples.size(); ++i) samples[i].timestamp_s = t.at(static_cast<py::ssize_t>(i));
  } else {
    for (std::size_t i = 0; i < samples.size(); ++i) samples[i].timestamp_s = static_cast<double>(i);
  }
  if (!valid.is_none()) {
    const auto v = py::array_t<bool, py::array::forcecast>::ensure(valid);
    if (!v || v.ndim() != 1 || static_cast<std::size_t>(v.shape(0)) != samples.size())
      throw py::value_error("valid: expected one flag per pose");
    for (std::size_t i = 0; i < samples.size(); ++i)
      if (!v.at(static_cast<py::ssize_t>(i)) && samples[i].status == PoseStatus::kOk)
        samples[i].status = PoseStatus::kInvalid;
  }
  return samples;
}

py::dict spinResult(const cal::SpinResult& r) {
  py::dict d;
  d["solved"] = r.solved;
  d["refusal"] = r.refusal;
  d["passed"] = r.passed();
  d["axis_sensor"] = toArray(r.axis_sensor);
  d["axis_tracker"] = toArray(r.axis_tracker);
  d["axis_covariance_rad2"] = toArray(Eigen::MatrixXd(r.axis_covariance_rad2));
  d["axis_sd_deg"] = r.axis_sd_deg;
  d["orientation_noise_deg"] = r.orientation_noise_deg;
  d["spin_range_deg"] = r.spin_range_deg;
  d["tilt_rms_deg"] = r.tilt_rms_deg;
  d["tilt_max_deg"] = r.tilt_max_deg;
  d["tip_rms_mm"] = r.has_tip ? py::object(py::float_(r.tip_rms_mm)) : py::object(py::none());
  d["axis_to_tip_offset_deg"] = r.axis_to_tip_offset_deg;
  d["tilt_deg"] = toArray(r.tilt_deg);
  d["spin_deg"] = toArray(r.spin_deg);
  d["status"] = toStatusArray(r.status);
  d["samples_total"] = r.samples_total;
  d["samples_used"] = r.samples_used;
  d["warnings"] = r.warnings;
  d["gate_failures"] = r.gate_failures;
  return d;
}

py::dict calibrate(const py::object& poses, const py::object& positions, const py::object& quaternions,
                   const py::object& timestamps, const py::object& valid, const py::kwargs& kwargs) {
  cal::PivotOptions options;
  Keywords kw(kwargs, "calibrate");
  config::visit(kw.reader(), options);
  kw.check(options.check());
  kw.finish();
  const std::vector<cal::PivotSample> samples = samplesFrom(poses, positions, quaternions, timestamps, valid);
  cal::PivotResult r;
  {
    py::gil_scoped_release unlocked;
    r = cal::calibratePivot(samples, options);
  }
  return pivotResult(r);
}

py::dict calibrateSpin(const py::object& poses, const py::object& positions, const py::object& quaternions,
                       const py::object& timestamps, const py::object& valid, const py::object& tip_offset_mm,
                       const py::kwargs& kwargs) {
  cal::SpinOptions options;
  Keywords kw(kwargs, "calibrate_spin");
  config::visit(kw.reader(), options);
  kw.check(options.check());
  kw.finish();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  if (!tip_offset_mm.is_none()) {
    const std::vector<Eigen::Vector3d> v = points(Array::ensure(tip_offset_mm).reshape({1, 3}), "tip_offset_mm");
    p = v.front();
  }
  const std::vector<cal::PivotSample> samples = samplesFrom(poses, positions, quaternions, timestamps, valid);
  return spinResult(cal::calibrateSpin(samples, p, options));
}

py::dict calibrateRecording(const std::string& path, const py::kwargs& kwargs) {
  pipeline::CalibrationInput in;
  cal::PivotOptions options;
  Keywords kw(kwargs, "calibrate_recording");
  config::Reader& r = kw.reader();
  config::visit(r, in.source);
  in.source.path = path;
  r.text("tool", in.tool);
  r.text("reference", in.reference);
  r.num("tip_radius_mm", in.tip_radius_mm, "mm");
  r.flag("spin", in.spin);
  r.section("spin_gates", in.spin_options);
  r.flag("estimate_time_offset", in.estimate_time_offset);
  r.num("time_offset_range_s", in.time_offset.range_s, "s");
  config::visit(r, options);
  kw.check(options.check());
  cal::SettingProblems spin_problems;
  cal::addNested(spin_problems, "spin_gates", in.spin_options.check());
  kw.check(spin_problems);
  if (!(in.tip_radius_mm >= 0.0)) kw.check({{"tip_radius_mm", "must be >= 0 mm"}});
  if (!(in.time_offset.range_s > 0.0 && in.time_offset.range_s <= 60.0))
    kw.check({{"time_offset_range_s", "must be in (0, 60] s"}});
  if (in.estimate_time_offset && in.reference.empty())
    kw.check({{"estimate_time_offset", "needs reference (the offset is the reference's against the tool's)"}});
  kw.finish();
  if (in.source.path.rfind("igtl://", 0) == 0)
    throw py::value_error("calibrate_recording reads a recording, not a live igtl:// source (record it first)");
  pipeline::CalibrationRun run;
  {
    py::gil_scoped_release unlocked;
    run = pipeline::runCalibration(in, options);
  }
  py::dict d = pivotResult(run.result);
  d["passed"] = run.passed();
  d["tool_name"] = run.tool_name;
  d["tool_pose_name"] = run.tool_pose_name;
  d["frame"] = run.frame;
  d["source"] = run.source_description;
  d["format_note"] = run.format_note;
  d["source_warnings"] = run.source_warnings;
  std::vector<double> t;
  for (const cal::PivotSample& s : run.samples) t.push_back(s.timestamp_s);
  d["timestamps"] = toArray(t);
  d["tool_json"] = run.result.solved ? py::object(py::str(pipeline::toolJson(run))) : py::object(py::none());
  if (run.spin.requested) {
    py::dict s = spinResult(run.spin.result);
    s["first_frame"] = run.spin.segment.found && run.spin.segment.first < run.samples.size()
                           ? py::object(py::int_(run.samples[run.spin.segment.first].index))
                           : py::object(py::none());
    s["tip_to_tool"] = toArray(Eigen::MatrixXd(run.spin.tipToTool()));
    d["spin"] = s;
  } else {
    d["spin"] = py::none();
  }
  if (run.time_offset) {
    const cal::TimeOffsetResult& o = *run.time_offset;
    py::dict t_d;
    t_d["estimated"] = o.estimated;
    t_d["refusal"] = o.refusal;
    t_d["reference_time_offset_s"] = o.reference_time_offset_s;
    t_d["sd_s"] = o.sd_s;
    t_d["rms_at_estimate_mm"] = o.rms_at_estimate_mm;
    t_d["rms_at_zero_mm"] = o.rms_at_zero_mm;
    d["time_offset"] = t_d;
  } else {
    d["time_offset"] = py::none();
  }
  return d;
}

}  // namespace

py::dict pivotResult(const cal::PivotResult& r) {
  py::dict d;
  d["solved"] = r.solved;
  d["refusal"] = r.refusal;
  d["passed"] = r.passed();
  d["method"] = cal::toString(r.method);
  d["tip_offset_mm"] = toArray(r.tip_offset_mm);
  d["pivot_point_mm"] = toArray(r.pivot_point_mm);
  d["covariance"] = toArray(Eigen::MatrixXd(r.covariance));
  d["tip_offset_sd_mm"] = toArray(r.tip_offset_sd_mm);
  d["pivot_point_sd_mm"] = toArray(r.pivot_point_sd_mm);
  d["residual_mm"] = toArray(r.residual_mm);
  d["inlier"] = toBoolArray(r.inlier);
  d["status"] = toStatusArray(r.status);
  d["samples_total"] = r.samples_total;
  d["samples_usable"] = r.samples_usable;
  d["samples_used"] = r.samples_used;
  d["samples_rejected"] = r.samples_rejected;
  d["samples_invalid"] = r.samples_invalid;
  d["samples_repeated"] = r.samples_repeated;
  d["rms_error_mm"] = r.rms_error_mm;
  d["mean_error_mm"] = r.mean_error_mm;
  d["max_error_mm"] = r.max_error_mm;
  d["threshold_mm"] = r.threshold_mm;
  d["condition_number"] = r.condition_number;
  d["coverage_deg"] = toArray(r.coverage_deg);
  d["coverage_eigenvalues"] = toArray(r.coverage_eigenvalues);
  d["coverage_directions"] = toArray(Eigen::MatrixXd(r.coverage_directions));
  d["rotation_span_deg"] = r.rotation_span_deg;
  py::dict slip;
  slip["chunks"] = r.slip.chunks;
  slip["pivot_points_mm"] = toArray(r.slip.pivot_points);
  slip["shift_mm"] = toArray(r.slip.shift_mm);
  slip["max_shift_mm"] = r.slip.max_shift_mm;
  slip["slipped"] = r.slip.slipped;
  d["slip"] = slip;
  d["warnings"] = r.warnings;
  d["gate_failures"] = r.gate_failures;
  return d;
}

void bindCalibrate(py::module_& m) {
  m.def("_calibrate", &calibrate, py::arg("poses") = py::none(), py::kw_only(), py::arg("positions") = py::none(),
        py::arg("quaternions") = py::none(), py::arg("timestamps") = py::none(), py::arg("valid") = py::none());
  m.def("_calibrate_spin", &calibrateSpin, py::arg("poses") = py::none(), py::kw_only(),
        py::arg("positions") = py::none(), py::arg("quaternions") = py::none(), py::arg("timestamps") = py::none(),
        py::arg("valid") = py::none(), py::arg("tip_offset_mm") = py::none());
  m.def("_calibrate_recording", &calibrateRecording, py::arg("path"));
}

}  // namespace pivotal::python
