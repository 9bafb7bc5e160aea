#include "keepout/sim/nephrectomy_scene.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <optional>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "keepout/cloud/mesh_io.h"
#include "keepout/common/contract.h"
#include "keepout/common/error.h"
#include "keepout/constraint/mesh_volume.h"
#include "keepout/render/triangle_raster.h"
#include "keepout/sim/site_map.h"

namespace keepout {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Closed meshes face out: flip every triangle if the enclosed volume comes out negative.
void FaceOut(TriangleMesh* mesh) {
  if (mesh->SignedVolume() < 0) {
    for (auto& t : mesh->triangles) std::swap(t[1], t[2]);
  }
}

void Transform(TriangleMesh* mesh, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
               double scale) {
  for (auto& v : mesh->vertices) v = (R * (scale * v.cast<double>()) + t).cast<float>();
  mesh->normals.clear();
}

// The largest connected piece (by triangles) of a mesh, re-indexed.
TriangleMesh LargestPiece(const TriangleMesh& mesh) {
  std::vector<std::uint32_t> parent(mesh.vertices.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&parent](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& t : mesh.triangles) {
    parent[find(t[1])] = find(t[0]);
    parent[find(t[2])] = find(t[0]);
  }
  std::vector<std::size_t> count(mesh.vertices.size(), 0);
  for (const auto& t : mesh.triangles) ++count[find(t[0])];
  const auto root =
      static_cast<std::uint32_t>(std::max_element(count.begin(), count.end()) - count.begin());
  TriangleMesh piece;
  std::vector<std::uint32_t> remap(mesh.vertices.size(), 0xffffffffu);
  for (const auto& t : mesh.triangles) {
    if (find(t[0]) != root) continue;
    std::array<std::uint32_t, 3> out{};
    for (int k = 0; k < 3; ++k) {
      if (remap[t[k]] == 0xffffffffu) {
        remap[t[k]] = static_cast<std::uint32_t>(piece.vertices.size());
        piece.vertices.push_back(mesh.vertices[t[k]]);
      }
      out[k] = remap[t[k]];
    }
    piece.triangles.push_back(out);
  }
  return piece;
}

// Organ segmentations often have small holes; each boundary loop gets a fan around its centroid,
// wound like its neighbours, so that inside and outside are defined everywhere.
void CloseHoles(TriangleMesh* mesh) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : mesh->triangles) {
    for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
  }
  // A boundary edge a->b has no b->a; the hole runs b->a, so follow the reversed edges.
  std::map<std::uint32_t, std::uint32_t> next;
  for (const auto& [edge, count] : directed) {
    if (!directed.count({edge.second, edge.first})) next[edge.second] = edge.first;
  }
  while (!next.empty()) {
    std::vector<std::uint32_t> loop = {next.begin()->first};
    while (true) {
      const auto it = next.find(loop.back());
      if (it == next.end()) break;
      const std::uint32_t to = it->second;
      next.erase(it);
      if (to == loop.front()) break;
      loop.push_back(to);
    }
    if (loop.size() < 3) continue;
    Eigen::Vector3f centre = Eigen::Vector3f::Zero();
    for (const std::uint32_t v : loop) centre += mesh->vertices[v];
    const auto c = static_cast<std::uint32_t>(mesh->vertices.size());
    mesh->vertices.push_back(centre / static_cast<float>(loop.size()));
    for (std::size_t i = 0; i < loop.size(); ++i) {
      mesh->triangles.push_back({c, loop[i], loop[(i + 1) % loop.size()]});
    }
  }
}

Eigen::Vector3d Centroid(const TriangleMesh& mesh) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& v : mesh.vertices) sum += v.cast<double>();
  return sum / static_cast<double>(mesh.vertices.size());
}

