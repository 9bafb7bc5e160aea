#include "keepout/selection/select_points.h"

#include <algorithm>
#include <limits>
#include <memory>
#include <sstream>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "keepout/common/error.h"
#include "keepout/common/parallel.h"
#include "keepout/selection/lasso_raster.h"
#include "keepout/selection/pnpoly.h"

// Vectorised loops are built for AVX-512, AVX2 and baseline x86-64, chosen at load time. Not under
// ThreadSanitizer: the clones' ifunc resolvers run before its runtime starts, and crash.
#if defined(__x86_64__) && !defined(__SANITIZE_THREAD__)
#define KEEPOUT_VECTOR_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define KEEPOUT_VECTOR_CLONES
#endif

namespace keepout {
namespace {

// Below this many points (or grid cells) a second thread costs more than it saves.
constexpr std::size_t kParallelThreshold = 100'000;

int ThreadCount(const SelectionOptions& options, std::size_t work) {
  if (options.threads > 0) return options.threads;
  if (work < kParallelThreshold) return 1;
  return ResolveThreads(0, 8);
}

// AVX-512 for the lookups below, where the CPU has it (checked once).
// Whether to take the AVX-512 lookups: asked for (tests turn it off) and the CPU has them.
bool UseAvx512(bool vector_lookup) {
#if defined(__x86_64__)
  static const bool has = __builtin_cpu_supports("avx512f");
  return vector_lookup && has;
#else
  (void)vector_lookup;
  return false;
#endif
}

// Per-thread output: indices in ascending order within the part (a region of one scratch buffer
// that the calling thread allocates, so that workers never fault fresh pages in), and the count
// of valid points.
struct Part {
  std::uint32_t* indices = nullptr;
  std::size_t selected = 0;
  std::size_t valid = 0;
};

std::vector<std::uint32_t> Concatenate(const std::vector<Part>& parts) {
  std::size_t total = 0;
  for (const Part& part : parts) total += part.selected;
  std::vector<std::uint32_t> out;
  out.reserve(total);
  for (const Part& part : parts) out.insert(out.end(), part.indices, part.indices + part.selected);
  return out;
}

KEEPOUT_VECTOR_CLONES
std::size_t CountValidPoints(const Eigen::Vector3f* __restrict points, std::size_t count) {
  std::size_t valid = 0;
  for (std::size_t i = 0; i < count; ++i) valid += IsValidCameraPoint(points[i]);
  return valid;
}

std::size_t CountValid(const std::vector<Eigen::Vector3f>& points, std::size_t begin,
                       std::size_t end) {
  return end > begin ? CountValidPoints(points.data() + begin, end - begin) : 0;
}

// A grid row, pass 1 (vectorised): each cell's code, or kOutside where the point is invalid.
// Returns the number of valid points.
KEEPOUT_VECTOR_CLONES
std::uint32_t EffectiveCodes(const Eigen::Vector3f* __restrict points,
                             const std::uint8_t* __restrict cells, std::uint32_t count,
                             std::uint8_t* __restrict codes) {
  std::uint32_t valid = 0;
  for (std::uint32_t j = 0; j < count; ++j) {
    const bool ok = IsValidCameraPoint(points[j]);
    codes[j] = ok ? cells[j] : static_cast<std::uint8_t>(0);
    valid += ok;
  }
  return valid;
}

// Pass 2, portable: appends index first + j of every inside code, and of every boundary code that
// `exact(j)` accepts, in ascending order. Branch-free except for the rare boundary codes: the
// index is written unconditionally and the count advances by 0 or 1, so that randomly ordered
// clouds cost no branch mispredictions.
template <typename Exact>
std::size_t AppendCodes(const std::uint8_t* codes, std::uint32_t count, std::uint32_t first,
                        const Exact& exact, std::uint32_t* out) {
  std::size_t n = 0;
  for (std::uint32_t j = 0; j < count; ++j) {
    const unsigned code = codes[j];
    out[n] = first + j;
    n += code == LassoRaster::kInside;
    if (code == LassoRaster::kBoundary) [[unlikely]] {
      out[n] = first + j;
      n += exact(j);
    }
  }
  return n;
}

#if defined(__x86_64__)
// Pass 2 with AVX-512, 16 codes at a time: compress-store the indices of inside codes; a group
// holding a boundary code goes through the portable loop, which keeps the order.
#pragma GCC diagnostic push
// GCC 12's own AVX-512 header trips -Wmaybe-uninitialized (its _mm512_undefined_epi32 idiom).
#if !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
template <typename Exact>
__attribute__((target("avx512f"))) std::size_t AppendCodesAvx512(const std::uint8_t* codes,
                                                                 std::uint32_t count,
                                                                 std::uint32_t first,
                                                                 const Exact& exact,
                                                                 std::uint32_t* out) {
  const __m512i one = _mm512_set1_epi32(1), two = _mm512_set1_epi32(2);
  const __m512i lanes = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  std::size_t n = 0;
  std::uint32_t j = 0;
  for (; j + 16 <= count; j += 16) {
    const __m512i code =
        _mm512_cvtepu8_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(codes + j)));
    if (_mm512_cmpeq_epi32_mask(code, two) != 0) [[unlikely]] {
      n += AppendCodes(
          codes + j, 16, first + j, [&](std::uint32_t k) { return exact(j + k); }, out + n);
      continue;
    }
    const __mmask16 inside = _mm512_cmpeq_epi32_mask(code, one);
    _mm512_mask_compressstoreu_epi32(
        out + n, inside, _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(first + j)), lanes));
    n += static_cast<std::size_t>(__builtin_popcount(inside));
  }
  return n + AppendCodes(
                 codes + j, count - j, first + j, [&](std::uint32_t k) { return exact(j + k); },
                 out + n);
}
#pragma GCC diagnostic pop
#endif

