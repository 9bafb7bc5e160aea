#include "keepout/study/cut_plot.h"

#include <cstdio>

#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"
#include "keepout/study/gnuplot.h"

namespace keepout {

void WriteCutPathsPlot(const std::filesystem::path& dir, const std::string& file,
                       const std::vector<PlotPath>& paths, const std::string& title,
                       const std::string& gnuplot) {
  if (paths.empty()) throw InputError("a cut-paths plot needs at least one path");
  const std::string stem = std::filesystem::path(file).stem().string();
  std::string data = "# u_mm v_mm, one block per path: " + title + "\n";
  char line[64];
  for (const PlotPath& path : paths) {
    data += "# " + path.label + "\n";
    for (const Eigen::Vector2d& p : path.points) {
      std::snprintf(line, sizeof line, "%.4f %.4f\n", p.x() * 1e3, p.y() * 1e3);
      data += line;
    }
    data += "\n\n";
  }
  WriteFileAtomically(dir / (stem + ".dat"), data);
  std::string script =
      "set terminal pngcairo size 640,600 font 'sans,11'\n"
      "set size ratio -1\nset grid\nset key outside bottom center horizontal\n"
      "set xlabel 'u (mm)'\nset ylabel 'v (mm)'\n"
      "set title " +
      GnuplotQuoted(title) +
      "\n"
      "set output " +
      GnuplotQuoted((dir / (file + ".tmp")).string()) +
      "\n"
      "plot ";
  for (std::size_t i = 0; i < paths.size(); ++i) {
    if (i) script += ", ";
    script += GnuplotQuoted((dir / (stem + ".dat")).string()) + " index " + std::to_string(i) +
              " using 1:2 with lines lw 2 lc rgb " + GnuplotQuoted(paths[i].colour) + " title " +
              GnuplotQuoted(paths[i].label);
  }
  script += "\nunset output\n";
  const std::filesystem::path script_path = dir / (stem + ".gp");
  WriteFileAtomically(script_path, script);
  RunGnuplot(script_path, {dir / file}, gnuplot);
}

}  // namespace keepout
