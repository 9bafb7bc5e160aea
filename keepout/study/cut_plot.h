#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace keepout {

/// A polyline in the task plane (metres), with its legend.
struct PlotPath {
  std::string label;
  std::vector<Eigen::Vector2d> points;
  std::string colour;  ///< gnuplot colour, e.g. "#2980b9"
};

/// Thesis Fig. 4.11: the tumour's outline and the cut paths, in millimetres, equal axes, drawn by
/// gnuplot as PNG `file` in `dir` (data and script beside it as `<stem>.dat` and `<stem>.gp`).
/// @throws InputError if gnuplot is missing or fails.
void WriteCutPathsPlot(const std::filesystem::path& dir, const std::string& file,
                       const std::vector<PlotPath>& paths, const std::string& title,
                       const std::string& gnuplot = "gnuplot");

}  // namespace keepout
