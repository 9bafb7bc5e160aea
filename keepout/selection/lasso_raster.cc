#include "keepout/selection/lasso_raster.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace keepout {

LassoRaster::LassoRaster(const Lasso& lasso, int image_width, int image_height,
                         double position_error) {
  const std::vector<Eigen::Vector2d>& vertices = lasso.vertices();
  const std::size_t n = vertices.size();
  edges_.reserve(n);
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    edges_.push_back({vertices[i].x(), vertices[i].y(), vertices[j].x(), vertices[j].y()});
  }

  // The margin keeps rounding (in PNPOLY's intercept and in a point's cell index) far from
  // mattering: a cell is only trusted when no edge comes within `margin` of it. It grows with the
  // coordinates' magnitude, so that double rounding stays negligible for any finite lasso; and
  // by the caller's position error (a position within it of a trusted cell is on that cell's side
  // of every edge).
  const double scale = std::max(
      {1.0, lasso.min_corner().cwiseAbs().maxCoeff(), lasso.max_corner().cwiseAbs().maxCoeff()});
  if (!(position_error >= 0.0 && position_error < 1.0)) {
    throw std::invalid_argument("LassoRaster: position_error must be in [0, 1) pixel, not " +
                                std::to_string(position_error));
  }
  const double margin = 1e-3 + 1e-9 * scale + position_error;
  bound_u0_ = lasso.min_corner().x() - margin;
  bound_u1_ = lasso.max_corner().x() + margin;
  bound_v0_ = lasso.min_corner().y() - margin;
  bound_v1_ = lasso.max_corner().y() + margin;

  // Grid: the image pixels whose cells meet the widened bounding box. Compare in double before
  // converting, so that a huge lasso cannot overflow an int.
  auto first_cell = [](double coordinate, int size) {
    return static_cast<int>(
        std::clamp(std::floor(coordinate + 0.5), 0.0, static_cast<double>(size)));
  };
  auto last_cell = [](double coordinate, int size) {
    return static_cast<int>(std::clamp(std::floor(coordinate + 0.5), -1.0, size - 1.0));
  };
  col0_ = first_cell(bound_u0_, image_width);
  row0_ = first_cell(bound_v0_, image_height);
  const int col1 = last_cell(bound_u1_, image_width);
  const int row1 = last_cell(bound_v1_, image_height);
  if (col1 < col0_ || row1 < row0_) {
    // No grid: the 2 x 2 ring sends every position to the exact test (which finds it outside).
    cols_ = rows_ = 0;
    row_offsets_.assign(1, 0);
    cells_.assign(4, kBoundary);
    Pack();
    return;
  }
  cols_ = col1 - col0_ + 1;
  rows_ = row1 - row0_ + 1;
  grid_u0_ = col0_ - 0.5;
  grid_u1_ = col0_ + cols_ - 0.5;
  grid_v0_ = row0_ - 0.5;
  grid_v1_ = row0_ + rows_ - 0.5;
  stride_ = static_cast<std::size_t>(cols_) + 2;
  ring_u0_ = grid_u0_ - 1.0;
  ring_v0_ = grid_v0_ - 1.0;
  ring_max_col_ = cols_ + 1.0;
  ring_max_row_ = rows_ + 1.0;

  // For each edge, the grid rows whose (widened) band it meets. Used for the row edge lists and
  // for marking boundary cells.
  // Clamped in double on both sides before converting: an edge far above or below the grid
  // (a vertex at 1e12 px) gives an empty range, not an out-of-range conversion.
  auto row_range = [&](const Edge& e, int* r_lo, int* r_hi) {
    const double v_lo = std::min(e.vi, e.vj) - margin, v_hi = std::max(e.vi, e.vj) + margin;
    const double first = row0_, last = row0_ + rows_ - 1.0;
    *r_lo = static_cast<int>(std::clamp(std::floor(v_lo + 0.5), first, last + 1)) - row0_;
    *r_hi = static_cast<int>(std::clamp(std::floor(v_hi + 0.5), first - 1, last)) - row0_;
  };

  // Row edge lists (CSR), two passes: count, then fill.
  row_offsets_.assign(static_cast<std::size_t>(rows_) + 1, 0);
  for (const Edge& e : edges_) {
    int lo, hi;
    row_range(e, &lo, &hi);
    for (int r = lo; r <= hi; ++r) ++row_offsets_[r + 1];
  }
  for (int r = 0; r < rows_; ++r) row_offsets_[r + 1] += row_offsets_[r];
  row_edges_.resize(row_offsets_.back());
  std::vector<std::uint32_t> fill(row_offsets_.begin(), row_offsets_.end() - 1);
  for (std::uint32_t k = 0; k < edges_.size(); ++k) {
    int lo, hi;
    row_range(edges_[k], &lo, &hi);
    for (int r = lo; r <= hi; ++r) row_edges_[fill[r]++] = k;
  }

  // Scanline fill at each row's centre line: a cell centre c is inside iff an odd number of
  // intercepts lie strictly right of it (PNPOLY toggles when u < intercept).
  cells_.assign(static_cast<std::size_t>(rows_ + 2) * stride_, kOutside);
  std::vector<double> intercepts;
  for (int r = 0; r < rows_; ++r) {
    const double v = row0_ + r;
    intercepts.clear();
    for (std::uint32_t k = row_offsets_[r]; k < row_offsets_[r + 1]; ++k) {
      const Edge& e = edges_[row_edges_[k]];
      if ((e.vi > v) != (e.vj > v))
        intercepts.push_back((e.uj - e.ui) * (v - e.vi) / (e.vj - e.vi) + e.ui);
    }
    std::sort(intercepts.begin(), intercepts.end());
    // Centres c with exactly k intercepts <= c lie in [x_{k-1}, x_k); inside iff (m - k) is odd.
    const std::size_t m = intercepts.size();
    std::uint8_t* row_cells = cells_.data() + Index(0, r);
    for (std::size_t k = 0; k <= m; ++k) {
      if ((m - k) % 2 == 0) continue;
      const double from = k == 0 ? -INFINITY : intercepts[k - 1];
      const double to = k == m ? INFINITY : intercepts[k];
      // Integer centres c in [from, to), as grid columns.
      const double c_from = std::max(std::ceil(from), static_cast<double>(col0_));
      double c_to = std::min(std::ceil(to) - 1.0, col0_ + cols_ - 1.0);
      if (c_to >= c_from) {
        const int a = static_cast<int>(c_from) - col0_, b = static_cast<int>(c_to) - col0_;
        std::memset(row_cells + a, kInside, static_cast<std::size_t>(b - a) + 1);
      }
    }
  }

  // Boundary cells: every cell that an edge passes within `margin` of.
  for (const Edge& e : edges_) {
    int lo, hi;
    row_range(e, &lo, &hi);
    const double v_min = std::min(e.vi, e.vj), v_max = std::max(e.vi, e.vj);
    for (int r = lo; r <= hi; ++r) {
      const double band_lo = std::max(row0_ + r - 0.5 - margin, v_min);
      const double band_hi = std::min(row0_ + r + 0.5 + margin, v_max);
      // The u extent of the part of the edge inside the widened band, clipped to the edge.
      double u_lo = std::min(e.ui, e.uj), u_hi = std::max(e.ui, e.uj);
      if (e.vi != e.vj) {
        const double slope = (e.uj - e.ui) / (e.vj - e.vi);
        const double a = e.ui + slope * (band_lo - e.vi);
        const double b = e.ui + slope * (std::max(band_lo, band_hi) - e.vi);
        if (std::isfinite(a) && std::isfinite(b)) {  // else nearly horizontal: keep the whole edge
          u_lo = std::max(std::min(a, b), u_lo);
          u_hi = std::min(std::max(a, b), u_hi);
        }
      }
      const double c_lo = std::max(std::floor(u_lo - margin + 0.5), static_cast<double>(col0_));
      const double c_hi = std::min(std::floor(u_hi + margin + 0.5), col0_ + cols_ - 1.0);
      if (c_hi < c_lo) continue;
      const int a = static_cast<int>(c_lo) - col0_, b = static_cast<int>(c_hi) - col0_;
      std::memset(cells_.data() + Index(a, r), kBoundary, static_cast<std::size_t>(b - a) + 1);
    }
  }

  // The ring: a side is kBoundary where the widened bounding box runs past the grid (off the
  // image), so positions clamped onto it get the exact test; elsewhere they are outside.
  const bool past_left = bound_u0_ < grid_u0_, past_right = bound_u1_ >= grid_u1_;
  const bool past_top = bound_v0_ < grid_v0_, past_bottom = bound_v1_ >= grid_v1_;
  auto mark_ring = [&](int c, int r) {
    const bool left = c < 0, right = c == cols_, top = r < 0, bottom = r == rows_;
    const bool may_be_inside = (!left || past_left) && (!right || past_right) &&
                               (!top || past_top) && (!bottom || past_bottom);
    cells_[Index(c, r)] = may_be_inside ? kBoundary : kOutside;
  };
  for (int c = -1; c <= cols_; ++c) {
    mark_ring(c, -1);
    mark_ring(c, rows_);
  }
  for (int r = 0; r < rows_; ++r) {
    mark_ring(-1, r);
    mark_ring(cols_, r);
  }
  Pack();
}

