#!/usr/bin/env bash
# The `keepout` command's contract (issue: foundation): outputs, the --json line, and errors as one
# line on stderr with exit status 2 and no output file left behind.
#   cli_test.sh KEEPOUT_BINARY [SHARED_DATA_DIR] [BOARD_VIEWS_BINARY] [SANITIZER]
set -u
keepout=$1
data=${2:-}
board_views=${3:-}
sanitizer=${4:-}
# Simulated seconds per trial for the demo and study runs: under a sanitizer (5-10x slower) the
# same checks run on shorter trials; the plain build runs the long ones.
if [ -n "$sanitizer" ]; then demo_s=5 study_s=10 ablation_s=4; else demo_s=15 study_s=60 ablation_s=10; fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
passed=0
failed=0
pass() { passed=$((passed + 1)); }
fail() { echo "FAIL: $*"; failed=$((failed + 1)); }

# An error: exit 2, exactly one line on stderr, and the named output file absent.
expect_error() {
  local what=$1 out=$2 words=$3
  shift 3
  "$keepout" "$@" >"$work/stdout" 2>"$work/stderr"
  local status=$?
  local lines
  lines=$(wc -l <"$work/stderr")
  if [ "$status" -ne 2 ]; then fail "$what: exit $status, expected 2"; return; fi
  if [ "$lines" -ne 1 ]; then fail "$what: $lines stderr lines: $(cat "$work/stderr")"; return; fi
  if ! grep -q -- "$words" "$work/stderr"; then fail "$what: stderr lacks '$words': $(cat "$work/stderr")"; return; fi
  if [ -e "$out" ]; then fail "$what: left $out behind"; return; fi
  if ls "$work"/*.tmp-* >/dev/null 2>&1; then fail "$what: left a temporary file"; return; fi
  pass
}

"$keepout" --help | grep -q "select" && "$keepout" --help | grep -q "demo" && "$keepout" --help | grep -q "bench" \
  && "$keepout" --help | grep -q "study" && "$keepout" --help | grep -q "analyze" && "$keepout" --help | grep -q "pipeline" \
  && pass || fail "--help does not list the subcommands"

# The pipeline tour writes its scene, and its outputs feed `select`.
if "$keepout" pipeline --out "$work/pipeline" >"$work/pipeline.log" 2>&1; then pass; else fail "pipeline: $(cat "$work/pipeline.log")"; fi
for f in selection.png selected.ply selected_mesh.ply selected_poisson.ply probe_points.csv probe_mesh.csv probe_poisson.csv cloud.pcd camera.yaml lasso.json; do
  [ -s "$work/pipeline/$f" ] && pass || fail "pipeline did not write $f"
done
grep -q "answers identical" "$work/pipeline.log" && pass || fail "pipeline: keepout and PNPOLY did not agree"

d=$work/pipeline
json=$("$keepout" select --cloud "$d/cloud.pcd" --camera "$d/camera.yaml" --lasso "$d/lasso.json" --out "$work/sel.txt" --json)
if [[ "$json" =~ ^\{\"points\":\ ([0-9]+),\ \"valid\":\ ([0-9]+),\ \"selected\":\ ([0-9]+),\ \"select_ms\":\ ([0-9.]+)\}$ ]]; then
  pass
  points=${BASH_REMATCH[1]} valid=${BASH_REMATCH[2]} selected=${BASH_REMATCH[3]}
  [ "$points" -eq 307200 ] && pass || fail "points $points, expected 307200"
  [ "$valid" -le "$points" ] && [ "$selected" -le "$valid" ] && [ "$selected" -gt 0 ] && pass || fail "counts $json"
  [ "$(wc -l <"$work/sel.txt")" -eq "$selected" ] && pass || fail "sel.txt has not $selected lines"
  sort -n -c "$work/sel.txt" 2>/dev/null && [ "$(sort -n -u "$work/sel.txt" | wc -l)" -eq "$selected" ] \
    && pass || fail "indices are not ascending and unique"
  # The demo's own selection (selected.ply) has the same number of points.
  grep -a -q "element vertex $selected" "$d/selected.ply" && pass || fail "pipeline selected.ply disagrees"
else
  fail "--json line is '$json'"
fi

# Points out as PLY; the projected path (--project) on an organised cloud gives the same count
# here, as the cloud was rendered from this camera (up to points on the lasso's edges).
"$keepout" select --cloud "$d/cloud.pcd" --camera "$d/camera.yaml" --lasso "$d/lasso.json" --out "$work/sel.ply" >/dev/null \
  && head -c 400 "$work/sel.ply" | grep -a -q "element vertex" && pass || fail "select --out .ply"
pj=$("$keepout" select --cloud "$d/cloud.pcd" --camera "$d/camera.yaml" --lasso "$d/lasso.json" --out "$work/p.txt" --project --json)
p_sel=$(echo "$pj" | sed -E 's/.*"selected": ([0-9]+).*/\1/')
diff=$((p_sel - ${selected:-0}))
[ "${diff#-}" -le 20 ] && pass || fail "--project selected $p_sel vs $selected"

# The keep-out solid from a lasso (force and closest): a plane at z = 0.1 m seen by a 64x48
# camera (f = 60 px), a square lasso over pixel columns and rows 16-48 x 8-40. Its left wall is
# the plane through the camera centre and column 16 (pixel centres at the outline: 16.5 after
# selection), so closed forms give the answers.
pc=$work/plane
mkdir -p "$pc"
sed -e 's/image_width: 640/image_width: 64/' -e 's/image_height: 480/image_height: 48/' \
    -e 's/data: \[560, 0, 319.5, 0, 560, 239.5, 0, 0, 1\]/data: [60, 0, 31.5, 0, 60, 23.5, 0, 0, 1]/' \
    -e 's/data: \[560, 0, 319.5, 0, 0, 560, 239.5, 0, 0, 0, 1, 0\]/data: [60, 0, 31.5, 0, 0, 60, 23.5, 0, 0, 0, 1, 0]/' \
    "$d/camera.yaml" >"$pc/camera.yaml"
{ printf 'VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 64\nHEIGHT 48\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3072\nDATA ascii\n'
  awk 'BEGIN { for (r = 0; r < 48; r++) for (c = 0; c < 64; c++) printf "%.9g %.9g 0.1\n", (c - 31.5) / 60 * 0.1, (r - 23.5) / 60 * 0.1 }'
} >"$pc/cloud.pcd"
echo '{"vertices": [[16, 8], [48, 8], [48, 40], [16, 40]]}' >"$pc/lasso.json"
# Queries: 2 mm straight behind the centre; 1 mm in front of it; the tool 0.3 mm deep and 0.5 mm
# inside the left wall (nearest: the top, 0.3 mm).
printf '0,0,0.102\n0,0,0.099\n%s,0,0.1003\n' "$(awk 'BEGIN { printf "%.9g", (16.5 - 31.5) / 60 * 0.1003 + 0.0005 }')" >"$pc/q.csv"
if "$keepout" closest --cloud "$pc/cloud.pcd" --camera "$pc/camera.yaml" --lasso "$pc/lasso.json" \
     --queries "$pc/q.csv" --out "$pc/c.csv" >"$work/closest_solid.log" 2>&1; then pass
else fail "closest on the solid: $(cat "$work/closest_solid.log")"; fi
awk -F, 'NR == 1 { ok = ($4 + 0.002 < 1e-6 && $4 + 0.002 > -1e-6 && $7 < -0.999999) }
         NR == 2 { ok = ok && ($4 - 0.001 < 1e-6 && $4 - 0.001 > -1e-6 && $7 < -0.999999) }
         NR == 3 { ok = ok && ($4 < 0 && $4 > -0.00031 && $7 < -0.99) }
         END { exit !(ok && NR == 3) }' "$pc/c.csv" && pass || fail "closest on the solid: $(cat "$pc/c.csv")"
# The grid and Poisson surfaces, closed the same way, agree with the points' solid on the plane
# for the two queries over its middle (2 mm inside, 1 mm outside).
# (Poisson's default 2 s budget ran out under ThreadSanitizer on a loaded machine: 60 s here.)
for m in grid poisson; do
  if "$keepout" closest --cloud "$pc/cloud.pcd" --camera "$pc/camera.yaml" --lasso "$pc/lasso.json" \
       --surface $m --budget-ms 60000 --queries "$pc/q.csv" --out "$pc/c_$m.csv" >"$work/closest_$m.log" 2>&1; then pass
  else fail "closest --surface $m: $(cat "$work/closest_$m.log")"; fi
  paste -d, <(head -2 "$pc/c.csv") <(head -2 "$pc/c_$m.csv") | awk -F, '
    { for (k = 1; k <= 7; k++) { e = $k - $(k + 7); if (e > 2e-5 || e < -2e-5) bad = 1 } }
    END { exit bad }' && pass || fail "closest --surface $m disagrees: $(cat "$pc/c_$m.csv")"
done
# --budget-ms reaches the Poisson surface: a microsecond is always too little.
expect_error "closest poisson: time budget" "$pc/c_hurried.csv" "time budget" \
  closest --cloud "$pc/cloud.pcd" --camera "$pc/camera.yaml" --lasso "$pc/lasso.json" \
  --surface poisson --budget-ms 0.001 --queries "$pc/q.csv" --out "$pc/c_hurried.csv"
# --pixel-step 2 takes every other pixel: on the plane the same answers over its middle.
if "$keepout" closest --cloud "$pc/cloud.pcd" --camera "$pc/camera.yaml" --lasso "$pc/lasso.json" \
     --pixel-step 2 --queries "$pc/q.csv" --out "$pc/c_step2.csv" >"$work/closest_step2.log" 2>&1; then pass
else fail "closest --pixel-step 2: $(cat "$work/closest_step2.log")"; fi
paste -d, <(head -2 "$pc/c.csv") <(head -2 "$pc/c_step2.csv") | awk -F, '
  { for (k = 1; k <= 7; k++) { e = $k - $(k + 7); if (e > 1e-6 || e < -1e-6) bad = 1 } }
  END { exit bad || NR != 2 }' && pass || fail "closest --pixel-step 2 disagrees: $(cat "$pc/c_step2.csv")"
expect_error "closest: --pixel-step on the grid surface" "$pc/c_step2g.csv" "applies to --surface points" \
  closest --cloud "$pc/cloud.pcd" --camera "$pc/camera.yaml" --lasso "$pc/lasso.json" --surface grid \
  --pixel-step 2 --queries "$pc/q.csv" --out "$pc/c_step2g.csv"
# force: the jaws (10 mm, from the tip along +x towards the wrist) slide in sideways through the
# left wall 0.5 mm below the surface, the tip stopping 1 mm outside the wall, so the wrist end is
# 9 mm past it: pushed back out through the wall at the 4 N cap, sideways (the proxy rests on
# the wall at its top edge, 0.5 mm above the jaws), not lifted by the top.
wall=$(awk 'BEGIN { printf "%.9g", (16.5 - 31.5) / 60 * 0.1005 }')
awk -v w="$wall" 'BEGIN { for (i = 0; i <= 500; i++) { t = i * 0.001; x = w - 0.021 + 0.02 * (i / 400 < 1 ? i / 400 : 1)
                          printf "%.4f,%.9g,0,0.1005,1,0,0\n", t, x } }' >"$pc/traj.csv"
