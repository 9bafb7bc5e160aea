#include "keepout/camera/opencv_storage.h"

namespace keepout::internal {

cv::Mat OpenCvMatrix(const cv::FileStorage& fs, const std::vector<std::string>& names,
                     bool required, std::string* found_name) {
  for (const std::string& name : names) {
    const cv::FileNode node = fs[name];
    if (node.empty()) continue;
    *found_name = name;
    cv::Mat m;
    try {
      node >> m;
    } catch (const cv::Exception&) {
      throw InputError(name + ": not a valid !!opencv-matrix");
    }
    if (m.empty()) throw InputError(name + ": not a valid !!opencv-matrix (empty)");
    m.convertTo(m, CV_64F);
    return m;
  }
  *found_name = names.front();
  if (required) throw InputError(names.front() + ": missing");
  return {};
}

int OpenCvInt(const cv::FileStorage& fs, const std::string& field) {
  const cv::FileNode node = fs[field];
  if (node.empty()) throw InputError(field + ": missing");
  if (!node.isInt()) throw InputError(field + ": not an integer");
  return static_cast<int>(node);
}

}  // namespace keepout::internal
