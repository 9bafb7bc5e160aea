#include "keepout/surface/poisson.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <string>
#include "keepout/common/parallel.h"
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "keepout/proximity/point_set_index.h"

namespace keepout {
namespace {

using Clock = std::chrono::steady_clock;
using Eigen::Vector3d;

std::string Fmt(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof text, format, value);
  return text;
}

class Deadline {
 public:
  explicit Deadline(double budget_s) : start_(Clock::now()), budget_s_(budget_s) {}
  double ElapsedMs() const {
    return std::chrono::duration<double, std::milli>(Clock::now() - start_).count();
  }
  void Check(const char* stage) const {
    const double ms = ElapsedMs();
    if (ms > budget_s_ * 1e3) {
      throw PoissonBudgetExceeded("Poisson reconstruction stopped in the " + std::string(stage) +
                                  " after " + Fmt("%.0f", ms) + " ms, over its time budget of " +
                                  Fmt("%.0f", budget_s_ * 1e3) +
                                  " ms; lower --depth or give it more time");
    }
  }

 private:
  Clock::time_point start_;
  double budget_s_;
};

// f(i) for i in [0, count) on the machine's cores; f must be thread-safe (each i writes its own
// outputs, so the result does not depend on the thread count).
template <typename F>
void OnCores(std::size_t count, F&& f) {
  keepout::ParallelFor(MachineThreads(), count, std::max<std::size_t>(1, count / 64), f);
}

// A grid of nodes; node (i, j, k) is at origin + cell * (i, j, k) on the finest level.
struct Grid {
  int nx = 0, ny = 0, nz = 0;
  std::size_t size() const {
    return static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny) *
           static_cast<std::size_t>(nz);
  }
  std::size_t sy() const { return static_cast<std::size_t>(nx); }
  std::size_t sz() const { return static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny); }
  std::size_t Index(int i, int j, int k) const {
    return static_cast<std::size_t>(i) + sy() * static_cast<std::size_t>(j) +
           sz() * static_cast<std::size_t>(k);
  }
};

// The eight trilinear weights of position u (in node units) on grid g: f(node index, weight).
template <typename F>
void ForEachCorner(const Grid& g, const Vector3d& u, F&& f) {
  const int n[3] = {g.nx, g.ny, g.nz};
  int base[3];
  double t[3];
  for (int a = 0; a < 3; ++a) {
    const int b = std::clamp(static_cast<int>(std::floor(u[a])), 0, n[a] - 2);
    base[a] = b;
    t[a] = std::clamp(u[a] - b, 0.0, 1.0);
  }
  const std::size_t origin = g.Index(base[0], base[1], base[2]);
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
    const double w = (dx ? t[0] : 1 - t[0]) * (dy ? t[1] : 1 - t[1]) * (dz ? t[2] : 1 - t[2]);
    f(origin + static_cast<std::size_t>(dx) + g.sy() * static_cast<std::size_t>(dy) +
          g.sz() * static_cast<std::size_t>(dz),
      w);
  }
}

double Dot(const std::vector<double>& a, const std::vector<double>& b) {
  double sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) sum += a[i] * b[i];
  return sum;
}

// One level of the multigrid hierarchy: A = lap * (graph Laplacian) + S, where S screens the
// indicator at the samples (trilinear weights at this level's resolution).
struct Level {
  Grid grid;
  double lap = 1;              // 2^l: the gradient energy of a coarser grid, in its own cell units
  std::vector<double> degree;  // neighbours of each node (Neumann boundary: fewer at the faces)
  std::vector<std::size_t> corner;         // 8 per sample: the nodes of its trilinear weights
  std::vector<double> weight;              // 8 per sample: the weights
  std::vector<std::size_t> stencil_node;   // or S as rows: the nodes it touches,
  std::vector<double> stencil;             // 27 coefficients per node,
  std::ptrdiff_t stencil_offset[27] = {};  // to the nodes at offsets (-1..1)^3
  std::vector<double> diag;                // of A
  std::vector<double> x, b, r, ax;
};