// Grid rows [row_begin, row_end): selected indices to `out`, their count returned; the valid
// points of those image rows (grid columns and the rest of the row) added to *valid.
[[gnu::noinline]] std::size_t SelectPixelGridRows(const PointCloud& cloud,
                                                  const LassoRaster& raster, bool vector_lookup,
                                                  std::size_t row_begin, std::size_t row_end,
                                                  std::uint32_t* out, std::size_t* valid_out) {
  const std::size_t width = cloud.width;
  const std::uint32_t cols = static_cast<std::uint32_t>(raster.cols());
  const std::size_t col0 = static_cast<std::size_t>(raster.col0());
  const std::size_t row0 = static_cast<std::size_t>(raster.row0());
  [[maybe_unused]] const bool avx512 = UseAvx512(vector_lookup);
  std::vector<std::uint8_t> codes(cols);
  std::size_t n = 0, valid = 0;
  for (std::size_t r = row_begin; r < row_end; ++r) {
    const int row = static_cast<int>(r);
    const std::size_t image_row = row0 + r;
    const std::size_t row_start = image_row * width;
    valid += CountValid(cloud.points, row_start, row_start + col0);
    valid += CountValid(cloud.points, row_start + col0 + cols, row_start + width);
    const std::size_t base = row_start + col0;
    valid += EffectiveCodes(cloud.points.data() + base, raster.row_cells(row), cols, codes.data());
    const auto exact = [&](std::uint32_t col) {
      return raster.ContainsInRow(row, static_cast<double>(col0 + col),
                                  static_cast<double>(image_row));
    };
    const std::uint32_t first = static_cast<std::uint32_t>(base);
#if defined(__x86_64__)
    if (avx512) {
      n += AppendCodesAvx512(codes.data(), cols, first, exact, out + n);
      continue;
    }
#endif
    n += AppendCodes(codes.data(), cols, first, exact, out + n);
  }
  *valid_out += valid;
  return n;
}

