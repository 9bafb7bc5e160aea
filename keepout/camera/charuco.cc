#include "keepout/camera/charuco.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <sstream>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "keepout/camera/opencv_storage.h"
#include "keepout/common/error.h"

namespace keepout {
namespace {

cv::Ptr<cv::aruco::Dictionary> Dictionary(const std::string& name) {
  static const std::map<std::string, int> names = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
      {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
      {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
      {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
      {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
      {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
      {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
      {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
      {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL}};
  const auto it = names.find(name);
  if (it == names.end()) {
    throw InputError("board: unknown dictionary '" + name +
                     "' (DICT_4X4_50 ... DICT_7X7_1000, DICT_ARUCO_ORIGINAL)");
  }
  return cv::aruco::getPredefinedDictionary(it->second);
}

cv::Ptr<cv::aruco::CharucoBoard> Board(const CharucoBoardSpec& spec) {
  spec.Validate();
  return cv::aruco::CharucoBoard::create(
      spec.squares_x, spec.squares_y, static_cast<float>(spec.square_m),
      static_cast<float>(spec.marker_m), Dictionary(spec.dictionary));
}

cv::Mat Gray(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat gray;
  cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

// The board's ChArUco corners in one image: ids and pixel positions.
struct Corners {
  std::vector<int> ids;
  std::vector<cv::Point2f> pixels;
};

Corners Detect(const cv::Mat& image, const cv::Ptr<cv::aruco::CharucoBoard>& board) {
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(Gray(image), board->dictionary, marker_corners, marker_ids);
  Corners corners;
  if (marker_ids.empty()) return corners;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, Gray(image), board,
                                       corners.pixels, corners.ids);
  return corners;
}

constexpr std::size_t kMinCorners = 6;
constexpr int kMinImages = 4;

CameraModel ToCamera(const cv::Mat& k, const cv::Mat& d, cv::Size size) {
  CameraModel camera =
      CameraModel::Pinhole(size.width, size.height, k.at<double>(0, 0), k.at<double>(1, 1),
                           k.at<double>(0, 2), k.at<double>(1, 2), k.at<double>(0, 1));
  camera.distortion_model = DistortionModel::kPlumbBob;
  camera.distortion.assign(d.begin<double>(), d.end<double>());
  camera.distortion.resize(5, 0.0);
  camera.Validate();
  return camera;
}

cv::Size CommonSize(const std::vector<cv::Mat>& images, const std::vector<std::string>& names) {
  if (images.empty()) throw InputError("calibration: no images");
  const cv::Size size = images.front().size();
  for (std::size_t i = 0; i < images.size(); ++i) {
    if (images[i].size() != size) {
      throw InputError("calibration: " + names[i] + " is " + std::to_string(images[i].cols) + "x" +
                       std::to_string(images[i].rows) + ", the first image " +
                       std::to_string(size.width) + "x" + std::to_string(size.height));
    }
  }
  return size;
}

CalibrationResult Calibrate(const std::vector<Corners>& all, const std::vector<std::string>& names,
                            const cv::Ptr<cv::aruco::CharucoBoard>& board, cv::Size size) {
  CalibrationResult result;
  std::vector<std::vector<cv::Point2f>> pixels;
  std::vector<std::vector<int>> ids;
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i].ids.size() < kMinCorners) {
      result.skipped.push_back(names[i]);
      continue;
    }
    pixels.push_back(all[i].pixels);
    ids.push_back(all[i].ids);
  }
  result.images_used = static_cast<int>(pixels.size());
  if (result.images_used < kMinImages) {
    throw InputError("calibration: the board was found in " + std::to_string(result.images_used) +
                     " of " + std::to_string(all.size()) + " images; it needs at least " +
                     std::to_string(kMinImages) + " (check --board: squares, sizes, dictionary)");
  }
  cv::Mat k, d;
  std::vector<cv::Mat> rvecs, tvecs;
  result.rms_px = cv::aruco::calibrateCameraCharuco(pixels, ids, board, size, k, d, rvecs, tvecs);
  result.camera = ToCamera(k, d, size);
  return result;
}

}  // namespace

CharucoBoardSpec CharucoBoardSpec::Parse(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, ',');) parts.push_back(part);
  if (parts.size() != 5) {
    throw InputError("board: expected SX,SY,SQUARE_M,MARKER_M,DICT, got '" + text + "'");
  }
  CharucoBoardSpec spec;
  try {
    std::size_t used = 0;
    spec.squares_x = std::stoi(parts[0], &used);
    if (used != parts[0].size()) throw std::invalid_argument(parts[0]);
    spec.squares_y = std::stoi(parts[1], &used);
    if (used != parts[1].size()) throw std::invalid_argument(parts[1]);
    spec.square_m = std::stod(parts[2], &used);
    if (used != parts[2].size()) throw std::invalid_argument(parts[2]);
    spec.marker_m = std::stod(parts[3], &used);
    if (used != parts[3].size()) throw std::invalid_argument(parts[3]);
  } catch (const std::exception&) {
    throw InputError("board: '" + text + "': SX and SY must be integers, the lengths numbers");
  }
  spec.dictionary = parts[4];
  std::transform(spec.dictionary.begin(), spec.dictionary.end(), spec.dictionary.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  if (spec.dictionary.rfind("DICT_", 0) != 0) spec.dictionary = "DICT_" + spec.dictionary;
  spec.Validate();
  return spec;
}

void CharucoBoardSpec::Validate() const {
  if (squares_x < 2 || squares_y < 2 || squares_x > 100 || squares_y > 100) {
    throw InputError("board: needs 2 to 100 squares each way");
  }
  if (!(square_m > 0) || !(marker_m > 0) || !(marker_m < square_m) || !std::isfinite(square_m)) {
    throw InputError("board: needs 0 < marker length < square length (metres)");
  }
  if (square_m > 1.0) {
    throw InputError("board: a square of " + std::to_string(square_m) +
                     " m; lengths are in metres (a 4 mm square is 0.004)");
  }
  const int markers = squares_x * squares_y / 2;
  if (markers > Dictionary(dictionary)->bytesList.rows) {
    throw InputError("board: " + std::to_string(markers) + " markers, more than " + dictionary +
                     " holds");
  }
}

cv::Mat CharucoBoardSpec::Draw(int width_px) const {
  const cv::Ptr<cv::aruco::CharucoBoard> board = Board(*this);
  const int height_px =
      static_cast<int>(std::lround(static_cast<double>(width_px) * squares_y / squares_x));
  cv::Mat image;
  board->draw(cv::Size(width_px, height_px), image, 0, 1);
  return image;
}

CalibrationResult CalibrateCharuco(const std::vector<cv::Mat>& images,
                                   const std::vector<std::string>& names,
                                   const CharucoBoardSpec& spec) {
  const cv::Ptr<cv::aruco::CharucoBoard> board = Board(spec);
  const cv::Size size = CommonSize(images, names);
  std::vector<Corners> all;
  all.reserve(images.size());
  for (const cv::Mat& image : images) all.push_back(Detect(image, board));
  return Calibrate(all, names, board, size);
}

StereoCalibrationResult CalibrateCharucoStereo(const std::vector<cv::Mat>& left,
                                               const std::vector<cv::Mat>& right,
                                               const std::vector<std::string>& names,
                                               const CharucoBoardSpec& spec) {
  if (left.size() != right.size()) {
    throw InputError("stereo calibration: " + std::to_string(left.size()) + " left and " +
                     std::to_string(right.size()) + " right images");
  }
  const cv::Ptr<cv::aruco::CharucoBoard> board = Board(spec);
  const cv::Size size = CommonSize(left, names);
  if (CommonSize(right, names) != size) {
    throw InputError("stereo calibration: the left and right images differ in size");
  }
  std::vector<Corners> l, r;
  for (const cv::Mat& image : left) l.push_back(Detect(image, board));
  for (const cv::Mat& image : right) r.push_back(Detect(image, board));
  StereoCalibrationResult result;
  result.left = Calibrate(l, names, board, size);
  result.right = Calibrate(r, names, board, size);
  // The corners both cameras saw, pair by pair.
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> pl, pr;
  for (std::size_t i = 0; i < l.size(); ++i) {
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> a, b;
    for (std::size_t j = 0; j < l[i].ids.size(); ++j) {
      const auto it = std::find(r[i].ids.begin(), r[i].ids.end(), l[i].ids[j]);
      if (it == r[i].ids.end()) continue;
      o.push_back(board->chessboardCorners[static_cast<std::size_t>(l[i].ids[j])]);
      a.push_back(l[i].pixels[j]);
      b.push_back(r[i].pixels[static_cast<std::size_t>(it - r[i].ids.begin())]);
    }
    if (o.size() < kMinCorners) continue;
    object.push_back(o);
    pl.push_back(a);
    pr.push_back(b);
  }
  result.pairs_used = static_cast<int>(object.size());
  if (result.pairs_used < kMinImages) {
    throw InputError("stereo calibration: " + std::to_string(result.pairs_used) +
                     " pairs see the board in both images; it needs at least " +
                     std::to_string(kMinImages));
  }
  cv::Mat k1 = internal::ToCv(result.left.camera.K());
  cv::Mat d1 = internal::DistortionRow(result.left.camera.distortion);
  cv::Mat k2 = internal::ToCv(result.right.camera.K());
  cv::Mat d2 = internal::DistortionRow(result.right.camera.distortion);
  cv::Mat rot, t, e, f;
  result.rms_stereo_px = cv::stereoCalibrate(object, pl, pr, k1, d1, k2, d2, size, rot, t, e, f,
                                             cv::CALIB_FIX_INTRINSIC);
  result.rig.left = result.left.camera;
  result.rig.right = result.right.camera;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) result.rig.R(i, j) = rot.at<double>(i, j);
    result.rig.T[i] = t.at<double>(i);
  }
  result.rig.Validate();
  return result;
}

std::vector<std::filesystem::path> ListImages(const std::filesystem::path& folder) {
  if (!std::filesystem::is_directory(folder)) {
    throw InputError(folder.string() + ": not a folder of images");
  }
  std::vector<std::filesystem::path> images;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (entry.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg" ||
                                    ext == ".bmp" || ext == ".tif" || ext == ".tiff")) {
      images.push_back(entry.path());
    }
  }
  std::sort(images.begin(), images.end());
  if (images.empty()) throw InputError(folder.string() + ": no images (png, jpg, bmp, tif)");
  return images;
}

}  // namespace keepout
