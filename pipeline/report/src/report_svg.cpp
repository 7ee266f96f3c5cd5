#include "report_svg.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "pivotal/cal/numbers.h"

namespace pivotal::pipeline::svg {
namespace {

std::string label(double v) {
  char buf[32];
  const double a = std::abs(v);
  std::snprintf(buf, sizeof buf, a >= 100 ? "%.0f" : a >= 10 ? "%.1f" : "%.2f", v);
  return buf;
}

// A tick's label with as many decimals as the step needs, so that one axis
// reads 0.0, 0.5, 1.0 (not 0.00, 5.00, 10.0).
std::string tickLabel(double v, double step) {
  const int decimals = std::clamp(static_cast<int>(-std::floor(std::log10(step) + 1e-9)), 0, 6);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, std::abs(v) < step * 1e-6 ? 0.0 : v);
  return buf;
}

// A "nice" step for about n ticks over [lo, hi].
double tickStep(double lo, double hi, int n) {
  const double span = std::max(hi - lo, 1e-12);
  const double raw = span / n;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * mag) return m * mag;
  return 10.0 * mag;
}

struct Frame {
  double w = 540, h = 240, left = 56, right = 12, top = 12, bottom = 40;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  [[nodiscard]] double px(double x) const { return left + (x - x0) / (x1 - x0) * (w - left - right); }
  [[nodiscard]] double py(double y) const { return h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom); }
};

std::string axes(const Frame& f, const std::string& x_label, const std::string& y_label) {
  std::ostringstream o;
  o << "<g class=\"axes\">";
  o << "<line x1=\"" << fixed(f.left, 1) << "\" y1=\"" << fixed(f.h - f.bottom, 1) << "\" x2=\""
    << fixed(f.w - f.right, 1) << "\" y2=\"" << fixed(f.h - f.bottom, 1) << "\"/>";
  o << "<line x1=\"" << fixed(f.left, 1) << "\" y1=\"" << fixed(f.top, 1) << "\" x2=\"" << fixed(f.left, 1)
    << "\" y2=\"" << fixed(f.h - f.bottom, 1) << "\"/>";
  const double sx = tickStep(f.x0, f.x1, 6), sy = tickStep(f.y0, f.y1, 5);
  for (double t = std::ceil(f.x0 / sx) * sx; t <= f.x1 + 1e-9; t += sx)
    o << "<text x=\"" << fixed(f.px(t), 1) << "\" y=\"" << fixed(f.h - f.bottom + 14, 1) << "\" text-anchor=\"middle\">"
      << tickLabel(t, sx) << "</text>";
  for (double t = std::ceil(f.y0 / sy) * sy; t <= f.y1 + 1e-9; t += sy)
    o << "<text x=\"" << fixed(f.left - 4, 1) << "\" y=\"" << fixed(f.py(t) + 4, 1) << "\" text-anchor=\"end\">"
      << tickLabel(t, sy) << "</text><line class=\"grid\" x1=\"" << fixed(f.left, 1) << "\" y1=\"" << fixed(f.py(t), 1)
      << "\" x2=\"" << fixed(f.w - f.right, 1) << "\" y2=\"" << fixed(f.py(t), 1) << "\"/>";
  o << "<text x=\"" << fixed((f.left + f.w - f.right) / 2, 1) << "\" y=\"" << fixed(f.h - 6, 1)
    << "\" text-anchor=\"middle\">" << escape(x_label) << "</text>";
  o << "<text transform=\"translate(12," << fixed((f.top + f.h - f.bottom) / 2, 1)
    << ") rotate(-90)\" text-anchor=\"middle\">" << escape(y_label) << "</text></g>";
  return o.str();
}

// The axis ranges travel as data-x0/x1/y0/y1, for the tests that check a
// plot is scaled to its data.
std::string open(const std::string& id, const Frame& f) {
  char range[160];
  std::snprintf(range, sizeof range, " data-x0=\"%.6g\" data-x1=\"%.6g\" data-y0=\"%.6g\" data-y1=\"%.6g\"", f.x0, f.x1,
                f.y0, f.y1);
  return "<svg id=\"" + escape(id) + "\" class=\"figure\" xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 " +
         fixed(f.w, 1) + " " + fixed(f.h, 1) + "\" width=\"" + fixed(f.w, 1) + "\" height=\"" + fixed(f.h, 1) + "\"" +
         range + ">";
}