// Organised cloud of the camera's size: pixel (col, row), no projection. Only grid rows are
// classified; image rows above the grid are counted by the first part, rows below by the last.
void SelectPixelGrid(const PointCloud& cloud, const LassoRaster& raster, bool vector_lookup,
                     int threads, std::uint32_t* scratch, std::vector<Part>* parts) {
  const std::size_t width = cloud.width;
  const std::size_t grid_rows = static_cast<std::size_t>(raster.rows());
  const std::size_t row0 = static_cast<std::size_t>(raster.row0());
  ForEachPart(threads, grid_rows, [&](int p, std::size_t row_begin, std::size_t row_end) {
    Part& part = (*parts)[p];
    part.valid = 0;
    if (p == 0) part.valid += CountValid(cloud.points, 0, row0 * width);
    if (p == threads - 1)
      part.valid += CountValid(cloud.points, (row0 + grid_rows) * width, cloud.size());
    part.indices = scratch + row_begin * static_cast<std::size_t>(raster.cols());
    part.selected = SelectPixelGridRows(cloud, raster, vector_lookup, row_begin, row_end,
                                        part.indices, &part.valid);
  });
}

// Any cloud: project each point with the camera model and classify its pixel.
//
// Undistorted cameras run in blocks, in two passes: the first computes every point's ring cell
// index with pure arithmetic, which the compiler vectorises (AVX-512 and AVX2 clones, chosen at
// run time); the second looks the cells up and appends (AVX-512 gathers and compress-stores where
// the CPU has them). Points in boundary cells recompute the exact double projection for PNPOLY's
// test. Distorted cameras project point by point.
constexpr std::size_t kBlock = 256;

// Returns the number of valid points of the block.
KEEPOUT_VECTOR_CLONES
std::uint32_t CellIndices(const Eigen::Vector3f* __restrict points, std::uint32_t count,
                          const PinholeProjector& project, const LassoRaster::RingFrame& frame,
                          std::uint32_t outside_index, std::uint32_t* __restrict cell) {
  const double fx = project.fx, fy = project.fy, cx = project.cx, cy = project.cy,
               skew = project.skew;
  const double u0 = frame.u0, v0 = frame.v0, max_col = frame.max_col, max_row = frame.max_row;
  const std::uint32_t stride = static_cast<std::uint32_t>(frame.stride);
  std::uint32_t valid = 0;
  for (std::uint32_t j = 0; j < count; ++j) {
    const bool ok = IsValidCameraPoint(points[j]);
    const float x = points[j].x(), y = points[j].y(), z = points[j].z();
    const double inv_z = 1.0 / static_cast<double>(z);
    const double xn = static_cast<double>(x) * inv_z;
    const double yn = static_cast<double>(y) * inv_z;
    // PinholeProjector's formula. A vector clone may fuse multiply-adds and differ from it in the
    // last bit; that cannot change an answer: trusted cells lie at least the raster's margin from
    // every edge, and boundary cells recompute PinholeProjector's exact pixel before testing.
    const double u = fx * xn + skew * yn + cx;
    const double v = fy * yn + cy;
    double cu = u - u0, cv = v - v0;
    cu = cu > 0.0 ? cu : 0.0;
    cv = cv > 0.0 ? cv : 0.0;
    cu = cu < max_col ? cu : max_col;
    cv = cv < max_row ? cv : max_row;
    const std::uint32_t index = static_cast<std::uint32_t>(static_cast<int>(cv)) * stride +
                                static_cast<std::uint32_t>(static_cast<int>(cu));
    cell[j] = ok ? index : outside_index;
    valid += ok;
  }
  return valid;
}

// The codes of `count` ring cells, portable.
void CodesOfCells(const LassoRaster& raster, const std::uint32_t* cell, std::uint32_t count,
                  std::uint8_t* codes) {
  for (std::uint32_t j = 0; j < count; ++j) codes[j] = raster.CellAt(cell[j]);
}

