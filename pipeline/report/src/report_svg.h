#pragma once
// Small inline-SVG figures for the HTML report. Every figure is an <svg> with
// the id given, axis labels and <title> tooltips; nothing is fetched.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace pivotal::pipeline::svg {

std::string escape(const std::string& text);

struct Dot {
  double x = 0.0, y = 0.0;
  std::string cls;  ///< CSS class: "in", "out"
  std::string tip;  ///< tooltip
};

/// Points over x (e.g. residual over time), with an optional dashed
/// horizontal line at `line_y` (NaN: none).
std::string scatter(const std::string& id, const std::vector<Dot>& dots, const std::string& x_label,
                    const std::string& y_label, double line_y, const std::string& line_label);

/// Histogram of `values` (stacked by class: values and their classes).
std::string histogram(const std::string& id, const std::vector<double>& values, const std::vector<std::string>& classes,
                      int bins, const std::string& x_label, bool symmetric);

struct Series {
  std::string name, cls;
  std::vector<double> values;  ///< NaN: no bar
};
/// Grouped horizontal bars, one group per label.
std::string bars(const std::string& id, const std::vector<std::string>& labels, const std::vector<Series>& series,
                 const std::string& unit, double marker = -1.0, const std::string& marker_label = {});

/// Orthographic views (top, front, side) of a mesh's silhouette with points
/// coloured by signed distance (NaN: grey).
std::string views(const std::string& id, const std::vector<Eigen::Vector3d>& vertices,
                  const std::vector<Eigen::Vector3i>& triangles, const std::vector<Eigen::Vector3d>& points,
                  const std::vector<double>& distance_mm, double colour_range_mm);

}  // namespace pivotal::pipeline::svg