if "$keepout" force --cloud "$pc/cloud.pcd" --camera "$pc/camera.yaml" --lasso "$pc/lasso.json" \
     --trajectory "$pc/traj.csv" --out "$pc/f.csv" >"$work/force_solid.log" 2>&1; then pass
else fail "force on the solid: $(cat "$work/force_solid.log")"; fi
tail -1 "$pc/f.csv" | awk -F, '{ n = sqrt($2 * $2 + $3 * $3 + $4 * $4); exit !(n > 3.999999 && n < 4.000001 && $2 / n < -0.99 && $5 < -0.0085) }' \
  && pass || fail "force on the solid: last row $(tail -1 "$pc/f.csv")"
# The bare tip (--jaw-mm 0) stays outside: no force at all.
"$keepout" force --cloud "$pc/cloud.pcd" --camera "$pc/camera.yaml" --lasso "$pc/lasso.json" \
  --trajectory "$pc/traj.csv" --out "$pc/f0.csv" --jaw-mm 0 >/dev/null 2>&1 \
  && awk -F, '$2 != 0 || $3 != 0 || $4 != 0 { bad = 1 } END { exit bad }' "$pc/f0.csv" \
  && pass || fail "force --jaw-mm 0: the tip alone felt a force"
expect_error "force: both inputs" "$pc/f2.csv" "alternatives" force --volume "$d/selected.ply" \
  --cloud "$pc/cloud.pcd" --camera "$pc/camera.yaml" --lasso "$pc/lasso.json" --trajectory "$pc/traj.csv" --out "$pc/f2.csv"
