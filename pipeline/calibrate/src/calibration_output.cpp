// Writers of the calibration stage's outputs. The JSON key names are part of
// the user-facing contract (docs/outputs.md, "tool.json").

#include <charconv>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <nlohmann/json.hpp>
#include <pugixml.hpp>
#include <sstream>
#include <string_view>

#include "pivotal/cal/numbers.h"
#include "pivotal/calibrate/calibration.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/json_util.h"
#include "pivotal/io/version.h"

namespace pivotal::pipeline {
namespace {

using json = nlohmann::ordered_json;  // keys in the documented order

// The `shaft` object: the spin calibration's result (docs/outputs.md).
json shaftObject(const SpinCalibration& spin, const std::vector<cal::PivotSample>& samples, const std::string& source) {
  const cal::SpinResult& r = spin.result;
  json j;
  j["solved"] = r.solved;
  j["passed"] = r.passed();
  if (!r.solved) j["refusal"] = r.refusal;
  j["axis_sensor"] = io::vectorJson(r.axis_sensor);
  j["axis_sd_deg"] = r.axis_sd_deg;
  j["axis_covariance_rad2"] = io::rowsJson(r.axis_covariance_rad2);
  j["axis_to_tip_offset_deg"] = r.axis_to_tip_offset_deg;
  j["spin_range_deg"] = r.spin_range_deg;
  j["tilt_rms_deg"] = r.tilt_rms_deg;
  j["tilt_max_deg"] = r.tilt_max_deg;
  j["tip_rms_mm"] = r.tip_rms_mm;
  j["orientation_noise_deg"] = r.orientation_noise_deg;
  j["samples_used"] = r.samples_used;
  j["samples_invalid"] = r.samples_invalid;
  j["samples_repeated"] = r.samples_repeated;
  if (spin.segment.found && spin.segment.last < samples.size()) {
    const cal::PivotSample& a = samples[spin.segment.first];
    const cal::PivotSample& b = samples[spin.segment.last];
    j["segment"] = {{"first_index", a.index},
                    {"last_index", b.index},
                    {"first_time_s", io::finiteOrNull(a.timestamp_s)},
                    {"last_time_s", io::finiteOrNull(b.timestamp_s)}};
  }
  j["tip_offset_from"] = spin.tip_offset_from;
  j["warnings"] = r.warnings;
  j["gate_failures"] = r.gate_failures;
  j["source"] = source;
  j["created_utc"] = utcTimestamp();
  return j;
}

// The time offset estimate: the figures, and the cost curve with `curve`.
json timeOffsetObject(const cal::TimeOffsetResult& t, bool curve) {
  json j;
  j["estimated"] = t.estimated;
  if (!t.estimated) j["refusal"] = t.refusal;
  j["reference_time_offset_s"] = t.estimated ? json(t.reference_time_offset_s) : json(nullptr);
  j["sd_s"] = t.estimated ? json(t.sd_s) : json(nullptr);
  j["sign"] =
      "added to the reference's timestamps (corrected time = source time + offset), as --reference-time-offset-s";
  j["method"] =
      "pivot residual of the pointer in the reference's frame vs the offset; reference resampled by a "
      "Gaussian kernel; coarse grid, then golden-section search";
  j["uncertainty"] = "Gauss-Newton sandwich over (p, q, offset), summed over time blocks";
  j["range_s"] = t.range_s;
  j["grid_step_s"] = t.grid_step_s;
  j["reference_period_s"] = t.reference_period_s;
  j["samples_used"] = t.samples_used;
  j["blocks"] = t.blocks;
  j["rms_at_estimate_mm"] = io::finiteOrNull(t.rms_at_estimate_mm);
  j["rms_at_zero_mm"] = io::finiteOrNull(t.rms_at_zero_mm);
  j["tip_speed_mm_s"] = io::finiteOrNull(t.tip_speed_mm_s);
  j["second_minimum_s"] = io::finiteOrNull(t.second_minimum_s);
  j["second_minimum_chi2"] = io::finiteOrNull(t.second_minimum_chi2);
  if (!t.curve.empty()) {
    double lo = t.curve.front().rms_mm, hi = lo;
    for (const auto& c : t.curve) {
      lo = std::min(lo, c.rms_mm);
      hi = std::max(hi, c.rms_mm);
    }
    j["curve_points"] = t.curve.size();
    j["curve_min_rms_mm"] = io::finiteOrNull(lo);
    j["curve_max_rms_mm"] = io::finiteOrNull(hi);
  }
  if (curve) {
    json rows = json::array();
    for (const auto& c : t.curve) rows.push_back(json::array({c.offset_s, io::finiteOrNull(c.rms_mm)}));
    j["cost_curve"] = rows;
  }
  return j;
}

json toolObject(const CalibrationRun& run, bool curve = false) {
  const cal::PivotResult& r = run.result;
  json j;
  j["tool"] = run.tool_name;
  j["tool_pose"] = run.tool_pose_name;
  j["frame"] = run.frame;
  j["method"] = cal::toString(r.method);
  j["solved"] = r.solved;
  j["passed"] = r.passed();
  if (!r.solved) j["refusal"] = r.refusal;
  j["tip_offset_mm"] = io::vectorJson(r.tip_offset_mm);
  j["pivot_point_mm"] = io::vectorJson(r.pivot_point_mm);
  j["tip_offset_sd_mm"] = io::vectorJson(r.tip_offset_sd_mm);
  j["pivot_point_sd_mm"] = io::vectorJson(r.pivot_point_sd_mm);
  j["tip_offset_covariance_mm2"] = io::rowsJson(Eigen::Matrix3d(r.covariance.bottomRightCorner<3, 3>()));
  j["covariance_qp_mm2"] = io::rowsJson(r.covariance);
  j["rms_error_mm"] = r.rms_error_mm;
  j["mean_error_mm"] = r.mean_error_mm;
  j["max_error_mm"] = r.max_error_mm;
  j["samples_total"] = r.samples_total;
  j["samples_used"] = r.samples_used;
  j["samples_rejected"] = r.samples_rejected;
  j["samples_invalid"] = r.samples_invalid;
  j["samples_repeated"] = r.samples_repeated;
  j["inlier_threshold_mm"] = r.threshold_mm;
  j["rotation_span_deg"] = r.rotation_span_deg;
  j["coverage_deg"] = io::vectorJson(r.coverage_deg);
  j["coverage_directions"] =
      json::array({io::vectorJson(r.coverage_directions.col(0)), io::vectorJson(r.coverage_directions.col(1)),
                   io::vectorJson(r.coverage_directions.col(2))});
  j["condition_number"] = io::finiteOrNull(r.condition_number);
  j["condition_number_kind"] = "cond2(X) of the stacked design matrix; cond(XtX) is its square";
  j["tip_radius_mm"] = run.tip_radius_mm;
  json slip;
  slip["chunks"] = r.slip.chunks;
  slip["max_shift_mm"] = r.slip.max_shift_mm;
  slip["slipped"] = r.slip.slipped;
  j["slip_check"] = slip;
  if (run.spin.requested) {
    j["shaft"] = shaftObject(run.spin, run.samples, run.source_description);
    if (run.spin.result.solved) j["tip_to_tool"] = io::rowsJson(run.spin.tipToTool());
  }
  if (run.time_offset) j["time_offset"] = timeOffsetObject(*run.time_offset, curve);
  j["warnings"] = r.warnings;
  for (const auto& w : run.source_warnings) j["warnings"].push_back(w);
  j["gate_failures"] = r.gate_failures;
  j["source"] = run.source_description;
  j["pivotal_version"] = version();
  j["git_revision"] = gitRevision();
  j["created_utc"] = utcTimestamp();
  return j;
}

}  // namespace

std::string toolJson(const CalibrationRun& run) { return io::dumpJson(toolObject(run), 2) + "\n"; }

void writeReportJson(const CalibrationRun& run, const std::string& path) {
  json j = toolObject(run, true);
  const cal::PivotResult& r = run.result;
  json slip = j["slip_check"];
  json chunks = json::array();
  for (std::size_t k = 0; k < r.slip.pivot_points.size(); ++k)
    chunks.push_back({{"pivot_point_mm", io::vectorJson(r.slip.pivot_points[k])},
                      {"shift_mm", r.slip.shift_mm[k]},
                      {"shift_sigma", r.slip.shift_sigma[k]}});
  slip["chunk_results"] = chunks;
  j["slip_check"] = slip;
  j["residual_covariance_sensor_mm2"] = io::rowsJson(r.residual_covariance_sensor);
  j["covariance_isotropic_qp_mm2"] = io::rowsJson(r.covariance_isotropic);
  j["robust_scale_mm"] = r.scale_mm;
  // The per-sample rows last, written row by row into the file as text: a
  // JSON tree of 10^6 rows took about 800 bytes a row in memory.
  std::string text = io::dumpJson(j, 2);
  text.resize(text.size() - 2);  // the closing "\n}"
  text += ",\n  \"samples\": [";
  io::AtomicFileWriter out(path);
  const auto number = [&text](double v) {
    char digits[32];
    text += std::isfinite(v)
                ? std::string_view(
                      digits, static_cast<std::size_t>(std::to_chars(digits, digits + sizeof digits, v).ptr - digits))
                : std::string_view("null");
  };
  for (std::size_t i = 0; i < run.samples.size(); ++i) {
    text += i == 0 ? "\n    {\"index\":" : ",\n    {\"index\":";
    text += std::to_string(run.samples[i].index);
    text += ",\"timestamp_s\":";
    number(run.samples[i].timestamp_s);
    text += ",\"residual_mm\":";
    number(i < r.residual_mm.size() ? r.residual_mm[i] : std::numeric_limits<double>::quiet_NaN());
    text += i < r.inlier.size() && r.inlier[i] != 0 ? ",\"inlier\":true" : ",\"inlier\":false";
    text += ",\"status\":\"";
    text += i < r.status.size() ? toString(r.status[i]) : "unknown";  // plain ASCII words
    text += "\"}";
    if (text.size() > (std::size_t{1} << 20)) {
      out.append(text.data(), text.size());
      text.clear();
    }
  }
  text += run.samples.empty() ? "]\n}\n" : "\n  ]\n}\n";
  out.append(text.data(), text.size());
  out.commit();
}

namespace {

// A PLUS CoordinateDefinitions element <tool>Tip → <tool> with the 4×4
// `tip_to_tool` and, when known (>= 0), the pivot's mean residual as Error.
std::string plusTransformXml(const std::string& tool, const Eigen::Matrix4d& tip_to_tool, double error_mm) {
  std::ostringstream matrix;
  matrix.precision(17);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) matrix << (r + c > 0 ? " " : "") << tip_to_tool(r, c);
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  localtime_r(&now, &tm);
  // PLUS's own date stamp: month, day, two-digit year, time (012617_105449).
  char date[32];
  std::snprintf(date, sizeof date, "%02d%02d%02d_%02d%02d%02d", tm.tm_mon + 1, tm.tm_mday, tm.tm_year % 100, tm.tm_hour,
                tm.tm_min, tm.tm_sec);

