#include "keepout/sim/virtual_endoscope.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "keepout/common/error.h"
#include "keepout/render/triangle_raster.h"
#include "keepout/sim/site_map.h"
#include "keepout/stereo/stereo_depth.h"

namespace keepout {
namespace {

// Smooth value noise in [0, 1] on a lattice of `cell` metres (trilinear between hashed corners).
double ValueNoise(const Eigen::Vector3d& p, double cell) {
  const Eigen::Vector3d q = p / cell;
  const Eigen::Vector3d f = q.array().floor();
  const Eigen::Vector3d w = q - f;
  auto corner = [](long x, long y, long z) {
    auto h = static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull ^
             static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4Full ^
             static_cast<std::uint64_t>(z) * 0x165667B19E3779F9ull;
    h ^= h >> 31;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 29;
    return static_cast<double>(h >> 11) / 9007199254740992.0;
  };
  const long x = static_cast<long>(f.x()), y = static_cast<long>(f.y()),
             z = static_cast<long>(f.z());
  double value = 0;
  for (int k = 0; k < 8; ++k) {
    const int dx = k & 1, dy = (k >> 1) & 1, dz = (k >> 2) & 1;
    const double weight =
        (dx ? w.x() : 1 - w.x()) * (dy ? w.y() : 1 - w.y()) * (dz ? w.z() : 1 - w.z());
    value += weight * corner(x + dx, y + dy, z + dz);
  }
  return value;
}

// Base colours (BGR) of the tissues, and how much their texture varies.
Eigen::Vector3d BaseColour(SceneObject object) {
  switch (object) {
    case SceneObject::kKidney:
      return {70, 80, 165};
    case SceneObject::kTumour:
      return {95, 175, 215};
    case SceneObject::kArtery:
      return {45, 35, 190};
    case SceneObject::kNone:
      break;
  }
  return {20, 10, 10};
}

// `anatomy` (optional): the scene is the rest scene moved to time t, and the texture is that of
// the tissue point at each pixel, so it moves with the tissue.
EndoscopeImage Render(const NephrectomyScene& scene, const CameraModel& camera,
                      const Eigen::Matrix3d& R, const Eigen::Vector3d& T,
                      const MovingAnatomy* anatomy, double time_s) {
  camera.Validate();
  if (camera.HasDistortion()) {
    throw InputError("the virtual endoscope renders rectified (distortion-free) cameras only");
  }
  const PinholeProjector project(camera);
  TriangleRaster raster(camera.width, camera.height);
  std::vector<const TriangleMesh*> meshes = {&scene.kidney, &scene.tumour};
  std::vector<SceneObject> objects = {SceneObject::kKidney, SceneObject::kTumour};
  for (const TriangleMesh& artery : scene.arteries) {
    meshes.push_back(&artery);
    objects.push_back(SceneObject::kArtery);
  }
  // Triangle ids run over all meshes in order; keep each face's plane for the exact depth.
  std::vector<Eigen::Vector3d> face_normal;  // in the rendered camera's frame
  std::vector<double> face_offset;           // n·x = offset on the face
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const TriangleMesh& mesh = *meshes[m];
    std::vector<Eigen::Vector3d> cam(mesh.vertices.size());
    std::vector<Eigen::Vector2d> pixel(mesh.vertices.size());
    std::vector<double> inv_z(mesh.vertices.size());
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
      cam[i] = R * mesh.vertices[i].cast<double>() + T;
      if (cam[i].z() > 1e-4) {
        double u, v;
        project(cam[i].x(), cam[i].y(), cam[i].z(), &u, &v);
        pixel[i] = {u, v};
        inv_z[i] = 1.0 / cam[i].z();
      } else {
        pixel[i] = Eigen::Vector2d::Constant(NAN);  // behind the lens: the triangle is skipped
        inv_z[i] = 0;
      }
    }
    for (const auto& t : mesh.triangles) {
      const Eigen::Vector3d n = (cam[t[1]] - cam[t[0]]).cross(cam[t[2]] - cam[t[0]]);
      const auto id = static_cast<std::int32_t>(face_normal.size());
      face_normal.push_back(n.normalized());
      face_offset.push_back(n.normalized().dot(cam[t[0]]));
      raster.Draw(pixel[t[0]], pixel[t[1]], pixel[t[2]], inv_z[t[0]], inv_z[t[1]], inv_z[t[2]], id,
                  static_cast<std::uint8_t>(objects[m]));
    }
  }
  EndoscopeImage image;
  image.cloud.width = static_cast<std::size_t>(camera.width);
  image.cloud.height = static_cast<std::size_t>(camera.height);
  image.cloud.points.assign(image.cloud.width * image.cloud.height, Eigen::Vector3f::Constant(NAN));
  image.colour = cv::Mat(camera.height, camera.width, CV_8UC3, cv::Scalar(20, 10, 10));
  image.object = cv::Mat(camera.height, camera.width, CV_8U, cv::Scalar(0));
  const Eigen::Matrix3d R_inv = R.transpose();
  const double phase = anatomy ? anatomy->Phase(time_s) : 0;
  for (int row = 0; row < camera.height; ++row) {
    for (int col = 0; col < camera.width; ++col) {
      const std::size_t i =
          static_cast<std::size_t>(row) * image.cloud.width + static_cast<std::size_t>(col);
      const std::int32_t id = raster.id()[i];
      if (id == TriangleRaster::kEmpty) continue;
      const auto face = static_cast<std::size_t>(id);
      // The ray through the pixel centre meets the face's plane: exact depth.
      const double yn = (row - camera.cy) / camera.fy;
      const double xn = (col - camera.cx - camera.skew * yn) / camera.fx;
      const Eigen::Vector3d ray(xn, yn, 1.0);
      const double denom = face_normal[face].dot(ray);
      const double z = std::abs(denom) > 1e-9 ? face_offset[face] / denom : 1.0 / raster.key()[i];
      if (!(z > 0) || !std::isfinite(z)) continue;
      const Eigen::Vector3d p = z * ray;
      image.cloud.points[i] = p.cast<float>();
      const auto object = static_cast<SceneObject>(raster.object()[i]);
      image.object.at<std::uint8_t>(row, col) = raster.object()[i];
      // Texture at the surface point in the scene's frame: the same in both eyes.
      const Eigen::Vector3d p_C = anatomy ? anatomy->ToRestAtPhase(R_inv * (p - T), phase)
                                          : Eigen::Vector3d(R_inv * (p - T));
      const double texture = 0.55 * ValueNoise(p_C, 0.0004) + 0.45 * ValueNoise(p_C, 0.0015);
      const double lambert = std::abs(face_normal[face].dot(ray.normalized()));
      const double shade = (0.35 + 0.65 * lambert) * (0.7 + 0.6 * texture);
      const Eigen::Vector3d bgr = (shade * BaseColour(object)).cwiseMin(255.0);
      image.colour.at<cv::Vec3b>(row, col) =
          cv::Vec3b(static_cast<std::uint8_t>(bgr.x()), static_cast<std::uint8_t>(bgr.y()),
                    static_cast<std::uint8_t>(bgr.z()));
    }
  }
  return image;
}

}  // namespace

