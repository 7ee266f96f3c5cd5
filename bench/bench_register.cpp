// Surface registration side by side: pivotal's robust point-to-plane ICP on
// exact closest points (Embree BVH, index build included) against PCL 1.13's
// IterativeClosestPoint and IterativeClosestPointWithNormals, which get what a
// PCL user gives them: a dense sampling of the mesh with normals as target.
// Same 20k-point sweep (0.1 mm noise, one side of the model, like an exposed
// bone), same ≥ 100k-triangle mesh, same initial offset. Counters: error
// against the true transform (rotation [deg], translation [mm]) and the RMS
// distance of the registered sweep to the true surface.
//
// Also: the success rate from starts out to 45°/45 mm next to PCL's ICP; the
// global start's success rate. (Closest-point queries per second: bench_closest.) Open3D is not a Debian 12 package
// installed here (libopen3d-dev), so it is not compared.

#include <benchmark/benchmark.h>

#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "pivotal/pipeline/mesh_index.h"
#include "pivotal/pipeline/simulate_session.h"
#include "pivotal/pipeline/surface_registration.h"
#include "simulate_mesh.h"

namespace {

using namespace pivotal;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct Scene {
  io::Mesh mesh;
  std::vector<Eigen::Vector3d> sweep;        // reference frame, noisy
  std::vector<Eigen::Vector3d> sweep_clean;  // reference frame, on the surface
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  pcl::PointCloud<pcl::PointNormal>::Ptr target{new pcl::PointCloud<pcl::PointNormal>};
};

// 20k sweep points on the +z side of the phantom (normal·z > 0.2), 0.1 mm noise.
Scene makeScene(int rings, int segments, std::size_t sweep_points, std::size_t target_points, std::uint64_t seed) {
  Scene s;
  s.mesh = pipeline::makePhantomMesh(rings, segments);
  const pipeline::detail::MeshGeometry geo(s.mesh);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 0.1);
  s.truth.linear() = Eigen::AngleAxisd(0.8, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  s.truth.translation() = Eigen::Vector3d(40.0, -25.0, -950.0);
  const Eigen::Isometry3d reference_from_model = s.truth.inverse();
  while (s.sweep.size() < sweep_points) {
    const auto p = geo.sample(rng);
    if (p.normal.z() < 0.2) continue;
    const double nx = g(rng), ny = g(rng), nz = g(rng);
    s.sweep_clean.push_back(reference_from_model * p.point);
    s.sweep.push_back(reference_from_model * (p.point + Eigen::Vector3d(nx, ny, nz)));
  }
  for (std::size_t i = 0; i < target_points; ++i) {
    const auto p = geo.sample(rng);
    pcl::PointNormal q;
    q.x = static_cast<float>(p.point.x());
    q.y = static_cast<float>(p.point.y());
    q.z = static_cast<float>(p.point.z());
    q.normal_x = static_cast<float>(p.normal.x());
    q.normal_y = static_cast<float>(p.normal.y());
    q.normal_z = static_cast<float>(p.normal.z());
    s.target->push_back(q);
  }
  return s;
}

const Scene& scene() {
  static const Scene s = makeScene(250, 260, 20000, 200000, 1);  // 130k triangles
  return s;
}

Eigen::Isometry3d offset(double angle_deg, double shift_mm, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  const double ax = g(rng), ay = g(rng), az = g(rng), tx = g(rng), ty = g(rng), tz = g(rng);
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  d.linear() = Eigen::AngleAxisd(angle_deg * kDeg, Eigen::Vector3d(ax, ay, az).normalized()).toRotationMatrix();
  d.translation() = shift_mm * Eigen::Vector3d(tx, ty, tz).normalized();
  return d;
}

// Rotation [deg] and translation at the sweep's centroid [mm] against the truth.
std::pair<double, double> errors(const Scene& s, const Eigen::Matrix4d& est) {
  const Eigen::Isometry3d e(est);
  const double rot = Eigen::AngleAxisd(e.linear() * s.truth.linear().transpose()).angle() / kDeg;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : s.sweep_clean) c += p;
  c /= static_cast<double>(s.sweep_clean.size());
  return {rot, (e * c - s.truth * c).norm()};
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
  static const pipeline::MeshIndex index(scene().mesh);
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

Eigen::Matrix4d oursFrom(const Scene& s, const Eigen::Isometry3d& start, const pipeline::MeshIndex& index) {
  pipeline::SurfaceRegistrationSettings settings;
  settings.threads = 2;
  const auto r = pipeline::registerSurface(index, s.sweep, start.matrix(), settings);
  g_iterations = r.iterations;
  return r.model_from_reference;
}

Eigen::Matrix4d pclFrom(const Scene& s, const Eigen::Isometry3d& start, bool normals, int max_iterations = 100) {
  pcl::PointCloud<pcl::PointNormal>::Ptr src(new pcl::PointCloud<pcl::PointNormal>);
  for (const auto& p : s.sweep) {
    pcl::PointNormal q;
    q.x = static_cast<float>(p.x());
    q.y = static_cast<float>(p.y());
    q.z = static_cast<float>(p.z());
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
  icp->setInputTarget(s.target);
  icp->setMaxCorrespondenceDistance(20.0);
  icp->setMaximumIterations(max_iterations);
  icp->setTransformationEpsilon(1e-10);
  icp->setEuclideanFitnessEpsilon(1e-10);
  icp->align(aligned, guess);
  return icp->getFinalTransformation().cast<double>();
}

Eigen::Isometry3d start() { return offset(kStartDeg, kStartMm, 7) * scene().truth; }

void BM_Register_Pivotal(benchmark::State& state) {
  const Scene& s = scene();
  Eigen::Matrix4d est;
  for (auto _ : state) {
    const pipeline::MeshIndex index(s.mesh);  // the index build counts
    est = oursFrom(s, start(), index);
    benchmark::DoNotOptimize(est);
  }
  report(state, s, est);
}
BENCHMARK(BM_Register_Pivotal)->Unit(benchmark::kMillisecond)->Iterations(3);

// The index build alone, and the ICP alone on a prebuilt index.
void BM_Register_PivotalIndexOnly(benchmark::State& state) {
  for (auto _ : state) {
    const pipeline::MeshIndex index(scene().mesh);
    benchmark::DoNotOptimize(&index);
  }
}
BENCHMARK(BM_Register_PivotalIndexOnly)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_Register_PivotalIcpOnly(benchmark::State& state) {
  const Scene& s = scene();
  Eigen::Matrix4d est;
  for (auto _ : state) {
    est = oursFrom(s, start(), evalIndex());
    benchmark::DoNotOptimize(est);
  }
  report(state, s, est);
}
BENCHMARK(BM_Register_PivotalIcpOnly)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_Register_PclIcp(benchmark::State& state) {
  const Scene& s = scene();
  Eigen::Matrix4d est;
  for (auto _ : state) {
    est = pclFrom(s, start(), false);
    benchmark::DoNotOptimize(est);
  }
  report(state, s, est);
}
BENCHMARK(BM_Register_PclIcp)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_Register_PclIcpWithNormals(benchmark::State& state) {
  const Scene& s = scene();
  Eigen::Matrix4d est;
  for (auto _ : state) {
    est = pclFrom(s, start(), true);
    benchmark::DoNotOptimize(est);
  }
  report(state, s, est);
}
BENCHMARK(BM_Register_PclIcpWithNormals)->Unit(benchmark::kMillisecond)->Iterations(1);

// Success (rotation < 0.1°, translation < 0.2 mm at the sweep's centroid)
// from random starts at the given angle and shift, pivotal vs PCL ICP (point
// to plane, the better of the two), on a 2000-point subsample.
void BM_SuccessCurve(benchmark::State& state) {
  const double amount = static_cast<double>(state.range(0));
  static const Scene small = makeScene(250, 260, 2000, 200000, 2);
  static const pipeline::MeshIndex index(small.mesh);
  const int trials = 10;
  int ours = 0, pcl_ok = 0;
  for (auto _ : state) {
    ours = pcl_ok = 0;
    for (int k = 0; k < trials; ++k) {
      const Eigen::Isometry3d st = offset(amount, amount, 100 + static_cast<std::uint64_t>(k)) * small.truth;
      const auto [r1, t1] = errors(small, oursFrom(small, st, index));
      ours += r1 < 0.1 && t1 < 0.2;
      const auto [r2, t2] = errors(small, pclFrom(small, st, true));
      pcl_ok += r2 < 0.1 && t2 < 0.2;
    }
  }
  state.counters["pivotal_success"] = static_cast<double>(ours) / trials;
  state.counters["pcl_icp_normals_success"] = static_cast<double>(pcl_ok) / trials;
  state.SetLabel(std::to_string(static_cast<int>(amount)) + " deg and mm");
}
BENCHMARK(BM_SuccessCurve)->Arg(5)->Arg(15)->Arg(30)->Arg(45)->Unit(benchmark::kMillisecond)->Iterations(1);

// Global start: sweeps over the whole model in random poses, no initial guess.
void BM_GlobalInit(benchmark::State& state) {
  static const io::Mesh mesh = pipeline::makePhantomMesh(120, 130);
  static const pipeline::MeshIndex index(mesh);
  const pipeline::detail::MeshGeometry geo(mesh);
  const int trials = 10;
  int ok = 0;
  for (auto _ : state) {
    ok = 0;
    for (int k = 0; k < trials; ++k) {
      std::mt19937_64 rng(500 + static_cast<std::uint64_t>(k));
      const Eigen::Isometry3d truth = offset(180.0 * (k + 1) / trials, 200.0, 900 + static_cast<std::uint64_t>(k));
      std::normal_distribution<double> g(0.0, 0.1);
      std::vector<Eigen::Vector3d> pts;
      for (int i = 0; i < 3000; ++i) {
        const auto p = geo.sample(rng);
        const double a = g(rng), b = g(rng), c = g(rng);
        pts.push_back(truth.inverse() * (p.point + Eigen::Vector3d(a, b, c)));
      }
      const auto r = pipeline::registerSurfaceGlobal(index, mesh, pts, {});
      const Eigen::Isometry3d e(r.model_from_reference);
      const double rot = Eigen::AngleAxisd(e.linear() * truth.linear().transpose()).angle() / kDeg;
      ok += rot < 0.1 && (e.translation() - truth.translation()).norm() < 0.5;
    }
  }
  state.counters["global_success"] = static_cast<double>(ok) / trials;
}
BENCHMARK(BM_GlobalInit)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
