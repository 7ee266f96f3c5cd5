// pivotal register [--landmarks DIGITIZED --model-landmarks MODEL] [--sweep CLOUD --mesh MESH] [--init M.txt] -o OUT
// ...
#include <CLI/CLI.hpp>
#include <iostream>
#include <sstream>

#include "cli_common.h"
#include "pivotal/io/atomic_file.h"
#include "pivotal/register/register_run.h"

namespace pivotal::app {

int RunRegister(int argc, char** argv) {
  CLI::App app{
      "Registration: where the model is in the reference frame (model_from_reference), from labelled "
      "landmarks (paired points) and/or a surface sweep onto a mesh, with FRE, FLE, predicted TRE, "
      "leave-one-out errors and the transform's uncertainty.",
      "pivotal register"};
  pipeline::RegisterInput in;
  std::vector<std::string> outputs;
  double fle = 0.0;
  app.add_option("--landmarks", in.landmarks,
                 "digitized landmarks: what pivotal digitize wrote (.json, .mrk.json, .fcsv), or .csv");
  app.add_option("--model-landmarks", in.model_landmarks,
                 "the same labels on the model: .mrk.json, .fcsv, .json, .csv label,x,y,z");
  app.add_option("--sweep", in.sweep, "surface sweep cloud (.pcd, .ply) from pivotal digitize --mode sweep");
  app.add_option("--mesh", in.mesh, "reference mesh (.stl, .ply, .obj, .vtk); also gives the default TRE targets");
  std::string mesh_units = io::toString(in.mesh_units);
  app.add_option("--mesh-units", mesh_units,
                 "unit of the mesh's numbers: " + cal::joinNames(io::lengthUnitNames(), ", ", ", "))
      ->capture_default_str();
  app.add_option("--init", in.init, "starting model_from_reference for surface registration: 4 rows of 4 numbers");
  app.add_option("--tool-file", in.tool_file, "tool.json (tip offset covariance: the systematic TRE part; tip radius)");
  app.add_option("--tool", in.tool, "tool name when the tool file is a PLUS XML with several");
  app.add_option("--targets", in.targets,
                 "TRE targets in model space (any landmark file); default: mesh centroid and "
                 "bounding-box corners, or the landmarks' centroid");
  app.add_flag("--scale", in.scale, "similarity transform (rigid + one scale)");
  app.add_option("--fle-mm", fle, "fiducial localisation error (RMS 3D) [mm]; default: estimated from FRE");
  app.add_option("--collinearity-threshold", in.collinearity_threshold,
                 "refuse when line_spread_ratio (RMS distance from the best-fit line / RMS spread along it) is below")
      ->capture_default_str();
  app.add_option("--confidence", in.confidence_level, "level of the FLE interval")->capture_default_str();
  std::string match = pipeline::toString(in.match);
  app.add_option("--match", match,
                 "pair the landmarks by label, or by geometry alone (auto: labels missing, generic or in the "
                 "wrong order, extra or missing points; refused when the layout is too symmetric to tell)")
      ->check(CLI::IsMember(cal::namesIn(pipeline::kLandmarkMatchModeNames)))
      ->capture_default_str();
  app.add_flag("--exclude-outliers", in.exclude_outliers,
               "drop the landmarks leave-one-out flags, one at a time, register again, and report both results");
  double duplicate = 0.0;
  app.add_option("--duplicate-distance-mm", duplicate,
                 "digitized landmarks closer than this are named as the same divot touched twice (default: half "
                 "the model landmarks' smallest spacing)");
  // Surface registration (ICP to the mesh).
  double tip_radius = 0.0;
  std::string levels;
  app.add_option("--tip-radius-mm", tip_radius, "ball tip radius [mm]; default: the tool file's, else the sweep's");
  app.add_option("--max-iterations", in.surface.max_iterations, "ICP steps per coarse-to-fine level")
      ->capture_default_str();
  app.add_option("--min-rotation-deg", in.surface.min_rotation_change_deg, "converged below this rotation step [deg]")
      ->capture_default_str();
  app.add_option("--min-translation-mm", in.surface.min_translation_change_mm,
                 "converged below this translation step [mm]")
      ->capture_default_str();
  std::string kernel = pipeline::toString(in.surface.kernel);
  const std::vector<std::string> kernels = cal::namesIn(pipeline::kRobustKernelNames);
  app.add_option("--kernel", kernel, "robust weight: " + cal::joinNames(kernels, ", ", " or "))->capture_default_str();
  app.add_option("--kernel-width", in.surface.kernel_width, "kernel width in robust scales (Tukey 4.685, Huber 1.345)")
      ->capture_default_str();
  app.add_option("--trim", in.surface.trim_fraction,
                 "worst fraction of residuals left out (never within 3 robust scales)")
      ->capture_default_str();
  app.add_option("--levels", levels,
                 "coarse-to-fine sweep points per level, comma-separated, 0 = all (default 1000,5000,0)");
  app.add_option("--landmark-weight", in.surface.landmark_weight,
                 "weight of the landmarks in the joint landmarks + sweep registration")
      ->capture_default_str();
  app.add_flag("--landmarks-init-only", "use the landmarks to start the surface registration only, not jointly");
  app.add_flag("--global", in.global_init, "global start (principal axes + short ICPs) even with landmarks or --init");
  app.add_option("--threads", in.surface.threads, "closest-point search threads (0: all cores)")->capture_default_str();
  std::string mesh_index;
  app.add_option("--mesh-index", mesh_index, "closest-point BVH: embree (default when built in) or vtk")
      ->check(CLI::IsMember(cal::namesIn(pipeline::kMeshIndexBackendNames)));
  app.add_option("-o,--output", outputs,
                 "outputs by extension: registration .json; ITK transform .tfm/.txt for 3D "
                 "Slicer; registered landmarks .mrk.json")
      ->required();
  app.add_flag("-q,--quiet", "no summary on stderr");
  if (const auto code = parseCommandLine(app, "register", argc, argv)) return *code;
  return guarded("register", [&] {
    refuseOutputsOverInputs({{"--landmarks", in.landmarks},
                             {"--model-landmarks", in.model_landmarks},
                             {"--sweep", in.sweep},
                             {"--mesh", in.mesh},
                             {"--init", in.init},
                             {"--tool-file", in.tool_file},
                             {"--targets", in.targets}},
                            eachFile("-o", outputs));
    // The options that are not a plain number or flag, into the settings ...
    in.mesh_units = lengthUnitOption("--mesh-units", mesh_units);
    if (app.count("--fle-mm") > 0) in.fle_mm = fle;
    if (app.count("--duplicate-distance-mm") > 0) in.duplicate_distance_mm = duplicate;
    if (const auto m = cal::valueIn(pipeline::kLandmarkMatchModeNames, match)) in.match = *m;
    if (app.count("--tip-radius-mm") > 0) in.tip_radius_mm = tip_radius;
    if (app.count("--landmarks-init-only") > 0) in.joint = false;
    if (!mesh_index.empty()) in.mesh_index = pipeline::parseMeshIndexBackend(mesh_index);
    if (!levels.empty()) {
      in.surface.levels.clear();
      std::stringstream ss(levels);
      for (std::string item; std::getline(ss, item, ',');) {
        std::size_t used = 0;
        int n = 0;
        try {
          n = std::stoi(item, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == 0 || used != item.size()) throw UsageError("--levels: '" + item + "' is not a count");
        in.surface.levels.push_back(n);
      }
    }
    if (const auto k = pipeline::parseRobustKernel(kernel))
      in.surface.kernel = *k;
    else
      throw UsageError("--kernel must be " + cal::joinNames(kernels, ", ", " or ") + ", not \"" + kernel + "\"");
    // ... then every range check of them at once (RegisterSettings::check).
    requireValidOptions(app, in.check(),
                        {{"confidence_level", "--confidence"},
                         {"global_init", "--global"},
                         {"min_rotation_change_deg", "--min-rotation-deg"},
                         {"min_translation_change_mm", "--min-translation-mm"},
                         {"trim_fraction", "--trim"}});
    for (const auto& o : outputs) {
      pipeline::checkRegisterOutput(o);
      const std::string ext = io::outputExtension(o);
      if ((ext == ".pcd" || ext == ".ply") && in.sweep.empty())
        throw UsageError("output '" + o + "': a registered sweep needs --sweep");
    }
    const pipeline::RegisterRun run = pipeline::runRegistration(in);
    for (const auto& o : outputs) pipeline::writeRegisterOutput(run, o);
    if (app.count("--quiet") == 0) std::cerr << pipeline::registrationSummary(run);
    return run.solved ? kExitOk : kExitFailed;
  });
}

}  // namespace pivotal::app
