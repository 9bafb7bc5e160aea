#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "keepout/selection/lasso.h"

namespace keepout {

/// A scanline rasterisation of a lasso over the pixels of an image, for fast point-in-lasso tests
/// that give exactly PNPOLY's answer.
///
/// Each pixel cell [c - 0.5, c + 0.5) x [r - 0.5, r + 0.5) of the grid (the image pixels that the
/// lasso's bounding box covers) is marked
/// - kBoundary if an edge passes within a small margin of it: its points get the exact PNPOLY
///   test, against only the edges that cross that row band;
/// - otherwise kInside or kOutside: no edge comes near the cell, so every point in it has the
///   same even-odd parity as the cell's centre, which the scanline fill computed.
/// The exact test evaluates PNPOLY's own expression for each edge, with the same operands in the
/// same order, so the answer is bit-identical to PnpolyContains() everywhere, edges included.
class LassoRaster {
 public:
  enum Cell : std::uint8_t { kOutside = 0, kInside = 1, kBoundary = 2 };

  /// Rasterises `lasso` over the pixels of a width x height image. The grid is empty if the
  /// lasso's bounding box misses the image entirely.
  ///
  /// `position_error` (pixels, >= 0) is how far, in u and in v, a position given to Classify() or
  /// CellIndex() may lie from the pixel the exact test would use (a position computed in float):
  /// it widens the margin, so that a cell is trusted only if no edge comes within margin +
  /// position_error of it, and every such position still gets PNPOLY's answer.
  /// @throws std::invalid_argument unless 0 <= position_error < 1 (a programming error).
  LassoRaster(const Lasso& lasso, int image_width, int image_height, double position_error = 0.0);

  bool grid_empty() const { return cols_ == 0 || rows_ == 0; }
  int col0() const { return col0_; }
  int row0() const { return row0_; }
  int cols() const { return cols_; }
  int rows() const { return rows_; }
  /// Cell at grid coordinates (0 <= col < cols, 0 <= row < rows).
  Cell cell(int col, int row) const { return static_cast<Cell>(cells_[Index(col, row)]); }
  /// The cells of grid row `row`, columns 0 .. cols - 1.
  const std::uint8_t* row_cells(int row) const { return cells_.data() + Index(0, row); }
  /// Number of cells of each kind, for statistics and tests.
  std::size_t CountCells(Cell kind) const;

  /// PNPOLY at (u, v) against only the edges of grid row `row`; requires v in that row's band.
  bool ContainsInRow(int row, double u, double v) const;
  /// PNPOLY against every edge (the fallback outside the grid).
  bool ContainsAnyRow(double u, double v) const;

  /// Branch-free first look at a pixel position: kInside or kOutside where that is the answer,
  /// kBoundary where the exact test must decide (near an edge, or inside the lasso's bounding box
  /// but off the image grid). Safe for any input, NaN and infinities included.
  ///
  /// Positions off the grid clamp onto a ring of cells around it, marked kBoundary on the sides
  /// where the lasso's bounding box runs past the image and kOutside elsewhere, so one clamped
  /// load decides every position.
  Cell Classify(double u, double v) const {
    const double cu = ClampToRing(u - ring_u0_, ring_max_col_);
    const double cv = ClampToRing(v - ring_v0_, ring_max_row_);
    const std::size_t index = static_cast<std::size_t>(static_cast<int>(cv)) * stride_ +
                              static_cast<std::size_t>(static_cast<int>(cu));
    return static_cast<Cell>((packed_[index >> 2] >> ((index & 3) << 1)) & 3);
  }

