#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "keepout/cloud/triangle_mesh.h"
#include "keepout/common/error.h"

namespace keepout {

struct PoissonParams {
  /// The grid has 2^depth cells along the longest side of the points' bounding box (plus a
  /// margin), and as many cells of the same size as the other sides need: cells are cubes.
  /// Sparse samples lower it: a cell is never smaller than half the median sample spacing.
  int depth = 6;
  /// Screening weight alpha (Kazhdan & Hoppe 2013): how strongly the indicator's iso-surface is
  /// pulled through the samples, against following the normals. Per unit of sample area, in
  /// grid cells.
  double screening = 4.0;
  /// Trimming (a single-view patch stays open): every vertex of the result lies within this
  /// distance of an input point; faces beyond it are removed. <= 0 keeps the whole closed
  /// surface (for closed objects).
  double trim_distance_m = 0.002;
  /// The reconstruction stops with PoissonBudgetExceeded past this wall-clock time.
  double time_budget_s = 2.0;
  /// Moves each vertex onto the blend of its 6 nearest samples' tangent planes (before trimming).
  bool refine = true;
  double tolerance = 1e-6;  ///< the solve stops at |r| <= tolerance * |b|
  int max_iterations = 60;  ///< of the multigrid-preconditioned conjugate gradient
};

struct PoissonStats {
  int depth = 0;                    ///< used: params.depth, or less for sparse samples
  std::array<int, 3> grid_nodes{};  ///< along x, y, z
  double cell_m = 0;
  int iterations = 0;               ///< of the solve
  double relative_residual = 0;     ///< |r| / |b| at its end
  std::size_t untrimmed_faces = 0;  ///< faces extracted before trimming (near the points)
  double splat_ms = 0, solve_ms = 0, extract_ms = 0, refine_ms = 0, trim_ms = 0;
};

/// Thrown when a reconstruction runs past its time budget; it names the stage it was in. The
/// caller keeps its previous volume.
class PoissonBudgetExceeded : public InputError {
 public:
  using InputError::InputError;
};

/// Screened Poisson surface reconstruction (thesis §3.4.3 used PCL's; Kazhdan, Bolitho & Hoppe
/// 2006, screened as in Kazhdan & Hoppe 2013) on a regular grid, for region-sized inputs.
///
/// The oriented samples are splatted into a vector field V on the grid's edges (trilinear
/// weights, each sample weighted by its area). The indicator chi minimises
///   sum over edges (chi_k - chi_j - V_jk)^2 + alpha * sum_i a_i chi(p_i)^2
/// with natural (Neumann) boundaries; the normal equations (graph Laplacian plus screening) are
/// solved by conjugate gradients preconditioned with one geometric multigrid V-cycle (damped
/// Jacobi smoothing, rediscretised coarse levels, conjugate gradients on the coarsest). The
/// surface is chi's level set at the samples' area-weighted mean value, extracted by marching
/// tetrahedra (six per cell, so the mesh is watertight where it is not trimmed), oriented so
/// that faces point along the normals. Vertex normals are the faces' area-weighted means.
///
/// @param points_m samples in metres (any frame).
/// @param normals unit normals (they are normalised), pointing out of the surface: for a
///        single view, towards the camera.
/// @param areas_m2 each sample's share of the surface (empty: estimated from the distances to
///        its 8 nearest neighbours).
/// @throws InputError for fewer than 20 samples, a non-finite point, a NaN or zero normal,
///         coincident or collinear points, a planar set whose normals lie in its plane, a
///         depth outside [4, 10] or a grid too large; PoissonBudgetExceeded past the budget.
TriangleMesh ReconstructPoisson(const std::vector<Eigen::Vector3f>& points_m,
                                const std::vector<Eigen::Vector3f>& normals,
                                const std::vector<float>& areas_m2 = {},
                                const PoissonParams& params = {}, PoissonStats* stats = nullptr);

/// The smallest number of samples ReconstructPoisson accepts.
inline constexpr std::size_t kPoissonMinPoints = 20;

}  // namespace keepout
