#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "keepout/study/study_analysis.h"

namespace keepout {

/// Box plots of each metric, unconstrained against constrained (thesis Figs 4.8-4.10 and 4.12:
/// median, quartiles, whiskers to the last value within 1.5 IQR, outliers as dots), drawn by
/// gnuplot (Debian's gnuplot-nox) as PNG. The data and the script stay beside them
/// (box_plots.dat, box_plots.gp) so the figures can be restyled. Each PNG is written under a
/// temporary name and renamed once gnuplot has succeeded.
/// @returns the PNG file names, in kStudyMetrics order.
/// @throws InputError if gnuplot is missing (it says how to install it) or fails.
std::vector<std::string> WriteBoxPlots(const StudySummary& summary,
                                       const std::filesystem::path& dir,
                                       const std::string& gnuplot = "gnuplot");

}  // namespace keepout
