#pragma once
// The desk's window (GLFW, OpenGL and Dear ImGui): the endoscope view with the AR overlay, and a
// side panel. The trial runs on its own 1 kHz thread; the window only sends it input events and
// draws its latest view.

#include <string>
#include <vector>

#include "apps/desk/desk_session.h"

namespace keepout::apps {

struct DeskWindowOptions {
  int width = 1280, height = 720;
  std::string title = "keepout";
  /// Writes the window's last frame here (PNG) when the session ends.
  std::string screenshot_path;
};

/// Runs the session in a window until Esc or the window is closed. Prints each trial's row, and
/// at the end the window's frame rate and the input-to-photon latency it measured. `script`
/// (an input script) is played into the session at its events' times, beside the person's input,
/// on the ticks it names, so the trial is the one a headless replay gives.
/// @throws InputError when no window can be opened (no display: run it under Xvfb, or use
///         --headless with --input-script).
void RunDeskWindow(const NephrectomyTask& task, DeskSession* session,
                   const DeskWindowOptions& options, std::vector<DeskEvent> script = {});

}  // namespace keepout::apps
