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
"$cmake_bin" -S "$top/src/gpr_msgs" -B "$build" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_INSTALL_PREFIX="$venv" -DPython3_EXECUTABLE="$py" -DBUILD_TESTING=OFF \
  -DCMAKE_INSTALL_MESSAGE=NEVER > "$build.configure.log" 2>&1 \
  || { tail -n 30 "$build.configure.log" >&2; echo "build_msgs: configure failed, see $build.configure.log" >&2; exit 1; }
"$cmake_bin" --build "$build" -j "$(nproc)" > "$build.build.log" 2>&1 \
  || { tail -n 30 "$build.build.log" >&2; echo "build_msgs: build failed, see $build.build.log" >&2; exit 1; }
"$cmake_bin" --install "$build" > /dev/null
