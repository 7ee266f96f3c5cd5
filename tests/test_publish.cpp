// `--publish`: pivotal as the OpenIGTLink server 3D Slicer's OpenIGTLinkIF
// connects to. The test client decodes what arrives with libopenigtlink and
// checks names, types, matrices and coordinates against what the output files
// get; a client that stops reading is dropped without the capture waiting.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <future>
#include <nlohmann/json.hpp>
#include <thread>

#include "cli_test_util.h"
#include "igtl_test_client.h"
#include "igtl_test_server.h"
#include "io_test_util.h"
#include "live_test_util.h"
#include "pivotal/io/cloud_io.h"
#include "pivotal/io/igtl_publisher.h"
#include "pivotal/io/markups_io.h"
#include "pivotal/io/tool_file.h"
#include "test_util.h"

namespace pivotal::test {
namespace {

using Clock = std::chrono::steady_clock;
const Eigen::Vector3d& kTip = kLiveTip;
constexpr double kWireTol = 2e-3;  // float32 on the wire, coordinates ~1000 mm

// Waits up to `ms` for `done`.
template <class F>
bool waitFor(F done, int ms = 5000) {
  const Clock::time_point end = Clock::now() + std::chrono::milliseconds(ms);
  while (!done() && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return done();
}

io::PublisherOptions anyPort(int stall_ms = 2000) {
  io::PublisherOptions o;
  o.listen.port = 0;
  o.stall_timeout_ms = stall_ms;
  return o;
}

Eigen::Isometry3d poseOf(int i) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(0.3 + 0.01 * i, Eigen::Vector3d(0.2, -0.5, 0.84).normalized()).toRotationMatrix();
  p.translation() = Eigen::Vector3d(1000.0 + i, -250.5, 333.25);
  return p;
}

TEST(Publish, AddressIsLoopbackUnlessOneIsGiven) {
  const io::PublishAddress a = io::parsePublishAddress("18945");
  EXPECT_EQ(a.address, "127.0.0.1");
  EXPECT_EQ(a.port, 18945);
  EXPECT_EQ(io::parsePublishAddress("0.0.0.0:7").address, "0.0.0.0");
  EXPECT_EQ(io::parsePublishAddress("localhost:7").address, "127.0.0.1");
  for (const char* bad : {"", "host:1", "70000", "1.2.3.4:", ":", "12a", "127.0.0.1:-1"})
    EXPECT_THROW(io::parsePublishAddress(bad), std::invalid_argument) << bad;
  io::IgtlPublisher pub(anyPort());
  EXPECT_EQ(pub.address(), "127.0.0.1");
  EXPECT_GT(pub.port(), 0);
  EXPECT_THROW(io::checkIgtlDeviceName("StylusTipToReference1"), std::invalid_argument);  // 21 bytes
  EXPECT_NO_THROW(io::checkIgtlDeviceName("StylusTipToReference"));
}

// Loopback by default: the port is not reachable through another interface.
TEST(Publish, ListensOnLoopbackOnlyByDefault) {
  std::string other;
  ifaddrs* list = nullptr;
  if (::getifaddrs(&list) == 0) {
    for (const ifaddrs* i = list; i != nullptr && other.empty(); i = i->ifa_next) {
      if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != AF_INET || (i->ifa_flags & IFF_LOOPBACK) != 0) continue;
      char text[INET_ADDRSTRLEN] = {0};
      ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(i->ifa_addr)->sin_addr, text, sizeof text);
      other = text;
    }
    ::freeifaddrs(list);
  }
  if (other.empty()) GTEST_SKIP() << "no IPv4 interface but loopback";
  io::IgtlPublisher pub(anyPort());
  const auto reachable = [&](const std::string& host) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(pub.port()));
    ::inet_pton(AF_INET, host.c_str(), &a.sin_addr);
    const bool ok = ::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
    ::close(fd);
    return ok;
  };
  EXPECT_TRUE(reachable("127.0.0.1"));
  EXPECT_FALSE(reachable(other)) << other;
}

