#include "keepout/camera/camera_yaml.h"

#include <fstream>
#include <sstream>
#include <vector>

#include <opencv2/core.hpp>
#include <yaml-cpp/yaml.h>

#include "keepout/camera/opencv_storage.h"
#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"

namespace keepout {
namespace {

std::string Num(double value) {
  std::ostringstream s;
  s.precision(17);
  s << value;
  return s.str();
}

DistortionModel ParseDistortionModel(const std::string& name, std::size_t count) {
  if (name == "plumb_bob") return DistortionModel::kPlumbBob;
  if (name == "rational_polynomial") return DistortionModel::kRationalPolynomial;
  if (name.empty() || name == "none") {
    // Older files leave the model out; infer it from the number of coefficients as OpenCV does.
    if (count == 0) return DistortionModel::kNone;
    if (count == 4 || count == 5) return DistortionModel::kPlumbBob;
    if (count == 8) return DistortionModel::kRationalPolynomial;
  }
  if (name == "equidistant" || name == "fisheye") {
    throw InputError("distortion_model: '" + name +
                     "' (fisheye) is not supported; calibrate with plumb_bob or pass rectified "
                     "images with a rectified camera");
  }
  throw InputError("distortion_model: '" + name + "' with " + std::to_string(count) +
                   " coefficients is not supported (expected plumb_bob with 4-5, or "
                   "rational_polynomial with 8)");
}

void SetFromK(const std::vector<double>& k, CameraModel* camera) {
  if (k[3] != 0 || k[6] != 0 || k[7] != 0 || k[8] != 1) {
    throw InputError("camera_matrix: expected [fx s cx; 0 fy cy; 0 0 1], got last rows [" +
                     Num(k[3]) + " " + Num(k[4]) + " " + Num(k[5]) + "; " + Num(k[6]) + " " +
                     Num(k[7]) + " " + Num(k[8]) + "]");
  }
  camera->fx = k[0];
  camera->skew = k[1];
  camera->cx = k[2];
  camera->fy = k[4];
  camera->cy = k[5];
}

// ---------------------------------------------------------------------------------------------
// ROS camera_info YAML (yaml-cpp)

std::vector<double> RosMatrix(const YAML::Node& root, const std::string& field, int rows, int cols,
                              bool required, bool any_cols = false) {
  const YAML::Node node = root[field];
  if (!node) {
    if (required) throw InputError(field + ": missing");
    return {};
  }
  if (!node.IsMap()) throw InputError(field + ": expected a map with rows, cols and data");
  int file_rows = 0, file_cols = 0;
  std::vector<double> data;
  try {
    if (!node["rows"] || !node["cols"] || !node["data"]) {
      throw InputError(field + ": needs rows, cols and data");
    }
    file_rows = node["rows"].as<int>();
    file_cols = node["cols"].as<int>();
    data = node["data"].as<std::vector<double>>();
  } catch (const YAML::Exception& e) {
    throw InputError(field + ": " + e.msg + " (rows and cols must be integers, data numbers)");
  }
  if (file_rows < 0 || file_cols < 0 ||
      static_cast<std::size_t>(file_rows) * static_cast<std::size_t>(file_cols) != data.size()) {
    throw InputError(field + ": data has " + std::to_string(data.size()) +
                     " values but rows x cols = " + std::to_string(file_rows) + " x " +
                     std::to_string(file_cols));
  }
  if (!any_cols && (file_rows != rows || file_cols != cols)) {
    throw InputError(field + ": expected " + std::to_string(rows) + "x" + std::to_string(cols) +
                     ", got " + std::to_string(file_rows) + "x" + std::to_string(file_cols));
  }
  if (any_cols && file_rows > 1 && file_cols > 1) {
    throw InputError(field + ": expected a single row, got " + std::to_string(file_rows) + "x" +
                     std::to_string(file_cols));
  }
  return data;
}

int RosInt(const YAML::Node& root, const std::string& field) {
  if (!root[field]) throw InputError(field + ": missing");
  try {
    return root[field].as<int>();
  } catch (const YAML::Exception&) {
    throw InputError(field + ": '" + root[field].as<std::string>("?") + "' is not an integer");
  }
}

CameraModel ParseRos(const std::string& text) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError("YAML syntax error at line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (!root.IsMap()) throw InputError("expected a YAML map with camera_matrix, image_width, ...");
  CameraModel camera;
  camera.width = RosInt(root, "image_width");
  camera.height = RosInt(root, "image_height");
  if (root["camera_name"]) camera.name = root["camera_name"].as<std::string>("");
  SetFromK(RosMatrix(root, "camera_matrix", 3, 3, true), &camera);
  camera.distortion = RosMatrix(root, "distortion_coefficients", 1, 0, false, /*any_cols=*/true);
  const std::string model =
      root["distortion_model"] ? root["distortion_model"].as<std::string>("") : "";
  camera.distortion_model = ParseDistortionModel(model, camera.distortion.size());
  const std::vector<double> r = RosMatrix(root, "rectification_matrix", 3, 3, false);
  if (!r.empty())
    camera.rectification = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.data());
  const std::vector<double> p = RosMatrix(root, "projection_matrix", 3, 4, false);
  if (!p.empty())
    camera.projection = Eigen::Map<const Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(p.data());
  return camera;
}

template <typename Matrix>
std::string RosMatrixText(const std::string& field, const Matrix& m) {
  std::ostringstream s;
  s << field << ":\n  rows: " << m.rows() << "\n  cols: " << m.cols() << "\n  data: [";
  for (int r = 0; r < m.rows(); ++r) {
    for (int c = 0; c < m.cols(); ++c) s << (r + c > 0 ? ", " : "") << Num(m(r, c));
  }
  s << "]\n";
  return s.str();
}

std::string FormatRos(const CameraModel& camera) {
  std::ostringstream s;
  s << "image_width: " << camera.width << "\nimage_height: " << camera.height << "\n";
  s << "camera_name: " << (camera.name.empty() ? "camera" : camera.name) << "\n";
  s << RosMatrixText("camera_matrix", camera.K());
  s << "distortion_model: "
    << (camera.distortion_model == DistortionModel::kNone
            ? "plumb_bob"
            : DistortionModelName(camera.distortion_model))
    << "\n";
  Eigen::RowVectorXd d = Eigen::RowVectorXd::Zero(5);
  if (!camera.distortion.empty()) {
    d = Eigen::Map<const Eigen::RowVectorXd>(camera.distortion.data(),
                                             static_cast<Eigen::Index>(camera.distortion.size()));
  }
  s << RosMatrixText("distortion_coefficients", d);
  s << RosMatrixText("rectification_matrix", camera.rectification);
  s << RosMatrixText("projection_matrix", camera.ProjectionOrDefault());
  return s.str();
}

// ---------------------------------------------------------------------------------------------
// OpenCV FileStorage YAML

CameraModel ParseOpenCv(const std::string& text) {
  const internal::OpenCvYaml fs(text);
  CameraModel camera;
  camera.width = fs.Int("image_width");
  camera.height = fs.Int("image_height");
  std::string name;
  cv::Mat k = fs.Matrix({"camera_matrix", "K"}, true, &name);
  if (k.rows != 3 || k.cols != 3) {
    throw InputError(name + ": expected 3x3, got " + std::to_string(k.rows) + "x" +
                     std::to_string(k.cols));
  }
  SetFromK(std::vector<double>(k.begin<double>(), k.end<double>()), &camera);
  cv::Mat d = fs.Matrix({"distortion_coefficients", "D", "dist_coeffs"}, false, &name);
  if (!d.empty()) {
    if (d.rows != 1 && d.cols != 1) throw InputError(name + ": expected a single row or column");
    camera.distortion.assign(d.begin<double>(), d.end<double>());
  }
  const std::string model = fs.String("distortion_model");
  camera.distortion_model = ParseDistortionModel(model, camera.distortion.size());
  cv::Mat r = fs.Matrix({"rectification_matrix", "R"}, false, &name);
  if (!r.empty()) {
    if (r.rows != 3 || r.cols != 3) throw InputError(name + ": expected 3x3");
    for (int i = 0; i < 9; ++i) camera.rectification(i / 3, i % 3) = r.at<double>(i / 3, i % 3);
  }
  cv::Mat p = fs.Matrix({"projection_matrix", "P"}, false, &name);
  if (!p.empty()) {
    if (p.rows != 3 || p.cols != 4) throw InputError(name + ": expected 3x4");
    for (int i = 0; i < 12; ++i) camera.projection(i / 4, i % 4) = p.at<double>(i / 4, i % 4);
  }
  return camera;
}

std::string FormatOpenCv(const CameraModel& camera) {
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "image_width" << camera.width << "image_height" << camera.height;
  if (!camera.name.empty()) fs << "camera_name" << camera.name;
  fs << "camera_matrix" << internal::ToCv(camera.K());
  fs << "distortion_model" << DistortionModelName(camera.distortion_model);
  cv::Mat d(1, static_cast<int>(camera.distortion.size()), CV_64F);
  for (std::size_t i = 0; i < camera.distortion.size(); ++i)
    d.at<double>(0, static_cast<int>(i)) = camera.distortion[i];
  if (!camera.distortion.empty()) fs << "distortion_coefficients" << d;
  fs << "rectification_matrix" << internal::ToCv(camera.rectification);
  fs << "projection_matrix" << internal::ToCv(camera.ProjectionOrDefault());
  return fs.releaseAndGetString();
}

}  // namespace

