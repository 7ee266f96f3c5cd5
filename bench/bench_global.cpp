// Global start of the surface registration, no initial guess: pivotal's
// principal-axis start (registerSurfaceGlobal: 24 axis candidates, each
// refined by a short ICP, the best refined fully) against PCL 1.13's FPFH
// features + SampleConsensusPrerejective, refined by the same full pivotal
// ICP. Sweeps of 3000 points with 0.1 mm noise over the whole phantom, over
// its upper side and over one end, each in seeded random poses (any
// rotation, 200 mm away). Success: within 0.1° and 0.2 mm (at the sweep's
// centroid) of the truth after the refinement; time per registration,
// features and index build included.
//
// What PCL's user does: estimate the sweep's normals (NormalEstimationOMP,
// oriented away from the sweep's centroid, which is outward for a convex
// patch), take a uniform sampling of the mesh with its exact normals as the
// target, FPFH on both (FPFHEstimationOMP), then the prerejective RANSAC with
// the parameters of PCL's alignment tutorial scaled to this model.

#include <benchmark/benchmark.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_types.h>
#include <pcl/registration/sample_consensus_prerejective.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "pivotal/register/mesh_index.h"
#include "pivotal/register/surface_registration.h"
#include "pivotal/simulate/simulate_session.h"
#include "register_scene.h"

namespace {

using namespace pivotal;
using Cloud = pcl::PointCloud<pcl::PointNormal>;
using Features = pcl::PointCloud<pcl::FPFHSignature33>;

constexpr int kTrials = 10;
constexpr std::size_t kSweepPoints = 3000, kTargetPoints = 6000;
constexpr double kNormalRadiusMm = 6.0, kFeatureRadiusMm = 15.0;

const io::Mesh& mesh() {
  static const io::Mesh m = pipeline::makePhantomMesh(120, 130);  // 31k triangles
  return m;
}

bool oneEnd(const Eigen::Vector3d&, const Eigen::Vector3d& n) { return n.x() > 0.3; }
// A square patch of the upper side, `half` mm either way of its top centre:
// what a surgeon reaches through a small exposure of a large bone.
bench::SideFilter upperPatch(double half) {
  return [half](const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
    return n.z() > 0.2 && std::abs(p.x()) < half && std::abs(p.y()) < half;
  };
}

bench::SideFilter side(int which) {
  if (which == 0) return bench::wholeSurface;
  if (which == 1) return bench::upperSide;
  if (which == 2) return oneEnd;
  return upperPatch(which == 3 ? 15.0 : 7.5);
}
const char* sideName(int which) {
  switch (which) {
    case 0:
      return "whole surface";
    case 1:
      return "upper side (normal z > 0.2)";
    case 2:
      return "one end (normal x > 0.3)";
    case 3:
      return "30 x 30 mm patch of the upper side";
    default:
      return "15 x 15 mm patch of the upper side";
  }
}

Cloud::Ptr toCloud(const std::vector<Eigen::Vector3d>& pts, const std::vector<Eigen::Vector3d>* normals) {
  Cloud::Ptr c(new Cloud);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    pcl::PointNormal q;
    q.x = static_cast<float>(pts[i].x());
    q.y = static_cast<float>(pts[i].y());
    q.z = static_cast<float>(pts[i].z());
    const Eigen::Vector3d n = normals ? (*normals)[i] : Eigen::Vector3d::Zero();
    q.normal_x = static_cast<float>(n.x());
    q.normal_y = static_cast<float>(n.y());
    q.normal_z = static_cast<float>(n.z());
    c->push_back(q);
  }
  return c;
}

Features::Ptr fpfh(const Cloud::Ptr& cloud) {
  Features::Ptr f(new Features);
  pcl::FPFHEstimationOMP<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> est;
  est.setNumberOfThreads(2);
  est.setRadiusSearch(kFeatureRadiusMm);
  est.setInputCloud(cloud);
  est.setInputNormals(cloud);
  est.compute(*f);
  return f;
}

