#!/usr/bin/env bash
# Sets up (scripts/bootstrap.sh) and runs the main job on the offline defaults. Extra arguments go to
# `dexgrasp demo` (e.g. --realtime, --index 3, --out DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh
# shellcheck disable=SC1091
. "${DEXGRASP_VENV:-.venv}/bin/activate"
exec dexgrasp demo "$@"
