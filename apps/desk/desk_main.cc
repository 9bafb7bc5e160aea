// keepout-desk: `keepout interactive`, the virtual nephrectomy done by a person at a desk (the
// mouse as the master), in a window or replayed from an input script without one. It is a
// program of its own so that the keepout command links no GLFW, OpenGL or Dear ImGui.

#include <cstdio>
#include <exception>
#include <string>

#include "apps/commands.h"
#include "apps/desk/desk_session.h"
#include "apps/desk/desk_window.h"
#include "apps/scene_task.h"
#include <CLI/CLI.hpp>

#include "keepout/common/error.h"
#include "keepout/constraint/keep_out_solid.h"
#include "keepout/render/ar_overlay.h"
#include "keepout/render/selection_view.h"

namespace keepout::apps {
namespace {

struct Options {
  DeskSessionOptions session;
  std::string modality = "constrained";
  std::string input_script;
  bool headless = false;
  double extra_s = 0;
  DeskWindowOptions window;
  SceneOptions scene;
};

int Run(const Options& o) {
  DeskSessionOptions session_options = o.session;
  const std::optional<Modality> modality = ParseModality(o.modality);
  if (!modality) {
    throw InputError("--modality: expected constrained or unconstrained, got '" + o.modality + "'");
  }
  session_options.modality = *modality;
  if (o.headless && o.input_script.empty()) {
    throw InputError("--headless replays an input script: give --input-script FILE");
  }
  std::vector<DeskEvent> events;
  if (!o.input_script.empty()) events = ReadDeskInput(o.input_script);
  std::printf("keepout interactive: rendering the scene...\n");
  std::fflush(stdout);
  const NephrectomyTask task = MakeTask(o.scene);
  DeskSession session(task, session_options);
  for (const std::string& m : session.TakeMessages()) std::printf("%s\n", m.c_str());
  std::printf("participant %s, %s, time limit %.0f s: %s\n", session_options.participant.c_str(),
              session.Label().c_str(), session_options.time_limit_s, session.Hint().c_str());
  std::fflush(stdout);
  if (o.headless) {
    ReplayDesk(&session, std::move(events), o.extra_s);
    session.Finish();
    for (const std::string& m : session.TakeMessages()) std::printf("%s\n", m.c_str());
    const DeskView view = session.trial().View();
    std::printf("replayed %.3f s: state %s, %s\n", session.now_s(), ConsoleStateName(view.state),
                view.finished ? "trial finished" : "trial not finished");
    if (!o.window.screenshot_path.empty()) {
      WritePng(o.window.screenshot_path,
               RenderArOverlay(task.left().colour, task.rig().left, view.overlay));
      std::printf("screenshot: %s (the endoscope view)\n", o.window.screenshot_path.c_str());
    }
    return 0;
  }
  RunDeskWindow(task, &session, o.window, std::move(events));
  session.Finish();
  for (const std::string& m : session.TakeMessages()) std::printf("%s\n", m.c_str());
  return 0;
}

}  // namespace
}  // namespace keepout::apps

int main(int argc, char** argv) {
  using keepout::apps::Options;
  Options o;
  CLI::App app{
      "keepout interactive: the virtual partial nephrectomy done by a person, with the mouse as "
      "the master (P pointer mode, left button the gripper, wheel depth, Space the clutch, C "
      "clear, R restart, Esc quit)"};
  app.name("keepout interactive");
  app.add_option("--participant", o.session.participant, "Who does the trial (a name or number)")
      ->capture_default_str();
  app.add_option("--modality", o.modality, "constrained or unconstrained")->capture_default_str();
  app.add_option("--repetition", o.session.repetition, "The first trial's repetition number")
      ->capture_default_str();
  app.add_flag("--protocol", o.session.protocol,
               "The thesis's protocol: training, then 3 trials of each modality in a shuffled, "
               "recorded order (--modality and --repetition are ignored)");
  app.add_option("--seed", o.session.seed, "The protocol's order (default: 1)")
      ->capture_default_str();
  app.add_option("--record", o.session.record_path,
                 "Trials CSV: each finished trial appends its row (keepout analyze reads it)");
  app.add_option("--time-limit", o.session.time_limit_s, "Seconds for the task, per trial")
      ->capture_default_str();
  app.add_option("--pixel-step", o.session.pixel_step,
                 "The safety area's keep-out solid on every Nth pixel (2: felt about 4x sooner)")
      ->check(CLI::Range(1, keepout::KeepOutSolidParams::kMaxPixelStep))
      ->capture_default_str();
  app.add_option("--input-script", o.input_script,
                 "Replay these timestamped input events (as --record-input writes them)")
      ->check(CLI::ExistingFile);
  app.add_option("--record-input", o.session.record_input_path,
                 "Write the session's input events here at the end, to replay it later");
  app.add_flag("--headless", o.headless, "No window: replay --input-script as fast as it computes");
  app.add_option("--extra-seconds", o.extra_s,
                 "Headless: run on this long after the script's last event (controls held)")
      ->capture_default_str();
  app.add_option("--screenshot", o.window.screenshot_path,
                 "Write the last frame here (PNG): the window, or headless the endoscope view");
  app.add_option("--width", o.window.width, "Window width")->capture_default_str();
  app.add_option("--height", o.window.height, "Window height")->capture_default_str();
  app.add_option("--kidney", o.scene.kidney,
                 "Kidney mesh (OBJ, STL, PLY, VTK) instead of the built-in scene")
      ->check(CLI::ExistingFile);
  app.add_option("--tumour", o.scene.tumour, "Tumour mesh (default: a sphere on the kidney)")
      ->check(CLI::ExistingFile);
  app.add_option("--arteries", o.scene.arteries,
                 "Artery mesh (default: two laid around the tumour)")
      ->check(CLI::ExistingFile);
  app.add_option("--scale", o.scene.scale, "Metres per mesh unit (0: guess metres or mm)")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return keepout::apps::Run(o);
  } catch (const keepout::InputError& e) {
    std::fprintf(stderr, "keepout interactive: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "keepout interactive: internal error: %s\n", e.what());
    return 1;
  }
}
