// keepout-test-image-stats FILE X Y W H: what a screenshot shows in a rectangle, for the window
// tests: how many pixels are green (the safety area's tint far from the tool), yellow (the drawn
// outline, the pointer), blue (the cut), tissue-red, and dark (the panel and the background).
// One line: "green G yellow Y blue B red R dark D of N".

#include <cstdio>
#include <cstdlib>

#include <opencv2/imgcodecs.hpp>

int main(int argc, char** argv) {
  if (argc != 6) {
    std::fprintf(stderr, "usage: %s FILE X Y W H\n", argv[0]);
    return 2;
  }
  const cv::Mat image = cv::imread(argv[1], cv::IMREAD_COLOR);
  if (image.empty()) {
    std::fprintf(stderr, "%s: cannot read the image\n", argv[1]);
    return 2;
  }
  const cv::Rect want(std::atoi(argv[2]), std::atoi(argv[3]), std::atoi(argv[4]),
                      std::atoi(argv[5]));
  const cv::Rect rect = want & cv::Rect(0, 0, image.cols, image.rows);
  long green = 0, yellow = 0, blue = 0, red = 0, dark = 0;
  for (int y = rect.y; y < rect.y + rect.height; ++y) {
    for (int x = rect.x; x < rect.x + rect.width; ++x) {
      const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
      const int b = p[0], g = p[1], r = p[2];
      if (g > r + 40 && g > b + 40) ++green;
      if (r > 170 && g > 170 && b < 110) ++yellow;
      if (b > r + 60 && b > g + 30) ++blue;
      if (r > g + 50 && r > b + 40) ++red;
      if (r < 45 && g < 45 && b < 50) ++dark;
    }
  }
  std::printf("green %ld yellow %ld blue %ld red %ld dark %ld of %ld\n", green, yellow, blue, red,
              dark, static_cast<long>(rect.area()));
  return 0;
}
