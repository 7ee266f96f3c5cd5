// Session simulators: the truth they write agrees with the poses they write
// (g = x + R p in the reference frame), contacts lie on the mesh, the
// reference really moves, the pointer pivots while dwelling and lies still
// at rest, and the recording reads back through the PLUS reader.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>

#include "pivotal/io/open_source.h"
#include "pivotal/simulate/simulate_session.h"
#include "test_util.h"

namespace pivotal::pipeline {
namespace {

Eigen::Vector3d tipInReference(const SessionFrame& f, const Eigen::Vector3d& p) {
  return f.tracker_from_reference.inverse() * (f.tracker_from_stylus * p);  // Eq. 1, then reference_from_tracker
}

const io::Mesh& phantom() {
  static const io::Mesh mesh = makePhantomMesh(60, 72);
  return mesh;
}

// Distance from q to the nearest triangle's plane among triangles whose
// projection contains q (brute force): 0 for a point on the surface.
double distanceToSurface(const io::Mesh& mesh, const Eigen::Vector3d& q) {
  double best = 1e300;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[static_cast<std::size_t>(t[0])];
    const Eigen::Vector3d e1 = mesh.vertices[static_cast<std::size_t>(t[1])] - a;
    const Eigen::Vector3d e2 = mesh.vertices[static_cast<std::size_t>(t[2])] - a;
    const Eigen::Vector3d n = e1.cross(e2).normalized();
    const Eigen::Vector3d r = q - a - n.dot(q - a) * n;
    Eigen::Matrix<double, 3, 2> basis;
    basis << e1, e2;
    const Eigen::Vector2d uv = basis.colPivHouseholderQr().solve(r);
    if (uv.x() >= -1e-9 && uv.y() >= -1e-9 && uv.sum() <= 1.0 + 1e-9) best = std::min(best, std::abs(n.dot(q - a)));
  }
  return best;
}

TEST(SimulateSession, OptionsAreChecked) {
  SessionSimOptions o;
  EXPECT_TRUE(o.check().empty());
  o.dropout_fraction = 1.5;
  EXPECT_FALSE(o.check().empty());
  EXPECT_THROW(simulateSweepSession(phantom(), o), std::invalid_argument);
  EXPECT_THROW(simulateLandmarkSession(phantom(), {}, {"A", "B"}, SessionSimOptions{}, 3), std::invalid_argument);
}

TEST(SimulateSession, PhantomIsClosedOutwardAndReadsBack) {
  const io::Mesh m = makePhantomMesh();
  EXPECT_EQ(m.triangles.size(), 2u * 120u * 99u);
  double volume = 0.0;
  for (const auto& t : m.triangles)
    volume += m.vertices[static_cast<std::size_t>(t[0])].dot(
                  m.vertices[static_cast<std::size_t>(t[1])].cross(m.vertices[static_cast<std::size_t>(t[2])])) /
              6.0;
  EXPECT_GT(volume, 4.0e4);  // outward winding; an ellipsoid 60x42x30 holds about 3.2e5 mm³
  test::TempDir dir;
  io::writeMeshStl(dir.file("p.stl"), m);
  const io::Mesh back = io::readMesh(dir.file("p.stl"));
  EXPECT_EQ(back.triangles.size(), m.triangles.size());
  EXPECT_EQ(back.degenerate_triangles, 0u);
  EXPECT_EQ(back.vertices.size(), m.vertices.size());
}

TEST(SimulateSession, LandmarkTruthMatchesPosesWithoutNoise) {
  SessionSimOptions o;
  o.tip_radius_mm = 1.5;
  const auto sim = simulateLandmarkSession(phantom(), {}, {"A", "B", "C", "D", "E"}, o, 5);
  ASSERT_EQ(sim.landmarks.size(), 5u);
  const Pose reference_from_model = o.model_from_reference.inverse();
  std::size_t previous_last = 0;
  for (std::size_t k = 0; k < sim.landmarks.size(); ++k) {
    const auto& lm = sim.landmarks[k];
    EXPECT_LT((lm.reference_mm - reference_from_model * lm.model_mm).norm(), 1e-9);
    EXPECT_NEAR((lm.tip_center_reference_mm - lm.reference_mm).norm(), 1.5, 1e-9);
    EXPECT_GT(lm.frame_first, previous_last);  // in touch order, after travel
    previous_last = lm.frame_last;
    const double dwell_s = sim.frames[lm.frame_last].timestamp_s - sim.frames[lm.frame_first].timestamp_s;
    EXPECT_GT(dwell_s, 1.0);
    EXPECT_LT(dwell_s, 2.0);
    double span_deg = 0.0;
    const Eigen::Matrix3d q0 = sim.frames[lm.frame_first].tracker_from_reference.linear().transpose() *
                               sim.frames[lm.frame_first].tracker_from_stylus.linear();
    for (std::size_t i = lm.frame_first; i <= lm.frame_last; ++i) {
      const SessionFrame& f = sim.frames[i];
      EXPECT_EQ(f.landmark, static_cast<int>(k));
      EXPECT_LT((tipInReference(f, o.tip_offset_mm) - lm.tip_center_reference_mm).norm(), 1e-9) << i;
      const Eigen::Matrix3d q = f.tracker_from_reference.linear().transpose() * f.tracker_from_stylus.linear();
      span_deg = std::max(span_deg, rotationAngle(q0, q) * 180.0 / 3.14159265358979323846);
    }
    EXPECT_GT(span_deg, 15.0) << "the pointer pivots while dwelling";
    EXPECT_LT(span_deg, 55.0);
  }
}

TEST(SimulateSession, RestIsStillAndReferenceMoves) {
  const auto sim = simulateLandmarkSession(phantom(), {}, {}, SessionSimOptions{}, 3);
  std::size_t rest = 0;
  for (const auto& f : sim.frames) {
    if (f.phase != SessionPhase::kRest) break;
    EXPECT_TRUE(f.tracker_from_stylus.isApprox(sim.frames[0].tracker_from_stylus, 1e-12));
    ++rest;
  }
  EXPECT_EQ(rest, 80u);  // 2 s at 40 Hz
  const Pose& first = sim.frames.front().tracker_from_reference;
  const Pose& last = sim.frames.back().tracker_from_reference;
  EXPECT_GT((first.translation() - last.translation()).norm(), 5.0);
  EXPECT_GT(rotationAngle(first.linear(), last.linear()) * 180.0 / 3.14159265358979323846, 3.0);
}

TEST(SimulateSession, SweepContactsLieOnTheMeshAndMatchPoses) {
  SessionSimOptions o;
  o.tip_radius_mm = 2.0;
  o.seed = 7;
  const auto sim = simulateSweepSession(phantom(), o);
  std::size_t contacts = 0, lifts = 0, checked = 0;
  for (const auto& f : sim.frames) {
    if (f.phase == SessionPhase::kLift) ++lifts;
    if (f.phase != SessionPhase::kContact) continue;
    ++contacts;
    EXPECT_LT((tipInReference(f, o.tip_offset_mm) - f.tip_center_reference_mm).norm(), 1e-9);
    EXPECT_NEAR((f.tip_center_reference_mm - f.contact_reference_mm).norm(), 2.0, 1e-9);
    if (contacts % 10 == 0) {  // brute force over all triangles for a tenth of them
      EXPECT_LT(distanceToSurface(phantom(), o.model_from_reference * f.contact_reference_mm), 1e-9);
      // the ball centre lies outside, one radius off
      EXPECT_NEAR(distanceToSurface(phantom(), o.model_from_reference * f.tip_center_reference_mm), 2.0, 0.2);
      ++checked;
    }
  }
  EXPECT_GT(contacts, 100u);
  EXPECT_GT(lifts, 50u);
  EXPECT_GT(checked, 10u);
}

TEST(SimulateSession, NoiseAndDropoutsAreSeededAndRoughlyAsAsked) {
  SessionSimOptions o;
  o.position_noise_mm = 0.2;
  o.orientation_noise_deg = 0.1;
  o.dropout_fraction = 0.1;
  o.seed = 11;
  const auto a = simulateSweepSession(phantom(), o);
  const auto b = simulateSweepSession(phantom(), o);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  std::size_t invalid = 0;
  double sq = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    EXPECT_TRUE(a.frames[i].tracker_from_stylus.isApprox(b.frames[i].tracker_from_stylus, 0.0));
    if (a.frames[i].stylus_status != PoseStatus::kOk || a.frames[i].reference_status != PoseStatus::kOk) ++invalid;
    if (a.frames[i].phase == SessionPhase::kContact) {
      sq += (tipInReference(a.frames[i], o.tip_offset_mm) - a.frames[i].tip_center_reference_mm).squaredNorm();
      ++n;
    }
  }
  const double frac = static_cast<double>(invalid) / static_cast<double>(a.frames.size());
  EXPECT_GT(frac, 0.05);
  EXPECT_LT(frac, 0.15);
  // Tip error per axis: position noise of both tools plus orientation noise
  // over the 160 mm shaft (and the reference's lever arm): well above zero,
  // well below a millimetre.
  const double rms_axis = std::sqrt(sq / static_cast<double>(3 * n));
  EXPECT_GT(rms_axis, 0.2);
  EXPECT_LT(rms_axis, 1.0);
}

