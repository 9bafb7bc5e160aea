#include "keepout/camera/camera_yaml.h"

#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "keepout/camera/opencv_storage.h"
#include "keepout/common/error.h"

namespace keepout {
namespace {

namespace fs = std::filesystem;

CameraModel Sample() {
  CameraModel camera =
      CameraModel::Pinhole(1280, 1024, 1012.3456789012345, 1011.1, 640.25, 511.75, 0.5);
  camera.name = "left";
  camera.distortion_model = DistortionModel::kPlumbBob;
  camera.distortion = {-0.1234567890123, 0.0456, 0.00012, -0.00034, 0.0101};
  camera.projection << 990.5, 0, 630.0, -4.95, 0, 990.5, 500.0, 0, 0, 0, 1, 0;
  camera.Validate();
  return camera;
}

void ExpectSameCamera(const CameraModel& a, const CameraModel& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.fx, b.fx);
  EXPECT_EQ(a.fy, b.fy);
  EXPECT_EQ(a.cx, b.cx);
  EXPECT_EQ(a.cy, b.cy);
  EXPECT_EQ(a.skew, b.skew);
  EXPECT_EQ(a.distortion_model, b.distortion_model);
  EXPECT_EQ(a.distortion, b.distortion);
  EXPECT_EQ(a.rectification, b.rectification);
  EXPECT_EQ(a.ProjectionOrDefault(), b.ProjectionOrDefault());
}

TEST(CameraYamlTest, RosRoundTripIsExact) {
  const CameraModel camera = Sample();
  const std::string text = FormatCameraYaml(camera, CameraYamlFlavour::kRos);
  EXPECT_EQ(DetectCameraYamlFlavour(text), CameraYamlFlavour::kRos);
  ExpectSameCamera(ParseCameraYaml(text, CameraYamlFlavour::kRos), camera);
}

TEST(CameraYamlTest, OpenCvRoundTripIsExact) {
  const CameraModel camera = Sample();
  const std::string text = FormatCameraYaml(camera, CameraYamlFlavour::kOpenCv);
  EXPECT_EQ(text.rfind("%YAML:1.0", 0), 0u) << text;
  EXPECT_EQ(DetectCameraYamlFlavour(text), CameraYamlFlavour::kOpenCv);
  ExpectSameCamera(ParseCameraYaml(text, CameraYamlFlavour::kOpenCv), camera);
}

// A camera_info YAML as ROS's camera_calibration writes it (values from the ROS tutorial).
constexpr char kRosSample[] = R"(image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [423.0, 0.0, 320.5, 0.0, 421.5, 240.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.363528, 0.161682, 0.000986, -0.001757, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [330.0, 0.0, 317.0, 0.0, 0.0, 393.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0]
)";

