#include "keepout/selection/select_points.h"

#include <algorithm>
#include <array>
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

bool CpuHasAvx512() {
#if defined(__x86_64__)
  static const bool has = __builtin_cpu_supports("avx512f");
  return has;
#else
  return false;
#endif
}

bool CpuHasAvx2() {
#if defined(__x86_64__)
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("bmi2");
  return has;
#else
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

// The codes of `count` ring cells, portable.
void CodesOfCells(const LassoRaster& raster, const std::uint32_t* cell, std::uint32_t count,
                  std::uint8_t* codes) {
  for (std::uint32_t j = 0; j < count; ++j) codes[j] = raster.CellAt(cell[j]);
}

#if defined(__x86_64__)
// AVX2 has no compress-store: a table gives, for each 8-bit mask, the lanes of its set bits in
// order (a nibble each), and a permute gathers them to the front.
constexpr std::array<std::uint32_t, 256> MakeCompressTable() {
  std::array<std::uint32_t, 256> table{};
  for (unsigned mask = 0; mask < 256; ++mask) {
    unsigned at = 0;
    for (unsigned lane = 0; lane < 8; ++lane)
      if ((mask >> lane) & 1u) table[mask] |= lane << (4 * at++);
  }
  return table;
}
constexpr std::array<std::uint32_t, 256> kCompressTable = MakeCompressTable();

// Writes first + lane for the lanes set in `mask`, in ascending order, to out[0..popcount), and
// returns the count. It stores all 8 lanes: the caller's buffer must have room for 8 from `out`.
__attribute__((target("avx2,bmi2"))) inline std::size_t StoreCompressed8(std::uint32_t* out,
                                                                         std::uint32_t first,
                                                                         std::uint32_t mask) {
  const __m256i lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i shifts = _mm256_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28);
  const __m256i order =
      _mm256_srlv_epi32(_mm256_set1_epi32(static_cast<int>(kCompressTable[mask])), shifts);
  const __m256i indices = _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(first)), lanes);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(out), _mm256_permutevar8x32_epi32(indices, order));
  return static_cast<std::size_t>(__builtin_popcount(mask));
}

// Bit k: float k of v is finite (v - v is 0 for finite v, NaN otherwise), or is > 0. (Functions,
// not lambdas: a lambda does not inherit its enclosing function's target.)
__attribute__((target("avx2,bmi2"))) inline std::uint32_t FiniteBits(__m256 v) {
  return static_cast<std::uint32_t>(
      _mm256_movemask_ps(_mm256_cmp_ps(_mm256_sub_ps(v, v), _mm256_setzero_ps(), _CMP_EQ_OQ)));
}
__attribute__((target("avx2,bmi2"))) inline std::uint32_t PositiveBits(__m256 v) {
  return static_cast<std::uint32_t>(
      _mm256_movemask_ps(_mm256_cmp_ps(v, _mm256_setzero_ps(), _CMP_GT_OQ)));
}

// A pixel-grid row in one pass with AVX2, 8 points at a time: the points' validity from three
// loads of their 24 floats (a float's finiteness and z > 0 as mask bits, gathered per point with
// pext), the row's cells as bytes, the exact test for valid points in boundary cells, and the
// selected indices compressed out. Returns the count; the valid points are added to *valid.
// Writes up to 8 indices past the count (within `count` of `out`).
template <typename Exact>
__attribute__((target("avx2,bmi2"))) std::size_t GridRowAvx2(
    const Eigen::Vector3f* points, const std::uint8_t* cells, std::uint32_t count,
    std::uint32_t first, const Exact& exact, std::uint32_t* out, std::size_t* valid) {
  const __m128i inside = _mm_set1_epi8(LassoRaster::kInside);
  const __m128i boundary = _mm_set1_epi8(LassoRaster::kBoundary);
  const float* xyz = points->data();
  std::size_t n = 0, ok_count = 0;
  std::uint32_t j = 0;
  for (; j + 8 <= count; j += 8) {
    const float* p = xyz + 3 * static_cast<std::size_t>(j);
    const __m256 a = _mm256_loadu_ps(p), b = _mm256_loadu_ps(p + 8), c = _mm256_loadu_ps(p + 16);
    // Bit 3k + i is coordinate i of point k.
    const std::uint32_t fin = FiniteBits(a) | FiniteBits(b) << 8 | FiniteBits(c) << 16;
    const std::uint32_t pos = PositiveBits(a) | PositiveBits(b) << 8 | PositiveBits(c) << 16;
    const std::uint32_t ok =
        _pext_u32(fin & (fin >> 1) & (fin >> 2), 0x249249u) & _pext_u32(pos, 0x924924u);
    const __m128i code = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(cells + j));
    std::uint32_t mask =
        ok & static_cast<std::uint32_t>(_mm_movemask_epi8(_mm_cmpeq_epi8(code, inside)));
    std::uint32_t edge =
        ok & static_cast<std::uint32_t>(_mm_movemask_epi8(_mm_cmpeq_epi8(code, boundary)));
    while (edge != 0) [[unlikely]] {
        const unsigned k = static_cast<unsigned>(__builtin_ctz(edge));
        if (exact(j + k)) mask |= 1u << k;
        edge &= edge - 1;
      }
    ok_count += static_cast<std::size_t>(__builtin_popcount(ok));
    n += StoreCompressed8(out + n, first + j, mask);
  }
  // The last few points: the portable passes.
  std::uint8_t tail[8];
  ok_count += EffectiveCodes(points + j, cells + j, count - j, tail);
  n += AppendCodes(
      tail, count - j, first + j, [&](std::uint32_t k) { return exact(j + k); }, out + n);
  *valid += ok_count;
  return n;
}