TEST(SimulateSession, RecordingReadsBackThroughThePlusReader) {
  SessionSimOptions o;
  o.dropout_fraction = 0.05;
  const auto sim = simulateLandmarkSession(phantom(), {}, {}, o, 3);
  test::TempDir dir;
  SessionNames names;
  writeSessionRecording(dir.file("s.igs.mha"), sim, names);
  io::SourceSpec spec;
  spec.path = dir.file("s.igs.mha");
  auto source = io::openSource(spec);
  const auto& tools = source->tools();
  ASSERT_EQ(tools.size(), 2u);
  const std::size_t stylus = tools[0] == "StylusToTracker" ? 0 : 1;
  io::Frame f;
  std::size_t i = 0, compared = 0;
  while (source->next(f)) {
    ASSERT_LT(i, sim.frames.size());
    const SessionFrame& s = sim.frames[i];
    EXPECT_DOUBLE_EQ(f.timestamp_s, s.timestamp_s);
    EXPECT_EQ(f.tools[stylus].status == PoseStatus::kOk, s.stylus_status == PoseStatus::kOk);
    if (f.tools[0].status == PoseStatus::kOk && f.tools[1].status == PoseStatus::kOk &&
        s.phase == SessionPhase::kDwell) {
      const Eigen::Vector3d g =
          f.tools[1 - stylus].tracker_from_tool.inverse() * (f.tools[stylus].tracker_from_tool * o.tip_offset_mm);
      EXPECT_LT((g - s.tip_center_reference_mm).norm(), 1e-9) << i;
      ++compared;
    }
    ++i;
  }
  EXPECT_EQ(i, sim.frames.size());
  EXPECT_GT(compared, 100u);
}

}  // namespace
}  // namespace pivotal::pipeline

