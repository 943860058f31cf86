#!/usr/bin/env bash
# Headless rendering needs Mesa's EGL (VTK over EGL, DESIGN.md "Plant and sensors").
# Install the system libraries only when they are missing; apt-get works as root.
set -euo pipefail
missing=()
for lib in libEGL.so.1 libEGL_mesa.so.0 libgbm.so.1 libOpenGL.so.0; do
  ldconfig -p | grep -q "$lib" || missing+=("$lib")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "installing EGL/Mesa libraries for headless rendering (missing: ${missing[*]})"
if [ "$(id -u)" -ne 0 ]; then
  echo "error: ${missing[*]} missing and not root; install libegl1 libegl-mesa0 libgbm1 libopengl0 libgl1-mesa-dri" >&2
  exit 1
fi
apt-get update -qq
apt-get install -y -qq --no-install-recommends libegl1 libegl-mesa0 libgbm1 libopengl0 \
  libgl1-mesa-dri libglx-mesa0 >/dev/null
