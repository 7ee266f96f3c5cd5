#pragma once
// Reading back a JSON file a stage wrote: its content, or null when the file
// is absent or not JSON (the report and the runner treat both as "not there").

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

namespace pivotal::pipeline {

inline nlohmann::ordered_json loadJsonOrNull(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    return nlohmann::ordered_json::parse(in);
  } catch (const std::exception&) {
    return nullptr;
  }
}

}  // namespace pivotal::pipeline
