// tool.json as `pivotal calibrate` writes it (docs/outputs.md, "tool.json"), and the
// dispatch between it and a PLUS XML calibration.

#include "pivotal/io/tool_file.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pivotal/io/error.h"
#include "pivotal/io/input_file.h"

namespace pivotal::io {
namespace {

using json = nlohmann::json;

[[noreturn]] void fail(const std::string& path, const std::string& pointer, const std::string& what) {
  throwInputError(path, 0, pointer + ": " + what);
}

double number(const json& j, const std::string& path, const std::string& pointer) {
  if (!j.is_number()) fail(path, pointer, "expected a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, pointer, "not a finite number");
  return v;
}

Eigen::Vector3d vector3(const json& root, const std::string& key, const std::string& path) {
  const std::string pointer = "/" + key;
  if (!root.contains(key)) fail(path, pointer, "missing (the tip offset p, 3 numbers in mm)");
  const json& j = root.at(key);
  if (!j.is_array() || j.size() != 3) fail(path, pointer, "expected an array of 3 numbers");
  Eigen::Vector3d v;
  for (std::size_t i = 0; i < 3; ++i)
    v[static_cast<Eigen::Index>(i)] = number(j[i], path, pointer + "/" + std::to_string(i));
  return v;
}

Eigen::Matrix3d matrix3(const json& j, const std::string& path, const std::string& pointer) {
  if (!j.is_array() || j.size() != 3) fail(path, pointer, "expected 3 rows of 3 numbers");
  Eigen::Matrix3d m;
  for (std::size_t r = 0; r < 3; ++r) {
    const std::string row_ptr = pointer + "/" + std::to_string(r);
    if (!j[r].is_array() || j[r].size() != 3) fail(path, row_ptr, "expected a row of 3 numbers");
    for (std::size_t c = 0; c < 3; ++c)
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) =
          number(j[r][c], path, row_ptr + "/" + std::to_string(c));
  }
  return m;
}

}  // namespace

std::string readToolFileText(const std::string& path) {
  // A tool file is a few kB (with a long check history, some hundred kB).
  return readSmallFile(path, "a tool file", kMaxToolFileBytes);
}

ToolCalibration parseToolJson(const std::string& text, const std::string& path) {
  json root;
  try {
    root = json::parse(text);
  } catch (const json::parse_error& e) {
    throwInputError(path, 0, std::string("not valid JSON: ") + e.what());
  }
  if (!root.is_object()) fail(path, "", "expected a JSON object (a tool.json from pivotal calibrate)");
  ToolCalibration t;
  t.kind = "tool.json";
  t.path = path;
  if (root.contains("tool")) {
    if (!root["tool"].is_string()) fail(path, "/tool", "expected a string");
    t.tool = root["tool"].get<std::string>();
  }
  if (root.contains("solved")) {
    if (!root["solved"].is_boolean()) fail(path, "/solved", "expected true or false");
    if (!root["solved"].get<bool>())
      fail(path, "/solved",
           "the calibration was refused (" + root.value("refusal", std::string("no reason given")) +
               "): it has no tip offset to digitize with");
  }
  if (root.contains("passed")) {
    if (!root["passed"].is_boolean()) fail(path, "/passed", "expected true or false");
    if (!root["passed"].get<bool>())
      t.warnings.push_back(path +
                           ": the calibration failed its quality gates (\"passed\": false); "
                           "digitized points inherit its error");
  }
  t.tip_offset_mm = vector3(root, "tip_offset_mm", path);
  if (root.contains("tip_offset_covariance_mm2")) {
    t.tip_offset_covariance_mm2 = matrix3(root["tip_offset_covariance_mm2"], path, "/tip_offset_covariance_mm2");
    const Eigen::Matrix3d& c = t.tip_offset_covariance_mm2;
    if ((c - c.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + c.cwiseAbs().maxCoeff()) ||
        c.diagonal().minCoeff() < 0.0)
      fail(path, "/tip_offset_covariance_mm2", "not a covariance (must be symmetric with a non-negative diagonal)");
    t.has_covariance = true;
  } else {
    t.warnings.push_back(path + ": no tip_offset_covariance_mm2: the tip offset's uncertainty is not counted");
  }
  if (root.contains("tip_radius_mm")) {
    t.tip_radius_mm = number(root["tip_radius_mm"], path, "/tip_radius_mm");
    if (t.tip_radius_mm < 0.0) fail(path, "/tip_radius_mm", "must be >= 0");
  }
  return t;
}

ToolCalibration readToolFile(const std::string& path, const std::string& tool) {
  const std::string text = readToolFileText(path);
  // By content, not extension: tool files are often renamed.
  const std::size_t first = text.find_first_not_of(" \t\r\n\xEF\xBB\xBF");
  if (first == std::string::npos) throwInputError(path, 0, "empty tool file");
  if (text[first] == '{') return parseToolJson(text, path);
  if (text[first] == '<') return parsePlusToolXml(text, path, tool);
  throwInputError(path, 1, "neither a tool.json (JSON object) nor a PLUS XML calibration");
}

}  // namespace pivotal::io
