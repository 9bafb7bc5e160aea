#include "apps/desk/desk_window.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

#include "apps/desk/trial_thread.h"

#define GL_GLEXT_PROTOTYPES 1
#include <imgui.h>

#include <GL/gl.h>
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <opencv2/imgproc.hpp>

#include "keepout/common/error.h"
#include "keepout/render/ar_overlay.h"
#include "keepout/render/selection_view.h"

namespace keepout::apps {
namespace {

using Clock = std::chrono::steady_clock;
constexpr float kPanelWidth = 340.0f;

// Where the endoscope image is drawn in the window: 4:3, as large as the space left of the panel.
struct ViewRect {
  float x = 0, y = 0, w = 1, h = 1;
  int image_w = 640, image_h = 480;
  Eigen::Vector2d ToImage(double wx, double wy) const {
    return {(wx - x) * image_w / w - 0.5, (wy - y) * image_h / h - 0.5};
  }
  ImVec2 ToWindow(const Eigen::Vector2d& px) const {
    return {x + static_cast<float>((px.x() + 0.5) * w / image_w),
            y + static_cast<float>((px.y() + 0.5) * h / image_h)};
  }
};

ViewRect Layout(int window_w, int window_h, int image_w, int image_h) {
  ViewRect r;
  r.image_w = image_w;
  r.image_h = image_h;
  const float space_w = std::max(1.0f, static_cast<float>(window_w) - kPanelWidth);
  const float space_h = std::max(1.0f, static_cast<float>(window_h));
  const float aspect = static_cast<float>(image_w) / static_cast<float>(image_h);
  r.w = std::min(space_w, space_h * aspect);
  r.h = r.w / aspect;
  r.x = (space_w - r.w) / 2;
  r.y = (space_h - r.h) / 2;
  return r;
}

struct WindowState {
  TrialThread* trial = nullptr;
  ViewRect rect;
  double wheel = 0;  // fractional notches not sent yet
};

WindowState* State(GLFWwindow* window) {
  return static_cast<WindowState*>(glfwGetWindowUserPointer(window));
}

void Send(GLFWwindow* window, DeskEvent event) { State(window)->trial->Send(event, Clock::now()); }

void OnCursor(GLFWwindow* window, double x, double y) {
  Send(window, {.kind = DeskEvent::Kind::kMove, .px = State(window)->rect.ToImage(x, y)});
}

void OnButton(GLFWwindow* window, int button, int action, int mods) {
  ImGui_ImplGlfw_MouseButtonCallback(window, button, action, mods);
  if (button != GLFW_MOUSE_BUTTON_LEFT) return;
  double x = 0, y = 0;
  glfwGetCursorPos(window, &x, &y);
  // A press over the panel is the panel's; a release always reaches the trial.
  if (action == GLFW_PRESS && x >= State(window)->rect.x + State(window)->rect.w &&
      ImGui::GetIO().WantCaptureMouse) {
    return;
  }
  Send(window, {.kind = DeskEvent::Kind::kButton, .down = action == GLFW_PRESS});
}

void OnScroll(GLFWwindow* window, double dx, double dy) {
  ImGui_ImplGlfw_ScrollCallback(window, dx, dy);
  WindowState* s = State(window);
  s->wheel += dy;
  const int notches = static_cast<int>(std::trunc(s->wheel));
  if (notches == 0) return;
  s->wheel -= notches;
  Send(window, {.kind = DeskEvent::Kind::kWheel, .notches = notches});
}

void OnKey(GLFWwindow* window, int key, int scancode, int action, int mods) {
  ImGui_ImplGlfw_KeyCallback(window, key, scancode, action, mods);
  if (key == GLFW_KEY_SPACE && action != GLFW_REPEAT) {
    Send(window, {.kind = DeskEvent::Kind::kClutch, .down = action == GLFW_PRESS});
    return;
  }
  if (action != GLFW_PRESS) return;
  switch (key) {
    case GLFW_KEY_P:
      Send(window, {.kind = DeskEvent::Kind::kPointer});
      break;
    case GLFW_KEY_C:
      Send(window, {.kind = DeskEvent::Kind::kClear});
      break;
    case GLFW_KEY_R:
      Send(window, {.kind = DeskEvent::Kind::kRestart});
      break;
    case GLFW_KEY_ESCAPE:
      Send(window, {.kind = DeskEvent::Kind::kQuit});
      break;
    default:
      break;
  }
}

const char* StateWord(ConsoleState state) {
  switch (state) {
    case ConsoleState::kIdle:
      return "idle";
    case ConsoleState::kDrawing:
      return "pointer mode";
    case ConsoleState::kArmed:
      return "armed";
    case ConsoleState::kFault:
      return "fault";
  }
  return "?";
}

void DrawPanel(const Snapshot& s, const DeskSessionOptions& session, TrialThread* trial,
               int window_w, int window_h) {
  ImGui::SetNextWindowPos(ImVec2(static_cast<float>(window_w) - kPanelWidth, 0));
  ImGui::SetNextWindowSize(ImVec2(kPanelWidth, static_cast<float>(window_h)));
  ImGui::Begin(
      "keepout", nullptr,
      ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings);
  const DeskView& v = s.view;
  ImGui::TextUnformatted("keepout: virtual partial nephrectomy");
  ImGui::Separator();
  ImGui::Text("participant  %s", session.participant.c_str());
  ImGui::Text("modality     %s", ModalityName(s.modality));
  ImGui::TextWrapped("%s", s.label.c_str());
  ImGui::Text("timer        %.1f / %.0f s", v.task_time_s, session.time_limit_s);
  ImGui::Separator();
  const ImVec4 state_colour = v.state == ConsoleState::kArmed     ? ImVec4(0.3f, 1.0f, 0.3f, 1)
                              : v.state == ConsoleState::kDrawing ? ImVec4(1.0f, 0.9f, 0.2f, 1)
                              : v.state == ConsoleState::kFault   ? ImVec4(1.0f, 0.3f, 0.3f, 1)
                                                                  : ImVec4(0.8f, 0.8f, 0.8f, 1);
  ImGui::TextColored(state_colour, "state        %s", StateWord(v.state));
  ImGui::TextWrapped("%s", v.reason.c_str());
  ImGui::Separator();
  ImGui::Text("force        %.2f N", v.force_N);
  ImGui::PushStyleColor(ImGuiCol_PlotHistogram, ImVec4(1.0f, 0.45f, 0.1f, 1));
  ImGui::ProgressBar(static_cast<float>(std::min(1.0, v.force_N / 4.0)), ImVec2(-1, 0), "");
  ImGui::PopStyleColor();
  if (std::isfinite(v.distance_m)) {
    ImGui::Text("safety area  %.1f mm", v.distance_m * 1e3);
  } else {
    ImGui::TextUnformatted("safety area  none");
  }
  ImGui::Text("collisions   %d (%.2f s)", v.collisions, v.collision_time_s);
  ImGui::Text("cut round    %.0f %%", v.coverage * 100);
  ImGui::ProgressBar(static_cast<float>(v.coverage), ImVec2(-1, 0), "");
  if (v.coverage > 0) {
    ImGui::Text("healthy tissue removed  %.1f %%", v.healthy_removed_pct);
  } else {
    ImGui::TextUnformatted("healthy tissue removed  (no cut yet)");
  }
  if (v.colliding) ImGui::TextColored(ImVec4(1, 0.3f, 0.3f, 1), "touching an artery");
  ImGui::Separator();
  ImGui::TextWrapped("%s", s.hint.c_str());
  ImGui::Separator();
  auto button = [&](const char* label, DeskEvent::Kind kind) {
    if (ImGui::Button(label, ImVec2((kPanelWidth - 30) / 2, 0))) {
      trial->Send({.kind = kind}, Clock::now());
    }
  };
  button("Pointer (P)", DeskEvent::Kind::kPointer);
  ImGui::SameLine();
  button("Clear (C)", DeskEvent::Kind::kClear);
  button("Restart (R)", DeskEvent::Kind::kRestart);
  ImGui::SameLine();
  button("Quit (Esc)", DeskEvent::Kind::kQuit);
  ImGui::TextWrapped(
      "Mouse: the master. Left button held: the gripper closed (draws in pointer mode, cuts on "
      "the kidney). Wheel: deeper or shallower. Space held: the clutch.");
  ImGui::End();
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

}  // namespace

void RunDeskWindow(const NephrectomyTask& task, DeskSession* session,
                   const DeskWindowOptions& options, std::vector<DeskEvent> script) {
  if (!glfwInit()) {
    throw InputError(
        "cannot open a window (no display?): run it on a desktop, under Xvfb (xvfb-run keepout "
        "interactive ...), or replay a script with --headless --input-script FILE");
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 0);
  GLFWwindow* window =
      glfwCreateWindow(options.width, options.height, options.title.c_str(), nullptr, nullptr);
  if (!window) {
    glfwTerminate();
    throw InputError("cannot create an OpenGL 3.0 window (is Mesa's libgl1-mesa-dri installed?)");
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(1);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(window, /*install_callbacks=*/false);
  ImGui_ImplOpenGL3_Init("#version 130");
  glfwSetCharCallback(window, ImGui_ImplGlfw_CharCallback);

  const CameraModel& camera = task.rig().left;
  GLuint texture = 0;
  glGenTextures(1, &texture);
  glBindTexture(GL_TEXTURE_2D, texture);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);

  WindowState state;
  {
    int w = 0, h = 0;
    glfwGetFramebufferSize(window, &w, &h);
    state.rect = Layout(w, h, camera.width, camera.height);
  }
  const DeskSessionOptions session_options = session->options();
  TrialThread trial(session, std::move(script));
  state.trial = &trial;
  glfwSetWindowUserPointer(window, &state);
  glfwSetCursorPosCallback(window, OnCursor);
  glfwSetMouseButtonCallback(window, OnButton);
  glfwSetScrollCallback(window, OnScroll);
  glfwSetKeyCallback(window, OnKey);

  std::vector<double> frame_s, latency_s;
  std::deque<std::pair<Clock::time_point, std::uint64_t>> waiting;  // moves not shown yet
  const auto start = Clock::now();
  auto last_frame = start;
  auto deadline = start;
  cv::Mat last_image;
  while (true) {
    glfwPollEvents();
    if (glfwWindowShouldClose(window)) {
      trial.Send({.kind = DeskEvent::Kind::kQuit}, Clock::now());
      glfwSetWindowShouldClose(window, GLFW_FALSE);
    }
    Snapshot s = trial.Take();
    for (const std::string& m : s.messages) std::printf("%s\n", m.c_str());
    std::fflush(stdout);
    for (auto& a : trial.TakeApplied()) waiting.push_back(a);
    if (s.quit) break;

    int w = 0, h = 0;
    glfwGetFramebufferSize(window, &w, &h);
    state.rect = Layout(w, h, camera.width, camera.height);
    const cv::Mat image = RenderArOverlay(task.left().colour, camera, s.view.overlay);
    cv::Mat rgb;
    cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
    glBindTexture(GL_TEXTURE_2D, texture);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB, rgb.cols, rgb.rows, 0, GL_RGB, GL_UNSIGNED_BYTE,
                 rgb.data);

    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ImDrawList* draw = ImGui::GetBackgroundDrawList();
    draw->AddImage(reinterpret_cast<ImTextureID>(static_cast<std::intptr_t>(texture)),
                   ImVec2(state.rect.x, state.rect.y),
                   ImVec2(state.rect.x + state.rect.w, state.rect.y + state.rect.h));
    // The force on the tool: an arrow from its tip, 25 px a newton, in the image plane.
    if (s.view.force_N > 0.01 && s.view.overlay.has_tool) {
      const Eigen::Vector3d tip = s.view.overlay.tool_C;
      const Eigen::Vector2d a = camera.Project(tip);
      const Eigen::Vector2d b = camera.Project(tip + s.view.force_C.normalized() * 0.002);
      if (a.allFinite() && b.allFinite() && (b - a).norm() > 1e-6) {
        const Eigen::Vector2d dir = (b - a).normalized();
        const Eigen::Vector2d end =
            a + dir * (10 + 25 * s.view.force_N) * camera.width / state.rect.w;
        const ImVec2 p0 = state.rect.ToWindow(a), p1 = state.rect.ToWindow(end);
        const ImU32 orange = IM_COL32(255, 140, 20, 255);
        draw->AddLine(p0, p1, orange, 3.0f);
        const Eigen::Vector2d n(-dir.y(), dir.x());
        const Eigen::Vector2d h1 = end - dir * 8 + n * 5, h2 = end - dir * 8 - n * 5;
        draw->AddTriangleFilled(p1, state.rect.ToWindow(h1), state.rect.ToWindow(h2), orange);
      }
    }
    DrawPanel(s, session_options, &trial, w, h);
    ImGui::Render();
    glViewport(0, 0, w, h);
    glClearColor(0.08f, 0.08f, 0.09f, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    if (!options.screenshot_path.empty()) {
      last_image.create(h, w, CV_8UC3);
      glPixelStorei(GL_PACK_ALIGNMENT, 1);
      glReadBuffer(GL_BACK);
      glReadPixels(0, 0, w, h, GL_BGR, GL_UNSIGNED_BYTE, last_image.data);
    }
    glfwSwapBuffers(window);
    const auto shown_at = Clock::now();
    frame_s.push_back(std::chrono::duration<double>(shown_at - last_frame).count());
    last_frame = shown_at;
    while (!waiting.empty() && waiting.front().second <= s.tick) {
      latency_s.push_back(std::chrono::duration<double>(shown_at - waiting.front().first).count());
      waiting.pop_front();
    }
    // At most 60 frames a second; input is taken while waiting (each event is stamped when it
    // reaches the window, so the latency counts the wait for the next frame too).
    deadline += std::chrono::microseconds(16667);
    if (deadline < shown_at) deadline = shown_at;
    for (auto now = Clock::now(); now < deadline; now = Clock::now()) {
      glfwWaitEventsTimeout(std::chrono::duration<double>(deadline - now).count());
    }
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (!frame_s.empty()) {
    std::printf(
        "window: %zu frames in %.1f s (%.1f frames/s; frame time p50 %.1f ms, p95 %.1f ms); "
        "input to photon (a mouse move to the first frame that shows it) p50 %.1f ms, p95 %.1f "
        "ms over %zu moves\n",
        frame_s.size(), seconds, static_cast<double>(frame_s.size()) / seconds,
        Percentile(frame_s, 0.5) * 1e3, Percentile(frame_s, 0.95) * 1e3,
        Percentile(latency_s, 0.5) * 1e3, Percentile(latency_s, 0.95) * 1e3, latency_s.size());
  }
  for (const std::string& m : trial.Take().messages) std::printf("%s\n", m.c_str());
  if (!options.screenshot_path.empty() && !last_image.empty()) {
    cv::Mat flipped;
    cv::flip(last_image, flipped, 0);
    WritePng(options.screenshot_path, flipped);
    std::printf("screenshot: %s\n", options.screenshot_path.c_str());
  }
  glDeleteTextures(1, &texture);
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
}

}  // namespace keepout::apps
