#include "keepout/selection/select_points.h"

#include <algorithm>
#include <limits>
#include <memory>
#include <sstream>
#include <thread>

#include "keepout/common/error.h"
#include "keepout/selection/lasso_raster.h"

namespace keepout {
namespace {

// Below this many points (or grid cells) a second thread costs more than it saves.
constexpr std::size_t kParallelThreshold = 100'000;

int ThreadCount(const SelectionOptions& options, std::size_t work) {
  if (options.threads > 0) return options.threads;
  if (work < kParallelThreshold) return 1;
  return static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 8u));
}

// Runs body(part, begin, end) over [0, count) split into `parts` contiguous ranges, part 0 on the
// calling thread.
template <typename Body>
void ForEachPart(int parts, std::size_t count, const Body& body) {
  auto range = [&](int part) {
    return std::make_pair(count * part / parts, count * (part + 1) / parts);
  };
  std::vector<std::thread> workers;
  for (int part = 1; part < parts; ++part) {
    workers.emplace_back([&, part] {
      const auto [begin, end] = range(part);
      body(part, begin, end);
    });
  }
  const auto [begin, end] = range(0);
  body(0, begin, end);
  for (std::thread& worker : workers) worker.join();
}

// Per-thread output: indices in ascending order within the part, and the valid-point count.
struct Part {
  std::unique_ptr<std::uint32_t[]> indices;
  std::size_t selected = 0;
  std::size_t valid = 0;
};

std::vector<std::uint32_t> Concatenate(const std::vector<Part>& parts) {
  std::size_t total = 0;
  for (const Part& part : parts) total += part.selected;
  std::vector<std::uint32_t> out;
  out.reserve(total);
  for (const Part& part : parts) out.insert(out.end(), part.indices.get(), part.indices.get() + part.selected);
  return out;
}

std::size_t CountValid(const std::vector<Eigen::Vector3f>& points, std::size_t begin, std::size_t end) {
  std::size_t valid = 0;
  for (std::size_t i = begin; i < end; ++i) valid += IsValidCameraPoint(points[i]) ? 1 : 0;
  return valid;
}

// Organised cloud of the camera's size: pixel (col, row), no projection. Only the grid rows are
// visited for selection; every point is visited for the valid count.
void SelectPixelGrid(const PointCloud& cloud, const LassoRaster& raster, int threads,
                     std::vector<Part>* parts) {
  const std::size_t width = cloud.width;
  const std::size_t rows = static_cast<std::size_t>(raster.rows());
  const int cols = raster.cols();
  ForEachPart(threads, rows, [&](int p, std::size_t row_begin, std::size_t row_end) {
    Part& part = (*parts)[p];
    // Points before the first grid row and after the last are counted by the first and last part.
    const std::size_t first = (raster.row0() + row_begin) * width;
    const std::size_t last = (raster.row0() + row_end) * width;
    part.valid = CountValid(cloud.points, p == 0 ? 0 : first, p == threads - 1 ? cloud.size() : last);
    part.indices.reset(new std::uint32_t[(row_end - row_begin) * static_cast<std::size_t>(cols)]);
    std::size_t n = 0;
    for (std::size_t r = row_begin; r < row_end; ++r) {
      const int row = static_cast<int>(r);
      const std::size_t image_row = static_cast<std::size_t>(raster.row0()) + r;
      const std::size_t base = image_row * width + static_cast<std::size_t>(raster.col0());
      for (int col = 0; col < cols; ++col) {
        const LassoRaster::Cell code = raster.cell(col, row);
        if (code == LassoRaster::kOutside) continue;
        const std::size_t index = base + static_cast<std::size_t>(col);
        if (!IsValidCameraPoint(cloud.points[index])) continue;
        if (code == LassoRaster::kInside ||
            raster.ContainsInRow(row, static_cast<double>(raster.col0() + col),
                                 static_cast<double>(image_row))) {
          part.indices[n++] = static_cast<std::uint32_t>(index);
        }
      }
    }
    part.selected = n;
  });
}