  pugi::xml_document doc;
  auto decl = doc.append_child(pugi::node_declaration);
  decl.append_attribute("version") = "1.0";
  decl.append_attribute("encoding") = "utf-8";
  auto root = doc.append_child("PlusConfiguration");
  root.append_attribute("version") = "2.0";
  auto defs = root.append_child("CoordinateDefinitions");
  auto t = defs.append_child("Transform");
  t.append_attribute("From") = (tool + "Tip").c_str();
  t.append_attribute("To") = tool.c_str();
  t.append_attribute("Matrix") = matrix.str().c_str();
  // PLUS's pivot calibration writes the mean distance of the inliers from the
  // pivot point here, not an RMS: the mean, so that PLUS users compare alike.
  if (error_mm >= 0.0) t.append_attribute("Error") = fixed(error_mm, 6).c_str();
  t.append_attribute("Date") = date;
  std::ostringstream out;
  doc.save(out, "  ");
  return out.str();
}

}  // namespace

std::string plusXml(const CalibrationRun& run) {
  // PLUS keeps the tip as a fixed transform StylusTip → Stylus: translation
  // p; rotation the tip frame of the spin calibration, else the identity.
  SpinCalibration spin = run.spin;
  spin.tip_offset_mm = run.result.tip_offset_mm;
  if (!run.spin.requested) spin.result.solved = false;
  return plusTransformXml(run.tool_name, spin.tipToTool(), run.result.mean_error_mm);
}

