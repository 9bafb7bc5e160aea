#include "keepout/sim/trial_metrics.h"

#include <algorithm>
#include <cmath>

#include "keepout/common/error.h"

namespace keepout {
namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

void CollisionCounter::Update(double t, bool touching) {
  if (touching && !touching_) {
    if (open_ && t - last_end_ <= debounce_s_) {
      // The same collision resumes.
    } else {
      if (open_) closed_time_ += last_end_ - start_;
      ++collisions_;
      start_ = t;
      open_ = true;
    }
  } else if (!touching && touching_) {
    last_end_ = t;
  }
  touching_ = touching;
  if (touching_) last_end_ = t;
}

void CollisionCounter::Finish(double t) {
  if (touching_) last_end_ = t;
  if (open_) closed_time_ += last_end_ - start_;
  open_ = false;
  touching_ = false;
}

double CollisionCounter::total_time_s() const {
  return closed_time_ + (open_ ? last_end_ - start_ : 0.0);
}

CutTracker::CutTracker(const Eigen::Vector2d& centre, double tumour_area_m2,
                       const std::array<double, 360>* tumour_radius)
    : centre_(centre), tumour_area_m2_(tumour_area_m2) {
  if (tumour_radius) tumour_radius_ = *tumour_radius;
  if (!centre.allFinite() || !(tumour_area_m2 > 0)) {
    throw InputError("a cut tracker needs a finite centre and a tumour area > 0");
  }
}

void CutTracker::Mark(double from, double to) {
  // The shorter way round from one direction to the other (segments are short).
  double delta = std::remainder(to - from, 2 * kPi);
  const double start = delta >= 0 ? from : from + delta;
  delta = std::abs(delta);
  const double deg = 180.0 / kPi;
  const double a0 = start * deg, a1 = (start + delta) * deg;
  for (long k = static_cast<long>(std::floor(a0)); k <= static_cast<long>(std::floor(a1)); ++k) {
    const auto bin = static_cast<std::size_t>(((k % kBins) + kBins) % kBins);
    if (!bin_[bin]) {
      bin_[bin] = true;
      ++covered_;
    }
  }
}

void CutTracker::Update(const Eigen::Vector2d& uv, bool cutting) {
  if (!uv.allFinite()) cutting = false;
  if (cutting) {
    if (was_cutting_ && !path_.empty()) {
      const Eigen::Vector2d a = path_.back() - centre_, b = uv - centre_;
      Mark(std::atan2(a.y(), a.x()), std::atan2(b.y(), b.x()));
    }
    path_.push_back(uv);
    const Eigen::Vector2d d = uv - centre_;
    double deg = std::atan2(d.y(), d.x()) * 180 / kPi;
    if (deg < 0) deg += 360;
    radii_[static_cast<std::size_t>(deg) % kBins].push_back(d.norm());
  }
  was_cutting_ = cutting;
}

double CutTracker::enclosed_area_m2() const {
  double area = 0;
  std::vector<double> r;
  for (int k = 0; k < kBins; ++k) {
    r = radii_[static_cast<std::size_t>(k)];
    double median = 0;
    if (!bin_[static_cast<std::size_t>(k)]) {
      median = tumour_radius_[static_cast<std::size_t>(k)];
    } else if (!r.empty()) {
      std::sort(r.begin(), r.end());
      median = r.size() % 2 ? r[r.size() / 2] : 0.5 * (r[r.size() / 2 - 1] + r[r.size() / 2]);
    } else {
      // A direction swept by one long segment holds no point: its radius is where the segment
      // crosses it.
      const double a = (k + 0.5) * kPi / 180;
      const Eigen::Vector2d dir(std::cos(a), std::sin(a));
      for (std::size_t i = 1; i < path_.size(); ++i) {
        const Eigen::Vector2d p = path_[i - 1] - centre_, q = path_[i] - centre_;
        const double cross_p = dir.x() * p.y() - dir.y() * p.x();
        const double cross_q = dir.x() * q.y() - dir.y() * q.x();
        if (cross_p * cross_q > 0) continue;
        const double s = cross_p / (cross_p - cross_q);
        const Eigen::Vector2d x = p + s * (q - p);
        if (x.dot(dir) > 0) {
          median = x.norm();
          break;
        }
      }
    }
    area += 0.5 * median * median * (kPi / 180);
  }
  return area;
}

double CutTracker::healthy_removed_pct() const {
  return (enclosed_area_m2() - tumour_area_m2_) / tumour_area_m2_ * 100.0;
}

}  // namespace keepout