TEST(CameraYamlTest, ReadsRosSample) {
  const CameraModel camera = ParseCameraYaml(kRosSample, DetectCameraYamlFlavour(kRosSample));
  EXPECT_EQ(camera.name, "narrow_stereo");
  EXPECT_EQ(camera.width, 640);
  EXPECT_EQ(camera.fx, 423.0);
  EXPECT_EQ(camera.cy, 240.5);
  EXPECT_EQ(camera.distortion_model, DistortionModel::kPlumbBob);
  EXPECT_EQ(camera.distortion.size(), 5u);
  EXPECT_EQ(camera.Rectified().fx, 330.0);
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

void ExpectRosError(const std::string& text, const std::string& field) {
  try {
    ParseCameraYaml(text, CameraYamlFlavour::kRos, "cam.yaml");
    ADD_FAILURE() << "expected an error naming " << field;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cam.yaml"), std::string::npos) << e.what();
  }
}

TEST(CameraYamlTest, MalformedRosFilesNameTheField) {
  const std::string s = kRosSample;
  ExpectRosError(Replace(s, "image_width: 640\n", ""), "image_width");
  ExpectRosError(Replace(s, "image_height: 480", "image_height: tall"), "image_height");
  ExpectRosError(Replace(s, "data: [423.0, 0.0, 320.5, 0.0, 421.5, 240.5, 0.0, 0.0, 1.0]",
                         "data: [423.0, 0.0, 320.5, 0.0, 421.5, 240.5, 0.0, 0.0]"),
                 "camera_matrix");
  ExpectRosError(
      Replace(s, "0.0, 421.5, 240.5, 0.0, 0.0, 1.0]", "0.0, 421.5, 240.5, 0.0, 0.0, 2.0]"),
      "camera_matrix");
  ExpectRosError(Replace(s, "data: [423.0,", "data: [-423.0,"), "camera_matrix");
  ExpectRosError(Replace(s, "distortion_model: plumb_bob", "distortion_model: equidistant"),
                 "distortion_model");
  ExpectRosError(Replace(s, "distortion_model: plumb_bob", "distortion_model: rational_polynomial"),
                 "distortion_coefficients");
  ExpectRosError(Replace(s, "cols: 4", "cols: 3"), "projection_matrix");
  ExpectRosError(Replace(s, "data: [1.0, 0.0, 0.0, 0.0, 1.0,", "data: [2.0, 0.0, 0.0, 0.0, 1.0,"),
                 "rectification_matrix");
  ExpectRosError("image_width: [640\n", "YAML syntax error");
  ExpectRosError("just a string", "expected a YAML map");
}

TEST(CameraYamlTest, MalformedOpenCvFilesNameTheField) {
  const std::string good = FormatCameraYaml(Sample(), CameraYamlFlavour::kOpenCv);
  auto expect_error = [](const std::string& text, const std::string& field) {
    try {
      ParseCameraYaml(text, CameraYamlFlavour::kOpenCv, "cam.yaml");
      ADD_FAILURE() << "expected an error naming " << field;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  expect_error(Replace(good, "image_width", "image_w"), "image_width");
  expect_error(Replace(good, "camera_matrix", "camera_matrox"), "camera_matrix");
  expect_error("%YAML:1.0\n---\nimage_width: 10\nimage_height: [\n", "syntax");
  // Hostile headers: a matrix whose cols OpenCV 4.6 read as INT_MAX (and then sized 51 GB for),
  // absurd sides, a multi-channel type, a data count that does not match, documents that are
  // not maps. Each is refused before anything is sized from it, naming the field.
  const std::string k = "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n";
  expect_error(Replace(good, k, Replace(k, "cols: 3", "cols: =")), "cols must be a whole number");
  expect_error(Replace(good, k, Replace(k, "rows: 3", "rows: 1e12")), "rows must be a whole number");
  expect_error(Replace(good, k, Replace(k, "rows: 3", "rows: -3")), "rows");
  expect_error(Replace(good, k, Replace(k, "rows: 3", "rows: 1000")), "larger than a calibration");
  expect_error(Replace(good, k, Replace(k, "dt: d", "dt: 3d")), "dt must be one of");
  expect_error(Replace(good, k, Replace(k, "rows: 3", "rows: 2")), "data has 9 values");
  expect_error(Replace(good, "image_width: 1280", "image_width: 1e300"), "image_width: not an integer");
  expect_error(Replace(good, "image_width: 1280", "image_width: [1]"), "image_width: not an integer");
  expect_error(Replace(good, "distortion_model: plumb_bob", "distortion_model: {a: 1}"),
               "distortion_model: expected a string");
  expect_error("%YAML:1.0\n- 1\n- 2\n", "not an OpenCV FileStorage YAML map");
  expect_error("%YAML:1.0\n", "not an OpenCV FileStorage YAML map");
  expect_error("", "not an OpenCV FileStorage YAML map");
  expect_error("%YAML:1.0\n---\nimage_width: 10\nimage_height: [\n", "line 5, column 1");
}

// The reader is yaml-cpp, not cv::FileStorage (whose parser can hang on malformed bytes). On
// well-formed files it must read what cv::FileStorage reads: matrices of every element type and
// of several shapes, written by OpenCV itself, compared value by value.
TEST(CameraYamlTest, OpenCvReaderAgreesWithFileStorage) {
  cv::FileStorage out(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  const int types[] = {CV_8U, CV_8S, CV_16U, CV_16S, CV_32S, CV_32F, CV_64F};
  cv::RNG rng(7);
  std::vector<cv::Mat> written;
  for (int t = 0; t < 7; ++t) {
    const int rows = 1 + t % 3, cols = 1 + (t * 5) % 7;
    cv::Mat m(rows, cols, CV_64F);
    rng.fill(m, cv::RNG::UNIFORM, -100, 100);
    if (types[t] == CV_64F) m.at<double>(0, 0) = 1.0 / 3.0;
    cv::Mat typed;
    m.convertTo(typed, types[t]);
    out << "m" + std::to_string(t) << typed;
    written.push_back(typed);
  }
  out << "width" << 640 << "name" << "left camera";
  const std::string text = out.releaseAndGetString();
  cv::FileStorage in(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  const internal::OpenCvYaml ours(text);
  for (int t = 0; t < 7; ++t) {
    cv::Mat theirs;
    in["m" + std::to_string(t)] >> theirs;
    theirs.convertTo(theirs, CV_64F);
    std::string name;
    const cv::Mat mine = ours.Matrix({"m" + std::to_string(t)}, true, &name);
    ASSERT_EQ(mine.rows, theirs.rows) << name;
    ASSERT_EQ(mine.cols, theirs.cols) << name;
    EXPECT_EQ(cv::norm(mine, theirs, cv::NORM_INF), 0.0) << name;
  }
  EXPECT_EQ(ours.Int("width"), static_cast<int>(in["width"]));
  EXPECT_EQ(ours.String("name"), in["name"].string());
}

TEST(CameraYamlTest, WritesAtomicallyAndReadsBack) {
  const fs::path dir = fs::temp_directory_path() / "keepout_camera_yaml_test";
  fs::create_directories(dir);
  for (auto flavour : {CameraYamlFlavour::kRos, CameraYamlFlavour::kOpenCv}) {
    const fs::path path = dir / (flavour == CameraYamlFlavour::kRos ? "ros.yaml" : "cv.yaml");
    WriteCameraYaml(path, Sample(), flavour);
    ExpectSameCamera(ReadCameraYaml(path), Sample());
  }
  fs::remove_all(dir);
}

// Real data from the thesis's lab (ATAR): an OpenCV FileStorage calibration of the ECM.
TEST(CameraYamlTest, ReadsAtarEcmIntrinsics) {
  const fs::path path = fs::path(KEEPOUT_SHARED_DATA_DIR) / "atar-kidney" / "ecml_intrinsics.yaml";
  if (!fs::exists(path)) GTEST_SKIP() << "shared data absent: " << path;
  const CameraModel camera = ReadCameraYaml(path);
  EXPECT_EQ(camera.width, 720);
  EXPECT_EQ(camera.height, 576);
  EXPECT_DOUBLE_EQ(camera.fx, 1.4954029610746272e+03);
  EXPECT_DOUBLE_EQ(camera.fy, 2.0247736277516253e+03);
  EXPECT_DOUBLE_EQ(camera.cx, 3.5910162795274056e+02);
  EXPECT_EQ(camera.distortion_model, DistortionModel::kPlumbBob);
  ASSERT_EQ(camera.distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(camera.distortion[4], 1.9328773068810139e+02);
}

}  // namespace
}  // namespace keepout
