#include "keepout/study/box_plots.h"

#include <cstdio>

#include "keepout/common/atomic_file.h"
#include "keepout/study/gnuplot.h"

namespace keepout {
std::vector<std::string> WriteBoxPlots(const StudySummary& summary,
                                       const std::filesystem::path& dir,
                                       const std::string& gnuplot) {
  namespace fs = std::filesystem;
  // The data: one gnuplot index block per metric and modality.
  std::string data = "# keepout study: participant means, one block per metric and modality\n";
  for (std::size_t m = 0; m < 4; ++m) {
    for (const auto* values :
         {&summary.metrics[m].unconstrained, &summary.metrics[m].constrained}) {
      data += std::string("# ") + kStudyMetrics[m] +
              (values == &summary.metrics[m].constrained ? " constrained\n" : " unconstrained\n");
      for (const double v : *values) {
        char line[32];
        std::snprintf(line, sizeof line, "%.9g\n", v);
        data += line;
      }
      data += "\n\n";
    }
  }
  WriteFileAtomically(dir / "box_plots.dat", data);
  std::string script =
      "# keepout study box plots (thesis Figs 4.8-4.10, 4.12); run: gnuplot box_plots.gp\n"
      "set terminal pngcairo size 560,480 font 'sans,11'\n"
      "set style fill solid 0.35 border -1\n"
      "set style boxplot outliers pointtype 7\nset pointsize 0.7\n"
      "set style data boxplot\n"
      "set boxwidth 0.5\n"
      "set xtics ('Unconstrained' 1, 'Constrained' 2) scale 0\n"
      "set xrange [0.4:2.6]\n"
      "set grid ytics\n"
      "set key off\n";
  std::vector<std::string> files;
  for (std::size_t m = 0; m < 4; ++m) {
    const std::string file = std::string(kStudyMetrics[m]) + ".png";
    files.push_back(file);
    script += "set title " + GnuplotQuoted(kStudyMetricLabels[m]) + "\nset ylabel " +
              GnuplotQuoted(kStudyMetricLabels[m]) + "\n";
    // A metric that never varies (no collisions at all) still gets an axis.
    script += "set yrange [0:*]\n";
    script += "set output " + GnuplotQuoted((dir / (file + ".tmp")).string()) + "\n";
    script += "plot " + GnuplotQuoted((dir / "box_plots.dat").string()) + " index " +
              std::to_string(2 * m) + " using (1):1 lc rgb '#c0392b', '' index " +
              std::to_string(2 * m + 1) + " using (2):1 lc rgb '#27ae60'\n";
  }
  script += "unset output\n";
  const fs::path script_path = dir / "box_plots.gp";
  WriteFileAtomically(script_path, script);

  std::vector<fs::path> figures;
  figures.reserve(files.size());
  for (const std::string& f : files) figures.push_back(dir / f);
  RunGnuplot(script_path, figures, gnuplot);
  return files;
}

}  // namespace keepout
