// ITK transform text, as Slicer reads it: LPS, "from parent".

#include "pivotal/io/itk_transform.h"

#include <Eigen/LU>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "pivotal/io/atomic_file.h"
#include "pivotal/io/error.h"
#include "pivotal/io/input_file.h"
#include "text_scan.h"

namespace pivotal::io {

Eigen::Matrix4d rasFromLps() { return Eigen::Vector4d(-1, -1, 1, 1).asDiagonal(); }

Eigen::Matrix4d slicerNodeFromModelFromReference(const Eigen::Matrix4d& model_from_reference) {
  return rasFromLps() * model_from_reference;
}

void writeItkTransform(const std::string& path, const Eigen::Matrix4d& to_parent_ras) {
  const std::string ext = outputExtension(path);
  if (ext != ".tfm" && ext != ".txt") throwInputError(path, 0, "an ITK transform file ends in .tfm or .txt");
  const double det = to_parent_ras.topLeftCorner<3, 3>().determinant();
  if (!to_parent_ras.allFinite() || !(std::abs(det) > 1e-12)) throwInputError(path, 0, "transform is not invertible");
  const Eigen::Matrix4d f = rasFromLps();
  const Eigen::Matrix4d file = f * to_parent_ras.inverse() * f;  // LPS, from parent
  std::ostringstream s;
  s << std::setprecision(17);
  s << "#Insight Transform File V1.0\n#Transform 0\nTransform: AffineTransform_double_3_3\nParameters:";
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) s << ' ' << (file(r, c) == 0.0 ? 0.0 : file(r, c));  // no "-0"
  for (int r = 0; r < 3; ++r) s << ' ' << (file(r, 3) == 0.0 ? 0.0 : file(r, 3));
  s << "\nFixedParameters: 0 0 0\n";
  writeFileAtomic(path, s.str());
}

Eigen::Matrix4d readItkTransform(const std::string& path) {
  requireRegularFile(path, "an ITK transform file");
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throwInputError(path, 0, "cannot open");
  if (size > (std::uintmax_t{1} << 20)) throwInputError(path, 0, "too large for a transform file (over 1 MiB)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throwInputError(path, 0, "cannot open");
  std::string line;
  std::int64_t n = 0, params_line = 0;
  bool header = false, have_type = false, have_params = false;
  std::vector<double> params, fixed{0, 0, 0};
  const auto numbers = [&](std::string_view text, std::size_t count, const char* what) {
    std::vector<double> v;
    std::istringstream s{std::string(text)};
    std::string tok;
    while (s >> tok) {
      char* end = nullptr;
      const double x = std::strtod(tok.c_str(), &end);
      if (*end != '\0' || !std::isfinite(x))
        throwInputError(path, n, std::string(what) + ": '" + tok + "' is not a number");
      v.push_back(x);
    }
    if (v.size() != count)
      throwInputError(
          path, n,
          std::string(what) + ": expected " + std::to_string(count) + " numbers, got " + std::to_string(v.size()));
    return v;
  };
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string_view t = detail::trim(line);
    if (t.empty()) continue;
    if (t.rfind("#Insight Transform File", 0) == 0) {
      header = true;
      continue;
    }
    if (t[0] == '#') continue;
    const std::size_t colon = t.find(':');
    if (colon == std::string_view::npos) throwInputError(path, n, "expected 'Key: value'");
    const std::string key(detail::trim(t.substr(0, colon)));
    const std::string_view value = detail::trim(t.substr(colon + 1));
    if (key == "Transform") {
      if (have_type) throwInputError(path, n, "more than one transform (composite files are not read)");
      const std::string type(value);
      if (type != "AffineTransform_double_3_3" && type != "AffineTransform_float_3_3" &&
          type != "MatrixOffsetTransformBase_double_3_3" && type != "MatrixOffsetTransformBase_float_3_3")
        throwInputError(path, n, "transform type '" + type + "' is not read (AffineTransform_double_3_3)");
      have_type = true;
    } else if (key == "Parameters") {
      params = numbers(value, 12, "Parameters");
      params_line = n;
      have_params = true;
    } else if (key == "FixedParameters") {
      fixed = numbers(value, 3, "FixedParameters");
    } else {
      throwInputError(path, n, "unknown key '" + key + "'");
    }
  }
  if (!header) throwInputError(path, 1, "not an ITK transform file (no '#Insight Transform File' line)");
  if (!have_type) throwInputError(path, 0, "no 'Transform:' line");
  if (!have_params) throwInputError(path, 0, "no 'Parameters:' line");
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = params[static_cast<std::size_t>(3 * r + c)];
  const Eigen::Vector3d t(params[9], params[10], params[11]), c(fixed[0], fixed[1], fixed[2]);
  if (!(std::abs(m.determinant()) > 1e-12)) throwInputError(path, params_line, "Parameters: the matrix is singular");
  Eigen::Matrix4d file = Eigen::Matrix4d::Identity();
  file.topLeftCorner<3, 3>() = m;
  file.block<3, 1>(0, 3) = t + c - m * c;  // ITK: offset = t + c − M c
  const Eigen::Matrix4d f = rasFromLps();
  return (f * file * f).inverse();
}

}  // namespace pivotal::io
