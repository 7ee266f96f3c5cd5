// report.html of a subject, from the JSON files its stages wrote, and the
// study's index.html. Section and figure ids are stable (the browser test
// checks them): warnings, stages, calibration, fig-cal-residuals,
// fig-cal-histogram, fig-cal-coverage, cal-tip-offset, landmarks-<session>,
// fig-landmarks-<session>, sweep-<session>, registration-<session>,
// fig-distance-histogram-<session>, fig-views-<session>, transform-<session>,
// provenance.
#include "pivotal/report/report_html.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pivotal/cal/numbers.h"
#include "pivotal/io/cloud_io.h"
#include "pivotal/io/json_util.h"
#include "pivotal/io/mesh_io.h"
#include "report_svg.h"

namespace pivotal::pipeline {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;
using svg::escape;

json load(const fs::path& p) { return io::loadJsonOrNull(p); }

// A table cell: the number, or a dash where there is none.
std::string f(double v, int digits = 3) { return std::isfinite(v) ? fixed(v, digits) : "–"; }

double num(const json& j, const char* key, double fallback = std::nan("")) {
  if (!j.is_object()) return fallback;
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : fallback;
}

std::string triple(const json& a, int digits = 3) {
  if (!a.is_array() || a.size() != 3) return "–";
  return f(a[0].is_number() ? a[0].get<double>() : std::nan(""), digits) + ", " +
         f(a[1].is_number() ? a[1].get<double>() : std::nan(""), digits) + ", " +
         f(a[2].is_number() ? a[2].get<double>() : std::nan(""), digits);
}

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
  fs::path folder;
  json manifest, truth;
  std::vector<std::pair<std::string, std::string>> warnings;  // where, what
};

void addWarnings(Context& c, const std::string& where, const json& list) {
  if (!list.is_array()) return;
  for (const auto& w : list)
    if (w.is_string()) c.warnings.emplace_back(where, w.get<std::string>());
}

