#include "keepout/study/box_plots.h"

#include <fcntl.h>
#include <spawn.h>
#include <unistd.h>  // environ

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <sys/wait.h>

#include "keepout/common/atomic_file.h"
#include "keepout/common/error.h"

namespace keepout {
namespace {

constexpr const char* kLabels[4] = {"Number of collisions", "Total duration of collisions (s)",
                                    "% of healthy tissue removed", "Task time (s)"};

// gnuplot strings are double-quoted; a path with a quote or backslash would need escaping.
std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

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
    script += "set title " + Quoted(kLabels[m]) + "\nset ylabel " + Quoted(kLabels[m]) + "\n";
    // A metric that never varies (no collisions at all) still gets an axis.
    script += "set yrange [0:*]\n";
    script += "set output " + Quoted((dir / (file + ".tmp")).string()) + "\n";
    script += "plot " + Quoted((dir / "box_plots.dat").string()) + " index " +
              std::to_string(2 * m) + " using (1):1 lc rgb '#c0392b', '' index " +
              std::to_string(2 * m + 1) + " using (2):1 lc rgb '#27ae60'\n";
  }
  script += "unset output\n";
  const fs::path script_path = dir / "box_plots.gp";
  WriteFileAtomically(script_path, script);

  const fs::path log = dir / "box_plots.log";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::string program = gnuplot, script_arg = script_path.string();
  char* argv[] = {program.data(), script_arg.data(), nullptr};
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, program.c_str(), &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  int status = 0;
  if (spawned == 0) waitpid(pid, &status, 0);
  auto cleanup = [&] {
    std::error_code ignored;
    for (const std::string& f : files) fs::remove(dir / (f + ".tmp"), ignored);
  };
  if (spawned != 0) {
    cleanup();
    throw InputError("cannot run '" + gnuplot +
                     "' for the box plots: install gnuplot (apt-get install gnuplot-nox, or "
                     "scripts/install-deps.sh); report.md and summary.json are written");
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::ifstream in(log);
    std::ostringstream text;
    text << in.rdbuf();
    // gnuplot's message spans lines (the command, a caret, "line N: why"): one line of it.
    std::string message;
    std::istringstream lines(text.str());
    for (std::string line; std::getline(lines, line);) {
      const auto first = line.find_first_not_of(" ^");
      if (first == std::string::npos) continue;
      if (!message.empty()) message += " / ";
      message += line.substr(first);
    }
    cleanup();
    throw InputError("gnuplot failed on " + script_path.string() + ": " + message.substr(0, 300));
  }
  for (const std::string& f : files) {
    std::error_code error;
    fs::rename(dir / (f + ".tmp"), dir / f, error);
    if (error) {
      cleanup();
      throw InputError("gnuplot wrote no " + (dir / f).string() + ": " + error.message());
    }
  }
  std::error_code ignored;
  fs::remove(log, ignored);
  return files;
}

}  // namespace keepout