expect_error "force: part of the solid" "$pc/f3.csv" "all of --cloud, --camera and --lasso" force \
  --cloud "$pc/cloud.pcd" --trajectory "$pc/traj.csv" --out "$pc/f3.csv"
expect_error "closest: no geometry" "$pc/c2.csv" "give --geometry" closest --queries "$pc/q.csv" --out "$pc/c2.csv"

# Errors.
echo '{"vertices": [[1, 1], [5, 5]]}' >"$work/two.json"
expect_error "degenerate lasso" "$work/o1.txt" "2 distinct vertices" \
  select --cloud "$d/cloud.pcd" --camera "$d/camera.yaml" --lasso "$work/two.json" --out "$work/o1.txt"
echo '{"vertices": [[1000, 1000], [1100, 1000], [1050, 1100]]}' >"$work/far.json"
expect_error "lasso outside the image" "$work/o2.txt" "entirely outside" \
  select --cloud "$d/cloud.pcd" --camera "$d/camera.yaml" --lasso "$work/far.json" --out "$work/o2.txt"
sed 's/image_width: 640/image_width: wide/' "$d/camera.yaml" >"$work/badcam.yaml"
expect_error "malformed camera" "$work/o3.txt" "image_width" \
  select --cloud "$d/cloud.pcd" --camera "$work/badcam.yaml" --lasso "$d/lasso.json" --out "$work/o3.txt"
expect_error "unknown output type" "$work/o4.csv" "expected .txt" \
  select --cloud "$d/cloud.pcd" --camera "$d/camera.yaml" --lasso "$d/lasso.json" --out "$work/o4.csv"
printf 'ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\nnan nan nan\nnan 1 2\n' >"$work/nan.ply"
expect_error "all-NaN cloud" "$work/o5.txt" "no valid point" \
  select --cloud "$work/nan.ply" --camera "$d/camera.yaml" --lasso "$d/lasso.json" --out "$work/o5.txt"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n' >"$work/short.ply"
expect_error "truncated cloud" "$work/o6.txt" "truncated" \
  select --cloud "$work/short.ply" --camera "$d/camera.yaml" --lasso "$d/lasso.json" --out "$work/o6.txt"
expect_error "missing argument" "$work/o7.txt" "cloud" \
  select --camera "$d/camera.yaml" --lasso "$d/lasso.json" --out "$work/o7.txt"
expect_error "missing output folder" "$work/nodir/o8.txt" "cannot create" \
  select --cloud "$d/cloud.pcd" --camera "$d/camera.yaml" --lasso "$d/lasso.json" --out "$work/nodir/o8.txt"

# closest: answers that can be worked out by hand, for a point set and for a mesh.
printf 'FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA ascii\n0 0 0.1\n0.01 0 0.1\n0 0.02 0.1\n' >"$work/pts.pcd"
printf '0.009,0,0.1\n 0 , 0.03 , 0.1\nnan,0,0\n' >"$work/q.csv"
if "$keepout" closest --geometry "$work/pts.pcd" --queries "$work/q.csv" --out "$work/c.csv" >/dev/null; then
  awk -F, 'NR==1 && ($1-0.01)^2+$2^2+($3-0.1)^2 < 1e-14 && ($4-0.001)^2 < 1e-14 {ok++}
           NR==2 && $1^2+($2-0.02)^2 < 1e-14 && ($4-0.01)^2 < 1e-14 {ok++}
           NR==3 && $1=="nan" {ok++} END {exit ok==3 ? 0 : 1}' "$work/c.csv" && pass || fail "closest on points: $(cat "$work/c.csv")"
else
  fail "closest on points"
fi
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n' >"$work/tri.ply"
printf '0.25,0.25,2\n2,2,0\n' >"$work/qm.csv"
if "$keepout" closest --geometry "$work/tri.ply" --queries "$work/qm.csv" --out "$work/cm.csv" >/dev/null; then
  awk -F, 'NR==1 && ($1-0.25)^2+($2-0.25)^2+$3^2 < 1e-14 && ($4-2)^2 < 1e-14 {ok++}
           NR==2 && ($1-0.5)^2+($2-0.5)^2+$3^2 < 1e-14 && ($4-sqrt(4.5))^2 < 1e-12 {ok++}
           END {exit ok==2 ? 0 : 1}' "$work/cm.csv" && pass || fail "closest on a mesh: $(cat "$work/cm.csv")"
else
  fail "closest on a mesh"
fi
printf '1,2\n' >"$work/bad.csv"
expect_error "closest: bad query row" "$work/c2.csv" "line 1: expected x,y,z" \
  closest --geometry "$work/pts.pcd" --queries "$work/bad.csv" --out "$work/c2.csv"
expect_error "closest: no finite point" "$work/c3.csv" "no finite point" \
  closest --geometry "$work/nan.ply" --queries "$work/q.csv" --out "$work/c3.csv"

# force: a 100 Hz approach into a flat patch facing the camera (normal -z), 10 mm/s from 5 mm in
# front to 3 mm deep, then a dropped (NaN) pose. Expected at the end: kp 3 mm + kd 10 mm/s = 3.1 N
# along -z; right after the NaN pose: zero.
{
  printf 'ply\nformat ascii 1.0\nelement vertex 1681\nproperty float x\nproperty float y\nproperty float z\nend_header\n'
  awk 'BEGIN { for (r = -20; r <= 20; r++) for (c = -20; c <= 20; c++) printf "%.4f %.4f 0.08\n", c * 0.0005, r * 0.0005 }'
} >"$work/patch.ply"
awk 'BEGIN { for (i = 0; i <= 80; i++) printf "%.2f,0,0,%.6f\n", i * 0.01, 0.075 + 0.0001 * i;
             printf "0.81,nan,0,0.083\n"; printf "0.82,0,0,0.083\n" }' >"$work/traj.csv"