std::string calibrationSection(Context& c) {
  const json rep = load(c.folder / "calibration" / "report.json");
  if (!rep.is_object()) return {};
  addWarnings(c, "calibration", rep.value("gate_failures", json::array()));
  addWarnings(c, "calibration", rep.value("warnings", json::array()));
  std::ostringstream o;
  o << "<section id=\"calibration\"><h2>Calibration of the pointer</h2>";
  o << "<p class=\"meta\">" << escape(rep.value("source", "")) << " — method " << escape(rep.value("method", ""))
    << ", " << rep.value("samples_used", 0) << " of " << rep.value("samples_total", 0) << " samples used, "
    << rep.value("samples_rejected", 0) << " rejected as outliers, " << rep.value("samples_invalid", 0)
    << " without a usable pose. "
    << (rep.value("passed", false) ? "All quality gates passed." : "<b>A quality gate failed.</b>") << "</p>";
  if (!rep.value("solved", false)) o << "<p><b>Calibration refused:</b> " << escape(rep.value("refusal", "")) << "</p>";
  const json truth = c.truth.is_object() ? c.truth.value("calibration", json()) : json();
  const bool has_truth = truth.is_object() && truth.value("available", false);
  o << "<table id=\"cal-tip-offset\"><thead><tr><th>figure</th><th>estimate</th><th>1σ (per axis)</th>"
    << (has_truth ? "<th class=\"truth\">true error</th>" : "") << "</tr></thead><tbody>";
  o << "<tr><td>tip offset p (sensor frame) [mm]</td><td>" << triple(rep["tip_offset_mm"]) << "</td><td>"
    << triple(rep["tip_offset_sd_mm"]) << "</td>"
    << (has_truth ? "<td class=\"n truth\">" + f(num(truth, "tip_offset_error_mm")) + " mm</td>" : "") << "</tr>";
  o << "<tr><td>pivot point q [mm]</td><td>" << triple(rep["pivot_point_mm"]) << "</td><td>"
    << triple(rep["pivot_point_sd_mm"]) << "</td>"
    << (has_truth ? "<td class=\"n truth\">" + f(num(truth, "pivot_point_error_mm")) + " mm</td>" : "") << "</tr>";
  o << "<tr><td>residual RMS / mean / max [mm]</td><td>" << f(num(rep, "rms_error_mm")) << " / "
    << f(num(rep, "mean_error_mm")) << " / " << f(num(rep, "max_error_mm")) << "</td><td></td>"
    << (has_truth ? "<td></td>" : "") << "</tr>";
  o << "<tr><td>coverage per direction [deg]</td><td>" << triple(rep["coverage_deg"], 1) << "</td><td></td>"
    << (has_truth ? "<td></td>" : "") << "</tr>";
  if (has_truth)
    o << "<tr><td>outliers in the recording (simulated)</td><td>" << truth.value("outliers_rejected", 0) << " of "
      << truth.value("outliers_true", 0) << " rejected; " << truth.value("inliers_rejected", 0)
      << " good samples rejected</td><td></td><td></td></tr>";
  o << "</tbody></table>";
  // Residuals over time, inliers and outliers.
  std::vector<svg::Dot> dots;
  std::vector<double> res;
  std::vector<std::string> cls;
  double t0 = std::nan("");
  for (const auto& s : rep.value("samples", json::array())) {
    const double r = num(s, "residual_mm");
    if (!std::isfinite(r)) continue;
    const double t = num(s, "timestamp_s", 0.0);
    if (!std::isfinite(t0)) t0 = t;
    const bool in = s.value("inlier", false);
    dots.push_back({t - t0, r, in ? "in" : "out",
                    "sample " + std::to_string(s.value("index", 0)) + ": " + f(r) + " mm" + (in ? "" : " (outlier)")});
    res.push_back(r);
    cls.push_back(in ? "in" : "out");
  }
  o << "<h3>Residual of each sample over time (blue: used; red: rejected as outlier)</h3><div class=\"figs\">";
  o << svg::scatter("fig-cal-residuals", dots, "time since first sample [s]", "residual [mm]",
                    num(rep, "inlier_threshold_mm"), "inlier threshold");
  o << svg::histogram("fig-cal-histogram", res, cls, 30, "residual [mm]", false);
  o << "</div><h3>Rotation coverage: how well each direction of the tip offset was observed</h3>";
  std::vector<double> cov;
  for (const auto& v : rep.value("coverage_deg", json::array()))
    cov.push_back(v.is_number() ? v.get<double>() : std::nan(""));
  o << svg::bars("fig-cal-coverage", {"least", "middle", "most"}, {{"coverage", "in", cov}}, "coverage [deg]", 90.0,
                 "advice: ±45° each way (reads 90°)");
  o << "<p class=\"meta\">Coverage is the full span of a uniform tilt with the same spread of rotation seen by that "
       "direction; pivoting about ±45° each way reads about 90°. Rotation about the shaft is not needed.</p></section>";
  return o.str();
}

struct Registration {
  json reg;
  bool present = false;
};

