// pivotal.read_recording (every format `pivotal calibrate` and `digitize`
// read, through io::openSource), pivotal.tip_points (Eq. 1 on arrays) and
// pivotal.tip_points_from_recording (the digitizer's pairing of the pointer
// with the reference, pipeline::TipStream).
#include <limits>

#include "pivotal/calibrate/tip_stream.h"
#include "pivotal/io/open_source.h"
#include "pivotal/io/tool_file.h"
#include "py_common.h"

namespace pivotal::python {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

io::SourceSpec sourceFrom(const std::string& path, Keywords& kw) {
  io::SourceSpec spec;
  config::visit(kw.reader(), spec);
  spec.path = path;
  if (spec.path.rfind("igtl://", 0) == 0)
    throw py::value_error("a recording is read from a file; record a live igtl:// source first (pivotal record)");
  return spec;
}

py::array_t<double> posesArray(const std::vector<Pose>& poses) {
  py::array_t<double> a({static_cast<py::ssize_t>(poses.size()), py::ssize_t{4}, py::ssize_t{4}});
  auto w = a.mutable_unchecked<3>();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Matrix4d m = poses[i].matrix();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) w(static_cast<py::ssize_t>(i), r, c) = m(r, c);
  }
  return a;
}

py::dict readRecording(const std::string& path, const py::kwargs& kwargs) {
  Keywords kw(kwargs, "read_recording");
  io::SourceSpec spec = sourceFrom(path, kw);
  kw.finish();
  std::string picked;
  std::vector<double> t, trigger;
  std::vector<std::int64_t> index, line;
  std::vector<std::vector<Pose>> poses;
  std::vector<std::vector<PoseStatus>> status;
  std::unique_ptr<io::FrameSource> source;
  {
    py::gil_scoped_release unlocked;
    source = io::openSource(spec, &picked);
    const std::size_t n = source->tools().size();
    poses.resize(n);
    status.resize(n);
    io::Frame f;
    while (source->next(f)) {
      t.push_back(f.timestamp_s);
      index.push_back(f.index);
      line.push_back(f.line);
      trigger.push_back(f.trigger ? *f.trigger : kNaN);
      for (std::size_t k = 0; k < n; ++k) {
        const bool have = k < f.tools.size();
        poses[k].push_back(have ? f.tools[k].tracker_from_tool : Pose::Identity());
        status[k].push_back(have ? f.tools[k].status : PoseStatus::kMissing);
      }
    }
  }
  py::dict d;
  d["tools"] = source->tools();
  d["timestamps"] = toArray(t);
  d["indices"] = py::array_t<std::int64_t>(static_cast<py::ssize_t>(index.size()), index.data());
  d["lines"] = py::array_t<std::int64_t>(static_cast<py::ssize_t>(line.size()), line.data());
  d["trigger"] = toArray(trigger);
  py::dict pose_d, status_d;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const std::string& name = source->tools()[k];
    pose_d[py::str(name)] = posesArray(poses[k]);
    status_d[py::str(name)] = toStatusArray(status[k]);
  }
  d["poses"] = pose_d;
  d["status"] = status_d;
  d["warnings"] = source->warnings();
  d["description"] = source->describe();
  d["format_note"] = picked;
  return d;
}

Eigen::Vector3d vector3(const py::handle& v, const char* what) {
  const Array a = Array::ensure(v);
  if (!a || a.size() != 3) throw py::value_error(std::string(what) + ": expected 3 numbers");
  return {a.data()[0], a.data()[1], a.data()[2]};
}

py::array_t<double> tipPoints(const py::object& poses, const py::object& tip_offset_mm,
                              const py::object& reference_poses) {
  const std::vector<Eigen::Matrix4d> tool = matrices(poses, "poses");
  const Eigen::Vector3d p = vector3(tip_offset_mm, "tip_offset_mm");
  std::vector<Eigen::Matrix4d> reference;
  if (!reference_poses.is_none()) {
    reference = matrices(reference_poses, "reference_poses");
    if (reference.size() != tool.size()) throw py::value_error("reference_poses: expected one pose per pose");
  }
  std::vector<Eigen::Vector3d> g(tool.size());
  for (std::size_t i = 0; i < tool.size(); ++i) {
    Pose frame_from_tool(tool[i]);
    // reference_from_tool = (tracker_from_reference)⁻¹ · tracker_from_tool
    if (!reference.empty()) frame_from_tool = Pose(reference[i]).inverse(Eigen::Isometry) * frame_from_tool;
    g[i] = frame_from_tool * p;  // Eq. 1: g = x + R p
  }
  return toArray(g);
}

py::dict tipPointsFromRecording(const std::string& path, const std::string& tool, const py::object& tip_offset_mm,
                                const std::string& tool_file, const std::string& reference, const py::kwargs& kwargs) {
  Keywords kw(kwargs, "tip_points_from_recording");
  io::SourceSpec spec = sourceFrom(path, kw);
  pipeline::PairingSettings pairing;
  config::visit(kw.reader(), pairing);
  kw.check(pairing.check());
  kw.finish();
  if (tip_offset_mm.is_none() == tool_file.empty())
    throw py::value_error("give tip_offset_mm or tool_file (a tool.json or PLUS XML), one of them");
  const Eigen::Vector3d p =
      tool_file.empty() ? vector3(tip_offset_mm, "tip_offset_mm") : io::readToolFile(tool_file, tool).tip_offset_mm;
  std::vector<double> t, skew;
  std::vector<std::int64_t> index;
  std::vector<Eigen::Vector3d> g;
  std::vector<PoseStatus> status;
  std::string frame;
  {
    py::gil_scoped_release unlocked;
    pipeline::TipStream stream(io::openSource(spec), tool, reference, pairing);
    frame = stream.frameName();
    pipeline::PairedPose pose;
    while (stream.next(pose)) {
      t.push_back(pose.timestamp_s);
      index.push_back(pose.index);
      skew.push_back(pose.skew_s);
      status.push_back(pose.status);
      g.push_back(pose.status == PoseStatus::kOk ? Eigen::Vector3d(pose.frame_from_tool * p)
                                                 : Eigen::Vector3d::Constant(kNaN));
    }
  }
  py::dict d;
  d["frame"] = frame;
  d["timestamps"] = toArray(t);
  d["indices"] = py::array_t<std::int64_t>(static_cast<py::ssize_t>(index.size()), index.data());
  d["points_mm"] = toArray(g);
  d["status"] = toStatusArray(status);
  d["skew_s"] = toArray(skew);
  d["tip_offset_mm"] = toArray(p);
  return d;
}

}  // namespace

void bindRecordings(py::module_& m) {
  m.def("_read_recording", &readRecording, py::arg("path"));
  m.def("_tip_points", &tipPoints, py::arg("poses"), py::arg("tip_offset_mm"), py::arg("reference_poses") = py::none());
  m.def("_tip_points_from_recording", &tipPointsFromRecording, py::arg("path"), py::kw_only(), py::arg("tool") = "",
        py::arg("tip_offset_mm") = py::none(), py::arg("tool_file") = "", py::arg("reference") = "");
}

}  // namespace pivotal::python