// A curve in plane coordinates lifted onto the kidney: each centreline point rests `lift` above
// the surface under it, along the plane's normal (so that the tube's outline seen from above is
// the curve, whatever the slope). Where there is no kidney under the curve (past the organ's
// outline) it ends: the longest stretch over the kidney is kept.
std::vector<Eigen::Vector3d> LiftOntoKidney(const NephrectomyScene& scene, const HeightMap& kidney,
                                            const std::vector<Eigen::Vector2d>& curve,
                                            double lift) {
  std::vector<Eigen::Vector3d> best, run;
  for (std::size_t i = 0; i < curve.size(); ++i) {
    const std::optional<double> height = kidney.At(curve[i]);
    if (height) run.push_back(scene.FromPlane(curve[i], *height + lift));
    if (!height || i + 1 == curve.size()) {
      if (run.size() > best.size()) best = run;
      run.clear();
    }
  }
  return best;
}

// The two arteries around the tumour, in plane coordinates about the tumour's footprint centre
// o (seen from above, as the surgeon sees it): one below, v = −(a1 + k1 u²), nearest the tumour
// straight below o; a branch to its right, u = a2 + k2 v², from where it leaves the first to the
// top of the view. a1 and a2 put each wall its passage away from the footprint's edge.
void AddArteries(NephrectomyScene* scene, const ProceduralScene& params) {
  const HeightMap kidney(*scene, scene->kidney);
  const SiteMap map = MapSite(*scene);
  const Eigen::Vector2d o = map.tumour_centre;
  const double r = params.artery_radius_m, branch_radius = 0.85 * r;
  const double below = map.tumour_radius[270], right = map.tumour_radius[0];
  const double a1 = below + params.passage_below_m + r, k1 = 12.0;  // k in 1/m
  const double a2 = right + params.passage_right_m + branch_radius, k2 = 20.0;
  constexpr double kStep = 0.0004;
  std::vector<Eigen::Vector2d> first;
  for (double u = -0.045; u <= 0.045 + 1e-12; u += kStep) {
    first.push_back(o + Eigen::Vector2d(u, -(a1 + k1 * u * u)));
  }
  // Where the branch meets the first artery: v = −(a1 + k1 (a2 + k2 v²)²), by bisection on v < 0.
  auto gap = [&](double v) {
    const double u = a2 + k2 * v * v;
    return v + (a1 + k1 * u * u);
  };
  double lo = -0.06, hi = 0.0;  // gap(lo) < 0 < gap(hi)
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (gap(mid) < 0 ? lo : hi) = mid;
  }
  std::vector<Eigen::Vector2d> branch;
  for (double v = lo - 2 * r; v <= 0.04; v += kStep) {
    branch.push_back(o + Eigen::Vector2d(a2 + k2 * v * v, v));
  }
  // Resting on the kidney, slightly sunk into the fat.
  scene->arteries.push_back(TubeMesh(LiftOntoKidney(*scene, kidney, first, 0.8 * r), r));
  scene->arteries.push_back(
      TubeMesh(LiftOntoKidney(*scene, kidney, branch, 0.8 * branch_radius), branch_radius));
}

TriangleMesh SphereAt(const NephrectomyScene& scene, const ProceduralScene& params) {
  const double R = params.tumour_radius_m;
  return EllipsoidMesh(scene.site_C - (R - params.tumour_protrusion_m) * scene.normal_C,
                       Eigen::Vector3d::Constant(R), 128, 64);
}

struct ViewOfTumour {
  Eigen::Vector3d site, normal;
  double visible_m2 = 0;
};

