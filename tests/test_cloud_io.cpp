// Clouds on disk: PCD (binary_compressed, binary, ASCII) and PLY (binary,
// ASCII) round trips of every field, metadata, foreign files with only x, y, z,
// and hostile files that must give InputError, not a crash.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <sstream>
#include <thread>

#include "io_test_util.h"
#include "pivotal/io/cloud_io.h"
#include "test_util.h"

namespace pivotal::io {
namespace {

using test::TempDir;
using test::writeFile;

std::vector<CloudPoint> randomCloud(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-500.0, 500.0);
  std::vector<CloudPoint> pts(n);
  for (std::size_t i = 0; i < n; ++i) {
    // float-representable coordinates, so equality after the float round trip
    // is exact; through a volatile, which GCC 12's vectorizer cannot drop.
    const auto as_float = [](double v) {
      volatile float f = static_cast<float>(v);
      return static_cast<double>(f);
    };
    const double x = as_float(u(rng));
    const double y = as_float(u(rng));
    pts[i].position_mm = Eigen::Vector3d(x, y, as_float(u(rng) - 1000.0));
    pts[i].timestamp_s = 1778067471.318767388 + 0.0123456789 * static_cast<double>(i);  // epoch seconds
    pts[i].frame = static_cast<std::int64_t>(650512279 + 3 * i);
    pts[i].distance_mm = i % 5 == 0 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(u(rng) / 100.0);
  }
  return pts;
}

void expectSame(const std::vector<CloudPoint>& a, const std::vector<CloudPoint>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].position_mm, b[i].position_mm) << i;
    EXPECT_EQ(std::memcmp(&a[i].timestamp_s, &b[i].timestamp_s, sizeof(double)), 0)
        << "timestamp not bit-exact at " << i;
    EXPECT_EQ(a[i].frame, b[i].frame) << i;
    if (std::isnan(a[i].distance_mm))
      EXPECT_TRUE(std::isnan(b[i].distance_mm)) << i;
    else
      EXPECT_EQ(a[i].distance_mm, b[i].distance_mm) << i;
  }
}

struct Case {
  const char* name;
  const char* ext;
  CloudEncoding encoding;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }  // not the struct's padding bytes

class CloudRoundTrip : public ::testing::TestWithParam<Case> {};

TEST_P(CloudRoundTrip, EveryFieldAndMetadataSurvive) {
  TempDir dir;
  const std::string path = dir.file(std::string("cloud") + GetParam().ext);
  const auto pts = randomCloud(1000, 42);
  CloudMetadata meta;
  meta.frame = "Reference";
  meta.tip_radius_mm = 1.5;
  meta.tool = "Stylus";
  meta.source = "sweep \"A\"\nline two.igs.mha";  // quotes and a newline must not break the header
  writeCloud(path, pts, meta, GetParam().encoding);
  CloudMetadata back;
  const auto read = readCloud(path, &back);
  expectSame(pts, read);
  EXPECT_EQ(back.frame, "Reference");
  EXPECT_EQ(back.tip_radius_mm, 1.5);
  EXPECT_EQ(back.tool, "Stylus");
  EXPECT_EQ(back.source, meta.source);
  // No temporary file left beside the target.
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 1u);
}

