#pragma once

#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "keepout/camera/camera_model.h"
#include "keepout/camera/stereo_rig.h"
#include "keepout/cloud/point_cloud.h"
#include "keepout/sim/nephrectomy_scene.h"
#include "keepout/sim/tissue_motion.h"

namespace keepout {

/// One eye of the virtual stereo endoscope.
struct EndoscopeImage {
  PointCloud cloud;  ///< organised, the camera's size, in its frame; exact, NaN where no surface
  cv::Mat colour;    ///< CV_8UC3 BGR: textured tissue lit from the endoscope
  cv::Mat object;    ///< CV_8U, the SceneObject seen at each pixel
};

/// Renders the scene through a camera without distortion placed at p_cam = R p_C + T (identity:
/// the left camera). Each pixel centre's depth is exact for the meshes (1/z is interpolated across
/// each triangle, which is exact for a plane seen by a pinhole camera). The texture is a fixed
/// function of the surface point, so both eyes see the same tissue and stereo can match it.
/// @throws InputError for a camera with distortion, or an invalid camera.
EndoscopeImage RenderEndoscope(const NephrectomyScene& scene, const CameraModel& camera,
                               const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity(),
                               const Eigen::Vector3d& T = Eigen::Vector3d::Zero());

/// Both eyes of a rig (the right one at x_R = R x_L + T).
std::pair<EndoscopeImage, EndoscopeImage> RenderEndoscopePair(const NephrectomyScene& scene,
                                                              const StereoRig& rig);

/// Both eyes at time t of the scene `rest` moving with `anatomy`: the meshes where the tissue is
/// then, and the texture carried with the tissue (each pixel shows its tissue point's texture),
/// so the images move as a recording of living tissue would.
std::pair<EndoscopeImage, EndoscopeImage> RenderEndoscopePairAt(const NephrectomyScene& rest,
                                                                const MovingAnatomy& anatomy,
                                                                double t, const StereoRig& rig);

/// The left eye alone at time t (RenderEndoscopePairAt's first): what a tracker that follows the
/// tissue in the left image, with the exact depth, needs from each frame.
EndoscopeImage RenderEndoscopeAt(const NephrectomyScene& rest, const MovingAnatomy& anatomy,
                                 double t, const CameraModel& camera);

/// The outline of the arteries in an image's object map (EndoscopeImage::object): their pixels
/// grown by `margin_px`, the outer contour of the largest piece, simplified to within
/// `tolerance_px` (Douglas-Peucker), in pixels. It is the area a surgeon draws to protect them.
/// @throws InputError when no artery is in view or the outline is degenerate.
std::vector<Eigen::Vector2d> ArteryOutline(const cv::Mat& object, double margin_px,
                                           double tolerance_px);

/// The depth pipeline (keepout/stereo: SGBM with its defaults) on a rendered pair of a rectified
/// rig, as a real console would compute it.
PointCloud StereoCloud(const StereoRig& rig, const EndoscopeImage& left,
                       const EndoscopeImage& right);

/// The built-in endoscope: 640x480 (the dVRK console's SD view), f = 700 px, 5 mm baseline,
/// already rectified.
StereoRig DefaultEndoscopeRig(double focal_px = 700.0, double baseline_m = 0.005, int width = 640,
                              int height = 480);

}  // namespace keepout