if "$keepout" force --volume "$work/patch.ply" --trajectory "$work/traj.csv" --out "$work/f.csv" >/dev/null; then
  awk -F, '$1 == "0.800000" && ($4 + 3.1)^2 < 1e-4 && $2 == 0 && $3 == 0 && ($5 + 0.003)^2 < 1e-10 {ok++}
           $1 == "0.810000" && $4 == 0 {ok++}
           $1 == "0.100000" && $4 == 0 {ok++}
           END {exit ok == 3 ? 0 : 1}' "$work/f.csv" && pass || fail "force: $(grep -E '^0\.(1|8|81)0000' "$work/f.csv")"
  [ "$(wc -l <"$work/f.csv")" -eq 821 ] && pass || fail "force: $(wc -l <"$work/f.csv") ticks, expected 821"
else
  fail "force"
fi
# The same patch as a mesh (two triangles, 20 mm square) gives the same force.
printf 'ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n-0.01 -0.01 0.08\n0.01 -0.01 0.08\n0.01 0.01 0.08\n-0.01 0.01 0.08\n3 0 1 2\n3 0 2 3\n' >"$work/patch_mesh.ply"
if "$keepout" force --volume "$work/patch_mesh.ply" --trajectory "$work/traj.csv" --out "$work/fm.csv" >"$work/fm.log"; then
  grep -q "2 triangles" "$work/fm.log" && cmp -s "$work/f.csv" "$work/fm.csv" && pass \
    || fail "force on a mesh: $(cat "$work/fm.log"); $(diff "$work/f.csv" "$work/fm.csv" | head -4)"
else
  fail "force on a mesh"
fi
printf '0.0,0,0\n' >"$work/badtraj.csv"
expect_error "force: bad trajectory row" "$work/f2.csv" "expected t,x,y,z" \
  force --volume "$work/patch.ply" --trajectory "$work/badtraj.csv" --out "$work/f2.csv"
expect_error "force: a non-finite camera origin" "$work/f2.csv" "camera origin the normals face must be finite" \
  force --volume "$work/patch.ply" --trajectory "$work/traj.csv" --out "$work/f2.csv" --camera-origin nan,0,0
# A time of -1e300 (its tick count was an out-of-range conversion) and a 10^5 s gap (minutes and
# gigabytes) are errors before anything is reserved.
printf -- '-1e300,0,0,0.07\n0,0,0,0.07\n' >"$work/longtraj.csv"
expect_error "force: a trajectory from -1e300 s" "$work/f2.csv" "at most 3600 s" \
  force --volume "$work/patch.ply" --trajectory "$work/longtraj.csv" --out "$work/f2.csv"
printf '0,0,0,0.07\n100000,0,0,0.07\n' >"$work/longtraj.csv"
expect_error "force: a 10^5 s gap" "$work/f2.csv" "spans 100000 s" \
  force --volume "$work/patch.ply" --trajectory "$work/longtraj.csv" --out "$work/f2.csv"
# A bad setting is named by its option, with the rule and the value.
expect_error "force: bad parameter" "$work/f3.csv" "--kd: must be finite and >= 0, got -1" \
  force --volume "$work/patch.ply" --trajectory "$work/traj.csv" --out "$work/f3.csv" --kd -1
expect_error "force: non-finite stiffness" "$work/f3.csv" "--kp: must be finite and >= 0, got nan" \
  force --volume "$work/patch.ply" --trajectory "$work/traj.csv" --out "$work/f3.csv" --kp nan
expect_error "force: loop rate" "$work/f3.csv" "--rate: must be in \\[10, 20000\\], got 5" \
  force --volume "$work/patch.ply" --trajectory "$work/traj.csv" --out "$work/f3.csv" --rate 5

# A real OpenCV FileStorage calibration (the thesis lab's ECM) is read; the demo cloud is then
# projected into its 720x576 image.
if [ -n "$data" ] && [ -f "$data/atar-kidney/ecml_intrinsics.yaml" ]; then
  echo '{"vertices": [[200, 150], [520, 160], [500, 420], [220, 400]]}' >"$work/box.json"
  "$keepout" select --cloud "$d/cloud.pcd" --camera "$data/atar-kidney/ecml_intrinsics.yaml" \
    --lasso "$work/box.json" --out "$work/atar.txt" >"$work/atar.log" 2>&1 \
    && grep -q "projected" "$work/atar.log" && pass || fail "ATAR camera: $(cat "$work/atar.log")"
else
  echo "skip: shared data absent, ATAR camera not tried"
fi

# stereo and convert-calib: errors need no data; the Hamlyn phantom pair when it is present.
expect_error "stereo: bad output type" "$work/s.xyz" "expected .ply or .pcd" \
  stereo --left "$d/selection.png" --right "$d/selection.png" --calib "$work/none.yaml" --out "$work/s.xyz"
printf 'not a calibration\n' >"$work/bad_rig.yaml"
expect_error "stereo: bad calibration" "$work/s.ply" "bad_rig.yaml" \
  stereo --left "$d/selection.png" --right "$d/selection.png" --calib "$work/bad_rig.yaml" --out "$work/s.ply"