// The projected path's lookup and append in one pass with AVX2, 8 cells at a time: gather each
// cell's 32-bit word of the packed mask, shift its 2 bits down, and compress out the inside ones
// (boundary ones by the exact test). Writes up to 8 indices past the count (within `count`).
template <typename Exact>
__attribute__((target("avx2,bmi2"))) std::size_t AppendCellsAvx2(
    const LassoRaster& raster, const std::uint32_t* cell, std::uint32_t count, std::uint32_t first,
    const Exact& exact, std::uint32_t* out) {
  const int* words = reinterpret_cast<const int*>(raster.packed_words());
  const __m256i three = _mm256_set1_epi32(3), fifteen = _mm256_set1_epi32(15);
  const __m256i inside = _mm256_set1_epi32(LassoRaster::kInside);
  const __m256i boundary = _mm256_set1_epi32(LassoRaster::kBoundary);
  std::size_t n = 0;
  std::uint32_t j = 0;
  for (; j + 8 <= count; j += 8) {
    const __m256i index = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(cell + j));
    const __m256i word = _mm256_i32gather_epi32(words, _mm256_srli_epi32(index, 4), 4);
    const __m256i shift = _mm256_slli_epi32(_mm256_and_si256(index, fifteen), 1);
    const __m256i code = _mm256_and_si256(_mm256_srlv_epi32(word, shift), three);
    std::uint32_t mask = static_cast<std::uint32_t>(
        _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(code, inside))));
    std::uint32_t edge = static_cast<std::uint32_t>(
        _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(code, boundary))));
    while (edge != 0) [[unlikely]] {
        const unsigned k = static_cast<unsigned>(__builtin_ctz(edge));
        if (exact(j + k)) mask |= 1u << k;
        edge &= edge - 1;
      }
    n += StoreCompressed8(out + n, first + j, mask);
  }
  std::uint8_t tail[8];  // the last few cells: the portable passes
  CodesOfCells(raster, cell + j, count - j, tail);
  return n +
         AppendCodes(
             tail, count - j, first + j, [&](std::uint32_t k) { return exact(j + k); }, out + n);
}
#endif