std::string landmarkSection(Context& c, const std::string& name, const Registration& r) {
  const json rep = load(c.folder / name / "report.json");
  if (!rep.is_object()) return {};
  addWarnings(c, name, rep.value("warnings", json::array()));
  const json truth = c.truth.is_object() ? c.truth.value("sessions", json::object()).value(name, json()) : json();
  std::ostringstream o;
  o << "<section id=\"landmarks-" << escape(name) << "\" class=\"landmarks\"><h2>Landmarks: " << escape(name)
    << "</h2><p class=\"meta\">" << escape(rep.value("source", "")) << " — points in the frame of "
    << escape(rep.value("frame", "")) << "</p>";
  const json per =
      r.present ? r.reg.value("landmarks", json::object()).value("per_landmark", json::array()) : json::array();
  const json tre =
      r.present ? r.reg.value("landmarks", json::object()).value("predicted_tre_mm", json::array()) : json::array();
  auto find = [](const json& list, const char* key, const std::string& label) -> json {
    for (const auto& e : list)
      if (e.value(key, "") == label) return e;
    return json();
  };
  std::vector<std::string> labels;
  std::vector<double> unc, resid, loo, ptre, terr, ttre;
  const json true_tre = truth.is_object()
                            ? truth.value("registration", json::object()).value("true_tre_mm", json::array())
                            : json::array();
  o << "<table class=\"sortable\"><thead><tr><th>label</th><th>position [mm]</th><th>spread RMS [mm]</th>"
       "<th>1σ [mm]</th><th class=\"truth\">true error of the point [mm]</th><th>residual [mm]</th>"
       "<th>leave-one-out [mm]</th><th>predicted TRE [mm]</th><th class=\"truth\">true TRE "
       "[mm]</th></tr></thead><tbody>";
  for (const auto& l : rep.value("landmarks", json::array())) {
    const std::string label = l.value("label", "");
    const json p = find(per, "label", label), t = find(tre, "target", label);
    const json te = truth.is_object() ? find(truth.value("landmarks", json::array()), "label", label) : json();
    labels.push_back(label);
    unc.push_back(num(l, "uncertainty_mm"));
    resid.push_back(num(p, "residual_mm"));
    loo.push_back(num(p, "loo_error_mm"));
    ptre.push_back(num(t, "tre_mm"));
    terr.push_back(num(te, "error_mm"));
    ttre.push_back(num(find(true_tre, "target", label), "true_error_mm"));
    o << "<tr><td>" << escape(label) << "</td><td>" << triple(l["position_mm"], 2) << "</td><td class=\"n\">"
      << f(num(l, "spread_rms_mm")) << "</td><td class=\"n\">" << f(unc.back()) << "</td><td class=\"n truth\">"
      << f(terr.back()) << "</td><td class=\"n\">" << f(resid.back()) << "</td><td class=\"n\">" << f(loo.back())
      << "</td><td class=\"n\">" << f(ptre.back()) << "</td><td class=\"n truth\">" << f(ttre.back()) << "</td></tr>";
  }
  o << "</tbody></table>";
  std::vector<svg::Series> series{{"1σ", "unc", unc}};
  if (truth.is_object()) series.push_back({"true err.", "true", terr});
  if (r.present) {
    series.push_back({"residual", "res", resid});
    series.push_back({"LOO", "loo", loo});
    series.push_back({"pred. TRE", "tre", ptre});
    if (!true_tre.empty()) series.push_back({"true TRE", "ttre", ttre});
  }
  o << svg::bars("fig-landmarks-" + name, labels, series, "mm");
  for (const auto& nl : rep.value("not_landmarks", json::array()))
    c.warnings.emplace_back(name, "a pause of the pointer at frames " + std::to_string(nl.value("frame_first", 0)) +
                                      "–" + std::to_string(nl.value("frame_last", 0)) +
                                      " was not taken as a landmark: " + nl.value("reason", ""));
  o << "</section>";
  return o.str();
}

// The registered points and their signed distances: the registration's own
// cloud when it wrote one, else the sweep moved by model_from_reference.
void registeredPoints(const fs::path& dir, const json& reg, std::vector<Eigen::Vector3d>& pts,
                      std::vector<double>& dist) {
  for (const char* n : {"registered.pcd", "registered.ply", "sweep_registered.pcd", "sweep_registered.ply"}) {
    if (!fs::exists(dir / n)) continue;
    for (const auto& p : io::readCloud((dir / n).string())) {
      pts.push_back(p.position_mm);
      dist.push_back(static_cast<double>(p.distance_mm));
    }
    return;
  }
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  const json& a = reg["model_from_reference"];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) m(i, j) = a[i][j].get<double>();
  for (const char* n : {"sweep.pcd", "sweep.ply"}) {
    if (!fs::exists(dir / n)) continue;
    for (const auto& p : io::readCloud((dir / n).string())) {
      pts.push_back(m.topLeftCorner<3, 3>() * p.position_mm + m.topRightCorner<3, 1>());
      dist.push_back(static_cast<double>(p.distance_mm));
    }
    return;
  }
}