  /// Classify() split in two for vectorised loops: CellIndex() is pure arithmetic (the clamped
  /// ring cell of a position), CellAt() the lookup. kOutsideIndex names a cell that is always
  /// kOutside, for positions the caller already knows to be unselectable.
  struct RingFrame {
    double u0, v0, max_col, max_row;
    std::size_t stride;
  };
  RingFrame ring_frame() const {
    return {ring_u0_, ring_v0_, ring_max_col_, ring_max_row_, stride_};
  }
  std::size_t outside_index() const { return outside_index_; }
  /// A cell that is always kBoundary, for positions the caller cannot place (the exact test
  /// decides them).
  std::size_t boundary_index() const { return outside_index_ + 1; }
  Cell CellAt(std::size_t index) const {
    return static_cast<Cell>((packed_[index >> 2] >> ((index & 3) << 1)) & 3);
  }
  /// The 2-bit cells as little-endian 32-bit words (cell i in word i / 16, bits 2 (i % 16)), for
  /// vector gathers.
  const std::uint8_t* packed_words() const { return packed_.data(); }

  /// The exact test for a position Classify() called kBoundary.
  bool ContainsExact(double u, double v) const {
    if ((u >= grid_u0_) & (u < grid_u1_) & (v >= grid_v0_) & (v < grid_v1_)) {
      return ContainsInRow(static_cast<int>(v - grid_v0_), u, v);
    }
    return ContainsAnyRow(u, v);
  }

  /// The full decision for any pixel position: identical to PnpolyContains().
  bool Contains(double u, double v) const {
    const Cell code = Classify(u, v);
    return code == kBoundary ? ContainsExact(u, v) : code == kInside;
  }

 private:
  // min(max(x, 0), hi) without branches (a ternary compiles to jumps that mispredict on randomly
  // placed points); NaN maps to 0.
  static double ClampToRing(double x, double hi) {
#if defined(__SSE2__)
    const __m128d clamped = _mm_min_sd(_mm_max_sd(_mm_set_sd(x), _mm_setzero_pd()), _mm_set_sd(hi));
    return _mm_cvtsd_f64(clamped);
#else
    x = x > 0.0 ? x : 0.0;
    return x < hi ? x : hi;
#endif
  }

  struct Edge {
    double ui, vi, uj, vj;  // PNPOLY's vertex i and vertex j = i - 1
  };
  bool EdgeToggles(const Edge& e, double u, double v) const {
    return ((e.vi > v) != (e.vj > v)) && (u < (e.uj - e.ui) * (v - e.vi) / (e.vj - e.vi) + e.ui);
  }

  std::vector<Edge> edges_;
  int col0_ = 0, row0_ = 0, cols_ = 0, rows_ = 0;
  // Grid cell (col, row) with the ring around it: (rows + 2) x (cols + 2), row-major.
  std::size_t Index(int col, int row) const {
    return static_cast<std::size_t>(row + 1) * stride_ + static_cast<std::size_t>(col + 1);
  }
  std::size_t stride_ = 2;
  std::vector<std::uint8_t> cells_;
  // The same cells at 2 bits each, for Classify(): a quarter of the memory, so that randomly
  // ordered points find it in cache.
  std::vector<std::uint8_t> packed_;
  std::size_t outside_index_ = 0;  // one cell past the ring, always kOutside; the next, kBoundary
  void Pack();
  // CSR: the edges of grid row r are row_edges_[row_offsets_[r], row_offsets_[r + 1]).
  std::vector<std::uint32_t> row_offsets_;
  std::vector<std::uint32_t> row_edges_;
  // The lasso's bounding box, widened by the margin: outside it no edge can toggle.
  double bound_u0_, bound_u1_, bound_v0_, bound_v1_;
  // The grid's extent in pixel coordinates: [col0 - 0.5, col0 + cols - 0.5), same for rows.
  double grid_u0_ = 0, grid_u1_ = 0, grid_v0_ = 0, grid_v1_ = 0;
  // Classify()'s frame: the ring's top-left corner, and the last ring column and row.
  double ring_u0_ = 0, ring_v0_ = 0, ring_max_col_ = 1, ring_max_row_ = 1;
};

}  // namespace keepout