// A note in red at the top right of a plot: what lies beyond its range.
std::string clippedNote(const Frame& f, const std::string& text) {
  return "<text class=\"limit-label clipped\" x=\"" + fixed(f.w - f.right - 4, 1) + "\" y=\"" + fixed(f.top + 10, 1) +
         "\" text-anchor=\"end\">" + escape(text) + "</text>";
}

// Diverging colour for a signed distance: blue (inside) - white - red (outside).
std::string colour(double d, double range) {
  if (!std::isfinite(d)) return "#888";
  const double t = std::clamp(d / range, -1.0, 1.0);
  int r = 255, g = 255, b = 255;
  if (t < 0) {
    r = static_cast<int>(255 * (1 + t));
    g = static_cast<int>(255 * (1 + 0.6 * t));
  } else {
    g = static_cast<int>(255 * (1 - 0.8 * t));
    b = static_cast<int>(255 * (1 - t));
  }
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", r, g, b);
  return buf;
}

}  // namespace

std::string escape(const std::string& text) {
  std::string o;
  for (char c : text) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string scatter(const std::string& id, const std::vector<Dot>& dots, const std::string& x_label,
                    const std::string& y_label, double line_y, const std::string& line_label) {
  Frame f;
  // The y range is the inliers' (and the line's), so that a few wild
  // outliers do not flatten the rest; those beyond sit clipped at the top.
  bool any_in = false;
  for (const Dot& d : dots) any_in = any_in || d.cls == "in";
  double y_top = 0.0;
  double y_all = 0.0;
  if (!dots.empty()) {
    f.x0 = f.x1 = dots.front().x;
    for (const Dot& d : dots) {
      f.x0 = std::min(f.x0, d.x);
      f.x1 = std::max(f.x1, d.x);
      y_all = std::max(y_all, d.y);
      if (!any_in || d.cls == "in") y_top = std::max(y_top, d.y);
    }
  }
  if (std::isfinite(line_y)) y_top = std::max(y_top, line_y);
  y_top = y_top > 0 ? y_top * 1.25 : 1.0;
  // Without a clipped few, the plot keeps the whole range.
  f.y1 = y_all <= y_top * 1.5 ? std::max(y_top, y_all * 1.05) : y_top;
  if (f.x1 <= f.x0) f.x1 = f.x0 + 1;
  std::ostringstream o;
  o << open(id, f) << axes(f, x_label, y_label);
  std::size_t clipped = 0;
  for (const Dot& d : dots) {
    if (d.y > f.y1) {
      ++clipped;
      o << "<path class=\"" << d.cls << " clipped\" d=\"M" << fixed(f.px(d.x) - 3, 1) << " " << fixed(f.py(f.y1) + 5, 1)
        << "h6l-3 -6z\"><title>" << escape(d.tip) << " (above the plot)</title></path>";
      continue;
    }
    o << "<circle class=\"" << d.cls << "\" cx=\"" << fixed(f.px(d.x), 1) << "\" cy=\"" << fixed(f.py(d.y), 1)
      << "\" r=\"2.2\"><title>" << escape(d.tip) << "</title></circle>";
  }
  if (std::isfinite(line_y))
    o << "<line class=\"limit\" x1=\"" << fixed(f.left, 1) << "\" y1=\"" << fixed(f.py(line_y), 1) << "\" x2=\""
      << fixed(f.w - f.right, 1) << "\" y2=\"" << fixed(f.py(line_y), 1) << "\"/><text class=\"limit-label\" x=\""
      << fixed(f.w - f.right - 4, 1) << "\" y=\"" << fixed(f.py(line_y) - 4, 1) << "\" text-anchor=\"end\">"
      << escape(line_label) << "</text>";
  if (clipped > 0)
    o << clippedNote(f, "▲ " + std::to_string(clipped) + " above " + label(f.y1) + ", up to " + label(y_all));
  o << "</svg>";
  return o.str();
}

std::string histogram(const std::string& id, const std::vector<double>& values, const std::vector<std::string>& classes,
                      int bins, const std::string& x_label, bool symmetric) {
  Frame f;
  std::vector<double> v;
  for (double x : values)
    if (std::isfinite(x)) v.push_back(x);
  std::vector<double> sorted = v;
  std::sort(sorted.begin(), sorted.end());
  // The range: the inliers' when the values are classed (with 10 % to
  // spare), else the 1st to 99th percentile, so that outliers far away do
  // not squash the rest into one bar; what lies beyond is counted at the edge.
  std::vector<double> core;
  for (std::size_t i = 0; i < values.size(); ++i)
    if (std::isfinite(values[i]) && i < classes.size() && classes[i] == "in") core.push_back(values[i]);
  double lo = 0, hi = 1;
  if (!core.empty()) {
    const auto [mn, mx] = std::minmax_element(core.begin(), core.end());
    const double a = std::max(std::abs(*mn), std::abs(*mx));
    lo = symmetric ? -a * 1.1 : std::min(0.0, *mn);
    hi = symmetric ? a * 1.1 : *mx * 1.1;
  } else if (!sorted.empty()) {
    lo = symmetric ? sorted.front() : 0.0;
    hi = sorted[std::min(sorted.size() - 1, sorted.size() * 99 / 100)];
    if (symmetric) {
      const double a = std::max(std::abs(sorted[sorted.size() / 100]), std::abs(hi));
      lo = -a;
      hi = a;
    }
  }
  if (hi <= lo) hi = lo + 1;
  std::size_t below = 0;
  std::size_t above = 0;
  for (double x : v) {
    below += x < lo ? 1 : 0;
    above += x > hi ? 1 : 0;
  }
  std::vector<std::string> kinds;
  for (const auto& c : classes)
    if (std::find(kinds.begin(), kinds.end(), c) == kinds.end()) kinds.push_back(c);
  if (kinds.empty()) kinds.push_back("in");
  std::vector<std::vector<int>> count(kinds.size(), std::vector<int>(static_cast<std::size_t>(bins), 0));
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i]) || values[i] < lo || values[i] > hi) continue;
    const double t = (values[i] - lo) / (hi - lo);
    const int b = std::clamp(static_cast<int>(t * bins), 0, bins - 1);
    const std::string& c = i < classes.size() ? classes[i] : kinds.front();
    const auto k = static_cast<std::size_t>(std::find(kinds.begin(), kinds.end(), c) - kinds.begin());
    ++count[k][static_cast<std::size_t>(b)];
  }
  int peak = 1;
  for (int b = 0; b < bins; ++b) {
    int s = 0;
    for (const auto& c : count) s += c[static_cast<std::size_t>(b)];
    peak = std::max(peak, s);
  }
  f.x0 = lo;
  f.x1 = hi;
  f.y0 = 0;
  f.y1 = peak * 1.05;
  std::ostringstream o;
  o << open(id, f) << axes(f, x_label, "count");
  const double bw = (hi - lo) / bins;
  for (int b = 0; b < bins; ++b) {
    int base = 0;
    for (std::size_t k = 0; k < kinds.size(); ++k) {
      const int n = count[k][static_cast<std::size_t>(b)];
      if (n == 0) continue;
      const double x = lo + b * bw;
      o << "<rect class=\"" << kinds[k] << "\" x=\"" << fixed(f.px(x), 1) << "\" y=\"" << fixed(f.py(base + n), 1)
        << "\" width=\"" << fixed(std::max(1.0, f.px(x + bw) - f.px(x) - 1), 1) << "\" height=\""
        << fixed(f.py(base) - f.py(base + n), 1) << "\"><title>" << label(x) << " to " << label(x + bw) << ": " << n
        << " " << escape(kinds[k]) << "</title></rect>";
      base += n;
    }
  }
  if (below + above > 0) {
    std::string note;
    if (below > 0) note += "◀ " + std::to_string(below) + " below " + label(lo);
    if (above > 0) note += (note.empty() ? "" : ", ") + std::to_string(above) + " above " + label(hi) + " ▶";
    o << clippedNote(f, note);
  }
  o << "</svg>";
  return o.str();
}