EndoscopeImage RenderEndoscope(const NephrectomyScene& scene, const CameraModel& camera,
                               const Eigen::Matrix3d& R, const Eigen::Vector3d& T) {
  return Render(scene, camera, R, T, nullptr, 0);
}

std::pair<EndoscopeImage, EndoscopeImage> RenderEndoscopePair(const NephrectomyScene& scene,
                                                              const StereoRig& rig) {
  rig.Validate();
  return {RenderEndoscope(scene, rig.left), RenderEndoscope(scene, rig.right, rig.R, rig.T)};
}

std::pair<EndoscopeImage, EndoscopeImage> RenderEndoscopePairAt(const NephrectomyScene& rest,
                                                                const MovingAnatomy& anatomy,
                                                                double t, const StereoRig& rig) {
  if (!anatomy.moving()) return RenderEndoscopePair(rest, rig);
  rig.Validate();
  const NephrectomyScene moved = anatomy.SceneAt(rest, t);
  return {
      Render(moved, rig.left, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), &anatomy, t),
      Render(moved, rig.right, rig.R, rig.T, &anatomy, t)};
}

EndoscopeImage RenderEndoscopeAt(const NephrectomyScene& rest, const MovingAnatomy& anatomy,
                                 double t, const CameraModel& camera) {
  if (!anatomy.moving()) return RenderEndoscope(rest, camera);
  return Render(anatomy.SceneAt(rest, t), camera, Eigen::Matrix3d::Identity(),
                Eigen::Vector3d::Zero(), &anatomy, t);
}

std::vector<Eigen::Vector2d> ArteryOutline(const cv::Mat& object, double margin_px,
                                           double tolerance_px) {
  cv::Mat mask = object == static_cast<int>(SceneObject::kArtery);
  const int grow = std::max(0, static_cast<int>(std::lround(margin_px)));
  if (grow > 0) {
    cv::dilate(mask, mask,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * grow + 1, 2 * grow + 1)));
  }
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (contours.empty()) throw InputError("no artery is in view: there is no safety area to draw");
  const auto& largest = *std::max_element(
      contours.begin(), contours.end(),
      [](const auto& a, const auto& b) { return cv::contourArea(a) < cv::contourArea(b); });
  std::vector<cv::Point> simple;
  cv::approxPolyDP(largest, simple, tolerance_px, true);
  if (simple.size() < 3) throw InputError("the arteries' outline is degenerate");
  std::vector<Eigen::Vector2d> outline;
  outline.reserve(simple.size());
  for (const cv::Point& p : simple) outline.emplace_back(p.x, p.y);
  return outline;
}

PointCloud StereoCloud(const StereoRig& rig, const EndoscopeImage& left,
                       const EndoscopeImage& right) {
  cv::Mat left_grey, right_grey;
  cv::cvtColor(left.colour, left_grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(right.colour, right_grey, cv::COLOR_BGR2GRAY);
  return StereoDepth(rig, SgbmParams{}, /*rectified=*/true).Compute(left_grey, right_grey).cloud;
}

StereoRig DefaultEndoscopeRig(double focal_px, double baseline_m, int width, int height) {
  return StereoRig::Rectified(CameraModel::Pinhole(width, height, focal_px, focal_px,
                                                   0.5 * (width - 1), 0.5 * (height - 1)),
                              baseline_m);
}

}  // namespace keepout
