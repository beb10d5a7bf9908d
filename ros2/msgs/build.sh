#!/usr/bin/env bash
# Build and install the message packages here into a venv that holds the ROS 2 Jazzy wheels
# (tf2_msgs and xsens_mvn_msgs are not on PyPI): ./build.sh VENV
# Each package is generated with the wheels' rosidl generators and installed with the venv as
# its prefix, where rclpy finds its Python module and typesupport libraries.
set -euo pipefail
venv=$(cd "$1" && pwd)
here=$(cd "$(dirname "$0")" && pwd)
build=${BUILD_DIR:-$venv/build-msgs}
export PATH="$venv/bin:$PATH"
for pkg in tf2_msgs xsens_mvn_msgs; do
  cmake -S "$here/$pkg" -B "$build/$pkg" -DCMAKE_PREFIX_PATH="$venv" \
    -DCMAKE_INSTALL_PREFIX="$venv" -DPython3_EXECUTABLE="$venv/bin/python" \
    -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release > "$build.$pkg.log" 2>&1 \
    || { tail -30 "$build.$pkg.log"; echo "error: configuring $pkg failed (log: $build.$pkg.log)"; exit 1; }
  cmake --build "$build/$pkg" -j "$(nproc)" >> "$build.$pkg.log" 2>&1 \
    || { tail -30 "$build.$pkg.log"; echo "error: building $pkg failed (log: $build.$pkg.log)"; exit 1; }
  cmake --install "$build/$pkg" >> "$build.$pkg.log" 2>&1
  echo "built $pkg into $venv"
done