namespace {

// The spin's part of a human summary.
std::string spinLines(const SpinCalibration& spin, const std::vector<cal::PivotSample>& samples) {
  const cal::SpinResult& r = spin.result;
  std::ostringstream s;
  s << "  spin calibration (tip offset from " << spin.tip_offset_from << ")";
  if (spin.segment.found && spin.segment.last < samples.size())
    s << ": frames " << samples[spin.segment.first].index << "-" << samples[spin.segment.last].index << " ("
      << fixed(samples[spin.segment.last].timestamp_s - samples[spin.segment.first].timestamp_s, 1) << " s)";
  s << "\n";
  if (!r.solved) {
    s << "  spin REFUSED: " << r.refusal << "\n";
    return s.str();
  }
  s << "  " << r.samples_used << " poses: turned " << fixed(r.spin_range_deg, 0) << "° about the shaft, shaft tilt "
    << fixed(r.tilt_rms_deg, 2) << "° RMS (max " << fixed(r.tilt_max_deg, 2) << "°), tip " << fixed(r.tip_rms_mm, 3)
    << " mm RMS from its mean\n"
    << "  shaft direction (sensor frame, toward the tip): " << fixed(r.axis_sensor, 4, " ") << "   1σ "
    << fixed(r.axis_sd_deg, 3) << "°   (" << fixed(r.axis_to_tip_offset_deg, 1) << "° from the tip offset)\n";
  const Eigen::Matrix4d m = spin.tipToTool();
  s << "  tip frame → sensor frame (StylusTip → Stylus), rows:\n";
  for (int i = 0; i < 3; ++i)
    s << "    " << fixed(Eigen::Vector3d(m.block<1, 3>(i, 0).transpose()), 5, " ") << "  " << fixed(m(i, 3), 3) << "\n";
  for (const auto& w : r.warnings) s << "  spin warning: " << w << "\n";
  if (r.passed()) {
    s << "  spin PASSED its gates\n";
  } else {
    for (const auto& g : r.gate_failures) s << "  spin FAILED: " << g << "\n";
  }
  return s.str();
}

}  // namespace

