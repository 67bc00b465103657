#!/usr/bin/env bash
# Regenerate requirements/constraints.txt (the full pinned closure) from requirements/lock.txt
# in a throw-away venv. Run after changing lock.txt; commit both files.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"${PYTHON:-python3.11}" -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install --quiet --disable-pip-version-check -r "$root/requirements/lock.txt"
{ echo "# Full pinned closure of requirements/lock.txt (pip freeze on Python 3.11). Regenerate with scripts/freeze.sh."
  "$tmp/venv/bin/pip" freeze --all | grep -v '^pip=='; } > "$root/requirements/constraints.txt"
echo "wrote requirements/constraints.txt"
