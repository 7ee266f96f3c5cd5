// Surface registration side by side: pivotal's robust point-to-plane ICP on
// exact closest points (Embree BVH, index build included) against PCL 1.13's
// IterativeClosestPoint and IterativeClosestPointWithNormals and, where CMake
// found it (PIVOTAL_HAVE_OPEN3D), Open3D 0.16's point-to-plane
// RegistrationICP. The other libraries get what their users give them: a
// dense sampling of the mesh with exact normals as the target cloud. Same
// 20k-point sweep (0.1 mm noise, one side of the model, like an exposed
// bone), same ≥ 100k-triangle mesh, same initial offset. Counters: error
// against the true transform (rotation [deg], translation [mm]) and the RMS
// distance of the registered sweep to the true surface.
//
// Also: the success rate from starts out to 45°/45 mm of pivotal, PCL's
// two ICPs and Open3D from the same starts, and of pivotal started from a
// landmark registration. The global start (PCA against FPFH) is in
// bench_global.cpp; closest-point queries per second in bench_closest.cpp.

#include <benchmark/benchmark.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "pivotal/register/landmark_registration.h"
#include "pivotal/register/mesh_index.h"
#include "pivotal/register/surface_registration.h"
#include "pivotal/simulate/simulate_session.h"
#include "register_scene.h"
#include "simulate_mesh.h"
#ifdef PIVOTAL_HAVE_OPEN3D
#include "open3d_icp.h"
#endif