// Any cloud: project each valid point with the camera model and look its pixel up.
void SelectProjected(const PointCloud& cloud, const CameraModel& camera, const LassoRaster& raster,
                     int threads, std::vector<Part>* parts) {
  const bool distorted = camera.HasDistortion();
  const PinholeProjector project(camera);
  ForEachPart(threads, cloud.size(), [&](int p, std::size_t begin, std::size_t end) {
    Part& part = (*parts)[p];
    part.indices.reset(new std::uint32_t[end - begin]);
    std::size_t n = 0, valid = 0;
    for (std::size_t i = begin; i < end; ++i) {
      const Eigen::Vector3f& point = cloud.points[i];
      if (!IsValidCameraPoint(point)) continue;
      ++valid;
      double u, v;
      if (distorted) {
        const Eigen::Vector2d pixel = camera.Project(point.cast<double>());
        u = pixel.x();
        v = pixel.y();
      } else {
        project(point.x(), point.y(), point.z(), &u, &v);
      }
      if (raster.Contains(u, v)) part.indices[n++] = static_cast<std::uint32_t>(i);
    }
    part.selected = n;
    part.valid = valid;
  });
}

}  // namespace

std::string SelectionResult::Describe() const {
  std::ostringstream s;
  switch (outcome) {
    case SelectionOutcome::kSelected:
      s << "selected " << indices.size() << " of " << valid << " valid points (" << points
        << " in the cloud)";
      break;
    case SelectionOutcome::kNothingInside:
      s << "no point lies inside the lasso (" << valid << " valid points of " << points
        << "); draw the area over the tissue";
      break;
    case SelectionOutcome::kNoValidPoints:
      s << (points == 0 ? "the cloud is empty"
                        : "the cloud has no valid point (all " + std::to_string(points) +
                              " are NaN, infinite or behind the camera)");
      break;
  }
  return s.str();
}

SelectionResult SelectPoints(const PointCloud& cloud, const CameraModel& camera, const Lasso& lasso,
                             const SelectionOptions& options) {
  if (cloud.size() >= std::numeric_limits<std::uint32_t>::max()) {
    throw InputError("point cloud has " + std::to_string(cloud.size()) +
                     " points; selection supports fewer than 2^32");
  }
  const LassoRaster raster(lasso, camera.width, camera.height);
  if (raster.grid_empty()) {
    std::ostringstream s;
    s << "lasso lies entirely outside the " << camera.width << "x" << camera.height
      << " camera image (u in [" << lasso.min_corner().x() << ", " << lasso.max_corner().x()
      << "], v in [" << lasso.min_corner().y() << ", " << lasso.max_corner().y()
      << "]); was it drawn for another camera?";
    throw InputError(s.str());
  }

  SelectionResult result;
  result.points = cloud.size();
  const bool pixel_grid = options.organised_as_pixels && cloud.organized() &&
                          cloud.width == static_cast<std::size_t>(camera.width) &&
                          cloud.height == static_cast<std::size_t>(camera.height);
  result.path = pixel_grid ? SelectionPath::kPixelGrid : SelectionPath::kProjected;
  if (pixel_grid) {
    const std::size_t cells = static_cast<std::size_t>(raster.rows()) * raster.cols();
    const int threads = std::min(ThreadCount(options, std::max(cells, cloud.size())), raster.rows());
    std::vector<Part> parts(static_cast<std::size_t>(threads));
    SelectPixelGrid(cloud, raster, threads, &parts);
    result.indices = Concatenate(parts);
    for (const Part& part : parts) result.valid += part.valid;
  } else {
    const int threads = ThreadCount(options, cloud.size());
    std::vector<Part> parts(static_cast<std::size_t>(threads));
    SelectProjected(cloud, camera, raster, threads, &parts);
    result.indices = Concatenate(parts);
    for (const Part& part : parts) result.valid += part.valid;
  }
  result.outcome = result.valid == 0         ? SelectionOutcome::kNoValidPoints
                   : result.indices.empty() ? SelectionOutcome::kNothingInside
                                            : SelectionOutcome::kSelected;
  return result;
}

}  // namespace keepout