// Grid rows [row_begin, row_end): selected indices to `out`, their count returned; the valid
// points of those image rows (grid columns and the rest of the row) added to *valid.
[[gnu::noinline]] std::size_t SelectPixelGridRows(const PointCloud& cloud,
                                                  const LassoRaster& raster, SelectionIsa isa,
                                                  std::size_t row_begin, std::size_t row_end,
                                                  std::uint32_t* out, std::size_t* valid_out) {
  const std::size_t width = cloud.width;
  const std::uint32_t cols = static_cast<std::uint32_t>(raster.cols());
  const std::size_t col0 = static_cast<std::size_t>(raster.col0());
  const std::size_t row0 = static_cast<std::size_t>(raster.row0());
  std::vector<std::uint8_t> codes(isa == SelectionIsa::kAvx2 ? 0 : cols);
  std::size_t n = 0, valid = 0;
  for (std::size_t r = row_begin; r < row_end; ++r) {
    const int row = static_cast<int>(r);
    const std::size_t image_row = row0 + r;
    const std::size_t row_start = image_row * width;
    valid += CountValid(cloud.points, row_start, row_start + col0);
    valid += CountValid(cloud.points, row_start + col0 + cols, row_start + width);
    const std::size_t base = row_start + col0;
    const auto exact = [&](std::uint32_t col) {
      return raster.ContainsInRow(row, static_cast<double>(col0 + col),
                                  static_cast<double>(image_row));
    };
    const std::uint32_t first = static_cast<std::uint32_t>(base);
#if defined(__x86_64__)
    if (isa == SelectionIsa::kAvx2) {
      n += GridRowAvx2(cloud.points.data() + base, raster.row_cells(row), cols, first, exact,
                       out + n, &valid);
      continue;
    }
#endif
    valid += EffectiveCodes(cloud.points.data() + base, raster.row_cells(row), cols, codes.data());
#if defined(__x86_64__)
    if (isa == SelectionIsa::kAvx512) {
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
void SelectPixelGrid(const PointCloud& cloud, const LassoRaster& raster, SelectionIsa isa,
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
    part.selected =
        SelectPixelGridRows(cloud, raster, isa, row_begin, row_end, part.indices, &part.valid);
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

// The ring cell of a position relative to the ring's corner (cu, cv), clamped onto the ring
// (NaN to 0) without branches, so that the loops calling it vectorise.
template <typename Real>
[[gnu::always_inline]] inline std::uint32_t RingCell(Real cu, Real cv, Real max_col, Real max_row,
                                                     std::uint32_t stride) {
  cu = cu > Real{0} ? cu : Real{0};
  cv = cv > Real{0} ? cv : Real{0};
  cu = cu < max_col ? cu : max_col;
  cv = cv < max_row ? cv : max_row;
  return static_cast<std::uint32_t>(static_cast<int>(cv)) * stride +
         static_cast<std::uint32_t>(static_cast<int>(cu));
}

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
    const std::uint32_t index = RingCell(u - u0, v - v0, max_col, max_row, stride);
    cell[j] = ok ? index : outside_index;
    valid += ok;
  }
  return valid;
}

// The vector paths project in float: twice the lanes of double, and the exact answer all the same.
// The raster is built with FloatPositionError() as its position error, so a placed position within
// that of PinholeProjector's double pixel (in u and in v) classifies as that pixel would.
//
// The bound: x, y and z are floats, so x (1 / z) is within two roundings of x / z; fx xn and
// skew yn carry at most four more each (the float constant, the product, two sums) and cu0 (cx
// relative to the ring's corner) three, in any order, fused or not. So each coordinate is within
// 6 u T / (1 - 6 u) of the real value (u = 2^-24, T the sum of the magnitudes of its terms), and
// PinholeProjector's double value within u T of it: 8 u T / (1 - 8 u) covers both, with T taken
// at the real value (the denominator pays for bounding it from the float one). T grows without
// bound near z = 0, so a position whose |cu| + |cv| exceeds a limit (or is not finite) is not
// placed: it goes to the raster's boundary cell, and the exact test decides it. For a placed
// position, |fy yn| <= |cv| + |cv0| bounds T_v, then |skew yn| and T_u follow.
struct FloatProjection {
  float fx, fy, skew, cu0, cv0;  // cu = fx xn + skew yn + cu0 is u minus the ring's left edge
  float limit;                   // |cu| + |cv| up to this is placed
};

// Past 4096 px, or four times the image, a point is far off the image: the exact test is cheap
// enough for the few there are. Every position on the ring or inside it is placed:
// |cu| + |cv| <= width + height + 2 there.
double FloatLimit(const CameraModel& camera) {
  return std::max(4096.0, 4.0 * (std::max(camera.width, camera.height) + 2.0));
}

// The bound above for any ring of this camera's image: the ring's corner lies within
// [-1.5, size + 0.5] px, so |cu0| <= |cx| + width + 2, and the same for v.
double FloatPositionError(const CameraModel& camera) {
  constexpr double u = 0x1p-24;
  const double k = 8.0 * u / (1.0 - 8.0 * u);
  const double limit = FloatLimit(camera) + 1.0;  // + the rounding of the sum and of the limit
  const double cu0 = std::abs(camera.cx) + camera.width + 2.0;
  const double cv0 = std::abs(camera.cy) + camera.height + 2.0;
  const double error_v = k * (limit + 2.0 * cv0);
  const double skew_yn = std::abs(camera.skew / camera.fy) * (limit + error_v + cv0);
  const double error_u = k * (limit + 2.0 * cu0 + 2.0 * skew_yn);
  return std::max(error_u, error_v);
}

// Above this bound (pixels) the float projection is not used: the margin would mark too many
// cells boundary. 640x480 gives 0.003, 1280x1024 0.004, a 16384-wide image 0.055.
constexpr double kMostFloatError = 1.0 / 16;

FloatProjection MakeFloatProjection(const CameraModel& camera,
                                    const LassoRaster::RingFrame& frame) {
  return {static_cast<float>(camera.fx),
          static_cast<float>(camera.fy),
          static_cast<float>(camera.skew),
          static_cast<float>(camera.cx - frame.u0),
          static_cast<float>(camera.cy - frame.v0),
          static_cast<float>(FloatLimit(camera))};
}

// CellIndices() in float (the vector paths): returns the number of valid points of the block.
KEEPOUT_VECTOR_CLONES
std::uint32_t CellIndicesFloat(const Eigen::Vector3f* __restrict points, std::uint32_t count,
                               const FloatProjection& project, const LassoRaster::RingFrame& frame,
                               std::uint32_t outside_index, std::uint32_t boundary_index,
                               std::uint32_t* __restrict cell) {
  const float fx = project.fx, fy = project.fy, skew = project.skew, cu0 = project.cu0,
              cv0 = project.cv0, limit = project.limit;
  const float max_col = static_cast<float>(frame.max_col);
  const float max_row = static_cast<float>(frame.max_row);
  const std::uint32_t stride = static_cast<std::uint32_t>(frame.stride);
  std::uint32_t valid = 0;
  for (std::uint32_t j = 0; j < count; ++j) {
    const bool ok = IsValidCameraPoint(points[j]);
    const float x = points[j].x(), y = points[j].y(), z = points[j].z();
    const float inv_z = 1.0f / z;
    const float xn = x * inv_z, yn = y * inv_z;
    const float cu = fx * xn + skew * yn + cu0;
    const float cv = fy * yn + cv0;
    // A NaN in either makes the sum NaN, which fails the comparison: not placed.
    const bool placed = std::abs(cu) + std::abs(cv) <= limit;
    const std::uint32_t index = RingCell(cu, cv, max_col, max_row, stride);
    const std::uint32_t placed_index = placed ? index : boundary_index;
    cell[j] = ok ? placed_index : outside_index;
    valid += ok;
  }
  return valid;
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
                                                     const LassoRaster& raster, SelectionIsa isa,
                                                     bool float_cells, std::size_t begin,
                                                     std::size_t end, std::uint32_t* out,
                                                     std::size_t* valid_out) {
  const PinholeProjector project(camera);
  const LassoRaster::RingFrame frame = raster.ring_frame();
  const std::uint32_t outside_index = static_cast<std::uint32_t>(raster.outside_index());
  const std::uint32_t boundary_index = static_cast<std::uint32_t>(raster.boundary_index());
  const FloatProjection float_projection = MakeFloatProjection(camera, frame);
  const Eigen::Vector3f* points = cloud.points.data();
  std::uint32_t cell[kBlock];
  std::uint8_t codes[kBlock];
  std::size_t n = 0, valid = 0;
  for (std::size_t block = begin; block < end; block += kBlock) {
    const std::uint32_t count = static_cast<std::uint32_t>(std::min(kBlock, end - block));
    const std::uint32_t first = static_cast<std::uint32_t>(block);
    valid += !float_cells ? CellIndices(points + block, count, project, frame, outside_index, cell)
                          : CellIndicesFloat(points + block, count, float_projection, frame,
                                             outside_index, boundary_index, cell);
    // Boundary cells: PNPOLY's exact test at the canonical projection.
    const auto exact = [&](std::uint32_t j) {
      const Eigen::Vector3f& p = points[first + j];
      double u, v;
      project(p.x(), p.y(), p.z(), &u, &v);
      return raster.ContainsExact(u, v);
    };
#if defined(__x86_64__)
    if (isa == SelectionIsa::kAvx2) {
      n += AppendCellsAvx2(raster, cell, count, first, exact, out + n);
      continue;
    }
    if (isa == SelectionIsa::kAvx512) {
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
                     SelectionIsa isa, bool float_cells, int threads, std::uint32_t* scratch,
                     std::vector<Part>* parts) {
  const bool distorted = camera.HasDistortion();
  ForEachPart(threads, cloud.size(), [&](int p, std::size_t begin, std::size_t end) {
    Part& part = (*parts)[p];
    part.indices = scratch + begin;
    part.selected = distorted ? SelectProjectedDistorted(cloud, camera, raster, begin, end,
                                                         part.indices, &part.valid)
                              : SelectProjectedPinhole(cloud, camera, raster, isa, float_cells,
                                                       begin, end, part.indices, &part.valid);
  });
}

// Few points against few edges: PNPOLY itself is cheaper than building a raster.
void SelectDirect(const PointCloud& cloud, const CameraModel& camera, const Lasso& lasso,
                  bool pixel_grid, SelectionResult* result) {
  result->indices = SelectPointsPnpoly(cloud, camera, lasso, pixel_grid);
  result->valid = CountValid(cloud.points, 0, cloud.size());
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

const char* SelectionIsaName(SelectionIsa isa) {
  switch (isa) {
    case SelectionIsa::kBest:
      return "best";
    case SelectionIsa::kAvx512:
      return "avx512";
    case SelectionIsa::kAvx2:
      return "avx2";
    case SelectionIsa::kScalar:
      return "scalar";
  }
  return "?";
}

SelectionIsa ResolveSelectionIsa(SelectionIsa requested) {
  // The best is AVX2 even where AVX-512 is present: its one-pass kernels beat the AVX-512 path's
  // two passes on the pixel grid (2× on a Zen 4 EPYC) and tie with it on projected clouds
  // (keepout bench selection).
  if (requested == SelectionIsa::kAvx512 && CpuHasAvx512()) return SelectionIsa::kAvx512;
  if (requested != SelectionIsa::kScalar && CpuHasAvx2()) return SelectionIsa::kAvx2;
  return SelectionIsa::kScalar;
}

SelectionResult SelectPoints(const PointCloud& cloud, const CameraModel& camera, const Lasso& lasso,
                             const SelectionOptions& options) {
  Selector selector;
  selector.Select(cloud, camera, lasso, options);
  return std::move(selector.result_);
}

const SelectionResult& Selector::Select(const PointCloud& cloud, const CameraModel& camera,
                                        const Lasso& lasso, const SelectionOptions& options) {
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

  SelectionResult& result = result_;
  result.indices.clear();  // keeps its capacity
  result.valid = 0;
  result.isa = ResolveSelectionIsa(options.isa);
  if (!pixel_grid &&
      static_cast<double>(cloud.size()) * static_cast<double>(lasso.size()) < raster_cells / 4) {
    SelectDirect(cloud, camera, lasso, pixel_grid, &result);
    result.isa = SelectionIsa::kScalar;
  } else {
    // The vector paths' float projection (undistorted cameras) places points within a bound of
    // the exact pixel; the raster widens its margin by it. Where the bound is large (a huge image
    // or skew), the double projection runs instead.
    const double float_error = FloatPositionError(camera);
    const bool float_cells = !pixel_grid && !camera.HasDistortion() &&
                             result.isa != SelectionIsa::kScalar && float_error <= kMostFloatError;
    const LassoRaster raster(lasso, camera.width, camera.height, float_cells ? float_error : 0.0);
    std::vector<Part> parts;
    const std::size_t cells = static_cast<std::size_t>(raster.rows()) * raster.cols();
    const std::size_t need = pixel_grid ? cells : cloud.size();
    if (scratch_size_ < need) {
      scratch_.reset(new std::uint32_t[need]);
      scratch_size_ = need;
    }
    if (pixel_grid) {
      const int threads =
          std::min(ThreadCount(options, std::max(cells, cloud.size())), raster.rows());
      parts.resize(static_cast<std::size_t>(threads));
      SelectPixelGrid(cloud, raster, result.isa, threads, scratch_.get(), &parts);
    } else {
      const int threads = ThreadCount(options, cloud.size());
      parts.resize(static_cast<std::size_t>(threads));
      SelectProjected(cloud, camera, raster, result.isa, float_cells, threads, scratch_.get(),
                      &parts);
    }
    std::size_t total = 0;
    for (const Part& part : parts) total += part.selected;
    result.indices.reserve(total);
    for (const Part& part : parts) {
      result.indices.insert(result.indices.end(), part.indices, part.indices + part.selected);
      result.valid += part.valid;
    }
  }
  result.points = cloud.size();
  result.path = pixel_grid ? SelectionPath::kPixelGrid : SelectionPath::kProjected;
  result.outcome = result.valid == 0        ? SelectionOutcome::kNoValidPoints
                   : result.indices.empty() ? SelectionOutcome::kNothingInside
                                            : SelectionOutcome::kSelected;
  return result;
}

}  // namespace keepout
