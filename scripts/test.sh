#!/usr/bin/env bash
# The test suite from nothing: set-up (idempotent), then pytest over tests/ and src/*/test.
# Extra arguments go to pytest (e.g. scripts/test.sh -k contract).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/setup.sh"
# shellcheck disable=SC1091
. "$root/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # conftest.py enforces it too
cd "$root"
ruff check --quiet . || { echo "test: ruff found problems (see above)" >&2; exit 1; }
exec python -m pytest "$@"
