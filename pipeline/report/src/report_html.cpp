// report.html of a subject, from its results in memory, and the study's
// index.html. Section and figure ids are stable (the browser test checks
// them): warnings, stages, calibration, fig-cal-residuals, fig-cal-histogram,
// fig-cal-coverage, cal-tip-offset, landmarks-<session>,
// fig-landmarks-<session>, sweep-<session>, registration-<session>,
// fig-distance-histogram-<session>, fig-views-<session>, transform-<session>,
// provenance.
#include "pivotal/report/report_html.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <sstream>

#include "pivotal/cal/numbers.h"
#include "pivotal/io/mesh_io.h"
#include "pivotal/register/transform_sd.h"
#include "report_svg.h"

namespace pivotal::pipeline {
namespace {

using svg::escape;

// A table cell: the number, or a dash where there is none.
std::string f(double v, int digits = 3) { return std::isfinite(v) ? fixed(v, digits) : "–"; }

std::string triple(const Eigen::Vector3d& v, int digits = 3) {
  return f(v.x(), digits) + ", " + f(v.y(), digits) + ", " + f(v.z(), digits);
}

const double kNone = std::nan("");

const char* kStyle = R"CSS(
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:24px auto;max-width:1120px;color:#1b1f24;line-height:1.4}
h1{font-size:24px;margin:0 0 4px} h2{font-size:19px;border-bottom:1px solid #d0d7de;padding-bottom:4px;margin-top:32px}
h3{font-size:15px;margin:18px 0 6px} .meta{color:#57606a;font-size:13px}
table{border-collapse:collapse;font-size:13px;margin:6px 0} th,td{border:1px solid #d0d7de;padding:3px 8px;text-align:left}
th{background:#f6f8fa;cursor:pointer} td.n{text-align:right;font-variant-numeric:tabular-nums}
.status-ok,.status-complete,.status-skipped{color:#1a7f37;font-weight:600} .status-failed,.status-interrupted{color:#bf8700;font-weight:600}
.status-error{color:#cf222e;font-weight:600} .status-not_run{color:#57606a}
#warnings{background:#fff8c5;border:1px solid #d4a72c;border-radius:6px;padding:8px 16px}
#warnings.none{background:#dafbe1;border-color:#4ac26b}
svg.figure{background:#fff;border:1px solid #d0d7de;border-radius:4px;margin:4px 8px 4px 0;font-size:11px}
svg .axes line{stroke:#57606a} svg line.grid{stroke:#eaeef2} svg text{fill:#1b1f24}
svg circle.in,svg rect.in{fill:#0969da} svg circle.out,svg rect.out{fill:#cf222e}
svg rect.ttre{fill:#ff8182} svg rect.unc{fill:#8250df} svg rect.res{fill:#0969da} svg rect.loo{fill:#bf8700} svg rect.tre{fill:#1a7f37} svg rect.true{fill:#cf222e}
svg line.limit{stroke:#cf222e;stroke-dasharray:4 3} svg text.limit-label{fill:#cf222e}
svg path.in{fill:#0969da} svg path.out{fill:#cf222e}
#headline{border:1px solid #d0d7de;border-radius:6px;padding:4px 16px 10px} #headline td.n{font-size:15px}
.verdict-pass{color:#1a7f37;font-weight:700} .verdict-fail{color:#cf222e;font-weight:700}
.verdict-incomplete{color:#bf8700;font-weight:700} .verdict-no-goals{color:#57606a}
td.worst{background:#ffebe9;font-weight:600}
svg .mesh rect{fill:#d0d7de} svg rect.frame{fill:none;stroke:#d0d7de}
.figs{display:flex;flex-wrap:wrap} .truth{color:#cf222e} code{font-size:12px}
)CSS";

const char* kScript = R"JS(
(function(){
  document.body.setAttribute('data-report-script','ok');
  var tables=document.querySelectorAll('table.sortable');
  for(var t=0;t<tables.length;t++){(function(table){
    var heads=table.querySelectorAll('th');
    for(var i=0;i<heads.length;i++){(function(col){
      heads[col].addEventListener('click',function(){
        var body=table.tBodies[0]; var rows=Array.prototype.slice.call(body.rows);
        var asc=table.getAttribute('data-sort')!==String(col); table.setAttribute('data-sort',asc?String(col):'');
        rows.sort(function(a,b){var x=a.cells[col].textContent,y=b.cells[col].textContent;
          var nx=parseFloat(x),ny=parseFloat(y); var c=(isNaN(nx)||isNaN(ny))?x.localeCompare(y):nx-ny; return asc?c:-c;});
        for(var r=0;r<rows.length;r++) body.appendChild(rows[r]);
      });})(i);}
  })(tables[t]);}
})();
)JS";

std::string page(const std::string& title, const std::string& body) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + escape(title) +
         "</title><style>" + kStyle + "</style></head><body>\n" + body + "<script>" + kScript +
         "</script></body></html>\n";
}

std::string statusSpan(const std::string& s) {
  return "<span class=\"status-" + escape(s) + "\">" + escape(s) + "</span>";
}

struct Context {
  const SubjectReport& report;
  std::vector<std::pair<std::string, std::string>> warnings;  // where, what
  /// The comparison with the truth of a session, or null.
  [[nodiscard]] const SessionTruth* truth(const std::string& session) const {
    return report.truth != nullptr ? report.truth->session(session) : nullptr;
  }
};

void addWarnings(Context& c, const std::string& where, const std::vector<std::string>& list) {
  for (const auto& w : list) c.warnings.emplace_back(where, w);
}

std::string calibrationSection(Context& c) {
  const CalibrationRun* run = c.report.results.calibration;
  if (run == nullptr) return {};
  const cal::PivotResult& r = run->result;
  addWarnings(c, "calibration", r.gate_failures);
  addWarnings(c, "calibration", r.warnings);
  addWarnings(c, "calibration", run->source_warnings);
  std::ostringstream o;
  o << "<section id=\"calibration\"><h2>Calibration of the pointer</h2>";
  o << "<p class=\"meta\">" << escape(run->source_description) << " — method " << escape(cal::toString(r.method))
    << ", " << r.samples_used << " of " << r.samples_total << " samples used, " << r.samples_rejected
    << " rejected as outliers, " << r.samples_invalid << " without a usable pose. "
    << (r.passed() ? "All quality gates passed." : "<b>A quality gate failed.</b>") << "</p>";
  if (!r.solved) o << "<p><b>Calibration refused:</b> " << escape(r.refusal) << "</p>";
  const CalibrationTruth* truth =
      c.report.truth != nullptr && c.report.truth->calibration ? &*c.report.truth->calibration : nullptr;
  const bool has_truth = truth != nullptr && truth->available;
  o << "<table id=\"cal-tip-offset\"><thead><tr><th>figure</th><th>estimate</th><th>1σ (per axis)</th>"
    << (has_truth ? "<th class=\"truth\">true error</th>" : "") << "</tr></thead><tbody>";
  // A refused calibration has no estimate: its zeros are never shown as one.
  const auto solved = [&r](const std::string& figure) { return r.solved ? figure : std::string("— (refused)"); };
  o << "<tr><td>tip offset p (sensor frame) [mm]</td><td>" << solved(triple(r.tip_offset_mm)) << "</td><td>"
    << solved(triple(r.tip_offset_sd_mm)) << "</td>"
    << (has_truth ? "<td class=\"n truth\">" + f(truth->tip_offset_error_mm) + " mm</td>" : "") << "</tr>";
  o << "<tr><td>pivot point q [mm]</td><td>" << solved(triple(r.pivot_point_mm)) << "</td><td>"
    << solved(triple(r.pivot_point_sd_mm)) << "</td>"
    << (has_truth ? "<td class=\"n truth\">" + f(truth->pivot_point_error_mm) + " mm</td>" : "") << "</tr>";
  o << "<tr><td>residual RMS / mean / max [mm]</td><td>"
    << solved(f(r.rms_error_mm) + " / " + f(r.mean_error_mm) + " / " + f(r.max_error_mm)) << "</td><td></td>"
    << (has_truth ? "<td></td>" : "") << "</tr>";
  o << "<tr><td>coverage per direction [deg]</td><td>" << triple(r.coverage_deg, 1) << "</td><td></td>"
    << (has_truth ? "<td></td>" : "") << "</tr>";
  if (run->spin.requested) {
    // The spin calibration's shaft (the tip frame's +Z), or why there is none.
    const cal::SpinResult& sp = run->spin.result;
    addWarnings(c, "spin calibration", sp.gate_failures);
    addWarnings(c, "spin calibration", sp.warnings);
    if (!sp.solved) c.warnings.emplace_back("spin calibration", "refused: " + sp.refusal);
    o << "<tr id=\"cal-shaft\"><td>shaft direction (sensor frame, toward the tip)</td><td>"
      << (sp.solved ? triple(sp.axis_sensor, 4) + " (turned " + f(sp.spin_range_deg, 0) + "°, wobble " +
                          f(sp.tilt_rms_deg, 2) + "° RMS)"
                    : std::string("— (refused)"))
      << "</td><td>" << (sp.solved ? f(sp.axis_sd_deg, 3) + "°" : std::string()) << "</td>"
      << (has_truth ? "<td></td>" : "") << "</tr>";
  }
  if (has_truth)
    o << "<tr><td>outliers in the recording (simulated)</td><td>" << truth->outliers_rejected << " of "
      << truth->outliers_true << " rejected; " << truth->inliers_rejected
      << " good samples rejected</td><td></td><td></td></tr>";
  o << "</tbody></table>";
  // Residuals over time, inliers and outliers.
  std::vector<svg::Dot> dots;
  std::vector<double> res;
  std::vector<std::string> cls;
  double t0 = kNone;
  for (std::size_t i = 0; i < run->samples.size(); ++i) {
    const double e = i < r.residual_mm.size() ? r.residual_mm[i] : kNone;
    if (!std::isfinite(e)) continue;
    const double ts = run->samples[i].timestamp_s;
    const double t = std::isfinite(ts) ? ts : 0.0;  // a sample without a time sits at 0
    if (!std::isfinite(t0)) t0 = t;
    const bool in = i < r.inlier.size() && r.inlier[i] != 0;
    dots.push_back(
        {t - t0, e, in ? "in" : "out",
         "sample " + std::to_string(run->samples[i].index) + ": " + f(e) + " mm" + (in ? "" : " (outlier)")});
    res.push_back(e);
    cls.push_back(in ? "in" : "out");
  }
  o << "<h3>Residual of each sample over time (blue: used; red: rejected as outlier)</h3><div class=\"figs\">";
  o << svg::scatter("fig-cal-residuals", dots, "time since first sample [s]", "residual [mm]", r.threshold_mm,
                    "inlier threshold");
  o << svg::histogram("fig-cal-histogram", res, cls, 30, "residual [mm]", false);
  o << "</div><h3>Rotation coverage: how well each direction of the tip offset was observed</h3>";
  const std::vector<double> cov{r.coverage_deg.x(), r.coverage_deg.y(), r.coverage_deg.z()};
  o << svg::bars("fig-cal-coverage", {"least", "middle", "most"}, {{"coverage", "in", cov}}, "coverage [deg]", 90.0,
                 "advice: ±45° each way (reads 90°)");
  o << "<p class=\"meta\">Coverage is the full span of a uniform tilt with the same spread of rotation seen by that "
       "direction; pivoting about ±45° each way reads about 90°. Rotation about the shaft is not needed.</p></section>";
  return o.str();
}

// The first element of `list` whose `key` is `label`, or null.
template <typename T, typename Key>
const T* firstWith(const std::vector<T>& list, Key key, const std::string& label) {
  for (const T& e : list)
    if (e.*key == label) return &e;
  return nullptr;
}

std::string landmarkSection(Context& c, const SessionResults& s) {
  if (s.digitized == nullptr) return {};
  const DigitizeRun& run = *s.digitized;
  const std::string& name = s.name;
  addWarnings(c, name, run.warnings);
  const SessionTruth* truth = c.truth(name);
  std::ostringstream o;
  o << "<section id=\"landmarks-" << escape(name) << "\" class=\"landmarks\"><h2>Landmarks: " << escape(name)
    << "</h2><p class=\"meta\">" << escape(run.source_description) << " — points in the frame of " << escape(run.frame)
    << "</p>";
  const RegisterRun* reg = s.registration;
  static const std::vector<LandmarkResidual> kNoResiduals;
  static const std::vector<TargetTre> kNoTre;
  static const std::vector<LandmarkTruth> kNoTruth;
  static const std::vector<TargetTruth> kNoTrueTre;
  const bool fitted = reg != nullptr && reg->landmarks;
  const auto& per = fitted ? reg->landmarks->per_landmark : kNoResiduals;
  const auto& tre = fitted ? reg->landmarks->predicted_tre : kNoTre;
  const auto& true_points = truth != nullptr && truth->landmarks ? truth->landmarks->landmarks : kNoTruth;
  const auto& true_tre = truth != nullptr && truth->registration ? truth->registration->true_tre : kNoTrueTre;
  std::vector<std::string> labels;
  std::vector<double> unc, resid, loo, ptre, terr, ttre;
  o << "<table class=\"sortable\"><thead><tr><th>label</th><th>position [mm]</th><th>spread RMS [mm]</th>"
       "<th>1σ [mm]</th><th class=\"truth\">true error of the point [mm]</th><th>residual [mm]</th>"
       "<th>leave-one-out [mm]</th><th>predicted TRE [mm]</th><th class=\"truth\">true TRE "
       "[mm]</th></tr></thead><tbody>";
  const std::vector<Landmark>& found = run.landmarks.landmarks;
  // The label each landmark was registered under (its model partner's when
  // paired by geometry) and whether --exclude-outliers dropped it.
  const bool paired = reg != nullptr && reg->paired_as.size() == found.size();
  for (std::size_t i = 0; i < found.size(); ++i) {
    const Landmark& l = found[i];
    const std::string& label = paired ? reg->paired_as[i] : l.label;
    bool excluded = false;
    if (reg != nullptr)
      for (const LandmarkExclusion& e : reg->excluded) excluded = excluded || e.label == label;
    std::string shown = escape(l.label);
    if (label != l.label) shown += " → " + escape(label);
    if (excluded) shown += " <b>(excluded)</b>";
    const LandmarkResidual* p = firstWith(per, &LandmarkResidual::label, label);
    const TargetTre* t = firstWith(tre, &TargetTre::target, label);
    const LandmarkTruth* te = firstWith(true_points, &LandmarkTruth::label, label);
    const TargetTruth* tt = firstWith(true_tre, &TargetTruth::target, label);
    labels.push_back(label);
    unc.push_back(l.uncertainty_mm);
    resid.push_back(p != nullptr ? p->residual_mm : kNone);
    loo.push_back(p != nullptr ? p->loo_error_mm : kNone);
    ptre.push_back(t != nullptr ? t->tre_mm : kNone);
    terr.push_back(te != nullptr ? te->error_mm : kNone);
    ttre.push_back(tt != nullptr ? tt->true_error_mm : kNone);
    o << "<tr><td>" << shown << "</td><td>" << triple(l.position_mm, 2) << "</td><td class=\"n\">" << f(l.spread_rms_mm)
      << "</td><td class=\"n\">" << f(unc.back()) << "</td><td class=\"n truth\">" << f(terr.back())
      << "</td><td class=\"n\">" << f(resid.back()) << "</td><td class=\"n\">" << f(loo.back())
      << "</td><td class=\"n\">" << f(ptre.back()) << "</td><td class=\"n truth\">" << f(ttre.back()) << "</td></tr>";
  }
  o << "</tbody></table>";
  std::vector<svg::Series> series{{"1σ", "unc", unc}};
  if (truth != nullptr) series.push_back({"true err.", "true", terr});
  if (reg != nullptr) {
    series.push_back({"residual", "res", resid});
    series.push_back({"LOO", "loo", loo});
    series.push_back({"pred. TRE", "tre", ptre});
    if (!true_tre.empty()) series.push_back({"true TRE", "ttre", ttre});
  }
  o << svg::bars("fig-landmarks-" + name, labels, series, "mm");
  for (const RejectedDwell& d : run.landmarks.rejected)
    c.warnings.emplace_back(name, "a pause of the pointer at frames " + std::to_string(d.frame_first) + "–" +
                                      std::to_string(d.frame_last) + " was not taken as a landmark: " + d.reason);
  o << "</section>";
  return o.str();
}

std::string sweepSection(Context& c, const SessionResults& s) {
  if (s.digitized == nullptr) return {};
  const DigitizeRun& run = *s.digitized;
  const SweepResult& w = run.sweep;
  const std::string& name = s.name;
  addWarnings(c, name, run.warnings);
  const SessionTruth* truth = c.truth(name);
  std::ostringstream o;
  o << "<section id=\"sweep-" << escape(name) << "\" class=\"sweep\"><h2>Surface sweep: " << escape(name)
    << "</h2><p class=\"meta\">" << escape(run.source_description) << " — " << w.points.size()
    << " points kept in the frame of " << escape(run.frame) << "; dropped: " << w.dropped_spacing << " too close, "
    << w.dropped_speed << " too fast, " << w.dropped_dwell << " while pausing. Tip speed RMS " << f(w.speed_rms_mm_s, 1)
    << " mm/s.</p>";
  if (truth != nullptr && truth->sweep)
    o << "<p class=\"truth\">True error of the digitized points (simulation): RMS " << f(truth->sweep->rms_error_mm)
      << " mm, 95% below " << f(truth->sweep->p95_error_mm) << " mm, max " << f(truth->sweep->max_error_mm)
      << " mm over " << truth->sweep->points_compared << " points.</p>";
  o << "</section>";
  return o.str();
}

// How the landmarks were paired (by label, checked against the geometry, or
// by geometry with the runner-up and the gap), what --exclude-outliers
// dropped, and the digitized landmarks that look like one divot touched twice.
std::string landmarkPairingParagraphs(const RegisterRun& reg) {
  std::ostringstream o;
  if (reg.match && reg.assignment == "geometry") {
    const LandmarkMatch& m = *reg.match;
    o << "<p class=\"pairing\">Landmarks paired by geometry (<code>match: auto</code>): " << m.best.pairs.size()
      << " pairs, RMS " << f(m.best.rms_mm) << " mm";
    if (!m.second)
      o << "; no other assignment fits";
    else if (m.second->pairs.size() < m.best.pairs.size())
      o << "; the next best assignment pairs only " << m.second->pairs.size();
    else
      o << "; the next best fits " << f(m.gap_mm) << " mm RMS worse";
    o << ". Unpaired: " << m.unmatched_digitized.size() << " digitized, " << m.unmatched_model.size() << " model.</p>";
  } else if (reg.labels_agree) {
    o << "<p class=\"pairing\">Landmarks paired by label; the geometry "
      << (*reg.labels_agree ? "agrees with every label" : "<b>disagrees with some labels</b> (see the warnings)")
      << ".</p>";
  }
  if (reg.landmarks_all && reg.landmarks) {
    o << "<p class=\"excluded\">Excluded as outliers (<code>exclude_outliers</code>):";
    for (const LandmarkExclusion& e : reg.excluded)
      o << " " << escape(e.label) << " (leave-one-out " << f(e.loo_error_mm) << " mm)";
    o << ". FRE RMS with every landmark " << f(reg.landmarks_all->fre_rms_mm) << " mm, without "
      << f(reg.landmarks->fre_rms_mm) << " mm; the transform above is the one without.</p>";
  }
  if (!reg.duplicates.empty()) {
    o << "<p class=\"duplicates\">Probably one divot touched twice (closer than " << f(reg.duplicate_distance_mm)
      << " mm):";
    for (const RegisterRun::Duplicate& d : reg.duplicates)
      o << " " << escape(d.first) << " and " << escape(d.second) << " (" << f(d.distance_mm) << " mm)";
    o << ".</p>";
  }
  return o.str();
}

std::string registrationSection(Context& c, const SessionResults& s) {
  if (s.registration == nullptr) return {};
  const RegisterRun& reg = *s.registration;
  const std::string& name = s.name;
  addWarnings(c, name + " registration", reg.warnings);
  const SessionTruth* session_truth = c.truth(name);
  const RegistrationTruth* truth =
      session_truth != nullptr && session_truth->registration ? &*session_truth->registration : nullptr;
  std::ostringstream o;
  o << "<section id=\"registration-" << escape(name)
    << "\" class=\"registration\"><h2>Registration to the model: " << escape(name) << "</h2><p class=\"meta\">method "
    << escape(reg.method) << "</p>";
  o << "<table id=\"transform-" << escape(name)
    << "\"><thead><tr><th colspan=\"4\">model_from_reference</th></tr></thead><tbody>";
  if (reg.solved) {  // a refused registration has no transform
    for (int i = 0; i < 4; ++i) {
      o << "<tr>";
      for (int j = 0; j < 4; ++j) o << "<td class=\"n\">" << f(reg.model_from_reference(i, j), 4) << "</td>";
      o << "</tr>";
    }
  }
  o << "</tbody></table>";
  if (reg.solved) {
    const TransformSd sd = transformSd(reg);
    o << "<p>Uncertainty (1σ): rotation " << triple(sd.rotation_deg, 3) << " deg, translation "
      << triple(sd.translation_mm, 3) << " mm.</p>";
  }
  if (truth != nullptr)
    o << "<p class=\"truth\">True error of the transform (simulation): rotation " << f(truth->rotation_error_deg)
      << " deg, translation " << f(truth->translation_error_mm) << " mm"
      << (truth->true_tre_rms_mm ? "; true target error RMS " + f(*truth->true_tre_rms_mm) + " mm at the true landmarks"
                                 : std::string())
      << ".</p>";
  if (reg.landmarks)
    o << "<p>Landmark fit: FRE RMS " << f(reg.landmarks->fre_rms_mm) << " mm, FLE used " << f(reg.landmarks->fle_mm)
      << " mm.</p>";
  o << landmarkPairingParagraphs(reg);
  if (reg.surface) {
    const SurfaceRegistrationResult& surf = *reg.surface;
    o << "<table><thead><tr><th>surface fit</th><th>value</th></tr></thead><tbody>";
    o << "<tr><td>converged</td><td>" << (surf.converged ? "yes" : "<b>no</b>") << " (" << surf.iterations
      << " iterations)</td></tr>";
    o << "<tr><td>points used / inlier fraction</td><td>" << surf.points_used << " / " << f(surf.inlier_fraction, 3)
      << "</td></tr>";
    o << "<tr><td>distance RMS / mean / median / p95 / max [mm]</td><td>" << f(surf.rms_mm) << " / " << f(surf.mean_mm)
      << " / " << f(surf.median_mm) << " / " << f(surf.p95_mm) << " / " << f(surf.max_mm) << "</td></tr>";
    o << "<tr><td>signed mean [mm]</td><td>" << f(surf.signed_mean_mm) << "</td></tr>";
    o << "<tr><td>weak directions</td><td>";
    if (surf.weak_directions.empty()) o << "none";
    for (const auto& w : surf.weak_directions) o << escape(w) << "<br>";
    o << "</td></tr></tbody></table>";
    // The registered sweep with its signed distances (none when refused).
    std::vector<Eigen::Vector3d> pts;
    std::vector<double> dist;
    for (const io::CloudPoint& p : reg.registered_sweep) {
      pts.push_back(storedPosition(p));
      dist.push_back(static_cast<double>(p.distance_mm));
    }
    bool any = false;
    for (double d : dist) any = any || std::isfinite(d);
    // Used by the fit (blue) or not (red), per point, where the fit says.
    std::vector<std::string> used;
    if (surf.inlier.size() == dist.size())
      for (const char in : surf.inlier) used.emplace_back(in != 0 ? "in" : "out");
    o << "<h3>Signed distance of each point to the mesh (blue: used by the fit; red: not used)</h3><div "
         "class=\"figs\">";
    if (any)
      o << svg::histogram("fig-distance-histogram-" + name, dist, used, 40, "signed distance to the mesh [mm]", true);
    else
      o << "<p class=\"meta\">Per-point distances were not written; the histogram needs them.</p>";
    o << "</div>";
    io::Mesh mesh;
    if (!s.mesh.empty()) {
      io::MeshReadOptions mo;
      mo.units = s.mesh_units;
      mesh = io::readMesh(s.mesh, mo);
    }
    const double range = std::max(0.5, 2.0 * (std::isfinite(surf.p95_mm) ? surf.p95_mm : 1.0));
    o << "<h3>Registered sweep on the model, coloured by signed distance</h3>"
      << svg::views("fig-views-" + name, mesh.vertices, mesh.triangles, pts, dist, range);
  }
  o << "</section>";
  return o.str();
}

std::string verdictSpan(const Headline& h) {
  std::string cls = h.verdict;
  for (char& ch : cls)
    if (ch == ' ') ch = '-';
  return "<span class=\"verdict-" + escape(cls) + "\">" + escape(h.verdict) + "</span>";
}

// The headline: the accuracy at the targets, the calibration's tip 1σ and
// RMS, and the verdict against the study's goals, before anything else.
std::string headlineSection(const Headline& h, const StudyGoals& goals) {
  std::ostringstream o;
  const auto goal = [](double g) { return g > 0.0 ? "≤ " + f(g) + " mm" : std::string("—"); };
  const auto meets = [](double g, double v) {
    if (g <= 0.0) return std::string("<td>no goal</td>");
    if (!std::isfinite(v)) return std::string("<td class=\"verdict-incomplete\">not known</td>");
    return std::string(v <= g ? "<td class=\"verdict-pass\">meets</td>" : "<td class=\"verdict-fail\">misses</td>");
  };
  o << "<section id=\"headline\"><h2>The answer</h2><p id=\"headline-verdict\">Verdict against the study's goals: "
    << verdictSpan(h);
  if (!h.reason.empty()) o << " — " << escape(h.reason);
  if (!goals.any()) o << " (set them under <code>goals</code> in the config)";
  o << "</p><table id=\"headline-figures\"><thead><tr><th>figure</th><th>value</th><th>goal</th><th>verdict</th></tr>"
       "</thead><tbody>";
  o << "<tr id=\"headline-tre\"><td>predicted TRE at the targets, worst (RMS; 95 % radius)"
    << (h.tre_where.empty() ? "" : "<br><span class=\"meta\">" + escape(h.tre_where) + "</span>")
    << "</td><td class=\"n\">" << f(h.tre_mm) << " mm; 95 % ≤ " << f(h.tre95_mm) << " mm</td><td>" << goal(goals.tre_mm)
    << "</td>" << meets(goals.tre_mm, h.tre_mm) << "</tr>";
  if (std::isfinite(h.true_tre_mm))
    o << "<tr id=\"headline-true-tre\" class=\"truth\"><td>true target error RMS (simulation)</td><td class=\"n\">"
      << f(h.true_tre_mm) << " mm</td><td>—</td><td>—</td></tr>";
  o << "<tr id=\"headline-tip\"><td>calibration: tip offset 1σ (length of the per-axis 1σ)</td><td class=\"n\">"
    << f(h.tip_sd_mm) << " mm</td><td>" << goal(goals.tip_sd_mm) << "</td>" << meets(goals.tip_sd_mm, h.tip_sd_mm)
    << "</tr>";
  o << "<tr id=\"headline-rms\"><td>calibration: residual RMS</td><td class=\"n\">" << f(h.calibration_rms_mm)
    << " mm</td><td>" << goal(goals.calibration_rms_mm) << "</td>"
    << meets(goals.calibration_rms_mm, h.calibration_rms_mm)
    << "</tr></tbody></table><p class=\"meta\">Targets: each registration's own (its <code>targets</code>; "
       "else the model landmarks of a landmark registration, the mesh's centroid and bounding-box corners of a surface "
       "one). The 95 % radius is 1.614 × RMS (a 3D error with equal spread along each axis).</p></section>\n";
  return o.str();
}

}  // namespace

std::string StudySubject::statusText() const {
  if (!ran) return "not run";
  return status ? toString(*status) : "unknown";
}

std::string subjectReportHtml(const SubjectReport& report) {
  Context c{report, {}};
  const Provenance& prov = report.provenance;
  std::ostringstream body;
  std::string sections = calibrationSection(c);
  for (const SessionResults& s : report.results.sessions) {
    sections += s.mode == DigitizeMode::kLandmarks ? landmarkSection(c, s) : sweepSection(c, s);
    sections += registrationSection(c, s);
  }
  for (const StageOutcome& st : report.stages)
    if (st.status != StageStatus::kOk) c.warnings.emplace_back(st.name, toString(st.status) + ": " + st.message);
  body << "<header><h1>pivotal accuracy report: " << escape(report.subject) << "</h1><p class=\"meta\">study "
       << escape(report.study) << " — " << statusSpan(toString(report.status)) << " — pivotal "
       << escape(prov.build.pivotal_version) << " (" << escape(prov.build.git_revision) << "), started "
       << escape(prov.started_utc) << "</p></header>\n";
  body << headlineSection(headlineOf(report.results, report.truth, report.goals), report.goals);
  body << "<section id=\"warnings\"" << (c.warnings.empty() ? " class=\"none\"" : "") << "><h2>Warnings</h2>";
  if (c.warnings.empty())
    body << "<p>No warnings: every stage ran and passed its checks.</p>";
  else {
    body << "<ul>";
    for (const auto& [where, what] : c.warnings)
      body << "<li><b>" << escape(where) << ":</b> " << escape(what) << "</li>";
    body << "</ul>";
  }
  body << "</section>\n<section id=\"stages\"><h2>Stages</h2><table class=\"sortable\"><thead><tr><th>stage</th>"
          "<th>status</th><th>key figures</th><th>outputs</th></tr></thead><tbody>";
  for (const StageOutcome& st : report.stages) {
    std::string outs;
    for (const std::string& p : st.outputs) outs += "<a href=\"" + escape(p) + "\">" + escape(p) + "</a> ";
    body << "<tr><td>" << escape(st.name) << "</td><td>" << statusSpan(toString(st.status)) << "</td><td>"
         << escape(st.figures) << (st.message.empty() ? "" : " — ") << escape(st.message) << "</td><td>" << outs
         << "</td></tr>";
  }
  body << "</tbody></table>";
  if (report.truth != nullptr)
    body << "<p class=\"truth\">This is simulated data with a known truth: true errors are shown in red next to the "
            "estimates. Tolerance: "
         << escape(kTruthTolerance) << " — "
         << (report.truth->all_within_tolerance ? "every estimate is consistent with the truth."
                                                : "<b>some estimate is not consistent with the truth.</b>")
         << "</p>";
  body << "</section>\n" << sections;
  body << "<section id=\"provenance\"><h2>Provenance</h2><table><thead><tr><th>input</th><th>path</th><th>bytes</th>"
          "<th>SHA-256</th></tr></thead><tbody>";
  for (const InputFile& i : prov.inputs)
    body << "<tr><td>" << escape(i.role) << "</td><td><code>" << escape(i.path) << "</code></td><td class=\"n\">"
         << i.size_bytes << "</td><td><code>" << escape(i.sha256) << "</code></td></tr>";
  body << "</tbody></table><p class=\"meta\">Libraries: ";
  for (const auto& [k, v] : prov.build.libraries) body << escape(k) << " " << escape(v) << "; ";
  body << "</p></section>\n";
  return page("pivotal report: " + report.subject, body.str());
}

namespace {

// The study's table of headline figures, each column's worst highlighted,
// and one plot of them across subjects.
std::string studyHeadlines(const StudySummary& s) {
  struct Column {
    const char* name;
    double Headline::*value;
  };
  const Column columns[] = {{"predicted TRE, worst [mm]", &Headline::tre_mm},
                            {"95 % radius [mm]", &Headline::tre95_mm},
                            {"true TRE [mm]", &Headline::true_tre_mm},
                            {"tip 1σ [mm]", &Headline::tip_sd_mm},
                            {"calibration RMS [mm]", &Headline::calibration_rms_mm}};
  std::vector<double> worst(std::size(columns), -1.0);
  for (const StudySubject& sub : s.subjects)
    if (sub.headline)
      for (std::size_t k = 0; k < std::size(columns); ++k) {
        const double v = (*sub.headline).*columns[k].value;
        if (std::isfinite(v)) worst[k] = std::max(worst[k], v);
      }
  std::ostringstream o;
  o << "<section id=\"study-headline\"><h2>Accuracy across subjects</h2><table id=\"study-figures\" "
       "class=\"sortable\"><thead><tr><th>subject</th><th>verdict</th>";
  for (const Column& c : columns) o << "<th>" << c.name << "</th>";
  o << "</tr></thead><tbody>";
  std::vector<std::string> labels;
  std::vector<double> tre, tip;
  for (const StudySubject& sub : s.subjects) {
    o << "<tr><td><a href=\"" << escape(sub.subject) << "/report.html\">" << escape(sub.subject) << "</a></td>";
    if (!sub.headline) {
      o << "<td>—</td>";
      for (std::size_t k = 0; k < std::size(columns); ++k) o << "<td class=\"n\">–</td>";
      o << "</tr>";
      continue;
    }
    const Headline& h = *sub.headline;
    o << "<td>" << verdictSpan(h) << "</td>";
    for (std::size_t k = 0; k < std::size(columns); ++k) {
      const double v = h.*columns[k].value;
      const bool is_worst = std::isfinite(v) && v == worst[k] && s.subjects.size() > 1;
      o << "<td class=\"n" << (is_worst ? " worst" : "") << "\">" << f(v) << "</td>";
    }
    o << "</tr>";
    labels.push_back(sub.subject);
    tre.push_back(h.tre_mm);
    tip.push_back(h.tip_sd_mm);
  }
  o << "</tbody></table><p class=\"meta\">Highlighted: the worst subject in each column.</p>";
  if (!labels.empty())
    o << svg::bars("fig-study-figures", labels, {{"predicted TRE", "tre", tre}, {"tip 1σ", "unc", tip}}, "mm");
  o << "</section>\n";
  return o.str();
}

}  // namespace

std::string studyIndexHtml(const StudySummary& s) {
  std::ostringstream body;
  body << "<header><h1>pivotal study: " << escape(s.study) << "</h1><p class=\"meta\">" << escape(s.config_file)
       << " — pivotal " << escape(s.build.pivotal_version) << " (" << escape(s.build.git_revision) << "), finished "
       << escape(s.finished_utc) << "</p></header>";
  body << studyHeadlines(s);
  body << "<section id=\"subjects\"><h2>Subjects</h2><table class=\"sortable\"><thead><tr><th>subject</th>"
          "<th>status</th><th>stages</th><th>report</th></tr></thead><tbody>";
  for (const StudySubject& sub : s.subjects) {
    std::string stages;
    for (const StageOutcome& st : sub.stages)
      stages += escape(st.name) + ": " + statusSpan(toString(st.status)) +
                (st.figures.empty() ? "" : " (" + escape(st.figures) + ")") + "<br>";
    body << "<tr><td>" << escape(sub.subject) << "</td><td>" << statusSpan(sub.statusText()) << "</td><td>" << stages
         << "</td><td><a href=\"" << escape(sub.subject) << "/report.html\">report</a></td></tr>";
  }
  body << "</tbody></table></section>\n";
  return page("pivotal study: " + s.study, body.str());
}

}  // namespace pivotal::pipeline
