#pragma once
// For simulated data: a subject's outputs against the simulator's truth
// files its config names (truth.json in the subject folder), so the report
// and the demo can show the true error next to the estimated one.

#include <string>

#include "pivotal/batch/run_config.h"

namespace pivotal::pipeline {

/// Reads the outputs in `folder` and the truth files of `subject`; returns
/// the comparison JSON (README, "truth.json"), or "" when no truth is named.
std::string truthComparisonJson(const SubjectConfig& subject, const std::string& folder);

/// One line for the run summary ("tip 0.08 mm (est 0.05), landmarks rms 0.21 mm ...").
std::string truthSummary(const std::string& comparison_json);

}  // namespace pivotal::pipeline