if [ -n "$data" ] && [ -f "$data/hamlyn-heart-phantom/calib.l2r.4x4" ]; then
  h="$data/hamlyn-heart-phantom"
  "$keepout" convert-calib --hamlyn "$h" --width 360 --height 288 --out "$work/hamlyn.yaml" >/dev/null \
    && grep -q "^T:" "$work/hamlyn.yaml" && pass || fail "convert-calib"
  if "$keepout" stereo --left "$h/f7_dynamic_deint_L_0100.png" --right "$h/f7_dynamic_deint_R_0100.png" \
      --calib "$work/hamlyn.yaml" --out "$work/heart.pcd" --disparity "$work/disp.png" \
      --camera-out "$work/rect.yaml" --picture "$work/heart.png" --json >"$work/stereo.json"; then
    grep -qE '^\{"width": 360, "height": 288, "valid": [0-9]+, "stereo_ms": [0-9.]+\}$' "$work/stereo.json" \
      && grep -q "^WIDTH 360" "$work/heart.pcd" && grep -q "^HEIGHT 288" "$work/heart.pcd" \
      && [ -s "$work/disp.png" ] && [ -s "$work/heart.png" ] && grep -q "rectification_matrix" "$work/rect.yaml" \
      && pass || fail "stereo on the Hamlyn pair: $(cat "$work/stereo.json")"
  else
    fail "stereo on the Hamlyn pair"
  fi
  # --half-resolution: the same full-size organised cloud, about as many points with depth.
  if "$keepout" stereo --left "$h/f7_dynamic_deint_L_0100.png" --right "$h/f7_dynamic_deint_R_0100.png" \
      --calib "$work/hamlyn.yaml" --out "$work/heart_half.pcd" --half-resolution --json >"$work/stereo_half.json"; then
    full_valid=$(sed -E 's/.*"valid": ([0-9]+).*/\1/' "$work/stereo.json")
    half_valid=$(sed -E 's/.*"valid": ([0-9]+).*/\1/' "$work/stereo_half.json")
    grep -q '"width": 360, "height": 288' "$work/stereo_half.json" && grep -q "^WIDTH 360" "$work/heart_half.pcd" \
      && [ "$half_valid" -gt $((full_valid * 7 / 10)) ] && [ "$half_valid" -lt $((full_valid * 13 / 10)) ] \
      && pass || fail "stereo --half-resolution: $(cat "$work/stereo_half.json") against $(cat "$work/stereo.json")"
  else
    fail "stereo --half-resolution"
  fi
  # All or none: a --disparity that cannot be written leaves no cloud (it used to).
  expect_error "stereo: an output that cannot be written" "$work/heart2.pcd" "cannot create" \
    stereo --left "$h/f7_dynamic_deint_L_0100.png" --right "$h/f7_dynamic_deint_R_0100.png" \
    --calib "$work/hamlyn.yaml" --out "$work/heart2.pcd" --disparity "$work/no/such/dir/d.png"
  # No depth in range: written, exit 0, and a warning that names the settings.
  if "$keepout" stereo --left "$h/f7_dynamic_deint_L_0100.png" --right "$h/f7_dynamic_deint_R_0100.png" \
      --calib "$work/hamlyn.yaml" --out "$work/heart3.pcd" --min-depth 0.00001 --max-depth 0.0001 \
      --json >"$work/stereo3.json" 2>"$work/stereo3.err"; then
    grep -q '"valid": 0,' "$work/stereo3.json" && grep -q "warning: no pixel has a depth within" "$work/stereo3.err" \
      && grep -q -- "--max-depth" "$work/stereo3.err" && [ -s "$work/heart3.pcd" ] \
      && pass || fail "stereo with no depth in range: $(cat "$work/stereo3.json" "$work/stereo3.err")"
  else
    fail "stereo with no depth in range: $(cat "$work/stereo3.err")"
  fi
  expect_error "stereo: wrong image size" "$work/s2.ply" "calibration is for" \
    stereo --left "$d/selection.png" --right "$d/selection.png" --calib "$work/hamlyn.yaml" --out "$work/s2.ply"
else
  echo "skip: shared data absent, stereo not run on the Hamlyn pair"
fi

# reconstruct: the demo's organised cloud meshed along its grid; a selection put back on the
# camera's grid first; then the mesh is a safety volume for `force`.
json=$("$keepout" reconstruct --cloud "$d/cloud.pcd" --out "$work/tissue.ply" --json)
echo "$json" | grep -qE '^\{"points": [0-9]+, "vertices": [0-9]+, "faces": [0-9]+, "reconstruct_ms": [0-9.]+\}$' \
  && [ -s "$work/tissue.ply" ] && pass || fail "reconstruct --json: $json"
"$keepout" select --cloud "$d/cloud.pcd" --camera "$d/camera.yaml" --lasso "$d/lasso.json" --out "$work/region.ply" >/dev/null
"$keepout" reconstruct --cloud "$work/region.ply" --camera "$d/camera.yaml" --out "$work/region.stl" >/dev/null \
  && [ -s "$work/region.stl" ] && pass || fail "reconstruct a selection with --camera"
expect_error "reconstruct: unorganised without a camera" "$work/r2.ply" "organised" \
  reconstruct --cloud "$work/region.ply" --out "$work/r2.ply"
# poisson: the selection (unorganised, normals estimated towards the camera) to a trimmed mesh
# whose vertices all lie within --trim-mm of the points; the mesh is a safety volume.
# (--budget-ms: the sanitizer builds run 10x slower; the budget itself is checked below.)
json=$("$keepout" reconstruct --cloud "$work/region.ply" --method poisson --budget-ms 60000 --out "$work/region_poisson.ply" --json)
echo "$json" | grep -qE '^\{"points": [0-9]+, "vertices": [0-9]+, "faces": [0-9]+, "reconstruct_ms": [0-9.]+\}$' \
  && [ -s "$work/region_poisson.ply" ] && pass || fail "reconstruct --method poisson --json: $json"
# The flat patch of `force` above, meshed by Poisson: the same forces along the same approach.
"$keepout" reconstruct --cloud "$work/patch.ply" --method poisson --trim-mm 1 --budget-ms 60000 --out "$work/patch_poisson.ply" >/dev/null \
  && "$keepout" force --volume "$work/patch_poisson.ply" --trajectory "$work/traj.csv" --out "$work/fp.csv" >/dev/null \
  && awk -F, '$1 == "0.800000" && ($4 + 3.1)^2 < 1e-4 && $2^2 < 1e-4 && $3^2 < 1e-4 {ok++}
              $1 == "0.810000" && $4 == 0 {ok++}
              END {exit ok == 2 ? 0 : 1}' "$work/fp.csv" && pass \
  || fail "force on a Poisson mesh: $(grep -E '^0\.(8|81)0000' "$work/fp.csv" 2>/dev/null)"
printf 'ply\nformat ascii 1.0\nelement vertex 10\nproperty float x\nproperty float y\nproperty float z\nend_header\n' >"$work/few.ply"
awk 'BEGIN { for (i = 0; i < 10; i++) printf "%.4f 0.001 0.08\n", i * 0.001 }' >>"$work/few.ply"
expect_error "reconstruct poisson: too few points" "$work/r3.ply" "at least 20" \
  reconstruct --cloud "$work/few.ply" --method poisson --out "$work/r3.ply"
expect_error "reconstruct poisson: depth" "$work/r4.ply" "depth 12" \
  reconstruct --cloud "$work/region.ply" --method poisson --depth 12 --out "$work/r4.ply"