// Where to look from: of 200 directions spread over the sphere, the one from which the most
// tumour is visible (orthographic maps, 0.25 mm cells); the site is the kidney surface under the
// visible tumour's centroid (the top-most kidney layer there).
ViewOfTumour BestViewOfTumour(const TriangleMesh& kidney, const TriangleMesh& tumour) {
  const Eigen::Vector3d centre = Centroid(tumour);
  constexpr double kCell = 2.5e-4, kHalf = 0.04;
  const int size = static_cast<int>(2 * kHalf / kCell);
  ViewOfTumour best;
  best.visible_m2 = -1;
  for (int i = 0; i < 200; ++i) {
    // A Fibonacci sphere.
    const double z = 1 - (2 * i + 1) / 200.0, r = std::sqrt(1 - z * z);
    const double phi = i * kPi * (3 - std::sqrt(5.0));
    const Eigen::Vector3d n(r * std::cos(phi), r * std::sin(phi), z);
    NephrectomyScene view;  // only its frame: looking down -n at the tumour's centre
    view.site_C = centre;
    view.normal_C = n;
    view.u_C = n.unitOrthogonal();
    view.v_C = n.cross(view.u_C);
    TriangleRaster both(size, size);
    DrawOntoPlane(view, kidney, SceneObject::kKidney, kCell, kHalf, &both);
    DrawOntoPlane(view, tumour, SceneObject::kTumour, kCell, kHalf, &both);
    Eigen::Vector2d sum(0, 0);
    double count = 0;
    for (int y = 0; y < size; ++y) {
      for (int x = 0; x < size; ++x) {
        if (both.object()[static_cast<std::size_t>(y) * static_cast<std::size_t>(size) +
                          static_cast<std::size_t>(x)] ==
            static_cast<std::uint8_t>(SceneObject::kTumour)) {
          sum += Eigen::Vector2d((x + 0.5) * kCell - kHalf, (y + 0.5) * kCell - kHalf);
          count += 1;
        }
      }
    }
    if (count * kCell * kCell <= best.visible_m2) continue;
    const Eigen::Vector2d foot = sum / std::max(count, 1.0);
    const std::optional<double> h = HeightMap(view, kidney, kCell, kHalf).At(foot);
    if (!h) continue;  // no kidney under the tumour from this side
    best = {view.FromPlane(foot, *h), n, count * kCell * kCell};
  }
  if (best.visible_m2 <= 0) {
    throw InputError(
        "the tumour is hidden inside the kidney from every side (an endophytic tumour): the "
        "virtual task needs one that shows; leave the tumour out to have one placed on the kidney");
  }
  return best;
}

}  // namespace

void NephrectomyScene::Validate() const {
  auto check = [](const TriangleMesh& mesh, const std::string& name) {
    if (mesh.triangles.empty()) throw InputError("the " + name + " mesh has no triangles");
    mesh.Validate();
    for (const auto& v : mesh.vertices) {
      if (!v.allFinite()) throw InputError("the " + name + " mesh has a non-finite vertex");
    }
  };
  check(kidney, "kidney");
  check(tumour, "tumour");
  if (arteries.empty()) throw InputError("the scene has no arteries");
  for (const TriangleMesh& artery : arteries) check(artery, "artery");
  const Eigen::Matrix3d frame = (Eigen::Matrix3d() << u_C, v_C, normal_C).finished();
  if (!frame.allFinite() || !(frame.transpose() * frame).isIdentity(1e-6) ||
      frame.determinant() < 0) {
    throw InputError("the task frame (u, v, normal) is not a right-handed orthonormal frame");
  }
}

void ProceduralScene::Validate() const {
  RequireAbove("scene.camera_distance_m", camera_distance_m, 0);
  for (int k = 0; k < 3; ++k)
    RequireAbove("scene.kidney_semi_axes_m[" + std::to_string(k) + "]", kidney_semi_axes_m[k], 0);
  RequireAbove("scene.tumour_radius_m", tumour_radius_m, 0);
  RequireAbove("scene.tumour_protrusion_m", tumour_protrusion_m, 0);
  Require(tumour_protrusion_m < 2 * tumour_radius_m, "scene.tumour_protrusion_m",
          "less than the tumour's diameter (" + ShowValue(2 * tumour_radius_m) + " m)",
          tumour_protrusion_m);
  RequireAbove("scene.artery_radius_m", artery_radius_m, 0);
  RequireAbove("scene.passage_below_m", passage_below_m, 0);
  RequireAbove("scene.passage_right_m", passage_right_m, 0);
}

