#pragma once
// One description per settings struct of how its fields map onto JSON keys,
// visited by a reader (config → struct, with typed errors naming the JSON
// pointer) and by a writer (struct → JSON, for the default and resolved
// configs). Keeping both directions on one list keeps them in step.

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "pivotal/batch/run_config.h"
#include "pivotal/cal/names.h"
#include "pivotal/cal/pivot.h"
#include "pivotal/calibrate/tip_stream.h"
#include "pivotal/digitize/digitize.h"

namespace pivotal::pipeline::config {

using json = nlohmann::ordered_json;

/// "/a/b" + key, escaping per RFC 6901.
std::string childPointer(const std::string& pointer, const std::string& key);
std::string childPointer(const std::string& pointer, std::size_t index);
/// "string \"1.5 cm\"", "number 3", "an array", ... for messages.
std::string describeValue(const json& v);

struct Issues {
  std::string file;
  std::vector<ConfigIssue> list;
  void add(const std::string& pointer, const std::string& message) { list.push_back({file, pointer, message}); }
};

template <typename E>
using Choice = cal::EnumName<E>;

/// Reads the keys of one JSON object; unknown keys are reported by finish().
class Reader {
 public:
  Reader(const json& object, std::string pointer, Issues& issues);
  [[nodiscard]] bool ok() const { return object_ != nullptr; }
  [[nodiscard]] const std::string& pointer() const { return pointer_; }
  [[nodiscard]] Issues& issues() const { return issues_; }

  /// The value under `key` (marked known), or nullptr when absent.
  const json* child(const std::string& key);
  void known(const std::string& key) { known_.insert(key); }
  [[nodiscard]] std::string at(const std::string& key) const { return childPointer(pointer_, key); }

  void num(const char* key, double& out, const char* unit);
  /// A number, or null for "not given" (NaN).
  void optionalNum(const char* key, double& out, const char* unit);
  void integer(const char* key, int& out);
  void integers(const char* key, std::vector<int>& out);
  void unsignedInteger(const char* key, std::uint64_t& out);
  void flag(const char* key, bool& out);
  void text(const char* key, std::string& out);
  void texts(const char* key, std::vector<std::string>& out);
  /// A recording format's name (io::sourceFormats()).
  void sourceFormat(const char* key, io::SourceFormat& out);
  /// A unit of length's name; for an optional unit, "" is "not given".
  void lengthUnit(const char* key, io::LengthUnit& out);
  void lengthUnit(const char* key, std::optional<io::LengthUnit>& out);
  void ranges(const char* key, std::vector<std::pair<double, double>>& out, const char* unit);
  /// One of the names of `table` (a name table, pivotal/cal/names.h).
  template <typename E, typename Table>
  void choice(const char* key, E& out, const Table& table) {
    const json* v = child(key);
    if (v == nullptr) return;
    if (v->is_string())
      if (const auto value = cal::valueIn(table, v->get<std::string>())) {
        out = *value;
        return;
      }
    issues_.add(at(key),
                "expected one of " + cal::joinNames(cal::namesIn(table), ", ", ", ") + ", got " + describeValue(*v));
  }
  /// The same, or null for "not given".
  template <typename E, typename Table>
  void optionalChoice(const char* key, std::optional<E>& out, const Table& table) {
    const json* v = child(key);
    if (v == nullptr) return;
    if (v->is_null()) {
      out = std::nullopt;
      return;
    }
    if (v->is_string())
      if (const auto value = cal::valueIn(table, v->get<std::string>())) {
        out = *value;
        return;
      }
    issues_.add(at(key), "expected one of " + cal::joinNames(cal::namesIn(table), ", ", ", ") + ", or null, got " +
                             describeValue(*v));
  }
  /// A nested object: the fields of `settings`, unknown keys reported.
  template <typename S>
  void section(const char* key, S& settings) {
    if (const json* v = child(key)) {
      Reader r(*v, at(key), issues_);
      visit(r, settings);
      r.finish();
    }
  }

  /// Reports every key not asked for, with the closest known key.
  void finish();

 private:
  /// The string under `key`; nullptr when absent, or not a string (reported).
  const std::string* stringAt(const char* key);
  void unit(const char* key, std::optional<io::LengthUnit>& out, bool empty_means_none);