class Solver {
 public:
  Solver(const Grid& finest, int levels, const std::vector<Vector3d>& q,
         const std::vector<double>& beta)
      : beta_(beta) {
    Grid g = finest;
    for (int l = 0; l < levels; ++l) {
      Level level;
      level.grid = g;
      level.lap = std::ldexp(1.0, l);
      const std::size_t n = g.size();
      level.degree.resize(n);
      for (int k = 0; k < g.nz; ++k) {
        for (int j = 0; j < g.ny; ++j) {
          for (int i = 0; i < g.nx; ++i) {
            level.degree[g.Index(i, j, k)] =
                (i > 0) + (i < g.nx - 1) + (j > 0) + (j < g.ny - 1) + (k > 0) + (k < g.nz - 1);
          }
        }
      }
      level.diag.resize(n);
      for (std::size_t i = 0; i < n; ++i) level.diag[i] = level.lap * level.degree[i];
      level.corner.reserve(8 * q.size());
      level.weight.reserve(8 * q.size());
      for (std::size_t s = 0; s < q.size(); ++s) {
        // Positions scale as the cells, by lap = 2^l.
        ForEachCorner(g, q[s] / level.lap, [&](std::size_t node, double w) {
          level.diag[node] += beta[s] * w * w;
          level.corner.push_back(node);
          level.weight.push_back(w);
        });
      }
      // Many samples per node (a dense cloud, or a coarse level): S as 27-entry rows of the
      // nodes it touches is cheaper to apply than sample by sample.
      std::vector<std::int32_t> row(n, -1);
      std::size_t rows = 0;
      for (const std::size_t node : level.corner) {
        if (row[node] < 0) row[node] = static_cast<std::int32_t>(rows++);
      }
      if (27 * rows < 16 * q.size()) {
        level.stencil_node.resize(rows);
        for (std::size_t node = 0; node < n; ++node) {
          if (row[node] >= 0) level.stencil_node[static_cast<std::size_t>(row[node])] = node;
        }
        level.stencil.assign(27 * rows, 0.0);
        for (std::size_t s = 0; s < q.size(); ++s) {
          const std::size_t* corner = &level.corner[8 * s];
          const double* weight = &level.weight[8 * s];
          for (int a = 0; a < 8; ++a) {
            double* out = &level.stencil[27 * static_cast<std::size_t>(row[corner[a]])];
            for (int c = 0; c < 8; ++c) {
              // Corner bits to the offset (-1, 0, 1 per axis) from corner a to corner c.
              const int dx = (c & 1) - (a & 1), dy = ((c >> 1) & 1) - ((a >> 1) & 1),
                        dz = ((c >> 2) & 1) - ((a >> 2) & 1);
              out[(dx + 1) + 3 * (dy + 1) + 9 * (dz + 1)] += beta[s] * weight[a] * weight[c];
            }
          }
        }
        for (int o = 0; o < 27; ++o) {
          const int dx = o % 3 - 1, dy = (o / 3) % 3 - 1, dz = o / 9 - 1;
          level.stencil_offset[o] = static_cast<std::ptrdiff_t>(dx) +
                                    static_cast<std::ptrdiff_t>(g.sy()) * dy +
                                    static_cast<std::ptrdiff_t>(g.sz()) * dz;
        }
        level.corner.clear();
        level.weight.clear();
      }
      level.x.assign(n, 0);
      level.b.assign(n, 0);
      level.r.assign(n, 0);
      level.ax.assign(n, 0);
      levels_.push_back(std::move(level));
      g = Grid{(g.nx - 1) / 2 + 1, (g.ny - 1) / 2 + 1, (g.nz - 1) / 2 + 1};
    }
  }

  const Level& finest() const { return levels_.front(); }

  // y = A x on level l.
  void Apply(int l, const std::vector<double>& x, std::vector<double>& y) const {
    const Level& level = levels_[static_cast<std::size_t>(l)];
    const Grid& g = level.grid;
    const std::size_t n = g.size(), sy = g.sy(), sz = g.sz();
    const double lap = level.lap;
    for (std::size_t i = 0; i < n; ++i) y[i] = lap * level.degree[i] * x[i];
    for (std::size_t i = 0; i + sz < n; ++i) y[i] -= lap * x[i + sz];
    for (std::size_t i = sz; i < n; ++i) y[i] -= lap * x[i - sz];
    for (std::size_t plane = 0; plane < n; plane += sz) {
      for (std::size_t i = plane; i + sy < plane + sz; ++i) y[i] -= lap * x[i + sy];
      for (std::size_t i = plane + sy; i < plane + sz; ++i) y[i] -= lap * x[i - sy];
    }
    for (std::size_t row = 0; row < n; row += sy) {
      for (std::size_t i = row; i + 1 < row + sy; ++i) y[i] -= lap * x[i + 1];
      for (std::size_t i = row + 1; i < row + sy; ++i) y[i] -= lap * x[i - 1];
    }
    if (!level.stencil_node.empty()) {
      const double* row = level.stencil.data();
      for (const std::size_t node : level.stencil_node) {
        double sum = 0;
        for (int o = 0; o < 27; ++o) {
          // A node on the grid's faces has zero entries towards the outside: skip them.
          if (row[o] == 0) continue;
          sum += row[o] * x[static_cast<std::size_t>(static_cast<std::ptrdiff_t>(node) +
                                                     level.stencil_offset[o])];
        }
        y[node] += sum;
        row += 27;
      }
      return;
    }
    const std::size_t* corner = level.corner.data();
    const double* weight = level.weight.data();
    for (std::size_t s = 0; s < beta_.size(); ++s, corner += 8, weight += 8) {
      double value = 0;
      for (int c = 0; c < 8; ++c) value += weight[c] * x[corner[c]];
      value *= beta_[s];
      for (int c = 0; c < 8; ++c) y[corner[c]] += value * weight[c];
    }
  }

