#include "keepout/constraint/surface_proxy.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

namespace keepout {
namespace {

constexpr double kTolerance_m = 1e-9;
// A slide shorter than this, or one that brings the proxy no nearer than this, ends the tick's
// search: 0.1 um is 0.1 mN at kp = 1000 N/m, and the next tick goes on from there.
constexpr double kConverged_m = 1e-7;
// A slide that lands on a face turned too far is tried this many times (cut at that face's plane,
// then along the crease, then halved); one that still fails rests there for this tick (a proxy
// against an edge; the next tick goes on).
constexpr int kHalvings = 5;
// Closer than this to the boundary the proxy is in contact (1 um: 1 mN at kp = 1000 N/m).
constexpr double kContact_m = 1e-6;
constexpr double kInf = std::numeric_limits<double>::infinity();
// The largest turn of the contact normal from the entry face while the tool is inside: cos 60°.
constexpr double kMinTurnCosine = 0.5;

struct Grown {
  double g;  // signed distance to the grown boundary (+inf: no surface here)
  Eigen::Vector3d n;
};

// `hint` carries the feature of the last query near x to the next (MeshVolume starts its search
// there), which makes a query on or near the boundary cost little more than one triangle.
Grown QueryGrown(const SafetyVolume& volume, const Eigen::Vector3d& x, double offset,
                 std::uint32_t* hint) noexcept {
  const SurfaceQuery q = volume.QueryNear(x, *hint);
  *hint = q.feature;
  if (!std::isfinite(q.d_m) || !q.n_C.allFinite()) return {kInf, Eigen::Vector3d::UnitZ()};
  return {q.d_m - offset, q.n_C};
}

}  // namespace

void SurfaceProxy::Seat(const SafetyVolume& volume, const Eigen::Vector3d& x_C,
                        double offset_m) noexcept {
  seated_ = true;
  const Grown at = QueryGrown(volume, x_C, offset_m, &hint_);
  tool_hint_ = hint_;
  tool_x_C_ = x_C;
  tool_depth_m_ = tool_queried_depth_m_ = at.g < 0 ? -at.g : 0.0;
  p_C_ = at.g < 0 ? Eigen::Vector3d(x_C - at.g * at.n) : x_C;
  Remember(&volume, offset_m, at.g >= 0, at.g, at.n);
  bound_m_ = std::isfinite(at.g) ? std::max(at.g, 0.0) : 0.0;
  exact_ = std::isfinite(at.g);
  in_contact_ = at.g < 0;
  entry_n_C_ = at.n;
  refreshed_bound_m_ = bound_m_;
}

void SurfaceProxy::Remember(const SafetyVolume* volume, double offset_m, bool valid, double g,
                            const Eigen::Vector3d& n) noexcept {
  cached_ = valid;
  cached_volume_ = volume;
  cached_offset_m_ = offset_m;
  cached_g_ = g;
  cached_n_C_ = n;
}

void SurfaceProxy::QueryAtProxy(const SafetyVolume& volume, double offset_m, double* g,
                                Eigen::Vector3d* n) noexcept {
  // Remembered from the query that put the proxy here, if it has not moved since.
  if (cached_ && cached_volume_ == &volume && cached_offset_m_ == offset_m) {
    *g = cached_g_;
    *n = cached_n_C_;
    return;
  }
  const Grown at = QueryGrown(volume, p_C_, offset_m, &hint_);
  Remember(&volume, offset_m, true, at.g, at.n);
  *g = at.g;
  *n = at.n;
}

double SurfaceProxy::RefreshClearance(const SafetyVolume& volume, double offset_m,
                                      double relative_slack) noexcept {
  // The slack is asked of the grown distance g = d - offset, but the volume answers for d: a
  // share s g / (g + offset) of d is s of g. The current bound stands in for g (it is no more).
  double slack = relative_slack > 0 && std::isfinite(relative_slack) ? relative_slack : 0.0;
  slack = bound_m_ > 0 ? slack * bound_m_ / (bound_m_ + std::max(offset_m, 0.0)) : 0.0;
  const double d = volume.ClearanceNear(p_C_, &hint_, slack);
  exact_ = true;
  if (!std::isfinite(d)) {
    bound_m_ = refreshed_bound_m_ = 0;
    return kInf;
  }
  bound_m_ = std::max(d / (1 + slack) - offset_m, 0.0);
  refreshed_bound_m_ = bound_m_;
  return bound_m_;
}

bool SurfaceProxy::ProvenDeep(const SafetyVolume& volume, const Eigen::Vector3d& x_C,
                              double offset_m, double moved) noexcept {
  // The last tool point, `moved` from x, was inside the grown volume: its distance d to the
  // boundary was below the offset. If no boundary is within rho of x, the whole ball around x is
  // on one side; were it outside, the last point (in the ball) would be at d > rho - moved; so
  // with rho >= offset + moved x is inside, more than rho deep, and more than rho + offset deep
  // in the grown volume. The ball is about half the depth: it holds for a while yet, and a
  // ball clear of the boundary is cheap to prove (only the boxes within it are searched) where
  // the exact depth must rule out every triangle almost as near as the nearest (25 us, 3-4 mm
  // in). Else the exact query (near the boundary, where it is cheap).
  const double offset = std::max(offset_m, 0.0);
  // The ball must hold the last point; a tool on its way out is nearer the boundary than the
  // ball: then one half as big, twice. A ball that holds on the first try is tried 1.5 times as
  // big the next time (a tool on its way in).
  const double least = offset + moved + kTolerance_m;
  double rho = std::max(0.5 * (tool_queried_depth_m_ - offset), 2 * least);
  for (int attempt = 0; attempt < 3 && rho >= least; ++attempt) {
    if (volume.NoBoundaryWithin(x_C, rho, tool_hint_)) {
      tool_depth_m_ = rho + offset;
      tool_queried_depth_m_ = 2 * (attempt == 0 ? 1.5 * rho : rho) + offset;
      return true;
    }
    rho *= 0.5;
  }
  return false;
}

bool SurfaceProxy::ProvenOutside(const SafetyVolume& volume, const Eigen::Vector3d& x_C,
                                 double offset_m) noexcept {
  // The proxy is free at p_C_, outside by at least bound_m_, and x is `moved` from it: the grown
  // distance g = d - offset is 1-Lipschitz, so g(x) >= bound_m_ - moved. Were x inside (g < 0),
  // its distance d to the boundary would be below max(offset, moved - bound_m_ - offset) in
  // magnitude. The unsigned distance found with a slack is at most (1 + s) |d|: one above that
  // proves x outside, with d >= it / (1 + s). A search with a slack is cheap far from the mesh,
  // where an exact one must rule out every triangle almost as near as the nearest (13 us at
  // 1-10 mm); in contact, or near, the exact query decides.
  const double offset = std::max(offset_m, 0.0);
  const double moved = (x_C - p_C_).norm();
  // The slack is for the grown distance, the search's for d: scaled as in RefreshClearance, with
  // the last refreshed clearance for the grown distance's scale (0 just out of contact: exact).
  const double scale =
      std::max(std::isfinite(refreshed_bound_m_) ? refreshed_bound_m_ : 0.0, bound_m_);
  const double slack = scale > 0 ? kClearanceSlack * scale / (scale + offset) : 0.0;
  const double u = volume.ClearanceNear(x_C, &tool_hint_, slack);
  if (!std::isfinite(u)) return false;  // no surface: the exact query says what that means
  const double d = u / (1 + slack);
  if (!(d > std::max(offset, moved - bound_m_ - offset) + kTolerance_m)) return false;
  p_C_ = x_C;
  cached_ = false;
  hint_ = tool_hint_;
  tool_depth_m_ = 0;
  bound_m_ = d - offset;
  // A refresh if it is at least 1 - s of the grown distance (which is at most u - offset); else
  // the caller's next RefreshClearance makes it one.
  exact_ = bound_m_ >= (1 - kClearanceSlack) * (u - offset);
  refreshed_bound_m_ = exact_ ? bound_m_ : kInf;
  return true;
}

void SurfaceProxy::Follow(const SafetyVolume& volume, const Eigen::Vector3d& x_C,
                          double offset_m, double known_depth_m) noexcept {
  Move(volume, x_C, offset_m, known_depth_m);
  if (exact_) refreshed_bound_m_ = bound_m_;
}

void SurfaceProxy::Move(const SafetyVolume& volume, const Eigen::Vector3d& x_C,
                        double offset_m, double known_depth_m) noexcept {
  if (!x_C.allFinite()) return;
  if (!seated_) {
    Seat(volume, x_C, offset_m);
    return;
  }
  // Far from the volume: the bound alone proves the straight move stays outside.
  const double first = (x_C - p_C_).norm();
  if (first < bound_m_ - kTolerance_m) {
    p_C_ = x_C;
    cached_ = false;
    bound_m_ -= first;
    exact_ = false;
    return;
  }
  // While the tool point is inside, the proxy keeps to the faces whose normal is within
  // kMaxTurn of the one it came in through: it may slide over the gentle creases of the tissue,
  // but not over the sharp edge between a wall and the top, so deeper in it does not pop over to
  // the face that has become the nearest.
  Eigen::Vector3d accepted = p_C_;
  // A tool point outside the solid has its proxy on it: the constraint is unilateral, so a
  // proxy that lags behind a tool that has left would pull it back in.
  // The tool point's depth is 1-Lipschitz too: a point that was this deep and has moved less is
  // still inside, without a query; so is one the caller knows to be inside.
  const double tool_moved = (x_C - tool_x_C_).norm();
  tool_x_C_ = x_C;
  const double own = in_contact_ ? tool_depth_m_ - tool_moved : 0.0;
  const double known = std::isfinite(known_depth_m) ? known_depth_m : 0.0;
  if (std::max(own, known) > kTolerance_m) {
    tool_depth_m_ = std::max(own, known);
  } else if (in_contact_ && tool_depth_m_ > kTolerance_m &&
             ProvenDeep(volume, x_C, offset_m, tool_moved)) {
    // Still inside (tool_depth_m_ is the ball's bound now).
  } else if (!in_contact_ && ProvenOutside(volume, x_C, offset_m)) {
    return;
  } else {
    const Grown at_tool = QueryGrown(volume, x_C, offset_m, &tool_hint_);
    tool_depth_m_ = tool_queried_depth_m_ = at_tool.g < 0 ? -at_tool.g : 0.0;
    if (at_tool.g >= 0) {
      p_C_ = x_C;
      Remember(&volume, offset_m, true, at_tool.g, at_tool.n);
      in_contact_ = false;
      bound_m_ = std::isfinite(at_tool.g) ? at_tool.g : 0.0;
      exact_ = std::isfinite(at_tool.g);
      hint_ = tool_hint_;
      return;
    }
  }
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    const Eigen::Vector3d delta = x_C - p_C_;
    const double distance = delta.norm();
    if (distance <= kTolerance_m) {
      p_C_ = x_C;
      cached_ = false;
      in_contact_ = false;
      return;
    }
    Grown at;
    QueryAtProxy(volume, offset_m, &at.g, &at.n);
    exact_ = true;
    if (!std::isfinite(at.g)) {
      // No surface near the proxy (an open patch, past its edge): it moves freely, and is pushed
      // out if that lands it inside.
      p_C_ = x_C;
      const Grown landed = QueryGrown(volume, p_C_, offset_m, &hint_);
      Remember(&volume, offset_m, landed.g >= 0, landed.g, landed.n);
      if (landed.g < 0) p_C_ -= landed.g * landed.n;
      in_contact_ = landed.g < 0;
      entry_n_C_ = landed.n;
      bound_m_ = 0;
      return;
    }
    if (at.g <= kContact_m) {
      if (!in_contact_) {
        in_contact_ = true;
        entry_n_C_ = at.n;
      } else if (at.n.dot(entry_n_C_) < kMinTurnCosine) {
        p_C_ = accepted;  // it reached another face of the solid: rest where it last was
        cached_ = false;
        bound_m_ = 0;
        return;
      }
      accepted = p_C_;
    }
    if (at.g < -kTolerance_m) {
      // Inside (the volume moved): back onto the boundary first. Within 1 nm it is on it (the
      // volume's own precision), or rounding would send it round this loop again and again.
      p_C_ -= at.g * at.n;
      cached_ = false;
      bound_m_ = 0;
      continue;
    }
    if (at.g > kContact_m) {
      // Free: a step no longer than the clearance cannot cross the boundary.
      const double step = std::min(distance, at.g);
      p_C_ += delta * (step / distance);
      cached_ = false;
      bound_m_ = at.g - step;
      exact_ = step == 0;
      if (step == distance) {
        in_contact_ = false;
        return;
      }
      continue;
    }
    // In contact: keep the part of the step that does not go in, then land on the boundary; a
    // landing on a face turned too far from the entry face is shortened until it is not.
    const double inwards = delta.dot(at.n);
    Eigen::Vector3d slide = inwards < 0 ? Eigen::Vector3d(delta - inwards * at.n) : delta;
    if (slide.norm() <= kConverged_m) {
      bound_m_ = 0;
      return;
    }
    Eigen::Vector3d next;
    double bound = 0;
    bool found = false;
    Grown at_next;
    bool projected = false;
    bool cut = false;
    for (int attempt = 0; attempt < kHalvings; ++attempt) {
      next = p_C_ + slide;
      const Grown landed = QueryGrown(volume, next, offset_m, &hint_);
      at_next = landed;
      projected = landed.g < 0;
      bound = std::isfinite(landed.g) ? std::max(landed.g, 0.0) : 0.0;
      // Where the landing's closest boundary point is (its foot on the boundary).
      const Eigen::Vector3d foot =
          std::isfinite(landed.g) ? Eigen::Vector3d(next - landed.g * landed.n) : next;
      if (landed.g < 0) {
        next = foot;
        bound = 0;
      }
      const bool off = !std::isfinite(landed.g) || landed.g > kContact_m;
      if (off && inwards >= 0) {
        found = true;  // a step out of the solid: free, as it is
        break;
      }
      if (std::isfinite(landed.g)) {  // else no surface there while pushed in: not found
        // A landing off the boundary (a slide along the tangent of a convex face, or past a
        // convex edge) goes down onto its foot: on a bulge that is the surface under it, past an
        // edge the edge itself (the foot of a point beyond an edge is on the edge).
        if (off) {
          next = foot;
          bound = 0;
          projected = true;
        }
        found = landed.n.dot(entry_n_C_) >= kMinTurnCosine;
        if (found) break;
      }
      // The next try. Once, the slide is cut where the landing's foot lies along it (just short
      // of the edge the slide crossed: one query, not a run of halvings towards it); with the
      // proxy at that edge already, the slide keeps only its part along the edge (the crease
      // between the face and the landing's). Otherwise, and after that, it is halved.
      double factor = 0.5;
      if (!cut && std::isfinite(landed.g)) {
        cut = true;
        const double t = (foot - p_C_).dot(slide) / slide.squaredNorm();
        if (t > 1e-3 && t < 1) {
          factor = 0.999 * t;
        } else if (t <= 1e-3) {
          const Eigen::Vector3d crease = at.n.cross(landed.n);
          if (crease.norm() > 1e-6) {
            const Eigen::Vector3d e = crease.normalized();
            slide = slide.dot(e) * e;
            factor = 1;
          }
        }
      }
      slide *= factor;
      if (slide.norm() <= kConverged_m) break;
    }
    // A step that brings the proxy no nearer the tool point: it rests (a corner, a local
    // minimum of the distance on the boundary).
    if (!found || !((x_C - next).norm() < distance - kConverged_m)) {
      bound_m_ = 0;
      return;
    }
    p_C_ = next;
    Remember(&volume, offset_m, !projected, at_next.g, at_next.n);
    bound_m_ = bound;
  }
  // Out of iterations: the last move is checked like the others.
  Grown at;
  QueryAtProxy(volume, offset_m, &at.g, &at.n);
  if (in_contact_ && at.g <= kContact_m && at.n.dot(entry_n_C_) < kMinTurnCosine) {
    p_C_ = accepted;
    cached_ = false;
    bound_m_ = 0;
  } else if (at.g < 0) {
    p_C_ -= at.g * at.n;
    cached_ = false;
    bound_m_ = 0;
  }
}

}  // namespace keepout
