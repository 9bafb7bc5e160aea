#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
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

/// The instruction set a selection runs with. Every one gives the same answer (the tests
/// compare them with each other and with PNPOLY); the binary stays portable x86-64 and picks
/// at run time.
enum class SelectionIsa : std::uint8_t {
  kBest,    ///< the fastest the CPU has: AVX2, else scalar (a request; a result names what ran)
  kAvx512,  ///< AVX-512F: gathers and compress-stores, 16 lanes
  kAvx2,    ///< AVX2 with BMI2: gathers, and a table of permutations for the compress, 8 lanes
  kScalar,  ///< portable C++ (what a CPU without either runs, and the reference)
};
/// "avx512", "avx2", "scalar" ("best" for the request).
const char* SelectionIsaName(SelectionIsa isa);
/// What a request resolves to on this CPU: kBest is AVX2 where the CPU has it (faster than, or as
/// fast as, the AVX-512 path: keepout bench selection), and a set it lacks falls back to the next
/// below.
SelectionIsa ResolveSelectionIsa(SelectionIsa requested);

struct SelectionOptions {
  /// Worker threads; 0 uses every core for large clouds and one thread for small ones.
  int threads = 0;
  /// Use the pixel-grid path for an organised cloud whose size matches the camera image.
  /// Off: always project (for an organised cloud that is not in this camera's frame).
  bool organised_as_pixels = true;
  /// The instruction set (tests and benchmarks pin one; kBest otherwise).
  SelectionIsa isa = SelectionIsa::kBest;
};

struct SelectionResult {
  std::vector<std::uint32_t> indices;  ///< selected point indices, ascending
  std::size_t points = 0;              ///< points in the cloud
  std::size_t valid = 0;               ///< finite points with z > 0
  SelectionOutcome outcome = SelectionOutcome::kNoValidPoints;
  SelectionPath path = SelectionPath::kProjected;
  SelectionIsa isa = SelectionIsa::kScalar;  ///< the instruction set that ran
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

/// SelectPoints() with its buffers kept from one call to the next (the scratch the threads write
/// into and the result's indices), so that a repeated selection (a benchmark, a console that
/// selects each frame) does not fault fresh pages in every time. Not thread-safe: one Selector per
/// thread.
class Selector {
 public:
  /// The same answer as SelectPoints(); valid until the next call.
  /// @throws InputError as SelectPoints().
  const SelectionResult& Select(const PointCloud& cloud, const CameraModel& camera,
                                const Lasso& lasso, const SelectionOptions& options = {});

 private:
  friend SelectionResult SelectPoints(const PointCloud&, const CameraModel&, const Lasso&,
                                      const SelectionOptions&);
  std::unique_ptr<std::uint32_t[]> scratch_;  // uninitialised: only written regions are read
  std::size_t scratch_size_ = 0;
  SelectionResult result_;
};

}  // namespace keepout
