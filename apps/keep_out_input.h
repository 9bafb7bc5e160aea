#pragma once

// The keep-out solid from a cloud, its camera and a lasso, built exactly as the console builds
// it (selection, then the closed solid), for `keepout force` and `keepout closest`.

#include <string>

#include "keepout/cloud/triangle_mesh.h"
#include "keepout/surface/poisson.h"

namespace keepout::apps {

/// The surface the keep-out solid closes: the organised selection's grid (as the console), the
/// grid mesh (depth jumps left out), or a screened Poisson surface.
enum class SolidSurface { kPoints, kGrid, kPoisson };
const char* SolidSurfaceName(SolidSurface surface);

struct SolidSource {
  std::string cloud_path, camera_path, lasso_path;
  double thickness_m = 0.020;
  int pixel_step = 1;  ///< KeepOutSolidParams::pixel_step (the points surface only)
  double poisson_budget_s = PoissonParams{}.time_budget_s;  ///< the poisson surface's time budget
  SolidSurface surface = SolidSurface::kPoints;
};

/// @param summary one line: points selected, surface, triangles.
/// @throws InputError naming the file or the problem (nothing inside the lasso, a patch that
///         cannot be closed).
TriangleMesh BuildSolidFromLasso(const SolidSource& source, std::string* summary);

/// True when any of the three inputs was given; then all three must be.
/// @throws InputError naming what is missing, or a --volume/--geometry given as well.
bool WantsSolid(const SolidSource& source, const std::string& other_input, const char* other_flag);

}  // namespace keepout::apps
