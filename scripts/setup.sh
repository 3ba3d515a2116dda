#!/usr/bin/env bash
# One-command setup of carruthers_ros on a fresh machine, incremental on later runs:
#   1. .venv with Python 3.11 (the ROS 2 Jazzy PyPI wheels are cp311)
#   2. pinned dependencies from requirements.txt
#   3. fix the build-machine paths baked into the message wheels' CMake files
#   4. build msg_defs/ (carruthers_interfaces) with CMake into the venv prefix
#   5. install carruthers_ros the way colcon does (lib/carruthers_ros/<exe>, ament index)
#   6. write the env script setup_env.sh
# Each step names itself; any failure stops the script with the step's name.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
build="$root/build"
stamps="$build/stamps"
step=""
trap 'rc=$?; if [ $rc -ne 0 ]; then echo "setup FAILED at step: $step (exit $rc)" >&2; fi' EXIT

say() { step="$1"; echo "[setup] $1"; }
mkdir -p "$stamps"
start=$(date +%s)

say "find Python 3.11"
py="${PYTHON:-}"
if [ -z "$py" ]; then
  for cand in python3.11 python3; do
    if command -v "$cand" >/dev/null 2>&1 && \
       [ "$("$cand" -c 'import sys; print("%d.%d" % sys.version_info[:2])')" = "3.11" ]; then
      py="$(command -v "$cand")"; break
    fi
  done
fi
[ -n "$py" ] || { echo "Python 3.11 is required (the ROS 2 Jazzy wheels are cp311); set PYTHON=" >&2; exit 1; }
command -v cmake >/dev/null || { echo "cmake is required to build msg_defs/" >&2; exit 1; }
command -v c++ >/dev/null || { echo "a C++ compiler is required to build msg_defs/" >&2; exit 1; }

say "create .venv"
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --upgrade pip
fi

say "install pinned dependencies (requirements.txt)"
req_hash=$(sha256sum "$root/requirements.txt" | cut -d' ' -f1)
if [ "$(cat "$stamps/requirements" 2>/dev/null)" != "$req_hash" ]; then
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$root/requirements.txt"
  echo "$req_hash" > "$stamps/requirements"
fi

say "fix build-machine paths in the message wheels' CMake files"
pyinc=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
npinc=$("$venv/bin/python" -c 'import numpy; print(numpy.get_include())')
{ grep -rl "/opt/python/cp311-cp311" "$venv"/share/*/cmake/*.cmake 2>/dev/null || true; } | while read -r f; do
  sed -i "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$npinc#g; s#/opt/python/cp311-cp311/include/python3.11#$pyinc#g" "$f"
done
if grep -rq "/opt/python/cp311-cp311" "$venv"/share/*/cmake/*.cmake 2>/dev/null; then
  echo "unrewritten /opt/python paths remain in $venv/share/*/cmake" >&2; exit 1
fi

export AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv" PATH="$venv/bin:$PATH"

say "build msg_defs/ (carruthers_interfaces) with CMake"
mkdir -p "$build/msg_defs"
if [ ! -f "$build/msg_defs/Makefile" ]; then
  cmake -S "$root/msg_defs" -B "$build/msg_defs" -DCMAKE_INSTALL_PREFIX="$venv" \
    -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release \
    > "$build/msg_defs/configure.log" 2>&1 || { tail -40 "$build/msg_defs/configure.log" >&2; exit 1; }
fi
cmake --build "$build/msg_defs" -j "$(nproc)" > "$build/msg_defs/build.log" 2>&1 \
  || { grep -iE "error" -A3 "$build/msg_defs/build.log" | head -40 >&2; exit 1; }
cmake --install "$build/msg_defs" > "$build/msg_defs/install.log" 2>&1 \
  || { tail -20 "$build/msg_defs/install.log" >&2; exit 1; }

say "install carruthers_ros (colcon layout: lib/carruthers_ros/<exe>, ament index)"
# Reinstall whenever the package's sources, config or data change (a copy install takes ~3 s).
pkg_hash=$(cd "$root" && find setup.py setup.cfg package.xml resource carruthers_ros config data launch policies \
             -type f ! -name '*.pyc' -print0 2>/dev/null | sort -z | xargs -0 sha256sum | sha256sum | cut -d' ' -f1)
if [ "$(cat "$stamps/package" 2>/dev/null)" != "$pkg_hash" ] || \
   [ ! -f "$venv/share/ament_index/resource_index/packages/carruthers_ros" ]; then
  # The command colcon's ament_python build runs; setup.cfg's [install] install_scripts puts the
  # executables in lib/carruthers_ros, where `ros2 run` looks, and data_files add the ament index entry.
  # Remove what the previous install wrote first: a module moved or renamed in the source
  # must not stay importable from the venv under its old name.
  if [ -f "$build/carruthers_ros/install.log" ]; then
    { grep "^$venv/" "$build/carruthers_ros/install.log" || true; } | tr '\n' '\0' | xargs -0 rm -f
  fi
  rm -rf "$build/carruthers_ros/build"; mkdir -p "$build/carruthers_ros"
  (cd "$root" && "$venv/bin/python" setup.py egg_info --egg-base "$build/carruthers_ros" \
      build --build-base "$build/carruthers_ros/build" \
      install --prefix "$venv" --record "$build/carruthers_ros/install.log" \
      --single-version-externally-managed > "$build/carruthers_ros/setup.log" 2>&1) \
    || { tail -30 "$build/carruthers_ros/setup.log" >&2; exit 1; }
  echo "$pkg_hash" > "$stamps/package"
fi

say "write setup_env.sh"
domain="${ROS_DOMAIN_ID:-$(( ($(cksum <<< "$root" | cut -d' ' -f1) % 100) + 100 ))}"
cat > "$root/setup_env.sh" <<ENV
# Generated by scripts/setup.sh: source it to use carruthers_ros from this checkout.
export VIRTUAL_ENV="$venv"
export PATH="$venv/bin:\$PATH"
export AMENT_PREFIX_PATH="$venv\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}"
# DDS discovery stays on this machine: without it Fast DDS multicasts out of the network card.
export ROS_AUTOMATIC_DISCOVERY_RANGE="\${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="\${ROS_DOMAIN_ID:-$domain}"
export RMW_IMPLEMENTATION="\${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
ENV
echo "[setup] done in $(( $(date +%s) - start )) s; source setup_env.sh to use it"
step=""