// FPFH + SampleConsensusPrerejective, then the full pivotal ICP.
Eigen::Matrix4d fpfhStart(const bench::Scene& s, const pipeline::MeshIndex& index, unsigned seed) {
  Cloud::Ptr src = toCloud(s.sweep, nullptr);
  pcl::NormalEstimationOMP<pcl::PointNormal, pcl::PointNormal> ne;
  ne.setNumberOfThreads(2);
  ne.setRadiusSearch(kNormalRadiusMm);
  ne.setInputCloud(src);
  Eigen::Vector4f c;
  pcl::compute3DCentroid(*src, c);
  ne.setViewPoint(c.x(), c.y(), c.z());  // towards the centroid, flipped below
  ne.compute(*src);
  for (auto& p : src->points) {
    p.normal_x = -p.normal_x;
    p.normal_y = -p.normal_y;
    p.normal_z = -p.normal_z;
  }
  // The target sampling is drawn once; its features are computed in every
  // call, as pivotal's index is built in every call.
  static const bench::Scene model = bench::makeScene(mesh(), Eigen::Isometry3d::Identity(), 0, kTargetPoints, 1);
  const Cloud::Ptr target = toCloud(model.target_points, &model.target_normals);
  const Features::Ptr target_features = fpfh(target);
  const Features::Ptr src_features = fpfh(src);
  pcl::SampleConsensusPrerejective<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> align;
  align.setInputSource(src);
  align.setSourceFeatures(src_features);
  align.setInputTarget(target);
  align.setTargetFeatures(target_features);
  align.setMaximumIterations(50000);
  align.setNumberOfSamples(3);
  align.setCorrespondenceRandomness(5);
  align.setSimilarityThreshold(0.9f);
  align.setMaxCorrespondenceDistance(3.0);
  align.setInlierFraction(0.25f);
  std::srand(seed);  // the RANSAC draws with rand()
  Cloud aligned;
  align.align(aligned);
  const Eigen::Matrix4d start = align.getFinalTransformation().cast<double>();
  return pipeline::registerSurface(index, s.sweep, start, {}).model_from_reference;
}

void BM_GlobalStart(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  int pca_ok = 0, fpfh_ok = 0;
  double pca_s = 0.0, fpfh_s = 0.0;
  for (auto _ : state) {
    pca_ok = fpfh_ok = 0;
    pca_s = fpfh_s = 0.0;
    for (int k = 0; k < kTrials; ++k) {
      const auto seed = static_cast<std::uint64_t>(900 + k);
      // Any rotation (angle uniform to 180°), 200 mm away.
      std::mt19937_64 rng(seed);
      std::uniform_real_distribution<double> u(0.0, 180.0);
      const Eigen::Isometry3d truth = bench::offset(u(rng), 200.0, seed);
      const bench::Scene trial = bench::makeScene(mesh(), truth, kSweepPoints, 0, 500 + seed, side(which));

      auto t0 = std::chrono::steady_clock::now();
      {
        const pipeline::MeshIndex index(trial.mesh);
        pca_ok += bench::succeeded(
            trial, pipeline::registerSurfaceGlobal(index, trial.mesh, trial.sweep, {}).model_from_reference);
      }
      auto t1 = std::chrono::steady_clock::now();
      {
        const pipeline::MeshIndex index(trial.mesh);
        fpfh_ok += bench::succeeded(trial, fpfhStart(trial, index, static_cast<unsigned>(seed)));
      }
      auto t2 = std::chrono::steady_clock::now();
      pca_s += std::chrono::duration<double>(t1 - t0).count();
      fpfh_s += std::chrono::duration<double>(t2 - t1).count();
    }
  }
  state.counters["pca"] = pca_ok;
  state.counters["fpfh"] = fpfh_ok;
  state.counters["trials"] = kTrials;
  state.counters["pca_ms_each"] = 1000.0 * pca_s / kTrials;
  state.counters["fpfh_ms_each"] = 1000.0 * fpfh_s / kTrials;
  state.SetLabel(sideName(which));
}
BENCHMARK(BM_GlobalStart)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Arg(4)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
