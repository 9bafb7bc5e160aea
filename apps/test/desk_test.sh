#!/bin/bash
# `keepout interactive`, as a person uses it.
#   desk_test.sh headless KEEPOUT IMAGE_STATS [SANITIZER]
#     An input script replayed without a window: the cut's row, the errors that name the problem.
#   desk_test.sh window KEEPOUT IMAGE_STATS [SANITIZER]
#     A real window under Xvfb driven by real X input (xdotool): the window and its title, pointer
#     mode, a lasso drawn with the left button, the area armed, the cut round the tumour, the
#     trial's row, screenshots checked for what they show, and the recorded input replayed
#     headless to the same row. Skips (77) without Xvfb, xdotool or ImageMagick's import, and
#     under a sanitizer (Mesa's software renderer is not instrumented).
# Every wait is for something the program says or shows, with a generous timeout: nothing here
# depends on how fast the machine is.
set -euo pipefail
mode=$1
keepout=$2
stats=$3
sanitizer=${4:-}
dir=$(mktemp -d)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$dir"/*.log; do [[ -f $f ]] && { echo "--- $f"; tail -20 "$f"; }; done
  exit 1
}

# The built-in scene's tumour, as the endoscope sees it: centred at (319.5, 239.5) px, its edge
# about 82 px out (9.3-9.6 mm at 8.75 px/mm). A cut 89 px out keeps 0.3-0.9 mm from it, and clear
# of the artery below (1.5 mm from the edge) by the tool's radius.
circle() {  # circle STEP_DEGREES: x y per line, from the top, once round and a little more
  awk -v step="$1" 'BEGIN { pi = atan2(0, -1); for (d = 0; d <= 370; d += step) {
    a = pi / 2 + d * pi / 180; printf "%.2f %.2f\n", 319.5 + 89 * cos(a), 239.5 - 89 * sin(a) } }'
}

row_of() {  # the last row of a trials CSV, without the participant's label
  tail -1 "$1"
}

if [[ $mode == headless ]]; then
  # An unconstrained cut, scripted: to the top of the circle, the button held, round it at 50 px/s.
  {
    echo "# keepout desk input 1"
    echo "0.1 move 319.5 150.5"
    echo "0.6 button down"
    circle 1 | awk 'BEGIN { t = 0.8 } { printf "%.3f move %s %s\n", t, $1, $2; t += 0.03 }'
  } > "$dir/cut.txt"
  "$keepout" interactive --headless --input-script "$dir/cut.txt" --extra-seconds 2 \
    --participant 5 --modality unconstrained --record "$dir/trials.csv" \
    --screenshot "$dir/view.png" > "$dir/headless.log" 2>&1 || fail "the headless replay failed"
  grep -q "^unconstrained trial, repetition 1: 5: collisions 0 (0.00 s), healthy tissue removed" \
    "$dir/headless.log" || fail "no row for the scripted cut"
  grep -q "replayed .* trial finished" "$dir/headless.log" || fail "the cut did not finish"
  row=$(row_of "$dir/trials.csv")
  [[ $row == unconstrained,5,1,0,0,*,true,person,0 ]] || fail "row: $row"
  healthy=$(echo "$row" | cut -d, -f6)
  awk -v h="$healthy" 'BEGIN { exit !(h > 5 && h < 60) }' || fail "healthy tissue removed: $healthy"
  [[ $(head -c 8 "$dir/view.png" | od -An -c | tr -d ' ') == *PNG* ]] || fail "no PNG view"
  read -r _ green _ yellow _ blue _ < <("$stats" "$dir/view.png" 0 0 640 480)
  (( blue > 2000 )) || fail "the view shows no cut (blue $blue)"
  echo "headless: $(grep '^unconstrained trial' "$dir/headless.log")"

  # The desk's protocol is the one `keepout protocol` prints for the console (the same seed, the
  # same order).
  "$keepout" interactive --headless --protocol --seed 7 --participant 3 --input-script "$dir/cut.txt" \
    > "$dir/protocol.log" 2>&1 || fail "the headless protocol failed: $(cat "$dir/protocol.log")"
  desk_order=$(grep -o "then .* (seed 7)" "$dir/protocol.log" | sed 's/^then //; s/ (seed 7)$//')
  console_order=$("$keepout" protocol --participant 3 --seed 7 | head -1 | sed 's/.*then //')
  [[ -n $desk_order && $desk_order == "$console_order" ]] ||
    fail "the desk's order '$desk_order' is not the console's '$console_order'"

  # Bad input names the problem, and writes nothing.
  printf '0 move 1 2\n0.5 jump\n' > "$dir/bad.txt"
  if "$keepout" interactive --headless --input-script "$dir/bad.txt" --record "$dir/bad.csv" \
      > "$dir/bad.log" 2>&1; then fail "a bad script was accepted"; fi
  grep -q "bad.txt: line 2: unknown event 'jump'" "$dir/bad.log" || fail "bad script: $(cat "$dir/bad.log")"
  [[ ! -e $dir/bad.csv ]] || fail "a bad script wrote a CSV"
  if "$keepout" interactive --headless > "$dir/noscript.log" 2>&1; then fail "no script accepted"; fi
  grep -q "give --input-script FILE" "$dir/noscript.log" || fail "$(cat "$dir/noscript.log")"
  if "$keepout" interactive --headless --input-script "$dir/cut.txt" --modality sideways \
      > "$dir/modality.log" 2>&1; then fail "a bad modality was accepted"; fi
  grep -q "expected constrained or unconstrained, got 'sideways'" "$dir/modality.log" ||
    fail "$(cat "$dir/modality.log")"
  echo "PASS: keepout interactive --headless"
  exit 0
