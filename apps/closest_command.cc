// `keepout closest`: exact closest points on a point set or a triangle mesh, for a list of
// queries. The point-set answer is the nearest sample (not the tangent-plane projection the
// safety volume uses).

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "apps/commands.h"
#include "apps/csv_rows.h"
#include "apps/keep_out_input.h"

#include "keepout/cloud/cloud_io.h"
#include "keepout/cloud/mesh_io.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"
#include "keepout/constraint/keep_out_solid.h"
#include "keepout/proximity/mesh_index.h"
#include "keepout/proximity/point_set_index.h"

namespace keepout::apps {
namespace {

// Rows `x,y,z` (metres), no header; `nan` and `inf` are accepted (they give a `nan` answer).
std::vector<Eigen::Vector3d> ReadQueries(const std::string& path) {
  std::vector<Eigen::Vector3d> queries;
  for (const std::vector<double>& row : ReadNumberRows(path, 3, "x,y,z")) {
    queries.emplace_back(row[0], row[1], row[2]);
  }
  return queries;
}

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

// Each query starts from the previous answer (a path of queries is found sooner; the answers are
// the same either way). Index: a MeshIndex or a PointSetIndex.
template <typename Index>
void AnswerInTurn(const Index& index, const std::vector<Eigen::Vector3d>& queries,
                  std::vector<ClosestPoint>* answers) {
  std::uint32_t hint = ClosestPoint::kNone;
  for (std::size_t i = 0; i < queries.size(); ++i) {
    (*answers)[i] = index.Nearest(queries[i], hint);
    if ((*answers)[i].found()) hint = (*answers)[i].index;
  }
}

// The keep-out solid's boundary: closest point, signed distance (negative inside) and the
// outward normal, per query.
static int RunClosestOnSolid(const ClosestOptions& options,
                             const std::vector<Eigen::Vector3d>& queries) {
  std::string what;
  const TriangleMesh mesh = BuildSolidFromLasso(options.solid, &what);
  const auto start = std::chrono::steady_clock::now();
  const std::unique_ptr<MeshVolume> solid = MakeKeepOutSolid(mesh);
  std::vector<SurfaceQuery> answers(queries.size());
  for (std::size_t i = 0; i < queries.size(); ++i) answers[i] = solid->Query(queries[i]);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  WriteFileAtomically(options.out_path, [&](std::ostream& out) {
    char row[192];
    for (const SurfaceQuery& a : answers) {
      if (std::isfinite(a.d_m)) {
        std::snprintf(row, sizeof row, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", a.c_C.x(), a.c_C.y(),
                      a.c_C.z(), a.d_m, a.n_C.x(), a.n_C.y(), a.n_C.z());
      } else {
        std::snprintf(row, sizeof row, "nan,nan,nan,nan,nan,nan,nan\n");
      }
      out << row;
    }
  });
  std::printf("%zu queries against %s in %.3f ms (index build included) -> %s\n", queries.size(),
              what.c_str(), ms, options.out_path.c_str());
  return 0;
}

int RunClosest(const ClosestOptions& options) {
  const bool solid = WantsSolid(options.solid, options.geometry_path, "--geometry");
  const std::vector<Eigen::Vector3d> queries = ReadQueries(options.queries_path);
  if (solid) return RunClosestOnSolid(options, queries);
  const std::string ext = Lower(std::filesystem::path(options.geometry_path).extension().string());
  TriangleMesh mesh;
  if (ext == ".ply" || ext == ".obj" || ext == ".stl") {
    mesh = ReadMesh(options.geometry_path);  // a PLY without faces is a point set
  } else {
    mesh.vertices =
        ReadPointCloud(options.geometry_path).points;  // .pcd, or an error naming the type
  }

  std::vector<ClosestPoint> answers(queries.size());
  const auto start = std::chrono::steady_clock::now();
  std::string what;
  if (!mesh.triangles.empty()) {
    AnswerInTurn(MeshIndex(mesh), queries, &answers);
    what = std::to_string(mesh.triangles.size()) + " triangles";
  } else {
    const PointSetIndex index(mesh.vertices);
    if (index.size() == 0) throw InputError(options.geometry_path + ": has no finite point");
    AnswerInTurn(index, queries, &answers);
    what = std::to_string(index.size()) + " points";
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

  WriteFileAtomically(options.out_path, [&](std::ostream& out) {
    char row[128];
    for (const ClosestPoint& a : answers) {
      if (a.found()) {
        std::snprintf(row, sizeof row, "%.9g,%.9g,%.9g,%.9g\n", a.point.x(), a.point.y(),
                      a.point.z(), a.distance);
      } else {
        std::snprintf(row, sizeof row, "nan,nan,nan,nan\n");
      }
      out << row;
    }
  });
  std::printf("%zu queries against %s in %.3f ms (index build included) -> %s\n", queries.size(),
              what.c_str(), ms, options.out_path.c_str());
  return 0;
}

}  // namespace keepout::apps
