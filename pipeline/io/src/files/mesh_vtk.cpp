// VTK legacy POLYDATA meshes (ASCII and BINARY; the classic cell layout and
// the OFFSETS/CONNECTIVITY layout of version 5.x), read by a small strict
// reader of our own. VTK's legacy reader, which PCL wraps, dereferences a null
// pointer on malformed cell data (found by fuzz_mesh; the input is kept in
// fuzz/regressions/mesh/), and no check before it can rule that out.
#include <cctype>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "mesh_formats.h"
#include "pivotal/io/error.h"
#include "pivotal/io/input_file.h"

namespace pivotal::io::detail {
namespace {

class VtkCursor {
 public:
  VtkCursor(const std::string& bytes, const std::string& path) : b_(bytes), path_(path) {}

  [[noreturn]] void fail(const std::string& what) const { throwInputError(path_, line_, what); }
  [[nodiscard]] bool eof() const { return at_ >= b_.size(); }
  [[nodiscard]] std::size_t remaining() const { return b_.size() - at_; }

  std::string line() {
    if (eof()) fail("file ends early");
    const std::size_t nl = b_.find('\n', at_);
    const std::size_t end = nl == std::string::npos ? b_.size() : nl;
    std::string text = b_.substr(at_, end - at_);
    if (!text.empty() && text.back() == '\r') text.pop_back();
    at_ = end == b_.size() ? end : end + 1;
    ++line_;
    return text;
  }

  /// The next non-blank line, split into words; empty at the end of the file.
  std::vector<std::string> keywords() {
    while (!eof()) {
      std::istringstream s(line());
      std::vector<std::string> w;
      for (std::string t; s >> t;) w.push_back(t);
      if (!w.empty()) return w;
    }
    return {};
  }

  /// One number of a data block: text in ASCII files, big-endian in BINARY.
  double number(bool binary, int bytes, bool floating) {
    if (binary) return binaryNumber(bytes, floating);
    while (!eof() && std::isspace(static_cast<unsigned char>(b_[at_]))) {
      if (b_[at_] == '\n') ++line_;
      ++at_;
    }
    std::size_t end = at_;
    while (end < b_.size() && !std::isspace(static_cast<unsigned char>(b_[end]))) ++end;
    if (end == at_) fail("file ends inside a data block");
    if (end - at_ > 64) fail("not a number: '" + b_.substr(at_, 20) + "...'");
    const std::string token = b_.substr(at_, end - at_);
    char* stop = nullptr;
    const double v = std::strtod(token.c_str(), &stop);
    if (stop != token.c_str() + token.size()) fail("not a number: '" + token + "'");
    at_ = end;
    return v;
  }

  /// After a binary block VTK writes a newline; an ASCII block ends its line.
  void endBlock(bool binary) {
    if (binary) {
      if (!eof() && b_[at_] == '\n') {
        ++at_;
        ++line_;
      }
      return;
    }
    while (!eof() && b_[at_] != '\n') {
      if (!std::isspace(static_cast<unsigned char>(b_[at_]))) fail("more numbers than the block declares");
      ++at_;
    }
  }

 private:
  double binaryNumber(int bytes, bool floating) {
    if (remaining() < static_cast<std::size_t>(bytes)) fail("file ends inside a binary data block");
    std::uint64_t u = 0;
    for (int i = 0; i < bytes; ++i) u = (u << 8) | static_cast<unsigned char>(b_[at_ + static_cast<std::size_t>(i)]);
    at_ += static_cast<std::size_t>(bytes);
    if (floating && bytes == 4) {
      const auto u32 = static_cast<std::uint32_t>(u);
      float f = 0.0F;
      std::memcpy(&f, &u32, 4);
      return static_cast<double>(f);
    }
    if (floating) {
      double d = 0.0;
      std::memcpy(&d, &u, 8);
      return d;
    }
    if (bytes == 4) return static_cast<double>(static_cast<std::int32_t>(static_cast<std::uint32_t>(u)));
    return static_cast<double>(static_cast<std::int64_t>(u));
  }

