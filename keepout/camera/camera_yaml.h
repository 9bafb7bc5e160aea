#pragma once

#include <filesystem>
#include <string>

#include "keepout/camera/camera_model.h"

namespace keepout {

/// The two YAML layouts a camera calibration comes in.
enum class CameraYamlFlavour {
  kRos,     ///< ROS camera_calibration / camera_info: `camera_matrix: {rows, cols, data}`
  kOpenCv,  ///< OpenCV FileStorage: `%YAML:1.0`, `camera_matrix: !!opencv-matrix`
};

/// Reads a camera from either flavour; the flavour is detected from the text (`%YAML:1.` or
/// `!!opencv-matrix` means OpenCV FileStorage).
/// @throws InputError naming the file and the offending field.
CameraModel ReadCameraYaml(const std::filesystem::path& path);

/// Parses text of the given flavour; `source` names it in error messages.
CameraModel ParseCameraYaml(const std::string& text, CameraYamlFlavour flavour,
                            const std::string& source = "camera YAML");
CameraYamlFlavour DetectCameraYamlFlavour(const std::string& text);

/// Formats a camera; every double is written with 17 significant digits, so it reads back exactly.
std::string FormatCameraYaml(const CameraModel& camera, CameraYamlFlavour flavour);
/// Writes atomically (a failure leaves nothing half-written).
void WriteCameraYaml(const std::filesystem::path& path, const CameraModel& camera,
                     CameraYamlFlavour flavour);

}  // namespace keepout