void LassoRaster::Pack() {
  outside_index_ = cells_.size();
  // + the always-outside cell (code 0) and the always-boundary cell, padded with outside cells to
  // whole 32-bit words, which the vectorised lookup gathers.
  const std::size_t cells = cells_.size();
  packed_.assign(((cells + 2 + 15) / 16) * 4, 0);
  // Four cells (each 0..2) read as one little-endian word w = c0 | c1 << 8 | c2 << 16 | c3 << 24
  // pack into one byte as (w | w >> 6 | w >> 12 | w >> 18) & 0xFF; the compiler vectorises this.
  const std::uint8_t* c = cells_.data();
  std::uint8_t* packed = packed_.data();
  const std::size_t whole = cells / 4;
  for (std::size_t k = 0; k < whole; ++k) {
    std::uint32_t w;
    std::memcpy(&w, c + 4 * k, 4);
    packed[k] = static_cast<std::uint8_t>(w | (w >> 6) | (w >> 12) | (w >> 18));
  }
  const auto put = [&](std::size_t i, unsigned code) {
    packed_[i >> 2] = static_cast<std::uint8_t>(packed_[i >> 2] | (code << ((i & 3) << 1)));
  };
  for (std::size_t i = whole * 4; i < cells; ++i) put(i, cells_[i]);
  put(boundary_index(), kBoundary);
}

std::size_t LassoRaster::CountCells(Cell kind) const {
  std::size_t count = 0;
  for (int r = 0; r < rows_; ++r) {
    const auto row = cells_.begin() + static_cast<std::ptrdiff_t>(Index(0, r));
    count += static_cast<std::size_t>(std::count(row, row + cols_, kind));
  }
  return count;
}

bool LassoRaster::ContainsInRow(int row, double u, double v) const {
  bool inside = false;
  for (std::uint32_t k = row_offsets_[row]; k < row_offsets_[row + 1]; ++k) {
    if (EdgeToggles(edges_[row_edges_[k]], u, v)) inside = !inside;
  }
  return inside;
}

bool LassoRaster::ContainsAnyRow(double u, double v) const {
  bool inside = false;
  for (const Edge& e : edges_) {
    if (EdgeToggles(e, u, v)) inside = !inside;
  }
  return inside;
}

}  // namespace keepout