  const std::string& b_;
  const std::string& path_;
  std::size_t at_ = 0;
  std::int64_t line_ = 0;
};

struct DataType {
  int bytes = 4;
  bool floating = true;
};

DataType dataType(VtkCursor& c, const std::string& name) {
  if (name == "float") return {4, true};
  if (name == "double") return {8, true};
  if (name == "int" || name == "vtktypeint32") return {4, false};
  if (name == "long" || name == "vtktypeint64" || name == "vtkIdType") return {8, false};
  c.fail("VTK data type '" + name + "' is not read (float, double, int, vtktypeint64)");
}

// A count from a keyword line, checked against what the rest of the file can hold.
std::size_t count(VtkCursor& c, const std::string& word, std::size_t min_bytes_each) {
  if (word.empty() || word.size() > 18 || word.find_first_not_of("0123456789") != std::string::npos)
    c.fail("expected a count, got '" + word + "'");
  const auto n = static_cast<std::size_t>(std::strtoull(word.c_str(), nullptr, 10));
  if (n > c.remaining() / min_bytes_each) c.fail("count " + word + " is more than the file holds");
  return n;
}

std::int64_t index(VtkCursor& c, double v) {
  if (!(v >= 0.0 && v < 2147483647.0) || v != static_cast<double>(static_cast<std::int64_t>(v)))
    c.fail("not a point index: " + std::to_string(v));
  return static_cast<std::int64_t>(v);
}

// The cells of a POLYGONS / TRIANGLE_STRIPS / LINES / VERTICES section.
std::vector<std::vector<int>> readCells(VtkCursor& c, const std::vector<std::string>& w, bool binary, bool offsets) {
  if (w.size() != 3) c.fail(w[0] + " needs two counts");
  std::vector<std::vector<int>> cells;
  if (!offsets) {
    // Classic: `NAME n size`, then per cell its corner count and corners.
    const std::size_t n = count(c, w[1], 1), size = count(c, w[2], binary ? 4 : 1);
    std::size_t used = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const std::int64_t k = index(c, c.number(binary, 4, false));
      if (used + 1 + static_cast<std::size_t>(k) > size) c.fail("cells hold more numbers than the declared " + w[2]);
      used += 1 + static_cast<std::size_t>(k);
      std::vector<int>& cell = cells.emplace_back();
      for (std::int64_t j = 0; j < k; ++j) cell.push_back(static_cast<int>(index(c, c.number(binary, 4, false))));
    }
    if (used != size) c.fail("cells hold " + std::to_string(used) + " numbers, declared " + w[2]);
    c.endBlock(binary);
    return cells;
  }
  // Version 5.x: `NAME offsets connectivity`, then the two arrays.
  const std::size_t n_off = count(c, w[1], binary ? 4 : 1), n_conn = count(c, w[2], binary ? 4 : 1);
  const std::vector<std::string> off_line = c.keywords();
  if (off_line.size() != 2 || off_line[0] != "OFFSETS") c.fail("expected OFFSETS after " + w[0]);
  const DataType off_type = dataType(c, off_line[1]);
  std::vector<std::int64_t> offs(n_off);
  for (std::size_t i = 0; i < n_off; ++i) {
    offs[i] = index(c, c.number(binary, off_type.bytes, false));
    if ((i == 0 && offs[i] != 0) || (i > 0 && offs[i] < offs[i - 1]) || offs[i] > static_cast<std::int64_t>(n_conn))
      c.fail("OFFSETS are not increasing from 0 to " + w[2]);
  }
  c.endBlock(binary);
  if (n_off > 0 && offs.back() != static_cast<std::int64_t>(n_conn)) c.fail("OFFSETS do not end at " + w[2]);
  const std::vector<std::string> conn_line = c.keywords();
  if (conn_line.size() != 2 || conn_line[0] != "CONNECTIVITY") c.fail("expected CONNECTIVITY after OFFSETS");
  const DataType conn_type = dataType(c, conn_line[1]);
  std::vector<int> conn(n_conn);
  for (std::size_t i = 0; i < n_conn; ++i)
    conn[i] = static_cast<int>(index(c, c.number(binary, conn_type.bytes, false)));
  c.endBlock(binary);
  for (std::size_t i = 1; i < n_off; ++i) cells.emplace_back(conn.begin() + offs[i - 1], conn.begin() + offs[i]);
  return cells;
}

}  // namespace