fi

[[ $mode == window ]] || { echo "usage: $0 headless|window KEEPOUT IMAGE_STATS [SANITIZER]"; exit 2; }
if [[ -n $sanitizer ]]; then
  echo "SKIP: the window test runs in the plain build (Mesa is not built with $sanitizer)"
  exit 77
fi
for tool in Xvfb xdotool import; do
  command -v "$tool" > /dev/null || { echo "SKIP: $tool is missing (scripts/install-deps.sh dev)"; exit 77; }
done

# A private X server on a free display.
display=""
for n in $(seq 90 140); do
  [[ -e /tmp/.X$n-lock || -e /tmp/.X11-unix/X$n ]] && continue
  Xvfb ":$n" -screen 0 1600x900x24 -nolisten tcp > "$dir/xvfb.log" 2>&1 &
  pids+=($!)
  for _ in $(seq 100); do [[ -e /tmp/.X11-unix/X$n ]] && break; sleep 0.1; done
  if [[ -e /tmp/.X11-unix/X$n ]]; then display=":$n"; break; fi
done
[[ -n $display ]] || fail "no Xvfb display could be started"
export DISPLAY=$display LIBGL_ALWAYS_SOFTWARE=1

wait_for() {  # wait_for PATTERN SECONDS: a line the program prints
  for _ in $(seq $(( $2 * 10 ))); do
    grep -q -- "$1" "$dir/desk.log" && return 0
    kill -0 "$desk" 2>/dev/null || fail "keepout interactive ended while waiting for '$1'"
    sleep 0.1
  done
  fail "timed out waiting for '$1'"
}

"$keepout" interactive --participant 1 --modality constrained --time-limit 300 \
  --record "$dir/trials.csv" --record-input "$dir/input.txt" --screenshot "$dir/window.png" \
  > "$dir/desk.log" 2>&1 &
desk=$!
pids+=($desk)
window=$(timeout 120 xdotool search --sync --name '^keepout$' | head -1) || fail "no window titled keepout"
geometry=$(xdotool getwindowgeometry "$window" | awk '/Geometry/ { print $2 }')
[[ $geometry == 1280x720 ]] || fail "window geometry $geometry, not 1280x720"
wait_for "^state: idle: no safety area" 60