std::string humanSummary(const CalibrationRun& run, const cal::PivotOptions& options) {
  const cal::PivotResult& r = run.result;
  std::ostringstream s;
  s << "pivotal calibrate: " << run.tool_name << " (" << run.tool_pose_name << ", frame " << run.frame << ")\n"
    << "  source: " << run.source_description << "\n";
  if (!run.format_note.empty()) s << "  format: " << run.format_note << "\n";
  if (run.time_offset) {
    const cal::TimeOffsetResult& t = *run.time_offset;
    if (t.estimated)
      s << "  time offset of the reference: " << fixed(t.reference_time_offset_s * 1e3, 2) << " ms   1σ "
        << fixed(t.sd_s * 1e3, 2) << " ms   (added to its timestamps; pivot RMS " << fixed(t.rms_at_estimate_mm, 3)
        << " mm, " << fixed(t.rms_at_zero_mm, 3) << " mm without it; searched ±" << fixed(t.range_s * 1e3, 0)
        << " ms)\n";
    else
      s << "  time offset: not estimated\n";
  }
  s << "  poses: " << r.samples_total << " in the recording, " << r.samples_usable << " usable, " << r.samples_invalid
    << " invalid";
  if (r.samples_repeated > 0) s << ", " << r.samples_repeated << " repeating the one before (left out)";
  s << "\n";
  if (!r.solved) {
    s << "  REFUSED: " << r.refusal << "\n";
    return s.str();
  }
  s << "  method " << cal::toString(r.method) << ": " << r.samples_used << " poses used, " << r.samples_rejected
    << " rejected as outliers";
  if (r.method == cal::PivotMethod::kRobust) s << " (threshold " << fixed(r.threshold_mm, 2) << " mm)";
  s << "\n"
    << "  tip offset p (sensor frame):   " << fixed(r.tip_offset_mm, 3, " ") << " mm   1σ "
    << fixed(r.tip_offset_sd_mm, 3, " ") << "\n"
    << "  pivot point q (" << run.frame << " frame): " << fixed(r.pivot_point_mm, 3, " ") << " mm   1σ "
    << fixed(r.pivot_point_sd_mm, 3, " ") << "\n"
    << "  residual |x + R p - q|: RMS " << fixed(r.rms_error_mm, 3) << "  mean " << fixed(r.mean_error_mm, 3)
    << "  max " << fixed(r.max_error_mm, 3) << " mm   (gate: RMS <= " << fixed(options.max_rms_mm, 2) << " mm)\n"
    << "  rotation coverage per direction of p: " << fixed(r.coverage_deg(0), 0) << "° " << fixed(r.coverage_deg(1), 0)
    << "° " << fixed(r.coverage_deg(2), 0) << "°   (advice: ±" << fixed(options.advised_span_deg / 2, 0)
    << "° each way = " << fixed(options.advised_span_deg, 0) << "°; gate: >= " << fixed(options.min_coverage_deg, 0)
    << "°)\n"
    << "  largest rotation between two poses: " << fixed(r.rotation_span_deg, 1) << "°\n"
    << "  condition number cond(X): " << fixed(r.condition_number, 2)
    << "   (cond(XᵀX) = " << fixed(r.condition_number * r.condition_number, 1) << ")\n";
  if (r.slip.chunks > 0)
    s << "  slip check: " << r.slip.chunks << " time-ordered chunks, largest pivot shift "
      << fixed(r.slip.max_shift_mm, 3) << " mm" << (r.slip.slipped ? "  SLIP" : "") << "\n";
  for (const auto& w : r.warnings) s << "  warning: " << w << "\n";
  for (const auto& w : run.source_warnings) s << "  warning: " << w << "\n";
  if (r.passed()) {
    s << "  PASSED all quality gates\n";
  } else {
    for (const auto& g : r.gate_failures) s << "  FAILED: " << g << "\n";
  }
  if (run.spin.requested) s << spinLines(run.spin, run.samples);
  return s.str();
}