TriangleMesh EllipsoidMesh(const Eigen::Vector3d& centre, const Eigen::Vector3d& semi_axes,
                           int slices, int stacks) {
  if (slices < 3 || stacks < 2) throw InputError("an ellipsoid needs >= 3 slices, >= 2 stacks");
  // The poles lie on x, so a view along z looks at a regular band of quads.
  TriangleMesh mesh;
  mesh.vertices.emplace_back((centre + Eigen::Vector3d(semi_axes.x(), 0, 0)).cast<float>());
  for (int i = 1; i < stacks; ++i) {
    const double theta = kPi * i / stacks;
    for (int j = 0; j < slices; ++j) {
      const double phi = 2 * kPi * j / slices;
      mesh.vertices.emplace_back(
          (centre + Eigen::Vector3d(semi_axes.x() * std::cos(theta),
                                    semi_axes.y() * std::sin(theta) * std::cos(phi),
                                    semi_axes.z() * std::sin(theta) * std::sin(phi)))
              .cast<float>());
    }
  }
  mesh.vertices.emplace_back((centre - Eigen::Vector3d(semi_axes.x(), 0, 0)).cast<float>());
  const auto ring = [slices](int i, int j) {
    return static_cast<std::uint32_t>(1 + (i - 1) * slices + (j % slices));
  };
  const auto last = static_cast<std::uint32_t>(mesh.vertices.size() - 1);
  for (int j = 0; j < slices; ++j) {
    mesh.triangles.push_back({0, ring(1, j + 1), ring(1, j)});
    mesh.triangles.push_back({last, ring(stacks - 1, j), ring(stacks - 1, j + 1)});
  }
  for (int i = 1; i + 1 < stacks; ++i) {
    for (int j = 0; j < slices; ++j) {
      mesh.triangles.push_back({ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)});
      mesh.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)});
    }
  }
  FaceOut(&mesh);
  return mesh;
}

TriangleMesh TubeMesh(const std::vector<Eigen::Vector3d>& centreline, double radius, int sides) {
  std::vector<Eigen::Vector3d> line;
  for (const Eigen::Vector3d& p : centreline) {
    if (!p.allFinite()) throw InputError("a tube's centreline has a non-finite point");
    if (line.empty() || (p - line.back()).norm() > 1e-9) line.push_back(p);
  }
  if (line.size() < 2) throw InputError("a tube needs two distinct centreline points");
  if (!(radius > 0) || sides < 3) throw InputError("a tube needs radius > 0 and >= 3 sides");
  TriangleMesh mesh;
  // Rings in parallel-transported frames, so the tube does not twist.
  Eigen::Vector3d tangent = (line[1] - line[0]).normalized();
  Eigen::Vector3d side = tangent.unitOrthogonal();
  for (std::size_t i = 0; i < line.size(); ++i) {
    const Eigen::Vector3d next_tangent = i + 1 < line.size() ? (line[i + 1] - line[i]).normalized()
                                                             : (line[i] - line[i - 1]).normalized();
    const Eigen::Vector3d t = i == 0 ? tangent : (tangent + next_tangent).normalized();
    side = (side - side.dot(t) * t).normalized();
    const Eigen::Vector3d up = t.cross(side);
    for (int k = 0; k < sides; ++k) {
      const double a = 2 * kPi * k / sides;
      mesh.vertices.emplace_back(
          (line[i] + radius * (std::cos(a) * side + std::sin(a) * up)).cast<float>());
    }
    tangent = next_tangent;
  }
  const auto n = static_cast<std::uint32_t>(sides);
  for (std::uint32_t i = 0; i + 1 < line.size(); ++i) {
    for (std::uint32_t k = 0; k < n; ++k) {
      const std::uint32_t a = i * n + k, b = i * n + (k + 1) % n, c = a + n, d = b + n;
      mesh.triangles.push_back({a, b, d});
      mesh.triangles.push_back({a, d, c});
    }
  }
  const auto start = static_cast<std::uint32_t>(mesh.vertices.size());
  mesh.vertices.push_back(line.front().cast<float>());
  mesh.vertices.push_back(line.back().cast<float>());
  const auto end_ring = static_cast<std::uint32_t>((line.size() - 1) * n);
  for (std::uint32_t k = 0; k < n; ++k) {
    mesh.triangles.push_back({start, (k + 1) % n, k});
    mesh.triangles.push_back({start + 1, end_ring + k, end_ring + (k + 1) % n});
  }
  FaceOut(&mesh);
  return mesh;
}