std::string sweepSection(Context& c, const std::string& name) {
  const json rep = load(c.folder / name / "report.json");
  if (!rep.is_object()) return {};
  addWarnings(c, name, rep.value("warnings", json::array()));
  const json truth = c.truth.is_object() ? c.truth.value("sessions", json::object()).value(name, json()) : json();
  std::ostringstream o;
  o << "<section id=\"sweep-" << escape(name) << "\" class=\"sweep\"><h2>Surface sweep: " << escape(name)
    << "</h2><p class=\"meta\">" << escape(rep.value("source", "")) << " — " << rep.value("points", 0)
    << " points kept in the frame of " << escape(rep.value("frame", ""))
    << "; dropped: " << rep.value("dropped_spacing", 0) << " too close, " << rep.value("dropped_speed", 0)
    << " too fast, " << rep.value("dropped_dwell", 0) << " while pausing. Tip speed RMS "
    << f(num(rep, "tip_speed_rms_mm_s"), 1) << " mm/s.</p>";
  if (truth.is_object() && truth.contains("points_compared"))
    o << "<p class=\"truth\">True error of the digitized points (simulation): RMS " << f(num(truth, "rms_error_mm"))
      << " mm, 95% below " << f(num(truth, "p95_error_mm")) << " mm, max " << f(num(truth, "max_error_mm"))
      << " mm over " << truth.value("points_compared", 0) << " points.</p>";
  o << "</section>";
  return o.str();
}