TEST(Publish, TransformPointsAndPolyDataArriveAsSent) {
  io::IgtlPublisher pub(anyPort());
  IgtlTestClient client(pub.port());
  ASSERT_TRUE(client.connected());
  ASSERT_TRUE(waitFor([&] { return pub.clients() == 1; }));
  pub.publishTransform("StylusToReference", poseOf(3), 1234.5);
  pub.publishPoints("Landmarks", {{"A", {1000.25, -20.5, 7.0}, 0.3}, {"Nasion ünï", {-3.0, 4.0, 1e3}, 0.0}}, 1.0);
  const std::vector<Eigen::Vector3f> cloud = {{1, 2, 3}, {4, 5, 6}, {1000.5f, -200.25f, 30.0f}};
  pub.publishPolyData("Sweep", cloud, 2.0);
  ASSERT_TRUE(waitFor([&] { return client.received().order.size() == 3; }));
  const Received got = client.received();
  EXPECT_EQ(got.bad_crc, 0);
  EXPECT_EQ(got.order.at(0), (std::pair<std::string, std::string>("TRANSFORM", "StylusToReference")));
  EXPECT_EQ(got.order.at(1), (std::pair<std::string, std::string>("POINT", "Landmarks")));
  EXPECT_EQ(got.order.at(2), (std::pair<std::string, std::string>("POLYDATA", "Sweep")));
  EXPECT_LT((got.transforms.at("StylusToReference") - poseOf(3).matrix()).cwiseAbs().maxCoeff(), kWireTol);
  EXPECT_NEAR(got.transform_times.at("StylusToReference"), 1234.5, 1e-6);
  const std::vector<ReceivedPoint>& points = got.points.at("Landmarks");
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(points[0].name, "A");
  EXPECT_EQ(points[1].name, "Nasion ünï");
  EXPECT_LT((points[0].position_mm - Eigen::Vector3d(1000.25, -20.5, 7.0)).norm(), kWireTol);
  EXPECT_NEAR(points[0].radius, 0.3, 1e-6);
  for (const ReceivedPoint& p : points) {
    EXPECT_NE(p.group, "Unselected");  // 3D Slicer: selected
    EXPECT_GT(p.rgba[3], 0);           // 3D Slicer: visible
  }
  const ReceivedPolyData& poly = got.polydata.at("Sweep");
  ASSERT_EQ(poly.points.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_LT((poly.points[i] - cloud[i].cast<double>()).norm(), 1e-6);
  ASSERT_EQ(poly.lines.size(), 1u);
  EXPECT_EQ(poly.lines[0], (std::vector<unsigned>{0, 1, 2}));
  EXPECT_EQ(poly.vertices, 0);
}

// The tip calibration goes out once, at the start: 3D Slicer connecting
// later still gets it (and the newest of every other device).
TEST(Publish, ALateClientGetsTheNewestMessageOfEveryDevice) {
  io::IgtlPublisher pub(anyPort());
  Eigen::Isometry3d tip = Eigen::Isometry3d::Identity();
  tip.translation() = kTip;
  pub.publishTransform("StylusTipToStylus", tip, 1.0);
  for (int i = 0; i < 5; ++i) pub.publishTransform("StylusToTracker", poseOf(i), 1.0 + i);
  IgtlTestClient client(pub.port());
  ASSERT_TRUE(waitFor([&] { return client.received().order.size() == 2; }));
  const Received got = client.received();
  EXPECT_LT((got.transforms.at("StylusTipToStylus") - tip.matrix()).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((got.transforms.at("StylusToTracker") - poseOf(4).matrix()).cwiseAbs().maxCoeff(), kWireTol);
  EXPECT_EQ(got.transform_counts.at("StylusToTracker"), 1);
}

// The send policy: a client that stops reading never makes a publish call
// wait. Its queue holds one message per device (newer ones replace older
// ones), and once it has taken no byte for the stall timeout it is dropped;
// a client that reads gets everything, the newest last.
TEST(Publish, AStuckClientIsDroppedAndNeverDelaysPublishing) {
  io::IgtlPublisher pub(anyPort(300));
  IgtlTestClient stuck(pub.port(), /*stuck=*/true);
  IgtlTestClient good(pub.port());
  ASSERT_TRUE(stuck.connected() && good.connected());
  ASSERT_TRUE(waitFor([&] { return pub.clients() == 2; }));
  std::vector<Eigen::Vector3f> cloud(100000);  // 1.6 MB a message: far beyond the stuck client's buffers
  for (std::size_t i = 0; i < cloud.size(); ++i)
    cloud[i] = Eigen::Vector3f(0.01f * static_cast<float>(i), -static_cast<float>(i % 100), 5.0f);
  double slowest_s = 0.0;
  const Clock::time_point start = Clock::now();
  for (int i = 0; i < 1000; ++i) {
    const Clock::time_point t0 = Clock::now();
    pub.publishTransform("StylusToTracker", poseOf(i), 1.0 + i);
    if (i % 100 == 0) {
      cloud[0].x() = static_cast<float>(i);
      pub.publishPolyData("Sweep", cloud, 1.0 + i);
    }
    slowest_s = std::max(slowest_s, std::chrono::duration<double>(Clock::now() - t0).count());
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  const double total_s = std::chrono::duration<double>(Clock::now() - start).count();
  // A blocking send would wait for the stuck client (for ever, or 300 ms at
  // least); packing 1.6 MB takes a few ms.
  EXPECT_LT(slowest_s, 0.15);
  EXPECT_LT(total_s, 10.0);
  EXPECT_TRUE(waitFor([&] { return pub.stats().clients_dropped == 1; }, 3000));
  EXPECT_TRUE(waitFor([&] { return pub.clients() == 1; }, 3000));
  ASSERT_TRUE(waitFor([&] {
    const Received g = good.received();
    return g.transform_counts.count("StylusToTracker") > 0 &&
           (g.transforms.at("StylusToTracker") - poseOf(999).matrix()).cwiseAbs().maxCoeff() < kWireTol &&
           g.polydata.count("Sweep") > 0 && g.polydata.at("Sweep").points.at(0).x() == 900.0;
  }));
  const Received g = good.received();
  EXPECT_EQ(g.bad_crc, 0);
  EXPECT_EQ(g.polydata.at("Sweep").points.size(), cloud.size());
  const io::PublisherStats s = pub.stats();
  EXPECT_EQ(s.published, 1010);
  EXPECT_GT(s.replaced, 0);  // the stuck client's queue coalesced
}

TEST(Publish, AClientThatLeavesIsForgotten) {
  io::IgtlPublisher pub(anyPort());
  {
    IgtlTestClient client(pub.port());
    ASSERT_TRUE(waitFor([&] { return pub.clients() == 1; }));
  }
  pub.publishTransform("StylusToTracker", poseOf(0), 1.0);  // to a closed socket: no SIGPIPE
  EXPECT_TRUE(waitFor([&] { return pub.clients() == 0; }));
  EXPECT_EQ(pub.stats().clients_closed, 1);
}

// --- pivotal digitize igtl://... --publish ---

std::string toolJson(const TempDir& dir) { return liveToolJson(dir); }

// The tracker server starts after `delay_ms`, paced at `period_us`, so that
// the test client is connected to pivotal before the first pose.
std::vector<IgtlStep> paced(const std::vector<Pose>& poses, const std::string& device, std::int64_t period_us) {
  std::vector<IgtlStep> script;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    IgtlStep s;
    s.device = device;
    s.pose = poses[i];
    s.timestamp_s = 1000.0 + 0.01 * static_cast<double>(i);
    s.at_us = period_us * static_cast<std::int64_t>(i);
    script.push_back(s);
  }
  return script;
}

std::string liveArgs(const IgtlTestServer& server, const std::string& tool_file, const std::string& mode, int port) {
  return "digitize " + server.address() + " --tool Stylus --tool-file " + tool_file + " --mode " + mode +
         " --connect-timeout 5 --idle-timeout 1 --publish 127.0.0.1:" + std::to_string(port) + " ";
}

// Runs pivotal with `args` (publishing on `port`) while a test client reads;
// returns what the client got once pivotal closed the connection.
// A free port for --publish, never the tracker server's: a server started
// with a delay releases its port until it listens, and the kernel may hand
// the same free port out again.
int publishPort(const IgtlTestServer& server) {
  int port = unusedPort();
  while (port == server.port()) port = unusedPort();
  return port;
}

Received runPublishing(const std::string& args, int port, CliRun& r) {
  auto run = std::async(std::launch::async, [&args] { return runPivotal(args); });
  IgtlTestClient client(port);
  r = run.get();
  EXPECT_TRUE(client.connected());
  EXPECT_TRUE(client.waitClosed(3000));  // pivotal closes after its last messages
  return client.received();
}

TEST(LivePublish, SweepTipAndPointerReachTheClientAsTheFilesGetThem) {
  TempDir dir;
  std::vector<Pose> poses;
  for (int i = 0; i < 100; ++i) poses.push_back(strokePose(i));
  IgtlTestServer server(paced(poses, "StylusToTracker", 10000), 1000, 3000);
  const int port = publishPort(server);
  CliRun r;
  const Received got =
      runPublishing(liveArgs(server, toolJson(dir), "sweep", port) + "-o " + dir.file("s.pcd"), port, r);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("publishing OpenIGTLink on 127.0.0.1:" + std::to_string(port)), std::string::npos)
      << r.output;
  EXPECT_EQ(got.bad_crc, 0);
  ASSERT_FALSE(got.order.empty());
  EXPECT_EQ(got.order.front(), (std::pair<std::string, std::string>("TRANSFORM", "StylusTipToStylus")));
  Eigen::Matrix4d tip = Eigen::Matrix4d::Identity();
  tip.topRightCorner<3, 1>() = kTip;
  EXPECT_LT((got.transforms.at("StylusTipToStylus") - tip).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((got.transforms.at("StylusToTracker") - strokePose(99).matrix()).cwiseAbs().maxCoeff(), kWireTol);
  EXPECT_NEAR(got.transform_times.at("StylusToTracker"), 1000.99, 1e-4);
  EXPECT_GE(got.transform_counts.at("StylusToTracker"), 1);
  const std::vector<io::CloudPoint> file = io::readCloud(dir.file("s.pcd"));
  ASSERT_EQ(file.size(), 100u);
  const ReceivedPolyData& sweep = got.polydata.at("Sweep");
  ASSERT_EQ(sweep.points.size(), file.size());
  for (std::size_t i = 0; i < file.size(); ++i) EXPECT_LT((sweep.points[i] - file[i].position_mm).norm(), kWireTol);
  ASSERT_EQ(sweep.lines.size(), 1u);
  EXPECT_EQ(sweep.lines[0].size(), file.size());
  EXPECT_EQ(sweep.vertices, 0);
  // The tip calibration composed with the pointer is the digitized point.
  const Eigen::Vector4d tip_point =
      got.transforms.at("StylusToTracker") * got.transforms.at("StylusTipToStylus") * Eigen::Vector4d(0, 0, 0, 1);
  EXPECT_LT((tip_point.head<3>() - file.back().position_mm).norm(), kWireTol);
}

TEST(LivePublish, LandmarksArePointsAndTheRegistrationIsReferenceToModel) {
  TempDir dir;
  const Eigen::Vector3d a(990.0, 40.0, -30.0), b(1010.0, 45.0, -25.0);
  std::vector<Pose> poses;
  for (int i = 0; i < 50; ++i) poses.push_back(i < 20 ? pivotPose(i, a) : i < 30 ? strokePose(i) : pivotPose(i, b));
  IgtlTestServer server(paced(poses, "StylusToReference", 10000), 1000, 3000);
  Eigen::Matrix4d model_from_reference = Eigen::Matrix4d::Identity();
  model_from_reference.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  model_from_reference.topRightCorner<3, 1>() = Eigen::Vector3d(-900.0, 10.0, 5.0);
  nlohmann::json reg;
  for (int r = 0; r < 4; ++r)
    reg["model_from_reference"].push_back({model_from_reference.row(r)(0), model_from_reference.row(r)(1),
                                           model_from_reference.row(r)(2), model_from_reference.row(r)(3)});
  writeFile(dir.file("registration.json"), reg.dump());
  const int port = publishPort(server);
  CliRun r;
  const Received got =
      runPublishing(liveArgs(server, toolJson(dir), "landmarks", port) +
                        "--frame-ranges 0:19,30:49 --labels A,B --publish-registration " +
                        dir.file("registration.json") + " -o " + dir.file("l.json") + " -o " + dir.file("l.fcsv"),
                    port, r);
  ASSERT_EQ(r.code, 0) << r.output;
  std::string names;
  for (const auto& [type, device] : got.order) names += type + " " + device + "; ";
  for (const char* device : {"StylusTipToStylus", "StylusToReference", "ReferenceToModel"})
    ASSERT_EQ(got.transforms.count(device), 1u) << device << ": " << names << r.output;
  ASSERT_EQ(got.points.count("Landmarks"), 1u) << names;
  const nlohmann::json j = readJsonFile(dir.file("l.json"));
  const io::MarkupSet fcsv = io::readMarkups(dir.file("l.fcsv"));
  const std::vector<ReceivedPoint>& points = got.points.at("Landmarks");
  ASSERT_EQ(points.size(), 2u);
  ASSERT_EQ(fcsv.points.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& l = j.at("landmarks").at(i);
    EXPECT_EQ(points[i].name, l.at("label").get<std::string>());
    EXPECT_EQ(points[i].name, fcsv.points[i].label);
    const std::vector<double> xyz = l.at("position_mm").get<std::vector<double>>();
    EXPECT_LT((points[i].position_mm - Eigen::Vector3d(xyz[0], xyz[1], xyz[2])).norm(), kWireTol);
    EXPECT_LT((points[i].position_mm - fcsv.points[i].position_mm).norm(), kWireTol);
  }
  EXPECT_LT((points[0].position_mm - a).norm(), kWireTol);
  EXPECT_LT((points[1].position_mm - b).norm(), kWireTol);
  EXPECT_LT((got.transforms.at("StylusToReference") - poses.back().matrix()).cwiseAbs().maxCoeff(), kWireTol);
  // What 3D Slicer loads from pivotal register's .tfm: the model's numbers
  // are LPS, its scene RAS.
  const Eigen::Matrix4d ras_from_lps = Eigen::Vector4d(-1, -1, 1, 1).asDiagonal();
  EXPECT_LT((got.transforms.at("ReferenceToModel") - ras_from_lps * model_from_reference).cwiseAbs().maxCoeff(),
            kWireTol);
}

// The capture never waits on a client that stops reading: every pose is in
// the file, and a client that reads gets the whole sweep.
TEST(LivePublish, AStuckClientNeverDelaysTheCapture) {
  TempDir dir;
  std::vector<Pose> poses;
  for (int i = 0; i < 300; ++i) poses.push_back(strokePose(i));
  IgtlTestServer server(paced(poses, "StylusToTracker", 5000), 1000, 3000);
  const int port = publishPort(server);
  auto run = std::async(std::launch::async, [&] {
    return runPivotal(liveArgs(server, toolJson(dir), "sweep", port) + "-o " + dir.file("s.pcd"));
  });
  IgtlTestClient stuck(port, /*stuck=*/true);
  IgtlTestClient good(port);
  ASSERT_TRUE(stuck.connected() && good.connected());
  const CliRun r = run.get();
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(good.waitClosed(3000));
  const std::vector<io::CloudPoint> file = io::readCloud(dir.file("s.pcd"));
  ASSERT_EQ(file.size(), 300u);
  const Received got = good.received();
  ASSERT_EQ(got.polydata.at("Sweep").points.size(), 300u);
  EXPECT_LT((got.polydata.at("Sweep").points.back() - file.back().position_mm).norm(), kWireTol);
}

// Live calibration: the pointer while it pivots, and the tip offset of every
// fit; the last one is the tool file's.
TEST(LivePublish, CalibrateSendsThePointerAndTheTipOfEveryFit) {
  TempDir dir;
  std::vector<Pose> poses;
  for (int i = 0; i < 80; ++i) poses.push_back(pivotPose(i, Eigen::Vector3d(990.0, 40.0, -30.0)));
  IgtlTestServer server(paced(poses, "StylusToTracker", 10000), 1000, 3000);
  const int port = publishPort(server);
  CliRun r;
  const Received got = runPublishing("calibrate " + server.address() +
                                         " --tool Stylus --connect-timeout 5 --idle-timeout 1 --target-samples 20 "
                                         "--publish " +
                                         std::to_string(port) + " -o " + dir.file("t.json"),
                                     port, r);
  ASSERT_NE(r.code, 2) << r.output;
  ASSERT_EQ(got.transforms.count("StylusTipToStylus"), 1u) << r.output;
  ASSERT_EQ(got.transforms.count("StylusToTracker"), 1u) << r.output;
  const Eigen::Vector3d tip = io::readToolFile(dir.file("t.json")).tip_offset_mm;
  EXPECT_LT((got.transforms.at("StylusTipToStylus").topRightCorner<3, 1>() - tip).norm(), kWireTol);
  EXPECT_LT((got.transforms.at("StylusTipToStylus").topLeftCorner<3, 3>() - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_GE(got.transform_counts.at("StylusTipToStylus"), 2);  // a progress fit, then the final one
  // The capture may stop once the targets are met: the newest pointer is one of the poses sent.
  double nearest = 1e9;
  for (const Pose& p : poses)
    nearest = std::min(nearest, (got.transforms.at("StylusToTracker") - p.matrix()).cwiseAbs().maxCoeff());
  EXPECT_LT(nearest, kWireTol);
}

TEST(LivePublish, BadUse) {
  TempDir dir;
  const std::string tool = toolJson(dir);
  writeFile(dir.file("r.csv"), "x\n");
  CliRun r = runPivotal("digitize " + dir.file("r.csv") + " --tool-file " + tool + " --mode sweep --publish 18945 -o " +
                        dir.file("s.pcd"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--publish applies to a live igtl:// source only"), std::string::npos) << r.output;
  IgtlTestServer server({}, 0, 100);
  r = runPivotal("digitize " + server.address() + " --tool Stylus --tool-file " + tool +
                 " --mode sweep --publish host:1 -o " + dir.file("s.pcd"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--publish: 'host:1'"), std::string::npos) << r.output;
  io::IgtlPublisher taken(anyPort());
  r = runPivotal(liveArgs(server, tool, "sweep", taken.port()) + "-o " + dir.file("s.pcd"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--publish: cannot publish on 127.0.0.1:" + std::to_string(taken.port())), std::string::npos)
      << r.output;
  r = runPivotal(liveArgs(server, tool, "sweep", 0) + "--publish-registration " + dir.file("none.json") + " -o " +
                 dir.file("s.pcd"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("none.json"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace pivotal::test
