#!/usr/bin/env bash
# Install the Debian packages the project needs when they are missing: the compiler and CMake that build the
# compiled controller core (g++, cmake, make) and headless rendering (Mesa's EGL and OSMesa software renderers).
# Quiet and quick when everything is there; skipped where apt-get or root is not available.
set -euo pipefail
pkgs=(g++ cmake make libegl1 libgl1-mesa-dri libegl-mesa0 libosmesa6)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# The Python the Makefile uses (PYTHON, default python3) must make venvs and have its C headers (CMake's
# Development.Module, for the compiled core). Debian's own python3 has them only with python3-venv and
# python3-dev; a Python built elsewhere (pyenv, conda) carries both, so only Debian's is given the packages.
py="${PYTHON:-python3}"
if [ "$(command -v "$py" 2>/dev/null)" = /usr/bin/python3 ] || [ "$(command -v "$py" 2>/dev/null)" = /usr/bin/"$py" ]; then
  "$py" -c "import ensurepip" 2>/dev/null || missing+=(python3-venv)
  "$py" -c "import os, sysconfig; assert os.path.isfile(os.path.join(sysconfig.get_paths()['include'], 'Python.h'))" \
    2>/dev/null || missing+=(python3-dev)
fi
[ ${#missing[@]} -eq 0 ] && exit 0
if ! command -v apt-get >/dev/null 2>&1 || [ "$(id -u)" -ne 0 ]; then
  echo "system-deps: missing ${missing[*]} (g++/cmake build the compiled controller core; the Mesa packages give" \
    "headless rendering: MUJOCO_GL=egl or osmesa)" >&2
  exit 0
fi
echo "system-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq >/dev/null
apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
