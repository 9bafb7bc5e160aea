#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "keepout/camera/camera_model.h"

namespace keepout {

/// A printed planar target (a calibration board) seen by a camera: `board` is the print, which
/// covers width_m x height_m of the plane z = 0 of the board frame B (x along the print's columns,
/// y along its rows, origin at the print's top-left corner). The board sits at p_C = R_CB p_B +
/// t_CB. Each pixel is ray cast through the camera's distortion and sampled bilinearly (grey,
/// 8-bit); off the board the paper is white.
cv::Mat RenderPlanarTarget(const CameraModel& camera, const cv::Mat& board, double width_m,
                           double height_m, const Eigen::Matrix3d& R_CB,
                           const Eigen::Vector3d& t_CB);

}  // namespace keepout