void writeCalibrationOutput(const CalibrationRun& run, const std::string& path) {
  const std::string ext = io::outputExtension(path);
  if (ext == ".json") {
    io::writeFileAtomic(path, toolJson(run));
  } else if (ext == ".xml") {
    io::writeFileAtomic(path, plusXml(run));
  } else {
    io::throwInputError(path, 0, "unknown output type '" + ext + "': use .json (tool file) or .xml (PLUS)");
  }
}

namespace {

json spinOnlyShaft(const SpinRun& run) { return shaftObject(run.spin, run.samples, run.source_description); }

}  // namespace

void writeSpinOutput(const SpinRun& run, const std::string& path) {
  const std::string ext = io::outputExtension(path);
  if (ext == ".xml") {
    io::writeFileAtomic(path, plusTransformXml(run.tool_name, run.spin.tipToTool(), run.tool_mean_error_mm));
  } else if (ext == ".json") {
    if (!run.tool_file_is_json)
      io::throwInputError(path, 0,
                          "a tool.json output needs a tool.json --tool-file (" + run.tool_file +
                              " is a PLUS XML): write the shaft as .xml");
    // The tool file's own keys, in its order, with the shaft's set.
    json j = json::parse(run.tool_file_text);
    j["shaft"] = spinOnlyShaft(run);
    j["tip_to_tool"] = io::rowsJson(run.spin.tipToTool());
    io::writeFileAtomic(path, io::dumpJson(j, 2) + "\n");
  } else {
    io::throwInputError(path, 0, "unknown output type '" + ext + "': use .json (tool file) or .xml (PLUS)");
  }
}

void writeSpinReportJson(const SpinRun& run, const std::string& path) {
  json j;
  j["tool"] = run.tool_name;
  j["tool_pose"] = run.tool_pose_name;
  j["frame"] = run.frame;
  j["method"] = "spin";
  j["tool_file"] = run.tool_file;
  j["tip_offset_mm"] = io::vectorJson(run.spin.tip_offset_mm);
  j["shaft"] = spinOnlyShaft(run);
  if (run.spin.result.solved) j["tip_to_tool"] = io::rowsJson(run.spin.tipToTool());
  j["warnings"] = run.source_warnings;
  j["source"] = run.source_description;
  j["pivotal_version"] = version();
  j["git_revision"] = gitRevision();
  json rows = json::array();
  const cal::SpinResult& r = run.spin.result;
  for (std::size_t i = 0; i < run.samples.size(); ++i) {
    const auto at = [](const std::vector<double>& v, std::size_t k) {
      return k < v.size() ? io::finiteOrNull(v[k]) : json(nullptr);
    };
    rows.push_back({{"index", run.samples[i].index},
                    {"timestamp_s", io::finiteOrNull(run.samples[i].timestamp_s)},
                    {"tilt_deg", at(r.tilt_deg, i)},
                    {"spin_deg", at(r.spin_deg, i)},
                    {"status", i < r.status.size() ? toString(r.status[i]) : "unknown"}});
  }
  j["samples"] = rows;
  io::writeFileAtomic(path, io::dumpJson(j, 2) + "\n");
}

std::string spinSummary(const SpinRun& run) {
  std::ostringstream s;
  s << "pivotal calibrate --method spin: " << run.tool_name << " (" << run.tool_pose_name << ", frame " << run.frame
    << ")\n"
    << "  source: " << run.source_description << "\n";
  if (!run.format_note.empty()) s << "  format: " << run.format_note << "\n";
  s << "  poses: " << run.spin.result.samples_total << " in the recording\n"
    << "  tip offset p (from " << run.tool_file << "): " << fixed(run.spin.tip_offset_mm, 3, " ") << " mm\n";
  for (const auto& w : run.source_warnings) s << "  warning: " << w << "\n";
  s << spinLines(run.spin, run.samples);
  return s.str();
}

}  // namespace pivotal::pipeline
