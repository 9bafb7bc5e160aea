#include "keepout/sim/synthetic_board.h"

#include <opencv2/imgproc.hpp>

namespace keepout {

cv::Mat RenderPlanarTarget(const CameraModel& camera, const cv::Mat& board, double width_m,
                           double height_m, const Eigen::Matrix3d& R_CB,
                           const Eigen::Vector3d& t_CB) {
  cv::Mat grey;
  if (board.channels() == 1) {
    grey = board;
  } else {
    cv::cvtColor(board, grey, cv::COLOR_BGR2GRAY);
  }
  // Where each camera pixel's ray meets the board, in the print's pixels (centres at integers).
  cv::Mat map_x(camera.height, camera.width, CV_32FC1),
      map_y(camera.height, camera.width, CV_32FC1);
  const Eigen::Vector3d normal = R_CB.col(2);
  const double scale_x = grey.cols / width_m, scale_y = grey.rows / height_m;
  for (int row = 0; row < camera.height; ++row) {
    for (int col = 0; col < camera.width; ++col) {
      float u = -1e6f, v = -1e6f;  // off the print: the white border
      if (const auto ray = camera.Unproject({col, row})) {
        const double denominator = normal.dot(*ray);
        if (std::abs(denominator) > 1e-12) {
          const double t = normal.dot(t_CB) / denominator;
          if (t > 0) {
            const Eigen::Vector3d p_B = R_CB.transpose() * (t * *ray - t_CB);
            u = static_cast<float>(p_B.x() * scale_x - 0.5);
            v = static_cast<float>(p_B.y() * scale_y - 0.5);
          }
        }
      }
      map_x.at<float>(row, col) = u;
      map_y.at<float>(row, col) = v;
    }
  }
  cv::Mat view;
  cv::remap(grey, view, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(255));
  return view;
}

}  // namespace keepout
