// `keepout protocol`: a participant's protocol (thesis §4.2) as the commands that run it.

#include <cstdio>
#include <filesystem>
#include <string>

#include "apps/commands.h"

#include "keepout/common/error.h"
#include "keepout/study/protocol.h"

namespace keepout::apps {
namespace {

// A word for a shell: quoted unless it is plain.
std::string Shell(const std::string& word) {
  if (!word.empty() && word.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                              "0123456789_-./:=+@%,") == std::string::npos)
    return word;
  std::string quoted = "'";
  for (const char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

}  // namespace

int RunProtocolPlan(const ProtocolOptions& o) {
  if (o.participant.empty()) throw InputError("--participant: give a name or a number");
  if (o.record_path.empty()) throw InputError("--record: give the trials CSV");
  // The node runs in ROS_HOME: its rows go to an absolute path.
  const std::string record = std::filesystem::absolute(o.record_path).lexically_normal().string();
  const std::string config =
      o.config_path.empty()
          ? std::string()
          : " config:=" +
                Shell(std::filesystem::absolute(o.config_path).lexically_normal().string());
  const std::vector<PlannedTrial> plan = ProtocolPlan(o.seed);
  std::string order;
  for (const PlannedTrial& t : plan)
    if (!t.training) order += (order.empty() ? "" : ", ") + std::string(ModalityName(t.modality));
  std::printf(
      "protocol for participant %s (seed %u; thesis section 4.2): a training trial, then %s\n\n",
      o.participant.c_str(), o.seed, order.c_str());
  std::printf(
      "at a desk (the mouse as the master), all in one window:\n  keepout interactive "
      "--protocol --participant %s --seed %u --record %s\n\n",
      Shell(o.participant).c_str(), o.seed, Shell(record).c_str());
  std::printf(
      "at a dVRK console (keepout_node's task mode; the dVRK's own teleoperation off), one launch "
      "per trial, in this order:\n");
  for (const PlannedTrial& t : plan) {
    const std::string what = t.training
                                 ? "training (no row)"
                                 : std::to_string(t.order) + ". " + ModalityName(t.modality) + " " +
                                       std::to_string(t.repetition);
    std::string command = "roslaunch keepout task.launch" + config +
                          " participant:=" + Shell(o.participant) +
                          " modality:=" + ModalityName(t.modality);
    if (t.training) {
      command += " training:=true";
    } else {
      command += " repetition:=" + std::to_string(t.repetition) +
                 " order:=" + std::to_string(t.order) + " record:=" + Shell(record);
    }
    std::printf("  %-18s %s\n", what.c_str(), command.c_str());
  }
  std::printf("\nthen Tables 4.1-4.2:\n  keepout analyze --trials %s --out report\n",
              Shell(record).c_str());
  return 0;
}

}  // namespace keepout::apps
