#pragma once
// The self-contained HTML accuracy report: one report.html per subject, built
// from the JSON files the stages wrote into its folder (calibration/report.json,
// <session>/report.json, <session>/registration.json, truth.json), and an
// index.html per study. Inline SVG, CSS and script only: nothing is fetched,
// so it opens offline.

#include <string>

namespace pivotal::pipeline {

/// `manifest_json` is the subject's run.json content (subject, config, stages).
std::string subjectReportHtml(const std::string& manifest_json, const std::string& folder);

/// `study_json` is the study's run.json content (study, subjects with status and stages).
std::string studyIndexHtml(const std::string& study_json);

}  // namespace pivotal::pipeline