# The endoscope image fills the 940 px left of the 340 px panel, 4:3, centred: image pixel
# (u, v) is window pixel ((u + 0.5) * 940 / 640, 7.5 + (v + 0.5) * 705 / 480).
to_window() { awk -v u="$1" -v v="$2" 'BEGIN { printf "%d %d", (u + 0.5) * 940 / 640 + 0.5, 7.5 + (v + 0.5) * 705 / 480 + 0.5 }'; }
move() { xdotool mousemove --window "$window" $(to_window "$1" "$2"); }
shot() { import -window "$window" "$dir/$1.png"; }
view_stats() { "$stats" "$dir/$1.png" 0 0 940 720; }

shot idle
read -r _ green0 _ yellow0 _ blue0 _ red0 _ dark0 _ _ < <(view_stats idle)
read -r _ _ _ _ _ _ _ _ _ panel_dark _ _ < <("$stats" "$dir/idle.png" 940 0 340 720)
(( red0 > 200000 )) || fail "the scene is not in the window (tissue-red pixels: $red0)"
(( panel_dark > 100000 )) || fail "the side panel is not there (dark pixels: $panel_dark)"
(( green0 == 0 )) || fail "a safety area shows before one was drawn (green $green0)"

# Pointer mode, then a lasso round the artery below the tumour, drawn with the left button held.
move 260 338
sleep 0.3
xdotool key --window "$window" p
wait_for "^state: drawing: pointer mode" 60
xdotool mousedown --window "$window" 1
for corner in "380 338" "380 362" "260 362" "260 338"; do
  sleep 0.2
  move $corner
done
sleep 0.3
xdotool mouseup --window "$window" 1
wait_for "^state: armed: safety area armed" 60
sleep 0.5
shot armed
read -r _ green1 _ yellow1 _ _ < <(view_stats armed)
(( green1 > 1000 )) || fail "the armed area is not shown green (green $green1)"
(( yellow1 > yellow0 + 200 )) || fail "the drawn outline is not shown (yellow $yellow0 -> $yellow1)"

# The cut: down on the kidney at the top of the circle, round the tumour, the button held.
set -- $(circle 2 | head -1)
move "$1" "$2"
sleep 0.5
xdotool mousedown --window "$window" 1
sleep 0.3
while read -r u v; do
  move "$u" "$v"
  sleep 0.03
done < <(circle 2)
sleep 0.3
xdotool mouseup --window "$window" 1
wait_for "^constrained trial, repetition 1: 1: collisions" 120
sleep 0.5
shot cut
read -r _ _ _ _ _ blue2 _ < <(view_stats cut)
(( blue2 > 2000 )) || fail "the cut is not shown (blue $blue2)"
if [[ -n ${KEEPOUT_DESK_SCREENSHOT:-} ]]; then  # make desk-screenshot: the README's picture
  convert "$dir/cut.png" -quality 85 "$KEEPOUT_DESK_SCREENSHOT"
  echo "wrote $KEEPOUT_DESK_SCREENSHOT"
fi
xdotool key --window "$window" Escape
for _ in $(seq 600); do kill -0 "$desk" 2>/dev/null || break; sleep 0.1; done
kill -0 "$desk" 2>/dev/null && fail "Esc did not end keepout interactive"
wait "$desk" || fail "keepout interactive exited with an error"

row=$(row_of "$dir/trials.csv")
[[ $row == constrained,1,1,*,true,person,0 ]] || fail "row: $row"
[[ $(head -c 8 "$dir/window.png" | od -An -c | tr -d ' ') == *PNG* ]] || fail "no window screenshot"
grep -q "^input recorded to" "$dir/desk.log" || fail "the input was not recorded"
grep "^window:" "$dir/desk.log" || fail "no frame rate line"

# The recorded session replayed without a window: the same trial, the same row.
"$keepout" interactive --headless --input-script "$dir/input.txt" --participant 1 \
  --modality constrained --time-limit 300 --record "$dir/replayed.csv" > "$dir/replay.log" 2>&1 ||
  fail "the replay failed"
replayed=$(row_of "$dir/replayed.csv")
[[ $replayed == "$row" ]] || fail "the replay's row differs: $replayed vs $row"
echo "window: $(grep '^constrained trial' "$dir/desk.log")"
echo "PASS: keepout interactive in a window under Xvfb (replayed to the same row)"