expect_error "reconstruct poisson: time budget" "$work/r5.ply" "time budget" \
  reconstruct --cloud "$work/region.ply" --method poisson --budget-ms 0.001 --out "$work/r5.ply"
# The read limits: a cloud above --max-points is refused before it is read, naming the option.
expect_error "reconstruct: above --max-points" "$work/r7.ply" "keepout reads at most 100 (--max-points raises the limit)" \
  --max-points 100 reconstruct --cloud "$d/cloud.pcd" --out "$work/r7.ply"
expect_error "demo: a kidney above --max-faces" "$work/r8" "(--max-faces raises the limit)" \
  --max-faces 10 demo --kidney "$d/selected_mesh.ply" --out "$work/r8"
expect_error "reconstruct: unknown method" "$work/r6.ply" "method" \
  reconstruct --cloud "$work/region.ply" --method marching --out "$work/r6.ply"

# calibrate: board views rendered with fx 600, fy 604 and a 5 mm baseline come back within 1 %.
board="9,7,0.003,0.0022,DICT_4X4_50"
"$keepout" board --board "$board" --out "$work/board.png" >/dev/null && [ -s "$work/board.png" ] \
  && pass || fail "board"
expect_error "calibrate: bad board" "$work/cal.yaml" "SX,SY" \
  calibrate --images "$work" --board "9,7,0.003" --out "$work/cal.yaml"
mkdir -p "$work/empty"
expect_error "calibrate: no images" "$work/cal.yaml" "no images" \
  calibrate --images "$work/empty" --board "$board" --out "$work/cal.yaml"
# A truncated PNG and one with a corrupted byte: one line that names the file and the fault, not
# libpng's own line first.
mkdir -p "$work/truncated" "$work/corrupted"
head -c 300 "$work/board.png" >"$work/truncated/view.png"
expect_error "calibrate: truncated PNG" "$work/cal.yaml" "view.png: truncated PNG" \
  calibrate --images "$work/truncated" --board "$board" --out "$work/cal.yaml"
cp "$work/board.png" "$work/corrupted/view.png"
python3 -c 'import sys; b = bytearray(open(sys.argv[1], "rb").read()); b[200] ^= 0x5a; open(sys.argv[1], "wb").write(b)' \
  "$work/corrupted/view.png"
expect_error "calibrate: corrupted PNG" "$work/cal.yaml" "view.png: corrupted PNG" \
  calibrate --images "$work/corrupted" --board "$board" --out "$work/cal.yaml"
if [ -n "$board_views" ]; then
  "$board_views" "$work/views" && "$board_views" "$work/pairs" --stereo
  if "$keepout" calibrate --images "$work/views" --board "$board" --out "$work/cal.yaml" >"$work/cal.log"; then
    awk '/^camera_matrix:/ {m = 1} m && /data:/ {gsub(/[][,]/, " "); fx = $2; fy = $6; m = 0}
         END {exit (fx - 600)^2 < 36 && (fy - 604)^2 < 36.5 ? 0 : 1}' "$work/cal.yaml" \
      && grep -q "reprojection error" "$work/cal.log" && pass || fail "calibrate: $(cat "$work/cal.log")"
  else
    fail "calibrate"
  fi
  if "$keepout" calibrate --images "$work/pairs" --board "$board" --out "$work/rig.yaml" --stereo >"$work/rig.log"; then
    [ -s "$work/rig_left.yaml" ] && [ -s "$work/rig_right.yaml" ] \
      && grep -qE "baseline 4\.9[5-9]|baseline 5\.0[0-5]" "$work/rig.log" && pass \
      || fail "calibrate --stereo: $(cat "$work/rig.log")"
  else
    fail "calibrate --stereo"
  fi
fi

# The main job, shortened (15 s of simulated time a trial): the virtual nephrectomy's files,
# the report's schema and the table.
if "$keepout" demo --out "$work/demo" --time-limit "$demo_s" >"$work/demo.log" 2>"$work/demo.err"; then pass
else fail "demo: $(cat "$work/demo.log" "$work/demo.err")"; fi
for f in report.json overlay_left.png overlay_right.png trajectory.csv; do
  [ -s "$work/demo/$f" ] && pass || fail "demo did not write $f"
done
r=$work/demo/report.json
[ "$(grep -c '"modality": "unconstrained"' "$r")" -eq 1 ] && [ "$(grep -c '"modality": "constrained"' "$r")" -eq 1 ] \
  && pass || fail "report.json lacks one trial per modality: $(cat "$r")"
for key in '"participant": [0-9]' '"collisions": [0-9]' '"collision_time_s": [0-9.e-]' \
           '"healthy_removed_pct": -\?[0-9.e-]' '"task_time_s": [0-9.e-]' '"completed": \(true\|false\)'; do
  [ "$(grep -c "$key" "$r")" -eq 2 ] && pass || fail "report.json: '$key' not in both trials"
done
head -1 "$work/demo/trajectory.csv" | grep -q '^t,x,y,z,fx,fy,fz,distance' && pass || fail "trajectory.csv header"
if command -v gnuplot >/dev/null; then [ -s "$work/demo/cut_paths.png" ] && pass || fail "demo: no cut_paths.png"; fi
[ "$(wc -l <"$work/demo/trajectory.csv")" -gt $((demo_s * 130)) ] && pass || fail "trajectory.csv is short"
grep -q "^unconstrained .*[0-9]" "$work/demo.log" && grep -q "^constrained .*[0-9]" "$work/demo.log" \
  && pass || fail "demo printed no metrics table: $(cat "$work/demo.log")"
grep -q "trial .*constrained" "$work/demo.err" && pass || fail "demo showed no progress"
expect_error "demo: bad time limit" "$work/demo2/report.json" "--time-limit must be finite and > 0, got 0" demo --out "$work/demo2" --time-limit 0
# Moving tissue: the motion goes into report.json, and a bad motion is refused before anything is
# written.
if "$keepout" demo --out "$work/demo5" --time-limit "$demo_s" --breathing-mm 4 --deform-mm 1.5 >"$work/demo5.log" 2>/dev/null \
   && grep -q "^motion    breathing 4.0 mm peak to peak at 0.25 Hz, bulge 1.5 mm" "$work/demo5.log" \
   && grep -q '"breathing_mm": 4' "$work/demo5/report.json"; then pass