std::string bars(const std::string& id, const std::vector<std::string>& labels, const std::vector<Series>& series,
                 const std::string& unit, double marker, const std::string& marker_label) {
  Frame f;
  const double bar_h = 9, group_gap = 8;
  f.left = 90;
  f.top = 24;
  f.h =
      f.top + f.bottom + static_cast<double>(labels.size()) * (bar_h * static_cast<double>(series.size()) + group_gap);
  double hi = marker > 0 ? marker : 0.0;
  for (const auto& s : series)
    for (double v : s.values)
      if (std::isfinite(v)) hi = std::max(hi, v);
  f.x0 = 0;
  f.x1 = hi > 0 ? hi * 1.1 : 1.0;
  std::ostringstream o;
  o << open(id, f);
  // Axis along x only (the y "axis" is the labels).
  const double sx = tickStep(f.x0, f.x1, 6);
  for (double t = 0; t <= f.x1 + 1e-9; t += sx)
    o << "<line class=\"grid\" x1=\"" << fixed(f.px(t), 1) << "\" y1=\"" << fixed(f.top, 1) << "\" x2=\""
      << fixed(f.px(t), 1) << "\" y2=\"" << fixed(f.h - f.bottom, 1) << "\"/><text x=\"" << fixed(f.px(t), 1)
      << "\" y=\"" << fixed(f.h - f.bottom + 14, 1) << "\" text-anchor=\"middle\">" << label(t) << "</text>";
  o << "<text x=\"" << fixed((f.left + f.w) / 2, 1) << "\" y=\"" << fixed(f.h - 6, 1) << "\" text-anchor=\"middle\">"
    << escape(unit) << "</text>";
  double x_legend = 4;
  for (const auto& s : series) {
    o << "<rect class=\"" << s.cls << "\" x=\"" << fixed(x_legend, 1)
      << "\" y=\"4\" width=\"10\" height=\"10\"/><text x=\"" << fixed(x_legend + 14, 1) << "\" y=\"13\">"
      << escape(s.name) << "</text>";
    x_legend += 22 + 6.2 * static_cast<double>(s.name.size());
  }
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const double y0 = f.top + static_cast<double>(i) * (bar_h * static_cast<double>(series.size()) + group_gap);
    o << "<text x=\"" << fixed(f.left - 6, 1) << "\" y=\""
      << fixed(y0 + bar_h * static_cast<double>(series.size()) / 2 + 4, 1) << "\" text-anchor=\"end\">"
      << escape(labels[i]) << "</text>";
    for (std::size_t k = 0; k < series.size(); ++k) {
      const double v = i < series[k].values.size() ? series[k].values[i] : std::nan("");
      if (!std::isfinite(v)) continue;
      o << "<rect class=\"" << series[k].cls << "\" x=\"" << fixed(f.left, 1) << "\" y=\""
        << fixed(y0 + static_cast<double>(k) * bar_h, 1) << "\" width=\"" << fixed(std::max(0.5, f.px(v) - f.left), 1)
        << "\" height=\"" << fixed(bar_h - 1, 1) << "\"><title>" << escape(labels[i]) << " " << escape(series[k].name)
        << ": " << label(v) << " " << escape(unit) << "</title></rect>";
    }
  }
  if (marker > 0)
    o << "<line class=\"limit\" x1=\"" << fixed(f.px(marker), 1) << "\" y1=\"" << fixed(f.top, 1) << "\" x2=\""
      << fixed(f.px(marker), 1) << "\" y2=\"" << fixed(f.h - f.bottom, 1) << "\"/><text class=\"limit-label\" x=\""
      << fixed(f.px(marker) - 3, 1) << "\" y=\"" << fixed(f.top - 2, 1) << "\" text-anchor=\"end\">"
      << escape(marker_label) << "</text>";
  o << "</svg>";
  return o.str();
}

