#!/usr/bin/env bash
# Build the gpr_msgs interface package with plain CMake and install it into a venv prefix.
#
#   scripts/build_msgs.sh VENV [BUILD_DIR]
#
# The ros-jazzy-* wheels' *Export.cmake files hard-code the include dirs of the interpreter that
# built them (/opt/python/cp3XX-cp3XX/...); they are pointed at this venv's Python and numpy
# include dirs first. On a machine with a real ROS 2 Jazzy install use `colcon build` in ros2_ws/.
set -euo pipefail
venv=$(cd "$1" && pwd)
top=$(cd "$(dirname "$0")/.." && pwd)
build=${2:-$top/build/gpr_msgs}
mkdir -p "$(dirname "$build")"
py="$venv/bin/python"

py_inc=$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
np_inc=$("$py" -c 'import numpy; print(numpy.get_include())')
{ grep -rlE '/opt/python/cp3[0-9]+-cp3[0-9]+' "$venv/share" --include='*Export.cmake' 2>/dev/null || true; } \
  | xargs -r sed -i -E \
      -e "s#/opt/python/cp3[0-9]+-cp3[0-9]+/lib/python3\.[0-9]+/site-packages/numpy/_core/include#$np_inc#g" \
      -e "s#/opt/python/cp3[0-9]+-cp3[0-9]+/include/python3\.[0-9]+#$py_inc#g"

cmake_bin=$(command -v "$venv/bin/cmake" || command -v cmake) || {
  echo "build_msgs: cmake not found (install cmake, or 'pip install cmake' into the venv)" >&2; exit 1; }
export AMENT_PREFIX_PATH="$venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
export PATH="$venv/bin:$PATH"
build_one() {  # source_dir build_dir
  "$cmake_bin" -S "$1" -B "$2" -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_INSTALL_PREFIX="$venv" -DPython3_EXECUTABLE="$py" -DBUILD_TESTING=OFF \
    -DCMAKE_INSTALL_MESSAGE=NEVER > "$2.configure.log" 2>&1 \
    || { tail -n 30 "$2.configure.log" >&2; echo "build_msgs: configure failed, see $2.configure.log" >&2; exit 1; }
  "$cmake_bin" --build "$2" -j "$(nproc)" > "$2.build.log" 2>&1 \
    || { tail -n 30 "$2.build.log" >&2; echo "build_msgs: build failed, see $2.build.log" >&2; exit 1; }
  "$cmake_bin" --install "$2" > /dev/null
}

build_one "$top/src/gpr_msgs" "$build"
# tf2_msgs/TFMessage for /tf: the PyPI wheels have no tf2_msgs; build Jazzy's definition unless present
if ! "$py" -c 'import tf2_msgs.msg' 2>/dev/null || [ -f "$venv/share/tf2_msgs/gpr_loc_vendor" ]; then
  build_one "$top/src/vendor/tf2_msgs" "$(dirname "$build")/tf2_msgs"
  touch "$venv/share/tf2_msgs/gpr_loc_vendor"
fi
