// pivotal simulate landmarks|sweep --mesh MESH -o recording.igs.mha [--truth truth.json] [settings]
// pivotal simulate phantom -o phantom.stl
#include "cmd_simulate_session.h"

#include <iostream>

#include "cli_common.h"
#include "pivotal/cal/names.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/io/markups_io.h"
#include "pivotal/io/mesh_io.h"
#include "pivotal/simulate/simulate_session.h"

namespace pivotal::app {

struct SessionCommands {
  CLI::App* landmarks = nullptr;
  CLI::App* sweep = nullptr;
  CLI::App* phantom = nullptr;
  pipeline::SessionSimOptions o;
  pipeline::SessionNames names;
  std::string mesh, out, truth, model_landmarks, units = "mm";
  std::vector<double> model_from_reference, tip, points;
  std::vector<std::string> labels;
  int count = 6, rings = 100, segments = 120;
};

namespace {

void addShared(CLI::App* c, SessionCommands& s) {
  c->add_option("--mesh", s.mesh, "mesh of the phantom (STL, PLY, OBJ, VTK), model frame")->required();
  c->add_option("--units", s.units, "unit of the mesh's numbers: " + cal::joinNames(io::lengthUnitNames(), "|", "|"))
      ->capture_default_str();
  c->add_option("-o,--output", s.out, "recording to write (.igs.mha)")->required();
  c->add_option("--truth", s.truth, "truth JSON to write");
  c->add_option("--model-from-reference", s.model_from_reference, "true transform, 16 numbers row-major")->expected(16);
  c->add_option("--tip-offset-mm", s.tip, "true tip offset p (3 numbers)")->expected(3);
  c->add_option("--tip-radius-mm", s.o.tip_radius_mm, "ball tip radius")->capture_default_str();
  c->add_option("--tool", s.names.tool, "pointer name: <tool>ToTracker")->capture_default_str();
  c->add_option("--reference", s.names.reference, "reference name: <reference>ToTracker")->capture_default_str();
  c->add_option("--rate-hz", s.o.rate_hz, "frame rate")->capture_default_str();
  c->add_option("--position-noise-mm", s.o.position_noise_mm, "per-axis σ, both tools")->capture_default_str();
  c->add_option("--orientation-noise-deg", s.o.orientation_noise_deg, "per-axis σ, both tools")->capture_default_str();
  c->add_option("--dropout-fraction", s.o.dropout_fraction, "frames with one tool invalid")->capture_default_str();
  c->add_option("--rest-s", s.o.rest_s, "pointer lying still on the table first")->capture_default_str();
  c->add_option("--reference-drift-mm-per-s", s.o.reference_drift_mm_per_s, "reference sensor drift")
      ->capture_default_str();
  c->add_option("--reference-turn-deg-per-s", s.o.reference_turn_deg_per_s, "reference sensor rotation")
      ->capture_default_str();
  c->add_option("--seed", s.o.seed, "RNG seed")->capture_default_str();
}

int runSession(const SessionCommands& s, bool landmarks) {
  pipeline::SessionSimOptions o = s.o;
  if (s.tip.size() == 3) o.tip_offset_mm = Eigen::Vector3d(s.tip[0], s.tip[1], s.tip[2]);
  if (s.model_from_reference.size() == 16) {
    Eigen::Matrix4d m;
    for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = s.model_from_reference[static_cast<std::size_t>(i)];
    o.model_from_reference.matrix() = m;
    Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
    if (sanitizeRotation(r) != PoseStatus::kOk || m.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
      throw UsageError("--model-from-reference is not a rigid transform");
    o.model_from_reference.linear() = r;
  }
  requireValidOptions(landmarks ? *s.landmarks : *s.sweep, o.check());
  io::MeshReadOptions mo;
  mo.units = lengthUnitOption("--units", s.units);
  const io::Mesh mesh = io::readMesh(s.mesh, mo);
  if (io::probablyWrongUnits(mesh))
    std::cerr << "pivotal simulate: warning: " << s.mesh << " is less than 1 mm across: in metres? (try --units m)\n";
  pipeline::SessionNames names = s.names;
  names.kind = landmarks ? "landmarks" : "sweep";
  names.mesh = s.mesh;
  names.recording = s.out;
  pipeline::SessionSimulation sim;
  if (landmarks) {
    if (s.points.size() % 3 != 0) throw UsageError("--landmarks takes 3 numbers per landmark");
    std::vector<Eigen::Vector3d> points;
    for (std::size_t i = 0; i + 2 < s.points.size(); i += 3)
      points.emplace_back(s.points[i], s.points[i + 1], s.points[i + 2]);
    sim = pipeline::simulateLandmarkSession(mesh, points, s.labels, o, s.count);
  } else {
    sim = pipeline::simulateSweepSession(mesh, o);
  }
  pipeline::writeSessionRecording(s.out, sim, names);
  if (!s.truth.empty()) io::writeFileAtomic(s.truth, pipeline::sessionTruthJson(sim, o, names));
  if (!s.model_landmarks.empty()) {
    // The landmarks as the model knows them: the mesh's numbers, which 3D
    // Slicer (and pivotal register) read as LPS.
    io::MarkupSet model;
    model.space = "LPS";
    for (const auto& l : sim.landmarks) model.points.push_back({l.label, l.model_mm, ""});
    io::writeMarkupsJson(s.model_landmarks, model);
  }
  std::cerr << "pivotal simulate " << names.kind << ": wrote " << sim.frames.size() << " frames to " << s.out
            << (s.truth.empty() ? "" : " and the truth to " + s.truth) << "\n";
  return kExitOk;
}

}  // namespace

std::shared_ptr<SessionCommands> addSessionCommands(CLI::App& app) {
  auto s = std::make_shared<SessionCommands>();
  s->landmarks =
      app.add_subcommand("landmarks", "a pointer dwelling on landmarks of a mesh while pivoting, as .igs.mha");
  addShared(s->landmarks, *s);
  s->landmarks->add_option("--landmarks", s->points, "landmarks as model points: x y z x y z ...");
  s->landmarks->add_option("--model-landmarks", s->model_landmarks,
                           "write the landmarks' model points as a Slicer .mrk.json (LPS)");
  s->landmarks->add_option("--labels", s->labels, "labels in touch order, A,B,C")->delimiter(',');
  s->landmarks->add_option("--count", s->count, "landmarks to pick (well spread) when --landmarks is not given")
      ->capture_default_str();
  s->landmarks->add_option("--dwell-s", s->o.dwell_s, "time on each landmark")->capture_default_str();
  s->landmarks->add_option("--pivot-deg", s->o.pivot_deg, "pivoting about the tip while dwelling, ±")
      ->capture_default_str();
  s->landmarks->add_option("--travel-s", s->o.travel_s, "time between landmarks")->capture_default_str();
  s->landmarks->add_option("--travel-lift-mm", s->o.travel_lift_mm, "how high the tip lifts between landmarks")
      ->capture_default_str();
  s->landmarks
      ->add_option("--slide-mm", s->o.slide_mm,
                   "the tip slides this far in its divot in the middle of each dwell (a tip not held firmly)")
      ->capture_default_str();
  s->sweep = app.add_subcommand("sweep", "a pointer stroking the surface of a mesh, with lift-offs, as .igs.mha");
  addShared(s->sweep, *s);
  s->sweep->add_option("--strokes", s->o.strokes, "strokes over the surface")->capture_default_str();
  s->sweep->add_option("--stroke-length-mm", s->o.stroke_length_mm, "length of a stroke")->capture_default_str();
  s->sweep->add_option("--stroke-speed-mm-per-s", s->o.stroke_speed_mm_per_s, "tip speed")->capture_default_str();
  s->sweep->add_option("--lift-s", s->o.lift_s, "lift-off between strokes")->capture_default_str();
  s->sweep->add_option("--lift-mm", s->o.lift_mm, "lift-off height")->capture_default_str();
  s->phantom = app.add_subcommand("phantom", "write the procedurally generated phantom mesh (binary STL, mm)");
  s->phantom->add_option("-o,--output", s->out, "mesh to write (.stl)")->required();
  s->phantom->add_option("--rings", s->rings, "latitude rings")->capture_default_str()->check(CLI::Range(4, 2000));
  s->phantom->add_option("--segments", s->segments, "longitude segments")
      ->capture_default_str()
      ->check(CLI::Range(4, 2000));
  return s;
}

int runSessionCommands(const SessionCommands& s) {
  if (s.landmarks->parsed() || s.sweep->parsed())
    refuseOutputsOverInputs({{"--mesh", s.mesh}},
                            {{"-o", s.out}, {"--truth", s.truth}, {"--model-landmarks", s.model_landmarks}});
  if (s.phantom->parsed()) refuseOutputsOverInputs({}, {{"-o", s.out}});
  if (s.landmarks->parsed()) return runSession(s, true);
  if (s.sweep->parsed()) return runSession(s, false);
  if (s.phantom->parsed()) {
    const io::Mesh mesh = pipeline::makePhantomMesh(s.rings, s.segments);
    io::writeMeshStl(s.out, mesh, "pivotal phantom, mm");
    std::cerr << "pivotal simulate phantom: wrote " << mesh.triangles.size() << " triangles to " << s.out << "\n";
    return kExitOk;
  }
  return -1;
}

}  // namespace pivotal::app
