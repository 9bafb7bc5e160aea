#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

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
  LassoRaster(const Lasso& lasso, int image_width, int image_height);

  bool grid_empty() const { return cols_ == 0 || rows_ == 0; }
  int col0() const { return col0_; }
  int row0() const { return row0_; }
  int cols() const { return cols_; }
  int rows() const { return rows_; }
  /// Cell at grid coordinates (0 <= col < cols, 0 <= row < rows).
  Cell cell(int col, int row) const {
    return static_cast<Cell>(cells_[static_cast<std::size_t>(row) * cols_ + col]);
  }
  /// Number of cells of each kind, for statistics and tests.
  std::size_t CountCells(Cell kind) const;

  /// PNPOLY at (u, v) against only the edges of grid row `row`; requires v in that row's band.
  bool ContainsInRow(int row, double u, double v) const;
  /// PNPOLY against every edge (the fallback outside the grid).
  bool ContainsAnyRow(double u, double v) const;

  /// The full decision for any pixel position, as the selection's projected path makes it.
  bool Contains(double u, double v) const {
    if (!(u >= bound_u0_ && u <= bound_u1_ && v >= bound_v0_ && v <= bound_v1_)) return false;
    if (u >= grid_u0_ && u < grid_u1_ && v >= grid_v0_ && v < grid_v1_) {
      const int col = static_cast<int>(u - grid_u0_);
      const int row = static_cast<int>(v - grid_v0_);
      const std::uint8_t code = cells_[static_cast<std::size_t>(row) * cols_ + col];
      if (code != kBoundary) return code == kInside;
      return ContainsInRow(row, u, v);
    }
    return ContainsAnyRow(u, v);
  }

 private:
  struct Edge {
    double ui, vi, uj, vj;  // PNPOLY's vertex i and vertex j = i - 1
  };
  bool EdgeToggles(const Edge& e, double u, double v) const {
    return ((e.vi > v) != (e.vj > v)) && (u < (e.uj - e.ui) * (v - e.vi) / (e.vj - e.vi) + e.ui);
  }

  std::vector<Edge> edges_;
  int col0_ = 0, row0_ = 0, cols_ = 0, rows_ = 0;
  std::vector<std::uint8_t> cells_;
  std::vector<std::uint32_t> row_offsets_;  // CSR: edges of grid row r are row_edges_[off[r], off[r+1])
  std::vector<std::uint32_t> row_edges_;
  // The lasso's bounding box, widened by the margin: outside it no edge can toggle.
  double bound_u0_, bound_u1_, bound_v0_, bound_v1_;
  // The grid's extent in pixel coordinates: [col0 - 0.5, col0 + cols - 0.5), same for rows.
  double grid_u0_ = 0, grid_u1_ = 0, grid_v0_ = 0, grid_v1_ = 0;
};

}  // namespace keepout
