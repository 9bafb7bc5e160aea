#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

namespace keepout {

/// Collisions between the tool and the arteries (thesis §4.2): the number of entries and the
/// total duration T = Σ T_i. A contact that ends and starts again within `debounce_s` is one
/// collision (the time between counts towards it), so a tool grazing the wall does not count a
/// collision per sample.
class CollisionCounter {
 public:
  explicit CollisionCounter(double debounce_s = 0.1) : debounce_s_(debounce_s) {}
  /// `touching` at time t (non-decreasing).
  void Update(double t, bool touching);
  /// Closes an open collision at time t (the end of the trial).
  void Finish(double t);
  int collisions() const { return collisions_; }
  double total_time_s() const;

 private:
  double debounce_s_;
  int collisions_ = 0;
  bool touching_ = false;
  bool open_ = false;  // a collision that may still continue
  double start_ = 0, last_end_ = 0;
  double closed_time_ = 0;  // durations of finished collisions
};

/// The simulated cut around the tumour, in the task plane (thesis §4.1-4.2): the path of the tool
/// while it cuts, the angular coverage around the tumour's centre, and A_s, the area the cut
/// encloses.
class CutTracker {
 public:
  static constexpr int kBins = 360;
  /// @param centre the tumour footprint's centre; @param tumour_area_m2 A_t;
  /// @param tumour_radius the footprint's edge in each direction (optional: for the area of a
  ///        cut that does not enclose yet).
  CutTracker(const Eigen::Vector2d& centre, double tumour_area_m2,
             const std::array<double, 360>* tumour_radius = nullptr);
  /// A tool position (plane coordinates) and whether it cuts there (gripper closed and in
  /// contact with the kidney). Consecutive cutting positions form the cut line; each segment marks
  /// the one-degree directions it sweeps around the centre.
  void Update(const Eigen::Vector2d& uv, bool cutting);
  /// The cut surrounds the tumour: every direction is cut.
  bool encloses() const { return covered_ == kBins; }
  int covered_bins() const { return covered_; }
  /// A_s: the area inside the cut, ½ Σ r_k² Δθ over the one-degree directions, r_k the median
  /// distance from the centre of the cut points in direction k. A clean single pass gives the
  /// polygon's area to within the bins' resolution; a stretch cut twice (after the tool lifted)
  /// is counted once, not twice as a polygon's winding would. Until the cut encloses, the
  /// directions not cut yet count the tumour's own edge (so an unfinished cut reports the
  /// healthy tissue removed so far); without the tumour's edge they count 0.
  double enclosed_area_m2() const;
  /// Thesis eq. 4.1: (A_s − A_t) / A_t · 100.
  double healthy_removed_pct() const;

 private:
  void Mark(double from, double to);
  Eigen::Vector2d centre_;
  double tumour_area_m2_;
  std::vector<Eigen::Vector2d> path_;
  std::array<std::vector<double>, kBins> radii_;
  std::array<double, kBins> tumour_radius_{};
  bool was_cutting_ = false;
  std::array<bool, kBins> bin_{};
  int covered_ = 0;
};

}  // namespace keepout