NephrectomyScene MakeNephrectomyScene(const ProceduralScene& params) {
  params.Validate();
  NephrectomyScene scene;
  scene.site_C = {0, 0, params.camera_distance_m};
  scene.kidney = EllipsoidMesh(scene.site_C + Eigen::Vector3d(0, 0, params.kidney_semi_axes_m.z()),
                               params.kidney_semi_axes_m, 360, 180);
  scene.tumour = SphereAt(scene, params);
  AddArteries(&scene, params);
  scene.Validate();
  return scene;
}

NephrectomyScene LoadNephrectomyScene(const SceneMeshes& files, const ProceduralScene& placement) {
  placement.Validate();
  if (files.kidney.empty()) throw InputError("a loaded scene needs a kidney mesh");
  NephrectomyScene scene;
  scene.kidney = ReadMesh(files.kidney);
  if (scene.kidney.triangles.empty()) throw InputError(files.kidney.string() + ": no triangles");
  Eigen::AlignedBox3d box;
  for (const auto& v : scene.kidney.vertices) box.extend(v.cast<double>());
  double scale = files.scale;
  if (scale == 0) scale = box.sizes().maxCoeff() > 0.5 ? 1e-3 : 1.0;
  Require(scale > 0 && std::isfinite(scale), "the mesh scale", "finite and > 0 (or 0: guess)",
          files.scale);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  Transform(&scene.kidney, I, Eigen::Vector3d::Zero(), scale);
  CloseHoles(&scene.kidney);
  FaceOut(&scene.kidney);
  Eigen::Vector3d site, normal;
  {
    const MeshVolume kidney(scene.kidney, Eigen::Vector3d::Zero(),
                            MeshVolume::Orientation::kWinding);
    if (!files.tumour.empty()) {
      scene.tumour = LargestPiece(ReadMesh(files.tumour));
      if (scene.tumour.triangles.empty()) {
        throw InputError(files.tumour.string() + ": no triangles");
      }
      Transform(&scene.tumour, I, Eigen::Vector3d::Zero(), scale);
      CloseHoles(&scene.tumour);
      FaceOut(&scene.tumour);
      const ViewOfTumour view = BestViewOfTumour(scene.kidney, scene.tumour);
      site = view.site;
      normal = view.normal;
    } else {
      // The kidney's most convex side: the far end of its middle principal axis.
      const Eigen::Vector3d centre = Centroid(scene.kidney);
      Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
      for (const auto& v : scene.kidney.vertices) {
        const Eigen::Vector3d d = v.cast<double>() - centre;
        covariance += d * d.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
      const SurfaceQuery q = kidney.Query(centre + 1.0 * eigen.eigenvectors().col(1));
      site = q.c_C;
      normal = q.n_C;
    }
  }
  if (!site.allFinite() || !normal.allFinite()) {
    throw InputError(files.kidney.string() + ": could not find the tumour's site on the kidney");
  }
  // Look straight at the site: its normal turns to −z, and it moves to the camera distance.
  const Eigen::Matrix3d R =
      Eigen::Quaterniond::FromTwoVectors(normal, Eigen::Vector3d(0, 0, -1)).toRotationMatrix();
  const Eigen::Vector3d t = Eigen::Vector3d(0, 0, placement.camera_distance_m) - R * site;
  Transform(&scene.kidney, R, t, 1.0);
  if (!scene.tumour.triangles.empty()) {
    Transform(&scene.tumour, R, t, 1.0);
  } else {
    scene.tumour = SphereAt(scene, placement);
  }
  if (!files.arteries.empty()) {
    TriangleMesh arteries = ReadMesh(files.arteries);
    if (arteries.triangles.empty()) throw InputError(files.arteries.string() + ": no triangles");
    Transform(&arteries, R * scale, t, 1.0);
    CloseHoles(&arteries);
    FaceOut(&arteries);
    scene.arteries.push_back(std::move(arteries));
  } else {
    AddArteries(&scene, placement);
  }
  scene.Validate();
  return scene;
}

}  // namespace keepout
