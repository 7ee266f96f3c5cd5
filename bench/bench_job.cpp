// The whole surface-registration job as a user runs it, on a large mesh: a
// bumpy torus of 1 000 000 triangles (50 MB binary STL) and a 20 000-point
// one-sided sweep (0.1 mm noise, start 5° / 5 mm off). The files are written
// once into $PIVOTAL_BENCH_DIR (default /tmp/pivotal-bench-job) so that
//
//     pivotal register --sweep DIR/sweep.pcd --mesh DIR/torus.stl --init DIR/init.txt -o DIR/out
//
// times the same job from the shell. $PIVOTAL_BENCH_TRIANGLES (default
// 1 000 000) and $PIVOTAL_BENCH_SWEEP (default 20 000) change the sizes, for
// the growth curves of scripts/bench-growth.sh (use one folder per size: the
// files are reused when present). Rows, each in this process, one after
// the other:
// - ReadBytes: the STL's bytes into memory (the floor of any reader);
// - ReadMesh: io::readMesh (parse, weld, checks);
// - IndexBuild: MeshIndex on the mesh in memory;
// - RegisterJob/10 and /20000: runRegistration from the files (reading,
//   checks, index, ICP), with 10 sweep points (everything before the ICP)
//   and the whole sweep.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pivotal/io/cloud_io.h"
#include "pivotal/io/mesh_io.h"
#include "pivotal/register/mesh_index.h"
#include "pivotal/register/register_run.h"
#include "register_scene.h"

namespace {

using namespace pivotal;

std::string benchDir() {
  const char* d = std::getenv("PIVOTAL_BENCH_DIR");
  return d != nullptr && *d != '\0' ? std::string(d) : std::string("/tmp/pivotal-bench-job");
}

// A torus (radii 60 and 20 mm) with bumps of 1.5 mm, nu × nv quads of two
// triangles each, closed.
io::Mesh bumpyTorus(int nu, int nv) {
  io::Mesh m;
  const double two_pi = 2.0 * 3.14159265358979323846;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = two_pi * i / nu, v = two_pi * j / nv;
      const double r = 20.0 + 1.5 * std::sin(7.0 * u) * std::sin(5.0 * v);
      m.vertices.emplace_back((60.0 + r * std::cos(v)) * std::cos(u), (60.0 + r * std::cos(v)) * std::sin(u),
                              r * std::sin(v));
    }
  const auto id = [&](int i, int j) { return ((i % nu) * nv) + (j % nv); };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      m.triangles.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      m.triangles.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return m;
}

long sizeFromEnv(const char* name, long fallback) {
  const char* v = std::getenv(name);
  const double n = v != nullptr ? std::atof(v) : 0.0;
  return n >= 1.0 ? static_cast<long>(n) : fallback;
}

struct JobFiles {
  std::string stl, sweep, sweep10, init;
};

const JobFiles& jobFiles() {
  static const JobFiles f = [] {
    JobFiles j;
    const std::string dir = benchDir();
    std::filesystem::create_directories(dir);
    j.stl = dir + "/torus.stl";
    j.sweep = dir + "/sweep.pcd";
    j.sweep10 = dir + "/sweep10.pcd";
    j.init = dir + "/init.txt";
    if (std::filesystem::exists(j.stl) && std::filesystem::exists(j.sweep) && std::filesystem::exists(j.sweep10) &&
        std::filesystem::exists(j.init))
      return j;
    // Written as float by the STL, read back as the job reads it.
    // nu × nv quads, nu = 2 nv (1000 × 500 for 10⁶ triangles).
    const long triangles = sizeFromEnv("PIVOTAL_BENCH_TRIANGLES", 1000000);
    const int nv = std::max(8, static_cast<int>(std::lround(std::sqrt(static_cast<double>(triangles) / 4.0))));
    io::writeMeshStl(j.stl, bumpyTorus(2 * nv, nv));
    const io::Mesh mesh = io::readMesh(j.stl);
    const auto points = static_cast<std::size_t>(sizeFromEnv("PIVOTAL_BENCH_SWEEP", 20000));
    const bench::Scene s = bench::makeScene(mesh, bench::benchPose(), points, 0, 7);
    std::vector<io::CloudPoint> cloud;
    for (const auto& p : s.sweep) cloud.push_back({p, 0.0, -1, std::nanf("")});
    io::CloudMetadata meta;
    meta.frame = "Reference";
    io::writeCloud(j.sweep, cloud, meta);
    cloud.resize(10);
    io::writeCloud(j.sweep10, cloud, meta);
    const Eigen::Matrix4d init = (bench::offset(5.0, 5.0, 11) * s.truth).matrix();
    std::ofstream out(j.init);
    out.precision(17);
    for (int r = 0; r < 4; ++r)
      out << init(r, 0) << ' ' << init(r, 1) << ' ' << init(r, 2) << ' ' << init(r, 3) << '\n';
    return j;
  }();
  return f;
}

void BM_ReadBytes(benchmark::State& state) {
  const JobFiles& f = jobFiles();
  for (auto _ : state) {
    std::ifstream in(f.stl, std::ios::binary);
    std::string bytes(std::filesystem::file_size(f.stl), '\0');
    in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    benchmark::DoNotOptimize(bytes.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * std::filesystem::file_size(f.stl)));
}
BENCHMARK(BM_ReadBytes)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ReadMesh(benchmark::State& state) {
  const JobFiles& f = jobFiles();
  std::size_t vertices = 0;
  for (auto _ : state) {
    const io::Mesh m = io::readMesh(f.stl);
    vertices = m.vertices.size();
    benchmark::DoNotOptimize(m.triangles.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * std::filesystem::file_size(f.stl)));
  state.counters["vertices"] = static_cast<double>(vertices);
}
BENCHMARK(BM_ReadMesh)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_IndexBuild(benchmark::State& state) {
  const io::Mesh mesh = io::readMesh(jobFiles().stl);
  for (auto _ : state) {
    const pipeline::MeshIndex index(mesh);
    benchmark::DoNotOptimize(&index);
  }
}
BENCHMARK(BM_IndexBuild)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RegisterJob(benchmark::State& state) {
  const JobFiles& f = jobFiles();
  pipeline::RegisterInput in;
  in.sweep = state.range(0) == 10 ? f.sweep10 : f.sweep;
  in.mesh = f.stl;
  in.init = f.init;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  const std::vector<io::CloudPoint> sweep = io::readCloud(f.sweep);
  for (const auto& p : sweep) centroid += p.position_mm / static_cast<double>(sweep.size());
  const Eigen::Isometry3d truth = bench::benchPose();
  for (auto _ : state) {
    const pipeline::RegisterRun run = pipeline::runRegistration(in);
    if (!run.solved) state.SkipWithError(run.refusal.c_str());
    if (run.surface) state.counters["iterations"] = static_cast<double>(run.surface->iterations);
    const Eigen::Isometry3d est(run.model_from_reference);
    state.counters["rot_err_deg"] = Eigen::AngleAxisd(est.linear() * truth.linear().transpose()).angle() / bench::kDeg;
    state.counters["trans_err_mm"] = (est * centroid - truth * centroid).norm();
  }
}
BENCHMARK(BM_RegisterJob)->Arg(10)->Arg(20000)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