  const json* object_ = nullptr;
  std::string pointer_;
  Issues& issues_;
  std::set<std::string> known_;
};

/// Writes the same fields into a JSON object.
class Writer {
 public:
  json out = json::object();
  void num(const char* key, double& v, const char*) { out[key] = v; }
  void optionalNum(const char* key, double& v, const char*) { out[key] = std::isnan(v) ? json(nullptr) : json(v); }
  void integer(const char* key, int& v) { out[key] = v; }
  void integers(const char* key, std::vector<int>& v) { out[key] = v; }
  void unsignedInteger(const char* key, std::uint64_t& v) { out[key] = v; }
  void flag(const char* key, bool& v) { out[key] = v; }
  void text(const char* key, std::string& v) { out[key] = v; }
  void texts(const char* key, std::vector<std::string>& v) { out[key] = v; }
  void sourceFormat(const char* key, io::SourceFormat& v) { out[key] = io::toString(v); }
  void lengthUnit(const char* key, io::LengthUnit& v) { out[key] = io::toString(v); }
  void lengthUnit(const char* key, std::optional<io::LengthUnit>& v) { out[key] = v ? io::toString(*v) : ""; }
  void ranges(const char* key, std::vector<std::pair<double, double>>& v, const char*) {
    json a = json::array();
    for (const auto& r : v) a.push_back(json::array({r.first, r.second}));
    out[key] = a;
  }
  template <typename E, typename Table>
  void choice(const char* key, E& v, const Table& table) {
    out[key] = cal::nameIn(table, v);
  }
  template <typename E, typename Table>
  void optionalChoice(const char* key, std::optional<E>& v, const Table& table) {
    out[key] = v ? json(cal::nameIn(table, *v)) : json(nullptr);
  }
  template <typename S>
  void section(const char* key, S& settings) {
    Writer w;
    visit(w, settings);
    out[key] = w.out;
  }
};

inline constexpr Choice<LandmarkTrigger> kTriggers[] = {{LandmarkTrigger::kDwell, "dwell"},
                                                        {LandmarkTrigger::kTriggerColumn, "column"},
                                                        {LandmarkTrigger::kTimeRanges, "time_ranges"},
                                                        {LandmarkTrigger::kFrameRanges, "frame_ranges"}};
inline constexpr Choice<DigitizeMode> kModes[] = {{DigitizeMode::kLandmarks, "landmarks"},
                                                  {DigitizeMode::kSweep, "sweep"}};

/// `calibration` section: cal::PivotOptions field for field.
template <typename V>
void visit(V& v, cal::PivotOptions& o) {
  v.choice("method", o.method, cal::kPivotMethodNames);
  v.num("threshold_mm", o.threshold_mm, "mm");
  v.num("threshold_sigmas", o.threshold_sigmas, "");
  v.num("min_threshold_mm", o.min_threshold_mm, "mm");
  v.integer("hypotheses", o.hypotheses);
  v.unsignedInteger("seed", o.seed);
  v.num("orthonormal_tolerance", o.orthonormal_tolerance, "");
  v.num("max_rms_mm", o.max_rms_mm, "mm");
  v.num("min_coverage_deg", o.min_coverage_deg, "deg");
  v.integer("recommended_samples", o.recommended_samples);
  v.num("advised_span_deg", o.advised_span_deg, "deg");
  v.num("warn_coverage_deg", o.warn_coverage_deg, "deg");
  v.num("min_observable_deg", o.min_observable_deg, "deg");
  v.integer("slip_chunks", o.slip_chunks);
  v.num("slip_tolerance_mm", o.slip_tolerance_mm, "mm");
  v.flag("slip_gate", o.slip_gate);
}

/// `calibration.spin_gates`: cal::SpinOptions (the orthonormality tolerance
/// is the calibration's own).
template <typename V>
void visit(V& v, cal::SpinOptions& o) {
  v.num("min_observable_deg", o.min_observable_deg, "deg");
  v.num("min_spin_deg", o.min_spin_deg, "deg");
  v.num("warn_spin_deg", o.warn_spin_deg, "deg");
  v.num("max_tilt_rms_deg", o.max_tilt_rms_deg, "deg");
  v.num("refuse_tilt_rms_deg", o.refuse_tilt_rms_deg, "deg");
  v.num("max_tip_rms_mm", o.max_tip_rms_mm, "mm");
}

/// `pairing` section: PairingSettings.
template <typename V>
void visit(V& v, PairingSettings& p) {
  v.num("tool_time_offset_s", p.tool_time_offset_s, "s");
  v.num("reference_time_offset_s", p.reference_time_offset_s, "s");
  v.num("max_pairing_gap_s", p.max_pairing_gap_s, "s");
}

/// `landmarks` section: LandmarkSettings.
template <typename V>
void visit(V& v, LandmarkSettings& s) {
  v.choice("trigger", s.trigger, kTriggers);
  v.num("dwell_tolerance_mm", s.dwell_tolerance_mm, "mm");
  v.num("min_dwell_s", s.min_dwell_s, "s");
  v.integer("min_frames", s.min_frames);
  v.num("min_pivot_deg", s.min_pivot_deg, "deg");
  v.num("max_gap_s", s.max_gap_s, "s");
  v.num("merge_distance_mm", s.merge_distance_mm, "mm");
  v.num("max_drift_mm_s", s.max_drift_mm_s, "mm/s");
  v.num("duplicate_distance_mm", s.duplicate_distance_mm, "mm");
  v.num("outlier_factor", s.outlier_factor, "");
  v.ranges("ranges", s.ranges, "s or frame index");
  v.texts("labels", s.labels);
}

/// `sweep` section: SweepSettings.
template <typename V>
void visit(V& v, SweepSettings& s) {
  v.num("min_spacing_mm", s.min_spacing_mm, "mm");
  v.num("max_speed_mm_s", s.max_speed_mm_s, "mm/s");
  v.num("dwell_radius_mm", s.dwell_radius_mm, "mm");
  v.num("dwell_time_s", s.dwell_time_s, "s");
}

/// `source` object: io::SourceSpec (recorded sources only).
template <typename V>
void visit(V& v, io::SourceSpec& s) {
  v.text("path", s.path);
  v.sourceFormat("format", s.format);
  v.text("columns", s.columns);
  v.lengthUnit("units", s.units);
  v.text("tool_name", s.tool_name);
  v.text("tools", s.tools);
  v.integer("skip_lines", s.skip_lines);
  v.num("rate_hz", s.rate_hz, "Hz");
  v.text("missing", s.missing);
}

/// `registration.surface`: SurfaceRegistrationSettings field for field, but
/// tip_radius_mm, which the registration takes from registration.tip_radius_mm,
/// the tool file or the sweep.
template <typename V>
void visit(V& v, SurfaceRegistrationSettings& s) {
  v.integer("max_iterations", s.max_iterations);
  v.num("min_rotation_change_deg", s.min_rotation_change_deg, "deg");
  v.num("min_translation_change_mm", s.min_translation_change_mm, "mm");
  v.choice("kernel", s.kernel, kRobustKernelNames);
  v.num("kernel_width", s.kernel_width, "");
  v.num("min_scale_mm", s.min_scale_mm, "mm");
  v.num("anneal_start_mm", s.anneal_start_mm, "mm");
  v.num("anneal_factor", s.anneal_factor, "");
  v.num("trim_fraction", s.trim_fraction, "");
  v.flag("reject_boundary", s.reject_boundary);
  v.integers("levels", s.levels);
  v.integer("threads", s.threads);
  v.num("landmark_sigma_mm", s.landmark_sigma_mm, "mm");
  v.num("landmark_weight", s.landmark_weight, "");
  v.num("weak_ratio", s.weak_ratio, "");
}

/// RegisterSettings field for field, but mesh_units, which is the session's
/// own key `mesh_units`.
template <typename V>
void visit(V& v, RegisterSettings& r) {
  v.flag("scale", r.scale);
  v.optionalNum("fle_mm", r.fle_mm, "mm");
  v.num("collinearity_threshold", r.collinearity_threshold, "");
  v.num("confidence_level", r.confidence_level, "");
  v.optionalNum("tip_radius_mm", r.tip_radius_mm, "mm");
  v.flag("global_init", r.global_init);
  v.flag("joint", r.joint);
  v.optionalChoice("mesh_index", r.mesh_index, kMeshIndexBackendNames);
  v.choice("match", r.match, kLandmarkMatchModeNames);
  v.flag("exclude_outliers", r.exclude_outliers);
  v.optionalNum("duplicate_distance_mm", r.duplicate_distance_mm, "mm");
  v.section("surface", r.surface);
}

/// `registration` section of a session: its RegisterSettings, then the files
/// the config names (the runner fills in the others).
template <typename V>
void visit(V& v, RegisterInput& r) {
  visit(v, static_cast<RegisterSettings&>(r));
  v.text("targets", r.targets);
  v.text("init", r.init);
}

/// `outputs` section.
template <typename V>
void visit(V& v, OutputConfig& o) {
  v.texts("landmark_formats", o.landmark_formats);
  v.texts("sweep_formats", o.sweep_formats);
  v.flag("ascii", o.ascii);
  v.flag("plus_xml", o.plus_xml);
  v.flag("html_report", o.html_report);
}

/// `goals` section: the study's accuracy goals (0: none).
template <typename V>
void visit(V& v, StudyGoals& g) {
  v.num("tre_mm", g.tre_mm, "mm");
  v.num("tip_sd_mm", g.tip_sd_mm, "mm");
  v.num("calibration_rms_mm", g.calibration_rms_mm, "mm");
}

}  // namespace pivotal::pipeline::config
