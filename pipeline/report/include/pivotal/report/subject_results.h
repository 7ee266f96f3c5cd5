#pragma once
// A subject's results in memory, stage by stage, as the batch runner hands
// them to the truth comparison and the report: nothing is read back from
// the files the stages wrote.

#include <string>
#include <vector>

#include "pivotal/calibrate/calibration.h"
#include "pivotal/digitize/digitize_run.h"
#include "pivotal/register/register_run.h"

namespace pivotal::pipeline {

/// One digitizing session and its registration. The pointers do not own:
/// the runner keeps the results for as long as the report needs them.
struct SessionResults {
  std::string name;
  DigitizeMode mode = DigitizeMode::kLandmarks;
  std::string truth;  ///< the simulator's truth file of the session ("": none)
  std::string mesh;   ///< the model's mesh, drawn under the registered sweep ("": none)
  io::LengthUnit mesh_units = io::LengthUnit::kMillimetre;
  const DigitizeRun* digitized = nullptr;     ///< null: not digitized (not run, or bad input)
  const RegisterRun* registration = nullptr;  ///< null: not registered (not asked, not run, or bad input)
};

struct SubjectResults {
  const CalibrationRun* calibration = nullptr;  ///< null: the tool came from a file, or bad input
  /// The calibration recording's truth file ("": none, or the tool came from a file).
  std::string calibration_truth;
  std::vector<SessionResults> sessions;  ///< in config order
};

/// A coordinate as a cloud file holds it (PCD and PLY store x, y, z as
/// float32). Through a volatile: GCC 12's vectorizer drops a double → float →
/// double round trip at -O2 (the value would come back unrounded).
inline double storedCoordinate(double v) {
  volatile float f = static_cast<float>(v);
  return static_cast<double>(f);
}

/// A cloud point's position as the cloud files hold it, so that what the
/// report and truth.json show of a cloud is what a reader of sweep.pcd or
/// registered.pcd finds.
inline Eigen::Vector3d storedPosition(const io::CloudPoint& p) {
  return {storedCoordinate(p.position_mm.x()), storedCoordinate(p.position_mm.y()),
          storedCoordinate(p.position_mm.z())};
}

}  // namespace pivotal::pipeline
