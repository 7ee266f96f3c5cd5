#include "pivotal/io/landmark_files.h"

#include "pivotal/io/markups_io.h"

namespace pivotal::io {

LandmarkFile readLandmarkFile(const std::string& path, LandmarkSide side) {
  io::MarkupSet set = io::readMarkups(path);
  LandmarkFile out;
  out.declared_space = set.space;
  out.frame = set.frame;
  // A file without a declared space keeps its numbers (inSpace would take it as RAS).
  if (!set.space.empty()) set = io::inSpace(set, side == LandmarkSide::kModel ? "LPS" : "RAS");
  for (const io::MarkupPoint& p : set.points)
    out.points.push_back({p.label, p.position_mm, p.uncertainty_mm, p.systematic_uncertainty_mm});
  return out;
}

}  // namespace pivotal::io