std::string registrationSection(Context& c, const std::string& name, const json& session_cfg, const Registration& r) {
  if (!r.present) return {};
  const json& reg = r.reg;
  addWarnings(c, name + " registration", reg.value("warnings", json::array()));
  const json truth = c.truth.is_object()
                         ? c.truth.value("sessions", json::object()).value(name, json()).value("registration", json())
                         : json();
  std::ostringstream o;
  o << "<section id=\"registration-" << escape(name)
    << "\" class=\"registration\"><h2>Registration to the model: " << escape(name) << "</h2><p class=\"meta\">method "
    << escape(reg.value("method", "")) << "</p>";
  o << "<table id=\"transform-" << escape(name)
    << "\"><thead><tr><th colspan=\"4\">model_from_reference</th></tr></thead><tbody>";
  for (const auto& row : reg.value("model_from_reference", json::array())) {
    o << "<tr>";
    for (const auto& v : row)
      o << "<td class=\"n\">" << f(v.is_number() ? v.get<double>() : std::nan(""), 4) << "</td>";
    o << "</tr>";
  }
  o << "</tbody></table>";
  const json sd = reg.value("transform_sd", json::object());
  if (!sd.empty())
    o << "<p>Uncertainty (1σ): rotation " << triple(sd.value("rotation_deg", json()), 3) << " deg, translation "
      << triple(sd.value("translation_mm", json()), 3) << " mm.</p>";
  if (truth.is_object())
    o << "<p class=\"truth\">True error of the transform (simulation): rotation " << f(num(truth, "rotation_error_deg"))
      << " deg, translation " << f(num(truth, "translation_error_mm")) << " mm"
      << (truth.contains("true_tre_rms_mm")
              ? "; true target error RMS " + f(num(truth, "true_tre_rms_mm")) + " mm at the true landmarks"
              : std::string())
      << ".</p>";
  const json lm = reg.value("landmarks", json());
  if (lm.is_object())
    o << "<p>Landmark fit: FRE RMS " << f(num(lm, "fre_rms_mm")) << " mm, FLE used " << f(num(lm, "fle_mm"))
      << " mm.</p>";
  const json surf = reg.value("surface", json());
  if (surf.is_object()) {
    o << "<table><thead><tr><th>surface fit</th><th>value</th></tr></thead><tbody>";
    o << "<tr><td>converged</td><td>" << (surf.value("converged", false) ? "yes" : "<b>no</b>") << " ("
      << surf.value("iterations", 0) << " iterations)</td></tr>";
    o << "<tr><td>points used / inlier fraction</td><td>" << surf.value("points_used", 0) << " / "
      << f(num(surf, "inlier_fraction"), 3) << "</td></tr>";
    o << "<tr><td>distance RMS / mean / median / p95 / max [mm]</td><td>" << f(num(surf, "rms_mm")) << " / "
      << f(num(surf, "mean_mm")) << " / " << f(num(surf, "median_mm")) << " / " << f(num(surf, "p95_mm")) << " / "
      << f(num(surf, "max_mm")) << "</td></tr>";
    o << "<tr><td>signed mean [mm]</td><td>" << f(num(surf, "signed_mean_mm")) << "</td></tr>";
    const json weak = surf.value("weak_directions", json::array());
    o << "<tr><td>weak directions</td><td>";
    if (weak.empty()) o << "none";
    for (const auto& w : weak) o << escape(w.is_string() ? w.get<std::string>() : w.dump()) << "<br>";
    o << "</td></tr></tbody></table>";
    std::vector<Eigen::Vector3d> pts;
    std::vector<double> dist;
    registeredPoints(c.folder / name, reg, pts, dist);
    bool any = false;
    for (double d : dist) any = any || std::isfinite(d);
    o << "<div class=\"figs\">";
    if (any)
      o << svg::histogram("fig-distance-histogram-" + name, dist, {}, 40, "signed distance to the mesh [mm]", true);
    else
      o << "<p class=\"meta\">Per-point distances were not written; the histogram needs them.</p>";
    o << "</div>";
    io::Mesh mesh;
    const std::string mesh_path = session_cfg.value("mesh", "");
    if (!mesh_path.empty()) {
      io::MeshReadOptions mo;
      mo.units = io::parseLengthUnit(session_cfg.value("mesh_units", "mm"), mesh_path);
      mesh = io::readMesh(mesh_path, mo);
    }
    double range = std::max(0.5, 2.0 * num(surf, "p95_mm", 1.0));
    o << "<h3>Registered sweep on the model, coloured by signed distance</h3>"
      << svg::views("fig-views-" + name, mesh.vertices, mesh.triangles, pts, dist, range);
  }
  o << "</section>";
  return o.str();
}

}  // namespace

