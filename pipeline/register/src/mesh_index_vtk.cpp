// The VTK backend of MeshIndex: vtkStaticCellLocator (uniform bins of cell
// ids, searched outwards by distance) over a vtkPolyData copy of the mesh in
// double. VTK picks the nearest cell by its own point-triangle test
// (vtkTriangle::EvaluatePosition, in double); the point and the feature
// (face, edge, vertex) on that cell are then pivotal's exact test, so both
// backends give the same kind of answer. VTK's test skips cells it finds
// degenerate (zero area), which can be the nearest ones (a collinear
// triangle away from the rest of the mesh): those are kept aside and tried
// on every query (meshes have few of them), and when nothing else remains,
// every triangle is.
#include <tbb/enumerable_thread_specific.h>
#include <vtkCellArray.h>
#include <vtkGenericCell.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkSmartPointer.h>
#include <vtkStaticCellLocator.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "mesh_index_search.h"

namespace pivotal::pipeline::detail {
namespace {

class VtkSearch final : public TriangleSearch {
 public:
  explicit VtkSearch(const SearchMesh& mesh);
  [[nodiscard]] NearestTriangle nearest(const Eigen::Vector3d& q, double radius, const NearestTriangle& start,
                                        double spare) const override;

 private:
  NearestTriangle everyTriangle(const Eigen::Vector3d& q) const;

  const SearchMesh& mesh_;
  std::vector<std::uint32_t> degenerate_;  // (near) zero area: VTK may skip them
  vtkSmartPointer<vtkPolyData> poly_;
  vtkSmartPointer<vtkStaticCellLocator> locator_;
  // FindClosestPoint needs a scratch cell per thread.
  mutable tbb::enumerable_thread_specific<vtkSmartPointer<vtkGenericCell>> cells_{
      [] { return vtkSmartPointer<vtkGenericCell>::New(); }};
};

VtkSearch::VtkSearch(const SearchMesh& mesh) : mesh_(mesh) {
  for (std::size_t t = 0; t < mesh.corners.size(); ++t) {
    const auto& c = mesh.corners[t];
    const double longest2 = std::max({(c.b - c.a).squaredNorm(), (c.c - c.a).squaredNorm(), (c.c - c.b).squaredNorm()});
    if (!((c.b - c.a).cross(c.c - c.a).squaredNorm() > 1e-20 * longest2 * longest2))
      degenerate_.push_back(static_cast<std::uint32_t>(t));
  }
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(static_cast<vtkIdType>(mesh.vertices.size()));
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
    points->SetPoint(static_cast<vtkIdType>(i), mesh.vertices[i].data());
  auto polys = vtkSmartPointer<vtkCellArray>::New();
  polys->AllocateExact(static_cast<vtkIdType>(mesh.triangles.size()),
                       static_cast<vtkIdType>(3 * mesh.triangles.size()));
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const vtkIdType ids[3] = {t[0], t[1], t[2]};
    polys->InsertNextCell(3, ids);
  }
  poly_ = vtkSmartPointer<vtkPolyData>::New();
  poly_->SetPoints(points);
  poly_->SetPolys(polys);
  // GetCell is thread-safe only once the cell table exists.
  poly_->BuildCells();
  locator_ = vtkSmartPointer<vtkStaticCellLocator>::New();
  locator_->SetDataSet(poly_);
  locator_->BuildLocator();
}

NearestTriangle VtkSearch::everyTriangle(const Eigen::Vector3d& q) const {
  NearestTriangle best;
  for (std::size_t t = 0; t < mesh_.triangles.size(); ++t) {
    const auto hit = closestOn(mesh_, static_cast<std::uint32_t>(t), q);
    const double d2 = (hit.point - q).squaredNorm();
    if (d2 < best.d2) best = {static_cast<std::uint32_t>(t), d2, hit};
  }
  return best;
}

NearestTriangle VtkSearch::nearest(const Eigen::Vector3d& q, double radius, const NearestTriangle& start,
                                   double spare) const {
  // Not used: VTK picks one of several equally near cells by its bins, and
  // a radius bounded by `start` made it pick another one than an unbounded
  // query picks (the same distance, another triangle). The answer does not
  // depend on the query's neighbours so. Its locator tells nothing of the
  // runner-up either: the clearance stays 0.
  (void)start;
  (void)spare;
  double x[3] = {q.x(), q.y(), q.z()}, closest[3];
  vtkIdType cell_id = -1;
  int sub_id = 0, inside = 0;
  double dist2 = 0.0;
  // VTK keeps a cell only when its own squared distance is strictly below
  // the squared radius, and its distance may differ from ours in the last
  // digits: a little slack (MeshIndex discards what lies beyond the radius
  // by our distance). Unbounded: the largest radius whose square is finite.
  const double r = std::isfinite(radius) ? radius * (1.0 + 1e-9) + 1e-9 * mesh_.extent
                                         : std::sqrt(std::numeric_limits<double>::max());
  const vtkIdType found =
      locator_->FindClosestPointWithinRadius(x, r, closest, cells_.local(), cell_id, sub_id, dist2, inside);
  NearestTriangle out;
  if (found && cell_id >= 0) {
    out.triangle = static_cast<std::uint32_t>(cell_id);
    out.hit = closestOn(mesh_, out.triangle, q);
    out.d2 = (out.hit.point - q).squaredNorm();
  }
  for (const std::uint32_t t : degenerate_) {
    const auto hit = closestOn(mesh_, t, q);
    const double d2 = (hit.point - q).squaredNorm();
    if (d2 < out.d2) out = {t, d2, hit};
  }
  if (!out.found() && !std::isfinite(radius)) return everyTriangle(q);
  return out;
}

}  // namespace

std::unique_ptr<TriangleSearch> makeVtkSearch(const SearchMesh& mesh) { return std::make_unique<VtkSearch>(mesh); }

}  // namespace pivotal::pipeline::detail
