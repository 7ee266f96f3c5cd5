#pragma once
// ITK transform text files (`#Insight Transform File V1.0`,
// AffineTransform_double_3_3) as 3D Slicer loads and saves them (FORMATS.md,
// "Transforms for 3D Slicer"): the file holds the transform in LPS and in the
// resampling ("from parent") direction, the inverse of the one Slicer
// displays and that moves points.

#include <Eigen/Core>
#include <string>

namespace pivotal::io {

/// F = diag(−1, −1, 1, 1): RAS ↔ LPS.
Eigen::Matrix4d rasFromLps();

/// Writes the Slicer transform node that shows `to_parent_ras` (moves points,
/// RAS) as an ITK file: Parameters = the 3×3 and the translation of
/// F · to_parent_ras⁻¹ · F, FixedParameters 0 0 0; atomically. `.tfm` or `.txt`.
/// Throws InputError naming the path (bad extension, not invertible, I/O).
void writeItkTransform(const std::string& path, const Eigen::Matrix4d& to_parent_ras);

/// Reads one AffineTransform (double or float, 3_3; also MatrixOffsetTransformBase)
/// and returns what Slicer shows: to_parent_ras, with the centre of rotation
/// (FixedParameters) applied. Throws InputError naming file and line.
Eigen::Matrix4d readItkTransform(const std::string& path);

/// The Slicer node that moves reference-side data (tracker numbers, shown
/// unchanged in RAS) onto a model whose numbers are LPS: F · model_from_reference.
Eigen::Matrix4d slicerNodeFromModelFromReference(const Eigen::Matrix4d& model_from_reference);

}  // namespace pivotal::io
