#!/usr/bin/env bash
# Sets up a fresh machine for dexgrasp: system packages (Mesa for offscreen MuJoCo rendering, redis-server for
# the orchestrator's shared task store and its tests), a virtual
# environment in .venv with the CPU build of torch and the project in editable mode. Idempotent: a second
# run only checks. Debian/Ubuntu; run as root or with sudo available.
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(libegl1 libegl-mesa0 libgl1-mesa-dri libglx-mesa0 redis-server)
missing=()
for pkg in "${APT_PACKAGES[@]}"; do
  dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing system packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

PYTHON=${PYTHON:-python3}
VENV=${DEXGRASP_VENV:-.venv}
if [ ! -x "$VENV/bin/python" ]; then
  "$PYTHON" -m venv "$VENV"
fi
# shellcheck disable=SC1091
. "$VENV/bin/activate"
stamp="$VENV/.dexgrasp-installed"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  pip install -q --upgrade pip
  # The CPU wheel first and alone: anything that asked for torch before it could pull a multi-GB CUDA build.
  pip install -q torch==2.13.0
  pip install -q -e ".[dev]"
  touch "$stamp"
fi
python - <<'PY'
import importlib.metadata as md, sys
import torch
names = {d.metadata["Name"].lower() for d in md.distributions()}
bad = sorted(n for n in names if n == "torchvision" or n.startswith("nvidia-"))
if bad or torch.version.cuda is not None:
    sys.exit(f"unexpected packages in the environment (CUDA build or torchvision): {bad or torch.version.cuda}")
PY
