// Landmark files (.csv, .fcsv, .mrk.json, pivotal .json) and ITK transforms
// on arbitrary bytes; the first byte picks the format. Points that read are
// registered onto themselves, so the solver sees hostile numbers too.
#include "fuzz_util.h"
#include "pivotal/io/itk_transform.h"
#include "pivotal/io/landmark_files.h"
#include "pivotal/register/landmark_registration.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* const kExtensions[] = {".csv", ".fcsv", ".mrk.json", ".json", ".tfm"};
  if (size == 0) return 0;
  const std::size_t kind = data[0] % 5;
  static std::string paths[5];
  if (paths[kind].empty()) paths[kind] = pivotal::fuzz::scratchFile(kExtensions[kind]);
  pivotal::fuzz::writeScratch(paths[kind], data + 1, size - 1);
  try {
    if (kind == 4) {
      const Eigen::Matrix4d m = pivotal::io::readItkTransform(paths[kind]);
      if (!m.allFinite()) __builtin_trap();
      return 0;
    }
    const auto file = pivotal::io::readLandmarkFile(paths[kind]);
    for (const auto& p : file.points)
      if (!p.position_mm.allFinite()) __builtin_trap();
    const auto r = pivotal::pipeline::registerLandmarks(file.points, file.points);
    if (!r.model_from_reference.allFinite()) __builtin_trap();
  } catch (const pivotal::io::InputError&) {
  } catch (const pivotal::pipeline::RegistrationRefused&) {
  }
  return 0;
}
