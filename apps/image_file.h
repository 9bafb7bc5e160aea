#pragma once

#include <string>

#include <opencv2/core.hpp>

namespace keepout::apps {

/// Reads an image file with OpenCV (`flags` as for cv::imread). A PNG's chunk structure (sizes,
/// CRCs, the closing IEND) and a JPEG's end marker are checked first, so that a truncated or
/// corrupted file is one clear error, not libpng's or libjpeg's own lines on stderr followed by
/// an error (or, for a JPEG, by a silently grey image).
/// @throws InputError naming the file and what is wrong with it.
cv::Mat ReadImageFile(const std::string& path, int flags);

}  // namespace keepout::apps
