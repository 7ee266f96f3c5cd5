// Writers of the registration stage. Key names are part of the user-facing
// contract (docs/outputs.md, "registration.json").

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "pivotal/cal/numbers.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/itk_transform.h"
#include "pivotal/io/json_util.h"
#include "pivotal/io/markups_io.h"
#include "pivotal/io/version.h"
#include "pivotal/register/register_run.h"
#include "pivotal/register/transform_sd.h"

namespace pivotal::pipeline {
namespace {

using json = nlohmann::ordered_json;

constexpr double kRadToDeg = 180.0 / kPi;

json landmarksObject(const RegisterRun& run, const LandmarkRegistrationResult& l) {
  json j;
  j["count"] = l.count;
  j["scale"] = l.scale;
  j["scale_sd"] = l.scale_sd;
  j["fre_rms_mm"] = l.fre_rms_mm;
  j["tip_radius_compensated_mm"] = run.tip_radius_compensated_mm;
  j["fre_max_mm"] = l.fre_max_mm;
  json per = json::array();
  for (const LandmarkResidual& r : l.per_landmark) {
    json p;
    p["label"] = r.label;
    p["residual_mm"] = r.residual_mm;
    p["loo_error_mm"] = io::finiteOrNull(r.loo_error_mm);
    p["loo_score"] = io::finiteOrNull(r.loo_score);
    p["loo_p_value"] = io::finiteOrNull(r.loo_p_value);
    p["flagged"] = r.flagged;
    p["digitized_mm"] = io::vectorJson(r.digitized_mm);
    p["model_mm"] = io::vectorJson(r.model_mm);
    p["registered_mm"] = io::vectorJson(r.registered_mm);
    per.push_back(p);
  }
  j["per_landmark"] = per;
  j["fle_mm"] = l.fle_mm;
  j["fle_estimated"] = l.fle_estimated;
  j["fle_ci_mm"] = json::array({io::finiteOrNull(l.fle_ci_low_mm), io::finiteOrNull(l.fle_ci_high_mm)});
  j["fle_ci_level"] = run.input.confidence_level;
  j["fle_dof"] = l.fle_dof;
  j["digitized_uncertainty_rms_mm"] = io::finiteOrNull(l.digitized_uncertainty_rms_mm);
  json tre = json::array();
  for (const TargetTre& t : l.predicted_tre) {
    json p;
    p["target"] = t.target;
    p["position_mm"] = io::vectorJson(t.position_mm);
    p["tre_mm"] = t.tre_mm;
    p["tre_with_tip_offset_mm"] = t.tre_with_tip_offset_mm;
    tre.push_back(p);
  }
  j["predicted_tre_mm"] = tre;
  j["tip_offset_tre_mm"] = l.tip_offset_tre_mm;
  j["line_spread_ratio"] = l.line_spread_ratio;
  j["collinearity_threshold"] = run.input.collinearity_threshold;
  j["matched"] = json(l.matched);
  j["unmatched_digitized"] = json(l.unmatched_digitized);
  j["unmatched_model"] = json(l.unmatched_model);
  return j;
}

json assignmentJson(const LandmarkAssignment& a, const RegisterRun& run) {
  json j;
  json pairs = json::array();
  for (const auto& [d, m] : a.pairs)
    pairs.push_back({{"digitized", d < run.digitized.size() ? run.digitized[d].label : std::to_string(d + 1)},
                     {"model", m < run.model_labels.size() ? run.model_labels[m] : std::to_string(m + 1)}});
  j["pairs"] = pairs;
  j["rms_mm"] = io::finiteOrNull(a.rms_mm);
  return j;
}

// The geometric match: the best assignment, the runner-up and the gap.
json matchingObject(const RegisterRun& run) {
  const LandmarkMatch& m = *run.match;
  json j;
  j["best"] = assignmentJson(m.best, run);
  j["second"] = m.second ? assignmentJson(*m.second, run) : json(nullptr);
  j["gap_mm"] = io::finiteOrNull(m.gap_mm);
  j["ambiguous"] = m.ambiguous;
  j["ambiguity"] = m.ambiguity;
  j["labels_agree"] = run.labels_agree ? json(*run.labels_agree) : json(nullptr);
  json ud = json::array(), um = json::array();
  for (const std::size_t d : m.unmatched_digitized) ud.push_back(run.digitized.at(d).label);
  for (const std::size_t i : m.unmatched_model) um.push_back(run.model_labels.at(i));
  j["unpaired_digitized"] = ud;
  j["unpaired_model"] = um;
  return j;
}

json surfaceObject(const RegisterRun& run) {
  const SurfaceRegistrationResult& r = *run.surface;
  json j;
  j["converged"] = r.converged;
  j["iterations"] = r.iterations;
  j["points_used"] = r.points_used;
  j["points_total"] = r.signed_distance_mm.size();
  j["inlier_fraction"] = io::finiteOrNull(r.inlier_fraction);
  j["rms_mm"] = io::finiteOrNull(r.rms_mm);
  j["mean_mm"] = io::finiteOrNull(r.mean_mm);
  j["median_mm"] = io::finiteOrNull(r.median_mm);
  j["p95_mm"] = io::finiteOrNull(r.p95_mm);
  j["max_mm"] = io::finiteOrNull(r.max_mm);
  j["signed_mean_mm"] = io::finiteOrNull(r.signed_mean_mm);
  j["robust_scale_mm"] = io::finiteOrNull(r.robust_scale_mm);
  j["residual_autocorrelation"] = io::finiteOrNull(r.residual_autocorrelation);
  j["effective_points"] = io::finiteOrNull(r.effective_points);
  j["tip_radius_mm"] = run.tip_radius_mm;
  j["weak_directions"] = json(r.weak_directions);
  json eig = json::array();
  for (int k = 0; k < 6; ++k) eig.push_back(io::finiteOrNull(r.information_eigenvalues(k)));
  j["information_eigenvalues"] = eig;
  j["init"] = r.init;
  j["kernel"] = toString(run.input.surface.kernel);
  j["trim_fraction"] = run.input.surface.trim_fraction;
  if (!r.landmark_residual_mm.empty()) {
    j["landmark_rms_mm"] = io::finiteOrNull(r.landmark_rms_mm);
    j["landmark_share_rotation"] = io::vectorJson(r.landmark_share_rotation);
    j["landmark_share_translation"] = io::vectorJson(r.landmark_share_translation);
  }
  return j;
}

io::MarkupSet registeredMarkups(const RegisterRun& run) {
  io::MarkupSet set;
  set.space = run.model_space;
  const Eigen::Matrix4d& t = run.model_from_reference;
  for (std::size_t i = 0; i < run.digitized.size(); ++i) {
    const LabeledPoint& p = run.digitized[i];
    // With --match auto, the label the geometry paired it with.
    const std::string& label = i < run.paired_as.size() ? run.paired_as[i] : p.label;
    std::string note = "pivotal: registered into the model";
    if (run.landmarks)
      for (const LandmarkResidual& r : run.landmarks->per_landmark)
        if (normalizedLabel(r.label) == normalizedLabel(label)) {
          std::ostringstream s;
          s.precision(3);
          s << "pivotal: residual " << r.residual_mm << " mm" << (r.flagged ? ", flagged by leave-one-out" : "");
          note = s.str();
        }
    set.points.push_back({label, t.topLeftCorner<3, 3>() * p.position_mm + t.block<3, 1>(0, 3), note});
  }
  return set;
}

}  // namespace

TransformSd transformSd(const RegisterRun& run) {
  TransformSd sd;
  sd.rotation_deg = run.covariance.topLeftCorner<3, 3>().diagonal().cwiseMax(0.0).cwiseSqrt() * kRadToDeg;
  sd.translation_mm = run.covariance.bottomRightCorner<3, 3>().diagonal().cwiseMax(0.0).cwiseSqrt();
  return sd;
}

std::string registrationJson(const RegisterRun& run) {
  json j;
  j["solved"] = run.solved;
  j["refusal"] = run.refusal;
  j["method"] = run.method;
  j["model_from_reference"] = run.solved ? io::rowsJson(run.model_from_reference) : json(nullptr);
  j["model_space"] = run.model_space;
  j["reference_frame"] = run.reference_frame;
  j["landmarks"] = run.landmarks ? landmarksObject(run, *run.landmarks) : json(nullptr);
  j["landmarks_all"] = run.landmarks_all ? landmarksObject(run, *run.landmarks_all) : json(nullptr);
  json excluded = json::array();
  for (const LandmarkExclusion& e : run.excluded)
    excluded.push_back({{"label", e.label},
                        {"loo_error_mm", io::finiteOrNull(e.loo_error_mm)},
                        {"loo_p_value", io::finiteOrNull(e.loo_p_value)}});
  j["excluded"] = excluded;
  j["assignment"] = run.assignment;
  j["matching"] = run.match ? matchingObject(run) : json(nullptr);
  json dup = json::array();
  for (const RegisterRun::Duplicate& d : run.duplicates)
    dup.push_back({{"first", d.first}, {"second", d.second}, {"distance_mm", d.distance_mm}});
  j["duplicates"] = dup;
  j["duplicate_distance_mm"] = io::finiteOrNull(run.duplicate_distance_mm);
  j["surface"] = run.surface ? surfaceObject(run) : json(nullptr);
  if (run.solved) {
    json sd;
    const TransformSd t = transformSd(run);
    sd["rotation_deg"] = io::vectorJson(t.rotation_deg);
    sd["translation_mm"] = io::vectorJson(t.translation_mm);
    if (run.surface) {
      // At the sweep's centroid: what the sweep measures, free of the lever
      // arm to the reference frame's origin.
      sd["centroid_mm"] = io::vectorJson(run.surface->centroid_model_mm);
      sd["translation_at_centroid_mm"] = io::vectorJson(
          run.surface->covariance_at_centroid.bottomRightCorner<3, 3>().diagonal().cwiseMax(0.0).cwiseSqrt());
    } else if (run.landmarks) {
      sd["centroid_mm"] = io::vectorJson(run.landmarks->centroid_mm);
      sd["translation_at_centroid_mm"] = io::vectorJson(run.landmarks->translation_sd_at_centroid_mm);
    }
    sd["covariance"] = io::rowsJson(run.covariance);
    j["transform_sd"] = sd;
  } else {
    j["transform_sd"] = nullptr;
  }
  j["tip_radius_mm"] = run.tip_radius_mm;
  j["init"] = run.init ? io::rowsJson(*run.init) : json(nullptr);
  j["warnings"] = json(run.warnings);
  json inputs;
  inputs["landmarks"] = run.input.landmarks;
  inputs["model_landmarks"] = run.input.model_landmarks;
  inputs["sweep"] = run.input.sweep;
  inputs["mesh"] = run.input.mesh;
  inputs["tool_file"] = run.input.tool_file;
  inputs["targets"] = run.input.targets;
  inputs["init"] = run.input.init;
  inputs["scale"] = run.input.scale;
  inputs["fle_mm"] = io::finiteOrNull(run.input.fle_mm);
  inputs["match"] = toString(run.input.match);
  inputs["exclude_outliers"] = run.input.exclude_outliers;
  j["inputs"] = inputs;
  j["pivotal_version"] = version();
  j["git_revision"] = gitRevision();
  j["created_utc"] = utcTimestamp();
  return io::dumpJson(j, 2) + "\n";
}

std::string registrationSummary(const RegisterRun& run) {
  std::ostringstream s;
  s.precision(3);
  if (!run.solved) {
    s << "registration refused: " << run.refusal << "\n";
    return s.str();
  }
  s << "registration (" << run.method << ")\n";
  if (run.landmarks) {
    const LandmarkRegistrationResult& l = *run.landmarks;
    s << "  landmarks: " << l.count << " matched, FRE " << l.fre_rms_mm << " mm RMS (max " << l.fre_max_mm << ")\n"
      << "  FLE " << l.fle_mm << " mm";
    if (l.fle_estimated)
      s << " (estimated, " << 100 * run.input.confidence_level << "% interval " << l.fle_ci_low_mm << " to "
        << l.fle_ci_high_mm << ")";
    s << "\n";
    for (const TargetTre& t : l.predicted_tre)
      s << "  predicted TRE at " << t.target << ": " << t.tre_mm << " mm (with tip offset " << t.tre_with_tip_offset_mm
        << ")\n";
    for (const LandmarkResidual& r : l.per_landmark) {
      s << "    " << r.label << ": residual " << r.residual_mm << " mm, leave-one-out ";
      if (std::isfinite(r.loo_error_mm))
        s << r.loo_error_mm << " mm" << (r.flagged ? "  <- stands out" : "");
      else
        s << "n/a";  // fewer than 4 landmarks, or the rest collinear
      s << "\n";
    }
    if (l.scale != 1.0) s << "  scale " << l.scale << "\n";
    if (run.match && run.assignment == "geometry") {
      s << "  paired by geometry: " << run.match->best.pairs.size() << " pairs, RMS " << run.match->best.rms_mm
        << " mm";
      if (run.match->second && run.match->second->pairs.size() < run.match->best.pairs.size())
        s << "; the next best assignment pairs only " << run.match->second->pairs.size();
      else if (run.match->second)
        s << "; the next best assignment fits " << run.match->gap_mm << " mm RMS worse";
      s << "\n";
    }
    if (run.landmarks_all) {
      s << "  without";
      for (const LandmarkExclusion& e : run.excluded)
        s << " " << e.label << " (leave-one-out " << e.loo_error_mm << " mm)";
      s << "; with every landmark: FRE " << run.landmarks_all->fre_rms_mm << " mm RMS\n";
    }
  }
  if (run.surface) {
    const SurfaceRegistrationResult& r = *run.surface;
    s << "  surface: " << r.points_used << " of " << r.signed_distance_mm.size() << " points used, "
      << (r.converged ? "converged" : "NOT converged") << " in " << r.iterations << " iterations (start: " << r.init
      << ")\n"
      << "  distance to the mesh: RMS " << r.rms_mm << " mm, median " << r.median_mm << ", 95% " << r.p95_mm << ", max "
      << r.max_mm << ", signed mean " << r.signed_mean_mm << "\n";
  }
  for (const auto& w : run.warnings) s << "  warning: " << w << "\n";
  return s.str();
}

void checkRegisterOutput(const std::string& path) {
  const std::string ext = io::outputExtension(path);
  if (ext == ".json" || ext == ".tfm" || ext == ".txt" || ext == ".mrk.json" || ext == ".pcd" || ext == ".ply") return;
  throw std::invalid_argument("output '" + path + "': unknown type '" + ext +
                              "' (registration .json, ITK transform .tfm/.txt, registered landmarks .mrk.json, "
                              "registered sweep .pcd/.ply)");
}

void writeRegisterOutput(const RegisterRun& run, const std::string& path) {
  checkRegisterOutput(path);
  const std::string ext = io::outputExtension(path);
  if (ext == ".json") {
    io::writeFileAtomic(path, registrationJson(run));
    return;
  }
  if (!run.solved) return;
  if (ext == ".tfm" || ext == ".txt") {
    io::writeItkTransform(path, io::slicerNodeFromModelFromReference(run.model_from_reference));
  } else if (ext == ".mrk.json") {
    io::writeMarkupsJson(path, registeredMarkups(run));
  } else if (ext == ".pcd" || ext == ".ply") {
    if (!run.surface) throw std::invalid_argument("output '" + path + "': a registered sweep needs --sweep");
    io::CloudMetadata meta = run.sweep_meta;
    meta.frame = "model (" + run.model_space + ")";
    meta.source = run.input.sweep + " registered to " + run.input.mesh;
    io::writeCloud(path, run.registered_sweep, meta);
  }
}

}  // namespace pivotal::pipeline
