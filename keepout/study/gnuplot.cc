#include "keepout/study/gnuplot.h"

#include <fcntl.h>
#include <spawn.h>
#include <unistd.h>  // environ

#include <fstream>
#include <sstream>

#include <sys/wait.h>

#include "keepout/common/error.h"

namespace keepout {

std::string GnuplotQuoted(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

void RunGnuplot(const std::filesystem::path& script,
                const std::vector<std::filesystem::path>& figures, const std::string& gnuplot) {
  namespace fs = std::filesystem;
  const fs::path log = fs::path(script).replace_extension(".log");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::string program = gnuplot, script_arg = script.string();
  char* argv[] = {program.data(), script_arg.data(), nullptr};
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, program.c_str(), &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  int status = 0;
  if (spawned == 0) waitpid(pid, &status, 0);
  auto cleanup = [&] {
    std::error_code ignored;
    for (const fs::path& f : figures) fs::remove(fs::path(f).concat(".tmp"), ignored);
  };
  if (spawned != 0) {
    cleanup();
    throw InputError("cannot run '" + gnuplot +
                     "' for the figures: install gnuplot (apt-get install gnuplot-nox, or "
                     "scripts/install-deps.sh)");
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
    throw InputError("gnuplot failed on " + script.string() + ": " + message.substr(0, 300));
  }
  for (const fs::path& f : figures) {
    std::error_code error;
    fs::rename(fs::path(f).concat(".tmp"), f, error);
    if (error) {
      cleanup();
      throw InputError("gnuplot wrote no " + f.string() + ": " + error.message());
    }
  }
  std::error_code ignored;
  fs::remove(log, ignored);
}

}  // namespace keepout
