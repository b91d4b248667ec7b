#!/usr/bin/env bash
# Creates .venv and installs shopvrb2 with its test, torch and video extras, from this repository's files only.
# Idempotent: reruns only when pyproject.toml changed. Installs the headless EGL/Mesa libraries if missing.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! ldconfig -p 2>/dev/null | grep -q libEGL_mesa; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri >/dev/null
  else
    echo "setup: EGL/Mesa libraries missing; run: sudo apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri" >&2
  fi
fi

# headless Chromium renders the leaderboard page in its test (Debian package, no browser download)
if ! command -v chromium-headless-shell >/dev/null && ! command -v chromium >/dev/null; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && apt-get install -y -qq chromium-headless-shell >/dev/null
  else
    echo "setup: headless Chromium missing; run: sudo apt-get install -y chromium-headless-shell" >&2
  fi
fi

PY=${PYTHON:-python3}
stamp=.venv/.installed-$(cat pyproject.toml scripts/setup.sh | sha256sum | cut -c1-16)
if [ ! -f "$stamp" ]; then
  [ -x .venv/bin/python ] || "$PY" -m venv .venv
  .venv/bin/python -m pip install -q --upgrade pip 2>&1 | grep -v "is ignored" || true
  # torch==2.13.0 is the CPU build that pip finds on this machine kind; any other torch spec pulls CUDA wheels
  .venv/bin/python -m pip install -q -e ".[dev,torch,video]" 2>&1 | grep -v "is ignored" || true
  .venv/bin/python -c "import shopvrb2, mujoco, robosuite, pyarrow, torch, datasets, zmq, ray, matplotlib" || { echo "setup: install failed" >&2; exit 1; }
  rm -f .venv/.installed-* && touch "$stamp"
fi
