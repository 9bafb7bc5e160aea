#!/usr/bin/env bash
# Installs the Debian 12 packages keepout needs. Idempotent: it calls apt-get (and `apt-get update`)
# only when a package is missing, so `make test` on a prepared machine costs nothing here.
#
#   scripts/install-deps.sh            build + test dependencies of the library, apps and tests
#   scripts/install-deps.sh dev        + clang-format, clang-tidy (make format / make lint)
#   scripts/install-deps.sh bench      + the baselines and peers for bench/ (VTK, PCL, CGAL)
#   scripts/install-deps.sh fuzz       + clang-14 with libFuzzer (make fuzz)
set -euo pipefail

core=(
  build-essential cmake pkg-config
  libeigen3-dev          # math
  libnanoflann-dev       # k-d tree for closest-point queries
  libyaml-cpp-dev        # ROS camera_info YAML
  libopencv-dev          # OpenCV FileStorage YAML, reference projection in tests, image I/O
  nlohmann-json3-dev     # lasso and report JSON
  libcli11-dev           # the keepout command line
  libgtest-dev libgmock-dev
  libbenchmark-dev
  gnuplot-nox            # the study's box plots (keepout analyze)
  # `keepout interactive` (keepout-desk): a window, and its test under Xvfb with real X input.
  libglfw3-dev libgl-dev libimgui-dev libgl1-mesa-dri  # GLFW, OpenGL, Dear ImGui, Mesa's llvmpipe
  xvfb xdotool imagemagick                             # the X server, the input, the screenshots
  # ROS 1 for keepout_node and `keepout replay` (ros/); the library itself stays ROS-free.
  libroscpp-dev librosbag-dev
  libgeometry-msgs-dev libsensor-msgs-dev libstd-msgs-dev libvisualization-msgs-dev
  python3-rospy python3-roslaunch python3-rosbag python3-rostopic  # rosmaster, roslaunch, rosbag
)
dev=(clang-format clang-tidy time)  # time: /usr/bin/time -v for scripts/absurd-headers.sh
bench=(libvtk9-dev libpcl-dev libcgal-dev)  # vtkCellLocator, pcl::Poisson (the thesis's baselines), CGAL (peers); bench/ only
fuzz=(clang-14 libclang-rt-14-dev llvm-14)  # libFuzzer and the sanitizers' runtimes, symbolizer

wanted=("${core[@]}")
for group in "$@"; do
  case "$group" in
    dev) wanted+=("${dev[@]}") ;;
    bench) wanted+=("${bench[@]}") ;;
    fuzz) wanted+=("${fuzz[@]}") ;;
    *) echo "install-deps: unknown group '$group' (expected: dev, bench, fuzz)" >&2; exit 2 ;;
  esac
done

missing=()
for pkg in "${wanted[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed' || missing+=("$pkg")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-deps: installing ${missing[*]}"
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