namespace {

using namespace pivotal;
using bench::errors;
using bench::kDeg;
using bench::offset;
using bench::Scene;

struct PclScene {
  Scene s;
  pcl::PointCloud<pcl::PointNormal>::Ptr target{new pcl::PointCloud<pcl::PointNormal>};
};

PclScene makeScene(int rings, int segments, std::size_t sweep_points, std::size_t target_points, std::uint64_t seed) {
  PclScene p;
  p.s = bench::makeScene(pipeline::makePhantomMesh(rings, segments), bench::benchPose(), sweep_points, target_points,
                         seed);
  for (std::size_t i = 0; i < p.s.target_points.size(); ++i) {
    pcl::PointNormal q;
    q.x = static_cast<float>(p.s.target_points[i].x());
    q.y = static_cast<float>(p.s.target_points[i].y());
    q.z = static_cast<float>(p.s.target_points[i].z());
    q.normal_x = static_cast<float>(p.s.target_normals[i].x());
    q.normal_y = static_cast<float>(p.s.target_normals[i].y());
    q.normal_z = static_cast<float>(p.s.target_normals[i].z());
    p.target->push_back(q);
  }
  return p;
}

const PclScene& scene() {
  static const PclScene s = makeScene(250, 260, 20000, 200000, 1);  // 130k triangles
  return s;
}

double rmsToSurface(const Scene& s, const pipeline::MeshIndex& index, const Eigen::Matrix4d& est) {
  const Eigen::Isometry3d e(est);
  double sum = 0.0;
  for (const auto& p : s.sweep_clean) {
    const double d = index.closest(e * p).distance;
    sum += d * d;
  }
  return std::sqrt(sum / static_cast<double>(s.sweep_clean.size()));
}

const pipeline::MeshIndex& evalIndex() {
  static const pipeline::MeshIndex index(scene().s.mesh);
  return index;
}

int g_iterations = 0;  // of the last pivotal registration

void report(benchmark::State& state, const Scene& s, const Eigen::Matrix4d& est) {
  const auto [rot, tra] = errors(s, est);
  state.counters["rot_err_deg"] = rot;
  state.counters["trans_err_mm"] = tra;
  state.counters["rms_true_mm"] = rmsToSurface(s, evalIndex(), est);
  if (g_iterations > 0) state.counters["iterations"] = g_iterations;
  g_iterations = 0;
}

constexpr double kStartDeg = 5.0, kStartMm = 5.0;
constexpr double kMaxCorrespondenceMm = 20.0;  // PCL's and Open3D's correspondence distance
constexpr int kMaxIterations = 100;            // ... and iteration limit

Eigen::Matrix4d oursFrom(const Scene& s, const Eigen::Isometry3d& start, const pipeline::MeshIndex& index) {
  pipeline::SurfaceRegistrationSettings settings;
  settings.threads = 2;
  const auto r = pipeline::registerSurface(index, s.sweep, start.matrix(), settings);
  g_iterations = r.iterations;
  return r.model_from_reference;
}

Eigen::Matrix4d pclFrom(const PclScene& p, const Eigen::Isometry3d& start, bool normals) {
  pcl::PointCloud<pcl::PointNormal>::Ptr src(new pcl::PointCloud<pcl::PointNormal>);
  for (const auto& x : p.s.sweep) {
    pcl::PointNormal q;
    q.x = static_cast<float>(x.x());
    q.y = static_cast<float>(x.y());
    q.z = static_cast<float>(x.z());
    q.normal_x = q.normal_y = q.normal_z = 0.0f;
    src->push_back(q);
  }
  pcl::PointCloud<pcl::PointNormal> aligned;
  const Eigen::Matrix4f guess = start.matrix().cast<float>();
  std::unique_ptr<pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal>> icp;
  if (normals)
    icp = std::make_unique<pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal>>();
  else
    icp = std::make_unique<pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal>>();
  icp->setInputSource(src);
  icp->setInputTarget(p.target);
  icp->setMaxCorrespondenceDistance(kMaxCorrespondenceMm);
  icp->setMaximumIterations(kMaxIterations);
  icp->setTransformationEpsilon(1e-10);
  icp->setEuclideanFitnessEpsilon(1e-10);
  icp->align(aligned, guess);
  return icp->getFinalTransformation().cast<double>();
}

#ifdef PIVOTAL_HAVE_OPEN3D
Eigen::Matrix4d open3dFrom(const Scene& s, const Eigen::Isometry3d& start) {
  return bench::open3dPointToPlane(s.target_points, s.target_normals, s.sweep, start.matrix(), kMaxCorrespondenceMm,
                                   kMaxIterations);
}
#endif

Eigen::Isometry3d start() { return offset(kStartDeg, kStartMm, 7) * scene().s.truth; }

void BM_Register_Pivotal(benchmark::State& state) {
  const Scene& s = scene().s;
  Eigen::Matrix4d est;
  for (auto _ : state) {
    const pipeline::MeshIndex index(s.mesh);  // the index build counts
    est = oursFrom(s, start(), index);
    benchmark::DoNotOptimize(est);
  }
  report(state, s, est);
}
BENCHMARK(BM_Register_Pivotal)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime()->Iterations(3);

// The index build alone, and the ICP alone on a prebuilt index.
void BM_Register_PivotalIndexOnly(benchmark::State& state) {
  const io::Mesh& mesh = scene().s.mesh;  // built before the clock starts
  for (auto _ : state) {
    const pipeline::MeshIndex index(mesh);
    benchmark::DoNotOptimize(&index);
  }
}
BENCHMARK(BM_Register_PivotalIndexOnly)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime()
    ->Iterations(3);

void BM_Register_PivotalIcpOnly(benchmark::State& state) {
  const Scene& s = scene().s;
  const pipeline::MeshIndex& index = evalIndex();  // built before the clock starts
  Eigen::Matrix4d est;
  for (auto _ : state) {
    est = oursFrom(s, start(), index);
    benchmark::DoNotOptimize(est);
  }
  report(state, s, est);
}
BENCHMARK(BM_Register_PivotalIcpOnly)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime()
    ->Iterations(3);

void BM_Register_PclIcp(benchmark::State& state) {
  Eigen::Matrix4d est;
  for (auto _ : state) {
    est = pclFrom(scene(), start(), false);
    benchmark::DoNotOptimize(est);
  }
  report(state, scene().s, est);
}
BENCHMARK(BM_Register_PclIcp)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_Register_PclIcpWithNormals(benchmark::State& state) {
  Eigen::Matrix4d est;
  for (auto _ : state) {
    est = pclFrom(scene(), start(), true);
    benchmark::DoNotOptimize(est);
  }
  report(state, scene().s, est);
}
BENCHMARK(BM_Register_PclIcpWithNormals)->Unit(benchmark::kMillisecond)->Iterations(1);

#ifdef PIVOTAL_HAVE_OPEN3D
// Open3D's point-to-plane ICP; its KD-tree build (inside the call) counts.
void BM_Register_Open3dPointToPlane(benchmark::State& state) {
  const Scene& s = scene().s;
  Eigen::Matrix4d est;
  for (auto _ : state) {
    est = open3dFrom(s, start());
    benchmark::DoNotOptimize(est);
  }
  report(state, s, est);
}
BENCHMARK(BM_Register_Open3dPointToPlane)->Unit(benchmark::kMillisecond)->Iterations(3);
#endif

// Success (rotation < 0.1°, translation < 0.2 mm at the sweep's centroid)
// from kStarts random starts at the given angle and shift, on a 2000-point
// subsample, every method from the same starts.
constexpr int kStarts = 25;

const PclScene& smallScene() {
  static const PclScene small = makeScene(250, 260, 2000, 200000, 2);
  return small;
}

void BM_SuccessCurve(benchmark::State& state) {
  const double amount = static_cast<double>(state.range(0));
  const PclScene& small = smallScene();
  static const pipeline::MeshIndex index(small.s.mesh);
  int ours = 0, pcl_p2p = 0, pcl_normals = 0, o3d = 0;
  for (auto _ : state) {
    ours = pcl_p2p = pcl_normals = o3d = 0;
    for (int k = 0; k < kStarts; ++k) {
      const Eigen::Isometry3d st = offset(amount, amount, 100 + static_cast<std::uint64_t>(k)) * small.s.truth;
      ours += bench::succeeded(small.s, oursFrom(small.s, st, index));
      pcl_p2p += bench::succeeded(small.s, pclFrom(small, st, false));
      pcl_normals += bench::succeeded(small.s, pclFrom(small, st, true));
#ifdef PIVOTAL_HAVE_OPEN3D
      o3d += bench::succeeded(small.s, open3dFrom(small.s, st));
#endif
    }
  }
  state.counters["pivotal"] = ours;
  state.counters["pcl_icp"] = pcl_p2p;
  state.counters["pcl_icp_normals"] = pcl_normals;
#ifdef PIVOTAL_HAVE_OPEN3D
  state.counters["open3d"] = o3d;
#else
  static_cast<void>(o3d);
#endif
  state.counters["starts"] = kStarts;
  state.SetLabel(std::to_string(static_cast<int>(amount)) + " deg and mm");
}
BENCHMARK(BM_SuccessCurve)->Arg(5)->Arg(15)->Arg(30)->Arg(45)->Unit(benchmark::kMillisecond)->Iterations(1);

// Landmark initialisation: 6 landmarks spread over the phantom (its extreme
// vertices along ±x, ±y, ±z), digitized with FLE = range(0)/10 mm (RMS 3D),
// registered (Umeyama), then the ICP from there (landmarks as the start only,
// like --landmarks-init-only), over kStarts seeds.
void BM_LandmarkInitSuccess(benchmark::State& state) {
  const double fle = static_cast<double>(state.range(0)) / 10.0;
  const Scene& s = smallScene().s;
  static const pipeline::MeshIndex index(s.mesh);
  std::vector<pipeline::LabeledPoint> model;
  for (int axis = 0; axis < 3; ++axis)
    for (const double sign : {-1.0, 1.0}) {
      const auto it = std::max_element(
          s.mesh.vertices.begin(), s.mesh.vertices.end(),
          [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return sign * a[axis] < sign * b[axis]; });
      model.push_back({"L" + std::to_string(model.size() + 1), *it});
    }
  int ok = 0;
  double worst_start_deg = 0.0, worst_start_mm = 0.0;
  for (auto _ : state) {
    ok = 0;
    for (int k = 0; k < kStarts; ++k) {
      std::mt19937_64 rng(300 + static_cast<std::uint64_t>(k));
      std::normal_distribution<double> g(0.0, fle / std::sqrt(3.0));
      std::vector<pipeline::LabeledPoint> digitized = model;
      for (auto& p : digitized) {
        const double a = g(rng), b = g(rng), c = g(rng);
        p.position_mm = s.truth.inverse() * (p.position_mm + Eigen::Vector3d(a, b, c));
      }
      const auto lm = pipeline::registerLandmarks(digitized, model);
      const auto [r0, t0] = errors(s, lm.model_from_reference);
      worst_start_deg = std::max(worst_start_deg, r0);
      worst_start_mm = std::max(worst_start_mm, t0);
      ok += bench::succeeded(s, oursFrom(s, Eigen::Isometry3d(lm.model_from_reference), index));
    }
  }
  state.counters["pivotal"] = ok;
  state.counters["starts"] = kStarts;
  state.counters["worst_start_deg"] = worst_start_deg;
  state.counters["worst_start_mm"] = worst_start_mm;
  state.SetLabel("FLE " + std::to_string(fle).substr(0, 3) + " mm");
}
BENCHMARK(BM_LandmarkInitSuccess)->Arg(10)->Arg(30)->Arg(60)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