CameraYamlFlavour DetectCameraYamlFlavour(const std::string& text) {
  if (text.rfind("%YAML:1.", 0) == 0 || text.find("!!opencv-matrix") != std::string::npos) {
    return CameraYamlFlavour::kOpenCv;
  }
  return CameraYamlFlavour::kRos;
}

CameraModel ParseCameraYaml(const std::string& text, CameraYamlFlavour flavour,
                            const std::string& source) {
  try {
    CameraModel camera = flavour == CameraYamlFlavour::kRos ? ParseRos(text) : ParseOpenCv(text);
    camera.Validate();
    return camera;
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

CameraModel ReadCameraYaml(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open camera file");
  std::stringstream text;
  text << in.rdbuf();
  return ParseCameraYaml(text.str(), DetectCameraYamlFlavour(text.str()), path.string());
}

std::string FormatCameraYaml(const CameraModel& camera, CameraYamlFlavour flavour) {
  camera.Validate();
  return flavour == CameraYamlFlavour::kRos ? FormatRos(camera) : FormatOpenCv(camera);
}

void WriteCameraYaml(const std::filesystem::path& path, const CameraModel& camera,
                     CameraYamlFlavour flavour) {
  const std::string text = FormatCameraYaml(camera, flavour);
  WriteFileAtomically(path, text);
}

}  // namespace keepout