namespace pivotal::pipeline {
namespace {

int run(const std::string& args) {
  const int status = std::system((std::string(PIVOTAL_BINARY) + " " + args + " >/dev/null 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(SimulateSessionCli, SubcommandsWriteOutputsAndExitCodesFollowTheContract) {
  test::TempDir dir;
  EXPECT_EQ(run("simulate phantom -o " + dir.file("p.stl") + " --rings 30 --segments 40"), 0);
  EXPECT_EQ(io::readMesh(dir.file("p.stl")).triangles.size(), 2u * 40u * 29u);
  EXPECT_EQ(run("simulate landmarks --mesh " + dir.file("p.stl") + " -o " + dir.file("l.igs.mha") + " --truth " +
                dir.file("l.json") + " --count 3 --labels A,B,C"),
            0);
  EXPECT_TRUE(std::filesystem::exists(dir.file("l.igs.mha")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("l.json")));
  EXPECT_EQ(run("simulate sweep --mesh " + dir.file("p.stl") + " -o " + dir.file("s.igs.mha") + " --strokes 2"), 0);
  EXPECT_EQ(run("simulate sweep --mesh " + dir.file("missing.stl") + " -o " + dir.file("x.igs.mha")), 2);
  EXPECT_EQ(run("simulate landmarks --mesh " + dir.file("p.stl") + " -o " + dir.file("y.igs.mha") +
                " --count 3 --labels A,B"),
            2);
  EXPECT_EQ(run("simulate landmarks --help"), 0);
  EXPECT_EQ(run("simulate sweep --help"), 0);
  EXPECT_EQ(run("simulate phantom --help"), 0);
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.igs.mha")));
}

}  // namespace
}  // namespace pivotal::pipeline