std::string views(const std::string& id, const std::vector<Eigen::Vector3d>& vertices,
                  const std::vector<Eigen::Vector3i>& triangles, const std::vector<Eigen::Vector3d>& points,
                  const std::vector<double>& distance_mm, double range) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max()), hi = -lo;
  // Framed by the mesh (the points where there is none): approach points far
  // from the surface would otherwise shrink the model to a corner.
  for (const auto& v : vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  if (vertices.empty())
    for (const auto& p : points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  if (vertices.empty() && points.empty()) lo = hi = Eigen::Vector3d::Zero();
  const Eigen::Vector3d pad = (hi - lo) * 0.08 + Eigen::Vector3d::Constant(1.0);
  lo -= pad;
  hi += pad;
  std::size_t outside = 0;
  for (const auto& p : points) outside += (p.array() < lo.array()).any() || (p.array() > hi.array()).any() ? 1 : 0;
  const int axes_of[3][2] = {{0, 1}, {0, 2}, {1, 2}};  // top (x, y), front (x, z), side (y, z)
  const char* names[3] = {"top (x right, y up)", "front (x right, z up)", "side (y right, z up)"};
  const double cell = 3.0;  // px per silhouette cell
  const double size = 250;  // px per view
  std::ostringstream o;
  o << "<svg id=\"" << escape(id) << "\" class=\"figure\" xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 "
    << fixed(3 * size + 40, 1) << " " << fixed(size + 60, 1) << "\" width=\"" << fixed(3 * size + 40, 1)
    << "\" height=\"" << fixed(size + 60, 1) << "\">";
  const double extent = std::max({hi.x() - lo.x(), hi.y() - lo.y(), hi.z() - lo.z(), 1e-9});
  const double scale = size / extent;
  const int n = static_cast<int>(size / cell);
  for (int v = 0; v < 3; ++v) {
    const int a = axes_of[v][0], b = axes_of[v][1];
    const double ox = 10 + v * (size + 10), oy = 20;
    auto X = [&](const Eigen::Vector3d& p) { return ox + (p[a] - lo[a]) * scale; };
    auto Y = [&](const Eigen::Vector3d& p) { return oy + size - (p[b] - lo[b]) * scale; };
    o << "<g class=\"view\" id=\"" << escape(id) << "-" << v << "\"><text x=\"" << fixed(ox, 1) << "\" y=\"14\">"
      << names[v] << "</text><rect class=\"frame\" x=\"" << fixed(ox, 1) << "\" y=\"" << fixed(oy, 1) << "\" width=\""
      << fixed(size, 1) << "\" height=\"" << fixed(size, 1) << "\"/>";
    // The mesh's silhouette: triangles rasterized into cells, drawn as runs.
    std::vector<char> grid(static_cast<std::size_t>(n * n), 0);
    for (const auto& t : triangles) {
      const Eigen::Vector2d p0((vertices[t[0]][a] - lo[a]) * scale / cell, (vertices[t[0]][b] - lo[b]) * scale / cell);
      const Eigen::Vector2d p1((vertices[t[1]][a] - lo[a]) * scale / cell, (vertices[t[1]][b] - lo[b]) * scale / cell);
      const Eigen::Vector2d p2((vertices[t[2]][a] - lo[a]) * scale / cell, (vertices[t[2]][b] - lo[b]) * scale / cell);
      const int x0 = std::max(0, static_cast<int>(std::floor(std::min({p0.x(), p1.x(), p2.x()}))));
      const int x1 = std::min(n - 1, static_cast<int>(std::floor(std::max({p0.x(), p1.x(), p2.x()}))));
      const int y0 = std::max(0, static_cast<int>(std::floor(std::min({p0.y(), p1.y(), p2.y()}))));
      const int y1 = std::min(n - 1, static_cast<int>(std::floor(std::max({p0.y(), p1.y(), p2.y()}))));
      const double area = (p1 - p0).x() * (p2 - p0).y() - (p1 - p0).y() * (p2 - p0).x();
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const Eigen::Vector2d c(x + 0.5, y + 0.5);
          auto edge = [](const Eigen::Vector2d& p, const Eigen::Vector2d& q, const Eigen::Vector2d& r) {
            return (q - p).x() * (r - p).y() - (q - p).y() * (r - p).x();
          };
          const double e0 = edge(p0, p1, c), e1 = edge(p1, p2, c), e2 = edge(p2, p0, c);
          const bool inside = area >= 0 ? (e0 >= 0 && e1 >= 0 && e2 >= 0) : (e0 <= 0 && e1 <= 0 && e2 <= 0);
          if (inside || (x == x0 && y == y0 && x0 == x1 && y0 == y1)) grid[static_cast<std::size_t>(y * n + x)] = 1;
        }
    }
    o << "<g class=\"mesh\">";
    for (int y = 0; y < n; ++y) {
      int x = 0;
      while (x < n) {
        if (grid[static_cast<std::size_t>(y * n + x)] == 0) {
          ++x;
          continue;
        }
        const int start = x;
        while (x < n && grid[static_cast<std::size_t>(y * n + x)] != 0) ++x;
        o << "<rect x=\"" << fixed(ox + start * cell, 1) << "\" y=\"" << fixed(oy + size - (y + 1) * cell, 1)
          << "\" width=\"" << fixed((x - start) * cell, 1) << "\" height=\"" << fixed(cell, 1) << "\"/>";
      }
    }
    o << "</g><g class=\"points\">";
    const std::size_t stride = std::max<std::size_t>(1, points.size() / 2500);
    for (std::size_t i = 0; i < points.size(); i += stride) {
      if ((points[i].array() < lo.array()).any() || (points[i].array() > hi.array()).any()) continue;
      const double d = i < distance_mm.size() ? distance_mm[i] : std::nan("");
      o << "<circle cx=\"" << fixed(X(points[i]), 1) << "\" cy=\"" << fixed(Y(points[i]), 1) << "\" r=\"1.6\" fill=\""
        << colour(d, range) << "\"/>";
    }
    o << "</g></g>";
  }
  // Colour bar.
  const double bx = 10, by = size + 34, bw = 240;
  for (int k = 0; k < 24; ++k) {
    const double d = -range + (2 * range) * (k + 0.5) / 24;
    o << "<rect x=\"" << fixed(bx + k * bw / 24, 1) << "\" y=\"" << fixed(by, 1) << "\" width=\""
      << fixed(bw / 24 + 0.5, 1) << "\" height=\"10\" fill=\"" << colour(d, range) << "\"/>";
  }
  o << "<text x=\"" << fixed(bx, 1) << "\" y=\"" << fixed(by + 22, 1) << "\">" << label(-range)
    << " mm (inside)</text><text x=\"" << fixed(bx + bw, 1) << "\" y=\"" << fixed(by + 22, 1)
    << "\" text-anchor=\"end\">+" << label(range) << " mm (outside)</text><text x=\"" << fixed(bx + bw + 16, 1)
    << "\" y=\"" << fixed(by + 9, 1)
    << "\">signed distance to the mesh (grey: the mesh; dark "
       "grey: no distance)</text>";
  // A scale bar of a round length, about a quarter of a view.
  const double bar_mm = tickStep(0.0, extent / 4.0, 1);
  const double sx0 = bx + bw + 16;
  o << "<g class=\"scale-bar\"><line x1=\"" << fixed(sx0, 1) << "\" y1=\"" << fixed(by + 20, 1) << "\" x2=\""
    << fixed(sx0 + bar_mm * scale, 1) << "\" y2=\"" << fixed(by + 20, 1)
    << "\" stroke=\"#1b1f24\" stroke-width=\"2\"/><text x=\"" << fixed(sx0 + bar_mm * scale + 6, 1) << "\" y=\""
    << fixed(by + 24, 1) << "\">" << tickLabel(bar_mm, bar_mm) << " mm</text></g>";
  if (outside > 0)
    o << "<text class=\"limit-label clipped\" x=\"" << fixed(3 * size + 30, 1) << "\" y=\"" << fixed(by + 24, 1)
      << "\" text-anchor=\"end\">" << outside << " points beyond the mesh's frame not drawn</text>";
  o << "</svg>";
  return o.str();
}

}  // namespace pivotal::pipeline::svg