std::string subjectReportHtml(const std::string& manifest_json, const std::string& folder) {
  Context c;
  c.folder = folder;
  c.manifest = json::parse(manifest_json);
  c.truth = load(c.folder / "truth.json");
  const std::string subject = c.manifest.value("subject", "");
  std::ostringstream body;
  std::string sections = calibrationSection(c);
  const json sessions = c.manifest.value("config", json::object()).value("sessions", json::array());
  for (const auto& s : sessions) {
    const std::string name = s.value("name", "");
    Registration r;
    r.reg = load(c.folder / name / "registration.json");
    r.present = r.reg.is_object() && r.reg.contains("model_from_reference");
    sections += s.value("mode", "") == "landmarks" ? landmarkSection(c, name, r) : sweepSection(c, name);
    sections += registrationSection(c, name, s, r);
  }
  for (const auto& st : c.manifest.value("stages", json::array()))
    if (st.value("status", "") != "ok")
      c.warnings.emplace_back(st.value("name", ""), st.value("status", "") + ": " + st.value("message", ""));
  body << "<header><h1>pivotal accuracy report: " << escape(subject) << "</h1><p class=\"meta\">study "
       << escape(c.manifest.value("study", "")) << " — " << statusSpan(c.manifest.value("status", "")) << " — pivotal "
       << escape(c.manifest.value("pivotal_version", "")) << " (" << escape(c.manifest.value("git_revision", ""))
       << "), started " << escape(c.manifest.value("started_utc", "")) << "</p></header>\n";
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
  for (const auto& st : c.manifest.value("stages", json::array())) {
    std::string outs;
    for (const auto& p : st.value("outputs", json::array()))
      outs += "<a href=\"" + escape(p.get<std::string>()) + "\">" + escape(p.get<std::string>()) + "</a> ";
    body << "<tr><td>" << escape(st.value("name", "")) << "</td><td>" << statusSpan(st.value("status", ""))
         << "</td><td>" << escape(st.value("figures", "")) << (st.value("message", "").empty() ? "" : " — ")
         << escape(st.value("message", "")) << "</td><td>" << outs << "</td></tr>";
  }
  body << "</tbody></table>";
  if (c.truth.is_object())
    body << "<p class=\"truth\">This is simulated data with a known truth: true errors are shown in red next to the "
            "estimates. Tolerance: "
         << escape(c.truth.value("tolerance", "")) << " — "
         << (c.truth.value("all_within_tolerance", false) ? "every estimate is consistent with the truth."
                                                          : "<b>some estimate is not consistent with the truth.</b>")
         << "</p>";
  body << "</section>\n" << sections;
  body << "<section id=\"provenance\"><h2>Provenance</h2><table><thead><tr><th>input</th><th>path</th><th>bytes</th>"
          "<th>SHA-256</th></tr></thead><tbody>";
  for (const auto& i : c.manifest.value("inputs", json::array()))
    body << "<tr><td>" << escape(i.value("role", "")) << "</td><td><code>" << escape(i.value("path", ""))
         << "</code></td><td class=\"n\">" << i.value("size_bytes", 0) << "</td><td><code>"
         << escape(i.value("sha256", "")) << "</code></td></tr>";
  body << "</tbody></table><p class=\"meta\">Libraries: ";
  const json libraries = c.manifest.value("libraries", json::object());
  for (const auto& [k, v] : libraries.items()) body << escape(k) << " " << escape(v.get<std::string>()) << "; ";
  body << "</p></section>\n";
  return page("pivotal report: " + subject, body.str());
}

std::string studyIndexHtml(const std::string& study_json) {
  const json s = json::parse(study_json);
  std::ostringstream body;
  body << "<header><h1>pivotal study: " << escape(s.value("study", "")) << "</h1><p class=\"meta\">"
       << escape(s.value("config_file", "")) << " — pivotal " << escape(s.value("pivotal_version", "")) << " ("
       << escape(s.value("git_revision", "")) << "), finished " << escape(s.value("finished_utc", ""))
       << "</p></header><section id=\"subjects\"><h2>Subjects</h2><table class=\"sortable\"><thead><tr><th>subject</th>"
          "<th>status</th><th>stages</th><th>report</th></tr></thead><tbody>";
  for (const auto& sub : s.value("subjects", json::array())) {
    const std::string name = sub.value("subject", "");
    std::string stages;
    for (const auto& st : sub.value("stages", json::array()))
      stages += escape(st.value("name", "")) + ": " + statusSpan(st.value("status", "")) +
                (st.value("figures", "").empty() ? "" : " (" + escape(st.value("figures", "")) + ")") + "<br>";
    body << "<tr><td>" << escape(name) << "</td><td>" << statusSpan(sub.value("status", "")) << "</td><td>" << stages
         << "</td><td><a href=\"" << escape(name) << "/report.html\">report</a></td></tr>";
  }
  body << "</tbody></table></section>\n";
  return page("pivotal study: " + s.value("study", ""), body.str());
}

}  // namespace pivotal::pipeline
