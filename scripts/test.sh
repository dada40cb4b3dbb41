#!/usr/bin/env bash
# Sets up (scripts/bootstrap.sh) and runs the whole test suite. Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh
# shellcheck disable=SC1091
. "${DEXGRASP_VENV:-.venv}/bin/activate"
export MUJOCO_GL=${MUJOCO_GL:-egl}
# The robot-side SDK must import on its own, without torch, mujoco or the services.
python scripts/check_client_alone.py
python protos/generate.py --check
set +e
python -m pytest "$@"
code=$?
set -e
if [ "$code" -eq 5 ]; then
  echo "pytest collected no tests: failing, since a suite that runs nothing checks nothing" >&2
  exit 1
fi
exit "$code"