else fail "demo --breathing-mm: $(cat "$work/demo5.log")"; fi
expect_error "demo: negative breathing" "$work/demo6/report.json" "--breathing-mm must be finite and >= 0, got -1" demo --out "$work/demo6" --breathing-mm -1
# The area followed through the live console: the constrained trial's volume stays on the breathing
# artery (p95 within 1 mm), each frame is live with its latency in report.json (null for the
# unconstrained trial, which has no area).
if "$keepout" demo --out "$work/demo7" --time-limit 3 --breathing-mm 5 --follow --reactions off >"$work/demo7.log" 2>/dev/null \
   && grep -q "^motion .*the safety area follows the tissue" "$work/demo7.log" \
   && grep -q "^follow    [0-9]* frames followed (0 with the area lost)" "$work/demo7.log" \
   && python3 -c "
import json, sys
t = {x['modality']: x for x in json.load(open(sys.argv[1]))['trials']}
c, u = t['constrained'], t['unconstrained']
ok = (c['volume_latency_p95_ms'] is not None and c['volume_latency_p95_ms'] > 0
      and c['volume_error_p95_mm'] < 1 and c['followed_frames'] >= 85 and c['lost_frames'] == 0
      and u['volume_latency_p95_ms'] is None)
sys.exit(0 if ok else 1)" "$work/demo7/report.json"; then pass
else fail "demo --follow: $(cat "$work/demo7.log") $(cat "$work/demo7/report.json" 2>/dev/null)"; fi
expect_error "demo: negative rebuild pace" "$work/demo8/report.json" "--rebuild-every must be finite and >= 0, got -1" demo --out "$work/demo8" --breathing-mm 5 --follow --rebuild-every -1
expect_error "demo: pixel step 0" "$work/demo9/report.json" "--pixel-step must be a whole number in \[1, 16\], got 0" demo --out "$work/demo9" --pixel-step 0
# frames and track: a breathing sequence with its ground truth, then the tracker on it through the
# stereo pipeline; the lasso stays within 2 px of the tissue it was drawn on (p95).
if "$keepout" frames --out "$work/frames" --seconds 1 --breathing-mm 5 >"$work/frames.log" 2>&1 \
   && [ "$(ls "$work/frames/left" | wc -l)" -eq 31 ] && [ "$(ls "$work/frames/right" | wc -l)" -eq 31 ] \
   && [ -s "$work/frames/stereo.yaml" ] && [ -s "$work/frames/lasso.json" ] && [ -s "$work/frames/truth.csv" ]; then pass
else fail "frames: $(cat "$work/frames.log")"; fi
if "$keepout" track --left-dir "$work/frames/left" --right-dir "$work/frames/right" --calib "$work/frames/stereo.yaml" \
     --rectified --lasso "$work/frames/lasso.json" --truth "$work/frames/truth.csv" --out "$work/track" --json \
     >"$work/track.json" 2>"$work/track.err"; then
  if python3 -c "import json,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if j['frames']==31 and j['tracked']==31 and j['vertex_error_p95_px']<2 else 1)" "$work/track.json"; then pass
  else fail "track: $(cat "$work/track.json")"; fi
  [ "$(wc -l <"$work/track/track.csv")" -eq 32 ] && [ -s "$work/track/lasso_0030.json" ] && [ -s "$work/track/selected_0030.ply" ] \
    && pass || fail "track: missing outputs"
else fail "track: $(cat "$work/track.err")"; fi
mkdir -p "$work/fewer"
cp "$work/frames/right/0000.png" "$work/fewer/"
expect_error "track: unpaired images" "$work/track2/track.csv" "--left-dir holds 31 images and --right-dir 1" \
  track --left-dir "$work/frames/left" --right-dir "$work/fewer" --calib "$work/frames/stereo.yaml" --rectified \
  --lasso "$work/frames/lasso.json" --out "$work/track2"
expect_error "track: no images" "$work/track3/track.csv" "no image files" \
  track --left-dir "$work/frames" --right-dir "$work/fewer" --calib "$work/frames/stereo.yaml" --rectified \
  --lasso "$work/frames/lasso.json" --out "$work/track3"
expect_error "study: a folding bulge" "$work/st3/trials.csv" "motion.bulge_m: a bulge of 20 mm over a radius of 15 mm is too steep (slope 0.809, must be < 0.5)" study --out "$work/st3" --deform-mm 20

# study and analyze: the protocol in small, then the statistics on a recorded-style table.
if "$keepout" study --participants 3 --repetitions 1 --out "$work/study" --time-limit "$study_s" --no-ablation >"$work/study.log" 2>&1; then pass
else fail "study: $(cat "$work/study.log")"; fi
[ "$(wc -l <"$work/study/trials.csv")" -eq 7 ] && pass || fail "study: trials.csv has not 6 rows"
head -1 "$work/study/trials.csv" | grep -q "modality,participant,repetition,collisions,collision_time_s,healthy_removed_pct,task_time_s,completed" \
  && pass || fail "study: trials.csv header"
for f in report.md summary.json; do [ -s "$work/study/$f" ] && pass || fail "study did not write $f"; done
if command -v gnuplot >/dev/null; then
  for f in collisions.png collision_time_s.png healthy_removed_pct.png task_time_s.png; do
    [ -s "$work/study/$f" ] && pass || fail "study did not plot $f"
  done
fi
grep -q "Table 4.1" "$work/study/report.md" && grep -q "29.09" "$work/study/report.md" && pass || fail "report.md"
for m in collisions collision_time_s healthy_removed_pct task_time_s; do
  grep -q "\"$m\": {" "$work/study/summary.json" && pass || fail "summary.json lacks $m"
done
[ "$(grep -c '"lilliefors_p"' "$work/study/summary.json")" -eq 4 ] && pass || fail "summary.json lilliefors_p"
cat >"$work/recorded.csv" <<'CSV'
participant,task_time_s,modality,collisions,collision_time_s,healthy_removed_pct
A,41.2,unconstrained,2,4.1,30.5
A,30.1,constrained,0,0,19.0
B,38.0,unconstrained,1,2.5,27.0
B,35.5,constrained,1,0.7,22.1
C,45.3,unconstrained,3,6.0,31.2
C,33.0,constrained,0,0,20.4
CSV
if "$keepout" analyze --trials "$work/recorded.csv" --out "$work/an" >"$work/an.log" 2>&1; then pass
else fail "analyze: $(cat "$work/an.log")"; fi
grep -q '"median_unconstrained": 2' "$work/an/summary.json" && grep -q '"median_constrained": 0' "$work/an/summary.json" \
  && pass || fail "analyze medians: $(cat "$work/an/summary.json")"