#if defined(__x86_64__)
// The same with AVX-512, 16 cells at a time: gather each cell's 32-bit word of the packed mask and
// shift its 2 bits down.
#pragma GCC diagnostic push
// GCC 12's AVX-512 header, as above.
#if !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
__attribute__((target("avx512f"))) void CodesOfCellsAvx512(const LassoRaster& raster,
                                                           const std::uint32_t* cell,
                                                           std::uint32_t count,
                                                           std::uint8_t* codes) {
  const __m512i three = _mm512_set1_epi32(3), fifteen = _mm512_set1_epi32(15);
  const void* words = raster.packed_words();
  std::uint32_t j = 0;
  for (; j + 16 <= count; j += 16) {
    const __m512i index = _mm512_loadu_si512(cell + j);
    const __m512i word = _mm512_i32gather_epi32(_mm512_srli_epi32(index, 4), words, 4);
    const __m512i shift = _mm512_slli_epi32(_mm512_and_si512(index, fifteen), 1);
    const __m512i code = _mm512_and_si512(_mm512_srlv_epi32(word, shift), three);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(codes + j), _mm512_cvtepi32_epi8(code));
  }
  CodesOfCells(raster, cell + j, count - j, codes + j);
}
#pragma GCC diagnostic pop
#endif

[[gnu::noinline]] std::size_t SelectProjectedPinhole(const PointCloud& cloud,
                                                     const CameraModel& camera,
                                                     const LassoRaster& raster, bool vector_lookup,
                                                     std::size_t begin, std::size_t end,
                                                     std::uint32_t* out, std::size_t* valid_out) {
  const PinholeProjector project(camera);
  const LassoRaster::RingFrame frame = raster.ring_frame();
  const std::uint32_t outside_index = static_cast<std::uint32_t>(raster.outside_index());
  [[maybe_unused]] const bool avx512 = UseAvx512(vector_lookup);
  const Eigen::Vector3f* points = cloud.points.data();
  std::uint32_t cell[kBlock];
  std::uint8_t codes[kBlock];
  std::size_t n = 0, valid = 0;
  for (std::size_t block = begin; block < end; block += kBlock) {
    const std::uint32_t count = static_cast<std::uint32_t>(std::min(kBlock, end - block));
    const std::uint32_t first = static_cast<std::uint32_t>(block);
    valid += CellIndices(points + block, count, project, frame, outside_index, cell);
    // Boundary cells: PNPOLY's exact test at the canonical projection.
    const auto exact = [&](std::uint32_t j) {
      const Eigen::Vector3f& p = points[first + j];
      double u, v;
      project(p.x(), p.y(), p.z(), &u, &v);
      return raster.ContainsExact(u, v);
    };
#if defined(__x86_64__)
    if (avx512) {
      CodesOfCellsAvx512(raster, cell, count, codes);
      n += AppendCodesAvx512(codes, count, first, exact, out + n);
      continue;
    }
#endif
    CodesOfCells(raster, cell, count, codes);
    n += AppendCodes(codes, count, first, exact, out + n);
  }
  *valid_out = valid;
  return n;
}

[[gnu::noinline]] std::size_t SelectProjectedDistorted(const PointCloud& cloud,
                                                       const CameraModel& camera,
                                                       const LassoRaster& raster, std::size_t begin,
                                                       std::size_t end, std::uint32_t* out,
                                                       std::size_t* valid_out) {
  std::size_t n = 0, valid = 0;
  for (std::size_t i = begin; i < end; ++i) {
    const Eigen::Vector3f& point = cloud.points[i];
    if (!IsValidCameraPoint(point)) continue;
    ++valid;
    const Eigen::Vector2d pixel = camera.Project(point.cast<double>());
    if (raster.Contains(pixel.x(), pixel.y())) out[n++] = static_cast<std::uint32_t>(i);
  }
  *valid_out = valid;
  return n;
}

void SelectProjected(const PointCloud& cloud, const CameraModel& camera, const LassoRaster& raster,
                     bool vector_lookup, int threads, std::uint32_t* scratch,
                     std::vector<Part>* parts) {
  const bool distorted = camera.HasDistortion();
  ForEachPart(threads, cloud.size(), [&](int p, std::size_t begin, std::size_t end) {
    Part& part = (*parts)[p];
    part.indices = scratch + begin;
    part.selected = distorted ? SelectProjectedDistorted(cloud, camera, raster, begin, end,
                                                         part.indices, &part.valid)
                              : SelectProjectedPinhole(cloud, camera, raster, vector_lookup, begin,
                                                       end, part.indices, &part.valid);
  });
}

