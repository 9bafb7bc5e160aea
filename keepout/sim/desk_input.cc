#include "keepout/sim/desk_input.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <utility>

#include "keepout/common/error.h"

namespace keepout {
namespace {

constexpr std::size_t kMaxFileBytes = 64u << 20;

std::vector<std::string_view> Words(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
  return words;
}

bool ToDouble(std::string_view word, double* value) {
  const auto [end, error] = std::from_chars(word.data(), word.data() + word.size(), *value);
  return error == std::errc() && end == word.data() + word.size() && std::isfinite(*value);
}

bool ToInt(std::string_view word, int* value) {
  const auto [end, error] = std::from_chars(word.data(), word.data() + word.size(), *value);
  return error == std::errc() && end == word.data() + word.size();
}

}  // namespace

std::vector<DeskEvent> ParseDeskInput(std::string_view text, const std::string& source) {
  std::vector<DeskEvent> events;
  std::size_t line_no = 0, begin = 0;
  double last_t = 0;
  while (begin <= text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(begin, end - begin);
    begin = end + 1;
    ++line_no;
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos) {
      line = line.substr(0, hash);
    }
    const std::vector<std::string_view> w = Words(line);
    if (w.empty()) continue;
    auto fail = [&](const std::string& what) -> std::vector<DeskEvent> {
      throw InputError(source + ": line " + std::to_string(line_no) + ": " + what);
    };
    DeskEvent e;
    if (!ToDouble(w[0], &e.t_s) || e.t_s < 0) {
      fail("expected a time in seconds (a finite number, not negative) first, got '" +
           std::string(w[0].substr(0, 40)) + "'");
    }
    if (e.t_s < last_t)
      fail("times must not decrease (" + std::string(w[0]) + " after an event later)");
    last_t = e.t_s;
    if (w.size() < 2) fail("expected an event after the time (move, button, wheel, clutch, key)");
    const std::string_view kind = w[1];
    auto want = [&](std::size_t n, const char* usage) {
      if (w.size() != n) fail(std::string("expected '") + usage + "'");
    };
    auto up_down = [&](const char* usage) {
      want(3, usage);
      if (w[2] == "down") return true;
      if (w[2] == "up") return false;
      fail(std::string("expected '") + usage + "'");
      return false;
    };
    if (kind == "move") {
      want(4, "T move X Y");
      e.kind = DeskEvent::Kind::kMove;
      if (!ToDouble(w[2], &e.px.x()) || !ToDouble(w[3], &e.px.y()) || std::abs(e.px.x()) > 1e5 ||
          std::abs(e.px.y()) > 1e5) {
        fail("move: expected two finite pixel coordinates within ±100000");
      }
    } else if (kind == "button") {
      e.kind = DeskEvent::Kind::kButton;
      e.down = up_down("T button down|up");
    } else if (kind == "clutch") {
      e.kind = DeskEvent::Kind::kClutch;
      e.down = up_down("T clutch down|up");
    } else if (kind == "wheel") {
      want(3, "T wheel NOTCHES");
      e.kind = DeskEvent::Kind::kWheel;
      if (!ToInt(w[2], &e.notches) || std::abs(e.notches) > 1000) {
        fail("wheel: expected a whole number of notches within ±1000");
      }
    } else if (kind == "key") {
      want(3, "T key p|c|r|esc");
      if (w[2] == "p") {
        e.kind = DeskEvent::Kind::kPointer;
      } else if (w[2] == "c") {
        e.kind = DeskEvent::Kind::kClear;
      } else if (w[2] == "r") {
        e.kind = DeskEvent::Kind::kRestart;
      } else if (w[2] == "esc") {
        e.kind = DeskEvent::Kind::kQuit;
      } else {
        fail("key: expected p, c, r or esc, got '" + std::string(w[2].substr(0, 40)) + "'");
      }
    } else {
      fail("unknown event '" + std::string(kind.substr(0, 40)) +
           "' (move, button, wheel, clutch, key)");
    }
    events.push_back(e);
  }
  return events;
}

std::vector<DeskEvent> ReadDeskInput(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw InputError(path + ": cannot open the input script");
  std::string text(kMaxFileBytes + 1, '\0');
  file.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(file.gcount()));
  if (text.size() > kMaxFileBytes) throw InputError(path + ": larger than 64 MiB");
  return ParseDeskInput(text, path);
}

namespace {

// An event without numbers as the format writes it.
const char* EventWords(const DeskEvent& e) {
  switch (e.kind) {
    case DeskEvent::Kind::kButton:
      return e.down ? "button down" : "button up";
    case DeskEvent::Kind::kClutch:
      return e.down ? "clutch down" : "clutch up";
    case DeskEvent::Kind::kPointer:
      return "key p";
    case DeskEvent::Kind::kClear:
      return "key c";
    case DeskEvent::Kind::kRestart:
      return "key r";
    case DeskEvent::Kind::kQuit:
      return "key esc";
    case DeskEvent::Kind::kMove:
    case DeskEvent::Kind::kWheel:
      break;
  }
  return "";
}

}  // namespace

std::string FormatDeskInput(const std::vector<DeskEvent>& events) {
  std::string out = "# keepout desk input 1: seconds, event (pixels of the endoscope image)\n";
  char line[128];
  for (const DeskEvent& e : events) {
    // Times and pixels as %.17g: they read back exactly, so a recording replays to the same
    // trial.
    int n = 0;
    switch (e.kind) {
      case DeskEvent::Kind::kMove:
        n = std::snprintf(line, sizeof line, "%.17g move %.17g %.17g\n", e.t_s, e.px.x(), e.px.y());
        break;
      case DeskEvent::Kind::kWheel:
        n = std::snprintf(line, sizeof line, "%.17g wheel %d\n", e.t_s, e.notches);
        break;
      default:
        n = std::snprintf(line, sizeof line, "%.17g %s\n", e.t_s, EventWords(e));
        break;
    }
    out.append(line, static_cast<std::size_t>(n));
  }
  return out;
}

bool ApplyDeskEvent(const DeskEvent& e, DeskControls* controls, DeskTrial* trial) {
  switch (e.kind) {
    case DeskEvent::Kind::kMove:
      controls->cursor_px = e.px;
      return false;
    case DeskEvent::Kind::kButton:
      controls->button = e.down;
      return false;
    case DeskEvent::Kind::kClutch:
      controls->clutch = e.down;
      return false;
    case DeskEvent::Kind::kWheel:
      controls->wheel_notches = std::clamp(controls->wheel_notches + e.notches, -1000, 1000);
      return false;
    case DeskEvent::Kind::kPointer:
      if (trial) trial->Press(DeskKey::kPointer);
      return false;
    case DeskEvent::Kind::kClear:
      if (trial) trial->Press(DeskKey::kClear);
      return false;
    case DeskEvent::Kind::kRestart:
    case DeskEvent::Kind::kQuit:
      return true;
  }
  return false;
}

std::optional<DeskEvent::Kind> DeskInputPlayer::PlayUntil(double t, DeskControls* controls,
                                                          DeskTrial* trial) {
  for (; next_ < events_.size() && events_[next_].t_s <= t; ++next_) {
    const DeskEvent& e = events_[next_];
    if (ApplyDeskEvent(e, controls, trial)) {
      ++next_;
      return e.kind;
    }
  }
  return std::nullopt;
}

}  // namespace keepout
