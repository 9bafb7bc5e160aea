#include "keepout/camera/opencv_storage.h"

#include <cmath>
#include <limits>

namespace keepout::internal {
namespace {

std::string Where(const YAML::Mark& mark) {
  return "line " + std::to_string(mark.line + 1) + ", column " + std::to_string(mark.column + 1);
}

// OpenCV writes "%YAML:1.0" (YAML 1.0's form, which YAML 1.2 parsers reject) and may leave out
// the "---" after it. The directive carries nothing the reader needs: it becomes a blank line, so
// that the line numbers in the errors stay the file's.
std::string WithoutOpenCvDirective(const std::string& text) {
  if (text.rfind("%YAML:", 0) != 0) return text;
  const std::size_t end = text.find('\n');
  return end == std::string::npos ? std::string() : text.substr(end);
}

bool IsWholeNumber(double v) { return std::isfinite(v) && v == std::floor(v); }

int MatrixSide(const YAML::Node& node, const std::string& field, const char* side) {
  const YAML::Node value = node[side];
  if (!value) throw InputError(field + ": needs rows, cols, dt and data");
  double v = 0;
  if (!value.IsScalar() || !YAML::convert<double>::decode(value, v) || !IsWholeNumber(v) || v < 1 ||
      v > kMaxOpenCvMatrixValues) {
    throw InputError(field + ": " + side + " must be a whole number from 1 to " +
                     std::to_string(kMaxOpenCvMatrixValues) + ", got '" +
                     (value.IsScalar() ? value.Scalar() : std::string("a list or map")) + "'");
  }
  return static_cast<int>(v);
}

}  // namespace

OpenCvYaml::OpenCvYaml(const std::string& text) {
  try {
    root_ = YAML::Load(WithoutOpenCvDirective(text));
  } catch (const YAML::Exception& e) {
    throw InputError("OpenCV YAML syntax error: " + Where(e.mark) + ": " + e.msg);
  }
  if (!root_.IsMap()) {
    throw InputError("not an OpenCV FileStorage YAML map (expected %YAML:1.0 and named fields)");
  }
}

cv::Mat OpenCvYaml::Matrix(const std::vector<std::string>& names, bool required,
                           std::string* found_name) const {
  for (const std::string& name : names) {
    const YAML::Node node = root_[name];
    if (!node) continue;
    *found_name = name;
    if (!node.IsMap()) {
      throw InputError(name + ": not a valid !!opencv-matrix (expected rows, cols, dt and data)");
    }
    const int rows = MatrixSide(node, name, "rows");
    const int cols = MatrixSide(node, name, "cols");
    if (rows * cols > kMaxOpenCvMatrixValues) {  // both sides are at most the limit: no overflow
      throw InputError(name + ": " + std::to_string(rows) + "x" + std::to_string(cols) +
                       " is larger than a calibration matrix can be (" +
                       std::to_string(kMaxOpenCvMatrixValues) + " values at most)");
    }
    const YAML::Node dt = node["dt"];
    const std::string type = dt && dt.IsScalar() ? dt.Scalar() : "";
    if (type.size() != 1 || std::string("ucwsifd").find(type[0]) == std::string::npos) {
      throw InputError(name + ": dt must be one of u, c, w, s, i, f, d (one channel), got '" +
                       type + "'");
    }
    const YAML::Node data = node["data"];
    if (!data || !data.IsSequence()) throw InputError(name + ": data must be a list of numbers");
    if (data.size() != static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols)) {
      throw InputError(name + ": data has " + std::to_string(data.size()) +
                       " values but rows x cols = " + std::to_string(rows) + " x " +
                       std::to_string(cols));
    }
    cv::Mat m(rows, cols, CV_64F);
    for (std::size_t i = 0; i < data.size(); ++i) {
      double v = 0;
      if (!data[i].IsScalar() || !YAML::convert<double>::decode(data[i], v)) {
        throw InputError(name + ": data[" + std::to_string(i) + "] is not a number");
      }
      // A float matrix holds what OpenCV would: the value rounded to float (a finite value
      // beyond float's range becomes infinite, which the camera checks then refuse).
      if (type[0] == 'f') v = static_cast<double>(static_cast<float>(v));
      m.at<double>(static_cast<int>(i) / cols, static_cast<int>(i) % cols) = v;
    }
    return m;
  }
  *found_name = names.front();
  if (required) throw InputError(names.front() + ": missing");
  return {};
}

int OpenCvYaml::Int(const std::string& field) const {
  const YAML::Node node = root_[field];
  if (!node) throw InputError(field + ": missing");
  double v = 0;
  if (!node.IsScalar() || !YAML::convert<double>::decode(node, v) || !IsWholeNumber(v) ||
      std::abs(v) > std::numeric_limits<int>::max()) {
    throw InputError(field + ": not an integer (got '" +
                     (node.IsScalar() ? node.Scalar() : std::string("a list or map")) + "')");
  }
  return static_cast<int>(v);
}

std::string OpenCvYaml::String(const std::string& field) const {
  const YAML::Node node = root_[field];
  if (!node) return "";
  if (!node.IsScalar()) throw InputError(field + ": expected a string, got a list or map");
  return node.Scalar();
}

}  // namespace keepout::internal
