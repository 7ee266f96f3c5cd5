#pragma once
// JSON helpers for the files pivotal writes and reads back: numbers, vectors
// and matrices as the outputs spell them, and reading a stage's file again.
// For the pipeline's own translation units only: it includes nlohmann-json,
// which no public API header exposes (they expose Eigen types only).

#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace pivotal::io {

/// The text of `j`, with pivotal's one rule for text that is not UTF-8 (a
/// tool name written in Latin-1, a label from a Windows-1252 CSV, a device
/// name from a live server): each invalid byte is written as U+FFFD, and the
/// rest of the output stands, instead of the whole file failing. Every JSON
/// output goes through here.
template <typename Json>
std::string dumpJson(const Json& j, int indent = -1) {
  return j.dump(indent, ' ', false, Json::error_handler_t::replace);
}

/// A JSON number must be finite: NaN and infinities are written as null.
template <typename Json = nlohmann::ordered_json>
Json finiteOrNull(double v) {
  return std::isfinite(v) ? Json(v) : Json(nullptr);
}

/// [x, y, z] (non-finite components null).
template <typename Json = nlohmann::ordered_json>
Json vectorJson(const Eigen::Vector3d& v) {
  return Json::array({finiteOrNull<Json>(v.x()), finiteOrNull<Json>(v.y()), finiteOrNull<Json>(v.z())});
}

/// A matrix row-major as rows of numbers (DESIGN.md: a 4×4 is 4 rows of 4).
template <typename Json = nlohmann::ordered_json, typename Derived>
Json rowsJson(const Eigen::MatrixBase<Derived>& m) {
  Json out = Json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    Json row = Json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(finiteOrNull<Json>(m(r, c)));
    out.push_back(row);
  }
  return out;
}

/// A JSON file a stage wrote: its content, or null when the file is absent
/// or not JSON (the report and the runner treat both as "not there").
inline nlohmann::ordered_json loadJsonOrNull(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    return nlohmann::ordered_json::parse(in);
  } catch (const std::exception&) {
    return nullptr;
  }
}

}  // namespace pivotal::io