// Few points against few edges: PNPOLY itself is cheaper than building a raster.
SelectionResult SelectDirect(const PointCloud& cloud, const CameraModel& camera, const Lasso& lasso,
                             bool pixel_grid) {
  SelectionResult result;
  result.indices = SelectPointsPnpoly(cloud, camera, lasso, pixel_grid);
  result.valid = CountValid(cloud.points, 0, cloud.size());
  return result;
}

}  // namespace

std::string SelectionResult::Describe() const {
  std::ostringstream s;
  switch (outcome) {
    case SelectionOutcome::kSelected:
      s << "selected " << indices.size() << " of " << valid << " valid points (" << points
        << " in the cloud)";
      break;
    case SelectionOutcome::kNothingInside:
      s << "no point lies inside the lasso (" << valid << " valid points of " << points
        << "); draw the area over the tissue";
      break;
    case SelectionOutcome::kNoValidPoints:
      s << (points == 0 ? "the cloud is empty"
                        : "the cloud has no valid point (all " + std::to_string(points) +
                              " are NaN, infinite or behind the camera)");
      break;
  }
  return s.str();
}

SelectionResult SelectPoints(const PointCloud& cloud, const CameraModel& camera, const Lasso& lasso,
                             const SelectionOptions& options) {
  if (cloud.size() >= std::numeric_limits<std::uint32_t>::max()) {
    throw InputError("point cloud has " + std::to_string(cloud.size()) +
                     " points; selection supports fewer than 2^32");
  }
  const Eigen::Vector2d lo = lasso.min_corner().cwiseMax(Eigen::Vector2d(-0.5, -0.5));
  const Eigen::Vector2d hi =
      lasso.max_corner().cwiseMin(Eigen::Vector2d(camera.width - 0.5, camera.height - 0.5));
  if (!(lo.x() <= hi.x() && lo.y() <= hi.y())) {
    std::ostringstream s;
    s << "lasso lies entirely outside the " << camera.width << "x" << camera.height
      << " camera image (u in [" << lasso.min_corner().x() << ", " << lasso.max_corner().x()
      << "], v in [" << lasso.min_corner().y() << ", " << lasso.max_corner().y()
      << "]); was it drawn for another camera?";
    throw InputError(s.str());
  }
  const bool pixel_grid = options.organised_as_pixels && cloud.organized() &&
                          cloud.width == static_cast<std::size_t>(camera.width) &&
                          cloud.height == static_cast<std::size_t>(camera.height);
  const double raster_cells = (hi.x() - lo.x() + 1) * (hi.y() - lo.y() + 1);

  SelectionResult result;
  if (!pixel_grid &&
      static_cast<double>(cloud.size()) * static_cast<double>(lasso.size()) < raster_cells / 4) {
    result = SelectDirect(cloud, camera, lasso, pixel_grid);
  } else {
    const LassoRaster raster(lasso, camera.width, camera.height);
    std::vector<Part> parts;
    std::unique_ptr<std::uint32_t[]> scratch;  // uninitialised: only written regions are read
    if (pixel_grid) {
      const std::size_t cells = static_cast<std::size_t>(raster.rows()) * raster.cols();
      const int threads =
          std::min(ThreadCount(options, std::max(cells, cloud.size())), raster.rows());
      parts.resize(static_cast<std::size_t>(threads));
      scratch.reset(new std::uint32_t[cells]);
      SelectPixelGrid(cloud, raster, options.vector_lookup, threads, scratch.get(), &parts);
    } else {
      const int threads = ThreadCount(options, cloud.size());
      parts.resize(static_cast<std::size_t>(threads));
      scratch.reset(new std::uint32_t[cloud.size()]);
      SelectProjected(cloud, camera, raster, options.vector_lookup, threads, scratch.get(), &parts);
    }
    result.indices = Concatenate(parts);
    for (const Part& part : parts) result.valid += part.valid;
  }
  result.points = cloud.size();
  result.path = pixel_grid ? SelectionPath::kPixelGrid : SelectionPath::kProjected;
  result.outcome = result.valid == 0        ? SelectionOutcome::kNoValidPoints
                   : result.indices.empty() ? SelectionOutcome::kNothingInside
                                            : SelectionOutcome::kSelected;
  return result;
}

}  // namespace keepout