void readVtkMesh(const std::string& path, Mesh& mesh) {
  {
    // The header before the whole file is read: a sparse file, or one of
    // another format, costs nothing; an ASCII file is text throughout.
    std::ifstream in(path, std::ios::binary);
    std::string head(4096, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<std::size_t>(in.gcount()));
    if (head.rfind("# vtk DataFile Version ", 0) != 0) throwInputError(path, 1, "not a VTK legacy file");
    const std::size_t end1 = head.find('\n');
    const std::size_t end2 = end1 == std::string::npos ? end1 : head.find('\n', end1 + 1);
    if (end2 != std::string::npos && head.compare(end2 + 1, 5, "ASCII") == 0)
      requireTextLines(path, "an ASCII VTK file", std::size_t{64} << 20);
  }
  std::uintmax_t size = 0;
  const std::string bytes = readWholeFile(path, size);
  VtkCursor c(bytes, path);
  const std::string magic = c.line();
  if (magic.rfind("# vtk DataFile Version ", 0) != 0) c.fail("not a VTK legacy file");
  const bool offsets = std::atof(magic.c_str() + 23) >= 5.0;  // 5.x: OFFSETS/CONNECTIVITY cells
  mesh.declared_space = spaceTag(c.line());
  const std::string mode = c.line();
  const bool binary = mode.rfind("BINARY", 0) == 0;
  if (!binary && mode.rfind("ASCII", 0) != 0) c.fail("expected ASCII or BINARY");
  const std::vector<std::string> dataset = c.keywords();
  if (dataset.size() != 2 || dataset[0] != "DATASET" || dataset[1] != "POLYDATA")
    c.fail("only VTK POLYDATA meshes are read");
  bool points = false, polygons = false;
  for (std::vector<std::string> w = c.keywords(); !w.empty(); w = c.keywords()) {
    if (w[0] == "POINTS") {
      if (w.size() != 3 || points) c.fail("expected one 'POINTS n type'");
      const DataType t = dataType(c, w[2]);
      const std::size_t n = count(c, w[1], binary ? 3 * static_cast<std::size_t>(t.bytes) : 6);
      mesh.vertices.reserve(n);
      for (std::size_t i = 0; i < n; ++i) {
        const double x = c.number(binary, t.bytes, t.floating), y = c.number(binary, t.bytes, t.floating),
                     z = c.number(binary, t.bytes, t.floating);
        mesh.vertices.emplace_back(x, y, z);
      }
      c.endBlock(binary);
      points = true;
    } else if (w[0] == "POLYGONS" || w[0] == "TRIANGLE_STRIPS") {
      const bool strips = w[0] == "TRIANGLE_STRIPS";
      for (const std::vector<int>& cell : readCells(c, w, binary, offsets)) {
        for (std::size_t k = 2; k < cell.size(); ++k) {
          if (!strips)
            mesh.triangles.emplace_back(cell[0], cell[k - 1], cell[k]);  // polygons: fans
          else if (k % 2 == 0)
            mesh.triangles.emplace_back(cell[k - 2], cell[k - 1], cell[k]);
          else
            mesh.triangles.emplace_back(cell[k - 1], cell[k - 2], cell[k]);  // strips alternate winding
        }
      }
      polygons = true;
    } else if (w[0] == "VERTICES" || w[0] == "LINES") {
      (void)readCells(c, w, binary, offsets);  // no surface
    } else if (w[0] == "METADATA") {
      while (!c.eof() && !c.line().empty()) {
      }
    } else if (w[0] == "POINT_DATA" || w[0] == "CELL_DATA" || w[0] == "FIELD") {
      break;  // attributes follow the geometry: not needed
    } else {
      c.fail("unexpected VTK section '" + w[0] + "'");
    }
  }
  if (!points || !polygons) throwInputError(path, 0, "VTK file has no POINTS or no POLYGONS");
  if (mesh.triangles.empty()) throwInputError(path, 0, "mesh has no triangles");
}

}  // namespace pivotal::io::detail
