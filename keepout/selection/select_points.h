#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "keepout/camera/camera_model.h"
#include "keepout/cloud/point_cloud.h"
#include "keepout/selection/lasso.h"

namespace keepout {

/// What a selection found, beyond the indices. An empty selection always says why.
enum class SelectionOutcome {
  kSelected,       ///< at least one point is inside the lasso
  kNothingInside,  ///< valid points exist, but none projects inside the lasso
  kNoValidPoints,  ///< the cloud is empty, or no point is finite with z > 0
};

/// How the points were placed in the image.
enum class SelectionPath {
  kPixelGrid,  ///< organised cloud of the camera's size: point (row, col) is pixel (col, row)
  kProjected,  ///< each point projected with the camera model
};

struct SelectionOptions {
  /// Worker threads; 0 uses every core for large clouds and one thread for small ones.
  int threads = 0;
  /// Use the pixel-grid path for an organised cloud whose size matches the camera image.
  /// Off: always project (for an organised cloud that is not in this camera's frame).
  bool organised_as_pixels = true;
  /// Use AVX-512 for the cell lookup where the CPU has it. Off: the portable path (the tests
  /// compare the two).
  bool vector_lookup = true;
};

struct SelectionResult {
  std::vector<std::uint32_t> indices;  ///< selected point indices, ascending
  std::size_t points = 0;              ///< points in the cloud
  std::size_t valid = 0;               ///< finite points with z > 0
  SelectionOutcome outcome = SelectionOutcome::kNoValidPoints;
  SelectionPath path = SelectionPath::kProjected;
  /// One line for a person: what was selected, or why nothing was.
  std::string Describe() const;
};

/// The points of `cloud` (in the camera's optical frame C, metres) that the surgeon's lasso
/// encloses: a point is selected iff it is finite, has z > 0, and its pixel is inside the lasso by
/// the even-odd rule (DESIGN §2). The answer is identical to SelectPointsPnpoly() (the thesis's
/// algorithm); it is computed with a LassoRaster, so that only pixels an edge crosses pay for an
/// exact test.
///
/// A lasso partly outside the image is fine (the rule applies as is).
/// @throws InputError if the lasso lies entirely outside the camera image (it was drawn for
///         another camera), or if the cloud holds 2^32 points or more.
SelectionResult SelectPoints(const PointCloud& cloud, const CameraModel& camera, const Lasso& lasso,
                             const SelectionOptions& options = {});

}  // namespace keepout