INSTANTIATE_TEST_SUITE_P(Formats, CloudRoundTrip,
                         ::testing::Values(Case{"PcdCompressed", ".pcd", CloudEncoding::kBinaryCompressed},
                                           Case{"PcdBinary", ".pcd", CloudEncoding::kBinary},
                                           Case{"PcdAscii", ".pcd", CloudEncoding::kAscii},
                                           Case{"PlyBinary", ".ply", CloudEncoding::kBinaryCompressed},
                                           Case{"PlyAscii", ".PLY", CloudEncoding::kAscii}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(CloudIo, DefaultPcdIsBinaryCompressedAndPlyBinaryWithFieldsAsVertexProperties) {
  TempDir dir;
  writeCloud(dir.file("a.pcd"), randomCloud(10, 1), {});
  writeCloud(dir.file("a.ply"), randomCloud(10, 1), {});
  const std::string pcd = test::readFile(dir.file("a.pcd"));
  EXPECT_NE(pcd.find("DATA binary_compressed"), std::string::npos);
  EXPECT_NE(pcd.find("FIELDS x y z timestamp frame distance"), std::string::npos);
  EXPECT_NE(pcd.find("# pivotal {"), std::string::npos);
  const std::string ply = test::readFile(dir.file("a.ply"));
  EXPECT_NE(ply.find("format binary_little_endian 1.0"), std::string::npos);
  EXPECT_NE(ply.find("property double timestamp"), std::string::npos);
  EXPECT_NE(ply.find("property double frame"), std::string::npos);
  EXPECT_NE(ply.find("property float distance"), std::string::npos);
  EXPECT_NE(ply.find("comment pivotal {"), std::string::npos);
}

// CloudCompare (Debian's 2.11) loads a PLY's per-point fields as scalar
// fields without a dialog: under the `scalar_` names the PLY carries beside
// the plain ones, time and frame counted from the first point (CloudCompare
// keeps scalar fields as float32). Checked through its command line under
// xvfb-run, which exports the cloud as text with a header of its fields.
TEST(CloudIo, CloudCompareLoadsThePlyFieldsAsScalarFields) {
  if (std::system("command -v CloudCompare >/dev/null 2>&1 && command -v xvfb-run >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "CloudCompare or xvfb-run not installed (Debian packages 'cloudcompare', 'xvfb'; "
                    "scripts/install-deps.sh installs them)";
  TempDir dir;
  const std::vector<CloudPoint> pts = randomCloud(50, 7);
  for (const auto& [name, encoding] : {std::pair<const char*, CloudEncoding>{"binary.ply", CloudEncoding::kBinary},
                                       std::pair<const char*, CloudEncoding>{"ascii.ply", CloudEncoding::kAscii}}) {
    SCOPED_TRACE(name);
    writeCloud(dir.file(name), pts, {}, encoding);
    const std::string asc = dir.file(std::string(name) + ".asc");
    const std::string cmd = "cd " + dir.path().string() +
                            " && timeout 300 xvfb-run -a CloudCompare -SILENT -AUTO_SAVE OFF -O " + dir.file(name) +
                            " -C_EXPORT_FMT ASC -ADD_HEADER -SAVE_CLOUDS FILE " + asc + " >/dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::istringstream in(test::readFile(asc));
    std::string header;
    std::getline(in, header);
    EXPECT_EQ(header, "//X Y Z time_from_first_s frames_from_first distance");
    std::size_t rows = 0;
    for (std::string line; std::getline(in, line) && rows < pts.size(); ++rows) {
      std::istringstream v(line);
      double x, y, z, t, f;
      std::string d;
      v >> x >> y >> z >> t >> f >> d;
      const CloudPoint& p = pts[rows];
      EXPECT_NEAR(x, p.position_mm.x(), 1e-3);
      EXPECT_NEAR(t, p.timestamp_s - pts[0].timestamp_s, 1e-4) << "time since the first point, in float32";
      EXPECT_EQ(f, static_cast<double>(p.frame - pts[0].frame));
      if (std::isnan(p.distance_mm))
        EXPECT_EQ(d, "nan");
      else
        EXPECT_NEAR(std::stod(d), p.distance_mm, 1e-5);
    }
    EXPECT_EQ(rows, pts.size());
  }
  // pivotal reads its PLY back, the extra fields ignored.
  expectSame(readCloud(dir.file("binary.ply")), pts);
}

// A full disk on every write path (PCL's file writers included, which do not
// report it themselves) is said as "No space left on device", and leaves
// neither the target nor a temporary file. Needs a small tmpfs (root, and
// a kernel that lets this process mount); skipped where it cannot be made.
TEST(CloudIo, AFullDiskIsSaidAsOne) {
  TempDir dir;
  const std::string disk = dir.file("small_disk");
  std::filesystem::create_directories(disk);
  if (std::system(("mount -t tmpfs -o size=64k tmpfs " + disk + " 2>/dev/null").c_str()) != 0)
    GTEST_SKIP() << "cannot mount a small tmpfs here (needs root and mount rights)";
  std::vector<CloudPoint> points(20000);
  for (std::size_t i = 0; i < points.size(); ++i) {
    points[i].position_mm = Eigen::Vector3d(0.1 * static_cast<double>(i), 2.5, -3.25);
    points[i].timestamp_s = 1.7e9 + 0.01 * static_cast<double>(i);
  }
  const std::vector<std::pair<std::string, CloudEncoding>> paths = {{"a.pcd", CloudEncoding::kAscii},
                                                                    {"b.pcd", CloudEncoding::kBinary},
                                                                    {"c.pcd", CloudEncoding::kBinaryCompressed},
                                                                    {"d.ply", CloudEncoding::kBinary},
                                                                    {"e.ply", CloudEncoding::kAscii}};
  for (const auto& item : paths) {
    const std::string name = item.first;  // not a structured binding: the macro's lambda captures it
    const CloudEncoding encoding = item.second;
    const std::string path = disk + "/" + name;
    PIVOTAL_EXPECT_INPUT_ERROR(writeCloud(path, points, CloudMetadata{}, encoding), path + ": ",
                               "No space left on device");
    EXPECT_TRUE(std::filesystem::is_empty(disk)) << name << ": a file was left on the full disk";
  }
  EXPECT_EQ(std::system(("umount " + disk).c_str()), 0);
}

TEST(CloudIo, EmptyCloudRoundTrips) {
  TempDir dir;
  for (const char* name : {"e.pcd", "e.ply"}) {
    writeCloud(dir.file(name), {}, {});
    EXPECT_TRUE(readCloud(dir.file(name)).empty()) << name;
  }
}

TEST(CloudIo, ForeignCloudsWithOnlyXyzRead) {
  TempDir dir;
  writeFile(dir.file("f.pcd"),
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2 3\n4.5 5 -6\n");
  writeFile(dir.file("f.ply"),
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
            "property double z\nproperty uchar red\nend_header\n1 2 3 255\n4.5 5 -6 0\n");
  for (const char* name : {"f.pcd", "f.ply"}) {
    CloudMetadata meta;
    const auto pts = readCloud(dir.file(name), &meta);
    ASSERT_EQ(pts.size(), 2u) << name;
    EXPECT_EQ(pts[1].position_mm, Eigen::Vector3d(4.5, 5, -6)) << name;
    EXPECT_EQ(pts[1].frame, -1);
    EXPECT_TRUE(std::isnan(pts[1].distance_mm));
    EXPECT_EQ(meta.frame, "tracker");
  }
}

TEST(CloudIo, HostileFilesGiveInputError) {
  TempDir dir;
  const std::string pcd_head = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  const std::vector<std::pair<std::string, std::string>> files = {
      {"empty.pcd", ""},
      {"empty.ply", ""},
      {"header_only.pcd", pcd_head + "WIDTH 1000\nHEIGHT 1\nPOINTS 1000\nDATA binary\n"},
      {"no_data_line.pcd", pcd_head + "WIDTH 1\n"},
      {"too_many.pcd",
       pcd_head + "WIDTH 1000000000\nHEIGHT 1\nPOINTS 1000000000\nDATA binary\n" + std::string(24, 'x')},
      {"compressed_lie.pcd",
       pcd_head + "WIDTH 10\nHEIGHT 1\nPOINTS 10\nDATA binary_compressed\n" + std::string(8, '\xff')},
      {"no_xyz.pcd", "FIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"},
      {"bad_size.pcd", "FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n"},
      {"header_only.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\nproperty float "
       "z\nend_header\n"},
      {"huge.ply",
       "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float "
       "y\nproperty float z\nend_header\n" +
           std::string(12, '\0')},
      {"bad_list.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
       "element face 1\nproperty list float int vertex_indices\nend_header\n0 0 0\n3 0 0 0\n"},
      {"list_no_name.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
       "element face 1\nproperty list uchar int\nend_header\n0 0 0\n3 0 0 0\n"},
      {"no_magic.ply", "plyx\nformat ascii 1.0\nend_header\n"},
      {"not_ended.ply", "ply\nformat ascii 1.0\nelement vertex 1\n"},
      {"unknown.xyz", "1 2 3\n"},
  };
  for (const auto& file : files) {
    // Named copies: lambdas may not capture structured bindings before C++20.
    const std::string& name = file.first;
    writeFile(dir.file(name), file.second);
    const std::string message = test::inputErrorOf([&] { readCloud(dir.file(name)); });
    EXPECT_EQ(message.rfind(dir.file(name), 0), 0u) << name << ": " << message;
  }
}

// A live capture renames a new checkpoint over the cloud while a viewer reads
// it: every read sees one whole version (its header and its points), never the
// header of one and the points of the next.
TEST(CloudIo, ReadingWhileTheFileIsReplacedSeesOneWholeVersion) {
  test::TempDir dir;
  for (const char* ext : {".pcd", ".ply"}) {
    const std::string path = dir.file(std::string("live") + ext);
    const auto cloud = [](std::size_t n) {
      std::vector<io::CloudPoint> pts(n);
      for (std::size_t i = 0; i < n; ++i)
        pts[i].position_mm = Eigen::Vector3d(static_cast<double>(n), static_cast<double>(i), 2.0);
      return pts;
    };
    io::writeCloud(path, cloud(10), {});
    std::atomic<bool> stop{false};
    std::thread writer([&] {
      for (std::size_t k = 0; !stop.load(); ++k) io::writeCloud(path, cloud(10 + 40 * (k % 8)), {});
    });
    int reads = 0;
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(1500);
    bool whole = true;
    while (std::chrono::steady_clock::now() < until && whole) {
      try {
        const auto pts = io::readCloud(path);
        // Each version's points carry its own size in x.
        for (const auto& q : pts) whole = whole && q.position_mm.x() == static_cast<double>(pts.size());
        ++reads;
      } catch (const io::InputError& e) {
        ADD_FAILURE() << ext << ": " << e.what();
        whole = false;
      }
    }
    stop = true;
    writer.join();
    EXPECT_TRUE(whole) << ext;
    EXPECT_GT(reads, 10) << ext;
  }
}

TEST(CloudIo, UnknownExtensionOnWriteIsRefused) {
  TempDir dir;
  PIVOTAL_EXPECT_INPUT_ERROR(writeCloud(dir.file("a.xyz"), randomCloud(2, 3), {}), dir.file("a.xyz"), "extension");
}

}  // namespace
}  // namespace pivotal::io