  // Solves A x = b on the finest level by multigrid-preconditioned conjugate gradients.
  // Returns the iterations taken; *relative gets |r| / |b|.
  int Solve(const std::vector<double>& b, std::vector<double>& x, double tolerance,
            int max_iterations, const Deadline& deadline, double* relative) {
    const std::size_t n = b.size();
    x.assign(n, 0);
    std::vector<double> r = b, z(n), p(n), ap(n);
    const double b_norm = std::sqrt(Dot(b, b));
    *relative = 0;
    if (!(b_norm > 0)) return 0;
    Precondition(r, z);
    p = z;
    double rz = Dot(r, z);
    for (int it = 1; it <= max_iterations; ++it) {
      Apply(0, p, ap);
      const double alpha = rz / Dot(p, ap);
      for (std::size_t i = 0; i < n; ++i) {
        x[i] += alpha * p[i];
        r[i] -= alpha * ap[i];
      }
      *relative = std::sqrt(Dot(r, r)) / b_norm;
      if (*relative <= tolerance) return it;
      deadline.Check("solve");
      Precondition(r, z);
      const double rz_next = Dot(r, z);
      const double beta = rz_next / rz;
      rz = rz_next;
      for (std::size_t i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
    }
    return max_iterations;
  }

 private:
  static constexpr double kOmega = 0.8;  // damped Jacobi
  static constexpr int kSweeps = 3;      // before and after each coarse correction

  void Precondition(const std::vector<double>& r, std::vector<double>& z) {
    Level& top = levels_.front();
    top.b = r;
    VCycle(0);
    z = top.x;
  }

  void Smooth(int l, int sweeps) {
    Level& level = levels_[static_cast<std::size_t>(l)];
    for (int s = 0; s < sweeps; ++s) {
      Apply(l, level.x, level.ax);
      for (std::size_t i = 0; i < level.x.size(); ++i) {
        level.x[i] += kOmega * (level.b[i] - level.ax[i]) / level.diag[i];
      }
    }
  }

  // x of level l from its b, starting at x = 0.
  void VCycle(int l) {
    Level& level = levels_[static_cast<std::size_t>(l)];
    std::fill(level.x.begin(), level.x.end(), 0.0);
    if (static_cast<std::size_t>(l) + 1 == levels_.size()) {
      SolveCoarsest(level, l);
      return;
    }
    Smooth(l, kSweeps);
    Apply(l, level.x, level.ax);
    for (std::size_t i = 0; i < level.x.size(); ++i) level.r[i] = level.b[i] - level.ax[i];
    Level& coarse = levels_[static_cast<std::size_t>(l) + 1];
    std::fill(coarse.b.begin(), coarse.b.end(), 0.0);
    Transfer(level.grid, coarse.grid,
             [&](std::size_t f, std::size_t c, double w) { coarse.b[c] += w * level.r[f]; });
    VCycle(l + 1);
    Transfer(level.grid, coarse.grid,
             [&](std::size_t f, std::size_t c, double w) { level.x[f] += w * coarse.x[c]; });
    Smooth(l, kSweeps);
  }

  // The coarsest grid (a few hundred nodes at most) is solved directly: A assembled column by
  // column and factorised once.
  void SolveCoarsest(Level& level, int l) {
    const std::size_t n = level.x.size();
    if (coarsest_.rows() == 0) {
      Eigen::MatrixXd a(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
      std::vector<double> unit(n, 0.0), column(n);
      for (std::size_t c = 0; c < n; ++c) {
        unit[c] = 1;
        Apply(l, unit, column);
        unit[c] = 0;
        for (std::size_t r = 0; r < n; ++r) {
          a(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = column[r];
        }
      }
      coarsest_.compute(a);
    }
    const Eigen::Map<const Eigen::VectorXd> b(level.b.data(), static_cast<Eigen::Index>(n));
    Eigen::Map<Eigen::VectorXd>(level.x.data(), static_cast<Eigen::Index>(n)) = coarsest_.solve(b);
  }

  // Trilinear prolongation's pairs (fine node, coarse node, weight); restriction is its
  // transpose, so the preconditioner is symmetric.
  template <typename F>
  static void Transfer(const Grid& fine, const Grid& coarse, F&& f) {
    auto pairs = [](int i, std::pair<int, double>* out) {
      if (i % 2 == 0) {
        out[0] = {i / 2, 1.0};
        return 1;
      }
      out[0] = {(i - 1) / 2, 0.5};
      out[1] = {(i + 1) / 2, 0.5};
      return 2;
    };
    std::pair<int, double> px[2], py[2], pz[2];
    for (int k = 0; k < fine.nz; ++k) {
      const int cz = pairs(k, pz);
      for (int j = 0; j < fine.ny; ++j) {
        const int cy = pairs(j, py);
        for (int i = 0; i < fine.nx; ++i) {
          const int cx = pairs(i, px);
          const std::size_t node = fine.Index(i, j, k);
          for (int c = 0; c < cz; ++c) {
            for (int b = 0; b < cy; ++b) {
              for (int a = 0; a < cx; ++a) {
                f(node, coarse.Index(px[a].first, py[b].first, pz[c].first),
                  px[a].second * py[b].second * pz[c].second);
              }
            }
          }
        }
      }
    }
  }

  const std::vector<double>& beta_;
  std::vector<Level> levels_;
  Eigen::LDLT<Eigen::MatrixXd> coarsest_;
};

void Validate(const std::vector<Eigen::Vector3f>& points,
              const std::vector<Eigen::Vector3f>& normals, const std::vector<float>& areas,
              const PoissonParams& params) {
  if (normals.size() != points.size()) {
    throw InputError(std::to_string(normals.size()) + " normals for " +
                     std::to_string(points.size()) + " points: give one normal per point");
  }
  if (!areas.empty() && areas.size() != points.size()) {
    throw InputError(std::to_string(areas.size()) + " sample areas for " +
                     std::to_string(points.size()) + " points");
  }
  if (points.size() < kPoissonMinPoints) {
    throw InputError(std::to_string(points.size()) +
                     " points: Poisson reconstruction needs at least " +
                     std::to_string(kPoissonMinPoints));
  }
  if (params.depth < 4 || params.depth > 10) {
    throw InputError("depth " + std::to_string(params.depth) + ": expected 4 to 10");
  }
  if (!(params.time_budget_s > 0) || !(params.screening >= 0) || !(params.tolerance > 0) ||
      params.max_iterations < 1 || !std::isfinite(params.trim_distance_m)) {
    throw InputError(
        "Poisson parameters out of range (time budget and tolerance must be > 0, "
        "screening >= 0, at least one iteration, a finite trim distance)");
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      throw InputError("point " + std::to_string(i) + " is not finite: drop invalid points first");
    }
    const float norm = normals[i].norm();
    if (!std::isfinite(norm) || !(norm > 1e-6f)) {
      throw InputError("point " + std::to_string(i) + " has a " +
                       (std::isfinite(norm) ? "zero" : "NaN") +
                       " normal: estimate normals first (keepout reconstruct does) or drop it");
    }
    if (!areas.empty() && !(std::isfinite(areas[i]) && areas[i] > 0)) {
      throw InputError("point " + std::to_string(i) + " has a sample area that is not > 0");
    }
  }
  // The shape of the set: coincident, collinear, or planar with normals in its plane.
  Vector3d mean = Vector3d::Zero();
  for (const auto& p : points) mean += p.cast<double>();
  mean /= static_cast<double>(points.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (const auto& p : points) {
    const Vector3d d = p.cast<double>() - mean;
    covariance += d * d.transpose();
  }
  covariance /= static_cast<double>(points.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(covariance);
  const Vector3d& lambda = pca.eigenvalues();  // ascending
  if (!(lambda[2] > 1e-18)) {
    throw InputError("all " + std::to_string(points.size()) +
                     " points coincide: there is no surface to reconstruct");
  }
  if (lambda[1] <= 1e-8 * lambda[2]) {
    throw InputError("the " + std::to_string(points.size()) +
                     " points are collinear: there is no surface to reconstruct");
  }
  if (lambda[0] <= 1e-10 * lambda[2]) {
    const Vector3d plane_normal = pca.eigenvectors().col(0);
    double along = 0;
    for (const auto& n : normals)
      along += std::abs(plane_normal.dot(n.cast<double>().normalized()));
    if (along / static_cast<double>(points.size()) < 0.5) {
      throw InputError(
          "the points lie in a plane but their normals lie in that plane too: the "
          "normals do not describe the surface; estimate them again");
    }
  }
}

// Marks the cells within `radius` cells (per axis) of a marked cell: three 1-D passes.
void Dilate(std::vector<std::uint8_t>& mask, const Grid& cells, int radius) {
  const int n[3] = {cells.nx, cells.ny, cells.nz};
  const std::size_t stride[3] = {1, cells.sy(), cells.sz()};
  std::vector<int> prefix;
  for (int a = 0; a < 3; ++a) {
    const int len = n[a];
    prefix.assign(static_cast<std::size_t>(len) + 1, 0);
    std::vector<std::uint8_t> out(mask.size(), 0);
    // Every line along axis a starts at a node whose coordinate a is 0.
    for (std::size_t start = 0; start < mask.size(); ++start) {
      const std::size_t coordinate = (start / stride[a]) % static_cast<std::size_t>(len);
      if (coordinate != 0) continue;
      for (int i = 0; i < len; ++i) {
        prefix[static_cast<std::size_t>(i) + 1] =
            prefix[static_cast<std::size_t>(i)] +
            mask[start + static_cast<std::size_t>(i) * stride[a]];
      }
      for (int i = 0; i < len; ++i) {
        const int lo = std::max(0, i - radius), hi = std::min(len, i + radius + 1);
        out[start + static_cast<std::size_t>(i) * stride[a]] =
            prefix[static_cast<std::size_t>(hi)] > prefix[static_cast<std::size_t>(lo)];
      }
    }
    mask.swap(out);
  }
}

}  // namespace

TriangleMesh ReconstructPoisson(const std::vector<Eigen::Vector3f>& points_m,
                                const std::vector<Eigen::Vector3f>& normals,
                                const std::vector<float>& areas_m2, const PoissonParams& params,
                                PoissonStats* stats) {
  const Deadline deadline(params.time_budget_s);
  Validate(points_m, normals, areas_m2, params);
  PoissonStats local_stats;
  PoissonStats& st = stats ? *stats : local_stats;
  st = PoissonStats{};
  const std::size_t count = points_m.size();

  // The grid: cubic cells, 2^depth along the longest side including a margin of 3 cells on each
  // side; every side a multiple of the coarsest level's spacing.
  Eigen::Vector3d lo = points_m[0].cast<double>(), hi = lo;
  for (const auto& p : points_m) {
    lo = lo.cwiseMin(p.cast<double>());
    hi = hi.cwiseMax(p.cast<double>());
  }
  // Each sample's area, and the depth: no finer than half the median sample spacing, where a
  // sample's normal would be splatted onto fewer cells than its area covers.
  const PointSetIndex index(points_m);
  std::vector<double> area_m2(count);
  if (areas_m2.empty()) {
    // A disc reaching the 8th neighbour holds about 8 samples.
    constexpr std::size_t kK = 8;
    OnCores(count, [&](std::size_t i) {
      std::uint32_t ids[kK + 1];
      double d2[kK + 1];
      const std::size_t found = index.KNearest(points_m[i].cast<double>(), kK + 1, ids, d2);
      area_m2[i] = std::numbers::pi * d2[found - 1] / static_cast<double>(found - 1);
    });
  } else {
    for (std::size_t i = 0; i < count; ++i) area_m2[i] = areas_m2[i];
  }
  constexpr int kMargin = 3;
  // Repeated points have no neighbour at any distance (area 0): the spacing is the median of
  // the others', and a repeated point gets a tenth of it.
  std::vector<double> sorted_area;
  for (const double a : area_m2) {
    if (a > 0) sorted_area.push_back(a);
  }
  double spacing = 0;
  if (!sorted_area.empty()) {
    const std::size_t middle = sorted_area.size() / 2;
    std::nth_element(sorted_area.begin(), sorted_area.begin() + static_cast<long>(middle),
                     sorted_area.end());
    spacing = std::sqrt(sorted_area[middle]);
  }
  if (!(spacing > 0)) spacing = (hi - lo).maxCoeff() / std::sqrt(static_cast<double>(count));
  for (double& a : area_m2) a = std::max(a, 0.01 * spacing * spacing);
  const double cells_needed = (hi - lo).maxCoeff() / (0.5 * spacing) + 2 * kMargin;
  const int depth = cells_needed < std::ldexp(1.0, params.depth)
                        ? std::max(4, static_cast<int>(std::ceil(std::log2(cells_needed))))
                        : params.depth;
  st.depth = depth;
  const int longest = 1 << depth;
  const int levels = depth - 1;  // the coarsest has 4 cells along the longest side
  const int multiple = 1 << (levels - 1);
  const double cell = (hi - lo).maxCoeff() / (longest - 2 * kMargin);
  int cells[3];
  Eigen::Vector3d origin;
  for (int a = 0; a < 3; ++a) {
    int c = static_cast<int>(std::ceil((hi[a] - lo[a]) / cell)) + 2 * kMargin;
    c = std::min(longest, (c + multiple - 1) / multiple * multiple);
    cells[a] = c;
    origin[a] = 0.5 * (lo[a] + hi[a]) - 0.5 * cell * c;
  }
  const Grid grid{cells[0] + 1, cells[1] + 1, cells[2] + 1};
  constexpr std::size_t kMaxNodes = std::size_t{1} << 24;
  if (grid.size() > kMaxNodes) {
    throw InputError("a grid of " + std::to_string(grid.nx) + " x " + std::to_string(grid.ny) +
                     " x " + std::to_string(grid.nz) + " nodes is too large; lower --depth");
  }
  st.grid_nodes = {grid.nx, grid.ny, grid.nz};
  st.cell_m = cell;

  // Samples in grid units, each with its area in cells.
  std::vector<Vector3d> q(count);
  std::vector<Vector3d> n(count);
  for (std::size_t i = 0; i < count; ++i) {
    q[i] = (points_m[i].cast<double>() - origin) / cell;
    n[i] = normals[i].cast<double>().normalized();
  }
  std::vector<double> area(count);
  for (std::size_t i = 0; i < count; ++i) area[i] = area_m2[i] / (cell * cell);
  std::vector<double> beta(count);
  for (std::size_t i = 0; i < count; ++i) beta[i] = params.screening * area[i];

  // The right-hand side: the divergence of the splatted normal field, edge by edge.
  std::vector<double> b(grid.size(), 0.0);
  {
    std::vector<double> edge(grid.size());
    const std::size_t stride[3] = {1, grid.sy(), grid.sz()};
    for (int a = 0; a < 3; ++a) {
      std::fill(edge.begin(), edge.end(), 0.0);
      Grid edges = grid;  // edge j -> j + e_a is stored at node j
      (a == 0 ? edges.nx : a == 1 ? edges.ny : edges.nz) -= 1;
      for (std::size_t i = 0; i < count; ++i) {
        Vector3d u = q[i];
        u[a] -= 0.5;
        const double value = area[i] * n[i][a];
        // Quadratic B-spline weights (3 per axis) on the edge lattice: a smoother field than
        // trilinear weights, so the indicator's profile across the surface is closer to linear
        // at the nodes that place the vertices.
        const int n_edges[3] = {edges.nx, edges.ny, edges.nz};
        int centre[3];
        double w[3][3];
        for (int axis = 0; axis < 3; ++axis) {
          const int c = std::clamp(static_cast<int>(std::lround(u[axis])), 1, n_edges[axis] - 2);
          const double t = std::clamp(u[axis] - c, -1.0, 1.0);
          centre[axis] = c;
          w[axis][0] = 0.5 * (0.5 - t) * (0.5 - t);
          w[axis][1] = 0.75 - t * t;
          w[axis][2] = 0.5 * (0.5 + t) * (0.5 + t);
        }
        for (int dz = 0; dz < 3; ++dz) {
          for (int dy = 0; dy < 3; ++dy) {
            for (int dx = 0; dx < 3; ++dx) {
              edge[grid.Index(centre[0] + dx - 1, centre[1] + dy - 1, centre[2] + dz - 1)] +=
                  value * w[0][dx] * w[1][dy] * w[2][dz];
            }
          }
        }
      }
      for (int k = 0; k < grid.nz; ++k) {
        for (int j = 0; j < grid.ny; ++j) {
          for (int i = 0; i < grid.nx; ++i) {
            const int c = a == 0 ? i : a == 1 ? j : k;
            const int len = a == 0 ? grid.nx : a == 1 ? grid.ny : grid.nz;
            const std::size_t node = grid.Index(i, j, k);
            if (c > 0) b[node] += edge[node - stride[a]];
            if (c < len - 1) b[node] -= edge[node];
          }
        }
      }
    }
  }
  st.splat_ms = deadline.ElapsedMs();
  deadline.Check("splatting");

  // The indicator.
  Solver solver(grid, levels, q, beta);
  std::vector<double> chi;
  st.iterations = solver.Solve(b, chi, params.tolerance, params.max_iterations, deadline,
                               &st.relative_residual);
  double iso = 0, area_sum = 0;
  for (std::size_t i = 0; i < count; ++i) {
    double value = 0;
    ForEachCorner(grid, q[i], [&](std::size_t node, double w) { value += w * chi[node]; });
    iso += area[i] * value;
    area_sum += area[i];
  }
  iso /= area_sum;
  for (double& v : chi) v -= iso;
  st.solve_ms = deadline.ElapsedMs() - st.splat_ms;
  deadline.Check("solve");

  // Which cells to extract: all, or (trimming) those within the trim distance of a sample.
  const Grid cell_grid{grid.nx - 1, grid.ny - 1, grid.nz - 1};
  std::vector<std::uint8_t> extract;
  const bool trim = params.trim_distance_m > 0;
  if (trim) {
    extract.assign(cell_grid.size(), 0);
    for (const Vector3d& u : q) {
      const int i = std::clamp(static_cast<int>(u.x()), 0, cell_grid.nx - 1),
                j = std::clamp(static_cast<int>(u.y()), 0, cell_grid.ny - 1),
                k = std::clamp(static_cast<int>(u.z()), 0, cell_grid.nz - 1);
      extract[cell_grid.Index(i, j, k)] = 1;
    }
    Dilate(extract, cell_grid, static_cast<int>(std::ceil(params.trim_distance_m / cell)) + 1);
  }

  // Marching tetrahedra: each cell split into six tetrahedra around its main diagonal (corner 0
  // to corner 7; corner c has offset (c & 1, c >> 1 & 1, c >> 2 & 1)). A tetrahedron's corners
  // are ordered along a monotone path, so each of its edges joins a corner to one with more bits
  // set: the edge is keyed by its lower node and the bits it adds (7 kinds per node).
  TriangleMesh mesh;
  std::vector<std::int32_t> edge_vertex(grid.size() * 7, -1);
  const std::size_t corner_offset[8] = {0,
                                        1,
                                        grid.sy(),
                                        grid.sy() + 1,
                                        grid.sz(),
                                        grid.sz() + 1,
                                        grid.sz() + grid.sy(),
                                        grid.sz() + grid.sy() + 1};
  static constexpr int kAxisBit[3] = {1, 2, 4};
  static constexpr int kPermutations[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                              {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int k = 0; k < cell_grid.nz; ++k) {
    for (int j = 0; j < cell_grid.ny; ++j) {
      for (int i = 0; i < cell_grid.nx; ++i) {
        if (trim && !extract[cell_grid.Index(i, j, k)]) continue;
        const std::size_t base = grid.Index(i, j, k);
        double f[8];
        int positive = 0;
        for (int c = 0; c < 8; ++c) {
          f[c] = chi[base + corner_offset[c]];
          positive += f[c] >= 0;
        }
        if (positive == 0 || positive == 8) continue;
        const Vector3d cell_origin(i, j, k);
        auto corner_position = [&](int c) {
          return Vector3d(cell_origin.x() + (c & 1), cell_origin.y() + ((c >> 1) & 1),
                          cell_origin.z() + ((c >> 2) & 1));
        };
        auto vertex = [&](int u, int v) -> std::uint32_t {
          if ((u & v) != u) std::swap(u, v);  // u: the corner with fewer bits
          const std::size_t key =
              (base + corner_offset[u]) * 7 + static_cast<std::size_t>((u ^ v) - 1);
          std::int32_t& id = edge_vertex[key];
          if (id < 0) {
            const double t = std::clamp(f[u] / (f[u] - f[v]), 1e-4, 1 - 1e-4);
            const Vector3d g = corner_position(u) + t * (corner_position(v) - corner_position(u));
            id = static_cast<std::int32_t>(mesh.vertices.size());
            mesh.vertices.push_back((origin + cell * g).cast<float>());
          }
          return static_cast<std::uint32_t>(id);
        };
        for (const auto& perm : kPermutations) {
          int corners[4];
          corners[0] = 0;
          corners[1] = kAxisBit[perm[0]];
          corners[2] = corners[1] | kAxisBit[perm[1]];
          corners[3] = 7;
          int pos[4], neg[4], np = 0, nn = 0;
          for (const int c : corners) (f[c] >= 0 ? pos[np++] : neg[nn++]) = c;
          if (np == 0 || nn == 0) continue;
          // Towards increasing chi: from the negative corners' centroid to the positive ones'.
          Vector3d towards = Vector3d::Zero();
          for (int a = 0; a < np; ++a) towards += corner_position(pos[a]) / np;
          for (int a = 0; a < nn; ++a) towards -= corner_position(neg[a]) / nn;
          auto emit = [&](std::uint32_t a, std::uint32_t bb, std::uint32_t c) {
            const Eigen::Vector3f &pa = mesh.vertices[a], &pb = mesh.vertices[bb],
                                  &pc = mesh.vertices[c];
            const Eigen::Vector3f normal = (pb - pa).cross(pc - pa);
            if (normal.cast<double>().dot(towards) >= 0) {
              mesh.triangles.push_back({a, bb, c});
            } else {
              mesh.triangles.push_back({a, c, bb});
            }
          };
          if (np == 1 || nn == 1) {
            const int lone = np == 1 ? pos[0] : neg[0];
            const int* others = np == 1 ? neg : pos;
            emit(vertex(lone, others[0]), vertex(lone, others[1]), vertex(lone, others[2]));
          } else {
            const std::uint32_t ac = vertex(pos[0], neg[0]), ad = vertex(pos[0], neg[1]),
                                bd = vertex(pos[1], neg[1]), bc = vertex(pos[1], neg[0]);
            emit(ac, ad, bd);
            emit(ac, bd, bc);
          }
        }
      }
    }
    if ((k & 7) == 7) deadline.Check("surface extraction");
  }
  st.untrimmed_faces = mesh.triangles.size();
  st.extract_ms = deadline.ElapsedMs() - st.splat_ms - st.solve_ms;

  // Refinement: each vertex moves onto the surface the samples describe near it (the blend of
  // its nearest samples' tangent planes, as the point-set volume sees it). The indicator places
  // the surface to a fraction of a cell; this puts it where the points are.
  if (params.refine) {
    constexpr std::size_t kK = 6;   // as the point-set volume blends (kQueryNeighbours)
    constexpr double kTrust = 0.1;  // cells of spread that shrink a move to 37 %
    OnCores(mesh.vertices.size(), [&](std::size_t vi) {
      Eigen::Vector3f& vertex = mesh.vertices[vi];
      std::uint32_t ids[kK];
      double d2[kK];
      const Vector3d v = vertex.cast<double>();
      const std::size_t found = index.KNearest(v, kK, ids, d2);
      if (found == 0) return;
      const double sigma2 = std::max(d2[found - 1], 1e-18);
      double weight_sum = 0, offset = 0, offset2 = 0;
      Vector3d direction = Vector3d::Zero();
      for (std::size_t k = 0; k < found; ++k) {
        const double w = std::exp(-d2[k] / sigma2);
        const double o = n[ids[k]].dot(v - points_m[ids[k]].cast<double>());
        offset += w * o;
        offset2 += w * o * o;
        direction += w * n[ids[k]];
        weight_sum += w;
      }
      if (!(direction.norm() > 1e-9 * weight_sum)) return;
      offset /= weight_sum;
      // Where the neighbours' planes disagree (samples sparse for the curvature), the blend is
      // no better than the indicator: the move shrinks as exp(-(spread / 0.1 cell)^2).
      const double spread2 = std::max(0.0, offset2 / weight_sum - offset * offset);
      const double trust = std::exp(-spread2 / (kTrust * kTrust * cell * cell));
      vertex = (v - trust * offset * direction.normalized()).cast<float>();
    });
  }
  st.refine_ms = deadline.ElapsedMs() - st.splat_ms - st.solve_ms - st.extract_ms;
  deadline.Check("refinement");

  if (trim) {
    std::vector<std::int32_t> remap(mesh.vertices.size(), -1);
    std::vector<Eigen::Vector3f> kept;
    kept.reserve(mesh.vertices.size());
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
      const ClosestPoint nearest = index.Nearest(mesh.vertices[v].cast<double>());
      if (nearest.found() && nearest.distance <= params.trim_distance_m) {
        remap[v] = static_cast<std::int32_t>(kept.size());
        kept.push_back(mesh.vertices[v]);
      }
    }
    std::vector<std::array<std::uint32_t, 3>> faces;
    faces.reserve(mesh.triangles.size());
    std::vector<std::uint8_t> used(kept.size(), 0);
    for (const auto& t : mesh.triangles) {
      if (remap[t[0]] < 0 || remap[t[1]] < 0 || remap[t[2]] < 0) continue;
      faces.push_back({static_cast<std::uint32_t>(remap[t[0]]),
                       static_cast<std::uint32_t>(remap[t[1]]),
                       static_cast<std::uint32_t>(remap[t[2]])});
      for (const std::uint32_t v : faces.back()) used[v] = 1;
    }
    // Drop vertices left without a face.
    std::vector<std::uint32_t> compact(kept.size());
    mesh.vertices.clear();
    for (std::size_t v = 0; v < kept.size(); ++v) {
      compact[v] = static_cast<std::uint32_t>(mesh.vertices.size());
      if (used[v]) mesh.vertices.push_back(kept[v]);
    }
    for (auto& t : faces) {
      for (std::uint32_t& v : t) v = compact[v];
    }
    mesh.triangles = std::move(faces);
    st.trim_ms = deadline.ElapsedMs() - st.splat_ms - st.solve_ms - st.extract_ms - st.refine_ms;
  }
  mesh.ComputeVertexNormals();
  return mesh;
}

}  // namespace keepout