# Pooled: people's rows (keepout interactive writes source person) with simulated ones; the same
# label in two sources is two participants.
cat >"$work/people.csv" <<'CSV'
modality,participant,repetition,collisions,collision_time_s,healthy_removed_pct,task_time_s,completed,source,order
unconstrained,A,1,4,5.0,33.0,50.0,true,person,1
constrained,A,1,0,0,18.0,40.0,true,person,2
CSV
sed 's/$/,simulated/; 1s/,simulated$/,source/' "$work/recorded.csv" >"$work/simulated.csv"
if "$keepout" analyze --trials "$work/people.csv" --trials "$work/simulated.csv" --out "$work/pool" \
     >"$work/pool.log" 2>&1; then pass
else fail "analyze pooled: $(cat "$work/pool.log")"; fi
grep -q "pooled    8 trials (2 person, 6 simulated)" "$work/pool.log" && grep -q '"participants": 4' "$work/pool/summary.json" \
  && grep -q "| person/A |" "$work/pool/report.md" && grep -q "| simulated/A |" "$work/pool/report.md" \
  && pass || fail "analyze pooled: $(cat "$work/pool.log") $(grep -c person "$work/pool/report.md")"
printf 'modality,participant,collisions,collision_time_s,healthy_removed_pct,task_time_s\nfree,1,0,0,1,2\n' >"$work/bad.csv"
# replay: a file that is not a bag is the one error line (the "replaying" progress line came
# first); progress is shown only at a terminal.
printf 'not a bag\n' >"$work/bad.bag"
# Without ROS 1 (no keepout-replay beside keepout) replay says how to get it, in one line.
if [ -x "$(dirname "$keepout")/keepout-replay" ]; then
  expect_error "replay: not a bag" "$work/replay.csv" "bad.bag" replay --bag "$work/bad.bag" --out "$work/replay.csv"
else
  expect_error "replay: built without ROS 1" "$work/replay.csv" "built without ROS 1" \
    replay --bag "$work/bad.bag" --out "$work/replay.csv"
fi
expect_error "analyze: bad modality" "$work/an2/summary.json" "modality 'free'" analyze --trials "$work/bad.csv" --out "$work/an2"
# The ablation: {force, cues} x {on, off}, each with medians and p-values, and tumour cuts.
if "$keepout" study --participants 2 --repetitions 1 --out "$work/abl" --time-limit "$ablation_s" --reactions off \
     >"$work/abl.log" 2>&1; then pass
else fail "study --reactions off: $(cat "$work/abl.log")"; fi
for k in force_and_cues force_only cues_only neither tumour_cut_trials; do
  grep -q "\"$k\"" "$work/abl/summary.json" && pass || fail "summary.json lacks $k"
done
grep -q "reactions off" "$work/abl.log" && grep -q "## Ablation" "$work/abl/report.md" \
  && pass || fail "study --reactions off: no ablation in report.md"
expect_error "study: bad reactions" "$work/abl2/trials.csv" "reactions" study --reactions maybe --out "$work/abl2"
expect_error "study: one participant" "$work/st2/trials.csv" "--participants must be at least 2, got 1" study --participants 1 --out "$work/st2"
expect_error "demo: a tumour without a kidney" "$work/demo3/report.json" "need --kidney" \
  demo --out "$work/demo3" --tumour "$work/recorded.csv"
# Organ meshes from outside: ATAR's kidney, with a tumour and arteries laid on it.
if [ -n "$data" ] && [ -f "$data/atar-kidney/kidney.obj" ]; then
  if "$keepout" demo --out "$work/demo4" --time-limit "$demo_s" --kidney "$data/atar-kidney/kidney.obj" >"$work/demo4.log" 2>&1 \
     && grep -q "kidney.obj: tumour of" "$work/demo4.log" && [ -s "$work/demo4/report.json" ]; then pass
  else fail "demo --kidney: $(cat "$work/demo4.log")"; fi
fi

# protocol: a participant's plan as the launches of keepout_node's task mode, one per trial: a
# training trial, then 3 + 3 in order 1-6, the rows to one absolute CSV; the seed alone sets it.
if "$keepout" protocol --participant 3 --seed 7 --record rel.csv >"$work/protocol.log" 2>&1; then pass
else fail "protocol: $(cat "$work/protocol.log")"; fi
launches=$(grep -c "roslaunch keepout task.launch participant:=3 " "$work/protocol.log")
training=$(grep -c "training:=true" "$work/protocol.log")
constrained=$(grep -c "modality:=constrained repetition:=[123] " "$work/protocol.log")
unconstrained=$(grep -c "modality:=unconstrained repetition:=[123] " "$work/protocol.log")
orders=$(grep -o "order:=[0-9]*" "$work/protocol.log" | tr '\n' ' ')
records=$(grep -c "record:=$PWD/rel.csv" "$work/protocol.log")
[ "$launches" = 7 ] && [ "$training" = 1 ] && [ "$constrained" = 3 ] && [ "$unconstrained" = 3 ] \
  && [ "$orders" = "order:=1 order:=2 order:=3 order:=4 order:=5 order:=6 " ] && [ "$records" = 6 ] \
  && grep -q "keepout interactive --protocol --participant 3 --seed 7" "$work/protocol.log" \
  && pass || fail "protocol: $launches launches, $training training, $constrained + $unconstrained, $orders, $records records: $(cat "$work/protocol.log")"
"$keepout" protocol --participant 3 --seed 7 --record rel.csv >"$work/protocol2.log" 2>&1
cmp -s "$work/protocol.log" "$work/protocol2.log" && pass || fail "protocol: the same seed gave another plan"
distinct=$(for seed in 1 2 3 4 5 6 7 8; do "$keepout" protocol --participant 3 --seed $seed | head -1 | sed 's/.*then //'; done | sort -u | wc -l)
[ "$distinct" -ge 4 ] && pass || fail "protocol: only $distinct orders over 8 seeds"
expect_error "protocol: no participant" "$work/none" "participant" protocol --seed 2

echo "cli: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
