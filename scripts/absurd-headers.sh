#!/usr/bin/env bash
# The contract for absurd headers, measured: files whose headers declare far more than they hold
# (or sizes that wrap), one or more per reader, each given to the keepout command that reads it
# under /usr/bin/time -v. Prints the exit status (2 = a clear input error), the peak RSS and the
# error line. The closing note of issue 17 compares a build from before that issue with main:
#
#   git worktree add /tmp/before 4403d4b && cmake -S /tmp/before -B /tmp/before/build \
#     -DCMAKE_BUILD_TYPE=Release && cmake --build /tmp/before/build --target keepout
#   scripts/absurd-headers.sh /tmp/before/build/bin/keepout; scripts/absurd-headers.sh
#
#   scripts/absurd-headers.sh [KEEPOUT_BINARY]   (default build/bin/keepout)
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-$root/build/bin/keepout}
[ -x "$bin" ] || { echo "absurd-headers: no keepout binary at $bin (make build first)" >&2; exit 2; }
[ -x /usr/bin/time ] || { echo "absurd-headers: /usr/bin/time is missing (scripts/install-deps.sh dev)" >&2; exit 2; }
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT

python3 - "$d" <<'PY'
import struct, sys
d = sys.argv[1]
def w(name, data):
    open(f"{d}/{name}", "wb").write(data if isinstance(data, bytes) else data.encode())
pcd = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
w("points_1e12.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\n"
  "property float x\nproperty float y\nproperty float z\nend_header\n")
w("faces_1e12.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
  "property float z\nelement face 1000000000000\nproperty list uchar int vertex_indices\n"
  "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
w("points_1e12.pcd", pcd + "COUNT 1 1 1\nWIDTH 1000000000000\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
  "POINTS 1000000000000\nDATA binary\n")
w("width_height_wraps.pcd", pcd + "COUNT 1 1 1\nWIDTH 4294967296\nHEIGHT 4294967296\n"
  "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA binary\n")
w("size_count_wraps.pcd", (pcd + "COUNT 1 1 4611686018427387904\nWIDTH 1\nHEIGHT 1\n"
  "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA binary\n").encode() + struct.pack("<3f", 0, 0, 0.05))
n = 1500
w("fields_1500.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS " + " ".join(["x", "y", "z"] +
  [f"f{i}" for i in range(n - 3)]) + "\nSIZE " + " ".join(["4"] * n) + "\nTYPE " +
  " ".join(["F"] * n) + "\nCOUNT " + " ".join(["1"] * n) + "\nWIDTH 40000000\nHEIGHT 1\n"
  "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 40000000\nDATA ascii\n" + " ".join(["0"] * n) + "\n")
vtk51 = ("# vtk DataFile Version 5.1\nx\nASCII\nDATASET POLYDATA\nPOINTS 3 float\n0 0 0 1 0 0 0 1 0\n"
         "POLYGONS {0} {0}\nOFFSETS vtktypeint64\n0 3\nCONNECTIVITY vtktypeint64\n0 1 2\n")
w("offsets_1e8.vtk", vtk51.format(100000000))
w("offsets_2e9.vtk", vtk51.format(2000000000))
w("points_4e7.vtk", "# vtk DataFile Version 3.0\nx\nBINARY\nDATASET POLYDATA\n"
  "POINTS 40000000 float\n" + "\0" * 12)
w("triangles_1e9.stl", b"\0" * 80 + struct.pack("<I", 1000000000) + b"\0" * 50)
w("cols_int_max.yaml", "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
  "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 2147483647\n   dt: d\n   data: [ 1. ]\n")
def mat(name, rows, cols, data):
    return (f"{name}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n"
            f"   data: [ {', '.join(map(str, data))} ]\n")
K = [800., 0., 320., 0., 800., 240., 0., 0., 1.]
w("image_2e9.yaml", "%YAML:1.0\n---\nimage_width: 2000000000\nimage_height: 2000000000\n" +
  mat("K1", 3, 3, K) + mat("D1", 1, 5, [0.] * 5) + mat("K2", 3, 3, K) + mat("D2", 1, 5, [0.] * 5) +
  mat("R", 3, 3, [1., 0., 0., 0., 1., 0., 0., 0., 1.]) + mat("T", 3, 1, [-0.005, 0., 0.]))
# A small valid cloud and a tiny image for the commands that need one beside the bad file.
w("small.pcd", (pcd + "COUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\n"
  "DATA ascii\n0 0 0.05\n0.001 0 0.05\n0 0.001 0.05\n"))
PY
python3 -c "import zlib, struct, sys
def chunk(t, b): return struct.pack('>I', len(b)) + t + b + struct.pack('>I', zlib.crc32(t + b))
sys.stdout.buffer.write(b'\\x89PNG\\r\\n\\x1a\\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', 64, 48, 8, 0, 0, 0, 0))
  + chunk(b'IDAT', zlib.compress(b'\\0' * (65 * 48))) + chunk(b'IEND', b''))" > "$d/image.png"

printf '%-24s %-11s %6s %9s  %s\n' file command exit "peak RSS" "first line on stderr"
run() {  # file command args...
  local file=$1; shift
  /usr/bin/time -v -o "$d/time" timeout 120 "$bin" "$@" > /dev/null 2> "$d/err"
  local rc=$?
  local kb; kb=$(awk -F: '/Maximum resident set size/ {print $2}' "$d/time")
  local msg; msg=$(grep -v '^Command\|^[[:space:]]' "$d/err" | head -1 | sed "s|$d/||g" | cut -c1-110)
  printf '%-24s %-11s %6s %6d MB  %s\n' "$file" "$1" "$rc" "$((kb / 1024))" "$msg"
}
for f in points_1e12.ply points_1e12.pcd width_height_wraps.pcd size_count_wraps.pcd fields_1500.pcd; do
  run "$f" reconstruct --cloud "$d/$f" --out "$d/out.ply"
done
for f in faces_1e12.ply offsets_1e8.vtk offsets_2e9.vtk points_4e7.vtk triangles_1e9.stl; do
  rm -rf "$d/demo"
  run "$f" demo --kidney "$d/$f" --out "$d/demo"
done
run cols_int_max.yaml reconstruct --cloud "$d/small.pcd" --camera "$d/cols_int_max.yaml" --out "$d/out.ply"
run image_2e9.yaml stereo --left "$d/image.png" --right "$d/image.png" --calib "$d/image_2e9.yaml" --out "$d/out.ply"
